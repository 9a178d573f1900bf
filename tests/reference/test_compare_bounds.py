"""Tight, honest quantization bounds (issue 11): for every feature, bound_quantization is at least the true spread
of each measure over the submission's quantization box and at most 10 times it.

Tested the way the inflation was found: the box's corners are scored in mpmath (each corner written exactly) and
the largest change from the written value is the spread.  Boxes: isotropic (every component at 6 decimals), one long
axis (the direction's largest component, or the first centre coordinate, at 3 significant digits, the others as
float64 repr strings) and the float64 repr strings of axis-aligned references of the open suite, read at their
written digits ("1.0" is ±0.05 beside "1.0448641318497424e-09"): the plane's separation was 1.8e6 times too wide.
"""
from __future__ import annotations

import glob
import itertools
import json
import math
import random
from decimal import Decimal
from pathlib import Path

import pytest

from reference.geometry import NDIM_FEATURES

from types import SimpleNamespace

from reference.compare import compare_dataset
from reference.compare import quadric as QF
from reference.compare.submission import parse_submission
from reference.fitting.minimax import CONTACT_CRITERIA

OPEN = Path(__file__).resolve().parents[2] / "datasets" / "open"
DIRS = ("direction", "normal")
# every corner up to this many live components, else a seeded sample of them (a sample can only lower the spread,
# so the upper check stays a check)
ALL_CORNERS, SAMPLE = 5, 24


def _scale(ds):
    pts = [[float(x) for x in row] for row in ds["points"]]
    c = [sum(col) / len(pts) for col in zip(*pts)]
    return max(math.dist(p, c) for p in pts)


def _fixed(x, places):
    return str(Decimal(x).quantize(Decimal(1).scaleb(-places)))


def _sig(x, n):
    d = Decimal(x)
    return "0" if d == 0 else str(d.quantize(Decimal(1).scaleb(d.adjusted() - n + 1)))


def _boxes(ds):
    P = ds["reference"]["parameters"]
    places = max(0, 6 - int(math.floor(math.log10(_scale(ds)))))
    iso = {k: ([_fixed(x, places if k not in DIRS else 6) for x in v] if isinstance(v, list)
               else _fixed(v, places if k != "apex_angle_deg" else 6)) for k, v in P.items()}
    rep = {k: ([repr(float(x)) for x in v] if isinstance(v, list) else repr(float(v))) for k, v in P.items()}
    key = next((k for k in DIRS if k in P), "center" if "center" in P else "coefficients")   # a paraboloid's
    v = list(rep[key])
    j = max(range(len(v)), key=lambda i: abs(float(v[i])))
    v[j] = _sig(P[key][j], 3)
    out = {"isotropic": iso, "long-axis": {**rep, key: v}}
    d = next((k for k in DIRS if k in P), None)
    if d and max(abs(float(x)) for x in P[d]) > 1 - 1e-12:
        out["axis-aligned-repr"] = rep
    return out


def _corners(T, rng):
    comps = [(n, i, x, h) for n in T.names
             for i, (x, h) in enumerate(zip(*((T.values[n], T.halfwidths[n]) if isinstance(T.values[n], list)
                                                 else ([T.values[n]], [T.halfwidths[n]]))))
             if h > 0]
    signs = list(itertools.product((-1, 1), repeat=len(comps)))
    if len(comps) > ALL_CORNERS:
        signs = rng.sample(signs, SAMPLE)
    for sg in signs:
        params = {n: ([str(x) for x in T.values[n]] if isinstance(T.values[n], list) else str(T.values[n]))
                  for n in T.names}
        for (n, i, x, h), s in zip(comps, sg):
            if isinstance(params[n], list):
                params[n][i] = str(x + s * h)
            else:
                params[n] = str(x + s * h)
        yield params


def _cases():
    out = []
    for f in sorted(glob.glob(str(OPEN / "*-average-001.json"))):
        ds = json.loads(Path(f).read_text())
        if ds.get("criterion") == "directional":
            continue   # the same centre separation and radius as the orthogonal sphere, over polar rows
        if ds.get("criterion") in CONTACT_CRITERIA:
            continue   # scored by reference.compare.zone, with `zone`: tests/reference/test_compare_zone_features.py
        if ds.get("feature") in NDIM_FEATURES:
            continue   # n-D: reference.compare.ndim, its quantization bounds in tests/reference/test_compare_ndim.py
        for kind in _boxes(ds):
            out.append((f, kind))
    # and every axis-aligned plane and cone of the suite, as repr strings (a plane's separation was inflated 1.8e6
    # times; cone-average-008's radius at the centroid 17.7 times, until its axial offset had a mean-value form)
    for f in sorted(glob.glob(str(OPEN / "plane-*.json")) + glob.glob(str(OPEN / "cone-*.json"))):
        if "average-001" not in f and "axis-aligned-repr" in _boxes(json.loads(Path(f).read_text())):
            out.append((f, "axis-aligned-repr"))
    return out


def _parsed(feature, sub):
    """The submission's values and half-widths per canonical name (the ellipse's and ellipsoid's: reference.compare.quadric)."""
    if QF.handles(feature):
        values, hw = QF.parse_quadric(feature, sub["parameters"], "the result")
        return SimpleNamespace(names=QF.NAMES[feature], values=values, halfwidths=hw)
    return parse_submission(feature, sub)


@pytest.mark.parametrize("path, kind", _cases(), ids=lambda x: Path(x).stem if "/" in str(x) else x)
def test_the_quantization_bound_is_1_to_10_times_the_true_spread(path, kind):
    ds = json.loads(Path(path).read_text())
    params = _boxes(ds)[kind]
    sub = {"feature": ds["feature"], "parameters": params}
    T = _parsed(ds["feature"], sub)
    base = compare_dataset(ds, sub)
    spread = {k: 0 for k in base.measures}
    for corner in _corners(T, random.Random(7)):
        c = compare_dataset(ds, {"feature": ds["feature"], "parameters": corner})
        for k, m in c.measures.items():
            spread[k] = max(spread[k], abs(m.value - base.measures[k].value))
    for k, m in base.measures.items():
        assert spread[k] > 0, k
        ratio = m.bound_quantization / spread[k]
        assert 1 - 1e-9 <= ratio <= 10, (k, float(ratio), float(m.bound_quantization), float(spread[k]))

