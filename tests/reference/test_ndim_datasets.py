"""The open suite's n-D datasets (issue 15): the reference is the certified fit of the published points, digit for
digit; the truth is the exact minimiser of the unrounded construction (or, for the orthogonal hypersphere, the
null-space construction's own centre and radius), which rounding moves by about the rounding's size; the levels
cover 4-D, 5-D and higher dimensions, large offsets, nearly degenerate hyperplanes and partial caps."""
from __future__ import annotations

import json
from collections import defaultdict

import numpy as np
from mpmath import mp

from reference.datasets.dataset_file import DATASETS_DIR, read_manifest
from reference.datasets.ndim import NDIM_PAIRS, NdDesign, construct
from reference.fitting.fit import fit

ROWS = [r for r in read_manifest(DATASETS_DIR)["datasets"] if (r["feature"], r["criterion"]) in NDIM_PAIRS]


def _doc(row):
    return json.loads((DATASETS_DIR / row["file"]).read_text(encoding="ascii"))


def _flat(x):
    """A value as a flat list (a flat's directions are rows)."""
    if not isinstance(x, list):
        return [x]
    return [v for r in x for v in r] if x and isinstance(x[0], list) else list(x)


def test_every_n_d_pair_has_twelve_open_datasets_over_levels_and_dimensions():
    seen = defaultdict(lambda: defaultdict(set))
    for r in ROWS:
        doc = _doc(r)
        assert len(doc["points"][0]) == doc["dimension"] == doc["design"]["dim"]
        seen[(r["feature"], r["criterion"])][r["difficulty"]].add(doc["dimension"])
    assert set(seen) == set(NDIM_PAIRS)
    for pair, levels in seen.items():
        assert set(levels) == {"lower", "average", "higher"}, pair
        dims = set().union(*levels.values())
        assert {4, 5} <= dims and max(dims) >= 6, pair
        assert sum(1 for r in ROWS if (r["feature"], r["criterion"]) == pair) >= 12


def test_the_hard_levels_hold_offsets_thin_slabs_and_partial_caps():
    for pair in NDIM_PAIRS:
        designs = [NdDesign.from_dict(_doc(r)["design"]) for r in ROWS
                   if (r["feature"], r["criterion"]) == pair and r["difficulty"] == "higher"]
        assert max(d.position for d in designs) >= 5000, pair
        if pair[0] == "hypersphere":
            assert min(d.cap_deg for d in designs) <= 30, pair
        else:
            assert min(d.thinness for d in designs) <= 0.01, pair


def test_every_n_d_reference_is_the_certified_fit_of_its_points():
    for row in ROWS:
        doc = _doc(row)
        again = fit(doc["feature"], doc["points"], criterion=doc["criterion"],
                    dimension=doc["reference"].get("flat_dimension"))
        ref = doc["reference"]
        assert ref["status"] == "certified" and ref["certified_digits"] >= 28, row["id"]
        assert again.parameters == ref["parameters"] and again.bounds == ref["bounds"], row["id"]


def test_the_truth_is_the_rounding_s_size_from_the_reference():
    for row in ROWS:
        doc = _doc(row)
        half = mp.mpf(5) * mp.mpf(10) ** -(doc["design"]["decimals"] + 1)
        ref, true = doc["reference"]["parameters"], doc["design"]["true_parameters"]
        for k, v in ref.items():
            tv = _flat(true[k])
            if k == "normal" and sum(mp.mpf(a) * mp.mpf(t) for a, t in zip(v, tv)) < 0:
                tv = [-mp.mpf(t) for t in tv]
            for a, t in zip(_flat(v), tv):
                # conditioning amplifies the rounding (thin slabs, 15° caps 10⁵ mm out); far more would be another
                # minimiser
                assert abs(mp.mpf(a) - mp.mpf(t)) <= 1e7 * half * max(1, abs(mp.mpf(t))), (row["id"], k)


def test_the_null_space_construction_is_a_stationary_point_of_its_unrounded_points():
    """For the orthogonal hypersphere: Σ e_i = 0 and Σ e_i u_i = 0 at the design's (C, r), to the construction's
    digits — the gradient of Σ(‖x_i − C‖ − r)² vanishes there, and the fit of those points finds it."""
    rows = [r for r in ROWS if r["feature"] == "hypersphere" and r["criterion"] == "orthogonal"][:3]
    for row in rows:
        d = NdDesign.from_dict(_doc(row)["design"])
        with mp.workdps(60):
            pts, truth = construct(d, 60)
            C, rad = truth["center"], truth["radius"]
            g = [mp.zero] * (d.dim + 1)
            for x in pts:
                dist = mp.sqrt(sum((a - c) ** 2 for a, c in zip(x, C)))
                e = dist - rad
                for j in range(d.dim):
                    g[j] += e * (x[j] - C[j]) / dist
                g[d.dim] += e
            assert max(abs(v) for v in g) <= mp.mpf(10) ** -50 * rad * len(pts)
        strings = [[mp.nstr(v, 45, min_fixed=-mp.inf, max_fixed=mp.inf) for v in p] for p in pts]
        r = fit("hypersphere", strings)
        assert r.status == "certified"
        with mp.workdps(60):
            for a, t in zip(r.parameters["center"] + [r.parameters["radius"]], list(C) + [rad]):
                assert abs(mp.mpf(a) - t) <= mp.mpf(10) ** -30 * max(1, abs(t)), row["id"]


def test_a_sample_regenerates_byte_identical():
    from reference.datasets.suites import build_entry, suite_entries

    wanted = {min((r for r in ROWS if (r["feature"], r["criterion"]) == p), key=lambda r: r["n_points"])["id"]
              for p in NDIM_PAIRS}
    for e in suite_entries("open"):
        if e.id in wanted:
            assert build_entry(e) == (DATASETS_DIR / e.file).read_text(encoding="ascii"), e.id
