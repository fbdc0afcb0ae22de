import pytest

from adhesio import limestone


@pytest.fixture(scope="session")
def lime():
    """The paper's limestone (Sect. 3.7)."""
    return limestone()
