import pytest
from mpmath import iv, mp


@pytest.fixture(autouse=True)
def _reset_mpmath_precision():
    """Every test starts and ends at mpmath's default precision (as mpmath's own tests)."""
    mp.dps = 15
    iv.dps = 15
    yield
    mp.dps = 15
    iv.dps = 15
