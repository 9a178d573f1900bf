"""The null-space generator: exact stationarity, distances, reproducibility, rounding, design checks."""
from __future__ import annotations

import numpy as np
import pytest
from mpmath import mp

from reference.datasets.dataset_file import dump_document
from reference.errors import InputError
from reference.fitting.fit import fit
from reference.datasets.generate import (
    Design,
    construct,
    generate_document,
    point_strings,
    rounding_budget,
    truth_errors,
)
from reference.datasets.generate import GENERATED_PAIRS
from reference.geometry import FEATURES, get_feature
from reference.datasets.suites import example_design

PAIRS = [p for p in GENERATED_PAIRS if p[0] not in ("ellipse", "ellipsoid")]  # the ellipse and ellipsoid: tests/reference/test_ellipse.py (their own construction, certificate and interval checks)


def _flat(x):
    return list(x) if isinstance(x, list) else [x]


# --- the objectives, written here from the definitions, independently of reference.geometry ----------

def _dot(a, b):
    return mp.fsum(x * y for x, y in zip(a, b))


def _sub(a, b):
    return [x - y for x, y in zip(a, b)]


def _unit(a):
    n = mp.sqrt(_dot(a, a))
    return [x / n for x in a]


def _cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _frame(n):
    """Two unit vectors completing the unit n to an orthonormal frame (3D), or the normal (2D)."""
    if len(n) == 2:
        return [[-n[1], n[0]]]
    k = min(range(3), key=lambda i: abs(n[i]))
    e = [mp.mpf(int(i == k)) for i in range(3)]
    a = _unit(_sub(e, [_dot(e, n) * x for x in n]))
    return [a, _cross(n, a)]


def _tilted(n, frame, t):
    return _unit([x + mp.fsum(ti * f[i] for ti, f in zip(t, frame)) for i, x in enumerate(n)])


def _radial(pts, c, r):
    return [mp.sqrt(_dot(_sub(p, c), _sub(p, c))) - r for p in pts]


def _objective_terms(feature, criterion, truth, pts):
    """(E, scales): E(t) = Σ d_i² for a local chart t of the feature around the truth (t = 0 is the
    truth), with d the orthogonal distance (the range error along the ray for the directional sphere;
    for the projected circle, the two stages' objectives), and the lever arm of every entry of t.

    Angles are tilts in radians; their lever arm is the largest distance of a point from the
    feature's reference point.
    """
    pos = truth.get("center", truth.get("point"))
    lever = max(mp.sqrt(_dot(_sub(p, pos), _sub(p, pos))) for p in pts)
    one = mp.mpf(1)
    if feature in ("sphere", "circle2d") and criterion == "orthogonal":
        dim = len(pos)
        r = truth["radius"]
        return [(lambda t: _radial(pts, [c + ti for c, ti in zip(pos, t)], r + t[dim]), [one] * (dim + 1))]
    if feature == "sphere":    # directional: the error along each point's own ray from the scanner at 0
        def ranges(t):
            U, R = [c + ti for c, ti in zip(pos, t)], truth["radius"] + t[3]
            out = []
            for x in pts:
                d = mp.sqrt(_dot(x, x))
                p = _dot(U, x) / d
                q2 = _dot(U, U) - p * p
                assert q2 < R * R       # every constructed point is a hit
                out.append(p - mp.sqrt(R * R - q2) - d)
            return out
        return [(ranges, [one] * 4)]
    u = truth.get("direction", truth.get("normal"))
    frame = _frame(u)
    if feature == "plane":
        return [(lambda t: [_dot(_sub(p, pos), _tilted(u, frame, t[1:])) - t[0] for p in pts], [one, lever, lever])]
    if feature == "line2d":
        def line2d(t):
            x0 = [c + t[0] * m for c, m in zip(pos, frame[0])]
            v = _tilted(u, frame, t[1:])
            return [(p[0] - x0[0]) * v[1] - (p[1] - x0[1]) * v[0] for p in pts]
        return [(line2d, [one, lever])]
    if feature in ("line3d", "cylinder", "cone"):
        def axial(t):
            x0 = [c + t[0] * a + t[1] * b for c, a, b in zip(pos, *frame)]
            v = _tilted(u, frame, t[2:4])
            out = []
            for p in pts:
                w = _sub(p, x0)
                rho = mp.sqrt(_dot(_cross(w, v), _cross(w, v)))
                if feature == "line3d":
                    out.append(rho)
                elif feature == "cylinder":
                    out.append(rho - truth["radius"] - t[4])
                else:
                    # the cone's radius grows as r + s·tan β along its direction (β the half apex angle);
                    # the distance to the nappe is (ρ − r − s tan β) cos β
                    beta = mp.radians(truth["apex_angle_deg"]) / 2 + t[5]
                    out.append((rho - truth["radius"] - t[4] - _dot(w, v) * mp.tan(beta)) * mp.cos(beta))
            return out
        return [(axial, [one, one, lever, lever] + [one] * (1 if feature == "cylinder" else 2 if feature == "cone" else 0))]
    if feature in ("circle3d", "torus") and criterion == "orthogonal":
        def ring(t):
            c = [x + ti for x, ti in zip(pos, t)]
            v = _tilted(u, frame, t[3:5])
            R = truth.get("radius", truth.get("major_radius")) + t[5]
            out = []
            for p in pts:
                w = _sub(p, c)
                h = _dot(w, v)
                g = mp.sqrt((mp.sqrt(_dot(w, w) - h * h) - R) ** 2 + h * h)
                out.append(g if feature == "circle3d" else g - truth["minor_radius"] - t[6])
            return out
        return [(ring, [one] * 3 + [lever, lever] + [one] * (1 if feature == "circle3d" else 2))]
    if feature == "circle3d":   # projected: the least-squares plane, then the 2D circle of the projections
        def plane(t):
            return [_dot(_sub(p, pos), _tilted(u, frame, t[1:])) - t[0] for p in pts]

        def circle(t):
            c = [x + t[0] * a + t[1] * b for x, a, b in zip(pos, *frame)]
            proj = [_sub(p, [_dot(_sub(p, pos), u) * x for x in u]) for p in pts]
            return _radial(proj, c, truth["radius"] + t[2])
        return [(plane, [one, lever, lever]), (circle, [one, one, one])]
    raise AssertionError(f"no objective written for {feature} ({criterion})")


def _gradient(dist, k, h):
    """∂(Σd²)/∂t_j at t = 0 by central differences of step h·(lever arm) (error ~h², at the working precision)."""
    def E(t):
        return mp.fsum(d * d for d in dist(t))
    out = []
    for j in range(k):
        tp = [mp.zero] * k
        tm = [mp.zero] * k
        tp[j], tm[j] = h, -h
        out.append((E(tp) - E(tm)) / (2 * h))
    return out


@pytest.mark.parametrize("feature,criterion", PAIRS)
@pytest.mark.parametrize("extent", [360.0, 20.0])
def test_construction_is_an_exact_stationary_point(feature, criterion, extent):
    """The gradient of Σd², with d written in this test from the feature's definition, vanishes at the truth."""
    design = example_design(feature, criterion, extent_deg=extent, residual=0.01, n_points=25, position=1234.5)
    con = construct(design)
    with mp.workdps(120):
        truth = {k: ([mp.mpf(x) for x in v] if isinstance(v, list) else mp.mpf(v)) for k, v in con.truth.items()}
        pts = [[mp.mpf(x) for x in p] for p in con.points]
        for dist, levers in _objective_terms(feature, criterion, truth, pts):
            d0 = dist([mp.zero] * len(levers))
            # the natural size of a gradient entry: 2‖d‖·√n·(lever arm of the entry)
            size = [2 * mp.sqrt(mp.fsum(x * x for x in d0)) * mp.sqrt(len(pts)) * L for L in levers]
            g = _gradient(dist, len(levers), mp.mpf(10) ** -40)
            # measured: at most 7e-57 of that size (circle3d, 20°), 1e-57 (line3d), 7e-82 (projected
            # circle); the construction promises a Newton step below 1e-50 of the size
            for j, (gj, sj) in enumerate(zip(g, size)):
                assert abs(gj) < mp.mpf(10) ** -50 * sj, (j, mp.nstr(gj, 5), mp.nstr(sj, 5))
            # and the check can see a truth off by 1e-30 of the size: every entry's gradient is then far
            # above it (measured: at least 4e-30 of its size)
            for j, L in enumerate(levers):
                off = [mp.zero] * len(levers)
                off[j] = mp.mpf(10) ** -30 * (1 if L == 1 else 1 / L) * design.size
                moved = _gradient(lambda t: dist([a + b for a, b in zip(t, off)]), len(levers), mp.mpf(10) ** -40)
                assert abs(moved[j]) > mp.mpf(10) ** -40 * size[j], (j, mp.nstr(moved[j], 5))
    with mp.workdps(con.dps):
        assert con.stationarity < mp.mpf(10) ** -50     # and the generator's own Newton-step measure agrees
        rms = mp.sqrt(mp.fsum(r**2 for r in con.residuals) / len(con.residuals))
        level = design.size * (design.minor_ratio if feature == "torus" else 1) * design.residual
        # the residuals are scaled to the design's rms level exactly
        assert abs(rms - mp.mpf(repr(level))) < mp.mpf(10) ** -60 * level


@pytest.mark.parametrize("feature,criterion", PAIRS)
def test_points_lie_at_their_residuals_from_the_true_feature(feature, criterion):
    """The distances of the constructed points, by the fitter's own distance function, are the drawn residuals."""
    if criterion != "orthogonal":
        pytest.skip("the two-stage criterion has no single distance function")
    from reference.numerics.arith import MP
    from reference.datasets.generate import canonical_at, internal_from_canonical

    design = example_design(feature, criterion, residual=0.02, n_points=15)
    con = construct(design)
    feat = get_feature(feature, criterion)
    with mp.workdps(con.dps):
        origin = con.points[0]
        local = {k: ([a - b for a, b in zip(v, origin)] if k in feat.position_entries else v)
                 for k, v in canonical_at(feature, con.truth, origin).items()}
        q, chart = internal_from_canonical(feat, local)
        X = MP.array([[a - b for a, b in zip(p, origin)] for p in con.points])
        d = feat.residuals(q, chart, X, MP)
        for di, ri in zip(d, con.residuals):
            assert abs(di - ri) < mp.mpf(10) ** -60 * design.size
        # and by the distance written in this test (its sign conventions aside)
        (dist, levers), = _objective_terms(feature, criterion, con.truth, con.points)
        for di, ri in zip(dist([mp.zero] * len(levers)), con.residuals):
            assert abs(abs(di) - abs(ri)) < mp.mpf(10) ** -60 * design.size


def test_zero_residual_puts_the_points_on_the_feature():
    con = construct(example_design("sphere", residual=0.0, position=0.0))
    with mp.workdps(con.dps):
        for p in con.points:
            assert abs(mp.sqrt(sum((x - c) ** 2 for x, c in zip(p, con.truth["center"]))) - 10) < mp.mpf(10) ** -80


@pytest.mark.parametrize("feature,criterion", PAIRS)
def test_same_design_gives_a_byte_identical_document(feature, criterion):
    design = example_design(feature, criterion, n_points=12, seed=7)
    a = dump_document(generate_document(design, id="x-average-001", suite="open", difficulty="average"))
    b = dump_document(generate_document(design, id="x-average-001", suite="open", difficulty="average"))
    assert a == b
    other = dump_document(generate_document(Design(**{**design.__dict__, "seed": 8}), id="x-average-001",
                                            suite="open", difficulty="average"))
    assert other != a


def test_the_partial_arc_spans_its_extent():
    con = construct(example_design("circle2d", extent_deg=30.0, residual=0.0, position=0.0, n_points=9))
    with mp.workdps(con.dps):
        ang = [mp.atan2(p[1], p[0]) for p in con.points]
        span = max(abs(mp.degrees(a - ang[0])) for a in ang)
        span = min(span, 360 - span)
        assert abs(span - 30) < mp.mpf(10) ** -60


@pytest.mark.skipif("cylinder" not in FEATURES, reason="cylinder not registered yet")
def test_orientations_set_the_axis():
    con = construct(example_design("cylinder", orientation="z", position=0.0))
    assert con.truth["direction"] == [0, 0, 1]
    con = construct(example_design("cylinder", orientation="xy45", position=0.0))
    with mp.workdps(30):
        assert abs(con.truth["direction"][0] - mp.sqrt(2) / 2) < mp.mpf(10) ** -28


@pytest.mark.parametrize("feature,criterion", PAIRS)
def test_rounding_explains_the_distance_between_reference_and_truth(feature, criterion):
    """Re-certified reference of the rounded data vs the construction's truth: within ‖S‖₁·half-unit."""
    design = example_design(feature, criterion, n_points=40, residual=0.002, seed=11)
    con = construct(design)
    pts = point_strings(con)
    res = fit(feature, pts, criterion=criterion)
    assert res.status == "certified"
    worst, typical = rounding_budget(res, pts, 0.5e-5)
    errs = truth_errors(res, con.truth)
    ratios = []
    for k in errs:
        for e, w, t, b in zip(_flat(errs[k]), _flat(worst[k]), _flat(typical[k]), _flat(res.bounds[k])):
            assert e <= 1.05 * w + 2 * mp.mpf(b), (k, e, w)
            if t > 0:
                ratios.append(float(e) / t)
    # and not vastly less: the rounding really moved the minimiser by about its typical amount
    assert 0.02 < np.median(ratios) < 5


def test_unrounded_coordinates_carry_fifty_digits_and_sixty_of_the_size():
    con = construct(example_design("sphere", decimals=None, position=5000.0))
    pts = point_strings(con)
    digits = [len(s.replace("-", "").replace(".", "").lstrip("0")) for row in pts for s in row]
    assert min(digits) >= 50
    # the quantum is 10^-58 for a size of 10: 60 significant digits of the size
    assert all(len(s.split(".")[1]) == 58 for row in pts for s in row)


@pytest.mark.parametrize(
    "kw,sentence",
    [
        ({"feature": "blob"}, "unknown feature 'blob'"),
        ({"feature": "sphere", "criterion": "projected"}, "the criterion 'projected' is not available for a sphere"),
        ({"feature": "sphere", "size": 0.0}, "the size must be positive, got 0.0"),
        ({"feature": "sphere", "position": -1.0}, "the position must be a distance (0 or more), got -1.0"),
        ({"feature": "sphere", "n_points": 3}, "a sphere needs at least 4 points, got 3"),
        ({"feature": "sphere", "residual": 0.5}, "the residual level must be from 0 to 0.2 of the size, got 0.5"),
        ({"feature": "sphere", "orientation": "w"}, "unknown orientation 'w'"),
        ({"feature": "circle2d", "orientation": "z"}, "unknown orientation 'z'; known: x, y, xy45, random"),
        ({"feature": "sphere", "decimals": 30}, "decimals must be from 0 to 20, got 30"),
        ({"feature": "sphere", "extent_deg": 400.0}, "extent_deg must be in (0, 360], got 400.0"),
    ],
)
def test_impossible_designs_are_rejected_with_one_sentence(kw, sentence):
    with pytest.raises(InputError) as exc:
        Design(**kw).validate()
    assert sentence in str(exc.value)


@pytest.mark.parametrize("kw,sentence", [
    pytest.param({"feature": "cone"}, r"a cone's apex angle must be in \(0, 170\) degrees, got None",
                 marks=pytest.mark.skipif("cone" not in FEATURES, reason="cone not registered"), id="cone"),
    pytest.param({"feature": "torus", "minor_ratio": 0.95}, r"a torus's minor ratio must be in \(0, 0.9\), got 0.95",
                 marks=pytest.mark.skipif("torus" not in FEATURES, reason="torus not registered"), id="torus"),
])
def test_cone_and_torus_designs_need_their_shape(kw, sentence):
    with pytest.raises(InputError, match=sentence):
        Design(**kw).validate()


def test_design_round_trips_through_its_json_form():
    d = example_design("cylinder", extent_deg=45.0, decimals=None)
    assert Design.from_dict(d.to_dict()) == d
    assert d.to_dict()["size"] == "10" and d.to_dict()["residual"] == "0.001"


@pytest.mark.skipif("cone" not in FEATURES, reason="cone not registered")
def test_a_cone_whose_solve_passes_a_right_half_angle_is_published_with_its_own_apex_angle():
    """Open dataset cone-average-005: the float64 solve ends at α = 169°, the same cone as (−n, 11°)."""
    from reference.datasets.suites import suite_entries

    entry = next(e for e in suite_entries("open") if e.id == "cone-average-005")
    con = construct(entry.design)
    res = fit("cone", point_strings(con))
    assert res.status == "certified"
    assert 0 < float(res.parameters["apex_angle_deg"]) < 180
    errs = truth_errors(res, con.truth)
    # the data are rounded to 5 decimals (measured: direction 1.5e-7 off the truth, apex angle 3.7e-6°)
    assert max(errs["direction"]) < 1e-6 and errs["apex_angle_deg"] < 2e-5


def test_cone_orientation_identities():
    feat = get_feature("cone")
    base = {"point": np.zeros(3), "direction": np.array([0.0, 0.6, 0.8]), "radius": 2.0}
    flipped = feat.orient({**base, "apex_angle_deg": 338.0})
    assert flipped["apex_angle_deg"] == 22.0 and np.allclose(flipped["direction"], [0, -0.6, -0.8])
    negative = feat.orient({**base, "apex_angle_deg": -30.0})
    assert negative["apex_angle_deg"] == 30.0 and np.allclose(negative["direction"], [0, -0.6, -0.8])
    assert feat.orient({**base, "apex_angle_deg": 40.0})["apex_angle_deg"] == 40.0
