"""Datasets of the n-D features (issue 15): hyperplanes, hyperspheres and k-flats in 4 to 8 coordinates.

1. Noisy points are constructed at :data:`.generate.CONSTRUCTION_DIGITS`
   digits from an :class:`NdDesign`:

   * a **hyperplane**: a random unit normal N (for ``height``, within about
     50° of the last axis, so that the data are a graph), an orthonormal
     basis of the hyperplane, in-plane coordinates uniform over a box of side
     ``size`` whose last in-plane axis is ``thinness`` times as wide (a
     nearly degenerate, almost (n−2)-dimensional spread when it is small),
     and offsets e_i along N;
   * a **flat** of dimension k: an orthonormal frame, in-flat coordinates over a box as for the
     hyperplane (the last in-flat axis ``thinness`` times as wide), offsets in the n − k other
     directions, isotropic;
   * a **hypersphere**: directions u_i in a cap of half-opening ``cap_deg``
     about a random axis (180: the whole hypersphere) and radii r + e_i;

   the origin of either is ``position`` from 0 in a random direction.
2. For the exact criteria (both hyperplane criteria, the hypersphere's
   ``squared_lengths`` and ``quadratic_coefficients``) the **truth** is the
   criterion's exact minimiser of the unrounded points (as
   :mod:`.exact` does for 2D and 3D); for the orthogonal hypersphere it is the
   design's own (C, r), by the **null-space method**: the offsets e are
   projected onto the null space of the (n+1)×N matrix with rows 1 and u_i,
   so that Σ e_i = 0 and Σ e_i u_i = 0, the conditions for (C, r) to be a
   stationary point of Σ(‖x_i − C‖ − r)² (seed 000 §4's gradient), scaled
   to the design's rms residual.
3. The points are rounded to ``decimals`` and the **reference** is the
   certified fit of exactly those decimals.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from mpmath import mp

from ..errors import GenerationError, InputError
from ..fitting.fit import fit
from ..geometry.ndim import MAX_DIM, MIN_DIM, NDIM_CRITERIA
from ..numerics.numbers import decimals_for, fixed

__all__ = ["NdDesign", "NDIM_PAIRS", "NDIM_PER_LEVEL", "nd_design", "nd_document", "GENERATOR_NAME"]

NDIM_PAIRS = tuple((f, c) for f, cs in NDIM_CRITERIA.items() for c in cs)
#: datasets per level of each n-D (feature, criterion) in the open suite, and the dimension of each
NDIM_PER_LEVEL = 4
DIMENSIONS = (4, 5, 6, 8)
#: a flat's dimension k, by the same index: a line in 4-D, planes in 5-D and 8-D, a 3-flat in 6-D
FLAT_DIMENSIONS = (1, 2, 3, 2)
GENERATOR_NAME = "reference.datasets.ndim (exact minimiser of the unrounded points; null-space method for the orthogonal hypersphere)"
TRUTH_DIGITS = 40


def _num(x: float) -> str:
    return repr(float(x)) if x != int(x) else str(int(x)) if abs(x) < 1e15 else repr(float(x))


@dataclass(frozen=True)
class NdDesign:
    """What an n-D dataset is made from (see the module docstring)."""

    feature: str
    criterion: str
    dim: int
    size: float                 # hyperplane: side of the in-plane box; hypersphere: radius (mm)
    position: float             # distance of the feature's origin (plane point, centre) from 0 (mm)
    n_points: int
    residual: float = 0.0       # rms offset, as a fraction of the size
    cap_deg: float = 180.0      # hypersphere: half-opening of the cap the directions are drawn in
    thinness: float = 1.0       # hyperplane, flat: width of the last in-plane axis relative to the size
    decimals: int = 5
    seed: int = 0
    k: int | None = None        # flat: its dimension

    def to_dict(self) -> dict:
        out = {}
        for k, v in asdict(self).items():
            if self.feature != "hypersphere" and k == "cap_deg" or self.feature == "hypersphere" and k == "thinness":
                continue
            if k == "k" and v is None:
                continue
            out[k] = _num(v) if isinstance(v, float) else v
        return out

    @classmethod
    def from_dict(cls, d: dict) -> "NdDesign":
        ints = ("dim", "n_points", "decimals", "seed", "k")
        strs = ("feature", "criterion")
        kw = {k: (str(v) if k in strs else int(v) if k in ints else float(v))
              for k, v in d.items() if k in cls.__dataclass_fields__}
        return cls(**kw)

    def validate(self) -> None:
        if (self.feature, self.criterion) not in NDIM_PAIRS:
            raise InputError(f"({self.feature}, {self.criterion}) is not an n-D feature and criterion")
        if not MIN_DIM <= self.dim <= MAX_DIM:
            raise InputError(f"the dimension must be from {MIN_DIM} to {MAX_DIM}, got {self.dim}")
        if not self.size > 0 or not self.position >= 0 or not 0 <= self.residual < 0.2:
            raise InputError("the size must be positive, the position 0 or more and the residual below 0.2")
        if not 0 < self.cap_deg <= 180 or not 0 < self.thinness <= 1:
            raise InputError("the cap must be in (0, 180] degrees and the thinness in (0, 1]")
        if self.n_points < self.dim + 2:
            raise InputError(f"an n-D dataset needs at least {self.dim + 2} points, got {self.n_points}")
        if (self.feature == "flat") != (self.k is not None) or self.k is not None and not 1 <= self.k <= self.dim - 2:
            raise InputError("a flat's design needs its dimension k, 1 to dim − 2, and only a flat has one")


def _sig(x: float, digits: int = 3) -> float:
    return float(f"{x:.{digits - 1}e}") if x else 0.0


def _loguniform(rng, lo, hi):
    return math.exp(rng.uniform(math.log(lo), math.log(hi)))


def nd_design(feature: str, criterion: str, level: str, index: int, rng) -> NdDesign:
    """A design of the level (lower, average, higher); ``index`` (1, 2, …) picks the dimension and sub-kind."""
    dim = DIMENSIONS[(index - 1) % len(DIMENSIONS)]
    sphere = feature == "hypersphere"
    kw = {"feature": feature, "criterion": criterion, "dim": dim}
    if feature == "flat":
        kw["k"] = FLAT_DIMENSIONS[(index - 1) % len(FLAT_DIMENSIONS)]
    if level == "lower":
        kw.update(size=_sig(_loguniform(rng, 10, 100)), position=round(float(rng.uniform(0, 100)), 1),
                  n_points=int(rng.integers(40, 121)),
                  residual=0.0 if index % 4 == 0 else _sig(_loguniform(rng, 1e-5, 1e-3), 2))
    elif level == "average":
        kw.update(size=_sig(_loguniform(rng, 1, 500)), position=round(float(rng.uniform(0, 1000)), 1),
                  n_points=int(rng.integers(3 * dim, 301)), residual=_sig(_loguniform(rng, 1e-4, 1e-2), 2))
        if sphere:
            kw["cap_deg"] = 180.0 if index % 2 else _sig(rng.uniform(45, 120), 2)
        else:
            kw["thinness"] = 1.0 if index % 2 else _sig(rng.uniform(0.2, 0.6), 2)
    elif level == "higher":
        # large offsets; alternately a small cap (a thin slab: nearly degenerate) with a small residual,
        # and a large residual with few points
        kw.update(size=_sig(_loguniform(rng, 1, 500)), position=_sig(_loguniform(rng, 500, 1e5), 2))
        if index % 2:
            kw.update(n_points=int(rng.integers(4 * dim, 201)), residual=_sig(_loguniform(rng, 1e-5, 1e-4), 2))
            if sphere:
                kw["cap_deg"] = _sig(rng.uniform(15, 30), 2)
            else:
                kw["thinness"] = _sig(_loguniform(rng, 1e-3, 1e-2), 2)
        else:
            kw.update(n_points=int(rng.integers(dim + 4, 3 * dim + 1)), residual=_sig(rng.uniform(0.01, 0.03), 2))
    else:
        raise InputError(f"unknown difficulty {level!r}; known: lower, average, higher")
    # enough decimals to resolve the residual (and not fewer than the 2D/3D suites' 5 at lower sizes)
    kw["decimals"] = 5 if kw["size"] < 200 else 4
    kw["seed"] = int(rng.integers(0, 2**31 - 1))
    return NdDesign(**kw)


def _unit(v):
    norm = mp.sqrt(sum(x * x for x in v))
    return [x / norm for x in v]


def _orthonormal_complement(N, rng):
    """n−1 orthonormal vectors ⊥ N (mp), by Gram–Schmidt of random vectors."""
    n = len(N)
    basis = [N]
    while len(basis) < n:
        v = [mp.mpf(float(x)) for x in rng.standard_normal(n)]
        for b in basis:
            d = sum(a * c for a, c in zip(v, b))
            v = [a - d * c for a, c in zip(v, b)]
        basis.append(_unit(v))
    return basis[1:]


def _rms_scaled(e, level):
    rms = mp.sqrt(sum(x * x for x in e) / len(e))
    return [x * level / rms for x in e] if rms else [mp.zero] * len(e)


def construct(design: NdDesign, dps: int):
    """(unrounded points as mp lists, the truth for the orthogonal hypersphere or None) at ``dps`` digits."""
    rng = np.random.default_rng(design.seed)
    n, N = design.dim, design.n_points
    with mp.workdps(dps):
        where = _unit([mp.mpf(float(x)) for x in rng.standard_normal(n)])
        origin = [mp.mpf(design.position) * x for x in where]
        size = mp.mpf(design.size)
        noise = [mp.mpf(float(x)) for x in rng.standard_normal(N)]
        if design.feature == "flat":
            k = design.k
            first = _unit([mp.mpf(float(x)) for x in rng.standard_normal(n)])
            frame = [first] + _orthonormal_complement(first, rng)
            along, across = frame[:k], frame[k:]
            widths = [size] * (k - 1) + [size * mp.mpf(design.thinness)]
            t = rng.uniform(-0.5, 0.5, (N, k))
            g = rng.standard_normal((N, n - k))
            scale = mp.mpf(design.residual) * size
            rms = mp.sqrt(sum(mp.mpf(float(x)) ** 2 for x in g.ravel()) / N) if design.residual else mp.one
            pts = []
            for i in range(N):
                p = list(origin)
                for j in range(k):
                    c = mp.mpf(float(t[i, j])) * widths[j]
                    p = [x + c * b for x, b in zip(p, along[j])]
                for j in range(n - k):
                    c = scale * mp.mpf(float(g[i, j])) / rms
                    p = [x + c * b for x, b in zip(p, across[j])]
                pts.append(p)
            return pts, None
        if design.feature == "hyperplane":
            w = rng.standard_normal(n)
            if design.criterion == "height":
                w[-1] = 2.0 * (1.0 if w[-1] >= 0 else -1.0) * max(1.0, float(np.linalg.norm(w[:-1])))
            normal = _unit([mp.mpf(float(x)) for x in w])
            basis = _orthonormal_complement(normal, rng)
            widths = [size] * (n - 2) + [size * mp.mpf(design.thinness)]
            t = rng.uniform(-0.5, 0.5, (N, n - 1))
            e = _rms_scaled(noise, mp.mpf(design.residual) * size)
            pts = []
            for i in range(N):
                p = [o + e[i] * a for o, a in zip(origin, normal)]
                for j in range(n - 1):
                    c = mp.mpf(float(t[i, j])) * widths[j]
                    p = [x + c * b for x, b in zip(p, basis[j])]
                pts.append(p)
            return pts, None
        axis = _unit([mp.mpf(float(x)) for x in rng.standard_normal(n)])
        others = _orthonormal_complement(axis, rng)
        cap = mp.radians(mp.mpf(design.cap_deg))
        dirs = []
        for i in range(N):
            if design.cap_deg >= 180:
                u = _unit([mp.mpf(float(x)) for x in rng.standard_normal(n)])
            else:
                # the polar angle uniform in cos over [cos cap, 1], the rest a random direction about the axis
                c = 1 - mp.mpf(float(rng.uniform(0, 1))) * (1 - mp.cos(cap))
                s = mp.sqrt(1 - c * c)
                g = _unit([mp.mpf(float(x)) for x in rng.standard_normal(n - 1)])
                u = [c * a + s * sum(gj * b[k] for gj, b in zip(g, others)) for k, a in enumerate(axis)]
            dirs.append(u)
        level = mp.mpf(design.residual) * size
        if design.criterion == "orthogonal":
            # null-space method: e ⊥ the rows 1 and u_i (so Σ e = 0, Σ e u = 0), then scaled
            A = mp.matrix([[mp.one] * N] + [[u[k] for u in dirs] for k in range(n)])
            g = mp.matrix(noise)
            y = mp.lu_solve(A * A.T, A * g)
            e = g - A.T * y
            e = _rms_scaled([e[i] for i in range(N)], level)
        else:
            e = _rms_scaled(noise, level)
        pts = [[o + (size + e[i]) * a for o, a in zip(origin, dirs[i])] for i in range(N)]
        truth = {"center": origin, "radius": size} if design.criterion == "orthogonal" else None
        return pts, truth


def describe(design: NdDesign) -> str:
    f, n = design.feature, design.dim
    parts = [f"{design.n_points} points on a {f} in {n} dimensions"]
    if f == "flat":
        parts[0] = f"{design.n_points} points on a {design.k}-dimensional flat in {n} dimensions"
    if f == "hypersphere":
        parts.append(f"radius {_num(design.size)} mm")
        if design.cap_deg < 180:
            parts.append(f"a cap of half-opening {_num(design.cap_deg)} deg")
    else:
        parts.append(f"side {_num(design.size)} mm")
        if design.thinness < 1:
            parts.append(f"one in-plane axis {_num(design.thinness)} of the side")
    parts.append(f"{_num(design.position)} mm from the origin")
    parts.append(f"rms residual {_num(design.residual)} of the {'radius' if f == 'hypersphere' else 'side'}")
    return ", ".join(parts) + "."


def nd_document(design: NdDesign, *, id: str, suite: str, difficulty: str, digits: int = 30) -> dict:
    """The dataset document of an n-D design (see the module docstring)."""
    from .dataset_file import document, reference_record
    from .generate import CONSTRUCTION_DIGITS, GENERATOR_VERSION, UNROUNDED_DIGITS

    design.validate()
    with mp.workdps(CONSTRUCTION_DIGITS):
        points, truth = construct(design, CONSTRUCTION_DIGITS)
        big = max(abs(x) for p in points for x in p) or mp.one
        places = max(decimals_for(big, UNROUNDED_DIGITS), decimals_for(mp.mpf(design.size), UNROUNDED_DIGITS + 10))
        unrounded = [[fixed(x, places) for x in p] for p in points]
        pts = [[fixed(x, design.decimals) for x in p] for p in points]
        if truth is not None:
            true_params = {"center": [mp.nstr(x, TRUTH_DIGITS, min_fixed=-mp.inf, max_fixed=mp.inf)
                                      for x in truth["center"]],
                           "radius": mp.nstr(truth["radius"], TRUTH_DIGITS, min_fixed=-mp.inf, max_fixed=mp.inf)}
    if truth is None:
        t = fit(design.feature, unrounded, criterion=design.criterion, digits=TRUTH_DIGITS, dimension=design.k)
        if t.status != "certified":
            raise GenerationError(f"dataset {id}: the truth fit is {t.status} ({t.message})")
        true_params = t.parameters
    result = fit(design.feature, pts, criterion=design.criterion, digits=digits, dimension=design.k)
    if result.status != "certified":
        raise GenerationError(f"dataset {id}: the reference fit is {result.status} ({result.message})")
    ref = reference_record(result)
    if design.k is not None:
        ref["flat_dimension"] = design.k      # a flat's k: what a refit needs (the document's "dimension" is n)
    design_doc = design.to_dict()
    design_doc.update(generator=GENERATOR_NAME, generator_version=GENERATOR_VERSION,
                      construction_digits=CONSTRUCTION_DIGITS, true_parameters=true_params)
    return document(id, suite, result, pts, difficulty=difficulty, description=describe(design), design=design_doc,
                    reference=ref, dimension=design.dim)
