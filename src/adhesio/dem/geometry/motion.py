"""Rigid motion of mesh walls and their VTK output.

A :class:`MeshMotion` prescribes a translation velocity ``v`` and an angular velocity ``omega``
about an axis through ``centre`` (both constant; either may be zero).  At time ``t`` the pose is

    x(t) = centre + v t + R(omega t) (x0 - centre),

with ``R(omega t)`` the rotation of angle ``|omega| t`` about ``omega`` (Rodrigues), and the
wall's velocity at a point ``p`` is ``v + omega x (p - centre - v t)``.  A :class:`MovingMesh`
recomputes its vertices and normals from the reference pose at each step, never by adding
increments, so a wall that turns for a million steps keeps its shape and does not drift.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ...errors import ParameterError
from .kernels import wall_velocity
from .mesh import TriangleMesh, _vector, axis_angle_matrix


class MeshMotion:
    """Prescribed rigid motion: translation velocity and rotation about an axis.

    Parameters
    ----------
    velocity : array_like (3,)
        Translation velocity [m/s].
    angular_velocity : array_like (3,)
        Angular velocity vector [rad/s]: the axis direction times the rate (right hand).
    centre : array_like (3,)
        A point of the rotation axis at time 0 [m]; it moves with ``velocity``.
    """

    def __init__(self, velocity=(0.0, 0.0, 0.0), angular_velocity=(0.0, 0.0, 0.0), centre=(0.0, 0.0, 0.0)):
        self.velocity = _vector("motion.velocity", velocity)
        self.angular_velocity = _vector("motion.angular_velocity", angular_velocity)
        self.centre = _vector("motion.centre", centre)

    @classmethod
    def rotation(cls, axis, rate: float, centre=(0.0, 0.0, 0.0)) -> "MeshMotion":
        """A rotation at ``rate`` [rad/s] about ``axis`` through ``centre`` [m].

        Parameters
        ----------
        axis : array_like (3,)
            Axis direction (any non-zero length).
        rate : float
            Angular speed [rad/s], signed (right hand about ``axis``).
        centre : array_like (3,)
            A point of the axis [m].
        """
        a = _vector("motion.axis", axis)
        n = float(np.linalg.norm(a))
        if not n > 0.0:
            raise ParameterError("motion.axis", list(axis), "a non-zero vector")
        if not (isinstance(rate, (int, float)) and math.isfinite(rate)):
            raise ParameterError("motion.rate", rate, "a finite angular speed [rad/s]")
        return cls(angular_velocity=a / n * float(rate), centre=centre)

    def pose(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(R, centre_t, shift)`` at time ``t`` [s]: ``x(t) = R (x0 - centre) + centre_t``,
        with ``centre_t = centre + v t`` the axis point at ``t`` and ``shift = v t``.

        Parameters
        ----------
        t : float
            Time [s].
        """
        w = self.angular_velocity
        rate = float(np.linalg.norm(w))
        R = np.eye(3) if rate == 0.0 else axis_angle_matrix(w, rate * t)
        shift = self.velocity * t
        return R, self.centre + shift, shift

    def velocity_at(self, point, t: float) -> np.ndarray:
        """The wall's velocity [m/s] at ``point`` [m] at time ``t`` [s].

        Parameters
        ----------
        point : array_like (3,)
            A point of the wall [m].
        t : float
            Time [s].
        """
        _, c, _ = self.pose(t)
        return wall_velocity(self.velocity, self.angular_velocity, c,
                             np.asarray(point, dtype=np.float64))


class MovingMesh:
    """A mesh wall at its current pose under a :class:`MeshMotion`.

    Parameters
    ----------
    mesh : TriangleMesh
        The mesh at its reference pose (time 0).
    motion : MeshMotion, optional
        The prescribed motion (default: at rest).
    """

    def __init__(self, mesh: TriangleMesh, motion: MeshMotion | None = None):
        self.reference = mesh
        self.motion = motion or MeshMotion()
        self.time = 0.0
        self._comp = 0.0    # compensated sum of the steps (Kahan): t has no round-off drift
        self.steps = 0
        self.vertices = mesh.vertices.copy()
        self.normals = mesh.normals.copy()

    def step(self, dt: float) -> None:
        """Advance the pose by ``dt`` [s] (vertices and normals from the reference pose).

        Parameters
        ----------
        dt : float
            Time step [s].
        """
        y = dt - self._comp
        s = self.time + y
        self._comp = (s - self.time) - y
        self.time = s
        self.steps += 1
        self.set_time(self.time)

    def set_time(self, t: float) -> None:
        """Put the mesh at its pose at time ``t`` [s] (a checkpoint's resume).

        Parameters
        ----------
        t : float
            Time [s].
        """
        self.time = float(t)
        R, c, _ = self.motion.pose(self.time)
        x0 = self.reference.vertices
        np.add((x0 - self.motion.centre) @ R.T, c, out=self.vertices)
        np.matmul(self.reference.normals, R.T, out=self.normals)

    def velocity_at(self, point) -> np.ndarray:
        """The wall's velocity at ``point`` [m] now [m/s].

        Parameters
        ----------
        point : array_like (3,)
            A point of the wall [m].
        """
        return self.motion.velocity_at(point, self.time)

    def write_vtk(self, path) -> str:
        """Write the mesh at its current pose as a VTK unstructured grid (``path`` without
        extension); returns the file written.

        Parameters
        ----------
        path : str or Path
            Output path without extension.
        """
        return write_mesh_vtk(path, self.vertices, self.reference.triangles, self.normals)


def write_mesh_vtk(path, vertices, triangles, normals=None, cell_data: dict | None = None) -> str:
    """Write triangles as a VTK unstructured grid (``.vtu``, pyevtk) that ParaView opens.

    Parameters
    ----------
    path : str or Path
        Output path without extension.
    vertices : ndarray (V, 3)
        Vertex coordinates [m].
    triangles : ndarray (T, 3)
        Vertex indices.
    normals : ndarray (T, 3), optional
        Unit normals, written as the cell field ``normal``.
    cell_data : dict, optional
        More cell fields: name -> (T,) array or a tuple of three (T,) arrays.

    Returns
    -------
    str
        The file written.
    """
    from pyevtk.hl import unstructuredGridToVTK
    from pyevtk.vtk import VtkTriangle

    x = np.asarray(vertices, dtype=np.float64)
    tri = np.asarray(triangles, dtype=np.int64)
    nt = len(tri)
    data = {"triangle": np.arange(nt, dtype=np.int64)}
    if normals is not None:
        n = np.asarray(normals, dtype=np.float64)
        data["normal"] = tuple(np.ascontiguousarray(n[:, c]) for c in range(3))
    for k, v in (cell_data or {}).items():
        data[k] = tuple(np.ascontiguousarray(a) for a in v) if isinstance(v, tuple) else np.ascontiguousarray(v)
    out = unstructuredGridToVTK(
        str(Path(path)), np.ascontiguousarray(x[:, 0]), np.ascontiguousarray(x[:, 1]),
        np.ascontiguousarray(x[:, 2]), connectivity=np.ascontiguousarray(tri.reshape(-1)),
        offsets=np.arange(3, 3 * nt + 1, 3, dtype=np.int64),
        cell_types=np.full(nt, VtkTriangle.tid, dtype=np.uint8), cellData=data)
    return out
