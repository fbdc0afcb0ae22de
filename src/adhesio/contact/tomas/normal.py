"""Normal contact of Tomas (2007), Eqs. 1-15: approach, Hertz, yield, unload, reload, detachment.

Sign convention: compression (repulsion) positive, tension (attraction) negative.  ``F_H0`` is a
positive magnitude.  ``h`` is the centre approach h_K measured from the separation a_F=0
(h > 0 flattening, h < 0 separated).

The equation functions are numba-compiled and work on floats and on numpy arrays alike (array
expressions), so the same function serves a figure and a DEM kernel.  :func:`normal_update` is
the history-dependent state machine (docs/equations.md, "The normal path as a state machine") that the lab and the DEM engine call.

Decisions on the paper's open points (docs/decisions.md):

* O9, partial cycles: a reversal inside the elastic domain starts a scaled copy of Eq. 12
  (heading for A) or of Eq. 14 (heading for U) anchored at the reversal point.  From U or A these
  are Eqs. 12 and 14 exactly; every cycle that returns to U or A closes, and every such cycle
  dissipates (the reload curve lies above the chord, the unload curve below).
* O10, detachment: beyond A the force follows Eq. 15 (R3, R2) reversibly; a re-approach that
  reaches A again reloads along Eq. 14 from A with the stored flattening.  The stored history
  is discarded only when the contact is reset (the DEM does so beyond its interaction range).
* R7: a contact that has never yielded is elastic and reversible on Eq. 3; its pull-off force is
  F_H0.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import history as H
from . import params as P

_PI = math.pi


# ----------------------------------------------------------------------------- Eqs. 1-15
@njit(cache=True, error_model="numpy")
def approach_force(h, F_H0, a0):
    """Eq. 1: van der Waals attraction of undeformed spheres, -F_H0 a0^2/(a0-h)^2 [N], h <= 0.

    Parameters
    ----------
    h : float
        Centre approach h_K, flattening positive [m].
    F_H0 : float
        Adhesion force of the rigid contact F_H0, a positive magnitude [N].
    a0 : float
        Separation a_F=0 at the potential minimum, the origin of h_K [m].
    """
    return -F_H0 * a0 * a0 / ((a0 - h) * (a0 - h))


@njit(cache=True, error_model="numpy")
def hertz_force(h, E_star, r12, F_H0):
    """Eq. 3 with reading R1: elastic loading from the jump-in point, 2/3 E* sqrt(r12 h^3) - F_H0 [N].

    Parameters
    ----------
    h : float
        Centre approach h_K, flattening positive [m].
    E_star : float
        Averaged elastic modulus E* of Eq. 4 [Pa].
    r12 : float
        Median radius of contact curvature r_1,2 (Eq. 2) [m].
    F_H0 : float
        Adhesion force of the rigid contact F_H0, a positive magnitude [N].
    """
    return 2.0 / 3.0 * E_star * np.sqrt(r12 * h * h * h) - F_H0


@njit(cache=True, error_model="numpy")
def yield_limit_force(h, r12, p_f, kappa_A, kappa_p, F_H0):
    """Eq. 7: elastic-plastic yield limit, pi r12 p_f (kappa_A - kappa_p) h - F_H0 [N], h >= h_K,f.

    Parameters
    ----------
    h : float
        Centre approach h_K, flattening positive [m].
    r12 : float
        Median radius of contact curvature r_1,2 (Eq. 2) [m].
    p_f : float
        Plastic micro-yield strength p_f [Pa].
    kappa_A : float
        Elastic-plastic contact area coefficient kappa_A (Eq. 8) [-].
    kappa_p : float
        Plastic repulsion coefficient kappa_p (Eq. 10) [-].
    F_H0 : float
        Adhesion force of the rigid contact F_H0, a positive magnitude [N].
    """
    return _PI * r12 * p_f * (kappa_A - kappa_p) * h - F_H0


@njit(cache=True, error_model="numpy")
def adhesion_limit_force(h_A, r12, p_vdw, F_H0):
    """Eq. 11: force at the detachment point A, -pi r12 p_VdW h_K,A - F_H0 [N] (R2: p_VdW = kappa_p p_f).

    Parameters
    ----------
    h_A : float
        Frozen plastic displacement h_K,A (the detachment point A) [m].
    r12 : float
        Median radius of contact curvature r_1,2 (Eq. 2) [m].
    p_vdw : float
        Van der Waals pressure p_VdW = kappa_p p_f (R2) [Pa].
    F_H0 : float
        Adhesion force of the rigid contact F_H0, a positive magnitude [N].
    """
    return -_PI * r12 * p_vdw * h_A - F_H0


@njit(cache=True, error_model="numpy")
def unload_force(h, h_A, E_star, r12, kappa_p, p_f, F_H0):
    """Eq. 12: elastic unloading U -> A, 2/3 E* sqrt(r12 (h-h_A)^3) - pi r12 kappa_p p_f h_A - F_H0 [N].

    Parameters
    ----------
    h : float
        Centre approach h_K, flattening positive [m].
    h_A : float
        Frozen plastic displacement h_K,A (the detachment point A) [m].
    E_star : float
        Averaged elastic modulus E* of Eq. 4 [Pa].
    r12 : float
        Median radius of contact curvature r_1,2 (Eq. 2) [m].
    kappa_p : float
        Plastic repulsion coefficient kappa_p (Eq. 10) [-].
    p_f : float
        Plastic micro-yield strength p_f [Pa].
    F_H0 : float
        Adhesion force of the rigid contact F_H0, a positive magnitude [N].
    """
    dh = h - h_A
    return 2.0 / 3.0 * E_star * np.sqrt(r12 * dh * dh * dh) - _PI * r12 * kappa_p * p_f * h_A - F_H0


@njit(cache=True, error_model="numpy")
def reload_force(h, h_U, E_star, r12, p_f, kappa_A, kappa_p, F_H0):
    """Eq. 14: elastic reloading A -> U, -2/3 E* sqrt(r12 (h_U-h)^3) + pi r12 p_f (kA-kp) h_U - F_H0 [N].

    Parameters
    ----------
    h : float
        Centre approach h_K, flattening positive [m].
    h_U : float
        Centre approach at the unloading point U [m].
    E_star : float
        Averaged elastic modulus E* of Eq. 4 [Pa].
    r12 : float
        Median radius of contact curvature r_1,2 (Eq. 2) [m].
    p_f : float
        Plastic micro-yield strength p_f [Pa].
    kappa_A : float
        Elastic-plastic contact area coefficient kappa_A (Eq. 8) [-].
    kappa_p : float
        Plastic repulsion coefficient kappa_p (Eq. 10) [-].
    F_H0 : float
        Adhesion force of the rigid contact F_H0, a positive magnitude [N].
    """
    dh = h_U - h
    return (-2.0 / 3.0 * E_star * np.sqrt(r12 * dh * dh * dh)
            + _PI * r12 * p_f * (kappa_A - kappa_p) * h_U - F_H0)


@njit(cache=True, error_model="numpy")
def detachment_force(h, h_A, F_H0, a0, r12, kappa_p, p_f):
    """Eq. 15 with readings R3 (shifted separation a = a0 + h_A - h) and R2 (p_VdW = kappa_p p_f) [N].

    Sphere-sphere term ~ a^-2 plus plate-plate term ~ a^-3; valid for h < h_A.

    Parameters
    ----------
    h : float
        Centre approach h_K, flattening positive [m].
    h_A : float
        Frozen plastic displacement h_K,A (the detachment point A) [m].
    F_H0 : float
        Adhesion force of the rigid contact F_H0, a positive magnitude [N].
    a0 : float
        Separation a_F=0 at the potential minimum, the origin of h_K [m].
    r12 : float
        Median radius of contact curvature r_1,2 (Eq. 2) [m].
    kappa_p : float
        Plastic repulsion coefficient kappa_p (Eq. 10) [-].
    p_f : float
        Plastic micro-yield strength p_f [Pa].
    """
    a = a0 + h_A - h
    return -F_H0 * a0 * a0 / (a * a) - _PI * r12 * kappa_p * p_f * h_A * a0 * a0 * a0 / (a * a * a)


@njit(cache=True, error_model="numpy")
def secant_unloading_stiffness(F_U, F_A, h_U, h_A):
    """Secant stiffness of unloading U -> A, (F_N,U - F_N(A)) / (h_K,U - h_K,A) [N/m] (text after Eq. 15).

    Parameters
    ----------
    F_U : float
        Normal force at the unloading point U [N].
    F_A : float
        Normal force at the detachment point A [N] (negative: tension).
    h_U : float
        Centre approach at the unloading point U [m].
    h_A : float
        Frozen plastic displacement h_K,A (the detachment point A) [m].
    """
    return (F_U - F_A) / (h_U - h_A)


@njit(cache=True, error_model="numpy")
def frozen_plastic_displacement(h_U, h_f, kappa, h_A0, rtol=1e-13, max_iter=100):
    """Eq. 13: frozen plastic displacement h_K,A for the unloading point h_K,U [m].

    The paper iterates h_A(1) = h_U - cbrt(h_f (h_U + kappa h_A(0))^2).  adhesio solves the same
    fixed point as the root of its residual r(x) = x - h_U + cbrt(h_f (h_U + kappa x)^2) by
    Newton's method from the start value ``h_A0`` (the previous h_K,A, O12).  r is increasing
    (r' >= 1) and concave, so Newton converges monotonically from any start, for every kappa,
    in 2-4 steps where the plain iteration needs ~15 (its contraction factor is 2 kappa/3).
    Valid beyond yield only (R7): for h_U <= h_f the result is 0.
    Returns ``(h_A, iterations)``.

    Parameters
    ----------
    h_U : float
        Centre approach at the unloading point U [m].
    h_f : float
        Centre approach at the yield point Y, h_K,f (Eq. 5) [m].
    kappa : float
        Elastic-plastic contact consolidation coefficient kappa (Eq. 18) [-].
    h_A0 : float
        Start value of the fixed-point iteration for h_K,A [m].
    rtol : float
        Relative tolerance of the iteration [-].
    max_iter : int
        Most iterations.
    """
    if h_U <= h_f:
        return 0.0, 0
    x = min(max(h_A0, 0.0), h_U)
    c = np.cbrt(h_f)
    for it in range(1, max_iter + 1):
        u = np.cbrt(h_U + kappa * x)
        r = x - h_U + c * u * u
        dx = r / (1.0 + 2.0 / 3.0 * kappa * c / u)
        x -= dx
        if x < 0.0:
            x = 0.0
        if abs(dx) <= rtol * h_U:
            return x, it
    return x, max_iter


# ----------------------------------------------------------------------------- partial cycles (O9)
@njit(cache=True, error_model="numpy")
def unload_from_reversal(h, h_R, F_R, h_A, F_A):
    """Eq. 12 generalised to a reversal point R (O9): F_A + (F_R - F_A) ((h-h_A)/(h_R-h_A))^(3/2) [N].

    With R = U this *is* Eq. 12 (its amplitude 2/3 E* sqrt(r12) (h_U-h_A)^(3/2) equals F_U - F_A by
    Eq. 13); from any other R it is the same Hertzian recovery scaled to end at A with zero slope.

    Parameters
    ----------
    h : float
        Centre approach h_K, flattening positive [m].
    h_R : float
        Centre approach at the reversal point [m].
    F_R : float
        Normal force at the reversal point [N].
    h_A : float
        Frozen plastic displacement h_K,A (the detachment point A) [m].
    F_A : float
        Normal force at the detachment point A [N] (negative: tension).
    """
    span = h_R - h_A
    if span <= 0.0:
        return F_A
    q = (h - h_A) / span
    if q <= 0.0:
        return F_A
    return F_A + (F_R - F_A) * q * np.sqrt(q)


@njit(cache=True, error_model="numpy")
def reload_from_reversal(h, h_R, F_R, h_U, F_U):
    """Eq. 14 generalised to a reversal point R (O9): F_U - (F_U - F_R) ((h_U-h)/(h_U-h_R))^(3/2) [N].

    With R = A this is Eq. 14; from any R it arrives at U with zero slope, as Eq. 14 does.

    Parameters
    ----------
    h : float
        Centre approach h_K, flattening positive [m].
    h_R : float
        Centre approach at the reversal point [m].
    F_R : float
        Normal force at the reversal point [N].
    h_U : float
        Centre approach at the unloading point U [m].
    F_U : float
        Normal force at the unloading point U [N].
    """
    span = h_U - h_R
    if span <= 0.0:
        return F_U
    q = (h_U - h) / span
    if q <= 0.0:
        return F_U
    return F_U - (F_U - F_R) * q * np.sqrt(q)


# ----------------------------------------------------------------------------- state machine
@njit(cache=True, error_model="numpy", inline="always")
def never_yielded(p, hist, base):
    """Whether the contact has never passed the yield point: its largest approach h_K,U is
    not beyond h_K,f (Eq. 5), so it is still elastic-adhesive (Eqs. 1-3; R7: h_K,A = 0, F_H =
    F_H0).  The one test every query of a contact's state makes."""
    return hist[base + H.N_HU] <= p[P.H_F]


@njit(cache=True, error_model="numpy", inline="always")
def frozen_displacement(p, hist, base):
    """The contact's current h_K,A [m] (Eq. 13 at its h_K,U; 0 before yield, R7). Read-only.

    While the contact is on the yield limit the stored h_K,A is not kept up to date (it only
    matters once the contact unloads, and Eq. 13 is the most expensive step of the normal law):
    then it is solved here, warm-started from the stored value (O12), without writing it back,
    so that energy and stiffness queries never change a history.  :func:`normal_update` stores
    it when the contact leaves the yield limit."""
    if int(hist[base + H.N_BR]) == H.PLASTIC:
        h_A, _ = frozen_plastic_displacement(hist[base + H.N_HU], p[P.H_F], p[P.KAPPA],
                                             hist[base + H.N_HA])
        return h_A
    return hist[base + H.N_HA]


@njit(cache=True, error_model="numpy", inline="always")
def pull_off_force(p, hist, base):
    """Current pull-off force F_H = -F_N(A) of a contact [N] (docs/equations.md, "The normal path as a state machine").

    F_H = pi r12 kappa_p p_f h_K,A + F_H0 once yielded; F_H0 before (R7)."""
    return _PI * p[P.R12] * p[P.KAPPA_P] * p[P.P_F] * frozen_displacement(p, hist, base) + p[P.F_H0]


@njit(cache=True, error_model="numpy", inline="always")
def _virgin_elastic(p, h):
    # Eq. 1 for h < 0, Eq. 3 (R1) for 0 <= h: reversible, F continuous at h = 0 (both -F_H0)
    if h < 0.0:
        return approach_force(h, p[P.F_H0], p[P.A0])
    return hertz_force(h, p[P.E_STAR], p[P.R12], p[P.F_H0])


@njit(cache=True, error_model="numpy", inline="always")
def normal_update(p, hist, base, h):
    """Advance the normal history of one contact to the approach ``h`` and return F_N [N].

    ``hist[base:base+NORMAL_SIZE]`` is the normal window (layout in :mod:`history`).  The update
    is exact for any step size along a monotone path: one call from h0 to h1 gives what many
    small calls give (the branches are closed-form).  Transitions (docs/equations.md, "The normal path as a state machine"):

    never yielded (h_U <= h_f): Eq. 1 / Eq. 3, reversible; h > h_f -> PLASTIC.
    yielded: h >= h_U -> PLASTIC on Eq. 7 (h_U, F_U, h_A updated, Eq. 13 warm-started);
    h_A <= h < h_U -> UNLOAD / RELOAD (Eqs. 12/14 and their O9 partial-cycle forms);
    h < h_A -> DETACHED on Eq. 15; back at h >= h_A -> RELOAD from A.
    """
    r12 = p[P.R12]
    h_f = p[P.H_F]
    F_H0 = p[P.F_H0]
    h_prev = hist[base + H.N_H]
    F_prev = hist[base + H.N_F]
    branch = int(hist[base + H.N_BR])
    h_U = hist[base + H.N_HU]
    yielded = h_U > h_f

    if not yielded:
        if h <= h_f:
            F = _virgin_elastic(p, h)
            branch = H.APPROACH if h < 0.0 else H.ELASTIC
            if h > h_U:
                hist[base + H.N_HU] = h
                hist[base + H.N_FU] = F
        else:
            yielded = True
            h_U = -1.0  # forces the plastic branch below
    if yielded:
        if h >= h_U:
            # Eq. 7: on the yield limit; the history moves with U (h_A follows lazily, Eq. 13
            # is solved when the contact leaves the limit: frozen_displacement)
            F = yield_limit_force(h, r12, p[P.P_F], p[P.KAPPA_A], p[P.KAPPA_P], F_H0)
            hist[base + H.N_HU] = h
            hist[base + H.N_FU] = F
            hist[base + H.N_HR] = h
            hist[base + H.N_FR] = F
            branch = H.PLASTIC
        else:
            h_A = frozen_displacement(p, hist, base)
            hist[base + H.N_HA] = h_A
            F_U = hist[base + H.N_FU]
            F_A = adhesion_limit_force(h_A, r12, p[P.KAPPA_P] * p[P.P_F], F_H0)
            if h < h_A:
                F = detachment_force(h, h_A, F_H0, p[P.A0], r12, p[P.KAPPA_P], p[P.P_F])
                branch = H.DETACHED
            else:
                if branch == H.PLASTIC:
                    # leaving U: the reversal point is U itself -> Eq. 12
                    branch = H.UNLOAD
                    hist[base + H.N_HR] = h_U
                    hist[base + H.N_FR] = F_U
                elif branch == H.DETACHED or branch == H.APPROACH or branch == H.ELASTIC:
                    # re-contact at A (or a state restored without a branch): reload from A -> Eq. 14
                    branch = H.RELOAD
                    hist[base + H.N_HR] = h_A
                    hist[base + H.N_FR] = F_A
                elif branch == H.UNLOAD and h > h_prev:
                    branch = H.RELOAD
                    hist[base + H.N_HR] = h_prev
                    hist[base + H.N_FR] = F_prev
                elif branch == H.RELOAD and h < h_prev:
                    branch = H.UNLOAD
                    hist[base + H.N_HR] = h_prev
                    hist[base + H.N_FR] = F_prev
                h_R = hist[base + H.N_HR]
                F_R = hist[base + H.N_FR]
                if branch == H.UNLOAD:
                    F = unload_from_reversal(h, h_R, F_R, h_A, F_A)
                else:
                    F = reload_from_reversal(h, h_R, F_R, h_U, F_U)
    hist[base + H.N_H] = h
    hist[base + H.N_F] = F
    hist[base + H.N_BR] = branch
    return F


@njit(cache=True, error_model="numpy", inline="always")
def in_contact(p, hist, base):
    """True while the surfaces touch (ELASTIC, PLASTIC, UNLOAD, RELOAD): friction acts only then."""
    b = int(hist[base + H.N_BR])
    return b == H.ELASTIC or b == H.PLASTIC or b == H.UNLOAD or b == H.RELOAD


@njit(cache=True, error_model="numpy")
def unloading_stiffness(p, hist, base):
    """Tangent stiffness dF_N/dh that Eq. 12 has at U, E* sqrt(r12 (h_U - h_A)) [N/m].

    The stiffest branch of a yielded contact (it bounds the DEM time step); before yield the
    Hertz tangent E* sqrt(r12 h) of Eq. 3."""
    h_U = hist[base + H.N_HU]
    span = h_U - frozen_displacement(p, hist, base)
    if never_yielded(p, hist, base):
        span = max(h_U, 0.0)
    return p[P.E_STAR] * math.sqrt(p[P.R12] * span)


@njit(cache=True, error_model="numpy")
def separated_potential(p, yielded, h_A, h):
    """The potential of the separated branch at the overlap ``h`` (< 0 before yield, < h_A
    after), relative to infinite separation [J]: Eq. 1 integrated, -F_H0 a0^2/(a0 - h), for a
    contact that never yielded; Eq. 15 integrated, -F_H0 a0^2/a - pi r12 kappa_p p_f h_A
    a0^3/(2 a^2) with a = a0 + h_A - h, once it has (``h_A`` its frozen displacement, Eq. 13)."""
    F_H0 = p[P.F_H0]
    a0 = p[P.A0]
    if not yielded:
        return -F_H0 * a0 * a0 / (a0 - h)
    c = _PI * p[P.R12] * p[P.KAPPA_P] * p[P.P_F] * h_A
    a = a0 + h_A - h
    return -F_H0 * a0 * a0 / a - c * a0 * a0 * a0 / (2.0 * a * a)


@njit(cache=True, error_model="numpy")
def separated_potential_at(p, hist, base, h):
    """:func:`separated_potential` of the contact whose normal history starts at
    ``hist[base]``, at the overlap ``h``: yielded or not and h_K,A are the contact's own
    (:func:`never_yielded`, :func:`frozen_displacement`).  Read-only."""
    if never_yielded(p, hist, base):
        return separated_potential(p, False, 0.0, h)
    return separated_potential(p, True, frozen_displacement(p, hist, base), h)


@njit(cache=True, error_model="numpy")
def normal_stored_energy(p, hist, base):
    """Recoverable energy of the normal DOF, relative to infinite separation [J].

    The potential whose slope is the force on every reversible branch: Eq. 1 integrated,
    -F_H0 a0^2/(a0 - h), while approaching; Eq. 3 added above the jump-in point; Eq. 15
    integrated, -F_H0 a0^2/a - pi r12 kappa_p p_f h_A a0^3/(2 a^2), when detached; and inside the
    elastic domain the value at A plus the integral of the current unloading curve (Eq. 12 or its
    O9 form from the current point) from h_A to h.  Energy balances use it as dissipation = work
    done on the contact - change of this energy, so every closed cycle gives its loop area and a
    never-yielded contact dissipates nothing."""
    b = int(hist[base + H.N_BR])
    h = hist[base + H.N_H]
    F = hist[base + H.N_F]
    F_H0 = p[P.F_H0]
    a0 = p[P.A0]
    if never_yielded(p, hist, base):
        if h < 0.0:
            return separated_potential(p, False, 0.0, h)
        return -F_H0 * a0 + 4.0 / 15.0 * p[P.E_STAR] * math.sqrt(p[P.R12]) * h ** 2.5 - F_H0 * h
    h_A = frozen_displacement(p, hist, base)
    c = _PI * p[P.R12] * p[P.KAPPA_P] * p[P.P_F] * h_A
    if b == H.DETACHED or h < h_A:
        return separated_potential(p, True, h_A, h)
    U_A = -F_H0 * a0 - 0.5 * c * a0
    F_A = -c - F_H0
    # integral of F_A + (F - F_A) q^(3/2), q from 0 to 1 over [h_A, h]
    return U_A + (h - h_A) * (F_A + 0.4 * (F - F_A))


__all__ = [
    "approach_force", "hertz_force", "yield_limit_force", "adhesion_limit_force", "unload_force",
    "reload_force", "detachment_force", "secant_unloading_stiffness", "frozen_plastic_displacement",
    "unload_from_reversal", "reload_from_reversal", "normal_update", "frozen_displacement",
    "pull_off_force", "in_contact",
    "unloading_stiffness", "normal_stored_energy", "separated_potential", "separated_potential_at",
    "never_yielded",
]
