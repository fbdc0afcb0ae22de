"""The two ways the j-side rows reach the particles give the same bits.

On one thread the contact pass adds each row's force and torque on j into ``ContactList.jsum``
(``direct``); on more threads it leaves them in ``fo[c]`` and the gather pass sums them through
``jlist``.  Both sum the same numbers from zero in ascending row order, so the totals must be
equal bit for bit -- the property that makes results independent of the thread count.  The
gather adds every row without testing ``live``, which relies on rows that do not interact
holding zeros in ``fo``."""
from __future__ import annotations

import numba
import numpy as np
import pytest

from adhesio.dem import ContactModel, HertzMindlin, ParticleState, Simulation, Tomas2007, box_walls
from adhesio.dem.engine import groups
from adhesio.dem.engine.forces import NTALLY, contact_forces
from adhesio.dem.engine.integrate import gather_kick
from adhesio.material import TomasMaterial

R, RHO = 0.5e-3, 2700.0
HM = HertzMindlin(E=1e7, nu=0.28, mu=0.5, restitution=0.5, rolling_friction=0.05)


def _tomas():
    return Tomas2007(TomasMaterial.equal_spheres(2 * R, 1e7, 0.28, C_H=1e-19, a0=0.4e-9, p_f=3e5,
                                                 mu_i=0.5, kappa_A=5.0 / 6.0, F_H0_given=6.3e-5,
                                                 kappa_p_given=0.1))


def _bed(model, seed=3, n=125):
    rng = np.random.default_rng(seed)
    g = (np.stack(np.meshgrid(*[np.arange(5)] * 3, indexing="ij"), -1).reshape(-1, 3) + 0.5) * 1.95 * R
    x = g[:n] + rng.uniform(-0.02 * R, 0.02 * R, (n, 3))
    st = ParticleState.spheres(x, rng.uniform(0.96 * R, 1.0 * R, n), RHO,
                               v=rng.normal(0, 0.02, (n, 3)), omega=rng.normal(0, 20.0, (n, 3)))
    walls = box_walls((0, 0, 0), (9.8 * R, 9.8 * R, 30 * R), faces=("x-", "x+", "y-", "y+", "z-"))
    sim = Simulation(st, ContactModel([model]), walls=walls, dt=2e-6, threads=1, sort_every=1)
    sim.run(300)
    assert sim.rebuilds >= 2
    return sim


def _pass(sim, direct):
    """One contact pass + gather on copies of the engine's arrays, on one numba thread (the
    direct sums are the one-thread path: on two threads they would race); returns (force,
    torque, jsum after the contact pass, fo)."""
    old = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        return _pass_one_thread(sim, direct)
    finally:
        numba.set_num_threads(old)


def _pass_one_thread(sim, direct):
    st, cl = sim.state, sim.contacts
    hist, live, fo = cl.hist.copy(), cl.live.copy(), cl.fo.copy()
    jsum = np.zeros_like(cl.jsum)
    f, t = np.zeros_like(st.force), np.zeros_like(st.torque)
    v, om = st.v.copy(), st.omega.copy()
    P, C, W, F, T = groups.of(sim)
    P = P._replace(force=f, torque=t, v=v, omega=om)
    C = C._replace(hist=hist, live=live, fo=fo, jsum=jsum)
    contact_forces(P, C, W, F, T, sim.dt, np.zeros(NTALLY), direct)
    jsum_after_pass = jsum.copy()
    gather_kick(P, C, sim.gravity, 0.0, direct)
    assert np.all(jsum == 0.0)  # the gather clears what it read: zero between steps
    return f, t, jsum_after_pass, fo


@pytest.mark.parametrize("model", [HM, _tomas()], ids=["hertz-mindlin", "tomas2007"])
def test_direct_sums_equal_the_gather_bit_for_bit(model):
    sim = _bed(model)
    cl = sim.contacts
    n = cl.n_active
    pp_live = (cl.live[:n] == 1) & (cl.j[:n] >= 0)
    assert pp_live.sum() > 100  # a real network, not a few pairs
    f1, t1, js1, _ = _pass(sim, True)
    f2, t2, js2, _ = _pass(sim, False)
    assert np.any(js1 != 0.0) and np.all(js2 == 0.0)  # each path really took its own way
    assert np.any(t1 != 0.0)
    np.testing.assert_array_equal(f1, f2)
    np.testing.assert_array_equal(t1, t2)


@pytest.mark.parametrize("model", [HM, _tomas()], ids=["hertz-mindlin", "tomas2007"])
def test_rows_that_do_not_interact_hold_zero_force(model):
    sim = _bed(model)
    cl = sim.contacts
    n = cl.n_active
    idle = cl.live[:n] == 0
    assert idle.sum() > 20 and (~idle).sum() > 20
    np.testing.assert_array_equal(cl.fo[:n][idle], 0.0)
    # and after a rebuild (rows renumbered) and the next pass
    sim.rebuild(sort=True)
    sim.run(1)
    n = cl.n_active
    np.testing.assert_array_equal(cl.fo[:n][cl.live[:n] == 0], 0.0)
    assert np.all(cl.jsum == 0.0)
