"""Planar walls: fixed, moving at a prescribed velocity, or servo-controlled to a normal stress.

A wall is a sphere of infinite radius and mass: it interacts through the contact model of the
pair (particle material, wall material) with r_1,2 = r_particle and m* = m_particle.  The normal
points into the half-space where the particles are.  Once a wall belongs to a
:class:`~adhesio.dem.simulation.Simulation`, ``point``, ``velocity``, ``force`` and the servo
setting are views of the engine's wall arrays (updated in place every step); change a wall's
motion through ``sim.set_wall_velocity(k, v)`` / ``sim.set_wall_servo(k, servo)``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError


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


__all__ = ["PlaneWall", "Servo", "box_walls", "servo_rows"]
