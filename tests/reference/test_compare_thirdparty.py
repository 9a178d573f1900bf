"""A real third-party check (issue 4, item 7): scikit-spatial, circle-fit and scipy scored by ``compare``.

Open-style datasets are made here as the suite makes them: constructed points
rounded to 5 decimals, certified by :func:`reference.fitting.fit.fit`.  The measures
show two known weaknesses, and that a correct geometric fit in float64 lands
within a few float64 units of the reference:

* scikit-spatial's ``Sphere.best_fit`` is an algebraic fit (linear least
  squares in |x|² = 2c·x + k): biased by the noise and, on a small cap far from
  the origin, badly conditioned;
* circle-fit's ``lm`` stops when ‖Δp‖/(‖p‖ + ε) < ε, a step test relative to the
  parameters' size: far from the origin it stops early, and its result is
  then not a minimiser (objective excess of order 1);
* ``scipy.optimize.least_squares`` on the orthogonal residuals in centred
  coordinates with the analytic Jacobian lands within a few units in the last
  place of the coordinates.

Needs the ``thirdparty`` extra (``pip install -e '.[test,thirdparty]'``).
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

from reference.compare import compare_dataset
from reference.datasets.dataset_file import points_sha256
from reference.fitting.fit import fit

from ..resources import require_module

skspatial_objects = require_module("skspatial.objects", "the thirdparty extra")
circle_fit = require_module("circle_fit", "the thirdparty extra")


def _dataset(feature, points):
    res = fit(feature, points, digits=30)
    assert res.status == "certified"
    return {"id": f"thirdparty-{feature}", "feature": feature, "criterion": "orthogonal", "units": "mm",
            "points": points, "points_sha256": points_sha256(points), "reference": res.to_dict()}


def _sphere_cap(center, r, cap_deg, n, noise, seed):
    rng = np.random.default_rng(seed)
    th = np.radians(cap_deg) * np.sqrt(rng.uniform(0, 1, n))
    ph = rng.uniform(0, 2 * np.pi, n)
    d = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], 1)
    p = np.asarray(center, float) + (r + noise * rng.standard_normal(n))[:, None] * d
    return [[f"{x:.5f}" for x in row] for row in p]


def _circle_arc(center, r, arc_deg, n, noise, seed):
    rng = np.random.default_rng(seed)
    t = np.radians(arc_deg) * rng.uniform(-0.5, 0.5, n)
    p = np.asarray(center, float) + (r + noise * rng.standard_normal(n))[:, None] * np.stack([np.cos(t), np.sin(t)], 1)
    return [[f"{x:.5f}" for x in row] for row in p]


def _residuals_and_jacobian(Y, q):
    dim = Y.shape[1]
    D = Y - q[:dim]
    rho = np.linalg.norm(D, axis=1)
    return rho - q[dim], np.hstack([-D / rho[:, None], -np.ones((len(Y), 1))])


def _scipy_fit(points):
    """A good float64 orthogonal fit: scipy's LM from the algebraic start, then Gauss–Newton to float64's floor.

    Centred coordinates, analytic Jacobian.  scipy's stopping rule is not
    float64's limit (scipy 1.17's LM stops 1.6e-12 mm short on ``sphere_near``),
    so float64 Gauss–Newton steps follow until they stop shrinking.
    """
    X = np.array(points, float)
    c0 = X.mean(axis=0)
    Y = X - c0
    dim = Y.shape[1]
    A = np.hstack([2 * Y, np.ones((len(Y), 1))])
    s, *_ = np.linalg.lstsq(A, (Y**2).sum(axis=1), rcond=None)
    q0 = np.r_[s[:dim], np.sqrt(s[:dim] @ s[:dim] + s[dim])]
    q = least_squares(lambda q: _residuals_and_jacobian(Y, q)[0], q0, jac=lambda q: _residuals_and_jacobian(Y, q)[1],
                      method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15).x
    last = np.inf
    for _ in range(20):
        r, J = _residuals_and_jacobian(Y, q)
        step, *_ = np.linalg.lstsq(J, -r, rcond=None)
        size = np.linalg.norm(step)
        if not size < last:
            break
        q, last = q + step, size
    return q[:dim] + c0, q[dim]


def _float64_limit(points, center, radius):
    """How far from the exact minimiser float64 may leave a fit of these points: (centre, radius) in mm.

    The points themselves are rounded to doubles (each coordinate by up to u|x|,
    u = 2⁻⁵³), which moves residual i by up to u‖x_i‖₁ and the Gauss–Newton
    solution by (JᵀJ)⁻¹Jᵀ of that; the residuals' own evaluation adds errors of
    the same order, hence the factor 4.  This is the problem's float64
    conditioning, whatever solver or release computed the fit.
    """
    X = np.array(points, float)
    c0 = X.mean(axis=0)
    _, J = _residuals_and_jacobian(X - c0, np.r_[np.asarray(center, float) - c0, radius])
    gain = np.abs(np.linalg.solve(J.T @ J, J.T))                # ∂q/∂r, p × n
    limit = 4 * 2.0**-53 * gain @ np.abs(X).sum(axis=1)
    return float(np.linalg.norm(limit[:-1])), float(limit[-1])


def _score(ds, center, radius):
    sub = {"feature": ds["feature"], "parameters": {"center": [float(x) for x in center], "radius": float(radius)}}
    return compare_dataset(ds, sub)


@pytest.fixture(scope="module")
def cap_far():
    return _dataset("sphere", _sphere_cap([800, -600, 700], 25, 8, 40, 1e-3, 1))


@pytest.fixture(scope="module")
def sphere_near():
    return _dataset("sphere", _sphere_cap([1, 2, 3], 20, 80, 40, 1e-3, 1))


def test_scikit_spatial_algebraic_sphere_fails_on_a_small_cap_far_from_the_origin(cap_far):
    sk = skspatial_objects.Sphere.best_fit(np.array(cap_far["points"], float))
    res = _score(cap_far, sk.point, sk.radius)
    assert res.measures["separation"].value > 1e-4            # measured 3.1e-3 mm
    assert res.measures["separation"].value > 1e6 * res.measures["separation"].bound
    assert res.objective_excess > 1e-5                        # not a minimiser (measured 1.2e-4)
    center, radius = _scipy_fit(cap_far["points"])
    good = _score(cap_far, center, radius)
    limit_c, limit_r = _float64_limit(cap_far["points"], center, radius)   # 2.9e-10 mm, 2.9e-10 mm
    assert good.measures["separation"].value < limit_c                  # measured 2.1e-13 mm
    assert abs(good.measures["radius_difference"].value) < limit_r      # measured 1.9e-13 mm
    assert res.measures["separation"].value > 1e5 * limit_c


def test_scikit_spatial_algebraic_sphere_is_biased_by_noise_even_near_the_origin(sphere_near):
    sk = skspatial_objects.Sphere.best_fit(np.array(sphere_near["points"], float))
    res = _score(sphere_near, sk.point, sk.radius)
    assert res.measures["separation"].value > 1e-8            # measured 3.0e-7 mm
    center, radius = _scipy_fit(sphere_near["points"])
    good = _score(sphere_near, center, radius)
    limit_c, _ = _float64_limit(sphere_near["points"], center, radius)   # 6.1e-14 mm
    assert good.measures["separation"].value < limit_c                  # measured 5.8e-16 mm
    assert res.measures["separation"].value > 1e5 * limit_c
    assert min(float(d) for d in good.digits["center"]) > 14


def test_circle_fit_lm_stops_early_far_from_the_origin():
    shape = dict(r=20, arc_deg=180, n=30, noise=1e-3, seed=2)
    far = _dataset("circle2d", _circle_arc([4000, -3000], **shape))
    X = np.array(far["points"], float)
    hx, hy, hr, _ = circle_fit.hyper_fit(X)
    start = np.array([hx, hy, hr]) + 0.5
    lx, ly, lr, _ = circle_fit.lm(X, start)
    res = _score(far, [lx, ly], lr)
    # the same start and the same data, shifted to the origin for lm and back
    c0 = X.mean(axis=0)
    sx, sy, sr, _ = circle_fit.lm(X - c0, start - np.r_[c0, 0])
    centred = _score(far, [sx + c0[0], sy + c0[1]], sr)
    assert res.measures["separation"].value > 1e-3
    assert res.measures["separation"].value > 10 * centred.measures["separation"].value
    assert res.objective_excess > 0.1                         # far from a minimiser
    center, radius = _scipy_fit(far["points"])
    good = _score(far, center, radius)
    limit_c, _ = _float64_limit(far["points"], center, radius)            # 1.1e-11 mm
    assert good.measures["separation"].value < limit_c                  # measured 4.1e-13 mm
    assert abs(good.objective_excess) < 1e-12
