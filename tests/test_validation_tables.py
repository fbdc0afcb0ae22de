"""validation/study_table.py: a study folder's statistics as the tables of docs/validation.md."""
from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FOLDER = ROOT / "validation" / "results" / "conv_n3000"


def _script(name: str):
    """A script of validation/ as a module."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "validation" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _module():
    return _script("study_table")


def _lines_in_doc(mod, args, page, starts, capsys, least=1) -> str:
    """Run a script on a committed folder of validation/results (``args[0]``); every line of its
    output that starts with one of ``starts`` must be in docs/``page`` (at least ``least``)."""
    assert mod.main([str(ROOT / "validation" / "results" / args[0])] + args[1:]) == 0
    out = capsys.readouterr().out
    doc = (ROOT / "docs" / page).read_text()
    rows = [line for line in out.splitlines() if line.startswith(starts)]
    assert len(rows) >= least
    for line in rows:
        assert line in doc, line
    return out


def test_the_table_shows_the_summary_of_the_committed_study(capsys):
    mod = _module()
    assert mod.main([str(FOLDER)]) == 0
    out = capsys.readouterr().out
    row = json.loads((FOLDER / "summary.json").read_text())["variants"]["coarse-cohesive"]["rows"][0]
    want = (f"| 5 | {row['n_valid']} of 5 | {row['sigma_1_mean'] / 1e3:.3g} ± "
            f"{row['sigma_1_std'] / 1e3:.2g} (±{row['sigma_1_ci95'] / 1e3:.2g}) | "
            f"{row['sigma_c_mean'] / 1e3:.3g} ± {row['sigma_c_std'] / 1e3:.2g}")
    assert want in out
    assert "5 of 5 realisations finished" in out
    assert "left out at 5 kPa, seed3: pre-shear point above its locus" in out
    # one row per realisation, with its R^2
    assert out.count("| seed") == 5 and "| 0.9503 |" in out


def test_a_folder_without_a_study_is_refused_in_one_line(tmp_path, capsys):
    assert _module().main([str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "has no summary.json" in err[0]


def _bond_module():
    return _script("bond_steady")


def _bond_folder(tmp, c_star=0.3, mu0=0.35, d=1e-3, F0=(0.0, 1e-3, 2e-3), jitter=0.01):
    """A study folder whose steady states lie on tau = mu0 sigma + c* F_0/d^2 exactly, with a
    seed-to-seed jitter of mu0 that averages out over the seeds."""
    levels = [1e3, 2e3, 3e3, 5e3, 8e3]
    seeds = [1, 2, 3]
    names = [f"F0-{k}" for k in range(len(F0))]
    names[0] = "F0-0"
    study = {"seeds": seeds, "variants": {n: {"law": {"pull_off_force": f}, "sample": {"d50": d}}
                                          for n, f in zip(names, F0)}}
    (tmp / "study.json").write_text(json.dumps(study))
    for n, f in zip(names, F0):
        for k, seed in enumerate(seeds):
            mu = mu0 + jitter * (k - 1)
            states = [{"sigma_pre_target": s, "sigma": s, "tau": mu * s + c_star * f / d ** 2,
                       "steady": True, "I_max": 9e-4} for s in levels]
            states.append({"sigma_pre_target": 12e3, "sigma": 12e3, "tau": 1.0, "steady": False,
                           "I_max": 9e-4})                       # not steady: not counted
            folder = tmp / "tasks" / f"{n}-seed{seed}"
            folder.mkdir(parents=True)
            (folder / "result.json").write_text(json.dumps({"steady": states}))
    return tmp


def test_bond_steady_recovers_a_mohr_coulomb_cohesion(tmp_path, capsys):
    """On states that follow tau = mu0 sigma + c with c = 0.3 F_0/d^2: the fitted line gives
    c d^2/F_0 = 0.3 and mu* = mu0 for both pull-off forces, the local cohesion is 0.3 at every
    level, the unsteady level is left out."""
    mod = _bond_module()
    folder = _bond_folder(tmp_path)
    data = mod.load(folder)
    assert all(len(st) == 5 for v in data.values() for st in v["seeds"].values())
    for name, pmin in (("F0-1", 2.0), ("F0-2", 1.0)):
        c = mod.cohesion(data[name], pmin)
        assert c["c"]["n"] == 3 and abs(c["c"]["mean"] - 0.3) < 1e-9
        assert abs(c["mu"]["mean"] - 0.35) < 1e-9 and c["c"]["std"] < 1e-9
        ref = mod.mu_by_level(data["F0-0"])
        for t, (P, m, e, n) in mod.local_cohesion(data[name], ref).items():
            assert abs(m - 0.3) < 1e-9 and n == 3 and P == t * 1e-6 / data[name]["F_0"]
    assert "(F0-2 has 1 level(s) at P* ≥ 3, too few for a line per realisation.)" in mod.tables(
        folder, 3.0)
    # P* >= 2 leaves F_0 = 2 mN the levels 5 and 8 kPa only: too few for a line per seed
    assert mod.cohesion(data["F0-2"], 2.0)["levels"] == [5e3, 8e3]
    assert mod.cohesion(data["F0-2"], 2.0)["c"]["n"] == 0
    assert mod.cohesion(data["F0-1"], 2.0)["levels"] == [2e3, 3e3, 5e3, 8e3]
    png = tmp_path / "c.png"
    assert mod.main([str(folder), "--pmin", "1", "--plot", str(png)]) == 0
    assert png.stat().st_size > 0
    out = capsys.readouterr().out
    assert "| F0-1 | 1, 2, 3, 5, 8 | 3 | 0.350 ± " in out and "| 0.300 ± " in out


def test_bond_steady_refuses_a_folder_without_a_study(tmp_path, capsys):
    assert _bond_module().main([str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "has no study.json" in err[0]


def test_bond_steady_tables_of_the_committed_study(capsys):
    """The figures docs/validation.md quotes come from the committed study folder."""
    out = _lines_in_doc(_bond_module(), ["bond_number_steady", "--pmin", "1"], "validation.md",
                        ("| F0-", "| 1 |", "| 4 |", "(F0-"), capsys)
    assert "P* = 1: 0.130 ± 0.018" in out and "| F0-1mN | 1, 2, 4 | 12 | 0.355 ± 0.02 | 0.131 ± 0.036 |" in out


def _mm_module():
    return _script("micro_macro")


def _mm_folder(tmp):
    """A campaign folder: variant "k" (kappa 0.2) with a hand-made flow-function fit, variant
    "hm" without adhesion (sigma_c = 0 ± 10 Pa)."""
    levels = [2e3, 5e3, 10e3, 20e3]
    study = {"variants": {"k": {"law": {"law": "tomas2007", "kappa": 0.2}},
                          "hm": {"law": {"law": "hertz-mindlin", "pull_off_force": 0.0}}}}
    (tmp / "study.json").write_text(json.dumps(study))

    def row(s, n, sc, ff_n):
        return {"sigma_pre": s, "n_valid": n, "sigma_c_mean": sc, "sigma_c_ci95": 10.0, "sigma_c_n": n,
                "sigma_1_mean": 3.0 * s,
                "ff_c_mean": 4.0 if ff_n else None, "ff_c_ci95": None, "ff_c_n": ff_n}

    fit = {"key": "sigma_1_tensor", "min_levels": 3, "fits": {"seed1": {}, "seed2": {}, "seed3": {}},
           "left_out": {"seed4": "2 valid loci, fewer than 3"},
           "a": {"mean": 0.2, "ci95": 0.25}, "b": {"mean": 500.0, "ci95": 120.0}}
    summary = {"variants": {
        "k": {"finished": 4, "tasks": 5, "rows": [row(s, 3, 1e3, 3) for s in levels],
              "steady_rows": [{"sigma_pre": s, "n_valid": 4, "porosity_mean": 0.45,
                               "porosity_ci95": 0.01, "porosity_n": 4} for s in levels],
              "flow_function": {"sigma_1_tensor": fit},
              "consolidation": {"min_levels": 3, "fits": {"seed1": {}, "seed2": {}},
                                "left_out": {"seed3": "2 valid loci, fewer than 3",
                                             "seed4": "2 valid loci, fewer than 3"},
                                "kappa": {"mean": 0.18, "ci95": 0.05},
                                "sigma_t0": {"mean": 1200.0, "ci95": 300.0}}},
        "hm": {"finished": 2, "tasks": 2, "rows": [row(s, 2, 0.0, 0) for s in levels],
               "steady_rows": [], "flow_function": {}}}}
    (tmp / "summary.json").write_text(json.dumps(summary))
    return tmp


def test_micro_macro_tables_and_figure(tmp_path, capsys):
    mod = _mm_module()
    _mm_folder(tmp_path)
    png = tmp_path / "a.png"
    assert mod.main([str(tmp_path), "--order", "hm,k", "--plot", str(png)]) == 0
    assert png.stat().st_size > 0
    out = capsys.readouterr().out
    assert "Not finished: k (4 of 5) realisations." in out
    assert "| k | 0.2 | 3 of 4 | 0.2 ± 0.25 | 0.5 ± 0.12 | seed4: 2 valid loci, fewer than 3 |" in out
    assert "| hm | – (no adhesion) | 0 of 2 | – | – | – |" in out       # no fit: a line of dashes
    assert ("| k | 0.2 | 2 of 4 | 0.18 ± 0.05 | 1.2 ± 0.3 | seed3: 2 valid loci, fewer than 3; "
            "seed4: 2 valid loci, fewer than 3 |") in out                # the loci's kappa
    assert out.count("| hm | – (no adhesion) | 0 of 2 | – | – | – |") == 2
    # ff_c without cohesion: sigma_c = 0 ± 10 Pa bounds it from below only, 6 kPa / 10 Pa
    assert "| hm | – (no adhesion) | 2 | > 6e+02 (2; 2 ∞) | > 1.5e+03 (2; 2 ∞) |" in out
    assert "| k | 0.2 | 4 | 4 (3) |" in out
    assert "| k | 0.2 | 0.450 ± 0.01 (4) |" in out                      # steady porosity
    assert out.index("| hm |") < out.index("| k |")                     # --order


def test_micro_macro_refuses_bad_input_in_one_line(tmp_path, capsys):
    mod = _mm_module()
    assert mod.main([str(tmp_path)]) == 2
    assert "has no study.json" in capsys.readouterr().err
    _mm_folder(tmp_path)
    assert mod.main([str(tmp_path), "--order", "k,nope"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--order names nope" in err[0]


def test_micro_macro_tables_of_the_committed_campaign(capsys):
    """The tables docs/micro-macro.md shows come from the committed campaign folder."""
    _lines_in_doc(_mm_module(), ["micro_macro", "--order", "hm,hm-adhesion,kappa0,kappa0.1,limestone,kappa0.4"],
                  "micro-macro.md", ("| hm", "| kappa", "| limestone", "Not finished"), capsys, least=24)


def test_validation_c_quotes_the_committed_fits():
    """The limestone slope and consolidation coefficient that docs/validation.md (c) quotes are
    those of the committed six-realisation summary."""
    v = json.loads((ROOT / "validation" / "results" / "limestone_ff_n1000" / "summary.json")
                   .read_text())["variants"]["limestone"]
    ff, cons = v["flow_function"]["sigma_1_tensor"], v["consolidation"]
    doc = (ROOT / "docs" / "validation.md").read_text()
    assert len(ff["fits"]) == 6 and len(cons["fits"]) == 6
    assert f"a = {ff['a']['mean']:.3g} ± {ff['a']['ci95']:.2g}" in doc
    assert (f"κ = {cons['kappa']['mean']:.3g} ± {cons['kappa']['ci95']:.2g} and σ_t0 = "
            f"{cons['sigma_t0']['mean'] / 1e3:.3g} ± {cons['sigma_t0']['ci95'] / 1e3:.2g} kPa") in doc


def test_the_sample_size_table_is_that_of_the_committed_folders():
    """Every row that validation/plot_convergence.py --table prints from the committed study
    folders (n >= 2000) is in docs/validation.md, "Sample size"."""
    rows = _script("plot_convergence").table_rows()
    doc = (ROOT / "docs" / "validation.md").read_text()
    assert len(rows) >= 3 and any(r.startswith("| 10000 |") for r in rows)
    for row in rows:
        assert row in doc, row


def _checkpoint(path, rows):
    """A checkpoint with only the contact list: rows of (live, branch, F_N, F_N,U)."""
    import h5py
    import numpy as np

    from adhesio.dem.laws.tomas2007 import Tomas2007Law as L

    hist = np.zeros((len(rows), L.nhist()))
    for k, (_, br, fn, fu) in enumerate(rows):
        hist[k, L.field("state").offset] = br
        hist[k, L.field("normal_force").offset] = fn
        hist[k, L.field("unload_force").offset] = fu
    path.parent.mkdir(parents=True, exist_ok=True)
    with h5py.File(path, "w") as f:
        f["contacts/live"] = np.array([r[0] for r in rows], np.uint8)
        f["contacts/hist"] = hist


def test_contact_consolidation_by_hand(tmp_path, capsys):
    """Level 0: touching forces 2 and 4 nN (mean 3), F_N,U 10 and 30 (mean 20); a dead row and
    an approaching one do not count.  Level 1: forces 6 and 10 (mean 8), F_N,U 40 and 60 (mean
    50).  At failure F_N,U is 18 and 45: slope (50 - 20)/(8 - 3) = 6 at the pre-shears, 5.4 at
    failure, kept 0.9 at both levels."""
    from adhesio.contact.tomas import history as H

    mod = _script("contact_consolidation")
    (tmp_path / "study.json").write_text(json.dumps({"seeds": [1], "variants": {
        "k": {"law": {"law": "tomas2007"}}, "h": {"law": {"law": "hertz-mindlin"}}}}))
    n = 1e-9
    for var in ("k", "h"):
        (tmp_path / "tasks" / f"{var}-seed1").mkdir(parents=True)
        (tmp_path / "tasks" / f"{var}-seed1" / "result.json").write_text("{}")
    cp = tmp_path / "tasks" / "k-seed1" / "test" / "checkpoints"
    # another law's history columns mean other things: its variant is skipped
    _checkpoint(tmp_path / "tasks" / "h-seed1" / "test" / "checkpoints" / "pre0.h5",
                [(1, H.UNLOAD, 5 * n, 5 * n)])
    _checkpoint(cp / "pre0.h5", [(1, H.UNLOAD, 2 * n, 10 * n), (1, H.RELOAD, 4 * n, 30 * n),
                                 (0, H.UNLOAD, 99 * n, 99 * n), (1, H.APPROACH, 0.0, 0.0)])
    _checkpoint(cp / "prep.h5", [(1, H.UNLOAD, 1 * n, 1 * n)])              # not a level
    _checkpoint(cp / "sh0_0.h5", [(1, H.UNLOAD, 1 * n, 18 * n)])
    _checkpoint(cp / "pre1.h5", [(1, H.PLASTIC, 6 * n, 40 * n), (1, H.UNLOAD, 10 * n, 60 * n)])
    _checkpoint(cp / "sh1_0.h5", [(1, H.UNLOAD, 1 * n, 45 * n)])
    data = mod.collect(tmp_path)
    assert list(data) == ["k"]
    levels, s = data["k"]["seed1"]
    assert [lv["fn_pre"] / n for lv in levels] == pytest.approx([3.0, 8.0])
    assert [lv["fu_pre"] / n for lv in levels] == pytest.approx([20.0, 50.0])
    assert levels[0]["contacts"] == 2
    assert s["slope_pre"] == pytest.approx(6.0) and s["slope_fail"] == pytest.approx(5.4)
    assert s["kept"] == pytest.approx(0.9)
    out_csv = tmp_path / "c.csv"
    assert mod.main([str(tmp_path), "--csv", str(out_csv)]) == 0
    first = capsys.readouterr().out
    assert "| k | seed1 | 3.0, 8.0 | 20.0, 50.0 | 18.0, 45.0 | 6.00 | 5.40 | 0.900 |" in first
    assert mod.main(["--from-csv", str(out_csv)]) == 0
    assert capsys.readouterr().out == first                    # the CSV holds the whole table
    assert mod.main([str(tmp_path / "nope")]) == 2
    assert "has no tasks/ folder" in capsys.readouterr().err
    assert mod.main([str(tmp_path), "--variants", "k,h"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "names h, whose law is not tomas2007" in err[0]


def test_contact_consolidation_of_the_committed_campaign(capsys):
    """The contact table of docs/micro-macro.md (one row per variant) comes from the committed
    CSV."""
    mod = _script("contact_consolidation")
    csv_file = ROOT / "validation" / "results" / "micro_macro" / "contact_consolidation.csv"
    assert mod.main(["--from-csv", str(csv_file)]) == 0
    out = capsys.readouterr().out
    doc = (ROOT / "docs" / "micro-macro.md").read_text()
    rows = [line for line in out.splitlines() if re.match(r"\| \S+ \| \d+ \| ", line)]
    assert len(rows) == 4
    for line in rows:
        assert line in doc, line


# --------------------------------------------------------------------------- hopper scripts
def _hopper_folder(tmp_path, rows) -> Path:
    """A hopper study folder with one task per (variant, seed, hopper summary) of ``rows``."""
    for variant, seed, h in rows:
        d = tmp_path / "tasks" / f"{variant}-seed{seed}"
        d.mkdir(parents=True)
        (d / "result.json").write_text(json.dumps({"id": d.name, "variant": variant, "seed": seed,
                                                   "hopper": h}))
    return tmp_path


def test_beverloo_recovers_the_constants_of_a_constructed_series(tmp_path, capsys):
    """Rates of Beverloo's law at C = 0.6, k = 1.4 (2 % scatter, three seeds per orifice): the
    fit's intervals hold both; a shallower fill with the same rate gives a ratio of about 1
    whose interval holds 1; the variant left out is not in the fit."""
    import numpy as np

    mod = _script("beverloo")
    rng = np.random.default_rng(4)
    d, rho = 1e-3, 1650.0
    rows = []
    for D in (4, 5, 6, 7, 8):
        for s in (1, 2, 3):
            W = 0.6 * rho * 9.81 ** 0.5 * ((D - 1.4) * d) ** 2.5 * (1 + 0.02 * rng.standard_normal())
            h = {"d_orifice": D * d, "d50": d, "W": W, "W_se": 0.01 * W, "valid": True,
                 "arched": False, "bulk_density_bed": rho, "bulk_density_outlet": 0.9 * rho,
                 "status": "measured"}
            rows.append((f"D{D}", s, h))
            if D == 6:
                rows.append(("D6-low", s, dict(h, W=W * (1 + 0.02 * rng.standard_normal()))))
    folder = _hopper_folder(tmp_path / "bev", rows)
    out = tmp_path / "b.json"
    assert mod.main([str(folder), "--exclude", "D6-low", "--head", "D6", "D6-low",
                     "--json", str(out), "--plot", str(tmp_path / "b.png")]) == 0
    res = json.loads(out.read_text())
    assert res["realisations"] == 15 and res["excluded"] == ["D6-low"]
    assert res["C_ci95"][0] < 0.6 < res["C_ci95"][1] and res["k_ci95"][0] < 1.4 < res["k_ci95"][1]
    (h,) = res["head"]
    assert h["n_deep"] == h["n_shallow"] == 3 and h["ratio_ci95"][0] < 1.0 < h["ratio_ci95"][1]
    assert abs(h["ratio"] - 1) < 0.05
    assert "agrees" in capsys.readouterr().out


def test_arching_fraction_and_the_critical_outlet(tmp_path, capsys):
    """Outlets 2-10 d: every realisation below 5 d arches, none above 6 d, 2 of 3 at 5 and 1 of
    3 at 6: the logistic fit's critical outlet lies between 5 and 6 d with an interval inside
    4-7 d; against a design's B_c of 4 mm the table gives D/B_c; the Wilson intervals are
    those of the hopper summary; all-arched data have no critical outlet inside the range."""
    from adhesio.powder.hopper import wilson

    mod = _script("arching")
    d = 1e-3
    pattern = {2: [1, 1, 1], 4: [1, 1, 1], 5: [1, 1, 0], 6: [1, 0, 0], 8: [0, 0, 0], 10: [0, 0, 0]}
    rows = [(f"D{D}", s + 1, {"d_orifice": D * d, "d50": d, "arched": bool(a),
                              "status": "arched" if a else "emptied", "discharged_mass": 1e-3,
                              "stopped_at": 0.1, "flags": []})
            for D, arch in pattern.items() for s, a in enumerate(arch)]
    folder = _hopper_folder(tmp_path / "h", rows)
    design = tmp_path / "design.json"
    design.write_text(json.dumps({"designs": [{"variant": "tomas", "B_c": 4e-3, "theta": 15.0,
                                               "phi_x": 16.7, "ff": 1.5, "sigma_1_crit": 30.0,
                                               "sigma_c_crit": 20.0, "extrapolated": False,
                                               "interval": {"B_c": [2e-3, 4e-3, 7e-3]}},
                                              {"variant": "jkr", "B_c": 1e-3}]}))
    res = mod.analyse("tomas", design, folder)
    m = res["measured"]
    assert 5 * d < m["D50"] < 6 * d and 4 * d <= m["lo"] < m["D50"] < m["hi"] <= 7 * d
    by = {r["D_over_d50"]: r for r in res["outlets"]}
    assert by[5.0]["n_arched"] == 2 and by[5.0]["D_over_B_c"] == 1.25
    assert (by[5.0]["lo95"], by[5.0]["hi95"]) == wilson(2, 3)
    assert res["design"]["B_c_lo95"] == 2e-3 and res["design"]["B_c_hi95"] == 7e-3
    assert mod.main(["--law", "tomas", str(design), str(folder), "--plot", str(tmp_path / "a.png"),
                     "--csv", str(tmp_path / "a.csv")]) == 0
    assert "measured critical outlet D_50 = 5." in capsys.readouterr().out
    with pytest.raises(SystemExit, match="NAME"):
        mod.analyse("zzz", design, folder)
    every = mod.logistic_critical([2e-3, 4e-3], [True, True], d)
    assert every["D50"] != every["D50"] and "above" in every["note"]


# --------------------------------------------------------------------------- drum script
def _drum_folder(tmp, rows, D=0.2):
    """A drum study folder: one task per (variant, seed, froude, bond, angle, centre, ci, valid),
    with a profiles.csv of a straight interface at the centre angle."""
    import math

    import numpy as np

    (tmp / "tasks").mkdir(parents=True)
    (tmp / "study.json").write_text("{}")
    c = np.linspace(-0.45 * D, 0.45 * D, 19)
    for variant, seed, fr, bo, angle, centre, ci, valid in rows:
        d = tmp / "tasks" / f"{variant}-seed{seed}"
        d.mkdir()
        s = {"froude": fr, "bond": bo, "angle": angle, "angle_std": 2.0, "angle_centre": centre,
             "cohesive_index": ci, "wall_speed_ratio": 0.97, "fill": 0.5, "regime": "rolling",
             "valid": valid, "flags": [] if valid else ["the bed slips on the wall"]}
        (d / "result.json").write_text(json.dumps({"variant": variant, "seed": seed, "drum": s}))
        (d / "test_results.json").write_text(json.dumps({"drum": {"diameter": D, "depth": 0.03},
                                                         "spec": {"d50": 0.01}}))
        h = -math.tan(math.radians(centre)) * c
        P = np.tile(h, (6, 1))
        head = "snapshot," + ",".join(f"x={v:.6g}" for v in c)
        body = "\n".join(f"{k}," + ",".join(repr(float(v)) for v in p) for k, p in enumerate(P))
        (d / "profiles.csv").write_text(head + "\n" + body + "\n")
    return tmp


def test_drum_checks_of_constructed_studies(tmp_path, capsys):
    """A rate series whose angles scatter about 33 deg without a trend: independent of Fr; a
    Bond series whose angles rise by 3 deg per unit Bo (0.5 deg of scatter, three seeds): every
    step rises; an invalid realisation is counted, never averaged, and a Bond number with one
    valid realisation is left out of the verdicts; a flat series is not above the cohesionless,
    and one whose rise stops at Bo = 2 is above it without growing over the range."""
    import numpy as np

    mod = _script("drum")
    rng = np.random.default_rng(3)
    fr_rows = [(f"Fr{fr:g}", s, fr, 0.0, 33 + rng.normal(0, 0.5), 33 + rng.normal(0, 0.5), 0.02, True)
               for fr in (0.002, 0.004, 0.008) for s in (1, 2, 3)]
    bo_rows = [(f"Bo{bo}", s, 0.004, float(bo), 33 + 3 * bo + rng.normal(0, 0.5),
                33 + 3 * bo + rng.normal(0, 0.5), 0.02 + 0.005 * bo + rng.normal(0, 0.001), True)
               for bo in (0, 1, 2, 4) for s in (1, 2, 3)]
    bo_rows.append(("Bo4", 4, 0.004, 4.0, 80.0, 80.0, 0.5, False))        # invalid: not averaged
    bo_rows += [("Bo8", 1, 0.004, 8.0, 20.0, 20.0, 0.5, True),            # one valid: no interval
                ("Bo8", 2, 0.004, 8.0, 20.0, 20.0, 0.5, False)]
    ff = _drum_folder(tmp_path / "fr", fr_rows)
    bb = _drum_folder(tmp_path / "bo", bo_rows)
    out = tmp_path / "d.json"
    assert mod.main(["--froude", str(ff), "--bond", str(bb), "--json", str(out), "--csv", str(tmp_path / "d.csv"),
                     "--plot", str(tmp_path / "d.png")]) == 0
    res = json.loads(out.read_text())
    for k in ("angle", "angle_centre"):
        assert res["froude"]["trend"][k]["independent"] is True
        t = res["bond"]["trend"][k]
        assert t["grows"] is True and t["above_cohesionless"] is True and t["too_few"] == {"8": 1}
        assert [s["verdict"] for s in res["bond"]["steps"][k]] == ["rises"] * 3
        assert t["n"] == 13                # the least-squares slope: every valid realisation
    assert res["bond"]["trend"]["cohesive_index"]["grows"] is True
    b4 = [v for v in res["bond"]["variants"] if v["bond"] == 4.0][0]
    assert b4["n"] == 4 and b4["n_valid"] == 3 and b4["angle"] < 50 and "seed4" in b4["flags"][0]
    d = res["bond"]["difference_from_bo0"]["angle_centre"]["4"]
    assert d["ci95"][0] < 12.0 < d["ci95"][1] and d["verdict"] == "rises"
    text = capsys.readouterr().out
    assert "independent of Fr" in text and "grows over the whole range" in text and "invalid seed4" in text
    assert "Bo 8 (1 valid)" in text
    assert (tmp_path / "d.png").stat().st_size > 10_000
    # a flat Bond series: no growth is claimed
    flat = [(v, s, fr, bo, 33 + rng.normal(0, 0.5), 33 + rng.normal(0, 0.5), 0.02, True)
            for (v, s, fr, bo, *_ ) in bo_rows[:12]]
    res2 = mod.bond_check(mod.load(_drum_folder(tmp_path / "flat", flat)))
    assert res2["trend"]["angle_centre"]["grows"] is False
    assert res2["trend"]["angle_centre"]["above_cohesionless"] is False
    # a rise that stops: above the cohesionless everywhere, not growing over the range
    stop = [(v, s, fr, bo, a, 33 + 8 * min(bo, 2) / 2 + rng.normal(0, 0.5), 0.02, True)
            for (v, s, fr, bo, a, *_ ) in bo_rows[:12]]
    t = mod.bond_check(mod.load(_drum_folder(tmp_path / "stop", stop)))
    assert t["trend"]["angle_centre"]["above_cohesionless"] is True and t["trend"]["angle_centre"]["grows"] is False
    assert [s["verdict"] for s in t["steps"]["angle_centre"]][-1] == "level"
    with pytest.raises(SystemExit, match="not a study folder"):
        mod.load(tmp_path)


def test_drum_checks_of_the_committed_studies(capsys):
    """The tables of docs/validation.md's drum section are those of the committed studies."""
    mod = _script("drum")
    assert mod.main([]) == 0
    text = capsys.readouterr().out
    doc = (ROOT / "docs" / "validation.md").read_text()
    for line in text.splitlines():
        if line.startswith("  angle") or line.startswith("  cohesive_index"):
            assert line.strip() in doc, line
