"""Luding's hysteretic linear (elasto-plastic adhesive) contact: the peer DEM law for cohesive powders.

S. Luding, "Cohesive, frictional powders: contact models for tension", Granular Matter 10 (2008)
235-246, Sect. 2 (MercuryDPM's ``LinearPlasticViscoelastic`` species).  Not a Tomas law: it is
here so that adhesio's results can be compared with those of the codes that use it.

Normal, hysteretic (Luding 2008, Sect. 2, the adhesive elasto-plastic normal force), with the overlap delta > 0 and the history
variable delta_max (the largest overlap of the current branch):

* plastic flow limit: delta_p = k_p/(k_p - k_1) phi_f d_eff, with the particle-size scale
  d_eff = 2 R* (Luding's 2 a_12, a_12 = a_1 a_2/(a_1 + a_2); particle-wall: R* = r, the
  particle diameter); delta_max is kept <= delta_p;
* unloading stiffness k_2(delta_max) = k_1 + (k_p - k_1) delta_max/delta_p (k_p = k2_max at
  delta_max = delta_p), force-free overlap delta_0 = (1 - k_1/k_2) delta_max;
* the force is the branch between the two limits,
      f = k_1 delta                        virgin loading (delta = delta_max < delta_p),
      f = k_2 (delta - delta_0)            unloading/reloading (elastic; also beyond delta_p),
      f = -k_c delta                       the adhesive limit,
  unloading from delta_max reaches the adhesive limit at
  delta_min = (k_2 - k_1)/(k_2 + k_c) delta_max, the largest tension -k_c delta_min;
* on the adhesive limit delta_max is reduced so that the k_2(delta_max) branch passes through
  the current point (as in Luding's model and MercuryDPM), k_2 (delta - delta_0) = -k_c delta with
  k_2 = k_2(delta_max) itself: the quadratic a m^2 - a delta m - (k_1 + k_c) delta = 0,
  a = (k_p - k_1)/delta_p, solved exactly (MercuryDPM keeps the old k_2 in this update, which
  leaves a small force jump at the next step; here every branch change is continuous);
* the contact is created at delta > 0 and lost at delta <= 0 (on the adhesive limit the
  force is -k_c delta -> 0: detachment is continuous);
* normal viscous damping gamma_n v_n (not clipped: as Luding and MercuryDPM).

With k_p = k_1 the law is linear elastic (no plastic branch, no adhesion).

Tangential (Luding 2008, Sect. 2): a linear spring k_t on the accumulated tangential
displacement s (rotated into the current contact plane every step, its length kept) plus a
dashpot gamma_t v_t; Coulomb's limit on the total force, |F_T| <= mu F_L with the
adhesion-augmented load F_L = max(F_N + k_c delta, 0) (F_N the total normal force, damping
included; Luding's f_n + k_c delta): the spring is shortened to the limit (the cut is the slip),
then the dashpot part is cut where the sum would pass it (as
:func:`adhesio.contact.peers.hertz_mindlin.hm_contact`).  One coefficient mu (no static/dynamic split).

Rolling and twisting (Luding 2008, Sect. 2: rolling and torsion resistance), optional (k = gamma = 0: off): the same spring,
dashpot and Coulomb cut on the rolling displacement xi_r = sum R* omega_r dt (a vector in the
contact plane, rotated like s) and the twisting displacement xi_o = sum R* omega_n dt, with
their own coefficients: |f_r| <= mu_r F_L, |f_o| <= mu_o F_L; moments M_R = R* f_r,
M_to = R* f_o.

Energy: the normal stored energy is f^2 / (2 k_2) (the energy released by unloading
elastically to f = 0: 1/2 k_2 (delta - delta_0)^2 on every branch), the springs' 1/2 k x^2.
The plastic dissipation of a step is exact for the monotonic path between the last and the
current overlap, whatever the branches it crosses: the work of the piecewise-linear law along
it minus the change of the stored energy, in closed form (on the virgin branch
1/2 k_1 (k_p - k_1)/delta_p [b^3/k_2(b) - a^3/k_2(a)] from a to b; on the adhesive limit
1/2 k_c (a^2 - b^2) - 1/2 k_c^2 [b^2/k_2(b) - a^2/k_2(a)]); a closed load-unload cycle
dissipates the area of its force-overlap loop.  Damping as ``hm_contact``; the slip as
``hm_contact`` (the limit force times the slip length) plus, where the limit fell since the
last step, the elastic energy the spring loses in being shortened to the new limit.

Sign convention (the engine's, docs/dem.md): F_N compression positive; F_T, M_R, M_to along the
relative displacement/rotation of j with respect to i that loaded them.

:func:`luding_contact` is the kernel (forces, dissipation per mechanism, stored energy per DOF
and its change); :func:`luding_step` is the engine's step (the law interface of
:mod:`adhesio.dem.laws.base`): the dashpots' dissipation in ``W_damp`` and the work done on
the contact per DOF in ``W_n, W_t, W_r, W_w``, with :func:`luding_stored_energy` sampled by the
engine, so that plastic, slip and twisting dissipation are booked per DOF and the energy left
in a row the engine resets is booked as dissipated.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .hertz_mindlin import advance_in_plane, cap_total

# ---- parameter row of one pair
LU_K1 = 0     # loading stiffness k_1 [N/m]
LU_KP = 1     # maximal unloading stiffness k_p = k2_max [N/m]
LU_KC = 2     # adhesion stiffness k_c [N/m]
LU_DPR = 3    # delta_p / R* = 2 phi_f k_p/(k_p - k_1) [-] (0: k_p = k_1, no plastic branch)
LU_GN = 4     # normal viscous damping gamma_n [kg/s]
LU_KT = 5     # tangential stiffness k_t [N/m]
LU_GT = 6     # tangential viscous damping gamma_t [kg/s]
LU_MU = 7     # Coulomb friction coefficient mu [-]
LU_KR = 8     # rolling stiffness k_r [N/m]
LU_GR = 9     # rolling viscous damping gamma_r [kg/s]
LU_MUR = 10   # rolling friction coefficient mu_r [-]
LU_KO = 11    # twisting stiffness k_o [N/m]
LU_GO = 12    # twisting viscous damping gamma_o [kg/s]
LU_MUO = 13   # twisting friction coefficient mu_o [-]
LU_PHI = 14   # plastic flow limit phi_f [-] (recorded; the kernel reads LU_DPR)
LU_NPARAM = 15

# ---- history row (flat: this contact's columns are hist[row + LH_*])
LH_OVERLAP = 0   # overlap delta of the last step [m]
LH_FORCE = 1     # normal force F_N of the last step [N] (damping included)
LH_STATE = 2     # branch code (ST_*)
LH_DMAX = 3      # delta_max of the current branch [m] (<= delta_p)
LH_S = 4         # tangential spring s (3) [m]
LH_XR = 7        # rolling displacement xi_r (3) [m]
LH_XO = 10       # twisting displacement xi_o [m]
LU_NHIST = 11

# ---- branch codes (history column LH_STATE)
ST_APART = 0
ST_LOADING = 1    # virgin loading on k_1 delta
ST_ELASTIC = 2    # unloading/reloading on k_2 (delta - delta_0), delta <= delta_max
ST_ADHESIVE = 3   # the adhesive limit -k_c delta (delta_max reduced)
ST_LIMIT = 4      # beyond the plastic flow limit, delta > delta_p: elastic on k_p
STATE_NAMES = ("apart", "loading", "elastic", "adhesive", "plastic-limit")

# ---- results of luding_contact (luding_step packs them into the 16 of adhesio.dem.laws.base)
NOUT = 21
OUT_DAMP = 8       # dissipated by the dashpots [J]
OUT_SLIP_T = 9     # dissipated by tangential slip [J]
OUT_SLIP_R = 10    # dissipated by rolling slip [J]
OUT_SLIP_O = 11    # dissipated by twisting slip [J]
OUT_PLASTIC = 12   # dissipated plastically (normal hysteresis) [J]
OUT_E = 13         # stored energy after the step, normal, tangential, rolling, twisting (4) [J]
OUT_DE = 17        # change of the stored energy over the step, same order (4) [J]


def luding_parameters(k1, k2_max, kc, phi_f, mu, kt, gamma_n=0.0, gamma_t=0.0, kr=0.0, gamma_r=0.0,
                      mu_r=0.0, ko=0.0, gamma_o=0.0, mu_o=0.0) -> np.ndarray:
    """Parameter row of a pair (SI; values already validated and mixed)."""
    p = np.zeros(LU_NPARAM)
    p[LU_K1], p[LU_KP], p[LU_KC] = k1, k2_max, kc
    p[LU_DPR] = 2.0 * phi_f * k2_max / (k2_max - k1) if k2_max > k1 else 0.0
    p[LU_GN], p[LU_KT], p[LU_GT], p[LU_MU] = gamma_n, kt, gamma_t, mu
    p[LU_KR], p[LU_GR], p[LU_MUR] = kr, gamma_r, mu_r
    p[LU_KO], p[LU_GO], p[LU_MUO] = ko, gamma_o, mu_o
    p[LU_PHI] = phi_f
    return p


# ------------------------------------------------------------------ closed forms (Luding 2008, Sect. 2)
@njit(cache=True, error_model="numpy", fastmath=True, inline="always")
def unloading_stiffness(k1, kp, dp, dmax):
    """k_2(delta_max) = k_1 + (k_p - k_1) delta_max/delta_p, k_p for delta_max >= delta_p [N/m]."""
    if dmax >= dp:
        return kp
    return k1 + (kp - k1) * (dmax / dp)


@njit(cache=True, error_model="numpy", fastmath=True)
def plastic_limit(k1, kp, phi_f, reff):
    """delta_p = k_p/(k_p - k_1) phi_f d_eff, d_eff = 2 R* [m] (k_p > k_1)."""
    return kp / (kp - k1) * phi_f * 2.0 * reff


@njit(cache=True, error_model="numpy", fastmath=True)
def force_free_overlap(k1, k2, dmax):
    """delta_0 = (1 - k_1/k_2) delta_max [m]."""
    return (1.0 - k1 / k2) * dmax


@njit(cache=True, error_model="numpy", fastmath=True)
def min_overlap(k1, k2, kc, dmax):
    """delta_min = (k_2 - k_1)/(k_2 + k_c) delta_max [m]: where unloading from delta_max meets the
    adhesive limit; the largest tension of the branch is -k_c delta_min."""
    return (k2 - k1) / (k2 + kc) * dmax


@njit(cache=True, error_model="numpy", fastmath=True, inline="always")
def normal_force(k1, kp, kc, dp, h_old, m_old, h):
    """The hysteretic normal force after a monotonic move of the overlap from ``h_old`` to ``h``
    with delta_max = ``m_old`` before it; ``dp`` = delta_p (<= 0: k_p = k_1, linear elastic).

    Returns (f [N], delta_max after [m], branch code, plastic dissipation of the move [J],
    stored energy after [J]).  ``h <= 0``: detached (f = 0, delta_max = 0, the dissipation of
    the path down to delta = 0)."""
    if dp <= 0.0:  # no plastic branch: f = k_1 delta, elastic and non-adhesive
        if h <= 0.0:
            return 0.0, 0.0, ST_APART, 0.0, 0.0
        f = k1 * h
        st = ST_LOADING if h >= m_old else ST_ELASTIC
        return f, max(h, m_old), st, 0.0, 0.5 * f * h
    k2o = unloading_stiffness(k1, kp, dp, m_old)
    if h >= h_old:
        # loading: elastic along k_2(m_old) up to m_old, then the virgin branch to delta_p,
        # then elastic on k_p
        if h <= 0.0:  # a fresh row not yet touching
            return 0.0, 0.0, ST_APART, 0.0, 0.0
        if m_old < dp and h > m_old:
            a = max(m_old, h_old)
            b = min(h, dp)
            w_pl = 0.5 * k1 * (kp - k1) / dp * (b * b * b / unloading_stiffness(k1, kp, dp, b)
                                               - a * a * a / unloading_stiffness(k1, kp, dp, a))
            k2 = unloading_stiffness(k1, kp, dp, b)
            if h <= dp:
                f = k1 * h
                return f, h, ST_LOADING, w_pl, 0.5 * f * f / k2
            f = kp * h - (kp - k1) * dp
            return f, dp, ST_LIMIT, w_pl, 0.5 * f * f / kp
        f = k2o * h - (k2o - k1) * m_old
        st = ST_LIMIT if h > dp else ST_ELASTIC
        return f, m_old, st, 0.0, 0.5 * f * f / k2o
    # unloading: elastic along k_2(m_old) down to delta_min, then the adhesive limit to delta = 0
    dmin = (k2o - k1) / (k2o + kc) * m_old
    if h >= dmin:
        f = k2o * h - (k2o - k1) * m_old
        st = ST_LIMIT if h > dp else ST_ELASTIC
        return f, m_old, st, 0.0, 0.5 * f * f / k2o
    a = min(h_old, dmin)
    ea = 0.5 * kc * kc * a * a / k2o
    if h <= 0.0:
        return 0.0, 0.0, ST_APART, 0.5 * kc * a * a + ea, 0.0
    # delta_max of the k_2 branch through (h, -k_c h), k_2 = k_2(delta_max) (< delta_p)
    c = (k1 + kc) * dp / (kp - k1)
    m = 0.5 * h + math.sqrt(0.25 * h * h + c * h)
    m = min(m, m_old)
    k2 = unloading_stiffness(k1, kp, dp, m)
    f = -kc * h
    eb = 0.5 * f * f / k2
    return f, m, ST_ADHESIVE, 0.5 * kc * (a * a - h * h) - (eb - ea), eb


# ------------------------------------------------------------------ the springs
@njit(cache=True, error_model="numpy", fastmath=True, inline="always")
def _spring3(hist, o, k, g, cap, cap_old, nx, ny, nz, ux, uy, uz, dt):
    """A Coulomb-capped spring-dashpot on a displacement vector in the contact plane, stored at
    hist[o:o+3]: rotated into the current plane (length kept), advanced by u dt, the spring cut
    to |k x| <= cap (the cut is the slip), then the dashpot part cut where |k x + g u| > cap.

    The slip's dissipation is that of the move under the larger of the last step's limit
    ``cap_old`` and ``cap`` (the limit force times the slip length, as ``hm_contact``), plus,
    where the limit fell, the elastic energy the spring loses in being shortened from there to
    the new limit (``hm_contact`` books the slip length only, which loses that energy from
    the ledger when the load falls).  Returns (F (3), slip dissipation, damping dissipation,
    stored energy)."""
    sx, sy, sz = advance_in_plane(hist, o, nx, ny, nz, ux, uy, uz, dt)
    s2 = sx * sx + sy * sy + sz * sz
    w_slip = 0.0
    if k * k * s2 > cap * cap:
        sm = math.sqrt(s2)
        c1 = max(cap, cap_old)
        if k * sm > c1:  # slides at the larger limit ...
            w_slip = c1 * (sm - c1 / k)
            sm = c1 / k
        if c1 > cap:  # ... and is shortened to the new one
            w_slip += 0.5 * (k * sm * sm - cap * cap / k)
        f = cap / (k * math.sqrt(s2))
        sx *= f
        sy *= f
        sz *= f
        s2 *= f * f
    Fx, Fy, Fz, w_damp = cap_total(sx, sy, sz, k, g, ux, uy, uz, cap, dt)
    hist[o] = sx
    hist[o + 1] = sy
    hist[o + 2] = sz
    return Fx, Fy, Fz, w_slip, w_damp, 0.5 * k * s2


@njit(cache=True, error_model="numpy", fastmath=True, inline="always")
def _spring1(hist, o, k, g, cap, cap_old, u, dt):
    """:func:`_spring3` for a scalar displacement (twisting) at hist[o]."""
    s = hist[o] + u * dt
    w_slip = 0.0
    if abs(k * s) > cap:
        sm = abs(s)
        c1 = max(cap, cap_old)
        if k * sm > c1:
            w_slip = c1 * (sm - c1 / k)
            sm = c1 / k
        if c1 > cap:
            w_slip += 0.5 * (k * sm * sm - cap * cap / k)
        s *= cap / (k * abs(s))
    F = k * s + g * u
    if abs(F) > cap:
        F = math.copysign(cap, F)
        w_damp = (F - k * s) * u * dt
    else:
        w_damp = g * u * u * dt
    hist[o] = s
    return F, w_slip, w_damp, 0.5 * k * s * s


# ------------------------------------------------------------------ the contact
@njit(cache=True, error_model="numpy", fastmath=True, inline="always")
def luding_contact(tab, q, hist, row, h, reff, nx, ny, nz, vn, vtx, vty, vtz, wrx, wry, wrz, wrn, dt):
    """One contact over one step with its full energy ledger; scalar in, scalar out.

    ``tab[q]`` the pair's parameter row (:func:`luding_parameters`), ``hist[row:row +
    LU_NHIST]`` the contact's history (updated; zeros: fresh); ``h`` the overlap [m] (``<= 0``:
    the contact is lost, the row is zeroed and the energy it still held, the plastic path down
    to delta = 0 and the springs, is dissipated); the rest as :func:`luding_step`.

    Returns 21 floats: (F_N, F_T (3), M_R (3), M_to; the dissipation of the step [J]: damping
    (all dashpots), tangential slip, rolling slip, twisting slip, plastic; the stored energy
    after the step [J]: normal, tangential, rolling, twisting; its change over the step [J],
    same order).  Per DOF, the work done on the contact is dissipation + change of stored
    energy (the normal work without the normal dashpot's, which is in the damping)."""
    k1 = tab[q, LU_K1]
    kp = tab[q, LU_KP]
    kc = tab[q, LU_KC]
    dp = tab[q, LU_DPR] * reff
    kt = tab[q, LU_KT]
    kr = tab[q, LU_KR]
    ko = tab[q, LU_KO]
    h_old = hist[row + LH_OVERLAP]
    m_old = hist[row + LH_DMAX]
    # the stored energies before the step (the old point lies on its k_2(m_old) branch; the
    # scratch row is not read)
    en_old, et_old, er_old, eo_old = luding_stored_energy(tab, q, hist, hist, row, reff)
    s0 = row + LH_S
    r0 = row + LH_XR
    fel, m, st, w_pl, en = normal_force(k1, kp, kc, dp, h_old, m_old, h)
    if h <= 0.0:
        for k in range(LU_NHIST):
            hist[row + k] = 0.0
        return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                0.0, et_old, er_old, eo_old, w_pl, 0.0, 0.0, 0.0, 0.0,
                -en_old, -et_old, -er_old, -eo_old)
    gn = tab[q, LU_GN]
    Fn = fel + gn * vn
    w_damp = gn * vn * vn * dt
    load = max(Fn + kc * h, 0.0)  # Luding's adhesion-augmented friction load f_n + k_c delta
    load_old = max(hist[row + LH_FORCE] + kc * h_old, 0.0)  # the last step's (0: fresh)
    Ftx, Fty, Ftz, w_t, wd, et = _spring3(hist, s0, kt, tab[q, LU_GT], tab[q, LU_MU] * load,
                                          tab[q, LU_MU] * load_old, nx, ny, nz, vtx, vty, vtz, dt)
    w_damp += wd
    Mrx = Mry = Mrz = 0.0
    w_r = 0.0
    er = 0.0
    if kr > 0.0 or tab[q, LU_GR] > 0.0:
        frx, fry, frz, w_r, wd, er = _spring3(hist, r0, kr, tab[q, LU_GR], tab[q, LU_MUR] * load,
                                              tab[q, LU_MUR] * load_old, nx, ny, nz,
                                              reff * wrx, reff * wry, reff * wrz, dt)
        Mrx, Mry, Mrz = reff * frx, reff * fry, reff * frz
        w_damp += wd
    Mto = 0.0
    w_o = 0.0
    eo = 0.0
    if ko > 0.0 or tab[q, LU_GO] > 0.0:
        fto, w_o, wd, eo = _spring1(hist, row + LH_XO, ko, tab[q, LU_GO], tab[q, LU_MUO] * load,
                                    tab[q, LU_MUO] * load_old, reff * wrn, dt)
        Mto = reff * fto
        w_damp += wd
    hist[row + LH_OVERLAP] = h
    hist[row + LH_FORCE] = Fn
    hist[row + LH_STATE] = st
    hist[row + LH_DMAX] = m
    return (Fn, Ftx, Fty, Ftz, Mrx, Mry, Mrz, Mto,
            w_damp, w_t, w_r, w_o, w_pl, en, et, er, eo,
            en - en_old, et - et_old, er - er_old, eo - eo_old)


@njit(cache=True, error_model="numpy", fastmath=True, inline="always")
def luding_step(tab, q, sc, hist, row, live, h, reff, meff, nx, ny, nz, vn,
                vtx, vty, vtz, wrx, wry, wrz, wrn, dt):
    """The engine's step (:mod:`adhesio.dem.laws.base`): :func:`luding_contact`, reported as
    the dashpots' dissipation (``W_damp``) and the work done on the contact per DOF (``W_n``
    the hysteretic normal force's, ``W_t``, ``W_r``, ``W_w`` the springs', each = its slip or
    plastic dissipation + the change of its stored energy), with the stored energy sampled
    by :func:`luding_stored_energy` (``E_el`` = 0).  The engine's ledger then books plastic,
    slip and twisting dissipation per DOF, and energy left in a row it resets (a contact lost
    between two steps) as dissipated."""
    r = luding_contact(tab, q, hist, row, h, reff, nx, ny, nz, vn, vtx, vty, vtz, wrx, wry, wrz, wrn, dt)
    return (r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8], 0.0, 0.0, 0.0,
            r[12] + r[17], r[9] + r[18], r[10] + r[19], r[11] + r[20])


@njit(cache=True, error_model="numpy", fastmath=True, inline="always")
def luding_stored_energy(tab, q, sc, hist, row, reff):
    """Elastic energy stored in a contact's row, (normal, tangential, rolling, twisting) [J]:
    f^2/(2 k_2(delta_max)) of the hysteretic normal force f at the stored overlap, 1/2 k x^2
    of the springs."""
    k1 = tab[q, LU_K1]
    kp = tab[q, LU_KP]
    dp = tab[q, LU_DPR] * reff
    h = hist[row + LH_OVERLAP]
    m = hist[row + LH_DMAX]
    if dp > 0.0:
        k2 = unloading_stiffness(k1, kp, dp, m)
        f = k2 * h - (k2 - k1) * m
        en = 0.5 * f * f / k2
    else:
        en = 0.5 * k1 * h * h
    s0 = row + LH_S
    r0 = row + LH_XR
    et = 0.5 * tab[q, LU_KT] * (hist[s0] * hist[s0] + hist[s0 + 1] * hist[s0 + 1] + hist[s0 + 2] * hist[s0 + 2])
    er = 0.5 * tab[q, LU_KR] * (hist[r0] * hist[r0] + hist[r0 + 1] * hist[r0 + 1] + hist[r0 + 2] * hist[r0 + 2])
    eo = 0.5 * tab[q, LU_KO] * hist[row + LH_XO] * hist[row + LH_XO]
    return en, et, er, eo


__all__ = ["luding_contact", "luding_step", "luding_stored_energy", "luding_parameters", "normal_force", "unloading_stiffness",
           "plastic_limit", "force_free_overlap", "min_overlap", "LU_K1", "LU_KP", "LU_KC", "LU_DPR", "LU_GN",
           "LU_KT", "LU_GT", "LU_MU", "LU_KR", "LU_GR", "LU_MUR", "LU_KO", "LU_GO", "LU_MUO", "LU_PHI",
           "LU_NPARAM", "LH_OVERLAP", "LH_FORCE", "LH_STATE", "LH_DMAX", "LH_S", "LH_XR", "LH_XO", "LU_NHIST",
           "ST_APART", "ST_LOADING", "ST_ELASTIC", "ST_ADHESIVE", "ST_LIMIT", "STATE_NAMES", "NOUT",
           "OUT_DAMP", "OUT_SLIP_T", "OUT_SLIP_R", "OUT_SLIP_O", "OUT_PLASTIC", "OUT_E", "OUT_DE"]
