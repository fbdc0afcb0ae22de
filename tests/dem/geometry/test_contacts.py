"""Sphere-triangle contacts: closest-point regions against a brute-force reference, exactly one
contact on a flat floor of many triangles (also exactly on shared edges and vertices), convex
edges and vertices as a sphere of zero radius, two contacts in a concave edge, and the history
rule across triangle boundaries."""
import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from adhesio.dem.geometry import (EDGE, FACE, VERTEX, GeometryWarning, TriangleMesh,
                                  closest_point_triangle, feature_kind, match_contacts,
                                  primitives, sphere_contacts)

coord = st.floats(-2.0, 2.0, allow_nan=False, allow_infinity=False)
point = st.tuples(coord, coord, coord)


def _segment_closest(p, a, b):
    ab = b - a
    t = min(1.0, max(0.0, float(np.dot(p - a, ab) / np.dot(ab, ab))))
    return a + t * ab


def _brute(p, a, b, c):
    """Closest point of a triangle by another method: the plane projection where it falls inside
    (barycentric coordinates by least squares), else the nearest of the three segments."""
    n = np.cross(b - a, c - a)
    q = p - np.dot(p - a, n) / np.dot(n, n) * n
    M = np.column_stack((b - a, c - a))
    uv = np.linalg.lstsq(M, q - a, rcond=None)[0]
    cands = [_segment_closest(p, a, b), _segment_closest(p, b, c), _segment_closest(p, c, a)]
    if uv[0] >= 0 and uv[1] >= 0 and uv.sum() <= 1:
        cands.append(q)
    d = [np.linalg.norm(p - x) for x in cands]
    return cands[int(np.argmin(d))], min(d)


@settings(max_examples=300, deadline=None)
@given(p=point, a=point, b=point, c=point)
def test_closest_point_regions_against_brute_force(p, a, b, c):
    p, a, b, c = (np.array(v, dtype=float) for v in (p, a, b, c))
    n = np.cross(b - a, c - a)
    size = max(np.linalg.norm(b - a), np.linalg.norm(c - a), np.linalg.norm(c - b))
    if np.linalg.norm(n) < 1e-3 * size ** 2 or size < 1e-3:
        return                                                     # (near) degenerate: refused by TriangleMesh
    *q, region = closest_point_triangle(p, a, b, c)
    q = np.array(q)
    ref, dref = _brute(p, a, b, c)
    scale = 1.0 + np.abs(np.vstack((p, a, b, c))).max()
    assert abs(np.linalg.norm(p - q) - dref) <= 1e-9 * scale
    np.testing.assert_allclose(q, ref, atol=1e-6 * scale)
    verts = (a, b, c)
    if region >= 4:
        np.testing.assert_array_equal(q, verts[region - 4])
    elif region >= 1:
        k = region - 1
        s = _segment_closest(q, verts[k], verts[(k + 1) % 3])
        assert np.linalg.norm(s - q) <= 1e-9 * scale
    else:                      # the face: q is the plane projection of p
        assert np.linalg.norm(np.cross(p - q, n)) <= 1e-8 * scale * np.linalg.norm(n)


# ----------------------------------------------------------------------------- a flat floor
def _floor(n=8, size=1.0, seed=1):
    """An irregular floor in z = 0: a jittered grid, quads split along alternating diagonals."""
    rng = np.random.default_rng(seed)
    g = np.linspace(0.0, size, n + 1)
    X, Y = np.meshgrid(g, g, indexing="ij")
    xy = np.column_stack((X.reshape(-1), Y.reshape(-1)))
    inner = (xy > 0).all(axis=1) & (xy < size).all(axis=1)
    xy[inner] += rng.uniform(-0.3, 0.3, (inner.sum(), 2)) * size / n
    x = np.column_stack((xy, np.zeros(len(xy))))
    tri = []
    for i in range(n):
        for j in range(n):
            a, b, c, d = i * (n + 1) + j, (i + 1) * (n + 1) + j, (i + 1) * (n + 1) + j + 1, i * (n + 1) + j + 1
            tri += [(a, b, c), (a, c, d)] if (i + j) % 2 else [(a, b, d), (b, c, d)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GeometryWarning)
        return TriangleMesh(x, tri)


FLOOR = _floor()


def _floor_points(m, rng, k):
    """Random points of the floor's interior, its vertices and points exactly on its edges."""
    inner_v = [v for v in range(len(m.vertices)) if (m.vertex_flags[v] & 1) == 0]
    inner_e = np.flatnonzero(m.edge_count == 2)
    pts = [m.vertices[rng.choice(inner_v)] for _ in range(k)]
    for _ in range(k):
        a, b = m.vertices[m.edges[rng.choice(inner_e)]]
        pts.append(a + rng.choice([0.5, rng.uniform(0.0, 1.0), 1e-9, 1 - 1e-12]) * (b - a))
    pts += list(np.column_stack((rng.uniform(0.05, 0.95, (k, 2)), np.zeros(k))))
    return pts


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_flat_floor_of_many_triangles_gives_exactly_one_contact(side):
    rng = np.random.default_rng(7)
    r = 0.05
    for q in _floor_points(FLOOR, rng, 60):
        for z in (0.9 * r, 0.5 * r, r * (1 - 1e-12)):
            c = q + [0.0, 0.0, side * z]
            res = sphere_contacts(FLOOR, c, r)
            assert len(res.overlap) == 1, (q, z, res)
            np.testing.assert_allclose(res.normal[0], [0.0, 0.0, side], atol=1e-9)
            assert res.overlap[0] == pytest.approx(r - z, rel=1e-9, abs=1e-15)
            np.testing.assert_allclose(res.point[0], q, atol=1e-12)
            assert feature_kind(FLOOR, res.feature)[0] == FACE


def test_flat_floor_contact_does_not_depend_on_the_candidates_order():
    from adhesio.dem.geometry import mesh_contacts

    m = FLOOR
    rng = np.random.default_rng(3)
    c = np.append(m.vertices[40][:2], 0.02)
    ref = sphere_contacts(m, c, 0.05)
    for _ in range(5):
        cand = rng.permutation(len(m.triangles))
        out = (np.empty((8, 3)), np.empty(8), np.empty((8, 3)), np.empty(8, np.int64), np.empty(8, np.int64))
        k = mesh_contacts(c, 0.05, 0.0, cand, len(cand), m.vertices, m.triangles, m.normals,
                          *m.kernel_arrays(), m.flat_angle, m.tolerance, *out)
        assert k == 1 and out[4][0] == ref.feature[0] and out[1][0] == ref.overlap[0]


def test_beyond_the_floor_edge_one_contact_with_the_open_edge():
    r = 0.05
    for y in np.linspace(0.05, 0.95, 23):
        c = np.array([1.0 + 0.02, y, 0.03])
        res = sphere_contacts(FLOOR, c, r)
        assert len(res.overlap) == 1
        p = np.array([1.0, y, 0.0])
        d = np.linalg.norm(c - p)
        assert res.overlap[0] == pytest.approx(r - d, rel=1e-9)
        np.testing.assert_allclose(res.normal[0], (c - p) / d, atol=1e-9)
    # out of range and within the interaction range
    assert len(sphere_contacts(FLOOR, (0.5, 0.5, 0.06), 0.05).overlap) == 0
    res = sphere_contacts(FLOOR, (0.5, 0.5, 0.06), 0.05, reach=0.02)
    assert len(res.overlap) == 1 and res.overlap[0] == pytest.approx(-0.01)


# ----------------------------------------------------------------------------- convex features
def _solid_box_contact(c, lo, hi, r):
    """A sphere against a solid box: the closest point is the clamp (centre outside)."""
    p = np.clip(c, lo, hi)
    d = np.linalg.norm(c - p)
    return p, (c - p) / d, r - d


def test_outside_a_meshed_box_the_contact_is_the_solid_box_contact():
    lo, hi = np.zeros(3), np.array([1.0, 0.8, 0.6])
    m = primitives.box(lo, hi, divisions=3)
    rng = np.random.default_rng(11)
    r = 0.2
    n_edge = n_vertex = 0
    for _ in range(1500):
        c = rng.uniform(-0.15, 1.15, 3) * hi                       # around the box
        if np.all((c > lo) & (c < hi)):
            continue
        q, n, h = _solid_box_contact(c, lo, hi, r)
        res = sphere_contacts(m, c, r)
        if h <= 0:
            assert len(res.overlap) == 0
            continue
        assert len(res.overlap) == 1, (c, res)
        np.testing.assert_allclose(res.point[0], q, atol=1e-12)
        np.testing.assert_allclose(res.normal[0], n, atol=1e-9)
        assert res.overlap[0] == pytest.approx(h, rel=1e-9, abs=1e-14)
        kind = feature_kind(m, res.feature)[0]
        n_edge += kind == EDGE
        n_vertex += kind == VERTEX
    assert n_edge > 20 and n_vertex > 5          # the convex features were exercised


@pytest.mark.parametrize("where", ["edge", "vertex"])
def test_convex_edge_and_vertex_contact_is_a_zero_radius_sphere(where):
    m = primitives.box((0, 0, 0), (1, 1, 1), divisions=4)
    r = 0.1
    for s in np.linspace(0.0, 1.0, 9):                      # along the edge, over its sub-edges' ends
        p = np.array([s, 1.0, 1.0]) if where == "edge" else np.ones(3)
        c = p + np.array([0.0, 0.05, 0.04]) if where == "edge" else p + 0.05
        res = sphere_contacts(m, c, r)
        d = np.linalg.norm(c - p)
        assert len(res.overlap) == 1
        # sphere on a sphere of radius 0 at p: normal along c - p, overlap r + 0 - |c - p|
        np.testing.assert_allclose(res.normal[0], (c - p) / d, atol=1e-12)
        assert res.overlap[0] == pytest.approx(r - d, rel=1e-12)
        # the sub-edges' ends are vertices of the mesh on the straight edge
        assert feature_kind(m, res.feature)[0] == (EDGE if where == "edge" and 4 * s % 1 else VERTEX)


# ----------------------------------------------------------------------------- concave features
def _valley(angle_deg=90.0, n=4):
    """A floor z = 0 (x in [-1, 0]) and a wall rising from x = 0 at ``angle_deg`` to the floor
    (a concave edge as seen from the valley), both meshed in n x n squares."""
    a = math.radians(angle_deg)
    u = np.array([-math.cos(a), 0.0, math.sin(a)])      # wall direction, away from the edge
    pts, tri = [], []
    g = np.linspace(0.0, 1.0, n + 1)
    for dirv in (np.array([-1.0, 0.0, 0.0]), u):
        base = len(pts)
        for i in g:
            for j in g:
                pts.append(i * dirv + np.array([0.0, j, 0.0]))
        for i in range(n):
            for j in range(n):
                a0 = base + i * (n + 1) + j
                tri += [(a0, a0 + n + 1, a0 + n + 2), (a0, a0 + n + 2, a0 + 1)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GeometryWarning)
        return TriangleMesh(np.array(pts), tri)


def test_concave_edge_gives_the_two_face_contacts():
    m = _valley(90.0)
    r = 0.1
    for y in np.linspace(0.1, 0.9, 9):
        c = np.array([-0.07, y, 0.06])
        res = sphere_contacts(m, c, r)
        assert len(res.overlap) == 2, res
        order = np.argsort(res.normal[:, 2])
        np.testing.assert_allclose(res.normal[order[0]], [-1.0, 0.0, 0.0], atol=1e-12)
        np.testing.assert_allclose(res.normal[order[1]], [0.0, 0.0, 1.0], atol=1e-12)
        np.testing.assert_allclose(sorted(res.overlap), [r - 0.07, r - 0.06], rtol=1e-12)
        assert set(feature_kind(m, res.feature)) == {FACE}
        # the sum of two Hooke forces k h n is that of the two walls
        f = (res.overlap[:, None] * res.normal).sum(axis=0)
        np.testing.assert_allclose(f, [-(r - 0.07), 0.0, r - 0.06], rtol=1e-12, atol=1e-15)


def test_inside_a_closed_box_a_corner_gives_three_face_contacts():
    m = primitives.box((0, 0, 0), (1, 1, 1), divisions=2)
    res = sphere_contacts(m, (0.05, 0.06, 0.07), 0.1)
    assert len(res.overlap) == 3 and set(feature_kind(m, res.feature)) == {FACE}
    np.testing.assert_allclose(sorted(res.overlap), [0.03, 0.04, 0.05], rtol=1e-12)
    # along an inner edge of the box (concave from inside): two faces
    res = sphere_contacts(m, (0.5, 0.05, 0.06), 0.1)
    assert len(res.overlap) == 2


def test_outside_a_cylinder_one_contact_inside_the_faceted_wall():
    with pytest.warns(GeometryWarning, match="48 open edges"):
        m = primitives.cylinder(0.5, 1.0, segments=24, rings=3)
    r = 0.05
    for phi in np.linspace(0.0, 2 * np.pi, 37):
        c = np.array([0.53 * np.cos(phi), 0.53 * np.sin(phi), 0.4])
        res = sphere_contacts(m, c, r)
        assert len(res.overlap) == 1
        assert res.normal[0] @ c > 0          # pushes outwards
        c = np.array([0.47 * np.cos(phi), 0.47 * np.sin(phi), 0.4])
        res = sphere_contacts(m, c, r)
        assert 1 <= len(res.overlap) <= 2     # two where it sits in a facet valley
        assert np.all(res.normal @ c < 0)     # pushes inwards


# ----------------------------------------------------------------------------- history rule
def _track(m, path, r):
    """Contacts along a path; at each step, which previous contact each new one continues."""
    prev_f, prev_n = np.empty(0, np.int64), np.empty((0, 3))
    fresh = 0
    for c in path:
        res = sphere_contacts(m, c, r)
        out = np.empty(len(res.feature), np.int64)
        match_contacts(prev_f, prev_n, res.feature, res.normal, m.triangles, m.edges, m.patch, out)
        if len(prev_f):
            fresh += int((out < 0).sum())
        prev_f, prev_n = res.feature.copy(), res.normal.copy()
        yield res, out


def test_history_is_carried_across_triangles_of_a_flat_floor():
    path = [np.array([0.05 + 0.9 * s, 0.1 + 0.8 * s ** 2, 0.04]) for s in np.linspace(0, 1, 400)]
    tris = set()
    for i, (res, out) in enumerate(_track(FLOOR, path, 0.05)):
        assert len(res.overlap) == 1
        tris.add(int(res.triangle[0]))
        if i:
            assert out[0] == 0                 # the same contact, whatever triangle holds it
    assert len(tris) > 10


def test_history_is_carried_over_a_convex_edge():
    m = primitives.box((0, 0, 0), (1, 1, 1), divisions=2)
    r = 0.1
    # roll over the edge y = 1, z = 1: top face, then the edge, then the side face
    path = [np.array([0.3, 1.0, 1.0]) + 0.09 * np.array([0.0, math.sin(a), math.cos(a)])
            for a in np.linspace(-0.4, math.pi / 2 + 0.4, 120)]
    kinds = []
    for i, (res, out) in enumerate(_track(m, path, r)):
        assert len(res.overlap) == 1
        kinds.append(int(feature_kind(m, res.feature)[0]))
        if i:
            assert out[0] == 0
    assert kinds[0] == FACE and EDGE in kinds and kinds[-1] == FACE


def test_history_keeps_two_contacts_apart_in_a_concave_edge():
    m = _valley(90.0)
    path = [np.array([-0.07, y, 0.06]) for y in np.linspace(0.05, 0.95, 50)]
    last = None
    for i, (res, out) in enumerate(_track(m, path, 0.1)):
        order = np.argsort(res.normal[:, 2])
        if i:
            # each wall's contact continues its own
            assert np.all(out >= 0)
            np.testing.assert_array_equal(np.sort(out), [0, 1])
            for k in range(2):
                assert np.allclose(last.normal[out[k]], res.normal[k])
        last = res
