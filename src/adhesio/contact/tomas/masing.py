"""The hysteresis mechanism shared by the tangential, rolling and twisting laws (docs/equations.md, "One hysteresis rule").

All three degrees of freedom have one structure: a virgin curve X = X_C f(x/x_C) up to the limit
X_C (sliding, rolling or spinning beyond), and Masing branches after a reversal at (x_r, X_r):
X = X_r + 2 d X_C f(d (x - x_r) / (2 x_C)) with d = +-1 the new direction (Eqs. 29/30, 39/40,
42/43, 53/54).  The DOF modules own the shape functions f; this module owns the memory.

State, normalised by the *current* limits (decision O4, docs/decisions.md): s = x/x_C and
chi = X/X_C, plus a stack of reversal points (s_k, chi_k), newest first, and the direction of
the current branch (stored as the sign of the depth: history layout 2, :data:`history.LAYOUT`;
:func:`upgrade_layout_1` converts older rows).  When F_N changes the limits, the
normalised state is kept, so X = X_C(F_N) chi follows the limit at constant mobilisation: |X|
never exceeds a shrunken limit and the force stays continuous.  A displacement increment dx
advances s by dx / x_C(current), which gives the paper's tangent stiffness at any load.

Memory rules (decision O5, extended Masing rules):

1. virgin loading from s = 0 along +-f(|s|); |s| = 1 is the limit: s is clamped (the stored
   displacement is the elastic one, it does not accumulate while sliding);
2. a reversal pushes the current point and starts a Masing branch from it;
3. a branch that reaches the previous reversal point closes that inner loop: both points are
   dropped and the enclosing branch continues (it passes through that point: continuous);
   the first branch closes on the mirrored virgin curve at (-s_1, -chi_1) and virgin loading
   continues, so an unloading from the limit reaches -X_C at x_U - 2 x_C (Masing's rule, docs/equations.md);
4. with ``MASING_DEPTH`` points stored, a further reversal is not recorded: the path retraces
   the current branch and, past its start, continues on the enclosing one (continuous; that
   innermost loop is elastic).

Vector DOF (tangential, rolling; decision O6): the scalar law acts along a loading axis e in
the contact plane, stored in the history.  The increment's component along e drives the law;
the perpendicular component rotates e (and with it force and memory) without changing the
mobilisation.  The limit is therefore an isotropic disc |X| <= X_C and 1D paths are exactly the
paper's.  The axis is projected onto the current contact plane every step (objectivity).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import history as H
from . import rolling, tangential, twisting

TANGENTIAL_LAW = 0
ROLLING_LAW = 1
TWISTING_LAW = 2

_DEPTH = H.MASING_DEPTH
_INF = math.inf


@njit(cache=True, error_model="numpy", inline="always")
def shape(law, s):
    """Virgin curve f(s) of the law (0 tangential Eq. 28, 1 rolling Eq. 38, 2 twisting Eq. 49).

    Parameters
    ----------
    law : int
        Hysteresis law: 0 tangential (Eq. 28), 1 rolling (Eq. 38), 2 twisting (Eq. 49).
    s : float
        Normalised displacement x/x_C, from 0 to 1 [-].
    """
    if law == TANGENTIAL_LAW:
        return tangential.virgin_curve(s)
    if law == ROLLING_LAW:
        return rolling.virgin_curve(s)
    return twisting.virgin_curve(s)


@njit(cache=True, error_model="numpy")
def shape_inverse(law, y):
    """Inverse of :func:`shape`.

    Parameters
    ----------
    law : int
        Hysteresis law: 0 tangential (Eq. 28), 1 rolling (Eq. 38), 2 twisting (Eq. 49).
    y : float
        Normalised force or moment X/X_C, from 0 to 1 [-].
    """
    if law == TANGENTIAL_LAW:
        return tangential.virgin_curve_inverse(y)
    if law == ROLLING_LAW:
        return rolling.virgin_curve_inverse(y)
    return twisting.virgin_curve_inverse(y)


@njit(cache=True, error_model="numpy")
def shape_integral(law, s):
    """Integral of f from 0 to s.

    Parameters
    ----------
    law : int
        Hysteresis law: 0 tangential (Eq. 28), 1 rolling (Eq. 38), 2 twisting (Eq. 49).
    s : float
        Normalised displacement x/x_C, from 0 to 1 [-].
    """
    if law == TANGENTIAL_LAW:
        return tangential.virgin_curve_integral(s)
    if law == ROLLING_LAW:
        return rolling.virgin_curve_integral(s)
    return twisting.virgin_curve_integral(s)


@njit(cache=True, error_model="numpy")
def symmetric_loop_energy(law, X_C, x_C, x_U):
    """Closed form of the energy dissipated by one symmetric cycle +-x_U at fixed limits [J].

    W = 4 X_C x_C [2 F(x_U/x_C) - (x_U/x_C) f(x_U/x_C)], with F the integral of f (Masing loop
    between Eqs. 29 and 30, 39 and 40, 53 and 54); for x_U >= x_C add the sliding work
    4 X_C (x_U - x_C).

    Parameters
    ----------
    law : int
        Hysteresis law: 0 tangential (Eq. 28), 1 rolling (Eq. 38), 2 twisting (Eq. 49).
    X_C : float
        Limit of the law's force [N] or moment [N m].
    x_C : float
        Limit displacement [m] or angle [rad] of the law.
    x_U : float
        Amplitude of the symmetric cycle, in the unit of x_C.
    """
    sig = min(x_U / x_C, 1.0)
    w = 4.0 * X_C * x_C * (2.0 * shape_integral(law, sig) - sig * shape(law, sig))
    if x_U > x_C:
        w += 4.0 * X_C * (x_U - x_C)
    return w


@njit(cache=True, error_model="numpy", inline="always")
def masing_step(law, hist, base, stack, ds):
    """Advance a scalar hysteretic state by the normalised increment ``ds``; return chi.

    ``hist[base + MS_S / MS_CHI]`` hold s and chi, ``hist[base + MS_N]`` the number of stored
    reversal points times the direction (+-1) of the current branch; the stack of (s_k, chi_k)
    pairs starts at ``hist[stack]``, newest first, so that the common step reads fixed
    offsets (the newest point and the one before it), not offsets that depend on the depth."""
    s_old = hist[base + H.MS_S]
    chi_old = hist[base + H.MS_CHI]
    if ds == 0.0:
        return chi_old
    nd = hist[base + H.MS_N]
    n = int(abs(nd))
    s = s_old + ds
    # the current direction: that of the newest branch, or on the virgin curve the sign of s
    cur = nd if n > 0 else s_old
    d_new = 1.0 if nd > 0.0 else -1.0
    if ds * cur < 0.0 and n < _DEPTH:
        # a reversal (rule 2): push the current point; the new branch heads the other way
        for k in range(_DEPTH - 1, 0, -1):
            hist[stack + 2 * k] = hist[stack + 2 * (k - 1)]
            hist[stack + 2 * k + 1] = hist[stack + 2 * (k - 1) + 1]
        hist[stack] = s_old
        hist[stack + 1] = chi_old
        n += 1
        d_new = 1.0 if ds > 0.0 else -1.0
    flips = 0
    while True:
        # (the direction flips with every single pop; a counter, because numba's parfor
        # analysis rejects a variable defined from itself, d = -d, inside the engine's loop)
        d = d_new if (flips & 1) == 0 else -d_new
        if n == 0:
            a = min(abs(s), 1.0)
            chi = math.copysign(shape(law, a), s)
            s = math.copysign(a, s)
            break
        s_k = hist[stack]
        chi_k = hist[stack + 1]
        span = d * (s - s_k)
        if span < 0.0:
            # retracing past the start of this branch (rule 4): continue on the enclosing one
            for q in range(_DEPTH - 1):
                hist[stack + 2 * q] = hist[stack + 2 * q + 2]
                hist[stack + 2 * q + 1] = hist[stack + 2 * q + 3]
            n -= 1
            flips += 1
            continue
        # the branch closes at the previous reversal point, or (first branch) at the mirrored
        # virgin point (-s_1, -chi_1) (rule 3)
        target = -s_k if n == 1 else hist[stack + 2]
        if d * (s - target) >= 0.0:
            for q in range(_DEPTH - 2):
                hist[stack + 2 * q] = hist[stack + 2 * q + 4]
                hist[stack + 2 * q + 1] = hist[stack + 2 * q + 5]
            n = max(n - 2, 0)
            continue
        chi = chi_k + 2.0 * d * shape(law, 0.5 * span)
        break
    chi = min(max(chi, -1.0), 1.0)
    hist[base + H.MS_S] = s
    hist[base + H.MS_CHI] = chi
    hist[base + H.MS_N] = n * d   # (d of the branch the loop ended on)
    return chi


@njit(cache=True, error_model="numpy", inline="always")
def reset(hist, base, size):
    """Forget a DOF's state (contact lost or limit vanished)."""
    for c in range(size):
        hist[base + c] = 0.0


@njit(cache=True, error_model="numpy")
def slip_state(hist, base):
    """STICK_VIRGIN, SLIDING or HYSTERESIS for the lab's branch labels."""
    if hist[base + H.MS_N] != 0.0:
        return H.HYSTERESIS
    if abs(hist[base + H.MS_CHI]) >= 1.0:
        return H.SLIDING
    return H.STICK_VIRGIN


@njit(cache=True, error_model="numpy", inline="always")
def scalar_step(law, hist, base, dx, inv_x_C):
    """Scalar DOF (twisting): advance by the physical increment ``dx``; ``inv_x_C`` is 1 over
    the limit displacement x_C (0 when the limit vanished: the state is reset)."""
    if not 0.0 < inv_x_C < _INF:   # (an infinite 1/x_C: a limit below ~1e-308, none)
        reset(hist, base, H.SCALAR_SIZE)
        return 0.0
    return masing_step(law, hist, base, base + H.SCALAR_STACK, dx * inv_x_C)


@njit(cache=True, error_model="numpy", inline="always")
def vector_step(law, hist, base, nx, ny, nz, dx, dy, dz, inv_x_C):
    """Vector DOF (tangential, rolling): advance by the increment (dx, dy, dz), which must lie
    in the contact plane.

    (nx, ny, nz) is the unit contact normal; ``inv_x_C`` is 1 over the limit displacement x_C
    (0 when the limit vanished: the state is reset; products, not divisions, in the hot
    loop, which is bound by division and square-root latency).  Returns (chi, e0, e1, e2): the mobilisation and
    the loading axis e, so that the generalised force is X_C chi e (scalars in and out: the DEM
    calls this per contact and step, and array arguments would cost views and reference counts)."""
    if not 0.0 < inv_x_C < _INF:   # (an infinite 1/x_C: a limit below ~1e-308, none)
        reset(hist, base, H.VECTOR_SIZE)
        return 0.0, 0.0, 0.0, 0.0
    inv = inv_x_C
    a = base + H.MS_AXIS
    # keep the stored axis in the current contact plane
    en = hist[a] * nx + hist[a + 1] * ny + hist[a + 2] * nz
    e0 = hist[a] - en * nx
    e1 = hist[a + 1] - en * ny
    e2 = hist[a + 2] - en * nz
    ne2 = e0 * e0 + e1 * e1 + e2 * e2
    # the increment is in the contact plane (the caller's contract: the DEM and the lab build
    # it so; projecting it again costs ~5 % of the kernel)
    d0, d1, d2 = dx, dy, dz
    nd2 = d0 * d0 + d1 * d1 + d2 * d2
    unloaded = hist[base + H.MS_S] == 0.0 and hist[base + H.MS_N] == 0.0
    if ne2 < 1e-24 or (unloaded and nd2 > 0.0):
        # no axis yet (or a fresh state): the first motion defines it
        if nd2 == 0.0:
            return hist[base + H.MS_CHI], 0.0, 0.0, 0.0
        f = 1.0 / math.sqrt(nd2)
        e0, e1, e2 = d0 * f, d1 * f, d2 * f
    else:
        # re-normalise the projected unit axis; the normal turns little per step, so
        # |e|^2 = 1 - x with tiny x, and 1/sqrt(1 - x) = 1 + x/2 + 3x^2/8 + O(x^3) is exact to
        # round-off for |x| < 1e-6 (saves a square root and a division)
        x = 1.0 - ne2
        if abs(x) < 1e-6:
            f = 1.0 + x * (0.5 + 0.375 * x)
        else:
            f = 1.0 / math.sqrt(ne2)
        e0, e1, e2 = e0 * f, e1 * f, e2 * f
    dpar = d0 * e0 + d1 * e1 + d2 * e2
    chi = masing_step(law, hist, base, base + H.VECTOR_STACK, dpar * inv)
    s = hist[base + H.MS_S]
    # perpendicular motion rotates the axis (and the force) at constant mobilisation
    p0, p1, p2 = d0 - dpar * e0, d1 - dpar * e1, d2 - dpar * e2
    # (perpendicular parts at round-off level of the increment are noise, not motion)
    if s != 0.0 and p0 * p0 + p1 * p1 + p2 * p2 > 1e-18 * nd2:
        w0 = s * e0 + p0 * inv
        w1 = s * e1 + p1 * inv
        w2 = s * e2 + p2 * inv
        f = math.copysign(1.0 / math.sqrt(w0 * w0 + w1 * w1 + w2 * w2), s)
        e0, e1, e2 = w0 * f, w1 * f, w2 * f
    hist[a] = e0
    hist[a + 1] = e1
    hist[a + 2] = e2
    return chi, e0, e1, e2


@njit(cache=True, error_model="numpy")
def stored_energy(law, chi, X_C, x_C):
    """Elastic energy released by unloading from mobilisation chi to zero force along a fresh
    Masing branch, X_C x_C [|chi| D - 4 F(D/2)] with 2 f(D/2) = |chi| [J].

    Parameters
    ----------
    law : int
        Hysteresis law: 0 tangential (Eq. 28), 1 rolling (Eq. 38), 2 twisting (Eq. 49).
    chi : float
        Mobilisation X/X_C [-].
    X_C : float
        Limit of the law's force [N] or moment [N m].
    x_C : float
        Limit displacement [m] or angle [rad] of the law.
    """
    c = abs(chi)
    if c == 0.0 or not x_C > 0.0:
        return 0.0
    D = 2.0 * shape_inverse(law, 0.5 * c)
    return X_C * x_C * (c * D - 4.0 * shape_integral(law, 0.5 * D))


def upgrade_layout_1(hist):
    """Convert history rows of layout 1 to layout 2 (:data:`history.LAYOUT`) in place; returns
    ``hist``.

    Layout 1 stored each stack oldest first and MS_N as the bare depth n; layout 2 stores the
    stack newest first and MS_N = n d_(n-1), the depth times the direction of the current
    branch (d_k = d_0 (-1)^k, d_0 = -1 if s_1 > 0 else +1).  ``hist`` is a float64 array whose
    last axis is a row (NHIST columns); arrays of another width (Hertz-Mindlin rows, which
    have no Masing windows) are returned unchanged."""
    h = np.asarray(hist)
    if h.ndim == 0 or h.shape[-1] != H.NHIST:
        return hist
    rows = h.reshape(-1, H.NHIST)   # (a view; a copy for a non-contiguous array: written back below)
    windows = ((H.TANGENTIAL, H.TANGENTIAL + H.VECTOR_STACK), (H.ROLLING, H.ROLLING + H.VECTOR_STACK),
               (H.TWISTING, H.TWISTING + H.SCALAR_STACK))
    for base, _ in windows:   # check every window before changing any
        depth = rows[:, base + H.MS_N]
        if np.any((depth != np.trunc(depth)) | (depth < 0) | (depth > _DEPTH)):
            raise ValueError(f"history: a stack depth outside 0..{_DEPTH}; not a layout-1 row")
    for base, stack in windows:
        n = rows[:, base + H.MS_N].astype(np.int64)
        pairs = rows[:, stack:stack + 2 * _DEPTH].reshape(-1, _DEPTH, 2)
        new = pairs.copy()
        for m in range(1, _DEPTH + 1):
            sel = n == m
            new[sel, :m] = pairs[sel, m - 1::-1]
        d0 = np.where(pairs[:, 0, 0] > 0.0, -1.0, 1.0)
        d = d0 * np.where((n - 1) % 2 == 0, 1.0, -1.0)
        rows[:, stack:stack + 2 * _DEPTH] = new.reshape(-1, 2 * _DEPTH)
        rows[:, base + H.MS_N] = np.where(n > 0, n * d, 0.0)
    h[...] = rows.reshape(h.shape)
    return hist


__all__ = ["TANGENTIAL_LAW", "ROLLING_LAW", "TWISTING_LAW", "shape", "shape_inverse",
           "shape_integral", "symmetric_loop_energy", "masing_step", "scalar_step", "vector_step",
           "reset", "slip_state", "stored_energy", "upgrade_layout_1"]
