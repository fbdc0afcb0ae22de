"""Typed values of a scenario file: quantities with units (SI results), vectors, integers,
booleans, strings, tables, and the check of a table's keys; each error names the key."""
from __future__ import annotations

import numpy as np


from ...errors import ParameterError
from ...units import parse_quantity


# dimension of every dimensional key, as a unit it must be convertible to (SI result)
LENGTH, TIME, ACCEL, PRESSURE, DENSITY, VELOCITY, ENERGY, FORCE = (
    "m", "s", "m/s^2", "Pa", "kg/m^3", "m/s", "J", "N")


# ----------------------------------------------------------------------------- value parsing
def quantity(key: str, value, unit: str | None) -> float:
    """``value`` (a string with a unit, or zero) as a finite SI float in ``unit``'s dimension;
    ``unit=None`` means a pure number (:func:`adhesio.units.parse_quantity`, a unit required)."""
    return parse_quantity(key, value, unit, require_unit=True)


def vector(key, value, unit) -> np.ndarray:
    if not isinstance(value, list) or len(value) != 3:
        raise ParameterError(key, value, f"a list of 3 quantities in {unit or 'pure numbers'}")
    return np.array([quantity(f"{key}[{k}]", v, unit) for k, v in enumerate(value)])


def _positive(key, value, unit=None) -> float:
    v = quantity(key, value, unit)
    if not v > 0:
        raise ParameterError(key, value, "(0, inf)")
    return v


def _int(key, value, lo=0, hi=None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ParameterError(key, value, f"an integer in [{lo}, {hi if hi is not None else 'inf'})")
    if value < lo or (hi is not None and value > hi):
        raise ParameterError(key, value, f"an integer in [{lo}, {hi if hi is not None else 'inf'}]")
    return value


def _bool(key, value) -> bool:
    if not isinstance(value, bool):
        raise ParameterError(key, value, "true or false")
    return value


def _str(key, value, choices=None) -> str:
    if not isinstance(value, str) or (choices is not None and value not in choices):
        raise ParameterError(key, value, " | ".join(choices) if choices else "a string")
    return value


def _table(key, value) -> dict:
    if not isinstance(value, dict):
        raise ParameterError(key, value, "a table")
    return value


def _check_keys(where: str, table: dict, allowed, required=()):
    for k in table:
        if k not in allowed:
            raise ParameterError(f"{where}.{k}" if where else k, table[k],
                                 "one of the keys " + ", ".join(sorted(allowed)), "unknown key")
    for k in required:
        if k not in table:
            raise ParameterError(f"{where}.{k}" if where else k, None, "required")
