"""What the service tells about features: parameters, conventions, measures."""
from __future__ import annotations

from functools import lru_cache

from reference.compare.submission import CONVENTIONS, FEATURE_SPECS
from reference.geometry import NDIM_FEATURES
from reference.geometry import CRITERIA, FEATURES, get_feature

from ..schemas import FeatureForm, FeaturePublic, ParameterSpec

__all__ = ["feature_list", "PARAMETER_TEXT", "measures_for", "check_filters", "DIFFICULTIES"]

DIFFICULTIES = ("lower", "average", "higher")

# (kind, description) per canonical parameter name (docs/conventions.md, "Features and their canonical parameters")
PARAMETER_TEXT = {
    "center": ("position", "Centre; any units, those of the data."),
    "point": ("position", "Any point on the axis (or line, or plane)."),
    "direction": ("direction", "Axis or line direction; need not be unit length; its sign is free except for cones."),
    "normal": ("direction", "Normal of the plane or circle; need not be unit length; its sign is free."),
    "radius": ("length", "Radius (for a cone: of the cross-section at 'point'; 0 when 'point' is the apex)."),
    "major_radius": ("length", "Distance from the torus centre to the centre of its tube."),
    "minor_radius": ("length", "Radius of the torus tube."),
    "apex_angle_deg": ("angle", "Full apex angle of the cone, in degrees."),
    "semi_axes": ("length", "The ellipse's or ellipsoid's semi-axes, largest first."),
    "axis": ("direction", "The ellipse's major axis (the direction of its largest semi-axis); its sign is free."),
    "axes": ("direction", "The ellipsoid's three unit principal directions as rows, one after another (9 numbers), "
                          "in the order of the semi-axes; each sign is free."),
    "coefficients": ("coefficients", "The paraboloid's [p1, p2, p3, p4, p5, p6] of z = p1 x² + p2 xy + p3 y² + p4 x "
                                     "+ p5 y + p6, in the data's own coordinates."),
}

ZONE_TEXT = ("minimum_zone only: the full width of the narrowest zone holding every point (the form value); "
             "a result may leave it out, and the zone of its feature over the data is then scored.")


def _form_text(feature: str, names: tuple) -> str:
    """One sentence per accepted form (docs/conventions.md, 'Accepted alternative forms')."""
    if names == FEATURE_SPECS[feature][1][0]:
        return "The canonical parameters."
    if "diameter" in names:
        return "The diameter instead of the radius: r = diameter / 2."
    if "distance" in names:
        return ("NIST's cone (.fit line 7): the orthogonal distance s from 'point' to the surface instead of the "
                "radius there: r = s / cos(apex_angle_deg / 2).")
    if "coefficients" in names:
        return ("The plane as the coefficients [a, b, c, d] of a·x + b·y + c·z + d = 0 (open3d, pyransac3d): normal "
                "(a, b, c), point −d·(a, b, c)/(a² + b² + c²), enclosed over the coefficients' quantization.")
    if "apex" in names:
        return "The cone by its apex, its direction and its full apex angle (radius 0 at the apex)."
    return "An alternative form of the same geometry."


# issue 15: the n-D features; a vector has n entries, n the points' number of coordinates (4 to 32)
NDIM_TEXT = {
    ("hyperplane", "point"): ("position", "The exact mean of the points (on the fitted hyperplane); n entries."),
    ("hyperplane", "normal"): ("direction", "Unit normal, largest component positive (its sign is free in a result); "
                                            "n entries."),
    ("hyperplane", "coefficients"): ("coefficients", "Criterion height only: [s1, …, s(n−1), t] of "
                                                     "x_n = s1 x_1 + … + s(n−1) x_(n−1) + t, in the data's coordinates."),
    ("hypersphere", "center"): ("position", "Centre; n entries."),
    ("flat", "point"): ("position", "The exact mean of the points (on the fitted flat); n entries."),
    ("flat", "directions"): ("direction", "k rows of n: an orthonormal basis of the flat, k its dimension (given to "
                                           "the fit: fitref fit --dimension, 'dimension' in POST /v1/fits). The "
                                           "reference's is Gram–Schmidt of the coordinate axes' projections onto "
                                           "the flat, longest first; a result may give any basis of the same span."),
    ("hypersphere", "radius"): ("length", "Radius."),
}


def _ndim_feature(name, crits) -> FeaturePublic:
    from reference.geometry.ndim import MAX_DIM, MIN_DIM

    forms = ([("point", "normal"), ("coefficients",)] if name == "hyperplane" else
             [("point", "directions")] if name == "flat" else [("center", "radius")])
    params = []
    for pname in forms[0]:
        kind, text = NDIM_TEXT[(name, pname)]
        # a vector's length at the smallest dimension (n = 4; a flat's directions: k = 1 row there)
        params.append(ParameterSpec(name=pname, length=0 if pname == "radius" else MIN_DIM, kind=kind,
                                    description=text))
    extra = {}
    if name == "hyperplane":
        kind, text = NDIM_TEXT[(name, "coefficients")]
        extra = {"height": [ParameterSpec(name="coefficients", length=MIN_DIM, kind=kind, description=text)]}
    texts = {("point", "normal"): "The canonical parameters.",
             ("coefficients",): "The canonical parameters of the height criterion (its only form).",
             ("center", "radius"): "The canonical parameters.", ("point", "directions"): "The canonical parameters."}
    return FeaturePublic(
        name=name, dim=MIN_DIM, max_dim=MAX_DIM,
        min_points={"hyperplane": MIN_DIM, "hypersphere": MIN_DIM + 1, "flat": 3}[name],
        criteria=list(crits), parameters=params,
        forms=[FeatureForm(names=list(f), description=texts[f]) for f in forms],
        conventions=["fitref"], measures=measures_for(name), criterion_parameters=extra)


def measures_for(feature: str) -> list[str]:
    """The comparison measures of a feature, from the comparison module."""
    from .scoring import measures_for as _m

    return _m(feature)


@lru_cache
def _features() -> tuple[FeaturePublic, ...]:
    out = []
    for name in FEATURES:
        crits = CRITERIA[name]
        if name in NDIM_FEATURES:
            out.append(_ndim_feature(name, crits))
            continue
        feat = get_feature(name, crits[0])
        params = []
        for pname, length in feat.canonical_shape.items():
            kind, text = PARAMETER_TEXT.get(pname, ("length", pname.replace("_", " ")))
            params.append(ParameterSpec(name=pname, length=length, kind=kind, description=text))
        # issue 14: the zone is a parameter of the minimum-zone criterion only
        extra = ({"minimum_zone": [ParameterSpec(name="zone", length=0, kind="length", description=ZONE_TEXT)]}
                 if "minimum_zone" in crits else {})
        out.append(FeaturePublic(
            name=name, dim=feat.dim, min_points=feat.min_points, criteria=list(crits),
            parameters=params,
            forms=[FeatureForm(names=list(f), description=_form_text(name, f)) for f in FEATURE_SPECS[name][1]],
            conventions=list(CONVENTIONS) if name == "cone" else ["fitref"],
            measures=measures_for(name) + (["zone_difference"] if "minimum_zone" in crits else []),
            criterion_parameters=extra,
        ))
    return tuple(out)


def feature_list() -> list[FeaturePublic]:
    """Every feature the reference library registers."""
    return list(_features())


def check_filters(*, session, feature=None, criterion=None, difficulty=None, suite=None) -> None:
    """Refuse a catalogue filter that no dataset can match (a misspelt ``?feature=cilinder`` is a 422, not [])."""
    from sqlalchemy import select

    from reference.datasets.suites import SUITES

    from ..errors import ValidationFailed
    from ..models import Dataset

    criteria = sorted({c for cs in CRITERIA.values() for c in cs})
    for what, plural, value, known in (("feature", "features", feature, list(FEATURES)),
                                       ("criterion", "criteria", criterion, criteria),
                                       ("difficulty", "difficulties", difficulty, list(DIFFICULTIES))):
        if value is not None and value not in known:
            raise ValidationFailed(f"unknown {what} {value!r}; known {plural}: {', '.join(known)}")
    if suite is not None and suite not in SUITES:
        loaded = set(session.scalars(select(Dataset.suite).where(Dataset.blind.is_(False)).distinct()))
        if suite not in loaded:
            known = sorted(set(SUITES) | loaded)
            raise ValidationFailed(f"unknown suite {suite!r}; known suites: {', '.join(known)}")
