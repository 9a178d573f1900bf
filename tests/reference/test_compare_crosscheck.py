"""The comparison's own distance formulas against the fitter's: the same Σd² at every reference fit.

``reference.compare.measures`` computes orthogonal distances from the canonical
parameters, independently of the feature modules' internal parameterisations;
at a certified fit both must give the fit's published objective.
"""
from __future__ import annotations

import numpy as np
import pytest
from mpmath import mp

from reference.compare import compare
from reference.compare import measures as M
from reference.compare.submission import parse_reference
from reference.fitting.fit import fit, prepare_points
from reference.geometry import CONTACT_PAIRS, CRITERIA, FEATURES
from reference.geometry.linear_models import EXACT


SHAPES = {
    "sphere": lambda t, rng: 7 * _unit3(rng) + [10, -5, 3],
    "circle2d": lambda t, rng: 7 * np.array([np.cos(t), np.sin(t)]) + [10, -5],
    "circle3d": lambda t, rng: 7 * np.array([np.cos(t), np.sin(t), 0.1 * rng.standard_normal()]) + [10, -5, 3],
    "torus": lambda t, rng: _torus(t, rng.uniform(0, 2 * np.pi)) + [10, -5, 3],
    "line2d": lambda t, rng: np.array([t, 0.3 * t]) + 0.01 * rng.standard_normal(2),
    "line3d": lambda t, rng: np.array([t, 0.3 * t, -0.2 * t]) + 0.01 * rng.standard_normal(3),
    "plane": lambda t, rng: np.array([t, rng.uniform(-3, 3), 0.2 * t]) + [0, 0, 0.01 * rng.standard_normal()],
    "cylinder": lambda t, rng: np.array([4 * np.cos(t), 4 * np.sin(t), rng.uniform(0, 10)]),
    "cone": lambda t, rng: _cone(t, rng.uniform(2, 10)),
}


def _unit3(rng):
    v = rng.standard_normal(3)
    return v / np.linalg.norm(v)


def _torus(t, p):
    return np.array([(6 + 2 * np.cos(p)) * np.cos(t), (6 + 2 * np.cos(p)) * np.sin(t), 2 * np.sin(p)])


def _cone(t, z):
    r = 1 + 0.4 * z
    return np.array([r * np.cos(t), r * np.sin(t), z])


# every registered pair of the iterative fitters; one without a shape here is skipped with a reason, not left
# out (the exact criteria of seed 002 have no fitter objective to match: their exact objectives are checked
# against direct per-point sums in test_compare_algebraic.py)
CASES = [(f, c) if f in SHAPES else pytest.param(f, c, marks=pytest.mark.skip(reason=f"no SHAPES entry for {f}"))
         for f in FEATURES for c in CRITERIA[f] if (f, c) not in CONTACT_PAIRS and (f, c) not in EXACT]   # those: test_minimax_*.py, test_compare_algebraic.py


def _scan_cap(rng, n=30):
    """Points on the side of a sphere (centre (60, 10, −5), radius 7) that faces a scanner at the origin."""
    c = np.array([60.0, 10.0, -5.0])
    toward = -c / np.linalg.norm(c)
    out = []
    while len(out) < n:
        u = rng.standard_normal(3)
        u /= np.linalg.norm(u)
        if u @ toward > 0.8:
            out.append(c + 7 * u)
    return out


def _points(feature, criterion, rng, n=30):
    if criterion == "directional":
        raw = _scan_cap(rng, n)
    else:
        raw = [SHAPES[feature](t, rng) for t in np.linspace(0, 2 * np.pi, n, endpoint=False)]
    return [[f"{x + 0.002 * rng.standard_normal():.5f}" for x in row] for row in raw]


@pytest.mark.parametrize("feature, criterion", CASES)
def test_objective_matches_the_fitters_at_the_reference(feature, criterion):
    rng = np.random.default_rng(5)
    pts = _points(feature, criterion, rng)
    res = fit(feature, pts, criterion=criterion, digits=25)
    assert res.status == "certified"
    ref = res.to_dict()
    mp.dps = 40
    E_fit = mp.mpf(ref["objective"])
    R = parse_reference(feature, ref)
    dec, c0, _, _ = prepare_points(pts, len(pts[0]))
    B = M.Arith(mp)
    origin = [-mp.mpf(str(c)) for c in c0]
    E = M.objective(feature, M.geometry(R, B, c0, False), M.centred_points(dec, c0, B), B, criterion, origin)
    if criterion == "projected":
        E = E[0] + E[1]      # the fitter's objective for the projected circle is E₁ + E₂
    assert abs(E - E_fit) <= mp.mpf(10) ** -20 * E_fit
    # and the reference scored against itself: every measure zero, objective excess zero
    same = compare(feature, ref, {"feature": feature, "parameters": ref["parameters"]}, pts, criterion=criterion)
    assert all(abs(m.value) <= m.bound for m in same.measures.values())
    assert same.objective_excess == 0


@pytest.mark.parametrize("criterion", ["orthogonal", "directional"])
def test_polar_range_rows_give_the_fitters_objective(criterion):
    rng = np.random.default_rng(8)
    rows = []
    for x in _scan_cap(rng, 25):
        d = np.linalg.norm(x) + 0.002 * rng.standard_normal()
        rows.append([f"{d:.5f}", f"{np.arctan2(x[1], x[0]):.8f}", f"{np.arcsin(x[2] / np.linalg.norm(x)):.8f}"])
    res = fit("sphere", rows, criterion=criterion, coordinates="polar", digits=25)
    assert res.status == "certified"
    ref = res.to_dict()
    same = compare("sphere", ref, {"feature": "sphere", "parameters": ref["parameters"]}, rows,
                   criterion=criterion, coordinates="polar")
    mp.dps = 40
    assert abs(same.objective_reference - mp.mpf(ref["objective"])) <= mp.mpf(10) ** -20 * same.objective_reference
    moved = dict(ref["parameters"], radius=str(mp.mpf(ref["parameters"]["radius"]) + mp.mpf("0.001")))
    worse = compare("sphere", ref, {"feature": "sphere", "parameters": moved}, rows, criterion=criterion,
                    coordinates="polar")
    assert worse.objective_excess > 0
    assert abs(worse.measures["radius_difference"].value - mp.mpf("0.001")) < 1e-30
