"""Tomas (2007) contacts in the engine: the same two-particle path in the DEM and in the
single-contact lab gives the same forces; adhesive pairs stick when slow and bounce when fast."""
from __future__ import annotations

import numpy as np
import pytest

from adhesio.contact.tomas import history as H
from adhesio.contact.tomas.lab import ContactLab, cycle
from adhesio.dem import ContactModel, ParticleState, Simulation, Tomas2007
from adhesio.material import limestone

MAT = limestone()
R = MAT.r1
RHO = 2700.0


def driven_pair(h_path, delta_path, dt, law=None):
    """Two limestone spheres along x at prescribed centre approach h; tangential displacement
    of j relative to i by co-rotating both about z (the normal does not turn):
    dtan = -(a_i + a_j) w dt y = +d(delta) y.  Returns F_N (history), the y force on j, the
    force on j, the simulation and the engine's own h."""
    st = ParticleState.spheres([[0, 0, 0], [2 * R - h_path[0], 0, 0]], R, RHO)
    sim = Simulation(st, ContactModel([law or Tomas2007(MAT)]), dt=dt, gravity=(0, 0, 0), sort_every=0,
                     force=True)
    fn, ft, fj, hk = [], [], [], []
    h_old, d_old = h_path[0], delta_path[0]
    for h, d in zip(h_path, delta_path):
        st.x[1, 0] = 2 * R - h
        st.v[1, 0] = (h_old - h) / dt
        w = -(d - d_old) / ((2 * R - h) * dt)
        st.omega[:, 2] = w
        sim.compute_forces(dt)
        h_old, d_old = h, d
        c = sim.contacts.find(0, 1)
        fn.append(sim.contacts.hist[c, H.N_F])
        ft.append(st.force[1, 1])
        fj.append(st.force[1].copy())
        hk.append(2 * R - np.linalg.norm(st.x[1] - st.x[0]))
    return np.array(fn), np.array(ft), np.array(fj), sim, np.array(hk)


def test_normal_load_unload_reload_matches_lab():
    h = cycle(-2e-9, 1.2e-9, 0.3e-9, 1.2e-9, -3e-9, n=120)
    fn, _, fj, sim, hk = driven_pair(h, np.zeros_like(h), 1e-9)
    lab = ContactLab(MAT).drive(h=hk)  # the approach the engine computed from the positions
    assert np.max(lab.F_N) > 10 * MAT.F_H0  # the path yields (plastic branch reached)
    np.testing.assert_allclose(fn, lab.F_N, rtol=1e-10, atol=1e-12 * MAT.F_H0)
    # the engine applies F_N along n to j and the opposite to i
    np.testing.assert_allclose(fj[:, 0], lab.F_N, rtol=1e-10, atol=1e-12 * MAT.F_H0)
    assert np.any(fn < 0)  # adhesion acts (tension) on the way out


def test_tangential_path_under_load_matches_lab():
    n = 160
    h = np.full(n, 0.8e-9)
    dmax = 3e-10
    delta = np.concatenate([np.linspace(0, dmax, n // 2), np.linspace(dmax, -dmax, n // 2)])
    _, ft, fj, _, hk = driven_pair(h, delta, 1e-9)
    lab = ContactLab(MAT).drive(h=hk, delta=delta)
    assert np.max(np.abs(lab.F_T)) > 0.5 * MAT.mu_i * lab.F_N[0]  # reaches sliding
    # F_T points along the displacement (+y); the contact pushes j back: force on j = -F_T
    np.testing.assert_allclose(-ft, lab.F_T, rtol=1e-8, atol=1e-10 * np.max(np.abs(lab.F_T)))
    np.testing.assert_allclose(fj[:, 0], lab.F_N, rtol=1e-10)


def test_tangential_damping_keeps_the_total_force_within_coulombs_limit():
    """|F_T| <= F_T,C,H = mu_i (F_N + F_H) (Eq. 25) holds for the law's force plus its viscous
    damping: below the limit the damping adds to the law's force, at the limit it is cut."""
    from adhesio.contact.tomas.kernels import L_FTC

    n = 160
    h = np.full(n, 0.8e-9)
    dmax = 3e-10
    delta = np.concatenate([np.linspace(0, dmax, n // 2), np.linspace(dmax, -dmax, n // 2)])
    law = Tomas2007(MAT, damping_tangential=1.0)
    _, ft, _, _, hk = driven_pair(h, delta, 1e-9, law)
    lab = ContactLab(MAT).drive(h=hk, delta=delta)
    cap = lab.limits[:, L_FTC]
    assert np.all(np.abs(ft) <= cap * (1 + 1e-9))
    sticking = np.abs(lab.F_T) < 0.5 * cap
    # the damping acts (the force exceeds the law's while sticking) ...
    assert np.any(np.abs(ft[sticking]) > np.abs(lab.F_T[sticking]) + 0.05 * cap[sticking])
    # ... and is cut at the limit: somewhere the law alone is below it but the total is on it
    at_cap = np.isclose(np.abs(ft), cap, rtol=1e-9)
    assert np.any(at_cap & (np.abs(lab.F_T) < 0.999 * cap))


@pytest.mark.parametrize("v, sticks", [(0.05, True), (5.0, False)])
def test_adhesive_pair_sticks_when_slow_and_bounces_when_fast(v, sticks):
    st = ParticleState.spheres([[0, 0, 0], [2 * R + 0.5e-9, 0, 0]], R, RHO,
                               v=[[v / 2, 0, 0], [-v / 2, 0, 0]])
    model = Tomas2007(MAT)
    sim = Simulation(st, ContactModel([model]), gravity=(0, 0, 0), energy_every=0)
    sim.run(3000)  # 0.2 us: many contact times
    h = 2 * R - np.linalg.norm(st.x[1] - st.x[0])
    cl = sim.contacts
    live = bool(cl.n_active) and bool(cl.live[:cl.n_active].any())
    if sticks:
        assert live and h > 0  # still flattened, held by adhesion
        assert abs(st.v[1, 0] - st.v[0, 0]) < 0.05 * v
    else:
        assert not live and h < -model.range  # flew apart beyond the interaction range
        assert st.v[1, 0] - st.v[0, 0] > 0.05 * v
    # momentum is conserved either way
    assert abs(st.mass @ st.v[:, 0]) < 1e-12 * st.mass[0] * v
    # energy: the impact's kinetic energy went into plastic work / the adhesive well, and the
    # balance (work per DOF tallied in the engine, stored energy from the kernel) closes
    en = sim.energy
    ke0 = 0.25 * st.mass[0] * v * v
    assert en["dissipated_plasticity"][-1] > 0.05 * ke0
    assert abs(en["balance_error"][-1]) < 1e-5 * ke0


@pytest.mark.parametrize("r1, r2", [(0.3e-6, 0.9e-6), (2e-6, 2e-6), (0.5e-6, np.inf)])
def test_pair_parameters_rescale_like_the_material(r1, r2):
    """The engine's per-contact rescaling equals the parameter vector of a TomasMaterial built
    for that pair (F_H0 given for the reference size scales with r_1,2, Eq. 1)."""
    from adhesio.contact.tomas.params import NPARAM, contact_parameters
    from adhesio.dem.laws.tomas2007 import Tomas2007Law, scale

    r12 = r1 if np.isinf(r2) else r1 * r2 / (r1 + r2)  # a wall: r_1,2 = r_particle
    law = Tomas2007(MAT)
    row = Tomas2007Law.pack(law, law)[0].reshape(1, -1)
    got = np.zeros(NPARAM)
    scale(row, 0, r12, got)
    # the same pair as a material: equal spheres of radius 2 r12 have r_1,2 = r12 (and r = 2 r12)
    ref = contact_parameters(MAT.with_(d=4 * r12, F_H0=MAT.F_H0 * r12 / MAT.r12))
    np.testing.assert_allclose(got, ref, rtol=1e-12)
