"""The `adhesio` command line: limits table and JSON, figures/verify/report wiring, errors."""
import json
import math
import subprocess
import sys

import pytest

from adhesio import cli, limestone
from adhesio.contact.tomas.limits import MATERIAL_KEYS, POINT_KEYS, limits_table

REQUIRED_MATERIAL = {"r12", "E_star", "G", "G_star", "p_vdw", "kappa_p", "kappa", "kappa_A", "F_H0",
                     "h_yield", "F_N_yield", "mu_i"}
REQUIRED_POINT = {"F_N", "F_H_linear", "F_H_nonlinear", "r_K", "h_U", "h_A", "F_A", "k_unload_secant",
                  "F_T_C", "delta_C", "k_T0", "F_R_C", "M_R_C", "gamma_C", "k_R0", "M_to_C", "phi_C",
                  "k_to0"}


def run(capsys, *argv):
    rc = cli.main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_limits_json_is_the_library_document(capsys):
    rc, out, err = run(capsys, "limits", "--material", "limestone", "--fn", "20nN", "--fn", "50nN", "--json")
    assert rc == 0
    doc = json.loads(out)
    assert REQUIRED_MATERIAL <= set(doc["material"]) and set(MATERIAL_KEYS) <= set(doc["material"])
    assert len(doc["points"]) == 2
    for p in doc["points"]:
        assert REQUIRED_POINT <= set(p) and set(POINT_KEYS) <= set(p)
    ref = limits_table(limestone(), [20e-9, 50e-9])
    for k, v in ref["material"].items():
        assert doc["material"][k] == pytest.approx(v, rel=1e-9)       # 10 significant digits
    for p, q in zip(doc["points"], ref["points"]):
        for k in REQUIRED_POINT:
            assert p[k] == pytest.approx(q[k], rel=1e-9), k
    assert doc["points"][0]["F_N"] == pytest.approx(20e-9)


def test_limits_json_states_its_units_and_rounds(capsys):
    rc, out, _ = run(capsys, "limits", "--fn", "50nN", "--json")
    assert rc == 0
    assert "5e-08" in out and "5.0000000000000004e-08" not in out
    doc = json.loads(out)
    units = doc["units"]
    assert units["system"] == "SI"
    # every number has its unit, and the units are those of the quantities
    assert set(units["material"]) == set(doc["material"])
    assert set(units["points"]) == set(doc["points"][0]) - {"warnings"}
    assert units["points"]["F_N"] == "N" and units["points"]["r_K"] == "m"
    assert units["points"]["M_R_C"] == "N m" and units["points"]["gamma_C"] == "rad"
    assert units["points"]["k_T0"] == "N/m" and units["material"]["E_star"] == "Pa"
    # no float carries more than 10 significant digits
    for v in [*doc["points"][0].values(), *doc["material"].values()]:
        if isinstance(v, float):
            assert float(f"{v:.10g}") == v, v


def test_limits_json_with_overrides_and_file(capsys, tmp_path):
    rc, out, _ = run(capsys, "limits", "--set", "E=100GPa", "--set", "d=2um", "--fn", "30nN", "--json")
    assert rc == 0
    doc = json.loads(out)
    m = limestone().with_(E=100e9, d=2e-6)
    assert doc["material"]["E_star"] == pytest.approx(m.E_star)
    assert doc["material"]["r12"] == pytest.approx(0.5e-6)
    assert doc["points"][0]["r_K"] == pytest.approx(limits_table(m, [30e-9])["points"][0]["r_K"])
    f = tmp_path / "m.toml"
    f.write_text('d = "1.2um"\nC_H = "3.8e-20J"\na0 = "0.336nm"\np_f = "300MPa"\nkappa_A = 0.8333\n'
                 'E = "150GPa"\nnu = 0.28\nmu_i = 0.76\n')
    rc, out, _ = run(capsys, "limits", "--material", str(f), "--fn", "20nN", "--json")
    assert rc == 0
    doc = json.loads(out)
    assert doc["material"]["F_H0"] == pytest.approx(limestone().F_H0_eq1)   # derived, Eq. 1
    assert REQUIRED_POINT <= set(doc["points"][0])


def test_limits_json_is_strict_json(capsys):
    # NaN (an undefined secant stiffness at h_U = h_A) must come out as null, not as NaN
    assert cli._json_safe({"a": [float("nan"), 1.0], "b": float("inf")}) == {"a": [None, 1.0], "b": None}
    rc, out, _ = run(capsys, "limits", "--fn=-2.6nN", "--fn", "1uN", "--json")
    assert rc == 0

    def refuse(x):
        raise AssertionError(f"non-standard JSON constant {x}")
    doc = json.loads(out, parse_constant=refuse)
    assert len(doc["points"]) == 2


def test_negative_force_values_are_accepted(capsys):
    rc, out, err = run(capsys, "limits", "--fn", "-1nN", "--fn", "10nN", "--json")
    assert rc == 0, err
    assert [p["F_N"] for p in json.loads(out)["points"]] == pytest.approx([-1e-9, 10e-9])


def test_limits_table_is_readable_and_in_engineering_units(capsys):
    rc, out, _ = run(capsys, "limits", "--fn", "20nN", "--fn", "50nN")
    assert rc == 0
    assert "F_N = 20 nN" in out and "F_N = 50 nN" in out
    p = limits_table(limestone(), [20e-9])["points"][0]
    line = next(l for l in out.splitlines() if l.strip().startswith("k_N secant"))
    assert f"{p['k_unload_secant']:.4g}" in line and "N/m" in line
    line = next(l for l in out.splitlines() if l.strip().startswith("M_R,C,H"))
    assert f"{p['M_R_C'] / 1e-17:.4g}" in line and "1e-17 N m" in line
    line = next(l for l in out.splitlines() if l.strip().startswith("F_H linear"))
    assert f"{p['F_H_linear'] / 1e-9:.4g}" in line
    assert "G*" in out and "34.07" in out


@pytest.mark.parametrize("argv, needle", [
    (["limits", "--material", "granite"], "granite"),
    (["limits", "--fn", "20"], "unit"),
    (["limits", "--fn", "20nm"], "--fn"),
    (["limits", "--set", "E=1.2um"], "--set E = '1.2um'"),
    (["limits", "--set", "nu=0.7"], "nu"),
    (["limits", "--set", "E"], "KEY=VALUE"),
    (["limits", "--set", "kappa_p=0.9"], "kappa_p"),
    (["limits", "--fn=-10nN"], "--fn = '-10nN'"),
    (["limits", "--bogus"], "unrecognized"),
    (["figures"], "--out"),
    (["limits", "--material", "missing.toml"], "missing.toml"),
])
def test_errors_are_one_line_and_exit_2(capsys, argv, needle):
    rc, out, err = run(capsys, *argv)
    assert rc == 2
    lines = [l for l in err.splitlines() if l.strip()]
    assert len(lines) == 1, err
    assert needle in lines[0] and "Traceback" not in err


def test_malformed_toml_is_one_line(capsys, tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("d = [1.2\n")
    rc, _, err = run(capsys, "limits", "--material", str(f))
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "TOML" in err


def test_console_script_entry_point_no_traceback(tmp_path):
    # the installed entry point, as a user runs it
    code = "import sys; from adhesio.cli import main; sys.exit(main())"
    p = subprocess.run([sys.executable, "-c", code, "limits", "--set", "d=-1um"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1
    assert "d" in p.stderr


def test_run_is_delegated_lazily(monkeypatch, capsys):
    import types

    seen = {}
    fake = types.ModuleType("fake_runner")
    fake.main = lambda argv: seen.setdefault("argv", argv) and 0
    monkeypatch.setitem(sys.modules, "fake_runner", fake)
    monkeypatch.setitem(cli.LAZY_COMMANDS, "run", ("fake_runner", "fake"))
    rc = cli.main(["run", "scenario.toml", "--steps", "3"])
    assert rc == 0 and seen["argv"] == ["scenario.toml", "--steps", "3"]


def test_run_without_runner_module_is_one_line(monkeypatch, capsys):
    monkeypatch.setitem(cli.LAZY_COMMANDS, "run", ("adhesio_no_such_module.runner", "x"))
    rc, _, err = run(capsys, "run", "x.toml")
    assert rc == 2 and "not available" in err and len(err.strip().splitlines()) == 1


def test_figures_command_writes_everything(capsys, tmp_path):
    out = tmp_path / "figs"                       # created: its parent exists
    rc, _, err = run(capsys, "figures", "--out", str(out), "--format", "svg", "--fn", "30nN",
                     "--fn", "90nN")
    assert rc == 0, err
    names = sorted(p.name for p in out.iterdir())
    assert "verification.md" in names and "verification.json" in names
    assert sum(n.endswith(".svg") for n in names) == 7
    assert not [n for n in names if n.endswith(".part") or n.startswith(".")]
    assert "computing fig5" in err                # progress on stderr


@pytest.mark.parametrize("where", ["missing_parent/out", "afile"])
def test_figures_bad_output_folder(capsys, tmp_path, where):
    (tmp_path / "afile").write_text("x")
    rc, _, err = run(capsys, "figures", "--out", str(tmp_path / where), "-q")
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "--out" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_figures_unwritable_folder(capsys, tmp_path):
    target = "/proc/adhesio-test-out"             # not creatable, even for root
    rc, _, err = run(capsys, "figures", "--out", target, "-q")
    assert rc == 2 and len(err.strip().splitlines()) == 1


def test_verify_exit_code_and_output(capsys, tmp_path):
    rc, out, err = run(capsys, "verify", "--out", str(tmp_path))
    assert rc == 0                                # only the known R6b failure
    doc = json.loads((tmp_path / "verification.json").read_text())
    assert doc["all_pass_or_known"] is True
    assert "checks" in err


def test_value_out_of_range_in_report(capsys, tmp_path):
    rc, _, err = run(capsys, "report", "--set", "kappa_A=1.5", "-o", str(tmp_path / "r.html"))
    assert rc == 2 and "kappa_A" in err and not (tmp_path / "r.html").exists()
    assert math.isfinite(1.0)


def test_report_command(capsys, tmp_path):
    out = tmp_path / "r.html"
    rc, _, err = run(capsys, "report", "--material", "limestone", "--fn", "20nN", "--fn", "125nN",
                     "-o", str(out), "-q")
    assert rc == 0, err
    text = out.read_text(encoding="utf-8")
    assert "F_N = 20 nN" in text and "F_N = 125 nN" in text and text.count("<img ") == 7
    assert [p.name for p in tmp_path.iterdir()] == ["r.html"]


def test_test_subcommand_is_wired_to_powder_cli(capsys):
    from adhesio.cli import main
    with pytest.raises(SystemExit) as exc:
        main(["test", "--help"])
    assert exc.value.code == 0
    assert "shear" in capsys.readouterr().out
