"""The engine's cache check: which source files can make a cached kernel stale."""
from pathlib import Path

import adhesio.dem as dem
from adhesio.dem._cache import _compiled_sources


def test_compiled_sources_are_the_numba_modules_and_what_they_import():
    here = Path(dem.__file__).resolve().parent
    names = {str(p.relative_to(here.parent)) for p in _compiled_sources(here)}
    # kernels, the laws inlined into them, and modules whose constants they freeze
    for must in ("dem/forces.py", "dem/integrate.py", "dem/laws/__init__.py",
                 "dem/laws/tomas2007.py", "dem/laws/luding.py", "contact/history.py",
                 "contact/params.py", "material.py"):
        assert must in names, must
    # Python-only drivers do not drop the compiled engine
    for not_ in ("dem/simulation.py", "dem/runner.py", "dem/scenario.py", "dem/io.py"):
        assert not_ not in names, not_
