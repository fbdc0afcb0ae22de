"""Lees-Edwards boundaries: images across z shifted and moving along x (simple shear, no walls)."""
from __future__ import annotations

import numpy as np
import pytest

from adhesio.dem import ContactModel, HertzMindlin, ParticleState, Simulation
from adhesio.dem.io import restore_checkpoint, save_checkpoint
from adhesio.dem.engine.neighbors import brute_force_pairs
from adhesio.errors import ParameterError

HM = HertzMindlin(E=1e7, nu=0.3, mu=0.5, restitution=0.5)
R = 0.5e-3
RHO = 2500.0


def _pairs(sim):
    cl, st = sim.contacts, sim.state
    n = cl.n_active
    i, j = cl.i[:n], cl.j[:n]
    pp = j >= 0
    return set(zip(st.id[i[pp]].tolist(), st.id[j[pp]].tolist()))


@pytest.mark.parametrize("shift_fraction", [0.0, 0.37, 0.93])
def test_candidates_match_brute_force_with_a_shift(shift_fraction):
    rng = np.random.default_rng(3)
    lo, hi = np.zeros(3), np.array([12e-3, 10e-3, 9e-3])
    x = rng.uniform(lo, hi, (400, 3))
    st = ParticleState.spheres(x, rng.uniform(0.5e-3, 1.0e-3, 400), RHO)
    sim = Simulation(st, ContactModel([HM]), box=(lo, hi), periodic=(True, True, True),
                     shear_rate=10.0, skin=0.3e-3, gravity=(0, 0, 0), sort_every=1)
    sim._pbc[3] = shift_fraction * hi[0]   # as if sheared that far
    sim.rebuild()
    ref = brute_force_pairs(st.x, st.radius, st.id, st.material, sim._cut, sim.skin, lo, hi,
                            (True, True, True), shift=sim.image_shift)
    assert len(ref) > 300
    assert _pairs(sim) == ref
    if shift_fraction:
        # the shift changes which pairs across z are candidates
        plain = brute_force_pairs(st.x, st.radius, st.id, st.material, sim._cut, sim.skin, lo, hi,
                                  (True, True, True))
        assert plain != ref


def _pair_across_z(periodic_image: bool, shift0: float, rate: float, mu: float = 0.5):
    """Particle A near the top of a periodic box, B near the bottom, so that B's image above
    the box (shifted by shift0 along x, moving at U = rate Lz) overlaps A; or (reference) the
    same two spheres in free space with B placed at its image and moving at U."""
    L = np.array([8e-3, 8e-3, 8e-3])
    a = np.array([4.0e-3, 4e-3, L[2] - 0.55e-3])
    b = np.array([4.0e-3 - shift0 + 0.3e-3, 4e-3, 0.40e-3])
    U = rate * L[2]
    hm = HertzMindlin(E=1e7, nu=0.3, mu=mu, restitution=0.5)
    if periodic_image:
        st = ParticleState.spheres(np.array([a, b]), R, RHO)
        sim = Simulation(st, ContactModel([hm]), box=(np.zeros(3), L),
                         periodic=(True, True, True), shear_rate=rate, dt=2e-6,
                         gravity=(0, 0, 0), energy_every=0)
        sim._pbc[3] = shift0
        sim._pbc[5] = shift0
    else:
        st = ParticleState.spheres(np.array([a, b + [shift0, 0.0, L[2]]]), R, RHO)
        st.v[1, 0] = U
        sim = Simulation(st, ContactModel([hm]), dt=2e-6, gravity=(0, 0, 0), energy_every=0)
    return sim


def test_a_moving_image_acts_like_a_real_sphere_moving_with_it():
    """A sphere touching the sheared image of another follows the same path as next to a real
    sphere at the image's place, moving at the image's speed."""
    shift0, rate = 2.9e-3, 20.0
    le = _pair_across_z(True, shift0, rate)
    ref = _pair_across_z(False, shift0, rate)
    for sim in (le, ref):
        sim.run(400)
    # A (id 0) in both; B's real position in the LE box is its image minus the offsets
    ia = int(np.flatnonzero(le.state.id == 0)[0])
    ra = int(np.flatnonzero(ref.state.id == 0)[0])
    np.testing.assert_allclose(le.state.x[ia], ref.state.x[ra], rtol=0, atol=1e-15)
    np.testing.assert_allclose(le.state.v[ia], ref.state.v[ra], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(le.state.omega[ia], ref.state.omega[ra], rtol=1e-9, atol=1e-9)
    # the image drags A along +x (friction), and pushes it down
    assert le.state.v[ia, 0] > 1e-4 and le.state.v[ia, 2] < 0.0
    assert le.image_shift == pytest.approx(shift0 + rate * 8e-3 * 400 * 2e-6, rel=1e-12)


def test_set_shear_rate_is_validated():
    st = ParticleState.spheres(np.array([[1e-3, 1e-3, 1e-3]]), R, RHO)
    box = (np.zeros(3), np.full(3, 8e-3))
    with pytest.raises(ParameterError, match="shear_rate"):
        Simulation(st, ContactModel([HM]), box=box, periodic=(True, True, False), shear_rate=1.0,
                   gravity=(0, 0, 0))
    sim = Simulation(st, ContactModel([HM]), box=box, periodic=(True, False, True), gravity=(0, 0, 0))
    for bad in (float("nan"), float("inf"), "1", True):
        with pytest.raises(ParameterError, match="shear_rate"):
            sim.set_shear_rate(bad)
    sim.set_shear_rate(-3.0)
    assert sim.shear_rate == pytest.approx(-3.0)


def _sheared_gas(threads=1, rate=300.0, n_side=4, mu=0.5, restitution=0.5):
    """A dilute gas (volume fraction 0.18) in a periodic cube under Lees-Edwards shear."""
    L = 8e-3
    g = (np.arange(n_side) + 0.5) * L / n_side
    x = np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1).T
    rng = np.random.default_rng(5)
    x += rng.uniform(-0.2e-3, 0.2e-3, x.shape)
    st = ParticleState.spheres(x, rng.uniform(0.6e-3, 0.8e-3, len(x)), RHO)
    st.v[:] = rng.normal(0.0, 0.05, st.v.shape)
    st.v[:, 0] += rate * (st.x[:, 2] - 0.5 * L)    # the streaming profile
    hm = HertzMindlin(E=1e7, nu=0.3, mu=mu, restitution=restitution)
    return Simulation(st, ContactModel([hm]), box=(np.zeros(3), np.full(3, L)),
                      periodic=(True, True, True), shear_rate=rate, dt=2e-6, gravity=(0, 0, 0),
                      energy_every=200, threads=threads)


def test_sheared_elastic_gas_keeps_the_energy_balance():
    """Strain 1.8 (the shift wraps, spheres cross z and are remapped): in an elastic,
    frictionless gas the work of the moving images, with the kinetic energy that the remap
    changes, is all the energy that comes in (work_walls): the balance closes to 1e-3 of it
    (without that work the error would be all of it)."""
    sim = _sheared_gas(rate=300.0, mu=0.0, restitution=1.0)
    sim.run(3000)
    e = sim.energy
    w = e["work_walls"][-1]
    assert w > 1e-3 * e["kinetic"][0]
    err = np.abs(np.asarray(e["balance_error"]))
    assert err[-1] < 1e-3 * w
    assert np.max(err) < 1e-2 * w    # (mid-collision samples: the step's O(dt^2) wobble)
    assert 0.0 <= sim.image_shift < 8e-3
    assert sim.rebuilds > 3


def test_sheared_frictional_gas_keeps_the_imposed_profile():
    """Inelastic, frictional spheres: the shear pumps energy in, the contacts dissipate it, and
    the mean velocity profile keeps the imposed rate; the spheres stay in the box."""
    rate = 300.0
    sim = _sheared_gas(rate=rate)
    sim.run(3000)
    e = sim.energy
    w = e["work_walls"][-1]
    dissipated = e["dissipated_damping"][-1] + e["dissipated_friction"][-1]
    assert w > 0.0 and dissipated > 0.5 * w
    # (Mindlin's incremental tangential spring is not exactly conservative: a few per cent of
    # the friction work, as without shear)
    assert abs(e["balance_error"][-1]) < 0.1 * dissipated
    st = sim.state
    assert np.all((st.x >= -1e-3) & (st.x <= 9e-3))
    slope = np.polyfit(st.x[:, 2], st.v[:, 0], 1)[0]
    assert 0.6 * rate < slope < 1.4 * rate


def test_sheared_run_does_not_depend_on_threads_and_restarts_exactly(tmp_path):
    a = _sheared_gas(threads=1)
    b = _sheared_gas(threads=2)
    a.run(700)
    b.run(700)
    np.testing.assert_array_equal(a.state.x, b.state.x)
    np.testing.assert_array_equal(a.state.v, b.state.v)
    path = save_checkpoint(tmp_path / "checkpoint_le.h5", a)
    a.run(500)
    c = _sheared_gas(threads=1)
    c.set_shear_rate(0.0)              # the checkpoint brings the rate back
    restore_checkpoint(c, path)
    assert c.shear_rate == pytest.approx(300.0)
    c.run(500)
    np.testing.assert_array_equal(a.state.x, c.state.x)
    np.testing.assert_array_equal(a.state.v, c.state.v)
    assert c.image_shift == a.image_shift



# ----------------------------------------------------------------------------- a box deformed along z
def test_prescribed_box_rate_sets_the_period():
    st = ParticleState.spheres(np.array([[4e-3, 4e-3, 4e-3]]), R, RHO)
    sim = Simulation(st, ContactModel([HM]), box=(np.zeros(3), np.full(3, 8e-3)),
                     periodic=(False, False, True), dt=1e-5, gravity=(0, 0, 0), energy_every=0)
    sim.set_box_rate(-20.0)
    sim.run(1000)
    assert sim.box_height == pytest.approx(8e-3 * (1 - 20.0 * 1e-5) ** 1000, rel=1e-12)
    assert sim.box_rate == pytest.approx(-20.0)
    sim.set_box_rate(0.0)
    sim.run(10)
    assert sim.box_height == pytest.approx(8e-3 * (1 - 20.0 * 1e-5) ** 1000, rel=1e-12)


def test_an_image_moving_along_z_acts_like_a_real_sphere_moving_with_it():
    """The images above the box come down at dLz/dt (a box compressed along z): A, touching
    the image of B, follows the path it has next to a real sphere there moving at that speed."""
    L = 8e-3
    a = np.array([4.0e-3, 4e-3, L - 0.55e-3])
    b = np.array([3.8e-3, 4e-3, 0.42e-3])
    speed = -0.05
    hm = HertzMindlin(E=1e7, nu=0.3, mu=0.5, restitution=0.5)
    st = ParticleState.spheres(np.array([a, b]), R, RHO)
    le = Simulation(st, ContactModel([hm]), box=(np.zeros(3), np.full(3, L)),
                    periodic=(True, True, True), dt=2e-6, gravity=(0, 0, 0), energy_every=0)
    le._pbc[6] = speed                  # a constant dLz/dt (PBC_LDOT; the box is not driven)
    st2 = ParticleState.spheres(np.array([a, b + [0.0, 0.0, L]]), R, RHO)
    st2.v[1, 2] = speed
    ref = Simulation(st2, ContactModel([hm]), dt=2e-6, gravity=(0, 0, 0), energy_every=0)
    le.run(300)
    ref.run(300)
    ia = int(np.flatnonzero(le.state.id == 0)[0])
    ra = int(np.flatnonzero(ref.state.id == 0)[0])
    np.testing.assert_allclose(le.state.x[ia], ref.state.x[ra], rtol=0, atol=1e-15)
    np.testing.assert_allclose(le.state.v[ia], ref.state.v[ra], rtol=1e-9, atol=1e-12)
    assert le.state.v[ia, 2] < -1e-3    # pushed down by the image coming down
    assert le.box_height == pytest.approx(L + speed * 300 * 2e-6, rel=1e-12)


def test_compressed_and_sheared_elastic_gas_keeps_the_energy_balance():
    sim = _sheared_gas(rate=300.0, mu=0.0, restitution=1.0)
    sim.set_box_rate(-30.0)
    sim.run(3000)                       # Lz: 8 -> 6.6 mm, strain 1.5
    e = sim.energy
    assert sim.box_height < 0.85 * 8e-3
    w = e["work_walls"][-1]
    assert w > 1e-3 * e["kinetic"][0]
    err = np.abs(np.asarray(e["balance_error"]))
    assert err[-1] < 1e-3 * w and np.max(err) < 1e-2 * w


def _packing(threads=1):
    """270 frictional spheres (d = 0.9-1.1 mm) in a periodic 6 x 6 x 12 mm box, solid fraction 0.34."""
    from adhesio.dem.scenario import random_packing

    lo, hi = np.zeros(3), np.array([6e-3, 6e-3, 12e-3])
    x, r = random_packing(270, 0.45e-3, 0.55e-3, lo, hi, 1, periodic=(0, 1, 2))
    hm = HertzMindlin(E=1e7, nu=0.3, mu=0.3, restitution=0.5)
    return Simulation(ParticleState.spheres(x, r, RHO), ContactModel([hm]), box=(lo, hi),
                      periodic=(True, True, True), dt=5e-6, gravity=(0, 0, 0), energy_every=1000,
                      threads=threads)


def test_box_servo_consolidates_and_holds_the_stress_under_lees_edwards_shear():
    """A wall-free stress-controlled simple shear: the servo compresses the gas to
    sigma_zz = 500 Pa (solid fraction ~0.58), then holds it while the images shear the cell."""
    from adhesio.powder.analysis import love_weber

    sim = _packing()
    sim.set_box_servo(500.0, gain=0.02, max_rate=10.0)
    sim.run(16000)
    volume = 36e-6 * sim.box_height
    assert sim.box_stress() == pytest.approx(500.0, rel=0.01)
    # the compiled stress of the servo is the Love-Weber stress of the analysis module
    np.testing.assert_allclose(sim.cell_stress(), love_weber(sim, volume), rtol=0, atol=1e-9 * 500)
    phi = np.sum(4 / 3 * np.pi * sim.state.radius ** 3) / volume
    assert 0.5 < phi < 0.65
    rate = 5.0
    sim.set_shear_rate(rate)
    szz, ratio = [], []
    for _ in range(8):
        sim.run(2500)                   # strain 0.1 each
        s = love_weber(sim, 36e-6 * sim.box_height)
        szz.append(s[2, 2])
        ratio.append(-s[0, 2] / s[2, 2])
    # the compiled tensor under shear: the streaming profile out of the kinetic part
    z0 = 0.5 * sim.box_height

    def stream(z):
        u = np.zeros((len(z), 3))
        u[:, 0] = rate * (z - z0)
        return u

    lw = love_weber(sim, 36e-6 * sim.box_height, velocity_field=stream)
    np.testing.assert_allclose(sim.cell_stress(z0), lw, rtol=0, atol=1e-9 * 500)
    assert np.mean(szz) == pytest.approx(500.0, rel=0.1)
    assert 0.15 < np.mean(ratio[2:]) < 0.6          # the sample resists the shear
    st = sim.state
    assert 0.6 * rate < np.polyfit(st.x[:, 2], st.v[:, 0], 1)[0] < 1.4 * rate
    e = sim.energy
    assert abs(e["balance_error"][-1]) < 0.02 * e["work_walls"][-1]


def test_box_servo_restarts_exactly_and_validates(tmp_path):
    a = _packing()
    a.set_box_servo(500.0, gain=0.02, max_rate=10.0)
    a.set_shear_rate(5.0)
    a.run(3000)
    path = save_checkpoint(tmp_path / "checkpoint_box.h5", a)
    a.run(1500)
    b = _packing()
    restore_checkpoint(b, path)         # the servo, the rate and the deformed box come back
    b.run(1500)
    np.testing.assert_array_equal(a.state.x, b.state.x)
    assert a.box_height == b.box_height and a.box_rate == b.box_rate
    for bad in ((float("nan"), 0.01, 1.0, "stress"), (500.0, 0.0, 1.0, "gain"),
                (500.0, 0.01, -1.0, "max_rate")):
        with pytest.raises(ParameterError, match=bad[3]):
            a.set_box_servo(*bad[:3])
    with pytest.raises(ParameterError, match="strain_rate"):
        a.set_box_rate(float("inf"))
    open_z = Simulation(ParticleState.spheres(np.array([[1e-3, 1e-3, 1e-3]]), R, RHO),
                        ContactModel([HM]), box=(np.zeros(3), np.full(3, 8e-3)),
                        periodic=(True, True, False), gravity=(0, 0, 0))
    with pytest.raises(ParameterError, match="periodic along z"):
        open_z.set_box_rate(-1.0)
    with pytest.raises(ParameterError, match="x, y and z"):
        open_z.set_box_servo(500.0, gain=0.01, max_rate=1.0)
