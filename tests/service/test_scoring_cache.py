"""The prepared-points cache behind scoring: read once per dataset, the same report as without it."""
from __future__ import annotations

from reference import compare as C
from service.services import scoring
from service.services.scoring import PreparedCache

from .factories import dataset_document, exact_parameters


def test_a_dataset_is_prepared_once_and_scores_as_without_the_cache(monkeypatch):
    doc = dataset_document()
    calls = []
    real = C.prepare
    monkeypatch.setattr(scoring.C, "prepare", lambda *a, **k: calls.append(a) or real(*a, **k))
    cache = PreparedCache(size=2)
    monkeypatch.setattr(scoring, "PREPARED", cache)
    moved = dict(exact_parameters(doc), radius=str(float(doc["reference"]["parameters"]["radius"]) + 1e-4))
    first = scoring.score(dataset=doc, parameters=moved)
    second = scoring.score(dataset=doc, parameters=moved)
    assert len(calls) == 1
    plain = C.compare_dataset(doc, {"feature": "sphere", "parameters": moved}).to_dict(doc["id"])
    assert first == second == plain


def test_the_cache_keeps_only_its_size_and_skips_documents_without_a_hash():
    cache = PreparedCache(size=1)
    a = dataset_document()
    b = dataset_document(dataset_id="sphere-test-002", n=30)
    pa = cache.get(a)
    assert cache.get(a) is pa
    cache.get(b)
    assert cache.get(a) is not pa        # evicted by b, prepared again
    assert cache.get({k: v for k, v in a.items() if k != "points_sha256"}) is None
