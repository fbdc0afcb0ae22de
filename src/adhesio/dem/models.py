"""Contact models of the engine, per material and per material pair.

A :class:`ContactModel` holds a table of materials (index = ``state.material`` value, and the
``material`` of a wall) and, for every ordered pair, an integer model id and a parameter row.
The compiled contact loop switches on the id (LAMMPS-style); kernels are stateless.

* :class:`HertzMindlin` -- the peer-standard law (:mod:`adhesio.contact.hertz_mindlin`),
  optionally with a constant (DMT-type) adhesion.  Unlike pairs are mixed by an explicit rule:
  moduli combined as in Hertz/Mindlin, mu, e and mu_r by arithmetic mean, the work of adhesion
  by the geometric mean w_ab = sqrt(w_a w_b) (Berthelot: w ~ the geometric mean of the two
  surface energies, 2 sqrt(g_a g_b); an arithmetic mean would make a pair with one
  non-adhesive side adhesive) and the tail range by arithmetic mean (Lorentz); give
  ``pairs={(a, b): HertzMindlin(...)}`` to override.
* :class:`Tomas2007` -- the Tomas (2007) 6-DOF kernel :func:`adhesio.contact.kernels.tomas_contact`,
  from a :class:`adhesio.material.TomasMaterial`.  A TomasMaterial describes a *pair*, so an
  unlike pair (a, b) of Tomas materials must be given in ``pairs``.  Sizes: the pair's r_1,2 is
  taken from the two particles at every contact (particle-wall: r_1,2 = r_particle) and the
  size-dependent entries are rescaled from the material's reference r_1,2 (:func:`scale_tomas`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..contact import params as P
from ..contact.hertz_mindlin import HM_NHIST, HM_NPARAM, hm_parameters
from ..contact.history import NHIST
from ..errors import ParameterError
from ..material import TomasMaterial

MODEL_NONE = 0
MODEL_HERTZ_MINDLIN = 1
MODEL_TOMAS = 2
MODEL_NAMES = {MODEL_NONE: "none", MODEL_HERTZ_MINDLIN: "hertz-mindlin", MODEL_TOMAS: "tomas2007"}

# ---- engine-side entries of a Tomas parameter row, after the kernel's NPARAM
T_R12REF = P.NPARAM        # r_1,2 the material's size-dependent entries refer to [m]
T_CUTOFF = P.NPARAM + 1    # interaction range: separation -h_K beyond which the row is reset [m]
T_ZETA_N = P.NPARAM + 2    # normal viscous damping, fraction of critical [-]
T_ZETA_T = P.NPARAM + 3    # tangential viscous damping, fraction of critical [-]
T_NPARAM = P.NPARAM + 4
NP_TABLE = max(T_NPARAM, HM_NPARAM)

#: default range h_0 of the Hertz-Mindlin adhesive tail [m]: the Dugdale range h_0 = 0.97 z_0
#: that gives the same work of adhesion and peak stress as a Lennard-Jones surface law (Maugis
#: 1992), with the equilibrium separation z_0 = a_0 = 0.4 nm of Tomas/Krupp.  Numerically
#: benign for fine powders: the tail's negative stiffness F_0/h_0 = 2 pi w R*/h_0 is below the
#: Hertz stiffness the time step is based on (0.2 E_eff R* at 1 % overlap) whenever
#: h_0 > 31 w / E_eff (limestone: 5e-13 m), and at powder speeds a contact crosses it in many
#: steps; for fast, coarse particles (v dt ~ h_0) give a larger range.
DEFAULT_ADHESION_RANGE = 0.97 * 0.4e-9


def _real(name, v, lo=None, hi=None, lo_open=False, valid=None):
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
            or not math.isfinite(float(v)):
        raise ParameterError(name, v, valid or "a finite real number")
    v = float(v)
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ParameterError(name, v, valid)
    if hi is not None and v > hi:
        raise ParameterError(name, v, valid)
    return v


@dataclass(frozen=True)
class HertzMindlin:
    """A Hertz-Mindlin material (or pair override), SI.

    E [Pa] > 0, nu [-] in (-1, 0.5], mu [-] >= 0, restitution e in (0, 1] (1: no damping),
    rolling_friction mu_r [-] >= 0 (constant directional torque mu_r R* (F_N + F_0)),
    adhesion_work w [J/m^2] >= 0: constant (load-independent, DMT-type) pull-off force
    F_0 = 2 pi w R* (particle-wall: R* = r); to match Tomas' F_H0 at every size set
    w = F_H0 / (2 pi r_1,2).  adhesion_range h_0 [m] > 0: the attraction decays linearly to
    zero over this separation beyond contact (default :data:`DEFAULT_ADHESION_RANGE`).
    """

    E: float
    nu: float
    mu: float
    restitution: float = 1.0
    rolling_friction: float = 0.0
    adhesion_work: float = 0.0
    adhesion_range: float | None = None
    name: str = "hertz-mindlin"

    def __post_init__(self):
        _real("E", self.E, 0.0, lo_open=True, valid="(0, inf) Pa")
        _real("nu", self.nu, -1.0, 0.5, lo_open=True, valid="(-1, 0.5]")
        _real("mu", self.mu, 0.0, valid="[0, inf)")
        _real("restitution", self.restitution, 0.0, 1.0, lo_open=True, valid="(0, 1]")
        _real("rolling_friction", self.rolling_friction, 0.0, valid="[0, inf)")
        _real("adhesion_work", self.adhesion_work, 0.0, valid="[0, inf) J/m^2")
        if self.adhesion_range is not None:
            _real("adhesion_range", self.adhesion_range, 0.0, lo_open=True, valid="(0, inf) m")

    @property
    def G(self) -> float:
        return self.E / (2 * (1 + self.nu))

    @property
    def range(self) -> float:
        """Range h_0 of the adhesive tail [m] (the default when not given)."""
        return DEFAULT_ADHESION_RANGE if self.adhesion_range is None else float(self.adhesion_range)

    def pull_off_force(self, r_eff: float) -> float:
        """F_0 = 2 pi w R* [N] of a like pair of effective radius ``r_eff`` [m]."""
        return 2.0 * math.pi * self.adhesion_work * float(r_eff)


@dataclass(frozen=True)
class Tomas2007:
    """A Tomas (2007) material for the engine.

    material : TomasMaterial -- the contact pair (its r1, r2 set the reference r_1,2).
    cutoff : interaction range beyond the equilibrium separation a_F=0 [m]; a pair separated by
        more (h_K < -cutoff) is out of interaction and its history row is reset.  Default
        10 a0 (where Eq. 1 has fallen to < 1 % of F_H0).
    damping_normal, damping_tangential : optional viscous damping for quasi-static relaxation,
        as a fraction of critical of the current Hertz stiffness, [0, 1] (default 0).
    """

    material: TomasMaterial
    cutoff: float | None = None
    damping_normal: float = 0.0
    damping_tangential: float = 0.0
    name: str = "tomas2007"

    def __post_init__(self):
        if not isinstance(self.material, TomasMaterial):
            raise ParameterError("material", type(self.material).__name__, "a TomasMaterial")
        if self.cutoff is not None:
            _real("cutoff", self.cutoff, 0.0, valid="[0, inf) m")
        _real("damping_normal", self.damping_normal, 0.0, 1.0, valid="[0, 1]")
        _real("damping_tangential", self.damping_tangential, 0.0, 1.0, valid="[0, 1]")

    @property
    def range(self) -> float:
        return 10.0 * self.material.a0 if self.cutoff is None else float(self.cutoff)


def _hm_pair(a: HertzMindlin, b: HertzMindlin) -> tuple[np.ndarray, float]:
    """Parameter row and interaction range (the cutoff: 0 without adhesion) of a pair."""
    w = math.sqrt(a.adhesion_work * b.adhesion_work) if a is not b else a.adhesion_work
    h0 = 0.5 * (a.range + b.range) if a is not b else a.range
    row = hm_parameters(a.E, a.nu, b.E, b.nu, 0.5 * (a.mu + b.mu), 0.5 * (a.restitution + b.restitution),
                        0.5 * (a.rolling_friction + b.rolling_friction), w, h0)
    return row, (h0 if w > 0.0 else 0.0)


def _tomas_row(t: Tomas2007) -> np.ndarray:
    row = np.zeros(NP_TABLE)
    row[:P.NPARAM] = P.contact_parameters(t.material)
    row[T_R12REF] = t.material.r12
    row[T_CUTOFF] = t.range
    row[T_ZETA_N] = t.damping_normal
    row[T_ZETA_T] = t.damping_tangential
    return row


def _no_mixing_rule(a: int, b: int, materials) -> ParameterError:
    """The error for an unlike pair with a Tomas side and no law in ``pairs``, saying how to
    give one (a TomasMaterial describes a pair: its r1/E1/nu1 and r2/E2/nu2 are the two sides)."""
    ma, mb = materials[a], materials[b]
    return ParameterError(
        f"pairs[({a}, {b})]", None, "a HertzMindlin or Tomas2007 law for this pair",
        f"materials {a} ({ma.name!r}, {type(ma).__name__}) and {b} ({mb.name!r}, "
        f"{type(mb).__name__}) have no mixing rule: a TomasMaterial describes a pair, so give "
        f"this one explicitly, pairs={{({a}, {b}): Tomas2007(TomasMaterial(r1=..., r2=..., E1=..., "
        f"nu1=..., E2=..., nu2=..., C_H=..., a0=..., p_f=..., mu_i=..., kappa_A=...))}} with the "
        f"data of the contact between the two, or pairs={{({a}, {b}): HertzMindlin(E=..., nu=..., mu=...)}}")


class ContactModel:
    """Materials and pair laws of a simulation.

    Parameters
    ----------
    materials : list of HertzMindlin | Tomas2007
        Material ``k`` is used by particles and walls with ``material == k``.
    pairs : dict {(a, b): HertzMindlin | Tomas2007}, optional
        Explicit laws of pairs (symmetric: (a, b) also sets (b, a)).
    """

    def __init__(self, materials, pairs=None):
        materials = list(materials)
        if not materials:
            raise ParameterError("materials", materials, "a non-empty list of HertzMindlin/Tomas2007")
        for k, m in enumerate(materials):
            if not isinstance(m, (HertzMindlin, Tomas2007)):
                raise ParameterError(f"materials[{k}]", type(m).__name__, "HertzMindlin or Tomas2007")
        self.materials = tuple(materials)
        nm = len(materials)
        self.model_id = np.zeros((nm, nm), np.int32)
        self.params = np.zeros((nm, nm, NP_TABLE))
        self.cutoff = np.zeros((nm, nm))
        given = {}
        for key, law in dict(pairs or {}).items():
            try:
                a, b = (int(key[0]), int(key[1]))
            except (TypeError, ValueError, IndexError):
                raise ParameterError("pairs", key, "keys (a, b) of material indices") from None
            if not (0 <= a < nm and 0 <= b < nm):
                raise ParameterError(f"pairs[{key}]", key, f"material indices in [0, {nm})")
            if not isinstance(law, (HertzMindlin, Tomas2007)):
                raise ParameterError(f"pairs[{key}]", type(law).__name__, "HertzMindlin or Tomas2007")
            given[(a, b)] = given[(b, a)] = law
        for a in range(nm):
            for b in range(nm):
                law = given.get((a, b))
                ma, mb = materials[a], materials[b]
                if law is None:
                    if isinstance(ma, HertzMindlin) and isinstance(mb, HertzMindlin):
                        self._set(a, b, MODEL_HERTZ_MINDLIN, *_hm_pair(ma, mb))
                        continue
                    if a == b:
                        law = ma
                    else:
                        raise _no_mixing_rule(min(a, b), max(a, b), materials)
                if isinstance(law, HertzMindlin):
                    self._set(a, b, MODEL_HERTZ_MINDLIN, *_hm_pair(law, law))
                else:
                    self._set(a, b, MODEL_TOMAS, _tomas_row(law), law.range)

    def _set(self, a, b, mid, row, cut):
        self.model_id[a, b] = mid
        self.params[a, b, :len(row)] = row
        self.cutoff[a, b] = cut

    @property
    def n_materials(self) -> int:
        return len(self.materials)

    @property
    def nhist(self) -> int:
        """History columns per contact: NHIST with any Tomas pair, else HM_NHIST."""
        return NHIST if np.any(self.model_id == MODEL_TOMAS) else HM_NHIST

    @property
    def max_cutoff(self) -> float:
        """Largest interaction range beyond contact over all pairs [m] (Tomas cutoff,
        Hertz-Mindlin adhesion range): the neighbour search reaches this far."""
        return float(self.cutoff.max())

    def names(self) -> dict:
        """{(a, b): model name} of all pairs."""
        nm = self.n_materials
        return {(a, b): MODEL_NAMES[int(self.model_id[a, b])] for a in range(nm) for b in range(nm)}


__all__ = ["ContactModel", "HertzMindlin", "Tomas2007", "MODEL_NONE", "MODEL_HERTZ_MINDLIN",
           "MODEL_TOMAS", "MODEL_NAMES", "DEFAULT_ADHESION_RANGE", "T_R12REF", "T_CUTOFF", "T_ZETA_N", "T_ZETA_T", "NP_TABLE"]
