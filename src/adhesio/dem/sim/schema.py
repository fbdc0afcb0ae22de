"""Declared checkpoint schemas of the engine's components.

Each stateful component of a :class:`~adhesio.dem.sim.simulation.Simulation` (the particle state,
the contact list, the periodic frame, the walls, the energy ledger, the simulation's own
counters) declares, in one class attribute ``checkpoint``, what a checkpoint holds of it:

* ``name`` -- its group in the file (``/state``, ``/contacts``, ...);
* ``version`` -- the version of that declaration; a file written by an older version is
  brought up to date by the component's ``migrate_checkpoint(fields, version)`` class method,
  a newer one is refused;
* ``state`` -- the attributes that determine the next step: written, and restored in place
  (arrays of the same shape and dtype are overwritten, so engine aliases stay valid);
* ``setup`` -- attributes fixed by the scenario: written, and on restore compared with the
  freshly built simulation's (a checkpoint of another set-up is refused, naming the field).

A component may instead give the whole of its part through ``state_dict()`` /
``load_state_dict(dict)`` (the contact list does: its rows are stored without the unused
capacity).  Contact-law history is versioned per law: the file records each law's history
``layout`` and rows of an older layout go through that law's ``migrate``
(:class:`adhesio.dem.laws.base.ContactLaw`).  :mod:`adhesio.dem.io` reads and writes this.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Schema:
    """What a checkpoint holds of one component (see the module docstring)."""

    name: str
    version: int
    state: tuple[str, ...] = ()
    setup: tuple[str, ...] = ()

    def fields(self) -> tuple[str, ...]:
        return self.state + self.setup


__all__ = ["Schema"]
