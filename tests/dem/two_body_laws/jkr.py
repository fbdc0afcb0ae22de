"""The two-body checks of jkr: the JKR curve, pull-off and neck, its friction load.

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

LAW = "jkr"

def check_jkr_curve(case, res, k, p):
    """JKR (J1, J2): the contact radius a of the history gives the overlap,
    d = a^2/R* - sqrt(2 pi w a/E), and the force, F = 4 E a^3/(3 R*) - sqrt(8 pi w E a^3);
    the value compared is the pair (d, F)."""
    E, G, R, m, a, b = _hm_pair(case, res)
    w = math.sqrt(a.adhesion_work * b.adhesion_work)
    s = res["stages"][k]
    rad = s["history"]["contact_radius"]
    d = rad * rad / R - math.sqrt(2 * math.pi * w * rad / E)
    F = 4 * E * rad ** 3 / (3 * R) - math.sqrt(8 * math.pi * w * E * rad ** 3)
    return np.array([_overlap(s), s["F_N"]]), np.array([d, F])


def check_jkr_pull_off(case, res, k, p):
    """JKR pull-off: the least force of the stage is F_c = -(3/2) pi w R* (J3)."""
    E, G, R, m, a, b = _hm_pair(case, res)
    w = math.sqrt(a.adhesion_work * b.adhesion_work)
    return res["stages"][k]["F_N_min"], -1.5 * math.pi * w * R


def check_jkr_neck(case, res, k, p):
    """JKR neck: live (state contact) at the stage's end iff the overlap is above the critical
    overlap d_c = -(3/4)(pi^2 w^2 R*/E^2)^(1/3) (J5); the value is 1 in contact, 0 apart."""
    E, G, R, m, a, b = _hm_pair(case, res)
    w = math.sqrt(a.adhesion_work * b.adhesion_work)
    dc = -0.75 * (math.pi ** 2 * w ** 2 * R / E ** 2) ** (1.0 / 3.0)
    s = res["stages"][k]
    return float(s["state"] == 1), float(s["overlap"] > dc)


def friction_load(case, res, k):
    """F_N + 3 pi sqrt(w_a w_b) R* (twice the JKR pull-off force)."""
    E, G, R, m, a, b = _hm_pair(case, res)
    return res["stages"][k]["F_N"] + 3 * math.pi * math.sqrt(a.adhesion_work * b.adhesion_work) * R
