"""The dataset suites: designs spread over the design axes, and writing them out.

Every suite is a pure function of its name: the designs (and their seeds) come
from a generator seeded by a hash of the dataset id, so the list never depends
on what was generated before, and one dataset can be regenerated alone.

Suites
------
``open``
    For every registered (feature, criterion), :data:`PER_LEVEL` datasets at
    each difficulty level, in the manner of NIST StRD:

    * ``lower`` — full features, 10–100 mm, within 100 mm of the origin,
      40–120 points, residuals 0 to 10⁻³ of the size;
    * ``average`` — 1–500 mm, up to 1000 mm away, 10–500 points, partial
      features down to 90°, residuals 10⁻⁴ to 10⁻² of the size;
    * ``higher`` — alternately short arcs, small caps, narrow sectors and
      strips (5°–30°, with small residuals) and large residuals (1–3 % of
      the size, on 90°–360°) with few points, 500–1000 mm away.

    Orientations cycle through x, y, z, three 45° directions, the body
    diagonal and random ones, so that both modes of Hopp's axis
    representation (seed 001) are exercised at every level.

    The contact-based criteria (minimum zone, minimum circumscribed, maximum
    inscribed) get as many datasets per level, built around a known optimum
    by :mod:`reference.datasets.contacts`: full circles at ``lower``; partial
    arcs and more points at ``average``; short arcs with small zones, or few
    points with one all but tied to a boundary, at ``higher``.
``stress``
    Average designs placed 10⁴, 10⁵ and 10⁶ mm from the origin; for the
    contact-based criteria, average constructions moved there exactly
    (:func:`reference.datasets.contacts.suite.stress_contact_design`).
``scale``
    10⁴ points for every (feature, criterion), and 10⁵ for the sphere.
``scanned``
    Sphere targets of 50–150 mm radius scanned at 5–50 m by a scanner at the
    origin on its own angular grid, with range noise of 0.1–2 mm
    (:mod:`reference.datasets.scanned`): the polar rows ``d φ θ``, each scan twice,
    with a reference by the directional and by the orthogonal criterion,
    their sensitivities to every reading and the covariance from the noise.

References
----------
README.md, section "Datasets" (design axes after ASME B89.4.10 / ISO 10360-6,
difficulty levels after NIST StRD).
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..numerics.arith import exclusive_precision
from .dataset_file import DATASETS_DIR, dump_document
from ..errors import FitrefError, InputError
from .generate import (
    EXACT_PAIRS,
    GENERATED_PAIRS,
    QUADRIC_PAIRS,
    GENERATOR_VERSION,
    ORIENTATIONS_2D,
    ORIENTATIONS_3D,
    Design,
    GenerationError,
    generate_document,
)
from ..geometry import FEATURES, get_feature
from .exact import HEIGHT_ORIENTATIONS
from .scanned import POINTS_PER_REVOLUTION, ScanDesign, scan_document

__all__ = ["example_design", "NistPair", "nist_document", "NIST_DIR", "LEVELS", "PER_LEVEL", "SUITES", "Entry", "ScanCase", "suite_entries", "build_entry", "write_suite", "write_manifest"]

LEVELS = ("lower", "average", "higher")
PER_LEVEL = 12
#: datasets per level of each exact criterion of seed 002 (reference.datasets.exact)
EXACT_PER_LEVEL = 4
#: datasets per level of the quadratic-form ellipse and ellipsoid (reference.datasets.quadric): 3 of each kind
QUADRIC_PER_LEVEL = 12
SUITES = ("open", "stress", "scale", "scanned", "nist")
#: NIST's public reference pairs, shipped with the datasets (``datasets/nist-pairs``), read by the ``nist`` suite
NIST_DIR = DATASETS_DIR / "nist-pairs"
STRESS_POSITIONS = (1e4, 1e5, 1e6)
SCALE_POINTS = 10_000
SCALE_LARGE = {("sphere", "orthogonal"): 100_000}


@dataclass(frozen=True)
class NistPair:
    """A NIST reference pair: ``folder/stem.ds`` and ``folder/stem.fit`` under :data:`NIST_DIR`."""

    folder: str
    stem: str

    def to_dict(self) -> dict:
        return {"ds_file": f"{self.folder}/{self.stem}.ds", "fit_file": f"{self.folder}/{self.stem}.fit"}


@dataclass(frozen=True)
class Entry:
    """One dataset of a suite: its id, where it goes, and its design (or NIST source)."""

    id: str
    suite: str
    difficulty: str
    design: "Design | NistPair | ScanCase"

    @property
    def file(self) -> str:
        return f"{self.suite}/{self.id}.json"


@dataclass(frozen=True)
class ScanCase:
    """A scanned sphere target and the criterion of its reference; ``companion`` is the same scan's other dataset."""

    scan: ScanDesign
    criterion: str
    companion: str

    def to_dict(self) -> dict:
        return self.scan.to_dict()


SCANS_PER_LEVEL = 6
# (range in m, radius in mm, range noise in mm, wanted points on the target, largest incidence in degrees)
_SCAN_LEVELS = {
    "lower": ((5, 12), (100, 150), (0.1, 0.5), (400, 2500), 70),
    "average": ((10, 30), (70, 150), (0.3, 1.5), (150, 1500), 75),
    "higher": ((25, 50), (50, 100), (1.0, 2.0), (40, 400), 80),
}


_EXAMPLE_SHAPE = {
    "sphere": {"extent_deg": 360.0},
    "circle2d": {"extent_deg": 360.0},
    "circle3d": {"extent_deg": 360.0},
    "cylinder": {"extent_deg": 360.0, "length": 1.5},
    "cone": {"extent_deg": 360.0, "length": 1.0, "apex_angle_deg": 60.0},
    "torus": {"extent_deg": 360.0, "minor_ratio": 0.3, "tube_extent_deg": 360.0},
    "plane": {"aspect": 1.0},
    "line2d": {},
    "line3d": {},
    "paraboloid": {"aspect": 1.0, "curvature": 1.0},
    "ellipse": {"extent_deg": 360.0, "aspect": 0.5},
    "ellipsoid": {"extent_deg": 360.0, "aspect": 0.4, "minor_ratio": 0.7},
}


def example_design(feature: str, criterion: str = "orthogonal", **overrides) -> Design:
    """A sensible design for any feature (full extent, 30 points, 10 mm, random orientation).

    ``overrides`` replace any design axis; a shape axis that the feature does
    not have is ignored.
    """
    kw = {"feature": feature, "criterion": criterion, "size": 10.0, "position": 100.0, "n_points": 30,
          "residual": 1e-3, "orientation": "random", "decimals": 5, "seed": 1}
    kw.update(_EXAMPLE_SHAPE.get(feature, {}))
    shape_axes = {"extent_deg", "length", "aspect", "apex_angle_deg", "minor_ratio", "tube_extent_deg", "curvature"}
    for k, v in overrides.items():
        if k in shape_axes and k not in _EXAMPLE_SHAPE.get(feature, {}):
            continue
        kw[k] = v
    if criterion == "height" and feature in HEIGHT_ORIENTATIONS:
        kw["orientation"] = HEIGHT_ORIENTATIONS[feature][0]       # a graph over x (x, y)
    if feature == "paraboloid":
        kw["orientation"] = "z"
    if criterion == "directional":
        # a scanner at the origin sees only the cap facing it: "full" is a 90° cap, 3 radii away at least
        kw["extent_deg"] = min(kw["extent_deg"], 90.0)
        kw["position"] = max(kw["position"], 3 * kw["size"])
    return Design(**kw)


#: the ellipse and ellipsoid take their own designs (quadric_design), in the open suite only
_QUADRIC_FEATURES = ("ellipse", "ellipsoid")


def _pairs():
    return [(f, c) for f, c in GENERATED_PAIRS if f not in _QUADRIC_FEATURES]


def _quadric_pairs():
    """The ellipse's and ellipsoid's (feature, criterion) pairs: orthogonal (null-space) and quadratic_form."""
    return [(f, c) for f, c in GENERATED_PAIRS if f in _QUADRIC_FEATURES] + list(QUADRIC_PAIRS)


def _stem(feature, criterion):
    return feature if criterion == "orthogonal" else f"{feature}-{criterion.replace('_', '-')}"


def _rng(key: str) -> np.random.Generator:
    return np.random.default_rng(int.from_bytes(hashlib.sha256(key.encode()).digest()[:8], "little"))


def _sig(x: float, digits: int = 3) -> float:
    """x rounded to ``digits`` significant digits (design values read as short decimals)."""
    if x == 0:
        return 0.0
    return float(f"{x:.{digits - 1}e}")


def _loguniform(rng, lo, hi):
    return math.exp(rng.uniform(math.log(lo), math.log(hi)))


def _seed(rng) -> int:
    return int(rng.integers(0, 2**31 - 1))


def _design(feature, criterion, level, index, rng) -> Design:
    """A design of the given level; ``index`` picks the orientation and the sub-kind."""
    feat = get_feature(feature, criterion)
    orients = ORIENTATIONS_2D if feat.dim == 2 else ORIENTATIONS_3D
    if criterion == "height":
        # height data must be a graph: no vertical lines or planes (the paraboloid has no orientation)
        orients = HEIGHT_ORIENTATIONS.get(feature, ("z",))
    orientation = orients[index % len(orients)]
    minimum = feat.min_points
    kw = {"feature": feature, "criterion": criterion, "orientation": orientation}
    curved = feature not in ("line2d", "line3d", "plane", "paraboloid")
    if level == "lower":
        kw["size"] = _sig(_loguniform(rng, 10, 100))
        kw["position"] = round(rng.uniform(0, 100), 1)
        kw["n_points"] = int(rng.integers(40, 121))
        kw["residual"] = 0.0 if index % 4 == 0 else _sig(_loguniform(rng, 1e-5, 1e-3), 2)
        extent, tube = 360.0, 360.0
        length, aspect = _sig(rng.uniform(1, 2), 2), 1.0
        apex, minor = _sig(rng.uniform(30, 90), 2), _sig(rng.uniform(0.25, 0.4), 2)
    elif level == "average":
        kw["size"] = _sig(_loguniform(rng, 1, 500))
        kw["position"] = round(rng.uniform(0, 1000), 1)
        kw["n_points"] = max(minimum + 3, int(_loguniform(rng, 10, 500)))
        kw["residual"] = _sig(_loguniform(rng, 1e-4, 1e-2), 2)
        extent = 360.0 if index % 3 == 0 else _sig(rng.uniform(90, 360), 2)
        tube = 360.0 if index % 2 == 0 else _sig(rng.uniform(180, 360), 2)
        length, aspect = _sig(rng.uniform(0.5, 3), 2), _sig(rng.uniform(0.3, 1), 2)
        apex, minor = _sig(rng.uniform(10, 120), 2), _sig(rng.uniform(0.15, 0.5), 2)
    elif level == "higher":
        kw["size"] = _sig(_loguniform(rng, 1, 500))
        kw["position"] = round(rng.uniform(500, 1000), 1)
        small = index % 2 == 0
        if small:
            # short arcs, small caps, narrow sectors and strips: nearly degenerate, small residuals
            kw["n_points"] = int(rng.integers(max(minimum + 4, 10), 61))
            kw["residual"] = _sig(_loguniform(rng, 1e-6, 1e-4), 2)
            extent = _sig(_loguniform(rng, 5, 30), 2)
            tube = _sig(rng.uniform(60, 180), 2)
            if feature == "torus":
                # the torus fitter's starts miss the basin on small patches (it certifies a worse
                # minimum there), so its hard cases are half rings, around the whole tube
                extent, tube = _sig(rng.uniform(150, 270), 2), 360.0
            length, aspect = _sig(rng.uniform(0.2, 1), 2), _sig(_loguniform(rng, 0.02, 0.1), 2)
            apex = _sig(rng.uniform(1, 5), 2) if index % 4 == 0 else _sig(rng.uniform(10, 120), 2)
            minor = _sig(rng.uniform(0.15, 0.5), 2)
            if not curved:
                kw["size"] = _sig(_loguniform(rng, 1, 20))
        else:
            # large residuals (a few per cent of the size) on few points
            kw["n_points"] = int(rng.integers(minimum + 2, max(minimum + 3, 41)))
            kw["residual"] = _sig(rng.uniform(1e-2, 3e-2), 2)
            extent = 360.0 if index % 3 == 1 else _sig(rng.uniform(90, 360), 2)
            tube = 360.0
            length, aspect = _sig(rng.uniform(0.5, 3), 2), _sig(rng.uniform(0.3, 1), 2)
            apex, minor = _sig(rng.uniform(10, 120), 2), _sig(rng.uniform(0.2, 0.5), 2)
    else:
        raise InputError(f"unknown difficulty {level!r}; known: {', '.join(LEVELS)}")
    if feature in ("sphere", "circle2d", "circle3d", "cylinder", "cone", "torus"):
        kw["extent_deg"] = extent
    if feature in ("cylinder", "cone"):
        kw["length"] = length
    if feature in ("plane", "paraboloid"):
        kw["aspect"] = aspect
    if criterion == "directional":
        # a scanner at the origin sees the cap facing it: the sphere 3 to 100 radii away, the cap inside the limb
        lo, hi = {"lower": (3, 10), "average": (3, 50), "higher": (10, 100)}[level]
        kw["position"] = max(_sig(kw["size"] * rng.uniform(lo, hi), 4), 3 * kw["size"])
        kw["extent_deg"] = min(extent, 120.0)
    if feature == "cone":
        kw["apex_angle_deg"] = apex
    if feature == "torus":
        kw["minor_ratio"] = minor
        kw["tube_extent_deg"] = tube
    if feature == "paraboloid":
        # nearly flat patches (ill-determined quadratic terms) at the higher level's small cases
        lo, hi = {"lower": (0.5, 2), "average": (0.1, 3)}.get(level, (0.01, 0.1) if index % 2 == 0 else (0.5, 3))
        kw["curvature"] = _sig(_loguniform(rng, lo, hi), 2)
    kw["seed"] = _seed(rng)
    return Design(**kw)


def quadric_design(feature, criterion, level, index, rng) -> Design:
    """An ellipse or ellipsoid design: ``index`` 1–4 picks elongated, nearly round, a partial arc or cap, far away.

    lower: full curves, moderate ratios, small noise; average: more noise, arcs from 120°; higher: few points,
    short arcs (60–120°) and caps, ratios of 0.05–0.2 or within 1–2 per cent of round, large offsets.
    """
    d = 2 if feature == "ellipse" else 3
    orients = ORIENTATIONS_2D if d == 2 else ORIENTATIONS_3D
    kind = ("elongated", "round", "partial", "offset")[(index - 1) % 4]
    kw = {"feature": feature, "criterion": criterion, "orientation": orients[index % len(orients)]}
    kw["size"] = _sig(_loguniform(rng, 5, 200))
    hard = level == "higher"
    kw["position"] = round(rng.uniform(0, 100 if level == "lower" else 1000), 1)
    if kind == "offset":
        kw["position"] = round(rng.uniform(1e3, 1e4) if hard else rng.uniform(500, 2000), 1)
    lo_n = 12 if d == 2 else 25
    kw["n_points"] = int(rng.integers(lo_n, 40 if hard else 120))
    kw["residual"] = _sig(_loguniform(rng, *{"lower": (1e-5, 1e-3), "average": (1e-4, 1e-2)}.get(level, (1e-3, 2e-2))), 2)
    if kind == "elongated":
        aspect = _sig(rng.uniform(0.05, 0.2) if hard else rng.uniform(0.2, 0.5), 2)
    elif kind == "round":
        aspect = _sig(1 - (rng.uniform(0.01, 0.02) if hard else rng.uniform(0.05, 0.1)), 3)
    else:
        aspect = _sig(rng.uniform(0.3, 0.8), 2)
    kw["aspect"] = aspect
    if d == 3:
        kw["minor_ratio"] = _sig((1 + aspect) / 2 if kind != "round" else 1 - (1 - aspect) / 2, 3)
    if kind == "partial":
        # a short arc with large noise may have no bounded minimum: the hard arcs are short and precise
        if hard:
            kw["residual"] = _sig(_loguniform(rng, 1e-5, 1e-3), 2)
        kw["extent_deg"] = _sig(rng.uniform(80, 120) if hard else rng.uniform(120, 240), 2)
    kw["decimals"] = 5 if level != "higher" or kind == "partial" else 4
    kw["seed"] = _seed(rng)
    return Design(**kw)


def scan_for(level, rng, *, max_points: int | None = None) -> ScanDesign:
    """A scan of the given level: the coarsest resolution setting that gives the wanted points.

    With ``max_points``, the finest setting whose grid puts at most that many
    rays on the target (or the coarsest, if none does) when the wanted one
    would put more.
    """
    (r_lo, r_hi), (a_lo, a_hi), (s_lo, s_hi), (n_lo, n_hi), incidence = _SCAN_LEVELS[level]
    kw = {
        "range_m": _sig(rng.uniform(r_lo, r_hi), 3),
        "radius": _sig(rng.uniform(a_lo, a_hi), 3),
        "noise_mm": _sig(_loguniform(rng, s_lo, s_hi), 2),
        "azimuth_deg": round(rng.uniform(0, 360), 2),
        "elevation_deg": round(rng.uniform(-25, 40), 2),
        "max_incidence_deg": float(incidence),
        "seed": _seed(rng),
    }
    wanted = _loguniform(rng, n_lo, n_hi)
    settings = [ScanDesign(points_per_revolution=n, **kw) for n in sorted(POINTS_PER_REVOLUTION)]
    chosen = next((d for d in settings if d.expected_points() >= wanted), settings[-1])
    if max_points is not None and chosen.expected_points() > max_points:
        # the grid is 1.1× the expectation at most in practice; keep a margin
        fitting = [d for d in settings if 1.15 * d.expected_points() + 5 <= max_points]
        chosen = fitting[-1] if fitting else settings[0]
    return chosen


def suite_entries(name: str) -> list[Entry]:
    """Every dataset of the suite ``name``, in a fixed order."""
    out = []
    if name == "open":
        for feature, criterion in _pairs() + list(EXACT_PAIRS):
            per_level = EXACT_PER_LEVEL if (feature, criterion) in EXACT_PAIRS else PER_LEVEL
            for level in LEVELS:
                for i in range(1, per_level + 1):
                    id_ = f"{_stem(feature, criterion)}-{level}-{i:03d}"
                    out.append(Entry(id_, "open", level, _design(feature, criterion, level, i, _rng(id_))))
        # seed 002 §6.1's ellipse and ellipsoid (issue 15): reference.datasets.quadric
        for feature, criterion in _quadric_pairs():
            for level in LEVELS:
                for i in range(1, QUADRIC_PER_LEVEL + 1):
                    id_ = f"{_stem(feature, criterion)}-{level}-{i:03d}".replace("_", "-")
                    out.append(Entry(id_, "open", level, quadric_design(feature, criterion, level, i, _rng(id_))))
        # the n-D features (issue 15): reference.datasets.ndim
        from .ndim import NDIM_PAIRS, NDIM_PER_LEVEL, nd_design

        for feature, criterion in NDIM_PAIRS:
            for level in LEVELS:
                for i in range(1, NDIM_PER_LEVEL + 1):
                    id_ = f"{_stem(feature, criterion)}-{level}-{i:03d}"
                    out.append(Entry(id_, "open", level, nd_design(feature, criterion, level, i, _rng(id_))))
        # the contact-based criteria (issue 14): datasets by construction, reference.datasets.contacts
        from .contacts import CONSTRUCTIONS
        from .contacts.suite import contact_design

        for feature, criterion in CONSTRUCTIONS:
            for level in LEVELS:
                for i in range(1, PER_LEVEL + 1):
                    id_ = f"{_stem(feature, criterion)}-{level}-{i:03d}".replace("_", "-")
                    out.append(Entry(id_, "open", level, contact_design(feature, criterion, level, _rng(id_))))
    elif name == "stress":
        for feature, criterion in _pairs():
            for i, pos in enumerate(STRESS_POSITIONS, 1):
                id_ = f"{_stem(feature, criterion)}-stress-{i:03d}"
                d = _design(feature, criterion, "average", i, _rng(id_))
                d = Design(**{**d.__dict__, "position": pos, "n_points": min(d.n_points, 200)})
                out.append(Entry(id_, "stress", "higher", d))
        from .contacts import CONSTRUCTIONS
        from .contacts.suite import STRESS_LEFT_OUT, stress_contact_design

        for feature, criterion in CONSTRUCTIONS:
            if (feature, criterion) in STRESS_LEFT_OUT:
                continue
            for i, pos in enumerate(STRESS_POSITIONS, 1):
                id_ = f"{_stem(feature, criterion)}-stress-{i:03d}".replace("_", "-")
                design = stress_contact_design(feature, criterion, pos, _rng(id_))
                out.append(Entry(id_, "stress", "higher", design))
    elif name == "scale":
        for feature, criterion in _pairs():
            sizes = [SCALE_POINTS] + ([SCALE_LARGE[(feature, criterion)]] if (feature, criterion) in SCALE_LARGE else [])
            for i, n in enumerate(sizes, 1):
                id_ = f"{_stem(feature, criterion)}-scale-{i:03d}"
                d = _design(feature, criterion, "lower", i, _rng(id_))
                d = Design(**{**d.__dict__, "n_points": n})
                out.append(Entry(id_, "scale", "average", d))
    elif name == "scanned":
        for level in LEVELS:
            for i in range(1, SCANS_PER_LEVEL + 1):
                stem = f"scan-{level}-{i:03d}"
                scan = scan_for(level, _rng(f"sphere-{stem}"))
                ids = {c: f"sphere-{c}-{stem}" for c in ("directional", "orthogonal")}
                for c in ("directional", "orthogonal"):
                    other = ids["orthogonal" if c == "directional" else "directional"]
                    out.append(Entry(ids[c], "scanned", level, ScanCase(scan, c, other)))
    elif name == "nist":
        from ..formats.nist import FOLDERS

        if not NIST_DIR.is_dir():
            raise InputError(f"the nist suite needs NIST's reference pairs in {str(NIST_DIR)!r}, which is not there")
        for folder in sorted(FOLDERS):
            feature = FOLDERS[folder]
            if feature not in FEATURES:
                continue
            for ds in sorted((NIST_DIR / folder).glob("*.ds"), key=lambda p: (len(p.stem), p.stem)):
                if ds.with_suffix(".fit").exists():
                    out.append(Entry(f"nist-{ds.stem.lower()}", "nist", "average", NistPair(folder, ds.stem)))
    else:
        raise InputError(f"unknown suite {name!r}; known suites: {', '.join(SUITES)}")
    return out


def build_entry(entry: Entry) -> str:
    """The document text of one entry (byte-identical for the same entry)."""
    if isinstance(entry.design, NistPair):
        return dump_document(nist_document(entry))
    if isinstance(entry.design, ScanCase):
        case = entry.design
        return dump_document(scan_document(case.scan, id=entry.id, suite=entry.suite, difficulty=entry.difficulty,
                                           criterion=case.criterion, companion=case.companion))
    from .contacts.suite import ContactDesign, contact_document
    from .ndim import NdDesign, nd_document

    if isinstance(entry.design, NdDesign):          # issue 15: the n-D features
        return dump_document(nd_document(entry.design, id=entry.id, suite=entry.suite, difficulty=entry.difficulty))

    if isinstance(entry.design, ContactDesign):
        return dump_document(contact_document(entry.design, id=entry.id, suite=entry.suite,
                                              difficulty=entry.difficulty))
    doc = generate_document(entry.design, id=entry.id, suite=entry.suite, difficulty=entry.difficulty)
    return dump_document(doc)


@exclusive_precision
def nist_document(entry: Entry, *, digits: int = 30) -> dict:
    """A NIST pair in the dataset schema: NIST's points as written, the reference re-certified by fitref.

    NIST's own values are kept beside the reference, converted to canonical
    parameters (diameters halved, the cone's line 7 divided by cos(θ/2)),
    with the digits of agreement line by line (:func:`reference.formats.nist.check_pair`).
    A Line2d file's constant coordinate is dropped and recorded.
    """
    from .dataset_file import document
    from ..formats.io import AXIS_NAMES, read_fit, read_points
    from ..formats.nist import FOLDERS, NIST_CRITERION, check_pair, fit_to_canonical

    pair = entry.design
    feature = FOLDERS[pair.folder]
    criterion = NIST_CRITERION[feature]
    ds_path = NIST_DIR / pair.folder / f"{pair.stem}.ds"
    fit_path = ds_path.with_suffix(".fit")
    pts = read_points(ds_path)
    lines = read_fit(fit_path, feature)
    result, agreement, fixed = check_pair(feature, pts, lines, digits=digits)
    if result.status != "certified":
        raise GenerationError(f"dataset {entry.id}: the reference fit is {result.status} ({result.message})")
    feat = get_feature(feature, criterion)
    from ..formats.io import select_columns

    rows, _, _ = select_columns(pts, feat.dim)
    rows = [list(r) for r in rows]
    nist_params, _ = fit_to_canonical(feature, lines)
    from mpmath import mp

    with mp.workdps(60):
        nist_strings = {
            k: ([mp.nstr(x, 25, min_fixed=-mp.inf, max_fixed=mp.inf) for x in v] if isinstance(v, list)
                else mp.nstr(v, 25, min_fixed=-mp.inf, max_fixed=mp.inf))
            for k, v in nist_params.items()
        }
    decimals = max(len(x.split(".")[1]) if "." in x else 0 for r in rows for x in r)
    design = {
        "source": "NIST algorithm-testing least-squares reference pairs (datasets/nist-pairs/README.md)",
        **pair.to_dict(),
        "ds_sha256": hashlib.sha256(ds_path.read_bytes()).hexdigest(),
        "fit_sha256": hashlib.sha256(fit_path.read_bytes()).hexdigest(),
        "decimals": decimals,
    }
    if fixed[0] is not None:
        design["dropped_column"] = {"axis": AXIS_NAMES[fixed[0]], "value": fixed[1]}
    nist = {
        "fit_lines": [x.strip() for x in lines],
        "parameters": nist_strings,
        "agreement": [
            {"line": a.line, "name": a.name, "nist": a.nist, "ours": a.ours,
             "digits": "inf" if a.digits == float("inf") else f"{a.digits:.2f}",
             "last_digit_units": "inf" if a.ulps == float("inf") else f"{a.ulps:.3g}"}
            for a in agreement
        ],
    }
    return document(entry.id, "nist", result, rows, difficulty=entry.difficulty, design=design, nist=nist,
                    description=f"NIST reference pair {pair.folder}/{pair.stem}: {len(rows)} points, the reference "
                                f"re-certified by fitref ({criterion} criterion), NIST's values kept beside it.")


def _manifest_row(entry_doc: dict, file: str, text: str) -> dict:
    return {
        "id": entry_doc["id"],
        "suite": entry_doc["suite"],
        "feature": entry_doc["feature"],
        "criterion": entry_doc["criterion"],
        "difficulty": entry_doc["difficulty"],
        "n_points": entry_doc["n_points"],
        "file": file,
        "points_sha256": entry_doc["points_sha256"],
        "file_sha256": hashlib.sha256(text.encode("ascii")).hexdigest(),
    }


def write_manifest(root, rows: list[dict]) -> Path:
    """Write ``manifest.json`` under ``root`` (rows sorted by suite, then id)."""
    rows = sorted(rows, key=lambda r: (SUITES.index(r["suite"]) if r["suite"] in SUITES else len(SUITES), r["suite"], r["id"]))
    doc = {"generator_version": GENERATOR_VERSION, "count": len(rows), "datasets": rows}
    path = Path(root) / "manifest.json"
    path.write_text(json.dumps(doc, indent=1) + "\n", encoding="ascii")
    return path


def _existing_rows(root) -> list[dict]:
    path = Path(root) / "manifest.json"
    if not path.exists():
        return []
    return json.loads(path.read_text(encoding="utf-8")).get("datasets", [])


def write_suite(name: str, root=DATASETS_DIR, *, progress=None, jobs: int = 1, only=None) -> list[dict]:
    """Generate suite ``name`` into ``root``/``name``/ and update ``root``/manifest.json.

    ``progress(entry)`` is called after each dataset is written; ``jobs`` > 1
    generates in that many processes (the files are the same either way);
    ``only`` limits the work to the given ids.  The manifest keeps the rows of
    other suites.  A dataset whose construction or certification fails (any
    :class:`~reference.errors.FitrefError`: a refused design, an uncertified
    fit) is named in the GenerationError raised at the end, after everything
    else is written and the manifest updated; its earlier file and manifest
    row, if any, are kept as they were, so nothing is lost or half-written.
    The error's ``written`` attribute counts the datasets that were written.
    """
    root = Path(root)
    entries = suite_entries(name)
    if only is not None:
        wanted = set(only)
        entries = [e for e in entries if e.id in wanted]
    (root / name).mkdir(parents=True, exist_ok=True)
    rows = {}

    def done(entry, text):
        path = root / entry.file
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(text, encoding="ascii")
        tmp.replace(path)
        rows[entry.id] = _manifest_row(json.loads(text), entry.file, text)
        if progress is not None:
            progress(entry)

    failures = []

    def attempt(e, get):
        try:
            text = get()
        except FitrefError as exc:
            # one sentence naming the dataset; the generation errors already begin with it
            message = str(exc)
            failures.append((e.id, message if message.startswith(f"dataset {e.id}") else f"dataset {e.id}: {message}"))
            if progress is not None:
                progress(e)
            return
        done(e, text)

    if jobs > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = [(e, pool.submit(build_entry, e)) for e in entries]
            for e, fut in futures:
                attempt(e, fut.result)
    else:
        for e in entries:
            attempt(e, lambda e=e: build_entry(e))
    failed = {i for i, _ in failures}
    if only is None:
        # a whole suite regenerated: files of datasets it no longer has go (a failed one it still has stays)
        for stale in (root / name).glob("*.json"):
            if stale.stem not in rows and stale.stem not in failed:
                stale.unlink()
    keep = [r for r in _existing_rows(root)
            if r["id"] not in rows and (r["suite"] != name or only is not None or r["id"] in failed)]
    write_manifest(root, keep + list(rows.values()))
    if failures:
        exc = GenerationError(f"{len(failures)} of {len(entries)} datasets were not generated: "
                              + "; ".join(m for _, m in failures))
        exc.written = len(rows)
        raise exc
    return [rows[e.id] for e in entries]
