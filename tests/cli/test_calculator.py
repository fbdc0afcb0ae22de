"""The calculator tells the user where a result leaves the model, honours or refuses every
option, documents its defaults, and ships presets with their sources."""
import json
import math
import re
import tomllib
from importlib import resources

import pytest

from adhesio import cli, limestone, limits_at, preset, preset_names, range_warnings
from adhesio.contact.tomas.limits import HK_RATIO_LIMIT, RK_RATIO_LIMIT, limits_table


def run(capsys, *argv):
    rc = cli.main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


# ----------------------------------------------------------------------------- warnings
def codes(material, F_N):
    return [w["code"] for w in range_warnings(material, limits_at(material, F_N))]


def test_warnings_follow_the_model_assumptions():
    m = limestone()
    assert codes(m, 50e-9) == []                                   # the paper's range
    big = limits_at(m, 1e-3)
    assert big["r_K"] > m.r and big["h_U"] > 2 * m.r               # 1 mN: r_K = 1249 nm > r
    assert codes(m, 1e-3) == ["r_K_vs_r", "h_K_vs_d"]
    assert "exceeds the particle radius" in range_warnings(m, big)[0]["message"]
    assert codes(m, -1e-9) == ["tension"]
    # the thresholds themselves: just below and just above r_K = 0.1 r
    lo = m.F_N_yield + 1e-12

    def rk(F):
        return limits_at(m, F)["r_K"] / m.r

    a, b = lo, 1e-3
    for _ in range(200):                                           # F where r_K = 0.1 r
        mid = 0.5 * (a + b)
        a, b = (mid, b) if rk(mid) < RK_RATIO_LIMIT else (a, mid)
    assert "r_K_vs_r" not in codes(m, a * 0.999)
    assert "r_K_vs_r" in codes(m, b * 1.001)
    assert HK_RATIO_LIMIT == 0.01


def test_elastic_contact_below_yield_is_flagged():
    m = limestone(p_f=3e9)                  # a hard contact: yields only at a positive force
    assert m.F_N_yield > 0
    assert "elastic_contact" in codes(m, 0.5 * m.F_N_yield)
    assert "elastic_contact" not in codes(m, 2 * m.F_N_yield)


def test_warnings_in_table_json_and_report(capsys, tmp_path):
    rc, out, err = run(capsys, "limits", "--fn", "1mN", "--fn", "20nN")
    assert rc == 0
    assert "warnings: results outside the model's range" in out
    assert re.search(r"r_K = 1249 nm exceeds the particle radius \(600 nm\)", out)
    assert "h_K,U" in out.split("warnings:")[1]
    rc, out, err = run(capsys, "limits", "--fn", "1mN", "--fn", "20nN", "--json")
    doc = json.loads(out)
    assert [w["code"] for w in doc["points"][0]["warnings"]] == ["r_K_vs_r", "h_K_vs_d"]
    assert doc["points"][1]["warnings"] == []
    assert "2 warning(s)" in err
    rc, out, err = run(capsys, "limits", "--fn", "20nN")
    assert "warnings" not in out
    from adhesio import report
    html = report.build_html(limestone(), forces=[1e-3], figure_forces=None)
    assert "Outside the model" in html and "exceeds the particle radius" in html


# ----------------------------------------------------------------------------- options
def test_n_curves_is_honoured_without_fn_range(capsys, monkeypatch):
    seen = {}
    from adhesio import figures

    def fake_render(material, forces, stress, progress=None):
        seen["forces"] = forces
        raise SystemExit(0)

    monkeypatch.setattr(figures, "render_all", fake_render)
    with pytest.raises(SystemExit):
        cli.main(["figures", "--n-curves", "3", "--out", "unused-folder", "-q"])
    F = seen["forces"]
    assert len(F) == 3
    assert F[0] == pytest.approx(figures.default_forces(limestone(), 3)[0])
    with pytest.raises(SystemExit):
        cli.main(["figures", "--fn-range", "20nN:60nN", "--n-curves", "5", "--out", "unused", "-q"])
    assert len(seen["forces"]) == 5 and seen["forces"][-1] == pytest.approx(60e-9)
    with pytest.raises(SystemExit):
        cli.main(["figures", "--out", "unused", "-q"])
    assert seen["forces"] is None                                  # the default forces


def test_n_curves_with_fn_is_refused(capsys, tmp_path):
    rc, out, err = run(capsys, "figures", "--fn", "20nN", "--n-curves", "3", "--out", str(tmp_path / "x"))
    assert rc == 2 and "--n-curves" in err and "--fn" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists()
    rc, out, err = run(capsys, "figures", "--n-curves", "13", "--out", str(tmp_path / "x"))
    assert rc == 2 and "1 ... 12" in err


@pytest.mark.parametrize("command", ["limits", "figures", "report", "verify"])
def test_help_gives_defaults_and_units(capsys, command):
    import argparse

    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    p = sub.choices[command]
    for act in p._actions:
        if isinstance(act, argparse._HelpAction) or not act.option_strings:
            continue
        text = act.help or ""
        ok = ("default" in text or act.required or "repeatable" in text
              or act.choices is not None and "default" in text)
        assert ok, (command, act.option_strings, text)
    with pytest.raises(SystemExit):
        cli.main([command, "--help"])
    out = capsys.readouterr().out
    if command != "verify":
        assert "limestone" in out
    if command in ("limits", "figures"):
        assert "nN" in out


def test_negative_forces_are_parsed_like_any_value(capsys):
    rc, out, err = run(capsys, "limits", "--fn", "-1nN", "--json")
    assert rc == 0 and json.loads(out)["points"][0]["F_N"] == pytest.approx(-1e-9)
    rc, out, err = run(capsys, "limits", "--fn", "-5nN")           # beyond -F_H0 = -2.64 nN
    assert rc == 2 and "--fn = '-5nN'" in err and "-F_H0" in err and len(err.strip().splitlines()) == 1


# ----------------------------------------------------------------------------- presets
def test_presets_are_valid_and_cite_their_sources():
    names = preset_names()
    assert {"limestone", "alumina", "silica"} <= set(names)
    raw = tomllib.loads(resources.files("adhesio.presets").joinpath("materials.toml").read_text())
    for name in names:
        m = preset(name)
        assert m.source and m.description, name
        assert "doi:" in m.source or "Tomas" in m.source, name
        assert 0 <= m.kappa < 1.5, name                       # Eq. 13 converges (kappa < 3/2)
        assert codes(m, 50e-9) == [], name                    # a 50 nN contact is in range
    # the rule stated in the file: p_f chosen so that Eq. 10 gives the limestone's kappa_p
    for name in ("alumina", "silica"):
        m = preset(name)
        assert m.kappa_p_source.startswith("derived") and m.F_H0_source.startswith("derived")
        assert m.kappa_p == pytest.approx(raw["limestone"]["kappa_p"], rel=0.01)
    assert preset("alumina").C_H == pytest.approx(15.2e-20)
    assert preset("silica").C_H == pytest.approx(6.5e-20)


def test_readme_set_example_changes_the_table(capsys):
    readme = (resources.files("adhesio").joinpath("..", "..", "README.md"))
    text = readme.read_text(encoding="utf-8")
    m = re.search(r"`(--set E=\S+ --set d=\S+)`", text)
    assert m, "README's --set example"
    sets = m.group(1).split()
    rc, base, _ = run(capsys, "limits", "--fn", "50nN", "--json")
    rc2, changed, _ = run(capsys, "limits", "--fn", "50nN", "--json", *sets)
    a, b = json.loads(base), json.loads(changed)
    assert a["material"]["E_star"] != b["material"]["E_star"]
    assert not math.isclose(a["points"][0]["k_T0"], b["points"][0]["k_T0"], rel_tol=1e-3)
    assert not math.isclose(a["points"][0]["F_R_C"], b["points"][0]["F_R_C"], rel_tol=1e-3)
