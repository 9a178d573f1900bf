"""Sample canonical parameters and point clouds for the shared feature battery."""
from __future__ import annotations

import numpy as np

from reference.geometry import CRITERIA, FEATURES
from reference.geometry.linear_models import EXACT

# canonical parameters in the centred frame, one per feature (extended as features land)
SAMPLES = {
    "sphere": {"center": [0.3, -0.2, 0.1], "radius": 2.0},
    "circle2d": {"center": [0.3, -0.2], "radius": 2.0},
    "line2d": {"point": [0.1, 0.2], "direction": [0.6, 0.8]},
    "line3d": {"point": [0.1, 0.2, -0.1], "direction": [0.2, 0.3, 0.9]},
    "plane": {"point": [0.1, 0.2, -0.1], "normal": [0.2, 0.3, 0.9]},
    "cylinder": {"point": [0.1, 0.2, -0.1], "direction": [0.2, 0.3, 0.9], "radius": 1.5},
    # the cone's point is its axis point nearest the origin, so that its radius round-trips unchanged
    "cone": {"point": [0.3, 0.1, -0.1], "direction": [0.2, 0.3, 0.9], "radius": 1.5, "apex_angle_deg": 40.0},
    "circle3d": {"center": [0.1, 0.2, -0.1], "normal": [0.2, 0.3, 0.9], "radius": 1.5},
    "torus": {"center": [0.1, 0.2, -0.1], "normal": [0.2, 0.3, 0.9], "major_radius": 3.0, "minor_radius": 0.7},
}


def sample_params(name):
    p = {}
    for k, v in SAMPLES[name].items():
        p[k] = np.array(v, dtype=float) if isinstance(v, list) else float(v)
    return p


def cloud(name, n=12, seed=0):
    """Points scattered around the sample feature (not on it: residuals nonzero)."""
    from reference.geometry import get_feature

    feat = get_feature(name)
    rng = np.random.default_rng(seed)
    return rng.uniform(-2.5, 2.5, size=(n, feat.dim))


def available():
    """Every registered feature with distance formulas; one without sample parameters is skipped with a reason,
    not left out.  A feature fitted by exact criteria only (the paraboloid) has no formulas to differentiate."""
    import pytest

    return [f if f in SAMPLES else pytest.param(f, marks=pytest.mark.skip(reason=f"no sample parameters for {f} in "
                                                                                    "tests/reference/samples.py"))
            for f in FEATURES if any((f, c) not in EXACT for c in CRITERIA[f])]
