"""The registry of the engine's contact laws, and the compiled dispatch built from it.

One row per law (:data:`BUILTIN`); another package adds its own through an
``adhesio.contact_laws`` entry point naming a :class:`ContactLaw` subclass, and a program (or
a test) through :func:`register`.  Importing this module loads no entry point and touches no
file: the registry is *built* when it is first used -- the first call of :func:`names`,
:func:`by_name`, :func:`law_of`, ... or the first read of a registry-derived name
(:data:`REGISTRY`, :data:`LAWS`, :data:`NAMES`, :func:`law_step`, ...).  Building it loads the
plugins (entry points, in name order, after the built-in rows and the registered ones), checks
every row (:func:`check_row`), numbers the laws (id k + 1 for row k; 0 is "no interaction"),
runs the engine's cache guard (:func:`adhesio.dem._cache.guard`: cache entries compiled from
older sources or against another registry are removed) and generates the dispatch.

The contact pass calls :func:`law_step` with the pair's law id; :func:`law_step` is generated
from the registry (an ``if``/``elif`` chain over the ids, each branch calling one law's
``step`` under the law's name, inlined by numba into the pass), so adding a law touches no
engine file.  ``python -m adhesio.dem.laws --show-dispatch`` prints the generated source.
A law registered after the registry was built is refused (the compiled dispatch is built once).

See ARCHITECTURE.md, "How to add a DEM contact law".
"""
from __future__ import annotations

import hashlib
import re
from importlib import metadata
from pathlib import Path

from numba import njit

from ...errors import ParameterError
from ..engine._views import _unmanaged_2d
from .base import (NSCRATCH, RESULT_FIELDS, STEP_ARGS, ContactLaw, HistoryField, NoMixingRule,
                   Rigid, compliance)
from .hertz_mindlin import HertzMindlin, HertzMindlinLaw
from .tomas2007 import Tomas2007, Tomas2007Law
from .luding import Luding, LudingLaw
from .jkr import JKR, JKRLaw

#: the built-in rows, in id order (id 0 is "no interaction"; row k has id k + 1)
BUILTIN: tuple[type[ContactLaw], ...] = (
    HertzMindlinLaw,
    Tomas2007Law,
    LudingLaw,
    JKRLaw,
)

ENTRY_POINT_GROUP = "adhesio.contact_laws"

#: laws given to :func:`register` before the registry is built
_REGISTERED: list[type[ContactLaw]] = []
#: the built registry's state (None until first used)
_BUILT: dict | None = None
#: the names derived from the registry (module attributes once it is built)
_LAZY = ("REGISTRY", "LAWS", "NAMES", "law_step", "law_energy", "law_prepare", "law_release",
         "LAW_STEP_SOURCE", "LAW_ENERGY_SOURCE", "LAW_PREPARE_SOURCE", "LAW_RELEASE_SOURCE",
         "SAMPLED")


def register(law: type[ContactLaw]) -> None:
    """Add ``law`` to the registry (after the built-in rows, before the entry points).  Only
    before the registry is first used: afterwards a TypeError (the compiled dispatch and the
    engine's tables are built once per process)."""
    if _BUILT is not None:
        raise TypeError(f"contact law {getattr(law, 'name', law)!r}: the registry is built "
                        "(register laws before the first simulation, scenario or registry query)")
    if law not in _REGISTERED and law not in BUILTIN:
        _REGISTERED.append(law)


def _plugins() -> list[type[ContactLaw]]:
    try:
        eps = metadata.entry_points(group=ENTRY_POINT_GROUP)
    except Exception:  # pragma: no cover - a broken environment: built-in laws only
        return []
    return [ep.load() for ep in sorted(eps, key=lambda e: e.name)]


def check_row(k: int, law) -> None:
    """Refuse (TypeError naming the row) a registry row that is not a complete law: a
    :class:`ContactLaw` subclass with a name and a ``step``; a law with a sampled
    ``stored_energy`` must also declare its ``release`` (the work of the step that leaves its
    range, which the engine resets without calling ``step``), or its ledger would miss it."""
    if not (isinstance(law, type) and issubclass(law, ContactLaw)) or not law.name \
            or law.step is None:
        raise TypeError(f"contact law registry row {k}: {law!r} is not a complete ContactLaw")
    if law.stored_energy is not None and law.release is None:
        raise TypeError(f"contact law registry row {k}: {law.name!r} samples its stored energy "
                        "but declares no release (laws.base.release_normal_work, or its own)")


def _build() -> dict:
    """Build the registry once (see the module docstring) and return its state."""
    global _BUILT
    if _BUILT is not None:
        return _BUILT
    rows: list[type[ContactLaw]] = list(BUILTIN) + list(_REGISTERED)
    rows += [law for law in _plugins() if law not in rows]
    by_name: dict[str, type[ContactLaw]] = {}
    by_material: dict[type, type[ContactLaw]] = {}
    for k, law in enumerate(rows):
        check_row(k, law)
        if law.name in by_name or law.material in by_material:
            raise TypeError(f"contact law registry row {k}: {law.name!r} registered twice")
        law.id = k + 1
        by_name[law.name] = law
        by_material[law.material] = law
    state = {"REGISTRY": rows, "by_name": by_name, "by_material": by_material,
             "LAWS": {law.id: law for law in rows},
             "NAMES": {0: "none", **{law.id: law.name for law in rows}}}
    _BUILT = state
    from .._cache import guard

    guard(_stamp(rows))
    for fname, args, attr, default in _DISPATCH:
        fn, src = _generate(rows, fname, args, attr, default)
        state[fname] = fn
        state[fname.upper() + "_SOURCE"] = src
    state["SAMPLED"] = tuple(law.id for law in rows if law.stored_energy is not None)
    globals().update({k: state[k] for k in _LAZY})
    return state


def __getattr__(name: str):
    if name in _LAZY:
        return _build()[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def names() -> tuple[str, ...]:
    """Names of the registered laws, in registry order."""
    return tuple(law.name for law in _build()["REGISTRY"])


def by_name(name: str) -> type[ContactLaw]:
    """The law registered as ``name`` (ParameterError naming the choices otherwise)."""
    try:
        return _build()["by_name"][name]
    except (KeyError, TypeError):
        raise ParameterError("model", name, " | ".join(names())) from None


def law_of(material) -> type[ContactLaw]:
    """The law whose material class ``material`` is (a :class:`Rigid` wrapper: its material's)."""
    if isinstance(material, Rigid):
        material = material.material
    law = _build()["by_material"].get(type(material))
    if law is None:
        raise ParameterError("material", type(material).__name__,
                             " | ".join(law.material.__name__ for law in _build()["REGISTRY"]))
    return law


def material_classes() -> tuple[type, ...]:
    return tuple(law.material for law in _build()["REGISTRY"])


def fingerprint() -> str:
    """Identity of the registry (ids, names, the laws' source files): the compiled dispatch
    is valid for one fingerprint (engine caches are dropped when it changes)."""
    return _fingerprint(_build()["REGISTRY"])


def _fingerprint(rows) -> str:
    import inspect

    h = hashlib.sha256()
    for k, law in enumerate(rows):
        h.update(f"{k + 1}:{law.name}:{inspect.getsourcefile(law)}\n".encode())
    return h.hexdigest()[:16]


def _stamp(rows) -> str:
    """The fingerprint and the modification times of the laws outside this package (their
    sources are not among those the cache guard reads)."""
    import inspect

    stamp = _fingerprint(rows)
    for law in rows:
        if law.__module__.startswith(__name__ + "."):
            continue
        try:
            stamp += f":{Path(inspect.getsourcefile(law) or '').stat().st_mtime_ns}"
        except (OSError, TypeError):
            pass
    return stamp


def _called(fn):
    """A dispatcher of ``fn``'s Python function that is called, not inlined (same flags)."""
    opts = {k: v for k, v in fn.targetoptions.items() if k in ("error_model", "fastmath", "boundscheck")}
    return njit(cache=True, **opts)(fn.py_func)


def callee(law) -> str:
    """The name the generated dispatch calls ``law``'s functions by: its name as an
    identifier (``hertz-mindlin`` -> ``hertz_mindlin``)."""
    return re.sub(r"\W", "_", law.name)


def _generate(rows, fname: str, args: tuple[str, ...], fn_attr: str, default: str):
    """An njit(inline) function ``fname(mid, *args)`` calling law ``mid``'s ``fn_attr``:
    inlined for laws with ``inline = True``; called for the others, with the parameter table
    as a view without a reference count (their code is compiled once, outside the pass)."""
    lines = [f"def {fname}(mid, {', '.join(args)}):"]
    env = {"_um2": _unmanaged_2d}
    first = True
    for law in rows:
        fn = getattr(law, fn_attr)
        if fn is None:
            continue
        name = f"{callee(law)}_{fn_attr}"
        if name in env:                 # two names one identifier ("a-b", "a_b"): add the id
            name = f"{callee(law)}_{law.id}_{fn_attr}"
        env[name] = fn if law.inline else _called(fn)
        call = ", ".join("_um2(tab)" if (a == "tab" and not law.inline) else a for a in args)
        lines.append(f"    {'if' if first else 'elif'} mid == {law.id}:")
        lines.append(f"        return {name}({call})")
        first = False
    lines.append(f"    return {default}")
    src = "\n".join(lines) + "\n"
    code = compile(src, f"<adhesio.dem.laws.{fname} {_fingerprint(rows)}>", "exec")
    exec(code, env)
    return njit(cache=False, error_model="numpy", inline="always")(env[fname]), src


#: the generated functions: (name, arguments after the law id, the law's attribute, the
#: value for a pair without a law).
#: law_step(mid, *STEP_ARGS) -> the 16 values of RESULT_FIELDS (zeros for mid 0);
#: law_energy(mid, tab, q, sc, hist, row, reff) -> (normal, tangential, rolling, twisting) [J];
#: law_prepare(mid, tab, q, reff, sc): the law's per-size parameters into sc (or nothing);
#: law_release(mid, tab, q, hist, row, h) -> the work done on the contact over the step that
#: leaves the range [J] (0 for laws without a ``release``).
#: SAMPLED: ids of the laws whose stored energy the engine samples.
_DISPATCH = (
    ("law_step", STEP_ARGS, "step", "(" + "0.0, " * 16 + ")"),
    ("law_energy", ("tab", "q", "sc", "hist", "row", "reff"), "stored_energy", "(0.0, 0.0, 0.0, 0.0)"),
    ("law_prepare", ("tab", "q", "reff", "sc"), "prepare", "None"),
    ("law_release", ("tab", "q", "hist", "row", "h"), "release", "0.0"),
)


def dispatch_source() -> str:
    """The generated source of the dispatch (the four functions, in the order the engine
    calls them), with the registry's rows as a header."""
    s = _build()
    head = [f"# contact law registry {fingerprint()}: id name (module)"]
    head += [f"#   {law.id} {law.name} ({law.__module__}.{law.__qualname__})" for law in s["REGISTRY"]]
    return "\n".join(head) + "\n\n" + "\n".join(
        s[f[0].upper() + "_SOURCE"] for f in _DISPATCH)


__all__ = ["REGISTRY", "BUILTIN", "LAWS", "NAMES", "ContactLaw", "HistoryField", "NoMixingRule", "Rigid",
           "HertzMindlin", "Tomas2007", "HertzMindlinLaw", "Tomas2007Law", "by_name", "law_of",
           "names", "material_classes", "fingerprint", "law_step", "law_energy", "law_prepare", "law_release",
           "SAMPLED", "check_row", "register", "dispatch_source", "callee", "LAW_RELEASE_SOURCE",
           "compliance", "NSCRATCH", "RESULT_FIELDS", "STEP_ARGS", "ENTRY_POINT_GROUP"]
