"""Contact laws: the model of Tomas (2007) in :mod:`tomas`, the peer laws in :mod:`peers`.

:mod:`tomas` has one module per degree of freedom: :mod:`~tomas.normal` (Eqs. 1-15),
:mod:`~tomas.adhesion` (16-18, 23), :mod:`~tomas.tangential` (19-30), :mod:`~tomas.rolling`
(31-43), :mod:`~tomas.twisting` (44-54); the shared hysteresis memory in :mod:`~tomas.masing`;
the history layout in :mod:`~tomas.history`; the 6-DOF kernel in :mod:`~tomas.kernels`; the
driver in :mod:`~tomas.lab`.  :mod:`peers` holds the physics of the other DEM laws
(:mod:`~peers.hertz_mindlin`, :mod:`~peers.jkr`, :mod:`~peers.luding`).  This package does not
import :mod:`adhesio.dem`.

The modules' former paths (``adhesio.contact.lab``, ``adhesio.contact.hertz_mindlin``, ...)
name the same module objects.
"""
import sys as _sys

from . import peers, tomas
from .peers import hertz_mindlin, jkr, luding
from .tomas import (adhesion, branches, history, kernels, lab, limits, masing, normal, params,
                    rolling, tangential, twisting)

for _m in (adhesion, branches, history, kernels, lab, limits, masing, normal, params, rolling,
           tangential, twisting, hertz_mindlin, jkr, luding):
    _sys.modules.setdefault(f"{__name__}.{_m.__name__.rsplit('.', 1)[1]}", _m)
del _m

__all__ = ["adhesion", "history", "kernels", "masing", "normal", "params", "rolling",
           "tangential", "twisting"]
