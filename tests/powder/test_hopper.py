"""The hopper discharge test: a small flat-bottomed silo of soft, cohesionless spheres
(1 mm, E = 1 MPa: a large step) filled, settled and discharged; the steady rate W with its
error, the mass balance, arching through a small orifice, an exact resume, the refusals of
``adhesio test hopper`` and the study kind on a LocalCluster."""
import csv
import json
import math
import signal
from pathlib import Path

import numpy as np
import pytest

from adhesio.powder import cli as P
from adhesio.powder.hopper import (HopperProtocol, HopperSample, HopperTest, beverloo,
                                   steady_rate, summarise, wilson)
from adhesio.errors import ParameterError
from adhesio.powder.models import build_model

GLASS = Path(__file__).resolve().parents[2] / "examples" / "studies" / "glass.toml"
#: about 150 particles, a silo of 7 d, an orifice of 4 d: a few thousand steps of 17 us
SPEC = dict(n=150, d_silo=7e-3, seed=1)
PROTO = HopperProtocol(max_time=2.0, max_fill_time=1.0, stop_time=0.2)


def _law():
    return build_model(str(GLASS), ["E=1MPa"], "hertz-mindlin")


def _run(out, d_orifice, stop=None, resume=False, n=150, vtk=False):
    law, d50, info = _law()
    spec = HopperSample(**dict(SPEC, n=n), d50=d50, d_orifice=d_orifice)
    test = HopperTest(law, spec, PROTO, out, model=info, vtk=vtk, stop=stop)
    return test, test.run(resume=resume)


@pytest.fixture(scope="module")
def flow(tmp_path_factory):
    out = tmp_path_factory.mktemp("flow")
    test, res = _run(out, 4e-3)
    return out, test, res


def test_the_silo_discharges_at_a_steady_rate_with_its_error(flow):
    out, test, res = flow
    d = res["stages"]["discharge"]
    assert res["stages"]["fill"]["settled"] and res["stages"]["fill"]["inserted"] == 150
    assert d["status"] == "emptied" and not d["arched"]
    assert math.isfinite(d["W"]) and d["W"] > 0
    assert math.isfinite(d["W_se"]) and 0 < d["W_se"] < 0.2 * d["W"]
    assert d["fit_points"] >= 5 and d["valid"]
    # the rate is the slope of m(t) over the middle of the discharge
    rows = list(csv.DictReader(open(out / "mass_flow.csv")))
    t = np.array([float(r["time"]) for r in rows])
    m = np.array([float(r["mass"]) for r in rows])
    assert np.all(np.diff(m) >= 0) and m[-1] == pytest.approx(d["discharged_mass"])
    sel = (m >= 0.2 * m[-1]) & (m <= 0.8 * m[-1])
    assert d["W"] == pytest.approx(np.polyfit(t[sel], m[sel], 1)[0], rel=1e-9)
    # bulk densities: the settled bed a granular packing of rho = 2700 (the sample's default
    # density); the flowing material over the orifice dilated below it
    bed = res["stages"]["fill"]["bulk_density_bed"]
    assert 0.45 * 2700 < bed < 0.65 * 2700
    assert 0 < d["bulk_density_outlet"] < bed
    # the order of magnitude of Beverloo's law (k = 1.5, C = 0.58) at this small D/d
    wb = beverloo(4e-3, 1e-3, res["stages"]["fill"]["bulk_density_bed"])
    assert 0.3 * wb < d["W"] < 3 * wb


def test_mass_is_conserved(flow):
    _, test, res = flow
    d = res["stages"]["discharge"]
    assert d["inserted_mass"] == pytest.approx(d["discharged_mass"] + d["remaining_mass"], rel=1e-12)
    assert abs(d["mass_balance_error"]) < 1e-12
    assert d["discharged_count"] + d["remaining_count"] == 150


def test_a_discharge_can_end_after_a_fraction_of_the_mass(flow, tmp_path):
    """max_discharged = 0.4: the same silo (the same trajectory, bit for bit, to that point)
    ends, valid, once 40 % of the poured mass has left; W is the slope over the middle of that
    part of m(t), within the whole discharge's rate (the head fell by less)."""
    import dataclasses

    _, _, full = flow
    law, d50, info = _law()
    spec = HopperSample(**SPEC, d50=d50, d_orifice=4e-3)
    proto = dataclasses.replace(PROTO, max_discharged=0.4)
    res = HopperTest(law, spec, proto, tmp_path, model=info, vtk=False).run()
    d, f = res["stages"]["discharge"], full["stages"]["discharge"]
    assert d["status"] == "measured" and d["valid"] and not d["flags"] and d["stopped_at"] is None
    # it stops at the first decision (every 10 ms, some 2 % of this small silo's mass) past 0.4
    assert 0.4 <= d["discharged_mass"] / d["inserted_mass"] < 0.45
    assert d["steps"] < f["steps"]
    rows = list(csv.DictReader(open(tmp_path / "mass_flow.csv")))
    ref = list(csv.DictReader(open(flow[0] / "mass_flow.csv")))[:len(rows)]
    assert [r["mass"] for r in rows] == [r["mass"] for r in ref]
    assert 0.5 * f["W"] < d["W"] < 2.0 * f["W"]


def test_a_folder_written_before_the_wall_options_resumes(flow, tmp_path):
    """A results folder whose sample has no wall_friction or wall_adhesion (written before
    they existed) is the same test as one with their defaults: it resumes, running nothing;
    with another wall friction it is refused."""
    import shutil

    out, _, res = flow
    old = tmp_path / "old"
    shutil.copytree(out, old)
    rec = json.loads((old / "results.json").read_text())
    del rec["spec"]["wall_friction"], rec["spec"]["wall_adhesion"]
    (old / "results.json").write_text(json.dumps(rec))
    _, again = _run(old, 4e-3, resume=True)
    assert again["stages"]["discharge"]["steps"] == res["stages"]["discharge"]["steps"]
    law, d50, info = _law()
    spec = HopperSample(**SPEC, d50=d50, d_orifice=4e-3, wall_friction=0.1)
    with pytest.raises(ParameterError, match="--resume"):
        HopperTest(law, spec, PROTO, old, model=info, vtk=False).run(resume=True)


def test_what_is_held_over_the_orifice_is_the_column_above_it(flow):
    """The stop rule's test: centres in the column of radius D/2 above the orifice at any
    height (an arch in a narrow cone spans it above the region of height D, which had called
    such a run emptied); the dead zones of an emptied flat silo lie outside it."""
    _, test, res = flow
    st = test.sim.state
    assert res["stages"]["discharge"]["status"] == "emptied" and st.n > 0
    assert test._held_over_orifice() == 0
    saved = st.x[0].copy()
    try:
        D = test.vessel.D
        st.x[0] = (0.2 * D, -0.1 * D, 3.0 * D)       # over the hole, above the density region
        assert test._held_over_orifice() == 1 and test._over_orifice()[0] == 0
        st.x[0] = (0.6 * D, 0.0, 0.5 * D)            # beside it
        assert test._held_over_orifice() == 0
    finally:
        st.x[0] = saved


def test_a_small_orifice_arches(tmp_path):
    _, res = _run(tmp_path, 1.6e-3, vtk=True)
    d = res["stages"]["discharge"]
    assert d["status"] == "arched" and d["arched"] and not d["valid"]
    assert d["stopped_at"] is not None and d["stopped_at"] < PROTO.max_time
    assert d["remaining_count"] > 100 and any("arched" in f for f in d["flags"])
    # the VTK output: the particles after the fill and at the end, each wall once
    vtk = tmp_path / "vtk"
    assert sorted(p.name for p in vtk.iterdir()) == ["discharge.vtu", "fill.vtu", "wall_plate.vtu",
                                                    "wall_tube.vtu"]
    # the rendered cut-open view reads them back: every particle left, half behind the axis
    import importlib.util

    path = Path(__file__).resolve().parents[2] / "validation" / "render_hopper.py"
    spec = importlib.util.spec_from_file_location("render_hopper", path)
    rh = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(rh)
    x, r, walls = rh.load(tmp_path, "discharge")
    assert len(r) == d["remaining_count"] and np.all(r > 0) and len(walls) == 2
    assert 0.25 < float(np.mean(x[:, 1] >= 0)) < 0.75
    assert rh.main([str(tmp_path), "--out", str(tmp_path / "arch.png")]) == 0
    assert (tmp_path / "arch.png").stat().st_size > 10_000
    with pytest.raises(SystemExit, match="--stage"):
        rh.load(tmp_path, "zzz")


def test_resume_is_exact(flow, tmp_path):
    from adhesio.dem.operations import StopRequested

    out_ref, _, ref = flow
    calls = {"n": 0}

    def stop():
        calls["n"] += 1
        if calls["n"] == 30:                         # in the discharge
            raise StopRequested(signal.SIGINT)

    with pytest.raises(StopRequested) as exc:
        _run(tmp_path, 4e-3, stop=stop)
    assert exc.value.stage == "discharge" and Path(exc.value.checkpoint).exists()
    _, res = _run(tmp_path, 4e-3, resume=True)
    assert (tmp_path / "mass_flow.csv").read_text() == (out_ref / "mass_flow.csv").read_text()
    for k in ("W", "W_se", "discharged_mass", "remaining_mass", "bulk_density_outlet", "steps"):
        assert res["stages"]["discharge"][k] == ref["stages"]["discharge"][k]
    # a finished folder resumes to its results without running
    before = (tmp_path / "results.json").read_text()
    _, again = _run(tmp_path, 4e-3, resume=True)
    assert json.loads(before)["stages"] == json.loads((tmp_path / "results.json").read_text())["stages"]
    assert again["stages"]["discharge"]["steps"] == res["stages"]["discharge"]["steps"]


@pytest.mark.parametrize("argv, option", [
    (["--orifice", "5"], "--orifice"),                 # a bare number has no unit
    (["--orifice", "-2mm"], "--orifice"),
    (["--n", "5"], "--n"),
    (["--theta", "95"], "--theta"),
    (["--n", "100", "--fill-height", "5mm"], "--fill-height"),
    (["--orifice", "20mm", "--silo-diameter", "10mm"], "--orifice"),
    (["--mesh", "no.stl", "--unit", "mm"], "--mesh"),
    (["--mesh", "no.stl"], "--unit"),
    (["--max-time", "5"], "--max-time"),
    (["--sigma-ln", "0.9"], "--sigma-ln"),
    (["--wall-friction", "-0.5"], "--wall-friction"),
    (["--wall-adhesion", "half"], "--wall-adhesion"),
    (["--max-discharged", "0"], "--max-discharged"),
    (["--max-discharged", "1.5"], "--max-discharged"),
    (["--silo-diameter", "1um"], "--silo-diameter"),    # narrower than the default orifice
])
def test_bad_options_are_refused_in_one_line(argv, option, tmp_path, capsys):
    out = tmp_path / "o"
    assert P.main(["hopper", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and option in err[0] and "Traceback" not in err[0]
    assert not out.exists()


@pytest.mark.parametrize("theta", [1.0, 10.0, 30.0])
def test_a_bed_within_the_cone_is_poured_from_above_the_cone(theta):
    """Twenty particles in a steep cone fill only its tip: the pour (a cylinder of the silo's
    radius) starts above the cone's top, where the vessel is that wide, and the silo's
    cylindrical part stands on it (before: a negative height refused as "height", or a pour
    region through the cone's walls)."""
    from adhesio.powder.hopper import HopperSample, _Vessel

    d = 1e-3
    v = _Vessel(HopperSample(n=20, d50=d, theta=theta), d)
    r, z0, z1 = v.pour
    assert v.bed_height < v.h_cone and z0 >= v.h_cone and z1 > z0 and v.top >= z1
    assert r < 0.5 * v.d_silo
    # a bed above the cone: the pour as before, just above the expected bed
    full = _Vessel(HopperSample(n=0, d50=d, theta=theta, fill_height=v.h_cone + 5 * d), d)
    assert full.pour[1] == pytest.approx(1.15 * full.bed_height + d)


def test_steady_rate_and_intervals():
    t = np.linspace(0, 1, 101)
    m = 2.0 * t + 0.01 * np.sin(40 * t)
    f = steady_rate(t, m)
    assert f["W"] == pytest.approx(2.0, rel=0.02) and 0 < f["W_se"] < 0.02 and f["points"] > 50
    assert math.isnan(steady_rate(t[:3], m[:3])["W"])           # too few samples
    lo, hi = wilson(0, 3)
    assert lo == 0 and 0.5 < hi < 0.6                           # 0 of 3 arched: up to 56 %
    s = summarise({"seed1": {"hopper": {"W": 1.0, "W_se": 0.1, "valid": True, "arched": False}},
                   "seed2": {"hopper": {"W": 1.2, "W_se": 0.1, "valid": True, "arched": False}},
                   "seed3": {"hopper": {"W": 0.1, "valid": False, "arched": True, "flags": ["arched"]}}})
    assert s["n"] == 3 and s["n_valid"] == 2 and s["W_mean"] == pytest.approx(1.1)
    assert s["W_ci95"] == pytest.approx(12.706 * 0.1414 / math.sqrt(2), rel=1e-3)
    assert s["n_arched"] == 1 and s["arching_lo95"] < 1 / 3 < s["arching_hi95"]
    assert s["flags"] == ["seed3: arched"]


STUDY = """[study]
name = "hop"
test = "hopper"
model = "hertz-mindlin"
n = 60
seeds = [1, 2]
[sample]
d_silo = "6mm"
[protocol]
max_time = 2.0
max_fill_time = 1.0
stop_time = 0.2
[[variant]]
name = "D3.5"
material = "glass.toml"
set = { E = "1MPa" }
sample = { d_orifice = "3.5mm" }
"""


def test_the_hopper_study_kind_on_a_local_cluster(tmp_path, capsys):
    from adhesio.study import cli
    from adhesio.study import tasks as T

    (tmp_path / "glass.toml").write_text(GLASS.read_text())
    (tmp_path / "hop.toml").write_text(STUDY)
    out = tmp_path / "out"
    assert cli.main([str(tmp_path / "hop.toml"), "--out", str(out), "--workers", "2"]) == 0
    text = capsys.readouterr().out
    assert "2 task(s) run, 0 finished before, 0 failed" in text and "D/d50 = 3.5" in text
    for seed in (1, 2):
        r = T.read_result(out, f"D3.5-seed{seed}")["hopper"]
        assert r["d_orifice"] == pytest.approx(3.5e-3) and r["status"] in ("emptied", "arched")
        assert abs(r["mass_balance_error"]) < 1e-12
    s = json.loads((out / "summary.json").read_text())["variants"]["D3.5"]["summary"]
    assert s["n"] == 2 and s["n_valid"] + s["n_arched"] <= 2
    rec = json.loads((out / "study.json").read_text())["variants"]["D3.5"]["sample"]
    assert rec["d_orifice"] == pytest.approx(3.5e-3) and rec["d_silo"] == pytest.approx(6e-3)
    (line,) = list(csv.DictReader(open(out / "summary.csv")))
    assert line["variant"] == "D3.5" and line["n"] == "2"
