"""Database tables (SQLAlchemy 2).  Pydantic schemas live apart, in :mod:`service.schemas`.

Documents (dataset files, reports) are stored as JSON text exactly as served,
so that what was acknowledged is what is returned, byte for byte.  The
``evaluations`` table is append-only: a trigger created by the migration
refuses every UPDATE, DELETE and replacing INSERT, as it does for completed test runs, blind datasets and the
ledger (migration 0004), and :mod:`service.crud` never issues one.
"""
from __future__ import annotations

from datetime import datetime, timezone

from sqlalchemy import Boolean, DateTime, ForeignKey, Index, Integer, String, Text
from sqlalchemy.types import TypeDecorator
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column

__all__ = ["Base", "Dataset", "Participant", "Evaluation", "TestRun", "BlindFingerprint", "LedgerEntry", "SigningKeyRecord", "utcnow"]


def utcnow() -> datetime:
    return datetime.now(timezone.utc)


class UTCDateTime(TypeDecorator):
    """A timestamp that comes back timezone-aware (UTC) from every backend, SQLite included."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value, dialect):
        if value is not None and value.tzinfo is None:
            raise ValueError("timestamps must be timezone-aware")
        return value.astimezone(timezone.utc) if value is not None else None

    def process_result_value(self, value, dialect):
        if value is None:
            return None
        return value.replace(tzinfo=timezone.utc) if value.tzinfo is None else value.astimezone(timezone.utc)


class Base(DeclarativeBase):
    pass


class Dataset(Base):
    """A dataset document: the open suite's, or a blind one made for a test run."""

    __tablename__ = "datasets"

    id: Mapped[str] = mapped_column(String(120), primary_key=True)
    suite: Mapped[str] = mapped_column(String(60), index=True)
    feature: Mapped[str] = mapped_column(String(30), index=True)
    criterion: Mapped[str] = mapped_column(String(30))
    coordinates: Mapped[str] = mapped_column(String(20), default="cartesian", server_default="cartesian")
    difficulty: Mapped[str | None] = mapped_column(String(30), nullable=True)
    units: Mapped[str] = mapped_column(String(20), default="mm")
    n_points: Mapped[int] = mapped_column(Integer)
    points_sha256: Mapped[str] = mapped_column(String(64))
    blind: Mapped[bool] = mapped_column(Boolean, default=False, index=True)
    test_run_id: Mapped[str | None] = mapped_column(ForeignKey("test_runs.id"), nullable=True, index=True)
    document: Mapped[str] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)


class Participant(Base):
    """Someone who orders test runs; the API key is kept only as its SHA-256."""

    __tablename__ = "participants"

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    key_hash: Mapped[str] = mapped_column(String(64), unique=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)


class TestRun(Base):
    """A TraCIM-style test run: blind datasets, one submission of results, a report."""

    __tablename__ = "test_runs"
    __test__ = False  # not a pytest class

    id: Mapped[str] = mapped_column(String(40), primary_key=True)
    participant_id: Mapped[int] = mapped_column(ForeignKey("participants.id"), index=True)
    status: Mapped[str] = mapped_column(String(20), default="open")
    order: Mapped[str] = mapped_column(Text)            # JSON: features, per feature, difficulty, mpe
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    completed_at: Mapped[datetime | None] = mapped_column(UTCDateTime(), nullable=True)
    software: Mapped[str | None] = mapped_column(Text, nullable=True)   # JSON {name, version}
    report: Mapped[str | None] = mapped_column(Text, nullable=True)     # JSON run report
    serial: Mapped[str | None] = mapped_column(String(40), nullable=True)  # the certificate's (unique index)
    certificate: Mapped[str | None] = mapped_column(Text, nullable=True)  # JSON: the signed certificate, as served


class Evaluation(Base):
    """A scored submission; written once, never changed."""

    __tablename__ = "evaluations"

    id: Mapped[str] = mapped_column(String(40), primary_key=True)
    dataset_id: Mapped[str] = mapped_column(ForeignKey("datasets.id"), index=True)
    participant_id: Mapped[int | None] = mapped_column(ForeignKey("participants.id"), nullable=True)
    test_run_id: Mapped[str | None] = mapped_column(ForeignKey("test_runs.id"), nullable=True)
    verdict: Mapped[str | None] = mapped_column(String(30), nullable=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    document: Mapped[str] = mapped_column(Text)          # JSON: the EvaluationPublic body


Index("ix_test_runs_serial", TestRun.serial, unique=True)
Index("ix_evaluations_participant_created", Evaluation.participant_id, Evaluation.created_at)


class BlindFingerprint(Base):
    """One distinct point signature of a blind dataset (``service.services.fingerprint``): POST /v1/fits refuses
    points that share enough of them with a blind dataset of a run still open."""

    __tablename__ = "blind_fingerprints"

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    dataset_id: Mapped[str] = mapped_column(ForeignKey("datasets.id"), index=True)
    test_run_id: Mapped[str] = mapped_column(ForeignKey("test_runs.id"), index=True)
    signature: Mapped[str] = mapped_column(String(16), index=True)


class LedgerEntry(Base):
    """One link of the hash chain over every evaluation and certificate (``service.ledger``); append-only."""

    __tablename__ = "ledger"

    seq: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    kind: Mapped[str] = mapped_column(String(20))               # 'evaluation', 'certificate' ('report': before 0004)
    record_id: Mapped[str] = mapped_column(String(40))
    record_sha256: Mapped[str] = mapped_column(String(64))      # SHA-256 of the record's stored text
    prev_sha256: Mapped[str] = mapped_column(String(64))        # the previous entry's entry_sha256
    entry_sha256: Mapped[str] = mapped_column(String(64), unique=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)


Index("ix_ledger_record", LedgerEntry.kind, LedgerEntry.record_id, unique=True)


class SigningKeyRecord(Base):
    """A public key the service has signed certificates with (``GET /v1/keys``); append-only."""

    __tablename__ = "signing_keys"

    key_id: Mapped[str] = mapped_column(String(32), primary_key=True)
    algorithm: Mapped[str] = mapped_column(String(20))
    public_key: Mapped[str] = mapped_column(String(200))        # base64 of the raw 32-byte Ed25519 key
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
