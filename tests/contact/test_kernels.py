"""The 6-DOF kernel as the DEM calls it: batch = scalar, history contract, limits table."""
import numpy as np
import pytest

from adhesio.contact.tomas import history as H
from adhesio.contact.tomas import kernels as K
from adhesio.contact.tomas.limits import MATERIAL_KEYS, POINT_KEYS, limits_at, limits_table
from adhesio.contact.tomas.params import contact_parameters


def test_batch_equals_scalar(lime):
    p = contact_parameters(lime)
    rng = np.random.default_rng(0)
    C = 64
    hist_a = H.new_history(C)
    hist_b = H.new_history(C)
    n = rng.normal(size=(C, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    out_a = np.zeros((C, K.NOUT))
    out_b = np.zeros((C, K.NOUT))
    for step in range(30):
        h = rng.uniform(-0.2e-9, 0.6e-9, C)
        dt = rng.normal(size=(C, 3)) * 1e-11
        dr = rng.normal(size=(C, 3)) * 1e-5
        dt -= np.sum(dt * n, axis=1)[:, None] * n
        dr -= np.sum(dr * n, axis=1)[:, None] * n
        tw = rng.normal(size=C) * 1e-3
        K.tomas_contacts(p, hist_a, h, n, dt, dr, tw, out_a)
        for c in range(C):
            K.tomas_contact(p, hist_b[c], h[c], n[c], dt[c], dr[c], tw[c], out_b[c])
        assert np.array_equal(out_a, out_b)
        assert np.array_equal(hist_a, hist_b)
    # forces stay in the contact plane
    ft = out_a[:, K.OUT_FT:K.OUT_FT + 3]
    assert np.abs(ft).max() > 0
    assert np.allclose(np.sum(ft * n, axis=1), 0, atol=1e-12 * np.abs(ft).max())


def test_zero_row_is_fresh_contact(lime):
    p = contact_parameters(lime)
    hist = H.new_history(1)[0]
    out = np.zeros(K.NOUT)
    z = np.zeros(3)
    K.tomas_contact(p, hist, -1e-9, np.array([0, 0, 1.0]), z, z, 0.0, out)
    assert out[K.OUT_FN] == pytest.approx(-lime.F_H0 * lime.a0 ** 2 / (lime.a0 + 1e-9) ** 2)  # Eq. 1
    assert hist[H.N_BR] == H.APPROACH


def test_limits_table_keys_and_values(lime):
    doc = limits_table(lime, [20e-9, 50e-9])
    assert set(MATERIAL_KEYS) <= set(doc["material"])
    assert all(set(POINT_KEYS) <= set(pt) for pt in doc["points"])
    pt = limits_at(lime, 50e-9)
    assert pt["F_H_linear"] == pytest.approx((1 + lime.kappa) * lime.F_H0 + lime.kappa * 50e-9)   # Eq. 17
    assert pt["F_H_nonlinear"] == pytest.approx(-pt["F_A"], rel=1e-9)                            # Eq. 16 = -F(A)
    assert pt["F_T_C"] == pytest.approx(lime.mu_i * (50e-9 + pt["F_H_linear"]))                  # Eq. 25
    assert pt["r_K"] ** 2 == pytest.approx((50e-9 + lime.F_H0) / (np.pi * lime.p_f * (lime.kappa_A - lime.kappa_p)), rel=2e-3)  # Eq. 23 (R9 rounding)
    with pytest.raises(ValueError, match="F_N"):
        limits_at(lime, -1e-6)


def test_limits_at_takes_arrays(lime):
    F = np.array([[20e-9, 50e-9], [80e-9, 120e-9]])
    arr = limits_at(lime, F)
    assert set(arr) == set(limits_at(lime, 20e-9))
    for idx in np.ndindex(F.shape):
        one = limits_at(lime, F[idx])
        for k, v in arr.items():
            assert v.shape == F.shape, k
            assert v[idx] == pytest.approx(one[k], rel=1e-12, nan_ok=True), k
    assert limits_at(lime, [50e-9])["r_K"].shape == (1,)
    with pytest.raises(ValueError, match="F_N"):
        limits_at(lime, [20e-9, -1e-6])


def test_nonlinear_adhesion_option(lime):
    m = lime.with_(adhesion_in_limits="nonlinear")
    pt = limits_at(m, 50e-9)
    assert pt["F_H_used"] == pytest.approx(pt["F_H_nonlinear"], rel=1e-9)
    assert pt["F_T_C"] == pytest.approx(m.mu_i * (50e-9 + pt["F_H_nonlinear"]), rel=1e-9)


def test_constant_adhesion_limit_kappa_p_zero(lime):
    # kappa_p -> 0: kappa = 0, adhesion no longer grows with pre-consolidation
    m = lime.with_(kappa_p=0.0)
    a, b = limits_at(m, 20e-9), limits_at(m, 120e-9)
    assert a["F_H_linear"] == pytest.approx(m.F_H0) and b["F_H_linear"] == pytest.approx(m.F_H0)
    assert a["F_H_nonlinear"] == pytest.approx(m.F_H0) and b["F_H_nonlinear"] == pytest.approx(m.F_H0)


@pytest.mark.parametrize("adhesion", ["linear", "nonlinear"])
def test_energy_and_limit_queries_do_not_change_history(lime, adhesion):
    from adhesio.contact.tomas.normal import unloading_stiffness
    p = contact_parameters(lime.with_(adhesion_in_limits=adhesion))
    hist = H.new_history(1)[0]
    out = np.zeros(K.NOUT)
    z = np.zeros(3)
    n = np.array([0.0, 0.0, 1.0])
    for h in (0.2e-9, 0.3e-9, 0.4e-9):        # on the yield limit: h_A not stored yet
        K.tomas_contact(p, hist, h, n, np.array([1e-12, 0, 0]), z, 1e-5, out)
    before = hist.copy()
    e = np.zeros(4)
    K.contact_stored_energy(p, hist, e)
    K.limit_adhesion(p, hist)
    unloading_stiffness(p, hist, H.NORMAL)
    assert np.array_equal(hist, before)


@pytest.mark.parametrize("adhesion", ["linear", "nonlinear"])
def test_friction_limits_closed_forms_equal_the_equations(lime, adhesion):
    # the kernel's limits are constants times r_K (no divisions): they must equal Eqs. 26, 34, 50
    from adhesio.contact.tomas import rolling, tangential, twisting
    from adhesio.contact.tomas.adhesion import contact_radius
    m = lime.with_(adhesion_in_limits=adhesion)
    p = contact_parameters(m)
    for F_N in (-0.5 * m.F_H0, 0.0, 3e-8, 2e-7):
        F_H = 1.3 * m.F_H0
        F_H_, r_K, F_TC, dC, M_RC, gC, M_toC, phiC = K.friction_limits(p, F_N, F_H)
        assert r_K == pytest.approx(contact_radius(F_N, F_H, m.kappa_A, m.p_f), rel=1e-14)
        assert dC == pytest.approx(tangential.limit_displacement(F_TC, m.G_tangential, r_K), rel=1e-13)
        assert gC == pytest.approx(rolling.critical_rolling_angle(F_N, F_H, m.G, m.nu, m.kappa_A, m.p_f, m.r),
                                   rel=1e-13)
        assert phiC == pytest.approx(twisting.critical_twist_angle(F_N, F_H, m.mu_i, m.G, r_K), rel=1e-13)
        assert phiC == pytest.approx(twisting.critical_twist_angle_closed(m.mu_i, m.kappa_A, m.p_f, m.G), rel=1e-14)
    assert K.friction_limits(p, -2 * m.F_H0, m.F_H0)[1:] == (0.0,) * 7     # no contact: no limits


def test_tomas_contact_drops_normal_components_of_increments(lime):
    # tomas_step takes in-plane increments; the array API projects what it is given
    p = contact_parameters(lime)
    n = np.array([0.6, 0.0, 0.8])
    t = np.array([0.8, 0.3, -0.6]) * 1e-11       # in plane (t.n = 0)
    r = np.array([0.0, 2e-5, 0.0])
    a, b = H.new_history(1)[0], H.new_history(1)[0]
    oa, ob = np.zeros(K.NOUT), np.zeros(K.NOUT)
    for _ in range(3):
        K.tomas_contact(p, a, 0.5e-9, n, t, r, 1e-4, oa)
        K.tomas_contact(p, b, 0.5e-9, n, t + 3e-11 * n, r - 1e-5 * n, 1e-4, ob)
    np.testing.assert_allclose(ob, oa, rtol=1e-12, atol=1e-30)
    assert np.abs(oa[K.OUT_FT:K.OUT_FT + 3]).max() > 0 and np.abs(oa[K.OUT_MR:K.OUT_MR + 3]).max() > 0


def test_separated_potential_at_reads_the_contact_state(lime):
    """separated_potential_at(p, hist, base, h) is the separated-branch potential of the row's
    own state (the engine's energy zero at the cut-off uses it): Eq. 1 integrated before
    yield, Eq. 15 integrated with the row's h_K,A after; on a detached row at its own overlap
    it equals normal_stored_energy; never_yielded flips exactly past h_K,f."""
    from adhesio.contact.tomas import params as P
    from adhesio.contact.tomas.normal import (never_yielded, normal_stored_energy,
                                              separated_potential, separated_potential_at)
    p = contact_parameters(lime)
    F_H0, a0, h_f = p[P.F_H0], p[P.A0], p[P.H_F]
    out, z, n = np.zeros(K.NOUT), np.zeros(3), np.array([0.0, 0.0, 1.0])

    def path(hs):
        hist = H.new_history(1)[0]
        for h in hs:
            K.tomas_contact(p, hist, h, n, z, z, 0.0, out)
        return hist

    fresh = path([0.5 * h_f, -0.1e-9])            # never yielded, separated
    assert never_yielded(p, fresh, H.NORMAL)
    for h in (-0.1e-9, -0.3e-9):
        assert separated_potential_at(p, fresh, H.NORMAL, h) == -F_H0 * a0 * a0 / (a0 - h)
    assert separated_potential_at(p, fresh, H.NORMAL, -0.1e-9) == normal_stored_energy(
        p, fresh, H.NORMAL)
    up = np.linspace(0.0, 4.0 * h_f, 40)
    pulled = path(list(up) + list(np.linspace(4.0 * h_f, -0.5e-9, 80)))
    assert not never_yielded(p, pulled, H.NORMAL)
    assert int(pulled[H.NORMAL + H.N_BR]) == H.DETACHED
    h_A = pulled[H.NORMAL + H.N_HA]
    assert h_A > 0.0
    assert separated_potential_at(p, pulled, H.NORMAL, -0.5e-9) == pytest.approx(
        normal_stored_energy(p, pulled, H.NORMAL), rel=1e-14)
    for h in (-0.2e-9, -0.5e-9, -1e-9):
        assert separated_potential_at(p, pulled, H.NORMAL, h) == separated_potential(
            p, True, h_A, h)
        assert separated_potential_at(p, pulled, H.NORMAL, h) < separated_potential(
            p, False, 0.0, h)                     # pre-consolidated: deeper well (Eq. 15)
    row = H.new_history(1)[0]
    for hu, elastic in ((h_f, True), (np.nextafter(h_f, 1.0), False)):
        row[H.NORMAL + H.N_HU] = hu
        assert never_yielded(p, row, H.NORMAL) is elastic
