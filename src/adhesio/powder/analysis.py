"""Stresses of an assembly and the powder-mechanics evaluation of shear tests.

Sign convention: compressive stress positive (soil and powder mechanics).

* :func:`love_weber` -- the Love-Weber stress tensor of a sample (with exclusions, a kinetic
  part, a velocity field and walls): :func:`adhesio.dem.engine.stress.love_weber`, where the equation
  and its conventions are written, re-exported here;
* :func:`fit_yield_locus` -- linear yield locus tau = tan(phi_i) sigma + tau_c, least squares
  through the shear-to-failure points (the Jenike/Schulze evaluation).
* :func:`evaluate_locus` -- Mohr circles of the consolidation stress sigma_1 (through the
  pre-shear point, tangent to the locus) and of the unconfined yield strength sigma_c
  (through the origin, tangent to the locus), the effective angle of internal friction phi_e
  (tangent from the origin to the sigma_1 circle), the steady-state angle phi_st =
  atan(tau_pre/sigma_pre), and ff_c = sigma_1/sigma_c.

Validity of a construction (:func:`construction_problems`).  A locus is *valid* only if

1. it is fitted through at least :data:`MIN_POINTS` = 3 shear-to-failure points (two points
   always lie on a line: nothing tells a yield locus from scatter);
2. the fit is good: coefficient of determination R^2 >= :data:`R2_MIN` = 0.9 (the line
   explains at least 90 % of the variance of tau over the points);
3. it rises (phi_i > 0); and
4. the pre-shear point lies on or below the locus, tau_pre <= tan(phi_i) sigma_pre + tau_c
   (otherwise no Mohr circle through it is tangent to the locus: sigma_1, sigma_2, phi_e and
   ff_c do not exist and are NaN).

An invalid locus keeps its fitted numbers for diagnosis, carries ``valid = False`` and its
``reasons``, and is excluded from every ensemble statistic (:mod:`adhesio.powder.ensemble`).
No substitute circle is ever drawn in its place.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..dem.engine.stress import love_weber
from ..errors import ParameterError


def coordination_number(sim, exclude=None, rattler_min: int = 0) -> float:
    """Mean number of touching (compressive or adhesive, live) particle contacts per particle,
    over particles not in ``exclude``; with ``rattler_min`` particles with fewer contacts are
    left out (mechanical coordination number)."""
    cl, st = sim.contacts, sim.state
    n = int(cl.n_active)
    live = cl.live[:n].astype(bool)
    i, j = cl.i[:n], cl.j[:n]
    pp = live & (j >= 0)
    ii, jj = i[pp], j[pp]
    d = st.x[jj] + sim.image_offset(cl.img[:n][pp]) - st.x[ii]
    touch = st.radius[ii] + st.radius[jj] - np.linalg.norm(d, axis=1) >= 0.0
    z = np.bincount(ii[touch], minlength=st.n) + np.bincount(jj[touch], minlength=st.n)
    keep = np.ones(st.n, bool) if exclude is None else ~exclude
    zz = z[keep]
    if rattler_min:
        zz = zz[zz >= rattler_min]
    return float(zz.mean()) if len(zz) else 0.0


# --------------------------------------------------------------------------- yield locus
#: fewest shear-to-failure points of a valid yield locus
MIN_POINTS = 3
#: smallest coefficient of determination R^2 of the locus fit of a valid locus
R2_MIN = 0.9


@dataclass(frozen=True)
class YieldLocus:
    """Linear yield locus tau = tan(phi_i) sigma + tau_c and what follows from it [Pa, deg]."""

    sigma_pre: float        # normal stress of pre-shear
    tau_pre: float          # steady-state shear stress of pre-shear
    phi_i: float            # angle of internal friction (slope of the locus) [deg]
    tau_c: float            # cohesion (intercept) [Pa]
    sigma_1: float          # major principal stress of the consolidation circle [Pa]
    sigma_2: float          # minor principal stress of the consolidation circle [Pa]
    sigma_c: float          # unconfined yield strength [Pa]
    phi_e: float            # effective angle of internal friction [deg]
    phi_st: float           # steady-state angle atan(tau_pre/sigma_pre) [deg]
    ff_c: float             # flow function sigma_1/sigma_c (inf for sigma_c <= 0)
    points: tuple           # ((sigma_sh, tau_sh), ...) the fitted points
    residual: float         # rms misfit of the fit [Pa]
    r2: float = float("nan")  # coefficient of determination of the fit (NaN below 3 points)
    valid: bool = True      # the construction is valid (module docstring)
    reasons: tuple = ()     # why not, one short sentence each

    def as_dict(self) -> dict:
        d = asdict(self)
        d["points"] = [list(p) for p in self.points]
        d["reasons"] = list(self.reasons)
        return d


def r_squared(sigma, tau, m: float, c: float) -> float:
    """Coefficient of determination 1 - SS_res/SS_tot of the line tau = m sigma + c through the
    points (NaN for fewer than three points, where a line always fits; 1 if tau is constant
    and the line passes through every point)."""
    s = np.asarray(sigma, float)
    t = np.asarray(tau, float)
    if s.size < 3:
        return float("nan")
    ss_res = float(np.sum((t - (m * s + c)) ** 2))
    ss_tot = float(np.sum((t - t.mean()) ** 2))
    if ss_tot == 0.0:
        return 1.0 if ss_res == 0.0 else float("-inf")
    return 1.0 - ss_res / ss_tot


def fit_yield_locus(sigma, tau) -> tuple[float, float, float]:
    """(tan phi_i, tau_c, rms residual) of a least-squares line through (sigma, tau) [Pa]."""
    s = np.asarray(sigma, float)
    t = np.asarray(tau, float)
    if s.shape != t.shape or s.size < 2 or not (np.all(np.isfinite(s)) and np.all(np.isfinite(t))):
        raise ParameterError("yield-locus points", list(zip(s.tolist(), t.tolist())),
                             "at least two finite (sigma, tau) points")
    if np.ptp(s) <= 0:
        raise ParameterError("yield-locus sigma", s.tolist(), "at least two different normal stresses")
    A = np.vstack([s, np.ones_like(s)]).T
    (m, c), *_ = np.linalg.lstsq(A, t, rcond=None)
    res = float(np.sqrt(np.mean((A @ [m, c] - t) ** 2)))
    return float(m), float(c), res


def mohr_consolidation(sigma_pre: float, tau_pre: float, m: float, c: float) -> tuple[float, float]:
    """(centre, radius) of the Mohr circle through (sigma_pre, tau_pre) tangent to tau = m sigma + c.

    Tangency: R = (s + c/m) sin(phi), phi = atan(m); through the point: (sigma_pre - s)^2 +
    tau_pre^2 = R^2.  The larger root is the consolidation circle (Schulze's convention).  When
    no such circle exists -- the locus does not rise (m <= 0) or the point lies above it --
    the result is (NaN, NaN): there is no consolidation circle, and none is substituted."""
    nan = (float("nan"), float("nan"))
    if not m > 0 or tau_pre > m * sigma_pre + c:
        return nan
    sphi = math.sin(math.atan(m))
    a0 = c / m
    # (sigma_pre - s)^2 + tau^2 = sphi^2 (s + a0)^2  ->  quadratic in s
    A = 1 - sphi ** 2
    B = -2 * sigma_pre - 2 * sphi ** 2 * a0
    C = sigma_pre ** 2 + tau_pre ** 2 - sphi ** 2 * a0 ** 2
    disc = B * B - 4 * A * C
    if disc < 0:
        return nan
    s = (-B + math.sqrt(disc)) / (2 * A)
    return s, sphi * (s + a0)


def unconfined_yield_strength(m: float, c: float) -> float:
    """sigma_c of the circle through the origin tangent to tau = m sigma + c: 2c cos(phi)/(1 - sin(phi))."""
    phi = math.atan(m)
    return 2 * c * math.cos(phi) / (1 - math.sin(phi))


def construction_problems(sigma_pre: float, tau_pre: float, m: float, c: float, n_points: int,
                          r2: float) -> list[str]:
    """Why the yield-locus construction is invalid (empty list: valid); the module docstring
    lists the rules."""
    out = []
    if n_points < MIN_POINTS:
        out.append(f"locus from {n_points} points (< {MIN_POINTS})")
    elif not r2 >= R2_MIN:
        out.append(f"poor fit: R^2 = {r2:.3g} < {R2_MIN}")
    if not m > 0:
        out.append(f"locus does not rise (phi_i = {math.degrees(math.atan(m)):.1f} deg)")
    elif tau_pre > m * sigma_pre + c:
        out.append(f"pre-shear point above its locus (tau_pre = {tau_pre:.4g} Pa > "
                   f"{m * sigma_pre + c:.4g} Pa on the locus): no consolidation circle")
    return out


def evaluate_locus(sigma_pre: float, tau_pre: float, sigma_sh, tau_sh) -> YieldLocus:
    """The evaluation of one yield locus (pre-shear point and shear-to-failure points), with
    its validity (:func:`construction_problems`); sigma_1, sigma_2, phi_e and ff_c are NaN
    where no consolidation circle exists."""
    m, c, res = fit_yield_locus(sigma_sh, tau_sh)
    r2 = r_squared(sigma_sh, tau_sh, m, c)
    problems = construction_problems(sigma_pre, tau_pre, m, c, len(np.atleast_1d(sigma_sh)), r2)
    s, R = mohr_consolidation(sigma_pre, tau_pre, m, c)
    sc = unconfined_yield_strength(m, c) if c > 0 else 0.0
    if math.isfinite(s) and s > 0:
        phi_e = math.degrees(math.asin(min(1.0, R / s)))
    else:
        phi_e = float("nan")
    s1 = s + R
    if not math.isfinite(s1):
        ff = float("nan")
    else:
        ff = s1 / sc if sc > 0 else math.inf
    return YieldLocus(sigma_pre=float(sigma_pre), tau_pre=float(tau_pre),
                      phi_i=math.degrees(math.atan(m)), tau_c=c, sigma_1=s1, sigma_2=s - R,
                      sigma_c=sc, phi_e=phi_e, phi_st=math.degrees(math.atan2(tau_pre, sigma_pre)),
                      ff_c=ff,
                      points=tuple((float(a), float(b)) for a, b in zip(sigma_sh, tau_sh)),
                      residual=res, r2=r2, valid=not problems, reasons=tuple(problems))


def flow_function_fit(sigma_1, sigma_c) -> tuple[float, float]:
    """(slope, intercept) of sigma_c = a sigma_1 + b (the linear flow function; ff_c -> 1/a)."""
    s1 = np.asarray(sigma_1, float)
    sc = np.asarray(sigma_c, float)
    if s1.size < 2:
        return float("nan"), float("nan")
    a, b = np.polyfit(s1, sc, 1)
    return float(a), float(b)


__all__ = ["love_weber", "coordination_number", "YieldLocus", "fit_yield_locus", "r_squared",
           "mohr_consolidation", "unconfined_yield_strength", "construction_problems",
           "evaluate_locus", "flow_function_fit", "MIN_POINTS", "R2_MIN"]
