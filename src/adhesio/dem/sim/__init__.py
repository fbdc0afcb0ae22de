"""The simulation, composed of Python components around the compiled engine.

``simulation`` (``Simulation``), ``state`` (``ParticleState``), ``contacts`` (the persistent
contact list), ``frame`` (periodic and Lees-Edwards boxes), ``walls`` (plane walls, servos,
``WallSet``), ``ledger`` (the energy ledger), ``rebuild`` (the Verlet-list rebuild),
``models`` (``ContactModel``: materials to per-pair laws), ``timestep`` (the stable step) and
``schema`` (each component's versioned checkpoint fields)."""
