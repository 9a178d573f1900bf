"""The dataset document: reading, validating, hashing and writing dataset files.

A dataset file is one JSON document (schema in ``datasets/schema.json`` and
the README)::

    {"id", "feature", "criterion", "units", "difficulty", "suite",
     "points": [["x", "y", "z"], ...],            # decimal strings
     "reference": {"parameters", "bounds", "certified_digits", ...},
     "design": {...}, "points_sha256": "..."}

``points_sha256`` is the SHA-256 of the points written as text, one point per
line, its coordinates exactly as in the file joined by commas, each line
ending in ``\\n``.  ``datasets/manifest.json`` lists every dataset.
"""
from __future__ import annotations

import hashlib
import json
from importlib import resources
from pathlib import Path

from ..errors import InputError, NotFoundError
from ..formats.io import read_json

__all__ = [
    "DATASETS_DIR",
    "document",
    "points_sha256",
    "points_text",
    "reference_record",
    "dump_document",
    "write_document",
    "read_document",
    "load_dataset",
    "read_manifest",
    "validate_document",
]



def _datasets_dir() -> Path:
    """Where the committed suite is: inside the installed package, else beside it in a checkout.

    A wheel carries ``datasets/`` as the package data of ``reference._datasets``
    (``pyproject.toml``), found through :mod:`importlib.resources`; a source
    checkout (editable install, or ``python -m`` from the repository) has no such
    package, and its ``datasets/`` sits next to ``reference/``.
    """
    try:
        packaged = resources.files("reference._datasets")
    except ModuleNotFoundError:
        packaged = None
    if packaged is not None:
        manifest = packaged.joinpath("manifest.json")
        if manifest.is_file():
            # an installed wheel is unpacked on disk, so its resources are ordinary files
            return Path(str(manifest)).parent
    return Path(__file__).resolve().parents[2] / "datasets"


#: the committed datasets and their manifest (package data when installed, ``datasets/`` in a checkout)
DATASETS_DIR = _datasets_dir()

# top-level keys in the order they are written
KEY_ORDER = (
    "id", "suite", "feature", "criterion", "coordinates", "units", "difficulty", "n_points",
    "points_sha256", "reference", "design", "points",
)
REQUIRED = ("id", "feature", "criterion", "points", "reference", "points_sha256")


def points_text(points) -> str:
    """The points as hashed: one line per point, coordinates joined by commas."""
    return "".join(",".join(row) + "\n" for row in points)


def points_sha256(points) -> str:
    return hashlib.sha256(points_text(points).encode("ascii")).hexdigest()


def reference_record(result, frame_origin="fit") -> dict:
    """A FitResult as a dataset's ``reference``: its record without what the document says itself.

    ``frame_origin`` is written as the fit's exact origin (``"fit"``), as given
    (a list of decimal strings), or not at all (None: the contact-based fits).
    """
    ref = result.to_dict()
    for k in ("feature", "criterion", "n_points"):
        ref.pop(k, None)
    if frame_origin == "fit":
        ref["frame_origin"] = [str(c) for c in result.internal["c0"]]
    elif frame_origin is not None:
        ref["frame_origin"] = list(frame_origin)
    return ref


def document(id: str, suite: str, result, points, *, difficulty: str, description: str, design: dict,
             reference: dict | None = None, **extra) -> dict:
    """The dataset document of every generator: its identity, the points, the reference and the design.

    ``reference`` defaults to :func:`reference_record` of ``result``;
    ``extra`` adds top-level entries (``coordinates``, ``dimension``, ``nist``).
    The order keys are written in is :func:`dump_document`'s, not this dict's.
    """
    return {
        "id": id,
        "suite": suite,
        "feature": result.feature,
        "criterion": result.criterion,
        "units": "mm",
        "difficulty": difficulty,
        "n_points": len(points),
        "description": description,
        "points_sha256": points_sha256(points),
        "reference": reference_record(result) if reference is None else reference,
        "design": design,
        **extra,
        "points": points,
    }


def dump_document(doc: dict) -> str:
    """Canonical text of a document: fixed key order, one point per line, final newline.

    Byte-identical output for equal documents is what makes regeneration checkable.
    """
    keys = [k for k in KEY_ORDER if k in doc] + sorted(k for k in doc if k not in KEY_ORDER and k != "points")
    parts = []
    for k in keys:
        if k == "points":
            continue
        body = json.dumps(doc[k], indent=1, sort_keys=False, ensure_ascii=True)
        body = body.replace("\n", "\n ")
        parts.append(f" {json.dumps(k)}: {body}")
    if "points" in doc:
        rows = ",\n  ".join(json.dumps(list(r)) for r in doc["points"])
        parts.append(f' "points": [\n  {rows}\n ]')
    return "{\n" + ",\n".join(parts) + "\n}\n"


def write_document(doc: dict, path) -> None:
    """Validate and write atomically (a half-written dataset file is never left behind)."""
    validate_document(doc)
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(dump_document(doc), encoding="ascii")
    tmp.replace(path)


def validate_document(doc) -> None:
    """Raise InputError with one sentence if ``doc`` is not a well-formed dataset document."""
    if not isinstance(doc, dict):
        raise InputError("a dataset document must be a JSON object")
    for k in REQUIRED:
        if k not in doc:
            raise InputError(f"the dataset document has no {k!r}")
    pts = doc["points"]
    if not isinstance(pts, list) or not pts:
        raise InputError("the dataset's points must be a non-empty list")
    dim = len(pts[0]) if isinstance(pts[0], list) else -1
    for i, row in enumerate(pts, 1):
        if not isinstance(row, list) or len(row) != dim or not all(isinstance(x, str) for x in row):
            raise InputError(f"point {i} of the dataset is not a list of {dim} decimal strings")
    if points_sha256(pts) != doc["points_sha256"]:
        raise InputError(f"the points of dataset {doc['id']!r} do not match their points_sha256")
    ref = doc["reference"]
    if not isinstance(ref, dict) or "parameters" not in ref:
        raise InputError("the dataset's reference has no parameters")


def read_document(path) -> dict:
    doc = read_json(path, "dataset file")
    validate_document(doc)
    return doc


def read_manifest(root=DATASETS_DIR) -> dict:
    path = Path(root) / "manifest.json"
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise NotFoundError(f"there is no dataset manifest at {str(path)!r}") from None


def load_dataset(id_or_path, root=DATASETS_DIR) -> dict:
    """A dataset by id (looked up in the manifest under ``root``) or by file path."""
    s = str(id_or_path)
    p = Path(s)
    if p.suffix == ".json" or p.exists():
        return read_document(p)
    manifest = read_manifest(root)
    for entry in manifest.get("datasets", []):
        if entry.get("id") == s:
            return read_document(Path(root) / entry["file"])
    raise NotFoundError(f"no dataset with id {s!r}")
