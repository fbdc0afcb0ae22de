"""The two-body checks of luding: its branches, its springs and its friction limits.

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

LAW = "luding"


def _luding_pair(res):
    a, b = res["materials"]

    def H(x, y):
        return 2 * x * y / (x + y) if x + y > 0 else 0.0

    k1 = H(a.k1, b.k1)
    kp = max(H(a.k2_max, b.k2_max), k1)
    sim = res["sim"]
    r = sim.state.radius
    R = r[0] * r[1] / (r[0] + r[1])
    phi = 0.5 * (a.phi_f + b.phi_f)
    dp = kp / (kp - k1) * phi * 2 * R if kp > k1 else math.inf
    return {"k1": k1, "kp": kp, "kc": H(a.kc, b.kc), "dp": dp, "mu": 0.5 * (a.mu + b.mu),
            "mu_r": 0.5 * (a.mu_r + b.mu_r), "mu_o": 0.5 * (a.mu_o + b.mu_o), "R": R,
            "kt": H(a.k_t, b.k_t)}


def _luding_k2(lu, dmax):
    return lu["kp"] if dmax >= lu["dp"] else lu["k1"] + (lu["kp"] - lu["k1"]) * dmax / lu["dp"]


def check_luding_virgin(case, res, k, p):
    """Luding virgin loading: F = k_1 d, delta_max = d."""
    lu = _luding_pair(res)
    s = res["stages"][k]
    return np.array([s["F_N"], s["history"]["delta_max"]]), np.array([lu["k1"] * _overlap(s), _overlap(s)])


def check_luding_unload(case, res, k, p):
    """Luding unloading: F = k_2 (d - d_0), k_2 = k_1 + (k_p - k_1) d_max/d_p,
    d_0 = (1 - k_1/k_2) d_max, with d_max the largest overlap of the path (p['delta_max'])."""
    lu = _luding_pair(res)
    s = res["stages"][k]
    dmax = max(_overlap(st) for st in res["stages"][:k + 1])
    k2 = _luding_k2(lu, dmax)
    return s["F_N"], k2 * (_overlap(s) - (1 - lu["k1"] / k2) * dmax)


def check_luding_adhesive(case, res, k, p):
    """Luding pull-off: the unloading branch meets the adhesive limit at
    d_min = (k_2 - k_1)/(k_2 + k_c) d_max, the largest tension -k_c d_min (the stage ends
    there): the pair (F, least F of the stage)."""
    lu = _luding_pair(res)
    s = res["stages"][k]
    dmax = max(_overlap(st) for st in res["stages"][:k + 1])
    k2 = _luding_k2(lu, dmax)
    dmin = (k2 - lu["k1"]) / (k2 + lu["kc"]) * dmax
    return np.array([s["F_N"], s["F_N_min"]]), np.array([-lu["kc"] * dmin, -lu["kc"] * dmin])


def check_luding_adhesive_limit(case, res, k, p):
    """Luding adhesive limit: F = -k_c d."""
    lu = _luding_pair(res)
    s = res["stages"][k]
    return s["F_N"], -lu["kc"] * _overlap(s)


def check_linear_spring(case, res, k, p):
    """Luding tangential spring: F_T = k_t s (along s) below Coulomb's limit."""
    lu = _luding_pair(res)
    sv = _shear_since_contact(case, res, k)
    return np.asarray(res["stages"][k]["F_T_vec"]), lu["kt"] * (sv[0] * res["t1"] + sv[1] * res["t2"])


def friction_load(case, res, k):
    """F_N + k_c d (the adhesive branch's force at the overlap)."""
    s = res["stages"][k]
    return s["F_N"] + _luding_pair(res)["kc"] * _overlap(s)


def rolling_limit(case, res, k):
    """|M_R| = R* mu_r F_load."""
    lu = _luding_pair(res)
    return res["stages"][k]["M_R"], lu["mu_r"] * lu["R"] * friction_load(case, res, k)


def twisting_limit(case, res, k):
    """|M_to| = R* mu_o F_load."""
    lu = _luding_pair(res)
    return abs(res["stages"][k]["M_to"]), lu["R"] * lu["mu_o"] * friction_load(case, res, k)
