"""The engine's cache check: which source files can make a cached kernel stale."""
from pathlib import Path

import adhesio.dem as dem
from adhesio.dem._cache import _compiled_sources


def test_compiled_sources_are_the_numba_modules_and_what_they_import():
    here = Path(dem.__file__).resolve().parent
    names = {str(p.relative_to(here.parent)) for p in _compiled_sources(here)}
    # kernels, the laws inlined into them, and modules whose constants they freeze
    for must in ("dem/engine/forces.py", "dem/engine/integrate.py", "dem/engine/groups.py",
                 "dem/laws/__init__.py", "dem/laws/tomas2007.py", "dem/laws/luding.py",
                 "dem/geometry/kernels.py", "contact/tomas/history.py", "contact/tomas/params.py",
                 "contact/peers/hertz_mindlin.py", "material.py"):
        assert must in names, must
    # Python-only drivers do not drop the compiled engine
    for not_ in ("dem/sim/simulation.py", "dem/runner.py", "dem/scenario/reader.py",
                 "dem/io/checkpoint.py"):
        assert not_ not in names, not_


def test_the_cache_folders_are_those_of_every_subpackage_of_dem():
    """Kernels live in dem/engine, dem/laws and dem/geometry: the cache check looks at the
    __pycache__ of each (a stale entry in any of them would survive otherwise)."""
    from adhesio.dem._cache import _cache_dirs

    here = Path(dem.__file__).resolve().parent
    dirs = set(_cache_dirs(here))
    for sub in ("engine", "sim", "laws", "geometry", "io", "scenario"):
        assert here / sub in dirs, sub
    assert here in dirs and not any(d.name == "__pycache__" for d in dirs)
