"""DEM engine of adhesio: spheres, walls, periodic boxes, Hertz-Mindlin and Tomas (2007) contacts.

A simulation in a few lines::

    from adhesio import dem
    state = dem.ParticleState.spheres(x, radius=0.5e-3, density=2700)
    model = dem.ContactModel([dem.HertzMindlin(E=1e7, nu=0.28, mu=0.5, restitution=0.5)])
    sim = dem.Simulation(state, model, walls=[dem.PlaneWall((0, 0, 0), (0, 0, 1))], dt=5e-6)
    sim.run(1000)

See docs/dem.md for the design, the sign conventions and the validation.
"""
from .state import ParticleState

__all__ = ["ParticleState"]
