"""Files of a DEM run: VTK for ParaView, HDF5 trajectories, HDF5 checkpoints.

* :func:`write_particles_vtk` -- one ``.vtu`` of points with radius, velocity, angular velocity,
  force, torque, coordination and material (ParaView: *Glyph* filter, sphere, scale by radius).
* :func:`write_contacts_vtk` -- the contact network as two-point polylines (centre to centre)
  with normal force, branch code and overlap per line.
* :class:`Trajectory` -- an HDF5 file that grows by one frame per call (positions, velocities).
* :func:`save_checkpoint` / :func:`restore_checkpoint` -- everything that determines the next
  step, built in memory and written atomically (:func:`atomic_write_bytes`), so a crash or a
  full disk mid-write leaves the previous checkpoint intact; every dataset carries a CRC-32 of
  its bytes and the attributes one of theirs, verified on every read (:func:`verify_checkpoint`).
* :func:`atomic_write_bytes` / :func:`atomic_write_text` -- every whole file a run writes: plain
  writes to a temp file in the same folder, fsync, read-back check, ``os.replace``; a failure
  (a full disk at any byte) is an ``OSError`` naming the file, and the old file stays.
  Files that grow in place (the HDF5 trajectory and contact frames) first reserve the room
  of the next frame (:func:`reserve`), so a full disk stops them before HDF5 writes a byte.
* :func:`list_checkpoints`, :func:`find_resumable` -- the checkpoints of a folder newest first,
  and the newest intact one (a damaged newest file falls back to the one before, saying so).
* :func:`check_output_folder` / :func:`open_output_folder` -- the output-folder guard of runs:
  refuse a folder holding another run (or anything else) before any file is touched, then
  clear it (``overwrite``) or remove the temp files of killed writes.

What a checkpoint holds is declared by the engine's components (:mod:`adhesio.dem.sim.schema`):
each of the particle state, the contact list, the periodic frame, the walls, the energy
ledger, the simulation's own counters and the contact model names its group, a schema version
and its fields.  A file has one group per component (``/state``, ``/contacts``, ``/frame``,
``/walls``, ``/ledger``, ``/engine``, ``/model``) with the version in its attributes, and the
contact list's group records the history ``layout`` of every contact law.  Restoring reads
and verifies the whole file, migrates older component versions and law layouts, compares
the set-up fields (a checkpoint of another model or wall set is refused, naming the field),
and only then copies the values into a freshly built simulation of the same scenario *in
place*, so arrays the engine aliases stay aliased and the continued run is bitwise the
uninterrupted one.  Files of the earlier format (``adhesio-checkpoint-1``: one flat group
found by walking the simulation's attributes) are converted on reading.
"""
from __future__ import annotations

import errno
import io as _pyio
import json
import os
import re
import shutil
import tempfile
import threading
import zlib
from pathlib import Path

import h5py
import numpy as np

from ..contact.tomas import history as H
from ..errors import ParameterError

CHECKPOINT_FORMAT = "adhesio-checkpoint-2"
#: the earlier format: one flat group of attribute paths (read, converted)
CHECKPOINT_FORMAT_1 = "adhesio-checkpoint-1"
TRAJECTORY_FORMAT = "adhesio-trajectory-1"

_SCALARS = (bool, int, float, str, np.bool_, np.integer, np.floating)

# format 1 (a flat walk of the simulation's attributes): where each of its paths went.  Paths
# not listed under a component were derived from the model (_cut, _cutmax, _ptab, _geo) or
# duplicated other arrays (box_length, walls/k/*: views): dropped.  Format-1 files older than
# some fields lack them (the servo's spec, the contact list's fo and bstart, the periodic
# frame, the contact-point split): the freshly built simulation's values are kept.
_FORMAT_1 = {"_pbc": "frame/pbc", "_box_servo": "frame/box_servo", "box_lo": "frame/box_lo",
             "box_hi": "frame/box_hi", "_wp": "walls/wp", "_wn": "walls/wn", "_wv": "walls/wv",
             "_wf": "walls/wf", "_wmat": "walls/wmat", "_wdisp": "walls/wdisp",
             "_servo": "walls/servo", "_servo_spec": "walls/servo_spec", "tally": "ledger/tally",
             "_e0": "ledger/e0", "_x0": "neighbours/x0", "dt": "engine/dt",
             "gravity": "engine/gravity", "skin": "neighbours/skin",
             "sort_every": "neighbours/sort_every",
             "energy_every": "engine/energy_every", "threads": "engine/threads",
             "rebuilds": "neighbours/rebuilds", "sorts": "neighbours/sorts", "_resume": "engine/_resume",
             "_ready": "engine/_ready", "wall_time": "engine/wall_time"}
_FORMAT_1_PREFIX = {"state/": "state/", "contacts/": "contacts/", "model/": "model/"}

#: checkpoint files of a run folder: regular ones (rotated), pinned healthy ones (kept)
_CKPT_RE = re.compile(r"^checkpoint_(healthy_)?(\d+)\.h5$")
#: temp files of atomic writes (a killed write leaves one behind)
TMP_GLOBS = ("checkpoint_*.h5.*.tmp", "failure_*.h5.*.tmp", "*.pvd.*.tmp", "energy.csv.*.tmp",
             "*.vtu.*.tmp", "*.h5.*.tmp", "*.csv.*.tmp", "*.json.*.tmp", "*.toml.*.tmp",
             "*.png.*.tmp")

#: errno values of a write that failed for want of room (a full disk, a full quota, a file
#: larger than the file system takes): "free space and resume" is the advice
NO_SPACE = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)


def _crc(a) -> int:
    """CRC-32 of an array's bytes (C order)."""
    a = np.ascontiguousarray(a)
    return zlib.crc32(a.view(np.uint8).reshape(-1) if a.size else b"")


def _attrs_crc(f) -> int:
    """CRC-32 of a checkpoint's attributes: the file's meta, format, layout and every group's
    attributes (versions, layouts, strings), in name order."""
    items = [("meta", str(f.attrs.get("meta", ""))), ("format", str(f.attrs.get("format", ""))),
             ("history_layout", str(f.attrs.get("history_layout", "")))]
    for name in sorted(f.keys()):
        g = f[name]
        if isinstance(g, h5py.Group):
            items += sorted((f"{name}/{k}", str(v)) for k, v in g.attrs.items()
                            if k != "crc32")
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
    return _vtk_atomic(pointsToVTK, str(path), x, y, z, data=data)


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
    return _vtk_atomic(polyLinesToVTK, str(path), x, y, z,
                       pointsPerLine=np.full(m, 2, dtype=np.int64), cellData=cell)


class _Captured(_pyio.BytesIO):
    """A file pyevtk writes into memory; its bytes survive ``close``."""

    def close(self):
        if not self.closed:
            self.data = self.getvalue()
        super().close()


_VTK = threading.local()


def _vtk_open(file, mode="r", *args, **kw):
    """``open`` as pyevtk's XML writer sees it: files opened for writing inside
    :func:`_vtk_atomic` (this thread) go to memory."""
    files = getattr(_VTK, "files", None)
    if files is not None and "w" in mode:
        f = _Captured()
        files[str(file)] = f
        return f
    return open(file, mode, *args, **kw)


def _vtk_atomic(writer, path: str, *args, **kw) -> str:
    """Run a pyevtk ``writer`` into memory, then write its file with :func:`atomic_write_bytes`
    (a full disk leaves no half ``.vtu``: an OSError naming it)."""
    import pyevtk.xml

    pyevtk.xml.open = _vtk_open          # (pyevtk opens its files through this name only)
    _VTK.files = files = {}
    try:
        name = writer(path, *args, **kw)
    finally:
        _VTK.files = None
    f = files[str(name)]
    atomic_write_bytes(name, f.data if f.closed else f.getvalue())
    return name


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


def named_error(exc: OSError, path) -> OSError:
    """``exc`` as an OSError naming ``path`` (the file the user knows, not a temp file)."""
    return OSError(exc.errno, exc.strerror or str(exc), str(path))


def write_all(fd: int, data, path=None) -> None:
    """Write every byte of ``data`` to the file descriptor ``fd`` (plain ``os.write``, no
    buffer left to fail at close); an OSError (a full disk) names ``path``."""
    view = memoryview(data).cast("B")
    try:
        while len(view):
            view = view[os.write(fd, view):]
    except OSError as exc:
        raise named_error(exc, path) if path is not None else exc from None


def atomic_write_bytes(path, data) -> Path:
    """Write ``data`` to ``path``: plain writes to a temp file in the same folder
    (``<name>.<random>.tmp``), fsync, a read-back check of every byte, ``os.replace``, fsync
    of the folder.  A killed write leaves the old file (and a ``.tmp`` that the next run
    removes); a failed one (a full disk at any byte, a read-back that differs) removes its temp
    file and raises an OSError naming ``path``: the old file is never touched."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    data = memoryview(data).cast("B")
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=folder)
        try:
            write_all(fd, data)
            os.fsync(fd)
            step = 1 << 24
            for off in range(0, len(data), step):
                if os.pread(fd, min(step, len(data) - off), off) != data[off:off + step]:
                    raise OSError(errno.EIO, "the bytes read back differ from those written")
            if os.fstat(fd).st_size != len(data):
                raise OSError(errno.EIO, "the file read back has another size")
        finally:
            os.close(fd)
        os.replace(tmp, path)
        tmp = None
        _fsync_dir(folder)
    except OSError as exc:
        raise named_error(exc, path) from None
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
    return path


def atomic_write_text(path, text: str) -> Path:
    """:func:`atomic_write_bytes` of ``text`` (UTF-8)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


_FALLOCATE = []


def _fallocate():
    """libc's ``fallocate`` (Linux), or None."""
    if not _FALLOCATE:
        fn = None
        try:
            import ctypes

            fn = ctypes.CDLL(None, use_errno=True).fallocate
            fn.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_longlong, ctypes.c_longlong]
            fn.restype = ctypes.c_int
        except (OSError, AttributeError):
            fn = None
        _FALLOCATE.append(fn)
    return _FALLOCATE[0]


def reserve(path, nbytes: int) -> None:
    """Allocate ``nbytes`` of disk blocks past the end of ``path`` without changing its size
    (Linux ``fallocate`` with ``FALLOC_FL_KEEP_SIZE``), so that the next writes of up to
    ``nbytes`` past its end cannot meet a full disk.  The files that grow in place (HDF5
    frames) call it before each frame: a full disk is then an OSError naming ``path`` before
    HDF5 writes a byte.  Where the file system cannot allocate ahead (not Linux, or a
    copy-on-write file system, which does not promise it) this is no guarantee."""
    import ctypes

    fn = _fallocate()
    if fn is None:
        return
    try:
        fd = os.open(path, os.O_WRONLY)
    except OSError as exc:
        raise named_error(exc, path) from None
    try:
        if fn(fd, 1, os.fstat(fd).st_size, int(nbytes)) != 0:     # 1: FALLOC_FL_KEEP_SIZE
            e = ctypes.get_errno()
            if e not in (errno.EOPNOTSUPP, errno.ENOSYS, errno.EINVAL):
                raise named_error(OSError(e, os.strerror(e)), path)
    finally:
        os.close(fd)


def new_hdf5(path, build=None) -> Path:
    """Create the HDF5 file ``path`` atomically: built in memory (``build(f)`` adds its
    groups and datasets), then :func:`atomic_write_bytes`."""
    buf = _pyio.BytesIO()
    with h5py.File(buf, "w") as f:
        if build is not None:
            build(f)
    return atomic_write_bytes(path, buf.getbuffer())


# ----------------------------------------------------------------------------- trajectories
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


def _first_line(exc) -> str:
    lines = str(exc).strip().splitlines()
    return lines[0] if lines else type(exc).__name__


# ----------------------------------------------------------------------------- components
def _component_values(schema, obj) -> dict:
    """The fields of one component (its ``state_dict`` when it has one)."""
    if hasattr(obj, "state_dict") and callable(obj.state_dict):
        return dict(obj.state_dict())
    return {f: getattr(obj, f) for f in schema.fields()}


def collect_state(sim) -> dict:
    """Every value a checkpoint of ``sim`` holds, keyed ``component/field``."""
    out: dict = {}
    for schema, obj in sim.checkpoint_components():
        for k, v in _component_values(schema, obj).items():
            out[f"{schema.name}/{k}"] = v
    return out


def _law_layouts(sim) -> dict:
    return {law.name: int(law.layout) for law in sim.model.laws()}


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


def _write_value(g, key, v):
    if v is None:
        g.attrs[key] = "none:"
    elif isinstance(v, np.random.Generator):
        g.attrs[key] = "rng:" + json.dumps(v.bit_generator.state)
    elif isinstance(v, str):
        g.attrs[key] = "str:" + v
    elif isinstance(v, tuple) and all(isinstance(e, (bool, np.bool_)) for e in v):
        g.attrs[key] = "bools:" + json.dumps([bool(e) for e in v])
    elif isinstance(v, dict):
        sub = g.create_group(key)
        for k, item in v.items():
            _write_value(sub, k, item)
    elif isinstance(v, list):
        ints = bool(v) and all(isinstance(e, (int, np.integer)) and not isinstance(e, bool) for e in v)
        a = np.asarray(v, dtype=np.int64 if ints else float)
        ds = g.create_dataset(key, data=a)
        ds.attrs["as_list"] = True
        ds.attrs["crc32"] = _crc(a)
    elif isinstance(v, np.ndarray):
        ds = g.create_dataset(key, data=v)
        ds.attrs["crc32"] = _crc(np.asarray(v, dtype=ds.dtype))
    elif isinstance(v, _SCALARS):
        ds = g.create_dataset(key, data=v)
        ds.attrs["scalar_type"] = type(v).__name__ if isinstance(v, (bool, int, float)) else \
            {"b": "bool", "i": "int", "u": "int", "f": "float"}[np.asarray(v).dtype.kind]
        ds.attrs["crc32"] = _crc(np.asarray(v, dtype=ds.dtype))
    else:
        raise TypeError(f"checkpoint: {key!r} of type {type(v).__name__} is not storable")


def save_checkpoint(path, sim, meta: dict | None = None) -> Path:
    """Write a checkpoint of ``sim`` atomically (built in memory, then
    :func:`atomic_write_bytes`: a failed write, a full disk included, is an OSError naming
    ``path`` and leaves every other file as it was); ``meta`` (JSON-able) is stored alongside
    (the runner keeps its stage position and the scenario text there)."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise named_error(exc, folder) from None
    parts = [(schema, _component_values(schema, obj)) for schema, obj in sim.checkpoint_components()]
    # the whole file is built in memory (HDF5 never meets the disk: a full disk inside the
    # library once crashed the process), then written as plain bytes
    buf = _pyio.BytesIO()
    with h5py.File(buf, "w") as f:
        f.attrs["format"] = CHECKPOINT_FORMAT
        f.attrs["meta"] = json.dumps(meta or {})
        for schema, fields in parts:
            g = f.create_group(schema.name)
            g.attrs["schema_version"] = int(schema.version)
            for k, v in fields.items():
                _write_value(g, k, v)
        f["contacts"].attrs["law_layouts"] = json.dumps(_law_layouts(sim))
        f.attrs["attrs_crc32"] = _attrs_crc(f)
    return atomic_write_bytes(path, buf.getbuffer())


class CheckpointError(ParameterError):
    """A checkpoint file that cannot be used: unreadable, of another format, or damaged (a
    dataset or the attributes fail their checksum)."""


def read_checkpoint(path) -> tuple[dict, dict]:
    """(values keyed ``component/field``, meta) of a checkpoint file, every checksum verified
    (files written before checksums existed are read without); CheckpointError naming the
    file and the damaged part otherwise.  ``values["_versions"]`` holds each component's
    schema version, ``values["_layouts"]`` each law's history layout."""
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


def _read_group(g, path, checked, values, prefix=""):
    """Datasets and string/None attributes of group ``g`` into ``values`` (sub-groups as dicts)."""
    for name, obj in g.items():
        key = prefix + name
        if isinstance(obj, h5py.Group):
            sub: dict = {}
            _read_group(obj, path, checked, sub)
            values[key] = sub
            continue
        v = obj[()]
        crc = obj.attrs.get("crc32")
        if checked and (crc is None or int(crc) != _crc(np.asarray(v))):
            raise CheckpointError("checkpoint", str(path), "an intact adhesio checkpoint",
                                  f"dataset '{g.name.strip('/')}/{name}' fails its checksum: damaged")
        st = obj.attrs.get("scalar_type")
        if obj.attrs.get("as_list"):
            v = [int(e) for e in v] if v.dtype.kind == "i" else [float(e) for e in v]
        elif st is not None:
            v = {"bool": bool, "int": int, "float": float}.get(st, lambda a: a)(v)
            if isinstance(v, np.ndarray) and v.ndim == 0:
                v = v[()]
        values[key] = v
    for k, a in g.attrs.items():
        if not isinstance(a, str):
            continue
        key = prefix + k.replace("|", "/")
        if a.startswith("str:"):
            values[key] = a[4:]
        elif a.startswith("rng:"):
            values[key] = ("rng", json.loads(a[4:]))
        elif a == "none:":
            values[key] = None
        elif a.startswith("bools:"):
            values[key] = tuple(json.loads(a[6:]))


def _read_checkpoint(path: Path) -> tuple[dict, dict]:
    try:
        f = h5py.File(path, "r")
    except (FileNotFoundError, OSError) as exc:
        raise CheckpointError("checkpoint", str(path), "a readable adhesio checkpoint (HDF5)",
                              _first_line(exc)) from None
    with f:
        fmt = f.attrs.get("format")
        if fmt not in (CHECKPOINT_FORMAT, CHECKPOINT_FORMAT_1):
            raise CheckpointError("checkpoint", str(path), f"a file of format {CHECKPOINT_FORMAT}")
        checked = "attrs_crc32" in f.attrs
        if checked and int(f.attrs["attrs_crc32"]) != _attrs_crc(f):
            raise CheckpointError("checkpoint", str(path), "an intact adhesio checkpoint",
                                  "its attributes (meta, versions, layouts) fail their checksum: damaged")
        meta = json.loads(f.attrs["meta"])
        if fmt == CHECKPOINT_FORMAT_1:
            return _read_format_1(f, path, checked), meta
        values: dict = {"_format": 2, "_versions": {}}
        for name, g in f.items():
            if not isinstance(g, h5py.Group):
                continue
            values["_versions"][name] = int(g.attrs.get("schema_version", 1))
            fields: dict = {}
            _read_group(g, path, checked, fields)
            fields.pop("law_layouts", None)
            for k, v in fields.items():
                values[f"{name}/{k}"] = v
        try:
            values["_layouts"] = {str(k): int(v) for k, v in
                                  json.loads(f["contacts"].attrs["law_layouts"]).items()}
        except (KeyError, ValueError, TypeError, AttributeError):
            raise CheckpointError("checkpoint", str(path), "a readable adhesio checkpoint",
                                  "its contact list records no law layouts") from None
    return values, meta


def _read_format_1(f, path, checked) -> dict:
    """A format-1 file (one flat group of attribute paths) as component values."""
    flat: dict = {}
    _read_group(f["state"], path, checked, flat)
    g = f["state"]

    def nested(prefix, d):   # the flat reader returns sub-groups as dicts: flatten them back
        for k, v in d.items():
            if isinstance(v, dict):
                nested(f"{prefix}{k}/", v)
            else:
                out[f"{prefix}{k}"] = v

    out: dict = {}
    nested("", flat)
    values: dict = {"_format": 1, "_versions": {}, "_absent_ok": True}
    energy: dict = {}
    names = {}
    for key, v in out.items():
        if key in _FORMAT_1:
            values[_FORMAT_1[key]] = v
        elif key.startswith("energy/"):
            energy[key[len("energy/"):]] = v
        elif key.startswith("walls/") and key.endswith("/name"):
            names[int(key.split("/")[1])] = v
        else:
            for pre, new in _FORMAT_1_PREFIX.items():
                if key.startswith(pre):
                    values[new + key[len(pre):]] = v
    if energy:
        values["ledger/energy"] = energy
    if names:
        values["walls/names"] = ",".join(names[k] for k in sorted(names))
    _ = g
    # format 1 recorded one history layout number: it versioned the Tomas rows, the only law
    # with more than one layout; a law's layout in such a file is min(that, its current one)
    values["_layouts_format_1"] = int(f.attrs.get("history_layout", 1))
    return values


def _same(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.shape == b.shape and bool(np.array_equal(a, b))
    return a == b


def _row_laws(sim, values, n) -> np.ndarray:
    """Registry law id of each of the first n rows of the checkpoint's contact list."""
    mat = np.asarray(values.get("state/material", sim.state.material))
    wmat = np.asarray(values.get("walls/wmat", sim.walls.wmat))
    i = np.asarray(values["contacts/i"][:n]).astype(np.int64)
    j = np.asarray(values["contacts/j"][:n]).astype(np.int64)
    mj = np.where(j >= 0, mat[np.maximum(j, 0)], wmat[np.maximum(-1 - j, 0)] if len(wmat) else 0)
    return sim.model.model_id[mat[i], mj]


def _migrate_history(sim, values, path) -> None:
    """Rows of laws whose history layout in the file is older than the law's: through the
    law's ``migrate`` (in the values, before anything in ``sim`` changes)."""
    hist = values.get("contacts/hist")
    if not isinstance(hist, np.ndarray) or hist.ndim != 2 or not len(hist):
        return
    n = int(values.get("contacts/n_active", len(hist)))
    old1 = values.get("_layouts_format_1")
    layouts = values.get("_layouts", {})
    ids = None
    for law in sim.model.laws():
        have = min(old1, law.layout) if old1 is not None else layouts.get(law.name, law.layout)
        if have > law.layout:
            raise CheckpointError("checkpoint", str(path),
                                  f"a {law.name} history layout <= {law.layout} (this adhesio)",
                                  f"it has layout {have}: written by a newer adhesio")
        if have == law.layout:
            continue
        if ids is None:
            ids = _row_laws(sim, values, n)
        rows = np.flatnonzero(ids == law.id)
        w = law.nhist()
        block = np.ascontiguousarray(hist[rows, :w])
        try:
            block = law.migrate(block, have)
        except ValueError as exc:
            raise CheckpointError("checkpoint", str(path), "a readable adhesio checkpoint",
                                  f"{law.name} history: {exc}") from None
        hist[rows, :w] = block


def restore_checkpoint(sim, path, values: tuple[dict, dict] | None = None) -> dict:
    """Load a checkpoint into ``sim`` (built from the same scenario) in place; returns meta.

    The file is read and verified completely, its component versions and law layouts
    migrated and its set-up fields compared with ``sim``'s before anything in ``sim``
    changes (``values``: what :func:`read_checkpoint` returned for it, to avoid a second
    read).  Arrays whose shape did not change are overwritten in place (aliases stay valid),
    others are replaced; a component with ``load_state_dict`` receives its part as one dict.
    """
    values, meta = values if values is not None else read_checkpoint(path)
    values = dict(values)
    if isinstance(values.get("contacts/hist"), np.ndarray):
        values["contacts/hist"] = values["contacts/hist"].copy()   # (migrated in the copy)
    absent_ok = bool(values.get("_absent_ok"))
    versions = values.get("_versions", {})
    plan = []
    for schema, obj in sim.checkpoint_components():
        ver = versions.get(schema.name, schema.version)
        if ver > schema.version:
            raise CheckpointError("checkpoint", str(path),
                                  f"a {schema.name} schema version <= {schema.version} (this adhesio)",
                                  f"it has version {ver}: written by a newer adhesio")
        pre = schema.name + "/"
        fields = {k[len(pre):]: v for k, v in values.items() if k.startswith(pre)}
        if ver < schema.version:
            migrate = getattr(type(obj), "migrate_checkpoint", None)
            if migrate is None:
                raise CheckpointError("checkpoint", str(path),
                                      f"a {schema.name} schema version {schema.version}",
                                      f"it has version {ver} and {schema.name} has no migration")
            fields = migrate(fields, ver)
        if not fields and not absent_ok:
            raise ParameterError("checkpoint", str(path), "a checkpoint of this scenario's engine",
                                 f"it lacks the component {schema.name!r}")
        for f in schema.setup:
            if f not in fields:
                if absent_ok:
                    continue
                raise ParameterError("checkpoint", str(path), "a checkpoint of this scenario's engine",
                                     f"it lacks {schema.name}/{f}")
            if not _same(fields[f], getattr(obj, f)):
                raise CheckpointError("checkpoint", str(path), "a checkpoint of this scenario's set-up",
                                      f"its {schema.name}.{f} differs from this simulation's")
        if not hasattr(obj, "load_state_dict"):
            missing = [f for f in schema.state if f not in fields]
            if missing and not absent_ok:
                raise ParameterError("checkpoint", str(path), "a checkpoint of this scenario's engine",
                                     f"it lacks {schema.name}/{missing[0]}")
        plan.append((schema, obj, fields))
    _migrate_history(sim, values, path)   # (in place: the contacts' fields hold that array)
    for schema, obj, fields in plan:
        if hasattr(obj, "load_state_dict"):
            if fields:
                obj.load_state_dict(fields)
            continue
        for f in schema.state:
            if f in fields:
                _assign(obj, f, fields[f])
    return meta


def _assign(obj, name, v) -> None:
    """Set ``obj.name`` to ``v``: arrays of the same shape and dtype in place, a dict's
    entries replaced in the same dict, other values set."""
    cur = getattr(obj, name, None)
    if isinstance(v, tuple) and len(v) == 2 and v[0] == "rng" and isinstance(cur, np.random.Generator):
        cur.bit_generator.state = v[1]
    elif isinstance(v, np.ndarray):
        if isinstance(cur, np.ndarray) and cur.shape == v.shape and cur.dtype == v.dtype \
                and cur.flags.writeable:
            cur[...] = v
        else:
            setattr(obj, name, np.ascontiguousarray(v))
    elif isinstance(cur, dict) and isinstance(v, dict):
        for k in list(cur):
            if k in v:
                cur[k] = list(v[k]) if isinstance(cur[k], list) else v[k]
    else:
        setattr(obj, name, v)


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
                atomic_write_bytes(pin, path.read_bytes())
            else:
                os.replace(tmp, pin)
        except OSError as exc:
            raise named_error(exc, pin) from None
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
