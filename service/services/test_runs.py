"""Test runs in the TraCIM manner: blind datasets from a secret seed, one submission, a report.

The seed of each blind dataset is HMAC-SHA256(secret key, run id / feature /
index): nothing secret is stored beside the data, yet the service can
regenerate any run's datasets to show they were made as stated.
"""
from __future__ import annotations

import hashlib
import hmac
import json
from datetime import datetime, timezone

from sqlalchemy import update
from sqlalchemy.orm import Session

from reference.compare.uncertainty import overall
from reference.errors import FitrefError, UnknownFeatureError
from reference.generate import GENERATED_PAIRS
from reference.geometry import CRITERIA, FEATURES

from .. import crud
from ..db import dataset_row
from ..errors import AlreadySubmitted, LimitExceeded, NotYourTestRun, SubmissionRejected
from ..models import Participant, TestRun
from ..schemas import EvaluationCreate, TestRunCreate, TestRunResultsCreate
from .fitting import FitPool, run_blind
from .evaluations import prefixed, score_one

__all__ = ["seed_for", "order_run", "run_view", "submit_results", "owned_run", "report_of", "canonical_sha256"]


def seed_for(secret: str, run_id: str, feature: str, index: int) -> int:
    """The generator seed of one blind dataset (64 bits of an HMAC)."""
    mac = hmac.new(secret.encode(), f"{run_id}/{feature}/{index}".encode(), hashlib.sha256).digest()
    return int.from_bytes(mac[:8], "big")


def canonical_sha256(doc: dict) -> str:
    """SHA-256 of a document's canonical JSON (sorted keys, no spaces)."""
    return hashlib.sha256(json.dumps(doc, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def order_run(*, session: Session, participant: Participant, order: TestRunCreate, secret: str, max_datasets: int,
              max_points: int, pool: FitPool, timeout_s: float) -> TestRun:
    """Generate the blind datasets (in the fit workers, one at a time) and store the run with them, in one transaction."""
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
    docs = []
    for f in features:
        for j in range(1, order.datasets_per_feature + 1):
            docs.append(run_blind(
                pool=pool, timeout_s=timeout_s, feature=f, criterion=criteria[f], difficulty=order.difficulty,
                seed=seed_for(secret, run_id, f, j), dataset_id=f"{run_id}-{f}-{j:02d}", max_points=max_points,
                data=order.data,
            ))
    session.rollback()
    with session.begin():
        run = TestRun(
            id=run_id, participant_id=participant.id, status="open",
            order=json.dumps({"features": features, "criteria": criteria,
                              "datasets_per_feature": order.datasets_per_feature,
                              "difficulty": order.difficulty, "data": order.data,
                              "mpe": order.mpe.model_dump(mode="json", exclude_none=True) if order.mpe else None}),
        )
        session.add(run)
        session.flush()
        for d in docs:
            session.add(dataset_row(d, blind=True, test_run_id=run_id))
    return run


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
        if (f, c) not in GENERATED_PAIRS:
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
        datasets.append({"id": r.id, "feature": r.feature, "criterion": r.criterion, "coordinates": r.coordinates,
                         "units": r.units,
                         "n_points": r.n_points, "points_sha256": r.points_sha256, "points": doc["points"]})
    return {"id": run.id, "status": run.status, "created_at": run.created_at.isoformat(),
            "completed_at": run.completed_at.isoformat() if run.completed_at else None,
            "difficulty": order["difficulty"], "mpe": order.get("mpe"), "datasets": datasets}


def submit_results(*, session: Session, run: TestRun, participant: Participant, body: TestRunResultsCreate) -> dict:
    """Score every result, then complete the run and store its evaluations atomically (once: 409 after)."""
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
            docs.append(score_one(session=session, item=item, test_run_id=run.id, allow_blind=True))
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
    session.rollback()
    with session.begin():
        res = session.execute(
            update(TestRun).where(TestRun.id == run_id, TestRun.status == "open").values(
                status="completed", completed_at=completed, software=json.dumps(software),
                report=json.dumps(report, separators=(",", ":")))
        )
        if res.rowcount != 1:
            raise AlreadySubmitted(f"the results of test run {run_id!r} were already submitted; a run takes them once")
        crud.insert_evaluations(session=session, documents=docs, participant_id=participant.id, test_run_id=run_id)
    return report


def report_of(run: TestRun) -> dict | None:
    """The stored run report, or None while the run is open."""
    return json.loads(run.report) if run.report else None
