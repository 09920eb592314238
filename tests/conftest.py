import pytest

from beetle_sim.walker import Walker


@pytest.fixture(scope="module")
def walker() -> Walker:
    """One default beetle per test module; tests reset it before use."""
    return Walker()
