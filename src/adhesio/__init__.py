"""adhesio: the Tomas (2007) adhesive elastic-plastic contact model and DEM of cohesive powders.

``adhesio.contact`` holds the contact laws, their per-contact history and the single-contact lab;
it is usable on its own.  ``adhesio.dem`` builds a DEM engine on it.
"""
import os as _os


def _prefer_openmp() -> None:
    """Make numba try OpenMP before TBB for its parallel loops (docs/performance.md).

    numba's TBB layer creates and tears down a task arena at every parallel loop; with the
    short loops of a few thousand particles a 2-thread shear-cell run spent most of its time
    there (no progress in 9 minutes where OpenMP took 90 s). The user's own
    NUMBA_THREADING_LAYER / NUMBA_THREADING_LAYER_PRIORITY settings win."""
    if "NUMBA_THREADING_LAYER" in _os.environ or "NUMBA_THREADING_LAYER_PRIORITY" in _os.environ:
        return
    import numba

    numba.config.THREADING_LAYER_PRIORITY = ["omp", "tbb", "workqueue"]


_prefer_openmp()

from .material import TomasMaterial, limestone, load_toml, preset, preset_names  # noqa: E402

__version__ = "0.1.0"
__all__ = ["TomasMaterial", "limestone", "load_toml", "preset", "preset_names", "__version__"]
