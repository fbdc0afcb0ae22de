"""Array views without a reference count, for the engine's compiled passes.

numba increments and decrements the reference count of every array argument of every call
that is not inlined (atomic operations); views made here carry no meminfo, so those become
no-ops.  They do not keep the array alive: use them only inside the call that was given it."""
from __future__ import annotations

import numpy as np
from numba import carray, njit
from numba.core import cgutils, types
from numba.extending import intrinsic


@intrinsic
def _voidptr(typingctx, address):
    """The integer ``address`` as a void pointer (for :func:`_unmanaged`)."""
    def codegen(context, builder, sig, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)
    return types.voidptr(address), codegen


@njit(cache=True, inline="always")
def _unmanaged(a):
    """A flat float64 view of the C-contiguous array ``a`` without a reference count.

    The Tomas kernel is inlined from many small functions, and numba increments and decrements
    the reference count of every array argument at each of them: atomic operations that cost
    ~15 % of the kernel.  A view without a meminfo makes them no-ops.  It does not keep ``a``
    alive: use it only while ``a`` is (here: inside the pass that was given ``a``)."""
    return carray(_voidptr(a.ctypes.data), a.size, np.float64)


@njit(cache=True, inline="always")
def _unmanaged_row(a, k):
    """Row k of the C-contiguous 2D float64 array ``a`` as an unmanaged view (see
    :func:`_unmanaged`): ``a[k]`` would be a managed view, one incref/decref pair per use."""
    return carray(_voidptr(a.ctypes.data + k * a.shape[1] * 8), a.shape[1], np.float64)


@njit(cache=True, inline="always")
def _unmanaged_2d(a):
    """The C-contiguous 2D float64 array ``a`` as an unmanaged view (see :func:`_unmanaged`)."""
    return carray(_voidptr(a.ctypes.data), (a.shape[0], a.shape[1]), np.float64)


__all__ = ["_voidptr", "_unmanaged", "_unmanaged_row", "_unmanaged_2d"]
