"""Mesh files (STL ASCII and binary, OBJ, written here through trimesh), units, transforms,
welding, topology, and the errors on bad geometry."""
import math
import warnings

import numpy as np
import pytest
import trimesh

from adhesio.errors import ParameterError
from adhesio.dem.geometry import (CONCAVE, CONVEX, FLAT, OPEN, GeometryError, GeometryWarning,
                                  RigidTransform, TriangleMesh)


def _cube_mm():
    return trimesh.creation.box(extents=(10.0, 20.0, 30.0))        # in mm, centred


def _write(tmp_path, name, mesh):
    p = tmp_path / name
    if name.endswith(".obj"):
        p.write_text(trimesh.exchange.obj.export_obj(mesh))
    elif "ascii" in name:
        p.write_text(trimesh.exchange.stl.export_stl_ascii(mesh))
    else:
        p.write_bytes(trimesh.exchange.stl.export_stl(mesh))
    return p


@pytest.mark.parametrize("name", ["cube_ascii.stl", "cube_binary.stl", "cube.obj"])
def test_reads_stl_and_obj_in_the_given_unit_welded(tmp_path, name):
    p = _write(tmp_path, name, _cube_mm())
    m = TriangleMesh.from_file(p, unit="mm")
    assert m.vertices.shape == (8, 3) and m.triangles.shape == (12, 3)     # STL's 36 corners welded
    np.testing.assert_allclose(np.ptp(m.vertices, axis=0), [0.01, 0.02, 0.03], rtol=1e-6)
    assert m.count(OPEN) == 0 and m.count(CONVEX) == 12 and m.count(FLAT) == 6
    # closed: normals outward, the box's volume from the divergence theorem
    vol = np.einsum("ij,ij->", m.vertices[m.triangles[:, 0]], m.normals * 2 * m.areas[:, None]) / 6
    assert vol == pytest.approx(6e-6, rel=1e-6)
    centre = m.vertices.mean(axis=0)
    assert np.all(np.einsum("ij,ij->i", m.vertices[m.triangles].mean(axis=1) - centre, m.normals) > 0)
    assert len(m.edges) == 18 and np.all(m.edge_tris >= 0)


def test_scale_and_transform(tmp_path):
    p = _write(tmp_path, "cube_binary.stl", _cube_mm())
    tf = RigidTransform.from_axis_angle((0, 0, 1), math.pi / 2, translation=(1.0, 2.0, 3.0))
    m = TriangleMesh.from_file(p, unit="mm", scale=2.0, transform=tf)
    np.testing.assert_allclose(np.ptp(m.vertices, axis=0), [0.04, 0.02, 0.06], rtol=1e-6)
    np.testing.assert_allclose(m.vertices.mean(axis=0), [1.0, 2.0, 3.0], atol=1e-12)
    same = TriangleMesh.from_file(p, unit="um", scale=2000.0,
                                  transform={"axis": (0, 0, 1), "angle": math.pi / 2,
                                             "translation": (1.0, 2.0, 3.0)})
    np.testing.assert_allclose(np.sort(same.vertices, axis=0), np.sort(m.vertices, axis=0), atol=1e-12)


def test_weld_tolerance_is_relative_to_the_size():
    x = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1 + 1e-8, 0, 0], [1, 1, 0], [0, 1 - 1e-8, 0]], float)
    tri = [[0, 1, 2], [3, 4, 5]]
    with pytest.warns(GeometryWarning, match="4 open edges"):
        m = TriangleMesh(x * 1e-3, tri)             # 1e-8 of the size: one vertex
    assert len(m.vertices) == 4 and m.count(FLAT) == 1
    with pytest.warns(GeometryWarning, match="open edges"):
        m2 = TriangleMesh(x * 1e-3, tri, weld_tolerance=1e-10)
    assert len(m2.vertices) == 6 and m2.count(FLAT) == 0


def test_inconsistent_orientation_is_made_consistent_with_a_warning():
    x = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    with pytest.warns(GeometryWarning, match="reoriented"):
        m = TriangleMesh(x, [[0, 1, 2], [0, 2, 3][::-1]])
    np.testing.assert_allclose(m.normals, [[0, 0, 1], [0, 0, 1]])
    assert m.count(FLAT) == 1


def test_dihedral_classification_convex_concave():
    # a 90 degree step: floor z = 0 (x < 0) and a wall going down at x = 0 (convex), or up (concave)
    for zsign, kind in ((-1.0, CONVEX), (1.0, CONCAVE)):
        x = np.array([[-1, 0, 0], [0, 0, 0], [0, 1, 0], [-1, 1, 0], [0, 0, zsign], [0, 1, zsign]], float)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", GeometryWarning)
            m = TriangleMesh(x, [[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]])
        e = np.flatnonzero((np.sort(m.edges, axis=1) == sorted((1, 2))).all(axis=1))[0]
        assert m.edge_kind[e] == kind
        assert m.edge_angle[e] == pytest.approx(math.pi / 2)


# ----------------------------------------------------------------------------- errors
def _cube_binary(tmp_path):
    return _write(tmp_path, "c.stl", _cube_mm())


def test_empty_stl(tmp_path):
    p = tmp_path / "empty.stl"
    p.write_bytes(b"")
    with pytest.raises(GeometryError, match=r"empty\.stl: is empty"):
        TriangleMesh.from_file(p, unit="mm")
    p.write_text("solid nothing\nendsolid nothing\n")
    with pytest.raises(GeometryError, match="holds no triangles"):
        TriangleMesh.from_file(p, unit="mm")


def test_truncated_binary_stl_names_the_triangle(tmp_path):
    p = _cube_binary(tmp_path)
    data = p.read_bytes()
    p.write_bytes(data[:84 + 50 * 7 + 20])
    with pytest.raises(GeometryError, match=r"c\.stl: truncated binary STL: the header declares 12 "
                                            r"triangles.*triangle 7 is incomplete"):
        TriangleMesh.from_file(p, unit="mm")


def test_truncated_ascii_stl(tmp_path):
    p = tmp_path / "a.stl"
    text = trimesh.exchange.stl.export_stl_ascii(_cube_mm())
    cut = text.index("endfacet", text.index("endfacet") + 1) + len("endfacet") + 5
    p.write_text(text[:cut])
    with pytest.raises(GeometryError, match=r"a\.stl: truncated ASCII STL: no 'endsolid' after triangle 1"):
        TriangleMesh.from_file(p, unit="mm")


def test_nan_vertex_names_the_triangle(tmp_path):
    m = _cube_mm()
    v = np.asarray(m.vertices).copy()
    t = np.asarray(m.faces)
    v[t[5, 1]] = np.nan
    bad = trimesh.Trimesh(v, t, process=False)
    for name in ("nan.stl", "nan_ascii.stl"):
        p = _write(tmp_path, name, bad)
        with pytest.raises(GeometryError, match=rf"{name.replace('.', r'.')}: triangle \d+ has a NaN or infinite vertex"):
            TriangleMesh.from_file(p, unit="mm")
    with pytest.raises(GeometryError, match=r"triangle 3 has a NaN or infinite vertex"):
        TriangleMesh(np.vstack((np.eye(3), [[np.inf, 0, 0]])), [[0, 1, 2]] * 3 + [[0, 1, 3]])


def test_zero_area_triangle_names_it(tmp_path):
    x = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0]], float)
    with pytest.raises(GeometryError, match=r"triangle 1 has zero area"):
        TriangleMesh(x, [[0, 1, 2], [0, 1, 3]])                   # collinear
    m = _cube_mm()
    v = np.asarray(m.vertices).copy()
    f = np.asarray(m.faces).copy()
    f[4] = (f[4, 0], f[4, 0], f[4, 1])                             # a repeated vertex
    p = _write(tmp_path, "deg.stl", trimesh.Trimesh(v, f, process=False))
    with pytest.raises(GeometryError, match=r"deg\.stl: triangle 4 has zero area"):
        TriangleMesh.from_file(p, unit="mm")


def test_missing_unit_and_bad_scale(tmp_path):
    p = _cube_binary(tmp_path)
    with pytest.raises(ParameterError, match="parameter unit = None .*a mesh file has no units"):
        TriangleMesh.from_file(p, unit=None)
    with pytest.raises(ParameterError, match="parameter unit = 'kg'"):
        TriangleMesh.from_file(p, unit="kg")
    with pytest.raises(ParameterError, match="parameter scale = -1"):
        TriangleMesh.from_file(p, unit="mm", scale=-1)


def test_transform_must_be_a_rotation(tmp_path):
    p = _cube_binary(tmp_path)
    for R, why in ((np.diag([1.0, 1.0, -1.0]), "a reflection"), (np.diag([1.0, 2.0, 1.0]), "not orthonormal")):
        with pytest.raises(ParameterError, match=rf"parameter transform.rotation = .*proper rotation.*{why}"):
            TriangleMesh.from_file(p, unit="mm", transform=(R, (0, 0, 0)))
    with pytest.raises(ParameterError, match="transform.axis"):
        RigidTransform.from_axis_angle((0, 0, 0), 1.0)


def test_errors_are_one_line_and_nothing_is_read_from_a_bad_suffix(tmp_path):
    p = tmp_path / "mesh.ply"
    p.write_text("ply")
    with pytest.raises(ParameterError, match="parameter mesh = .*mesh.ply.*ending in .stl or .obj"):
        TriangleMesh.from_file(p, unit="mm")
    with pytest.raises(ParameterError, match="an existing STL or OBJ file"):
        TriangleMesh.from_file(tmp_path / "missing.stl", unit="mm")
    try:
        TriangleMesh(np.zeros((3, 3)) + [[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]])
    except GeometryError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("mesh <arrays>: triangle 0 has zero area")
    else:
        raise AssertionError("zero area accepted")


def test_open_surface_is_accepted_with_a_warning():
    from adhesio.dem.geometry import primitives

    with pytest.warns(GeometryWarning, match=r"96 open edges \(an open surface\)"):
        m = primitives.hopper(math.radians(30), 0.02, 0.05, segments=48)
    assert m.count(OPEN) == 96
