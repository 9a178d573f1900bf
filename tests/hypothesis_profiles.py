"""Hypothesis profiles: the same examples on every run, nothing remembered between runs.

Imported by the test packages (tests/reference/__init__.py, tests/service/__init__.py), so the
profile is the default before any test module applies its own ``@settings`` (which inherit from
it).  ``fitref`` is loaded by default and under CI=true; set HYPOTHESIS_PROFILE=explore to draw
new random examples locally (a failure it finds should then become a fixed case).
"""
from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("fitref", derandomize=True, database=None, print_blob=True)
settings.register_profile("explore", derandomize=False, database=None, print_blob=True)

_profile = os.environ.get("HYPOTHESIS_PROFILE", "fitref")
if os.environ.get("CI", "").lower() == "true":
    _profile = "fitref"     # CI always runs the fixed examples
settings.load_profile(_profile)
