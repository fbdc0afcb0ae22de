"""JKR adhesive elastic contact (Johnson, Kendall & Roberts 1971) with Mindlin friction, rolling
and twisting resistance: the DEM law ``jkr``.

Sources: K. L. Johnson, K. Kendall, A. D. Roberts, Proc. R. Soc. Lond. A 324 (1971) 301-313
(normal law); K. L. Johnson, *Contact Mechanics* (1985) Sec. 5.5; C. Thornton, K. K. Yin,
Powder Technol. 65 (1991) 153-166 (tangential law with adhesion, the friction load);
J. S. Marshall, J. Comput. Phys. 228 (2009) 1541-1561 (the DEM form, twisting resistance); the
``jkr`` normal, ``sds`` rolling and ``marshall`` twisting models of LAMMPS ``pair granular``
(the same models, in the notation below).

Notation (SI): E = E_eff = [(1-nu1^2)/E1 + (1-nu2^2)/E2]^-1 -- the Hertz modulus of
:mod:`adhesio.contact.peers.hertz_mindlin` (Hertz: F = 4/3 E sqrt(R*) delta^(3/2); LAMMPS' ``E`` is
this E_eff, Tomas' E* is 2 E_eff); G = G_eff = [(2-nu1)/G1 + (2-nu2)/G2]^-1; R* the effective
radius; w the work of adhesion (Dupre; w = 2 gamma for two like surfaces of surface energy
gamma -- LAMMPS' ``gamma`` parameter is gamma = w/2: its delta = a^2/R - 2 sqrt(pi gamma a/E)
is the J1 below).

* normal (JKR 1971 Eqs. 3, 12; Johnson 1985 Eqs. 5.62-5.63), contact radius a:

  (J1)  delta(a) = a^2/R* - sqrt(2 pi w a / E)
  (J2)  F_e(a)   = 4 E a^3 / (3 R*) - sqrt(8 pi w E a^3)

  With y = sqrt(a), J1 is the depressed quartic y^4 - 2 sqrt(pi w/E) R* y - R* delta = 0; its
  stable root (d delta/da > 0) is taken in closed form (Ferrari): with P = R* delta,
  Q = pi w R*^2/(4E) and the resolvent cubic m^3 + P m - Q = 0 solved by Cardano in the
  cancellation-free form D = Q^2/4 + (P/3)^3, u = cbrt(Q/2 + sqrt D), v = -P/(3u),
  m = Q/(u^2 + P/3 + v^2) (= u + v),

        y = ( sqrt(2m) + sqrt(2 sqrt(pi w/E) R*/sqrt(m) - 2m) ) / 2,

  one cube root and three square roots, no iteration: a is a pure function of delta, continuous,
  to a few ulps (1e-12 next to the break, where a - a_c ~ sqrt(delta - delta_c) makes the
  inversion ill-conditioned).  The real root exists while D > 0, i.e. delta > delta_c (J5): the
  break test is D <= 0.  In the scales a_s = (pi w R*^2/E)^(1/3), delta_s = a_s^2/R*,
  F_s = pi w R*, a = a_s x^2: delta/delta_s = x^4 - sqrt(2) x, F_e/F_s = 4/3 x^6 - 2 sqrt(2) x^3
  (:func:`jkr_root`).  Characteristic points:

  (J3)  pull-off (force-controlled), the minimum of F_e:  F_c = -(3/2) pi w R*, a^3 = 9 pi w R*^2/(8E)
  (J4)  snap-in at delta = 0: a^3 = 2 pi w R*^2 / E, F_e = -(4/3) pi w R*
  (J5)  break (displacement-controlled), the end of the stable branch:
        delta_c = -(3/4) (pi^2 w^2 R* / E^2)^(1/3) = -(3/4) delta_s, a^3 = pi w R*^2/(8E),
        F_e = -(5/6) pi w R*

  Hysteresis: a fresh pair touches at delta = 0 (snap-in); once formed the neck persists into
  negative overlap down to delta_c, where it breaks (the state returns to 0 = apart; a pair
  apart without a neck feels no force).  w = 0 is Hertz: a = sqrt(R* delta).
* stored energy of the contact (elastic strain energy of the JKR field minus the surface energy
  pi a^2 w; Johnson 1985 Sec. 5.5, the Hertz load P_1 = 4 E a^3/(3 R*) relaxed at constant a by
  the flat-punch stiffness 2 E a):

  (J6)  U(a) = 8 E a^5 / (15 R*^2) - (2 a^2 / (3 R*)) sqrt(8 pi w E a^3) + pi w a^2,
        dU/d delta = F_e along (J1, J2);  U/(pi w a_s^2) = 8/15 x^10 - 4 sqrt(2)/3 x^7 + x^4.

  The snap-in releases -U(delta = 0) = (3/5) 2^(2/3) pi w a_s^2 and the break
  U(delta_c) = (1/10) pi w a_s^2, both dissipated (W_damp) in the step the neck forms or breaks.
  They are booked so that the energy ledger closes over that step: the stored energy before
  minus after plus the work of the normal force over the step (trapezoid between the last
  force, zero apart, and the new one), which is the JKR value to first order in the step (a
  fresh row that already overlaps -- placed so, or arrived from out of range in one step -- gets
  the analytic -U(0)).  A closed approach-contact-pull-off cycle thus dissipates

  (J7)  Delta W = (1/10 + (3/5) 2^(2/3)) pi^(5/3) w^(5/3) R*^(4/3) / E^(2/3) = 7.092 w^(5/3) R*^(4/3) E^(-2/3)

  (the hysteresis loss of Marshall 2009 and Thornton & Ning 1998).
* normal damping (as Hertz-Mindlin, LIGGGHTS form with the JKR contact stiffness): F_d =
  eta_n v_n, eta_n = -2 sqrt(5/6) beta sqrt(S_n m*), S_n = 2 E a, beta from the restitution
  coefficient e of a Hertz impact (e is the non-adhesive restitution: adhesion lowers the
  rebound further).  F_N = F_e + F_d.
* tangential (Mindlin, with the JKR radius; Thornton & Yin 1991): F_t = k_t s + eta_t v_t,
  k_t = 8 G a, eta_t = eta_n sqrt(k_t/S_n); s is rotated into the current contact plane every
  step keeping its length (objectivity).  Coulomb's limit holds for the total tangential force,
  |F_T| <= mu F_load, with the friction load

  (J8)  F_load = max(F_N + 2 |F_c|, 0) = max(F_e + F_d + 3 pi w R*, 0)

  (Thornton & Yin's / LAMMPS' F_N + 2 F_pulloff; LAMMPS takes the elastic force F_e alone, here
  the damping counts as it does in :func:`adhesio.contact.peers.hertz_mindlin.hm_contact`, so that
  w = 0 is exactly that law).  The spring is cut to the limit when sliding (the cut is W_fric),
  then the damping part where the sum would exceed it.
* rolling (optional, LAMMPS ``sds``): a spring-dashpot-slider on the rolling displacement
  xi = R* theta_r (theta_r the accumulated in-plane relative rotation of j w.r.t. i, rotated
  into the current plane each step): F_r = k_r xi + gamma_r R* w_r, |F_r| <= mu_r F_load (the
  spring cut first, then the damping), M_R = R* F_r.  Off with mu_r = 0.
* twisting (optional, Marshall 2009 / LAMMPS ``marshall``): M_to = k_w phi + gamma_w w_n with
  k_w = k_t a^2/2, gamma_w = eta_t a^2/2, |M_to| <= mu_w (2/3) a F_load (Marshall: mu_w = mu).
  Off with mu_w = 0.

Energy: the step reports the dissipation (W_damp: normal and tangential damping, the snap-in
and break losses; W_fric: Coulomb sliding, and the tangential spring's energy lost at a break;
W_roll: rolling and twisting sliders and dashpots, their springs' energy lost at a break) and
E_el = U(a) + k_t |s|^2/2 + k_r |xi|^2/2 + k_w phi^2/2 after the step.

Sign convention (the engine's, :mod:`adhesio.dem.laws.base`): F_N compression positive, F_T,
M_R, M_to along the relative displacement/rotation of j w.r.t. i that loaded them.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .hertz_mindlin import damping_factor, spring_slider

# ---- parameter row of one pair
J_E = 0          # E_eff [Pa]
J_G = 1          # G_eff [Pa]
J_MU = 2         # Coulomb friction coefficient [-]
J_DAMP = 3       # -2 sqrt(5/6) beta >= 0 [-] (0: no damping)
J_GTR = 4        # eta_t / eta_n = sqrt(k_t / S_n) = sqrt(4 G / E) [-]
J_W = 5          # work of adhesion w [J/m^2]
J_KR = 6         # rolling stiffness k_r [N/m]
J_GR = 7         # rolling damping gamma_r [N s/m]
J_MUR = 8        # rolling friction coefficient mu_r [-] (0: no rolling resistance)
J_MUW = 9        # twisting friction coefficient mu_w [-] (0: no twisting resistance)
J_C = 10         # sqrt(pi w / E) [m^-1/2]
J_K = 11         # sqrt(8 pi w E) [N m^-3/2]
J_NPARAM = 12

# ---- history columns (offsets in the contact's row)
JH_OVERLAP = 0   # overlap at the last step [m]
JH_FORCE = 1     # normal force F_N at the last step [N]
JH_STATE = 2     # 0: apart (no neck), 1: in contact (a neck exists, the overlap may be < 0)
JH_A = 3         # contact radius a [m]
JH_S = 4         # tangential spring s, 3 columns [m]
JH_XI = 7        # rolling displacement xi = R* theta_r, 3 columns [m]
JH_PHI = 10      # twisting angle phi [rad]
JKR_NHIST = 11

APART = 0
CONTACT = 1

_SQRT2 = math.sqrt(2.0)
_X_BREAK = 1.0 / _SQRT2           # x = sqrt(a/a_s) at the break (J5)
#: -U(0) / (pi w a_s^2): the snap-in loss (J6 at delta = 0)
SNAP_IN_LOSS = 0.6 * 2.0 ** (2.0 / 3.0)
#: U(delta_c) / (pi w a_s^2): the break loss (J6 at delta_c)
BREAK_LOSS = 0.1


def jkr_parameters(E1, nu1, E2, nu2, mu, restitution=1.0, adhesion_work=0.0, rolling_stiffness=0.0,
                   rolling_damping=0.0, rolling_friction=0.0, twisting_friction=0.0) -> np.ndarray:
    """Parameter row of a pair (SI).  E2 = inf: a rigid side (its compliance is 0)."""
    p = np.zeros(J_NPARAM)
    c1 = (1.0 - nu1 ** 2) / E1
    c2 = 0.0 if math.isinf(E2) else (1.0 - nu2 ** 2) / E2
    g1 = (2.0 - nu1) * 2.0 * (1.0 + nu1) / E1
    g2 = 0.0 if math.isinf(E2) else (2.0 - nu2) * 2.0 * (1.0 + nu2) / E2
    p[J_E] = 1.0 / (c1 + c2)
    p[J_G] = 1.0 / (g1 + g2)
    p[J_MU] = mu
    p[J_DAMP] = damping_factor(restitution)
    p[J_GTR] = math.sqrt(4.0 * p[J_G] / p[J_E])
    p[J_W] = adhesion_work
    p[J_KR] = rolling_stiffness
    p[J_GR] = rolling_damping
    p[J_MUR] = rolling_friction
    p[J_MUW] = twisting_friction
    p[J_C] = math.sqrt(math.pi * adhesion_work / p[J_E])
    p[J_K] = math.sqrt(8.0 * math.pi * adhesion_work * p[J_E])
    return p


# ---- closed forms (floats; for tests, the docs and the law's time step / range)

def scales(E, w, r_eff):
    """(a_s, delta_s, F_s) = ((pi w R*^2/E)^(1/3), a_s^2/R*, pi w R*)."""
    a_s = (math.pi * w * r_eff * r_eff / E) ** (1.0 / 3.0)
    return a_s, a_s * a_s / r_eff, math.pi * w * r_eff


def overlap_of_radius(a, E, w, r_eff):
    """(J1) delta(a) [m]."""
    return a * a / r_eff - math.sqrt(2.0 * math.pi * w * a / E)


def force_of_radius(a, E, w, r_eff):
    """(J2) F_e(a) [N]."""
    return 4.0 * E * a ** 3 / (3.0 * r_eff) - math.sqrt(8.0 * math.pi * w * E * a ** 3)


def energy_of_radius(a, E, w, r_eff):
    """(J6) U(a) [J]."""
    return (8.0 * E * a ** 5 / (15.0 * r_eff ** 2)
            - 2.0 * a * a / (3.0 * r_eff) * math.sqrt(8.0 * math.pi * w * E * a ** 3) + math.pi * w * a * a)


def pull_off_force(w, r_eff):
    """(J3) F_c = -(3/2) pi w R* [N] (tension negative)."""
    return -1.5 * math.pi * w * r_eff


def critical_overlap(E, w, r_eff):
    """(J5) delta_c = -(3/4) (pi^2 w^2 R*/E^2)^(1/3) [m]: the neck breaks there."""
    return -0.75 * (math.pi ** 2 * w * w * r_eff / (E * E)) ** (1.0 / 3.0)


def hysteresis_loss(E, w, r_eff):
    """(J7) energy dissipated by one approach-contact-pull-off cycle [J]."""
    return (BREAK_LOSS + SNAP_IN_LOSS) * math.pi ** (5.0 / 3.0) * w ** (5.0 / 3.0) \
        * r_eff ** (4.0 / 3.0) / E ** (2.0 / 3.0)


# ---- the kernel

@njit(cache=True, error_model="numpy", fastmath=True, inline="always")
def jkr_root(d):
    """x >= 2^(-1/2) with x^4 - sqrt(2) x = d, d >= -3/4: the stable branch of J1 in the scales
    of the module docstring (a = a_s x^2, d = delta/delta_s), by the closed form (P = d,
    Q = 1/4); 2^(-1/2) (the break) for d <= -3/4."""
    pt = d * (1.0 / 3.0)
    D = 0.015625 + pt * pt * pt
    if D <= 0.0:
        return _X_BREAK
    u = np.cbrt(0.125 + math.sqrt(D))
    v = -pt / u
    m = 0.25 / (u * u + pt + v * v)
    sm = math.sqrt(m)
    return 0.5 * (_SQRT2 * sm + math.sqrt(max(2.0 / sm - 2.0 * m, 0.0)))


@njit(cache=True, error_model="numpy", fastmath=True, inline="always")
def _energy(a, y, E, w, K, reff):
    """(J6) U(a) [J], y = sqrt(a), K = sqrt(8 pi w E) (w = 0: Hertz' 8 E a^5/(15 R*^2))."""
    a2 = a * a
    if w > 0.0:
        return a2 * (8.0 * E * a2 * a / (15.0 * reff * reff) - 2.0 / 3.0 * K * a * y / reff + math.pi * w)
    return 8.0 * E * a2 * a2 * a / (15.0 * reff * reff)


@njit(cache=True, error_model="numpy", fastmath=True, inline="always")
def jkr_step(tab, q, sc, hist, row, live, h, reff, meff, nx, ny, nz, vn,
             vtx, vty, vtz, wrx, wry, wrz, wrn, dt):
    """One JKR contact over one step (the engine's step signature, :mod:`adhesio.dem.laws.base`).

    Returns (F_N, F_Tx, F_Ty, F_Tz, M_Rx, M_Ry, M_Rz, M_to, W_damp, W_fric, W_roll, E_el,
    0, 0, 0, 0): the law reports its dissipation and stored energy (module docstring)."""
    E = tab[q, J_E]
    w = tab[q, J_W]
    state = hist[row + JH_STATE]
    # the resolvent cubic of J1 (module docstring): its discriminant D > 0 while a neck can exist
    P = reff * h
    Q = 0.25 * tab[q, J_C] * tab[q, J_C] * reff * reff
    pt = P * (1.0 / 3.0)
    D = 0.25 * Q * Q + pt * pt * pt
    snap = False
    if state != CONTACT:
        if h <= 0.0:
            # apart without a neck: no force (the pair touches at delta = 0)
            hist[row + JH_OVERLAP] = h
            hist[row + JH_FORCE] = 0.0
            hist[row + JH_STATE] = APART
            return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        snap = True  # the neck forms (J4); its loss is booked below
        h_prev = hist[row + JH_OVERLAP]
        for m in range(JH_A, JKR_NHIST):
            hist[row + m] = 0.0
    elif h <= 0.0 and (w <= 0.0 or D <= 0.0):
        # the neck breaks (J5): the energy stored at the last step is lost, plus the work of
        # the last force over this step (trapezoid, down to zero force)
        a0 = hist[row + JH_A]
        u0 = _energy(a0, math.sqrt(a0), E, w, tab[q, J_K], reff)
        w_b = u0 + 0.5 * hist[row + JH_FORCE] * (h - hist[row + JH_OVERLAP])
        kt0 = 8.0 * tab[q, J_G] * a0
        s2 = hist[row + JH_S] ** 2 + hist[row + JH_S + 1] ** 2 + hist[row + JH_S + 2] ** 2
        r2 = hist[row + JH_XI] ** 2 + hist[row + JH_XI + 1] ** 2 + hist[row + JH_XI + 2] ** 2
        phi = hist[row + JH_PHI]
        w_f = 0.5 * kt0 * s2
        w_r = 0.5 * tab[q, J_KR] * r2 + 0.25 * kt0 * a0 * a0 * phi * phi
        for m in range(JKR_NHIST):
            hist[row + m] = 0.0
        hist[row + JH_OVERLAP] = h
        return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, w_b, w_f, w_r, 0.0, 0.0, 0.0, 0.0, 0.0)
    # ---- normal: contact radius (J1 inverted), force (J2), energy (J6)
    if w > 0.0:
        u_ = np.cbrt(0.5 * Q + math.sqrt(max(D, 0.0)))
        v_ = -pt / u_
        m = Q / (u_ * u_ + pt + v_ * v_)
        sm = math.sqrt(m)
        y = 0.5 * (_SQRT2 * sm + math.sqrt(max(2.0 * tab[q, J_C] * reff / sm - 2.0 * m, 0.0)))
        a = y * y
        ir = 1.0 / reff
        Hz = E * a * a * a * ir   # 3/4 of the Hertz load at radius a
        Ad = tab[q, J_K] * a * y  # sqrt(8 pi w E a^3), the adhesive (flat-punch) part
        Fe = 4.0 / 3.0 * Hz - Ad
        u = a * a * (ir * (8.0 / 15.0 * Hz - 2.0 / 3.0 * Ad) + math.pi * w)  # J6
        Fadh = 3.0 * math.pi * w * reff  # 2 |F_c|: the friction load's adhesion part (J8)
    else:
        a = math.sqrt(reff * h)
        Fe = 4.0 / 3.0 * E * a * h
        u = 0.4 * Fe * h
        Fadh = 0.0
    kt = 8.0 * tab[q, J_G] * a
    gn = 0.0
    if tab[q, J_DAMP] > 0.0:
        gn = tab[q, J_DAMP] * math.sqrt(2.0 * E * a * meff)
    gt = gn * tab[q, J_GTR]
    Fn = Fe + gn * vn
    Fl = max(Fn + Fadh, 0.0)  # the friction load (J8)
    if snap and w > 0.0 and live and h_prev <= 0.0:
        # the snap-in: from the pair apart (no energy stored) to U(a) in this step; the loss is
        # what the force's work over the step (trapezoid from zero force) does not account for:
        # -U(0) = (3/5) 2^(2/3) pi w a_s^2 to first order in the step
        w_damp = 0.5 * Fn * (h - h_prev) - u
    elif snap and w > 0.0:
        # a fresh row already touching (placed overlapping, or from out of range in one step):
        # the analytic snap-in loss
        a_s2 = np.cbrt(math.pi * w * reff * reff / E) ** 2
        w_damp = SNAP_IN_LOSS * math.pi * w * a_s2 + gn * vn * vn * dt
    else:
        w_damp = gn * vn * vn * dt
    # ---- tangential: Mindlin spring in the current plane, Coulomb's limit on the total
    sx, sy, sz, s2, Ftx, Fty, Ftz, w_fric, wd = spring_slider(hist, row + JH_S, nx, ny, nz, kt, gt,
                                                              vtx, vty, vtz, tab[q, J_MU] * Fl, dt)
    w_damp += wd
    hist[row + JH_S] = sx
    hist[row + JH_S + 1] = sy
    hist[row + JH_S + 2] = sz
    e_el = u + 0.5 * kt * (sx * sx + sy * sy + sz * sz)
    # ---- rolling (sds): spring-dashpot-slider on xi = R* theta_r
    Mx = My = Mz = 0.0
    w_roll = 0.0
    if tab[q, J_MUR] > 0.0:
        ux, uy, uz = reff * wrx, reff * wry, reff * wrz
        kr = tab[q, J_KR]
        rx, ry, rz, r2, Frx, Fry, Frz, ws, wd = spring_slider(hist, row + JH_XI, nx, ny, nz, kr,
                                                              tab[q, J_GR], ux, uy, uz,
                                                              tab[q, J_MUR] * Fl, dt)
        Mx, My, Mz = reff * Frx, reff * Fry, reff * Frz
        w_roll += ws + wd
        hist[row + JH_XI] = rx
        hist[row + JH_XI + 1] = ry
        hist[row + JH_XI + 2] = rz
        e_el += 0.5 * kr * (rx * rx + ry * ry + rz * rz)
    # ---- twisting (marshall): k_w = k_t a^2/2, gamma_w = eta_t a^2/2, |M| <= mu_w (2/3) a F_load
    Mto = 0.0
    if tab[q, J_MUW] > 0.0:
        kw = 0.5 * kt * a * a
        gw = 0.5 * gt * a * a
        cap = tab[q, J_MUW] * (2.0 / 3.0) * a * Fl
        phi = hist[row + JH_PHI] + wrn * dt
        if kw * abs(phi) > cap:
            f = cap / (kw * abs(phi))
            w_roll += cap * abs(phi) * (1.0 - f)
            phi *= f
        Mto = kw * phi + gw * wrn
        if abs(Mto) > cap:
            Mto = math.copysign(cap, Mto)
            w_roll += (Mto - kw * phi) * wrn * dt
        else:
            w_roll += gw * wrn * wrn * dt
        hist[row + JH_PHI] = phi
        e_el += 0.5 * kw * phi * phi
    hist[row + JH_OVERLAP] = h
    hist[row + JH_FORCE] = Fn
    hist[row + JH_STATE] = CONTACT
    hist[row + JH_A] = a
    return (Fn, Ftx, Fty, Ftz, Mx, My, Mz, Mto, w_damp, w_fric, w_roll, e_el, 0.0, 0.0, 0.0, 0.0)


__all__ = ["jkr_step", "jkr_root", "jkr_parameters", "scales", "overlap_of_radius", "force_of_radius",
           "energy_of_radius", "pull_off_force", "critical_overlap", "hysteresis_loss", "SNAP_IN_LOSS",
           "BREAK_LOSS", "J_E", "J_G", "J_MU", "J_DAMP", "J_GTR", "J_W", "J_KR", "J_GR", "J_MUR", "J_MUW",
           "J_NPARAM", "JH_OVERLAP", "JH_FORCE", "JH_STATE", "JH_A", "JH_S", "JH_XI", "JH_PHI",
           "JKR_NHIST", "APART", "CONTACT", "J_C", "J_K"]
