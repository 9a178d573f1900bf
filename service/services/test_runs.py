"""Test runs in the TraCIM manner: blind datasets from a secret seed, one submission, a report.

The seed of each blind dataset is HMAC-SHA256(secret key, run id / feature /
index): nothing secret is stored beside the data, yet the service can
regenerate any run's datasets to show they were made as stated.
"""
from __future__ import annotations

import hashlib
import hmac
import json
import math
from dataclasses import dataclass
from datetime import datetime, timedelta, timezone
from pathlib import Path

from sqlalchemy import bindparam, delete, func, select, text, update
from sqlalchemy.orm import Session

from reference.compare.uncertainty import overall
from reference.errors import FitrefError, UnknownFeatureError
from reference.datasets.contacts import CONSTRUCTIONS
from reference.datasets.generate import EXACT_PAIRS, GENERATED_PAIRS, QUADRIC_PAIRS
from reference.datasets.ndim import NDIM_PAIRS
from reference.geometry import CRITERIA, FEATURES

from .. import crud, ledger
from ..db import dataset_row, record_signing_key
from ..signing import canonical, sign_document, signing_key
from ..errors import (AlreadySubmitted, BlindDataRefused, LimitExceeded, NotYourTestRun, SubmissionRejected,
                      TooManyRequests)
from ..models import BlindFingerprint, Participant, TestRun
from ..schemas import EvaluationCreate, TestRunCreate, TestRunResultsCreate
from . import certificate, fingerprint
from .datasets import dataset_info
from .fitting import FitPool, run_blind
from .evaluations import prefixed, score_one

__all__ = ["seed_for", "order_run", "run_view", "submit_results", "issuer_url", "quota_of", "owned_run", "report_of", "canonical_sha256",
           "refuse_open_blind_points", "certificate_text", "Quota"]


def seed_for(secret: str, run_id: str, feature: str, index: int) -> int:
    """The generator seed of one blind dataset (64 bits of an HMAC)."""
    mac = hmac.new(secret.encode(), f"{run_id}/{feature}/{index}".encode(), hashlib.sha256).digest()
    return int.from_bytes(mac[:8], "big")


def canonical_sha256(doc: dict) -> str:
    """SHA-256 of a document's RFC 8785 canonical JSON (JCS: sorted keys, no spaces, UTF-8, ECMAScript numbers)."""
    return hashlib.sha256(canonical(doc)).hexdigest()


def order_run(*, session: Session, participant: Participant, order: TestRunCreate, secret: str, max_datasets: int,
              max_points: int, pool: FitPool, timeout_s: float, quota: Quota, cancelled=None) -> TestRun:
    """Reserve the run within the participant's quota, generate its blind datasets (in the fit workers, one at a
    time), then store them with it in one transaction.

    ``cancelled()`` true (the client hung up) stops the generation (FitCancelled): the job computing is
    stopped, no later one is queued, and the reserved slot is given back.
    """
    features = list(dict.fromkeys(order.features))
    for f in features:
        if f not in FEATURES:
            raise UnknownFeatureError(f"unknown feature {f!r}; known features: {', '.join(FEATURES)}")
    criteria = _criteria(features, order.criteria)
    if order.data == "scanned" and features != ["sphere"]:
        other = next(f for f in features if f != "sphere")
        raise SubmissionRejected(f"scanned data are simulated for sphere targets only, and the run asks for {other!r}")
    total = len(features) * order.datasets_per_feature
    if total > max_datasets:
        raise LimitExceeded(f"a test run holds at most {max_datasets} datasets, asked for {total}")
    run_id = crud.new_id("run")
    order_text = json.dumps({"features": features, "criteria": criteria,
                             "datasets_per_feature": order.datasets_per_feature,
                             "difficulty": order.difficulty, "data": order.data,
                             "mpe": order.mpe.model_dump(mode="json", exclude_none=True) if order.mpe else None})
    _reserve(session=session, participant_id=participant.id, run_id=run_id, order_text=order_text, quota=quota)
    try:
        docs = []
        for f in features:
            for j in range(1, order.datasets_per_feature + 1):
                docs.append(run_blind(
                    pool=pool, timeout_s=timeout_s, cancelled=cancelled, feature=f, criterion=criteria[f], difficulty=order.difficulty,
                    seed=seed_for(secret, run_id, f, j), dataset_id=f"{run_id}-{f}-{j:02d}", max_points=max_points,
                    data=order.data,
                ))
        prints = {d["id"]: sorted(fingerprint.signatures(d["points"], d.get("coordinates", "cartesian")))
                  for d in docs}
        session.rollback()
        with session.begin():
            for d in docs:
                session.add(dataset_row(d, blind=True, test_run_id=run_id))
            session.flush()
            session.add_all([BlindFingerprint(dataset_id=i, test_run_id=run_id, signature=sig)
                             for i, sigs in prints.items() for sig in sigs])
            session.execute(update(TestRun).where(TestRun.id == run_id).values(status="open"))
    except BaseException:
        session.rollback()
        with session.begin():     # give the reserved slot back
            session.execute(delete(TestRun).where(TestRun.id == run_id, TestRun.status == "generating"))
        raise
    return session.get(TestRun, run_id, populate_existing=True)


@dataclass(frozen=True)
class Quota:
    """Per participant: test runs open at once (ordered, results not yet in), and runs ordered per hour."""

    max_open: int
    per_hour: int


# a run whose generation was cut short by a crash stops holding its slot after this long
_GENERATING_HOLDS_S = 600


def _reserve(*, session: Session, participant_id: int, run_id: str, order_text: str, quota: Quota | None) -> None:
    """Store the run as 'generating' if the participant's quota allows it, else TooManyRequests (429).

    One transaction per participant at a time: PostgreSQL takes an advisory lock on the participant; SQLite's
    INSERT, first, takes the database's write lock.  So concurrent orders cannot all pass the count.
    """
    session.rollback()
    now = datetime.now(timezone.utc)
    with session.begin():
        conn = session.connection()
        if conn.dialect.name == "postgresql":
            conn.execute(text("SELECT pg_advisory_xact_lock(:a, :b)"), {"a": 0x6672, "b": participant_id})
        session.add(TestRun(id=run_id, participant_id=participant_id, status="generating", order=order_text,
                            created_at=now))
        session.flush()
        if quota is None:
            return
        mine = TestRun.participant_id == participant_id
        open_runs = session.scalar(select(func.count()).select_from(TestRun).where(
            mine, (TestRun.status == "open") | ((TestRun.status == "generating")
                                                & (TestRun.created_at > now - timedelta(seconds=_GENERATING_HOLDS_S)))))
        if open_runs > quota.max_open:
            raise TooManyRequests(
                f"a participant may have at most {quota.max_open} test runs open at once: submit the results of "
                f"one first", retry_after=60)
        since = now - timedelta(hours=1)
        times = session.scalars(select(TestRun.created_at).where(mine, TestRun.created_at > since)
                                .order_by(TestRun.created_at)).all()
        if len(times) > quota.per_hour:
            wait = times[len(times) - 1 - quota.per_hour] + timedelta(hours=1) - now
            raise TooManyRequests(
                f"a participant may order at most {quota.per_hour} test runs per hour: the next one can be "
                f"ordered in {max(1, math.ceil(wait.total_seconds()))} s", retry_after=math.ceil(wait.total_seconds()))


_SHARED = (
    select(BlindFingerprint.dataset_id, func.count(func.distinct(BlindFingerprint.signature)))
    .join(TestRun, TestRun.id == BlindFingerprint.test_run_id)
    .where(TestRun.status == "open", BlindFingerprint.signature.in_(bindparam("sigs", expanding=True)))
    .group_by(BlindFingerprint.dataset_id)
)
_SIZES = (
    select(BlindFingerprint.dataset_id, func.count(func.distinct(BlindFingerprint.signature)))
    .where(BlindFingerprint.dataset_id.in_(bindparam("ids", expanding=True)))
    .group_by(BlindFingerprint.dataset_id)
)


def refuse_open_blind_points(*, connection, points, coordinates: str) -> None:
    """BlindDataRefused when the points are a blind dataset of an open run, or within rounding of one.

    ``connection`` is a Core connection.  The sentence names no dataset and no number: it tells only that the
    points are in play.
    """
    sigs = fingerprint.signatures(points, coordinates)
    if not sigs:
        return
    shared = dict(connection.execute(_SHARED, {"sigs": sorted(sigs)}).all())
    if not shared:
        return
    sizes = dict(connection.execute(_SIZES, {"ids": sorted(shared)}).all())
    if any(fingerprint.same_data(n, len(sigs), sizes.get(i, n)) for i, n in shared.items()):
        raise BlindDataRefused(
            "these points are those of a blind dataset of a test run still open (or within rounding of them), "
            "and the service fits them only after that run's results are in"
        )


def _criteria(features: list[str], asked: dict[str, str]) -> dict[str, str]:
    """The criterion of each feature of a run: as asked, else the feature's default; checked."""
    for f in asked:
        if f not in features:
            raise SubmissionRejected(f"a criterion is given for {f!r}, which is not among the run's features")
    out = {}
    for f in features:
        c = asked.get(f, CRITERIA[f][0])
        if c not in CRITERIA[f]:
            raise UnknownFeatureError(
                f"the criterion {c!r} is not available for a {f}; available: {', '.join(CRITERIA[f])}"
            )
        if (f, c) not in GENERATED_PAIRS + EXACT_PAIRS + QUADRIC_PAIRS + NDIM_PAIRS and (f, c) not in CONSTRUCTIONS:
            raise UnknownFeatureError(f"blind {f} datasets for the {c} criterion cannot be generated yet")
        out[f] = c
    return out


def owned_run(*, session: Session, run_id: str, participant: Participant) -> TestRun:
    """The run, if it is the participant's."""
    run = crud.get_test_run(session=session, run_id=run_id)
    if run.participant_id != participant.id:
        raise NotYourTestRun(f"test run {run_id!r} belongs to another participant")
    return run


def run_view(*, session: Session, run: TestRun) -> dict:
    """The run as its participant sees it: the blind datasets' points, nothing of their answers."""
    from sqlalchemy import select

    from ..models import Dataset

    order = json.loads(run.order)
    rows = session.scalars(select(Dataset).where(Dataset.test_run_id == run.id).order_by(Dataset.id)).all()
    datasets = []
    for r in rows:
        doc = json.loads(r.document)
        view = {"id": r.id, "feature": r.feature, "criterion": r.criterion, "coordinates": r.coordinates,
                "units": r.units, "n_points": r.n_points, "points_sha256": r.points_sha256, "points": doc["points"]}
        if r.feature == "flat":         # issue 15: the flat's dimension k is part of the question
            view["flat_dimension"] = doc["design"]["k"]
        datasets.append(view)
    return {"id": run.id, "status": run.status, "created_at": run.created_at.isoformat(),
            "completed_at": run.completed_at.isoformat() if run.completed_at else None,
            "difficulty": order["difficulty"], "mpe": order.get("mpe"), "datasets": datasets}


def submit_results(*, session: Session, run: TestRun, participant: Participant, body: TestRunResultsCreate,
                   data_dir: Path, issuer_url: str, pool=None) -> dict:
    """Score every result, then complete the run, store its evaluations and its signed certificate atomically (once:
    409 after), all chained in the ledger."""
    from sqlalchemy import select

    from ..models import Dataset

    if run.status != "open":
        raise AlreadySubmitted(f"the results of test run {run.id!r} were already submitted; a run takes them once")
    order = json.loads(run.order)
    wanted = list(session.scalars(select(Dataset.id).where(Dataset.test_run_id == run.id).order_by(Dataset.id)))
    got = [r.dataset_id for r in body.results]
    for d in got:
        if d not in wanted:
            raise SubmissionRejected(f"dataset {d!r} is not part of test run {run.id!r}")
    dup = sorted({d for d in got if got.count(d) > 1})
    if dup:
        raise SubmissionRejected(f"dataset {dup[0]!r} has more than one result; give each dataset one")
    missing = [d for d in wanted if d not in got]
    if missing:
        raise SubmissionRejected(
            f"the results lack {len(missing)} of the run's {len(wanted)} datasets, e.g. {missing[0]!r}; submit all at once"
        )
    software = body.software.model_dump()
    docs = []
    for i, r in enumerate(body.results, 1):
        item = EvaluationCreate(dataset_id=r.dataset_id, parameters=r.parameters, convention=r.convention, numbers=r.numbers,
                                mpe=order.get("mpe"), software=body.software)
        try:
            docs.append(score_one(session=session, item=item, test_run_id=run.id, allow_blind=True, pool=pool))
        except FitrefError as exc:
            raise prefixed(exc, f"result {i} ({r.dataset_id}): ") from exc
    completed = datetime.now(timezone.utc)
    report = {
        "test_run_id": run.id,
        "participant": participant.name,
        "software": software,
        "created_at": run.created_at.isoformat(),
        "completed_at": completed.isoformat(),
        "difficulty": order["difficulty"],
        "data": order.get("data", "designed"),
        "mpe": order.get("mpe"),
        "verdict": overall([d["verdict"] for d in docs]) if order.get("mpe") else None,
        "evaluations": docs,
    }
    report["certificate_sha256"] = canonical_sha256(report)
    run_id = run.id
    references = {d["dataset_id"]: dataset_info(session=session, dataset_id=d["dataset_id"]).document["reference"]
                  for d in docs}
    session.rollback()
    with session.begin():
        conn = session.connection()
        # the evaluations first: on SQLite their INSERT takes the write lock, on PostgreSQL their chaining trigger the
        # chain's advisory lock, so the chain head and the serial read next are the newest
        # PostgreSQL: the chain's lock before the evaluations' INSERT (whose trigger takes it again), else two
        # submissions deadlock: each INSERT key-share-locks the run's row, which the UPDATE below (of the uniquely
        # indexed serial) must lock exclusively
        ledger.lock(conn)
        crud.insert_evaluations(session=session, documents=docs, participant_id=participant.id, test_run_id=run_id)
        serial = _next_serial(conn)
        key = signing_key(data_dir)
        record_signing_key(conn, key)
        content = certificate.content(report=report, references=references, serial=serial, issuer_url=issuer_url,
                                      previous_sha256=ledger.head(conn), key_id=key.key_id)
        cert_text = json.dumps(sign_document(content, key), separators=(",", ":"), ensure_ascii=False)
        res = session.execute(
            update(TestRun).where(TestRun.id == run_id, TestRun.status == "open").values(
                status="completed", completed_at=completed, software=json.dumps(software),
                report=json.dumps(report, separators=(",", ":")), serial=serial, certificate=cert_text)
        )
        if res.rowcount != 1:
            raise AlreadySubmitted(f"the results of test run {run_id!r} were already submitted; a run takes them once")
        ledger.append(conn, [("certificate", run_id, cert_text)])
    return report


def _next_serial(conn) -> str:
    """The next certificate serial number (read under the chain's lock; a unique index guards it)."""
    n = conn.execute(select(func.count()).select_from(TestRun).where(TestRun.serial.is_not(None))).scalar()
    return f"FR-{n + 1:06d}"


def certificate_text(run: TestRun) -> str | None:
    """The stored signed certificate (JSON), or None while the run is open."""
    return run.certificate


def report_of(run: TestRun) -> dict | None:
    """The stored run report, or None while the run is open."""
    return json.loads(run.report) if run.report else None


def issuer_url(settings, request) -> str:
    """The address certificates name for verification: the setting, else the one the request came to."""
    return (settings.public_url or str(request.base_url)).rstrip("/")


def quota_of(settings) -> Quota:
    """The per-participant limits of the settings."""
    return Quota(max_open=settings.run_max_open, per_hour=settings.runs_per_hour)
