"""Plain functions over the database; routes stay thin and call these.

Every function is keyword-only.  Writes happen inside the caller's
transaction (``with session.begin():``), so a request stores all or nothing.
"""
from __future__ import annotations

import hashlib
import json
import secrets

from sqlalchemy import bindparam, func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from .errors import DatasetNotFound, EvaluationNotFound, InvalidAPIKey, SubmissionRejected, TestRunNotFound
from .models import Dataset, Evaluation, Participant, TestRun
from .security import name_problem

__all__ = [
    "hash_key", "new_api_key", "create_participant", "participant_by_key", "participant_id_by_key", "list_participants",
    "get_dataset", "list_datasets", "get_evaluation", "evaluation_text", "insert_evaluations",
    "list_participant_evaluations",
    "get_test_run", "new_id",
]

KEY_PREFIX = "fr_"


def hash_key(key: str) -> str:
    """SHA-256 of an API key (keys are 256-bit random, so no slow hash is needed)."""
    return hashlib.sha256(key.encode("utf-8")).hexdigest()


def new_api_key() -> str:
    """A fresh random API key."""
    return KEY_PREFIX + secrets.token_urlsafe(32)


def new_id(prefix: str) -> str:
    """A random public identifier such as ``ev_3f9c…``."""
    return f"{prefix}_{secrets.token_hex(10)}"


def create_participant(*, session: Session, name: str) -> tuple[Participant, str]:
    """Store a participant and return it with its API key (the only time the key exists in clear)."""
    name = name.strip()
    if not name:
        raise SubmissionRejected("a participant needs a non-empty name")
    if len(name) > 200:
        raise SubmissionRejected(f"a participant's name has at most 200 characters, got {len(name)}")
    problem = name_problem("a participant's name", name)
    if problem:
        raise SubmissionRejected(problem)
    key = new_api_key()
    p = Participant(name=name, key_hash=hash_key(key))
    session.add(p)
    try:
        session.flush()
    except IntegrityError:
        raise SubmissionRejected(f"a participant named {name!r} already exists") from None
    return p, key


def participant_by_key(*, session: Session, key: str) -> Participant:
    """The participant holding this API key."""
    p = session.scalar(select(Participant).where(Participant.key_hash == hash_key(key)))
    if p is None:
        raise InvalidAPIKey(_UNKNOWN_KEY)
    return p


_UNKNOWN_KEY = "the API key is not known to this service"
_PARTICIPANT_ID = select(Participant.id).where(Participant.key_hash == bindparam("key_hash"))


def participant_id_by_key(*, connection, key: str) -> int:
    """The id of the participant holding this API key (a Core connection: no ORM object is built)."""
    pid = connection.execute(_PARTICIPANT_ID, {"key_hash": hash_key(key)}).scalar()
    if pid is None:
        raise InvalidAPIKey(_UNKNOWN_KEY)
    return pid


def list_participants(*, session: Session) -> list[Participant]:
    """Every participant, oldest first."""
    return list(session.scalars(select(Participant).order_by(Participant.id)))


def get_dataset(*, session: Session, dataset_id: str) -> Dataset:
    """A dataset row by id."""
    row = session.get(Dataset, dataset_id) if "\x00" not in dataset_id else None
    if row is None:
        raise DatasetNotFound(f"there is no dataset with id {dataset_id!r}")
    return row


def list_datasets(*, session: Session, feature=None, criterion=None, difficulty=None, suite=None, coordinates=None,
                  limit=100, offset=0):
    """Open datasets matching the filters, and how many match in all."""
    q = select(Dataset).where(Dataset.blind.is_(False))
    for col, val in ((Dataset.feature, feature), (Dataset.criterion, criterion),
                     (Dataset.difficulty, difficulty), (Dataset.suite, suite), (Dataset.coordinates, coordinates)):
        if val is not None:
            q = q.where(col == val)
    count = session.scalar(select(func.count()).select_from(q.subquery()))
    cols = [Dataset.id, Dataset.suite, Dataset.feature, Dataset.criterion, Dataset.coordinates, Dataset.difficulty, Dataset.units,
            Dataset.n_points, Dataset.points_sha256, Dataset.blind]
    rows = session.execute(q.with_only_columns(*cols).order_by(Dataset.id).limit(limit).offset(offset)).all()
    return rows, count


def get_evaluation(*, session: Session, evaluation_id: str) -> Evaluation:
    """An evaluation row by id."""
    row = session.get(Evaluation, evaluation_id) if "\x00" not in evaluation_id else None
    if row is None:
        raise EvaluationNotFound(f"there is no evaluation with id {evaluation_id!r}")
    return row


def evaluation_text(document: dict) -> str:
    """The stored (and served) JSON text of an evaluation document."""
    return json.dumps(document, separators=(",", ":"))


def insert_evaluations(*, session, documents: list[dict], texts: list[str] | None = None, participant_id=None,
                       test_run_id=None) -> None:
    """Append evaluations (their documents already carry id and created_at) in one INSERT (Core: no unit of work).

    ``texts`` are the documents' JSON texts when already made (default:
    :func:`evaluation_text`).  ``session`` is a Session or a Core connection,
    inside the caller's transaction.  Each evaluation is chained in the ledger
    (``service.ledger``) in the same transaction.
    """
    from datetime import datetime

    from . import ledger

    if texts is None:
        texts = [evaluation_text(d) for d in documents]
    conn = session.connection() if isinstance(session, Session) else session
    conn.execute(Evaluation.__table__.insert(), [
        {"id": d["id"], "dataset_id": d["dataset_id"], "participant_id": participant_id, "test_run_id": test_run_id,
         "verdict": d["verdict"], "created_at": datetime.fromisoformat(d["created_at"]), "document": t}
        for d, t in zip(documents, texts)
    ])
    if not ledger.chains_evaluations_itself(conn):
        # after the INSERT, which holds SQLite's write lock: the head read next is the newest
        ledger.append(conn, [("evaluation", d["id"], t) for d, t in zip(documents, texts)])


def list_participant_evaluations(*, session: Session, participant_id: int, limit: int, offset: int):
    """A participant's evaluations, newest first, and how many there are."""
    base = select(Evaluation).where(Evaluation.participant_id == participant_id)
    count = session.scalar(select(func.count()).select_from(base.subquery()))
    rows = list(session.scalars(base.order_by(Evaluation.created_at.desc(), Evaluation.id).limit(limit).offset(offset)))
    return rows, count


def get_test_run(*, session: Session, run_id: str) -> TestRun:
    """A test run by id."""
    row = session.get(TestRun, run_id) if "\x00" not in run_id else None
    if row is None:
        raise TestRunNotFound(f"there is no test run with id {run_id!r}")
    return row
