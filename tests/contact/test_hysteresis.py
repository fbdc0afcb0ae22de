"""Tangential, rolling and twisting laws (Eqs. 19-54) through the 6-DOF kernel: the paper's curves,
reversal continuity, loop closure, dissipation against closed forms, sliding, changing limits,
2D paths."""
import math

import numpy as np
import pytest

from adhesio.contact.tomas import masing, rolling, tangential, twisting
from adhesio.contact.tomas.lab import ContactLab, cycle

FN_LEVELS = (20e-9, 50e-9, 125e-9)
DOF = {
    # name: (lab keyword, result attribute, limit key, limit displacement key, module, law id)
    "tangential": ("delta", "F_T", "F_TC", "delta_C", tangential, masing.TANGENTIAL_LAW),
    "rolling": ("gamma", "M_R", "M_RC", "gamma_C", rolling, masing.ROLLING_LAW),
    "twisting": ("phi", "M_to", "M_toC", "phi_C", twisting, masing.TWISTING_LAW),
}


def loaded_lab(m, F_N):
    """A contact pre-consolidated to F_N on the yield limit (force control), held there."""
    lab = ContactLab(m)
    lab.drive(F_N=np.linspace(0, F_N, 20))
    return lab


def limits(lab, m):
    r = lab.drive(h=[lab.hist[0]])
    return {k: r.limit(k)[0] for k in ("F_H", "r_K", "F_TC", "delta_C", "M_RC", "gamma_C", "M_toC", "phi_C")}


def drive_dof(lab, dof, path):
    kw, attr = DOF[dof][:2]
    h = np.full(len(path), lab.hist[0])
    r = lab.drive(h=h, **{kw: path})
    return r, getattr(r, attr)


def virgin_eq(dof, x, X_C, x_C):
    if dof == "tangential":
        return tangential.first_loading_force(x, X_C, x_C)
    if dof == "rolling":
        return rolling.first_loading_moment(x, X_C, x_C)
    return twisting.first_loading_moment(x, X_C, x_C)


def unload_eq(dof, x, x_U, X_U, X_C, x_C):
    if dof == "tangential":
        return tangential.unloading_force(x, x_U, X_U, X_C, x_C)
    if dof == "rolling":
        return rolling.unloading_moment(x, x_U, X_U, X_C, x_C)
    return twisting.unloading_moment(x, x_U, X_U, X_C, x_C)


def reload_eq(dof, x, x_rl, X_rl, X_C, x_C):
    if dof == "tangential":
        return tangential.reloading_force(x, x_rl, X_rl, X_C, x_C)
    if dof == "rolling":
        return rolling.reloading_moment(x, x_rl, X_rl, X_C, x_C)
    return twisting.reloading_moment(x, x_rl, X_rl, X_C, x_C)


@pytest.mark.parametrize("dof", DOF)
@pytest.mark.parametrize("amp", [0.3, 0.8])
def test_symmetric_cycle_follows_the_paper(lime, dof, amp):
    lab = loaded_lab(lime, 50e-9)
    L = limits(lab, lime)
    X_C, x_C = L[DOF[dof][2]], L[DOF[dof][3]]
    xU = amp * x_C
    n = 4000
    path = cycle(0.0, xU, -xU, xU, n=n)
    r, X = drive_dof(lab, dof, path)
    up, down, back = slice(0, n), slice(n, 2 * n), slice(2 * n, 3 * n)
    assert np.allclose(X[up], virgin_eq(dof, path[up], X_C, x_C), rtol=1e-9, atol=1e-12 * X_C)
    XU = X[n - 1]
    assert np.allclose(X[down], unload_eq(dof, path[down], xU, XU, X_C, x_C), rtol=1e-9, atol=1e-12 * X_C)
    assert X[2 * n - 1] == pytest.approx(-XU, rel=1e-9)              # symmetric end point
    assert np.allclose(X[back], reload_eq(dof, path[back], xU, XU, X_C, x_C), rtol=1e-9, atol=1e-12 * X_C)
    assert X[-1] == pytest.approx(XU, rel=1e-9)                      # the loop closes at U
    # dissipation of the closed loop (U -> -U -> U) against the closed form
    W = r.dissipated[dof][-1] - r.dissipated[dof][n - 1]
    closed = masing.symmetric_loop_energy(DOF[dof][5], X_C, x_C, xU)
    assert W == pytest.approx(closed, rel=2e-4)
    assert W > 0


@pytest.mark.parametrize("dof", DOF)
def test_sliding_and_reverse_sliding(lime, dof):
    lab = loaded_lab(lime, 50e-9)
    L = limits(lab, lime)
    X_C, x_C = L[DOF[dof][2]], L[DOF[dof][3]]
    n = 3000
    path = cycle(0.0, 2.0 * x_C, 2.0 * x_C - 3.0 * x_C, n=n)
    r, X = drive_dof(lab, dof, path)
    assert X[:n].max() == pytest.approx(X_C, rel=1e-12)              # sliding at the limit
    assert np.all(np.abs(X) <= X_C * (1 + 1e-12))
    assert r.slip[dof][n - 1] == "sliding"
    # unloading from sliding reaches -X_C after 2 x_C (spec Sect. 5.3)
    k = np.argmax(X[n:] <= -X_C * (1 - 1e-9))
    assert path[n + k] == pytest.approx(2 * x_C - 2 * x_C, abs=x_C * 3.0 / n * 1.01)
    # a full cycle between the sliding plateaus dissipates the closed-form amount
    lab2 = loaded_lab(lime, 50e-9)
    r2, _ = drive_dof(lab2, dof, cycle(0.0, 2 * x_C, -2 * x_C, 2 * x_C, n=4000))
    W = r2.dissipated[dof][-1] - r2.dissipated[dof][3999]
    assert W == pytest.approx(masing.symmetric_loop_energy(DOF[dof][5], X_C, x_C, 2 * x_C), rel=1e-3)


@pytest.mark.parametrize("dof", DOF)
def test_initial_stiffness_and_limit_ratio(lime, dof):
    lab = loaded_lab(lime, 50e-9)
    L = limits(lab, lime)
    X_C, x_C = L[DOF[dof][2]], L[DOF[dof][3]]
    eps = 1e-6 * x_C
    _, X = drive_dof(lab, dof, [eps])
    m = lime
    r_K, FN, FH = L["r_K"], 50e-9, L["F_H"]
    k0 = {"tangential": tangential.initial_tangential_stiffness(m.G_tangential, r_K),      # Eq. 21
          "rolling": rolling.initial_rolling_stiffness(FN, FH, m.G, m.nu, m.kappa_A, m.p_f) * m.r,  # Eq. 33 x r
          "twisting": twisting.initial_torsional_stiffness(m.G, r_K)}[dof]                   # Eq. 45
    assert X[0] / eps == pytest.approx(k0, rel=1e-4)
    ratio = {"tangential": 1.5, "rolling": 3.0, "twisting": 3.0}[dof]                      # Eqs. 27, 34, 52
    assert x_C / (X_C / k0) == pytest.approx(ratio, rel=1e-9)


def test_rolling_moment_and_force_forms(lime):
    m = lime
    for FN in FN_LEVELS:
        FH = (1 + m.kappa) * m.F_H0 + m.kappa * FN
        r_K = math.sqrt((FN + FH) / (math.pi * m.kappa_A * m.p_f))
        FR = rolling.rolling_force_limit(FN, FH, r_K, m.r)
        assert FR == pytest.approx(rolling.rolling_force_limit_linear(FN, m.F_H0, m.kappa, m.kappa_A, m.p_f, m.r), rel=1e-12)  # Eq. 35 = 36 (R5)
        assert rolling.rolling_moment_limit(FN, FH, r_K) == pytest.approx(FR * m.r, rel=1e-12)      # Eq. 37
        gC = rolling.critical_rolling_angle(FN, FH, m.G, m.nu, m.kappa_A, m.p_f, m.r)
        k0 = rolling.initial_rolling_stiffness(FN, FH, m.G, m.nu, m.kappa_A, m.p_f)
        assert gC == pytest.approx(3 * FR / k0, rel=1e-12)                                       # Sect. 3.4
        phiC = twisting.critical_twist_angle(FN, FH, m.mu_i, m.G, r_K)
        assert phiC == pytest.approx(twisting.critical_twist_angle_closed(m.mu_i, m.kappa_A, m.p_f, m.G), rel=1e-12)  # Eq. 51
        MtoC = twisting.twisting_moment_limit(FN, FH, m.mu_i, r_K)
        assert phiC == pytest.approx(3 * MtoC / twisting.initial_torsional_stiffness(m.G, r_K), rel=1e-12)  # Eq. 52
        # Eq. 48 inverts Eq. 49
        phi = np.linspace(0, phiC, 9)
        M = twisting.first_loading_moment(phi, MtoC, phiC)
        assert np.allclose(twisting.twist_angle(M, MtoC, phiC), phi, rtol=1e-9, atol=1e-12 * phiC)
        # Eq. 44 is the slope of Eq. 49
        d = 1e-7 * phiC
        slope = (twisting.first_loading_moment(0.5 * phiC + d, MtoC, phiC) - twisting.first_loading_moment(0.5 * phiC, MtoC, phiC)) / d
        Mh = twisting.first_loading_moment(0.5 * phiC, MtoC, phiC)
        assert slope == pytest.approx(twisting.torsional_stiffness(Mh, MtoC, m.G, r_K), rel=1e-5)
        # Eq. 19 and Eq. 31 are the slopes of Eqs. 28 and 38
        FTC = tangential.coulomb_limit(FN, FH, m.mu_i)
        dC = tangential.limit_displacement(FTC, m.G_star, r_K)
        x = 0.4 * dC
        e = 1e-7 * dC
        s = (tangential.first_loading_force(x + e, FTC, dC) - tangential.first_loading_force(x, FTC, dC)) / e
        assert s == pytest.approx(tangential.tangential_stiffness(x, dC, m.G_star, r_K), rel=1e-5)
        g = 0.4 * gC
        e = 1e-7 * gC
        s = (rolling.first_loading_force(g + e, FR, gC) - rolling.first_loading_force(g, FR, gC)) / e
        assert s == pytest.approx(rolling.rolling_stiffness(g, gC, FN, FH, m.G, m.nu, m.kappa_A, m.p_f), rel=1e-5)


@pytest.mark.parametrize("dof", DOF)
def test_nested_cycles_close(lime, dof):
    """Extended Masing memory: an inner loop closes on the branch it left."""
    lab = loaded_lab(lime, 50e-9)
    L = limits(lab, lime)
    x_C = L[DOF[dof][3]]
    n = 2000
    # outer unload from U = 0.8, inner loop -0.2 -> 0.3 -> -0.2, then continue to -0.8
    path = cycle(0.0, 0.8 * x_C, -0.2 * x_C, 0.3 * x_C, -0.2 * x_C, -0.8 * x_C, n=n)
    _, X = drive_dof(lab, dof, path)
    ref_lab = loaded_lab(lime, 50e-9)
    _, Xref = drive_dof(ref_lab, dof, cycle(0.0, 0.8 * x_C, -0.8 * x_C, n=n))
    assert X[-1] == pytest.approx(Xref[-1], rel=1e-9)          # back on the outer branch
    assert X[-1] == pytest.approx(-X[n - 1], rel=1e-9)         # at its symmetric end point
    assert X[4 * n - 1] == pytest.approx(X[2 * n - 1], rel=1e-9)  # the inner loop closed


@pytest.mark.parametrize("dof", DOF)
def test_memory_overflow_stays_continuous(lime, dof):
    lab = loaded_lab(lime, 50e-9)
    x_C = limits(lab, lime)[DOF[dof][3]]
    pts = [0.0, 0.9]
    for k in range(8):      # more nested reversals than the memory holds
        pts.append(pts[-1] - (-1) ** k * 0.9 / (k + 2))
    path = cycle(*[p * x_C for p in pts], n=400)
    _, X = drive_dof(lab, dof, path)
    X_C = limits(lab, lime)[DOF[dof][2]]
    assert np.all(np.isfinite(X)) and np.all(np.abs(X) <= X_C * (1 + 1e-12))
    # continuity: no step changes X by more than the initial stiffness times the step
    k0 = X_C / x_C * 3.0
    assert np.all(np.abs(np.diff(X)) <= k0 * np.abs(np.diff(path)) * 1.001)


def test_mu_zero_gives_no_friction(lime):
    m = lime.with_(mu_i=0.0)
    lab = loaded_lab(m, 50e-9)
    r = lab.drive(h=np.full(50, lab.hist[0]), delta=np.linspace(0, 1e-10, 50),
                  phi=np.linspace(0, 1e-2, 50))
    assert np.all(r.F_T == 0) and np.all(r.M_to == 0)
    assert np.all(r.limit("F_TC") == 0)


def test_changing_normal_force_keeps_mobilisation(lime):
    """O4: when F_N changes at fixed displacement, X follows the limit at constant X/X_C."""
    m = lime
    lab = loaded_lab(m, 125e-9)
    L = limits(lab, m)
    r1, X1 = drive_dof(lab, "tangential", np.linspace(0, 0.5 * L["delta_C"], 50))
    chi1 = X1[-1] / L["F_TC"]
    # unload the normal force to 20 nN (inside the elastic domain) at fixed tangential displacement
    r2 = lab.drive(F_N=np.linspace(125e-9, 20e-9, 30), delta=np.full(30, 0.5 * L["delta_C"]))
    assert np.all(np.abs(r2.F_T) <= r2.limit("F_TC") * (1 + 1e-12))
    assert r2.F_T[-1] / r2.limit("F_TC")[-1] == pytest.approx(chi1, rel=1e-12)
    # the force changes continuously with F_N
    assert np.all(np.abs(np.diff(r2.F_T)) < 0.1 * L["F_TC"])


def test_detachment_resets_friction(lime):
    lab = loaded_lab(lime, 50e-9)
    L = limits(lab, lime)
    lab.drive(h=np.full(10, lab.hist[0]), delta=np.linspace(0, 0.5 * L["delta_C"], 10))
    r = lab.drive(h=np.linspace(lab.hist[0], -2e-9, 50), delta=np.full(50, 0.5 * L["delta_C"]))
    assert r.branch[-1] == "detached" and r.F_T[-1] == 0.0
    assert np.all(lab.hist[8:] == 0.0)


def test_2d_path_is_isotropic_and_bounded(lime):
    lab = loaded_lab(lime, 50e-9)
    L = limits(lab, lime)
    dC = L["delta_C"]
    t = np.linspace(0, 6 * np.pi, 3000)
    rad = np.minimum(t / (2 * np.pi), 1.0) * 1.5 * dC
    path = np.column_stack([rad * np.cos(t), rad * np.sin(t)])
    r = lab.drive(h=np.full(len(t), lab.hist[0]), delta=path)
    mag = np.hypot(r.F_T[:, 0], r.F_T[:, 1])
    assert np.all(mag <= L["F_TC"] * (1 + 1e-12))
    assert mag[-1] == pytest.approx(L["F_TC"], rel=1e-6)      # circling beyond the limit: sliding
    # frame independence: a rotated straight path gives the rotated force
    for ang in (0.0, 0.7, 2.0):
        lab2 = loaded_lab(lime, 50e-9)
        s = cycle(0, 0.6 * dC, -0.3 * dC, n=300)
        p2 = np.column_stack([s * math.cos(ang), s * math.sin(ang)])
        r2 = lab2.drive(h=np.full(len(s), lab2.hist[0]), delta=p2)
        lab1 = loaded_lab(lime, 50e-9)
        r1 = lab1.drive(h=np.full(len(s), lab1.hist[0]), delta=s)
        assert np.allclose(r2.F_T[:, 0], r1.F_T * math.cos(ang), rtol=1e-9, atol=1e-20)
        assert np.allclose(r2.F_T[:, 1], r1.F_T * math.sin(ang), rtol=1e-9, atol=1e-20)


def test_layout_1_upgrade_leaves_other_widths_and_refuses_bad_depths():
    from adhesio.contact.tomas import history as H
    from adhesio.contact.tomas.masing import upgrade_layout_1
    hm = np.arange(12.0).reshape(2, 6)
    assert np.array_equal(upgrade_layout_1(hm.copy()), hm)
    row = np.zeros((1, H.NHIST))
    row[0, H.TANGENTIAL + H.MS_N] = 2
    row[0, H.TANGENTIAL + H.VECTOR_STACK:H.TANGENTIAL + H.VECTOR_STACK + 4] = [0.5, 0.4, -0.2, -0.1]
    up = upgrade_layout_1(row.copy())
    # newest first; d_1 = -d_0 = +1 (s_1 > 0: the first reversal headed down, the second up)
    assert list(up[0, H.TANGENTIAL + H.VECTOR_STACK:H.TANGENTIAL + H.VECTOR_STACK + 4]) == [-0.2, -0.1, 0.5, 0.4]
    assert up[0, H.TANGENTIAL + H.MS_N] == 2.0
    row[0, H.ROLLING + H.MS_N] = 7
    with pytest.raises(ValueError, match="depth"):
        upgrade_layout_1(row)
