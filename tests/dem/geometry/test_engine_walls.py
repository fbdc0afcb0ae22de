"""Mesh walls in the engine: a flat floor of many triangles against the infinite plane (bounce,
slide and roll across triangle edges, forces and history), a sphere rolling down a meshed
incline, convex edges and vertices as a plane through the feature, concave edges as two walls,
the energy ledger with moving and rotating meshes, and the no-mesh path unchanged."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from adhesio.dem import ContactModel, HertzMindlin, ParticleState, PlaneWall, Simulation, Tomas2007
from adhesio.dem.geometry import (GeometryWarning, MeshMotion, RigidTransform, TriangleMesh,
                                  primitives)
from adhesio.dem.geometry.walls import MeshWall
from adhesio.material import TomasMaterial

R, RHO = 1e-3, 2500.0


def floor_mesh(half=0.01, n=20, z=0.0, jitter=0.0, seed=0):
    """The square [-half, half]^2 in the plane z, in n x n squares of two triangles (diagonals
    alternating), inner vertices moved in-plane by up to ``jitter`` of a square."""
    g = np.linspace(-half, half, n + 1)
    X, Y = np.meshgrid(g, g, indexing="ij")
    if jitter:
        rng = np.random.default_rng(seed)
        d = 2 * half / n * jitter
        inner = (slice(1, -1), slice(1, -1))
        X[inner] += rng.uniform(-d, d, X[inner].shape)
        Y[inner] += rng.uniform(-d, d, Y[inner].shape)
    pts = np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, z)])
    tri = []
    for i in range(n):
        for j in range(n):
            a = i * (n + 1) + j
            b, c, d_ = a + n + 1, a + n + 2, a + 1
            tri += [(a, b, c), (a, c, d_)] if (i + j) % 2 else [(a, b, d_), (b, c, d_)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GeometryWarning)
        return TriangleMesh(pts, tri)


def hm_model(mu=0.4, rest=0.6):
    return ContactModel([HertzMindlin(E=1e8, nu=0.3, mu=mu, restitution=rest)])


def tomas_model():
    m = TomasMaterial.equal_spheres(2 * R, 1e8, 0.3, C_H=1e-19, a0=0.4e-9, p_f=3e5, mu_i=0.4,
                                    kappa_A=5.0 / 6.0, F_H0_given=2e-6, kappa_p_given=0.1,
                                    name="cohesive")
    return ContactModel([Tomas2007(m)])


class Series:
    """Per step: position, velocity, spin, the wall force and the contact's history row."""

    trigger = 1

    def __init__(self):
        self.rows = []

    def __call__(self, sim):
        st = sim.state
        if sim.meshes is not None and len(sim.meshes):
            ca = sim.meshes.contact_arrays(st)
            h = ca["history"][0] if len(ca["i"]) else np.zeros(sim.model.nhist)
            f = sim.meshes.wall_forces()[0][0]
            tri = ca["triangle"][0] if len(ca["i"]) else -1
        else:
            cl = sim.contacts
            live = np.flatnonzero(cl.live[:cl.n_active])
            h = cl.hist[live[0]].copy() if len(live) else np.zeros(sim.model.nhist)
            f = sim.wall_force(0)
            tri = -1
        self.rows.append((st.x[0].copy(), st.v[0].copy(), st.omega[0].copy(), f.copy(), h, tri))

    def stack(self, k):
        return np.array([r[k] for r in self.rows])


def _pair(model, mesh, x, v, w, dt, steps, gravity=(0.0, 0.0, -9.81)):
    out = []
    for walls, meshes in (([PlaneWall((0, 0, 0), (0, 0, 1))], ()), ((), [MeshWall(mesh)])):
        st = ParticleState.spheres([x], R, RHO, v=[v], omega=[w])
        sim = Simulation(st, model, walls=walls, meshes=meshes, dt=dt, gravity=gravity)
        s = Series()
        sim.run(steps, operations=[s])
        out.append((sim, s))
    return out


def _close(a, b, rel=1e-10, what=""):
    scale = max(float(np.abs(a).max()), 1e-300)
    err = float(np.abs(a - b).max())
    assert err <= rel * scale, f"{what}: max difference {err:.3g} of scale {scale:.3g}"


@pytest.mark.parametrize("law", ["hertz-mindlin", "tomas2007"])
def test_flat_floor_of_many_triangles_is_the_infinite_plane(law):
    """A sphere drops onto the floor, bounces, slides and rolls across tens of triangle edges
    (0.125 mm squares of alternating diagonals, jittered, under a sphere of R = 1 mm): position,
    velocity, spin, the force on the wall and the history row equal the plane wall's to 1e-10
    (relative to each series' largest value) at every step; for tomas2007 the force and the
    history's header to 1e-8 (the normals differ from the plane's by rounding, ~1e-16, and the
    plastic branches amplify that)."""
    model = hm_model(rest=0.3) if law == "hertz-mindlin" else tomas_model()
    mesh = floor_mesh(half=0.01, n=160, jitter=0.3)
    dt = 2e-7
    (ps, pser), (ms, mser) = _pair(model, mesh, (-0.004, -0.002, R * 1.001), (0.4, 0.15, -0.05),
                                   (-130.0, 380.0, 30.0), dt, 40000)
    tri = mser.stack(5)
    crossed = len(np.unique(tri[tri >= 0]))
    assert crossed > 15, crossed                      # many triangles, many edges crossed
    touching = (pser.stack(4)[:, 1] != 0).sum()
    assert touching > 5000                            # in contact: bouncing, sliding, rolling
    # Hertz-Mindlin: everything to 1e-10; tomas2007 (plastic and adhesive branches): the
    # trajectory to 1e-10, the force and the history's overlap, normal force and branch to 1e-8
    # (its unit directions of the tangential and rolling displacements are ill-conditioned where
    # those pass through zero: there the rounding of the normal turns them by up to 1e-3)
    for k, what in enumerate(("x", "v", "omega", "wall force", "history")):
        rel = 1e-10 if law == "hertz-mindlin" or k < 3 else 1e-8
        a, b = pser.stack(k), mser.stack(k)
        if law == "tomas2007" and what == "history":
            a, b = a[:, :3], b[:, :3]
        _close(a, b, rel, what)
    # it ended rolling (no slip at the contact point)
    st = ms.state
    slip = st.v[0, :2] - R * np.array([st.omega[0, 1], -st.omega[0, 0]])
    assert np.abs(slip).max() < 1e-2 * np.abs(st.v[0, :2]).max(), slip


def test_sphere_rolls_down_a_meshed_incline_as_the_analytic_roll():
    """A sphere on a meshed incline of angle theta rolls without slip (mu > 2/7 tan theta):
    the centre accelerates along the slope at 5/7 g sin theta."""
    theta = math.radians(20.0)
    mesh = floor_mesh(half=0.03, n=60, jitter=0.3).transformed(
        RigidTransform.from_axis_angle((0, 1, 0), theta))
    up = np.array([math.sin(theta), 0.0, math.cos(theta)])      # the incline's normal
    down = np.array([math.cos(theta), 0.0, -math.sin(theta)])   # down the slope
    x0 = -0.015 * down + up * (R - 2e-7)
    st = ParticleState.spheres([x0], R, RHO)
    model = hm_model(mu=0.6, rest=0.3)
    sim = Simulation(st, model, meshes=[MeshWall(mesh)], dt=1e-6)
    sim.run(2000)                                               # settle onto the slope
    s0, v0, t0 = float(st.x[0] @ down), float(st.v[0] @ down), st.time
    sim.run(100000)
    t = st.time - t0
    a = 5.0 / 7.0 * 9.81 * math.sin(theta)
    s = float(st.x[0] @ down) - s0
    assert s == pytest.approx(v0 * t + 0.5 * a * t * t, rel=0.01)
    assert float(st.v[0] @ down) == pytest.approx(v0 + a * t, rel=0.01)
    # on the slope all along, and rolling: omega about the slope's horizontal axis = v / R
    assert abs(float(st.x[0] @ up) - R) < 1e-5
    assert st.omega[0, 1] * R == pytest.approx(float(st.v[0] @ down), rel=0.01)


def _one_step_force(model, x, walls=(), meshes=()):
    st = ParticleState.spheres([x], R, RHO)
    sim = Simulation(st, model, walls=walls, meshes=meshes, dt=1e-7, gravity=(0, 0, 0))
    sim.compute_forces()
    return st.force[0].copy(), sim


@pytest.mark.parametrize("where", ["edge", "vertex"])
def test_convex_edge_and_vertex_force_is_the_zero_radius_sphere_contact(where):
    """A sphere pressed onto a convex edge or a vertex of a box: one contact, with normal
    (c - p)/|c - p| and overlap r - |c - p| (a sphere of zero radius at p); its force is that
    of a plane wall through p normal to c - p (R* = r, as every wall)."""
    box = primitives.box((0, 0, 0), (0.01, 0.01, 0.01), divisions=4)
    p = np.array([0.005, 0.01, 0.01]) if where == "edge" else np.array([0.01, 0.01, 0.01])
    d = np.array([0.0, 0.6, 0.8]) if where == "edge" else np.array([1.0, 1.0, 1.0]) / math.sqrt(3)
    c = p + d * (R - 2e-5)
    model = hm_model()
    f_mesh, sim = _one_step_force(model, c, meshes=[MeshWall(box)])
    ca = sim.meshes.contact_arrays(sim.state)
    assert len(ca["i"]) == 1
    np.testing.assert_allclose(ca["normal"][0], d, atol=1e-12)
    assert ca["overlap"][0] == pytest.approx(2e-5, rel=1e-9)
    f_plane, _ = _one_step_force(model, c, walls=[PlaneWall(p, d)])
    np.testing.assert_allclose(f_mesh, f_plane, rtol=1e-9, atol=1e-12 * np.abs(f_plane).max())
    assert f_mesh @ d > 0


def test_concave_edge_gives_two_contacts_summing_to_the_two_walls():
    """A sphere in the concave edge of a floor and a wall (inside an open box): two face
    contacts, whose forces sum to those of the two plane walls."""
    box = primitives.box((0, 0, 0), (0.01, 0.01, 0.01), divisions=3, open_faces=("z+",))
    c = np.array([R - 3e-5, 0.005, R - 2e-5])
    model = hm_model()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GeometryWarning)
        f_mesh, sim = _one_step_force(model, c, meshes=[MeshWall(box)])
    assert len(sim.meshes.contact_arrays(sim.state)["i"]) == 2
    f_plane, _ = _one_step_force(model, c, walls=[PlaneWall((0, 0, 0), (1, 0, 0)),
                                                  PlaneWall((0, 0, 0), (0, 0, 1))])
    np.testing.assert_allclose(f_mesh, f_plane, rtol=1e-9, atol=1e-12 * np.abs(f_plane).max())
    assert f_mesh[0] > 0 and f_mesh[2] > 0


@pytest.mark.parametrize("motion", ["translate", "rotate"])
def test_energy_ledger_closes_with_a_moving_mesh(motion):
    """Spheres on a moving floor (a conveyor) and in a rotating drum: the work of the mesh wall
    (force . velocity at the contact point, couple . omega) is booked, and the balance closes
    as it does with a plane wall in the same motion (the conveyor: the same run with a moving
    plane wall gives the same balance error and trajectory)."""
    model = hm_model(mu=0.4, rest=0.5)
    if motion == "translate":
        mesh = floor_mesh(half=0.02, n=16, jitter=0.2)
        mo = MeshMotion(velocity=(0.05, 0.0, 0.0))
        rng = np.random.default_rng(3)
        x = np.column_stack([np.linspace(-0.01, 0.006, 6), rng.uniform(-0.01, 0.01, 6),
                             np.full(6, 0.999 * R)])
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", GeometryWarning)
            mesh = primitives.cylinder(0.01, 0.004, segments=48, rings=2, closed=True)
        mo = MeshMotion.rotation((0, 0, 1), 20.0, centre=(0, 0, 0))
        x = np.array([[0.006, 0.0, 0.999 * R], [-0.006, 0.001, 0.999 * R], [0.0, 0.006, 0.999 * R]])
    st = ParticleState.spheres(x, R, RHO)
    sim = Simulation(st, model, meshes=[MeshWall(mesh, mo)], dt=2e-7, energy_every=500)
    sim.run(20000)
    e = sim.energy
    assert abs(e["work_walls"][-1]) > 1e-9                      # the wall did work
    err, turnover = sim.energy_balance()
    assert abs(err) < 2e-3 * turnover, (err, turnover, e["work_walls"][-1])
    # dragged along: the particles move with the wall
    if motion == "translate":
        assert st.v[:, 0].min() > 0.005
        ref = ParticleState.spheres(x, R, RHO)
        plane = Simulation(ref, model, walls=[PlaneWall((0, 0, 0), (0, 0, 1), velocity=(0.05, 0, 0))],
                           dt=2e-7, energy_every=500)
        plane.run(20000)
        err_p, _ = plane.energy_balance()
        assert abs(err) <= 1.01 * abs(err_p) + 1e-6 * turnover, (err, err_p)
        assert e["work_walls"][-1] == pytest.approx(plane.energy["work_walls"][-1], rel=1e-6)
        _close(plane.state.x, st.x, 1e-8, "x")
    else:
        assert (np.cross(st.x, st.v)[:, 2]).mean() > 0


def test_no_mesh_simulation_runs_the_plane_path():
    st = ParticleState.spheres([[0, 0, R]], R, RHO)
    sim = Simulation(st, hm_model(), walls=[PlaneWall((0, 0, 0), (0, 0, 1))], dt=1e-7)
    assert sim.meshes is None
    assert all(s.name != "meshes" for s, _ in sim.checkpoint_components())


def _drum_sim():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GeometryWarning)
        drum = primitives.cylinder(0.006, 0.004, segments=24, rings=2)      # an open tube
    floor = floor_mesh(half=0.01, n=8)                                      # its bottom
    rng = np.random.default_rng(5)
    g = np.stack(np.meshgrid(np.arange(-2, 3), np.arange(-2, 3), [0, 1], indexing="ij"), -1)
    x = g.reshape(-1, 3) * 2.05 * R + [0.0, 0.0, 0.999 * R]
    x[:, :2] += rng.uniform(-0.1, 0.1, (50, 2)) * R
    st = ParticleState.spheres(x, R, RHO, v=rng.normal(0, 0.02, x.shape))
    meshes = [MeshWall(drum, MeshMotion.rotation((0, 0, 1), 15.0), name="drum"),
              MeshWall(floor, MeshMotion(velocity=(0.0, 0.0, 0.01)), name="lift")]
    return Simulation(st, hm_model(), meshes=meshes, dt=2e-7, energy_every=200, sort_every=2)


def test_checkpoint_resume_with_moving_meshes_is_bitwise(tmp_path):
    """Each mesh's pose and motion state and every contact slot are in the checkpoint: a run
    split at a checkpoint and resumed in a fresh simulation equals the uninterrupted one bit
    for bit (positions, velocities, spins, slots, history, wall forces, energy)."""
    from adhesio.dem import io
    from adhesio.dem.geometry import WallForceSeries

    a = _drum_sim()
    a.run(3000)
    path = io.save_checkpoint(tmp_path / "cp.h5", a)
    a.run(3000)
    b = _drum_sim()
    io.restore_checkpoint(b, path)
    b.run(3000)
    assert a.rebuilds > 2 and a.sorts > 1                     # slots followed the sorts
    assert (a.meshes.live == 1).sum() > 10                     # many mesh contacts
    for name in ("x", "v", "omega", "force", "torque"):
        assert np.array_equal(getattr(a.state, name), getattr(b.state, name)), name
    for name in ("slot_mesh", "slot_feature", "hist", "live", "fo", "time", "rot", "force",
                 "torque"):
        assert np.array_equal(getattr(a.meshes, name), getattr(b.meshes, name)), name
    assert a.energy["balance_error"][-1] == b.energy["balance_error"][-1]
    # the force series of a wall: recorded every N steps, the torque about the drum's axis
    s = WallForceSeries(every=500)
    a.run(2000, operations=[s])
    arr = s.arrays()
    assert arr["mesh_force"].shape == (4, 2, 3) and arr["step"][0] == a.state.step - 1500
    assert np.all(arr["mesh_force"][:, 1, 2] < 0)             # the bed weighs on the lift
    np.testing.assert_array_equal(arr["mesh_force"][-1], a.meshes.wall_forces()[0])


def test_mesh_of_a_hundred_thousand_triangles_runs():
    """A floor of 1e5 triangles: binned once, a few steps of a small bed run (no pass over
    particles x triangles)."""
    import time

    mesh = floor_mesh(half=0.05, n=224)
    assert len(mesh.triangles) > 1e5
    x = np.column_stack([np.linspace(-0.04, 0.04, 40), np.zeros(40), np.full(40, 0.999 * R)])
    st = ParticleState.spheres(x, R, RHO)
    sim = Simulation(st, hm_model(), meshes=[MeshWall(mesh)], dt=2e-7)
    t0 = time.perf_counter()
    sim.run(200)
    assert (sim.meshes.live == 1).sum() == 40
    assert sim.meshes.wall_forces()[0][0, 2] < 0
    assert time.perf_counter() - t0 < 60.0


def test_mesh_vtk_at_its_pose_and_plane_wall_torque(tmp_path):
    """A turning mesh is written at its current pose (the pose of MovingMesh at the same time);
    the torque of a sphere resting on a plane wall is r x F about the wall's point."""
    from adhesio.dem.geometry import MovingMesh, WallForceSeries
    from adhesio.dem.geometry.walls import plane_wall_loads

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GeometryWarning)
        tube = primitives.cylinder(0.006, 0.004, segments=24)
    mo = MeshMotion.rotation((1, 1, 0), 3.0, centre=(0.001, 0.0, 0.002))
    st = ParticleState.spheres([[0.0, 0.0, 0.002], [0.003, 0.02, R]], R, RHO)
    sim = Simulation(st, hm_model(), walls=[PlaneWall((0, 0.02, 0), (0, 0, 1))],
                     meshes=[MeshWall(tube, mo, name="tube")], dt=2e-7, gravity=(0, 0, -9.81))
    series = WallForceSeries(every=250)
    sim.run(1000, operations=[series])
    ref = MovingMesh(tube, mo)
    ref.set_time(sim.meshes.time[0])
    np.testing.assert_allclose(sim.meshes.vertices("tube"), ref.vertices, atol=1e-15)
    np.testing.assert_allclose(sim.meshes.normals(0), ref.normals, atol=1e-15)
    out = sim.meshes.write_vtk(0, tmp_path / "tube")
    assert out.endswith(".vtu") and (tmp_path / "tube.vtu").stat().st_size > 0
    f, t = plane_wall_loads(sim)
    np.testing.assert_array_equal(f[0], sim.wall_force(0))
    assert f[0, 2] < 0
    lever = st.x[1] - [0.0, 0.02, 0.0]
    lever[2] = 0.0
    np.testing.assert_allclose(t[0], np.cross(lever, f[0]), rtol=1e-6, atol=1e-12 * abs(f[0, 2]))
    arr = series.arrays()
    assert arr["plane_force"].shape == (4, 1, 3) and arr["mesh_force"].shape == (4, 1, 3)
    np.testing.assert_array_equal(arr["plane_force"][-1], f)


def test_more_mesh_contacts_than_slots_is_refused_naming_the_parameter():
    """A sphere in the corner of a box has three face contacts: with two slots the pass refuses
    (naming mesh_contacts); a bad count is refused when the simulation is made."""
    from adhesio.errors import ParameterError

    box = primitives.box((0, 0, 0), (0.01, 0.01, 0.01), divisions=2)
    st = ParticleState.spheres([[0.9 * R, 0.9 * R, 0.9 * R]], R, RHO)
    sim = Simulation(st, hm_model(), meshes=[MeshWall(box)], mesh_contacts=2, dt=1e-7)
    with pytest.raises(ParameterError, match="mesh_contacts"):
        sim.compute_forces()
    with pytest.raises(ParameterError, match="mesh_contacts"):
        Simulation(ParticleState.spheres([[0.9 * R] * 3], R, RHO), hm_model(),
                   meshes=[MeshWall(box)], mesh_contacts=0, dt=1e-7)
    ok = Simulation(ParticleState.spheres([[0.9 * R] * 3], R, RHO), hm_model(),
                    meshes=[MeshWall(box)], dt=1e-7)
    ok.compute_forces()
    assert len(ok.meshes.contact_arrays(ok.state)["i"]) == 3
