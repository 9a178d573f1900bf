"""One battery over every feature: identity, translation and exact rotation leave the measures unchanged."""
from __future__ import annotations

from decimal import Decimal

import numpy as np
import pytest
from mpmath import mp

from reference.compare import MEASURES, compare

from .compare_cases import ref_block, sub
from .test_compare_uncertainty import FEATURES, _perturb, _random_feature


def _case(feature, seed=11):
    rng = np.random.default_rng(seed)
    R, pts = _random_feature(feature, rng)
    T = _perturb(R, rng, mp.mpf("1e-3"))
    return R, T, pts


def _move(params, pts, shift, rotate):
    """Translate by ``shift``, then turn 90° about z, (x, y, z) → (−y, x, z) (in 2D (x, y) → (−y, x)), exactly."""
    def turn(v):
        return [-v[1], v[0]] + list(v[2:]) if rotate else list(v)

    out = {}
    for k, v in params.items():
        if k in ("center", "point"):
            out[k] = turn([x + mp.mpf(s) for x, s in zip(v, shift)])
        elif k in ("direction", "normal"):
            out[k] = turn(v)
        else:
            out[k] = v
    moved = [[str(Decimal(x) + Decimal(s)) for x, s in zip(p, shift)] for p in pts]
    moved = [turn([Decimal(x) for x in p]) for p in moved]
    return out, [[str(x) for x in p] for p in moved]


@pytest.mark.parametrize("feature", FEATURES)
def test_identity_gives_zero_measures(feature):
    R, _, pts = _case(feature)
    res = compare(feature, ref_block(R), sub(feature, R), pts)
    assert list(res.measures) == list(MEASURES[feature])
    for name, m in res.measures.items():
        assert abs(m.value) <= m.bound < mp.mpf(10) ** -35, name
    assert res.objective_excess == 0


@pytest.mark.parametrize("feature", FEATURES)
@pytest.mark.parametrize("rotate", [False, True])
def test_rigid_motion_leaves_the_measures_unchanged(feature, rotate):
    R, T, pts = _case(feature)
    base = compare(feature, ref_block(R), sub(feature, T), pts)
    shift = ["1234.5", "-876.25", "0.125"][: len(pts[0])]
    R2, pts2 = _move(R, pts, shift, rotate)
    T2, _ = _move(T, pts, shift, rotate)
    moved = compare(feature, ref_block(R2), sub(feature, T2), pts2)
    for name, m in base.measures.items():
        n = moved.measures[name]
        assert abs(m.value - n.value) <= m.bound + n.bound, name
    assert abs(base.objective_excess - moved.objective_excess) < mp.mpf(10) ** -20
