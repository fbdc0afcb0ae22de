"""Planar walls: fixed, moving at a prescribed velocity, or servo-controlled to a normal stress.

A wall is a sphere of infinite radius and mass: it interacts through the contact model of the
pair (particle material, wall material) with r_1,2 = r_particle and m* = m_particle.  The normal
points into the half-space where the particles are.  Once a wall belongs to a
:class:`~adhesio.dem.sim.simulation.Simulation`, ``point``, ``velocity``, ``force`` and the servo
setting are views of the engine's wall arrays (updated in place every step); change a wall's
motion through ``sim.set_wall_velocity(k, v)`` / ``sim.set_wall_servo(k, servo)``.

:class:`WallSet` is the walls controller of a simulation: the walls in order, the engine's wall
arrays the kernels read and write, and the steering and read-out by wall index.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...errors import ParameterError
from .schema import Schema


def _vec3(name, v):
    try:
        a = np.array(v, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ParameterError(name, v, "a finite 3-vector") from None
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ParameterError(name, v, "a finite 3-vector")
    return a


@dataclass(frozen=True)
class Servo:
    """Servo control of a wall to a target normal stress.

    The wall moves along its normal with speed ``clip(gain (stress area - P), -max_speed,
    max_speed)``, P the compressive force of the particles on the wall [N].

    stress [Pa] > 0, area [m^2] > 0, max_speed [m/s] > 0, gain [m/(N s)] > 0 (default
    max_speed / (stress area): full speed at zero load, proportional near the target).
    """

    stress: float
    area: float
    max_speed: float
    gain: float | None = None

    def __post_init__(self):
        for k in ("stress", "area", "max_speed"):
            v = getattr(self, k)
            if not (isinstance(v, (int, float, np.floating)) and math.isfinite(v) and v > 0):
                raise ParameterError(f"servo.{k}", v, "(0, inf)")
        if self.gain is not None and not (math.isfinite(self.gain) and self.gain > 0):
            raise ParameterError("servo.gain", self.gain, "(0, inf) m/(N s)")

    @property
    def target_force(self) -> float:
        return self.stress * self.area

    @property
    def k(self) -> float:
        return self.max_speed / self.target_force if self.gain is None else float(self.gain)


def servo_rows(servo: Servo | None) -> tuple[tuple, tuple]:
    """(engine row, spec row) of a servo setting: the engine's (on, target force [N], gain
    [m/(N s)], max speed [m/s]) read by the compiled wall update, and the (stress, area, gain
    or NaN) that :class:`Servo` was made of."""
    if servo is None:
        return (0.0, 0.0, 0.0, 0.0), (0.0, 0.0, math.nan)
    return ((1.0, servo.target_force, servo.k, servo.max_speed),
            (servo.stress, servo.area, math.nan if servo.gain is None else float(servo.gain)))


class PlaneWall:
    """An infinite plane through ``point`` [m] with unit ``normal`` (towards the particles).

    velocity : prescribed velocity [m/s] (ignored when ``servo`` is given);
    servo : a :class:`Servo` (or None);
    material : index into the contact model's material table.

    ``servo`` reads and writes two small arrays, ``_servo`` (the engine row) and
    ``_servo_spec``; in a simulation both are rows of the engine's arrays (and so are saved in
    checkpoints).  Setting it does not change ``velocity``: use ``Simulation.set_wall_servo``.
    """

    def __init__(self, point, normal, velocity=(0.0, 0.0, 0.0), servo: Servo | None = None,
                 material: int = 0, name: str = ""):
        self.point = _vec3("point", point)
        n = _vec3("normal", normal)
        ln = float(np.linalg.norm(n))
        if ln == 0.0:
            raise ParameterError("normal", normal, "a non-zero 3-vector")
        self.normal = n / ln
        self.velocity = _vec3("velocity", velocity)
        self._servo = np.zeros(4)
        self._servo_spec = np.zeros(3)
        self.servo = servo
        if servo is not None:
            self.velocity = np.zeros(3)
        if isinstance(material, bool) or not isinstance(material, (int, np.integer)) or material < 0:
            raise ParameterError("material", material, "a material index >= 0")
        self.material = int(material)
        self.force = np.zeros(3)
        self.name = name

    @property
    def servo(self) -> Servo | None:
        s, spec = self._servo, self._servo_spec
        if not s[0] > 0.0:
            return None
        gain = None if math.isnan(spec[2]) else float(spec[2])
        return Servo(stress=float(spec[0]), area=float(spec[1]), max_speed=float(s[3]), gain=gain)

    @servo.setter
    def servo(self, servo: Servo | None):
        if servo is not None and not isinstance(servo, Servo):
            raise ParameterError("servo", servo, "a Servo or None")
        self._servo[...], self._servo_spec[...] = servo_rows(servo)

    def distance(self, x) -> np.ndarray:
        """Signed distance of points ``x`` (N, 3) from the plane [m]."""
        return np.einsum("...j,j->...", np.asarray(x, dtype=float) - self.point, self.normal)

    def __repr__(self):
        return (f"PlaneWall(point={self.point.tolist()}, normal={self.normal.tolist()}, "
                f"velocity={self.velocity.tolist()}, servo={self.servo}, material={self.material})")


class WallSet:
    """The walls of a simulation and the engine's wall arrays (one row per wall).

    ``wp``, ``wn``, ``wv``, ``wf`` (n x 3): point, unit normal, velocity, force of the particles
    on the wall [SI]; ``wmat`` (n,) int32: material index; ``wdisp`` (n,): displacement since the
    last neighbour rebuild [m]; ``servo`` (n x 4): the engine rows of the servos
    (:func:`servo_rows`); ``servo_spec`` (n x 3): what each Servo was made of.  Each wall's
    ``point``, ``velocity``, ``force`` and servo rows become views of these arrays, so a
    :class:`PlaneWall` stays current.  Indexing and iteration give the PlaneWall objects.
    """

    checkpoint = Schema("walls", 1, state=("wp", "wv", "wf", "wdisp", "servo", "servo_spec"),
                        setup=("wn", "wmat", "names"))

    def __init__(self, walls=(), n_materials: int | None = None):
        self._walls = list(walls)
        for k, w in enumerate(self._walls):
            if not isinstance(w, PlaneWall):
                raise ParameterError(f"walls[{k}]", type(w).__name__, "a PlaneWall")
            if n_materials is not None and w.material >= n_materials:
                raise ParameterError(f"walls[{k}].material", w.material, f"[0, {n_materials})")
        nw = len(self._walls)
        self.wp = np.zeros((nw, 3))
        self.wn = np.zeros((nw, 3))
        self.wv = np.zeros((nw, 3))
        self.wf = np.zeros((nw, 3))
        self.wmat = np.zeros(nw, np.int32)
        self.wdisp = np.zeros(nw)
        self.servo = np.zeros((nw, 4))
        self.servo_spec = np.zeros((nw, 3))
        for k, w in enumerate(self._walls):
            self.wp[k], self.wn[k], self.wv[k] = w.point, w.normal, w.velocity
            self.wmat[k] = w.material
            self.servo[k], self.servo_spec[k] = w._servo, w._servo_spec
            w.point, w.velocity, w.force = self.wp[k], self.wv[k], self.wf[k]
            w._servo, w._servo_spec = self.servo[k], self.servo_spec[k]

    # ------------------------------------------------------------------ the walls
    def __len__(self) -> int:
        return len(self._walls)

    def __getitem__(self, k):
        return self._walls[k]

    def __iter__(self):
        return iter(self._walls)

    def __repr__(self):
        return f"WallSet({self._walls!r})"

    @property
    def names(self) -> str:
        """The wall names, comma-joined (a set-up field of checkpoints)."""
        return ",".join(w.name for w in self._walls)

    def index(self, k) -> int:
        """``k`` checked as a wall index."""
        nw = len(self._walls)
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k < nw:
            raise ParameterError("k", k, f"a wall index in [0, {nw})" if nw else "no index: the simulation has no walls")
        return int(k)

    def index_of(self, name: str) -> int:
        """Index of the wall called ``name``."""
        names = [w.name for w in self._walls]
        if name not in names:
            raise ParameterError("name", name, "one of the wall names " + ", ".join(map(repr, names)))
        return names.index(name)

    # ------------------------------------------------------------------ steering
    def set_velocity(self, k: int, velocity) -> None:
        """Move wall ``k`` at ``velocity`` [m/s] from the next step on; switches its servo off."""
        k = self.index(k)
        v = _vec3("velocity", velocity)
        self._walls[k].servo = None
        self.wv[k] = v

    def set_servo(self, k: int, servo: Servo | None) -> None:
        """Servo-control wall ``k`` (None: off); either way its velocity is set to zero."""
        k = self.index(k)
        if servo is not None and not isinstance(servo, Servo):
            raise ParameterError("servo", type(servo).__name__, "a Servo or None")
        self._walls[k].servo = servo
        self.wv[k] = 0.0

    # ------------------------------------------------------------------ read-out (copies)
    def servo_of(self, k: int) -> Servo | None:
        return self._walls[self.index(k)].servo

    def force(self, k: int) -> np.ndarray:
        return self.wf[self.index(k)].copy()

    def position(self, k: int) -> np.ndarray:
        return self.wp[self.index(k)].copy()

    def normal(self, k: int) -> np.ndarray:
        return self.wn[self.index(k)].copy()

    def velocity(self, k: int) -> np.ndarray:
        return self.wv[self.index(k)].copy()


def box_walls(lo, hi, material: int = 0, faces=("x-", "x+", "y-", "y+", "z-", "z+")) -> list[PlaneWall]:
    """Walls on the faces of the box [lo, hi], normals inwards; ``faces`` picks some of them."""
    lo, hi = _vec3("lo", lo), _vec3("hi", hi)
    out = []
    for f in faces:
        ax = "xyz".index(f[0])
        n = np.zeros(3)
        n[ax] = 1.0 if f[1] == "-" else -1.0
        p = lo.copy() if f[1] == "-" else hi.copy()
        out.append(PlaneWall(p, n, material=material, name=f))
    return out


__all__ = ["PlaneWall", "Servo", "WallSet", "box_walls", "servo_rows"]
