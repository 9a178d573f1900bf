"""What the service tells about features: parameters, conventions, measures."""
from __future__ import annotations

from functools import lru_cache

from reference.geometry import CRITERIA, FEATURES, get_feature

from ..schemas import FeaturePublic, ParameterSpec

__all__ = ["feature_list", "PARAMETER_TEXT", "measures_for"]

# (kind, description) per canonical parameter name (DESIGN.md, "Features and their canonical parameters")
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
            parameters=params, measures=measures_for(name),
        ))
    return tuple(out)


def feature_list() -> list[FeaturePublic]:
    """Every feature the reference library registers."""
    return list(_features())
