"""The features, one module each, and the registry that names them."""
from __future__ import annotations

from ..errors import InputError, UnknownFeatureError, a_or_an
from .base import Chart, Feature
from .circle2d import FEATURE as _circle2d
from .circle3d import FEATURE as _circle3d
from .circle3d import PROJECTED as _circle3d_projected
from .cone import FEATURE as _cone
from .cylinder import FEATURE as _cylinder
from .ellipse import FEATURE as _ellipse
from .ellipse import FEATURE_QUADRATIC_FORM as _ellipse_qf
from .ellipsoid import FEATURE as _ellipsoid
from .ellipsoid import FEATURE_QUADRATIC_FORM as _ellipsoid_qf
from .line2d import FEATURE as _line2d
from .line3d import FEATURE as _line3d
from .plane import FEATURE as _plane
from .sphere import FEATURE as _sphere
from .torus import FEATURE as _torus
from .sphere_directional import FEATURE as _sphere_directional
from .sphere_directional import FEATURE_POLAR as _sphere_directional_polar
from .sphere_range import FEATURE_POLAR as _sphere_orthogonal_polar

__all__ = ["Chart", "Feature", "FEATURES", "NDIM_FEATURES", "CRITERIA", "COORDINATES", "CONTACT_PAIRS", "FIT_FEATURES", "FIT_CRITERIA",
           "get_feature"]

_REGISTRY = {
    ("sphere", "orthogonal"): _sphere,
    ("sphere", "directional"): _sphere_directional,
    ("circle2d", "orthogonal"): _circle2d,
    ("circle3d", "orthogonal"): _circle3d,
    ("circle3d", "projected"): _circle3d_projected,
    ("line2d", "orthogonal"): _line2d,
    ("line3d", "orthogonal"): _line3d,
    ("plane", "orthogonal"): _plane,
    ("cylinder", "orthogonal"): _cylinder,
    ("cone", "orthogonal"): _cone,
    ("torus", "orthogonal"): _torus,
    # seed 002 §6 (issue 15): the ellipse and ellipsoid by geometric distances, and by §6.1's quadratic form
    ("ellipse", "orthogonal"): _ellipse,
    ("ellipsoid", "orthogonal"): _ellipsoid,
    ("ellipse", "quadratic_form"): _ellipse_qf,
    ("ellipsoid", "quadratic_form"): _ellipsoid_qf,
}

# range data given as polar triples (d, φ, θ) from a scanner at the origin
_POLAR = {
    ("sphere", "orthogonal"): _sphere_orthogonal_polar,
    ("sphere", "directional"): _sphere_directional_polar,
}

# the exact criteria of seed 002 (height, squared_lengths, quadratic_coefficients; reference.fitting.linear and
# .eigen), after each feature's own: fitted, scored (reference.compare.algebraic), in datasets and test runs
from .linear_models import EXACT as _EXACT  # noqa: E402

# --- n-D features (issue 15: hyperplane, hypersphere; reference.geometry.ndim): one object per dimension
from .ndim import MIN_DIM as NDIM_MIN, NDIM_CRITERIA, ndim_feature  # noqa: E402

NDIM_FEATURES = tuple(NDIM_CRITERIA)
# --- end n-D

FEATURES = tuple(sorted({name for name, _ in _REGISTRY} | {name for name, _ in _EXACT} | set(NDIM_FEATURES)))
CRITERIA = {name: tuple(c for f, c in _REGISTRY if f == name) + tuple(c for f, c in _EXACT if f == name)
            + NDIM_CRITERIA.get(name, ()) for name in FEATURES}
COORDINATES = ("cartesian", "polar")


def get_feature(name: str, criterion: str = "orthogonal", coordinates: str = "cartesian", dim: int | None = None,
                k: int | None = None) -> Feature:
    """The feature object for a name, criterion and kind of data rows, or a clear error.

    ``dim``: the points' number of coordinates, for the n-D features (``NDIM_FEATURES``); without it their
    object at the smallest dimension they take (4) is returned (for what does not depend on n).  ``k``: a
    flat's dimension (required with ``dim``; 1 for that template).
    """
    if name not in FIT_FEATURES:
        raise UnknownFeatureError(f"unknown feature {name!r}; known features: {', '.join(FIT_FEATURES)}")
    if name in NDIM_FEATURES:                       # issue 15: n-D features
        if criterion not in NDIM_CRITERIA[name]:
            raise UnknownFeatureError(f"the criterion {criterion!r} is not available for {a_or_an(name)}; available: "
                                      f"{', '.join(FIT_CRITERIA[name])}")
        if coordinates == "polar":
            raise UnknownFeatureError(f"polar range data are not available for {a_or_an(name)} fitted by the {criterion} "
                                      f"criterion")
        if coordinates != "cartesian":
            raise InputError(f"coordinates must be 'cartesian' or 'polar', got {coordinates!r}")
        if name == "flat":
            return ndim_feature(name, criterion, NDIM_MIN if dim is None else dim, 1 if dim is None and k is None else k)
        return ndim_feature(name, criterion, NDIM_MIN if dim is None else dim)
    try:
        # a contact-based criterion uses the feature's geometry (its parameters and distances) as it is
        key = (name, "orthogonal" if (name, criterion) in CONTACT_PAIRS else criterion)
        feat = _REGISTRY.get(key) or _EXACT[key]
    except KeyError:
        raise UnknownFeatureError(
            f"the criterion {criterion!r} is not available for {a_or_an(name)}; available: {', '.join(FIT_CRITERIA[name])}"
        ) from None
    if coordinates == "cartesian":
        return feat
    if coordinates != "polar":
        raise InputError(f"coordinates must be 'cartesian' or 'polar', got {coordinates!r}")
    try:
        return _POLAR[(name, criterion)]
    except KeyError:
        raise UnknownFeatureError(f"polar range data are not available for {a_or_an(name)} fitted by the {criterion} criterion") from None


# the contact-based criteria (issue 14): a feature lists them once reference.fitting.minimax registers its solver
from ..fitting.minimax import CONTACT_CRITERIA as _CONTACT_CRITERIA, SOLVERS as _CONTACT_SOLVERS  # noqa: E402

CONTACT_PAIRS = tuple((f, c) for f in FEATURES for c in _CONTACT_CRITERIA if (f, c) in _CONTACT_SOLVERS)
CRITERIA = {name: CRITERIA[name] + tuple(c for f, c in CONTACT_PAIRS if f == name) for name in FEATURES}
#: the features and criteria ``fit`` takes: since issues 14 and 15 the same as FEATURES and CRITERIA
FIT_FEATURES = FEATURES
FIT_CRITERIA = CRITERIA
