"""adhesio: the Tomas (2007) adhesive elastic-plastic contact model and DEM of cohesive powders.

The main entry points are importable from ``adhesio`` itself:

* materials: :class:`TomasMaterial`, :func:`limestone`, :func:`preset`, :func:`preset_names`,
  :func:`load_toml`;
* one contact: :class:`ContactLab` (drive a contact along any path), :func:`cycle` (a
  piecewise-linear path), :func:`limits_at` / :func:`limits_table` (the ``adhesio limits``
  calculator) and :func:`range_warnings` (where a result leaves the model's assumptions);
* DEM: :class:`Simulation`, :class:`ParticleState`, :class:`ContactModel` with the contact
  models :class:`HertzMindlin` and :class:`Tomas2007`, walls :class:`PlaneWall`, :class:`Servo`,
  :func:`box_walls`;
* powder tests: :class:`CellSpec`, :class:`ShearProtocol`, :class:`ShearTest`,
  :func:`run_compression`;
* the paper's figures: :func:`figure_data`, :func:`write_figures`.

Subpackages: ``adhesio.contact`` (the contact laws, one module per degree of freedom, usable on
their own), ``adhesio.dem`` (the DEM engine built on them), ``adhesio.powder`` (shear cell and
confined compression).  SI units throughout; units are parsed only at the command line and in
TOML files (``adhesio.units``).

Example
-------
>>> from adhesio import limestone, limits_at
>>> round(limits_at(limestone(), 50e-9)["F_H_linear"] * 1e9, 2)   # adhesion force [nN]
14.48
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

from .material import TomasMaterial, limestone, preset, preset_names  # noqa: E402
from .units import load_toml  # noqa: E402

__version__ = "0.1.0"

#: name -> module of the entry points imported on first use (``import adhesio`` stays light:
#: the DEM engine and the powder tests load only when asked for)
_LAZY = {
    # the single-contact lab and the calculator (adhesio limits)
    "ContactLab": "adhesio.contact.tomas.lab", "LabResult": "adhesio.contact.tomas.lab",
    "cycle": "adhesio.contact.tomas.lab",
    "limits_at": "adhesio.contact.tomas.limits", "limits_table": "adhesio.contact.tomas.limits",
    "range_warnings": "adhesio.contact.tomas.limits",
    # the DEM engine and its contact models
    "Simulation": "adhesio.dem", "ParticleState": "adhesio.dem", "ContactModel": "adhesio.dem",
    "HertzMindlin": "adhesio.dem", "Tomas2007": "adhesio.dem", "PlaneWall": "adhesio.dem",
    "Servo": "adhesio.dem", "box_walls": "adhesio.dem",
    # the powder tests
    "CellSpec": "adhesio.powder.sample", "ShearProtocol": "adhesio.powder.shear",
    "ShearTest": "adhesio.powder.shear", "run_compression": "adhesio.powder.compression",
    # the paper's figures
    "figure_data": "adhesio.figures", "write_figures": "adhesio.figures",
}

__all__ = ["TomasMaterial", "limestone", "load_toml", "preset", "preset_names", *_LAZY,
           "__version__"]


def __getattr__(name):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'adhesio' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
