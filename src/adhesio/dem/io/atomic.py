"""Whole files written atomically and files that grow in place.

:func:`atomic_write_bytes` / :func:`atomic_write_text` write every whole file of a run: plain
writes to a temp file in the same folder, fsync, read-back check, ``os.replace``; a failure (a
full disk at any byte) is an ``OSError`` naming the file, and the old file stays.  Files that
grow in place (the HDF5 trajectory and contact frames) first reserve the room of the next frame
(:func:`reserve`), so a full disk stops them before HDF5 writes a byte; :func:`new_hdf5` creates
such a file atomically.
"""
from __future__ import annotations

import errno
import io as _pyio
import os
import tempfile
from pathlib import Path


import h5py


#: errno values of a write that failed for want of room (a full disk, a full quota, a file
#: larger than the file system takes): "free space and resume" is the advice
NO_SPACE = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)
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


def _first_line(exc) -> str:
    lines = str(exc).strip().splitlines()
    return lines[0] if lines else type(exc).__name__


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
