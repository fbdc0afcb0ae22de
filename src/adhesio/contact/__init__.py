"""Contact laws of Tomas (2007), their per-contact history and the single-contact lab.

One module per degree of freedom: :mod:`normal` (Eqs. 1-15), :mod:`adhesion` (16-18, 23),
:mod:`tangential` (19-30), :mod:`rolling` (31-43), :mod:`twisting` (44-54); the shared
hysteresis memory in :mod:`masing`; the history layout in :mod:`history`; the 6-DOF kernel in
:mod:`kernels`; the driver in :mod:`lab`.  This package does not import :mod:`adhesio.dem`.
"""
from . import adhesion, history, kernels, masing, normal, params, rolling, tangential, twisting

__all__ = ["adhesion", "history", "kernels", "masing", "normal", "params", "rolling",
           "tangential", "twisting"]
