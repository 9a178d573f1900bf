"""Dataset documents as served: cached parsing, blind-data redaction, download formats."""
from __future__ import annotations

import json
import threading
from collections import OrderedDict
from dataclasses import dataclass

from sqlalchemy import bindparam, select
from sqlalchemy.engine import Connection
from sqlalchemy.orm import Session

from reference.datasets.dataset_file import points_text

from ..errors import DatasetNotFound, ReferenceWithheld
from ..models import Dataset, TestRun

__all__ = ["DatasetInfo", "dataset_info", "public_document", "reference_of", "points_csv", "points_ds", "DocumentCache"]

# What anyone may read of a blind dataset whose run is still open: what to fit, the points and their hash. Nothing
# else: the description, the design and the reference all carry numbers of the answer (a radius, an apex angle, a
# distance from the origin, the residual level), and they come with the reveal.
BLIND_PUBLIC_KEYS = ("id", "suite", "feature", "criterion", "coordinates", "units", "difficulty", "n_points",
                     "points_sha256", "points")


class DocumentCache:
    """Parsed dataset documents keyed by (id, points hash); 10 000-point files parse in tens of ms."""

    def __init__(self, size: int = 64):
        self.size = size
        self._d: OrderedDict = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key):
        with self._lock:
            doc = self._d.get(key)
            if doc is not None:
                self._d.move_to_end(key)
            return doc

    def put(self, key, doc):
        with self._lock:
            self._d[key] = doc
            self._d.move_to_end(key)
            while len(self._d) > self.size:
                self._d.popitem(last=False)


CACHE = DocumentCache()


@dataclass(frozen=True)
class DatasetInfo:
    """A dataset's catalogue entry, its parsed document, and whether its answer may be shown."""

    id: str
    suite: str
    feature: str
    criterion: str
    coordinates: str        # 'cartesian', or 'polar' range readings d, φ, θ
    difficulty: str | None
    units: str
    n_points: int
    points_sha256: str
    blind: bool
    test_run_id: str | None
    revealed: bool          # open dataset, or its test run has its results
    document: dict


# built once: a statement's construction and cache key cost more than the query itself
_ROW = select(Dataset.id, Dataset.suite, Dataset.feature, Dataset.criterion, Dataset.coordinates, Dataset.difficulty,
              Dataset.units, Dataset.n_points, Dataset.points_sha256, Dataset.blind, Dataset.test_run_id
              ).where(Dataset.id == bindparam("dataset_id"))


def dataset_info(*, session: Session | Connection, dataset_id: str) -> DatasetInfo:
    """Look a dataset up (document parsed once and cached); ``session`` may also be a Core connection."""
    conn = session.connection() if isinstance(session, Session) else session
    # a NUL cannot be in any id, and PostgreSQL refuses it in a query: not found, on every database
    row = conn.execute(_ROW, {"dataset_id": dataset_id}).first() if "\x00" not in dataset_id else None
    if row is None:
        raise DatasetNotFound(f"there is no dataset with id {dataset_id!r}")
    key = (row.id, row.points_sha256)
    doc = CACHE.get(key)
    if doc is None:
        text = session.scalar(select(Dataset.document).where(Dataset.id == dataset_id))
        doc = json.loads(text)
        CACHE.put(key, doc)
    revealed = True
    if row.blind:
        status = session.scalar(select(TestRun.status).where(TestRun.id == row.test_run_id))
        revealed = status == "completed"
    return DatasetInfo(**row._asdict(), revealed=revealed, document=doc)


def public_document(info: DatasetInfo) -> dict:
    """The document as anyone may see it now (a blind one loses its answer until its run is complete)."""
    if info.revealed:
        return info.document
    doc = {k: info.document[k] for k in BLIND_PUBLIC_KEYS if k in info.document}
    doc.setdefault("coordinates", info.coordinates)
    return doc


def reference_of(info: DatasetInfo) -> dict:
    """The reference fit of a dataset, or ReferenceWithheld for a blind dataset still in play."""
    if not info.revealed:
        raise ReferenceWithheld(
            f"the reference of blind dataset {info.id!r} is revealed only after its test run's results are in"
        )
    ref = dict(info.document["reference"])
    return {"dataset_id": info.id, "feature": info.feature, "criterion": info.criterion, **ref}


def points_csv(points) -> str:
    """The points as CSV without a header: its SHA-256 is the dataset's points_sha256."""
    return points_text(points)


def points_ds(points) -> str:
    """NIST ``.ds``: the count, then one tab-separated point per line (2D points get z = 0)."""
    lines = [str(len(points))]
    for row in points:
        cols = list(row) + ["0"] * (3 - len(row))
        lines.append("\t".join(cols))
    return "\n".join(lines) + "\n"
