"""The registry of the engine's contact laws, and the compiled dispatch built from it.

One row per law (:data:`REGISTRY`); another package adds its own through an
``adhesio.contact_laws`` entry point naming a :class:`ContactLaw` subclass.  The contact pass
calls :func:`law_step` with the pair's law id; :func:`law_step` is generated from the registry
when this module is imported (an ``if``/``elif`` chain over the ids, each branch calling one
law's ``step``, inlined by numba into the pass), so adding a law touches no engine file.
Register plugins before the engine's kernels run: the chain is built once.

See ARCHITECTURE.md, "How to add a DEM contact law".
"""
from __future__ import annotations

import hashlib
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

#: id 0 is "no interaction"; law k of the registry has id k + 1.  One row per law.
REGISTRY: list[type[ContactLaw]] = [
    HertzMindlinLaw,
    Tomas2007Law,
    LudingLaw,
    JKRLaw,
]

ENTRY_POINT_GROUP = "adhesio.contact_laws"


def _load_plugins() -> None:
    try:
        eps = metadata.entry_points(group=ENTRY_POINT_GROUP)
    except Exception:  # pragma: no cover - a broken environment: built-in laws only
        return
    for ep in sorted(eps, key=lambda e: e.name):
        law = ep.load()
        if law not in REGISTRY:
            REGISTRY.append(law)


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


_load_plugins()
_BY_NAME: dict[str, type[ContactLaw]] = {}
_BY_MATERIAL: dict[type, type[ContactLaw]] = {}
for _k, _law in enumerate(REGISTRY):
    check_row(_k, _law)
    if _law.name in _BY_NAME or _law.material in _BY_MATERIAL:
        raise TypeError(f"contact law registry row {_k}: {_law.name!r} registered twice")
    _law.id = _k + 1
    _BY_NAME[_law.name] = _law
    _BY_MATERIAL[_law.material] = _law

#: {id: law}
LAWS = {law.id: law for law in REGISTRY}
NAMES = {0: "none", **{law.id: law.name for law in REGISTRY}}


def names() -> tuple[str, ...]:
    """Names of the registered laws, in registry order."""
    return tuple(law.name for law in REGISTRY)


def by_name(name: str) -> type[ContactLaw]:
    """The law registered as ``name`` (ParameterError naming the choices otherwise)."""
    try:
        return _BY_NAME[name]
    except (KeyError, TypeError):
        raise ParameterError("model", name, " | ".join(names())) from None


def law_of(material) -> type[ContactLaw]:
    """The law whose material class ``material`` is (a :class:`Rigid` wrapper: its material's)."""
    if isinstance(material, Rigid):
        material = material.material
    law = _BY_MATERIAL.get(type(material))
    if law is None:
        raise ParameterError("material", type(material).__name__,
                             " | ".join(law.material.__name__ for law in REGISTRY))
    return law


def material_classes() -> tuple[type, ...]:
    return tuple(law.material for law in REGISTRY)


def fingerprint() -> str:
    """Identity of the registry (ids, names, the laws' source files): the compiled dispatch
    is valid for one fingerprint (engine caches are dropped when it changes)."""
    import inspect

    h = hashlib.sha256()
    for law in REGISTRY:
        h.update(f"{law.id}:{law.name}:{inspect.getsourcefile(law)}\n".encode())
    return h.hexdigest()[:16]


def _plugin_files() -> list[str]:
    import inspect

    return [inspect.getsourcefile(law) or "" for law in REGISTRY
            if not law.__module__.startswith("adhesio.dem.laws.")]


def _check_caches() -> None:
    from .._cache import drop_engine_caches_if_registry_changed

    stamp = fingerprint()
    for f in _plugin_files():
        try:
            stamp += f":{Path(f).stat().st_mtime_ns}"
        except OSError:
            pass
    drop_engine_caches_if_registry_changed(stamp)


_check_caches()


def _called(fn):
    """A dispatcher of ``fn``'s Python function that is called, not inlined (same flags)."""
    opts = {k: v for k, v in fn.targetoptions.items() if k in ("error_model", "fastmath", "boundscheck")}
    return njit(cache=True, **opts)(fn.py_func)


def _generate(fname: str, args: tuple[str, ...], fn_attr: str, default: str):
    """An njit(inline) function ``fname(mid, *args)`` calling law ``mid``'s ``fn_attr``:
    inlined for laws with ``inline = True``; called for the others, with the parameter table
    as a view without a reference count (their code is compiled once, outside the pass)."""
    lines = [f"def {fname}(mid, {', '.join(args)}):"]
    env = {"_um2": _unmanaged_2d}
    first = True
    for law in REGISTRY:
        fn = getattr(law, fn_attr)
        if fn is None:
            continue
        env[f"_{law.id}"] = fn if law.inline else _called(fn)
        call = ", ".join("_um2(tab)" if (a == "tab" and not law.inline) else a for a in args)
        lines.append(f"    {'if' if first else 'elif'} mid == {law.id}:")
        lines.append(f"        return _{law.id}({call})")
        first = False
    lines.append(f"    return {default}")
    src = "\n".join(lines) + "\n"
    code = compile(src, f"<adhesio.dem.laws.{fname} {fingerprint()}>", "exec")
    exec(code, env)
    return njit(cache=False, error_model="numpy", inline="always")(env[fname]), src


#: law_step(mid, *STEP_ARGS) -> the 16 values of RESULT_FIELDS (zeros for mid 0)
law_step, LAW_STEP_SOURCE = _generate("law_step", STEP_ARGS, "step", "(" + "0.0, " * 16 + ")")
#: law_energy(mid, tab, q, sc, hist, row, reff) -> (normal, tangential, rolling, twisting) [J]
law_energy, LAW_ENERGY_SOURCE = _generate(
    "law_energy", ("tab", "q", "sc", "hist", "row", "reff"), "stored_energy", "(0.0, 0.0, 0.0, 0.0)")
#: law_prepare(mid, tab, q, reff, sc): the law's per-size parameters into sc (or nothing)
law_prepare, LAW_PREPARE_SOURCE = _generate("law_prepare", ("tab", "q", "reff", "sc"), "prepare", "None")
#: law_release(mid, tab, q, hist, row, h) -> the work done on the contact over the step that
#: leaves the range [J] (0 for laws without a ``release``)
law_release, LAW_RELEASE_SOURCE = _generate("law_release", ("tab", "q", "hist", "row", "h"), "release", "0.0")
#: ids of the laws whose stored energy the engine samples
SAMPLED = tuple(law.id for law in REGISTRY if law.stored_energy is not None)

__all__ = ["REGISTRY", "LAWS", "NAMES", "ContactLaw", "HistoryField", "NoMixingRule", "Rigid",
           "HertzMindlin", "Tomas2007", "HertzMindlinLaw", "Tomas2007Law", "by_name", "law_of",
           "names", "material_classes", "fingerprint", "law_step", "law_energy", "law_prepare", "law_release",
           "SAMPLED", "check_row", "LAW_RELEASE_SOURCE",
           "compliance", "NSCRATCH", "RESULT_FIELDS", "STEP_ARGS", "ENTRY_POINT_GROUP"]
