"""Rolling resistance of Tomas (2007), Eqs. 31-43 (readings R5: lever arm r; R6a: G = E/(2(1+nu))).

The resisting action is the rolling moment M_R = F_R r (Eqs. 41-43); F_R is the equivalent force
at the centre of mass (Eqs. 35-40).  Angles [rad], forces [N], moments [N m], ``k_R`` [N/rad]
(force per rolling angle, as the paper's Eq. 31).  All functions take floats or numpy arrays.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .branches import masing_branches

_PI = math.pi


@njit(cache=True, error_model="numpy")
def virgin_curve(s):
    """Normalised first-loading curve of Eqs. 38/41, f(s) = 1 - (1 - s)^3, 0 <= s <= 1.

    Parameters
    ----------
    s : float
        Normalised displacement x/x_C, from 0 to 1 [-].
    """
    q = 1.0 - np.minimum(np.maximum(s, 0.0), 1.0)
    return 1.0 - q * q * q


@njit(cache=True, error_model="numpy")
def virgin_curve_inverse(y):
    """Inverse of :func:`virgin_curve`, s = 1 - (1 - y)^(1/3).

    Parameters
    ----------
    y : float
        Normalised force or moment X/X_C, from 0 to 1 [-].
    """
    q = 1.0 - np.minimum(np.maximum(y, 0.0), 1.0)
    return 1.0 - np.cbrt(q)


@njit(cache=True, error_model="numpy")
def virgin_curve_integral(s):
    """Integral of f from 0 to s: s - (1 - (1 - s)^4)/4.

    Parameters
    ----------
    s : float
        Normalised displacement x/x_C, from 0 to 1 [-].
    """
    q = 1.0 - np.minimum(np.maximum(s, 0.0), 1.0)
    return (1.0 - q) - 0.25 * (1.0 - q * q * q * q)


@njit(cache=True, error_model="numpy")
def rolling_angle(delta1, r1, delta2, r2):
    """Eq. 32: relative rolling angle gamma = tan(delta1/r1) - tan(delta2/r2) [rad].

    Parameters
    ----------
    delta1 : float
        Tangential displacement of sphere 1 at the contact [m] (Eq. 32).
    r1 : float
        Radius of curvature of sphere 1 [m].
    delta2 : float
        Tangential displacement of sphere 2 at the contact [m] (Eq. 32).
    r2 : float
        Radius of curvature of sphere 2 [m].
    """
    return np.tan(delta1 / r1) - np.tan(delta2 / r2)


@njit(cache=True, error_model="numpy")
def initial_rolling_stiffness(F_N, F_H, G, nu, kappa_A, p_f):
    """Eq. 33: k_R,H0 = 16 G / (pi (4 - 3 nu)) (F_N + F_H)/(kappa_A p_f) = 16 G r_K^2/(4-3nu) [N].

    The paper writes (1 + kappa)(F_H0 + F_N), which is F_N + F_H with the linear F_H of Eq. 17.

    Parameters
    ----------
    F_N : float
        Normal force, compression positive [N].
    F_H : float
        Load-dependent adhesion force F_H, a positive magnitude [N].
    G : float
        Shear modulus G = E/(2(1 + nu)) [Pa] (R6a).
    nu : float
        Poisson ratio [-].
    kappa_A : float
        Elastic-plastic contact area coefficient kappa_A (Eq. 8) [-].
    p_f : float
        Plastic micro-yield strength p_f [Pa].
    """
    return 16.0 * G / (_PI * (4.0 - 3.0 * nu)) * (F_N + F_H) / (kappa_A * p_f)


@njit(cache=True, error_model="numpy")
def rolling_stiffness(gamma, gamma_C, F_N, F_H, G, nu, kappa_A, p_f):
    """Eq. 31: k_R,H = k_R,H0 (1 - gamma/gamma_C,H)^2 [N] on first loading.

    Parameters
    ----------
    gamma : float
        Rolling angle [rad].
    gamma_C : float
        Critical rolling angle gamma_C,H [rad].
    F_N : float
        Normal force, compression positive [N].
    F_H : float
        Load-dependent adhesion force F_H, a positive magnitude [N].
    G : float
        Shear modulus G = E/(2(1 + nu)) [Pa] (R6a).
    nu : float
        Poisson ratio [-].
    kappa_A : float
        Elastic-plastic contact area coefficient kappa_A (Eq. 8) [-].
    p_f : float
        Plastic micro-yield strength p_f [Pa].
    """
    q = np.maximum(1.0 - gamma / gamma_C, 0.0)
    return initial_rolling_stiffness(F_N, F_H, G, nu, kappa_A, p_f) * q * q


@njit(cache=True, error_model="numpy")
def rolling_force_limit(F_N, F_H, r_K, r):
    """Eq. 35: F_R,C,H = (r_K / r)(F_N + F_H) [N]; mu_R = r_K/r is the rolling friction coefficient.

    Parameters
    ----------
    F_N : float
        Normal force, compression positive [N].
    F_H : float
        Load-dependent adhesion force F_H, a positive magnitude [N].
    r_K : float
        Contact radius r_K [m].
    r : float
        Particle radius, the lever arm of rolling (R5) [m].
    """
    return r_K / r * (F_N + F_H)


@njit(cache=True, error_model="numpy")
def rolling_force_limit_linear(F_N, F_H0, kappa, kappa_A, p_f, r):
    """Eq. 36 with R5 (r instead of r12): F_R,C,H = sqrt((1+kappa)^3 (F_H0+F_N)^3/(pi r^2 p_f kappa_A)) [N].

    Parameters
    ----------
    F_N : float
        Normal force, compression positive [N].
    F_H0 : float
        Adhesion force of the rigid contact F_H0, a positive magnitude [N].
    kappa : float
        Elastic-plastic contact consolidation coefficient kappa (Eq. 18) [-].
    kappa_A : float
        Elastic-plastic contact area coefficient kappa_A (Eq. 8) [-].
    p_f : float
        Plastic micro-yield strength p_f [Pa].
    r : float
        Particle radius, the lever arm of rolling (R5) [m].
    """
    x = (1.0 + kappa) * (F_H0 + F_N)
    return np.sqrt(x * x * x / (_PI * r * r * p_f * kappa_A))


@njit(cache=True, error_model="numpy")
def rolling_moment_limit(F_N, F_H, r_K):
    """Eq. 37: M_R,C,H = F_R,C,H r = r_K (F_N + F_H) [N m].

    Parameters
    ----------
    F_N : float
        Normal force, compression positive [N].
    F_H : float
        Load-dependent adhesion force F_H, a positive magnitude [N].
    r_K : float
        Contact radius r_K [m].
    """
    return r_K * (F_N + F_H)


@njit(cache=True, error_model="numpy")
def critical_rolling_angle(F_N, F_H, G, nu, kappa_A, p_f, r):
    """Eq. 34 with R5: gamma_C,H = 3 (4 - 3 nu)/(16 G r) sqrt(pi kappa_A p_f (F_N + F_H)) [rad]
    = 3 F_R,C,H / k_R,H0 (the paper writes (1 + kappa)(F_N + F_H0) for F_N + F_H).

    Parameters
    ----------
    F_N : float
        Normal force, compression positive [N].
    F_H : float
        Load-dependent adhesion force F_H, a positive magnitude [N].
    G : float
        Shear modulus G = E/(2(1 + nu)) [Pa] (R6a).
    nu : float
        Poisson ratio [-].
    kappa_A : float
        Elastic-plastic contact area coefficient kappa_A (Eq. 8) [-].
    p_f : float
        Plastic micro-yield strength p_f [Pa].
    r : float
        Particle radius, the lever arm of rolling (R5) [m].
    """
    return 3.0 * (4.0 - 3.0 * nu) / (16.0 * G * r) * np.sqrt(_PI * kappa_A * p_f * np.maximum(F_N + F_H, 0.0))


#: Eqs. 38-40: the rolling resistance force's branches (R4: reload magnitudes)
first_loading_force, unloading_force, reloading_force = masing_branches(
    virgin_curve, "1 - (1 - s)^3", ("Eq. 38", "Eq. 39", "Eq. 40"), "F_R", "F_R,C,H", "gamma",
    "gamma_C,H", ("Rolling force", "Limit of the rolling resistance force", "Rolling angle",
                  "Critical rolling angle"), ("N", "rad"), __name__,
    ("first_loading_force", "unloading_force", "reloading_force"))
#: Eqs. 41-43: the rolling moment's branches, M_R = F_R r (R5)
first_loading_moment, unloading_moment, reloading_moment = masing_branches(
    virgin_curve, "1 - (1 - s)^3", ("Eq. 41", "Eq. 42", "Eq. 43"), "M_R", "M_R,C,H", "gamma",
    "gamma_C,H", ("Rolling moment", "Limit of the rolling moment", "Rolling angle",
                  "Critical rolling angle"), ("N m", "rad"), __name__,
    ("first_loading_moment", "unloading_moment", "reloading_moment"))


__all__ = ["virgin_curve", "virgin_curve_inverse", "virgin_curve_integral", "rolling_angle",
           "initial_rolling_stiffness", "rolling_stiffness", "rolling_force_limit",
           "rolling_force_limit_linear", "rolling_moment_limit", "critical_rolling_angle",
           "first_loading_force", "unloading_force", "reloading_force", "first_loading_moment",
           "unloading_moment", "reloading_moment"]
