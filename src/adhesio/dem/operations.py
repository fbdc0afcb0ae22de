"""Operations that run on triggers during a simulation: writers, loggers, a progress bar, a guard.

An operation is an object with a ``trigger`` (run every ``trigger`` steps) and ``__call__(sim)``;
``Simulation.run(nsteps, operations=[...])`` calls it after each step whose number is a multiple
of the trigger.  Operations that hold files also have ``close()``, which the runner calls at the
end (``Simulation.run`` may call it too; closing twice is harmless).

    sim.run(20000, operations=[VTKWriter("out", every=1000, contacts=True),
                               EnergyLogger("out/energy.csv", every=100),
                               Checkpointer("out", every=5000),
                               ProgressBar(20000)])
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from ..errors import AdhesioError
from . import io


class SimulationError(AdhesioError, RuntimeError):
    """A run went wrong (NaN, runaway particle); the message names particles and contacts."""

    def __init__(self, message: str, checkpoint: str | None = None, particles=(), contacts=()):
        self.checkpoint, self.particles, self.contacts = checkpoint, list(particles), list(contacts)
        if checkpoint:
            message += f"; state saved in {checkpoint}"
        super().__init__(message)


class Every(int):
    """A trigger: true on steps that are multiples of ``n`` (an int, so ``step % trigger`` works
    for engines that want a number, and ``trigger(step)`` for those that want a predicate)."""

    def __new__(cls, n: int):
        n = int(n)
        if n < 1:
            raise ValueError(f"trigger period must be >= 1 step, got {n}")
        return super().__new__(cls, n)

    def __call__(self, step: int) -> bool:
        return step % int(self) == 0


class Operation:
    """Base of the operations: ``trigger`` and a no-op ``close``."""

    def __init__(self, every: int = 1):
        self.trigger = Every(every)

    def __call__(self, sim):  # pragma: no cover - abstract
        raise NotImplementedError

    def close(self):
        pass


# ----------------------------------------------------------------------------- writers
class VTKWriter(Operation):
    """Particles (and optionally the contact network) as ``.vtu`` files plus a ``.pvd`` series.

    Files: ``<folder>/particles_<step>.vtu``, ``<folder>/contacts_<step>.vtu``,
    ``<folder>/particles.pvd`` and ``<folder>/contacts.pvd`` (open the ``.pvd`` in ParaView).
    """

    def __init__(self, folder, every: int = 1000, contacts: bool = False):
        super().__init__(every)
        self.folder = Path(folder)
        self.contacts = contacts
        self.folder.mkdir(parents=True, exist_ok=True)
        self.series = io.VTKSeries(self.folder / "particles.pvd")
        self.contact_series = io.VTKSeries(self.folder / "contacts.pvd")
        self.files: list[str] = []

    def __call__(self, sim):
        st = sim.state
        i, j, fn, br, ov = io.contact_view(sim)
        coord = io.coordination(len(st.radius), i, j)
        step = int(st.step)
        f = io.write_particles_vtk(self.folder / f"particles_{step:010d}", st, coord)
        self.series.add(f, st.time)
        self.files.append(f)
        if self.contacts:
            bv = sim.contact_arrays()["branch_vector"] if hasattr(sim, "contact_arrays") else None
            g = io.write_contacts_vtk(self.folder / f"contacts_{step:010d}", st, i, j, fn, br, ov,
                                      getattr(sim, "box_length", None), branch_vectors=bv)
            self.contact_series.add(g, st.time)
            self.files.append(g)


class TrajectoryWriter(Operation):
    """Append positions and velocities (``fields``) to an HDF5 trajectory every ``every`` steps."""

    def __init__(self, path, every: int = 1000, fields=("x", "v"), single: bool = False):
        super().__init__(every)
        self.path = Path(path)
        self.fields, self.single = tuple(fields), single
        self.traj: io.Trajectory | None = None

    def __call__(self, sim):
        if self.traj is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            mode = "a" if self.path.exists() else "w"
            self.traj = io.Trajectory(self.path, len(sim.state.radius), self.fields, self.single, mode)
            if mode == "a":
                self._truncate_after(int(sim.state.step))
        self.traj.append(sim.state)

    def _truncate_after(self, step):
        # a resumed run drops frames written after the checkpoint it restarts from
        f = self.traj.f
        keep = int(np.count_nonzero(f["step"][()] < step))
        for k in ["time", "step", *self.fields]:
            shape = list(f[k].shape)
            shape[0] = keep
            f[k].resize(tuple(shape))

    def close(self):
        if self.traj is not None:
            self.traj.close()
            self.traj = None


class Checkpointer(Operation):
    """Atomic HDF5 checkpoints ``<folder>/checkpoint_<step>.h5`` every ``every`` steps; the
    newest ``keep`` are kept.  ``meta`` is a callable returning JSON-able run information (the
    runner stores its stage position there)."""

    def __init__(self, folder, every: int = 10000, keep: int = 2, meta=None):
        super().__init__(every)
        self.folder = Path(folder)
        self.keep = max(1, int(keep))
        self.meta = meta
        self.last: Path | None = None

    def save(self, sim) -> Path:
        meta = self.meta(sim) if callable(self.meta) else dict(self.meta or {})
        path = self.folder / f"checkpoint_{int(sim.state.step):012d}.h5"
        io.save_checkpoint(path, sim, meta)
        self.last = path
        for old in sorted(self.folder.glob("checkpoint_*.h5"))[:-self.keep]:
            old.unlink()
        return path

    def __call__(self, sim):
        self.save(sim)


class EnergyLogger(Operation):
    """Time series of ``sim.energy`` as CSV: ``step, time, <one column per key>``.

    Values that are lists (a time series kept by the engine) contribute their last element;
    when the engine's last sample is older than this step, ``sim.sample_energy()`` takes a new
    one first (so the row is of this step; give the engine ``energy_every=0`` to avoid double
    samples).  On resume, rows after the restart step are dropped so the series has no
    duplicates.
    """

    def __init__(self, path, every: int = 100):
        super().__init__(every)
        self.path = Path(path)
        self.columns: list[str] | None = None
        self.fh = None
        self.writer = None

    @staticmethod
    def _values(sim) -> dict:
        out = {}
        for k, v in dict(getattr(sim, "energy", {}) or {}).items():
            if isinstance(v, (list, tuple, np.ndarray)):
                if len(v) == 0:
                    continue
                v = v[-1]
            try:
                out[k] = float(v)
            except (TypeError, ValueError):
                continue
        return out

    def _open(self, sim, values):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        step = int(sim.state.step)
        rows = []
        if self.path.exists():
            with open(self.path, newline="") as fh:
                r = csv.reader(fh)
                header = next(r, None)
                rows = [row for row in r if row and int(row[0]) < step]
            if header:
                self.columns = header[2:]
        if self.columns is None:
            self.columns = sorted(values)
        self.fh = open(self.path, "w", newline="")
        self.writer = csv.writer(self.fh)
        self.writer.writerow(["step", "time", *self.columns])
        self.writer.writerows(rows)

    def __call__(self, sim):
        steps = (getattr(sim, "energy", None) or {}).get("step")
        if hasattr(sim, "sample_energy") and (not steps or int(steps[-1]) != int(sim.state.step)):
            sim.sample_energy()
        values = self._values(sim)
        values.pop("step", None)
        values.pop("time", None)
        if self.fh is None:
            self._open(sim, values)
        self.writer.writerow([int(sim.state.step), repr(float(sim.state.time)),
                              *(repr(values.get(c, math.nan)) for c in self.columns)])
        self.fh.flush()

    def close(self):
        if self.fh is not None:
            self.fh.close()
            self.fh = None


def read_energy_csv(path) -> dict:
    """The CSV of :class:`EnergyLogger` as a dict of numpy arrays."""
    with open(path, newline="") as fh:
        r = csv.reader(fh)
        header = next(r)
        rows = np.array([[float(v) for v in row] for row in r if row]).reshape(-1, len(header))
    return {k: rows[:, c] for c, k in enumerate(header)}


class ProgressBar(Operation):
    """A tqdm bar over steps: steps/s, ETA, and the simulated time as a postfix."""

    def __init__(self, total: int, every: int = 100, desc: str = "", start: int = 0,
                 disable: bool = False, file=None):
        super().__init__(every)
        from tqdm import tqdm

        self.bar = tqdm(total=int(total), initial=int(start), desc=desc, unit="step",
                        dynamic_ncols=True, disable=disable, mininterval=0.5, file=file)
        self.last_step = None

    def __call__(self, sim):
        step = int(sim.state.step)
        if self.last_step is None:
            self.last_step = step - int(self.trigger)
        self.bar.update(max(0, step - self.last_step))
        self.last_step = step
        self.bar.set_postfix_str(f"t={sim.state.time:.4g} s", refresh=False)

    def close(self):
        self.bar.close()


# ----------------------------------------------------------------------------- guard
class Guard(Operation):
    """Stop a run that went bad: a non-finite position, velocity or force, or a particle that
    moves more than ``max_move`` of its radius in one step (a runaway; the contact detection
    cannot follow it).  Before raising :class:`SimulationError` it saves a checkpoint through
    ``checkpointer`` (if given), and the message names the particles and their contacts."""

    def __init__(self, every: int = 100, max_move: float = 0.25, checkpointer: Checkpointer | None = None,
                 folder=None):
        super().__init__(every)
        self.max_move = float(max_move)
        self.checkpointer = checkpointer
        self.folder = folder

    def check(self, sim):
        st = sim.state
        bad_nan = ~(np.isfinite(st.x).all(1) & np.isfinite(st.v).all(1) & np.isfinite(st.force).all(1)
                    & np.isfinite(st.omega).all(1))
        what = "non-finite position, velocity or force"
        bad = np.flatnonzero(bad_nan)
        if bad.size == 0:
            dt = float(getattr(sim, "dt", 0.0) or 0.0)
            move = np.linalg.norm(st.v, axis=1) * dt / st.radius
            bad = np.flatnonzero(move > self.max_move)
            what = f"runaway (moves more than {self.max_move:g} radius per step)"
        return bad, what

    def __call__(self, sim):
        bad, what = self.check(sim)
        if bad.size == 0:
            return
        pairs = []
        try:
            i, j, fn, br, ov = io.contact_view(sim)
            sel = np.isin(i, bad) | np.isin(j, bad)
            pairs = list(zip(i[sel].tolist(), j[sel].tolist()))
        except Exception:  # noqa: BLE001 - a broken contact list must not hide the report
            pairs = []
        # rows are reordered by the engine: report the permanent particle ids
        ids_of = getattr(sim.state, "id", None)
        if ids_of is not None:
            bad = ids_of[bad]
            pairs = [(int(ids_of[a]), int(ids_of[b])) for a, b in pairs]
        cp = None
        if self.checkpointer is not None:
            cp = str(self.checkpointer.save(sim))
        elif self.folder is not None:
            cp = str(io.save_checkpoint(Path(self.folder) / f"failed_{int(sim.state.step):012d}.h5", sim))
        ids = ", ".join(str(int(b)) for b in bad[:10]) + (" ..." if bad.size > 10 else "")
        bad = np.asarray(bad)
        cs = ", ".join(f"{a}-{b}" for a, b in pairs[:10]) + (" ..." if len(pairs) > 10 else "")
        msg = (f"run stopped at step {int(sim.state.step)} (t = {sim.state.time:.6g} s): {what} "
               f"in {bad.size} particle(s) (ids): {ids}; their contacts: {cs or 'none'}")
        raise SimulationError(msg, cp, bad.tolist(), pairs)


__all__ = ["Every", "Operation", "VTKWriter", "TrajectoryWriter", "Checkpointer", "EnergyLogger",
           "ProgressBar", "Guard", "SimulationError", "read_energy_csv"]
