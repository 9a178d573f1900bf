"""Third-party minimum-circumscribed, inscribed and minimum-zone fitters, submitted and scored (issue 14).

Each fitter is run on the open suite of its criterion and its parameters are
submitted as a user would send them (float64 JSON numbers) to
:func:`reference.compare.compare_dataset`, at a length MPE of 1e-9 mm:

* minimum circumscribed circle: shapely 2 (``minimum_bounding_circle``, a
  polygon whose centroid is the centre, and ``minimum_bounding_radius``),
  miniball (``get_bounding_ball``, Welzl's algorithm, n-D), OpenCV
  (``cv2.minEnclosingCircle``, float32) and trimesh
  (``trimesh.nsphere.minimum_nsphere``, n-D); minimum circumscribed sphere:
  miniball and trimesh;
* maximum inscribed circle: shapely's ``maximum_inscribed_circle`` is the
  largest circle inside a *polygon*, here the profile's points joined in
  angular order — not the point-set criterion of ISO 14405 / docs/conventions.md
  (no point strictly inside, centre within the hull).  It is scored for what it
  is: a different answer;
* minimum zone (circle and sphere): no installable package fits it, so the
  stand-in is what a user would write — ``scipy.optimize.linprog`` on the
  problem linearised about the current centre, iterated inside a shrinking box
  (:func:`_linprog_zone`).

Agreement is measured against the float64 limit of each dataset
(:func:`_limit`): the sensitivity of the reference's contact equations to
rounding the points to doubles (seed 002_*, the contact equations of the
Chebyshev fit; the active set is the reference's ``contacts``).

Needs the ``thirdparty`` extra (``pip install -c constraints.txt -e '.[test,thirdparty]'``).
"""
from __future__ import annotations

import json
from functools import lru_cache

import numpy as np
import pytest
from scipy.optimize import linprog

from reference.compare import compare, compare_dataset
from reference.compare.assess import DIFFERENT_ANSWER, NUMERICAL_ERROR
from reference.compare.uncertainty import CONFORMANCE, NON_CONFORMANCE
from reference.datasets.dataset_file import DATASETS_DIR, read_manifest
from reference.fitting.fit import fit

from ..resources import require_module

shapely = require_module("shapely", "the thirdparty extra")
miniball = require_module("miniball", "the thirdparty extra")
cv2 = require_module("cv2", "the thirdparty extra (opencv-python-headless)")
trimesh = require_module("trimesh", "the thirdparty extra")

MPE = 1e-9          # mm
U64, U32 = 2.0**-53, 2.0**-24
# OpenCV's minEnclosingCircle adds this to the radius it found (in the data's units, whatever they are)
CV2_RADIUS_PAD = 1e-4


@lru_cache(maxsize=None)
def _suite(feature, criterion):
    rows = [r for r in read_manifest(DATASETS_DIR)["datasets"]
            if r["suite"] == "open" and r["feature"] == feature and r["criterion"] == criterion]
    assert len(rows) == 36, (feature, criterion, len(rows))
    return tuple(json.loads((DATASETS_DIR / r["file"]).read_text(encoding="ascii")) for r in rows)


def _x(ds):
    return np.array(ds["points"], float)


def _submit(ds, center, radius, zone=None):
    params = {"center": [float(v) for v in center], "radius": float(radius)}
    if zone is not None:
        params["zone"] = float(zone)
    return compare_dataset(ds, {"feature": ds["feature"], "parameters": params}, mpe_length=MPE)


def _limit(ds, u=U64):
    """(centre, radius, zone) limits in mm: how far rounding the points to precision ``u`` may move the optimum.

    The optimum solves the active contacts' equations ‖xᵢ − c‖ = R (outer) or
    r (inner); rounding xᵢ moves each equation by up to u‖xᵢ‖₁, hence the
    solution by |J⁺| of that (J⁺ the pseudo-inverse: with fewer contacts than
    unknowns the free direction is pinned by the multipliers, whose own
    rounding the scale term covers).  Evaluating the distances adds errors of
    the same order (factor 4), plus a few units of the coordinates' scale.
    """
    X = _x(ds)
    ref = ds["reference"]
    c = np.array(ref["parameters"]["center"], float)
    idx = ref["contacts"]["points"]
    Y = X[idx] - c
    d = np.linalg.norm(Y, axis=1)
    dim = X.shape[1]
    if ds["criterion"] == "minimum_zone":
        outer = d > float(ref["parameters"]["radius"])
        J = np.hstack([-Y / d[:, None], outer[:, None], ~outer[:, None]]).astype(float)
    else:
        J = np.hstack([-Y / d[:, None], np.ones((len(idx), 1))])
    gain = np.abs(np.linalg.pinv(J))
    lim = 4 * u * gain @ np.abs(X[idx]).sum(axis=1)
    scale = 4 * u * np.abs(X).sum(axis=1).max()
    if ds["criterion"] == "minimum_zone":
        return np.linalg.norm(lim[:dim]) + scale, (lim[dim] + lim[dim + 1]) / 2 + scale, lim[dim] + lim[dim + 1] + scale
    return np.linalg.norm(lim[:dim]) + scale, lim[dim] + scale, None


def _assert_float64_exact(res, ds, name, zone=False):
    lc, lr, lz = _limit(ds)
    sep, dr = res.measures["separation"].value, res.measures["radius_difference"].value
    assert sep <= lc, (name, ds["id"], float(sep), lc)
    assert abs(dr) <= lr, (name, ds["id"], float(dr), lr)
    if zone:
        assert abs(res.measures["zone_difference"].value) <= lz, (name, ds["id"])
    assert res.verdict == CONFORMANCE, (name, ds["id"])


# --- the fitters, called as their documentation says -------------------------------------------------------------

def _shapely_circumscribed(X):
    mp = shapely.MultiPoint(X)
    c = shapely.minimum_bounding_circle(mp).centroid     # the circle is returned as a polygon
    return [c.x, c.y], shapely.minimum_bounding_radius(mp)


def _miniball(X):
    c, r2 = miniball.get_bounding_ball(X, rng=np.random.default_rng(0))   # its default generator is shared
    return c, np.sqrt(r2)


def _cv2(X):
    (cx, cy), r = cv2.minEnclosingCircle(X.astype(np.float32))             # float32 or int32 points only
    return [cx, cy], r


def _trimesh(X):
    return trimesh.nsphere.minimum_nsphere(X)


def _shapely_polygon_inscribed(X):
    """shapely's MIC of the polygon through the points in angular order about their mean."""
    m = X.mean(axis=0)
    poly = shapely.Polygon(X[np.argsort(np.arctan2(X[:, 1] - m[1], X[:, 0] - m[0]))])
    (cx, cy), (bx, by) = np.asarray(shapely.maximum_inscribed_circle(poly).coords)
    return poly, [cx, cy], np.hypot(bx - cx, by - cy)


def _linprog_zone(X, iterations=60):
    """Minimum-zone circle or sphere in float64 by sequential linear programming (the user's stand-in).

    About the current centre c the distances are dᵢ − uᵢ·δ (uᵢ the unit vector
    from c to xᵢ); the LP minimises R − r subject to r ≤ dᵢ − uᵢ·δ ≤ R with δ in
    a box, a step is taken when the true zone shrinks and the box follows the
    step (or shrinks by 4 when it does not).  Centred coordinates, the
    algebraic fit as the start.
    """
    c0 = X.mean(axis=0)
    Y = X - c0
    n, dim = Y.shape
    A = np.hstack([2 * Y, np.ones((n, 1))])
    c = np.linalg.lstsq(A, (Y**2).sum(axis=1), rcond=None)[0][:dim]
    d = np.linalg.norm(Y - c, axis=1)
    zone, box = np.ptp(d), 0.1 * d.mean()
    floor = 1e-15 * np.abs(X).max()
    for _ in range(iterations):
        u = (Y - c) / d[:, None]
        lp = linprog(np.r_[np.zeros(dim), 1.0, -1.0],
                     A_ub=np.vstack([np.hstack([-u, -np.ones((n, 1)), np.zeros((n, 1))]),
                                     np.hstack([u, np.zeros((n, 1)), np.ones((n, 1))])]),
                     b_ub=np.r_[-d, d], bounds=[(-box, box)] * dim + [(None, None)] * 2, method="highs")
        cn = c + lp.x[:dim]
        dn = np.linalg.norm(Y - cn, axis=1)
        if np.ptp(dn) < zone:
            step = np.linalg.norm(cn - c)
            c, d, zone = cn, dn, np.ptp(dn)
            if step < floor:
                break
            box = 2 * step
        else:
            box /= 4
            if box < floor:
                break
    return c + c0, (d.max() + d.min()) / 2, d.max() - d.min()


# --- minimum circumscribed ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("fitter", [_shapely_circumscribed, _miniball], ids=["shapely", "miniball"])
def test_exact_float64_circumscribed_circles_land_within_the_float64_limit(fitter):
    for ds in _suite("circle2d", "minimum_circumscribed"):
        res = _submit(ds, *fitter(_x(ds)))
        _assert_float64_exact(res, ds, fitter.__name__)
        assert res.deviation_kind == NUMERICAL_ERROR, ds["id"]


def test_miniball_circumscribed_spheres_land_within_the_float64_limit():
    for ds in _suite("sphere", "minimum_circumscribed"):
        res = _submit(ds, *_miniball(_x(ds)))
        _assert_float64_exact(res, ds, "miniball")
        assert res.deviation_kind == NUMERICAL_ERROR, ds["id"]


@pytest.mark.parametrize("feature", ["circle2d", "sphere"])
def test_trimesh_minimum_nsphere_is_right_but_loses_digits_beyond_the_float64_limit(feature):
    """trimesh rescales the hull, solves the circumcentres with a regularised Gram matrix: 1e-11 mm, not 1e-13."""
    worst = 0.0
    for ds in _suite(feature, "minimum_circumscribed"):
        res = _submit(ds, *_trimesh(_x(ds)))
        assert res.verdict == CONFORMANCE, ds["id"]                         # at 1e-9 mm
        assert res.deviation_kind == NUMERICAL_ERROR, ds["id"]
        lc, lr, _ = _limit(ds)
        ratio = max(float(res.measures["separation"].value) / lc,
                    abs(float(res.measures["radius_difference"].value)) / lr)
        assert ratio < 1000, ds["id"]
        worst = max(worst, ratio)
    assert worst > 2                         # measured: 71 (circle2d) and 19 (sphere) float64 limits at worst


def _score_points(ref, points, center, radius):
    return compare("circle2d", ref.to_dict(), {"feature": "circle2d", "parameters": {
        "center": [float(v) for v in center], "radius": float(radius)}}, points,
        criterion="minimum_circumscribed", mpe_length=MPE)


def test_trimesh_returns_the_least_squares_centre_when_the_points_are_nearly_on_a_circle():
    """minimum_nsphere returns the least-squares circle when its radii spread less than 1e-8 of the hull's size.

    A ring of radius 50 mm with a 4e-7 mm form error (points to 9 decimals) is
    below that threshold, so trimesh answers the least-squares centre and the
    largest distance to it: a circle 1e-8 mm too large, not the smallest one.
    """
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0, 2 * np.pi, 40))
    r = 50 + rng.uniform(-2e-7, 2e-7, 40)
    points = [[f"{v:.9f}" for v in row] for row in np.c_[120 + r * np.cos(t), -35 + r * np.sin(t)]]
    ref = fit("circle2d", points, criterion="minimum_circumscribed", digits=30)
    assert ref.status == "certified" and ref.optimality == "global"
    X = np.array(points, float)
    c, radius = _trimesh(X)
    res = _score_points(ref, points, c, radius)
    assert res.measures["separation"].value > 1e-9                          # measured 1.2e-8 mm
    assert res.measures["radius_difference"].value > 1e-9                   # measured 1.1e-8 mm
    assert res.measures["radius_difference"].value > 1e4 * res.measures["radius_difference"].bound
    assert res.objective_excess > 0
    assert res.verdict == NON_CONFORMANCE
    good = _score_points(ref, points, *_miniball(X))
    assert good.measures["separation"].value < 1e-13                       # miniball on the same points: 8.8e-15
    assert good.verdict == CONFORMANCE


def test_cv2_float32_circles_are_off_by_float32_roundings_and_a_fixed_1e4_padding():
    """minEnclosingCircle works in float32 and adds 1e-4 (in the data's units) to the radius; fitref fails it."""
    beyond = 0
    for ds in _suite("circle2d", "minimum_circumscribed"):
        X = _x(ds)
        res = _submit(ds, *_cv2(X))
        lc32, lr32, _ = _limit(ds, U32)
        lc64, _, _ = _limit(ds)
        sep, dr = res.measures["separation"], res.measures["radius_difference"]
        assert sep.value <= lc32, ds["id"]                                    # float32 size, not a wrong circle
        assert abs(dr.value - CV2_RADIUS_PAD) <= lr32, ds["id"]
        assert dr.value > 1e6 * dr.bound, ds["id"]                            # the report's bound is float64's
        assert res.verdict == NON_CONFORMANCE and dr.verdict == NON_CONFORMANCE, ds["id"]
        beyond += sep.value > 1e3 * lc64
    assert beyond >= 30                                  # float32's centre, far from float64's, on nearly all 36


def test_cv2_circle_can_leave_a_point_outside_despite_its_padding():
    """On circle2d-minimum-circumscribed-higher-006 a float64 point lies 4e-5 mm outside cv2's padded circle."""
    ds = next(d for d in _suite("circle2d", "minimum_circumscribed") if d["id"].endswith("higher-006"))
    X = _x(ds)
    c, r = _cv2(X)
    res = _submit(ds, c, r)
    # the circumscribed radius about cv2's centre (fitref's objective) exceeds cv2's radius
    assert res.objective_submission > float(r) + 1e-5
    assert res.objective_excess > 0


# --- maximum inscribed --------------------------------------------------------------------------------------------

def test_shapely_polygon_inscribed_circle_is_a_different_answer_to_the_point_set_criterion():
    """shapely inscribes the circle in the polygon: it touches the chords, so it is smaller, and fitref says so."""
    for ds in _suite("circle2d", "maximum_inscribed"):
        X = _x(ds)
        poly, c, r = _shapely_polygon_inscribed(X)
        # what shapely computed: a circle inside the polygon, touching its edges (GEOS's default tolerance)
        inside = poly.exterior.distance(shapely.Point(*c))
        assert abs(inside - r) <= 1e-12 * np.abs(X).max(), ds["id"]
        res = _submit(ds, c, r)
        dr = res.measures["radius_difference"]
        assert dr.value < 0 and -dr.value > 1e6 * dr.bound, ds["id"]          # smaller, not rounding
        assert res.objective_excess > 1e-4, ds["id"]                         # measured 2.2e-4 .. 0.41
        assert res.verdict == NON_CONFORMANCE, ds["id"]
        assert res.deviation_kind == DIFFERENT_ANSWER, ds["id"]


# --- minimum zone: the linprog stand-in ---------------------------------------------------------------------------

@pytest.mark.parametrize("feature", ["circle2d", "sphere"])
def test_linprog_minimum_zone_lands_within_the_float64_limit(feature):
    for ds in _suite(feature, "minimum_zone"):
        res = _submit(ds, *_linprog_zone(_x(ds)))
        _assert_float64_exact(res, ds, "linprog", zone=True)
        # a zone of 3e-5 mm 500 mm out, right to 1e-13 mm, is 3e-9 off relatively: still float64 rounding
        assert res.deviation_kind == NUMERICAL_ERROR, (ds["id"], res.deviation_assessment)
