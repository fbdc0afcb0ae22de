"""Tangential force of Tomas (2007), Eqs. 19-30: Mindlin partial slip with load-dependent friction.

``G_T`` is the modulus of the tangential law: G* of Eq. 20 as printed (default) or G (reading R6b,
a material option).  ``F_N`` is the current normal force and ``F_H`` the contact's adhesion
(which F_H is decision O1/O2 in docs/decisions.md).  Displacements [m],
forces [N].  All functions take floats or numpy arrays.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .branches import masing_branches


@njit(cache=True, error_model="numpy")
def virgin_curve(s):
    """Normalised first-loading curve of Eq. 28, f(s) = 1 - (1 - s)^(3/2), 0 <= s <= 1.

    Parameters
    ----------
    s : float
        Normalised displacement x/x_C, from 0 to 1 [-].
    """
    q = 1.0 - np.minimum(np.maximum(s, 0.0), 1.0)
    return 1.0 - q * np.sqrt(q)


@njit(cache=True, error_model="numpy")
def virgin_curve_inverse(y):
    """Inverse of :func:`virgin_curve`, s = 1 - (1 - y)^(2/3).

    Parameters
    ----------
    y : float
        Normalised force or moment X/X_C, from 0 to 1 [-].
    """
    q = 1.0 - np.minimum(np.maximum(y, 0.0), 1.0)
    return 1.0 - q ** (2.0 / 3.0)


@njit(cache=True, error_model="numpy")
def virgin_curve_integral(s):
    """Integral of f from 0 to s: s - 2/5 (1 - (1 - s)^(5/2)) (closed forms of the loop energy).

    Parameters
    ----------
    s : float
        Normalised displacement x/x_C, from 0 to 1 [-].
    """
    q = 1.0 - np.minimum(np.maximum(s, 0.0), 1.0)
    return (1.0 - q) - 0.4 * (1.0 - q * q * np.sqrt(q))


@njit(cache=True, error_model="numpy")
def tangential_stiffness(delta, delta_C, G_T, r_K):
    """Eq. 19: k_T,H = 4 G r_K (1 - delta/delta_C,H)^(1/2) [N/m] on first loading.

    Parameters
    ----------
    delta : float
        Tangential displacement [m].
    delta_C : float
        Tangential displacement at the Coulomb limit, delta_C,H [m].
    G_T : float
        Modulus of the tangential law, G* (Eq. 20, default) or G (reading R6b) [Pa].
    r_K : float
        Contact radius r_K [m].
    """
    return 4.0 * G_T * r_K * np.sqrt(np.maximum(1.0 - delta / delta_C, 0.0))


@njit(cache=True, error_model="numpy")
def initial_tangential_stiffness(G_T, r_K):
    """Eq. 21: k_T,H0 = 4 G r_K [N/m].

    Parameters
    ----------
    G_T : float
        Modulus of the tangential law, G* (Eq. 20, default) or G (reading R6b) [Pa].
    r_K : float
        Contact radius r_K [m].
    """
    return 4.0 * G_T * r_K


@njit(cache=True, error_model="numpy")
def linear_tangential_force(delta, G_T, r_K):
    """Eqs. 22/24: Hooke no-slip approximation F_T = 4 G r_K delta [N].

    Parameters
    ----------
    delta : float
        Tangential displacement [m].
    G_T : float
        Modulus of the tangential law, G* (Eq. 20, default) or G (reading R6b) [Pa].
    r_K : float
        Contact radius r_K [m].
    """
    return 4.0 * G_T * r_K * delta


@njit(cache=True, error_model="numpy")
def coulomb_limit(F_N, F_H, mu_i):
    """Eq. 25: F_T,C,H = mu_i (F_N + F_H) [N].

    Parameters
    ----------
    F_N : float
        Normal force, compression positive [N].
    F_H : float
        Load-dependent adhesion force F_H, a positive magnitude [N].
    mu_i : float
        Coulomb friction coefficient mu_i [-].
    """
    return mu_i * (F_N + F_H)


@njit(cache=True, error_model="numpy")
def limit_displacement(F_TC, G_T, r_K):
    """Eq. 26: displacement at the Coulomb limit, delta_C,H = 3 F_T,C,H / (8 G r_K) [m].

    Parameters
    ----------
    F_TC : float
        Coulomb limit of the tangential force F_T,C,H [N].
    G_T : float
        Modulus of the tangential law, G* (Eq. 20, default) or G (reading R6b) [Pa].
    r_K : float
        Contact radius r_K [m].
    """
    return 3.0 * F_TC / (8.0 * G_T * r_K)


@njit(cache=True, error_model="numpy")
def tangent_limit_displacement(F_TC, G_T, r_K):
    """Eq. 27: tangent limit of the linear law, delta_0,H = F_T,C,H / (4 G r_K) = delta_C,H / 1.5 [m].

    Parameters
    ----------
    F_TC : float
        Coulomb limit of the tangential force F_T,C,H [N].
    G_T : float
        Modulus of the tangential law, G* (Eq. 20, default) or G (reading R6b) [Pa].
    r_K : float
        Contact radius r_K [m].
    """
    return F_TC / (4.0 * G_T * r_K)


#: Eqs. 28-30 (the loading, unloading and reloading branches; R4: reload magnitudes)
first_loading_force, unloading_force, reloading_force = masing_branches(
    virgin_curve, "1 - (1 - s)^(3/2)", ("Eq. 28", "Eq. 29", "Eq. 30"), "F_T", "F_T,C,H",
    "delta", "delta_C,H", ("Tangential force", "Coulomb limit of the tangential force",
                           "Tangential displacement", "Tangential displacement at the Coulomb limit"),
    ("N", "m"), __name__, ("first_loading_force", "unloading_force", "reloading_force"))


__all__ = ["virgin_curve", "virgin_curve_inverse", "virgin_curve_integral", "tangential_stiffness",
           "initial_tangential_stiffness", "linear_tangential_force", "coulomb_limit",
           "limit_displacement", "tangent_limit_displacement", "first_loading_force",
           "unloading_force", "reloading_force"]
