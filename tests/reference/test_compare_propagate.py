"""Every measure beside the noise (issue 11): the reference covariance propagated to every measure of every feature,
checked against Monte Carlo, and the assessment's largest ratio the largest of them."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from mpmath import mp

from reference.compare import compare_dataset, prepare
from reference.compare import measures as M
from reference.compare.noise import _matrix
from reference.compare.propagate import _perturbed, propagated_uncertainties
from reference.compare.submission import parse_reference, parse_submission

OPEN = Path(__file__).resolve().parents[2] / "datasets" / "open"
FEATURES = ["plane-average-001", "line3d-average-001", "line2d-average-002", "cylinder-average-001",
            "cone-average-001", "torus-average-001", "circle3d-average-001"]


def _load(name):
    return json.loads((OPEN / f"{name}.json").read_text())


def _shifted(ds, size):
    """The reference moved by ``size`` in every component (directions by size/100 of a radian-ish)."""
    P = ds["reference"]["parameters"]
    out = {}
    for k, v in P.items():
        step = size / 100 if k in ("direction", "normal") else size
        out[k] = [str(mp.mpf(x) + step * (i + 1)) for i, x in enumerate(v)] if isinstance(v, list) \
            else str(mp.mpf(v) + step)
    return {"feature": ds["feature"], "parameters": out}


@pytest.mark.parametrize("name", FEATURES)
@pytest.mark.parametrize("size", ["1e-10", "0.05"])
def test_propagated_uncertainty_matches_monte_carlo(name, size):
    """RMS of m(R + ε, T) − m(R, T), ε ~ N(0, Σ), over every data point, against the sigma-point formula: a
    deviation far below the noise (1e-10) and one beside or above it (0.05 in the data's units)."""
    ds = _load(name)
    feature = ds["feature"]
    with mp.workdps(20):
        P = prepare(feature, ds["points"])
        R = parse_reference(feature, ds["reference"])
        T = parse_submission(feature, _shifted(ds, mp.mpf(size)))
        B = M.Arith(mp)
        Rm, Tm = M.geometry(R, B, P.c0, False), M.geometry(T, B, P.c0, False)
        names, cov = _matrix(ds["reference"]["covariance"])
        u = propagated_uncertainties(feature, names, cov, Rm, Tm, P)
        pts = P.mp_points()
        g = P.centroid(B)
        m0 = M.measures(feature, Rm, Tm, pts, B, centroid=g)
        S = np.array([[float(x) for x in row] for row in cov])
        rng = np.random.default_rng(3)
        lam, V = np.linalg.eigh((S + S.T) / 2)
        L = V * np.sqrt(np.clip(lam, 0, None))
        n = 200
        sq = {k: mp.zero for k in m0}
        for _ in range(n):
            eps = L @ rng.standard_normal(len(lam))
            m = M.measures(feature, _perturbed(Rm, names, eps), Tm, pts, B, centroid=g)
            for k in sq:
                sq[k] += (m[k] - m0[k]) ** 2
        for k in m0:
            rms = mp.sqrt(sq[k] / n)
            assert u[k] > 0, k
            # 200 draws: the RMS is known to ~5 % (one standard error); the first order to a few % more
            assert 0.75 <= rms / u[k] <= 1.3, (k, float(rms), float(u[k]))


@pytest.mark.parametrize("name", FEATURES + ["sphere-average-001", "sphere-directional-average-001",
                                             "circle2d-average-001", "circle3d-projected-average-001"])
def test_every_measure_has_a_noise_uncertainty_and_the_largest_ratio_is_the_largest(name):
    ds = _load(name)
    doc = compare_dataset(ds, _shifted(ds, mp.mpf("1e-4"))).to_dict(ds["id"])
    ratios = []
    for k, m in doc["measures"].items():
        assert m["noise_uncertainty"] is not None and float(m["noise_uncertainty"]) > 0, k
        assert m["deviation_to_noise"] is not None, k
        ratios.append(float(m["deviation_to_noise"]))
    assert float(doc["measurement_noise"]["largest_ratio"]) == pytest.approx(max(ratios), rel=1e-2)


@pytest.mark.parametrize("name", FEATURES)
@pytest.mark.parametrize("size", ["1e-13", "1e-4"])
def test_float64_sigma_points_give_the_mpmath_sums_digits(name, size):
    """The sigma points evaluated at once in float64 (propagate._propagated_f64) are taken for a float64-sized and a
    noise-sized deviation, and agree with the 20-digit mpmath sums far below the three digits the report prints."""
    from reference.compare import propagate as PR

    ds = _load(name)
    feature = ds["feature"]
    with mp.workdps(20):
        P = prepare(feature, ds["points"])
        R = parse_reference(feature, ds["reference"])
        T = parse_submission(feature, _shifted(ds, mp.mpf(size)))
        B = M.Arith(mp)
        Rm, Tm = M.geometry(R, B, P.c0, False), M.geometry(T, B, P.c0, False)
        names, cov = _matrix(ds["reference"]["covariance"])
        propagated_uncertainties(feature, names, cov, Rm, Tm, P)       # the reference's side, memoised
        ref = next(v for k, v in P._memo.items() if k[0] == "propagation")
        fast = PR._propagated(feature, Rm, Tm, ref)
        slow = PR._propagated_mp(feature, Rm, Tm, ref)
        assert PR._propagated_f64(feature, Tm, ref) is not None
    assert set(fast) == set(slow)
    for k in slow:
        assert slow[k] > 0, k
        assert abs(fast[k] - slow[k]) <= mp.mpf("1e-8") * slow[k], (k, fast[k], slow[k])
