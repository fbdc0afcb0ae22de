"""Masing's three branches of a hysteretic degree of freedom, from its virgin curve.

The tangential force (Eqs. 28-30), the rolling force and moment (Eqs. 38-40, 41-43) and the
twisting moment (Eqs. 49, 53, 54) follow one form.  With f the DOF's normalised virgin curve,
X/X_C = f(x/x_C) for 0 <= x <= x_C (limit X_C, limit displacement x_C):

* first loading: X = X_C f(x/x_C), X_C beyond (f is clamped at s = 1);
* unloading from the reversal point (x_U, X_U): X = X_U - 2 X_C f((x_U - x)/(2 x_C));
* reloading from the reversal point (-x_r, -X_r), magnitudes (reading R4):
  X = -X_r + 2 X_C f((x_r + x)/(2 x_C)).

:func:`masing_branches` makes the three functions of one DOF from its f; the DOF modules name
them after their equations (``tangential.unloading_force`` is Eq. 29).  These are the paper's
closed forms, for figures and tests; the DEM and the lab follow the same branches through the
normalised state of :mod:`adhesio.contact.tomas.masing`.
"""
from __future__ import annotations

from numba import njit


def _doc(head: str, params: list[tuple[str, str]]) -> str:
    lines = [head, "", "    Parameters", "    ----------"]
    for name, text in params:
        lines += [f"    {name} : float", f"        {text}"]
    return "\n".join(lines) + "\n    "


def masing_branches(f, curve: str, eqs: tuple, X: str, X_C: str, x: str, x_C: str,
                    what: tuple, units: tuple, module: str,
                    names: tuple = ("first_loading", "unloading", "reloading")):
    """The three branches (first loading, unloading, reloading) of the DOF whose normalised
    virgin curve is the compiled function ``f``, as ``@njit`` functions of floats or arrays:
    ``first(x, X_C, x_C)``, ``unloading(x, x_U, X_U, X_C, x_C)``, ``reloading(x, x_r, X_r,
    X_C, x_C)``.

    ``curve`` is f's formula, ``eqs`` the paper's three equation labels, ``X``, ``X_C``, ``x``,
    ``x_C`` the paper's symbols, ``what`` = (the quantity, the limit, the displacement, the
    limit displacement) in words, ``units`` = (of X, of x), ``module`` the DOF's module and
    ``names`` the names it gives them (the functions' ``__module__`` and ``__name__``, for the
    docs and numba's cache: one cache entry per DOF's function)."""
    qty, lim, disp, ldisp = what
    uX, ux = units

    def first(x, X_C, x_C):
        return X_C * f(x / x_C)

    def unloading(x, x_U, X_U, X_C, x_C):
        return X_U - 2.0 * X_C * f((x_U - x) / (2.0 * x_C))

    def reloading(x, x_r, X_r, X_C, x_C):
        return -X_r + 2.0 * X_C * f((x_r + x) / (2.0 * x_C))

    common = [("X_C", f"{lim} {X_C} [{uX}]."), ("x_C", f"{ldisp} {x_C} [{ux}].")]
    first.__doc__ = _doc(
        f"{eqs[0]}: {X} = {X_C} f({x}/{x_C}), f(s) = {curve}; {X_C} beyond [{uX}].",
        [("x", f"{disp} {x} [{ux}].")] + common)
    unloading.__doc__ = _doc(
        f"{eqs[1]}: ``{X} = {X}_U - 2 {X_C} f(({x}_U - {x})/(2 {x_C}))``, f(s) = {curve} [{uX}].",
        [("x", f"{disp} {x} [{ux}]."), ("x_U", f"{disp} at the unloading reversal point [{ux}]."),
         ("X_U", f"{qty} at the unloading reversal point [{uX}].")] + common)
    reloading.__doc__ = _doc(
        f"{eqs[2]} with R4 (reversal point (-{x}_reload, -{X}_reload), magnitudes): "
        f"``{X} = -{X}_reload + 2 {X_C} f(({x}_reload + {x})/(2 {x_C}))``, f(s) = {curve} [{uX}].",
        [("x", f"{disp} {x} [{ux}]."),
         ("x_r", f"Magnitude of the {disp.lower()} at the reload reversal point (R4) [{ux}]."),
         ("X_r", f"Magnitude of the {qty.lower()} at the reload reversal point (R4) [{uX}].")] + common)
    out = []
    for fn, name in zip((first, unloading, reloading), names):
        fn.__module__ = module
        fn.__name__ = name
        fn.__qualname__ = f"{module.rsplit('.', 1)[-1]}_{name}"
        out.append(njit(cache=True, error_model="numpy")(fn))
    return tuple(out)


__all__ = ["masing_branches"]
