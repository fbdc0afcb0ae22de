"""The two-body checks of tomas2007: Eqs. 1, 3, 7, 12-13, 15, 16, 25, 28, 37, 46.

Discovered by the shared two-body test (tests/dem/test_two_body.py), which runs this file
with ``tb`` set to itself (its helpers: ``_hm_pair``, ``_overlap``, ``_beta``, ``_speed``,
``_shear_since_contact``).  Declares: ``LAW`` (the registry name), the closed-form checks
``check_<kind>`` the case files name, and what the shared friction checks need of the law:
``friction_load(case, res, k)`` (the normal load of its friction limits) or its own
``coulomb``/``rolling_limit``/``twisting_limit(case, res, k) -> (got, want)``.
"""
from __future__ import annotations

import math

import numpy as np

tb = globals()["tb"]
_hm_pair, _overlap, _beta, _speed = tb._hm_pair, tb._overlap, tb._beta, tb._speed
_shear_since_contact = tb._shear_since_contact

LAW = "tomas2007"

def _tomas(res):
    m = res["materials"][0].material
    sim = res["sim"]
    r = sim.state.radius
    r12 = r[0] * r[1] / (r[0] + r[1])
    s = r12 / m.r12
    F_H0 = m.F_H0 * s
    hf = r12 * (3 * math.pi * m.p_f * (m.kappa_A - m.kappa_p) / (2 * m.E_star)) ** 2
    return {"r12": r12, "F_H0": F_H0, "E": m.E_star, "a0": m.a0, "p_f": m.p_f, "kappa_A": m.kappa_A,
            "kappa_p": m.kappa_p, "kappa": m.kappa_p / (m.kappa_A - m.kappa_p), "mu": m.mu_i,
            "h_f": hf, "linear": m.adhesion_in_limits == "linear"}


def _tomas_FH(res, s):
    """F_H of the friction limits: Eq. 17 at the stored F_N,U (linear) or Eq. 16 (exact)."""
    t = _tomas(res)
    hu = s["history"]["unload_overlap"]
    if hu <= t["h_f"]:
        return t["F_H0"]
    if t["linear"]:
        return (1 + t["kappa"]) * t["F_H0"] + t["kappa"] * s["history"]["unload_force"]
    return math.pi * t["r12"] * t["kappa_p"] * t["p_f"] * s["history"]["plastic_overlap"] + t["F_H0"]


def check_tomas_approach(case, res, k, p):
    """Tomas Eq. 1: F_N = -F_H0 a0^2/(a0 - h)^2 apart (h < 0)."""
    t = _tomas(res)
    h = _overlap(res["stages"][k])
    return res["stages"][k]["F_N"], -t["F_H0"] * t["a0"] ** 2 / (t["a0"] - h) ** 2


def check_tomas_elastic(case, res, k, p):
    """Tomas Eq. 3 (R1): F_N = 2/3 E* sqrt(r12 h^3) - F_H0 below yield (h <= h_K,f)."""
    t = _tomas(res)
    h = _overlap(res["stages"][k])
    assert 0 < h <= t["h_f"]
    return res["stages"][k]["F_N"], 2.0 / 3.0 * t["E"] * math.sqrt(t["r12"] * h ** 3) - t["F_H0"]


def check_tomas_yield(case, res, k, p):
    """Tomas Eq. 7: F_N = pi r12 p_f (kappa_A - kappa_p) h - F_H0 on the yield limit."""
    t = _tomas(res)
    h = _overlap(res["stages"][k])
    assert h > t["h_f"]
    return res["stages"][k]["F_N"], math.pi * t["r12"] * t["p_f"] * (t["kappa_A"] - t["kappa_p"]) * h - t["F_H0"]


def check_tomas_unload(case, res, k, p):
    """Tomas Eqs. 12-13: F_N = 2/3 E* sqrt(r12 (h - h_A)^3) - pi r12 kappa_p p_f h_A - F_H0,
    with h_A the fixed point h_A = h_U - (h_f (h_U + kappa h_A)^2)^(1/3) of the stored h_U
    (iterated here from 0); the pair (F_N, h_A of the history)."""
    t = _tomas(res)
    s = res["stages"][k]
    hu = s["history"]["unload_overlap"]
    ha = 0.0
    for _ in range(200):
        ha = hu - np.cbrt(t["h_f"] * (hu + t["kappa"] * ha) ** 2)
    h = _overlap(s)
    F = (2.0 / 3.0 * t["E"] * math.sqrt(t["r12"] * (h - ha) ** 3)
         - math.pi * t["r12"] * t["kappa_p"] * t["p_f"] * ha - t["F_H0"])
    return np.array([s["F_N"], s["history"]["plastic_overlap"]]), np.array([F, ha])


def check_tomas_pull_off(case, res, k, p):
    """Tomas pull-off at the adhesion limit A (Eqs. 11, 16): the stage ends at h = h_A, where
    F_N = -F_H = -(pi r12 kappa_p p_f h_A + F_H0), the least force of the unloading."""
    t = _tomas(res)
    s = res["stages"][k]
    ha = s["history"]["plastic_overlap"]
    want = -(math.pi * t["r12"] * t["kappa_p"] * t["p_f"] * ha + t["F_H0"])
    return np.array([s["F_N"], s["F_N_min"]]), np.array([want, want])


def check_tomas_detachment(case, res, k, p):
    """Tomas detachment beyond A (Eq. 15 with R2, R3): a = a0 + h_A - h,
    F_N = -F_H0 a0^2/a^2 - pi r12 kappa_p p_f h_A a0^3/a^3."""
    t = _tomas(res)
    s = res["stages"][k]
    ha = s["history"]["plastic_overlap"]
    a = t["a0"] + ha - _overlap(s)
    want = (-t["F_H0"] * t["a0"] ** 2 / a ** 2
            - math.pi * t["r12"] * t["kappa_p"] * t["p_f"] * ha * t["a0"] ** 3 / a ** 3)
    return s["F_N"], want


def _tomas_limits(res, s):
    """(F_N + F_H, r_K) of a stage end: r_K^2 = (F_N + F_H)/(pi kappa_A p_f) (Eq. 23)."""
    t = _tomas(res)
    fl = s["F_N"] + _tomas_FH(res, s)
    return fl, math.sqrt(fl / (math.pi * t["kappa_A"] * t["p_f"]))


def check_tomas_tangential(case, res, k, p):
    """Tomas first tangential loading (Eq. 28): F_T = F_T,C,H [1 - (1 - d/d_C,H)^(3/2)],
    F_T,C,H = mu_i (F_N + F_H) (Eq. 25), d_C,H = 3 F_T,C,H/(8 G_T r_K) (Eq. 26); along d."""
    t = _tomas(res)
    s = res["stages"][k]
    m = res["materials"][0].material
    fl, rk = _tomas_limits(res, s)
    ftc = t["mu"] * fl
    dc = 3.0 * ftc / (8.0 * m.G_tangential * rk)
    sv = _shear_since_contact(case, res, k)
    d = float(np.hypot(*sv))
    assert d < dc
    u = (sv[0] * res["t1"] + sv[1] * res["t2"]) / d
    return np.asarray(s["F_T_vec"]), ftc * (1.0 - (1.0 - d / dc) ** 1.5) * u


def coulomb(case, res, k):
    """|F_T| = mu_i (F_N + F_H) (Eq. 25)."""
    s = res["stages"][k]
    return s["F_T"], _tomas(res)["mu"] * (s["F_N"] + _tomas_FH(res, s))


def rolling_limit(case, res, k):
    """M_R,C,H = (F_N + F_H) r_K (Eq. 37)."""
    fl, rk = _tomas_limits(res, res["stages"][k])
    return res["stages"][k]["M_R"], fl * rk


def twisting_limit(case, res, k):
    """M_to,C,H = (2/3) mu_i (F_N + F_H) r_K (Eq. 46)."""
    s = res["stages"][k]
    fl, rk = _tomas_limits(res, s)
    return abs(s["M_to"]), 2.0 / 3.0 * _tomas(res)["mu"] * fl * rk
