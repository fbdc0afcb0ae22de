"""``luding``: Luding's hysteretic linear (elasto-plastic adhesive) law, the peer cohesive law.

The physics is :mod:`adhesio.contact.peers.luding` (S. Luding, Granular Matter 10 (2008) 235-246,
Sect. 2; MercuryDPM's ``LinearPlasticViscoelastic`` species): loading on k_1, unloading and
reloading on k_2(delta_max) up to k2_max at the plastic flow limit
delta_p = k2_max/(k2_max - k_1) phi_f 2 R*, the adhesive limit -k_c delta, viscous damping, a
tangential spring with Coulomb's limit on the adhesion-augmented load F_N + k_c delta, and
optional rolling and twisting springs.  This file declares it to the engine.

Mixing rule for unlike materials a, b: every stiffness and every dashpot by the harmonic mean
x_ab = 2 x_a x_b/(x_a + x_b), the friction coefficients and phi_f by the arithmetic mean.  A
material's k is the stiffness of a like contact, two equal halves 2 k in series (one per body,
as a Hertz contact's compliance is the sum of the bodies' (1 - nu^2)/E); an unlike contact puts
the halves 2 k_a and 2 k_b in series, which is the harmonic mean (MercuryDPM's rule for mixed
species too); a side without adhesion (k_c = 0) makes the pair non-adhesive.  k2_max >= k_1
holds for the mix whenever it holds for both materials.  A rigid wall (:class:`Rigid`): the
constants of a linear-spring law are pair constants, chosen by the user (for a collision time
and a restitution), not derived from moduli, so the pair law of the wall's material is used as
given (the mixing rule where it differs from the particles'); the wall's rigidity moves only the
contact point (r - delta instead of r - delta/2).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ...contact.peers.luding import (LH_DMAX, LH_S, LH_XO, LH_XR, LU_KC, LU_KO, LU_KP, LU_KR,
                                     LU_KT, LU_NHIST, LU_NPARAM, STATE_NAMES, luding_parameters,
                                     luding_step, luding_stored_energy)
from ...errors import ParameterError
from .base import HEADER, ContactLaw, HistoryField, SpecKey, check_fields, real, release_normal_work

#: E of a Luding material given without a modulus, per unit k_1 [Pa/(N/m)]: a modulus so small
#: that the time step's Rayleigh limit never applies (the law's own limit is the contact period
#: of its stiffest spring) while the overlap's split at a deformable wall follows the springs'
#: compliances 1/k_1
NO_MODULUS_PER_K1 = 1e-200


@dataclass(frozen=True)
class Luding:
    """A material of Luding's (2008) hysteretic linear contact law, SI.

    k1 [N/m] > 0 -- loading (virgin) stiffness;  k2_max [N/m] >= k1 -- the largest unloading
    stiffness, reached at the plastic flow limit (k2_max = k1: linear elastic, no adhesion);
    kc [N/m] >= 0 -- adhesion stiffness (the tensile limit -kc delta);
    phi_f [-] in (0, 1] -- plastic flow limit: delta_p = k2_max/(k2_max - k1) phi_f 2 R*;
    mu [-] >= 0 -- Coulomb friction on the load F_N + kc delta;
    kt [N/m] >= 0 -- tangential stiffness (default 2/7 k1: equal normal and tangential
    oscillation periods of a contact between homogeneous spheres);
    gamma_n, gamma_t [kg/s] >= 0 -- normal and tangential viscous damping (default 0);
    kr [N/m], gamma_r [kg/s], mu_r [-] >= 0 -- rolling spring on R* times the rolling angle,
    its dashpot and friction coefficient, |f_r| <= mu_r (F_N + kc delta) (default 0: off);
    ko [N/m], gamma_o [kg/s], mu_o [-] >= 0 -- the same for twisting (default 0: off);
    E [Pa] > 0, nu in (-1, 0.5] -- optional: the particles' elastic constants, used only for the
    time step's Rayleigh limit (default: none).  The overlap splits at a deformable wall as the
    springs' compliances 1/k1 (:meth:`LudingLaw.compliance`).
    """

    k1: float
    k2_max: float
    kc: float
    phi_f: float
    mu: float
    kt: float | None = None
    gamma_n: float = 0.0
    gamma_t: float = 0.0
    kr: float = 0.0
    gamma_r: float = 0.0
    mu_r: float = 0.0
    ko: float = 0.0
    gamma_o: float = 0.0
    mu_o: float = 0.0
    E: float | None = None
    nu: float = 0.0
    name: str = "luding"

    def __post_init__(self):
        # the ranges: the law's keys; k2_max's depends on k1 (its key's lower bound, 0, is
        # implied once k1 > 0 holds), so it is checked here, after k1
        k1 = float(LudingLaw.spec_key("k1").check(self.k1))
        real("k2_max", self.k2_max, k1, valid=f"[k1, inf) N/m, k1 = {k1!r}")
        check_fields(self, LudingLaw.spec_keys, own=("name", "k2_max"))
        if not isinstance(self.name, str):
            raise ParameterError("name", self.name, "a string")

    @property
    def k_t(self) -> float:
        """The tangential stiffness in use [N/m] (``kt``, or 2/7 k1)."""
        return 2.0 / 7.0 * float(self.k1) if self.kt is None else float(self.kt)

    def plastic_limit(self, r_eff: float) -> float:
        """delta_p = k2_max/(k2_max - k1) phi_f 2 R* [m] of a like pair (inf for k2_max = k1)."""
        if self.k2_max == self.k1:
            return math.inf
        return self.k2_max / (self.k2_max - self.k1) * self.phi_f * 2.0 * float(r_eff)

    def unloading_stiffness(self, delta_max: float, r_eff: float) -> float:
        """k_2(delta_max) of a like pair [N/m]."""
        dp = self.plastic_limit(r_eff)
        if delta_max >= dp:
            return float(self.k2_max)
        return self.k1 + (self.k2_max - self.k1) * delta_max / dp

    def pull_off_force(self, delta_max: float, r_eff: float) -> float:
        """Largest tension after loading to ``delta_max`` [N] (positive), k_c delta_min with
        delta_min = (k_2 - k_1)/(k_2 + k_c) delta_max (delta_max beyond delta_p: delta_p)."""
        m = min(float(delta_max), self.plastic_limit(r_eff))
        k2 = self.unloading_stiffness(m, r_eff)
        return self.kc * (k2 - self.k1) / (k2 + self.kc) * m


def _harmonic(x: float, y: float) -> float:
    return 2.0 * x * y / (x + y) if x + y > 0.0 else 0.0


class LudingLaw(ContactLaw):
    name = "luding"
    material = Luding
    history = HEADER + (
        HistoryField("delta_max", LH_DMAX, 1, "m",
                     "largest overlap of the current branch (<= delta_p; reduced on the adhesive limit)"),
        HistoryField("shear_displacement", LH_S, 3, "m", "tangential spring s"),
        HistoryField("rolling_displacement", LH_XR, 3, "m", "rolling spring xi_r = sum R* omega_r dt"),
        HistoryField("twisting_displacement", LH_XO, 1, "m", "twisting spring xi_o = sum R* omega_n dt"),
    )
    states = STATE_NAMES
    nparam = LU_NPARAM
    step = luding_step
    stored_energy = luding_stored_energy
    release = release_normal_work

    @classmethod
    def pack(cls, a, b, rigid_b=False):
        """:func:`adhesio.contact.peers.luding.luding_parameters` of the pair (the mixing rule in the
        module docstring); no interaction beyond contact (range 0)."""
        if a is b or a == b:
            return luding_parameters(a.k1, a.k2_max, a.kc, a.phi_f, a.mu, a.k_t, a.gamma_n, a.gamma_t,
                                     a.kr, a.gamma_r, a.mu_r, a.ko, a.gamma_o, a.mu_o), 0.0
        H = _harmonic
        k1 = H(a.k1, b.k1)
        kp = max(H(a.k2_max, b.k2_max), k1)
        row = luding_parameters(k1, kp, H(a.kc, b.kc), 0.5 * (a.phi_f + b.phi_f), 0.5 * (a.mu + b.mu),
                                H(a.k_t, b.k_t), H(a.gamma_n, b.gamma_n), H(a.gamma_t, b.gamma_t),
                                H(a.kr, b.kr), H(a.gamma_r, b.gamma_r), 0.5 * (a.mu_r + b.mu_r),
                                H(a.ko, b.ko), H(a.gamma_o, b.gamma_o), 0.5 * (a.mu_o + b.mu_o))
        return row, 0.0

    @classmethod
    def stiffness(cls, row, reff, meff, max_overlap, max_normal_force):
        """The stiffest spring, in units of the normal one for the pair's m*: k2_max, k_c (the
        adhesive limit's negative stiffness), 3.5 k_t (a tangential spring between homogeneous
        spheres: 1/m* + a_i^2/I_i + a_j^2/I_j = 3.5/m*), 2.5 k_r and 2.5 k_o (the rolling and
        twisting springs R*^2 k on a sphere at a rigid wall, R*^2/I = 2.5/m; a pair of equal
        spheres: 0.625)."""
        return max(row[LU_KP], row[LU_KC], 3.5 * row[LU_KT], 2.5 * row[LU_KR], 2.5 * row[LU_KO])

    @classmethod
    def elastic(cls, m):
        """(E, nu) as given; without E, :data:`NO_MODULUS_PER_K1` k1 and nu = 0.  The engine
        uses :meth:`compliance` and :meth:`rayleigh_time`, which the law declares directly."""
        if m.E is None:
            return NO_MODULUS_PER_K1 * float(m.k1), 0.0
        return float(m.E), float(m.nu)

    @classmethod
    def compliance(cls, m):
        """1/k1 [m/N]: a material's k1 is a like contact's, two halves 2 k1 in series, so the
        overlap splits as the halves' compliances (the mixing rule's series springs)."""
        return 1.0 / float(m.k1)

    @classmethod
    def rayleigh_time(cls, m, radius, density):
        """From E, nu where given; inf without them (the springs' contact period is the
        law's time scale: :meth:`stiffness`)."""
        if m.E is None:
            return math.inf
        return super().rayleigh_time(m, radius, density)

    in_scenarios = True
    example = dict(k1=1e3, k2_max=5e3, kc=100.0, phi_f=0.05, mu=0.5, kt=200.0, gamma_n=1.0,
                   gamma_t=1.0, kr=1.0, gamma_r=1.0, mu_r=0.1, ko=1.0, gamma_o=1.0, mu_o=0.1,
                   E=1e9, nu=0.3)
    #: ``[materials.NAME] law = "luding"``: the Luding fields, in units
    spec_keys = (
        SpecKey("k1", "N/m", required=True, lo=0.0, lo_open=True, valid="(0, inf) N/m",
                meaning="loading (virgin) stiffness"),
        SpecKey("k2_max", "N/m", required=True, lo=0.0, lo_open=True, valid="[k1, inf) N/m",
                meaning="largest unloading stiffness, at the plastic flow limit (k2_max = k1: elastic)"),
        SpecKey("kc", "N/m", required=True, lo=0.0, valid="[0, inf) N/m",
                meaning="adhesion stiffness: tensile limit -kc delta"),
        SpecKey("phi_f", None, required=True, lo=0.0, hi=1.0, lo_open=True, valid="(0, 1]",
                meaning="plastic flow limit delta_p = k2_max/(k2_max - k1) phi_f 2 R*"),
        SpecKey("mu", None, required=True, lo=0.0, valid="[0, inf)",
                meaning="Coulomb friction on F_N + kc delta"),
        SpecKey("kt", "N/m", None, lo=0.0, valid="[0, inf) N/m",
                meaning="tangential stiffness (default 2/7 k1)"),
        SpecKey("gamma_n", "kg/s", 0.0, lo=0.0, valid="[0, inf) kg/s", meaning="normal dashpot"),
        SpecKey("gamma_t", "kg/s", 0.0, lo=0.0, valid="[0, inf) kg/s", meaning="tangential dashpot"),
        SpecKey("kr", "N/m", 0.0, lo=0.0, valid="[0, inf) N/m", meaning="rolling spring (0: off)"),
        SpecKey("gamma_r", "kg/s", 0.0, lo=0.0, valid="[0, inf) kg/s", meaning="rolling dashpot"),
        SpecKey("mu_r", None, 0.0, lo=0.0, valid="[0, inf)", meaning="rolling friction coefficient"),
        SpecKey("ko", "N/m", 0.0, lo=0.0, valid="[0, inf) N/m", meaning="twisting spring (0: off)"),
        SpecKey("gamma_o", "kg/s", 0.0, lo=0.0, valid="[0, inf) kg/s", meaning="twisting dashpot"),
        SpecKey("mu_o", None, 0.0, lo=0.0, valid="[0, inf)", meaning="twisting friction coefficient"),
        SpecKey("E", "Pa", None, lo=0.0, lo_open=True, valid="(0, inf) Pa",
                meaning="optional Young's modulus: a Rayleigh limit on the time step"),
        SpecKey("nu", None, 0.0, lo=-1.0, hi=0.5, lo_open=True, valid="(-1, 0.5]",
                meaning="Poisson's ratio with E"),
    )


assert LudingLaw.nhist() == LU_NHIST
