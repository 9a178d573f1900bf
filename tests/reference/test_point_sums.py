"""The summed assembly (Feature.point_sums) equals the per-point terms summed, in every backend."""
from __future__ import annotations

import numpy as np
import pytest
from mpmath import iv, mp

from reference.numerics.arith import F64, IV, MP, iv_hi, iv_lo
from reference.geometry import get_feature

from .samples import available, cloud, sample_params


def _v(name, B):
    feat = get_feature(name)
    params = sample_params(name)
    chart = feat.chart_for(params)
    q = feat.from_canonical(params, chart)
    v, _, _ = feat.naive([B.number(repr(float(x))) for x in q], chart, B, 0)
    return feat, v


@pytest.mark.parametrize("name", available())
@pytest.mark.parametrize("order", [0, 1, 2])
def test_point_sums_match_summed_point_terms_in_multiprecision(name, order):
    with mp.workdps(50):
        feat, v = _v(name, MP)
        X = MP.array([[repr(float(x)) for x in row] for row in cloud(name, n=9)])
        phi, g, H = feat.point_terms(v, X, MP, order)
        E2, g2, H2 = feat.point_sums(v, X, MP, order)
        tol = mp.mpf(10) ** -40
        assert abs(phi.sum() - E2) < tol * (1 + abs(E2))
        if order >= 1:
            gs = g.sum(axis=0)
            assert all(abs(a - b) < tol * (1 + abs(b)) for a, b in zip(gs, g2))
        if order >= 2:
            Hs = H.sum(axis=0)
            for r in range(feat.k):
                for c in range(feat.k):
                    assert abs(Hs[r, c] - H2[r, c]) < tol * (1 + abs(Hs[r, c])), (r, c)


@pytest.mark.parametrize("name", available())
def test_point_sums_in_float64_and_intervals_agree_with_multiprecision(name):
    X64 = cloud(name, n=7)
    feat, v64 = _v(name, F64)
    E64, g64, H64 = feat.point_sums(v64, X64, F64, 2)
    with mp.workdps(40):
        iv.dps = 40
        _, vmp = _v(name, MP)
        Emp, gmp, Hmp = feat.point_sums(vmp, MP.array([[repr(float(x)) for x in r] for r in X64]), MP, 2)
        _, viv = _v(name, IV)
        Eiv, giv, Hiv = feat.point_sums(viv, IV.array([[repr(float(x)) for x in r] for r in X64]), IV, 2)

        def inside(x, m):
            return iv_lo(x) <= m <= iv_hi(x)

        assert inside(Eiv, Emp)
        assert all(inside(a, b) for a, b in zip(giv, gmp))
        assert all(inside(Hiv[r, c], Hmp[r, c]) for r in range(feat.k) for c in range(feat.k))
    np.testing.assert_allclose(H64, np.array(Hmp, dtype=float), rtol=1e-10, atol=1e-10 * np.max(np.abs(H64)))
    np.testing.assert_allclose(g64, np.array(gmp, dtype=float), rtol=1e-10, atol=1e-10 * np.max(np.abs(H64)))
