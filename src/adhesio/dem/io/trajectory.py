"""HDF5 trajectories: :class:`Trajectory` grows by one frame per call (positions,
velocities), :func:`read_trajectory` reads one back."""
from __future__ import annotations

from pathlib import Path


import h5py
import numpy as np


from ...errors import ParameterError
from .atomic import _first_line, new_hdf5, reserve


TRAJECTORY_FORMAT = "adhesio-trajectory-1"
class Trajectory:
    """An HDF5 trajectory that grows by one frame per :meth:`append`.

    Layout: ``/time (T,)``, ``/step (T,)``, ``/x (T,N,3)``, ``/v (T,N,3)``, and the constant
    ``/radius (N,)`` and ``/material (N,)``, rows in particle-id order; float32 frames when
    ``single=True`` halve the file.
    """

    #: room reserved before each frame beyond its data: HDF5's chunk index and headers
    SLACK = 1 << 16

    def __init__(self, path, n: int, fields=("x", "v"), single: bool = False, mode: str = "w"):
        self.path = Path(path)
        self.fields = tuple(fields)
        self.dtype = np.float32 if single else np.float64
        self.n = n

        def build(f):
            f.attrs["format"] = TRAJECTORY_FORMAT
            f.create_dataset("time", (0,), maxshape=(None,), dtype="f8", chunks=(256,))
            f.create_dataset("step", (0,), maxshape=(None,), dtype="i8", chunks=(256,))
            for k in self.fields:
                f.create_dataset(k, (0, n, 3), maxshape=(None, n, 3), dtype=self.dtype,
                                 chunks=(1, n, 3))

        if mode == "w" or not self.path.exists():
            new_hdf5(self.path, build)       # (atomic: a full disk leaves no half file)
        self.reserve()
        self.f = h5py.File(self.path, "r+")
        if "time" not in self.f:
            build(self.f)

    def reserve(self, nbytes: int | None = None):
        """Room for the next frame (:func:`reserve`): a full disk stops here, not in HDF5."""
        if nbytes is None:
            item = np.dtype(self.dtype).itemsize
            nbytes = 2 * (len(self.fields) * self.n * 3 * item + 16 * self.n + 4096) + self.SLACK
        reserve(self.path, nbytes)

    def append(self, state):
        # frames in permanent-id order: row k is the same particle in every frame although the
        # engine reorders its arrays spatially
        order = np.argsort(state.id, kind="stable") if hasattr(state, "id") else slice(None)
        self.reserve()
        if "radius" not in self.f:
            self.f["radius"] = np.asarray(state.radius)[order]
            self.f["material"] = np.asarray(state.material)[order]
        t = self.f["time"].shape[0]
        self.f["time"].resize((t + 1,))
        self.f["time"][t] = float(state.time)
        self.f["step"].resize((t + 1,))
        self.f["step"][t] = int(state.step)
        for k in self.fields:
            d = self.f[k]
            d.resize((t + 1, self.n, 3))
            d[t] = getattr(state, k)[order]
        self.f.flush()

    def close(self):
        if self.f.id.valid:
            self.f.close()


def read_trajectory(path) -> dict:
    """The whole trajectory as a dict of numpy arrays (a damaged file: ParameterError naming it)."""
    try:
        with h5py.File(path, "r") as f:
            if "time" not in f:
                raise ParameterError("trajectory", str(path), f"an adhesio trajectory ({TRAJECTORY_FORMAT})",
                                     "it has no /time dataset")
            return {k: f[k][()] for k in f.keys()}
    except (OSError, KeyError, ValueError, RuntimeError) as exc:
        if isinstance(exc, ParameterError):
            raise
        raise ParameterError("trajectory", str(path), "a readable adhesio trajectory (HDF5)",
                             _first_line(exc)) from None
