"""Normal law, Eqs. 1-15: analytic values, continuity at every branch transition, the history
state machine, loop closure and dissipation against the closed form."""
import math

import numpy as np
import pytest

from adhesio.contact.tomas import history as H
from adhesio.contact.tomas import normal as N
from adhesio.contact.tomas.adhesion import adhesion_force_nonlinear
from adhesio.contact.tomas.lab import ContactLab, cycle
from adhesio.contact.tomas.params import contact_parameters

REL = 1e-10


def yl(m, h):
    return N.yield_limit_force(h, m.r12, m.p_f, m.kappa_A, m.kappa_p, m.F_H0)


def hA_of(m, hU):
    return N.frozen_plastic_displacement(hU, m.h_yield, m.kappa, 0.0)[0]


def FA_of(m, hA):
    return N.adhesion_limit_force(hA, m.r12, m.p_vdw, m.F_H0)


def test_jump_in_continuity(lime):
    m = lime
    assert N.approach_force(0.0, m.F_H0, m.a0) == pytest.approx(-m.F_H0)
    assert N.hertz_force(0.0, m.E_star, m.r12, m.F_H0) == pytest.approx(-m.F_H0)
    # Eq. 1 slope at 0 is -2 F_H0/a0; Eq. 3 starts flat
    e = 1e-16
    slope = (N.approach_force(0.0, m.F_H0, m.a0) - N.approach_force(-e, m.F_H0, m.a0)) / e
    assert slope == pytest.approx(-2 * m.F_H0 / m.a0, rel=1e-4)


def test_yield_point_continuity_and_slopes(lime):
    m = lime
    hf = m.h_yield
    assert N.hertz_force(hf, m.E_star, m.r12, m.F_H0) == pytest.approx(yl(m, hf), rel=REL)
    e = hf * 1e-7
    s3 = (N.hertz_force(hf, m.E_star, m.r12, m.F_H0) - N.hertz_force(hf - e, m.E_star, m.r12, m.F_H0)) / e
    s7 = (yl(m, hf + e) - yl(m, hf)) / e
    assert s3 / s7 == pytest.approx(1.5, rel=1e-5)          # spec Sect. 5.1
    # the Hertz curve intersects the abscissa (on its continuation beyond Y)
    h0 = (1.5 * m.F_H0 / (m.E_star * math.sqrt(m.r12))) ** (2 / 3)
    assert h0 > hf


@pytest.mark.parametrize("hU", [2e-11, 1e-10, 4e-10, 2e-9])
def test_unload_reload_meet_at_U_and_A(lime, hU):
    m = lime
    hA = hA_of(m, hU)
    FU, FA = yl(m, hU), FA_of(m, hA)
    # Eq. 13 is a fixed point
    assert hA == pytest.approx(hU - np.cbrt(m.h_yield * (hU + m.kappa * hA) ** 2), rel=1e-12)
    # at U: Eq. 12 and Eq. 14 equal Eq. 7
    assert N.unload_force(hU, hA, m.E_star, m.r12, m.kappa_p, m.p_f, m.F_H0) == pytest.approx(FU, rel=1e-9)
    assert N.reload_force(hU, hU, m.E_star, m.r12, m.p_f, m.kappa_A, m.kappa_p, m.F_H0) == pytest.approx(FU, rel=REL)
    # at A: Eqs. 11, 12, 14, 15 meet
    assert N.unload_force(hA, hA, m.E_star, m.r12, m.kappa_p, m.p_f, m.F_H0) == pytest.approx(FA, rel=REL)
    assert N.reload_force(hA, hU, m.E_star, m.r12, m.p_f, m.kappa_A, m.kappa_p, m.F_H0) == pytest.approx(FA, rel=1e-8)
    assert N.detachment_force(hA, hA, m.F_H0, m.a0, m.r12, m.kappa_p, m.p_f) == pytest.approx(FA, rel=REL)
    # Eq. 16 (R8) is the same pull-off force
    assert adhesion_force_nonlinear(FU, m) == pytest.approx(-FA, rel=1e-9)
    # the O9 anchored forms reduce to Eqs. 12 and 14
    h = np.linspace(hA, hU, 7)
    for x in h:
        assert N.unload_from_reversal(x, hU, FU, hA, FA) == pytest.approx(
            N.unload_force(x, hA, m.E_star, m.r12, m.kappa_p, m.p_f, m.F_H0), rel=1e-8, abs=1e-20)
        assert N.reload_from_reversal(x, hA, FA, hU, FU) == pytest.approx(
            N.reload_force(x, hU, m.E_star, m.r12, m.p_f, m.kappa_A, m.kappa_p, m.F_H0), rel=1e-8, abs=1e-20)


def test_eq13_at_yield_and_below(lime):
    assert N.frozen_plastic_displacement(lime.h_yield, lime.h_yield, lime.kappa, 0.0)[0] == 0.0  # R7
    assert N.frozen_plastic_displacement(0.5 * lime.h_yield, lime.h_yield, lime.kappa, 0.0)[0] == 0.0


@pytest.mark.parametrize("kappa", [0.01, 0.224, 1.0, 4.0, 50.0])
@pytest.mark.parametrize("start", [0.0, 0.5, 1.0])
def test_eq13_converges_for_any_kappa_and_start(kappa, start):
    # the plain iteration contracts only for kappa < 3/2; the Newton solve of the same fixed
    # point converges from any start value (O12)
    hU, hf = 1e-9, 1e-11
    hA, it = N.frozen_plastic_displacement(hU, hf, kappa, start * hU)
    assert (hU - hA) ** 3 == pytest.approx(hf * (hU + kappa * hA) ** 2, rel=1e-9)
    assert 0 < hA < hU and it < 20


def test_secant_stiffness_range(lime):
    # Sect. 3.1: 450-820 N/m, increasing with h_U (r_K = 6-14 nm, i.e. F_N ~ 20-125 nN)
    ks = []
    for FN in (20e-9, 50e-9, 125e-9):
        hU = (FN + lime.F_H0) / (math.pi * lime.r12 * lime.p_f * (lime.kappa_A - lime.kappa_p))
        hA = hA_of(lime, hU)
        ks.append(N.secant_unloading_stiffness(FN, FA_of(lime, hA), hU, hA))
    assert ks == sorted(ks)
    assert 440 < ks[0] < 460 and 800 < ks[-1] < 830


# ----------------------------------------------------------------- state machine through the lab
def test_full_path_branches_and_continuity(lime):
    m = lime
    hU = 0.4e-9
    hA = hA_of(m, hU)
    hA = hA * (1 + 1e-9)   # stop just inside the elastic domain
    path = np.concatenate([cycle(-0.5e-9, hU, n=800), cycle(hU, hA, n=400), cycle(hA, hU, n=400),
                           cycle(hU, 1.5 * hU, n=200), cycle(1.5 * hU, -1e-9, n=800)])
    r = ContactLab(m).drive(h=path)
    seen = [b for k, b in enumerate(r.branch) if k == 0 or b != r.branch[k - 1]]
    assert seen == ["approach", "elastic", "plastic", "unload", "reload", "plastic", "unload", "detached"]
    # force continuity along a finely sampled path: no jump larger than the local slope allows
    dF = np.abs(np.diff(r.F_N))
    dh = np.abs(np.diff(r.h))
    kmax = m.E_star * math.sqrt(m.r12 * 1.5 * hU) + 2 * m.F_H0 / m.a0 * 10
    assert np.all(dF <= kmax * dh * 1.01)
    # plastic branch lies on Eq. 7
    pl = r.branch == "plastic"
    assert np.allclose(r.F_N[pl], yl(m, r.h[pl]), rtol=1e-12)


def test_loop_closure_and_dissipation_closed_form(lime):
    m = lime
    hU = 0.4e-9
    hA = hA_of(m, hU)
    lab = ContactLab(m)
    lab.drive(h=cycle(0.0, hU, n=200))
    r = lab.drive(h=cycle(hU, hA, hU, n=20000))
    FU, FA = yl(m, hU), FA_of(m, hA)
    assert r.F_N[-1] == pytest.approx(FU, rel=1e-12)        # closes at U
    assert r.F_N[19999] == pytest.approx(FA, rel=1e-9)      # passes A
    closed = (FU - FA) * (hU - hA) / 5.0
    assert r.work["normal"][-1] == pytest.approx(closed, rel=1e-6)
    assert r.dissipated["normal"][-1] == pytest.approx(closed, rel=1e-6)


def test_partial_cycles_close_and_dissipate(lime):
    m = lime
    hU = 0.4e-9
    hA = hA_of(m, hU)
    lab = ContactLab(m)
    lab.drive(h=cycle(0.0, hU, n=100))
    rng = np.random.default_rng(1)
    for _ in range(20):
        lo = hA + (hU - hA) * rng.uniform(0.0, 0.95)
        mid = lo + (hU - lo) * rng.uniform(0.05, 0.95)
        r = lab.drive(h=cycle(hU, lo, mid, 0.5 * (lo + mid), hU, n=2000))
        assert r.F_N[-1] == pytest.approx(yl(m, hU), rel=1e-12)   # back at U: closed
        assert r.dissipated["normal"][-1] > 0                      # a loop dissipates
        assert lab.hist[H.N_HU] == hU and lab.hist[H.N_HA] == pytest.approx(hA, rel=1e-12)


def test_step_size_independence(lime):
    # monotone paths: one step gives what many steps give (closed-form branches)
    m = lime
    for target in (0.3e-9, 0.1e-9, -0.2e-9):
        a = ContactLab(m)
        a.drive(h=[0.4e-9])
        fa = a.drive(h=[target]).F_N[-1]
        b = ContactLab(m)
        b.drive(h=[0.4e-9])
        fb = b.drive(h=np.linspace(0.4e-9, target, 500)[1:]).F_N[-1]
        assert fa == pytest.approx(fb, rel=1e-12)


def test_detachment_and_reapproach(lime):
    m = lime
    hU = 0.4e-9
    hA = hA_of(m, hU)
    lab = ContactLab(m)
    lab.drive(h=cycle(0.0, hU, n=100))
    r = lab.drive(h=cycle(hU, hA - 2e-9, hA, hU, n=500))
    det = r.branch == "detached"
    assert det.any()
    # Eq. 15 is reversible and its most tensile point is A: |F| <= F_H there
    assert np.all(r.F_N[det] >= FA_of(m, hA) - 1e-22)
    assert np.all(r.F_N[det] < 0)
    # re-contact at A reloads along Eq. 14 and closes at U
    assert r.F_N[-1] == pytest.approx(yl(m, hU), rel=1e-12)
    assert r.dissipated["normal"][-1] == pytest.approx((yl(m, hU) - FA_of(m, hA)) * (hU - hA) / 5, rel=1e-3)


def test_unyielded_contact_is_reversible(lime):
    m = lime
    hmax = 0.9 * m.h_yield
    r = ContactLab(m).drive(h=cycle(-1e-9, hmax, -1e-9, hmax, -1e-9, n=3000))
    assert set(r.branch) == {"approach", "elastic"}
    assert abs(r.dissipated["normal"][-1]) < 1e-6 * abs(r.work["normal"]).max() + 1e-30
    assert r.F_N.min() == pytest.approx(-m.F_H0, rel=1e-9)   # pull-off F_H0 (R7)


def test_elastic_limit_pf_infinite(lime):
    m = lime.with_(p_f=1e30, kappa_p=0.0)
    h = np.linspace(0, 2e-9, 50)
    r = ContactLab(m).drive(h=h)
    assert np.allclose(r.F_N, 2 / 3 * m.E_star * np.sqrt(m.r12 * h ** 3) - m.F_H0, rtol=1e-12)
    assert set(r.branch) == {"elastic"}


def test_force_control_pull_off(lime):
    m = lime
    lab = ContactLab(m)
    F = np.concatenate([np.linspace(0, 50e-9, 50), np.linspace(50e-9, -30e-9, 160)])
    r = lab.drive(F_N=F)
    assert np.allclose(r.F_N, F[:r.n], rtol=1e-9, atol=1e-18)
    FH = adhesion_force_nonlinear(50e-9, m)
    assert r.pull_off_index is not None
    assert F[r.pull_off_index] < -FH <= F[r.pull_off_index - 1]


def test_normal_update_matches_params(lime):
    p = contact_parameters(lime)
    hist = H.new_history(1)[0]
    assert N.normal_update(p, hist, H.NORMAL, 1e-9) == pytest.approx(yl(lime, 1e-9))
    hA = hA_of(lime, 1e-9)
    assert N.frozen_displacement(p, hist, H.NORMAL) == pytest.approx(hA, rel=1e-12)
    assert N.unloading_stiffness(p, hist, H.NORMAL) == pytest.approx(
        lime.E_star * math.sqrt(lime.r12 * (1e-9 - hA)))
