"""What the service tells about features: parameters, conventions, measures."""
from __future__ import annotations

from functools import lru_cache

from reference.compare.submission import CONVENTIONS, FEATURE_SPECS
from reference.geometry import CRITERIA, FEATURES, get_feature

from ..schemas import FeatureForm, FeaturePublic, ParameterSpec

__all__ = ["feature_list", "PARAMETER_TEXT", "measures_for"]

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
}


def _form_text(feature: str, names: tuple) -> str:
    """One sentence per accepted form (docs/conventions.md, 'Accepted alternative forms')."""
    if names == FEATURE_SPECS[feature][1][0]:
        return "The canonical parameters."
    if "diameter" in names:
        return "The diameter instead of the radius: r = diameter / 2."
    if "distance" in names:
        return ("NIST's cone (.fit line 7): the orthogonal distance s from 'point' to the surface instead of the "
                "radius there: r = s / cos(apex_angle_deg / 2).")
    if "apex" in names:
        return "The cone by its apex, its direction and its full apex angle (radius 0 at the apex)."
    return "An alternative form of the same geometry."


def measures_for(feature: str) -> list[str]:
    """The comparison measures of a feature, from the comparison module."""
    from .scoring import measures_for as _m

    return _m(feature)


@lru_cache
def _features() -> tuple[FeaturePublic, ...]:
    out = []
    for name in FEATURES:
        crits = CRITERIA[name]
        feat = get_feature(name, crits[0])
        params = []
        for pname, length in feat.canonical_shape.items():
            kind, text = PARAMETER_TEXT.get(pname, ("length", pname.replace("_", " ")))
            params.append(ParameterSpec(name=pname, length=length, kind=kind, description=text))
        out.append(FeaturePublic(
            name=name, dim=feat.dim, min_points=feat.min_points, criteria=list(crits),
            parameters=params,
            forms=[FeatureForm(names=list(f), description=_form_text(name, f)) for f in FEATURE_SPECS[name][1]],
            conventions=list(CONVENTIONS) if name == "cone" else ["fitref"],
            measures=measures_for(name),
        ))
    return tuple(out)


def feature_list() -> list[FeaturePublic]:
    """Every feature the reference library registers."""
    return list(_features())
