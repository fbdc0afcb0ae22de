"""Time-step estimate: Rayleigh time and the stiffest contact branch.

* Rayleigh time of the smallest sphere of each material,
  T_R = pi r sqrt(rho/G) / (0.1631 nu + 0.8766), from the law's
  (:meth:`adhesio.dem.laws.base.ContactLaw.rayleigh_time`; none for a spring law without
  moduli);
* contact period of the stiffest branch, T_k = 2 pi sqrt(m*/k_max), for the smallest pair of
  each material pair present (particle-particle and particle-wall), k_max from the pair's law
  (:meth:`adhesio.dem.laws.base.ContactLaw.stiffness`), e.g.

  - Hertz-Mindlin: k_max = 2 E_eff sqrt(R* delta_max), the Hertz tangent at the overlap
    delta_max = ``max_overlap`` R*;
  - Tomas (2007): the Hertz unloading stiffness E* sqrt(r12 (h_U - h_A)) at the load
    F_max = ``max_normal_force`` (default 1000 F_H0), with h_U - h_A the elastic recovery of a
    Hertz contact under F_max + F_H0, (3 (F_max + F_H0) / (2 E* sqrt(r12)))^(2/3) (Eqs. 3, 12).

The stable limit is ``min(0.3 T_R, 0.2 T_k)`` (velocity Verlet is unstable beyond T_k/pi ~ 0.32 T_k
for a linear spring; 0.3 T_R is the usual upper end of DEM practice); the recommended step is
half of it.

:func:`estimate` also refuses particles too large for their pairs' interaction range
(:meth:`adhesio.dem.ContactModel.check_ranges`): it is the one check every Simulation runs on
its particles and model before the first step.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import laws as _laws

RAYLEIGH_FRACTION = 0.3
CONTACT_FRACTION = 0.2


def rayleigh_time(radius, density, G, nu):
    """Rayleigh time pi r sqrt(rho/G) / (0.1631 nu + 0.8766) [s]."""
    return math.pi * radius * math.sqrt(density / G) / (0.1631 * nu + 0.8766)


def _rayleigh(m, radius, density):
    """The law's Rayleigh time of a sphere of material ``m`` (a Rigid wrapper: its material's)."""
    if isinstance(m, _laws.Rigid):
        m = m.material
    return _laws.law_of(m).rayleigh_time(m, radius, density)


@dataclass(frozen=True)
class TimeStepEstimate:
    limit: float        # largest accepted dt [s]
    recommended: float  # dt used when none is given [s]
    rayleigh: float     # smallest Rayleigh time [s]
    contact: float      # smallest contact period of the stiffest branch [s]
    governed_by: str    # which criterion sets the limit

    def __str__(self):
        return (f"dt limit {self.limit:.4g} s (recommended {self.recommended:.4g} s; Rayleigh time "
                f"{self.rayleigh:.4g} s, stiffest contact period {self.contact:.4g} s; governed by "
                f"{self.governed_by})")


def estimate(state, model, walls=(), max_overlap=0.01, max_normal_force=None) -> TimeStepEstimate:
    """Stable and recommended time steps of a particle state under a contact model."""
    model.check_ranges(state, walls)
    mats = np.unique(state.material)
    r = state.radius
    rho = state.mass / (4.0 / 3.0 * math.pi * r ** 3)
    t_r = math.inf
    small = {}
    for a in mats:
        sel = state.material == a
        k = int(np.argmin(r[sel]))
        rr, mm = float(r[sel][k]), float(state.mass[sel][k])
        small[int(a)] = (rr, mm)
        t_r = min(t_r, float(_rayleigh(model.materials[a], r[sel][k], rho[sel][k])))
    pairs = []
    ms = sorted(small)
    for ia, a in enumerate(ms):
        for b in ms[ia:]:
            ra, ma = small[a]
            rb, mb = small[b]
            pairs.append((a, b, ra * rb / (ra + rb), ma * mb / (ma + mb)))
    for w in walls:
        for a in ms:
            ra, ma = small[a]
            pairs.append((a, int(w.material), ra, ma))
    t_k = math.inf
    for a, b, reff, meff in pairs:
        law = model.law(a, b)
        if law is None:
            continue
        k = law.stiffness(model.params[a, b], reff, meff, max_overlap, max_normal_force)
        if k > 0.0:  # a stiffness that underflows to 0 sets no contact limit (the inputs are refused elsewhere)
            t_k = min(t_k, 2.0 * math.pi * math.sqrt(meff / k))
    lim_r = RAYLEIGH_FRACTION * t_r
    lim_k = CONTACT_FRACTION * t_k
    limit = min(lim_r, lim_k)
    which = f"{RAYLEIGH_FRACTION:g} Rayleigh time" if lim_r <= lim_k else \
        f"{CONTACT_FRACTION:g} period of the stiffest contact branch"
    return TimeStepEstimate(limit, 0.5 * limit, t_r, t_k, which)


__all__ = ["rayleigh_time", "estimate", "TimeStepEstimate", "RAYLEIGH_FRACTION", "CONTACT_FRACTION"]
