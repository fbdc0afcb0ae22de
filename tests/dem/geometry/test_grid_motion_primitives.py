"""Binning against brute force, a 1e5-triangle mesh binned fast, rigid motion without drift,
the wall velocity, VTK output, and the primitives' geometry measured from their meshes."""
import math
import time
import warnings

import numpy as np
import pytest

from adhesio.dem.geometry import (OPEN, GeometryWarning, MeshMotion, MovingMesh, TriangleGrid,
                                  TriangleMesh, closest_point_triangle, primitives, sphere_contacts)
from adhesio.errors import ParameterError


def _quiet(f, *a, **k):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GeometryWarning)
        return f(*a, **k)


def _distance(m, t, c):
    q = closest_point_triangle(c, *m.vertices[m.triangles[t]])
    return np.linalg.norm(c - np.array(q[:3]))


def test_binning_lists_every_triangle_within_reach_and_the_same_contacts():
    m = _quiet(primitives.silo, 0.1, 0.1, math.radians(30), 0.03, segments=32, rings=3)
    reach = 0.012
    grid = TriangleGrid(m.vertices, m.triangles, m.normals, reach, cell_size=0.01)
    rng = np.random.default_rng(5)
    lo, hi = m.vertices.min(axis=0) - 0.02, m.vertices.max(axis=0) + 0.02
    listed_total = 0
    for _ in range(300):
        c = rng.uniform(lo, hi)
        listed = set(grid.query(c).tolist())
        near = {t for t in range(len(m.triangles)) if _distance(m, t, c) < reach}
        assert near <= listed
        listed_total += len(listed)
        r = 0.008
        a = sphere_contacts(m, c, r, reach=0.004, grid=grid)
        b = sphere_contacts(m, c, r, reach=0.004)
        np.testing.assert_array_equal(a.feature, b.feature)
        np.testing.assert_array_equal(a.overlap, b.overlap)
    assert listed_total < 300 * len(m.triangles) / 5      # a query sees a few cells' triangles, not all


def test_a_hundred_thousand_triangles_bin_in_well_under_a_second():
    n = 224                                       # 2 n^2 = 100352 triangles
    g = np.linspace(0.0, 1.0, n + 1)
    X, Y = np.meshgrid(g, g, indexing="ij")
    x = np.column_stack((X.reshape(-1), Y.reshape(-1), 0.01 * np.sin(6 * X.reshape(-1))))
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (i * (n + 1) + j).reshape(-1)
    tri = np.vstack((np.column_stack((a, a + n + 1, a + n + 2)), np.column_stack((a, a + n + 2, a + 1))))
    m = _quiet(TriangleMesh, x, tri)
    small = primitives.box((0, 0, 0), (1, 1, 1))
    TriangleGrid(small.vertices, small.triangles, small.normals, 0.01)           # compiled
    t0 = time.perf_counter()
    grid = TriangleGrid(m.vertices, m.triangles, m.normals, 0.01)
    elapsed = time.perf_counter() - t0
    assert len(m.triangles) > 1e5
    assert elapsed < 1.0, elapsed
    c = np.array([0.5, 0.5, 0.0105 * math.sin(3.0) + 0.004])
    assert len(grid.query(c)) < 1000                   # of 100352
    assert len(sphere_contacts(m, c, 0.005, grid=grid).overlap) >= 1


def test_grid_refuses_a_bad_reach():
    m = primitives.box((0, 0, 0), (1, 1, 1))
    with pytest.raises(ParameterError, match="parameter reach = 0"):
        TriangleGrid(m.vertices, m.triangles, m.normals, 0)


def test_rotating_drum_does_not_drift():
    m = _quiet(primitives.cylinder, 0.1, 0.05, segments=24)
    rate = 2 * math.pi * 3.0                                   # 3 turns per second
    motion = MeshMotion(velocity=(0.0, 0.0, 0.01), angular_velocity=(0.0, 0.0, rate), centre=(0.0, 0.0, 0.0))
    w = MovingMesh(m, motion)
    dt = 1.0 / 3.0 / 20000                                     # one turn in 20000 steps
    edges0 = np.linalg.norm(np.diff(m.vertices[m.triangles], axis=1), axis=2)
    for _ in range(20000):
        w.step(dt)
    assert w.time == pytest.approx(1.0 / 3.0, rel=1e-14)
    # after exactly one turn: the reference pose, lifted by v t
    np.testing.assert_allclose(w.vertices, m.vertices + [0.0, 0.0, 0.01 / 3.0], atol=1e-14)
    np.testing.assert_allclose(w.normals, m.normals, atol=1e-13)
    edges = np.linalg.norm(np.diff(w.vertices[m.triangles], axis=1), axis=2)
    np.testing.assert_allclose(edges, edges0, rtol=1e-13)


def test_rotation_about_any_axis_and_the_wall_velocity():
    m = primitives.box((0, 0, 0), (0.02, 0.01, 0.03))
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    motion = MeshMotion(velocity=(0.1, 0.0, -0.2), angular_velocity=5.0 * axis, centre=(0.01, 0.0, 0.02))
    w = MovingMesh(m, motion)
    t, h = 0.3, 1e-6
    # a material point (vertex 3) moves with the wall's velocity at it
    w.set_time(t - h)
    xa = w.vertices[3].copy()
    w.set_time(t + h)
    xb = w.vertices[3].copy()
    w.set_time(t)
    np.testing.assert_allclose(w.velocity_at(w.vertices[3]), (xb - xa) / (2 * h), rtol=1e-7)
    # the axis point moves with v only; points on the axis have velocity v
    on_axis = motion.centre + motion.velocity * t + 0.05 * axis
    np.testing.assert_allclose(w.velocity_at(on_axis), motion.velocity, atol=1e-15)
    # the contact kernel works at the current pose
    c = w.vertices[m.triangles[0]].mean(axis=0) + 0.001 * w.normals[0]
    res = sphere_contacts(m, c, 0.002, vertices=w.vertices, normals=w.normals)
    assert len(res.overlap) == 1
    np.testing.assert_allclose(res.normal[0], w.normals[0], atol=1e-12)
    with pytest.raises(ParameterError, match="motion.axis"):
        MeshMotion.rotation((0, 0, 0), 1.0)


def test_vtk_of_the_mesh_at_its_pose(tmp_path):
    m = primitives.box((0, 0, 0), (1, 1, 1))
    w = MovingMesh(m, MeshMotion.rotation((0, 0, 1), math.pi / 2))
    w.set_time(1.0)
    out = w.write_vtk(tmp_path / "wall")
    text = open(out, "rb").read()
    assert out.endswith(".vtu") and b"UnstructuredGrid" in text and b'NumberOfCells="12"' in text
    assert b'Name="normal"' in text and b'Name="triangle"' in text


# ----------------------------------------------------------------------------- primitives
def _open_loops(m):
    """Vertices on open edges."""
    e = m.edges[m.edge_kind == OPEN]
    return np.unique(e)


def test_cylinder_radius_and_closed_volume():
    m = _quiet(primitives.cylinder, 0.05, 0.2, segments=36, rings=4)
    np.testing.assert_allclose(np.hypot(m.vertices[:, 0], m.vertices[:, 1]), 0.05, rtol=1e-12)
    assert np.ptp(m.vertices[:, 2]) == pytest.approx(0.2)
    mc = primitives.cylinder(0.05, 0.2, segments=36, closed=True)
    assert mc.count(OPEN) == 0
    vol = np.einsum("ij,ij->", mc.vertices[mc.triangles[:, 0]], mc.normals * 2 * mc.areas[:, None]) / 6
    assert vol == pytest.approx(0.5 * 36 * 0.05 ** 2 * math.sin(2 * math.pi / 36) * 0.2, rel=1e-12)


def test_hopper_half_angle_and_outlet():
    theta, D = math.radians(25.0), 0.03
    m = _quiet(primitives.hopper, theta, D, 0.08, segments=48, rings=3)
    # the wall's normals make 90 deg - theta with the axis
    tilt = np.degrees(np.arccos(np.abs(m.normals[:, 2])))
    np.testing.assert_allclose(90.0 - tilt, 25.0, atol=0.2)  # facets: within the polygon's error
    # the exact half-angle from the generatrix vertices
    r = np.hypot(m.vertices[:, 0], m.vertices[:, 1])
    z = m.vertices[:, 2]
    slope = np.polyfit(z, r, 1)[0]
    assert math.degrees(math.atan(slope)) == pytest.approx(25.0, rel=1e-10)
    bottom = m.vertices[np.isclose(z, 0.0)]
    assert 2 * np.hypot(bottom[:, 0], bottom[:, 1]).max() == pytest.approx(D, rel=1e-12)


def test_silo_is_one_welded_surface():
    m = _quiet(primitives.silo, 0.1, 0.15, math.radians(30), 0.02, segments=32, rings=2)
    assert m.count(OPEN) == 2 * 32            # the outlet and the top rim only
    z = m.vertices[:, 2]
    outlet = m.vertices[np.isclose(z, 0.0)]
    assert 2 * np.hypot(outlet[:, 0], outlet[:, 1]).max() == pytest.approx(0.02, rel=1e-12)
    assert np.ptp(z) == pytest.approx(0.15 + 0.04 / math.tan(math.radians(30)), rel=1e-12)


def test_orifice_plate_diameter_measured_from_the_mesh():
    m = _quiet(primitives.orifice_plate, 0.1, 0.03, segments=40, rings=2)
    rim = _open_loops(m)
    rr = np.hypot(m.vertices[rim, 0], m.vertices[rim, 1])
    inner = rr[rr < 0.04]
    assert len(inner) == 40
    np.testing.assert_allclose(2 * inner, 0.03, rtol=1e-12)
    outer = m.vertices[rim][rr >= 0.04]
    assert np.abs(outer[:, :2]).max() == pytest.approx(0.05)
    assert m.areas.sum() == pytest.approx(0.1 ** 2 - 0.5 * 40 * 0.015 ** 2 * math.sin(2 * math.pi / 40), rel=1e-12)
    # a sphere over the orifice rests on the rim (edge contacts), one over the plate on its face
    res = sphere_contacts(m, (0.0, 0.0, 0.01), 0.018)
    assert len(res.overlap) >= 3 and np.all(res.normal[:, 2] > 0)
    res = sphere_contacts(m, (0.03, 0.0, 0.004), 0.005)
    assert len(res.overlap) == 1 and res.normal[0] @ [0, 0, 1] == pytest.approx(1.0)
    with pytest.raises(ParameterError, match="segments"):
        primitives.orifice_plate(0.1, 0.03, segments=30)


def test_slot_plate_slot_measured_from_the_mesh():
    m = _quiet(primitives.slot_plate, 0.1, 0.06, 0.04, 0.01, divisions=2)
    rim = m.vertices[_open_loops(m)]
    inner = rim[(np.abs(rim[:, 0]) < 0.049) & (np.abs(rim[:, 1]) < 0.029)]
    assert np.ptp(inner[:, 0]) == pytest.approx(0.04) and np.ptp(inner[:, 1]) == pytest.approx(0.01)
    assert m.areas.sum() == pytest.approx(0.1 * 0.06 - 0.04 * 0.01, rel=1e-12)
