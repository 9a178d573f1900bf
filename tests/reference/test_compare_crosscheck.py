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
from reference.fit import fit, prepare_points
from reference.geometry import CRITERIA, FEATURES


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


CASES = [(f, c) for f in FEATURES for c in CRITERIA[f] if f in SHAPES]


@pytest.mark.parametrize("feature, criterion", CASES)
def test_objective_matches_the_fitters_at_the_reference(feature, criterion):
    rng = np.random.default_rng(5)
    n = 30
    pts = [[f"{x + 0.002 * rng.standard_normal():.5f}" for x in SHAPES[feature](t, rng)]
           for t in np.linspace(0, 2 * np.pi, n, endpoint=False)]
    res = fit(feature, pts, criterion=criterion, digits=25)
    assert res.status == "certified"
    ref = res.to_dict()
    mp.dps = 40
    E_fit = mp.mpf(ref["objective"])
    R = parse_reference(feature, ref)
    dec, c0, _, _ = prepare_points(pts, len(pts[0]))
    B = M.Arith(mp)
    E = M.objective(feature, M.geometry(R, B, c0, False), M.centred_points(dec, c0, B), B, criterion)
    if criterion == "projected":
        E = E[0] + E[1]      # the fitter's objective for the projected circle is E₁ + E₂
    assert abs(E - E_fit) <= mp.mpf(10) ** -20 * E_fit
    # and the reference scored against itself: every measure zero, objective excess zero
    same = compare(feature, ref, {"feature": feature, "parameters": ref["parameters"]}, pts, criterion=criterion)
    assert all(abs(m.value) <= m.bound for m in same.measures.values())
    assert same.objective_excess == 0
