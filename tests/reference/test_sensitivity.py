"""Sensitivities by implicit differentiation (seed 000 §2.2) and propagated covariance (§2.3).

Checked from two sides: against finite differences of refits, and by Monte Carlo
(noise added, refit, empirical covariance vs propagated covariance).
"""
from __future__ import annotations

import json

import numpy as np
import pytest
from mpmath import mp

from reference.fitting import sensitivity
from reference.datasets.dataset_file import DATASETS_DIR
from reference.fitting.fit import fit, prepare_points
from reference.geometry import get_feature

from .samples import SAMPLES, cloud, sample_params


def _sphere_points(rng, n, noise=0.0, cap_deg=180.0):
    u = rng.standard_normal((n, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    # restrict to a cap around +z when asked
    cosmax = np.cos(np.radians(cap_deg))
    keep = u[:, 2] >= cosmax
    while keep.sum() < n:
        v = rng.standard_normal((n, 3))
        v /= np.linalg.norm(v, axis=1)[:, None]
        u = np.vstack([u[keep], v])
        keep = u[:, 2] >= cosmax
    u = u[keep][:n]
    return np.array([1.0, -2.0, 0.5]) + 7.0 * u, u


def _circle_points(rng, n, arc_deg=360.0):
    t = rng.uniform(0, np.radians(arc_deg), n)
    u = np.stack([np.cos(t), np.sin(t)], axis=1)
    return np.array([0.5, 2.0]) + 4.0 * u, u


SETUPS = {
    "sphere": lambda rng, n: _sphere_points(rng, n, cap_deg=120),
    "circle2d": lambda rng, n: _circle_points(rng, n, arc_deg=240),
}


def _float_fit(feat, X, truth_q, chart):
    size = float(np.max(np.abs(X)))
    sol = feat.solve_float(X, truth_q, chart, feat.scales(truth_q, size))
    return sol.q


@pytest.mark.parametrize("name", list(SETUPS))
def test_sensitivities_match_finite_differences_of_refits(name):
    rng = np.random.default_rng(3)
    feat = get_feature(name)
    foot, normals = SETUPS[name](rng, 20)
    X = foot + rng.normal(0, 0.05, (20, 1)) * normals
    X = X - X.mean(axis=0)
    params = feat.initial_estimates(X)[0]
    chart = feat.chart_for(params)
    q = _float_fit(feat, X, feat.from_canonical(params, chart), chart)
    S = sensitivity.sensitivities(feat, q, chart, X)
    h = 1e-6
    for i in (0, 7, 19):
        for d in range(feat.dim):
            Xp, Xm = X.copy(), X.copy()
            Xp[i, d] += h
            Xm[i, d] -= h
            num = (_float_fit(feat, Xp, q, chart) - _float_fit(feat, Xm, q, chart)) / (2 * h)
            np.testing.assert_allclose(S[i, :, d], num, rtol=1e-4, atol=1e-7)


@pytest.mark.parametrize("name", list(SETUPS))
def test_monte_carlo_covariance_agrees_with_propagated(name):
    rng = np.random.default_rng(11)
    feat = get_feature(name)
    n, sigma, trials = 25, 0.02, 600
    foot, _ = SETUPS[name](rng, n)
    rows = [[repr(float(x)) for x in p] for p in foot]
    ref = fit(name, rows, digits=15, sigma=sigma)
    C = np.array(ref.covariance)
    chart = ref.internal["chart"]
    c0 = np.array([float(c) for c in ref.internal["c0"]])
    Xc = foot - c0
    q_true = np.array([float(x) for x in ref.internal["q"]])
    names = ref.covariance_parameters
    samples = []
    for _ in range(trials):
        Xn = Xc + rng.normal(0, sigma, Xc.shape)
        q = _float_fit(feat, Xn, q_true, chart)
        canon = feat.canonical_f64(q, chart)
        samples.append(np.concatenate([np.atleast_1d(canon[k]) for k in feat.canonical_shape]))
    emp = np.cov(np.array(samples).T)
    # variances: relative standard error of a sample variance is sqrt(2/N)
    tol = 5 * np.sqrt(2 / trials)
    for j, nm in enumerate(names):
        assert abs(emp[j, j] / C[j, j] - 1) < tol, (nm, emp[j, j], C[j, j])
    # correlations: standard error about 1/sqrt(N)
    sd_e, sd_c = np.sqrt(np.diag(emp)), np.sqrt(np.diag(C))
    np.testing.assert_allclose(emp / np.outer(sd_e, sd_e), C / np.outer(sd_c, sd_c), atol=5 / np.sqrt(trials))


def test_covariance_from_residuals_when_sigma_is_not_stated():
    rng = np.random.default_rng(5)
    foot, normals = _sphere_points(rng, 40)
    X = foot + rng.normal(0, 0.01, (40, 1)) * normals
    res = fit("sphere", [[repr(float(x)) for x in p] for p in X], digits=15)
    assert res.sigma_source == "residuals"
    rms = float(res.rms_residual)
    assert res.sigma == pytest.approx(rms * np.sqrt(40 / (40 - 4)), rel=1e-9)
    stated = fit("sphere", [[repr(float(x)) for x in p] for p in X], digits=15, sigma=0.5)
    assert stated.sigma_source == "stated"
    np.testing.assert_allclose(np.array(stated.covariance) / 0.25, np.array(res.covariance) / res.sigma**2, rtol=1e-9)


def test_the_published_covariance_is_the_exact_one_rounded():
    """The published covariance (double-double balls, else WORK_BITS MPFR) agrees with the MPFR route at 256 bits
    to far beyond its 7 printed digits.

    plane-higher-003 holds the entry float64 GEMM got wrong in the 7th digit (4.328705e-12 for 4.328704009e-12).
    """
    doc = json.loads((DATASETS_DIR / "open" / "plane-higher-003.json").read_text())
    res = fit("plane", doc["points"])
    feat, chart, q = res.internal["feature"], res.internal["chart"], res.internal["q"]
    _, _, centred, _ = prepare_points(doc["points"], feat.dim)
    objective = mp.mpf(res.objective)
    got = sensitivity.canonical_covariance(feat, q, chart, centred, None, objective)[0]
    saved = sensitivity.WORK_BITS
    try:
        sensitivity.WORK_BITS = 256
        fine = sensitivity.canonical_covariance(feat, q, chart, centred, None, objective, balls=False)[0]
    finally:
        sensitivity.WORK_BITS = saved
    for row, frow in zip(got, fine):
        for a, b in zip(row, frow):
            assert abs(a - b) <= 1e-15 * abs(b), (a, b)
    assert f"{got[1][5]:.6e}" == "4.328704e-12" == doc["reference"]["covariance"]["matrix"][1][5]


GRAM_CASES = [(name, "orthogonal") for name in SAMPLES] + [("circle3d", "projected")]


@pytest.mark.parametrize("name,criterion", GRAM_CASES, ids=[f"{n}-{c}" for n, c in GRAM_CASES])
@pytest.mark.parametrize("coordinates", [None, (0, 2)], ids=["all", "some"])
def test_the_mixed_gram_is_the_sum_of_the_mixed_derivatives_outer_products(name, criterion, coordinates):
    """Feature.mixed_gram (the covariance's Σ_i B_i B_iᵀ, built from the a-columns alone) equals Σ_i B_i B_iᵀ of
    Feature.mixed, term by term at WORK_BITS, for every feature, with or without a restriction of the coordinates."""
    from reference.numerics.arith import GM, to_mp

    feat = get_feature(name, criterion)
    params = sample_params(name)
    chart = feat.chart_for(params)
    q64 = feat.from_canonical(params, chart)
    X64 = cloud(name, n=40, seed=7)
    if coordinates is not None and feat.dim == 2:
        coordinates = (1,)
    with sensitivity._working_precision():
        q = [GM.number(repr(float(x))) for x in q64]
        X = GM.array([[repr(float(x)) for x in row] for row in X64])
        Bm = feat.mixed(q, chart, X, GM)
        if coordinates is not None:
            Bm = Bm[:, :, list(coordinates)]
        want = np.einsum("npd,nrd->pr", Bm, Bm)
        got = feat.mixed_gram(q, chart, X, GM, coordinates)
        assert got.shape == want.shape == (feat.n_params, feat.n_params)
        for i in range(feat.n_params):
            for j in range(feat.n_params):
                scale = mp.sqrt(abs(to_mp(want[i, i]) * to_mp(want[j, j])))
                assert abs(to_mp(got[i, j]) - to_mp(want[i, j])) <= mp.mpf(2) ** -110 * scale, (i, j)
                assert got[i, j] == got[j, i]


@pytest.mark.parametrize("name,criterion", GRAM_CASES, ids=[f"{n}-{c}" for n, c in GRAM_CASES])
def test_the_one_pass_hessian_and_gram_are_the_separate_ones(name, criterion):
    """Feature.hessian_and_mixed_gram (one pass over the points) returns system()'s J and mixed_gram's sum,
    number for number: the covariance and the condition number must not depend on which path computed them."""
    from reference.numerics.arith import GM

    feat = get_feature(name, criterion)
    params = sample_params(name)
    chart = feat.chart_for(params)
    q64 = feat.from_canonical(params, chart)
    X64 = cloud(name, n=40, seed=8)
    with sensitivity._working_precision():
        q = [GM.number(repr(float(x))) for x in q64]
        X = GM.array([[repr(float(x)) for x in row] for row in X64])
        J, gram = feat.hessian_and_mixed_gram(q, chart, X, GM)
        assert np.array_equal(J, feat.system(q, chart, X, GM, 2)[2])
        assert np.array_equal(gram, feat.mixed_gram(q, chart, X, GM))
