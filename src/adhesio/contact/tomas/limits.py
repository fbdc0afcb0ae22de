"""Engineer's summary of a contact pre-consolidated by a normal force: the `adhesio limits` table.

:func:`limits_at` evaluates, for a contact loaded to F_N on the yield limit (the unloading
point U), its adhesion (Eqs. 16, 17), the unloading to A (Eqs. 7, 11-13), and the limits,
limit displacements and initial stiffnesses of the tangential, rolling and twisting laws
(Eqs. 21-51) -- each through the library's own kernels.  SI units throughout.
"""
from __future__ import annotations

import math

import numpy as np

from ...errors import ParameterError
from . import history as H
from . import kernels as K
from .adhesion import adhesion_force_linear, adhesion_force_nonlinear
from .normal import adhesion_limit_force, frozen_plastic_displacement, secant_unloading_stiffness
from .params import contact_parameters
from .rolling import initial_rolling_stiffness
from .tangential import initial_tangential_stiffness
from .twisting import initial_torsional_stiffness

MATERIAL_KEYS = ("r12", "E_star", "G", "G_star", "p_vdw", "kappa_p", "kappa", "kappa_A", "F_H0",
                 "h_yield", "F_N_yield", "mu_i")
POINT_KEYS = ("F_N", "F_H_linear", "F_H_nonlinear", "r_K", "h_U", "h_A", "F_A", "k_unload_secant",
              "F_T_C", "delta_C", "k_T0", "F_R_C", "M_R_C", "gamma_C", "k_R0", "M_to_C", "phi_C",
              "k_to0")

#: SI unit of every material field of :func:`material_table` ("1": dimensionless)
MATERIAL_UNITS = {"r12": "m", "E_star": "Pa", "G": "Pa", "G_star": "Pa", "p_vdw": "Pa",
                  "kappa_p": "1", "kappa": "1", "kappa_A": "1", "F_H0": "N", "h_yield": "m",
                  "F_N_yield": "N", "mu_i": "1"}
#: SI unit of every field of a :func:`limits_at` result
POINT_UNITS = {"F_N": "N", "F_H_linear": "N", "F_H_nonlinear": "N", "F_H_used": "N", "r_K": "m",
               "h_U": "m", "h_A": "m", "F_A": "N", "k_unload_secant": "N/m", "F_T_C": "N",
               "delta_C": "m", "k_T0": "N/m", "F_R_C": "N", "M_R_C": "N m", "gamma_C": "rad",
               "k_R0": "N", "M_to_C": "N m", "phi_C": "rad", "k_to0": "N m"}


def material_table(material) -> dict:
    """The material block of `adhesio limits --json` (SI)."""
    return {k: float(getattr(material, k)) for k in MATERIAL_KEYS}


def unloading_point(material, F_N):
    """(h_U, h_A, F_A) for unloading from the point U on the yield limit at force F_N.

    Below the yield force the contact is elastic: h_U from Eq. 3, h_A = 0, F_A = -F_H0 (R7)."""
    m = material
    if F_N >= m.F_N_yield:
        h_U = (F_N + m.F_H0) / (math.pi * m.r12 * m.p_f * (m.kappa_A - m.kappa_p))   # Eq. 7 inverted
        h_A, _ = frozen_plastic_displacement(h_U, m.h_yield, m.kappa, 0.0)             # Eq. 13
    else:
        h_U = (1.5 * (F_N + m.F_H0) / (m.E_star * math.sqrt(m.r12))) ** (2.0 / 3.0)   # Eq. 3 inverted
        h_A = 0.0
    F_A = adhesion_limit_force(h_A, m.r12, m.p_vdw, m.F_H0)                            # Eq. 11
    return h_U, float(h_A), float(F_A)


def limits_at(material, F_N) -> dict:
    """All quantities of a contact pre-consolidated to ``F_N`` on the yield limit.

    The Python form of ``adhesio limits``.  ``F_N`` may be an array: each field is then an
    array of its shape, one value per force.  ``F_H_linear`` is Eq. 17 and ``F_H_nonlinear``
    Eq. 16, both under reading R7: below the yield force the contact has no plastic flattening
    and both are F_H0.  ``F_H_used`` is the one the friction limits use (the material's
    ``adhesion_in_limits``).  :func:`range_warnings` says whether the result lies inside the
    model's assumptions; :func:`limits_table` attaches them.

    Parameters
    ----------
    material : TomasMaterial
        The contact pair.
    F_N : float or array_like
        Normal force at the unloading point U [N], at least -F_H0.

    Returns
    -------
    dict
        SI floats (arrays of the shape of ``F_N`` for an array; units in
        :data:`POINT_UNITS`): forces [N] ``F_N, F_H_linear, F_H_nonlinear, F_H_used, F_A, F_T_C, F_R_C``;
        lengths [m] ``r_K, h_U, h_A, delta_C``; angles [rad] ``gamma_C, phi_C``; moments [N m]
        ``M_R_C, M_to_C``; stiffnesses ``k_unload_secant, k_T0`` [N/m], ``k_R0`` [N],
        ``k_to0`` [N m].

    Raises
    ------
    ParameterError
        If ``F_N`` is not finite or is a tension beyond the jump-in force -F_H0.

    Examples
    --------
    >>> from adhesio import limestone, limits_at
    >>> round(limits_at(limestone(), 50e-9)["r_K"] * 1e9, 2)     # contact radius [nm]
    9.06
    >>> limits_at(limestone(), [20e-9, 50e-9])["F_H_linear"].shape
    (2,)
    """
    if np.ndim(F_N) > 0:
        F = np.asarray(F_N, dtype=float)
        rows = [limits_at(material, f) for f in F.ravel()]
        return {k: np.array([r[k] for r in rows]).reshape(F.shape) for k in rows[0]} if rows \
            else {k: np.zeros(F.shape) for k in POINT_UNITS}
    m = material
    F_N = float(F_N)
    if not math.isfinite(F_N):
        raise ParameterError("F_N", F_N, "a finite force")
    if F_N < -m.F_H0:
        raise ParameterError("F_N", F_N, f"[-F_H0, inf) = [{-m.F_H0:.4g} N, inf)",
                             "a contact cannot carry more tension than the jump-in force")
    p = contact_parameters(m)
    F_H_lin = float(adhesion_force_linear(F_N, m.F_H0, m.kappa)) if F_N >= m.F_N_yield else m.F_H0
    F_H_nl = float(adhesion_force_nonlinear(F_N, m))
    h_U, h_A, F_A = unloading_point(m, F_N)
    # the friction limits use the contact's history, exactly as the kernel does
    hist = H.new_history(1)[0]
    hist[H.NORMAL + H.N_HU] = h_U
    hist[H.NORMAL + H.N_FU] = F_N
    hist[H.NORMAL + H.N_HA] = h_A
    F_H = float(K.limit_adhesion(p, hist))
    F_H_, r_K, F_TC, delta_C, M_RC, gamma_C, M_toC, phi_C = K.friction_limits(p, F_N, F_H)
    k_sec = float(secant_unloading_stiffness(F_N, F_A, h_U, h_A)) if h_U > h_A else float("nan")
    return {
        "F_N": F_N, "F_H_linear": F_H_lin, "F_H_nonlinear": F_H_nl, "F_H_used": F_H,
        "r_K": float(r_K), "h_U": float(h_U), "h_A": h_A, "F_A": F_A, "k_unload_secant": k_sec,
        "F_T_C": float(F_TC), "delta_C": float(delta_C),
        "k_T0": float(initial_tangential_stiffness(m.G_tangential, r_K)),
        "F_R_C": float(M_RC / m.r), "M_R_C": float(M_RC), "gamma_C": float(gamma_C),
        "k_R0": float(initial_rolling_stiffness(F_N, F_H, m.G, m.nu, m.kappa_A, m.p_f)),
        "M_to_C": float(M_toC), "phi_C": float(phi_C),
        "k_to0": float(initial_torsional_stiffness(m.G, r_K)),
    }


#: r_K / r beyond which the small-contact assumption r_K << r (Hertz, Eqs. 2-3, 23) is left
RK_RATIO_LIMIT = 0.1
#: h_K,U / d beyond which the flattening is no longer small against the particle (h_K << d)
HK_RATIO_LIMIT = 0.01


def range_warnings(material, point) -> list[dict]:
    """Where a result of :func:`limits_at` leaves the range of the model's assumptions.

    The model is that of "stiff particles with soft contacts" (Tomas 2007, Sect. 2): the contact
    radius and the flattening are small against the particle (r_K << r, h_K << d), and the
    closed forms of the friction limits (Eqs. 24-51) assume a contact pre-consolidated on the
    yield limit.  The numbers are still computed outside that range (they are what the
    equations give), but they no longer describe a real contact.

    Parameters
    ----------
    material : TomasMaterial
        The contact pair.
    point : dict
        One result of :func:`limits_at` (SI).

    Returns
    -------
    list of dict
        One ``{"code": str, "message": str}`` per assumption left, in the order: ``r_K_vs_r``
        (r_K > 0.1 r; r_K > r is reported as such), ``h_K_vs_d`` (h_K,U > 0.01 d),
        ``elastic_contact`` (F_N below the yield force F_N,Y: no plastic flattening, so the
        adhesion is F_H0 by reading R7 and the load-dependent part of Eqs. 16-18 is absent),
        ``tension`` (F_N < 0: a contact in tension, limits about a pull-off state).  Empty if
        the result lies inside the model's range.
    """
    m = material
    out = []
    r, d = m.r, 2.0 * m.r
    r_K, h_U, F_N = point["r_K"], point["h_U"], point["F_N"]
    if r_K > RK_RATIO_LIMIT * r:
        what = "exceeds the particle radius" if r_K > r else f"is more than {RK_RATIO_LIMIT:g} r"
        out.append({"code": "r_K_vs_r",
                    "message": f"contact radius r_K = {r_K * 1e9:.4g} nm {what} ({r * 1e9:.4g} nm): "
                               "the model assumes r_K << r (small contacts, Eqs. 2, 3, 23)"})
    if h_U > HK_RATIO_LIMIT * d:
        what = "exceeds the particle diameter" if h_U > d else f"is more than {HK_RATIO_LIMIT:g} d"
        out.append({"code": "h_K_vs_d",
                    "message": f"flattening h_K,U = {h_U * 1e9:.4g} nm {what} ({d * 1e9:.4g} nm): "
                               "the model assumes h_K << d (stiff particles, soft contacts)"})
    if 0.0 <= F_N < m.F_N_yield:
        out.append({"code": "elastic_contact",
                    "message": f"F_N = {F_N * 1e9:.4g} nN is below the yield force F_N,Y = "
                               f"{m.F_N_yield * 1e9:.4g} nN: an elastic contact, F_H = F_H0 (R7); "
                               "Eq. 17 applies on the yield limit only"})
    if F_N < 0.0:
        out.append({"code": "tension",
                    "message": f"F_N = {F_N * 1e9:.4g} nN is tensile: the limits are those of a "
                               "contact held in tension, never pre-consolidated"})
    return out


def limits_table(material, forces) -> dict:
    """The whole ``adhesio limits --json`` document for a list of normal forces.

    Parameters
    ----------
    material : TomasMaterial
        The contact pair.
    forces : float or array_like
        Normal forces F_N [N], each the pre-consolidation force on the yield limit.

    Returns
    -------
    dict
        ``{"units": ..., "material": material_table(material), "points": [...]}``: one
        :func:`limits_at` dict per force, each with its ``"warnings"`` (:func:`range_warnings`);
        ``"units"`` states that every number is SI and names the unit of each field
        (``{"system": "SI", "material": MATERIAL_UNITS, "points": POINT_UNITS}``).
    """
    points = []
    for f in np.atleast_1d(forces):
        pt = limits_at(material, f)
        pt["warnings"] = range_warnings(material, pt)
        points.append(pt)
    units = {"system": "SI", "material": dict(MATERIAL_UNITS), "points": dict(POINT_UNITS)}
    return {"units": units, "material": material_table(material), "points": points}


__all__ = ["limits_at", "limits_table", "material_table", "unloading_point", "range_warnings",
           "MATERIAL_KEYS", "POINT_KEYS", "MATERIAL_UNITS", "POINT_UNITS", "RK_RATIO_LIMIT",
           "HK_RATIO_LIMIT"]
