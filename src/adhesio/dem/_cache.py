"""The engine's numba cache: where its entries are, which are stale, and how to remove them.

Numba's on-disk cache is keyed on the source file of each compiled function only: a cached
engine kernel keeps the machine code of the contact laws it inlined even after those laws'
files changed, and the machine code of the registry's dispatch (:mod:`adhesio.dem.laws`) it
was compiled against.  An entry is *stale* when it is older than a source file compiled code
may depend on: the modules of adhesio/contact and adhesio/dem (every subpackage:
contact/tomas, contact/peers, dem/engine, dem/laws, dem/geometry, ...) that define numba
functions, and the modules those import (their constants are frozen into the machine code).
Python-only modules (the simulation driver, runner, scenario files) do not make entries stale.

The entries live in the ``__pycache__`` folder of each package of adhesio/dem and
adhesio/contact or, where ``NUMBA_CACHE_DIR`` is set, in numba's folder for that package under
it (:func:`cache_dirs`).  Nothing here runs on import.  Two explicit steps:

* :func:`guard` -- run by the law registry when it is first used (before any kernel is called
  or loaded from the cache): removes, in the folders this process uses, the stale entries, and
  every entry when the registry
  differs from the one the cache was compiled against (a plugin law added, removed or edited;
  the registry's stamp is kept beside the entries, ``laws.registry``);
* :func:`clear` -- ``adhesio cache clear`` (the stale entries of the folders numba uses: under
  ``NUMBA_CACHE_DIR`` where it is set; ``--all``: every entry there), and :func:`info` --
  ``adhesio cache info`` (every folder).
"""
from __future__ import annotations

import os
import re
from pathlib import Path


_IMPORT = re.compile(r"^from (\.+)([\w.]*) import (\([^)]*\)|[^\n]*)", re.M)

HERE = Path(__file__).resolve().parent          # adhesio/dem
#: the file, beside the cache entries of adhesio/dem/laws, naming the registry they were
#: compiled against
STAMP = "laws.registry"


def _sources(folder: Path) -> list[Path]:
    """The Python files of ``folder`` and its subpackages."""
    return [f for f in folder.rglob("*.py") if "__pycache__" not in f.parts]


def _cache_dirs(here: Path) -> list[Path]:
    """The packages whose cache entries the engine's are: ``here`` (adhesio/dem) and each of
    its subpackages."""
    return [d for d in [here, *sorted(p for p in here.rglob("*") if p.is_dir())]
            if d.name != "__pycache__" and (d / "__init__.py").is_file()]


def _packages() -> list[Path]:
    """The packages of adhesio/dem and adhesio/contact."""
    return _cache_dirs(HERE) + _cache_dirs(HERE.parent / "contact")


def _numba_dir(package: Path) -> Path | None:
    """Numba's cache folder for the sources of ``package`` under ``NUMBA_CACHE_DIR`` (None
    where it is not set): numba's own rule for the folder's name."""
    from numba.core import config
    from numba.core.caching import UserProvidedCacheLocator

    root = config.CACHE_DIR or os.environ.get("NUMBA_CACHE_DIR")
    if not root:
        return None
    return Path(root) / UserProvidedCacheLocator.get_suitable_cache_subpath(str(package / "__init__.py"))


def cache_dirs(in_use: bool = False) -> list[Path]:
    """The folders that may hold engine cache entries: the ``__pycache__`` of every package
    of adhesio/dem and adhesio/contact, and numba's folder for each under ``NUMBA_CACHE_DIR``
    (where set).  ``in_use``: only those numba reads and writes in this process (under
    ``NUMBA_CACHE_DIR`` where it is set, the ``__pycache__`` folders otherwise)."""
    out = []
    for p in _packages():
        d = _numba_dir(p)
        if d is None or not in_use:
            out.append(p / "__pycache__")
        if d is not None:
            out.append(d)
    return out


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


def _entries(in_use: bool = False) -> list[Path]:
    """The cache entries (numba's index files, ``*.nbi``) of the engine (:func:`cache_dirs`)."""
    return [f for d in cache_dirs(in_use) if d.is_dir() for f in sorted(d.glob("*.nbi"))]


def _newest_source() -> float:
    return max(p.stat().st_mtime for p in _compiled_sources(HERE))


def _remove(index: Path) -> int:
    """Remove one entry: its index and the machine code it indexes (``<index stem>.*.nbc``)."""
    for f in index.parent.glob(index.stem + ".*.nbc"):
        f.unlink(missing_ok=True)
    index.unlink(missing_ok=True)
    return 1


def clear(stale_only: bool = True, in_use: bool = True) -> int:
    """Remove the engine's cache entries older than a compiled source (``stale_only``) or all
    of them, in the folders numba uses in this process (``in_use``: under ``NUMBA_CACHE_DIR``
    where it is set, the packages' ``__pycache__`` otherwise; ``in_use=False``: in both);
    returns how many (0 where the folders cannot be written: numba recompiles what it
    needs)."""
    try:
        newest = _newest_source() if stale_only else float("inf")
        return sum(_remove(f) for f in _entries(in_use) if f.stat().st_mtime < newest)
    except (OSError, ValueError):  # read-only install or a concurrent clean-up
        return 0



def info() -> dict:
    """The engine cache: ``dirs`` (the existing folders of :func:`cache_dirs`), ``entries``,
    ``stale`` (entries older than a compiled source), ``bytes`` (of the entries' files:
    indices and machine code), ``by_dir`` ({folder: [entries, stale]}), ``numba_cache_dir``
    (``NUMBA_CACHE_DIR``, None where unset) and ``registry`` (the stamp of the registry the
    entries in use were compiled against, None if none was written)."""
    newest = _newest_source()
    dirs = [d for d in cache_dirs() if d.is_dir()]
    by_dir = {}
    for d in dirs:
        ents = sorted(d.glob("*.nbi"))
        by_dir[str(d)] = [len(ents), sum(f.stat().st_mtime < newest for f in ents)]
    size = sum(f.stat().st_size for d in dirs for f in d.iterdir() if f.suffix in (".nbi", ".nbc"))
    stamp = _stamp_file()
    return {"dirs": [str(d) for d in dirs], "entries": sum(n for n, _ in by_dir.values()),
            "stale": sum(s for _, s in by_dir.values()), "bytes": size, "by_dir": by_dir,
            "numba_cache_dir": os.environ.get("NUMBA_CACHE_DIR") or None,
            "registry": stamp.read_text() if stamp.is_file() else None}


def _stamp_file() -> Path:
    d = _numba_dir(HERE / "laws")
    return (d if d is not None else HERE / "laws" / "__pycache__") / STAMP


def guard(stamp: str) -> int:
    """The cache guard of the law registry (run once, when it is built): remove the stale
    entries, and every entry when ``stamp`` (the registry's, :func:`adhesio.dem.laws.fingerprint`
    plus the plugins' file times) differs from the one the entries were compiled against;
    then record ``stamp``.  Returns the number of entries removed."""
    f = _stamp_file()
    try:
        same = f.is_file() and f.read_text() == stamp
    except OSError:
        same = False
    n = clear(stale_only=same, in_use=True)
    if not same:
        try:
            f.parent.mkdir(parents=True, exist_ok=True)
            f.write_text(stamp)
        except OSError:
            pass
    return n


def _parser():
    """The parser of ``adhesio cache``."""
    import argparse

    p = argparse.ArgumentParser(prog="adhesio cache",
                                description="The DEM engine's numba cache (the __pycache__ of "
                                            "adhesio/dem and adhesio/contact, or NUMBA_CACHE_DIR "
                                            "where set): what it holds, and removing entries.")
    sub = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    q = sub.add_parser("info", help="the cache's folders, entries, stale entries and size")
    q.add_argument("--json", action="store_true", help="machine-readable output")
    q = sub.add_parser("clear", help="remove the stale entries (compiled from older sources) of the "
                                     "folders numba uses: NUMBA_CACHE_DIR where set")
    q.add_argument("--all", action="store_true", help="remove every entry (the next run recompiles)")
    return p


def main(argv=None) -> int:
    """``adhesio cache info [--json]`` and ``adhesio cache clear [--all]``."""
    import json

    args = _parser().parse_args(argv)
    if args.action == "info":
        d = info()
        if args.json:
            print(json.dumps(d, indent=1))
        else:
            print(f"NUMBA_CACHE_DIR: {d['numba_cache_dir'] or '(unset: the packages __pycache__)'}")
            print(f"entries: {d['entries']} ({d['stale']} stale), {d['bytes'] / 1e6:.1f} MB "
                  f"in {len(d['dirs'])} folders")
            print(f"registry: {d['registry'] or '(none recorded)'}")
        return 0
    n = clear(stale_only=not args.all)
    print(f"removed {n} {'' if args.all else 'stale '}cache entr{'y' if n == 1 else 'ies'}")
    return 0
