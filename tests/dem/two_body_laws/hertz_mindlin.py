"""The two-body checks of hertz-mindlin: Hertz with damping, the adhesive tail, its friction load.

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

LAW = "hertz-mindlin"

def check_hertz(case, res, k, p):
    """Hertz (HM): F_N = 4/3 E_eff sqrt(R*) d^3/2 + eta_n v_n - F_0 (LIGGGHTS damping)."""
    E, G, R, m, a, b = _hm_pair(case, res)
    d = _overlap(res["stages"][k])
    e = 0.5 * (a.restitution + b.restitution)
    eta = 2.0 * math.sqrt(5.0 / 6.0) * _beta(e) * math.sqrt(2.0 * E * math.sqrt(R * d) * m)
    w = math.sqrt(a.adhesion_work * b.adhesion_work)
    want = 4.0 / 3.0 * E * math.sqrt(R) * d ** 1.5 + eta * _speed(case, k) - 2 * math.pi * w * R
    return res["stages"][k]["F_N"], want


def check_hm_tail(case, res, k, p):
    """HM adhesive tail apart: F_N = -F_0 (1 + d/h_0), F_0 = 2 pi sqrt(w_a w_b) R*."""
    E, G, R, m, a, b = _hm_pair(case, res)
    d = _overlap(res["stages"][k])
    F0 = 2 * math.pi * math.sqrt(a.adhesion_work * b.adhesion_work) * R
    h0 = 0.5 * (a.range + b.range)
    return res["stages"][k]["F_N"], -F0 * (1 + d / h0) if d > -h0 else 0.0


def friction_load(case, res, k):
    """F_N + F_0, F_0 = 2 pi sqrt(w_a w_b) R* (the DMT-type pull-off force)."""
    E, G, R, m, a, b = _hm_pair(case, res)
    return res["stages"][k]["F_N"] + 2 * math.pi * math.sqrt(a.adhesion_work * b.adhesion_work) * R
