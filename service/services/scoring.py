"""Scoring submissions with the reference library's comparison, unchanged.

The report is the document ``fitref compare --json`` prints
(``reference.compare``), so a score is the same online and offline; the
service adds its id, time, the dataset hash, software and the submission as
received.
"""
from __future__ import annotations

import threading
from collections import OrderedDict
from datetime import datetime, timezone
from decimal import Decimal

from reference import compare as C
from reference.compare.submission import binary64_halfwidth
from reference.numerics.numbers import JSONNumber

from ..crud import new_id

__all__ = ["measures_for", "score", "evaluation_document", "wrap_report", "plain", "PreparedCache", "PREPARED"]


class PreparedCache:
    """A dataset's points read once (``reference.compare.prepare``), kept by points hash, feature and coordinates.

    Reading and centring 10 000 decimal points costs a few hundred ms, far more
    than a comparison on them; the prepared points are immutable and are
    shared by concurrent requests.
    """

    def __init__(self, size: int = 8):
        self.size = size
        self._d: OrderedDict = OrderedDict()
        self._lock = threading.Lock()

    def get(self, dataset: dict):
        """The prepared points of ``dataset``, or None when it carries no points hash."""
        sha = dataset.get("points_sha256")
        if not sha or not isinstance(dataset.get("reference"), dict):
            return None
        coords = dataset.get("coordinates", dataset["reference"].get("coordinates", "cartesian"))
        key = (sha, dataset.get("feature"), coords)
        with self._lock:
            hit = self._d.get(key)
            if hit is not None:
                self._d.move_to_end(key)
                return hit
        prepared = C.prepare(dataset["feature"], dataset["points"], coordinates=coords)
        with self._lock:
            self._d[key] = prepared
            while len(self._d) > self.size:
                self._d.popitem(last=False)
        return prepared


PREPARED = PreparedCache()


def measures_for(feature: str) -> list[str]:
    """The comparison measures reported for a feature."""
    from reference.compare.ndim import MEASURES as NDIM_MEASURES    # issue 15: hyperplane, hypersphere, flat
    from reference.compare.quadric import MEASURE_NAMES   # the ellipse and the ellipsoid (issue 15)

    return list(C.MEASURES.get(feature) or MEASURE_NAMES.get(feature, ()) or NDIM_MEASURES.get(feature, ()))


def plain(x):
    """The stored form of a submission, recursively: decimal strings and JSON numbers as they were read.

    A JSON number that is a double's repr is stored as that double (a JSON
    number again, in its shortest form: the same binary64 value); one that is
    not (more than 17 digits, out of range) as its decimal string, which is
    read at its written digits as it was.
    """
    if isinstance(x, JSONNumber) and binary64_halfwidth(x) is not None:
        return float(x)
    if isinstance(x, Decimal):
        return str(x)
    if isinstance(x, dict):
        return {k: plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    return x


def score(*, dataset: dict, parameters: dict, convention: str = "fitref", mpe: dict | None = None,
          numbers: str | None = None) -> dict:
    """The comparison report of ``parameters`` against ``dataset``'s reference."""
    submission = {"feature": dataset["feature"], "parameters": parameters, "convention": convention}
    if numbers is not None:
        submission["numbers"] = numbers
    mpe = mpe or {}
    comp = C.compare_dataset(dataset, submission, mpe_length=mpe.get("length"), mpe_angle=mpe.get("angle"),
                             points=PREPARED.get(dataset))
    return comp.to_dict(dataset.get("id"))


def evaluation_document(*, dataset: dict, parameters: dict, convention: str = "fitref", mpe: dict | None = None,
                        software: dict | None = None, test_run_id: str | None = None,
                        numbers: str | None = None, pool=None) -> dict:
    """Score (in ``pool``'s worker processes, else here) and wrap the report as the served evaluation (not yet stored)."""
    arguments = dict(parameters=parameters, convention=convention, mpe=mpe, numbers=numbers)
    report = pool.score(dataset=dataset, **arguments) if pool is not None else score(dataset=dataset, **arguments)
    return wrap_report(report, dataset=dataset, software=software, test_run_id=test_run_id, **arguments)


def wrap_report(report: dict, *, dataset: dict, parameters: dict, convention: str = "fitref", mpe: dict | None = None,
                software: dict | None = None, test_run_id: str | None = None, numbers: str | None = None) -> dict:
    """A comparison report (:func:`score`) as the served evaluation (not yet stored): its id, time, the dataset's
    points hash, the software and the submission as received."""
    doc = {"id": new_id("ev"), **report}
    doc["created_at"] = datetime.now(timezone.utc).isoformat(timespec="microseconds")
    doc["points_sha256"] = dataset["points_sha256"]
    doc["software"] = software
    doc["test_run_id"] = test_run_id
    doc["submission"] = {"parameters": plain(parameters), "convention": convention, "mpe": plain(mpe) if mpe else None}
    if numbers is not None:
        doc["submission"]["numbers"] = numbers
    return doc
