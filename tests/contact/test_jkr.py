"""JKR two-body case file (LAMMPS unittest/granular style): one contact driven through approach,
load, unload, pull-off, slide, roll and twist with prescribed kinematics, the njit step called
directly on a 1-row table and a flat history; closed-form JKR checks (J1-J8 of
adhesio.contact.peers.jkr), tight regression values and the energy ledger of closed loops."""
from __future__ import annotations

import math

import numpy as np
import pytest

from adhesio.contact.peers import jkr as J
from adhesio.contact.peers.hertz_mindlin import HM_NHIST, HM_NOUT, hm_contact_array, hm_parameters
from adhesio.errors import ParameterError

E, NU, MU, W = 1e8, 0.3, 0.3, 0.05
R = 5e-5            # R* of two spheres of radius 1e-4 m
M = 5.2e-9          # m* [kg]
EE = E / (2 * (1 - NU ** 2))
A_S, D_S, F_S = J.scales(EE, W, R)
DC = J.critical_overlap(EE, W, R)


class Contact:
    """One contact row: a 1-row table, a flat history, the 16 results of the last step."""

    def __init__(self, **kw):
        args = dict(E1=E, nu1=NU, E2=E, nu2=NU, mu=MU, restitution=1.0, adhesion_work=W)
        args.update(kw)
        self.tab = J.jkr_parameters(**args).reshape(1, -1)
        self.hist = np.zeros(3 + J.JKR_NHIST)  # a row at an offset: the kernel must use `row`
        self.row = 3
        self.sc = np.zeros(64)
        self.live = 0
        self.n = (1.0, 0.0, 0.0)

    def step(self, h, vn=0.0, vt=(0.0, 0.0, 0.0), wr=(0.0, 0.0, 0.0), wn=0.0, dt=1e-7, reff=R):
        r = J.jkr_step(self.tab, 0, self.sc, self.hist, self.row, self.live, h, reff, M, *self.n, vn,
                       *vt, *wr, wn, dt)
        self.live = 1
        return np.array(r)

    def h(self, col):
        return self.hist[self.row + col]

    def attach(self):
        """A formed neck (as after an approach to positive overlap)."""
        self.hist[self.row + J.JH_STATE] = J.CONTACT


def test_scales_and_critical_points_closed_form():
    assert DC == pytest.approx(-0.75 * D_S, rel=1e-14, abs=0)
    assert DC == pytest.approx(-0.75 * (math.pi ** 2 * W ** 2 * R / EE ** 2) ** (1 / 3), rel=1e-14, abs=0)
    # the break is where d delta / da = 0 (J5), the pull-off the minimum of F_e (J3)
    ab = (math.pi * W * R ** 2 / (8 * EE)) ** (1 / 3)
    assert J.overlap_of_radius(ab, EE, W, R) == pytest.approx(DC, rel=1e-13, abs=0)
    ac = (9 * math.pi * W * R ** 2 / (8 * EE)) ** (1 / 3)
    assert J.force_of_radius(ac, EE, W, R) == pytest.approx(-1.5 * math.pi * W * R, rel=1e-13, abs=0)
    assert J.pull_off_force(W, R) == -1.5 * math.pi * W * R
    for a in (0.9 * ac, 1.1 * ac, 0.6 * A_S, 3 * A_S):
        assert J.force_of_radius(a, EE, W, R) > J.pull_off_force(W, R)
    # dU/d delta = F_e along the branch (J6)
    for a in (0.7 * A_S, 1.3 * A_S, 5 * A_S):
        da = 1e-6 * a
        dU = J.energy_of_radius(a + da, EE, W, R) - J.energy_of_radius(a - da, EE, W, R)
        dd = J.overlap_of_radius(a + da, EE, W, R) - J.overlap_of_radius(a - da, EE, W, R)
        assert dU / dd == pytest.approx(J.force_of_radius(a, EE, W, R), rel=1e-8, abs=0)
    # J7 against the literature's 7.09 w^(5/3) R^(4/3) E^(-2/3) (Marshall 2009)
    assert J.hysteresis_loss(EE, W, R) == pytest.approx(7.09 * W ** (5 / 3) * R ** (4 / 3) / EE ** (2 / 3), rel=1e-3, abs=0)
    loss = J.energy_of_radius(0.5 * A_S, EE, W, R) - J.energy_of_radius(2 ** (1 / 3) * A_S, EE, W, R)
    assert J.hysteresis_loss(EE, W, R) == pytest.approx(loss, rel=1e-13, abs=0)


@pytest.mark.parametrize("x", [0.7072, 0.75, 1.0, 2 ** (1 / 6), 1.5, 4.0, 30.0])
def test_force_and_radius_against_closed_form(x):
    """delta(a) -> kernel -> a, F_e(a), U(a): relative 1e-12 (near the break the inversion is
    ill-conditioned, a ~ sqrt(delta - delta_c): 1e-11 there)."""
    a = A_S * x * x
    d = J.overlap_of_radius(a, EE, W, R)
    c = Contact()
    c.attach()
    r = c.step(d)
    tol = 1e-11 if x < 0.75 else 1e-12
    assert c.h(J.JH_A) == pytest.approx(a, rel=tol, abs=0)
    assert r[0] == pytest.approx(J.force_of_radius(a, EE, W, R), rel=tol, abs=1e-13 * F_S)
    assert r[11] == pytest.approx(J.energy_of_radius(a, EE, W, R), rel=tol, abs=1e-13 * F_S * D_S)
    assert c.h(J.JH_STATE) == J.CONTACT and c.h(J.JH_OVERLAP) == d and c.h(J.JH_FORCE) == r[0]


def test_inversion_is_continuous_and_monotone():
    ds = np.concatenate([np.linspace(DC * (1 - 1e-12), 0.0, 3001), np.linspace(0.0, 1e4 * D_S, 3001)[1:]])
    xs = np.array([J.jkr_root(d / D_S) for d in ds])
    assert np.all(np.diff(xs) > 0.0)
    res = xs ** 4 - math.sqrt(2) * xs - ds / D_S
    assert np.max(np.abs(res) / np.maximum(xs ** 4, 1.0)) < 4e-15
    assert J.jkr_root(-0.75) == pytest.approx(2 ** -0.5, rel=1e-7, abs=0)  # the double root


def test_pull_off_force_is_three_halves_pi_w_r():
    ac = (9 * math.pi * W * R ** 2 / (8 * EE)) ** (1 / 3)
    for reff in (R, 2 * R, 0.1 * R):
        a_s, _, _ = J.scales(EE, W, reff)
        ac = (9 * math.pi * W * reff ** 2 / (8 * EE)) ** (1 / 3)
        c = Contact()
        c.attach()
        f = c.step(J.overlap_of_radius(ac, EE, W, reff), reff=reff)[0]
        assert f == pytest.approx(-1.5 * math.pi * W * reff, rel=1e-10, abs=0)
        # and it is the weakest point of the branch
        fs = [c.step(J.overlap_of_radius(ac * (1 + e), EE, W, reff), reff=reff)[0] for e in (-1e-3, 1e-3)]
        assert min(fs) > f


def drive(c, hs, dt=1e-7):
    """Step through overlaps ``hs`` at the speed they imply; returns the (n, 16) results."""
    out = []
    prev = hs[0]
    for h in hs:
        out.append(c.step(h, vn=(h - prev) / dt, dt=dt))
        prev = h
    return np.array(out)


def test_approach_load_unload_pull_off_and_break():
    """The hysteresis loop: no force apart on approach, snap-in at delta = 0, the JKR branch on
    loading and unloading, tension into negative overlap, the break at delta_c, nothing after."""
    n = 4000
    dmax = 6 * D_S
    up = np.linspace(1.5 * DC, dmax, n)
    down = np.linspace(dmax, 1.5 * DC, n)
    c = Contact()
    r_up = drive(c, up)
    apart = up <= 0.0
    assert np.all(r_up[apart] == 0.0)
    k = int(np.argmax(~apart))
    # snap-in: the first touching step is on the branch, near F_e(0) = -(4/3) pi w R*
    assert r_up[k, 0] == pytest.approx(-4 / 3 * math.pi * W * R, rel=1e-2, abs=0)
    # its loss is -U(0) to first order in the step (here dh = 2e-3 delta_s)
    assert r_up[k, 8] == pytest.approx(J.SNAP_IN_LOSS * math.pi * W * A_S ** 2, rel=2e-3, abs=0)
    assert np.all(r_up[k + 1:, 8] == 0.0)  # elastic: nothing else dissipated
    r_dn = drive(c, down)
    # loading and unloading run on one curve: F(delta) the same both ways
    np.testing.assert_allclose(r_dn[::-1, 0][~apart], r_up[~apart, 0], rtol=1e-12, atol=1e-12 * F_S)
    # in tension at negative overlap until delta_c, then nothing
    neck = down > DC
    assert np.all(r_dn[neck & (down < 0), 0] < 0.0)
    assert np.all(r_dn[~neck, 0] == 0.0) and c.h(J.JH_STATE) == J.APART
    assert r_dn[neck, 0].min() == pytest.approx(-1.5 * math.pi * W * R, rel=1e-6, abs=0)
    last = int(np.flatnonzero(neck)[-1])
    # the last contact force is near the break force -(5/6) pi w R*, approached from below
    # with a square-root singularity (here dh = 2e-3 delta_s before delta_c)
    assert -0.95 < r_dn[last, 0] / (math.pi * W * R) < -5 / 6
    assert r_dn[last + 1, 8] == pytest.approx(J.BREAK_LOSS * math.pi * W * A_S ** 2, rel=0.05, abs=0)
    # re-approach from below delta_c: still nothing until contact
    r_re = drive(c, np.linspace(1.2 * DC, -1e-3 * D_S, 50))
    assert np.all(r_re == 0.0)
    assert c.step(1e-6 * D_S)[0] < 0.0  # touching again


@pytest.mark.parametrize("e", [1.0, 0.5])
def test_energy_ledger_closes_over_the_hysteresis_loop(e):
    """Work done on the contact over approach-contact-pull-off (trapezoid on the kernel's force)
    = dissipation reported = the JKR hysteresis loss (J7) plus the damping; >= 0 every step;
    between the jumps the stored energy changes by the work done."""
    n = 20000
    dt = 1e-7
    dmax = 3 * D_S
    hs = np.concatenate([np.linspace(1.2 * DC, dmax, n), np.linspace(dmax, 1.2 * DC, n)[1:]])
    c = Contact(restitution=e)
    r = drive(c, hs, dt)
    F, Wd, Eel = r[:, 0], r[:, 8], r[:, 11]
    assert np.all(r[:, 8:11] >= 0.0)
    work = np.sum(0.5 * (F[1:] + F[:-1]) * np.diff(hs))
    loss = J.hysteresis_loss(EE, W, R)
    dissipated = Wd.sum()
    if e == 1.0:  # the snap-in and break losses are exact to first order in the step
        assert dissipated == pytest.approx(loss, rel=1e-4, abs=0)  # dh = 2e-4 delta_s: 4e-5
    else:
        assert dissipated > 1.05 * loss
    assert work == pytest.approx(dissipated, rel=1e-5, abs=0)
    assert Eel[-1] == 0.0
    # every step, the jumps included: dE_el = F dh (trapezoid) - dissipation (the damping's
    # F_d dh against eta_n v_n^2 dt: 3e-6 of the loss over the loop)
    dW = 0.5 * (F[1:] + F[:-1]) * np.diff(hs) - Wd[1:]
    dE = np.diff(Eel)
    assert np.sum(np.abs(dE - dW)) < 2e-5 * loss


def test_zero_adhesion_is_hertz_mindlin():
    """w = 0: normal force, damping, Mindlin spring and Coulomb cap are hm_contact's."""
    p = hm_parameters(E, NU, E, NU, MU, 0.4)
    c = Contact(adhesion_work=0.0, restitution=0.4)
    hm_row = np.zeros(HM_NHIST)
    out = np.zeros(HM_NOUT)
    assert c.step(-1e-9)[0] == 0.0  # apart: nothing
    for k, (d, vn, vt) in enumerate([(1e-8, 0.01, (0, 2e-3, 0)), (2e-8, 0.02, (0, 3e-3, 1e-3)),
                                     (3e-8, 0.0, (0, 1e-1, 0)), (2.5e-8, -0.01, (0, -1e-1, 0))]):
        hm_contact_array(p, hm_row, d, R, M, np.array([1.0, 0, 0]), vn, np.array(vt), np.zeros(3), 1e-7, out)
        r = c.step(d, vn=vn, vt=vt)
        np.testing.assert_allclose(r[:4], out[:4], rtol=1e-12, atol=1e-20)
        np.testing.assert_allclose(r[8:12], out[8:12], rtol=1e-12, atol=1e-30)
        assert c.h(J.JH_A) == pytest.approx(math.sqrt(R * d), rel=1e-15, abs=0)
    # the Hertz law itself
    assert c.step(1e-8)[0] == pytest.approx(4 / 3 * EE * math.sqrt(R) * 1e-8 ** 1.5, rel=1e-13, abs=0)


def test_slide_coulomb_cap_on_the_total_force_with_the_adhesive_load():
    """Sliding in tension: |F_T| <= mu (F_N + 3 pi w R*) for the total (spring + damping) force,
    reached while sliding; the slip dissipates mu F_load per unit slip."""
    c = Contact(restitution=0.3)
    c.attach()
    d = -0.3 * D_S  # a neck in tension
    v, dt = 0.05, 1e-7
    caps, forces, wf = [], [], 0.0
    for k in range(400):
        r = c.step(d, vt=(0.0, v * math.cos(0.01 * k), v * math.sin(0.01 * k)), dt=dt)
        cap = MU * (r[0] + 3 * math.pi * W * R)
        caps.append(cap)
        forces.append(np.linalg.norm(r[1:4]))
        wf += r[9]
    assert r[0] < 0.0
    caps, forces = np.array(caps), np.array(forces)
    assert np.all(forces <= caps * (1 + 1e-12))
    assert forces[-1] == pytest.approx(caps[-1], rel=1e-12, abs=0)
    # the spring is held at the limit and rotated with the path: dissipation ~ cap * slip
    assert wf == pytest.approx(caps[-1] * v * dt * 400, rel=0.05, abs=0)
    assert np.linalg.norm(c.hist[c.row + J.JH_S:c.row + J.JH_S + 3]) * 8 * c.tab[0, J.J_G] * c.h(J.JH_A) <= caps[-1] * (1 + 1e-12)


def test_tangential_spring_is_mindlin_with_the_jkr_radius_and_objective():
    c = Contact()
    c.attach()
    d = 2 * D_S
    c.step(d, vt=(0, 1e-4, 0), dt=1e-7)  # s = 1e-11 m, far below the cap
    a = c.h(J.JH_A)
    kt = 8 * c.tab[0, J.J_G] * a
    r = c.step(d, dt=1e-7)
    assert r[2] == pytest.approx(kt * 1e-11, rel=1e-12, abs=0) and r[1] == 0.0
    assert r[11] == pytest.approx(J.energy_of_radius(a, EE, W, R) + 0.5 * kt * 1e-22, rel=1e-12, abs=0)
    # the normal turns by 90 degrees about z: s is rotated into the new plane, its length kept
    c.n = (math.cos(0.3), math.sin(0.3), 0.0)
    c.step(d, dt=1e-7)
    s = c.hist[c.row + J.JH_S:c.row + J.JH_S + 3]
    assert np.dot(s, c.n) == pytest.approx(0.0, abs=1e-25)
    assert np.linalg.norm(s) == pytest.approx(1e-11, rel=1e-12, abs=0)


def test_rolling_spring_dashpot_slider():
    kr, gr, mur = 50.0, 0.0, 0.05
    c = Contact(rolling_stiffness=kr, rolling_damping=gr, rolling_friction=mur)
    c.attach()
    d, dt, om = 2 * D_S, 1e-7, 1e3
    r = c.step(d, wr=(0.0, 0.0, om), dt=dt)
    xi = R * om * dt
    assert r[6] == pytest.approx(R * kr * xi, rel=1e-12, abs=0)  # M = R* k_r xi, xi = R* theta
    assert r[11] - J.energy_of_radius(c.h(J.JH_A), EE, W, R) == pytest.approx(0.5 * kr * xi ** 2, rel=1e-9, abs=0)
    load = r[0] + 3 * math.pi * W * R
    for _ in range(3000):
        r = c.step(d, wr=(0.0, 0.0, 50.0), dt=dt)
    assert np.linalg.norm(r[4:7]) == pytest.approx(R * mur * load, rel=1e-12, abs=0)  # at the limit
    assert r[10] > 0.0
    off = Contact()
    off.attach()
    assert np.all(off.step(d, wr=(0.0, 0.0, 50.0))[4:7] == 0.0)


def test_twisting_marshall():
    c = Contact(twisting_friction=MU, restitution=0.5)
    c.attach()
    d, dt = 2 * D_S, 1e-7
    r0 = c.step(d, wn=1e-3, dt=dt)
    a = c.h(J.JH_A)
    kt = 8 * c.tab[0, J.J_G] * a
    # k_w phi + gamma_w w_n; gamma_w = eta_t a^2 / 2
    gn = c.tab[0, J.J_DAMP] * math.sqrt(2 * EE * a * M)
    gw = 0.5 * gn * c.tab[0, J.J_GTR] * a * a
    assert r0[7] == pytest.approx(0.5 * kt * a * a * 1e-3 * dt + gw * 1e-3, rel=1e-12, abs=0)
    for _ in range(2000):
        r = c.step(d, wn=100.0, dt=dt)
    load = r[0] + 3 * math.pi * W * R
    assert r[7] == pytest.approx(MU * 2 / 3 * a * load, rel=1e-12, abs=0)
    assert r[10] > 0.0


def test_regression_values():
    """A scripted load-slide-roll-twist path (normal not along an axis): tight regression values
    of this kernel (rel 1e-12), themselves checked against the closed forms (J1-J8)."""
    kr, gr = 20.0, 1e-6
    c = Contact(restitution=0.7, rolling_stiffness=kr, rolling_damping=gr, rolling_friction=0.1,
                twisting_friction=0.2)
    c.n = (0.6, 0.8, 0.0)
    dt, vn, om, wn = 1e-7, 0.01, 2.0, 3.0
    hs = np.linspace(0.0, 2 * D_S, 11)[1:]
    out, vts = [], []
    for k, h in enumerate(hs):
        vts.append((-0.8e-3, 0.6e-3, 1e-3 * k))
        out.append(c.step(h, vn=vn, vt=vts[-1], wr=(0.0, 0.0, om), wn=wn, dt=dt))
    r = out[-1]
    got = [r[0], np.linalg.norm(r[1:4]), np.linalg.norm(r[4:7]), r[7], sum(o[8] for o in out), r[11]]
    np.testing.assert_allclose(got, REGRESSION, rtol=1e-12)
    # the closed forms, all below their Coulomb limits
    a = c.h(J.JH_A)
    assert J.overlap_of_radius(a, EE, W, R) == pytest.approx(hs[-1], rel=1e-12, abs=0)
    tab = c.tab[0]
    gn = tab[J.J_DAMP] * math.sqrt(2 * EE * a * M)
    gt = gn * tab[J.J_GTR]
    kt = 8 * tab[J.J_G] * a
    assert r[0] == pytest.approx(J.force_of_radius(a, EE, W, R) + gn * vn, rel=1e-12, abs=0)
    s = dt * np.sum(vts, axis=0)
    np.testing.assert_allclose(r[1:4], kt * s + gt * np.array(vts[-1]), rtol=1e-12)
    xi = R * om * dt * len(hs)
    assert r[6] == pytest.approx(R * (kr * xi + gr * R * om), rel=1e-12, abs=0)
    phi = wn * dt * len(hs)
    assert r[7] == pytest.approx(0.5 * kt * a * a * phi + 0.5 * gt * a * a * wn, rel=1e-12, abs=0)
    assert r[11] == pytest.approx(J.energy_of_radius(a, EE, W, R) + 0.5 * kt * s @ s + 0.5 * kr * xi ** 2
                                  + 0.25 * kt * a * a * phi ** 2, rel=1e-12, abs=0)
    # dissipation: the analytic snap-in (a fresh row already touching), then the dashpots
    ak = [A_S * J.jkr_root(h / D_S) ** 2 for h in hs]
    gnk = [tab[J.J_DAMP] * math.sqrt(2 * EE * x * M) for x in ak]
    wd = J.SNAP_IN_LOSS * math.pi * W * A_S ** 2 + sum(
        g * vn ** 2 * dt + g * tab[J.J_GTR] * np.dot(v, v) * dt for g, v in zip(gnk, vts))
    assert sum(o[8] for o in out) == pytest.approx(wd, rel=1e-12, abs=0)
    wr = sum(gr * (R * om) ** 2 * dt + 0.5 * g * tab[J.J_GTR] * x * x * wn ** 2 * dt for g, x in zip(gnk, ak))
    assert sum(o[10] for o in out) == pytest.approx(wr, rel=1e-12, abs=0)


# F_N [N], |F_T| [N], |M_R| [N m], M_to [N m], sum W_damp [J], E_el [J] of test_regression_values
REGRESSION = [2.399980215343531e-05, 4.112624389178894e-06, 1.0500000000000003e-13,
              1.3935258079888282e-14, 5.911803040667876e-13, -1.5171649435768425e-13]


def test_material_validation_and_mixing():
    from adhesio.dem.laws.jkr import JKR, JKRLaw

    with pytest.raises(ParameterError, match="adhesion_work"):
        JKR(E=E, nu=NU, mu=MU, adhesion_work=-1.0, max_radius=1e-4)
    with pytest.raises(ParameterError, match="max_radius"):
        JKR(E=E, nu=NU, mu=MU, adhesion_work=W)
    with pytest.raises(ParameterError, match="rolling_stiffness"):
        JKR(E=E, nu=NU, mu=MU, rolling_friction=0.1)
    with pytest.raises(ParameterError, match="nu"):
        JKR(E=E, nu=0.6, mu=MU)
    a = JKR(E=E, nu=NU, mu=0.2, adhesion_work=0.04, max_radius=1e-4)
    b = JKR(E=2 * E, nu=NU, mu=0.4, adhesion_work=0.01, max_radius=2e-4, restitution=0.5)
    row, cut = JKRLaw.pack(a, b)
    assert row[J.J_W] == pytest.approx(0.02, rel=1e-15, abs=0)  # geometric mean
    assert row[J.J_MU] == pytest.approx(0.3, rel=1e-15, abs=0)
    assert row[J.J_E] == pytest.approx(1 / ((1 - NU ** 2) / E + (1 - NU ** 2) / (2 * E)), rel=1e-15, abs=0)
    assert cut == pytest.approx(2 * abs(J.critical_overlap(row[J.J_E], 0.02, 2e-4)), rel=1e-14, abs=0)
    row_w, cut_w = JKRLaw.pack(a, a, True)  # a rigid wall
    assert row_w[J.J_E] == pytest.approx(E / (1 - NU ** 2), rel=1e-15, abs=0)
    assert JKRLaw.pack(a, JKR(E=E, nu=NU, mu=0.2))[1] == 0.0  # one side not adhesive: no neck
    assert JKRLaw.stiffness(row_w, 1e-4, 1e-9, 0.01, None) >= 2 * row_w[J.J_E] * math.sqrt(1e-4 * 1e-6)


# ---- through the engine (the law registered as "jkr")

RP, RHO = 1e-4, 2500.0


def _engine_pair(gap, v_rel, restitution=1.0, dt=2e-8):
    from adhesio.dem import ContactModel, ParticleState, Simulation
    from adhesio.dem.laws.jkr import JKR

    law = JKR(E=E, nu=NU, mu=MU, adhesion_work=W, restitution=restitution, max_radius=RP)
    st = ParticleState.spheres([[0, 0, 0], [2 * RP + gap, 0, 0]], RP, RHO,
                               v=[[0.5 * v_rel, 0, 0], [-0.5 * v_rel, 0, 0]])
    return Simulation(st, ContactModel([law]), gravity=(0, 0, 0), energy_every=1, dt=dt)


@pytest.mark.parametrize("wall", [False, True])
def test_engine_pull_off_and_break_quasi_static(wall):
    """Positions set by hand (v = 0): no force on approach until contact, then the JKR branch;
    separating, the weakest point is -(3/2) pi w R* and the neck breaks at delta_c (two spheres,
    R* = r/2, and a sphere on a wall of its material, R* = r)."""
    from adhesio.dem import ContactModel, ParticleState, PlaneWall, Simulation
    from adhesio.dem.laws import by_name
    from adhesio.dem.laws.jkr import JKR

    assert by_name("jkr").name == "jkr"
    if wall:
        law = JKR(E=E, nu=NU, mu=MU, adhesion_work=W, max_radius=RP)
        sim = Simulation(ParticleState.spheres([[0, 0, RP]], RP, RHO), ContactModel([law]),
                         walls=[PlaneWall((0, 0, 0), (0, 0, 1))], gravity=(0, 0, 0))
    else:
        sim = _engine_pair(0.0, 0.0)
    st, cl = sim.state, sim.contacts
    reff = RP if wall else 0.5 * RP
    a_s, d_s, f_s = J.scales(EE, W, reff)
    dc = J.critical_overlap(EE, W, reff)
    # the range: 2 |delta_c| at R* = max_radius (the particle-wall contact of the largest particle)
    assert sim.model.max_cutoff == pytest.approx(2 * abs(J.critical_overlap(EE, W, RP)), rel=1e-14, abs=0)

    def force(h):
        if wall:
            st.x[0, 2] = RP - h
        else:
            st.x[int(np.flatnonzero(st.id == 1)[0]), 0] = 2 * RP - h
        sim.compute_forces()
        rows = [c for c in range(cl.n_active) if cl.hist[c, J.JH_STATE] == J.CONTACT]
        return cl.hist[rows[0], J.JH_FORCE] if rows else 0.0

    assert all(force(h) == 0.0 for h in np.linspace(1.5 * dc, -1e-3 * abs(dc), 20))  # no neck yet
    for h in np.linspace(1e-3 * abs(dc), 3 * abs(dc), 20):  # touch, load
        f = force(h)
    assert f == pytest.approx(J.force_of_radius(a_s * J.jkr_root(h / d_s) ** 2, EE, W, reff), rel=1e-9, abs=0)
    ac = (9 * math.pi * W * reff ** 2 / (8 * EE)) ** (1 / 3)  # the pull-off radius (J3)
    hc = J.overlap_of_radius(ac, EE, W, reff)
    assert hc < 0.0
    assert force(hc) == pytest.approx(-1.5 * f_s, rel=1e-9, abs=0)
    assert force(0.5 * (dc + hc)) > -1.5 * f_s
    assert force(dc * (1 - 1e-6)) == pytest.approx(-5 / 6 * f_s, rel=1e-2, abs=0)
    assert force(dc * (1 + 1e-6)) == 0.0  # broken
    assert force(0.5 * dc) == 0.0  # and not formed again at negative overlap


@pytest.mark.parametrize("restitution", [1.0, 0.6])
def test_engine_collision_dissipates_the_jkr_hysteresis(restitution):
    """A head-on collision at 0.2 m/s (v dt = 0.07 |delta_c|): the pair rebounds; the energy
    dissipated is the JKR hysteresis loss (J7) plus the damping; the kinetic energy lost and
    the engine's energy balance agree with it."""
    sim = _engine_pair(1e-8, 0.2, restitution)
    sim.run(4000)
    e = sim.energy
    loss = J.hysteresis_loss(EE, W, 0.5 * RP)
    x = sim.state.by_id("x")
    assert x[1, 0] - x[0, 0] - 2 * RP > 2 * abs(J.critical_overlap(EE, W, RP))  # apart, out of range
    assert all(sim.contacts.hist[c, J.JH_STATE] == J.APART for c in range(sim.contacts.n_active))
    diss = e["dissipated_damping"][-1] + e["dissipated_friction"][-1]
    lost = e["kinetic"][0] - e["kinetic"][-1]
    if restitution == 1.0:  # measured: 5e-5 (first order in the step)
        assert e["dissipated_damping"][-1] == pytest.approx(loss, rel=1e-3, abs=0)
    else:
        assert diss > 10 * loss
    assert lost == pytest.approx(diss, rel=3e-3, abs=0)  # measured: 1.2e-3, 6e-4
    assert max(abs(b) for b in e["balance_error"]) < 3e-3 * diss
    assert e["elastic"][-1] == 0.0 and min(e["elastic"]) < 0.0
