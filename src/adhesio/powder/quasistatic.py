"""Quasi-static control: strain rates from a target inertial number, time step from the contacts.

The inertial number I = gamma_dot d sqrt(rho / p) compares the time a particle needs to rearrange
under the confining pressure p, d sqrt(rho/p), with the time of shear, 1/gamma_dot.  Flow is
quasi-static (rate-independent stresses) for I below about 1e-3 (GDR MiDi 2004; da Cruz et al.
2005).  The rate used by a stage is chosen from the stage's own pressure, and the I actually
reached is measured from the stresses and reported with every result (flagged above target).

Time step: the engine's estimate is bounded by 0.3 Rayleigh times.  The Rayleigh criterion is
meant for Hertz contacts whose overlap is a sizeable fraction of the radius; for micron-sized
limestone at kPa the overlaps are ~1e-5 of the radius and the only fast time scale is the
contact oscillation T_k = 2 pi sqrt(m*/k) of the stiffest branch (the engine's second
criterion).  :func:`contact_time_step` therefore takes a fraction of T_k at the largest
expected contact force; running it needs ``force=True`` when it exceeds the Rayleigh bound,
and the documentation (docs/powder.md) says so.
"""
from __future__ import annotations

import math

from ..errors import ParameterError

#: default target inertial number of the shear and compression stages
I_TARGET = 1e-3
#: the highest inertial number at which the rate check showed rate-independent stresses
#: (cohesionless spheres: the same steady-state friction at I = 1e-3 and 1e-2 within the seed
#: scatter, docs/validation.md (a)); a locus whose stages reached more is excluded from
#: ensembles (:func:`beyond_validated`), one between the target and this is flagged only
I_VALIDATED = 1e-2


def shear_rate(inertial_number: float, d: float, rho: float, p: float) -> float:
    """gamma_dot [1/s] giving inertial number I at pressure p [Pa], diameter d [m], density rho."""
    for name, v in (("inertial_number", inertial_number), ("d", d), ("rho", rho), ("p", p)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ParameterError(name, v, "(0, inf)")
    return inertial_number / (d * math.sqrt(rho / p))


def inertial_number(gamma_dot: float, d: float, rho: float, p: float) -> float:
    """I = gamma_dot d sqrt(rho/p) (inf for p <= 0)."""
    if p <= 0:
        return math.inf
    return abs(gamma_dot) * d * math.sqrt(rho / p)


def contact_time_step(sim_estimate_fn, fraction: float = 0.1) -> float:
    """``fraction`` of the stiffest contact period from an engine estimate (TimeStepEstimate)."""
    if not (0 < fraction <= 0.2):
        raise ParameterError("dt_fraction", fraction, "(0, 0.2] of the contact period")
    return fraction * sim_estimate_fn.contact


def flag(reached: float, target: float) -> str:
    """'' when the reached inertial number is at or below the target, else a short warning."""
    if reached <= target * (1 + 1e-9):
        return ""
    return f"I = {reached:.2g} above target {target:.2g}: not quasi-static"


def beyond_validated(reached) -> str:
    """'' when the reached inertial number is within the validated quasi-static range
    (<= :data:`I_VALIDATED`; unknown: ''), else the reason a locus is excluded."""
    try:
        reached = float(reached)
    except (TypeError, ValueError):
        return ""
    if reached == math.inf:
        return "not quasi-static: I unbounded (a stage without confining stress)"
    if math.isnan(reached) or reached <= I_VALIDATED * (1 + 1e-9):
        return ""
    return f"not quasi-static: I = {reached:.2g} above {I_VALIDATED:g}, the limit of the rate check"


__all__ = ["I_TARGET", "I_VALIDATED", "shear_rate", "inertial_number", "contact_time_step", "flag",
           "beyond_validated"]
