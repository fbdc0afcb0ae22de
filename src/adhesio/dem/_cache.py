"""Numba's on-disk cache is keyed on the source file of each compiled function only: a cached
engine kernel keeps the machine code of the contact laws it inlined even after those laws'
files changed.  Before the engine's modules are imported, drop engine cache entries that are
older than any source file they may depend on (adhesio/contact/*.py, adhesio/dem/*.py)."""
from __future__ import annotations

from pathlib import Path


def drop_stale_engine_caches() -> int:
    here = Path(__file__).resolve().parent
    try:
        deps = list((here.parent / "contact").glob("*.py")) + list(here.glob("*.py"))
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
