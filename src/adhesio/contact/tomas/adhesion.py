"""Load-dependent adhesion of Tomas (2007), Eqs. 16-18, and the contact radius (Eqs. 23/24).

F_H is a positive magnitude: the pull-off force of a contact that was pre-consolidated by the
normal force F_N,U ("stored in the memory of the contact").  Eq. 18, kappa, is a material
property (:attr:`adhesio.material.TomasMaterial.kappa`).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

_PI = math.pi


@njit(cache=True, error_model="numpy")
def adhesion_force_linear(F_N, F_H0, kappa):
    """Eq. 17: linearised adhesion F_H = (1 + kappa) F_H0 + kappa F_N [N].

    Parameters
    ----------
    F_N : float
        Normal force, compression positive [N].
    F_H0 : float
        Adhesion force of the rigid contact F_H0, a positive magnitude [N].
    kappa : float
        Elastic-plastic contact consolidation coefficient kappa (Eq. 18) [-].
    """
    return (1.0 + kappa) * F_H0 + kappa * F_N


@njit(cache=True, error_model="numpy")
def _adhesion_force_nonlinear(F_NU, F_H0, F_Y, kappa, r12, kappa_p, p_f, E_star, rtol, max_iter):
    if F_NU <= F_Y:
        return F_H0, 0                      # R7: no plastic flattening before yield
    c = _PI * r12 * r12 * kappa_p * p_f
    lin = F_H0 + kappa * (F_NU + F_H0)      # Eq. 16 without elastic recovery = Eq. 17
    x = lin                                  # O12: Eq. 17 as start value
    for it in range(1, max_iter + 1):
        y = lin - c * (3.0 * (F_NU + x) / (2.0 * r12 * r12 * E_star)) ** (2.0 / 3.0)
        if abs(y - x) <= rtol * abs(lin):
            return y, it
        x = y
    # fallback (kappa >= 3/2): bisection, F_H0 <= F_H <= lin and g decreases in F_H
    lo, hi = F_H0, lin
    for it in range(max_iter + 1, max_iter + 300):
        mid = 0.5 * (lo + hi)
        g = lin - c * (3.0 * (F_NU + mid) / (2.0 * r12 * r12 * E_star)) ** (2.0 / 3.0) - mid
        if g > 0.0:
            lo = mid
        else:
            hi = mid
        if hi - lo <= rtol * abs(lin):
            return 0.5 * (lo + hi), it
    return 0.5 * (lo + hi), max_iter + 300


def adhesion_force_nonlinear(F_NU, material, rtol=1e-13, max_iter=200, return_iterations=False):
    """Eq. 16 (reading R8, E -> E*): non-linear pull-off force after pre-consolidation F_N,U [N].

    Fixed-point iteration F_H(1) = F_H0 + kappa (F_NU + F_H0)
    - pi r12^2 kappa_p p_f [3 (F_NU + F_H(0)) / (2 r12^2 E*)]^(2/3), started from Eq. 17 (O12),
    converged to ``rtol``; valid beyond yield only (R7: F_H = F_H0 for F_NU <= F_N,Y).  Its result
    equals pi r12 kappa_p p_f h_K,A + F_H0 with h_K,A from Eq. 13.  Accepts floats or arrays.
    Raises :class:`adhesio.errors.ConvergenceError` if neither the iteration nor the bracketed
    fallback converges.

    Parameters
    ----------
    F_NU : float
        Normal force at the unloading point U (the pre-consolidation force) [N].
    material : TomasMaterial
        The contact pair.
    rtol : float
        Relative tolerance of the iteration [-].
    max_iter : int
        Most iterations.
    return_iterations : bool
        Also return the number of iterations.
    """
    from ...errors import ConvergenceError

    m = material
    arr = np.asarray(F_NU, dtype=float)
    out = np.empty(arr.shape)
    its = np.empty(arr.shape, dtype=np.int64)
    for k, f in np.ndenumerate(arr):
        if not math.isfinite(f):
            raise ValueError(f"F_N,U = {f!r} is not finite")
        out[k], its[k] = _adhesion_force_nonlinear(f, m.F_H0, m.F_N_yield, m.kappa, m.r12, m.kappa_p,
                                                   m.p_f, m.E_star, rtol, max_iter)
        if its[k] >= max_iter + 300:
            raise ConvergenceError(f"Eq. 16 did not converge for F_N,U = {f!r} N")
    if arr.ndim == 0:
        out, its = float(out), int(its)
    return (out, its) if return_iterations else out


@njit(cache=True, error_model="numpy")
def contact_radius(F_N, F_H, kappa_A, p_f):
    """Contact radius r_K = sqrt((F_N + F_H) / (pi kappa_A p_f)) [m] (Eqs. 23/24, open point O3).

    On the yield limit with the linear F_H of Eq. 17 this is Eq. 23 exactly
    (r_K^2 = (1 + kappa)(F_H0 + F_N)/(pi kappa_A p_f)); adhesio uses the same form off the yield
    limit, with the contact's F_H, so that r_K vanishes exactly when the friction limits do.

    Parameters
    ----------
    F_N : float
        Normal force, compression positive [N].
    F_H : float
        Load-dependent adhesion force F_H, a positive magnitude [N].
    kappa_A : float
        Elastic-plastic contact area coefficient kappa_A (Eq. 8) [-].
    p_f : float
        Plastic micro-yield strength p_f [Pa].
    """
    return np.sqrt(np.maximum(F_N + F_H, 0.0) / (_PI * kappa_A * p_f))


@njit(cache=True, error_model="numpy")
def contact_radius_yield_limit(F_N, F_H0, kappa_A, kappa_p, p_f):
    """Eq. 23: contact radius on the yield limit, r_K^2 = (F_N + F_H0)/(pi p_f (kappa_A - kappa_p)) [m].

    Parameters
    ----------
    F_N : float
        Normal force, compression positive [N].
    F_H0 : float
        Adhesion force of the rigid contact F_H0, a positive magnitude [N].
    kappa_A : float
        Elastic-plastic contact area coefficient kappa_A (Eq. 8) [-].
    kappa_p : float
        Plastic repulsion coefficient kappa_p (Eq. 10) [-].
    p_f : float
        Plastic micro-yield strength p_f [Pa].
    """
    return np.sqrt((F_N + F_H0) / (_PI * p_f * (kappa_A - kappa_p)))


__all__ = ["adhesion_force_linear", "adhesion_force_nonlinear", "contact_radius",
           "contact_radius_yield_limit"]
