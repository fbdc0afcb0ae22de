"""Walls generated as triangle meshes (SI): cylinder, cone/frustum, hopper, box, plates with a
circular orifice or a slot, and the silo (a cylinder on a hopper).

All primitives are built about the z axis with the origin at the bottom centre (the plates lie
in z = 0); move them with :meth:`TriangleMesh.transformed`.  ``segments`` is the number of
polygon sides around the axis, ``rings`` the number of divisions along it: curved walls are
polygons whose vertices lie on the exact surface.  Normals point outwards (away from the axis;
up for plates); contacts are two-sided, so a particle inside a cylinder touches it as well.
"""
from __future__ import annotations

import math

import numpy as np

from ...errors import ParameterError
from .mesh import TriangleMesh


def _positive(name, v):
    if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0.0):
        raise ParameterError(name, v, "a finite number > 0")
    return float(v)


def _count(name, v, minimum):
    if not (isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= minimum):
        raise ParameterError(name, v, f"an integer >= {minimum}")
    return int(v)


def _surface_of_revolution(radii, heights, segments):
    """Quad strips between rings of (radius, height), outward normals for rising z."""
    nr = len(radii)
    phi = 2.0 * np.pi * np.arange(segments) / segments
    x = np.empty((nr * segments, 3))
    for i, (r, z) in enumerate(zip(radii, heights)):
        x[i * segments:(i + 1) * segments] = np.column_stack(
            (r * np.cos(phi), r * np.sin(phi), np.full(segments, z)))
    tri = []
    for i in range(nr - 1):
        for k in range(segments):
            a = i * segments + k
            b = i * segments + (k + 1) % segments
            c, d = a + segments, b + segments
            tri += [(a, b, d), (a, d, c)]
    return x, np.array(tri, dtype=np.int64)


def _disc(radius, z, segments, up, offset):
    """Fan of a closed cap around its centre (normal +z when ``up``)."""
    phi = 2.0 * np.pi * np.arange(segments) / segments
    x = np.vstack((np.column_stack((radius * np.cos(phi), radius * np.sin(phi), np.full(segments, z))),
                   [[0.0, 0.0, z]]))
    tri = []
    for k in range(segments):
        a, b = k, (k + 1) % segments
        tri.append((segments, a, b) if up else (segments, b, a))
    return x, np.array(tri, dtype=np.int64) + offset


def _assemble(parts, source, **options):
    xs, ts, n = [], [], 0
    for x, t in parts:
        xs.append(x)
        ts.append(np.asarray(t) + n)
        n += len(x)
    return TriangleMesh(np.vstack(xs), np.vstack(ts), source=source, **options)


def frustum(bottom_radius: float, top_radius: float, height: float, segments: int = 48,
            rings: int = 1, bottom: bool = False, top: bool = False, **options) -> TriangleMesh:
    """A cone frustum about the z axis from z = 0 (``bottom_radius``) to ``height``.

    Parameters
    ----------
    bottom_radius, top_radius : float
        Radii at z = 0 and z = height [m]; one of them may be 0 (a cone).
    height : float
        Height [m].
    segments : int
        Polygon sides around the axis (>= 3).
    rings : int
        Divisions along the axis (>= 1).
    bottom, top : bool
        Close the bottom or the top with a disc.
    **options
        Options of :class:`TriangleMesh`.
    """
    for name, v in (("bottom_radius", bottom_radius), ("top_radius", top_radius)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0):
            raise ParameterError(name, v, "a finite length >= 0 [m]")
    if bottom_radius == 0.0 and top_radius == 0.0:
        raise ParameterError("top_radius", top_radius, "> 0 where bottom_radius = 0")
    h = _positive("height", height)
    segments = _count("segments", segments, 3)
    rings = _count("rings", rings, 1)
    f = np.linspace(0.0, 1.0, rings + 1)
    radii = bottom_radius + (top_radius - bottom_radius) * f
    x, tri = _surface_of_revolution(radii, h * f, segments)
    # an apex ring (radius 0) collapses to one vertex: its triangles of zero area go
    parts = [(x, tri)]
    if bottom and bottom_radius > 0.0:
        parts.append(_disc(bottom_radius, 0.0, segments, False, 0))
    if top and top_radius > 0.0:
        parts.append(_disc(top_radius, h, segments, True, 0))
    xs = np.vstack([p[0] for p in parts])
    ts, n = [], 0
    for px, pt in parts:
        ts.append(pt + n)
        n += len(px)
    tri = np.vstack(ts)
    if bottom_radius == 0.0 or top_radius == 0.0:
        # weld the apex ring to one vertex and drop the triangles it degenerates
        apex = 0 if bottom_radius == 0.0 else rings
        ring = np.arange(apex * segments, (apex + 1) * segments)
        tri = np.where(np.isin(tri, ring), ring[0], tri)
        tri = tri[(tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2])]
    return TriangleMesh(xs, tri, source=f"frustum(r={bottom_radius:g}..{top_radius:g}, h={h:g})", **options)


def cylinder(radius: float, height: float, segments: int = 48, rings: int = 1, closed: bool = False,
             **options) -> TriangleMesh:
    """A cylinder about the z axis from z = 0 to ``height``, open (a tube) or closed.

    Parameters
    ----------
    radius : float
        Radius of the vertices' circle [m].
    height : float
        Height [m].
    segments : int
        Polygon sides (>= 3).
    rings : int
        Divisions along the axis (>= 1).
    closed : bool
        Add the bottom and top discs.
    **options
        Options of :class:`TriangleMesh`.
    """
    r = _positive("radius", radius)
    return frustum(r, r, height, segments, rings, bottom=closed, top=closed, **options)


def hopper(half_angle: float, outlet_diameter: float, height: float, segments: int = 48, rings: int = 4,
           **options) -> TriangleMesh:
    """A conical hopper: a frustum of wall half-angle ``half_angle`` to the vertical axis with an
    outlet of ``outlet_diameter`` at z = 0, open at both ends.

    Parameters
    ----------
    half_angle : float
        Angle between the wall and the axis [rad], 0 < half_angle < pi/2.
    outlet_diameter : float
        Diameter of the outlet at z = 0 [m] (> 0).
    height : float
        Height of the hopper [m].
    segments, rings : int
        Polygon sides and divisions along the axis.
    **options
        Options of :class:`TriangleMesh`.
    """
    if not (isinstance(half_angle, (int, float)) and math.isfinite(half_angle) and 0.0 < half_angle < math.pi / 2):
        raise ParameterError("half_angle", half_angle, "0 < half_angle < pi/2 rad")
    d = _positive("outlet_diameter", outlet_diameter)
    h = _positive("height", height)
    return frustum(0.5 * d, 0.5 * d + h * math.tan(half_angle), h, segments, rings, **options)


def silo(diameter: float, height: float, half_angle: float, outlet_diameter: float, segments: int = 48,
         rings: int = 4, **options) -> TriangleMesh:
    """A silo: a cylinder of ``diameter`` and ``height`` on a conical hopper of ``half_angle``
    with an outlet of ``outlet_diameter`` at z = 0 (one mesh, welded at the transition).

    Parameters
    ----------
    diameter : float
        Diameter of the cylinder [m].
    height : float
        Height of the cylindrical part [m].
    half_angle : float
        Hopper half-angle to the axis [rad].
    outlet_diameter : float
        Outlet diameter [m] (< diameter).
    segments, rings : int
        Polygon sides and divisions along the axis of each part.
    **options
        Options of :class:`TriangleMesh`.
    """
    D = _positive("diameter", diameter)
    d = _positive("outlet_diameter", outlet_diameter)
    if not d < D:
        raise ParameterError("outlet_diameter", outlet_diameter, f"< diameter = {D:g} m")
    if not (isinstance(half_angle, (int, float)) and math.isfinite(half_angle) and 0.0 < half_angle < math.pi / 2):
        raise ParameterError("half_angle", half_angle, "0 < half_angle < pi/2 rad")
    H = _positive("height", height)
    segments = _count("segments", segments, 3)
    rings = _count("rings", rings, 1)
    hh = 0.5 * (D - d) / math.tan(half_angle)
    f = np.linspace(0.0, 1.0, rings + 1)
    radii = np.concatenate((0.5 * d + 0.5 * (D - d) * f, np.full(rings, 0.5 * D)))
    z = np.concatenate((hh * f, hh + H * f[1:]))
    x, tri = _surface_of_revolution(radii, z, segments)
    return TriangleMesh(x, tri, source=f"silo(D={D:g}, H={H:g}, d={d:g})", **options)


def box(lower, upper, divisions: int = 1, open_faces=(), **options) -> TriangleMesh:
    """An axis-aligned box, each face a grid of ``divisions`` x ``divisions`` squares split in two.

    Parameters
    ----------
    lower, upper : array_like (3,)
        Opposite corners [m].
    divisions : int
        Divisions of each face edge (>= 1).
    open_faces : sequence of str
        Faces left out: any of ``"x-", "x+", "y-", "y+", "z-", "z+"``.
    **options
        Options of :class:`TriangleMesh`.
    """
    lo = np.asarray(lower, dtype=np.float64).reshape(3)
    hi = np.asarray(upper, dtype=np.float64).reshape(3)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi > lo)):
        raise ParameterError("upper", list(upper), f"finite and > lower = {lo.tolist()} on every axis")
    n = _count("divisions", divisions, 1)
    names = ("x-", "x+", "y-", "y+", "z-", "z+")
    for f in open_faces:
        if f not in names:
            raise ParameterError("open_faces", f, "any of " + ", ".join(names))
    parts = []
    g = np.linspace(0.0, 1.0, n + 1)
    for axis in range(3):
        u, v = (axis + 1) % 3, (axis + 2) % 3
        for side, name in ((0, names[2 * axis]), (1, names[2 * axis + 1])):
            if name in open_faces:
                continue
            uu, vv = np.meshgrid(g, g, indexing="ij")
            x = np.empty(((n + 1) ** 2, 3))
            x[:, axis] = hi[axis] if side else lo[axis]
            x[:, u] = lo[u] + (hi[u] - lo[u]) * uu.reshape(-1)
            x[:, v] = lo[v] + (hi[v] - lo[v]) * vv.reshape(-1)
            tri = []
            for i in range(n):
                for j in range(n):
                    a, b, c, d = i * (n + 1) + j, (i + 1) * (n + 1) + j, (i + 1) * (n + 1) + j + 1, i * (n + 1) + j + 1
                    # (u, v, axis) is right handed: a->b->c turns about +axis
                    tri += [(a, b, c), (a, c, d)] if side else [(a, c, b), (a, d, c)]
            parts.append((x, np.array(tri, dtype=np.int64)))
    if not parts:
        raise ParameterError("open_faces", list(open_faces), "at most five of the six faces")
    return _assemble(parts, f"box({lo.tolist()}, {hi.tolist()})", **options)


def orifice_plate(side: float, diameter: float, segments: int = 48, rings: int = 2, **options) -> TriangleMesh:
    """A square plate of ``side`` in z = 0, centred on the z axis, with a central circular orifice.

    The orifice is a polygon of ``segments`` sides whose vertices lie on the circle of
    ``diameter``; rays from the centre through them end on the square (its corners included:
    ``segments`` is a multiple of 8).

    Parameters
    ----------
    side : float
        Side of the square plate [m].
    diameter : float
        Orifice diameter [m], 0 < diameter < side.
    segments : int
        Sides of the orifice polygon (a multiple of 8, >= 8).
    rings : int
        Divisions between the orifice and the plate's edge (>= 1).
    **options
        Options of :class:`TriangleMesh`.
    """
    L = _positive("side", side)
    D = _positive("diameter", diameter)
    if not D < L:
        raise ParameterError("diameter", diameter, f"< side = {L:g} m")
    segments = _count("segments", segments, 8)
    if segments % 8:
        raise ParameterError("segments", segments, "a multiple of 8 (the plate's corners are vertices)")
    rings = _count("rings", rings, 1)
    phi = 2.0 * np.pi * np.arange(segments) / segments
    c, s = np.cos(phi), np.sin(phi)
    inner = 0.5 * D * np.column_stack((c, s))
    outer = 0.5 * L * np.column_stack((c, s)) / np.maximum(np.abs(c), np.abs(s))[:, None]
    f = np.linspace(0.0, 1.0, rings + 1)
    xy = np.vstack([inner + (outer - inner) * a for a in f])
    x = np.column_stack((xy, np.zeros(len(xy))))
    tri = []
    for i in range(rings):
        for k in range(segments):
            a = i * segments + k
            b = i * segments + (k + 1) % segments
            tri += [(a, b, b + segments), (a, b + segments, a + segments)]
    return TriangleMesh(x, np.array(tri, dtype=np.int64), source=f"orifice_plate(L={L:g}, D={D:g})", **options)


def slot_plate(side_x: float, side_y: float, slot_length: float, slot_width: float, divisions: int = 2,
               **options) -> TriangleMesh:
    """A rectangular plate in z = 0, centred on the z axis, with a central rectangular slot along x.

    Parameters
    ----------
    side_x, side_y : float
        Plate sides [m].
    slot_length, slot_width : float
        Slot sides along x and y [m], smaller than the plate's.
    divisions : int
        Grid divisions of each of the three bands per axis (>= 1).
    **options
        Options of :class:`TriangleMesh`.
    """
    Lx, Ly = _positive("side_x", side_x), _positive("side_y", side_y)
    sl, sw = _positive("slot_length", slot_length), _positive("slot_width", slot_width)
    if not sl < Lx:
        raise ParameterError("slot_length", slot_length, f"< side_x = {Lx:g} m")
    if not sw < Ly:
        raise ParameterError("slot_width", slot_width, f"< side_y = {Ly:g} m")
    n = _count("divisions", divisions, 1)

    def lines(L, s):
        return np.concatenate((np.linspace(-L / 2, -s / 2, n + 1), np.linspace(-s / 2, s / 2, n + 1)[1:],
                               np.linspace(s / 2, L / 2, n + 1)[1:]))
    gx, gy = lines(Lx, sl), lines(Ly, sw)
    nx, ny = len(gx), len(gy)
    X, Y = np.meshgrid(gx, gy, indexing="ij")
    x = np.column_stack((X.reshape(-1), Y.reshape(-1), np.zeros(nx * ny)))
    tri = []
    for i in range(nx - 1):
        for j in range(ny - 1):
            if n <= i < 2 * n and n <= j < 2 * n:
                continue                       # inside the slot
            a, b, c, d = i * ny + j, (i + 1) * ny + j, (i + 1) * ny + j + 1, i * ny + j + 1
            tri += [(a, b, c), (a, c, d)]
    return TriangleMesh(x, np.array(tri, dtype=np.int64),
                        source=f"slot_plate({Lx:g} x {Ly:g}, slot {sl:g} x {sw:g})", **options)
