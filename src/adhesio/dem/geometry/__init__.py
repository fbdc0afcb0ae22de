"""Walls of any shape: triangle meshes, their contacts with spheres, binning and rigid motion.

* :class:`TriangleMesh` -- a checked, welded mesh with its topology (edges, their triangles and
  kinds by dihedral angle, vertex adjacency, smooth patches), from arrays or from STL / OBJ
  files (:meth:`TriangleMesh.from_file`, with a required ``unit``, ``scale`` and ``transform``);
* :mod:`.primitives` -- cylinder, frustum, hopper, silo, box, orifice and slot plates;
* :mod:`.kernels` -- the numba kernels: closest point on a triangle, the contacts of a sphere
  with a mesh (one per smooth patch), the history rule, the wall velocity at a point;
* :class:`TriangleGrid` -- triangles binned into a uniform cell grid (CSR);
* :class:`MeshMotion`, :class:`MovingMesh` -- prescribed translation and rotation, VTK output;
* :class:`MeshWall` -- a mesh as a wall of a :class:`~adhesio.dem.Simulation` (``meshes=``),
  :class:`WallForceSeries` -- force and torque on every wall as time series
  (:mod:`.walls`, the compiled passes in :mod:`.passes`).

Reference: docs/geometry.md.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .binning import TriangleGrid
from .kernels import (CONCAVE, CONVEX, EDGE, FACE, FLAT, NONMANIFOLD, OPEN, VERTEX,
                      closest_point_triangle, contact_rank, match_contacts, mesh_contacts,
                      wall_velocity)
from .mesh import GeometryError, GeometryWarning, RigidTransform, TriangleMesh, axis_angle_matrix
from .motion import MeshMotion, MovingMesh, write_mesh_vtk
from .walls import MeshWall, MeshWalls, WallForceSeries
from . import primitives

__all__ = ["MeshWall", "MeshWalls", "WallForceSeries", "TriangleMesh", "RigidTransform",
           "GeometryError", "GeometryWarning", "TriangleGrid",
           "MeshMotion", "MovingMesh", "write_mesh_vtk", "primitives", "sphere_contacts",
           "MeshContacts", "feature_kind", "axis_angle_matrix", "closest_point_triangle",
           "mesh_contacts", "contact_rank", "match_contacts", "wall_velocity",
           "FLAT", "CONVEX", "CONCAVE", "OPEN", "NONMANIFOLD", "FACE", "EDGE", "VERTEX"]


class MeshContacts(NamedTuple):
    """Contacts of one sphere with one mesh (k of them)."""

    normal: np.ndarray    #: (k, 3) unit normals, towards the particle
    overlap: np.ndarray   #: (k,) overlaps r - distance [m] (negative: within the range)
    point: np.ndarray     #: (k, 3) contact points on the wall [m]
    triangle: np.ndarray  #: (k,) triangle ids
    feature: np.ndarray   #: (k,) feature ids (face t, edge T + e, vertex T + E + v)


def feature_kind(mesh: TriangleMesh, feature) -> np.ndarray:
    """FACE, EDGE or VERTEX of feature ids of ``mesh``.

    Parameters
    ----------
    mesh : TriangleMesh
        The mesh.
    feature : array_like of int
        Feature ids (:func:`mesh_contacts`).
    """
    f = np.asarray(feature)
    nt, ne = len(mesh.triangles), len(mesh.edges)
    return np.where(f < nt, FACE, np.where(f < nt + ne, EDGE, VERTEX))


def sphere_contacts(mesh: TriangleMesh, centre, radius: float, reach: float = 0.0, grid=None,
                    vertices=None, normals=None) -> MeshContacts:
    """The contacts of one sphere with a mesh (the Python face of :func:`mesh_contacts`).

    Parameters
    ----------
    mesh : TriangleMesh
        The mesh (its topology).
    centre : array_like (3,)
        Sphere centre [m].
    radius : float
        Sphere radius [m].
    reach : float
        Interaction range beyond touching [m].
    grid : TriangleGrid, optional
        Binned triangles; without it every triangle is a candidate.
    vertices, normals : ndarray, optional
        The mesh's current pose (a :class:`MovingMesh`); default its reference pose.
    """
    c = np.asarray(centre, dtype=np.float64)
    x = mesh.vertices if vertices is None else vertices
    n = mesh.normals if normals is None else normals
    cand = np.arange(len(mesh.triangles)) if grid is None else grid.query(c)
    cap = max(8, len(cand))
    out = (np.empty((cap, 3)), np.empty(cap), np.empty((cap, 3)), np.empty(cap, np.int64),
           np.empty(cap, np.int64))
    k = mesh_contacts(c, float(radius), float(reach), cand, len(cand), x, mesh.triangles, n,
                      *mesh.kernel_arrays(), mesh.flat_angle, mesh.tolerance, *out)
    return MeshContacts(*(a[:k] for a in out))
