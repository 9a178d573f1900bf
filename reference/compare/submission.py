"""Reading a submitted fit (or a reference) into exact decimals with quantization boxes.

A submission is ``{"feature": ..., "parameters": {...}, "convention": ...}``.
Every number may be a JSON number, a Python ``Decimal`` (what ``json`` gives with
``parse_float=Decimal``, keeping the digits as written) or a decimal string.

Quantization (:func:`quantization`).  **A JSON number is a binary64 value**
(RFC 8259 §6: what every serializer means by it, written in its shortest
round-trip form): it is read as the double f it denotes, exactly, and the
unrounded result lies within half an ulp of f, however few digits the repr has — ``1.0``
is 1 ± 2⁻⁵³, not 1 ± 0.05, and ``[0, 0, 1]`` is a normal known to about 1e-16.
A JSON number (a :class:`reference.numerics.numbers.JSONNumber`), a Python ``float``
and a Python ``int`` count so.  A number with more than 17 significant digits
is not a double's repr, nor is one outside the doubles' range: it counts at
its written digits, as a **decimal string** (or a plain ``Decimal``) does — a
value written with its last digit in the place ``10**e`` is known to
``±5·10**(e-1)``.  A submission says otherwise with ``"numbers"``:
``"binary64"`` reads its strings as doubles too (NIST ``.fit`` files, CSV
exports of doubles), ``"decimal"`` reads everything at its written digits.
The reference's own values carry their certified bounds instead.

Accepted representations (all give the same geometry, :func:`geometry`):

=============  ==============================================================
feature        parameters
=============  ==============================================================
sphere         ``center``, ``radius`` or ``diameter``
circle2d       ``center`` (2), ``radius`` or ``diameter``
circle3d       ``center``, ``normal``, ``radius`` or ``diameter``
line2d/line3d  ``point``, ``direction``
plane          ``point``, ``normal``; or ``coefficients`` [a, b, c, d] of
               a·x + b·y + c·z + d = 0 (open3d, pyransac3d), converted to
               ``normal`` (a, b, c) and ``point`` −d·(a, b, c)/(a² + b² + c²)
               enclosed over the coefficients' box (:func:`_plane_from_coefficients`)
cylinder       ``point``, ``direction``, ``radius`` or ``diameter``
cone           ``point``, ``direction``, ``apex_angle_deg`` and either
               ``radius`` (of the cross-section at ``point``) or ``distance``
               (NIST ``.fit`` line 7: orthogonal distance from ``point`` to the
               surface, = radius · cos(half angle)); or ``apex``, ``direction``,
               ``apex_angle_deg``
torus          ``center``, ``normal``, ``major_radius``, ``minor_radius``
=============  ==============================================================

A cone's direction points toward increasing radius, unless the document says
``"convention": "tracim"`` (TraCIM gives the axis toward the apex, i.e. toward
decreasing radius).  Any axis point, either sign of a free direction and any
nonzero length are accepted.

References
----------
docs/conventions.md, "Features and their canonical parameters" and "Accepted alternative forms";
datasets/nist-pairs/README.md (the ``.fit`` layouts).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from decimal import Decimal

import math

from ..errors import InputError, a_or_an
from ..numerics.numbers import JSONNumber, shown, to_decimal

__all__ = ["FEATURE_SPECS", "CANONICAL", "Parsed", "half_ulp", "quantization", "read_as", "read_value", "NUMBERS", "parse_parameters", "parse_submission", "parse_reference",
           "submission_from_nist"]

CONVENTIONS = ("fitref", "tracim")
#: How a submission's numbers are read: None (JSON numbers as binary64, strings at their written digits),
#: "binary64" (strings too) or "decimal" (everything at its written digits).
NUMBERS = ("binary64", "decimal")
# the most significant digits of a double's repr (17 always suffice to round-trip)
_DOUBLE_DIGITS = 17

# feature -> (dimension, vector entries, alternatives: list of (required names, optional names))
# Each alternative is a set of names that together give the geometry.
_VEC = {"center", "point", "apex", "direction", "normal"}

FEATURE_SPECS = {
    "sphere": (3, [("center", "radius"), ("center", "diameter")]),
    "circle2d": (2, [("center", "radius"), ("center", "diameter")]),
    "circle3d": (3, [("center", "normal", "radius"), ("center", "normal", "diameter")]),
    "line2d": (2, [("point", "direction")]),
    "line3d": (3, [("point", "direction")]),
    "plane": (3, [("point", "normal"), ("coefficients",)]),
    "cylinder": (3, [("point", "direction", "radius"), ("point", "direction", "diameter")]),
    "cone": (3, [("point", "direction", "radius", "apex_angle_deg"),
                 ("point", "direction", "distance", "apex_angle_deg"),
                 ("apex", "direction", "apex_angle_deg")]),
    "torus": (3, [("center", "normal", "major_radius", "minor_radius")]),
    # z = p1 x² + p2 xy + p3 y² + p4 x + p5 y + p6 (read by reference/compare/algebraic.py)
    "paraboloid": (3, [("coefficients",)]),
    # seed 002 §6.1 (read by reference/compare/quadric.py): axes = the three principal directions' rows, 9 numbers
    "ellipse": (2, [("center", "semi_axes", "axis")]),
    "ellipsoid": (3, [("center", "semi_axes", "axes")]),
}

# The canonical names (docs/conventions.md) are each feature's first alternative.
CANONICAL = {f: spec[1][0] for f, spec in FEATURE_SPECS.items()}

_NONNEGATIVE = ("radius", "diameter", "distance", "major_radius", "minor_radius")
_DIRECTIONS = ("direction", "normal")


def half_ulp(d: Decimal) -> Decimal:
    """Half a unit in the last written place of ``d``: ``5·10**(exponent-1)``."""
    return Decimal(5).scaleb(d.as_tuple().exponent - 1)


def _up2(x: Decimal) -> Decimal:
    """``x`` > 0 rounded up to two significant digits (a short, still rigorous half-width)."""
    from decimal import ROUND_CEILING, localcontext

    with localcontext() as ctx:
        ctx.prec = 2
        ctx.rounding = ROUND_CEILING
        return +x


def binary64_halfwidth(d: Decimal):
    """The half-width of ``d`` read as the double it denotes, or None when ``d`` is no double's repr.

    With f = float(d) (round to nearest), the unrounded value lies within
    half an ulp of f; d itself is |d − f| from f.  So |x − d| ≤ |d − f| + ulp(f)/2
    (the larger of the two half-gaps at a power of two; for f = 0 half the
    smallest subnormal), rounded up to two digits.  None for more than 17
    significant digits, an overflow, or a nonzero d that rounds to 0.
    """
    if len(d.as_tuple().digits) > _DOUBLE_DIGITS and not d.is_zero():
        return None
    f = float(d)
    if not math.isfinite(f) or (f == 0 and not d.is_zero()):
        return None
    from decimal import localcontext

    with localcontext() as ctx:
        ctx.prec = 2000      # exact: both are short, or f's exact expansion (at most ~770 digits)
        h = abs(d - Decimal(f)) + Decimal(math.ulp(f)) / 2
    return _up2(h)


def read_as(raw, d: Decimal, numbers=None) -> str:
    """``"binary64"`` when a submitted value ``raw`` (read as ``d``) counts as the double it denotes, else
    ``"decimal"`` (its written digits), under the submission's ``numbers`` rule."""
    if numbers != "decimal" and (
            isinstance(raw, (JSONNumber, float)) or (isinstance(raw, int) and not isinstance(raw, bool))
            or (numbers == "binary64" and isinstance(raw, (str, Decimal)))) and binary64_halfwidth(d) is not None:
        return "binary64"
    return "decimal"


def read_value(raw, d: Decimal, numbers=None):
    """(value, half-width, how read) of a submitted ``raw`` written as ``d``.

    Read as binary64, the value is the double f = float(d) itself, exactly,
    and the half-width half its ulp (rounded up at two digits; for 0 half the
    least subnormal): the unrounded result lies within it.  Read as a decimal,
    the written d and half a unit in its last place.
    """
    if read_as(raw, d, numbers) == "binary64":
        f = float(d)
        from decimal import localcontext

        with localcontext() as ctx:
            ctx.prec = 2000
            half = Decimal(math.ulp(f)) / 2
        return Decimal(f), _up2(half), "binary64"
    return d, half_ulp(d), "decimal"


def quantization(raw, d: Decimal, numbers=None) -> Decimal:
    """The half-width of a submitted value ``raw`` (read as ``d``) under the submission's ``numbers`` rule."""
    return read_value(raw, d, numbers)[1]


@dataclass(frozen=True)
class Parsed:
    """A feature's parameters as exact decimals, each with its half-width.

    ``values[name]`` is a Decimal or a list of Decimals, ``halfwidths`` has the
    same shape: the value is known to lie within ±halfwidth (quantization for a
    submission, the certified bound for a reference).
    """

    feature: str
    names: tuple
    values: dict
    halfwidths: dict
    convention: str = "fitref"
    read_as: dict = field(default_factory=dict)    # name -> "binary64" | "decimal" (submissions)


def _names_sentence(feature):
    alts = FEATURE_SPECS[feature][1]
    return " or ".join("(" + ", ".join(a) + ")" for a in alts)


def parse_parameters(feature: str, params, *, who: str = "the result", convention: str = "fitref",
                     halfwidths=None, numbers=None) -> Parsed:
    """Check and read one parameter set; ``halfwidths`` overrides the quantization (references).

    ``numbers`` is the submission's rule for its numbers (:func:`quantization`).
    """
    if feature not in FEATURE_SPECS:
        raise InputError(f"unknown feature {feature!r}; known features: {', '.join(sorted(FEATURE_SPECS))}")
    if feature == "paraboloid":     # six coefficients, not the plane's four: reference/compare/algebraic.py
        from .algebraic import parse_coefficients

        return parse_coefficients(params, who, halfwidths=halfwidths, numbers=numbers)
    dim, alts = FEATURE_SPECS[feature]
    if not isinstance(params, dict):
        raise InputError(f"the parameters of {who} must be an object of named values")
    given = set(params)
    known = set().union(*map(set, alts))
    unknown = sorted(given - known)
    if unknown:
        raise InputError(
            f"unknown parameter {unknown[0]!r} for {a_or_an(feature)} in {who}; expected {_names_sentence(feature)}")
    match = [a for a in alts if set(a) == given]
    if not match:
        # the alternative sharing most names says what is missing or doubled
        best = max(alts, key=lambda a: (len(given & set(a)), -len(set(a) - given)))
        missing = [n for n in best if n not in given]
        extra = sorted(given - set(best))
        if extra:
            raise InputError(
                f"{who} mixes representations of {a_or_an(feature)}: {extra[0]!r} does not go with "
                f"{', '.join(repr(n) for n in best if n in given)}; give {_names_sentence(feature)}")
        raise InputError(f"{who} is missing the parameter {missing[0]!r} of {a_or_an(feature)}")
    names = match[0]
    values, hw, kinds = {}, {}, {}
    for name in names:
        raw = params[name]
        if name == "coefficients":
            if not isinstance(raw, (list, tuple)) or len(raw) != 4:
                raise InputError(f"'coefficients' of a plane in {who} must be a list of 4 numbers a, b, c, d "
                                 f"(a·x + b·y + c·z + d = 0)")
            vals = [to_decimal(x, f"coefficient {'abcd'[i]} in {who}") for i, x in enumerate(raw)]
            if all(v == 0 for v in vals[:3]):
                raise InputError(f"the coefficients a, b, c of the plane in {who} are all zero, so it has no normal")
            read = [read_value(x, v, numbers) for x, v in zip(raw, vals)]
            names, values, hw = _plane_from_coefficients([r[0] for r in read], [r[1] for r in read], who)
            kind = "binary64" if all(r[2] == "binary64" for r in read) else "decimal"
            kinds = {"point": kind, "normal": kind}
            break
        if name in _VEC:
            if not isinstance(raw, (list, tuple)):
                raise InputError(f"{name!r} of {a_or_an(feature)} in {who} must be a list of {dim} coordinates")
            if len(raw) != dim:
                raise InputError(f"{name!r} of {a_or_an(feature)} in {who} needs {dim} coordinates, got {len(raw)}")
            vals = [to_decimal(x, f"coordinate {i + 1} of {name!r} in {who}") for i, x in enumerate(raw)]
            if name in _DIRECTIONS and all(v == 0 for v in vals):
                raise InputError(f"{name!r} of {a_or_an(feature)} in {who} has zero length")
            read = [read_value(x, v, numbers) for x, v in zip(raw, vals)]
            values[name] = [r[0] for r in read]
            hw[name] = [r[1] for r in read]
            kinds[name] = "binary64" if all(r[2] == "binary64" for r in read) else "decimal"
        else:
            if isinstance(raw, (list, tuple, dict)):
                raise InputError(f"{name!r} of {a_or_an(feature)} in {who} must be a single number")
            v = to_decimal(raw, f"{name!r} in {who}")
            if name in _NONNEGATIVE and v < 0:
                raise InputError(f"{name!r} of {a_or_an(feature)} in {who} must not be negative, got {shown(v)}")
            if name == "apex_angle_deg" and not 0 < v < 180:
                raise InputError(
                    f"'apex_angle_deg' of a cone in {who} must lie strictly between 0 and 180 degrees, got {shown(v)}")
            values[name], hw[name], kinds[name] = read_value(raw, v, numbers)
    if halfwidths is not None:
        hw = _read_bounds(feature, names, values, halfwidths, who)
    return Parsed(feature, tuple(names), values, hw, convention, kinds)


#: significant digits of the point computed from a plane's coefficients (its rounding is added to its half-width)
_POINT_DIGITS = 60


def _plane_from_coefficients(coef, halfwidths, who):
    """(names, values, half-widths) of ``point`` and ``normal`` for the plane a·x + b·y + c·z + d = 0.

    The normal is (a, b, c) with the coefficients' own half-widths.  The point
    p = −d·n/(n·n), the foot of the origin, is enclosed over the whole box of
    (a, b, c, d) in exact rational interval arithmetic (python-flint ``fmpq``),
    so the published box [value ± half-width] holds p for every coefficient set
    the quantization allows; its midpoint is written with :data:`_POINT_DIGITS`
    digits and that rounding is added to the half-width.  The point's box is
    wider than its own written digits would say, and it loses the correlation
    of p with n, so bounds are honest but looser than for a point and normal
    written directly.
    """
    from decimal import ROUND_CEILING, localcontext

    import flint

    def q(x: Decimal):
        return flint.fmpq(*x.as_integer_ratio())

    def iv(x, h):
        return (q(x) - q(h), q(x) + q(h))

    def mul(u, v):
        ps = [a * b for a in u for b in v]
        return (min(ps), max(ps))

    def square(u):
        lo, hi = u
        m = max(lo * lo, hi * hi)
        return (flint.fmpq(0) if lo <= 0 <= hi else min(lo * lo, hi * hi), m)

    n = [iv(x, h) for x, h in zip(coef[:3], halfwidths[:3])]
    d = iv(coef[3], halfwidths[3])
    nn = [square(u) for u in n]
    # a nonzero decimal's box never holds 0, and (a, b, c) ≠ 0 was checked: s > 0 over the whole box
    s = (sum(u[0] for u in nn), sum(u[1] for u in nn))
    inv = (1 / s[1], 1 / s[0])
    point, phw = [], []
    for u in n:
        lo, hi = mul(mul(d, u), inv)
        lo, hi = -hi, -lo
        mid = (lo + hi) / 2
        with localcontext() as ctx:
            ctx.prec = _POINT_DIGITS
            mid_dec = Decimal(int(mid.p)) / Decimal(int(mid.q))        # rounded to nearest
        err = abs(q(mid_dec) - mid) + (hi - lo) / 2
        with localcontext() as ctx:
            ctx.prec = 20
            ctx.rounding = ROUND_CEILING
            h = Decimal(int(err.p)) / Decimal(int(err.q))             # rounded up
        if abs(mid_dec) >= Decimal("1e100"):
            raise InputError(f"the plane in {who} passes {shown(abs(mid_dec))} from the origin (−d/|(a, b, c)|), "
                             f"beyond the 1e100 that fitref compares")
        point.append(mid_dec)
        phw.append(h)
    return ("point", "normal"), {"point": point, "normal": list(coef[:3])}, {"point": phw, "normal": list(halfwidths[:3])}


def _read_bounds(feature, names, values, bounds, who):
    if not isinstance(bounds, dict) or not bounds:  # an uncertified reference has {}
        raise InputError(f"{who} carries no certified bounds, so no guaranteed comparison is possible")
    out = {}
    for name in names:
        if name not in bounds:
            raise InputError(f"{who} has no bound for {name!r}")
        b = bounds[name]
        if isinstance(values[name], list):
            if not isinstance(b, (list, tuple)) or len(b) != len(values[name]):
                raise InputError(f"the bound of {name!r} in {who} must have {len(values[name])} entries")
            vec = [to_decimal(x, f"the bound of {name!r} in {who}") for x in b]
        else:
            vec = [to_decimal(b, f"the bound of {name!r} in {who}")]
        if any(x < 0 for x in vec):
            raise InputError(f"the bound of {name!r} in {who} must not be negative")
        out[name] = vec if isinstance(values[name], list) else vec[0]
    return out


def parse_submission(feature: str, doc) -> Parsed:
    """Read a submitted result document for a dataset of ``feature``."""
    if not isinstance(doc, dict):
        raise InputError("the result must be a JSON object with 'feature' and 'parameters'")
    f = doc.get("feature", feature)
    if f != feature:
        raise InputError(f"the result is for {a_or_an(f)}, but the dataset holds {a_or_an(feature)}")
    if "parameters" not in doc:
        raise InputError("the result has no 'parameters' object")
    conv = doc.get("convention", "fitref")
    if conv not in CONVENTIONS:
        raise InputError(f"unknown convention {shown(conv)}; known conventions: {', '.join(CONVENTIONS)}")
    numbers = doc.get("numbers")
    if numbers is not None and numbers not in NUMBERS:
        raise InputError(f"unknown numbers rule {shown(numbers)}; give \"binary64\" (every number, strings too, "
                         f"is the double it denotes) or \"decimal\" (every number counts at its written digits)")
    return parse_parameters(feature, doc["parameters"], who="the result", convention=conv, numbers=numbers)


def parse_reference(feature: str, ref) -> Parsed:
    """Read a reference block (``parameters`` and ``bounds``, canonical names only)."""
    if not isinstance(ref, dict) or "parameters" not in ref:
        raise InputError("the reference must be an object with 'parameters' and 'bounds'")
    params = ref["parameters"]
    if isinstance(params, dict) and set(params) != set(CANONICAL.get(feature, ())) and feature in CANONICAL:
        raise InputError(
            f"the reference parameters of {a_or_an(feature)} must be exactly {', '.join(CANONICAL[feature])}")
    return parse_parameters(feature, params, who="the reference", halfwidths=ref.get("bounds") or {})


def submission_from_nist(feature: str, lines) -> dict:
    """A result document for the numbers of a NIST ``.fit`` file, kept as written.

    The layout is NIST's (:data:`reference.formats.nist.FIT_LAYOUTS`): diameters, and
    for cones the orthogonal distance s from the axis point to the surface
    (named ``distance`` here) and the full apex angle in degrees.  The numbers
    stay the decimal strings of the file, so their printed digits set the
    quantization, and the conversions (r = D/2, r = s / cos(θ/2)) happen in
    :func:`reference.compare.measures.geometry`, enclosed with everything else.
    A ``line2d`` result is in 3D with one direction component exactly 0 (the
    data's constant coordinate); that coordinate is dropped.

    References
    ----------
    datasets/nist-pairs/README.md, ".fit format".
    """
    from ..formats.nist import FIT_LAYOUTS, n_lines

    if feature not in FIT_LAYOUTS:
        raise InputError(f"NIST .fit files are defined for {', '.join(FIT_LAYOUTS)}, not for {feature!r}")
    if len(lines) != n_lines(feature):
        raise InputError(f"a NIST {feature} .fit file has {n_lines(feature)} numbers, got {len(lines)}")
    params, i = {}, 0
    for name, m in FIT_LAYOUTS[feature]:
        vals = [str(x).strip() for x in lines[i:i + m]]
        i += m
        params["distance" if name == "s" else name] = vals if m > 1 else vals[0]
    if feature == "line2d":
        zeros = [j for j, x in enumerate(params["direction"]) if Decimal(x) == 0]
        if len(zeros) != 1:
            raise InputError("a NIST line2d .fit file must have exactly one direction component equal to 0, "
                             f"got {len(zeros)}")
        keep = [j for j in range(3) if j != zeros[0]]
        params = {k: [v[j] for j in keep] for k, v in params.items()}
    return {"feature": feature, "parameters": params}
