"""The comparison measures, written once over two arithmetics.

The same formulas run in mpmath floating point (``Arith(mp)``) for the reported
values and in mpmath interval arithmetic (``Arith(iv)``) over boxes of
parameters for the guaranteed bounds (:mod:`reference.compare.uncertainty`).

All positions are in a frame centred on an exact decimal origin ``c0`` near the
data centroid (the shift is done exactly, in decimals, before any rounding), so
that the interval evaluation does not lose width to cancellation far from the
origin.

Measures (docs/conventions.md, "Comparison measures"), with unit directions
:math:`\\hat n = n/\\lVert n\\rVert`:

* ``separation`` of centres: :math:`\\lVert c_T - c_R\\rVert`.
* ``separation`` of axes (lines, cylinders, cones): with the axial positions
  :math:`t_i = (p_i - a_R)\\cdot\\hat n_R` of the points on axis R,

  .. math:: \\max_{t\\in[\\min t_i,\\,\\max t_i]}
            \\lVert (a_R + t\\hat n_R - a_T)\\times\\hat n_T\\rVert .

  The distance is the norm of an affine function of t, hence convex in t, and
  its maximum over the interval is taken at an endpoint.
* ``separation`` of planes: with the feet :math:`f_i = p_i - ((p_i-a_R)\\cdot
  \\hat n_R)\\hat n_R` of the points on R, the distance from :math:`f_i` along
  :math:`\\hat n_R` to plane T is :math:`|(f_i - a_T)\\cdot n_T / (\\hat n_R\\cdot
  n_T)|`; the measure is its maximum over the points.
* ``tilt``: :math:`\\operatorname{atan2}(\\lVert n_R\\times n_T\\rVert,
  |n_R\\cdot n_T|)` in [0, π/2] for free signs; without the absolute value, in
  [0, π], for the oriented cone axis.  atan2 is accurate for small and for
  right angles alike, where acos and asin are not.
* ``radius_difference``: :math:`r_T - r_R`; for cones the radii at the axial
  position of the data centroid g on each axis,
  :math:`r(t) = r_a + ((g - a)\\cdot\\hat n)\\tan(\\alpha/2)`.
* ``minor_radius_difference`` (torus), ``apex_angle_difference`` (cone,
  full angle T − R in radians).
* ``separation`` of paraboloids: the largest vertical distance between the
  surfaces over the data's (x, y) bounding box, exact in rationals
  (:mod:`reference.compare.algebraic`, which scores the paraboloid and the
  other exact criteria of seed 002).

References
----------
docs/conventions.md, "Comparison measures"; seed 001, §2 (an axis as a point and a direction, any
point on it serving); seed 002, §4 and §7–8 (orthogonal distances to lines,
planes, cylinders, cones).
"""
from __future__ import annotations

from decimal import Decimal

from mpmath import iv, libmp

from ..numerics.arith import iv_hi, iv_lo
from ..errors import InputError
from ..numerics.numbers import shown
from .enclose import axial_offset, intersect, unit_box
from .interval import GIV, GIV_CONTEXT, giv

__all__ = ["Arith", "MEASURES", "LENGTH", "ANGLE", "geometry", "measures", "distances", "objective", "polar_points",
           "centred_points", "axial_positions", "axis_separation", "plane_separations", "plane_feet",
           "reference_parts", "submission_parts"]

LENGTH = "length"
ANGLE = "angle"

# feature -> the measures it reports, in order, with their kind
MEASURES = {
    "sphere": ("separation", "radius_difference"),
    "circle2d": ("separation", "radius_difference"),
    "circle3d": ("separation", "tilt", "radius_difference"),
    "torus": ("separation", "tilt", "radius_difference", "minor_radius_difference"),
    "line2d": ("separation", "tilt"),
    "line3d": ("separation", "tilt"),
    "plane": ("separation", "tilt"),
    "cylinder": ("separation", "tilt", "radius_difference"),
    "cone": ("separation", "tilt", "radius_difference", "apex_angle_difference"),
    # the largest vertical separation over the data's (x, y) bounding box (scored in .algebraic)
    "paraboloid": ("separation",),
}
KIND = {"separation": LENGTH, "radius_difference": LENGTH, "minor_radius_difference": LENGTH,
        "tilt": ANGLE, "apex_angle_difference": ANGLE}
_SEPARATION = {"sphere": "centre", "circle2d": "centre", "circle3d": "centre", "torus": "centre",
               "line2d": "axis", "line3d": "axis", "cylinder": "axis", "cone": "axis", "plane": "plane"}


class VectorAlgebra:
    """Small vector algebra on lists of scalars, for any arithmetic with ``sqrt``."""

    @staticmethod
    def dot(u, v):
        s = u[0] * v[0]
        for a, b in zip(u[1:], v[1:]):
            s = s + a * b
        return s

    def norm(self, u):
        s = u[0] ** 2
        for a in u[1:]:
            s = s + a**2   # squares, not products, keep intervals non-negative
        return self.sqrt(s)

    def cross_norm(self, u, v):
        """‖u × v‖ (3D) or |u₀v₁ − u₁v₀| (2D)."""
        if len(u) == 2:
            return abs(u[0] * v[1] - u[1] * v[0])
        return self.norm([u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]])

    def unit(self, u):
        n = self.norm(u)
        return [x / n for x in u]


class Arith(VectorAlgebra):
    """mpmath floating point or interval arithmetic behind one small interface.

    ``ctx`` is ``mpmath.mp``, ``mpmath.iv``, or :data:`.interval.GIV_CONTEXT` (``mpmath.iv``'s arithmetic, the
    same endpoints, on MPFR numbers: what the comparison uses for its enclosures).
    """

    def __init__(self, ctx):
        self.ctx = ctx
        self.interval = ctx is iv or getattr(ctx, "interval", False) is True
        self.fast = ctx is GIV_CONTEXT

    def num(self, d) -> object:
        """An exact decimal: rounded to nearest (mp) or enclosed (iv)."""
        if isinstance(d, Decimal) and d.is_finite():
            p, q = d.as_integer_ratio()
            if self.interval:
                prec = self.ctx.prec
                return self.ctx.make_mpf((_rational(p, q, prec, libmp.round_floor),
                                          _rational(p, q, prec, libmp.round_ceiling)))
            prec, rounding = self.ctx._prec_rounding
            return self.ctx.make_mpf(_rational(p, q, prec, rounding))
        return self.ctx.mpf(str(d))

    def box(self, d: Decimal, h: Decimal):
        """The interval [d − h, d + h] (outward rounded); its midpoint in mp."""
        if not self.interval or h == 0:
            return self.num(d)
        lo, hi = _exact_sub(d, h), _exact_sub(d, -h)
        prec = self.ctx.prec
        return self.ctx.make_mpf((_rational(*lo.as_integer_ratio(), prec, libmp.round_floor),
                                  _rational(*hi.as_integer_ratio(), prec, libmp.round_ceiling)))

    def sqrt(self, x):
        return self.ctx.sqrt(x)

    def atan2(self, y, x):
        return self.ctx.atan2(y, x)

    def tan(self, x):
        return self.ctx.tan(x)

    def cos(self, x):
        return self.ctx.cos(x)

    def sin(self, x):
        return self.ctx.sin(x)

    @property
    def pi(self):
        return self.ctx.pi

    def max(self, xs):
        xs = list(xs)
        if not self.interval:
            return max(xs)
        if self.fast:       # the same exact endpoints as below
            gs = [giv(x) for x in xs]
            return GIV(max(g.lo for g in gs), max(g.hi for g in gs))
        return iv.mpf([max(iv_lo(x) for x in xs), max(iv_hi(x) for x in xs)])

    def min(self, xs):
        xs = list(xs)
        if not self.interval:
            return min(xs)
        if self.fast:
            gs = [giv(x) for x in xs]
            return GIV(min(g.lo for g in gs), min(g.hi for g in gs))
        return iv.mpf([min(iv_lo(x) for x in xs), min(iv_hi(x) for x in xs)])



def _rational(p: int, q: int, prec: int, rounding):
    """p/q rounded once in the given direction (what mpmath's decimal-string conversion does, without the string)."""
    if q == 1:
        return libmp.from_int(p, prec, rounding)
    return libmp.from_rational(p, q, prec, rounding)


def _sub(u, v):
    return [a - b for a, b in zip(u, v)]



def geometry(parsed, B: Arith, c0, boxed: bool, memo: dict | None = None) -> dict:
    """The feature's geometry in the centred frame, from parsed parameters.

    Returns ``pos`` (centre or axis point), ``dir`` (direction or normal, any
    length, or None), ``r`` (radius; for a cone at ``pos``), ``rminor``
    (torus) and ``half`` (a cone's half apex angle in radians).  With
    ``boxed`` every written value is the interval of its half-width, and every
    conversion (diameter, NIST distance, degrees) is done in that arithmetic,
    so the geometry encloses every parameter set the box allows; a boxed
    direction whose half-widths differ by more than 10× is the enclosure of
    its unit vector over the box (:func:`.enclose.unit_box`, a mean-value
    form), which every measure may use for it since they depend on a
    direction only through its unit vector.

    ``memo``: a dict kept for the geometries of one comparison, in which each written number's conversion (and a
    direction's unit-vector enclosure) is made once for all of them; the same operations on the same numbers.
    """
    v, hw = parsed.values, parsed.halfwidths
    kind = (B.interval, getattr(B, "fast", False))

    def conv(x, h, shift=None):
        """B.box(x − shift, h), i.e. B.num(x − shift) for h = 0."""
        key = (kind, x, h, shift)
        if memo is not None:
            hit = memo.get(key)
            if hit is not None:
                return hit
        if shift is not None:
            x = _exact_sub(x, shift)
        out = B.box(x, h) if h else B.num(x)
        if memo is not None:
            memo[key] = out
        return out

    def get(name, shift=None):
        val, h = v[name], hw[name]
        if isinstance(val, list):
            return [conv(x, hx if boxed else 0, None if shift is None else shift[i])
                    for i, (x, hx) in enumerate(zip(val, h))]
        return conv(val, h if boxed else 0)

    g = {"dir": None, "r": None, "rminor": None, "half": None}
    names = set(parsed.names)
    for pos in ("center", "point", "apex"):
        if pos in names:
            g["pos"] = get(pos, c0)
    for d in ("direction", "normal"):
        if d in names:
            g["dir"] = get(d)
            if boxed and B.interval:
                # the written axis (thin) and the raw box of the direction, for mean-value forms (enclose.py)
                pos_name = next(p for p in ("center", "point", "apex") if p in names)
                g["mvf"] = {"pos0": [conv(x, 0, c) for x, c in zip(v[pos_name], c0)],
                            "dir0": [conv(x, 0) for x in v[d]], "dir_box": list(g["dir"])}
            if boxed and B.interval and _anisotropic(hw[d]):
                # the unit vector's mean-value enclosure: the components' correlation through the norm is kept
                # (a box alike in every component loses nothing to it, and its raw intervals are as tight)
                key = ("unit-box", kind, tuple(v[d]), tuple(hw[d]))
                hit = None if memo is None else memo.get(key)
                if hit is None:
                    hit = unit_box([conv(x, 0) for x in v[d]], g["dir"])
                    if memo is not None:
                        memo[key] = hit
                g["dir"] = list(hit)
    if "apex_angle_deg" in names:
        g["half"] = get("apex_angle_deg") * B.pi / 360
    if "radius" in names:
        g["r"] = get("radius")
    elif "diameter" in names:
        g["r"] = get("diameter") / 2
    elif "distance" in names:
        g["r"] = get("distance") / B.cos(g["half"])
    elif "apex" in names:
        g["r"] = B.num(0)
    if "major_radius" in names:
        g["r"] = get("major_radius")
        g["rminor"] = get("minor_radius")
    if parsed.feature == "cone" and parsed.convention == "tracim":
        g["dir"] = [-x for x in g["dir"]]
        if "mvf" in g:
            g["mvf"] = {**g["mvf"], "dir0": [-x for x in g["mvf"]["dir0"]],
                        "dir_box": [-x for x in g["mvf"]["dir_box"]]}
    return g


def _anisotropic(h) -> bool:
    """Whether a direction's half-widths differ by more than a factor of 10 (one long axis, or a zero one)."""
    lo, hi = min(h), max(h)
    return hi > 0 and hi > 10 * lo


def _exact_sub(x: Decimal, c: Decimal) -> Decimal:
    from decimal import Inexact, localcontext

    with localcontext() as ctx:
        # enough for any two numbers to_decimal accepts (1000 digits, magnitudes 1e-400 to 1e100) and their bounds
        ctx.prec = 3000
        ctx.traps[Inexact] = True
        try:
            return x - c
        except Inexact:
            raise InputError(f"the value {shown(x)} has too many digits to be compared exactly") from None


def centred_points(dec, c0, B: Arith):
    """The data points minus ``c0`` (exact decimals, then rounded or enclosed)."""
    return [[B.num(_exact_sub(x, c)) for x, c in zip(p, c0)] for p in dec]


def _centroid(pts, B):
    n = len(pts)
    s = list(pts[0])
    for p in pts[1:]:
        s = [a + b for a, b in zip(s, p)]
    return [a / n for a in s]


def axial_positions(R: dict, pts, B: Arith) -> list:
    """t_i = (p_i − a_R)·n̂_R, the positions of the points along axis R."""
    nR = B.unit(R["dir"])
    return [B.dot(_sub(p, R["pos"]), nR) for p in pts]


def axis_separation(R: dict, T: dict, tmin, tmax, B: Arith, nR=None, nT=None):
    """max over t ∈ {tmin, tmax} of ‖(a_R + t n̂_R − a_T) × n̂_T‖ (convex in t: the ends of the extent suffice).

    ``nR``, ``nT``: n̂_R, n̂_T when already computed (:func:`reference_parts`, :func:`submission_parts`).
    """
    nR = B.unit(R["dir"]) if nR is None else nR
    nT = B.unit(T["dir"]) if nT is None else nT

    def dist(t):
        w = [a + t * n - b for a, n, b in zip(R["pos"], nR, T["pos"])]
        return B.cross_norm(w, nT)

    return B.max([dist(tmin), dist(tmax)])


def plane_feet(R: dict, pts, B: Arith, nR=None) -> list:
    """The feet f_i = p_i − ((p_i − a_R)·n̂_R) n̂_R of the points on plane R."""
    nR = B.unit(R["dir"]) if nR is None else nR
    feet = []
    for p in pts:
        u = _sub(p, R["pos"])
        h = B.dot(u, nR)
        feet.append([x - h * n for x, n in zip(p, nR)])
    return feet


def plane_separations(R: dict, T: dict, pts, B: Arith, *, nR=None, feet=None):
    """|(f_i − a_T)·n_T / (n̂_R·n_T)| at the feet f_i of the points on R; None when the denominator is 0 (mp).

    ``nR`` and ``feet`` (of ``pts``): the reference's side when already computed (:func:`reference_parts`).
    """
    nR = B.unit(R["dir"]) if nR is None else nR
    den = B.dot(nR, T["dir"])
    if not B.interval and den == 0:
        return None
    if feet is None:
        feet = plane_feet(R, pts, B, nR)
    return [abs(B.dot(_sub(f, T["pos"]), T["dir"]) / den) for f in feet]


def _radius_at(G: dict, g, B: Arith):
    """A cone's radius at the point g's axial position: r + ((g − a)·n̂) tan(half)."""
    n = B.unit(G["dir"])
    offset = B.dot(_sub(g, G["pos"]), n)
    if B.interval and G.get("mvf"):
        # the axial offset of the centroid by its mean-value form too, which keeps the direction's
        # components correlated (enclose.axial_offset); both enclose it
        f = G["mvf"]
        mvf = axial_offset(_sub(g, G["pos"]), _sub(g, f["pos0"]), f["dir_box"], f["dir0"])
        if mvf is not None:
            offset = intersect(offset, mvf)
    return G["r"] + offset * B.tan(G["half"])


def reference_parts(feature: str, R: dict, pts, B: Arith, *, centroid=None) -> dict:
    """What :func:`measures` computes from the reference and the points alone, for reuse with many submissions.

    ``{"nR": n̂_R, "extent": (t_min, t_max) over pts (axes), "feet": the feet of pts (planes), "radius_at": the
    cone's radius at the centroid}``, each computed exactly as :func:`measures` computes it, so that
    ``measures(..., parts=reference_parts(...))`` returns the same numbers.
    """
    parts = {}
    kind = _SEPARATION[feature]
    if R["dir"] is not None:
        parts["nR"] = B.unit(R["dir"])
    if kind == "axis" and pts:
        ts = axial_positions(R, pts, B)
        parts["extent"] = (B.min(ts), B.max(ts))
    elif kind == "plane" and pts:
        parts["feet"] = plane_feet(R, pts, B, parts["nR"])
    if feature == "cone":
        parts["radius_at"] = _radius_at(R, centroid if centroid is not None else _centroid(pts, B), B)
    return parts


def submission_parts(feature: str, T: dict, B: Arith, *, centroid=None) -> dict:
    """What :func:`measures` computes from the submission alone (n̂_T for axes, a cone's radius at the centroid),
    for one submission measured against many references (the noise propagation's sigma points)."""
    parts = {}
    if _SEPARATION[feature] == "axis":
        parts["nT"] = B.unit(T["dir"])
    if feature == "cone" and centroid is not None:
        parts["radius_at"] = _radius_at(T, centroid, B)
    return parts


def measures(feature: str, R: dict, T: dict, pts, B: Arith, *, centroid=None, separation=None,
             parts=None, tparts=None) -> dict:
    """Every measure of ``feature`` for reference R and test T over points ``pts``.

    ``pts`` need only hold the points that can attain the maxima over the data
    (:mod:`reference.compare.screen`) when the cone's ``centroid`` (of all the
    points) is given; a ``separation`` computed elsewhere is taken as it is;
    ``parts`` is :func:`reference_parts` of the same R, pts, arithmetic and
    centroid (the reference's side, made once for many submissions), ``tparts``
    :func:`submission_parts` of the same T, arithmetic and centroid.
    """
    out = {}
    kind = _SEPARATION[feature]
    parts = parts or {}
    tparts = tparts or {}
    nR = parts.get("nR")
    if separation is not None:
        out["separation"] = separation
    elif kind == "centre":
        out["separation"] = B.norm(_sub(T["pos"], R["pos"]))
    elif kind == "axis":
        if "extent" in parts:
            tmin, tmax = parts["extent"]
        else:
            ts = axial_positions(R, pts, B)
            tmin, tmax = B.min(ts), B.max(ts)
        out["separation"] = axis_separation(R, T, tmin, tmax, B, nR, tparts.get("nT"))
    else:
        seps = plane_separations(R, T, pts, B, nR=nR, feet=parts.get("feet"))
        if seps is None:
            # T's normal is perpendicular to R's: along R's normal T is never reached
            out["separation"] = B.ctx.inf
        elif seps:
            out["separation"] = B.max(seps)
    if R["dir"] is not None:
        s = B.cross_norm(R["dir"], T["dir"])
        c = B.dot(R["dir"], T["dir"])
        out["tilt"] = B.atan2(s, c if feature == "cone" else abs(c))
    if feature == "cone":
        g = centroid if centroid is not None else _centroid(pts, B)
        r_ref = parts["radius_at"] if "radius_at" in parts else _radius_at(R, g, B)
        r_sub = tparts["radius_at"] if "radius_at" in tparts else _radius_at(T, g, B)
        out["radius_difference"] = r_sub - r_ref
        out["apex_angle_difference"] = 2 * (T["half"] - R["half"])
    elif R["r"] is not None:
        out["radius_difference"] = T["r"] - R["r"]
    if R["rminor"] is not None:
        out["minor_radius_difference"] = T["rminor"] - R["rminor"]
    return out


def polar_points(dec, B: Arith):
    """Cartesian points of range rows (d, φ, θ): d·(cos φ cos θ, sin φ cos θ, sin θ), θ from the x-y plane."""
    out = []
    for d, phi, theta in dec:
        d, phi, theta = B.num(d), B.num(phi), B.num(theta)
        ct = B.cos(theta)
        out.append([d * B.cos(phi) * ct, d * B.sin(phi) * ct, d * B.sin(theta)])
    return out


def _directional(G, pts, B, origin):
    """Errors along each point's scan ray from a scanner at ``origin`` (seed 000, eq. 3.1.3–3.1.4).

    With A the unit ray toward the point, d its range, p = U·A, V = U − pA,
    q = ‖V‖ for the centre U seen from the scanner: a ray that hits the sphere
    (q < R) has the error p − √(R² − q²) − d; one that misses has the distance
    √((p − d)² + (q − R)²) from the point to the sphere's nearest point to the ray.
    """
    U = _sub(G["pos"], origin)
    R = G["r"]
    out = []
    for x in pts:
        w = _sub(x, origin)
        d = B.norm(w)
        A = [c / d for c in w]
        p = B.dot(U, A)
        q = B.norm([u - p * a for u, a in zip(U, A)])
        if q < R:
            out.append(p - B.sqrt(R**2 - q**2) - d)
        else:
            out.append(B.sqrt((p - d) ** 2 + (q - R) ** 2))
    return out


def distances(feature: str, G: dict, pts, B: Arith, criterion: str = "orthogonal", origin=None):
    """Signed (or unsigned) distances from the points to the feature under ``criterion``.

    Orthogonal distances by default; for ``criterion="projected"`` (3D circle,
    NIST's two-stage fit) the pair (plane distances, in-plane circle
    residuals); for ``"directional"`` (sphere, range data) the errors along the
    scan rays from ``origin`` (the data frame's origin in centred coordinates).
    Evaluated in floating point only (the branch test of the directional error
    is not an interval operation).
    """
    if criterion == "directional":
        return _directional(G, pts, B, origin)
    a, n = G["pos"], G["dir"]
    nh = B.unit(n) if n is not None else None
    out, out2 = [], []
    for p in pts:
        u = _sub(p, a)
        if nh is None:
            out.append(B.norm(u) - G["r"] if G["r"] is not None else B.norm(u))
            continue
        h = B.dot(u, nh)
        rho = B.cross_norm(u, nh)
        if feature in ("line2d", "line3d"):
            out.append(rho)
        elif feature == "plane":
            out.append(h)
        elif feature == "cylinder":
            out.append(rho - G["r"])
        elif feature == "cone":
            # distance to the generator line in the (h, ρ) half-plane
            cb, sb = B.cos(G["half"]), B.sin(G["half"])
            out.append(rho * cb - h * sb - G["r"] * cb)
        elif feature == "circle3d" and criterion == "projected":
            out.append(h)
            out2.append(rho - G["r"])
        elif feature == "circle3d":
            out.append(B.sqrt(h**2 + (rho - G["r"]) ** 2))
        elif feature == "torus":
            out.append(B.sqrt(h**2 + (rho - G["r"]) ** 2) - G["rminor"])
    if feature == "circle3d" and criterion == "projected":
        return out, out2
    return out


def objective(feature: str, G: dict, pts, B: Arith, criterion: str = "orthogonal", origin=None):
    """Σ d² (a tuple of the two stages' sums for the projected 3D circle)."""
    d = distances(feature, G, pts, B, criterion, origin)
    if isinstance(d, tuple):
        return tuple(sum(x**2 for x in part) for part in d)
    return sum(x**2 for x in d)
