"""Numba's on-disk cache is keyed on the source file of each compiled function only: a cached
engine kernel keeps the machine code of the contact laws it inlined even after those laws'
files changed.  Before the engine's modules are imported, drop engine cache entries that are
older than any source file compiled code may depend on: the modules of adhesio/contact and
adhesio/dem (every subpackage: contact/tomas, contact/peers, dem/engine, dem/laws,
dem/geometry, ...) that define numba functions, and the modules those import (their constants
are frozen into the machine code).  Python-only modules (the simulation
driver, runner, scenario files) do not drop the cache.  Laws of other packages (entry points)
are checked by :func:`adhesio.dem.laws.fingerprint` when the registry is built."""
from __future__ import annotations

import re
from pathlib import Path


_IMPORT = re.compile(r"^from (\.+)([\w.]*) import (\([^)]*\)|[^\n]*)", re.M)


def _sources(folder: Path) -> list[Path]:
    """The Python files of ``folder`` and its subpackages."""
    return [f for f in folder.rglob("*.py") if "__pycache__" not in f.parts]


def _cache_dirs(here: Path) -> list[Path]:
    """The numba cache folders of the engine: ``__pycache__`` of dem/ and of each subpackage."""
    return [d for d in [here, *sorted(p for p in here.rglob("*") if p.is_dir())]
            if d.name != "__pycache__" and (d / "__init__.py").is_file()]


def _compiled_sources(here: Path) -> list[Path]:
    """The engine's numba modules and, transitively, the package modules they import."""
    pkg = here.parent  # adhesio/
    files = _sources(pkg / "contact") + _sources(here)
    text = {f: f.read_text(encoding="utf-8") for f in files}
    todo = [f for f, t in text.items() if "njit" in t]
    deps = set(todo)
    while todo:
        f = todo.pop()
        for dots, mod, names in _IMPORT.findall(text.get(f) or f.read_text(encoding="utf-8")):
            base = f.parent
            for _ in range(len(dots) - 1):
                base = base.parent
            target = base.joinpath(*mod.split(".")) if mod else base
            named = [target / (n.strip().split(" as ")[0].strip("() \n") + ".py")
                     for n in names.split(",")]
            # "from .tomas import history as H": the package and the named modules;
            # "from . import history as H": the named modules
            cands = [target.with_suffix(".py"), target / "__init__.py", *named] if mod else named
            for c in cands:
                if c.is_file() and c not in deps:
                    deps.add(c)
                    todo.append(c)
    return sorted(deps)


def drop_stale_engine_caches() -> int:
    here = Path(__file__).resolve().parent
    try:
        newest = max(p.stat().st_mtime for p in _compiled_sources(here))
        dropped = 0
        for d in _cache_dirs(here):
            for f in (d / "__pycache__").glob("*.nbi"):
                if f.stat().st_mtime < newest:
                    f.unlink(missing_ok=True)
                    dropped += 1
        return dropped
    except (OSError, ValueError):  # read-only install or a concurrent clean-up: numba recompiles if needed
        return 0


def drop_engine_caches_if_registry_changed(fingerprint: str) -> None:
    """Drop every engine cache entry when the law registry (:mod:`adhesio.dem.laws`) differs
    from the one the cache was compiled with (a plugin law added, removed or edited)."""
    here = Path(__file__).resolve().parent
    cache = here / "__pycache__"
    stamp = cache / "laws.registry"
    try:
        if stamp.is_file() and stamp.read_text() == fingerprint:
            return
        for d in _cache_dirs(here):
            for f in (d / "__pycache__").glob("*.nbi"):
                f.unlink(missing_ok=True)
        cache.mkdir(exist_ok=True)
        stamp.write_text(fingerprint)
    except OSError:
        return
