"""The fast comparison (float64 screen, double-double objective) against its parts and the exhaustive path."""
from __future__ import annotations

from decimal import Decimal

import numpy as np
import pytest
from mpmath import iv, mp

from reference.compare import compare, prepare
from reference.compare import measures as M
from reference.numerics.arith import iv_hi, iv_lo
from reference.compare import screen as S
from reference.compare.submission import parse_reference, parse_submission
from reference.compare.fast import DD, decimals_to_dd, mp_value
from reference.errors import InputError

from .compare_cases import cylinder_points, ref_block, sub
from .test_compare_uncertainty import FEATURES, _perturb, _random_feature, _rounded


def _dd_of(values):
    rows = [[Decimal(v)] for v in values]
    hi, lo, err = decimals_to_dd(rows, 1)
    return DD(hi[:, 0], lo[:, 0], err[:, 0]), [mp.mpf(v) for v in values]


def _assert_enclosed(d: DD, exact):
    for i, v in enumerate(exact):
        got = mp.mpf(float(d.hi[i])) + mp.mpf(float(d.lo[i]))
        assert abs(got - v) <= mp.mpf(float(d.err[i])), (i, got, v)


def test_double_double_bounds_enclose_the_exact_results():
    mp.dps = 80
    rng = np.random.default_rng(3)
    xs = [f"{v:.9f}" for v in rng.uniform(-300, 300, 400)]
    ys = [f"{v:.6f}" for v in rng.uniform(0.01, 300, 400)]
    # near-cancelling pairs: x − (x + tiny)
    zs = [str(Decimal(x) + Decimal("1e-9")) for x in xs]
    X, mx = _dd_of(xs)
    Y, my = _dd_of(ys)
    Z, mz = _dd_of(zs)
    _assert_enclosed(X + Y, [a + b for a, b in zip(mx, my)])
    _assert_enclosed(X - Z, [a - b for a, b in zip(mx, mz)])
    _assert_enclosed(X * Y, [a * b for a, b in zip(mx, my)])
    _assert_enclosed(X / Y, [a / b for a, b in zip(mx, my)])
    _assert_enclosed(Y.sqrt(), [mp.sqrt(b) for b in my])
    _assert_enclosed(abs(X - Y), [abs(a - b) for a, b in zip(mx, my)])
    expr = (X * X + Y * Y).sqrt() - (Z * Z + Y * Y).sqrt()
    _assert_enclosed(expr, [mp.sqrt(a * a + b * b) - mp.sqrt(c * c + b * b) for a, b, c in zip(mx, my, mz)])
    total, err = mp_value((expr * expr).sum())
    exact = sum((mp.sqrt(a * a + b * b) - mp.sqrt(c * c + b * b)) ** 2 for a, b, c in zip(mx, my, mz))
    assert abs(total - exact) <= err
    # not vacuous: each difference lost 11 of the ~32 digits to cancellation, the bound is still tight
    assert err < mp.mpf(10) ** -15 * exact


def test_double_double_refuses_comparisons():
    X, _ = _dd_of(["1", "2"])
    with pytest.raises(TypeError, match="not compared"):
        X < X


@pytest.mark.parametrize("feature", ["line3d", "cylinder", "cone", "plane"])
def test_the_screen_keeps_the_exact_maximiser_over_sampled_boxes(feature):
    """Sample parameter sets in the boxes; the exact maximiser (mpmath, 60 digits) is always a candidate."""
    rng = np.random.default_rng(21)
    Rx, pts = _random_feature(feature, rng)
    Tx = _perturb(Rx, rng, mp.mpf("1e-3"))
    R = parse_reference(feature, ref_block(Rx, bound="1e-9"))
    T = parse_submission(feature, {"feature": feature, "parameters": _rounded(Tx, 9)})
    P = prepare(feature, pts)
    mp.dps = 60
    iv.dps = 60
    I, B = M.Arith(iv), M.Arith(mp)
    Rbox, Tbox = M.geometry(R, I, P.c0, True), M.geometry(T, I, P.c0, True)
    if feature == "plane":
        sc = S.plane(P, Rbox, Tbox)[0]
        keep = set(sc.max_candidates().tolist())
        assert len(keep) < P.n          # the screen does screen
    else:
        sc = S.axial(P, Rbox)
        keep_max, keep_min = set(sc.max_candidates().tolist()), set(sc.min_candidates().tolist())
        assert len(keep_max) < P.n and len(keep_min) < P.n
    mpts = P.mp_points()

    def inside(x):
        return iv_lo(x) + (iv_hi(x) - iv_lo(x)) * mp.mpf(float(rng.uniform()))

    def pick(G):
        # a point of the boxes ("mvf" is the written axis the boxed geometry carries for its mean-value forms)
        return {k: (None if v is None else [inside(x) for x in v] if isinstance(v, list) else inside(v))
                for k, v in G.items() if k != "mvf"}

    for _ in range(30):
        Rs, Ts = pick(Rbox), pick(Tbox)
        if feature == "plane":
            seps = M.plane_separations(Rs, Ts, mpts, B)
            assert int(np.argmax([float(x) for x in seps])) in keep
        else:
            ts = [float(t) for t in M.axial_positions(Rs, mpts, B)]
            assert int(np.argmax(ts)) in keep_max and int(np.argmin(ts)) in keep_min


def _same_report(a, b):
    da, db = a.to_dict(), b.to_dict()
    return da == db


@pytest.mark.parametrize("feature", FEATURES)
def test_fast_and_exhaustive_paths_give_the_same_report(feature):
    rng = np.random.default_rng(100 + FEATURES.index(feature))
    for trial in range(3):
        Rx, pts = _random_feature(feature, rng)
        Tx = _perturb(Rx, rng, mp.mpf(10) ** -int(rng.integers(2, 9)))
        ref = ref_block(Rx, bound="1e-12")
        subm = {"feature": feature, "parameters": _rounded(Tx, int(rng.integers(6, 16)))}
        fast = compare(feature, ref, subm, pts)
        slow = compare(feature, ref, subm, pts, exhaustive=True)
        for name, m in fast.measures.items():
            e = slow.measures[name]
            # both are enclosures of the same exact measure: each value lies within the other's bound
            assert abs(m.value - e.value) <= min(m.bound, e.bound) + mp.mpf(10) ** -40, (feature, name)
            assert m.bound <= 2 * e.bound + mp.mpf(10) ** -40, (feature, name)
        if feature != "plane":      # the plane's intervals take the screen's affine form: bounds may differ
            assert _same_report(fast, slow), feature
        else:
            assert fast.to_dict()["objective_excess"] == slow.to_dict()["objective_excess"]


@pytest.mark.parametrize("feature", ["cylinder", "plane"])
def test_many_tied_points_are_handled_within_the_enclosure(feature):
    """Rings of points at equal heights (cylinder) or a grid (plane): more candidates than MAX_EXACT."""
    mp.dps = 60
    if feature == "cylinder":
        pts = [[f"{12 * np.cos(t):.5f}", f"{12 * np.sin(t):.5f}", z] for z in ("0", "40", "80")
               for t in np.linspace(0, 2 * np.pi, 3 * S.MAX_EXACT, endpoint=False)]
        R = {"point": [mp.mpf(0)] * 3, "direction": [mp.mpf(0), mp.mpf(0), mp.mpf(1)], "radius": mp.mpf(12)}
        T = {"point": [mp.mpf("0.001"), mp.mpf(0), mp.mpf(0)], "direction": [mp.mpf("0.0001"), mp.mpf(0), mp.mpf(1)],
             "radius": mp.mpf("12.001")}
    else:
        g = range(-40, 41, 5)
        pts = [[str(x), str(y), "0"] for x in g for y in g]
        R = {"point": [mp.mpf(0)] * 3, "normal": [mp.mpf(0), mp.mpf(0), mp.mpf(1)]}
        T = {"point": [mp.mpf(0), mp.mpf(0), mp.mpf("0.002")], "normal": [mp.mpf(0), mp.mpf(0), mp.mpf(1)]}
    for digits in (45, 12, 4):
        fast = compare(feature, ref_block(R, bound="1e-20"), sub(feature, T, digits), pts)
        slow = compare(feature, ref_block(R, bound="1e-20"), sub(feature, T, digits), pts, exhaustive=True)
        for name, m in fast.measures.items():
            e = slow.measures[name]
            assert abs(m.value - e.value) <= min(m.bound, e.bound) + mp.mpf(10) ** -45, (name, digits)
            assert m.bound <= 2 * e.bound + mp.mpf(10) ** -45, (name, digits)


def test_prepared_points_give_the_same_report_as_raw_rows():
    pts = cylinder_points(12, 80, n=40)
    mp.dps = 60
    R = {"point": [mp.mpf(0)] * 3, "direction": [mp.mpf(0), mp.mpf(0), mp.mpf(1)], "radius": mp.mpf(12)}
    T = dict(R, radius=mp.mpf("12.0004"))
    P = prepare("cylinder", pts)
    a = compare("cylinder", ref_block(R, "1e-25"), sub("cylinder", T, 10), pts)
    b = compare("cylinder", ref_block(R, "1e-25"), sub("cylinder", T, 10), P)
    c = compare("cylinder", ref_block(R, "1e-25"), sub("cylinder", T, 10), P)
    assert a.to_dict() == b.to_dict() == c.to_dict()


def test_prepared_points_of_another_shape_are_rejected():
    P = prepare("circle2d", [["1", "0"], ["0", "1"], ["-1", "0"]])
    mp.dps = 60
    R = {"center": [mp.mpf(0)] * 3, "radius": mp.mpf(1)}
    with pytest.raises(InputError, match="^the prepared points are cartesian rows of 2 coordinates, not cartesian "
                                         "rows for comparing a sphere$"):
        compare("sphere", ref_block(R), sub("sphere", R), P)


def test_an_unresolved_double_double_excess_falls_back_to_mpmath():
    """T equal to R to 40 digits: the double-double difference cannot show the excess; the report still can.

    T is written with a diameter, so that the derivatives at R (.expansion, which
    takes a submission in R's names) do not apply and the per-point path is the one
    under test."""
    mp.dps = 60
    pts = cylinder_points(12, 80, n=30)
    R = {"point": [mp.mpf(0)] * 3, "direction": [mp.mpf(0), mp.mpf(0), mp.mpf(1)], "radius": mp.mpf("12.0007")}
    T = {"point": R["point"], "direction": R["direction"], "diameter": 2 * (R["radius"] + mp.mpf(10) ** -38)}
    fast = compare("cylinder", ref_block(R), sub("cylinder", T), pts)
    slow = compare("cylinder", ref_block(R), sub("cylinder", T), pts, exhaustive=True)
    assert fast.objective_excess == slow.objective_excess != 0
    assert fast.to_dict() == slow.to_dict()


def _directional_case():
    """Range points on the near side of a sphere 1 m out, and one ray that touches it exactly (q = R)."""
    rng = np.random.default_rng(41)
    c, r = [1000, 40, 0], 40
    pts = [["1000", "0", "0"]]      # on the ray along x, tangent to the sphere: q = R, the branch undecidable
    for _ in range(60):
        v = rng.normal(size=3)
        v[0] = -abs(v[0]) - 0.5       # the side facing the scanner at the origin
        v /= np.linalg.norm(v)
        pts.append([f"{c[i] + (r + rng.normal(0, 0.05)) * v[i]:.6f}" for i in range(3)])
    R = {"center": [mp.mpf(x) for x in c], "radius": mp.mpf(r)}
    return pts, R


def test_directional_objective_in_double_double_equals_the_mpmath_path(monkeypatch):
    """Range data: the scan-ray errors summed in double-double give the exhaustive path's report, without mpmath sums."""
    from reference.compare import core

    pts, R = _directional_case()
    mp.dps = 60
    ref = ref_block(R, bound="1e-30")
    P = prepare("sphere", pts)
    calls = []
    real = core.M.objective
    monkeypatch.setattr(core.M, "objective", lambda *a, **k: calls.append(a) or real(*a, **k))
    for k, rel in enumerate(("1e-4", "1e-9", "1e-13")):
        T = {"center": [x + mp.mpf(rel) * (k + 1) for x in R["center"]], "radius": R["radius"] - mp.mpf(rel)}
        subm = {"feature": "sphere", "parameters": {"center": [float(x) for x in T["center"]],
                                                    "radius": float(T["radius"])}}
        fast = compare("sphere", ref, subm, P, criterion="directional")
        assert not calls, rel
        slow = compare("sphere", ref, subm, pts, criterion="directional", exhaustive=True)
        calls.clear()
        assert fast.to_dict() == slow.to_dict(), rel
        assert fast.objective_excess > 0


def test_an_undecided_scan_ray_is_evaluated_in_mpmath():
    """The tangent ray's hit or miss is beyond the double-double bounds: it alone is evaluated in mpmath, and enclosed."""
    from reference.compare import core
    from reference.compare import fast as F

    pts, R = _directional_case()
    mp.dps = 60
    P = prepare("sphere", pts)
    Rm = M.geometry(parse_reference("sphere", ref_block(R)), M.Arith(mp), P.c0, False)
    origin = [-mp.mpf(str(c)) for c in P.c0]
    Gd = {"pos": [DD.from_mpf(x) for x in Rm["pos"]], "r": DD.from_mpf(Rm["r"])}
    _, undecided = F.directional_errors(Gd, P.columns(), [DD.from_mpf(o) for o in origin])
    assert undecided.tolist() == [0]
    d = core._dd_objective("sphere", "directional", P, Rm, origin)[0]
    exact = M.distances("sphere", Rm, P.mp_points(), M.Arith(mp), "directional", origin)
    _assert_enclosed(d, exact)
    assert abs(exact[0]) < mp.mpf(10) ** -40     # the tangent point lies on the sphere
