"""A real (tiny) DEM shear study on a two-worker LocalCluster; a rerun runs nothing again."""
import csv
import json

import pytest

from adhesio.study import cli
from adhesio.study import tasks as T
from helpers import GLASS, TINY_DEM


def test_tiny_dem_study_on_a_local_cluster(tmp_path, capsys):
    (tmp_path / "glass.toml").write_text(GLASS)
    study = tmp_path / "tiny.toml"
    study.write_text(TINY_DEM)
    out = tmp_path / "out"
    assert cli.main([str(study), "--out", str(out), "--workers", "2"]) == 0
    cap = capsys.readouterr()
    assert "2 task(s) run, 0 finished before, 0 failed" in cap.out
    assert "tiny: 2/2 tasks" in cap.err                 # the study's bar reached the end
    for seed in (1, 2):
        r = T.read_result(out, f"glass-seed{seed}")
        assert r["seed"] == seed and r["attempts"] == 1 and len(r["loci"]) == 1
        (locus,) = r["loci"]
        assert len(locus["points"]) == 3 and "valid" in locus and locus["sigma_pre_target"] == 5e3
        # each task ran the shear test in its own folder, with its checkpoints
        assert (out / "tasks" / f"glass-seed{seed}" / "test" / "checkpoints" / "pre0.h5").exists()
        assert r["max_rss_mb"] > 0
    assert not list((out / "tasks").glob("*.run-*"))
    rows = json.loads((out / "summary.json").read_text())["variants"]["glass"]["rows"]
    (row,) = rows
    assert row["runs"] == ["seed1", "seed2"] and row["n_valid"] + row["n_excluded"] == 2
    lines = list(csv.DictReader(open(out / "realisations.csv")))
    assert [x["realisation"] for x in lines] == ["seed1", "seed2"]
    assert json.loads((out / "study.json").read_text())["variants"]["glass"]["law"]["law"] == "hertz-mindlin"
    before = {p: p.stat().st_mtime_ns for p in (out / "tasks").rglob("*") if p.is_file()}
    # the rerun: everything finished, no cluster, no task touched, the same statistics
    assert cli.main([str(study), "--out", str(out), "--workers", "2"]) == 0
    assert "0 task(s) run, 2 finished before" in capsys.readouterr().out
    assert {p: p.stat().st_mtime_ns for p in (out / "tasks").rglob("*") if p.is_file()} == before
    assert json.loads((out / "summary.json").read_text())["variants"]["glass"]["rows"] == rows
    # the steady states are summarised beside the loci: tau/sigma over the steady pre-shears
    (srow,) = json.loads((out / "summary.json").read_text())["variants"]["glass"]["steady_rows"]
    pres = [T.read_result(out, f"glass-seed{s}")["steady"][0] for s in (1, 2)]
    from adhesio.powder.ensemble import steady_exclusion_reasons
    counted = [p for p in pres if not steady_exclusion_reasons(p)]   # I = 2e-2: excluded here
    assert srow["n_valid"] == len(counted) and srow["n_valid"] + srow["n_excluded"] == 2
    assert srow["excluded"] == {f"seed{k}": steady_exclusion_reasons(p)
                                for k, p in zip((1, 2), pres) if steady_exclusion_reasons(p)}
    if counted:
        assert srow["mu_mean"] == pytest.approx(sum(p["tau"] / p["sigma"] for p in counted) / len(counted))
    else:                                   # nothing counted: no mean, never a number from nothing
        assert srow["mu_mean"] is None and srow["mu_n"] == 0
    (line,) = list(csv.DictReader(open(out / "steady.csv")))
    assert line["variant"] == "glass" and float(line["sigma_pre"]) == 5e3


def test_a_study_without_shear_points_gives_the_steady_states_alone(tmp_path, capsys):
    """fractions = []: each level's pre-shear only, no shear points, no loci; the study
    reports the steady states (tau, sigma, tau/sigma, porosity) per level with their spread."""
    (tmp_path / "glass.toml").write_text(GLASS)
    study = tmp_path / "flow.toml"
    study.write_text(TINY_DEM.replace('sigma_pre = ["5kPa"]', 'sigma_pre = ["5kPa", "10kPa"]')
                     .replace("fractions = [0.3, 0.5, 0.7]", "fractions = []")
                     .replace("seeds = [1, 2]", "seeds = [1]"))
    out = tmp_path / "out"
    assert cli.main([str(study), "--out", str(out), "--workers", "1", "--no-plots"]) == 0
    text = capsys.readouterr().out
    r = T.read_result(out, "glass-seed1")
    assert r["loci"] == [] and set(r["stages"]) == {"prep", "pre0", "pre1"}
    assert [s["sigma_pre_target"] for s in r["steady"]] == [5e3, 10e3]
    for s in r["steady"]:
        assert s["mu"] == pytest.approx(s["tau"] / s["sigma"]) and 0 < s["porosity"] < 1
    v = json.loads((out / "summary.json").read_text())["variants"]["glass"]
    assert v["rows"] == [] and [x["sigma_pre"] for x in v["steady_rows"]] == [5e3, 10e3]
    assert "(steady states, mean ± 95 % CI)" in text and "10kPa" in text
