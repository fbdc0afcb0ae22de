"""Property-based tests (hypothesis): random valid materials and random paths."""
import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from adhesio import TomasMaterial
from adhesio.contact.tomas import history as H
from adhesio.contact.tomas.lab import ContactLab

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def materials(draw):
    kA = draw(st.floats(2 / 3, 1.0))
    return TomasMaterial.equal_spheres(
        d=draw(st.floats(0.1e-6, 20e-6)), E=draw(st.floats(1e9, 4e11)), nu=draw(st.floats(-0.5, 0.5)),
        C_H=draw(st.floats(0.2e-20, 40e-20)), a0=draw(st.floats(0.3e-9, 0.4e-9)),
        p_f=draw(st.floats(1e7, 3e9)), mu_i=draw(st.floats(0.0, 1.2)), kappa_A=kA,
        kappa_p_given=draw(st.floats(0.0, 0.7)) * kA,
        F_H0_given=draw(st.one_of(st.none(), st.floats(0.0, 1e-7))),
        adhesion_in_limits=draw(st.sampled_from(["linear", "nonlinear"])),
        tangential_modulus=draw(st.sampled_from(["G_star", "G"])))


def random_walk(draw, n, scale):
    steps = draw(st.lists(st.floats(-1.0, 1.0), min_size=n, max_size=n))
    return np.cumsum(np.array(steps)) * scale


@given(m=materials(), data=st.data())
@SETTINGS
def test_random_paths_are_bounded_finite_and_dissipative(m, data):
    n = 60
    hscale = 30 * m.h_yield + 1e-11
    h = np.abs(random_walk(data.draw, n, hscale / 5))
    lab = ContactLab(m)
    r = lab.drive(h=h)
    L0 = r.limit("delta_C").max() + 1e-15
    d = random_walk(data.draw, n, L0 / 3)
    g = random_walk(data.draw, n, r.limit("gamma_C").max() / 3 + 1e-12)
    ph = random_walk(data.draw, n, r.limit("phi_C").max() / 3 + 1e-12)
    lab.reset()
    r = lab.drive(h=h, delta=d, gamma=g, phi=ph)
    for arr in (r.F_N, r.F_T, r.M_R, r.M_to, *r.work.values()):
        assert np.all(np.isfinite(arr))
    # never beyond the current limits; limits never negative
    assert np.all(r.limits >= 0)
    assert np.all(np.abs(r.F_T) <= r.limit("F_TC") * (1 + 1e-9) + 1e-30)
    assert np.all(np.abs(r.M_R) <= r.limit("M_RC") * (1 + 1e-9) + 1e-40)
    assert np.all(np.abs(r.M_to) <= r.limit("M_toC") * (1 + 1e-9) + 1e-40)
    # the contact never carries more tension than its pull-off force
    assert np.all(r.F_N >= -r.limit("F_H") * (1 + 1e-9) - 1e-30)


@given(m=materials(), frac=st.floats(0.05, 1.0), data=st.data())
@SETTINGS
def test_normal_cycles_back_to_U_dissipate(m, frac, data):
    hU = m.h_yield * data.draw(st.floats(1.5, 200.0))
    lab = ContactLab(m)
    lab.drive(h=np.linspace(0, hU, 30))
    hA = lab.hist[H.N_HA]
    lo = hA + (hU - hA) * (1 - frac)
    path = np.concatenate([np.linspace(hU, lo, 400), np.linspace(lo, hU, 400)])
    r = lab.drive(h=path)
    F_U = r.F_N[0]
    assert math.isclose(r.F_N[-1], F_U, rel_tol=1e-9)       # closes at U
    tol = 1e-3 * abs(r.work["normal"]).max() + 1e-30      # trapezoid error
    assert r.dissipated["normal"][-1] >= -tol


@given(m=materials(), amp=st.floats(0.05, 3.0))
@SETTINGS
def test_tangential_symmetric_cycle_closes(m, amp):
    lab = ContactLab(m)
    lab.drive(F_N=np.linspace(0, 20 * m.F_H0 + 1e-9, 10))
    h0 = lab.hist[0]
    dC = lab.drive(h=[h0]).limit("delta_C")[0]
    if dC == 0.0:
        return
    x = amp * dC
    path = np.concatenate([np.linspace(0, x, 300), np.linspace(x, -x, 600), np.linspace(-x, x, 600)])
    r = lab.drive(h=np.full(len(path), h0), delta=path)
    assert math.isclose(r.F_T[-1], r.F_T[299], rel_tol=1e-9, abs_tol=1e-15 * abs(r.F_T).max())
    assert r.dissipated["tangential"][-1] - r.dissipated["tangential"][299] >= -1e-6 * abs(r.work["tangential"]).max()
