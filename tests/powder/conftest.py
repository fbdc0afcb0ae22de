import pytest

from adhesio import dem
from adhesio.powder.sample import CellSpec


@pytest.fixture(scope="session")
def hm_glass():
    """Cohesionless, frictional, soft spheres (1 mm, E = 1 GPa, mu = 0.5): fast and quasi-static."""
    return dem.HertzMindlin(E=1e9, nu=0.25, mu=0.5, restitution=0.5)


@pytest.fixture(scope="session")
def small_spec():
    return CellSpec(n=150, d50=1e-3, seed=3)
