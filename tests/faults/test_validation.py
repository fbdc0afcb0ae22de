"""Bad command-line input refused at validation: one line naming the option, its value and the
valid range, exit 2, no traceback, nothing written (``limits``, ``figures``, ``report``,
``test shear``, ``run``)."""
from __future__ import annotations

import pytest

from adhesio import cli
from adhesio.cli import force_limit
from adhesio.dem import scenario as sc
from adhesio.material import limestone
from adhesio.powder import cli as powder_cli
from adhesio.powder.sample import CellSpec

from .conftest import SCENARIO, one_line


def refused(capsys, argv, main=cli.main) -> str:
    assert main([str(a) for a in argv]) == 2
    return one_line(capsys.readouterr().err)


@pytest.mark.parametrize("command", [["limits"], ["figures", "--out", "{out}"],
                                     ["report", "-o", "{out}.html"]])
def test_overflowing_set_is_refused_naming_the_option(tmp_path, capsys, command):
    argv = [a.format(out=tmp_path / "o") for a in command] + ["--set", "E=1e-300MPa"]
    line = refused(capsys, argv)
    assert "parameter --set E = '1e-300MPa'" in line and "valid range is >= " in line
    assert list(tmp_path.iterdir()) == []


def test_force_limit_is_where_the_limits_stay_finite(capsys):
    m = limestone()
    top = force_limit(m)
    assert 1e20 < top < 1e300
    assert cli.main(["limits", "--json", "--fn", f"{top!r}N"]) == 0
    assert '"n/a"' not in capsys.readouterr().out
    for f in ("1e300N", f"{10 * top!r}N", "-1N"):
        line = refused(capsys, ["limits", "--fn", f])
        assert f"parameter --fn = '{f}'" in line and f"{top:.3g} N]" in line


@pytest.mark.parametrize("argv", [["--fn", "1e300N"], ["--fn-range", "20nN:1e300N"]])
def test_figures_refuse_forces_beyond_the_limit_before_writing(tmp_path, capsys, argv):
    line = refused(capsys, ["figures", "--out", tmp_path / "o", *argv])
    assert f"parameter {argv[0]} = " in line and "valid range is [-F_H0, " in line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("dpi", [-5, 0, 20000])
def test_figures_refuse_a_bad_dpi_before_creating_the_folder(tmp_path, capsys, dpi):
    line = refused(capsys, ["figures", "--out", tmp_path / "o", "--dpi", dpi])
    assert f"parameter --dpi = {dpi}" in line and "valid range is [10, 1200]" in line
    assert not (tmp_path / "o").exists()


def shear(tmp_path, *argv):
    return ["shear", "--out", tmp_path / "o", "--quiet", *argv]


@pytest.mark.parametrize("argv,head,valid", [
    (["--set", "E=1e-300MPa"], "--set E = '1e-300MPa'", ">= "),
    (["--density", "2700"], "--density = '2700'", "a density with unit, e.g. 2700kg/m^3"),
    (["--threads", "100000"], "--threads = 100000", "[1, "),
    (["--seed", "-1"], "--seed = -1", "an integer >= 0"),
    (["--n", "0"], "--n = 0", "an integer in [20, 1e6] particles"),
    (["--n", "1000000000000"], "--n = 1000000000000", "an integer in [20, 1e6] particles"),
])
def test_shear_options_are_refused_before_anything_is_written(tmp_path, capsys, argv, head, valid):
    line = refused(capsys, shear(tmp_path, *argv), powder_cli.main)
    assert f"parameter {head} is invalid: valid range is {valid}" in line
    assert not (tmp_path / "o").exists()


def test_n_range_is_the_cells():
    lo, hi = powder_cli.N_RANGE
    CellSpec(n=lo), CellSpec(n=hi)
    for n in (lo - 1, hi + 1):
        with pytest.raises(ValueError):
            CellSpec(n=n)


def test_shear_n_is_checked_against_memory(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(sc.budget, "available_memory", lambda: 2 ** 30)
    line = refused(capsys, shear(tmp_path, "--n", "500000"), powder_cli.main)
    assert "parameter --n = 500000" in line and "GiB are available" in line
    assert not (tmp_path / "o").exists()


def test_run_names_a_scenario_that_is_not_utf8(tmp_path, capsys):
    from adhesio.dem.runner import main

    (tmp_path / "s.toml").write_bytes(SCENARIO.encode() + b"# \xff\n")
    line = refused(capsys, [tmp_path / "s.toml", "--out", tmp_path / "o", "--quiet"], main)
    assert f"parameter scenario = '{tmp_path / 's.toml'}'" in line and "UTF-8" in line
    assert not (tmp_path / "o").exists()


def test_late_periodic_box_is_refused_before_anything_is_written(tmp_path, capsys):
    from adhesio.dem.runner import main

    text = SCENARIO.replace("seed = 7", 'seed = 7\nperiodic = ["x"]').replace(
        'hi = ["5 mm", "5 mm", "12 mm"]', 'hi = ["2.5 mm", "5 mm", "12 mm"]').replace(
        'hi = ["5 mm", "5 mm", "4 mm"] }', 'hi = ["2.5 mm", "5 mm", "4 mm"] }').replace(
        "count = 40", "count = 10")
    (tmp_path / "s.toml").write_text(text)
    line = refused(capsys, [tmp_path / "s.toml", "--out", tmp_path / "o", "--quiet"], main)
    assert "parameter domain.hi = " in line and "domain.lo = " in line and "along x" in line
    assert not (tmp_path / "o").exists()
