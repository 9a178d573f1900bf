"""Installable ellipse fitters scored against the orthogonal ellipse references (issue 15, the league).

scikit-image's ``EllipseModel`` (documented as a total least squares estimator, "the shortest distance
from the point to the ellipse") and lsq-ellipse's ``LsqEllipse`` both solve Halíř and Flusser's direct
algebraic fit (Fitzgibbon's constraint 4ac − b² = 1), not seed 002 §6's orthogonal problem and not its
§6.1 quadratic form, so neither has a reference of its own criterion here: they are scored against the
orthogonal reference, what their users take them for.  On nearly noise-free points every criterion gives
the same ellipse, so they must agree with it there to what their data resolve; on noisy partial arcs the
comparison must call them a different answer.  Needs the ``thirdparty`` extra.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from mpmath import mp

from reference.compare.core import compare_dataset
from reference.datasets.dataset_file import DATASETS_DIR
from reference.fitting.fit import fit

from ..resources import require_module

skimage_measure = require_module("skimage.measure", "the thirdparty extra")
lsq_ellipse = require_module("ellipse", "the thirdparty extra")


def _canonical(center, pairs):
    """fitref's ellipse parameters from a centre and (semi-axis, angle) pairs, as JSON doubles."""
    (a, ta), (b, _) = sorted(pairs, key=lambda p: -p[0])
    u = [math.cos(ta), math.sin(ta)]
    return {"center": [float(center[0]), float(center[1])], "semi_axes": [float(a), float(b)], "axis": u}


def skimage_fit(P):
    m = skimage_measure.EllipseModel.from_estimate(P)
    a, b = m.axis_lengths
    return _canonical(m.center, [(a, m.theta), (b, m.theta + math.pi / 2)])


def lsq_fit(P):
    centre, width, height, phi = lsq_ellipse.LsqEllipse().fit(P).as_parameters()
    return _canonical(centre, [(width, phi), (height, phi + math.pi / 2)])


FITTERS = {"scikit-image EllipseModel": skimage_fit, "lsq-ellipse": lsq_fit}
OPEN = sorted(p.stem for p in (DATASETS_DIR / "open").glob("ellipse-*.json")
              if json.loads(p.read_text())["criterion"] == "orthogonal")


def test_the_open_suite_has_the_orthogonal_ellipses():
    assert len(OPEN) == 36


def _score(name, fitter):
    ds = json.loads((DATASETS_DIR / "open" / f"{name}.json").read_text())
    P = np.array([[float(x) for x in row] for row in ds["points"]])
    report = compare_dataset(ds, {"feature": "ellipse", "parameters": fitter(P)})
    return ds, report


def _league(fitter):
    """Every open orthogonal ellipse scored: (name, size, report), or (name, size, the fitter's exception)."""
    out = []
    for name in OPEN:
        ds = json.loads((DATASETS_DIR / "open" / f"{name}.json").read_text())
        size = float(ds["reference"]["parameters"]["semi_axes"][0])
        P = np.array([[float(x) for x in row] for row in ds["points"]])
        try:
            params = FITTERS[fitter](P)
        except (IndexError, ValueError, TypeError, np.linalg.LinAlgError) as exc:   # the fitter gave no ellipse
            out.append((name, size, exc))
            continue
        out.append((name, size, compare_dataset(ds, {"feature": "ellipse", "parameters": params})))
    return out


@pytest.fixture(scope="module", params=list(FITTERS))
def league(request):
    return request.param, _league(request.param)


def test_no_fitter_beats_the_certified_minimum_and_every_bound_is_finite(league):
    _, rows = league
    scored = [r for _, _, r in rows if not isinstance(r, Exception)]
    assert len(scored) >= len(OPEN) - 2
    for r in scored:
        assert r.objective_excess >= 0
        assert all(mp.isfinite(m.bound) for m in r.measures.values())


def test_neither_computes_the_orthogonal_fit(league):
    _, rows = league
    rel = [float(r.measures["separation"].value) / size for _, size, r in rows if not isinstance(r, Exception)]
    # float64 rounding alone would leave ~1e-15 of the size; the direct fits are ~1e-4 away (within the noise)
    assert np.median(rel) > 1e-8
    assert any(r.deviation_kind == "different answer" for _, _, r in rows if not isinstance(r, Exception))


def test_lsq_ellipse_far_from_the_origin_is_scored_a_different_answer():
    """lsq-ellipse does not centre the data: 5.7 km out its conic loses the ellipse (metres off, or no ellipse)."""
    far = {name: r for name, _, r in _league("lsq-ellipse") if name in ("ellipse-higher-008", "ellipse-higher-009")}
    assert not all(isinstance(r, Exception) for r in far.values())
    for name, r in far.items():
        if isinstance(r, Exception):
            continue
        assert r.deviation_kind == "different answer", name
        assert r.measures["separation"].value > 1, name


def _ellipse_points(n, noise, seed):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    a, b, th, cx, cy = 40.0, 15.0, 0.7, 12.0, -8.0
    x = cx + a * math.cos(th) * np.cos(t) - b * math.sin(th) * np.sin(t)
    y = cy + a * math.sin(th) * np.cos(t) + b * math.cos(th) * np.sin(t)
    P = np.c_[x, y] + rng.normal(scale=noise, size=(n, 2))
    return [[f"{v:.9f}" for v in row] for row in P]


@pytest.mark.parametrize("fitter", FITTERS)
def test_on_nearly_exact_full_ellipses_they_agree_with_the_orthogonal_reference(fitter):
    rows = _ellipse_points(60, 1e-7, 3)
    ref = fit("ellipse", rows, criterion="orthogonal", digits=30)
    assert ref.status == "certified"
    ds = {"feature": "ellipse", "criterion": "orthogonal", "points": rows, "reference": ref.to_dict()}
    P = np.array([[float(x) for x in r] for r in rows])
    report = compare_dataset(ds, {"feature": "ellipse", "parameters": FITTERS[fitter](P)})
    # every criterion fits these points to about their noise: the centres agree to well below it
    assert float(report.measures["separation"].value) < 1e-7
    assert float(report.measures["semi_axis_1"].value) < 1e-7

