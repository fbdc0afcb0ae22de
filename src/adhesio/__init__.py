"""adhesio: the Tomas (2007) adhesive elastic-plastic contact model and DEM of cohesive powders.

``adhesio.contact`` holds the contact laws, their per-contact history and the single-contact lab;
it is usable on its own.  ``adhesio.dem`` builds a DEM engine on it.
"""
from .material import TomasMaterial, limestone, load_toml, preset, preset_names

__version__ = "0.1.0"
__all__ = ["TomasMaterial", "limestone", "load_toml", "preset", "preset_names", "__version__"]
