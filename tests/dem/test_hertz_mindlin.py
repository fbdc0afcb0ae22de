"""Hertz-Mindlin in the engine against closed forms: normal impact, oblique sliding impact
(Chung & Ooi 2011, test 6 regime), energy conservation and energy accounting, sign conventions."""
from __future__ import annotations

import math

import numpy as np
import pytest

from adhesio.contact.tomas import history as H
from adhesio.dem import ContactModel, HertzMindlin, ParticleState, PlaneWall, Simulation

R, RHO, E, NU = 1e-3, 2500.0, 1e8, 0.3


class Probe:
    """Records the pair's normal force and whether it is touching, every step."""

    trigger = 1

    def __init__(self):
        self.fn, self.touch, self.t = [], [], []

    def __call__(self, sim):
        cl = sim.contacts
        rows = [c for c in range(cl.n_active) if cl.live[c]]
        self.fn.append(max([cl.hist[c, H.N_F] for c in rows], default=0.0))
        self.touch.append(bool(rows))
        self.t.append(sim.state.time)


def hertz_closed_form(m_eff, r_eff, e_eff, v):
    """Peak overlap, peak force and duration of an elastic Hertz impact at speed v."""
    d_max = (15.0 * m_eff * v * v / (16.0 * e_eff * math.sqrt(r_eff))) ** 0.4
    f_max = 4.0 / 3.0 * e_eff * math.sqrt(r_eff) * d_max ** 1.5
    # t_c = 2 d_max/v int_0^1 (1 - x^2.5)^-1/2 dx, the integral = (2/5) B(2/5, 1/2)
    integral = 0.4 * math.gamma(0.4) * math.gamma(0.5) / math.gamma(0.9)
    return d_max, f_max, 2.0 * integral * d_max / v


def test_two_sphere_normal_impact_peak_force_and_duration():
    v = 0.1
    st = ParticleState.spheres([[0, 0, 0], [2 * R + 1e-6, 0, 0]], R, RHO, v=[[v, 0, 0], [-v, 0, 0]])
    m_eff = st.mass[0] / 2
    e_eff = E / (2 * (1 - NU ** 2))
    _, f_max, t_c = hertz_closed_form(m_eff, R / 2, e_eff, 2 * v)
    dt = t_c / 400
    sim = Simulation(st, ContactModel([HertzMindlin(E=E, nu=NU, mu=0.0)]), dt=dt, gravity=(0, 0, 0))
    probe = Probe()
    sim.run(int(1.5 * t_c / dt) + 10, operations=[probe])
    fn = np.array(probe.fn)
    assert fn.max() == pytest.approx(f_max, rel=0.01)
    assert np.sum(probe.touch) * dt == pytest.approx(t_c, rel=0.01)
    # elastic: the spheres rebound with their impact speeds, along the line of centres
    vx = st.by_id("v")[:, 0]
    assert vx == pytest.approx([-v, v], rel=1e-3)
    # sign: repulsion pushed 0 towards -x and 1 towards +x (checked through the rebound above);
    # the energy series closes
    assert max(abs(e) for e in sim.energy["balance_error"]) < 1e-4 * 0.5 * st.mass.sum() * v * v


@pytest.mark.parametrize("tan_theta", [3.0, 6.0])
def test_oblique_sphere_wall_impact_sliding_regime(tan_theta):
    """Chung & Ooi (2011) test 6, gross-sliding regime (tan theta > 3.5 mu (1 + e)): the rigid-body
    impulse solution v_t' = v_t - mu (1 + e) v_n, omega' = 5/2 mu (1 + e) v_n / R."""
    mu, vn = 0.2, 0.2
    vt = tan_theta * vn
    st = ParticleState.spheres([[0, 0, R + 1e-7]], R, RHO, v=[[vt, 0, -vn]])
    model = ContactModel([HertzMindlin(E=1e9, nu=NU, mu=mu)])
    wall = PlaneWall((0, 0, 0), (0, 0, 1))
    sim = Simulation(st, model, walls=[wall], dt=2e-7, gravity=(0, 0, 0))
    sim.run(800)
    assert not sim.contacts.live[:sim.contacts.n_active].any()  # rebounded
    e = 1.0
    assert st.v[0, 2] == pytest.approx(vn, rel=1e-3)
    assert st.v[0, 0] == pytest.approx(vt - mu * (1 + e) * vn, rel=0.01)
    assert st.omega[0, 1] == pytest.approx(2.5 * mu * (1 + e) * vn / R, rel=0.02)
    assert abs(st.omega[0, 0]) < 1e-9 and abs(st.omega[0, 2]) < 1e-9
    # friction dissipated energy, and the balance closes
    assert sim.energy["dissipated_friction"][-1] > 0
    # the slip work is tallied with the end-of-step limit force: first order in dt
    assert abs(sim.energy["balance_error"][-1]) < 3e-3 * sim.energy["dissipated_friction"][-1]


def test_elastic_frictionless_gas_conserves_energy():
    rng = np.random.default_rng(3)
    # particles on a lattice in a periodic box, random velocities: many binary collisions
    g = (np.stack(np.meshgrid(*[np.arange(4)] * 3, indexing="ij"), -1).reshape(-1, 3) + 0.5) * 3 * R
    L = 12 * R
    st = ParticleState.spheres(g + rng.uniform(-0.3 * R, 0.3 * R, g.shape), R, RHO,
                               v=rng.normal(0, 0.5, g.shape))
    sim = Simulation(st, ContactModel([HertzMindlin(E=E, nu=NU, mu=0.0)]), box=((0, 0, 0), (L, L, L)),
                     periodic=(True, True, True), dt=1e-6, gravity=(0, 0, 0), energy_every=50)
    e0 = sum(st.kinetic_energy())
    sim.run(3000)
    bal = np.abs(sim.energy["balance_error"])
    assert sim.rebuilds > 2  # the list was rebuilt while the gas moved
    assert bal.max() < 1e-3 * e0
    ek = np.array(sim.energy["kinetic"])
    assert ek.min() < 0.999 * e0  # there were collisions (energy went into the springs)


def test_dissipative_collision_energy_accounting():
    """Friction, damping and rolling resistance: every dissipated joule is accounted for."""
    st = ParticleState.spheres([[0, 0, 0], [2 * R + 1e-7, 0.5 * R, 0]], R, RHO,
                               v=[[0.3, 0, 0], [-0.3, 0, 0.1]], omega=[[0, 0, 50.0], [10.0, 0, 0]])
    mat = HertzMindlin(E=E, nu=NU, mu=0.4, restitution=0.5, rolling_friction=0.05)
    sim = Simulation(st, ContactModel([mat]), dt=2e-7, gravity=(0, 0, -9.81), energy_every=10)
    sim.run(3000)
    en = sim.energy
    d = en["dissipated_friction"][-1] + en["dissipated_damping"][-1] + en["dissipated_rolling"][-1]
    assert en["dissipated_damping"][-1] > 0 and en["dissipated_friction"][-1] > 0
    assert en["dissipated_rolling"][-1] > 0
    # ~0.6 % here, independent of dt: the Mindlin spring 1/2 k_t(delta) s^2 is not a potential
    # (k_t grows with the overlap at constant s), so the accounting closes only to that extent
    assert max(abs(b) for b in en["balance_error"]) < 1.5e-2 * d


def test_force_signs_on_a_static_pair():
    """Overlapping pair at rest, j displaced tangentially by a prescribed step: the contact
    pushes j along +n and drags it back against its tangential motion; torques follow."""
    st = ParticleState.spheres([[0, 0, 0], [2 * R - 1e-6, 0, 0]], R, RHO)
    sim = Simulation(st, ContactModel([HertzMindlin(E=E, nu=NU, mu=0.5)]), dt=1e-7, gravity=(0, 0, 0),
                     sort_every=0)
    st.v[1] = (0, 1e-3, 0)  # j slides along +y relative to i
    sim.compute_forces(dt=1e-7)
    f, t = st.force, st.torque
    assert f[1, 0] > 0 and f[0, 0] < 0                 # repulsion along n = +x
    assert f[1, 1] < 0 and f[0, 1] > 0                 # friction opposes j's motion, drags i
    assert f[0] + f[1] == pytest.approx(np.zeros(3), abs=1e-15)
    # F_T on j (-y) at arm -a n: torque along +z x ... = (-a x) x (-F y) = +aF z; on i the same
    assert t[0, 2] > 0 and t[1, 2] > 0


class WallForceProbe:
    """The force on the wall every step: its normal (F_N) and tangential (F_T) parts."""

    trigger = 1

    def __init__(self):
        self.fn, self.ft = [], []

    def __call__(self, sim):
        f = sim.wall_force(0)
        self.fn.append(-f[2])  # the particle pushes the wall along -z
        self.ft.append(math.hypot(f[0], f[1]))


def test_coulomb_limit_holds_for_the_total_tangential_force():
    """A spinning sphere dropped normally onto a wall (Chung & Ooi's aluminium sphere,
    R = 0.1 m), damped (e = 0.5): the contact point slides throughout, so the friction
    impulse is mu times the impulse of the compressive normal force, and v_x' follows from
    it.  |F_T| <= mu F_n^+ holds at every step for the total tangential force, spring plus
    damping: with the damping added on top of a capped spring, the first contact steps
    reached 25 mu F_N and v_x' was 0.134 m/s instead of 0.124 m/s."""
    r, mu, e, vn, spin, dt = 0.1, 0.4, 0.5, 0.2, 22.86, 3e-6
    st = ParticleState.spheres([[0, 0, r + 1e-6]], r, 2699.0, v=[[0, 0, -vn]], omega=[[0, spin, 0]])
    m = st.mass[0]
    model = ContactModel([HertzMindlin(E=7e10, nu=0.33, mu=mu, restitution=e)])
    sim = Simulation(st, model, walls=[PlaneWall((0, 0, 0), (0, 0, 1))], dt=dt, gravity=(0, 0, 0))
    probe = WallForceProbe()
    sim.run(1500, operations=[probe])
    assert not sim.contacts.live[:sim.contacts.n_active].any()  # rebounded
    fn, ft = np.array(probe.fn), np.array(probe.ft)
    assert (ft > 0).sum() > 100
    assert np.all(ft <= mu * np.maximum(fn, 0.0) * (1 + 1e-9))
    # gross sliding throughout: the friction impulse is mu times the compressive normal
    # impulse (the damped normal force pulls briefly at the end: that part has no friction)
    j_t, j_n_plus = ft.sum() * dt, np.maximum(fn, 0.0).sum() * dt
    assert j_t == pytest.approx(mu * j_n_plus, rel=2e-3)
    assert st.v[0, 0] == pytest.approx(j_t / m, rel=1e-6)
    assert st.v[0, 0] == pytest.approx(0.124, abs=1.5e-3)
    assert st.v[0, 2] == pytest.approx(e * vn, rel=0.03)
    assert st.omega[0, 1] == pytest.approx(spin - 2.5 * st.v[0, 0] / r, rel=1e-3)
    en = sim.energy
    assert en["dissipated_friction"][-1] > 0 and en["dissipated_damping"][-1] > 0
    d = en["dissipated_friction"][-1] + en["dissipated_damping"][-1]
    assert abs(en["balance_error"][-1]) < 1e-2 * d
