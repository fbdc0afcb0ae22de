"""Files of a DEM run: VTK for ParaView, HDF5 trajectories, HDF5 checkpoints.

* :func:`write_particles_vtk` -- one ``.vtu`` of points with radius, velocity, angular velocity,
  force, torque, coordination and material (ParaView: *Glyph* filter, sphere, scale by radius).
* :func:`write_contacts_vtk` -- the contact network as two-point polylines (centre to centre)
  with normal force, branch code and overlap per line.
* :class:`Trajectory` -- an HDF5 file that grows by one frame per call (positions, velocities).
* :func:`save_checkpoint` / :func:`restore_checkpoint` -- everything that determines the next
  step, written atomically (temp file in the same folder, fsync, ``os.replace``), so a crash
  mid-write leaves the previous checkpoint intact; every dataset carries a CRC-32 of its bytes
  and the attributes one of theirs, verified on every read (:func:`verify_checkpoint`).
* :func:`list_checkpoints`, :func:`find_resumable` -- the checkpoints of a folder newest first,
  and the newest intact one (a damaged newest file falls back to the one before, saying so).
* :func:`check_output_folder` / :func:`open_output_folder` -- the output-folder guard of runs:
  refuse a folder holding another run (or anything else) before any file is touched, then
  clear it (``overwrite``) or remove the temp files of killed writes.

What a checkpoint holds is found by walking the simulation object: every numpy array, number,
string and RNG state reachable through instance attributes of adhesio objects (state, contact
list with its history and pair arrays, neighbour-list reference positions, walls with their
servo state, step, time).  Restoring walks a freshly built simulation of the same scenario the
same way and copies the saved values into it *in place*, so arrays that the engine aliases
elsewhere stay aliased, and the continued run is bitwise the uninterrupted one.  An engine
object may instead define ``state_dict() -> dict`` and ``load_state_dict(dict)``; the walk then
uses those.
"""
from __future__ import annotations

import dataclasses
import json
import os
import re
import shutil
import tempfile
import zlib
from pathlib import Path

import h5py
import numpy as np

from ..contact import history as H
from ..contact.masing import upgrade_layout_1
from ..errors import ParameterError

CHECKPOINT_FORMAT = "adhesio-checkpoint-1"
TRAJECTORY_FORMAT = "adhesio-trajectory-1"

_SCALARS = (bool, int, float, str, np.bool_, np.integer, np.floating)
# per-thread scratch of the engine, sized by the process's thread count: neither state nor safe
# to restore into a process with another thread count
_SCRATCH = ("_sc_p",)
# attributes newer than some checkpoints: a checkpoint without them restores the rest (the
# servo's stress/area split is informative; the engine row ``_servo`` drives the wall; the
# contact list's ``fo``, the last pass's force on j per row, is rewritten by the next step and
# read before it only by analyses such as powder.analysis.love_weber: zeros from an old file;
# ``bstart``, the start of each particle's far rows, is absent from files older than the
# near/far split: they hold every row in the first part; ``_pbc`` and ``_box_servo``, the
# periodic frame with its Lees-Edwards shift and the box drive, are absent from files older
# than them: still images, a box that does not move)
_OPTIONAL = ("_servo_spec", "fo", "bstart", "_pbc", "_box_servo", "_geo", "arm")

#: checkpoint files of a run folder: regular ones (rotated), pinned healthy ones (kept)
_CKPT_RE = re.compile(r"^checkpoint_(healthy_)?(\d+)\.h5$")
#: temp files of atomic writes (a killed write leaves one behind)
TMP_GLOBS = ("checkpoint_*.h5.*.tmp", "failure_*.h5.*.tmp", "*.pvd.*.tmp", "energy.csv.*.tmp")


def _crc(a) -> int:
    """CRC-32 of an array's bytes (C order)."""
    a = np.ascontiguousarray(a)
    return zlib.crc32(a.view(np.uint8).reshape(-1) if a.size else b"")


def _attrs_crc(f) -> int:
    """CRC-32 of a checkpoint's attributes: the file's meta, format, layout and the state
    group's string attributes (RNG states, strings), in name order."""
    items = [("meta", str(f.attrs.get("meta", ""))), ("format", str(f.attrs.get("format", ""))),
             ("history_layout", str(f.attrs.get("history_layout", "")))]
    g = f.get("state")
    if g is not None:
        items += sorted((str(k), str(v)) for k, v in g.attrs.items())
    return zlib.crc32(json.dumps(items).encode())


# ----------------------------------------------------------------------------- engine views
def contact_view(sim):
    """(i, j, normal force, branch, overlap) of the contacts in force, as numpy arrays.

    Adapts to the engine's contact list: uses ``sim.contact_arrays()`` when the engine offers
    it, else the first ``n_active`` rows of ``sim.contacts.i/j/hist``.  "In force" means a
    non-zero normal force (Tomas contacts attract before touching, so overlap alone is not it).
    """
    if hasattr(sim, "contact_arrays"):
        d = sim.contact_arrays()
        i, j = np.asarray(d["i"]), np.asarray(d["j"])
        fn = np.asarray(d.get("fn", np.zeros(len(i))), dtype=float)
        br = np.asarray(d.get("branch", np.zeros(len(i))), dtype=np.int32)
        ov = np.asarray(d.get("overlap", np.zeros(len(i))), dtype=float)
        return i, j, fn, br, ov

    cl = sim.contacts
    n = int(cl.n_active)
    i = np.asarray(cl.i[:n])
    j = np.asarray(cl.j[:n])
    hist = np.asarray(cl.hist[:n])
    fn = hist[:, H.N_F].copy()
    br = hist[:, H.N_BR].astype(np.int32)
    x = sim.state.x
    r = sim.state.radius
    valid = (i >= 0) & (j >= 0)
    i, j, fn, br = i[valid], j[valid], fn[valid], br[valid]
    ov = r[i] + r[j] - np.linalg.norm(x[i] - x[j], axis=1)
    keep = (fn != 0.0) | (ov > 0.0)
    return i[keep], j[keep], fn[keep], br[keep], ov[keep]


def coordination(n: int, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Number of particle-particle contacts of each of ``n`` particles."""
    return (np.bincount(i, minlength=n) + np.bincount(j, minlength=n)).astype(np.int32)


# ----------------------------------------------------------------------------- VTK
def _vec(a):
    a = np.asarray(a, dtype=np.float64)
    # pyevtk needs contiguous 1D components
    return (np.ascontiguousarray(a[:, 0]), np.ascontiguousarray(a[:, 1]), np.ascontiguousarray(a[:, 2]))


def write_particles_vtk(path, state, coord=None, extra: dict | None = None) -> str:
    """Write particles as VTK points; ``path`` without extension. Returns the file written."""
    from pyevtk.hl import pointsToVTK

    x, y, z = _vec(state.x)
    n = len(x)
    data = {
        "radius": np.ascontiguousarray(state.radius, dtype=np.float64),
        "velocity": _vec(state.v),
        "omega": _vec(state.omega),
        "force": _vec(state.force),
        "torque": _vec(state.torque),
        "material": np.ascontiguousarray(state.material, dtype=np.int32),
        # the engine reorders rows spatially: the permanent label lets ParaView follow a particle
        "id": np.ascontiguousarray(getattr(state, "id", np.arange(n)), dtype=np.int64),
    }
    if coord is not None:
        data["coordination"] = np.ascontiguousarray(coord, dtype=np.int32)
    for k, v in (extra or {}).items():
        v = np.asarray(v)
        data[k] = _vec(v) if v.ndim == 2 else np.ascontiguousarray(v)
    return pointsToVTK(str(path), x, y, z, data=data)


def write_contacts_vtk(path, state, i, j, fn, branch, overlap=None, box_length=None,
                       branch_vectors=None, extra: dict | None = None) -> str:
    """Write the contact network: one two-point polyline per contact, centre to centre (the
    branch vector).  ``branch_vectors`` (m x 3, from i to the image of j that it touches, as
    ``Simulation.contact_arrays`` gives them) draw each contact as the engine sees it, across
    periodic and Lees-Edwards boundaries; without them ``box_length`` (0 on non-periodic axes)
    draws a contact across a periodic boundary to the nearest image of j.  ``extra``: more
    per-contact cell data, {name: (m,) or (m, 3) array} (vectors as three components; other
    widths one array per column, ``name_k``)."""
    from pyevtk.hl import polyLinesToVTK

    m = len(i)
    pts = np.empty((2 * m, 3))
    pts[0::2] = state.x[i]
    pts[1::2] = state.x[j]
    if branch_vectors is not None:
        pts[1::2] = state.x[i] + np.asarray(branch_vectors, dtype=float).reshape(m, 3)
    elif box_length is not None and np.any(np.asarray(box_length) > 0):
        L = np.asarray(box_length, dtype=float)
        per = L > 0
        d = state.x[j] - state.x[i]
        pts[1::2, per] -= L[per] * np.round(d[:, per] / L[per])
    if m == 0:  # pyevtk cannot write an empty file; one degenerate line keeps the series whole
        pts = np.zeros((2, 3))
        fn, branch, overlap = np.zeros(1), np.full(1, -1, np.int32), np.zeros(1)
        m = 1
    cell = {"normal_force": np.ascontiguousarray(fn, dtype=np.float64),
            "branch": np.ascontiguousarray(branch, dtype=np.int32)}
    if overlap is not None:
        cell["overlap"] = np.ascontiguousarray(overlap, dtype=np.float64)
    for k, v in (extra or {}).items():
        v = np.asarray(v, dtype=np.float64)
        if len(i) == 0:
            v = np.zeros((1,) + v.shape[1:])
        if v.ndim == 1:
            cell[k] = np.ascontiguousarray(v)
        elif v.shape[1] == 3:
            cell[k] = _vec(v)
        else:
            for c in range(v.shape[1]):
                cell[f"{k}_{c}"] = np.ascontiguousarray(v[:, c])
    x, y, z = _vec(pts)
    return polyLinesToVTK(str(path), x, y, z, pointsPerLine=np.full(m, 2, dtype=np.int64),
                          cellData=cell)


class VTKSeries:
    """A ParaView ``.pvd`` collection that lists the ``.vtu`` files of a run with their times.

    The ``.pvd`` is rewritten after every frame (it is small), so a run that stops early still
    leaves a series that opens."""

    def __init__(self, path):
        self.path = Path(path)
        self.entries: list[tuple[float, str]] = []

    def add(self, file, time: float):
        self.entries.append((float(time), os.path.relpath(file, self.path.parent)))
        lines = ['<?xml version="1.0"?>',
                 '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
                 "<Collection>"]
        lines += [f'<DataSet timestep="{t!r}" group="" part="0" file="{f}"/>' for t, f in self.entries]
        lines += ["</Collection>", "</VTKFile>", ""]
        atomic_write_text(self.path, "\n".join(lines))


def atomic_write_text(path, text: str) -> None:
    """Write ``text`` to ``path`` through a temp file and ``os.replace``: a killed write leaves
    the old file (and a ``.tmp`` that the next run removes), never half a file."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


# ----------------------------------------------------------------------------- trajectories
class Trajectory:
    """An HDF5 trajectory that grows by one frame per :meth:`append`.

    Layout: ``/time (T,)``, ``/step (T,)``, ``/x (T,N,3)``, ``/v (T,N,3)``, and the constant
    ``/radius (N,)`` and ``/material (N,)``, rows in particle-id order; float32 frames when
    ``single=True`` halve the file.
    """

    def __init__(self, path, n: int, fields=("x", "v"), single: bool = False, mode: str = "w"):
        self.path = Path(path)
        self.fields = tuple(fields)
        self.dtype = np.float32 if single else np.float64
        self.n = n
        self.f = h5py.File(self.path, mode)
        if "time" not in self.f:
            self.f.attrs["format"] = TRAJECTORY_FORMAT
            self.f.create_dataset("time", (0,), maxshape=(None,), dtype="f8", chunks=(256,))
            self.f.create_dataset("step", (0,), maxshape=(None,), dtype="i8", chunks=(256,))
            for k in self.fields:
                self.f.create_dataset(k, (0, n, 3), maxshape=(None, n, 3), dtype=self.dtype,
                                      chunks=(1, n, 3))

    def append(self, state):
        # frames in permanent-id order: row k is the same particle in every frame although the
        # engine reorders its arrays spatially
        order = np.argsort(state.id, kind="stable") if hasattr(state, "id") else slice(None)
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


def _first_line(exc) -> str:
    lines = str(exc).strip().splitlines()
    return lines[0] if lines else type(exc).__name__


# ----------------------------------------------------------------------------- state walk
def _is_engine_object(v) -> bool:
    mod = type(v).__module__ or ""
    if dataclasses.is_dataclass(v) and v.__dataclass_params__.frozen:
        return False  # immutable set-up (materials, parameters): rebuilt identically from the scenario
    return hasattr(v, "__dict__") and (mod.startswith("adhesio") or getattr(v, "_checkpoint", False))


def _walk(obj, prefix, seen, out):
    """Collect (path -> value) of the data reachable from ``obj`` (see module docstring)."""
    if id(obj) in seen:
        return
    seen.add(id(obj))
    if hasattr(obj, "state_dict") and callable(obj.state_dict):
        for k, v in obj.state_dict().items():
            out[f"{prefix}{k}"] = v
        return
    for name, v in sorted(vars(obj).items()):
        if name.startswith("__") or name in getattr(obj, "_checkpoint_skip", ()) or name in _SCRATCH:
            continue
        key = f"{prefix}{name}"
        if isinstance(v, np.ndarray):
            if v.dtype.kind in "biuf c":
                out[key] = v
        elif isinstance(v, _SCALARS):
            out[key] = v
        elif isinstance(v, np.random.Generator):
            out[key] = ("rng", v)
        elif isinstance(v, (list, tuple)):
            for k, item in enumerate(v):
                if _is_engine_object(item):
                    _walk(item, f"{key}/{k}/", seen, out)
                elif isinstance(item, np.ndarray) and item.dtype.kind in "biuf":
                    out[f"{key}/{k}"] = item
        elif isinstance(v, dict):
            for k, item in v.items():
                if not isinstance(k, str):
                    continue
                if isinstance(item, np.ndarray) and item.dtype.kind in "biuf":
                    out[f"{key}/{k}"] = item
                elif isinstance(item, _SCALARS):
                    out[f"{key}/{k}"] = item
                elif isinstance(item, list) and all(isinstance(e, (int, float)) for e in item):
                    ints = all(isinstance(e, int) for e in item) and item
                    out[f"{key}/{k}"] = ("list", np.asarray(item, dtype=np.int64 if ints else float))
        elif _is_engine_object(v):
            _walk(v, f"{key}/", seen, out)


def collect_state(sim) -> dict:
    """Every value that determines the next step of ``sim``, keyed by attribute path."""
    out: dict = {}
    _walk(sim, "", set(), out)
    return out


def _resolve(root, path):
    """(parent object or container, last name) of an attribute path."""
    parts = path.split("/")
    obj = root
    for p in parts[:-1]:
        if isinstance(obj, (list, tuple)):
            obj = obj[int(p)]
        elif isinstance(obj, dict):
            obj = obj[p]
        elif hasattr(obj, "state_dict") and not hasattr(obj, p):
            return obj, "/".join(parts[parts.index(p):])
        else:
            obj = getattr(obj, p)
    return obj, parts[-1]


# ----------------------------------------------------------------------------- checkpoints
def _fsync_dir(folder):
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def save_checkpoint(path, sim, meta: dict | None = None) -> Path:
    """Write a checkpoint of ``sim`` atomically; ``meta`` (JSON-able) is stored alongside
    (the runner keeps its stage position and the scenario text there)."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    folder.mkdir(parents=True, exist_ok=True)
    values = collect_state(sim)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=folder)
    os.close(fd)
    try:
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = CHECKPOINT_FORMAT
            f.attrs["history_layout"] = H.LAYOUT
            f.attrs["meta"] = json.dumps(meta or {})
            g = f.create_group("state")
            for key, v in values.items():
                if isinstance(v, tuple) and v[0] == "rng":
                    g.attrs[key.replace("/", "|")] = "rng:" + json.dumps(v[1].bit_generator.state)
                elif isinstance(v, tuple) and v[0] == "list":
                    ds = g.create_dataset(key, data=v[1])
                    ds.attrs["as_list"] = True
                    ds.attrs["crc32"] = _crc(np.asarray(v[1], dtype=ds.dtype))
                elif isinstance(v, np.ndarray):
                    ds = g.create_dataset(key, data=v)
                    ds.attrs["crc32"] = _crc(np.asarray(v, dtype=ds.dtype))
                elif isinstance(v, str):
                    g.attrs[key.replace("/", "|")] = "str:" + v
                else:
                    ds = g.create_dataset(key, data=v)
                    ds.attrs["scalar_type"] = type(v).__name__
                    ds.attrs["crc32"] = _crc(np.asarray(v, dtype=ds.dtype))
            f.attrs["attrs_crc32"] = _attrs_crc(f)
            f.flush()
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        _fsync_dir(folder)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


class CheckpointError(ParameterError):
    """A checkpoint file that cannot be used: unreadable, of another format, or damaged (a
    dataset or the attributes fail their checksum)."""


def read_checkpoint(path) -> tuple[dict, dict]:
    """(values keyed by attribute path, meta) of a checkpoint file, every checksum verified
    (files written before checksums existed are read without); CheckpointError naming the
    file and the damaged part otherwise."""
    path = Path(path)
    try:
        return _read_checkpoint(path)
    except CheckpointError:
        raise
    except ParameterError as exc:
        raise CheckpointError(exc.name, exc.value, exc.valid) from None
    except (OSError, KeyError, ValueError, TypeError, RuntimeError) as exc:
        raise CheckpointError("checkpoint", str(path), "a readable adhesio checkpoint (HDF5)",
                              _first_line(exc)) from None


def verify_checkpoint(path) -> dict:
    """Read ``path`` completely, checking every checksum; returns its meta."""
    return read_checkpoint(path)[1]


def _read_checkpoint(path: Path) -> tuple[dict, dict]:
    try:
        f = h5py.File(path, "r")
    except (FileNotFoundError, OSError) as exc:
        raise CheckpointError("checkpoint", str(path), "a readable adhesio checkpoint (HDF5)",
                              _first_line(exc)) from None
    with f:
        if f.attrs.get("format") != CHECKPOINT_FORMAT:
            raise CheckpointError("checkpoint", str(path), f"a file of format {CHECKPOINT_FORMAT}")
        layout = int(f.attrs.get("history_layout", 1))
        if layout > H.LAYOUT:
            raise CheckpointError("checkpoint", str(path),
                                  f"a contact-history layout <= {H.LAYOUT} (this adhesio)",
                                  f"it has layout {layout}: written by a newer adhesio")
        checked = "attrs_crc32" in f.attrs
        if checked and int(f.attrs["attrs_crc32"]) != _attrs_crc(f):
            raise CheckpointError("checkpoint", str(path), "an intact adhesio checkpoint",
                                  "its attributes (meta, RNG states) fail their checksum: damaged")
        meta = json.loads(f.attrs["meta"])
        values: dict = {}
        g = f["state"]

        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                v = obj[()]
                crc = obj.attrs.get("crc32")
                if checked and (crc is None or int(crc) != _crc(np.asarray(v))):
                    raise CheckpointError("checkpoint", str(path), "an intact adhesio checkpoint",
                                          f"dataset {name!r} fails its checksum: damaged")
                st = obj.attrs.get("scalar_type")
                if obj.attrs.get("as_list"):
                    v = [int(e) for e in v] if v.dtype.kind == "i" else [float(e) for e in v]
                elif st is not None:
                    v = {"bool": bool, "int": int, "float": float}.get(st, lambda a: a)(v)
                    if isinstance(v, np.ndarray) and v.ndim == 0:
                        v = v[()]
                values[name] = v

        g.visititems(visit)
        # a checkpoint without a layout number predates layout 2 (its Masing stacks were
        # stored oldest first): convert the history rows, so old runs resume exactly
        layout = int(f.attrs.get("history_layout", 1))
        if layout > H.LAYOUT:
            raise CheckpointError("checkpoint", str(path),
                                 f"a contact-history layout <= {H.LAYOUT} (this adhesio)",
                                 f"it has layout {layout}: written by a newer adhesio")
        if layout == 1 and isinstance(values.get("contacts/hist"), np.ndarray):
            try:
                upgrade_layout_1(values["contacts/hist"])
            except ValueError as exc:
                raise CheckpointError("checkpoint", str(path), "a readable adhesio checkpoint",
                                      str(exc)) from None
        for k, a in g.attrs.items():
            key = k.replace("|", "/")
            if a.startswith("rng:"):
                values[key] = ("rng", json.loads(a[4:]))
            elif a.startswith("str:"):
                values[key] = a[4:]
    return values, meta


def restore_checkpoint(sim, path, values: tuple[dict, dict] | None = None) -> dict:
    """Load a checkpoint into ``sim`` (built from the same scenario) in place; returns meta.

    Arrays whose shape did not change are overwritten in place (aliases stay valid), others
    are replaced; objects with ``load_state_dict`` receive their part as one dict.  The file
    is read and verified completely before anything in ``sim`` changes (``values``: what
    :func:`read_checkpoint` returned for it, to avoid a second read).
    """
    values, meta = values if values is not None else read_checkpoint(path)
    current = collect_state(sim)
    missing = sorted(k for k in set(current) - set(values) if k.rsplit("/", 1)[-1] not in _OPTIONAL)
    if missing:
        raise ParameterError("checkpoint", str(path), "a checkpoint of this scenario's engine",
                             f"it lacks {missing[0]!r}")
    grouped: dict = {}
    for key, v in values.items():
        parent, name = _resolve(sim, key)
        if hasattr(parent, "load_state_dict") and hasattr(parent, "state_dict"):
            grouped.setdefault(id(parent), (parent, {}))[1][name] = v
            continue
        cur = parent[name] if isinstance(parent, dict) else getattr(parent, name, None)
        if isinstance(v, tuple) and v[0] == "rng":
            cur.bit_generator.state = v[1]
        elif isinstance(v, np.ndarray):
            if isinstance(cur, np.ndarray) and cur.shape == v.shape and cur.dtype == v.dtype \
                    and cur.flags.writeable:
                cur[...] = v
            elif isinstance(parent, dict):
                parent[name] = v.copy()
            elif isinstance(parent, list):
                parent[int(name)] = v.copy()
            else:
                setattr(parent, name, np.ascontiguousarray(v))
        elif cur is not None and type(cur) is type(v) and cur == v:
            continue  # unchanged set-up value: leave the object (it may be read-only) alone
        elif isinstance(parent, dict):
            parent[name] = v
        else:
            setattr(parent, name, v)
    for parent, d in grouped.values():
        parent.load_state_dict(d)
    return meta


def checkpoint_step(path) -> int | None:
    """The step in a checkpoint's name (``checkpoint_<step>.h5``, ``checkpoint_healthy_<step>.h5``)."""
    m = _CKPT_RE.match(Path(path).name)
    return int(m.group(2)) if m else None


def is_pinned(path) -> bool:
    """Whether ``path`` is a pinned healthy checkpoint (kept out of the rotation)."""
    m = _CKPT_RE.match(Path(path).name)
    return bool(m and m.group(1))


def list_checkpoints(folder) -> list[Path]:
    """The checkpoints of ``folder`` (regular and pinned), newest step first; at equal steps
    the pinned copy first."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    found = [(checkpoint_step(p), is_pinned(p), p) for p in folder.iterdir() if _CKPT_RE.match(p.name)]
    return [p for _, _, p in sorted(found, key=lambda t: (-t[0], not t[1]))]


def latest_checkpoint(folder) -> Path | None:
    """The checkpoint with the highest step in ``folder`` (by name; see :func:`find_resumable`
    for the newest *intact* one)."""
    files = list_checkpoints(folder)
    return files[0] if files else None


def pin_checkpoint(path) -> Path:
    """``checkpoint_healthy_<step>.h5`` beside ``path``: a hard link (a copy where links are
    not possible), so the rotation of regular checkpoints never removes it; older pins go."""
    path = Path(path)
    step = checkpoint_step(path)
    pin = path.with_name(f"checkpoint_healthy_{step:012d}.h5")
    if not pin.exists():
        tmp = pin.with_name(pin.name + f".{os.getpid()}.tmp")
        try:
            try:
                os.link(path, tmp)
            except OSError:
                shutil.copy2(path, tmp)
            os.replace(tmp, pin)
        finally:
            if tmp.exists():
                tmp.unlink()
        _fsync_dir(path.parent)
    for p in list_checkpoints(path.parent):
        if is_pinned(p) and p != pin and checkpoint_step(p) < step:
            p.unlink(missing_ok=True)
    return pin


def find_resumable(folder, accept=None) -> tuple[Path | None, tuple[dict, dict] | None, list[str]]:
    """The newest intact checkpoint of ``folder``: (path, (values, meta), notes), where each
    note names a newer checkpoint that was skipped and why.  ``accept(meta)`` may raise to
    refuse a checkpoint outright (e.g. of another scenario); it is asked only for intact ones."""
    notes = []
    for p in list_checkpoints(folder):
        try:
            values = read_checkpoint(p)
        except CheckpointError as exc:
            why = exc.args[0].split("(", 1)[-1].rstrip(")") if "(" in exc.args[0] else exc.valid
            notes.append(f"{p.name} is damaged ({why})")
            continue
        if accept is not None:
            accept(p, values[1])
        return p, values, notes
    return None, None, notes


# ----------------------------------------------------------------------------- output folders
#: marker file of a run folder: what wrote it, for which scenario (JSON)
RUN_MARKER = "adhesio-run.json"


def folder_identity(folder) -> str | None:
    """The identity (scenario digest) recorded in a run folder, or None (no marker)."""
    try:
        return json.loads((Path(folder) / RUN_MARKER).read_text()).get("identity")
    except (OSError, ValueError, AttributeError):
        return None


def check_output_folder(folder, identity: str, resume: bool = False, overwrite: bool = False,
                        key: str = "--out", kind: str = "run",
                        legacy_identity=None) -> str:
    """Decide what may happen to an output folder, touching nothing: "new" (absent or empty),
    "resume" (it holds a run of the same ``identity`` and ``resume``), "overwrite" (it holds an
    adhesio run and ``overwrite``).  Otherwise ParameterError naming the folder: a folder of
    another run without ``overwrite``, of the same run without ``resume`` or ``overwrite``, or a
    folder that holds no adhesio run (never cleared: ``overwrite`` removes run folders only).
    ``legacy_identity(folder)`` may supply the identity of folders written before the marker."""
    folder = Path(folder)
    if resume and overwrite:
        raise ParameterError("--overwrite", True, "not together with --resume")
    if folder.exists() and not folder.is_dir():
        raise ParameterError(key, str(folder), "a folder (this is a file)")
    entries = list(folder.iterdir()) if folder.is_dir() else []
    if not entries:
        if resume:
            raise ParameterError("--resume", str(folder), f"a folder holding a {kind} to continue",
                                 "it is empty or absent")
        return "new"
    have = folder_identity(folder)
    if have is None and legacy_identity is not None:
        have = legacy_identity(folder)
    if have is None:
        raise ParameterError(key, str(folder), f"a new or empty folder, or one holding an adhesio {kind}",
                             "it holds other files; nothing was changed")
    if overwrite:
        return "overwrite"
    if have != identity and resume:
        raise ParameterError("--resume", str(folder), f"a folder holding a {kind} of this set-up",
                             "the scenario file changed since it was started; nothing was changed")
    if have != identity:
        raise ParameterError(key, str(folder), "a new or empty folder, or --overwrite",
                             f"it holds a {kind} of a different set-up; nothing was changed")
    if not resume:
        raise ParameterError(key, str(folder), "a new or empty folder, --resume or --overwrite",
                             f"it holds this {kind} already; nothing was changed")
    return "resume"


def check_results_folder(folder, resume: bool = False, key: str = "--out") -> None:
    """The folder guard of ``adhesio test`` runs (touching nothing): a new or empty folder, or
    ``resume`` into a folder holding results; a file, or a non-empty folder without
    ``resume``, is refused naming it.  Their checkpoints are verified by
    :func:`read_checkpoint` like every other."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ParameterError(key, str(folder), "a folder (this is a file)")
    if folder.is_dir() and any(folder.iterdir()) and not resume:
        raise ParameterError(key, str(folder), "a new or empty folder (or pass --resume)",
                             "it holds files; nothing was changed")


def open_output_folder(folder, decision: str, identity: str, info: dict | None = None) -> list[Path]:
    """Act on :func:`check_output_folder`'s decision (after all other validation): clear the
    folder for "overwrite" (its contents as a whole), create it, remove the temp files of
    killed writes, record the marker.  Returns the temp files removed."""
    folder = Path(folder)
    if decision == "overwrite":
        for p in list(folder.iterdir()):
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            else:
                p.unlink()
    folder.mkdir(parents=True, exist_ok=True)
    removed = remove_stale_temp_files(folder)
    if decision != "resume" or not (folder / RUN_MARKER).exists():
        atomic_write_text(folder / RUN_MARKER, json.dumps({"identity": identity, **(info or {})}, indent=1))
    return removed


def remove_stale_temp_files(folder) -> list[Path]:
    """Remove the temp files that killed atomic writes left in ``folder`` (and one level of
    sub-folders, e.g. vtk/, checkpoints/)."""
    folder = Path(folder)
    removed = []
    for d in [folder, *(p for p in folder.iterdir() if p.is_dir())]:
        for pat in TMP_GLOBS:
            for p in d.glob(pat):
                p.unlink(missing_ok=True)
                removed.append(p)
    return removed


__all__ = ["write_particles_vtk", "write_contacts_vtk", "VTKSeries", "Trajectory",
           "read_trajectory", "save_checkpoint", "read_checkpoint", "restore_checkpoint",
           "verify_checkpoint", "CheckpointError", "list_checkpoints", "find_resumable",
           "pin_checkpoint", "is_pinned", "checkpoint_step", "collect_state", "latest_checkpoint",
           "contact_view", "coordination", "check_output_folder", "open_output_folder",
           "remove_stale_temp_files", "atomic_write_text", "RUN_MARKER", "check_results_folder"]
