"""The objective excess from per-dataset derivatives at R (reference.compare.expansion).

On a certified dataset of every feature and criterion the module covers, and
on constructed features whose reference is not the minimiser (a gradient far
from zero), the enclosure g·δ + ½δᵀH(𝓑)δ is checked against E_T − E_R summed
point by point in mpmath at 120 digits for submissions equal to R, R moved in
the last written digit of each parameter, R rounded to float64 and R moved
within the box; a submission far from R must leave the box (no enclosure, the
caller sums over the points).  The report of the fast path is checked against
the exhaustive oracle, and the near-R submissions against having taken this
path (no per-point difference, no mpmath sum).
"""
from __future__ import annotations

from decimal import Decimal, localcontext

import numpy as np
import pytest
from mpmath import mp

from reference.compare import compare, compare_dataset, core, prepare
from reference.compare import difference as D
from reference.compare import expansion as EX
from reference.compare import measures as M
from reference.compare.submission import parse_reference, parse_submission
from reference.datasets.dataset_file import read_document, read_manifest

from .compare_cases import ref_block, sub
from .test_compare_uncertainty import _perturb, _random_feature

ROOT = __import__("pathlib").Path(__file__).resolve().parents[2] / "datasets"
# the smallest certified dataset of each case
DATASETS = {"cylinder": "cylinder-higher-009", "cone": "cone-higher-011", "circle3d": "circle3d-higher-001",
            "circle3d-projected": "nist-cir20", "torus": "torus-higher-002",
            "sphere-directional": "sphere-directional-higher-009"}


def _document(name):
    files = {e["id"]: e["file"] for e in read_manifest(ROOT)["datasets"]}
    return read_document(ROOT / files[DATASETS[name]])


def _coords(doc):
    return doc.get("coordinates", doc["reference"].get("coordinates", "cartesian"))


def _last_digit(ref, name, i, step):
    """The reference's parameters with component i of ``name`` moved by ``step`` units in its last written digit."""
    out = {k: (list(v) if isinstance(v, list) else v) for k, v in ref.items()}
    v = out[name]
    d = Decimal(v[i] if isinstance(v, list) else v)
    with localcontext() as ctx:
        ctx.prec = 200          # exactly: the default context would round to 28 digits
        d = d + step * Decimal(1).scaleb(d.as_tuple().exponent)
    if isinstance(v, list):
        v[i] = str(d)
    else:
        out[name] = str(d)
    return out


def _floats(ref, rng):
    out = {}
    for k, v in ref.items():
        x = np.array([float(s) for s in (v if isinstance(v, list) else [v])])
        x = x + rng.integers(-8, 9, len(x)) * np.spacing(x)
        out[k] = [float(t) for t in x] if isinstance(v, list) else float(x[0])
    return out


def _exact(doc, subm):
    """E_T − E_R per stage, every point in mpmath at 120 digits."""
    feature, criterion = doc["feature"], doc.get("criterion", "orthogonal")
    with mp.workdps(120):
        P = prepare(feature, doc["points"], coordinates=_coords(doc))
        B = M.Arith(mp)
        R, T = parse_reference(feature, doc["reference"]), parse_submission(feature, subm)
        Rm, Tm = M.geometry(R, B, P.c0, False), M.geometry(T, B, P.c0, False)
        origin = [-mp.mpf(str(c)) for c in P.c0]
        dT = M.distances(feature, Tm, P.mp_points(), B, criterion, origin)
        dR = M.distances(feature, Rm, P.mp_points(), B, criterion, origin)
        if not isinstance(dT, tuple):
            dT, dR = (dT,), (dR,)
        return [mp.fsum(t * t for t in a) - mp.fsum(r * r for r in b) for a, b in zip(dT, dR)]


def _expansions(doc):
    """The expansion at the working precision, and its precise (Arb gradient, fine box) successor."""
    feature, criterion = doc["feature"], doc.get("criterion", "orthogonal")
    with mp.workdps(core.WORKING_DIGITS):
        P = prepare(feature, doc["points"], coordinates=_coords(doc))
        R = parse_reference(feature, doc["reference"])
        rel = float(mp.mpf(2) ** (12 - mp.prec))
        made = EX.expansion(feature, criterion, R, P, rel)
        assert made is not None
        return R, made[0], EX.expansion(feature, criterion, R, P, rel, previous=made)[0]


def _near_submissions(doc, rng):
    ref = doc["reference"]["parameters"]
    out = [("equal", ref)]
    for name in sorted(ref):
        for i in range(len(ref[name]) if isinstance(ref[name], list) else 1):
            out.append((f"{name}[{i}]+1", _last_digit(ref, name, i, 1)))
    first = sorted(ref)[0]
    out.append((f"{first}[0]-1", _last_digit(ref, first, 0, -1)))
    out.append(("float64", _floats(ref, rng)))
    return out


@pytest.mark.parametrize("case", sorted(DATASETS))
def test_the_expansion_encloses_the_exact_excess_of_near_submissions(case):
    doc = _document(case)
    feature = doc["feature"]
    R, coarse, precise = _expansions(doc)
    rng = np.random.default_rng(len(case))
    for label, params in _near_submissions(doc, rng):
        subm = {"feature": feature, "parameters": params}
        T = parse_submission(feature, subm)
        delta = EX.parameter_delta(feature, R, T)
        exact = _exact(doc, subm)
        for X in (coarse, precise):
            for j, e in enumerate(exact):
                got = EX.excess(X, delta, j)
                assert got is not None, (case, label)
                value, err, _ = got
                assert abs(value - e) <= err, (case, label, j, value, err, e)
                if label == "equal":
                    assert value == 0 and err == 0
        # the precise expansion settles a last-digit excess to far more than its printed six digits
        if label != "float64":
            for j, e in enumerate(exact):
                value, err, _ = EX.excess(precise, delta, j)
                assert err <= abs(e) * mp.mpf(10) ** -7 or e == 0, (case, label, j, err, e)


@pytest.mark.parametrize("case", sorted(DATASETS))
def test_a_far_submission_leaves_the_box(case):
    doc = _document(case)
    feature = doc["feature"]
    R, coarse, precise = _expansions(doc)
    ref = doc["reference"]["parameters"]
    with localcontext() as ctx:
        ctx.prec = 200
        moved = {k: ([str(Decimal(x) * Decimal("1.001")) for x in v] if isinstance(v, list)
                     else str(Decimal(v) * Decimal("1.001"))) for k, v in ref.items()}
    T = parse_submission(feature, {"feature": feature, "parameters": moved})
    delta = EX.parameter_delta(feature, R, T)
    assert EX.excess(coarse, delta, 0) is None and EX.excess(precise, delta, 0) is None


FEATURES = [("cylinder", "orthogonal"), ("cone", "orthogonal"), ("circle3d", "orthogonal"),
            ("circle3d", "projected"), ("torus", "orthogonal")]


@pytest.mark.parametrize("feature,criterion", FEATURES)
def test_the_expansion_encloses_the_excess_where_the_reference_is_not_the_minimiser(feature, criterion):
    """Constructed features (points scattered about them, R not the minimiser): a large gradient, δ across the box."""
    rng = np.random.default_rng(200 + FEATURES.index((feature, criterion)))
    Rx, pts = _random_feature(feature, rng)
    ref = ref_block(Rx)
    doc = {"feature": feature, "criterion": criterion, "points": pts, "reference": ref}
    R, coarse, precise = _expansions(doc)
    for scale in ("1e-40", "1e-25", "1e-16", "1e-12"):
        subm = sub(feature, _perturb(Rx, rng, mp.mpf(scale)))
        T = parse_submission(feature, subm)
        delta = EX.parameter_delta(feature, R, T)
        for j, e in enumerate(_exact(doc, subm)):
            for X in (coarse, precise):
                got = EX.excess(X, delta, j)
                if got is None:      # only the fine box may be too small for the larger steps
                    assert X is precise and X.boxes[-1] is coarse.boxes[0] and scale in ("1e-16", "1e-12")
                    continue
                value, err, _ = got
                assert abs(value - e) <= err, (feature, scale, j)
                assert err <= abs(e) * mp.mpf(10) ** -6, (feature, scale, j)


def test_a_reversed_direction_is_the_same_feature():
    """A cylinder's direction written with the other sign: δ from the turned direction, the same enclosure."""
    doc = _document("cylinder")
    R, coarse, _ = _expansions(doc)
    ref = doc["reference"]["parameters"]
    base = _last_digit(ref, "radius", 0, 1)
    flipped = dict(base, direction=[str(Decimal(x).copy_negate()) for x in base["direction"]])
    d1 = EX.parameter_delta("cylinder", R, parse_submission("cylinder", {"feature": "cylinder", "parameters": base}))
    d2 = EX.parameter_delta("cylinder", R, parse_submission("cylinder", {"feature": "cylinder",
                                                                          "parameters": flipped}))
    assert d1 == d2 and any(d1)
    # a cone's direction is oriented: reversed, it is far from R
    cone = _document("cone")
    Rc, cx, _ = _expansions(cone)
    cref = cone["reference"]["parameters"]
    rev = dict(cref, direction=[str(Decimal(x).copy_negate()) for x in cref["direction"]])
    dc = EX.parameter_delta("cone", Rc, parse_submission("cone", {"feature": "cone", "parameters": rev}))
    assert EX.excess(cx, dc, 0) is None


@pytest.mark.parametrize("case", sorted(DATASETS))
def test_near_submissions_are_scored_from_the_expansion_as_the_exhaustive_oracle_scores_them(case, monkeypatch):
    doc = _document(case)
    P = prepare(doc["feature"], doc["points"], coordinates=_coords(doc))
    rng = np.random.default_rng(300 + len(case))
    ref = doc["reference"]["parameters"]
    first = sorted(ref)[0]
    cases = [("equal", ref), ("last digit", _last_digit(ref, first, 0, 1)),
             ("last digit down", _last_digit(ref, first, 0, -1)), ("float64", _floats(ref, rng))]
    slow = {label: compare_dataset(doc, {"feature": doc["feature"], "parameters": p}).to_dict()
            for label, p in cases}
    compare_dataset(doc, {"feature": doc["feature"], "parameters": ref}, points=P)   # E_R, once per dataset
    for label, p in cases:
        with monkeypatch.context() as m:
            calls = []
            m.setattr(core.D, "distance_differences", lambda *a, **k: calls.append("differences"))
            m.setattr(core, "_objectives_mp", lambda *a, **k: calls.append("mpmath sums"))
            m.setattr(core, "_dd_objective", lambda *a, **k: calls.append("double-double sums"))
            fast = compare_dataset(doc, {"feature": doc["feature"], "parameters": p}, points=P)
            assert not calls, (case, label)
        oracle = compare(doc["feature"], doc["reference"], {"feature": doc["feature"], "parameters": p},
                         doc["points"], criterion=doc.get("criterion", "orthogonal"),
                         coordinates=_coords(doc), exhaustive=True)
        assert fast.to_dict() == oracle.to_dict() == slow[label], (case, label)
        if label != "equal":
            assert fast.objective_excess != 0


def test_a_far_submission_is_scored_over_the_points_as_before():
    doc = _document("torus")
    ref = doc["reference"]["parameters"]
    moved = _last_digit(ref, "minor_radius", 0, 10**30)      # far outside the box
    subm = {"feature": "torus", "parameters": moved}
    fast = compare_dataset(doc, subm)
    oracle = compare("torus", doc["reference"], subm, doc["points"], exhaustive=True)
    assert fast.to_dict() == oracle.to_dict()
    assert fast.objective_excess > 0
