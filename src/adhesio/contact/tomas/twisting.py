"""Twisting (torsion) of Tomas (2007), Eqs. 44-54 (reading R6a: G = E/(2(1+nu))).

Deresiewicz-type partial slip about the contact normal.  Angles [rad], moments [N m],
stiffnesses [N m/rad].  All functions take floats or numpy arrays.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .branches import masing_branches


@njit(cache=True, error_model="numpy")
def virgin_curve(s):
    """Normalised first-loading curve of Eq. 49, f(s) = 4 [sqrt(3 s + 1) - 3 s/4 - 1], 0 <= s <= 1.

    Parameters
    ----------
    s : float
        Normalised displacement x/x_C, from 0 to 1 [-].
    """
    s = np.minimum(np.maximum(s, 0.0), 1.0)
    return 4.0 * (np.sqrt(3.0 * s + 1.0) - 0.75 * s - 1.0)


@njit(cache=True, error_model="numpy")
def virgin_curve_inverse(y):
    """Inverse of :func:`virgin_curve`, Eq. 48 normalised: s = 4/3 [1 - y/4 - sqrt(1 - y)].

    Parameters
    ----------
    y : float
        Normalised force or moment X/X_C, from 0 to 1 [-].
    """
    y = np.minimum(np.maximum(y, 0.0), 1.0)
    return 4.0 / 3.0 * (1.0 - 0.25 * y - np.sqrt(1.0 - y))


@njit(cache=True, error_model="numpy")
def virgin_curve_integral(s):
    """Integral of f from 0 to s: 4 [2/9 ((3s+1)^(3/2) - 1) - 3 s^2/8 - s].

    Parameters
    ----------
    s : float
        Normalised displacement x/x_C, from 0 to 1 [-].
    """
    s = np.minimum(np.maximum(s, 0.0), 1.0)
    t = 3.0 * s + 1.0
    return 4.0 * (2.0 / 9.0 * (t * np.sqrt(t) - 1.0) - 0.375 * s * s - s)


@njit(cache=True, error_model="numpy")
def torsional_stiffness(M_to, M_toC, G, r_K):
    """Eq. 44: k_to,H = 8 G r_K^3/3 [2 (1 - M_to/M_to,C,H)^(-1/2) - 1]^(-1) [N m/rad].

    Parameters
    ----------
    M_to : float
        Twisting moment [N m].
    M_toC : float
        Limit of the twisting moment M_to,C,H [N m].
    G : float
        Shear modulus G = E/(2(1 + nu)) [Pa] (R6a).
    r_K : float
        Contact radius r_K [m].
    """
    q = np.maximum(1.0 - M_to / M_toC, 1e-300)
    return 8.0 * G * r_K ** 3 / 3.0 / (2.0 / np.sqrt(q) - 1.0)


@njit(cache=True, error_model="numpy")
def initial_torsional_stiffness(G, r_K):
    """Eq. 45: k_to,H0 = 8 G r_K^3 / 3 [N m/rad] (r_K from Eq. 23 in the paper's closed form).

    Parameters
    ----------
    G : float
        Shear modulus G = E/(2(1 + nu)) [Pa] (R6a).
    r_K : float
        Contact radius r_K [m].
    """
    return 8.0 * G * r_K ** 3 / 3.0


@njit(cache=True, error_model="numpy")
def twisting_moment_limit(F_N, F_H, mu_i, r_K):
    """Eq. 46: M_to,C,H = 2/3 mu_i (F_N + F_H) r_K [N m].

    Parameters
    ----------
    F_N : float
        Normal force, compression positive [N].
    F_H : float
        Load-dependent adhesion force F_H, a positive magnitude [N].
    mu_i : float
        Coulomb friction coefficient mu_i [-].
    r_K : float
        Contact radius r_K [m].
    """
    return 2.0 / 3.0 * mu_i * (F_N + F_H) * r_K


@njit(cache=True, error_model="numpy")
def twist_angle(M_to, M_toC, phi_C):
    """Eq. 48 (closed form of Eq. 47): ``phi = 4/3 phi_C,H [(4 - M/M_C)/4 - sqrt(1 - M/M_C)]`` [rad].

    Parameters
    ----------
    M_to : float
        Twisting moment [N m].
    M_toC : float
        Limit of the twisting moment M_to,C,H [N m].
    phi_C : float
        Critical twist angle phi_C,H [rad].
    """
    return phi_C * virgin_curve_inverse(M_to / M_toC)


@njit(cache=True, error_model="numpy")
def critical_twist_angle(F_N, F_H, mu_i, G, r_K):
    """Eq. 50: phi_C,H = 3 mu_i (F_N + F_H) / (4 G r_K^2) [rad].

    Parameters
    ----------
    F_N : float
        Normal force, compression positive [N].
    F_H : float
        Load-dependent adhesion force F_H, a positive magnitude [N].
    mu_i : float
        Coulomb friction coefficient mu_i [-].
    G : float
        Shear modulus G = E/(2(1 + nu)) [Pa] (R6a).
    r_K : float
        Contact radius r_K [m].
    """
    return 3.0 * mu_i * (F_N + F_H) / (4.0 * G * r_K * r_K)


@njit(cache=True, error_model="numpy")
def critical_twist_angle_closed(mu_i, kappa_A, p_f, G):
    """Eq. 51: phi_C,H = 3 pi mu_i kappa_A p_f / (4 G), independent of F_N [rad].

    Parameters
    ----------
    mu_i : float
        Coulomb friction coefficient mu_i [-].
    kappa_A : float
        Elastic-plastic contact area coefficient kappa_A (Eq. 8) [-].
    p_f : float
        Plastic micro-yield strength p_f [Pa].
    G : float
        Shear modulus G = E/(2(1 + nu)) [Pa] (R6a).
    """
    return 3.0 * np.pi * mu_i * kappa_A * p_f / (4.0 * G)


#: Eqs. 49, 53, 54 (the loading, unloading and reloading branches; R4: reload magnitudes)
first_loading_moment, unloading_moment, reloading_moment = masing_branches(
    virgin_curve, "4 [sqrt(3 s + 1) - 3 s/4 - 1]", ("Eq. 49", "Eq. 53", "Eq. 54"), "M_to",
    "M_to,C,H", "phi", "phi_C,H", ("Twisting moment", "Limit of the twisting moment",
                                   "Twist angle", "Critical twist angle"),
    ("N m", "rad"), __name__, ("first_loading_moment", "unloading_moment", "reloading_moment"))


__all__ = ["virgin_curve", "virgin_curve_inverse", "virgin_curve_integral", "torsional_stiffness",
           "initial_torsional_stiffness", "twisting_moment_limit", "twist_angle",
           "critical_twist_angle", "critical_twist_angle_closed", "first_loading_moment",
           "unloading_moment", "reloading_moment"]
