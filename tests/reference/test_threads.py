"""Computations from several threads at once (the service scores in worker threads): the same results as one by one.

mpmath's and python-flint's working precisions are process-wide; the library's
entry points take turns (reference.numerics.arith.exclusive_precision).  Threads are
made to switch every 10 µs so that, without the lock, one computation's
restoring of the precision lands inside another's.
"""
from __future__ import annotations

import json
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from reference.compare import compare_dataset, prepare
from reference.datasets.dataset_file import read_document
from reference.fitting.fit import fit

DATASETS = Path(__file__).resolve().parents[2] / "datasets"


@pytest.fixture
def fast_switching():
    saved = sys.getswitchinterval()
    sys.setswitchinterval(1e-5)
    yield
    sys.setswitchinterval(saved)


def _submissions(doc, n, seed):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        p = {}
        for k, v in doc["reference"]["parameters"].items():
            x = np.array([float(s) for s in (v if isinstance(v, list) else [v])])
            x = x + rng.integers(-8, 9, len(x)) * np.spacing(x)
            p[k] = [float(t) for t in x] if isinstance(v, list) else float(x[0])
        out.append({"feature": doc["feature"], "parameters": p})
    return out


def test_comparisons_and_a_fit_in_threads_give_the_results_of_one_thread(fast_switching):
    doc = read_document(DATASETS / "scale" / "plane-scale-001.json")
    P = prepare(doc["feature"], doc["points"])
    subs = _submissions(doc, 80, 1)
    small = read_document(DATASETS / "open" / "sphere-average-001.json")

    def score(s):
        return json.dumps(compare_dataset(doc, s, points=P).to_dict())

    def fitted():
        return json.dumps(fit("sphere", small["points"]).to_dict(), sort_keys=True)

    alone = [score(s) for s in subs]
    fit_alone = fitted()
    with ThreadPoolExecutor(3) as ex:
        background = [ex.submit(fitted) for _ in range(3)]
        together = list(ex.map(score, subs))
        fits = [f.result() for f in background]
    assert together == alone
    assert fits == [fit_alone] * 3
