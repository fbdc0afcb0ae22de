"""Hertz-Mindlin contact with Coulomb friction: the peer-standard (LIGGGHTS/LAMMPS) DEM law.

Not a Tomas law: it is here so that adhesio's engine can be compared like with like against the
peer codes, and so that it can be used without :mod:`adhesio.dem`.

* normal: Hertz, F_e = 4/3 E_eff sqrt(R* delta) delta, E_eff = [(1-nu1^2)/E1 + (1-nu2^2)/E2]^-1
  (note: Tomas' E* of Eq. 4 is 2 E_eff);
* normal damping (LIGGGHTS ``hertz`` form): F_d = eta_n v_n with
  eta_n = -2 sqrt(5/6) beta sqrt(S_n m*), S_n = 2 E_eff sqrt(R* delta), beta = ln e / sqrt(ln^2 e + pi^2);
* tangential: Mindlin no-slip spring on the accumulated tangential displacement s,
  F_t = k_t s + eta_t v_t, k_t = 8 G_eff sqrt(R* delta), G_eff = [(2-nu1)/G1 + (2-nu2)/G2]^-1,
  eta_t from S_t = k_t; s is rotated into the current contact plane every step (objectivity);
  Coulomb's limit on the total tangential force, |F_T| <= mu F_n^+: the spring is shortened
  to |k_t s| <= mu F_n^+ (the cut is the slip), then the damping part is cut where
  k_t s + eta_t v_t would exceed the limit (docs/dem.md: LIGGGHTS adds the damping below the
  cap without a bound, LAMMPS ``mindlin`` caps the sum but re-sets the spring from it);
* rolling (optional, constant directional torque, LIGGGHTS ``cdt``):
  M_R = mu_r R* F_n^+ w_r/|w_r|, w_r the in-plane relative rotation rate.  Like ``cdt`` the
  torque keeps its full size as |w_r| -> 0 and reverses with w_r; the engine's law step counts
  an in-plane rate below 1e-12 of the twisting rate as none, since that is the rounding of
  the split of a pure twist (:mod:`adhesio.dem.laws.hertz_mindlin`);
* adhesion (optional, DMT-type constant pull-off force): F_0 = 2 pi w R*, independent of the
  load.  Touching (delta > 0): F_N = F_e + F_d - F_0; the friction and rolling limits see the
  adhesion-augmented load F_N + F_0 (as Tomas' F_T,C = mu (F_N + F_H)), so F_n^+ above is
  max(F_e + F_d, 0).  Apart (-h_0 < delta <= 0): F_N = -F_0 (1 + delta/h_0), no tangential or
  rolling force (no contact area; s is reset).  The tail is the Derjaguin approximation of a
  Dugdale (Maugis) cohesive zone of range h_0 for a rigid sphere: continuous at delta = 0 and
  at -h_0.  Its potential, counted in the stored energy, is U = -F_0 (delta + h_0/2) touching
  and -F_0 (delta + h_0)^2 / (2 h_0) apart (zero beyond h_0: energy closes over a collision).

Sign convention (shared with :func:`adhesio.contact.tomas.kernels.tomas_contact`): F_N compression
positive; F_T and M_R point along the relative displacement/rotation of body j with respect to
body i that loaded them, so the force on j is ``+F_N n - F_T`` and on i ``-F_N n + F_T``.

History: the first :data:`HM_NHIST` columns of a contact's row -- column ``N_H`` the overlap,
``N_F`` the normal force, ``N_BR`` = ``ELASTIC`` while touching, ``APPROACH`` in the adhesive
tail (zeros: a fresh contact), and three columns ``HM_S`` of s [m].
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..tomas import history as H

# ---- parameter vector of one pair
HM_E = 0         # E_eff [Pa]
HM_G = 1         # G_eff [Pa]
HM_MU = 2        # Coulomb friction coefficient [-]
HM_DAMP = 3      # -2 sqrt(5/6) beta >= 0 [-] (0: elastic)
HM_MUR = 4       # rolling friction coefficient [-]
HM_GTR = 5       # eta_t / eta_n = sqrt(k_t / k_n) = sqrt(4 G_eff / E_eff) [-]
HM_ADH = 6       # 2 pi w: pull-off force per unit R*, F_0 = HM_ADH R* [N/m] (0: no adhesion)
HM_RANGE = 7     # range h_0 of the adhesive tail beyond contact [m] (0 without adhesion)
HM_NPARAM = 8

# ---- history columns
HM_S = 3
HM_NHIST = 6

# ---- extra output slots (after the 8 generalised forces)
OUT_DAMP = 8     # energy dissipated by damping during the step [J]
OUT_FRIC = 9     # energy dissipated by Coulomb sliding [J]
OUT_ROLL = 10    # energy dissipated by rolling friction [J]
OUT_ELASTIC = 11  # elastic energy stored after the step [J]
HM_NOUT = 12


def hm_parameters(E1, nu1, E2, nu2, mu, restitution, mu_roll=0.0, adhesion_work=0.0,
                  adhesion_range=0.0) -> np.ndarray:
    """Parameter vector of a pair (SI): moduli and Poisson ratios of both bodies, mu, e, mu_r,
    the pair's work of adhesion w [J/m^2] and the tail range h_0 [m] (used only when w > 0)."""
    p = np.zeros(HM_NPARAM)
    G1, G2 = E1 / (2 * (1 + nu1)), E2 / (2 * (1 + nu2))
    p[HM_E] = 1.0 / ((1 - nu1 ** 2) / E1 + (1 - nu2 ** 2) / E2)
    p[HM_G] = 1.0 / ((2 - nu1) / G1 + (2 - nu2) / G2)
    p[HM_MU] = mu
    p[HM_DAMP] = damping_factor(restitution)
    p[HM_MUR] = mu_roll
    p[HM_GTR] = math.sqrt(4.0 * p[HM_G] / p[HM_E])
    if adhesion_work > 0.0:
        p[HM_ADH] = 2.0 * math.pi * adhesion_work
        p[HM_RANGE] = adhesion_range
    return p


def damping_factor(e) -> float:
    """-2 sqrt(5/6) beta, beta = ln e / sqrt(ln^2 e + pi^2): 0 for e = 1 (LIGGGHTS)."""
    if e >= 1.0:
        return 0.0
    le = math.log(e)
    return -2.0 * math.sqrt(5.0 / 6.0) * le / math.sqrt(le * le + math.pi ** 2)


@njit(cache=True, error_model="numpy", fastmath=True, inline="always")
def rotate_into_plane(hist, k, nx, ny, nz):
    """The stored spring hist[k:k+3] projected into the plane normal to n, its length kept
    (objectivity: the contact plane turns with the pair)."""
    sx, sy, sz = hist[k], hist[k + 1], hist[k + 2]
    old2 = sx * sx + sy * sy + sz * sz
    if old2 > 0.0:
        sn = sx * nx + sy * ny + sz * nz
        sx -= sn * nx
        sy -= sn * ny
        sz -= sn * nz
        new2 = sx * sx + sy * sy + sz * sz
        if new2 > 0.0:
            f = math.sqrt(old2 / new2)
            sx *= f
            sy *= f
            sz *= f
    return sx, sy, sz


@njit(cache=True, error_model="numpy", fastmath=True, inline="always")
def advance_in_plane(hist, k, nx, ny, nz, ux, uy, uz, dt):
    """The stored spring hist[k:k+3] turned into the current contact plane
    (:func:`rotate_into_plane`) and advanced by the in-plane velocity u over dt."""
    sx, sy, sz = rotate_into_plane(hist, k, nx, ny, nz)
    sx += ux * dt
    sy += uy * dt
    sz += uz * dt
    return sx, sy, sz


@njit(cache=True, error_model="numpy", fastmath=True, inline="always")
def cap_total(sx, sy, sz, k, g, ux, uy, uz, cap, dt):
    """Coulomb's limit on the total force of a spring-dashpot, spring k s (already within
    the limit) plus dashpot g u: where |k s + g u| > cap the dashpot part is cut so that the
    total is cap.  Returns (F (3), the dashpot's dissipation over dt [J]: the work of what is
    left of the damping force)."""
    Fx, Fy, Fz = k * sx + g * ux, k * sy + g * uy, k * sz + g * uz
    F2 = Fx * Fx + Fy * Fy + Fz * Fz
    if F2 > cap * cap:
        f = cap / math.sqrt(F2)
        Fx *= f
        Fy *= f
        Fz *= f
        w_dash = ((Fx - k * sx) * ux + (Fy - k * sy) * uy + (Fz - k * sz) * uz) * dt
    else:
        w_dash = g * (ux * ux + uy * uy + uz * uz) * dt
    return Fx, Fy, Fz, w_dash


@njit(cache=True, error_model="numpy", fastmath=True, inline="always")
def spring_slider(hist, k_s, nx, ny, nz, k, g, ux, uy, uz, cap, dt):
    """A Coulomb-capped 3-vector spring-dashpot-slider whose spring is stored at
    hist[k_s:k_s+3]: turned into the current plane and advanced by u dt
    (:func:`advance_in_plane`); in gross sliding (|k s| > cap) the spring is shortened to the
    limit and the cut is the slip, dissipating the limit force times the slip length; then
    the dashpot part is cut where the total exceeds the limit (:func:`cap_total`).  The
    tangential springs of Hertz-Mindlin and JKR and JKR's rolling spring; Luding's springs
    dissipate the slip under a falling limit in their own way (``luding._spring3``).

    Returns (s (3), |s|^2, F (3), slip dissipation, dashpot dissipation) [m, m^2, N, J, J];
    the caller stores s."""
    sx, sy, sz = advance_in_plane(hist, k_s, nx, ny, nz, ux, uy, uz, dt)
    s2 = sx * sx + sy * sy + sz * sz
    w_slip = 0.0
    if k * k * s2 > cap * cap:
        sm = math.sqrt(s2)
        f = cap / (k * sm)
        w_slip = cap * sm * (1.0 - f)  # the force at the limit times the slip length
        sx *= f
        sy *= f
        sz *= f
        s2 *= f * f
    Fx, Fy, Fz, w_dash = cap_total(sx, sy, sz, k, g, ux, uy, uz, cap, dt)
    return sx, sy, sz, s2, Fx, Fy, Fz, w_slip, w_dash


@njit(cache=True, error_model="numpy", fastmath=True, inline="always")
def hm_contact(p, q, hist, row, delta, r_eff, m_eff, nx, ny, nz, vn, vtx, vty, vtz, wx, wy, wz, dt):
    """One Hertz-Mindlin contact over one step; scalar in, scalar out (no arrays created).

    Parameters
    ----------
    p, q : parameter table and row: p[q] is the pair's vector (:func:`hm_parameters`); a
        table and a row index rather than a row view, so the engine's hot loop creates no views
    hist, row : the flat history array and the start of this contact's row in it (updated in
        place; the engine passes its 2D history flattened, ``row = c * nhist``)
    delta : overlap > 0 [m] (apart, an adhesive pair calls :func:`hm_tail`);  r_eff : R* [m];
        m_eff : m* [kg]
    nx, ny, nz : unit normal from i to j
    vn : approach speed, positive when closing [m/s]
    vtx, vty, vtz : tangential velocity of j's contact point relative to i's [m/s]
    wx, wy, wz : in-plane relative angular velocity omega_j - omega_i [rad/s]
    dt : time step [s]

    Returns
    -------
    (F_N, F_Tx, F_Ty, F_Tz, M_Rx, M_Ry, M_Rz, W_damp, W_fric, W_roll, E_elastic)
    """
    F0 = p[q, HM_ADH] * r_eff  # DMT pull-off force 2 pi w R* (0 without adhesion)
    sq = math.sqrt(r_eff * delta)
    E = p[q, HM_E]
    Fe = 4.0 / 3.0 * E * sq * delta
    kt = 8.0 * p[q, HM_G] * sq
    gn = 0.0
    if p[q, HM_DAMP] > 0.0:
        gn = p[q, HM_DAMP] * math.sqrt(2.0 * E * sq * m_eff)
    gt = gn * p[q, HM_GTR]  # eta_t from S_t = k_t: a constant multiple of eta_n
    Fl = Fe + gn * vn  # the load of the friction limits, F_N + F_0
    Fn = Fl
    if F0 > 0.0:  # a branch, not "Fl - 0": keeps the plain law's rounding (fastmath) bitwise
        Fn = Fl - F0
    w_damp = gn * vn * vn * dt
    # shear displacement: the stored s turned into the current plane (its length kept) and
    # advanced; Coulomb's limit mu F_n^+ on the spring (gross sliding shortens it, the cut is
    # dissipated) and on the total force, spring plus damping (the damping part is cut)
    s0 = HM_S
    Fcap = p[q, HM_MU] * max(Fl, 0.0)
    sx, sy, sz, s2, Ftx, Fty, Ftz, w_fric, wd = spring_slider(hist, row + s0, nx, ny, nz, kt, gt,
                                                              vtx, vty, vtz, Fcap, dt)
    w_damp += wd
    hist[row + s0] = sx
    hist[row + s0 + 1] = sy
    hist[row + s0 + 2] = sz
    hist[row + H.N_H] = delta
    hist[row + H.N_F] = Fn
    hist[row + H.N_BR] = H.ELASTIC
    Mx = My = Mz = 0.0
    w_roll = 0.0
    if p[q, HM_MUR] > 0.0:
        w2 = wx * wx + wy * wy + wz * wz
        if w2 > 0.0:
            m = p[q, HM_MUR] * r_eff * max(Fl, 0.0) / math.sqrt(w2)
            Mx, My, Mz = m * wx, m * wy, m * wz
            w_roll = m * w2 * dt
    e_el = 0.4 * Fe * delta + 0.5 * kt * s2
    if F0 > 0.0:  # the adhesion potential touching
        e_el -= F0 * (delta + 0.5 * p[q, HM_RANGE])
    return Fn, Ftx, Fty, Ftz, Mx, My, Mz, w_damp, w_fric, w_roll, e_el


@njit(cache=True, error_model="numpy", fastmath=True, inline="always")
def hm_tail(p, q, hist, row, delta, r_eff):
    """The adhesive tail of an adhesive pair apart, -h_0 < delta <= 0: (F_N, E_adhesion).

    F_N = -F_0 (1 + delta/h_0), U = -F_0 (delta + h_0)^2 / (2 h_0); no contact area, so no
    tangential or rolling force and the shear spring is dropped.  A separate function called
    by the engine for delta <= 0 (not a branch inside :func:`hm_contact`, which changed the
    rounding of the plain law under fastmath)."""
    F0 = p[q, HM_ADH] * r_eff
    h0 = p[q, HM_RANGE]
    Fn = -F0 * (1.0 + delta / h0)
    for m in range(3):
        hist[row + HM_S + m] = 0.0
    hist[row + H.N_H] = delta
    hist[row + H.N_F] = Fn
    hist[row + H.N_BR] = H.APPROACH
    return Fn, -0.5 * F0 * (delta + h0) * (delta + h0) / h0


@njit(cache=True)
def hm_contact_array(p, hist_row, delta, r_eff, m_eff, n, vn, vt, wroll, dt, out):
    """:func:`hm_contact` with array arguments (for the lab and tests): ``out`` gets HM_NOUT
    values, [F_N, F_T (3), M_R (3), M_to = 0, W_damp, W_fric, W_roll, E_elastic]."""
    if delta <= 0.0:  # apart: the adhesive tail, or out of contact (a fresh row)
        for k in range(HM_NOUT):
            out[k] = 0.0
        if p[HM_ADH] > 0.0 and delta > -p[HM_RANGE]:
            out[0], out[OUT_ELASTIC] = hm_tail(p.reshape((1, p.shape[0])), 0, hist_row, 0, delta, r_eff)
        else:
            hist_row[:] = 0.0
        return
    r = hm_contact(p.reshape((1, p.shape[0])), 0, hist_row, 0, delta, r_eff, m_eff, n[0], n[1], n[2], vn, vt[0], vt[1], vt[2],
                   wroll[0], wroll[1], wroll[2], dt)
    for k in range(7):
        out[k] = r[k]
    out[7] = 0.0
    for k in range(4):
        out[8 + k] = r[7 + k]


__all__ = ["hm_contact", "hm_tail", "rotate_into_plane", "advance_in_plane", "cap_total", "spring_slider", "hm_contact_array", "hm_parameters", "damping_factor", "HM_E", "HM_G",
           "HM_MU", "HM_DAMP", "HM_MUR", "HM_GTR", "HM_ADH", "HM_RANGE", "HM_NPARAM", "HM_S", "HM_NHIST", "OUT_DAMP", "OUT_FRIC",
           "OUT_ROLL", "OUT_ELASTIC", "HM_NOUT"]
