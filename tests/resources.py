"""What the suite needs from outside Python: skipped with a reason locally, a failure in CI.

``.ci/run`` (CI=true) installs chromium and the third-party fitters and has PostgreSQL
running, so there a missing one means the run does not test what it says it does.
"""
from __future__ import annotations

import importlib
import os
from typing import NoReturn

import pytest

IN_CI = os.environ.get("CI") == "true"


def unavailable(what: str) -> NoReturn:
    """Skip the test because ``what`` is missing, or fail it when CI=true."""
    if IN_CI:
        pytest.fail(f"{what}; CI=true, where .ci/run provides it, so this fails instead of skipping", pytrace=False)
    pytest.skip(what)


def require_module(name: str, why: str):
    """Import ``name`` or call :func:`unavailable` (at module level: the whole module is skipped or fails)."""
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        if IN_CI:
            raise RuntimeError(f"{name} is not importable ({exc}); {why}; CI=true, where .ci/run installs it") from exc
        pytest.skip(f"{name} is not installed ({why})", allow_module_level=True)
