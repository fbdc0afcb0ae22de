"""adhesio test shear | compression: bad input is one line and exit 2; a small run writes its folder."""
import json
import math

import pytest

from adhesio.powder.cli import main


@pytest.mark.parametrize("argv, word", [
    (["shear", "--sigma-pre", "2,5"], "--sigma-pre"),            # no unit
    (["shear", "--sigma-pre", "2kN"], "--sigma-pre"),            # not a stress
    (["shear", "--sigma-pre", "-2kPa"], "--sigma-pre"),
    (["shear", "--fractions", "0.5"], "fractions"),              # one point is no locus
    (["shear", "--fractions", "0.3,1.2"], "--fractions"),
    (["shear", "--n", "5"], "--n"),
    (["shear", "--inertial-number", "0.5"], "--inertial-number"),
    (["shear", "--material", "chalk"], "material"),
    (["shear", "--set", "kappa_p=2"], "kappa_p"),
    (["compression", "--path", "1kPa"], "path"),
    (["compression", "--density", "heavy"], "--density"),
    (["shear", "--model", "hertz-mindlin", "--adhesion-work", "sticky"], "--adhesion-work"),
    (["shear", "--model", "hertz-mindlin", "--adhesion-work", "-1J/m^2"], "--adhesion-work"),
    (["shear", "--adhesion-work", "auto"], "--adhesion-work"),   # the Tomas law has its own
    (["shear", "--threads", "0"], "--threads"),
    (["shear", "--seeds", "1,x"], "--seeds"),
    (["shear", "--seeds", "2,2"], "--seeds"),
    (["shear", "--seeds", "-1"], "--seeds"),
    (["shear", "--cell", "walls"], "--cell"),
    (["shear", "--cell", "periodic", "--n", "120"], "periodic cell"),   # too few for its period
    (["bogus"], "invalid choice"),
])
def test_bad_input_is_one_line_exit_2(argv, word, capsys, tmp_path):
    rc = main(argv + ["--out", str(tmp_path / "o")] if argv[0] != "bogus" else argv)
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and word in err


def test_refuses_to_overwrite_without_resume(tmp_path, capsys):
    (tmp_path / "x").write_text("old")
    assert main(["shear", "--out", str(tmp_path), "--n", "100"]) == 2
    assert "--resume" in capsys.readouterr().err


@pytest.mark.numerics
def test_compression_run_writes_table_plot_and_resumes(tmp_path, capsys):
    out = tmp_path / "c"
    argv = ["compression", "--model", "hertz-mindlin", "--set", "d=1mm", "--set", "E=1GPa",
            "--n", "120", "--path", "2kPa,5kPa,2kPa", "--inertial-number", "1e-2",
            "--threads", "1", "--no-vtk", "--quiet", "--out", str(out)]
    assert main(argv) == 0
    res = json.loads((out / "results.json").read_text())
    assert [r["sigma_target"] for r in res["steps"]] == [2e3, 5e3, 2e3]
    for r in res["steps"]:
        # the servo holds the boundary stress (averaged over the hold) at the target; the
        # contact stress of the hold (the mean of its snapshots) agrees within 5 % or two
        # standard deviations of its snapshots, whichever is wider: a sample of 120 particles
        # rings, and where its last bits differ (another CPU) it rings differently
        assert r["converged"]
        assert r["sigma"] == pytest.approx(r["sigma_target"], rel=0.05)
        assert 0 < r["szz_sd"] < 0.5 * r["sigma_target"]
        assert abs(r["szz"] - r["sigma_target"]) <= max(0.05 * r["sigma_target"], 2 * r["szz_sd"])
    s = res["steps"]
    assert s[1]["strain_axial"] > s[0]["strain_axial"]      # loading compresses
    assert s[2]["unloading"] and s[2]["porosity"] < s[0]["porosity"] + 1e-3  # irreversible
    assert 0.2 < s[1]["K0"] < 1.0
    assert (out / "compression.png").stat().st_size > 1000
    steps = [r["steps_total"] for r in s]
    # a finished run resumed repeats nothing
    assert main(argv + ["--resume"]) == 0
    again = json.loads((out / "results.json").read_text())
    assert [r["steps_total"] for r in again["steps"]] == steps


def test_adhesion_work_auto_matches_the_materials_pull_off_force():
    from adhesio.material import preset
    from adhesio.powder.cli import _adhesion_work
    import math
    m = preset("limestone")
    w = _adhesion_work("auto", m)
    assert 2 * math.pi * w * m.r12 == pytest.approx(m.F_H0, rel=1e-12)
    assert _adhesion_work("0.35J/m^2", m) == pytest.approx(0.35)
    assert _adhesion_work("350 mJ/m^2", m) == pytest.approx(0.35)


def test_seed_ensemble_runs_each_seed_and_writes_the_spread(tmp_path, capsys):
    # two 150-particle samples (seeds 1 and 2) of the cohesionless Hertz-Mindlin twin
    out = tmp_path / "ens"
    argv = ["shear", "--seeds", "1,2", "--n", "150", "--model", "hertz-mindlin", "--sigma-pre",
            "5kPa,10kPa", "--fractions", "0.3,0.5,0.7", "--inertial-number", "1e-2", "--no-vtk",
            "--quiet", "--threads", "1", "--out", str(out)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "ensemble of 2 seeds" in text
    for k in (1, 2):
        assert (out / f"seed{k}" / "results.json").exists()
    for f in ("ensemble.csv", "ensemble.json", "flow_function_ensemble.png"):
        assert (out / f).stat().st_size > 0
    rows = json.loads((out / "ensemble.json").read_text())["rows"]
    assert [r["sigma_pre"] for r in rows] == [5e3, 10e3]
    seeds = [json.loads((out / f"seed{k}" / "results.json").read_text())["loci"] for k in (1, 2)]
    for r, a, b in zip(rows, *seeds):
        assert r["runs"] == ["seed1", "seed2"]
        # the two samples differ (their fitted loci), and the ensemble is the mean and spread
        # of the valid constructions only; the others are counted with their reasons
        assert a["points"] != b["points"]
        ok = [d for d in (a, b) if d["valid"] and d["steady"]]
        assert r["n_valid"] == len(ok) and r["n_excluded"] == 2 - len(ok)
        assert sorted(r["excluded"]) == [lab for lab, d in (("seed1", a), ("seed2", b)) if d not in ok]
        if ok:
            assert r["sigma_1_mean"] == pytest.approx(sum(d["sigma_1"] for d in ok) / len(ok), rel=1e-12)
            assert r["sigma_1_min"] == min(d["sigma_1"] for d in ok)
        if len(ok) == 2:
            assert r["sigma_1_std"] == pytest.approx(abs(a["sigma_1"] - b["sigma_1"]) / 2 ** 0.5, rel=1e-12)
    # a second call resumes: every seed is complete, nothing runs again, the same ensemble
    assert main(argv + ["--resume"]) == 0
    assert json.loads((out / "ensemble.json").read_text())["rows"] == rows
    # and `adhesio test compare --ensemble` gives the same rows from the folders
    csv_path = tmp_path / "cmp.csv"
    assert main(["compare", str(out / "seed1"), str(out / "seed2"), "--labels", "seed1,seed2",
                 "--out", str(tmp_path / "ff.png"), "--ensemble", str(csv_path)]) == 0
    assert json.loads(csv_path.with_suffix(".json").read_text())["rows"] == rows
    assert "nan" not in csv_path.read_text().lower()


def test_fractions_none_runs_the_steady_states_alone(tmp_path, capsys):
    """--fractions none: each level's pre-shear only (no shear stages, no loci); the table is
    the steady states', per seed and over the seeds (ensemble_steady.csv)."""
    import csv

    out = tmp_path / "flow"
    argv = ["shear", "--seeds", "1,2", "--n", "120", "--model", "hertz-mindlin", "--sigma-pre",
            "5kPa,10kPa", "--fractions", "none", "--inertial-number", "1e-2", "--no-vtk",
            "--quiet", "--threads", "1", "--out", str(out)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "steady states of 2 seeds" in text and "(steady states, mean ± std)" in text
    from adhesio.powder.ensemble import steady_exclusion_reasons
    from adhesio.powder.shear import steady_states

    firsts = []
    for k in (1, 2):
        res = json.loads((out / f"seed{k}" / "results.json").read_text())
        assert set(res["stages"]) == {"prep", "pre0", "pre1"} and res["loci"] == []
        firsts.append(steady_states(res)[0])
    counted = [s for s in firsts if not steady_exclusion_reasons(s)]
    rows = list(csv.DictReader(open(out / "ensemble_steady.csv")))
    assert [float(r["sigma_pre"]) for r in rows] == [5e3, 10e3]
    assert rows[0]["runs"] == "seed1 seed2" and int(rows[0]["n_valid"]) == len(counted)
    assert counted, "the test needs a counted state"
    assert float(rows[0]["mu_mean"]) == pytest.approx(
        sum(s["tau"] / s["sigma"] for s in counted) / len(counted), rel=1e-12)


def test_a_run_of_several_levels_prints_its_flow_function_and_consolidation_lines():
    """Three valid loci on sigma_c = 0.2 sigma_1 + 300 Pa and sigma_t = 0.25 sigma_pre + 900 Pa
    (phi_i = 30 deg); with two valid loci there is no line, and the reason is printed."""
    from adhesio.powder import cli as P

    t30 = math.tan(math.radians(30.0))

    def locus(s, valid=True):
        return {"sigma_pre_target": s, "sigma_pre": s, "valid": valid, "steady": True,
                "I_max": 9e-4, "reasons": [] if valid else ["poor fit"], "phi_i": 30.0,
                "sigma_1_tensor": 1.5 * s, "sigma_c": 0.2 * 1.5 * s + 300.0,
                "tau_c": (0.25 * s + 900.0) * t30}

    lines = P._fit_lines([locus(s) for s in (2e3, 5e3, 10e3)])
    assert lines[0].endswith("(sigma_1 of the stress tensor, 3 valid loci): a = 0.2, b = 0.3 kPa")
    assert lines[1].endswith("kappa = 0.25, sigma_t0 = 0.9 kPa") and "no interval" in lines[2]
    lines = P._fit_lines([locus(2e3), locus(5e3), locus(10e3, valid=False)])
    assert lines == ["no flow-function line: 2 valid loci, fewer than 3"]
    assert P._fit_lines([locus(2e3)]) == []
