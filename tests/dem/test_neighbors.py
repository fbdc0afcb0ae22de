"""Neighbour search: the contact list's candidate pairs against a brute-force check of all pairs."""
from __future__ import annotations

import numpy as np
import pytest

from adhesio.dem import ContactModel, HertzMindlin, ParticleState, PlaneWall, Simulation
from adhesio.dem.engine.neighbors import brute_force_pairs

HM = HertzMindlin(E=1e7, nu=0.3, mu=0.5, restitution=0.5)


def _random_state(n, lo, hi, rng):
    x = rng.uniform(lo, hi, (n, 3))
    r = rng.uniform(0.5e-3, 1.0e-3, n)  # polydisperse
    return ParticleState.spheres(x, r, 2500.0)


def _pairs(sim):
    cl, st = sim.contacts, sim.state
    n = cl.n_active
    i, j = cl.i[:n], cl.j[:n]
    pp = j >= 0
    a, b = st.id[i[pp]], st.id[j[pp]]
    assert np.all(a < b)  # oriented by id
    return set(zip(a.tolist(), b.tolist())), i[~pp], j[~pp]


@pytest.mark.parametrize("periodic", [(False, False, False), (True, True, False), (True, True, True)])
def test_candidates_match_brute_force(periodic):
    rng = np.random.default_rng(1)
    lo, hi = np.zeros(3), np.array([12e-3, 10e-3, 9e-3])
    st = _random_state(400, lo, hi, rng)
    sim = Simulation(st, ContactModel([HM]), box=(lo, hi), periodic=periodic, skin=0.3e-3,
                     gravity=(0, 0, 0), sort_every=1)
    sim.rebuild()
    got, _, _ = _pairs(sim)
    ref = brute_force_pairs(st.x, st.radius, st.id, st.material, sim._cut, sim.skin, lo, hi, periodic)
    assert len(ref) > 300
    assert got == ref
    # a second rebuild after the spatial sort finds the same pairs
    sim.rebuild(sort=True)
    assert _pairs(sim)[0] == ref


def test_wall_candidates():
    rng = np.random.default_rng(2)
    st = _random_state(300, np.zeros(3), np.full(3, 8e-3), rng)
    walls = [PlaneWall((0, 0, 1e-3), (0, 0, 1)), PlaneWall((7e-3, 0, 0), (-1, 1, 0))]
    sim = Simulation(st, ContactModel([HM]), walls=walls, skin=0.2e-3, gravity=(0, 0, 0))
    sim.rebuild()
    _, wi, wj = _pairs(sim)
    for k, w in enumerate(walls):
        ref = set(st.id[w.distance(st.x) < st.radius + sim.skin].tolist())
        assert len(ref) > 5
        assert set(st.id[wi[wj == -1 - k]].tolist()) == ref


def test_periodic_box_too_small_is_refused():
    st = ParticleState.spheres([[0.5e-3, 0.5e-3, 0.5e-3]], 0.5e-3, 2500.0)
    sim = Simulation(st, ContactModel([HM]), box=((0, 0, 0), (2e-3, 2e-3, 2e-3)),
                     periodic=(True, False, False), gravity=(0, 0, 0))
    with pytest.raises(ValueError, match="periodic"):
        sim.rebuild()
