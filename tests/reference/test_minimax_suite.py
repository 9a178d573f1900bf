"""The contact-based criteria's open datasets (issue 14): counts, truth, and an independent float64 check."""
from __future__ import annotations

import json
from collections import defaultdict

import numpy as np
import pytest
from mpmath import mp
from scipy.optimize import minimize

from reference.datasets.contacts import CONSTRUCTIONS
from reference.datasets.dataset_file import DATASETS_DIR, read_manifest
from reference.fitting.minimax import CONTACT_CRITERIA

ROWS = [r for r in read_manifest(DATASETS_DIR)["datasets"] if r["criterion"] in CONTACT_CRITERIA]


def _doc(row):
    return json.loads((DATASETS_DIR / row["file"]).read_text(encoding="ascii"))


def _flat(x):
    return x if isinstance(x, list) else [x]


def test_every_registered_construction_has_twelve_open_datasets_per_level():
    count = defaultdict(lambda: defaultdict(int))
    for r in ROWS:
        if r["suite"] == "open":
            count[(r["feature"], r["criterion"])][r["difficulty"]] += 1
    assert set(count) == set(CONSTRUCTIONS)
    for pair, levels in count.items():
        assert dict(levels) == {"lower": 12, "average": 12, "higher": 12}, pair


def test_each_reference_is_the_constructed_optimum_to_28_digits_within_its_bounds():
    with mp.workdps(60):
        for row in ROWS:
            doc = _doc(row)
            ref, truth = doc["reference"], doc["design"]["true_parameters"]
            assert ref["status"] == "certified" and ref["certified_digits"] >= 30, row["id"]
            assert sorted(ref["contacts"]["points"]) == sorted(doc["design"]["contacts"]), row["id"]
            assert mp.mpf(ref["contacts"]["margin"]) > 0 and all(mp.mpf(m) >= 0 for m in ref["contacts"]["multipliers"])
            for k, t in truth.items():
                for a, b, bd in zip(_flat(ref["parameters"][k]), _flat(t), _flat(ref["bounds"][k])):
                    err = abs(mp.mpf(a) - mp.mpf(b))
                    assert err <= mp.mpf(bd) + abs(mp.mpf(b)) * mp.mpf(10) ** -39, (row["id"], k)
                    scale = abs(mp.mpf(b)) if k != "center" else max(abs(mp.mpf(b)), mp.mpf(1))
                    assert err <= scale * mp.mpf(10) ** -28, (row["id"], k)


def _objective(criterion, x):
    def f(c):
        d = np.sqrt(((x - c) ** 2).sum(axis=1))
        return {"minimum_zone": d.max() - d.min(), "minimum_circumscribed": d.max(),
                "maximum_inscribed": -d.min()}[criterion]
    return f


@pytest.mark.parametrize("row", ROWS, ids=lambda r: r["id"])
def test_a_float64_minimax_search_from_perturbed_starts_reaches_the_reference(row):
    """An independent float64 search on the criterion's objective (the data shifted to the reference centre)."""
    doc = _doc(row)
    c_ref = np.array([float(v) for v in doc["reference"]["parameters"]["center"]])
    x = np.array([[float(v) for v in p] for p in doc["points"]]) - c_ref
    key = "zone" if row["criterion"] == "minimum_zone" else "radius"
    ref = float(doc["reference"]["parameters"][key])
    size = float(doc["reference"]["parameters"]["radius"])
    f = _objective(row["criterion"], x)
    rng = np.random.default_rng(0)
    # a start within a small multiple of the zone (or 1 % of the radius) of the optimum
    spread = max(ref, 1e-4 * size) if key == "zone" else 0.01 * size
    for _ in range(3):
        start = rng.normal(size=x.shape[1]) * spread
        if x.shape[1] == 2:
            r = minimize(f, start, method="Nelder-Mead",
                         options={"xatol": 1e-12 * size, "fatol": 1e-14 * size, "maxiter": 40000, "maxfev": 80000})
            got = abs(r.fun)
        else:
            # in 3D Nelder–Mead stalls on the kinks: SLSQP on the smooth form, min R − r (or R) with the
            # points between the radii
            got = abs(f(_slsqp(row["criterion"], x, start, size)))
        assert got >= ref - 1e-11 * size, (row["id"], got, ref)      # nothing better than the certified optimum
        assert got <= ref + max(1e-6 * ref, 1e-10 * size), (row["id"], got, ref)


def _slsqp(criterion, x, c0, size):
    zone = criterion == "minimum_zone"

    def dist(v):
        return np.sqrt(((x - v[:3]) ** 2).sum(1))
    cons = [{"type": "ineq", "fun": lambda v: v[3] - dist(v)}]
    if zone:
        cons.append({"type": "ineq", "fun": lambda v: dist(v) - v[4]})
    d0 = dist(np.r_[c0, 0.0])
    v0 = np.r_[c0, d0.max(), d0.min()] if zone else np.r_[c0, d0.max()]
    r = minimize(lambda v: v[3] - v[4] if zone else v[3], v0, method="SLSQP", constraints=cons,
                 options={"ftol": 1e-15 * size, "maxiter": 1000})
    return r.x[:3]


def test_each_reference_scored_against_itself_has_every_measure_and_the_zone_difference_zero():
    from reference.compare.core import compare_dataset

    for row in ROWS:
        doc = _doc(row)
        c = compare_dataset(doc, {"feature": doc["feature"], "parameters": doc["reference"]["parameters"]})
        assert c.criterion == row["criterion"]
        assert ("zone_difference" in c.measures) == (row["criterion"] == "minimum_zone"), row["id"]
        for name, m in c.measures.items():
            assert abs(m.value) <= m.bound, (row["id"], name)
        assert abs(c.objective_excess) <= mp.mpf(10) ** -30, row["id"]
        assert c.deviation_kind == "numerical error", row["id"]
