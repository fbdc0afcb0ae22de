"""Material (contact-pair) parameters of the Tomas (2007) model: frozen, validated, SI.

A :class:`TomasMaterial` describes one *pair* of particles in contact: their radii, elastic
constants, the van der Waals data and the plasticity/adhesion coefficients.  Everything is SI
(m, N, Pa, J).  Derived quantities are properties that cite their equation in
J. Tomas, Chem. Eng. Sci. 62 (2007) 1997-2010.

Two quantities may be either *given* or *derived*, and the object records which
(``F_H0_source``, ``kappa_p_source``):

* ``F_H0``, the adhesion force of the rigid contact: given, or Eq. 1 from C_H, a0, r12;
* ``kappa_p``, the plastic repulsion coefficient: given, or Eq. 10 from C_H, a0, p_f.

The paper's limestone uses given values that differ from Eqs. 1 and 10 (docs/equations.md, "The limestone data set").

Two open modelling choices of the paper are options of the material (see docs/decisions.md):

* ``adhesion_in_limits``: ``"linear"`` (Eq. 17, the paper's closed forms and Fig. 10) or
  ``"nonlinear"`` (Eq. 16, the exact pull-off force of the normal law) -- open point O2;
* ``tangential_modulus``: ``"G_star"`` (Eq. 20, as printed in Eqs. 19-27) or ``"G"`` -- reading R6b.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from .errors import ParameterError

ADHESION_CHOICES = ("linear", "nonlinear")
TANGENTIAL_MODULUS_CHOICES = ("G_star", "G")


def _check_finite(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ParameterError(name, value, "a finite real number")
    if not math.isfinite(float(value)):
        raise ParameterError(name, value, "a finite real number (NaN and infinity are refused)")


def _check_positive(name, value):
    _check_finite(name, value)
    if not value > 0:
        raise ParameterError(name, value, "(0, inf)")


#: SI unit of every dimensional key of :meth:`TomasMaterial.from_dict` (the range messages')
KEY_UNITS = {"d": "m", "r1": "m", "r2": "m", "a0": "m", "C_H": "J", "p_f": "Pa", "E": "Pa",
             "E1": "Pa", "E2": "Pa", "F_H0": "N"}
#: shorthand -> the two fields it sets, and the factor (d = 2 r)
_SHORTHANDS = (("d", ("r1", "r2"), 0.5), ("E", ("E1", "E2"), 1.0), ("nu", ("nu1", "nu2"), 1.0))


class DerivedOverflow(ParameterError):
    """Valid fields whose derived contact quantities (E*, h_K,f, the kernel's parameter vector)
    are not finite in double precision.  :meth:`TomasMaterial.from_dict` turns it into a
    :class:`ParameterError` naming the key that does it and the range where they stay finite."""


def _derived_problem(m) -> str | None:
    """None if every derived quantity of ``m`` (its summary and the kernel parameter vector of
    :func:`adhesio.contact.tomas.params.contact_parameters`) is finite, else why not."""
    from .contact.tomas.params import contact_parameters

    try:
        with np.errstate(all="ignore"):
            values = [v for v in m.summary().values() if isinstance(v, float)]
            p = contact_parameters(m)
    except (OverflowError, ZeroDivisionError, FloatingPointError) as exc:
        return f"a derived contact quantity overflows ({exc})"
    except ValueError as exc:            # contact_parameters: an entry is not finite
        return f"a derived contact quantity is not finite ({exc})"
    if not (all(math.isfinite(v) for v in values) and np.all(np.isfinite(p))):
        return "a derived contact quantity is not finite"
    return None


def _overlay(base: dict, overrides: dict) -> dict:
    """``base`` with ``overrides`` on top, where a key of either side may be a shorthand of the
    other's fields: an override of E1 keeps the base's E for E2, an override of E replaces the
    base's E1 and E2 (likewise d and r1/r2, nu and nu1/nu2)."""
    d = dict(base)
    for short, (a, b), f in _SHORTHANDS:
        if short in overrides:
            d.pop(a, None), d.pop(b, None)
        elif short in d and (a in overrides or b in overrides):
            v = d.pop(short)
            d[a] = d[b] = v * f if isinstance(v, (int, float)) and not isinstance(v, bool) else v
    d.update(overrides)
    return d


def _finite_range(data: dict, reference: dict, build) -> ParameterError | None:
    """The refusal of ``data`` whose derived quantities overflow: the first key whose value,
    replaced by the ``reference``'s (a material whose derived quantities are finite), makes
    them finite, and the bound of that key (bisection in log space) where they stay finite."""
    def ok(values):
        try:
            build(values)
        except DerivedOverflow:
            return False
        except ParameterError:
            return False
        return True

    for k in data:
        v, r = data[k], reference.get(k)
        if k not in KEY_UNITS and k not in ("mu_i", "kappa_A", "kappa_p", "nu", "nu1", "nu2"):
            continue
        if not (isinstance(v, (int, float)) and isinstance(r, (int, float))) or isinstance(v, bool):
            continue
        if not (v > 0 and r > 0) or v == r or not ok(dict(data, **{k: r})):
            continue
        lo, hi = math.log(v), math.log(r)           # bad ... good: bisect the boundary
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if ok(dict(data, **{k: math.exp(mid)})):
                hi = mid
            else:
                lo = mid
        b = math.exp(hi)
        unit = KEY_UNITS.get(k, "")
        rng = (f">= {b:.3g} {unit}" if v < r else f"<= {b:.3g} {unit}").strip()
        return ParameterError(k, v, rng, "beyond it the derived contact quantities overflow")
    return None


@dataclass(frozen=True)
class TomasMaterial:
    """Parameters of one particle pair, SI units.

    Build one with :meth:`equal_spheres`, :meth:`from_dict`, :func:`preset` or
    :func:`adhesio.units.load_toml`; the constructor takes the fields below.  The object is
    frozen and validated: a bad value raises :class:`adhesio.errors.ParameterError` naming it.

    Parameters
    ----------
    r1, r2 : float
        Radii of curvature of the two spheres [m] (Eq. 2).
    C_H : float
        Hamaker constant C_H,sls [J] (Eqs. 1, 9).
    a0 : float
        Separation a_F=0 at the potential minimum, origin of h_K [m].
    p_f : float
        Plastic micro-yield strength [Pa].
    E1, nu1, E2, nu2 : float
        Young's moduli [Pa] and Poisson ratios [-] of the two particles.
    mu_i : float
        Coulomb friction coefficient [-].
    kappa_A : float
        Elastic-plastic contact area coefficient, 2/3 (elastic) ... 1 (plastic) [-] (Eq. 8).
    F_H0_given : float or None
        Given adhesion force of the rigid contact [N] (a positive magnitude); ``None`` derives
        it from Eq. 1.  In :meth:`from_dict`, TOML files and ``--set`` the key is ``F_H0``.
        The value in use is the property :attr:`F_H0`, its origin :attr:`F_H0_source`.
    kappa_p_given : float or None
        Given plastic repulsion coefficient [-]; ``None`` derives it from Eq. 10.  The key is
        ``kappa_p`` elsewhere; the value in use is :attr:`kappa_p`.
    adhesion_in_limits : {"linear", "nonlinear"}
        Adhesion force used by the friction limits: Eq. 17 (the paper's closed forms and
        Fig. 10) or Eq. 16 (open point O2).
    tangential_modulus : {"G_star", "G"}
        Modulus of the tangential law, Eqs. 19-27: G* as printed (default) or G (reading R6b).
    name, description, source : str
        Label, one-line description and the source of the data (reported by the CLI and the
        HTML report).
    """

    r1: float
    r2: float
    C_H: float
    a0: float
    p_f: float
    E1: float
    nu1: float
    E2: float
    nu2: float
    mu_i: float
    kappa_A: float
    F_H0_given: float | None = None
    kappa_p_given: float | None = None
    adhesion_in_limits: str = "linear"
    tangential_modulus: str = "G_star"
    name: str = "custom"
    description: str = ""
    source: str = ""

    # ------------------------------------------------------------------ construction
    @classmethod
    def equal_spheres(cls, d, E, nu, **kw) -> "TomasMaterial":
        """Two equal spheres of diameter ``d`` [m] of one material (E [Pa], nu [-])."""
        _check_positive("d", d)
        return cls(r1=d / 2, r2=d / 2, E1=E, nu1=nu, E2=E, nu2=nu, **kw)

    @classmethod
    def from_dict(cls, data: dict, name: str = "custom", reference: dict | None = None) -> "TomasMaterial":
        """Build from a flat mapping of SI values (the format of ``presets/materials.toml``).

        Accepted keys: ``d`` or ``r1``/``r2``; ``E``/``nu`` or ``E1``/``nu1``/``E2``/``nu2``;
        ``C_H``, ``a0``, ``p_f``, ``mu_i``, ``kappa_A``; optional ``F_H0``, ``kappa_p``,
        ``adhesion_in_limits``, ``tangential_modulus``, ``description``, ``source``.
        Unknown keys are refused.  Values whose derived contact quantities overflow are refused
        naming the key that does it and the range of that key where they stay finite, found
        from ``reference`` (a mapping of the same keys whose material is finite; default the
        limestone preset).
        """
        try:
            return cls._from_dict(data, name)
        except DerivedOverflow as exc:
            ref = _overlay(_preset_table()["limestone"], {}) if reference is None else reference
            for short, (a, b), f in _SHORTHANDS:     # every spelling of the reference's values
                ref = dict(ref)
                if short in ref:
                    ref.setdefault(a, ref[short] * f), ref.setdefault(b, ref[short] * f)
                elif a in ref:
                    ref.setdefault(short, ref[a] / f)
            err = _finite_range(dict(data), ref, lambda v: cls._from_dict(v, name))
            raise (err or exc) from None

    @classmethod
    def _from_dict(cls, data: dict, name: str) -> "TomasMaterial":
        d = dict(data)
        known = {"d", "r1", "r2", "E", "nu", "E1", "nu1", "E2", "nu2", "C_H", "a0", "p_f",
                 "mu_i", "kappa_A", "F_H0", "kappa_p", "adhesion_in_limits",
                 "tangential_modulus", "description", "source", "name"}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ParameterError(unknown[0], d[unknown[0]], "one of the keys " + ", ".join(sorted(known)),
                                 "unknown key")
        if "d" in d:
            if "r1" in d or "r2" in d:
                raise ParameterError("d", d["d"], "either d or r1/r2, not both")
            dd = d.pop("d")
            _check_positive("d", dd)
            d["r1"] = d["r2"] = dd / 2
        for k in ("r1", "C_H", "a0", "p_f", "mu_i", "kappa_A"):
            if k not in d:
                raise ParameterError(k, None, "required")
        d.setdefault("r2", d["r1"])
        # shorthands are checked under their own names, so an error names the key the user wrote
        if "E" in d:
            _check_positive("E", d["E"])
            d["E1"] = d["E2"] = d.pop("E")
        if "nu" in d:
            _check_finite("nu", d["nu"])
            if not (-1.0 < d["nu"] <= 0.5):
                raise ParameterError("nu", d["nu"], "(-1, 0.5]")
            d["nu1"] = d["nu2"] = d.pop("nu")
        for k in ("E1", "nu1"):
            if k not in d:
                raise ParameterError(k.rstrip("1"), None, "required")
        d.setdefault("E2", d["E1"])
        d.setdefault("nu2", d["nu1"])
        d["F_H0_given"] = d.pop("F_H0", None)
        d["kappa_p_given"] = d.pop("kappa_p", None)
        d["name"] = d.pop("name", name)
        return cls(**d)

    def to_dict(self) -> dict:
        """The flat SI mapping that :meth:`from_dict` reads back."""
        out = {"r1": self.r1, "r2": self.r2, "C_H": self.C_H, "a0": self.a0, "p_f": self.p_f,
               "E1": self.E1, "nu1": self.nu1, "E2": self.E2, "nu2": self.nu2,
               "mu_i": self.mu_i, "kappa_A": self.kappa_A,
               "adhesion_in_limits": self.adhesion_in_limits,
               "tangential_modulus": self.tangential_modulus}
        if self.F_H0_given is not None:
            out["F_H0"] = self.F_H0_given
        if self.kappa_p_given is not None:
            out["kappa_p"] = self.kappa_p_given
        return out

    def with_(self, **changes) -> "TomasMaterial":
        """A validated copy with some fields changed (``d``, ``E``, ``nu``, ``F_H0`` and
        ``kappa_p`` are accepted as shorthands)."""
        d = self.to_dict()
        d.update(description=self.description, source=self.source)
        d.update(changes)
        if "d" in changes:
            d.pop("r1"), d.pop("r2")
        if "E" in changes:
            d.pop("E1"), d.pop("E2")
        if "nu" in changes:
            d.pop("nu1"), d.pop("nu2")
        return TomasMaterial.from_dict(d, name=self.name, reference=self.to_dict())

    # ------------------------------------------------------------------ validation
    def __post_init__(self):
        for k in ("r1", "r2", "C_H", "a0", "p_f", "E1", "E2"):
            _check_positive(k, getattr(self, k))
        for k in ("nu1", "nu2"):
            v = getattr(self, k)
            _check_finite(k, v)
            if not (-1.0 < v <= 0.5):
                raise ParameterError(k, v, "(-1, 0.5]")
        _check_finite("mu_i", self.mu_i)
        if self.mu_i < 0:
            raise ParameterError("mu_i", self.mu_i, "[0, inf)")
        _check_finite("kappa_A", self.kappa_A)
        if not (2.0 / 3.0 - 1e-12 <= self.kappa_A <= 1.0 + 1e-12):
            raise ParameterError("kappa_A", self.kappa_A, "[2/3, 1] (Eq. 8)")
        if self.F_H0_given is not None:
            _check_finite("F_H0", self.F_H0_given)
            if self.F_H0_given < 0:
                raise ParameterError("F_H0", self.F_H0_given, "[0, inf) (a positive magnitude)")
        if self.kappa_p_given is not None:
            _check_finite("kappa_p", self.kappa_p_given)
            if self.kappa_p_given < 0:
                raise ParameterError("kappa_p", self.kappa_p_given, "[0, kappa_A)")
        kp = self.kappa_p
        if not kp < self.kappa_A:
            raise ParameterError("kappa_p", kp, f"[0, kappa_A = {self.kappa_A:.6g})",
                                 "kappa = kappa_p/(kappa_A - kappa_p) of Eq. 18 is undefined")
        if self.adhesion_in_limits not in ADHESION_CHOICES:
            raise ParameterError("adhesion_in_limits", self.adhesion_in_limits, " | ".join(ADHESION_CHOICES))
        if self.tangential_modulus not in TANGENTIAL_MODULUS_CHOICES:
            raise ParameterError("tangential_modulus", self.tangential_modulus,
                                 " | ".join(TANGENTIAL_MODULUS_CHOICES))
        why = _derived_problem(self)
        if why is not None:
            raise DerivedOverflow("", {k: getattr(self, k) for k in ("r1", "r2", "C_H", "a0", "p_f", "E1", "E2")},
                                  "values whose derived contact quantities are finite", why)

    # ------------------------------------------------------------------ geometry
    @property
    def r12(self) -> float:
        """Median radius of contact curvature r_1,2 = (1/r1 + 1/r2)^-1 [m] (Eq. 2)."""
        return 1.0 / (1.0 / self.r1 + 1.0 / self.r2)

    @property
    def r(self) -> float:
        """Lever arm of the rolling resistance [m] (Eqs. 35-37, R5).

        The paper's particle radius r = d/2 for equal spheres; for unequal spheres adhesio uses
        2 r_1,2 (the harmonic mean of r1 and r2), which equals d/2 for equal ones (open point O7).
        """
        return 2.0 * self.r12

    # ------------------------------------------------------------------ elasticity
    @property
    def E_star(self) -> float:
        """Averaged elastic modulus E* = 2 [(1-nu1^2)/E1 + (1-nu2^2)/E2]^-1 [Pa] (Eq. 4)."""
        return 2.0 / ((1 - self.nu1 ** 2) / self.E1 + (1 - self.nu2 ** 2) / self.E2)

    @property
    def G1(self) -> float:
        """Shear modulus of particle 1, G = E/(2(1+nu)) [Pa]."""
        return self.E1 / (2 * (1 + self.nu1))

    @property
    def G2(self) -> float:
        """Shear modulus of particle 2, G = E/(2(1+nu)) [Pa]."""
        return self.E2 / (2 * (1 + self.nu2))

    @property
    def G(self) -> float:
        """Shear modulus G of rolling and twisting (Eqs. 31-51, reading R6a) [Pa].

        For unlike particles the harmonic mean 2/(1/G1 + 1/G2) (open point O13)."""
        return 2.0 / (1.0 / self.G1 + 1.0 / self.G2)

    @property
    def nu(self) -> float:
        """Poisson ratio of rolling (Eqs. 31-34): the arithmetic mean of nu1, nu2 (O13)."""
        return 0.5 * (self.nu1 + self.nu2)

    @property
    def G_star(self) -> float:
        """Averaged shear modulus G* = 2 [(2-nu1)/G1 + (2-nu2)/G2]^-1 [Pa] (Eq. 20)."""
        return 2.0 / ((2 - self.nu1) / self.G1 + (2 - self.nu2) / self.G2)

    @property
    def G_tangential(self) -> float:
        """Modulus used in the tangential law, Eqs. 19-27: G* (printed) or G (R6b)."""
        return self.G_star if self.tangential_modulus == "G_star" else self.G

    # ------------------------------------------------------------------ adhesion
    @property
    def F_H0_eq1(self) -> float:
        """F_H0 = C_H r_1,2 / (6 a0^2) [N] (Eq. 1), whatever F_H0 is used."""
        return self.C_H * self.r12 / (6.0 * self.a0 ** 2)

    @property
    def F_H0(self) -> float:
        """Adhesion force of the rigid contact [N], positive: given, or Eq. 1."""
        return self.F_H0_eq1 if self.F_H0_given is None else float(self.F_H0_given)

    @property
    def F_H0_source(self) -> str:
        return "derived (Eq. 1)" if self.F_H0_given is None else "given"

    @property
    def p_vdw_eq9(self) -> float:
        """Van der Waals pressure of the plate-plate contact, C_H/(6 pi a0^3) [Pa] (Eq. 9)."""
        return self.C_H / (6.0 * math.pi * self.a0 ** 3)

    @property
    def sigma_sls(self) -> float:
        """Surface tension solid-liquid-solid, p_VdW a0 / 4 [J/m^2] (Eq. 9)."""
        return self.p_vdw_eq9 * self.a0 / 4.0

    @property
    def kappa_p(self) -> float:
        """Plastic repulsion coefficient [-]: given, or p_VdW/p_f (Eq. 10)."""
        return self.p_vdw_eq9 / self.p_f if self.kappa_p_given is None else float(self.kappa_p_given)

    @property
    def kappa_p_source(self) -> str:
        return "derived (Eq. 10)" if self.kappa_p_given is None else "given"

    @property
    def p_vdw(self) -> float:
        """Van der Waals pressure used by the normal branches, kappa_p p_f [Pa] (Eqs. 11-15, R2)."""
        return self.kappa_p * self.p_f

    @property
    def kappa(self) -> float:
        """Elastic-plastic contact consolidation coefficient kappa_p/(kappa_A-kappa_p) (Eq. 18, R9)."""
        return self.kappa_p / (self.kappa_A - self.kappa_p)

    # ------------------------------------------------------------------ yield
    @property
    def h_yield(self) -> float:
        """Centre approach at the yield point Y, r12 [3 pi p_f (kA-kp)/(2E*)]^2 [m] (Eq. 5)."""
        return self.r12 * (3 * math.pi * self.p_f * (self.kappa_A - self.kappa_p) / (2 * self.E_star)) ** 2

    @property
    def F_N_yield(self) -> float:
        """Normal force at the yield point Y [N] (Eq. 7 at h_K,f; equal to Eq. 3 with R1)."""
        return math.pi * self.r12 * self.p_f * (self.kappa_A - self.kappa_p) * self.h_yield - self.F_H0

    # ------------------------------------------------------------------ summary
    def summary(self) -> dict:
        """Given and derived quantities, SI, with their equation numbers as keys' notes."""
        return {
            "name": self.name, "r1": self.r1, "r2": self.r2, "r12": self.r12, "r": self.r,
            "C_H": self.C_H, "a0": self.a0, "p_f": self.p_f, "E1": self.E1, "nu1": self.nu1,
            "E2": self.E2, "nu2": self.nu2, "E_star": self.E_star, "G": self.G,
            "G_star": self.G_star, "G_tangential": self.G_tangential,
            "tangential_modulus": self.tangential_modulus, "p_vdw": self.p_vdw,
            "p_vdw_eq9": self.p_vdw_eq9, "kappa_p": self.kappa_p,
            "kappa_p_source": self.kappa_p_source, "kappa_A": self.kappa_A, "kappa": self.kappa,
            "F_H0": self.F_H0, "F_H0_source": self.F_H0_source, "F_H0_eq1": self.F_H0_eq1,
            "h_yield": self.h_yield, "F_N_yield": self.F_N_yield, "mu_i": self.mu_i,
            "adhesion_in_limits": self.adhesion_in_limits,
        }


# ---------------------------------------------------------------------- presets
def _preset_table() -> dict:
    text = resources.files("adhesio.presets").joinpath("materials.toml").read_text()
    return tomllib.loads(text)


def preset_names() -> list[str]:
    """Names of the built-in materials."""
    return sorted(_preset_table())


def preset(name: str, **overrides) -> TomasMaterial:
    """A built-in material by name (e.g. ``"limestone"``), optionally with SI overrides.

    An override of one side (``E1``, ``nu2``, ``r1``) replaces that side's value of the preset's
    shorthand (``E``, ``nu``, ``d``) and keeps it for the other side."""
    table = _preset_table()
    if name not in table:
        raise ParameterError("material", name, "one of the presets " + ", ".join(sorted(table))
                             + " or a TOML file")
    data = _overlay(table[name], overrides)
    return TomasMaterial.from_dict(data, name=name, reference=table[name])


def limestone(**overrides) -> TomasMaterial:
    """The paper's limestone (Sect. 3.7): d = 1.2 um, given F_H0 = 2.64 nN and kappa_p = 0.153."""
    return preset("limestone", **overrides)


__all__ = ["TomasMaterial", "preset", "preset_names", "limestone"]
