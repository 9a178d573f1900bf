"""Scoring and storing submissions: all of a request or none of it."""
from __future__ import annotations

import json

from sqlalchemy.orm import Session

from reference.errors import FitrefError

from .. import crud
from ..errors import ReferenceWithheld, ServiceError
from ..schemas import EvaluationCreate
from .datasets import dataset_info
from .scoring import evaluation_document

__all__ = ["create", "prefixed"]


def prefixed(exc: Exception, prefix: str) -> Exception:
    """The same error with its sentence prefixed (which item of a batch failed)."""
    msg = getattr(exc, "message", None) or str(exc)
    if isinstance(exc, ServiceError):
        new = type(exc)(f"{prefix}{msg}", exc.status_code)
    else:
        new = type(exc)(f"{prefix}{msg}")
        if hasattr(exc, "kind"):
            new.kind = exc.kind
    return new


def score_one(*, session: Session, item: EvaluationCreate, test_run_id=None, allow_blind=False, pool=None) -> dict:
    """The evaluation document of one submission (nothing stored); ``session`` may be a Core connection.

    ``pool``: the :class:`~service.services.scoring_pool.ScoringPool` that computes the comparison (None: here).
    """
    info = dataset_info(session=session, dataset_id=item.dataset_id)
    if not info.revealed and not allow_blind:
        raise ReferenceWithheld(
            f"blind dataset {info.id!r} is scored only through its test run (POST /v1/test-runs/{info.test_run_id}/results)"
        )
    return evaluation_document(
        dataset=info.document, parameters=item.parameters, convention=item.convention, numbers=item.numbers,
        mpe=item.mpe.model_dump(exclude_none=True) if item.mpe else None,
        software=item.software.model_dump() if item.software else None, test_run_id=test_run_id, pool=pool,
    )


def _score_all(*, session: Session, items: list[EvaluationCreate], batch: bool, pool=None) -> list[dict]:
    docs = []
    for i, item in enumerate(items, 1):
        try:
            docs.append(score_one(session=session, item=item, pool=pool))
        except (FitrefError, ServiceError) as exc:
            if not batch:
                raise
            raise prefixed(exc, f"item {i} of the batch: ") from exc
    session.rollback()  # end the read transaction before writing
    return docs


def create(*, engine, items: list[EvaluationCreate], participant_id: int | None, batch: bool,
           pool=None) -> tuple[list[str], str]:
    """POST /v1/evaluations in one call: the caller, the scores, one committed transaction.

    Returns the ids and the JSON text of the response: each document's text
    exactly as stored, or for a batch the list of them.  Works on one Core
    connection (no ORM session: its bookkeeping cost more than the queries).
    Blocking: run it in a worker thread.
    """
    with engine.connect() as conn:
        docs = _score_all(session=conn, items=items, batch=batch, pool=pool)
        texts = [crud.evaluation_text(d) for d in docs]
        with conn.begin():
            crud.insert_evaluations(session=conn, documents=docs, texts=texts, participant_id=participant_id)
    return [d["id"] for d in docs], ("[" + ",".join(texts) + "]") if batch else texts[0]


def stored_document(*, session: Session, evaluation_id: str) -> str:
    """The stored JSON text of an evaluation, exactly as acknowledged."""
    return crud.get_evaluation(session=session, evaluation_id=evaluation_id).document


def as_dict(text: str) -> dict:
    return json.loads(text)
