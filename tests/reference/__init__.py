"""Tests of the reference library."""
from tests import hypothesis_profiles  # noqa: F401  (fixed hypothesis examples, before any @settings)
