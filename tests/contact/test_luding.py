"""Luding (2008) hysteretic linear contact, a two-body case file (LAMMPS unittest/granular
style): one contact driven with prescribed kinematics by calling the njit kernel directly on a
1-row table and a flat history.  Closed forms of every branch, continuity at every branch
change, pull-off, the plastic flow limit, sliding/rolling/twisting at their Coulomb limits,
dissipation = area of the force-overlap loop, the energy ledger, the material and its mixing."""
from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest

from adhesio.contact.peers import luding as L
from adhesio.errors import ParameterError

#: the material, mixing and engine tests need the engine's law registry (adhesio.dem.laws)
needs_laws = pytest.mark.skipif(importlib.util.find_spec("adhesio.dem.laws.base") is None,
                                reason="the engine's law registry adhesio.dem.laws is not in this checkout")

K1, KP, KC, PHI, MU = 1e3, 5e3, 500.0, 0.05, 0.5   # [N/m], [N/m], [N/m], [-], [-]
R = 1e-4                                           # R* [m]
DP = KP / (KP - K1) * PHI * 2 * R                  # delta_p = 1.25e-5 m
KT = 2.0 / 7.0 * K1
REL = 1e-12
#: the unit roundoff of a float64 (the kernels are compiled with fastmath: a product may be
#: contracted or reassociated, another way on another CPU)
EPS = np.finfo(float).eps


def k2_of(m):
    return KP if m >= DP else K1 + (KP - K1) * m / DP


def dmin_of(m, kc=KC):
    k2 = k2_of(m)
    return (k2 - K1) / (k2 + kc) * m


def dmax_through(h, kc=KC):
    """delta_max of the k_2 branch through (h, -kc h), by numpy's polynomial roots (not the
    kernel's closed form): k_2(m) h - (k_2(m) - k1) m + kc h = 0, k_2(m) = k1 + a m."""
    a = (KP - K1) / DP
    r = np.roots([-a, a * h, (K1 + kc) * h])
    return float(max(r.real))


class Contact:
    """One contact: a 1-row table, a flat history, the normal along x unless given."""

    def __init__(self, kc=KC, kp=KP, mu=MU, kt=KT, gamma_n=0.0, gamma_t=0.0, kr=0.0, gamma_r=0.0, mu_r=0.0,
                 ko=0.0, gamma_o=0.0, mu_o=0.0, reff=R):
        self.tab = L.luding_parameters(K1, kp, kc, PHI, mu, kt, gamma_n, gamma_t, kr, gamma_r, mu_r, ko,
                                       gamma_o, mu_o).reshape(1, -1)
        self.hist = np.zeros(2 * L.LU_NHIST)  # a flat history of two rows; this contact is row 1
        self.row = L.LU_NHIST
        self.reff = reff

    def __call__(self, h, vn=0.0, vt=(0.0, 0.0, 0.0), wr=(0.0, 0.0, 0.0), wrn=0.0, dt=1.0, n=(1.0, 0.0, 0.0)):
        return np.array(L.luding_contact(self.tab, 0, self.hist, self.row, h, self.reff, n[0], n[1], n[2], vn,
                                         vt[0], vt[1], vt[2], wr[0], wr[1], wr[2], wrn, dt))

    def h(self, col):
        return self.hist[self.row + col]

    def walk(self, *points, steps=50):
        """Drive the overlap through ``points`` in ``steps`` equal steps per leg; the outputs."""
        out = []
        h0 = self.h(L.LH_OVERLAP)
        for p in points:
            for x in np.linspace(h0, p, steps + 1)[1:]:
                out.append(self(x))
            h0 = p
        return np.array(out)


def close(a, b, rel=REL, abs_=0.0):
    return a == pytest.approx(b, rel=rel, abs=abs_)


# ------------------------------------------------------------------ normal branches
def test_approach_and_virgin_loading():
    c = Contact()
    o = c(-1e-8)
    assert np.all(o == 0.0) and np.all(c.hist == 0.0)  # apart: nothing, the row stays fresh
    h = 2e-6
    o = c(h)
    k2 = k2_of(h)
    assert close(o[0], K1 * h, rel=4 * EPS)  # f = k1 delta (to the rounding of fastmath)
    assert c.h(L.LH_STATE) == L.ST_LOADING and c.h(L.LH_DMAX) == h and c.h(L.LH_OVERLAP) == h
    assert close(o[L.OUT_E], (K1 * h) ** 2 / (2 * k2))
    # the plastic work of virgin loading 0 -> h: 1/2 k1 h^2 - (k1 h)^2/(2 k2(h))
    assert close(o[L.OUT_PLASTIC], 0.5 * K1 * h * h * (1 - K1 / k2))
    assert np.all(c.hist[:L.LU_NHIST] == 0.0)  # the other row is untouched
    # regression values (checked against the closed forms above)
    assert close(o[0], 2e-3) and close(o[L.OUT_E], 1.2195121951219513e-09)
    assert close(o[L.OUT_PLASTIC], 7.804878048780489e-10)


def test_unload_reload_and_load_beyond_delta_max():
    c = Contact()
    m = 4e-6
    c.walk(m)
    k2 = k2_of(m)
    d0 = (1 - K1 / k2) * m
    for x in (3.5e-6, 2.5e-6, d0):  # unloading: k2 (delta - delta_0), elastic
        o = c(x)
        assert close(o[0], k2 * (x - d0), abs_=1e-12 * K1 * m) and o[L.OUT_PLASTIC] == 0.0
        assert c.h(L.LH_STATE) == L.ST_ELASTIC and c.h(L.LH_DMAX) == m
        assert close(o[L.OUT_E], 0.5 * k2 * (x - d0) ** 2, abs_=1e-15)
    assert abs(c(d0)[0]) < 1e-12 * K1 * m  # the force-free overlap
    for x in (3e-6, m):  # reloading on the same branch, up to delta_max
        o = c(x)
        assert close(o[0], k2 * (x - d0)) and o[L.OUT_PLASTIC] == 0.0
    x = 5e-6  # beyond delta_max: on k1 again, delta_max follows
    o = c(x)
    assert o[0] == K1 * x and c.h(L.LH_DMAX) == x and c.h(L.LH_STATE) == L.ST_LOADING
    # the plastic work m -> x on the virgin branch, closed form
    assert close(o[L.OUT_PLASTIC], 0.5 * K1 * (x * x * (1 - K1 / k2_of(x)) - m * m * (1 - K1 / k2)))


@pytest.mark.parametrize("case", ["load-unload", "unload-reload", "reload-load", "unload-adhesive",
                                  "adhesive-reload", "adhesive-detach", "onto-limit", "off-limit"])
def test_every_branch_change_is_continuous(case):
    """One step of a few 1e-15 m across each transition changes the force by at most the
    steepest slope there times the step (a jump would be of order k1 delta ~ 1e-3 N)."""
    m = 4e-6
    eps = 1e-9 * m
    dm = dmin_of(m)
    path, x2, state = {
        "load-unload": ((m,), m - eps, L.ST_ELASTIC),
        "unload-reload": ((m, 2e-6), 2e-6 + eps, L.ST_ELASTIC),
        "reload-load": ((m, 2e-6, m - eps), m + eps, L.ST_LOADING),
        "unload-adhesive": ((m, dm + eps), dm - eps, L.ST_ADHESIVE),
        "adhesive-reload": ((m, 0.5 * dm), 0.5 * dm + eps, L.ST_ELASTIC),
        "adhesive-detach": ((m, eps), 0.0, L.ST_APART),
        "onto-limit": ((DP - eps,), DP + eps, L.ST_LIMIT),
        "off-limit": ((2 * DP, DP + eps), DP - eps, L.ST_ELASTIC),
    }[case]
    c = Contact()
    c.walk(*path)
    x1, f1 = c.h(L.LH_OVERLAP), c.h(L.LH_FORCE)
    f2 = c(x2)[0]
    assert c.h(L.LH_STATE) == state
    assert abs(f2 - f1) <= 1.01 * (KP + KC) * abs(x2 - x1)
    assert abs(f1) > 1e3 * (KP + KC) * eps or case == "adhesive-detach"  # the check can fail


def test_adhesive_limit_and_pull_off():
    c = Contact()
    m = 6e-6
    c.walk(m)
    k2 = k2_of(m)
    dmin = dmin_of(m)
    o = c(dmin)  # the end of the k2 branch: the largest tension -kc delta_min
    assert close(o[0], -KC * dmin, rel=1e-11) and c.h(L.LH_DMAX) == m
    x = 0.6 * dmin
    o = c(x)
    assert o[0] == -KC * x and c.h(L.LH_STATE) == L.ST_ADHESIVE
    mn = c.h(L.LH_DMAX)  # delta_max is reduced: its k2 branch passes through (x, -kc x)
    assert mn < m and close(mn, dmax_through(x), rel=1e-12)
    assert close(k2_of(mn) * x - (k2_of(mn) - K1) * mn, -KC * x, rel=1e-9)
    assert close(o[L.OUT_E], (KC * x) ** 2 / (2 * k2_of(mn)))
    # sampled finely, no tension exceeds kc delta_min, and it is reached at delta_min
    c = Contact()
    c.walk(m)
    f = c.walk(0.0, steps=2000)[:, 0]
    assert f.min() >= -KC * dmin * (1 + 1e-12) and f.min() < -KC * dmin * (1 - 1e-3)
    assert np.all(c.hist == 0.0)
    # regression values
    assert close(dmin, 3.368421052631579e-06) and close(mn, dmax_through(x))


def test_plastic_flow_limit():
    """Beyond delta_p the contact is elastic on k2_max with delta_0 = phi_f d_eff, d_eff = 2 R*."""
    c = Contact()
    o = c.walk(1.5 * DP, steps=30)[-1]
    x = 1.5 * DP
    d0 = PHI * 2 * R
    assert close(o[0], KP * (x - d0)) and c.h(L.LH_DMAX) == DP and c.h(L.LH_STATE) == L.ST_LIMIT
    assert close(KP * (DP - d0), K1 * DP)  # on the virgin line at delta_p
    o2 = c(1.2 * DP)  # unloading beyond delta_p: the same line, no dissipation
    assert close(o2[0], KP * (1.2 * DP - d0)) and o2[L.OUT_PLASTIC] == 0.0
    assert abs(c(d0)[0]) < 1e-12 * K1 * DP  # the largest plastic overlap
    # loading above delta_p dissipates nothing more
    c2 = Contact()
    w1 = c2.walk(DP)[:, L.OUT_PLASTIC].sum()
    w2 = c2.walk(3 * DP)[:, L.OUT_PLASTIC].sum()
    assert w2 == 0.0 and close(w1, 0.5 * K1 * DP * DP * (1 - K1 / KP))


def test_linear_elastic_without_plasticity():
    c = Contact(kp=K1)
    for x in (1e-6, 3e-6, 2e-6, 0.5e-6):
        o = c(x)
        assert o[0] == K1 * x and o[L.OUT_PLASTIC] == 0.0 and close(o[L.OUT_E], 0.5 * K1 * x * x)
    o = c(0.0)  # detached: the stored energy went back as work, nothing dissipated
    assert np.all(o[:L.OUT_DE] == 0.0) and close(o[L.OUT_DE], -0.5 * K1 * 0.25e-12) and np.all(c.hist == 0.0)


def test_damping():
    g = 2e-3
    c = Contact(gamma_n=g)
    o = c(1e-6, vn=0.1, dt=1e-6)
    assert close(o[0], K1 * 1e-6 + g * 0.1) and close(o[L.OUT_DAMP], g * 0.01 * 1e-6)
    assert c.h(L.LH_FORCE) == o[0]


# ------------------------------------------------------------------ the loop's area
def _loop_work(vertices):
    """Exact work of the piecewise-linear force along straight legs between vertices."""
    w = 0.0
    for (xa, fa), (xb, fb) in zip(vertices[:-1], vertices[1:]):
        w += 0.5 * (fa + fb) * (xb - xa)
    return w


@pytest.mark.parametrize("kc", [0.0, KC])
def test_closed_cycle_dissipates_the_loop_area(kc):
    m = 5e-6
    c = Contact(kc=kc)
    out = c.walk(m, 0.0, steps=400)
    dmin = dmin_of(m, kc)
    area = 0.5 * m * dmin * (K1 + kc)  # the triangle (0, 0), (m, k1 m), (delta_min, -kc delta_min)
    if kc == 0.0:
        assert close(area, 0.5 * K1 * m * (1 - K1 / k2_of(m)) * m)  # 1/2 k1 m delta_0
    assert close(out[:, L.OUT_PLASTIC].sum(), area, rel=1e-9)
    assert np.all(out[:, L.OUT_PLASTIC] >= 0.0) and np.all(c.hist == 0.0)
    # the same cycle in two steps dissipates the same (the path integral is exact per step)
    c2 = Contact(kc=kc)
    assert close(c2(m)[L.OUT_PLASTIC] + c2(0.0)[L.OUT_PLASTIC], area, rel=1e-12)


def test_nested_loops_with_adhesive_reload():
    """Load to m1, unload into the adhesive limit to u, reload past m1 to m2, pull off: the
    dissipation is the work around the polygon of the closed-form vertices."""
    m1, m2 = 4e-6, 7e-6
    u = 0.4 * dmin_of(m1)
    mu_ = dmax_through(u)  # the reduced delta_max at u
    verts = [(0.0, 0.0), (m1, K1 * m1), (dmin_of(m1), -KC * dmin_of(m1)), (u, -KC * u),
             (mu_, K1 * mu_), (m2, K1 * m2), (dmin_of(m2), -KC * dmin_of(m2)), (0.0, 0.0)]
    area = _loop_work(verts)
    c = Contact()
    out = c.walk(m1, u, m2, -1e-9, steps=300)
    assert close(out[:, L.OUT_PLASTIC].sum(), area, rel=1e-9)
    assert np.all(out[:, L.OUT_PLASTIC] >= 0.0)
    # every step's work (plastic + change of stored energy) sums to the path work, step by step
    w = out[:, L.OUT_PLASTIC] + out[:, L.OUT_DE]
    assert close(w.sum(), area, rel=1e-9)
    # coarse steps, one per leg: the same
    c2 = Contact()
    coarse = np.array([c2(x) for x in (m1, u, m2, -1e-9)])
    assert close(coarse[:, L.OUT_PLASTIC].sum(), area, rel=1e-12)
    assert close(area, 2.628564359155485e-08)  # regression


# ------------------------------------------------------------------ tangential, rolling, twisting
@pytest.mark.numerics
def test_slide_with_coulomb_cap_on_the_total_force():
    gt = 1e-3
    c = Contact(gamma_t=gt)
    h = 3e-6
    c(h)
    load = K1 * h + KC * h  # the adhesion-augmented load
    cap = MU * load
    v, dt = 1e-4, 1e-3
    s = 0.0
    slid = False
    w_fric = 0.0
    for k in range(200):
        o = c(h, vt=(0.0, v, 0.0), dt=dt)
        s_trial = s + v * dt
        w_fric += o[L.OUT_SLIP_T]
        if KT * s_trial <= cap and KT * s_trial + gt * v <= cap:
            assert close(o[2], KT * s_trial + gt * v) and o[L.OUT_SLIP_T] == 0.0
        else:
            assert close(math.hypot(o[1], o[2], o[3]), cap) and o[2] > 0.0  # the total force at mu F_L
            slid = slid or o[L.OUT_SLIP_T] > 0.0
        s = c.h(L.LH_S + 1)
        assert KT * s <= cap * (1 + 1e-12)
    assert slid and close(s, cap / KT)
    # sliding at the cap: each step dissipates cap times the slip v dt
    assert close(o[L.OUT_SLIP_T], cap * v * dt, rel=1e-9)
    assert close(o[L.OUT_E + 1], 0.5 * cap * cap / KT)
    # the damping part was cut: what is left of it does the damping work (cap - KT s vanishes
    # at the limit, up to the rounding of cap: a few ulps of cap times the slip v dt)
    assert close(o[L.OUT_DAMP], (cap - KT * s) * v * dt, rel=1e-9, abs_=8 * 2.2e-16 * cap * v * dt)
    assert close(o[0], K1 * h, rel=4 * EPS) and w_fric > 0.0


def test_tangential_spring_is_objective():
    c = Contact(mu=10.0)
    h = 3e-6
    c(h)
    c(h, vt=(0.0, 1e-7, 0.0))
    s = c.hist[c.row + L.LH_S:c.row + L.LH_S + 3].copy()
    t = 0.1  # rotate the contact normal about z
    n = (math.cos(t), math.sin(t), 0.0)
    o = c(h, n=n)
    s2 = c.hist[c.row + L.LH_S:c.row + L.LH_S + 3]
    assert close(np.linalg.norm(s2), np.linalg.norm(s)) and abs(np.dot(s2, n)) < 1e-20
    assert close(np.linalg.norm(o[1:4]), KT * np.linalg.norm(s)) and abs(np.dot(o[1:4], n)) < 1e-15


def test_roll_and_twist_springs_with_their_limits():
    kr, mur, ko, muo = 200.0, 0.1, 150.0, 0.05
    c = Contact(kr=kr, mu_r=mur, ko=ko, mu_o=muo)
    h = 3e-6
    c(h)
    load = (K1 + KC) * h
    w, dt = 0.5, 1e-3
    ang = 0.0
    for k in range(400):
        o = c(h, wr=(0.0, 0.0, w), wrn=-w, dt=dt)
        ang += w * dt
        mr = min(kr * R * R * ang, mur * R * load)   # rolling: spring on R* theta, capped
        mo = min(ko * R * R * ang, muo * R * load)   # twisting
        assert close(o[6], mr, rel=1e-9) and o[4] == 0.0 and o[5] == 0.0
        assert close(o[7], -mo, rel=1e-9)
    assert close(o[6], mur * R * load) and close(o[7], -muo * R * load)  # both at their limits
    assert close(o[L.OUT_SLIP_R], mur * load * R * w * dt, rel=1e-9)
    assert close(o[L.OUT_SLIP_O], muo * load * R * w * dt, rel=1e-9)
    assert o[1] == o[2] == o[3] == 0.0  # no tangential force from rotation
    # without rolling/twisting springs: no moments
    c2 = Contact()
    c2(h)
    o = c2(h, wr=(0.0, 0.0, w), wrn=w, dt=dt)
    assert np.all(o[4:8] == 0.0)


# ------------------------------------------------------------------ the energy ledger
def test_energy_ledger_of_a_mixed_path():
    """Overlap, sliding, rolling and twisting together, with damping, to pull-off: per step
    every dissipation is >= 0 and the stored energy is the row's (sampled); over the path the
    work done on the contact (trapezoidal, from the forces and the prescribed motion) equals
    dissipation + stored energy, per DOF and in total, to the quadrature's first order (3e-4
    with 4000 steps, 7e-5 with 16000); after pull-off nothing is stored."""
    c = Contact(gamma_n=1e-4, gamma_t=1e-4, kr=100.0, mu_r=0.1, ko=80.0, mu_o=0.05, gamma_r=1e-5, gamma_o=1e-5)
    n = 4000
    t = np.linspace(0.0, 1.0, n + 1)
    dt = t[1]
    hs = 6e-6 * np.sin(np.pi * t) ** 2 * (1 - 0.2 * np.sin(7 * t)) - 2e-8
    vt = 2e-5 * np.cos(3 * t)
    wr = 2.0 * np.sin(5 * t)   # in the contact plane (n = x)
    wn = 0.3 * np.cos(4 * t)
    diss = np.zeros(5)       # damping, slip t, r, o, plastic
    law_work = np.zeros(4)   # dissipation + change of stored energy, per DOF
    work = np.zeros(4)       # trapezoidal work of the forces, per DOF
    prev = np.zeros(L.NOUT)
    for k in range(1, n + 1):
        vn = (hs[k] - hs[k - 1]) / dt
        o = c(hs[k], vn=vn, vt=(0.0, vt[k], 0.0), wr=(0.0, 0.0, wr[k]), wrn=wn[k], dt=dt)
        assert np.all(o[L.OUT_DAMP:L.OUT_PLASTIC + 1] >= 0.0)
        if hs[k] > 0:
            e = L.luding_stored_energy(c.tab, 0, c.tab[0], c.hist, c.row, R)
            assert np.allclose(e, o[L.OUT_E:L.OUT_E + 4], rtol=1e-13, atol=0)
        diss += o[L.OUT_DAMP:L.OUT_PLASTIC + 1]
        law_work += [o[L.OUT_PLASTIC], o[L.OUT_SLIP_T], o[L.OUT_SLIP_R], o[L.OUT_SLIP_O]]
        law_work += o[L.OUT_DE:L.OUT_DE + 4]
        work += [0.5 * (o[0] + prev[0]) * (hs[k] - hs[k - 1]), 0.5 * (o[2] + prev[2]) * vt[k] * dt,
                 0.5 * (o[6] + prev[6]) * wr[k] * dt, 0.5 * (o[7] + prev[7]) * wn[k] * dt]
        prev = o
    assert hs[-1] < 0 and np.all(c.hist == 0.0)
    assert np.all(diss[1:] > 0.0)  # every mechanism took part
    assert np.allclose(law_work, diss[[4, 1, 2, 3]], rtol=1e-9, atol=0)  # nothing left stored
    assert work.sum() == pytest.approx(diss.sum(), rel=1e-3)
    assert work[1:] == pytest.approx(law_work[1:], rel=2e-3)  # the dashpots' share is < 1e-4 here
    # regression: the plastic dissipation of this path
    assert close(diss[4], 1.9069043099662572e-08, rel=1e-10)


def test_engine_step_reports_work_and_samples_the_stored_energy():
    c = Contact(kr=100.0, mu_r=0.1, ko=80.0, mu_o=0.05)
    sc = np.zeros(64)
    path = [(2e-6, 0.0), (5e-6, 1e-6), (3e-6, 2e-6), (1e-7, 1e-6), (4e-6, 0.0)]
    hist2 = c.hist.copy()
    for h, v in path:
        o = c(h, vt=(0.0, v, 0.0), wr=(0.0, 0.0, 10 * v), wrn=5 * v, dt=1e-3)
        r = L.luding_step(c.tab, 0, sc, hist2, c.row, 1, h, R, 1e-9, 1.0, 0.0, 0.0, 0.0, 0.0, v, 0.0,
                          0.0, 0.0, 10 * v, 5 * v, 1e-3)
        assert len(r) == 16 and np.array_equal(hist2, c.hist)
        assert np.array_equal(r[:9], o[:9]) and r[9] == r[10] == r[11] == 0.0
        for k in range(4):  # W_n, W_t, W_r, W_w: dissipation + change of the stored energy
            w = o[L.OUT_PLASTIC if k == 0 else L.OUT_SLIP_T + k - 1] + o[L.OUT_DE + k]
            assert r[12 + k] == pytest.approx(w, rel=1e-12, abs=1e-12 * abs(o[L.OUT_E + k]))
        e = L.luding_stored_energy(c.tab, 0, sc, hist2, c.row, R)
        assert np.allclose(e, o[L.OUT_E:L.OUT_E + 4], rtol=1e-13, atol=0)
# ------------------------------------------------------------------ material, mixing, time step
@needs_laws
def test_material_validation():
    from adhesio.dem.laws.luding import Luding

    ok = dict(k1=K1, k2_max=KP, kc=KC, phi_f=PHI, mu=MU)
    bad = [("k1", 0.0), ("k1", -1.0), ("k1", math.nan), ("k2_max", 0.5 * K1), ("kc", -1.0), ("phi_f", 0.0),
           ("phi_f", 1.5), ("mu", -0.1), ("kt", -1.0), ("gamma_n", -1.0), ("gamma_t", math.inf),
           ("kr", -1.0), ("mu_r", -1.0), ("ko", -2.0), ("gamma_o", -1.0), ("mu_o", -1.0), ("E", 0.0),
           ("nu", 0.6), ("k1", True), ("kc", "1")]
    for name, v in bad:
        with pytest.raises(ParameterError) as e:
            Luding(**{**ok, name: v})
        assert e.value.name == name and name in str(e.value) and "valid range" in str(e.value)
    with pytest.raises(ParameterError, match=r"k2_max = 500.0 .*\[k1, inf\) N/m, k1 = 1000.0"):
        Luding(**{**ok, "k2_max": 500.0})
    m = Luding(**ok)
    assert m.k_t == pytest.approx(2 / 7 * K1) and Luding(**ok, kt=10.0).k_t == 10.0
    # the closed forms of the material class agree with the kernel's
    c = Contact()
    c.walk(6e-6)
    f = c.walk(0.0, steps=3000)[:, 0]
    assert close(m.pull_off_force(6e-6, R), -f.min(), rel=1e-3) and close(m.plastic_limit(R), DP)
    assert close(m.pull_off_force(6e-6, R), KC * dmin_of(6e-6)) and close(m.unloading_stiffness(6e-6, R), k2_of(6e-6))
    assert m.plastic_limit(R) == DP and Luding(K1, K1, KC, PHI, MU).plastic_limit(R) == math.inf
    with pytest.raises(AttributeError):
        m.k1 = 2.0  # frozen


@needs_laws
def test_mixing_rule_and_time_step_stiffness():
    from adhesio.dem.laws.luding import Luding, LudingLaw

    a = Luding(K1, KP, KC, PHI, 0.4, gamma_n=1e-3, kr=10.0, mu_r=0.1)
    b = Luding(3 * K1, 2 * KP, 0.0, 0.1, 0.6, kt=100.0, gamma_n=3e-3)
    row, cut = LudingLaw.pack(a, a)
    assert cut == 0.0 and np.array_equal(row, L.luding_parameters(K1, KP, KC, PHI, 0.4, 2 / 7 * K1, 1e-3, 0.0,
                                                                   10.0, 0.0, 0.1))
    assert np.array_equal(LudingLaw.pack(a, a, True)[0], row)  # a rigid wall: the same springs
    ab, _ = LudingLaw.pack(a, b)
    assert np.array_equal(ab, LudingLaw.pack(b, a)[0])
    hm = lambda x, y: 2 * x * y / (x + y)  # noqa: E731 - springs in series, halves 2k
    assert close(ab[L.LU_K1], hm(K1, 3 * K1)) and close(ab[L.LU_KP], hm(KP, 2 * KP))
    assert ab[L.LU_KC] == 0.0  # a non-adhesive side: a non-adhesive pair
    assert close(ab[L.LU_KT], hm(2 / 7 * K1, 100.0)) and close(ab[L.LU_GN], hm(1e-3, 3e-3))
    assert ab[L.LU_KR] == 0.0 and close(ab[L.LU_MU], 0.5) and close(ab[L.LU_MUR], 0.05)
    assert close(ab[L.LU_PHI], 0.075)
    assert close(ab[L.LU_DPR], 2 * 0.075 * ab[L.LU_KP] / (ab[L.LU_KP] - ab[L.LU_K1]))
    assert LudingLaw.stiffness(row, R, 1e-9, 0.01, None) == KP
    stiff = Luding(K1, K1, 0.0, PHI, MU, kt=K1)  # a stiff tangential spring governs
    assert LudingLaw.stiffness(LudingLaw.pack(stiff, stiff)[0], R, 1e-9, 0.01, None) == 3.5 * K1
    assert LudingLaw.elastic(Luding(K1, KP, KC, PHI, MU, E=1e9, nu=0.3)) == (1e9, 0.3)
    E, nu = LudingLaw.elastic(a)
    assert 0 < E < 1e-190 and nu == 0.0


# ------------------------------------------------------------------ through the engine
@needs_laws
def test_two_spheres_through_the_engine():
    """Head-on collisions of two spheres (R* = R/2, m* = m/2) through a Simulation.  Loading is
    on k1 to delta_max = v0 sqrt(m*/k1); the rebound leaves from the k2 branch: without
    adhesion e = sqrt(k1/k2(delta_max)) and the plastic loss is 1/2 m* v0^2 (1 - k1/k2);
    with adhesion the rebound pays the tension work kc delta_min^2 (1 + kc/k2)/2, so
    m* v^2 = k1^2 delta_max^2/k2 - kc delta_min^2 (1 + kc/k2).  Luding's pairs stick at high
    impact speed (k2 grows with delta_max), not at low.  The engine's ledger closes."""
    from adhesio.dem import ContactModel, ParticleState, Simulation
    from adhesio.dem.laws.luding import Luding

    r, rho = 1e-4, 2500.0
    ms = 0.5 * 4.0 / 3.0 * math.pi * r ** 3 * rho
    dp = KP / (KP - K1) * PHI * r  # d_eff = 2 R* = r
    dt = 2 * math.pi * math.sqrt(ms / KP) / 100

    def collide(law, v0, steps):
        st = ParticleState.spheres([[0, 0, 0], [2 * r + 1e-10, 0, 0]], r, rho,
                                   v=[[0.5 * v0, 0, 0], [-0.5 * v0, 0, 0]])
        sim = Simulation(st, ContactModel([law]), gravity=(0, 0, 0), energy_every=10, dt=dt)
        sim.run(steps)
        v = sim.state.by_id("v")[:, 0]
        return sim, (v[1] - v[0]) / v0

    def k2_at(m):
        return KP if m >= dp else K1 + (KP - K1) * m / dp

    v0 = 0.1
    dmax = v0 * math.sqrt(ms / K1)
    k2 = k2_at(dmax)
    sim, e = collide(Luding(K1, KP, 0.0, PHI, MU), v0, 400)
    ke0 = 0.5 * ms * v0 * v0
    assert e == pytest.approx(math.sqrt(K1 / k2), rel=1e-4)
    en = sim.energy
    assert en["dissipated_plasticity"][-1] == pytest.approx(ke0 * (1 - K1 / k2), rel=1e-3)
    assert max(abs(x) for x in en["balance_error"]) < 1e-3 * ke0  # the plastic loss: 0.13 ke0
    assert max(en["elastic"]) > 0.5 * ke0 and en["elastic"][-1] == 0.0
    # adhesive, slow: bounces, slower
    dmin = (k2 - K1) / (k2 + KC) * dmax
    v1 = math.sqrt((K1 * K1 * dmax * dmax / k2 - KC * dmin * dmin * (1 + KC / k2)) / ms)
    sim, e = collide(Luding(K1, KP, KC, PHI, MU), v0, 400)
    assert e == pytest.approx(v1 / v0, rel=1e-3) and e < math.sqrt(K1 / k2)
    assert max(abs(x) for x in sim.energy["balance_error"]) < 1e-3 * ke0
    # adhesive, fast: k2(delta_max) is large enough for the tension work to exceed the rebound's
    v0 = 2.5
    dmax = v0 * math.sqrt(ms / K1)
    k2 = k2_at(dmax)
    dmin = (k2 - K1) / (k2 + KC) * dmax
    assert KC * dmin * dmin * (1 + KC / k2) > K1 * K1 * dmax * dmax / k2
    sim, e = collide(Luding(K1, KP, KC, PHI, MU), v0, 2000)
    x = sim.state.by_id("x")[:, 0]
    assert x[1] - x[0] < 2 * r  # still touching
    ke0 = 0.5 * ms * v0 * v0
    assert max(abs(x) for x in sim.energy["balance_error"]) < 1e-3 * ke0
    # the time step sees k2_max: T = 2 pi sqrt(m*/k2_max) for the pair
    assert sim.timestep.contact == pytest.approx(2 * math.pi * math.sqrt(ms / KP), rel=1e-12)
    # a sphere on a rigid wall: R* = r, m* = m, d_eff = 2 r, the material's springs as given
    from adhesio.dem import PlaneWall, Rigid

    mat = Luding(K1, KP, 0.0, PHI, MU)
    m1, v0 = 2 * ms, 0.1
    st = ParticleState.spheres([[0, 0, r + 1e-10]], r, rho, v=[[0, 0, -v0]])
    sim = Simulation(st, ContactModel([mat, Rigid(mat)]), walls=[PlaneWall((0, 0, 0), (0, 0, 1), material=1)],
                     gravity=(0, 0, 0), energy_every=10, dt=dt)
    sim.run(600)
    dmax = v0 * math.sqrt(m1 / K1)
    dpw = KP / (KP - K1) * PHI * 2 * r
    assert sim.state.v[0, 2] / v0 == pytest.approx(math.sqrt(K1 / (K1 + (KP - K1) * dmax / dpw)), rel=1e-4)
    assert max(abs(x) for x in sim.energy["balance_error"]) < 1e-3 * 0.5 * m1 * v0 * v0
