"""The periodic frame of a simulation: box, periodic axes, Lees-Edwards images, a box
deformed along z.

The kernels read the frame as one float64 array ``pbc`` (entries ``integrate.PBC_*``): the
box lengths Lx, Ly, Lz on periodic axes (0 on open ones), the Lees-Edwards offset of the
images across z along x and its speed U = shear_rate Lz, dLz/dt, the offset and Lz at the
last neighbour rebuild, and the shear rate; and ``box_servo`` (``integrate.BOX_*``): how the
period along z is driven, (mode, target sigma_zz [Pa] or strain rate [1/s], gain
[1/(Pa s)], max |strain rate| [1/s]).  The image of particle j in a contact row is at
x_j + img L + img_z shift e_x and moves at v_j + img_z (U, 0, dLz/dt).
"""
from __future__ import annotations

import math

import numpy as np

from ...errors import ParameterError
from ..engine.integrate import (BOX_RATE, BOX_SERVO, NPBC, PBC_LDOT, PBC_LZ_BUILD, PBC_RATE,
                                PBC_SHIFT, PBC_SHIFT_BUILD, PBC_U, TL_WALLS)
from .schema import Schema


def _finite(name: str, value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
            or not math.isfinite(value):
        raise ParameterError(name, value, what)
    return float(value)


class Frame:
    """Box corners, periodic axes and the moving images (module docstring).

    Parameters
    ----------
    periodic : three booleans
    box : (lo, hi) corners [m], or None (open, no periodic axis)
    shear_rate : Lees-Edwards shear rate [1/s] (needs x and z periodic)
    """

    checkpoint = Schema("frame", 1, state=("pbc", "box_servo", "box_lo", "box_hi"),
                        setup=("periodic",))

    def __init__(self, periodic=(False, False, False), box=None, shear_rate: float = 0.0):
        self.periodic = tuple(bool(p) for p in periodic)
        if len(self.periodic) != 3:
            raise ParameterError("periodic", periodic, "three booleans")
        if box is None:
            if any(self.periodic):
                raise ParameterError("box", None, "(lo, hi) corners when an axis is periodic")
            self.box_lo = np.zeros(3)
            self.box_hi = np.zeros(3)
        else:
            self.box_lo = np.array(box[0], dtype=np.float64).reshape(3)
            self.box_hi = np.array(box[1], dtype=np.float64).reshape(3)
            if not (np.all(np.isfinite(self.box_lo)) and np.all(np.isfinite(self.box_hi))
                    and np.all(self.box_hi > self.box_lo)):
                raise ParameterError("box", (self.box_lo.tolist(), self.box_hi.tolist()),
                                     "finite corners with hi > lo")
        self.pbc = np.zeros(NPBC)
        self.pbc[:3] = np.where(self.periodic, self.box_hi - self.box_lo, 0.0)
        self.pbc[PBC_LZ_BUILD] = self.pbc[2]
        self.box_servo = np.zeros(4)
        self.set_shear_rate(shear_rate)

    @property
    def box_length(self) -> np.ndarray:
        """Periods Lx, Ly, Lz [m] (0 on open axes): a view of the frame array."""
        return self.pbc[:3]

    # ------------------------------------------------------------------ Lees-Edwards
    @property
    def shear_rate(self) -> float:
        """The Lees-Edwards shear rate [1/s] (0: plain periodic images)."""
        return float(self.pbc[PBC_RATE])

    @property
    def image_shift(self) -> float:
        """Offset along x of the images across z [m], in [0, Lx) after each rebuild."""
        return float(self.pbc[PBC_SHIFT])

    def set_shear_rate(self, rate: float) -> None:
        """Set the Lees-Edwards shear rate [1/s] for the next steps (the shift reached so far
        is kept, so the images move on without a jump)."""
        rate = _finite("shear_rate", rate, "a finite number [1/s]")
        if rate != 0.0 and not (self.periodic[0] and self.periodic[2]):
            raise ParameterError("shear_rate", rate, "0 unless x and z are periodic",
                                 f"periodic = {self.periodic}: Lees-Edwards images shear x "
                                 "along z")
        self.pbc[PBC_RATE] = rate
        self.pbc[PBC_U] = rate * self.pbc[2]

    # ------------------------------------------------------------------ box deformed along z
    @property
    def box_height(self) -> float:
        """The period along z, L_z [m]."""
        return float(self.pbc[2])

    @property
    def box_rate(self) -> float:
        """The current strain rate of the box along z, dL_z/dt / L_z [1/s] (< 0: compression)."""
        return float(self.pbc[PBC_LDOT] / self.pbc[2]) if self.pbc[2] > 0 else 0.0

    def need_periodic_z(self, name, value, all_axes=False) -> None:
        need = self.periodic if all_axes else (self.periodic[2],)
        if not all(need):
            raise ParameterError(name, value, "a box periodic along " + ("x, y and z" if all_axes else "z"),
                                 f"periodic = {self.periodic}")

    def set_box_rate(self, strain_rate: float) -> None:
        """Deform the box along z at the strain rate dL_z/dt / L_z [1/s] (< 0 compresses; 0
        stops it); switches a box servo off."""
        strain_rate = _finite("strain_rate", strain_rate, "a finite number [1/s]")
        if strain_rate != 0.0:
            self.need_periodic_z("strain_rate", strain_rate)
        self.box_servo[:] = (BOX_RATE, strain_rate, 0.0, 0.0) if strain_rate else 0.0
        self.pbc[PBC_LDOT] = strain_rate * self.pbc[2]

    def set_box_servo(self, stress: float | None, gain: float | None = None,
                      max_rate: float = 0.0) -> None:
        """Servo-control the period along z to sigma_zz = ``stress`` [Pa] (None: off, the box
        stops); see :meth:`adhesio.dem.sim.simulation.Simulation.set_box_servo`."""
        if stress is None:
            self.box_servo[:] = 0.0
            self.pbc[PBC_LDOT] = 0.0
            return
        stress = _finite("stress", stress, "a finite number [Pa]")
        if not _finite("max_rate", max_rate, "(0, inf)") > 0.0:
            raise ParameterError("max_rate", max_rate, "(0, inf)")
        if gain is None:
            if not stress > 0.0:
                raise ParameterError("gain", None, "(0, inf), given for a target stress <= 0")
            gain = max_rate / (0.5 * stress)
        if not _finite("gain", gain, "(0, inf)") > 0.0:
            raise ParameterError("gain", gain, "(0, inf)")
        self.need_periodic_z("stress", stress, all_axes=True)
        self.box_servo[:] = (BOX_SERVO, stress, float(gain), float(max_rate))

    def image_offset(self, img) -> np.ndarray:
        """Offsets of the periodic images ``img`` (n x 3 integers, as in the contact list):
        ``x[j] + image_offset(img) - x[i]`` is the branch vector of a row [m]."""
        img = np.asarray(img)
        off = img * self.box_length
        off[:, 0] += img[:, 2] * self.pbc[PBC_SHIFT]
        return off

    # ------------------------------------------------------------------ at a rebuild
    def wrap(self, state, tally) -> None:
        """Bring every particle back into the box (at a neighbour rebuild).

        With moving images a particle that left through z by k periods comes back shifted by
        -k shift along x, slower by k U along x and by k dLz/dt along z; the kinetic energy
        this changes is work of the moving images (``tally[TL_WALLS]``).  Records the offset
        and Lz of this rebuild."""
        st, pbc = state, self.pbc
        if self.periodic[2]:
            self.box_hi[2] = self.box_lo[2] + pbc[2]   # (the box may deform along z)
        if pbc[PBC_U] != 0.0 or pbc[PBC_SHIFT] != 0.0 or pbc[PBC_LDOT] != 0.0:
            k = np.floor((st.x[:, 2] - self.box_lo[2]) / pbc[2])
            moved = np.flatnonzero(k)
            if moved.size:
                km = k[moved]
                v0 = st.v[moved].copy()
                st.x[moved, 0] -= km * pbc[PBC_SHIFT]
                st.v[moved, 0] -= km * pbc[PBC_U]
                st.v[moved, 2] -= km * pbc[PBC_LDOT]
                v1 = st.v[moved]
                tally[TL_WALLS] += float(np.sum(0.5 * st.mass[moved]
                                                * (np.sum(v1 * v1, axis=1) - np.sum(v0 * v0, axis=1))))
            if pbc[0] > 0:
                # the shift modulo Lx (the rows' x images are found again by the rebuild)
                pbc[PBC_SHIFT] -= math.floor(pbc[PBC_SHIFT] / pbc[0]) * pbc[0]
        pbc[PBC_SHIFT_BUILD] = pbc[PBC_SHIFT]
        pbc[PBC_LZ_BUILD] = pbc[2]
        for ax in range(3):
            if self.periodic[ax]:
                L = self.box_length[ax]
                st.x[:, ax] -= np.floor((st.x[:, ax] - self.box_lo[ax]) / L) * L


__all__ = ["Frame"]
