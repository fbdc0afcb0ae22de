"""Per-contact history: the layout of one row of the history array.

Every contact owns one row of a float64 array ``hist[n_contacts, NHIST]`` (the DEM engine's
contact list owns the 2D array; the single-contact lab owns a 1-row one).  Each degree of
freedom has its own window of columns; the offsets below are compile-time constants for numba.

**A row of zeros is a fresh contact** (branch APPROACH, nothing stored), so creating a contact is
zero-filling its row and resetting one is zero-filling it again.

Normal window (``N_*``), Eqs. 1-15:

====== ==============================================================================
N_H    centre approach h_K of the last update [m]
N_F    normal force F_N of the last update [N]
N_BR   branch code (APPROACH, ELASTIC, PLASTIC, UNLOAD, RELOAD, DETACHED)
N_HU   largest approach reached, h_K,U (the unloading point U once yielded) [m]
N_FU   force at U on the yield limit, F_N,U (Eq. 7) [N]
N_HA   frozen plastic displacement h_K,A (Eq. 13) [m]
N_HR   last reversal point inside the elastic domain, h [m]  (O9)
N_FR   force at that reversal point [N]
====== ==============================================================================

Hysteretic windows (tangential ``T_``, rolling ``R_``, twisting ``W_``), Eqs. 19-54, all with
the Masing state of :mod:`adhesio.contact.tomas.masing`:

========= ===========================================================================
+MS_S     normalised elastic displacement s = x / x_C along the loading axis
+MS_CHI   mobilisation chi = X / X_C (force or moment over its current limit)
+MS_N     number of stored reversal points (0 ... MASING_DEPTH) times the direction (+-1) of
          the current branch (layout 2; layout 1 stored the bare number)
+MS_AXIS  loading axis, a unit 3-vector in the contact plane (vector DOF only)
+stack    MASING_DEPTH pairs (s_k, chi_k) of reversal points, newest first (layout 1: oldest
          first), so that the common step reads fixed columns
========= ===========================================================================
"""
from __future__ import annotations

import numpy as np

# ---- version of this layout (checkpoints record it; masing.upgrade_layout_1 converts 1 -> 2)
LAYOUT = 2

# ---- normal branch codes
APPROACH = 0
ELASTIC = 1
PLASTIC = 2
UNLOAD = 3
RELOAD = 4
DETACHED = 5
BRANCH_NAMES = ("approach", "elastic", "plastic", "unload", "reload", "detached")

# ---- normal window
N_H = 0
N_F = 1
N_BR = 2
N_HU = 3
N_FU = 4
N_HA = 5
N_HR = 6
N_FR = 7
NORMAL_SIZE = 8

# ---- Masing window layout (relative to the window's start)
MASING_DEPTH = 4          # reversal points remembered per DOF
MS_S = 0
MS_CHI = 1
MS_N = 2
MS_AXIS = 3               # 3 columns, vector DOF only
VECTOR_STACK = 6          # stack start in a vector window
SCALAR_STACK = 3          # stack start in a scalar window
VECTOR_SIZE = VECTOR_STACK + 2 * MASING_DEPTH
SCALAR_SIZE = SCALAR_STACK + 2 * MASING_DEPTH

# ---- window offsets in a row
NORMAL = 0
TANGENTIAL = NORMAL + NORMAL_SIZE
ROLLING = TANGENTIAL + VECTOR_SIZE
TWISTING = ROLLING + VECTOR_SIZE
NHIST = TWISTING + SCALAR_SIZE

# ---- masing slip-state codes (reported by the lab per DOF)
STICK_VIRGIN = 0   # on the virgin curve (first loading), |s| < 1
SLIDING = 1        # at the limit |X| = X_C
HYSTERESIS = 2     # on an unloading/reloading branch from a stored reversal point
SLIP_NAMES = ("virgin", "sliding", "hysteresis")


def new_history(n: int = 1) -> np.ndarray:
    """History rows for ``n`` fresh contacts (all zeros)."""
    return np.zeros((n, NHIST))


__all__ = [n for n in dir() if n.isupper()] + ["new_history"]
