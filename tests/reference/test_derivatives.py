"""Analytic gradients and Hessians against mpmath numerical differentiation at 50 digits."""
from __future__ import annotations

import numpy as np
import pytest
from mpmath import mp

from reference.geometry import axis as hopp
from reference.numerics.arith import F64, MP
from reference.geometry import get_feature

from .samples import available, cloud, sample_params


def _num_grad(f, q, h):
    out = []
    for j in range(len(q)):
        qp, qm = list(q), list(q)
        qp[j] += h
        qm[j] -= h
        out.append((f(qp) - f(qm)) / (2 * h))
    return out


@pytest.mark.parametrize("name", available())
@pytest.mark.parametrize("mode", [hopp.PHI_THETA, hopp.XI_ETA])
def test_gradient_and_hessian_match_numerical_differentiation(name, mode):
    feat = get_feature(name)
    params = sample_params(name)
    chart = feat.chart_for(params)
    if chart.mode is not None:
        chart = type(chart)(mode)
    elif mode == hopp.XI_ETA:
        pytest.skip("feature has no axis mode")
    q64 = feat.from_canonical(params, chart)
    X64 = cloud(name)
    with mp.workdps(60):
        X = MP.array([[repr(float(x)) for x in row] for row in X64])
        q = [mp.mpf(repr(float(x))) for x in q64]
        E, g, H = feat.objective(q, chart, X, MP, 2)
        h = mp.mpf(10) ** -20
        ng = _num_grad(lambda qq: feat.objective(qq, chart, X, MP, 0)[0], q, h)
        scale = max(abs(x) for x in g) + 1
        for a, b in zip(g, ng):
            assert abs(a - b) < mp.mpf(10) ** -30 * scale
        for j in range(len(q)):
            col = _num_grad(lambda qq: feat.objective(qq, chart, X, MP, 1)[1][j], q, h)
            hs = max(abs(x) for x in H.flatten()) + 1
            for i in range(len(q)):
                assert abs(H[j, i] - col[i]) < mp.mpf(10) ** -30 * hs


@pytest.mark.parametrize("name", available())
def test_float64_and_mpmath_objectives_agree(name):
    feat = get_feature(name)
    params = sample_params(name)
    chart = feat.chart_for(params)
    q64 = feat.from_canonical(params, chart)
    X64 = cloud(name)
    E64, g64, H64 = feat.objective(q64, chart, X64, F64, 2)
    with mp.workdps(30):
        E, g, H = feat.objective([mp.mpf(repr(float(x))) for x in q64], chart, MP.array([[repr(float(x)) for x in r] for r in X64]), MP, 2)
        assert abs(float(E) - E64) <= 1e-12 * abs(E64)
        np.testing.assert_allclose(np.array(g, float), g64, rtol=1e-9, atol=1e-9 * np.max(np.abs(g64)))
        np.testing.assert_allclose(np.array(H.tolist(), float), H64, rtol=1e-9, atol=1e-9 * np.max(np.abs(H64)))


@pytest.mark.parametrize("name", available())
def test_canonical_round_trip(name):
    feat = get_feature(name)
    params = sample_params(name)
    chart = feat.chart_for(params)
    q = feat.from_canonical(params, chart)
    back = feat.canonical_f64(q, chart)
    for k, v in params.items():
        w = back[k]
        if k in ("direction", "normal"):
            v = np.asarray(v) / np.linalg.norm(v)
            assert min(np.max(np.abs(w - v)), np.max(np.abs(w + v))) < 1e-12
        elif k == "point" and feat.has_direction:
            # any point on the axis is accepted: compare distances from the axis
            d = np.asarray(back.get("direction", back.get("normal")))
            diff = np.asarray(v) - w
            assert np.linalg.norm(diff - (diff @ d) * d) < 1e-12 or k == "point" and "normal" in back and abs(diff @ d) < 1e-12
        else:
            np.testing.assert_allclose(w, v, rtol=1e-12, atol=1e-12)
