"""Triangle meshes of walls: validation, welding, topology, files (STL, OBJ) and rigid transforms.

A :class:`TriangleMesh` is in SI (metres).  Mesh files carry no unit, so
:meth:`TriangleMesh.from_file` requires one (``unit="mm"``), plus an optional ``scale`` and a
rigid ``transform`` (:class:`RigidTransform`): ``x = R (scale unit x_file) + t``.  Files are
read through trimesh (``process=False``: this module welds and checks them itself).
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import ParameterError
from .kernels import CONCAVE, CONVEX, FLAT, NONMANIFOLD, OPEN
from .topology import classify_edges, edge_table, orientation_flips, smooth_patches, weld_map

#: file types read by :meth:`TriangleMesh.from_file`
SUFFIXES = (".stl", ".obj")


class GeometryError(ParameterError):
    """A mesh that cannot be a wall: one line naming the file (or source) and the triangle."""

    def __init__(self, source, problem: str, valid: str = "a non-empty mesh of finite, non-degenerate triangles"):
        self.name, self.value, self.valid = "mesh", str(source), valid
        self.source, self.problem = str(source), problem
        ValueError.__init__(self, f"mesh {source}: {problem}".replace("\n", " "))


class GeometryWarning(UserWarning):
    """A mesh accepted with a remark (open edges, non-manifold edges, inconsistent normals)."""


def _vector(name, value, n=3):
    try:
        a = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ParameterError(name, value, f"{n} finite numbers") from None
    if a.size != n or not np.all(np.isfinite(a)):
        raise ParameterError(name, value, f"{n} finite numbers")
    return a


def axis_angle_matrix(axis, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` [rad] about ``axis`` (right hand; Rodrigues' formula).

    Parameters
    ----------
    axis : array_like (3,)
        Rotation axis, any non-zero length.
    angle : float
        Rotation angle [rad].

    Returns
    -------
    ndarray (3, 3)
        The rotation matrix.
    """
    a = _vector("transform.axis", axis)
    norm = float(np.linalg.norm(a))
    if not norm > 0.0:
        raise ParameterError("transform.axis", list(axis), "a non-zero vector")
    k = a / norm
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


@dataclass(frozen=True)
class RigidTransform:
    """A rigid transform ``x -> R x + t``; ``R`` must be a proper rotation.

    Parameters
    ----------
    rotation : array_like (3, 3)
        Orthonormal matrix with determinant +1 (within 1e-9).
    translation : array_like (3,)
        Translation [m].
    """

    rotation: np.ndarray
    translation: np.ndarray

    def __post_init__(self):
        try:
            R = np.asarray(self.rotation, dtype=np.float64)
        except (TypeError, ValueError):
            R = None
        valid = "a proper rotation matrix (3x3, R R^T = I and det R = +1 within 1e-9)"
        shown = np.asarray(self.rotation).tolist() if R is not None else self.rotation
        if R is None or R.shape != (3, 3) or not np.all(np.isfinite(R)):
            raise ParameterError("transform.rotation", shown, valid)
        if (not np.allclose(R @ R.T, np.eye(3), rtol=0.0, atol=1e-9)
                or abs(np.linalg.det(R) - 1.0) > 1e-9):
            raise ParameterError("transform.rotation", shown, valid,
                                 "a reflection" if np.linalg.det(R) < 0 else "not orthonormal")
        object.__setattr__(self, "rotation", R)
        object.__setattr__(self, "translation", _vector("transform.translation", self.translation))

    @classmethod
    def from_axis_angle(cls, axis, angle: float, translation=(0.0, 0.0, 0.0)) -> "RigidTransform":
        """A rotation of ``angle`` [rad] about ``axis`` through the origin, then a translation.

        Parameters
        ----------
        axis : array_like (3,)
            Rotation axis.
        angle : float
            Angle [rad].
        translation : array_like (3,)
            Translation [m].
        """
        if not (isinstance(angle, (int, float)) and math.isfinite(angle)):
            raise ParameterError("transform.angle", angle, "a finite angle in radians")
        return cls(axis_angle_matrix(axis, float(angle)), translation)

    @classmethod
    def coerce(cls, value) -> "RigidTransform | None":
        """None, a :class:`RigidTransform`, ``(R, t)`` or a mapping with ``rotation`` or
        ``axis`` + ``angle`` [rad], and optional ``translation`` [m].

        Parameters
        ----------
        value : object
            The transform in one of the forms above.
        """
        if value is None or isinstance(value, cls):
            return value
        if isinstance(value, dict):
            keys = set(value)
            t = value.get("translation", (0.0, 0.0, 0.0))
            if "rotation" in keys and not keys & {"axis", "angle"}:
                return cls(value["rotation"], t)
            if {"axis", "angle"} <= keys and "rotation" not in keys:
                return cls.from_axis_angle(value["axis"], value["angle"], t)
            if keys <= {"translation"}:
                return cls(np.eye(3), t)
            raise ParameterError("transform", value, "{rotation, translation} or "
                                 "{axis, angle, translation}")
        if isinstance(value, (tuple, list)) and len(value) == 2:
            return cls(value[0], value[1])
        raise ParameterError("transform", value, "a RigidTransform, (rotation, translation) or a mapping")

    def apply(self, x: np.ndarray) -> np.ndarray:
        """``R x + t`` for points ``x`` (n, 3) [m].

        Parameters
        ----------
        x : ndarray (n, 3)
            Points [m].
        """
        return x @ self.rotation.T + self.translation


class TriangleMesh:
    """A triangle mesh in SI with its topology, checked and welded.

    Parameters
    ----------
    vertices : array_like (V, 3)
        Vertex coordinates [m].
    triangles : array_like (T, 3)
        Vertex indices of each triangle.
    source : str
        Where the mesh came from (a file name), used in messages.
    weld_tolerance : float
        Vertices closer than this fraction of the bounding-box diagonal are merged (0: only
        identical vertices).
    flat_angle : float
        Dihedral angle below which an edge is flat (smooth patch) [rad].
    orient : bool
        Make the orientation consistent across manifold edges (and outward for closed meshes).

    Attributes
    ----------
    vertices, triangles, normals, areas : ndarray
        (V,3) float64 [m], (T,3) int64, unit normals (T,3), areas (T,) [m^2].
    edges, tri_edges, edge_tris, edge_kind, edge_angle : ndarray
        (E,2) vertex pairs (v0 < v1); local edge k of each triangle (T,3); the (up to two)
        triangles of each edge (E,2), -1 for none; its kind (FLAT 0, CONVEX 1, CONCAVE 2,
        OPEN 3, NONMANIFOLD 4, convexity seen from the normals' side); its dihedral angle [rad].
    vertex_flags, vertex_ptr, vertex_tris, patch : ndarray
        Bits of the kinds of each vertex's edges (open 1, convex 2, concave 4); the triangles
        around each vertex (CSR); the smooth-patch id of each triangle.
    tolerance : float
        Length tolerance of the mesh: 1e-9 of its bounding-box diagonal [m].
    """

    def __init__(self, vertices, triangles, *, source: str = "<arrays>", weld_tolerance: float = 1e-6,
                 flat_angle: float = 1e-3, orient: bool = True):
        self.source = str(source)
        for name, v, ok in (("weld_tolerance", weld_tolerance, "0 <= value < 0.01"),
                            ("flat_angle", flat_angle, "0 < value < 0.5 rad")):
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                raise ParameterError(name, v, ok)
        if not 0.0 <= weld_tolerance < 0.01:
            raise ParameterError("weld_tolerance", weld_tolerance, "0 <= value < 0.01")
        if not 0.0 < flat_angle < 0.5:
            raise ParameterError("flat_angle", flat_angle, "0 < value < 0.5 rad")
        self.flat_angle = float(flat_angle)
        x = np.asarray(vertices, dtype=np.float64)
        tri = np.asarray(triangles)
        if x.ndim != 2 or x.shape[1] != 3 or tri.ndim != 2 or tri.shape[1] != 3:
            raise GeometryError(source, f"vertices must be (V, 3) and triangles (T, 3), got "
                                f"{x.shape} and {tri.shape}")
        if tri.shape[0] == 0:
            raise GeometryError(source, "holds no triangles")
        if not np.issubdtype(tri.dtype, np.integer):
            raise GeometryError(source, "triangle indices are not integers")
        tri = tri.astype(np.int64)
        bad = np.flatnonzero((tri < 0).any(axis=1) | (tri >= len(x)).any(axis=1))
        if bad.size:
            raise GeometryError(source, f"triangle {bad[0]} refers to a vertex outside 0..{len(x) - 1}"
                                f" ({bad.size} such triangles)")
        bad = np.flatnonzero(~np.isfinite(x[tri]).all(axis=(1, 2)))
        if bad.size:
            raise GeometryError(source, f"triangle {bad[0]} has a NaN or infinite vertex "
                                f"({bad.size} such triangles)")
        used = np.unique(tri)
        span = x[used].max(axis=0) - x[used].min(axis=0)
        diag = float(np.linalg.norm(span))
        if not diag > 0.0:
            raise GeometryError(source, "all vertices coincide")
        self.tolerance = 1e-9 * diag
        # weld, then drop unused vertices
        if weld_tolerance > 0.0:
            wmap, _ = weld_map(x, weld_tolerance * diag)
        else:
            _, wmap = np.unique(x, axis=0, return_inverse=True)
            wmap = wmap.reshape(-1)
        tri = wmap[tri]
        keep, inv = np.unique(tri, return_inverse=True)
        first = np.zeros(int(wmap.max()) + 1, dtype=np.int64)
        first[wmap[::-1]] = np.arange(len(x))[::-1]      # first original vertex of each group
        x = x[first[keep]]
        tri = inv.reshape(-1, 3).astype(np.int64)
        cross = np.cross(x[tri[:, 1]] - x[tri[:, 0]], x[tri[:, 2]] - x[tri[:, 0]])
        dbl = np.linalg.norm(cross, axis=1)
        bad = np.flatnonzero(dbl <= 2.0 * (1e-8 * diag) ** 2)
        if bad.size:
            raise GeometryError(source, f"triangle {bad[0]} has zero area ({bad.size} such triangles;"
                                f" weld tolerance {weld_tolerance:g} of the size)")
        nt = len(tri)
        edges, tri_edges, edge_tris, count, edge_dir = edge_table(tri, len(x))
        notes = []
        if orient:
            flip, comp, conflicts = orientation_flips(nt, edge_tris, count, edge_dir)
            if flip.any():
                notes.append(f"{int(flip.sum())} triangles reoriented to make normals consistent")
                tri[flip] = tri[flip][:, [0, 2, 1]]
            if conflicts:
                notes.append(f"{conflicts} edges with inconsistent normals (a non-orientable surface)")
            if flip.any():
                edges, tri_edges, edge_tris, count, edge_dir = edge_table(tri, len(x))
            # closed components: normals outward (positive enclosed volume)
            if not conflicts and (count == 2).all():
                vol = np.einsum("ij,ij->i", x[tri[:, 0]], np.cross(x[tri[:, 1]], x[tri[:, 2]]))
                per = np.bincount(comp, weights=vol)
                inward = per[comp] < 0.0
                if inward.any():
                    tri[inward] = tri[inward][:, [0, 2, 1]]
                    edges, tri_edges, edge_tris, count, edge_dir = edge_table(tri, len(x))
        cross = np.cross(x[tri[:, 1]] - x[tri[:, 0]], x[tri[:, 2]] - x[tri[:, 0]])
        dbl = np.linalg.norm(cross, axis=1)
        self.vertices = np.ascontiguousarray(x)
        self.triangles = np.ascontiguousarray(tri)
        self.normals = np.ascontiguousarray(cross / dbl[:, None])
        self.areas = 0.5 * dbl
        self.edges, self.tri_edges, self.edge_tris = edges, tri_edges, edge_tris
        self.edge_count = count
        self.edge_kind, self.edge_angle, self.vertex_flags = classify_edges(
            self.vertices, self.triangles, self.normals, edges, edge_tris, count, edge_dir, self.flat_angle)
        self.patch = smooth_patches(nt, edge_tris, self.edge_kind)
        order = np.argsort(self.triangles.reshape(-1), kind="stable")
        self.vertex_tris = (order // 3).astype(np.int64)
        self.vertex_ptr = np.zeros(len(x) + 1, dtype=np.int64)
        np.cumsum(np.bincount(self.triangles.reshape(-1), minlength=len(x)), out=self.vertex_ptr[1:])
        n_open = int((self.edge_kind == OPEN).sum())
        n_nm = int((count > 2).sum())
        if n_open:
            notes.append(f"{n_open} open edges (an open surface)")
        if n_nm:
            notes.append(f"{n_nm} non-manifold edges (more than two triangles)")
        self.notes = tuple(notes)
        if notes:
            warnings.warn(f"mesh {self.source}: " + "; ".join(notes), GeometryWarning, stacklevel=2)

    # ------------------------------------------------------------------ files
    @classmethod
    def from_file(cls, path, unit, scale: float = 1.0, transform=None, **options) -> "TriangleMesh":
        """Read an STL (ASCII or binary) or OBJ file.

        Parameters
        ----------
        path : str or Path
            The file.
        unit : str
            Length unit of the file's coordinates (``"mm"``, ``"m"``, ``"um"``); required.
        scale : float
            Factor applied to the coordinates before the transform.
        transform : RigidTransform, tuple or dict, optional
            Rigid transform applied last (:meth:`RigidTransform.coerce`); translation [m].
        **options
            ``weld_tolerance``, ``flat_angle``, ``orient`` of :class:`TriangleMesh`.
        """
        from ...units import parse_quantity

        if unit is None or not isinstance(unit, str) or not unit.strip():
            raise ParameterError("unit", unit, "a length unit such as 'mm' or 'm' (a mesh file has no units)")
        try:
            factor = parse_quantity("unit", "1 " + unit.strip(), "length")
        except ParameterError as exc:
            raise ParameterError("unit", unit, "a length unit such as 'mm' or 'm'",
                                 exc.args[0].rpartition("(")[2].rstrip(")")) from None
        if not factor > 0.0:
            raise ParameterError("unit", unit, "a length unit such as 'mm' or 'm'")
        if (not isinstance(scale, (int, float)) or isinstance(scale, bool) or not math.isfinite(scale)
                or not scale > 0.0):
            raise ParameterError("scale", scale, "a finite number > 0")
        tf = RigidTransform.coerce(transform)
        x, tri = read_mesh_arrays(path)
        x = x * (float(scale) * factor)
        bad = np.flatnonzero(~np.isfinite(x[tri]).all(axis=(1, 2)))
        if bad.size:
            raise GeometryError(path, f"triangle {bad[0]} has a NaN or infinite vertex ({bad.size} such triangles)")
        if tf is not None:
            x = tf.apply(x)
        return cls(x, tri, source=Path(path).name, **options)

    def transformed(self, transform) -> "TriangleMesh":
        """This mesh moved by a rigid transform (a new mesh; the topology is the same).

        Parameters
        ----------
        transform : RigidTransform, tuple or dict
            The transform (:meth:`RigidTransform.coerce`).
        """
        tf = RigidTransform.coerce(transform)
        return TriangleMesh(tf.apply(self.vertices), self.triangles, source=self.source,
                            weld_tolerance=0.0, flat_angle=self.flat_angle)

    def kernel_arrays(self) -> tuple:
        """The topology arrays of :func:`adhesio.dem.geometry.kernels.mesh_contacts`, in its order
        after the normals: ``tri_edges, edges, edge_tris, edge_kind, vertex_flags``."""
        return self.tri_edges, self.edges, self.edge_tris, self.edge_kind, self.vertex_flags

    def count(self, kind: int) -> int:
        """Number of edges of one kind (``kernels.FLAT``, ``CONVEX``, ``CONCAVE``, ``OPEN``,
        ``NONMANIFOLD``).

        Parameters
        ----------
        kind : int
            The edge kind.
        """
        return int((self.edge_kind == kind).sum())

    def __repr__(self) -> str:
        k = {n: self.count(v) for n, v in (("flat", FLAT), ("convex", CONVEX), ("concave", CONCAVE),
                                          ("open", OPEN), ("non-manifold", NONMANIFOLD))}
        return (f"TriangleMesh({self.source}: {len(self.vertices)} vertices, {len(self.triangles)} "
                f"triangles, edges {k})")


def _stl_check(path: Path, data: bytes) -> None:
    """Refuse an empty or truncated STL before the library reads it (it would return an empty
    mesh or a partial one)."""
    if len(data) == 0:
        raise GeometryError(path, "is empty", "an STL file with at least one triangle")
    head = data[:512].lstrip().lower()
    if len(data) >= 84:
        n = int.from_bytes(data[80:84], "little")
        if len(data) == 84 + 50 * n:
            if n == 0:
                raise GeometryError(path, "holds no triangles", "an STL file with at least one triangle")
            return                                    # binary, complete
    if head.startswith(b"solid"):
        text = data.decode("ascii", errors="replace").lower()
        facets = text.count("endfacet")
        if "endsolid" not in text:
            raise GeometryError(path, f"truncated ASCII STL: no 'endsolid' after triangle {facets - 1}"
                                if facets else "truncated ASCII STL: no complete triangle",
                                "a complete STL file")
        if facets == 0:
            raise GeometryError(path, "holds no triangles", "an STL file with at least one triangle")
        if text.count("facet normal") != facets or text.count("vertex") != 3 * facets:
            raise GeometryError(path, f"malformed ASCII STL: {text.count('facet normal')} facets, "
                                f"{facets} ends, {text.count('vertex')} vertices", "a complete STL file")
        return
    if len(data) < 84:
        raise GeometryError(path, f"truncated binary STL: {len(data)} bytes, less than its 84-byte header",
                            "a complete STL file")
    n = int.from_bytes(data[80:84], "little")
    have = (len(data) - 84) // 50
    raise GeometryError(path, f"truncated binary STL: the header declares {n} triangles, the file "
                        f"holds {have} complete ones ({len(data)} bytes, {84 + 50 * n} expected); "
                        f"triangle {have} is incomplete" if have < n else
                        f"binary STL of {len(data)} bytes does not match its {n} declared triangles",
                        "a complete STL file")


def read_mesh_arrays(path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (file units) and triangles of an STL or OBJ file, unwelded, through trimesh.

    Parameters
    ----------
    path : str or Path
        The file.
    """
    import trimesh

    p = Path(path)
    if p.suffix.lower() not in SUFFIXES:
        raise ParameterError("mesh", str(path), "a file ending in " + " or ".join(SUFFIXES))
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise ParameterError("mesh", str(path), "an existing STL or OBJ file") from None
    except (IsADirectoryError, PermissionError) as exc:
        raise ParameterError("mesh", str(path), "a readable STL or OBJ file", str(exc)) from None
    if p.suffix.lower() == ".stl":
        _stl_check(p, data)
    elif not data.strip():
        raise GeometryError(p, "is empty", "an OBJ file with at least one face")
    import io

    try:
        m = trimesh.load(io.BytesIO(data), file_type=p.suffix.lower()[1:], process=False, force="mesh")
    except Exception as exc:  # noqa: BLE001 - the library's parsers raise many kinds
        raise GeometryError(p, f"cannot be read: {type(exc).__name__}: {exc}") from None
    x = np.asarray(getattr(m, "vertices", np.empty((0, 3))), dtype=np.float64).reshape(-1, 3)
    tri = np.asarray(getattr(m, "faces", np.empty((0, 3))), dtype=np.int64).reshape(-1, 3)
    if len(tri) == 0:
        raise GeometryError(p, "holds no triangles")
    return x, tri
