"""Units at the boundary: pint turns user strings ("20nN", "1.2um", "150GPa") into SI floats.

Everything inside adhesio is SI (m, N, Pa, J, rad).  Only the command line and the material TOML
files see units; this module converts them once, checks the dimension and raises
:class:`adhesio.errors.ParameterError` (one line, naming the parameter) on anything wrong.

* :func:`parse_quantity` -- one value in a given dimension (``"20nN"`` as a force -> 2e-8);
* :data:`MATERIAL_DIMENSIONS` -- the dimension of every key of :meth:`TomasMaterial.from_dict`;
* :func:`material_value` / :func:`parse_assignment` -- ``"E=150GPa"`` -> ``("E", 1.5e11)``;
* :func:`load_material_toml` -- a material file whose values are SI numbers or unit strings;
* :func:`resolve_material` -- a preset name or a TOML path, plus ``--set`` overrides.

``--set F_H0=derived`` / ``--set kappa_p=derived`` drop a given value so that it is derived
(Eqs. 1 / 10).  Plain numbers are SI in files.  On the command line (``--set``, ``--fn``) a dimensional value
needs a unit: ``--set E=150`` is refused (it would be 150 Pa), ``--set E=150GPa`` is not.
"""
from __future__ import annotations

import math
import tomllib
from functools import lru_cache
from pathlib import Path

from .errors import ParameterError

# dimension name -> (SI unit string for pint, example for messages)
DIMENSIONS = {
    "length": ("m", "1.2um"),
    "force": ("N", "20nN"),
    "pressure": ("Pa", "150GPa"),
    "energy": ("J", "3.8e-20J"),
    "dimensionless": ("dimensionless", "0.28"),
}

#: dimension of every numeric key of :meth:`adhesio.material.TomasMaterial.from_dict`
MATERIAL_DIMENSIONS = {
    "d": "length", "r1": "length", "r2": "length", "a0": "length",
    "E": "pressure", "E1": "pressure", "E2": "pressure", "p_f": "pressure",
    "C_H": "energy", "F_H0": "force",
    "nu": "dimensionless", "nu1": "dimensionless", "nu2": "dimensionless",
    "mu_i": "dimensionless", "kappa_A": "dimensionless", "kappa_p": "dimensionless",
}
#: keys whose value is a word, not a number
MATERIAL_TEXT_KEYS = ("adhesion_in_limits", "tangential_modulus", "description", "source", "name")

#: keys that may be set to "derived" on the command line (given value dropped)
DERIVABLE = {"F_H0": "eq1", "kappa_p": "eq10"}

# friendly aliases accepted by --set (the paper's symbols)
ALIASES = {"C_H_sls": "C_H", "a_F0": "a0", "a_F=0": "a0", "pf": "p_f", "mu": "mu_i",
           "kA": "kappa_A", "kp": "kappa_p", "FH0": "F_H0", "d50": "d"}


@lru_cache(maxsize=1)
def ureg():
    """The one pint registry of adhesio (created on first use: it takes a few 0.1 s)."""
    import pint

    return pint.UnitRegistry()


@lru_cache(maxsize=64)
def _expected(dimension: str | None) -> tuple[str, str, str]:
    """(SI unit for pint, what a value must be, an example) of ``dimension``: a key of
    :data:`DIMENSIONS`, a pint unit expression (``"kg/m^3"``, ``"1/s"``; the SI unit of one of
    :data:`DIMENSIONS` is named by its dimension) or None (a pure number)."""
    if dimension is None:
        dimension = "dimensionless"
    if dimension not in DIMENSIONS:
        named = [k for k, (unit, _) in DIMENSIONS.items() if unit == dimension]
        if not named:
            return dimension, f"a quantity convertible to {dimension}", f"1 {dimension}"
        dimension = named[0]
    unit, example = DIMENSIONS[dimension]
    if dimension == "dimensionless":
        return unit, "a pure number", example
    return unit, f"a {dimension} such as {example!r}", example


def parse_quantity(name: str, value, dimension: str | None, require_unit: bool = False) -> float:
    """``value`` as a finite SI float of ``dimension``: the one unit parser of adhesio.

    ``dimension`` is a key of :data:`DIMENSIONS` (``"force"``), a pint unit expression that
    fixes the dimension and the SI unit of the result (``"kg/m^3"``, ``"m/s^2"``, ``"1/s"``) or
    None (a pure number).  ``value`` is a number (SI) or a string such as ``"20nN"``,
    ``"1.2 um"``, ``"150 kN/mm^2"``, ``"50 %"``.  With ``require_unit`` a bare number, typed
    or written, is refused for a dimensional quantity unless it is zero (the command line and
    the DEM scenario files: ``150`` could be Pa or GPa).  Every error is one
    :class:`ParameterError` line naming ``name``, the value and what was expected."""
    unit, want, example = _expected(dimension)
    dimensional = unit != "dimensionless"
    if isinstance(value, bool):
        raise ParameterError(name, value, want)
    if isinstance(value, (int, float)):
        number = float(value)
    elif isinstance(value, str):
        text = value.strip()
        if not text:
            raise ParameterError(name, value, want)
        try:
            number = float(text)
        except ValueError:
            number = None
    else:
        raise ParameterError(name, value, want)
    if number is not None:
        if require_unit and dimensional and number != 0.0:
            raise ParameterError(name, value, want, f"give a unit, e.g. {example!r}")
        v = number
    else:
        import pint

        try:
            q = ureg().Quantity(text)
        except Exception as exc:  # noqa: BLE001 - pint's parser raises many kinds (an
            # AssertionError on "1 s^", tokenize's TokenError on "("): all mean "cannot read it"
            raise ParameterError(name, value, want, f"cannot read it: {exc}") from None
        if not q.is_compatible_with(unit):
            raise ParameterError(name, value, want, f"its dimension is {q.dimensionality}")
        try:
            v = float(q.to(unit).magnitude)
        except (OverflowError, ZeroDivisionError, TypeError, ValueError,
                pint.errors.PintError) as exc:
            raise ParameterError(name, value, want, f"cannot convert it: {exc}") from None
    if not math.isfinite(v):
        raise ParameterError(name, value, want + " (finite: NaN and infinity are refused)")
    return v


def parse_force(value, name: str = "F_N") -> float:
    """A normal force from the command line, e.g. ``"20nN"`` -> 2e-8 N (a unit is required)."""
    return parse_quantity(name, value, "force", require_unit=True)


def parse_pressure(value, name: str = "sigma") -> float:
    """A stress from the command line, e.g. ``"5kPa"`` -> 5e3 Pa (a unit is required)."""
    return parse_quantity(name, value, "pressure", require_unit=True)


def canonical_key(key: str) -> str:
    key = key.strip()
    return ALIASES.get(key, key)


def material_value(key: str, value, require_unit: bool = False):
    """Convert one material entry to what :meth:`TomasMaterial.from_dict` expects (SI)."""
    key = canonical_key(key)
    if key in MATERIAL_TEXT_KEYS:
        if not isinstance(value, str):
            raise ParameterError(key, value, "a word (string)")
        return value.strip()
    if key not in MATERIAL_DIMENSIONS:
        known = sorted(MATERIAL_DIMENSIONS) + list(MATERIAL_TEXT_KEYS[:2])
        raise ParameterError(key, value, "a material key: " + ", ".join(known), "unknown key")
    return parse_quantity(key, value, MATERIAL_DIMENSIONS[key], require_unit=require_unit)


def parse_assignment(text: str) -> tuple[str, object]:
    """``"E=150GPa"`` -> ``("E", 1.5e11)``: a ``--set`` override, converted to SI."""
    if "=" not in text:
        raise ParameterError("--set", text, "KEY=VALUE, e.g. E=150GPa or d=1.2um")
    key, _, value = text.partition("=")
    if not key.strip():
        raise ParameterError("--set", text, "KEY=VALUE, e.g. E=150GPa or d=1.2um")
    key = canonical_key(key)
    if key in DERIVABLE and value.strip().lower() in ("derived", "derive", "eq", DERIVABLE[key]):
        return key, None             # drop the given value: derive it (Eq. 1 / Eq. 10)
    return key, material_value(key, value, require_unit=True)


def convert_material_mapping(data: dict, where: str = "") -> dict:
    """A TOML table with numbers (SI) or unit strings -> the SI mapping of ``from_dict``."""
    out = {}
    for key, value in data.items():
        k = canonical_key(key)
        label = f"{where}{k}"
        try:
            out[k] = material_value(k, value)
        except ParameterError as exc:
            if exc.name == k and label != k:
                raise ParameterError(label, exc.value, exc.valid) from None
            raise
    return out


def load_material_toml(path: str | Path, table: str | None = None):
    """A :class:`TomasMaterial` from a TOML file of SI numbers or unit strings.

    Either flat keys (``d = "1.2um"``, ``E = "150GPa"`` ...) or one table per material (a file
    with several tables needs ``table``).  Missing file or malformed TOML -> ParameterError."""
    from .material import TomasMaterial

    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ParameterError("material", str(path), "a preset name or an existing TOML file") from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as exc:
        raise ParameterError("material", str(path), "a readable TOML file", str(exc)) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError("material", str(path), "a well-formed TOML file",
                             f"TOML error: {exc}") from None
    tables = {k: v for k, v in data.items() if isinstance(v, dict)}
    if tables and len(tables) == len(data):
        if table is None:
            if len(tables) != 1:
                raise ParameterError("table", None, "one of " + ", ".join(tables),
                                     f"{path} holds several materials")
            table = next(iter(tables))
        if table not in tables:
            raise ParameterError("table", table, "one of " + ", ".join(tables))
        return TomasMaterial.from_dict(convert_material_mapping(tables[table], f"{table}."),
                                       name=table)
    if tables:
        bad = next(iter(tables))
        raise ParameterError(bad, "(a table)", "a value", f"{path} mixes keys and tables")
    if table is not None:
        raise ParameterError("table", table, "no table with this file",
                             f"{path} holds one material, not tables of several")
    return TomasMaterial.from_dict(convert_material_mapping(data), name=path.stem)


def load_toml(path: str | Path, table: str | None = None):
    """A :class:`~adhesio.material.TomasMaterial` from a TOML file (``adhesio.load_toml``):
    flat keys, or one table per material (``table`` selects one; a file with a single table
    needs none).  Values are SI numbers or unit strings such as ``"1.2um"``
    (:func:`load_material_toml`; units stay at the boundary: adhesio.material imports no
    unit parser)."""
    return load_material_toml(path, table)


def resolve_material(spec: str = "limestone", overrides=(), table: str | None = None):
    """The material of the CLI: a preset name or a TOML path, then ``--set`` overrides.

    ``overrides`` are ``"KEY=VALUE"`` strings (units required for dimensional keys), applied
    with :meth:`TomasMaterial.with_`, which validates the result."""
    from .material import preset, preset_names

    spec = str(spec)
    p = Path(spec)
    if spec in preset_names():
        if table is not None:
            raise ParameterError("table", table, "no table with a preset material",
                                 "a table names one material of a TOML file holding several")
        m = preset(spec)
    elif p.suffix.lower() == ".toml" or p.exists() or "/" in spec or "\\" in spec:
        m = load_material_toml(p, table)
    else:
        raise ParameterError("material", spec, "a preset (" + ", ".join(preset_names())
                             + ") or a TOML file")
    changes = dict(parse_assignment(s) for s in overrides)
    if changes:
        if "d" in changes and ("r1" in changes or "r2" in changes):
            raise ParameterError("d", changes["d"], "either d or r1/r2, not both")
        import dataclasses

        base = m
        m = m.with_(**changes)
        text = ", ".join(s.strip() for s in overrides)
        m = dataclasses.replace(m, name=f"{base.name} ({text})",
                                description=f"{base.description or base.name}, with {text}",
                                source=f"based on: {base.source}" if base.source else "")
    return m


# ----------------------------------------------------------------------------- display units
# (key, label, unit, scale, equation): value shown = SI value / scale.  The paper's Notation units.
MATERIAL_ROWS = (
    ("r12", "r_1,2", "nm", 1e-9, "Eq. 2"),
    ("E_star", "E*", "GPa", 1e9, "Eq. 4"),
    ("G", "G = E/(2(1+nu))", "GPa", 1e9, "R6a"),
    ("G_star", "G*", "GPa", 1e9, "Eq. 20"),
    ("p_vdw", "p_VdW = kappa_p p_f", "MPa", 1e6, "Eqs. 9-11, R2"),
    ("kappa_p", "kappa_p", "-", 1.0, "Eq. 10 or given"),
    ("kappa", "kappa", "-", 1.0, "Eq. 18"),
    ("kappa_A", "kappa_A", "-", 1.0, "Eq. 8"),
    ("F_H0", "F_H0", "nN", 1e-9, "Eq. 1 or given"),
    ("h_yield", "h_K,f (yield point Y)", "nm", 1e-9, "Eq. 5"),
    ("F_N_yield", "F_N at Y", "nN", 1e-9, "Eq. 7"),
    ("mu_i", "mu_i", "-", 1.0, ""),
)
LIMIT_ROWS = (
    ("F_H_linear", "F_H linear", "nN", 1e-9, "Eq. 17"),
    ("F_H_nonlinear", "F_H non-linear", "nN", 1e-9, "Eq. 16"),
    ("r_K", "r_K", "nm", 1e-9, "Eq. 23"),
    ("h_U", "h_K,U", "nm", 1e-9, "Eq. 7"),
    ("h_A", "h_K,A", "nm", 1e-9, "Eq. 13"),
    ("F_A", "F_N(A)", "nN", 1e-9, "Eq. 11"),
    ("k_unload_secant", "k_N secant U-A", "N/m", 1.0, "text after Eq. 15"),
    ("F_T_C", "F_T,C,H", "nN", 1e-9, "Eq. 25"),
    ("delta_C", "delta_C,H", "nm", 1e-9, "Eq. 26"),
    ("k_T0", "k_T,H0", "N/m", 1.0, "Eq. 21"),
    ("F_R_C", "F_R,C,H", "nN", 1e-9, "Eq. 35"),
    ("M_R_C", "M_R,C,H", "1e-17 N m", 1e-17, "Eq. 37"),
    ("gamma_C", "gamma_C,H", "1e-4 rad", 1e-4, "Eq. 34"),
    ("k_R0", "k_R,H0", "uN", 1e-6, "Eq. 33"),
    ("M_to_C", "M_to,C,H", "1e-17 N m", 1e-17, "Eq. 46"),
    ("phi_C", "phi_C,H", "1e-3 rad", 1e-3, "Eq. 50"),
    ("k_to0", "k_to,H0", "1e-15 N m", 1e-15, "Eq. 45"),
)


def fmt_number(v) -> str:
    """A compact engineering number: 4 significant digits, plain notation where readable."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    a = abs(v)
    if a == 0:
        return "0"
    if 1e-3 <= a < 1e5:
        return f"{v:.4g}"
    return f"{v:.3e}"


__all__ = ["MATERIAL_ROWS", "LIMIT_ROWS", "fmt_number", "parse_quantity", "parse_force", "parse_pressure", "parse_assignment",
           "material_value", "load_material_toml", "resolve_material", "convert_material_mapping",
           "MATERIAL_DIMENSIONS", "DIMENSIONS", "ureg"]
