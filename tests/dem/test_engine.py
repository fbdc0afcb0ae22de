"""Engine mechanics: history across rebuilds and reallocation, thread-count independence,
time-step refusal, walls (moving, servo), parameter validation."""
from __future__ import annotations

import numba
import numpy as np
import pytest

from adhesio.contact.tomas import history as H
from adhesio.contact.peers.hertz_mindlin import HM_S
from adhesio.dem import (ContactModel, HertzMindlin, ParticleState, PlaneWall, Servo, Simulation,
                         box_walls, rayleigh_time)
from adhesio.errors import ParameterError

R, RHO = 0.5e-3, 2700.0
HM = HertzMindlin(E=1e7, nu=0.28, mu=0.5, restitution=0.5)


def sheared_pair():
    """Two overlapping spheres sliding tangentially: a contact with a loaded tangential spring."""
    st = ParticleState.spheres([[0, 0, 0], [2 * R - 2e-6, 0, 0]], R, RHO,
                               v=[[0, 0, 0], [0, 2e-3, 0]])
    return st


def _row(sim, id_i, id_j):
    st = sim.state
    a, b = st.rows([id_i, id_j])
    return sim.contacts.find(int(a), int(b))


def test_history_survives_forced_rebuild_sort_and_capacity_growth():
    st = sheared_pair()
    # a third far-away particle so that the spatial sort really permutes rows
    st2 = ParticleState.spheres(np.vstack([[[5e-3, 5e-3, 5e-3]], st.x]), R, RHO,
                                v=np.vstack([[[0, 0, 0]], st.v]))
    ref = Simulation(st2.copy(), ContactModel([HM]), dt=1e-6, gravity=(0, 0, 0), sort_every=0)
    sim = Simulation(st2, ContactModel([HM]), dt=1e-6, gravity=(0, 0, 0), capacity=1, sort_every=1)
    ref.run(20)
    sim.run(10)
    c = _row(sim, 1, 2)
    before = sim.contacts.hist[c].copy()
    assert np.linalg.norm(before[HM_S:HM_S + 3]) > 0  # a loaded tangential spring
    grows = sim.contacts.grows
    sim.rebuild(sort=True)
    sim.contacts.reserve(4 * sim.contacts.capacity)
    assert sim.contacts.grows > grows
    c2 = _row(sim, 1, 2)
    np.testing.assert_array_equal(sim.contacts.hist[c2], before)
    sim.run(10)
    # the continued run is the uninterrupted one (up to summation order)
    np.testing.assert_allclose(sim.state.by_id("x"), ref.state.by_id("x"), rtol=0, atol=1e-15)
    np.testing.assert_allclose(sim.state.by_id("v"), ref.state.by_id("v"), rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(sim.contacts.hist[_row(sim, 1, 2)], ref.contacts.hist[_row(ref, 1, 2)],
                               rtol=1e-12)


def test_separated_contact_is_reset():
    st = ParticleState.spheres([[0, 0, 0], [2 * R - 1e-6, 0, 0]], R, RHO,
                               v=[[0, 0, 0], [0.05, 1e-3, 0]])
    sim = Simulation(st, ContactModel([HM]), dt=1e-6, gravity=(0, 0, 0), sort_every=0)
    sim.run(5)
    c = _row(sim, 0, 1)
    assert sim.contacts.live[c] and np.any(sim.contacts.hist[c] != 0)
    sim.run(200)  # flies apart, still within the skin
    c = _row(sim, 0, 1)
    if c >= 0:
        assert not sim.contacts.live[c]
        assert np.all(sim.contacts.hist[c] == 0)


def small_bed(n=216, seed=4):
    rng = np.random.default_rng(seed)
    g = (np.stack(np.meshgrid(*[np.arange(6)] * 3, indexing="ij"), -1).reshape(-1, 3) + 0.5) * 2.05 * R
    x = g + rng.uniform(-0.02 * R, 0.02 * R, g.shape)
    st = ParticleState.spheres(x[:n], rng.uniform(0.9 * R, 1.0 * R, n), RHO,
                               v=rng.normal(0, 0.01, (n, 3)))
    walls = box_walls((0, 0, 0), (12.3 * R, 12.3 * R, 40 * R), faces=("x-", "x+", "y-", "z-"))
    return st, walls


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 threads")
def test_results_do_not_depend_on_thread_count():
    out = []
    for threads in (1, 2):
        st, walls = small_bed()
        sim = Simulation(st, ContactModel([HM]), walls=walls, dt=5e-6, threads=threads)
        sim.run(400)
        assert sim.rebuilds >= 1
        out.append((sim.state.by_id("x"), sim.state.by_id("omega"), sim.energy["kinetic"][-1]))
    np.testing.assert_array_equal(out[0][0], out[1][0])  # per-particle sums in a fixed order
    np.testing.assert_array_equal(out[0][1], out[1][1])
    assert out[0][2] == pytest.approx(out[1][2], rel=1e-12)


def test_timestep_estimate_and_refusal():
    st, walls = small_bed()
    sim = Simulation(st, ContactModel([HM]), walls=walls)
    G = HM.E / (2 * (1 + HM.nu))
    t_r = rayleigh_time(float(st.radius.min()), RHO, G, HM.nu)
    assert sim.timestep.rayleigh == pytest.approx(t_r)
    assert sim.dt == sim.timestep.recommended <= sim.timestep.limit
    # the peer benchmark's figure: T_R = 4.48e-5 s for R = 0.5 mm
    assert rayleigh_time(0.5e-3, 2700, G, 0.28) == pytest.approx(4.48e-5, rel=2e-3)
    bad = 3 * sim.timestep.limit
    st2, walls2 = small_bed()
    with pytest.raises(ValueError, match=r"dt = .*stable limit") as exc:
        Simulation(st2, ContactModel([HM]), walls=walls2, dt=bad)
    assert f"{sim.timestep.limit:.4g}" in str(exc.value)
    assert isinstance(exc.value, ParameterError)
    forced = Simulation(st2, ContactModel([HM]), walls=walls2, dt=bad, force=True)
    assert forced.dt == bad


def test_moving_and_servo_walls():
    """A sphere between a floor and a servo lid: at rest the lid carries the target force and
    sits where two Hertz contacts under that force put it; a prescribed wall moves as told."""
    F = 1e-3
    st = ParticleState.spheres([[0, 0, R]], R, RHO)
    floor = PlaneWall((0, 0, 0), (0, 0, 1))
    lid = PlaneWall((0, 0, 2 * R + 1e-5), (0, 0, -1), servo=Servo(stress=F / 1e-6, area=1e-6,
                                                                  max_speed=0.01))
    mover = PlaneWall((0, 0, -1e-3), (1, 0, 0), velocity=(0.02, 0, 0))  # sweeps towards x > 0
    sim = Simulation(st, ContactModel([HM]), walls=[floor, lid, mover], dt=5e-6, gravity=(0, 0, 0))
    sim.run(4000)
    assert mover.point[0] == pytest.approx(0.02 * sim.state.time, rel=1e-9)
    assert mover.velocity[0] == 0.02
    assert -lid.force @ lid.normal == pytest.approx(F, rel=1e-3)
    assert -floor.force[2] == pytest.approx(F, rel=1e-3)
    e_eff = HM.E / (2 * (1 - HM.nu ** 2))  # sphere against a wall of the same material
    delta = (3 * F / (4 * e_eff * np.sqrt(R))) ** (2 / 3)
    assert lid.point[2] == pytest.approx(2 * R - 2 * delta, abs=1e-3 * delta)
    assert sim.energy["work_walls"][-1] > 0  # the lid pushed the sphere


def test_bad_input_is_refused():
    st, walls = small_bed()
    with pytest.raises(ParameterError, match="material"):
        Simulation(st, ContactModel([HM]), walls=[PlaneWall((0, 0, 0), (0, 0, 1), material=3)])
    with pytest.raises(ParameterError, match="restitution"):
        HertzMindlin(E=1e7, nu=0.3, mu=0.5, restitution=1.5)
    with pytest.raises(ParameterError, match="box"):
        Simulation(st, ContactModel([HM]), periodic=(True, False, False))
    with pytest.raises(ParameterError, match="pairs"):
        from adhesio.dem import Tomas2007
        from adhesio.material import limestone
        ContactModel([HM, Tomas2007(limestone())])
    st.x[3, 0] = np.nan
    with pytest.raises(ParameterError, match=r"x\[3\]"):
        Simulation(st, ContactModel([HM]))


def test_contact_arrays_and_memory():
    st, walls = small_bed()
    sim = Simulation(st, ContactModel([HM]), walls=walls, dt=5e-6)
    sim.run(200)
    d = sim.contact_arrays()
    assert len(d["i"]) > 0 and np.all(d["j"] >= 0) and np.all(d["fn"] != 0)
    assert np.all(d["wall_k"] >= 0) and len(d["wall_i"]) > 0
    assert sim.nbytes() / st.n < 4000
    assert H.N_F == 1


def _lid_sim():
    F = 1e-3
    st = ParticleState.spheres([[0, 0, R]], R, RHO)
    walls = [PlaneWall((0, 0, 0), (0, 0, 1), name="floor"),
             PlaneWall((0, 0, 2 * R + 1e-5), (0, 0, -1), name="lid")]
    sim = Simulation(st, ContactModel([HM]), walls=walls, dt=5e-6, gravity=(0, 0, 0))
    return sim, Servo(stress=F / 1e-6, area=1e-6, max_speed=0.01), F


def test_wall_control_api():
    """set_wall_servo / set_wall_velocity switch a wall's motion; the readers return copies."""
    sim, servo, F = _lid_sim()
    lid = sim.wall_index("lid")
    sim.set_wall_servo(lid, servo)
    assert sim.wall_servo(lid) == servo and sim.walls[lid].servo == servo
    sim.run(4000)
    assert -sim.wall_force(lid) @ sim.wall_normal(lid) == pytest.approx(F, rel=1e-3)
    np.testing.assert_array_equal(sim.wall_force(lid), sim.walls[lid].force)
    f = sim.wall_force(lid)
    f[...] = 0.0  # a copy: the engine's array is untouched
    assert sim.wall_force(lid)[2] != 0.0
    z = sim.wall_position(lid)[2]
    # a prescribed velocity switches the servo off; the wall moves exactly as told
    sim.set_wall_velocity(lid, (0.0, 0.0, 0.01))
    assert sim.wall_servo(lid) is None and np.all(sim._servo[lid] == 0.0)
    sim.run(100)
    assert sim.wall_position(lid)[2] == pytest.approx(z + 0.01 * 100 * sim.dt, rel=1e-12)
    np.testing.assert_array_equal(sim.wall_velocity(lid), [0.0, 0.0, 0.01])
    # servo off: the wall stops
    sim.set_wall_servo(lid, servo)
    sim.set_wall_servo(lid, None)
    z = sim.wall_position(lid)[2]
    sim.run(10)
    assert sim.wall_position(lid)[2] == z and sim.wall_servo(lid) is None
    np.testing.assert_array_equal(sim.wall_normal(0), [0, 0, 1])


def test_wall_control_api_refuses_bad_input():
    sim, servo, _ = _lid_sim()
    for k in (-1, 2, True, 1.0, "lid"):
        with pytest.raises(ParameterError, match="parameter k "):
            sim.set_wall_velocity(k, (0, 0, 0))
        with pytest.raises(ParameterError, match="parameter k "):
            sim.wall_force(k)
    for v in ((0, 0, np.nan), (0, np.inf, 0), (1, 2), "fast"):
        with pytest.raises(ParameterError, match="velocity"):
            sim.set_wall_velocity(1, v)
    with pytest.raises(ParameterError, match="servo"):
        sim.set_wall_servo(1, 0.5)
    with pytest.raises(ParameterError, match="name"):
        sim.wall_index("roof")
    np.testing.assert_array_equal(sim.wall_velocity(1), 0.0)  # nothing changed


def test_wall_settings_survive_a_checkpoint_bitwise(tmp_path):
    """A servo set through the API is in the checkpoint: a fresh simulation restored from it
    continues bitwise and reports the same servo."""
    from adhesio.dem import io

    sim, servo, _ = _lid_sim()
    sim.set_wall_servo(1, servo)
    sim.set_wall_velocity(0, (1e-3, 0, 0))
    sim.run(300)
    io.save_checkpoint(tmp_path / "c.h5", sim)
    sim.run(300)
    fresh, _, _ = _lid_sim()
    io.restore_checkpoint(fresh, tmp_path / "c.h5")
    assert fresh.wall_servo(1) == servo and fresh.wall_servo(0) is None
    np.testing.assert_array_equal(fresh.wall_velocity(0), [1e-3, 0, 0])
    fresh.run(300)
    for k in ("x", "v", "omega"):
        np.testing.assert_array_equal(getattr(fresh.state, k), getattr(sim.state, k))
    for k in (0, 1):
        np.testing.assert_array_equal(fresh.wall_position(k), sim.wall_position(k))
        np.testing.assert_array_equal(fresh.wall_force(k), sim.wall_force(k))


def test_unlike_tomas_pair_error_says_how_and_the_advice_works():
    import dataclasses

    from adhesio.dem import Tomas2007
    from adhesio.dem.laws import Tomas2007Law
    from adhesio.material import limestone

    stiff, soft = limestone(), dataclasses.replace(limestone(), E1=1e11, E2=1e11)
    with pytest.raises(ParameterError) as exc:
        ContactModel([Tomas2007(stiff), Tomas2007(soft, name="soft")])
    msg = str(exc.value)
    assert exc.value.name == "pairs[(0, 1)]"
    assert "'soft'" in msg and "a TomasMaterial describes a pair" in msg
    assert "pairs={(0, 1): Tomas2007(TomasMaterial(r1=..., r2=..., E1=..., nu1=..., E2=..." in msg
    mixed = dataclasses.replace(limestone(), E2=1e11)  # the contact of the two: its own data
    cm = ContactModel([Tomas2007(stiff), Tomas2007(soft)], pairs={(0, 1): Tomas2007(mixed)})
    assert cm.model_id[0, 1] == cm.model_id[1, 0] == Tomas2007Law.id
    with pytest.raises(ParameterError, match=r"pairs\[\(0, 1\)\].*HertzMindlin\(E=\.\.\."):
        ContactModel([HM, Tomas2007(stiff)])




def test_compute_forces_runs_small_systems_on_one_thread(monkeypatch):
    """compute_forces applies the simulation's thread rule as run() does (a two-body call on
    several threads costs more than the evaluation), and restores numba's count after."""
    seen = []
    real = numba.set_num_threads
    monkeypatch.setattr(numba, "set_num_threads", lambda k: (seen.append(int(k)), real(k)))
    st = ParticleState.spheres([[0, 0, 0], [1.9e-3, 0, 0]], 1e-3, 2500.0)
    sim = Simulation(st, ContactModel([HertzMindlin(E=7e10, nu=0.25, mu=0.5)]), gravity=(0, 0, 0))
    before = numba.get_num_threads()
    sim.compute_forces(1e-7)
    assert seen[0] == 1 and numba.get_num_threads() == before
    assert sim.contacts.n_active == 1 and sim.state.force[0, 0] < 0   # the pair repels
