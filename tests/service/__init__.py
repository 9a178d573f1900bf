"""Tests of the service."""
from tests import hypothesis_profiles  # noqa: F401  (fixed hypothesis examples, before any @settings)
