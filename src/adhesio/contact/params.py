"""The flat parameter vector that every contact kernel reads.

Kernels are numba-compiled and take plain float arrays, so a material pair is handed to them as
one float64 vector ``p``; the names below index it (numba freezes module-level integers into
compile-time constants, so ``p[R12]`` costs what a struct field would).  The DEM engine keeps
one such row per material pair in a 2D table.  Build it with :func:`contact_parameters`.
"""
from __future__ import annotations


import numpy as np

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
NPARAM = 16

ADHESION_LINEAR = 0.0
ADHESION_NONLINEAR = 1.0


def contact_parameters(material) -> np.ndarray:
    """The kernel parameter vector of a :class:`adhesio.material.TomasMaterial` (SI)."""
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
    if not np.all(np.isfinite(p)):
        bad = int(np.flatnonzero(~np.isfinite(p))[0])
        raise ValueError(f"contact parameter #{bad} is not finite: {p[bad]!r}")
    return p


__all__ = [n for n in dir() if n.isupper()] + ["contact_parameters"]
