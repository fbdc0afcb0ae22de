"""Shear cell: cohesionless friction angle and zero cohesion; contact vs boundary stresses;
resume; a cohesive (Tomas) sample gaining strength with consolidation."""
import json
import math

import numpy as np
import pytest

from adhesio import dem
from adhesio.material import TomasMaterial
from adhesio.powder import sample as S
from adhesio.powder import shear as H


@pytest.fixture(scope="module")
def cohesionless(hm_glass, small_spec, tmp_path_factory):
    out = tmp_path_factory.mktemp("hm")
    proto = H.ShearProtocol(sigma_pre=(5e3, 10e3), fractions=(0.3, 0.5, 0.7), inertial_number=1e-2)
    res = H.ShearTest(hm_glass, small_spec, proto, out, threads=1, vtk=False).run()
    return res, out


def test_steady_state_friction_angle_of_frictional_spheres(cohesionless):
    res, _ = cohesionless
    for d in res["loci"]:
        assert d["steady"]
        # mu = 0.5 spheres without rolling resistance: mu_macro ~ 0.35-0.4 (19-22 deg) in the
        # literature (e.g. GDR MiDi 2004; Chialvo et al. 2012).  This 150-particle cell between
        # rough layers gives 15-20 deg with a scatter of several degrees (docs/powder.md), so
        # the window is wide; a frictionless or a locked sample falls outside it
        assert 13.0 < d["phi_st"] < 30.0
        # phi_e needs the consolidation circle: a locus below its pre-shear point has none and
        # is flagged (before, a substitute circle gave a phi_e there without a warning)
        if math.isfinite(d["phi_e"]):
            assert 13.0 < d["phi_e"] < 32.0
        else:
            assert not d["valid"] and any("above its locus" in r for r in d["reasons"])


@pytest.mark.numerics
def test_cohesionless_yield_locus_passes_near_the_origin(cohesionless):
    res, _ = cohesionless
    for d in res["loci"]:
        # Jenike: ff_c > 10 is free flowing; a cohesionless sample has sigma_c ~ 0.  Against
        # sigma_1 where the consolidation circle exists; a locus below its pre-shear point has
        # none (flagged invalid), and then against 0.15 sigma_pre, about the same bound: the
        # cohesionless circle has sigma_1 = sigma_pre / (1 - sin phi) = 1.5-2 sigma_pre at 20-30 deg
        ref = 0.1 * d["sigma_1"] if math.isfinite(d["sigma_1"]) else 0.15 * d["sigma_pre"]
        assert d["sigma_c"] < ref
        # three-point loci of 150 particles scatter: no significant positive cohesion (the
        # sigma_c test above is the one that tells a cohesive sample, sigma_c > 0.2 sigma_pre,
        # from this), and no intercept far below zero (measured: tau_c = -0.34 and -0.17 tau_pre
        # at 5 and 10 kPa, R^2 0.92 and 0.94; the 0.7 sigma_pre point peaks at tau/sigma = 0.48).
        # With tau_c ~ 0 the pre-shear point lies on its locus within the scatter, so the
        # construction may be flagged (the point 0.2 % above the locus where the last bits of
        # the trajectory differ: another CPU): flagged for that reason only, never another
        assert d["valid"] or d["reasons"] and all("above its locus" in r for r in d["reasons"]), \
            d["reasons"]
        assert d["tau_c"] < 0.15 * d["tau_pre"]
        assert d["tau_c"] > -0.4 * d["tau_pre"]


def test_normal_stress_is_controlled_during_shear(cohesionless):
    res, _ = cohesionless
    for name, st in res["stages"].items():
        if name == "prep":
            continue
        # steady pre-shear: within 3 %; at the peak of shear to failure the dilatancy is
        # fastest and the servo lags (the locus uses the measured sigma, not the target)
        tol = 0.05 if name.startswith("pre") else 0.1
        assert st["sigma"] == pytest.approx(st["sigma_target"], rel=tol), name


def _series(path):
    import csv
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def test_contact_stresses_agree_with_boundary_stresses(cohesionless):
    """Love-Weber over the contacts vs the forces on the boundary layers at the same instants,
    averaged over the steady half of each pre-shear (instantaneous values differ by the
    particles' inertia, which averages out)."""
    res, out = cohesionless
    for name in ("pre0", "pre1"):
        d = _series(out / "series" / f"{name}.csv")
        sh = d["strain"] > d["strain"][-1] * 0.5
        # at I = 1e-2 the 150-particle cell is lively: ~10 samples agree within 8 % (at rest:
        # 3 %, test_cell.py)
        assert d["szz"][sh].mean() == pytest.approx(d["sigma_now"][sh].mean(), rel=0.08)
        assert -d["sxz"][sh].mean() == pytest.approx(d["tau_now"][sh].mean(), rel=0.08)


def test_results_folder_and_resume(cohesionless, hm_glass, small_spec):
    res, out = cohesionless
    assert (out / "table.csv").read_text().count("\n") == 1 + len(res["loci"])
    saved = json.loads((out / "results.json").read_text())
    steps = {k: v["steps_total"] for k, v in saved["stages"].items()}
    # everything is finished: a resume repeats no stage
    proto = H.ShearProtocol(sigma_pre=(5e3, 10e3), fractions=(0.3, 0.5, 0.7), inertial_number=1e-2)
    again = H.ShearTest(hm_glass, small_spec, proto, out, threads=1, vtk=False).run(resume=True)
    assert {k: v["steps_total"] for k, v in again["stages"].items()} == steps
    for a, b in zip(again["loci"], res["loci"]):
        # the same numbers (sigma_1 is NaN in both where no consolidation circle exists)
        assert a["sigma_c"] == b["sigma_c"] and a["points"] == b["points"]
        assert a["sigma_1"] == b["sigma_1"] or (math.isnan(a["sigma_1"]) and math.isnan(b["sigma_1"]))
        assert a["valid"] == b["valid"] and a["reasons"] == b["reasons"]


def test_resume_refuses_another_contact_law(cohesionless, small_spec):
    from adhesio.errors import ParameterError
    _, out = cohesionless
    other = dem.HertzMindlin(E=1e9, nu=0.25, mu=0.3, restitution=0.5)
    proto = H.ShearProtocol(sigma_pre=(5e3, 10e3), fractions=(0.3, 0.5, 0.7), inertial_number=1e-2)
    with pytest.raises(ParameterError, match="resume"):
        H.ShearTest(other, small_spec, proto, out, threads=1, vtk=False).run(resume=True)
    saved = json.loads((out / "results.json").read_text())
    assert saved["model"]["law"] == "hertz-mindlin" and saved["model"]["mu"] == 0.5


def test_resume_after_an_interrupted_stage(hm_glass, tmp_path):
    spec = S.CellSpec(n=100, d50=1e-3, seed=5, sigma_ln=0.1)
    proto = H.ShearProtocol(sigma_pre=(5e3,), fractions=(0.3, 0.6), inertial_number=2e-2)
    full = H.ShearTest(hm_glass, spec, proto, tmp_path / "a", threads=1, vtk=False).run()
    # simulate a crash after pre-shear: drop the later stages from the results file
    part = tmp_path / "b"
    t = H.ShearTest(hm_glass, spec, proto, part, threads=1, vtk=False)
    t.run()
    r = json.loads((part / "results.json").read_text())
    for k in ("sh0_0", "sh0_1"):
        del r["stages"][k]
    (part / "results.json").write_text(json.dumps(r))
    again = H.ShearTest(hm_glass, spec, proto, part, threads=1, vtk=False).run(resume=True)
    assert again["stages"]["pre0"]["steps_total"] == full["stages"]["pre0"]["steps_total"]
    # the redone shear points start from the same pre-sheared checkpoint (the restored run is
    # not bitwise the uninterrupted one: same physics, another trajectory)
    for k in ("sh0_0", "sh0_1"):
        assert again["stages"][k]["status"] in ("peak", "plateau")
        assert again["stages"][k]["tau"] == pytest.approx(full["stages"][k]["tau"], rel=0.2)
    assert len(again["loci"]) == 1


def test_rolling_resistance_raises_the_friction_angle(hm_glass, small_spec, cohesionless, tmp_path):
    res, _ = cohesionless
    rough = dem.HertzMindlin(E=1e9, nu=0.25, mu=0.5, restitution=0.5, rolling_friction=0.2)
    # the rough 150-particle sample at I = 1e-2 still dilates by 0.0055 per 0.05-strain window
    # when its stress ratio has levelled off (strain 0.22) and turns stick-slip later: the
    # default porosity tolerance (0.005) rightly calls it never steady (phi_st 13 deg at the
    # strain limit, measured).  The angle compared here is the one where tau/sigma levels off
    proto = H.ShearProtocol(sigma_pre=(5e3,), fractions=(0.3, 0.6), inertial_number=1e-2,
                            steady_tol_porosity=0.01)
    r = H.ShearTest(rough, small_spec, proto, tmp_path, threads=1, vtk=False).run()
    assert r["loci"][0]["phi_st"] > res["loci"][0]["phi_st"] + 2.0


def _cohesive_mm(kappa_p):
    """A coarse, soft cohesive material, 1 mm and E = 1 GPa: fast, since the steps per unit strain
    scale as (E/sigma)^(1/3)/I.  Kept from limestone: contacts that yield below the mean contact
    force (p_f = 8 MPa) and a Bond number F_H0/(sigma d^2) of order one (0.25 at 2 kPa).  The
    adhesion is strongly load dependent, kappa_p = 0.3 (kappa = 0.56; limestone: 0.22)."""
    return TomasMaterial.equal_spheres(1e-3, 1e9, 0.25, C_H=1e-19, a0=0.4e-9, p_f=8e6, mu_i=0.5,
                                       kappa_A=5.0 / 6.0, F_H0_given=5e-4, kappa_p_given=kappa_p,
                                       name=f"cohesive-mm-kp{kappa_p}")


COHESIVE_KP = (0.3, 0.0)


@pytest.fixture(scope="module")
def consolidated(tmp_path_factory):
    """Shear tests at sigma_pre = 2 and 16 kPa of the load-dependent and the constant-adhesion
    (kappa_p = 0) variant of the same sample (about 5 s each)."""
    spec = S.CellSpec(n=120, seed=1, sigma_ln=0.1)   # the sample the figures below were measured on
    proto = H.ShearProtocol(sigma_pre=(2e3, 16e3), fractions=(0.3, 0.5, 0.7), inertial_number=1e-2)
    out = {}
    for kp in COHESIVE_KP:
        d = tmp_path_factory.mktemp(f"kp{kp}")
        out[kp] = H.ShearTest(_cohesive_mm(kp), spec, proto, d, threads=1, vtk=False).run()
    return out


def test_cohesive_sample_gains_strength_with_consolidation(consolidated):
    """Tomas (2007): sigma_c > 0, growing with sigma_1 when the adhesion grows with the load that
    flattened the contacts (Eq. 17); with constant adhesion (kappa_p = 0) it does not grow.

    Robust by design: the 8-fold stress contrast and kappa = 0.56 make the growth many times the
    sample scatter of sigma_c.  Seed 1, three-point loci (measured): sigma_c = 1.4 kPa at 2 kPa
    and 8.7 kPa at 16 kPa; with kappa_p = 0: 0.26 and 0 kPa.  (Two-point loci, seeds 1 and 2:
    0.5 / 2.2 kPa at 2 kPa and 9.9 / 9.2 kPa at 16 kPa; with kappa_p = 0: 0.2 / 0 and 0 / 0.)"""
    lo, hi = consolidated[0.3]["loci"]
    # a locus of this small sample may be flagged for one reason only: its pre-shear point lies
    # above it (measured, seed 1: the 2 kPa point at tau_pre / sigma_pre = 0.95; the 16 kPa
    # point 3 % above its locus after a change of the last bits of the trajectory): then there
    # is no consolidation circle and no sigma_1, and sigma_c of the fitted locus is still checked
    for loc in (lo, hi):
        if not loc["valid"]:
            assert all("above its locus" in r for r in loc["reasons"]), loc["reasons"]
            assert math.isnan(loc["sigma_1"])
    if lo["valid"] and hi["valid"]:
        assert hi["sigma_1"] > 2 * lo["sigma_1"]
    assert hi["sigma_c"] > 0.2 * hi["sigma_pre"]
    assert hi["sigma_c"] > 2 * lo["sigma_c"] >= 0
    # the growth comes from the load-dependent adhesion: without it, it is absent
    lo0, hi0 = consolidated[0.0]["loci"]
    assert hi0["sigma_c"] - lo0["sigma_c"] < 0.25 * (hi["sigma_c"] - lo["sigma_c"])
    assert hi0["sigma_c"] < 0.25 * hi["sigma_c"]
