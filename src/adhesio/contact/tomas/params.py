"""The flat parameter vector that every contact kernel reads.

Kernels are numba-compiled and take plain float arrays, so a material pair is handed to them as
one float64 vector ``p``; the names below index it (numba freezes module-level integers into
compile-time constants, so ``p[R12]`` costs what a struct field would).  The DEM engine keeps
one such row per material pair in a 2D table.  Build it with :func:`contact_parameters`.
"""
from __future__ import annotations

import math

import numpy as np

from . import rolling, tangential, twisting

R12 = 0        # median radius of contact curvature r_1,2 [m] (Eq. 2)
R_LEVER = 1    # lever arm of rolling resistance r [m] (Eqs. 35-37, R5, O7)
E_STAR = 2     # averaged elastic modulus E* [Pa] (Eq. 4)
G_TAN = 3      # modulus of the tangential law, G* or G [Pa] (Eqs. 19-27, R6b)
G_ROT = 4      # shear modulus G of rolling and twisting [Pa] (Eqs. 31-51, R6a)
NU = 5         # Poisson ratio of rolling [-] (Eqs. 31-34)
F_H0 = 6       # adhesion force of the rigid contact [N], positive (Eq. 1)
A0 = 7         # separation a_F=0 [m]
P_F = 8        # micro-yield strength p_f [Pa]
KAPPA_A = 9    # elastic-plastic contact area coefficient [-] (Eq. 8)
KAPPA_P = 10   # plastic repulsion coefficient [-] (Eq. 10)
KAPPA = 11     # contact consolidation coefficient [-] (Eq. 18)
MU = 12        # Coulomb friction coefficient mu_i [-]
H_F = 13       # centre approach at yield h_K,f [m] (Eq. 5)
F_Y = 14       # normal force at yield [N] (Eq. 7 at Y)
ADHESION = 15  # adhesion in the friction limits: 0 = linear Eq. 17, 1 = non-linear Eq. 16 (O2)
# derived (the kernel's friction limits without divisions).  With adhesio's contact radius
# r_K^2 = (F_N + F_H)/(pi kappa_A p_f) (Eqs. 23/24, O3) every limit displacement is a constant
# times r_K or a constant: delta_C,H = 3 pi mu kappa_A p_f r_K/(8 G_T) (Eqs. 25/26),
# gamma_C,H = 3 (4 - 3 nu) pi kappa_A p_f r_K/(16 G r) (Eq. 34), phi_C,H of Eq. 51
RK2_PER_F = 16      # r_K^2 / (F_N + F_H) = 1/(pi kappa_A p_f) [m^2/N]
DELTA_RK = 17       # delta_C,H / r_K [-]
GAMMA_RK = 18       # gamma_C,H / r_K [rad/m]  (~ 1/r: rescaled with the size)
PHI_C = 19          # phi_C,H [rad] (Eq. 51, independent of F_N)
INV_DELTA_RK = 20   # 1 / DELTA_RK
INV_GAMMA_RK = 21   # 1 / GAMMA_RK  (~ r)
INV_PHI_C = 22      # 1 / PHI_C
NPARAM = 23

ADHESION_LINEAR = 0.0
ADHESION_NONLINEAR = 1.0


def _inverse(x: float) -> float:
    """1/x, or 0 (the kernel's "no limit": the law is reset) where x is 0 or 1/x overflows
    (e.g. a subnormal mu_i: a limit ~1e-308 N is no limit)."""
    with np.errstate(over="ignore", divide="ignore"):
        y = np.float64(1.0) / np.float64(x)
    return float(y) if x > 0 and np.isfinite(y) else 0.0


def contact_parameters(material) -> np.ndarray:
    """The kernel parameter vector of a :class:`adhesio.material.TomasMaterial` (SI).

    Parameters
    ----------
    material : TomasMaterial
        The contact pair.
    """
    p = np.zeros(NPARAM)
    p[R12] = material.r12
    p[R_LEVER] = material.r
    p[E_STAR] = material.E_star
    p[G_TAN] = material.G_tangential
    p[G_ROT] = material.G
    p[NU] = material.nu
    p[F_H0] = material.F_H0
    p[A0] = material.a0
    p[P_F] = material.p_f
    p[KAPPA_A] = material.kappa_A
    p[KAPPA_P] = material.kappa_p
    p[KAPPA] = material.kappa
    p[MU] = material.mu_i
    p[H_F] = material.h_yield
    p[F_Y] = material.F_N_yield
    p[ADHESION] = ADHESION_LINEAR if material.adhesion_in_limits == "linear" else ADHESION_NONLINEAR
    # the limit displacements at r_K = 1 m, i.e. F_N + F_H = c, taken from the laws themselves
    # (each is linear in r_K or constant), so the equations are written once
    c = math.pi * material.kappa_A * material.p_f
    p[RK2_PER_F] = 1.0 / c
    p[DELTA_RK] = tangential.limit_displacement(                         # Eqs. 25, 26
        tangential.coulomb_limit(c, 0.0, material.mu_i), material.G_tangential, 1.0)
    p[GAMMA_RK] = rolling.critical_rolling_angle(c, 0.0, material.G, material.nu,  # Eq. 34
                                                 material.kappa_A, material.p_f, material.r)
    p[PHI_C] = twisting.critical_twist_angle_closed(material.mu_i, material.kappa_A,  # Eq. 51
                                                    material.p_f, material.G)
    p[INV_DELTA_RK] = _inverse(p[DELTA_RK])
    p[INV_GAMMA_RK] = _inverse(p[GAMMA_RK])
    p[INV_PHI_C] = _inverse(p[PHI_C])
    if not np.all(np.isfinite(p)):
        bad = int(np.flatnonzero(~np.isfinite(p))[0])
        raise ValueError(f"contact parameter #{bad} is not finite: {p[bad]!r}")
    return p


__all__ = [n for n in dir() if n.isupper()] + ["contact_parameters"]
