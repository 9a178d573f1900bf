"""n-D fits (issue 15): hyperplane (orthogonal, height) and hypersphere (orthogonal, squared_lengths,
quadratic_coefficients), each against an answer computed independently at 100 digits in mpmath (normal equations
by LU, eigenproblems by ``eigsy``, the orthogonal hypersphere by Newton's method on its gradient), and rigid-motion
invariance (a coordinate permutation with sign changes and a decimal translation, exact on decimals)."""
from __future__ import annotations

from decimal import Decimal

import numpy as np
import pytest
from mpmath import mp

from reference.errors import DegenerateDataError, InputError
from reference.fitting.fit import fit


def _fmt(P, places=6):
    return [[f"{v:.{places}f}" for v in p] for p in P]


def hyperplane_points(n, N=40, seed=1, offset=100.0, noise=0.01):
    rng = np.random.default_rng(seed)
    normal = rng.normal(size=n)
    normal /= np.linalg.norm(normal)
    basis = np.linalg.svd(normal[None, :])[2][1:]
    P = offset + rng.normal(size=(N, n - 1)) * 10 @ basis + rng.normal(size=(N, 1)) * noise * normal
    return _fmt(P)


def hypersphere_points(n, N=40, seed=2, centre=None, radius=5.0, noise=0.01, cap=None):
    rng = np.random.default_rng(seed)
    C = np.arange(1.0, n + 1) if centre is None else np.asarray(centre, float)
    D = rng.normal(size=(N, n))
    if cap is not None:                     # a partial cap around the last axis
        D[:, -1] = np.abs(D[:, -1]) + cap
    D /= np.linalg.norm(D, axis=1)[:, None]
    return _fmt(C + D * (radius + rng.normal(size=(N, 1)) * noise))


def _mp_rows(points):
    return [[mp.mpf(v) for v in p] for p in points]


def _within(published, bounds, exact, slack=mp.mpf(10) ** -60):
    for s, b, e in zip(published, bounds, exact):
        assert abs(mp.mpf(s) - e) <= mp.mpf(b) + slack, (s, b, e)


def _eig_smallest(M):
    E, Q = mp.eigsy(M)
    i = min(range(M.rows), key=lambda j: E[j])
    return E[i], [Q[j, i] for j in range(M.rows)]


def _signed(v):
    k = max(range(len(v)), key=lambda i: abs(v[i]))
    return [x if v[k] > 0 else -x for x in v]


@pytest.mark.parametrize("n", [4, 5, 7])
def test_orthogonal_hyperplane_is_the_100_digit_smallest_eigenvector(n):
    pts = hyperplane_points(n, seed=n)
    r = fit("hyperplane", pts)
    assert r.status == "certified" and r.certified_digits >= 28
    with mp.workdps(100):
        X = _mp_rows(pts)
        N = len(X)
        mean = [sum(x[j] for x in X) / N for j in range(n)]
        S = mp.matrix(n, n)
        for x in X:
            y = [a - b for a, b in zip(x, mean)]
            for i in range(n):
                for j in range(n):
                    S[i, j] += y[i] * y[j]
        lam, v = _eig_smallest(S)
        _within(r.parameters["point"], r.bounds["point"], mean)
        _within(r.parameters["normal"], r.bounds["normal"], _signed(v))
        assert abs(mp.mpf(r.objective) - lam) <= mp.mpf(10) ** -20 * lam


@pytest.mark.parametrize("n", [4, 6])
def test_height_hyperplane_is_the_100_digit_normal_equations(n):
    pts = hyperplane_points(n, seed=10 + n)
    r = fit("hyperplane", pts, criterion="height")
    assert r.status == "certified" and r.certified_digits >= 28
    assert r.noise_in == (f"x{n}",)
    with mp.workdps(100):
        X = _mp_rows(pts)
        A = mp.matrix([x[:-1] + [mp.one] for x in X])
        b = mp.matrix([x[-1] for x in X])
        theta = mp.lu_solve(A.T * A, A.T * b)
        _within(r.parameters["coefficients"], r.bounds["coefficients"], list(theta))


@pytest.mark.parametrize("n", [4, 5])
def test_squared_lengths_hypersphere_is_the_100_digit_normal_equations(n):
    pts = hypersphere_points(n, seed=20 + n, cap=0.5)
    r = fit("hypersphere", pts, criterion="squared_lengths")
    assert r.status == "certified" and r.certified_digits >= 28
    with mp.workdps(100):
        X = _mp_rows(pts)
        A = mp.matrix([[2 * v for v in x] + [mp.one] for x in X])
        b = mp.matrix([sum(v * v for v in x) for x in X])
        th = mp.lu_solve(A.T * A, A.T * b)
        C = [th[i] for i in range(n)]
        radius = mp.sqrt(th[n] + sum(c * c for c in C))
        _within(r.parameters["center"], r.bounds["center"], C)
        _within([r.parameters["radius"]], [r.bounds["radius"]], [radius])


@pytest.mark.parametrize("n", [4, 5])
def test_quadratic_coefficients_hypersphere_is_the_100_digit_eigenproblem(n):
    pts = hypersphere_points(n, seed=30 + n, cap=0.3)
    r = fit("hypersphere", pts, criterion="quadratic_coefficients")
    assert r.status == "certified" and r.certified_digits >= 28
    with mp.workdps(100):
        X = _mp_rows(pts)
        N = len(X)
        mean = [sum(x[j] for x in X) / N for j in range(n)]
        W = mp.matrix(n + 2, n + 2)
        for x in X:
            y = [a - m for a, m in zip(x, mean)]
            w = [mp.one] + y + [sum(v * v for v in y)]
            for i in range(n + 2):
                for j in range(n + 2):
                    W[i, j] += w[i] * w[j]
        _, f = _eig_smallest(W)
        f0, f1, f2 = f[0], f[1:-1], f[-1]
        C = [m - a / (2 * f2) for m, a in zip(mean, f1)]
        radius = mp.sqrt((sum(a * a for a in f1) - 4 * f0 * f2) / (4 * f2 * f2))
        _within(r.parameters["center"], r.bounds["center"], C)
        _within([r.parameters["radius"]], [r.bounds["radius"]], [radius])


@pytest.mark.parametrize("n", [4, 6])
def test_orthogonal_hypersphere_is_the_100_digit_newton_solution(n):
    pts = hypersphere_points(n, seed=40 + n, cap=0.2)
    r = fit("hypersphere", pts)
    assert r.status == "certified" and r.certified_digits >= 28
    with mp.workdps(100):
        X = _mp_rows(pts)

        def grad(*q):
            c, rad = q[:n], q[n]
            g = [mp.zero] * (n + 1)
            for x in X:
                d = mp.sqrt(sum((a - b) ** 2 for a, b in zip(x, c)))
                e = d - rad
                for j in range(n):
                    g[j] += -2 * e * (x[j] - c[j]) / d
                g[n] += -2 * e
            return g

        start = [mp.mpf(v) for v in r.parameters["center"]] + [mp.mpf(r.parameters["radius"])]
        start = [s + mp.mpf(10) ** -8 for s in start]      # a start off the published digits
        q = mp.findroot(grad, start, tol=mp.mpf(10) ** -90)
        _within(r.parameters["center"], r.bounds["center"], list(q)[:n])
        _within([r.parameters["radius"]], [r.bounds["radius"]], [q[n]])


def _move(points, perm, signs, shift):
    return [[str(s * Decimal(p[j]) + Decimal(t)) for j, s, t in zip(perm, signs, shift)] for p in points]


@pytest.mark.parametrize("feature,criterion", [("hyperplane", "orthogonal"), ("hypersphere", "orthogonal")])
def test_rigid_motion_moves_the_orthogonal_fits_with_the_points(feature, criterion):
    n = 5
    pts = hyperplane_points(n, seed=3) if feature == "hyperplane" else hypersphere_points(n, seed=4)
    perm, signs, shift = [3, 0, 4, 1, 2], [1, -1, 1, -1, 1], ["12.5", "-300.25", "0.125", "7", "-1.5"]
    a = fit(feature, pts, criterion=criterion)
    b = fit(feature, _move(pts, perm, signs, shift), criterion=criterion)
    assert a.status == b.status == "certified"
    key, vec = ("point", "normal") if feature == "hyperplane" else ("center", None)
    pa = [mp.mpf(v) for v in a.parameters[key]]
    moved = [s * pa[j] + mp.mpf(t) for j, s, t in zip(perm, signs, shift)]
    _within(b.parameters[key], [mp.mpf(x) + mp.mpf(y) for x, y in zip(b.bounds[key], [a.bounds[key][j] for j in perm])],
            moved, slack=mp.mpf(10) ** -25)
    if vec:
        na = [mp.mpf(v) for v in a.parameters[vec]]
        mv = _signed([s * na[j] for j, s in zip(perm, signs)])
        _within(b.parameters[vec], [mp.mpf(x) * 2 + mp.mpf(10) ** -30 for x in b.bounds[vec]], mv)
    else:
        assert abs(mp.mpf(a.parameters["radius"]) - mp.mpf(b.parameters["radius"])) <= mp.mpf(10) ** -30


def test_n_d_features_refuse_2_and_3_coordinates_naming_the_2d_3d_feature():
    with pytest.raises(InputError, match="a hyperplane in 3 coordinates is a plane: fit it as a plane"):
        fit("hyperplane", [["1", "2", "3"]] * 5)
    with pytest.raises(InputError, match="a hypersphere in 2 coordinates is a circle2d"):
        fit("hypersphere", [["1", "2"]] * 5, criterion="squared_lengths")
    with pytest.raises(InputError, match="takes 4 to 32 coordinates per point, got 33"):
        fit("hyperplane", [["1"] * 33] * 40)


def test_degenerate_n_d_data_get_one_sentence():
    flat = [[str(i), str(j), "0", "0"] for i in range(3) for j in range(3)]
    with pytest.raises(DegenerateDataError, match="lie in a flat of dimension less than 3"):
        fit("hyperplane", flat)
    with pytest.raises(DegenerateDataError, match="the points lie in a hyperplane"):
        fit("hypersphere", [[str(i), str(j), str(i * j), "1"] for i in range(3) for j in range(3)],
            criterion="squared_lengths")


def test_mixed_widths_are_refused():
    with pytest.raises(InputError, match="point 2 has 5 coordinates, expected 4"):
        fit("hypersphere", [["1", "2", "3", "4"], ["1", "2", "3", "4", "5"]] * 4)


# --- the k-flat in n-D ---------------------------------------------------------------------------------------------

def flat_points(n, k, N=40, seed=7, offset=100.0, noise=0.01):
    rng = np.random.default_rng(seed)
    Q = np.linalg.qr(rng.normal(size=(n, n)))[0]
    P = offset + rng.uniform(-10, 10, (N, k)) @ Q[:, :k].T + rng.normal(size=(N, n - k)) * noise @ Q[:, k:].T
    return _fmt(P)


def _pivoted_basis(P, n, k):
    """Gram–Schmidt of the projector's columns, longest remaining first (docs/conventions.md), at mp precision."""
    basis, axes = [], []
    for _ in range(k):
        best = None
        for j in range(n):
            if j in axes:
                continue
            r = [P[i, j] for i in range(n)]
            for b in basis:
                c = mp.fsum(x * P[i, j] for i, x in enumerate(b))
                r = [x - c * y for x, y in zip(r, b)]
            ln = mp.fsum(x * x for x in r)
            if best is None or ln > best[0]:
                best = (ln, r, j)
        basis.append([x / mp.sqrt(best[0]) for x in best[1]])
        axes.append(best[2])
    return basis


@pytest.mark.parametrize("n,k", [(4, 1), (5, 2), (7, 3)])
def test_flat_is_the_100_digit_invariant_subspace_in_its_canonical_basis(n, k):
    pts = flat_points(n, k, seed=n + k)
    r = fit("flat", pts, dimension=k)
    assert r.status == "certified" and r.certified_digits >= 28
    assert len(r.parameters["directions"]) == k and all(len(row) == n for row in r.parameters["directions"])
    with mp.workdps(100):
        X = _mp_rows(pts)
        N = len(X)
        mean = [sum(x[j] for x in X) / N for j in range(n)]
        S = mp.matrix(n, n)
        for x in X:
            y = [a - b for a, b in zip(x, mean)]
            for i in range(n):
                for j in range(n):
                    S[i, j] += y[i] * y[j]
        E, Q = mp.eigsy(S)
        top = sorted(range(n), key=lambda i: -E[i])[:k]
        P = mp.matrix(n, n)
        for t in top:
            for i in range(n):
                for j in range(n):
                    P[i, j] += Q[i, t] * Q[j, t]
        basis = _pivoted_basis(P, n, k)
        _within(r.parameters["point"], r.bounds["point"], mean)
        for row, brow, want in zip(r.parameters["directions"], r.bounds["directions"], basis):
            _within(row, brow, want)
        rest = mp.fsum(E[i] for i in range(n) if i not in top)
        assert abs(mp.mpf(r.objective) - rest) <= mp.mpf(10) ** -20 * rest


def test_rigid_motion_moves_the_flat_with_the_points():
    n, k = 5, 2
    pts = flat_points(n, k, seed=11)
    perm, signs, shift = [2, 4, 0, 1, 3], [-1, 1, 1, -1, 1], ["3.5", "-12.25", "100", "0.5", "-7"]
    a, b = fit("flat", pts, dimension=k), fit("flat", _move(pts, perm, signs, shift), dimension=k)
    with mp.workdps(60):
        def projector(rows, moved):
            B = [[mp.mpf(v) for v in row] for row in rows]
            if moved:
                B = [[s * row[j] for j, s in zip(perm, signs)] for row in B]
            return mp.matrix([[mp.fsum(r[i] * r[j] for r in B) for j in range(n)] for i in range(n)])
        D = projector(a.parameters["directions"], True) - projector(b.parameters["directions"], False)
        assert max(abs(D[i, j]) for i in range(n) for j in range(n)) < mp.mpf(10) ** -30
        pa = [mp.mpf(v) for v in a.parameters["point"]]
        moved = [s * pa[j] + mp.mpf(t) for j, s, t in zip(perm, signs, shift)]
        assert max(abs(x - mp.mpf(y)) for x, y in zip(moved, b.parameters["point"])) < mp.mpf(10) ** -30


def test_a_flat_needs_its_dimension_and_refuses_a_hyperplane_s():
    pts = flat_points(5, 2)
    with pytest.raises(InputError, match=r"a flat needs its dimension k, 1 to 3 in 5 coordinates"):
        fit("flat", pts)
    with pytest.raises(InputError, match="a flat of dimension 4 in 5 coordinates is a hyperplane"):
        fit("flat", pts, dimension=4)
    with pytest.raises(InputError, match="a dimension is given for a hypersphere, but only a flat takes one"):
        fit("hypersphere", pts, dimension=2)
    line = [[str(i), str(2 * i), "0", "0", "1"] for i in range(8)]
    with pytest.raises(DegenerateDataError, match="lie in a flat of dimension less than 2"):
        fit("flat", line, dimension=2)
