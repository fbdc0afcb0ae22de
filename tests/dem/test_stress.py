"""The Love-Weber stress (adhesio.dem.engine.stress): the compiled kernel of a periodic cell and the
general numpy form give the same tensor for one sheared, frictional, fully periodic cell."""
import numpy as np
import pytest

from adhesio.dem import ContactModel, HertzMindlin, ParticleState, Simulation
from adhesio.dem.scenario import random_packing
from adhesio.dem.engine.stress import love_weber

RATE = 40.0          # Lees-Edwards shear rate [1/s]


@pytest.fixture(scope="module")
def cell():
    """100 frictional spheres (d = 0.9-1.1 mm, grown by 8 % into contact) in a periodic
    5 x 5 x 7 mm box, random velocities, sheared for 40 steps: tangential forces, a
    Lees-Edwards shift and rows across z."""
    lo, hi = np.zeros(3), np.array([5e-3, 5e-3, 7e-3])
    x, r = random_packing(100, 0.45e-3, 0.55e-3, lo, hi, 7, periodic=(0, 1, 2))
    rng = np.random.default_rng(7)
    v = rng.normal(0.0, 0.02, (len(r), 3))
    st = ParticleState.spheres(x, 1.08 * r, 2500.0, v=v)
    hm = HertzMindlin(E=1e7, nu=0.3, mu=0.4, restitution=0.5)
    sim = Simulation(st, ContactModel([hm]), box=(lo, hi), periodic=(True, True, True),
                     dt=2e-6, gravity=(0, 0, 0), max_overlap=0.1, threads=1)
    sim.set_shear_rate(RATE)
    sim.run(40)
    return sim


def _stream(z0):
    def field(z):
        u = np.zeros((len(z), 3))
        u[:, 0] = RATE * (z - z0)
        return u
    return field


def test_the_state_exercises_every_term(cell):
    cl = cell.contacts
    n = cl.n_active
    live = cl.live[:n].astype(bool) & (cl.j[:n] >= 0)
    assert live.sum() >= 30                                   # interacting rows
    assert np.any(cl.img[:n][live, 2] != 0)                   # rows across z (shifted images)
    assert cell.image_shift != 0.0
    f = cl.fo[:n][live, 0:3]
    b = cell.contact_arrays()["branch_vector"]
    ft = np.linalg.norm(np.cross(f, b / np.linalg.norm(b, axis=1)[:, None]), axis=1)
    assert np.max(ft) > 1e-3 * np.max(np.linalg.norm(f, axis=1))    # tangential forces
    s_all = love_weber(cell, np.prod(cell.box_length))
    s_static = love_weber(cell, np.prod(cell.box_length), kinetic=False)
    assert np.max(np.abs(s_all - s_static)) > 1e-6 * np.max(np.abs(s_static))
    assert abs(s_static[0, 2]) > 1e-6 * abs(s_static[2, 2])


@pytest.mark.parametrize("z0_rel", [0.5, 0.2])
def test_compiled_cell_stress_equals_the_numpy_form(cell, z0_rel):
    """Same l (x) f sum over rows (l to the shifted image of j), same kinetic part with the
    streaming profile rate (z - z0) e_x removed, same volume Lx Ly Lz, same symmetrisation."""
    z0 = float(cell.box_lo[2] + z0_rel * cell.box_height)
    volume = float(np.prod(cell.box_length[:2]) * cell.box_height)
    compiled = cell.cell_stress(z0)
    general = love_weber(cell, volume, velocity_field=_stream(z0))
    scale = np.max(np.abs(general))
    assert scale > 0
    np.testing.assert_allclose(compiled, general, rtol=0, atol=1e-12 * scale)
    np.testing.assert_array_equal(compiled, compiled.T)
    # without the profile removed the kinetic parts differ: the comparison above can fail
    assert np.max(np.abs(love_weber(cell, volume) - compiled)) > 1e-9 * scale


def test_the_default_z0_is_the_box_centre(cell):
    z0 = float(cell.box_lo[2] + 0.5 * cell.box_height)
    np.testing.assert_array_equal(cell.cell_stress(), cell.cell_stress(z0))


def test_the_powder_analysis_name_is_the_stress_module_function():
    from adhesio.dem.engine import integrate, stress
    from adhesio.powder import analysis

    assert analysis.love_weber is stress.love_weber
    assert integrate.cell_stress is stress.cell_stress


def test_an_elastic_gas_between_walls_presses_on_them_with_its_love_weber_stress():
    """60 spheres (phi = 0.03) at ~1 m/s between two walls, x and y periodic: the time mean of
    sigma_zz over the cell equals the mean force per area on the walls (the momentum balance
    of the box).  Measured: walls 78 Pa; contact part 14 Pa + sum m v_z^2 / V 63 Pa = 77.5 Pa
    (within 1 % for three seeds); with the kinetic part's sign reversed it would be -49 Pa."""
    from adhesio.dem import box_walls

    side = 10e-3
    lo, hi = np.zeros(3), np.full(3, side)
    x, r = random_packing(60, 0.5e-3, 0.5e-3, lo, hi, 1, periodic=(0, 1))
    v = np.random.default_rng(1).normal(0.0, 1.0, (60, 3))
    hm = HertzMindlin(E=1e7, nu=0.3, mu=0.0, restitution=0.999)
    sim = Simulation(ParticleState.spheres(x, r, 2500.0, v=v), ContactModel([hm]),
                     walls=box_walls(lo, hi, faces=("z-", "z+")), box=(lo, hi),
                     periodic=(True, True, False), dt=2e-6, gravity=(0, 0, 0), threads=1)
    szz, wall = [], []
    for _ in range(1500):
        sim.run(20)
        szz.append(love_weber(sim, side ** 3)[2, 2])
        wall.append(0.5 * (abs(sim.wall_force(0)[2]) + abs(sim.wall_force(1)[2])) / side ** 2)
    assert np.mean(wall) > 10.0
    assert np.mean(szz) == pytest.approx(np.mean(wall), rel=0.05)
