"""Numba's on-disk cache is keyed on the source file of each compiled function only: a cached
engine kernel keeps the machine code of the contact laws it inlined even after those laws'
files changed.  Before the engine's modules are imported, drop engine cache entries that are
older than any source file they may depend on (adhesio/contact/*.py, adhesio/dem/*.py,
adhesio/dem/laws/*.py).  Laws of other packages (entry points) are checked by
:func:`adhesio.dem.laws.fingerprint` when the registry is built."""
from __future__ import annotations

from pathlib import Path


def drop_stale_engine_caches() -> int:
    here = Path(__file__).resolve().parent
    try:
        deps = (list((here.parent / "contact").glob("*.py")) + list(here.glob("*.py"))
                + list((here / "laws").glob("*.py")))
        newest = max(p.stat().st_mtime for p in deps)
        cache = here / "__pycache__"
        dropped = 0
        for f in cache.glob("*.nbi"):
            if f.stat().st_mtime < newest:
                f.unlink(missing_ok=True)
                dropped += 1
        return dropped
    except OSError:  # read-only install or a concurrent clean-up: numba recompiles if needed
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
        for f in cache.glob("*.nbi"):
            f.unlink(missing_ok=True)
        cache.mkdir(exist_ok=True)
        stamp.write_text(fingerprint)
    except OSError:
        return
