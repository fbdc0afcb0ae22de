"""Powder-mechanics evaluation: yield locus fit, Mohr circles, sigma_c, ff_c (closed forms)."""
import math

import numpy as np
import pytest

from adhesio.errors import ParameterError
from adhesio.powder import analysis as A


def test_fit_recovers_a_line():
    s = np.array([1e3, 2e3, 3e3])
    m, c, res = A.fit_yield_locus(s, 0.6 * s + 300)
    assert m == pytest.approx(0.6) and c == pytest.approx(300) and res < 1e-9


def test_unconfined_yield_strength_circle_is_tangent():
    m, c = 0.7, 500.0
    sc = A.unconfined_yield_strength(m, c)
    # circle centre sc/2, radius sc/2; distance to the line tau = m s + c equals the radius
    d = abs(m * sc / 2 - 0 + c) / math.sqrt(1 + m * m)
    assert d == pytest.approx(sc / 2, rel=1e-12)


def test_consolidation_circle_through_point_and_tangent():
    m, c = 0.6, 400.0
    sp, tp = 5e3, 0.6 * 5e3 + 400 - 50  # just below the locus
    s, R = A.mohr_consolidation(sp, tp, m, c)
    assert (sp - s) ** 2 + tp ** 2 == pytest.approx(R * R, rel=1e-9)
    assert abs(m * s + c) / math.sqrt(1 + m * m) == pytest.approx(R, rel=1e-9)


def test_locus_through_origin_gives_no_strength():
    s = np.array([1e3, 2e3])
    yl = A.evaluate_locus(3e3, 0.5 * 3e3, s, 0.5 * s)
    assert yl.sigma_c == 0.0 and math.isinf(yl.ff_c)
    assert yl.phi_e == pytest.approx(math.degrees(math.atan(0.5)), abs=1e-6)
    assert yl.phi_st == pytest.approx(math.degrees(math.atan(0.5)))


def test_cohesive_locus_gives_finite_flow_function():
    s = np.array([1e3, 2e3])
    yl = A.evaluate_locus(3e3, 0.5 * 3e3 + 300, s, 0.5 * s + 400)
    assert yl.sigma_c > 0 and 1 < yl.ff_c < 100
    assert yl.sigma_1 > yl.sigma_pre  # the major principal stress exceeds the normal stress


def test_fit_refuses_bad_points():
    with pytest.raises(ParameterError, match="sigma"):
        A.fit_yield_locus([1e3], [1.0])
    with pytest.raises(ParameterError, match="different"):
        A.fit_yield_locus([1e3, 1e3], [1.0, 2.0])


def test_love_weber_counts_wall_contacts():
    """A sphere squeezed between two walls: sigma_zz = F h / V (compression positive) from the
    wall branch of Love-Weber (the walls through the public Simulation wall API)."""
    from adhesio import dem
    r, h = 1e-3, 1.998e-3
    st = dem.ParticleState.spheres(np.array([[0.0, 0.0, h / 2]]), radius=r, density=2700.0)
    model = dem.ContactModel([dem.HertzMindlin(E=1e9, nu=0.25, mu=0.5)])
    walls = dem.box_walls((-2e-3, -2e-3, 0.0), (2e-3, 2e-3, h), faces=("z-", "z+"))
    sim = dem.Simulation(st, model, walls=walls, dt=1e-8, gravity=(0, 0, 0), energy_every=0)
    sim.compute_forces()
    F = sim.wall_force(0)[2]
    assert F < 0 < sim.wall_force(1)[2]  # pushed down on the floor, up on the lid
    V = 1e-9
    s = A.love_weber(sim, V, kinetic=False)
    assert s[2, 2] == pytest.approx(abs(F) * h / V, rel=1e-9)
    assert abs(s[0, 0]) < 1e-12 * abs(s[2, 2])
