"""The full 6-DOF Tomas (2007) contact kernel: the one function the lab and the DEM engine call.

Evaluation order, written once (ARCHITECTURE.md):

1. normal: :func:`normal.normal_update` (Eqs. 1-15) gives F_N and updates the normal history;
2. adhesion of the friction limits, F_H (Eq. 17 or 16, decisions O1/O2);
3. contact radius r_K (Eqs. 23/24, decision O3);
4. tangential (Eqs. 19-30), rolling (Eqs. 31-43), twisting (Eqs. 44-54): limits, then the
   shared hysteresis mechanism of :mod:`masing`.

Outside contact (approach, detached) only F_N acts and the three hysteretic windows are reset.
"""
from __future__ import annotations

import math

from numba import njit, prange

from . import history as H
from . import params as P
from .adhesion import adhesion_force_linear
from .masing import (ROLLING_LAW, TANGENTIAL_LAW, TWISTING_LAW, reset, scalar_step,
                     stored_energy, vector_step)
from .normal import in_contact, never_yielded, normal_stored_energy, normal_update, pull_off_force
from .rolling import rolling_moment_limit
from .tangential import coulomb_limit
from .twisting import twisting_moment_limit

# ---- output slots of tomas_contact
OUT_FN = 0
OUT_FT = 1      # 3 components
OUT_MR = 4      # 3 components
OUT_MTO = 7
NOUT = 8

# ---- limits slots of friction_limits
L_FH = 0        # adhesion entering the limits [N]
L_RK = 1        # contact radius [m]
L_FTC = 2       # Coulomb limit F_T,C,H [N] (Eq. 25)
L_DELTAC = 3    # delta_C,H [m] (Eq. 26)
L_MRC = 4       # M_R,C,H [N m] (Eq. 37)
L_GAMMAC = 5    # gamma_C,H [rad] (Eq. 34)
L_MTOC = 6      # M_to,C,H [N m] (Eq. 46)
L_PHIC = 7      # phi_C,H [rad] (Eq. 50)
NLIMITS = 8


@njit(cache=True, error_model="numpy", inline="always")
def limit_adhesion_at(p, hist, row):
    """:func:`limit_adhesion` of the history row that starts at ``hist[row]``."""
    if never_yielded(p, hist, row + H.NORMAL):
        return p[P.F_H0]
    if p[P.ADHESION] == P.ADHESION_LINEAR:
        return adhesion_force_linear(hist[row + H.NORMAL + H.N_FU], p[P.F_H0], p[P.KAPPA])
    return pull_off_force(p, hist, row + H.NORMAL)


@njit(cache=True, error_model="numpy", inline="always")
def limit_adhesion(p, hist):
    """F_H that enters the friction limits of a contact with this history [N] (O1, O2).

    The pre-consolidation F_N,U stored in the history sets it (not the current F_N): linear
    Eq. 17 at F_N,U, or the exact pull-off force of the normal law (Eq. 16 = pi r12 kappa_p p_f
    h_A + F_H0).  Never yielded: F_H0 (R7)."""
    return limit_adhesion_at(p, hist, 0)


@njit(cache=True, error_model="numpy", inline="always")
def friction_limits(p, F_N, F_H):
    """r_K and the limits of the three DOF at normal force F_N and adhesion F_H.

    Returns the tuple (F_H, r_K, F_T,C,H, delta_C,H, M_R,C,H, gamma_C,H, M_to,C,H, phi_C,H),
    indexed by the ``L_*`` constants (Eqs. 23/24, 25, 26, 37, 34, 46, 50); all zero when
    F_N + F_H <= 0.  With r_K^2 = (F_N + F_H)/(pi kappa_A p_f) the limit displacements are
    delta_C,H = DELTA_RK r_K (Eq. 26), gamma_C,H = GAMMA_RK r_K (Eq. 34) and phi_C,H = PHI_C
    (Eq. 50 = Eq. 51): the constants are in ``p`` (:mod:`params`), so no division is needed."""
    r_K = math.sqrt(max(F_N + F_H, 0.0) * p[P.RK2_PER_F])
    if not r_K > 0.0:
        return F_H, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    return (F_H, r_K, coulomb_limit(F_N, F_H, p[P.MU]), p[P.DELTA_RK] * r_K,
            rolling_moment_limit(F_N, F_H, r_K), p[P.GAMMA_RK] * r_K,
            twisting_moment_limit(F_N, F_H, p[P.MU], r_K), p[P.PHI_C])


@njit(cache=True, error_model="numpy", inline="always")
def tomas_step(p, hist, row, h, nx, ny, nz, tx, ty, tz, rx, ry, rz, dtwist):
    """:func:`tomas_contact` with scalar arguments: the form the DEM engine calls.

    ``hist`` is a flat float64 array and the contact's history row is ``hist[row:row + NHIST]``
    (the engine passes its 2D history array flattened and ``row = c * NHIST``), so the hot loop
    creates no array views (each would cost reference counting).  (nx, ny, nz) is the unit
    normal, (tx, ty, tz) dtan and (rx, ry, rz) droll, both in the contact plane (the DEM builds
    them so; :func:`tomas_contact` projects them).  Returns the tuple
    (F_N, F_Tx, F_Ty, F_Tz, M_Rx, M_Ry, M_Rz, M_to)."""
    # row >= 0: clearing the top bits tells LLVM so, which drops the negative-index
    # wraparound (compare + select) from every history access below
    row = row & 0x3FFFFFFFFFFFFFFF
    F_N = normal_update(p, hist, row + H.NORMAL, h)
    if not in_contact(p, hist, row + H.NORMAL):
        reset(hist, row + H.TANGENTIAL, H.VECTOR_SIZE)
        reset(hist, row + H.ROLLING, H.VECTOR_SIZE)
        reset(hist, row + H.TWISTING, H.SCALAR_SIZE)
        return F_N, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    F_H, r_K, F_TC, delta_C, M_RC, gamma_C, M_toC, phi_C = friction_limits(
        p, F_N, limit_adhesion_at(p, hist, row))
    # the hysteretic laws take 1/x_C (0: the limit vanished): one division for all three.
    # 1/r_K = r_K / r_K^2 with r_K^2 = (F_N + F_H) RK2_PER_F: the division runs beside the
    # square root of friction_limits instead of after it (1-3 % of the Tomas step)
    inv_r = r_K * (1.0 / ((F_N + F_H) * p[P.RK2_PER_F])) if r_K > 0.0 else 0.0
    chi, e0, e1, e2 = vector_step(TANGENTIAL_LAW, hist, row + H.TANGENTIAL, nx, ny, nz,
                                  tx, ty, tz, p[P.INV_DELTA_RK] * inv_r)
    ft = F_TC * chi
    chi, g0, g1, g2 = vector_step(ROLLING_LAW, hist, row + H.ROLLING, nx, ny, nz, rx, ry, rz,
                                  p[P.INV_GAMMA_RK] * inv_r)
    mr = M_RC * chi
    chi = scalar_step(TWISTING_LAW, hist, row + H.TWISTING, dtwist,
                      p[P.INV_PHI_C] if r_K > 0.0 else 0.0)
    return F_N, ft * e0, ft * e1, ft * e2, mr * g0, mr * g1, mr * g2, M_toC * chi


@njit(cache=True, error_model="numpy")
def tomas_contact(p, hist, h, normal, dtan, droll, dtwist, out):
    """Advance one contact and write its generalised forces into ``out`` (NOUT).

    Parameters
    ----------
    p : float64[NPARAM]   contact parameters (:func:`params.contact_parameters`)
    hist : float64[NHIST] this contact's history row (updated in place)
    h : float             centre approach h_K [m]
    normal : float64[3]   unit contact normal
    dtan : float64[3]     increment of relative tangential displacement (in plane) [m]
    droll : float64[3]    increment of relative rolling angle vector (in plane) [rad]
    dtwist : float        increment of relative twist angle about the normal [rad]
    out : float64[8]      [F_N, F_T (3), M_R (3), M_to]; F_N compression positive; F_T, M_R and
                          M_to point along the displacements that loaded them, so that
                          F_T.dtan + M_R.droll + M_to dtwist is the work done on the contact.
    """
    nx, ny, nz = normal[0], normal[1], normal[2]
    # tomas_step takes in-plane increments: drop any normal component here
    t = dtan[0] * nx + dtan[1] * ny + dtan[2] * nz
    g = droll[0] * nx + droll[1] * ny + droll[2] * nz
    r = tomas_step(p, hist, 0, h, nx, ny, nz, dtan[0] - t * nx, dtan[1] - t * ny, dtan[2] - t * nz,
                   droll[0] - g * nx, droll[1] - g * ny, droll[2] - g * nz, dtwist)
    for k in range(NOUT):
        out[k] = r[k]


@njit(cache=True, error_model="numpy", inline="always")
def contact_stored_energy_at(p, hist, row):
    """Elastic energy stored per DOF [J] of the history row that starts at ``hist[row]``:
    the tuple (normal, tangential, rolling, twisting).

    Evaluated with the limits at the contact's last F_N; dissipation in an energy balance is the
    work done on the contact minus the change of their sum."""
    e_n = normal_stored_energy(p, hist, row + H.NORMAL)
    if not in_contact(p, hist, row + H.NORMAL):
        return e_n, 0.0, 0.0, 0.0
    F_H, r_K, F_TC, delta_C, M_RC, gamma_C, M_toC, phi_C = friction_limits(
        p, hist[row + H.NORMAL + H.N_F], limit_adhesion_at(p, hist, row))
    return (e_n, stored_energy(TANGENTIAL_LAW, hist[row + H.TANGENTIAL + H.MS_CHI], F_TC, delta_C),
            stored_energy(ROLLING_LAW, hist[row + H.ROLLING + H.MS_CHI], M_RC, gamma_C),
            stored_energy(TWISTING_LAW, hist[row + H.TWISTING + H.MS_CHI], M_toC, phi_C))


@njit(cache=True, error_model="numpy")
def contact_stored_energy(p, hist, energies):
    """Elastic energy stored per DOF [J] into ``energies`` (4): normal, tangential, rolling,
    twisting (:func:`contact_stored_energy_at` of a one-row history)."""
    e = contact_stored_energy_at(p, hist, 0)
    for k in range(4):
        energies[k] = e[k]


@njit(cache=True, parallel=True, error_model="numpy")
def tomas_contacts(p, hist, h, normal, dtan, droll, dtwist, out):
    """:func:`tomas_contact` over C contacts in parallel (prange): arrays with a leading C axis."""
    for c in prange(h.shape[0]):
        tomas_contact(p, hist[c], h[c], normal[c], dtan[c], droll[c], dtwist[c], out[c])


__all__ = ["tomas_contact", "tomas_step", "tomas_contacts", "friction_limits", "limit_adhesion",
           "limit_adhesion_at",
           "contact_stored_energy", "contact_stored_energy_at", "OUT_FN", "OUT_FT", "OUT_MR", "OUT_MTO", "NOUT",
           "L_FH", "L_RK", "L_FTC", "L_DELTAC", "L_MRC", "L_GAMMAC", "L_MTOC", "L_PHIC", "NLIMITS"]
