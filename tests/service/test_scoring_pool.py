"""Comparisons in scoring worker processes: the same report as in the server's process, byte for byte."""
from __future__ import annotations

import json
from decimal import Decimal
from pathlib import Path

import pytest

from reference.errors import InputError
from reference.numerics.numbers import JSONNumber
from service import crud
from service.services import scoring
from service.services.scoring_pool import ScoringPool

from .factories import dataset_document, directional_document, exact_parameters

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def pool():
    p = ScoringPool(2, cache_size=2)
    yield p
    p.close()


def _last_digit(params: dict) -> dict:
    """Every number of the reference moved by one unit in its last written digit, as decimal strings."""
    def move(x):
        if isinstance(x, list):
            return [move(v) for v in x]
        d = Decimal(str(x))
        return str(d + Decimal(1).scaleb(d.as_tuple().exponent))
    return {k: move(v) for k, v in params.items()}


def _float64(params: dict) -> dict:
    """The reference rounded to binary64, sent as JSON numbers (read as the service reads them)."""
    def num(x):
        return [num(v) for v in x] if isinstance(x, list) else JSONNumber(repr(float(x)))
    return {k: num(v) if not isinstance(v, str) or v[:1].isdigit() or v[:1] == "-" else v for k, v in params.items()}


def _cases():
    cylinder = json.loads((ROOT / "datasets/open/cylinder-higher-001.json").read_text())
    for doc in (dataset_document(), dataset_document("circle2d", "circle2d-test-001", 16, "lower"), cylinder,
                directional_document()):
        ref = exact_parameters(doc)
        yield doc, ref, {}
        yield doc, _last_digit(ref), {"mpe": {"length": "0.01"}}
        yield doc, _float64(ref), {}


def _text(report: dict) -> str:
    doc = {"id": "ev_x", **report, "created_at": "t", "points_sha256": "h", "software": None, "test_run_id": None,
           "submission": None}
    return crud.evaluation_text(doc)


def test_the_workers_report_is_the_in_process_one_byte_for_byte(pool):
    for doc, params, extra in _cases():
        here = scoring.score(dataset=doc, parameters=params, **extra)
        there = pool.score(dataset=doc, parameters=params, **extra)
        assert _text(there) == _text(here), (doc["id"], params)


def test_a_worker_keeps_its_datasets_and_a_refusal_comes_back_as_the_same_error(pool):
    doc = dataset_document()
    pool.score(dataset=doc, parameters=exact_parameters(doc))
    held = [w for w in pool._idle if w.held]
    assert held and any(k[0] == doc["id"] for w in held for k in w.held)
    bad = dict(exact_parameters(doc), radius="not a number")
    with pytest.raises(InputError) as here:
        scoring.score(dataset=doc, parameters=bad)
    with pytest.raises(InputError) as there:
        pool.score(dataset=doc, parameters=bad)
    assert type(there.value) is type(here.value) and str(there.value) == str(here.value)
    assert getattr(there.value, "kind", None) == getattr(here.value, "kind", None)


def test_a_dead_worker_is_replaced(pool):
    doc = dataset_document()
    pool.score(dataset=doc, parameters=exact_parameters(doc))
    for w in list(pool._idle):
        w.proc.kill()
        w.proc.join(5)
    assert pool.score(dataset=doc, parameters=exact_parameters(doc)) == scoring.score(dataset=doc,
                                                                                      parameters=exact_parameters(doc))
