"""Sphere targets scanned by a terrestrial laser scanner: simulated range data.

A 3D imaging system at the origin measures along a regular grid of scan rays:
azimuth φ_j = j·Δ in [0, 2π) and elevation θ_k = k·Δ (from the x-y plane), with the
same angular step Δ = 2π/N for both mirrors, N being the scanner's points per
revolution (phase-based scanners offer N = 40 960, 20 480, 10 240, 8 192 or
5 120 at their resolution settings).  A sphere target of radius R with its
centre U at a range D is hit by the rays inside its angular radius
asin(R/D); each ray records the range of its first intersection,

.. math::
   d_i = p_i - \\sqrt{R^2 - q_i^2} + ε_i, \\qquad p_i = U\\cdot A_i,\\;
   q_i^2 = \\lVert U\\rVert^2 - p_i^2,

(seed 000, eq. 3.1.1–3.1.2), with range noise ε_i ~ N(0, σ²) and nothing on
the bearings, which are control variables (seed 000 §2.3).  Only the cap that
faces the scanner is seen, and returns at grazing incidence are lost: a ray is
kept when its angle of incidence on the true sphere, acos(√(R² − q_i²)/R), is
at most :attr:`ScanDesign.max_incidence_deg`.  The recorded row is
``d φ θ`` (mm, radians) rounded to :attr:`ScanDesign.range_decimals` and
:attr:`ScanDesign.angle_decimals` places: those decimals are the dataset, and
its references are fitted to them exactly.

Unlike the null-space datasets (:mod:`reference.datasets.generate`) the simulated truth
is not the least-squares minimum of the data: it differs from it by the
effect of the noise, which the propagated covariance predicts.  The document
keeps the truth and checks the reference against it (at most
:data:`TRUTH_SIGMAS` standard deviations per parameter).

Everything is a function of the design and its seed (mpmath at
:data:`SCAN_DIGITS` digits for the geometry, ``numpy.random.Generator``
seeded explicitly for the noise), so a document is byte-identical when
regenerated.

References
----------
seed 000 (Witzgall & Franaszek), §2.3 (range noise, bearings as controls),
§3.1 eq. (3.1.1)–(3.1.2) (polar data, p_i, q_i), §3–§4 (the directional and
orthogonal criteria on range data).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np
from mpmath import mp

from ..fitting import sensitivity
from ..numerics.arith import exclusive_precision
from ..errors import InputError
from ..fitting.fit import fit, prepare_points
from .generate import GENERATOR_VERSION, GenerationError
from ..numerics.numbers import fixed

__all__ = ["ScanDesign", "POINTS_PER_REVOLUTION", "simulate", "scan_document", "SCAN_DIGITS", "TRUTH_SIGMAS"]

#: the resolution settings of a phase-based scanner: points per 360° of either mirror
POINTS_PER_REVOLUTION = (40960, 20480, 10240, 8192, 5120)
SCAN_DIGITS = 40
#: a reference farther than this many propagated standard deviations from the simulated truth fails the build
TRUTH_SIGMAS = 5.0
SENSITIVITY_DIGITS = 6


@dataclass(frozen=True)
class ScanDesign:
    """One scan of one sphere target.

    Attributes
    ----------
    radius : float
        Target radius R in mm.
    range_m : float
        Distance D from the scanner to the centre, in metres.
    azimuth_deg, elevation_deg : float
        Direction of the centre seen from the scanner.
    points_per_revolution : int
        N: the angular step is 2π/N on both axes.
    noise_mm : float
        Standard deviation σ of the range noise, in mm.
    max_incidence_deg : float
        Returns beyond this angle of incidence on the sphere are lost.
    range_decimals, angle_decimals : int
        Places the recorded ranges (mm) and angles (radians) are rounded to.
    seed : int
        Seed of the range noise.
    """

    radius: float
    range_m: float
    azimuth_deg: float
    elevation_deg: float
    points_per_revolution: int
    noise_mm: float
    max_incidence_deg: float = 75.0
    range_decimals: int = 4
    angle_decimals: int = 10
    seed: int = 0

    def validate(self) -> None:
        """Raise InputError with one sentence for an impossible scan."""
        if not 0 < self.radius:
            raise InputError(f"the target radius must be positive, got {self.radius!r}")
        if not self.range_m * 1000 >= 3 * self.radius:
            raise InputError(f"the target must be at least three radii from the scanner, got {self.range_m!r} m "
                             f"for a radius of {self.radius!r} mm")
        if not -60 <= self.elevation_deg <= 60:
            raise InputError(f"the target's elevation must be within ±60 degrees, got {self.elevation_deg!r}")
        if not isinstance(self.points_per_revolution, int) or self.points_per_revolution < 360:
            raise InputError(f"points per revolution must be an integer of at least 360, got {self.points_per_revolution!r}")
        if not 0 < self.noise_mm < self.radius / 10:
            raise InputError(f"the range noise must be positive and under a tenth of the radius, got {self.noise_mm!r}")
        if not 10 <= self.max_incidence_deg <= 85:
            raise InputError(f"the largest angle of incidence must be from 10 to 85 degrees, got {self.max_incidence_deg!r}")

    @property
    def step(self) -> float:
        """The angular step 2π/N in radians (float64, for planning only)."""
        return 2 * math.pi / self.points_per_revolution

    def expected_points(self) -> float:
        """About how many rays the scanner's grid puts on the visible cap."""
        alpha = math.asin(self.radius / (self.range_m * 1000))
        cap = math.sin(math.radians(self.max_incidence_deg)) ** 2   # the kept part of the target's disc
        # azimuth columns close up as cos(elevation): the grid is denser there
        return math.pi * (alpha / self.step) ** 2 * cap / math.cos(math.radians(self.elevation_deg))

    def to_dict(self) -> dict:
        return {"kind": "scanned sphere target", **asdict(self)}

    @classmethod
    def from_dict(cls, doc: dict) -> "ScanDesign":
        """The design recorded in a document (extra keys of the document are ignored)."""
        kw = {}
        for f in fields(cls):
            if f.name in doc:
                kw[f.name] = int(doc[f.name]) if f.type in ("int", int) else float(doc[f.name])
        return cls(**kw)


def _centre(design: ScanDesign):
    D = mp.mpf(repr(design.range_m)) * 1000
    az = mp.radians(mp.mpf(repr(design.azimuth_deg)))
    el = mp.radians(mp.mpf(repr(design.elevation_deg)))
    return [D * mp.cos(az) * mp.cos(el), D * mp.sin(az) * mp.cos(el), D * mp.sin(el)]


def simulate(design: ScanDesign):
    """The recorded rows ``[d, φ, θ]`` as decimal strings and the true centre and radius (mpf).

    Rows are in scan order: by azimuth column, then by elevation.
    """
    design.validate()
    rng = np.random.default_rng(design.seed)
    with mp.workdps(SCAN_DIGITS):
        U = _centre(design)
        R = mp.mpf(repr(design.radius))
        UU = mp.fsum(u * u for u in U)
        step = 2 * mp.pi / design.points_per_revolution
        alpha = mp.asin(R / mp.sqrt(UU))
        az0 = mp.atan2(U[1], U[0])
        el0 = mp.asin(U[2] / mp.sqrt(UU))
        cos_lim = mp.cos(mp.radians(mp.mpf(repr(design.max_incidence_deg))))
        # the grid's columns and rows that can meet the target (a margin of one step)
        k_lo = int(mp.floor((el0 - alpha) / step)) - 1
        k_hi = int(mp.ceil((el0 + alpha) / step)) + 1
        half_az = mp.asin(min(mp.mpf(1), mp.sin(alpha) / mp.cos(max(abs(el0 - alpha), abs(el0 + alpha)))))
        j_lo = int(mp.floor((az0 - half_az) / step)) - 1
        j_hi = int(mp.ceil((az0 + half_az) / step)) + 1
        kept = []
        for j in range(j_lo, j_hi + 1):
            phi = (j % design.points_per_revolution) * step      # azimuths as the scanner reports them, in [0, 2π)
            cphi, sphi = mp.cos(phi), mp.sin(phi)
            for k in range(k_lo, k_hi + 1):
                theta = k * step
                ct = mp.cos(theta)
                A = (cphi * ct, sphi * ct, mp.sin(theta))
                p = mp.fsum(u * a for u, a in zip(U, A))
                q2 = UU - p * p
                if q2 >= R * R:
                    continue
                w = mp.sqrt(R * R - q2)
                if w < R * cos_lim:   # incidence acos(w/R) beyond the limit: no return
                    continue
                kept.append((p - w, phi, theta))
        if len(kept) < 4:
            raise InputError(f"the scanner's grid puts only {len(kept)} rays on the target; a sphere needs 4")
        noise = rng.standard_normal(len(kept))
        sigma = mp.mpf(repr(design.noise_mm))
        rows = []
        for (d, phi, theta), e in zip(kept, noise):
            rows.append([fixed(d + sigma * mp.mpf(float(e)), design.range_decimals),
                         fixed(phi, design.angle_decimals), fixed(theta, design.angle_decimals)])
        truth = {"center": U, "radius": R}
    return rows, truth


def _sensitivity_rows(result, rows) -> dict:
    """∂(centre, radius)/∂(d_i, φ_i, θ_i) at the reference, per point (computed in MPFR, 6 significant digits)."""
    feat = result.internal["feature"]
    chart = result.internal["chart"]
    q_mp = result.internal["q"]
    _, _, exact_rows, _ = prepare_points(rows, feat.dim, centre=False)
    Sc = sensitivity.canonical_sensitivities(feat, q_mp, chart, exact_rows)      # n × c × 3
    fmt = f"{{:.{SENSITIVITY_DIGITS - 1}e}}"
    return {
        "parameters": list(sensitivity.canonical_names(feat)),
        "with_respect_to": ["d", "phi", "theta"],
        "units": "mm per mm for d; mm per radian for phi and theta",
        "note": "implicit differentiation at the reference (seed 000 §2.2) in 128-bit arithmetic, rounded; not certified",
        "rows": [[[fmt.format(x) for x in Sc[i, c]] for c in range(Sc.shape[1])] for i in range(Sc.shape[0])],
    }


def _truth_check(result, truth, id_):
    """Raise GenerationError when the reference is implausibly far from the simulated truth."""
    cov = np.array(result.covariance, float)
    with mp.workdps(SCAN_DIGITS):
        ref = [mp.mpf(x) for x in result.parameters["center"]] + [mp.mpf(result.parameters["radius"])]
        tru = list(truth["center"]) + [truth["radius"]]
        devs = [float(a - b) for a, b in zip(ref, tru)]
    worst = 0.0
    for i, dev in enumerate(devs):
        s = math.sqrt(cov[i, i])
        worst = max(worst, abs(dev) / s)
    if not worst <= TRUTH_SIGMAS:
        raise GenerationError(f"dataset {id_}: the reference is {worst:.3g} standard deviations from the simulated "
                              f"truth (more than {TRUTH_SIGMAS:g})")
    return devs, worst


@exclusive_precision
def scan_document(design: ScanDesign, *, id: str, suite: str, difficulty: str, criterion: str,
                  companion: str | None = None, digits: int = 30) -> dict:
    """Simulate, fit by ``criterion`` (directional or orthogonal) on the polar rows, check, and document."""
    from .dataset_file import document, reference_record

    rows, truth = simulate(design)
    result = fit("sphere", rows, criterion=criterion, coordinates="polar", digits=digits, sigma=design.noise_mm)
    if result.status != "certified":
        raise GenerationError(f"dataset {id}: the reference fit is {result.status} ({result.message})")
    devs, worst = _truth_check(result, truth, id)
    ref = reference_record(result, frame_origin=["0", "0", "0"])
    ref["sensitivities"] = _sensitivity_rows(result, rows)
    with mp.workdps(SCAN_DIGITS):
        true_params = {"center": [fixed(c, 30) for c in truth["center"]], "radius": fixed(truth["radius"], 30)}
    design_doc = design.to_dict()
    design_doc.update({
        "generator": "reference.datasets.scanned (simulated scan of a sphere target)",
        "generator_version": GENERATOR_VERSION,
        "angular_step_rad": mp.nstr(2 * mp.pi / design.points_per_revolution, 20),
        "true_parameters": true_params,
        "truth_deviation_in_sigmas": f"{worst:.3f}",
    })
    if companion is not None:
        design_doc["companion"] = companion
    other = "orthogonal" if criterion == "directional" else "directional"
    cap = math.degrees(2 * math.asin(design.radius / (design.range_m * 1000)))
    description = (
        f"{len(rows)} range readings d φ θ (mm, radians) of a sphere target of radius {design.radius:g} mm "
        f"{design.range_m:g} m from a scanner at the origin, {design.points_per_revolution} points per revolution, "
        f"range noise {design.noise_mm:g} mm, returns up to {design.max_incidence_deg:g} degrees of incidence "
        f"(the target subtends {cap:.3g} degrees); reference by the {criterion} criterion"
        + (f", the {other} one in {companion}" if companion else "") + "."
    )
    return document(id, suite, result, rows, difficulty=difficulty, description=description, design=design_doc,
                    reference=ref, coordinates="polar")
