"""Engineer's summary of a contact pre-consolidated by a normal force: the `adhesio limits` table.

:func:`limits_at` evaluates, for a contact loaded to F_N on the yield limit (the unloading
point U), its adhesion (Eqs. 16, 17), the unloading to A (Eqs. 7, 11-13), and the limits,
limit displacements and initial stiffnesses of the tangential, rolling and twisting laws
(Eqs. 21-51) -- each through the library's own kernels.  SI units throughout.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError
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
    """All quantities of a contact pre-consolidated to F_N [N] on the yield limit (SI dict).

    ``F_H_linear`` is Eq. 17 and ``F_H_nonlinear`` Eq. 16, both under reading R7: below the
    yield force the contact has no plastic flattening and both are F_H0.  ``F_H_used`` is the
    one the friction limits use (the material's ``adhesion_in_limits``)."""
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


def limits_table(material, forces) -> dict:
    """The whole `adhesio limits --json` document for a list of normal forces [N]."""
    return {"material": material_table(material),
            "points": [limits_at(material, f) for f in np.atleast_1d(forces)]}


__all__ = ["limits_at", "limits_table", "material_table", "unloading_point", "MATERIAL_KEYS",
           "POINT_KEYS"]
