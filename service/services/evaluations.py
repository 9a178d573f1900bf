"""Scoring and storing submissions: all of a request or none of it."""
from __future__ import annotations

import base64
import json
import pickle
from dataclasses import dataclass

from sqlalchemy.orm import Session

from reference.errors import FitrefError

from .. import crud
from ..errors import LimitExceeded, ReferenceWithheld, ServiceError
from ..schemas import EvaluationCreate
from .datasets import dataset_info
from .fitting import interpret
from . import scoring
from .scoring import evaluation_document, wrap_report

__all__ = ["create", "prefixed", "Large", "scoring_size", "scoring_job", "score_job",
           "job_reports", "store"]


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


def _plan(*, session: Session, item: EvaluationCreate, test_run_id=None, allow_blind=False) -> dict:
    """What scoring one submission needs: its dataset's document and the comparison's arguments (nothing scored)."""
    info = dataset_info(session=session, dataset_id=item.dataset_id)
    if not info.revealed and not allow_blind:
        raise ReferenceWithheld(
            f"blind dataset {info.id!r} is scored only through its test run (POST /v1/test-runs/{info.test_run_id}/results)"
        )
    return {"dataset": info.document,
            "arguments": dict(parameters=item.parameters, convention=item.convention, numbers=item.numbers,
                              mpe=item.mpe.model_dump(exclude_none=True) if item.mpe else None),
            "software": item.software.model_dump() if item.software else None, "test_run_id": test_run_id}


def score_one(*, session: Session, item: EvaluationCreate, test_run_id=None, allow_blind=False, pool=None) -> dict:
    """The evaluation document of one submission (nothing stored); ``session`` may be a Core connection.

    ``pool``: the :class:`~service.services.scoring_pool.ScoringPool` that computes the comparison (None: here).
    """
    plan = _plan(session=session, item=item, test_run_id=test_run_id, allow_blind=allow_blind)
    return evaluation_document(dataset=plan["dataset"], **plan["arguments"], software=plan["software"],
                               test_run_id=test_run_id, pool=pool)


def _each(items, batch: bool, work) -> list:
    """``work(item)`` for each item; in a batch a refusal's sentence names the item."""
    out = []
    for i, item in enumerate(items, 1):
        try:
            out.append(work(item))
        except (FitrefError, ServiceError) as exc:
            if not batch:
                raise
            raise prefixed(exc, f"item {i} of the batch: ") from exc
    return out


@dataclass(frozen=True)
class Large:
    """A request past the queue size, read and checked but not scored: each result's dataset and arguments."""

    plans: list


def scoring_size(plans: list[dict]) -> int:
    """The size that decides whether a request is scored as a queue job: data points × results, summed."""
    return sum(len(p["dataset"]["points"]) for p in plans)


def job_reports(answer: dict, timeout_s: float) -> list[dict]:
    """The reports of a scoring job's answer, or the error it stands for (LimitExceeded past its time limit)."""
    if answer.get("status") == "timeout":
        raise LimitExceeded(f"the scoring did not finish within the {timeout_s:g} s limit; send fewer results in "
                            f"one request")
    return interpret(answer)


def scoring_job(plans: list[dict], batch: bool) -> dict:
    """The job (a fit worker request, task ``score``) that scores ``plans``: each dataset's document once.

    The arguments keep their exact types (a JSON number stays a ``JSONNumber``, a string a string), so they travel
    pickled: the worker's answer is the report the server's own scoring would give.
    """
    datasets, items = {}, []
    for p in plans:
        key = (p["dataset"]["id"], p["dataset"]["points_sha256"])
        datasets.setdefault(key, p["dataset"])
        items.append((key, p["arguments"]))
    payload = base64.b64encode(pickle.dumps((datasets, items, batch), protocol=pickle.HIGHEST_PROTOCOL)).decode()
    return {"task": "score", "payload": payload}


def score_job(request: dict) -> list[dict]:
    """A scoring job's reports, in its items' order (run by a fit worker: ``service.services.fit_worker``)."""
    datasets, items, batch = pickle.loads(base64.b64decode(request["payload"]))
    return _each(items, batch, lambda it: scoring.score(dataset=datasets[it[0]], **it[1]))


def store(*, engine, plans: list[dict], reports: list[dict], participant_id: int | None,
          batch: bool) -> tuple[list[str], str]:
    """Wrap the reports as evaluations and store them in one committed transaction: (ids, the response's text)."""
    with engine.connect() as conn:
        return _store(conn, plans, reports, participant_id, batch)


def _store(conn, plans, reports, participant_id, batch):
    docs = [wrap_report(r, dataset=p["dataset"], software=p["software"], test_run_id=p["test_run_id"],
                        **p["arguments"]) for p, r in zip(plans, reports)]
    texts = [crud.evaluation_text(d) for d in docs]
    with conn.begin():
        crud.insert_evaluations(session=conn, documents=docs, texts=texts, participant_id=participant_id)
    return [d["id"] for d in docs], ("[" + ",".join(texts) + "]") if batch else texts[0]


def create(*, engine, items: list[EvaluationCreate], participant_id: int | None, batch: bool,
           pool=None, queue_above: int | None = None) -> tuple[list[str], str] | Large:
    """POST /v1/evaluations in one call: the caller, the scores, one committed transaction.

    Returns the ids and the JSON text of the response: each document's text
    exactly as stored, or for a batch the list of them.  Works on one Core
    connection (no ORM session: its bookkeeping cost more than the queries).
    Blocking: run it in a worker thread.

    With ``queue_above``, a request whose :func:`scoring_size` is larger is
    neither scored nor stored: a :class:`Large` comes back, whose plans the
    caller scores as a queue job (:func:`scoring_job`) and stores with :func:`store`.
    """
    with engine.connect() as conn:
        plans = _each(items, batch, lambda item: _plan(session=conn, item=item))
        conn.rollback()  # end the read transaction before scoring and writing
        if queue_above is not None and scoring_size(plans) > queue_above:
            return Large(plans)

        def one(p):
            arguments = p["arguments"]
            return pool.score(dataset=p["dataset"], **arguments) if pool is not None else \
                scoring.score(dataset=p["dataset"], **arguments)

        reports = _each(plans, batch, one)
        return _store(conn, plans, reports, participant_id, batch)


def stored_document(*, session: Session, evaluation_id: str) -> str:
    """The stored JSON text of an evaluation, exactly as acknowledged."""
    return crud.get_evaluation(session=session, evaluation_id=evaluation_id).document


def as_dict(text: str) -> dict:
    return json.loads(text)
