"""The compiled engine: numba kernels and the named tuples of arrays they take.

``groups`` (the kernels' arguments P, C, W, F, T), ``forces`` (the contact pass), ``integrate``
(velocity Verlet and the compiled step loop), ``neighbors`` (the cell list), ``stress`` (the
per-cell stress kernel and the Love-Weber average) and ``_views`` (array views for the
kernels).  Nothing here composes a simulation: that is :mod:`adhesio.dem.sim`."""
