"""Honesty of the certificate (issue 2, item 5) on null-space datasets whose exact answer is known.

The datasets are written *unrounded* (50 significant digits), so the
construction's truth is the exact minimiser of the data as given, up to the
writing of the coordinates — which is checked here to lie far below the
bounds, with a Newton step at the truth.  Then the true error of every
published parameter must never exceed its bound: over many seeded cases of
every feature, near and far from the origin (up to 10⁶ mm), on partial arcs,
caps and sectors, and with large residuals.

Two properties complete it: a rigid motion of the points moves the fitted
geometry with them, and no perturbed candidate beats the reference objective.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mpmath import mp

from reference.numerics.arith import MP
from reference.fitting.fit import fit, prepare_points
from reference.datasets.generate import (
    canonical_at,
    construct,
    internal_from_canonical,
    point_strings,
    truth_errors,
)
from reference.datasets.generate import GENERATED_PAIRS
from reference.geometry import get_feature
from reference.numerics.numbers import decimals_for, fixed
from reference.datasets.suites import example_design

# the directional criterion's certification is checked in test_sphere_directional.py
PAIRS = [p for p in GENERATED_PAIRS if p[0] not in ("ellipse", "ellipsoid")]  # the ellipse and ellipsoid: tests/reference/test_ellipse.py (their own construction, certificate and interval checks)
KINDS = ("near", "far", "partial", "noisy", "few", "farther")
CURVED = {"sphere", "circle2d", "circle3d", "cylinder", "cone", "torus"}


def _flat(x):
    return list(x) if isinstance(x, list) else [x]


def _case(feature, criterion, kind, seed):
    """An unrounded design of the given kind (every kind exercises one axis of difficulty)."""
    rng = np.random.default_rng(seed)
    kw = {"decimals": None, "seed": seed, "n_points": int(rng.integers(10, 21)),
          "size": float(f"{math.exp(rng.uniform(0, math.log(500))):.3g}"),
          "orientation": ("x", "y", "z", "xy45", "xz45", "random")[seed % 6] if feature not in ("circle2d", "line2d")
          else ("x", "y", "xy45", "random")[seed % 4]}
    kw["position"] = float(f"{rng.uniform(0, 1000):.4g}")
    kw["residual"] = float(f"{10 ** rng.uniform(-4, -2):.2g}")
    if kind == "far":
        kw["position"] = float(f"{10 ** rng.uniform(4, 5):.4g}")
    elif kind == "farther":
        kw["position"] = 1e6
    elif kind == "partial":
        kw["extent_deg"] = float(f"{rng.uniform(5, 40):.2g}")
        kw["tube_extent_deg"] = 120.0
        kw["aspect"] = 0.05
        kw["residual"] = float(f"{10 ** rng.uniform(-6, -4):.2g}")
    elif kind == "noisy":
        kw["residual"] = float(f"{rng.uniform(0.01, 0.03):.2g}")
        kw["extent_deg"] = float(f"{rng.uniform(120, 360):.3g}")
    elif kind == "few":
        # one or two points more than parameters: small residuals keep the truth the global minimum
        kw["n_points"] = get_feature(feature, criterion).min_points + 2
        kw["residual"] = float(f"{10 ** rng.uniform(-6, -4):.2g}")
    return example_design(feature, criterion, **kw)


def _exact_minimiser(result, points, truth):
    """The exact minimiser of the data as written, from the truth by one Newton step (100 digits).

    Returns (minimiser, offset): the canonical minimiser restated at the fit's
    origin, and per entry the truth's distance to it.  The truth is stationary
    for the unwritten points to ~1e-60, so the step only corrects the writing
    of the coordinates, and its own error (~step²) is far below anything
    compared here.
    """
    feat = result.internal["feature"]
    chart = result.internal["chart"]
    _, c0, centred, _ = prepare_points(points, feat.dim, centre=getattr(feat, "centred", True))
    with mp.workdps(100):
        c0m = [mp.mpf(str(c)) for c in c0]
        t = canonical_at(result.feature, truth, c0m)
        local = {k: ([a - b for a, b in zip(v, c0m)] if k in feat.position_entries else v) for k, v in t.items()}
        q, _ = internal_from_canonical(feat, local, chart)
        X = MP.array(centred)
        _, g, H = feat.system(q, chart, X, MP, 2)
        step = mp.lu_solve(mp.matrix(H.tolist()), -mp.matrix(list(g)))
        q_min = [q[i] + step[i] for i in range(len(q))]
        m = feat.canonical(q_min, chart, MP)
        m = {k: ([a + b for a, b in zip(v, c0m)] if k in feat.position_entries else v) for k, v in m.items()}
        m = canonical_at(result.feature, m, c0m)
        off = {}
        for k in m:
            if isinstance(m[k], list):
                sign = -1 if k in ("direction", "normal") and mp.fsum(a * b for a, b in zip(m[k], t[k])) < 0 else 1
                off[k] = [abs(a - sign * b) for a, b in zip(m[k], t[k])]
            else:
                off[k] = abs(m[k] - t[k])
    return m, off


@pytest.mark.parametrize("feature,criterion", PAIRS)
@pytest.mark.parametrize("kind", KINDS)
def test_true_error_never_exceeds_the_bound(feature, criterion, kind):
    if kind == "partial" and feature in ("line2d", "line3d"):
        kind = "far"     # a line has no arc; its hard case is a short segment far away
    checked = 0
    for seed in (101, 202, 303, 404, 505, 606):
        if checked == 2:
            break
        design = _case(feature, criterion, kind, seed + 17 * KINDS.index(kind))
        con = construct(design)
        pts = point_strings(con)
        res = fit(feature, pts, criterion=criterion)
        assert res.status == "certified", (design, res.message)
        if kind == "few" and mp.mpf(res.objective) < _objective(feature, criterion, con.truth, pts) * (1 - mp.mpf("1e-9")):
            # with min_points + 1 points the constructed stationary point need not be the lowest
            # minimum; a fit that finds a lower one is right, and the truth says nothing of its bound
            continue
        minimiser, offset = _exact_minimiser(res, pts, con.truth)
        errs = truth_errors(res, minimiser)
        far = max(max(_flat(e)) / max(abs(x) for x in _flat(minimiser[k]) + [mp.mpf(design.size)])
                  for k, e in errs.items())
        if far > 1e-20 and criterion == "orthogonal":
            # another minimum than the construction's: only acceptable if it is a better one
            e_ref = _objective(feature, criterion, res.parameters, pts)
            e_true = _objective(feature, criterion, minimiser, pts)
            assert e_ref < e_true, (design, "the certified reference is a worse minimum than the truth")
            continue
        for k in errs:
            scale = mp.mpf(10) ** -res.certified_digits * max(abs(x) for x in _flat(minimiser[k]) + [mp.mpf(design.size)])
            for e, b, o in zip(_flat(errs[k]), _flat(res.bounds[k]), _flat(offset[k])):
                # the truth is the exact minimiser to far beyond the certified digits ...
                assert o < mp.mpf("1e-3") * scale, (k, o, scale, design)
                # ... and the true error of every published value is within its bound
                assert e <= mp.mpf(b), (k, mp.nstr(e, 5), b, design)
        checked += 1     # counted only once every published value's bound was compared with its true error
    assert checked == 2, f"only {checked} of the designs had their bounds checked against the truth"


def _rotation(quat):
    """The rotation of a (non-zero) quaternion, in mpmath, orthonormal to the working precision."""
    w, x, y, z = (mp.mpf(repr(float(v))) for v in quat)
    n = mp.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]


def _apply(R, t, v):
    return [mp.fsum(R[i][j] * v[j] for j in range(len(v))) + (t[i] if t is not None else 0) for i in range(len(v))]


def _written(points):
    big = max(abs(x) for p in points for x in p)
    places = decimals_for(big, 50)
    return [[fixed(x, places) for x in p] for p in points]


PAIRS_3D = [(f, c) for f, c in PAIRS if get_feature(f, c).dim == 3]


@pytest.mark.parametrize("feature,criterion", PAIRS_3D)
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    quat=st.tuples(*[st.floats(-1, 1, allow_nan=False) for _ in range(4)]).filter(lambda q: sum(v * v for v in q) > 0.1),
    shift=st.tuples(*[st.integers(-20000, 20000) for _ in range(3)]),
    seed=st.integers(0, 10_000),
)
def test_a_rigid_motion_moves_the_fit_with_the_points(feature, criterion, quat, shift, seed):
    design = example_design(feature, criterion, decimals=None, seed=seed, n_points=12, residual=0.005)
    con = construct(design)
    with mp.workdps(con.dps):
        R = _rotation(quat)
        t = [mp.mpf(s) / 7 for s in shift]
        if not getattr(get_feature(feature, criterion), "centred", True):
            t = [mp.mpf(0)] * 3     # range data: only rotations about the scanner leave the rays' geometry alone
        moved = [_apply(R, t, p) for p in con.points]
        a = fit(feature, _written(con.points), criterion=criterion)
        b = fit(feature, _written(moved), criterion=criterion)
        assert a.status == b.status == "certified"
        feat = get_feature(feature, criterion)
        # a's geometry carried by the motion and restated at b's frame origin
        carried = {}
        for k, v in a.parameters.items():
            vm = [mp.mpf(x) for x in v] if isinstance(v, list) else mp.mpf(v)
            if k in feat.position_entries:
                vm = _apply(R, t, vm)
            elif isinstance(vm, list):
                vm = _apply(R, None, vm)
            carried[k] = vm
        carried = canonical_at(feature, carried, [mp.mpf(str(c)) for c in b.internal["c0"]])
        extent = max(abs(x) for p in moved for x in p) + design.size
        for k, v in b.parameters.items():
            ref = carried[k]
            got = [mp.mpf(x) for x in _flat(v)]
            ref = _flat(ref)
            if k in ("direction", "normal") and not (feature == "cone" and k == "direction"):
                if mp.fsum(x * y for x, y in zip(got, ref)) < 0:
                    ref = [-x for x in ref]
            scale = extent if k in feat.position_entries else (1 if isinstance(v, list) else abs(ref[0]))
            # invariance holds to the certified digits; 1e-25 of the scale leaves the bounds'
            # bookkeeping (rotation of a's bounds, sliding along the axis) out of the test
            for x, y in zip(got, ref):
                assert abs(x - y) <= mp.mpf(10) ** -25 * scale, (k, x, y)


def _objective(feature, criterion, params, points):
    """Σ d² of canonical ``params`` over the decimal ``points`` (mpmath, 80 digits)."""
    feat = get_feature(feature, criterion)
    _, c0, centred, _ = prepare_points(points, feat.dim, centre=getattr(feat, "centred", True))
    with mp.workdps(80):
        c0m = [mp.mpf(str(c)) for c in c0]
        p = canonical_at(feature, params, c0m)
        local = {k: ([a - b for a, b in zip(v, c0m)] if k in feat.position_entries else v) for k, v in p.items()}
        q, chart = internal_from_canonical(feat, local)
        E, _, _ = feat.objective(q, chart, MP.array(centred), MP, 0)
        return E


ORTHOGONAL = [(f, c) for f, c in PAIRS if c == "orthogonal"]


@pytest.mark.parametrize("feature,criterion", ORTHOGONAL)
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**16),
    exponent=st.floats(-25, -2),
)
def test_a_perturbed_candidate_never_beats_the_reference_objective(feature, criterion, seed, exponent):
    design = example_design(feature, criterion, seed=seed % 7, n_points=12, residual=0.01)
    con = construct(design)
    pts = point_strings(con)
    res = fit(feature, pts, criterion=criterion)
    assert res.status == "certified"
    rng = np.random.default_rng(seed)
    feat = get_feature(feature, criterion)
    with mp.workdps(80):
        ref = {k: ([mp.mpf(x) for x in v] if isinstance(v, list) else mp.mpf(v)) for k, v in res.parameters.items()}
        cand = {}
        size = mp.mpf(design.size)
        for k, v in ref.items():
            s = mp.mpf(10) ** mp.mpf(exponent)
            if isinstance(v, list):
                scale = size if k in feat.position_entries else 1
                cand[k] = [x + s * scale * mp.mpf(float(rng.standard_normal())) for x in v]
            else:
                cand[k] = v + s * (size if k != "apex_angle_deg" else 1) * mp.mpf(float(rng.standard_normal()))
        e_ref = _objective(feature, criterion, ref, pts)
        e_cand = _objective(feature, criterion, cand, pts)
        assert e_cand > e_ref
