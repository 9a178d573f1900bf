"""The hash chain over every stored evaluation and certificate, and its audit (``fitref audit``).

Each ledger entry names a record (``kind``, ``record_id``), the SHA-256 of the record's stored text (UTF-8), and
the previous entry's hash; its own hash is

.. math:: h_i = \\mathrm{SHA256}(h_{i-1} \\,\\|\\, \\text{"\\n"} \\,\\|\\, kind \\,\\|\\, \\text{"\\n"} \\,\\|\\,
          record\\_id \\,\\|\\, \\text{"\\n"} \\,\\|\\, \\mathrm{SHA256}(record))

with :math:`h_0` 64 zeros.  A certificate also carries the chain's head when it was issued, under its signature,
so that rewriting the chain before a certificate contradicts a signed document its holder keeps.  Appending holds
one lock per database (PostgreSQL: an advisory transaction lock; SQLite: the write lock its first INSERT takes), so
concurrent writers form one chain.  On PostgreSQL an evaluation is chained by a trigger of its INSERT (migration
0005), with the same hashes: the lock is then held for that statement and the commit only.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from datetime import datetime, timezone

from sqlalchemy import select, text

from .models import Evaluation, LedgerEntry, SigningKeyRecord, TestRun

__all__ = ["GENESIS", "LOCK_KEY", "record_hash", "entry_hash", "lock", "head", "append", "chains_evaluations_itself",
           "AuditResult", "audit"]

GENESIS = "0" * 64
LOCK_KEY = 0x66697472_6566  # "fitref": the advisory lock of the chain (PostgreSQL)


def record_hash(text_: str) -> str:
    """SHA-256 of a record's stored text, UTF-8."""
    return hashlib.sha256(text_.encode("utf-8")).hexdigest()


def entry_hash(prev: str, kind: str, record_id: str, record_sha256: str) -> str:
    """The hash of a ledger entry, which the next entry carries."""
    return hashlib.sha256(f"{prev}\n{kind}\n{record_id}\n{record_sha256}".encode("utf-8")).hexdigest()


def lock(connection) -> None:
    """Take the chain's lock for the rest of the transaction (PostgreSQL; SQLite serialises writers itself).

    On SQLite the caller must have written before it reads the head, so that it holds the write lock.
    """
    if connection.dialect.name == "postgresql":
        connection.execute(text("SELECT pg_advisory_xact_lock(:k)"), {"k": LOCK_KEY})


def chains_evaluations_itself(connection) -> bool:
    """Whether the database chains each inserted evaluation by itself (PostgreSQL, migration 0005)."""
    return connection.dialect.name == "postgresql"


def head(connection) -> str:
    """The hash of the newest entry (GENESIS for an empty ledger)."""
    h = connection.execute(select(LedgerEntry.entry_sha256).order_by(LedgerEntry.seq.desc()).limit(1)).scalar()
    return h or GENESIS


def append(connection, records: list[tuple[str, str, str]]) -> str:
    """Chain ``(kind, record_id, stored text)`` records after the head, in order; returns the new head."""
    prev = head(connection)
    rows = []
    now = datetime.now(timezone.utc)
    for kind, rid, stored in records:
        rsha = record_hash(stored)
        h = entry_hash(prev, kind, rid, rsha)
        rows.append({"kind": kind, "record_id": rid, "record_sha256": rsha, "prev_sha256": prev, "entry_sha256": h,
                     "created_at": now})
        prev = h
    if rows:
        connection.execute(LedgerEntry.__table__.insert(), rows)
    return prev


@dataclass(frozen=True)
class AuditResult:
    records: int
    head: str
    problem: str | None     # one sentence naming the first break, or None

    @property
    def ok(self) -> bool:
        return self.problem is None


def _stored(connection, kind: str, rid: str) -> str | None:
    if kind == "evaluation":
        return connection.execute(select(Evaluation.document).where(Evaluation.id == rid)).scalar()
    column = TestRun.certificate if kind == "certificate" else TestRun.report
    return connection.execute(select(column).where(TestRun.id == rid)).scalar()


def audit(connection) -> AuditResult:
    """Walk the chain from its start: links, entry hashes, the records' texts, the certificates' signatures."""
    from .signing import verify_document

    keys = dict(connection.execute(select(SigningKeyRecord.key_id, SigningKeyRecord.public_key)).all())
    prev, n = GENESIS, 0
    chained: dict[str, set] = {"evaluation": set(), "run": set()}
    rows = connection.execute(select(LedgerEntry.seq, LedgerEntry.kind, LedgerEntry.record_id, LedgerEntry.record_sha256,
                                     LedgerEntry.prev_sha256, LedgerEntry.entry_sha256).order_by(LedgerEntry.seq))
    for seq, kind, rid, rsha, p, esha in rows:
        where = f"ledger entry {seq} ({kind} {rid})"
        if p != prev:
            return AuditResult(n, prev, f"{where} does not follow the entry before it: it names {p[:16]}…, "
                                        f"the chain is at {prev[:16]}…")
        if entry_hash(p, kind, rid, rsha) != esha:
            return AuditResult(n, prev, f"{where} does not match its own hash: the entry was altered")
        stored = _stored(connection, kind, rid)
        if stored is None:
            return AuditResult(n, prev, f"{where} names a record that is not in the database")
        if record_hash(stored) != rsha:
            return AuditResult(n, prev, f"{where}: the stored record was changed after it was chained")
        if kind == "certificate":
            doc = json.loads(stored)
            if doc.get("certificate", {}).get("chain", {}).get("previous_sha256") != p:
                return AuditResult(n, prev, f"{where}: the certificate names another chain head than its entry's")
            key = keys.get(doc.get("signature", {}).get("key_id"))
            if key is None or not verify_document(doc, key):
                return AuditResult(n, prev, f"{where}: the certificate's signature does not hold")
            report = connection.execute(select(TestRun.report).where(TestRun.id == rid)).scalar()
            if report is None or json.loads(report) != doc["certificate"]["report"]:
                return AuditResult(n, prev, f"{where}: the run's stored report differs from its certificate's")
        chained["evaluation" if kind == "evaluation" else "run"].add(rid)
        prev, n = esha, n + 1
    for rid in connection.execute(select(Evaluation.id).order_by(Evaluation.created_at, Evaluation.id)).scalars():
        if rid not in chained["evaluation"]:
            return AuditResult(n, prev, f"evaluation {rid} is not in the chain")
    for rid in connection.execute(select(TestRun.id).where(TestRun.status == "completed").order_by(TestRun.id)).scalars():
        if rid not in chained["run"]:
            return AuditResult(n, prev, f"completed test run {rid} is not in the chain")
    return AuditResult(n, prev, None)
