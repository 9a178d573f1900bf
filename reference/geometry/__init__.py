"""The features, one module each, and the registry that names them."""
from __future__ import annotations

from ..errors import UnknownFeatureError
from .base import Chart, Feature
from .circle2d import FEATURE as _circle2d
from .cone import FEATURE as _cone
from .cylinder import FEATURE as _cylinder
from .line2d import FEATURE as _line2d
from .line3d import FEATURE as _line3d
from .plane import FEATURE as _plane
from .sphere import FEATURE as _sphere

__all__ = ["Chart", "Feature", "FEATURES", "CRITERIA", "get_feature"]

_REGISTRY = {
    ("sphere", "orthogonal"): _sphere,
    ("circle2d", "orthogonal"): _circle2d,
    ("line2d", "orthogonal"): _line2d,
    ("line3d", "orthogonal"): _line3d,
    ("plane", "orthogonal"): _plane,
    ("cylinder", "orthogonal"): _cylinder,
    ("cone", "orthogonal"): _cone,
}

FEATURES = tuple(sorted({name for name, _ in _REGISTRY}))
CRITERIA = {name: tuple(c for f, c in _REGISTRY if f == name) for name in FEATURES}


def get_feature(name: str, criterion: str = "orthogonal") -> Feature:
    """The feature object for a name and criterion, or a clear error."""
    if name not in FEATURES:
        raise UnknownFeatureError(f"unknown feature {name!r}; known features: {', '.join(FEATURES)}")
    try:
        return _REGISTRY[(name, criterion)]
    except KeyError:
        raise UnknownFeatureError(
            f"the criterion {criterion!r} is not available for a {name}; available: {', '.join(CRITERIA[name])}"
        ) from None
