"""NIST's conventions for reference fits (``.fit`` files) and conformance checks.

A NIST ``.fit`` file holds one number per line (about 20 significant digits);
its layout depends on the feature (``datasets/nist-pairs/README.md``):

=========  ==============================================================
sphere     centre (3), **diameter**
circle3d   centre (3), unit normal (3), **diameter** — the *projected* fit
cylinder   a point on the axis (3), unit direction (3), **diameter**
cone       a point on the axis (3), unit direction (3), s, full apex angle
           in **degrees**; s is the orthogonal distance from the axis point
           to the surface, s = r cos(θ/2) with r the radius there
line3d     a point on the line (the centroid) (3), unit direction (3)
line2d     as line3d, in 3D: the constant coordinate copied, its direction
           component 0
plane      a point on the plane (the centroid) (3), unit normal (3)
=========  ==============================================================

With d the orthogonal distance, ρ the distance from the axis and h the
position along it, NIST's cone is ρ cos(θ/2) − h sin(θ/2) − s = 0, so its
direction points toward increasing radius, as fitref's canonical cone does
(docs/conventions.md).  The conversion to canonical parameters is then

.. math::
   r = D/2, \\qquad r_{\\text{cone}} = s / \\cos(θ/2).

:func:`compare` states a fitref result in NIST's representation — the same
axis point as NIST's (the foot of NIST's point on our axis), the same sign of
free directions — and reports, line by line, the digits of agreement
−log10(|ours − NIST| / scale) and the difference in units of the last digit
NIST printed.

References
----------
NIST's reference pairs, ``datasets/nist-pairs/README.md`` (".fit format");
docs/conventions.md, "Features and their canonical parameters" and "NIST conventions".
"""
from __future__ import annotations

from dataclasses import dataclass
from decimal import Decimal

from mpmath import mp

from ..errors import InputError

__all__ = [
    "FIT_LAYOUTS",
    "NIST_FEATURES",
    "NIST_CRITERION",
    "fit_to_canonical",
    "canonical_to_fit",
    "Agreement",
    "compare",
    "last_digit_unit",
    "FOLDERS",
    "check_pair",
    "Diagnosis",
    "diagnose",
]

# entry name -> number of lines, in file order, for every feature NIST publishes
FIT_LAYOUTS = {
    "sphere": (("center", 3), ("diameter", 1)),
    "circle3d": (("center", 3), ("normal", 3), ("diameter", 1)),
    "cylinder": (("point", 3), ("direction", 3), ("diameter", 1)),
    "cone": (("point", 3), ("direction", 3), ("s", 1), ("apex_angle_deg", 1)),
    "line3d": (("point", 3), ("direction", 3)),
    "line2d": (("point", 3), ("direction", 3)),
    "plane": (("point", 3), ("normal", 3)),
}
NIST_FEATURES = tuple(FIT_LAYOUTS)
# the criterion under which NIST's numbers are the reference (their 3D circles are two-stage fits)
NIST_CRITERION = {name: "orthogonal" for name in FIT_LAYOUTS}
NIST_CRITERION["circle3d"] = "projected"

# NIST folder names of the public pairs
FOLDERS = {
    "Sphere": "sphere",
    "Circle3d": "circle3d",
    "Cylinder": "cylinder",
    "Cone": "cone",
    "Line3d": "line3d",
    "Line2d": "line2d",
    "Plane": "plane",
}


def n_lines(feature: str) -> int:
    return sum(m for _, m in _layout(feature))


def _layout(feature: str):
    try:
        return FIT_LAYOUTS[feature]
    except KeyError:
        raise InputError(
            f"NIST .fit files are defined for {', '.join(NIST_FEATURES)}, not for {feature!r}"
        ) from None


def _entries(feature: str, lines):
    out, i = {}, 0
    for name, m in _layout(feature):
        vals = [mp.mpf(x) for x in lines[i : i + m]]
        out[name] = vals if m > 1 else vals[0]
        i += m
    return out


def _half_angle(deg):
    return mp.radians(deg) / 2


def fit_to_canonical(feature: str, lines, *, dps: int = 60) -> tuple[dict, dict]:
    """fitref canonical parameters (mpf) for the lines of a NIST ``.fit`` file.

    Parameters
    ----------
    feature : str
    lines : sequence of str
        The numbers of the file, in order (see :func:`reference.formats.io.parse_fit`).
    dps : int
        Working precision of the conversion (the cone's s/cos(θ/2) is not exact).

    Returns
    -------
    params : dict
        Canonical parameters in the data frame, as mpf scalars or lists.
        For ``line2d`` the point and direction are the 2 coordinates other
        than the constant one.
    extra : dict
        ``{"fixed_column": j, "fixed_value": str}`` for ``line2d`` (0-based
        index of the coordinate plane's constant column), else empty.
    """
    if len(lines) != n_lines(feature):
        raise InputError(f"a NIST {feature} .fit file has {n_lines(feature)} numbers, got {len(lines)}")
    with mp.workdps(dps):
        e = _entries(feature, lines)
        extra = {}
        if feature in ("sphere",):
            params = {"center": e["center"], "radius": e["diameter"] / 2}
        elif feature == "circle3d":
            params = {"center": e["center"], "normal": e["normal"], "radius": e["diameter"] / 2}
        elif feature == "cylinder":
            params = {"point": e["point"], "direction": e["direction"], "radius": e["diameter"] / 2}
        elif feature == "cone":
            half = _half_angle(e["apex_angle_deg"])
            params = {
                "point": e["point"],
                "direction": e["direction"],
                "radius": e["s"] / mp.cos(half),
                "apex_angle_deg": e["apex_angle_deg"],
            }
        elif feature == "plane":
            params = {"point": e["point"], "normal": e["normal"]}
        elif feature == "line3d":
            params = {"point": e["point"], "direction": e["direction"]}
        else:  # line2d: drop the coordinate whose direction component is exactly 0
            zeros = [j for j in range(3) if Decimal(lines[3 + j]) == 0]
            if len(zeros) != 1:
                raise InputError(
                    "a NIST line2d .fit file must have exactly one direction component equal to 0, "
                    f"got {len(zeros)}"
                )
            j = zeros[0]
            keep = [i for i in range(3) if i != j]
            params = {
                "point": [e["point"][i] for i in keep],
                "direction": [e["direction"][i] for i in keep],
            }
            extra = {"fixed_column": j, "fixed_value": lines[j].strip()}
    return params, extra


def _mpf_vec(v):
    return [mp.mpf(x) for x in v] if isinstance(v, (list, tuple)) else mp.mpf(v)


def canonical_to_fit(feature: str, params: dict, *, digits: int = 20, fixed_column=None, fixed_value=None,
                     dps: int = 60) -> list[str]:
    """The lines of a NIST ``.fit`` file for fitref canonical parameters.

    Parameters
    ----------
    feature : str
    params : dict
        Canonical parameters (decimal strings, numbers or mpf) in the data frame.
    digits : int
        Significant digits per line (NIST prints about 20).
    fixed_column, fixed_value
        For ``line2d``: the 0-based index of the constant coordinate and its
        value, restored in the 3D layout NIST uses.

    Notes
    -----
    Directions and normals are written as unit vectors; the cone's line 7 is
    s = r cos(θ/2).  The axis point is written as given (NIST's own files use
    the centroid for lines and planes; any axis point is a valid answer).
    """
    _layout(feature)
    with mp.workdps(dps):
        p = {k: _mpf_vec(v) for k, v in params.items()}
        for key in ("direction", "normal"):
            if key in p:
                norm = mp.sqrt(sum(x**2 for x in p[key]))
                p[key] = [x / norm for x in p[key]]
        if feature == "line2d":
            if fixed_column is None or fixed_value is None:
                raise InputError("a NIST line2d .fit file needs the constant coordinate and its column")
            pt, dr = list(p["point"]), list(p["direction"])
            pt.insert(fixed_column, mp.mpf(fixed_value))
            dr.insert(fixed_column, mp.mpf(0))
            p = {"point": pt, "direction": dr}
        if "radius" in p and feature != "cone":
            p["diameter"] = 2 * p["radius"]
        if feature == "cone":
            p["s"] = p["radius"] * mp.cos(_half_angle(p["apex_angle_deg"]))
        out = []
        for name, m in FIT_LAYOUTS[feature]:
            vals = p[name] if m > 1 else [p[name]]
            for x in vals:
                out.append("0" if x == 0 else mp.nstr(x, digits, min_fixed=-mp.inf, max_fixed=mp.inf))
    return out


def last_digit_unit(s: str) -> Decimal:
    """The unit of the last printed digit of a decimal string ('0' has none: returns 0)."""
    d = Decimal(s.strip())
    if d == 0:
        return Decimal(0)
    return Decimal(1).scaleb(d.as_tuple().exponent)


@dataclass(frozen=True)
class Agreement:
    """One line of a NIST ``.fit`` file compared with fitref's value."""

    line: int
    name: str           # e.g. "point[0]", "diameter"
    ours: str
    nist: str
    difference: float   # ours − NIST
    scale: float        # magnitude the digits are relative to
    digits: float       # −log10(|ours − NIST| / scale); inf when equal
    ulps: float         # |ours − NIST| in units of the last digit NIST printed


def _dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def _foot(point, a, n):
    """The foot of ``point`` on the line a + t n (n unit) and its t."""
    t = _dot([p - q for p, q in zip(point, a)], n)
    return [q + t * m for q, m in zip(a, n)], t


def _unit(v):
    nn = mp.sqrt(_dot(v, v))
    return [x / nn for x in v]


def compare(feature: str, ours: dict, nist_lines, *, fixed_column=None, fixed_value=None,
            dps: int = 60) -> list[Agreement]:
    """Line-by-line agreement of fitref canonical parameters with a NIST ``.fit``.

    fitref's result is first stated in NIST's representation: the axis (or
    plane) point is the foot of NIST's point on fitref's axis (plane), the
    cone's radius is moved along the axis to that point,

    .. math::
       r' = r + t \\tan(θ/2), \\qquad s' = r' \\cos(θ/2),

    and a free direction takes the sign of NIST's.  A cone direction is
    oriented (toward increasing radius) on both sides and is compared as is.

    Parameters
    ----------
    feature : str
    ours : dict
        fitref canonical parameters in the data frame (``FitResult.parameters``).
    nist_lines : sequence of str
        The numbers of the NIST ``.fit`` file.
    fixed_column, fixed_value
        For ``line2d``: the 0-based constant column of the data and its value.
    """
    if len(nist_lines) != n_lines(feature):
        raise InputError(f"a NIST {feature} .fit file has {n_lines(feature)} numbers, got {len(nist_lines)}")
    with mp.workdps(dps):
        nist_vals = [mp.mpf(x) for x in nist_lines]
        p = {k: _mpf_vec(v) for k, v in ours.items()}
        if feature == "line2d":
            if fixed_column is None:
                raise InputError("comparing a line2d needs the constant coordinate's column")
            if fixed_value is None:
                fixed_value = nist_lines[fixed_column]
            pt, dr = list(p["point"]), list(p["direction"])
            pt.insert(fixed_column, mp.mpf(fixed_value))
            dr.insert(fixed_column, mp.mpf(0))
            p = {"point": pt, "direction": dr}
            feat3 = "line3d"
        else:
            feat3 = feature
        nist = _entries(feat3 if feature != "line2d" else "line2d", nist_vals)
        key = "normal" if "normal" in p else ("direction" if "direction" in p else None)
        if key is not None:
            p[key] = _unit(p[key])
            if feature != "cone" and _dot(p[key], nist[key]) < 0:
                p[key] = [-x for x in p[key]]
        if feature in ("cylinder", "cone", "line3d", "line2d"):
            foot, t = _foot(nist["point"], p["point"], p["direction"])
            if feature == "cone":
                half = _half_angle(p["apex_angle_deg"])
                p["radius"] = p["radius"] + t * mp.tan(half)
            p["point"] = foot
        elif feature == "plane":
            n = p["normal"]
            off = _dot([x - y for x, y in zip(nist["point"], p["point"])], n)
            p["point"] = [x - off * m for x, m in zip(nist["point"], n)]
        lines = canonical_to_fit(feature if feature != "line2d" else "line3d",
                                 {k: v for k, v in p.items()}, digits=dps - 5, dps=dps)
        ours_vals = [mp.mpf(x) for x in lines]
        out = []
        i = 0
        for name, m in FIT_LAYOUTS[feature]:
            block = nist_vals[i : i + m]
            scale = max(abs(x) for x in block) or mp.mpf(1)
            units = [last_digit_unit(s) for s in nist_lines[i : i + m]]
            coarsest = max(units)
            for j in range(m):
                o, nv = ours_vals[i + j], nist_vals[i + j]
                diff = o - nv
                u = units[j] if units[j] != 0 else coarsest
                digits = float(-mp.log10(abs(diff) / scale)) if diff != 0 else float("inf")
                ulps = float(abs(diff) / mp.mpf(str(u))) if u != 0 else (0.0 if diff == 0 else float("inf"))
                label = f"{name}[{j}]" if m > 1 else name
                out.append(Agreement(i + j + 1, label, mp.nstr(o, 25), nist_lines[i + j].strip(),
                                     float(diff), float(scale), digits, ulps))
            i += m
    return out


def check_pair(feature: str, points, nist_lines, *, digits: int = 25):
    """Fit a NIST data set with fitref and compare with NIST's reference fit.

    Parameters
    ----------
    feature : str
        fitref's name of the feature (see ``FOLDERS``); the criterion is
        NIST's (:data:`NIST_CRITERION`).
    points : reference.formats.io.PointSet
    nist_lines : sequence of str
        The numbers of the ``.fit`` file.
    digits : int
        Digits fitref certifies (NIST prints about 20).

    Returns
    -------
    result : reference.fitting.fit.FitResult
    agreement : list of Agreement
    fixed : tuple
        (column, value) of the dropped constant coordinate for line2d, else (None, None).
    """
    from ..fitting.fit import fit
    from ..geometry import get_feature
    from .io import select_columns

    criterion = NIST_CRITERION[feature]
    feat = get_feature(feature, criterion)
    rows, _, dropped = select_columns(points, feat.dim)
    result = fit(feature, rows, criterion=criterion, digits=digits)
    fixed = next(iter(dropped.items()), (None, None))
    if result.status != "certified":
        return result, [], fixed
    agreement = compare(feature, result.parameters, nist_lines, fixed_column=fixed[0], fixed_value=fixed[1])
    return result, agreement, fixed


def _flatten(feat, canon):
    out = []
    for k, m in feat.canonical_shape.items():
        v = canon[k]
        out.extend(list(v) if m else [v])
    return out


@dataclass(frozen=True)
class Diagnosis:
    """Which side is off: fitref's minimiser against NIST's values, in 60 digits.

    ``nist_offset[k]`` is the first-order distance of NIST's value of canonical
    entry k from the exact minimiser, −G J⁻¹ F(q_N), with F the defining
    equations (the gradient of Σd² for least squares) evaluated at NIST's
    parameters q_N; ``ours_bound[k]`` is fitref's certified bound.
    """

    names: tuple
    nist_offset: tuple      # predicted |NIST − exact| per canonical entry
    ours_bound: tuple       # fitref's certified bound per canonical entry
    gradient_nist: float    # max |F| at NIST's values
    gradient_ours: float    # max |F| at fitref's values
    objective_excess: float # Σd²(NIST) − Σd²(fitref)
    representation_gap: float  # how far NIST's values are from fitref's manifold (should be ~0)


def diagnose(result, points_rows, nist_lines, *, dps: int = 60) -> Diagnosis:
    """Evaluate the fit equations at NIST's values (seed-free check, after NIST's README).

    NIST's parameters are restated in fitref's representation (axis point
    nearest the frame origin c0, direction with fitref's sign), mapped to
    fitref's internal parameters by one linearised step from fitref's
    minimiser q (δq = G⁺ δc, exact to second order in the tiny δc), and the
    defining equations F and their Jacobian J are evaluated there at ``dps``
    digits.  The Newton step −J⁻¹F from NIST's values estimates how far they
    are from the exact minimiser; fitref's own distance is bounded by its
    certificate.
    """
    import numpy as np

    from ..numerics.arith import MP
    from ..fitting.fit import prepare_points
    from ..fitting.sensitivity import canonical_jacobian, canonical_names

    feat = result.internal["feature"]
    chart = result.internal["chart"]
    q = list(result.internal["q"])
    feature = result.feature
    with mp.workdps(dps):
        c0 = [mp.mpf(str(x)) for x in result.internal["c0"]]
        nist, _ = fit_to_canonical(feature, nist_lines, dps=dps)
        ours = {k: _mpf_vec(v) for k, v in feat.canonical([mp.mpf(x) for x in q], chart, MP).items()}
        # restate NIST's parameters like fitref's (centred frame)
        key = feat.direction_entry
        if key is not None:
            nist[key] = _unit(nist[key])
            ref = _unit(ours[key])
            if feature != "cone" and _dot(nist[key], ref) < 0:
                nist[key] = [-x for x in nist[key]]
        for pos in feat.position_entries:
            if pos in nist:
                nist[pos] = [x - c for x, c in zip(nist[pos], c0)]
        if feature in ("cylinder", "cone", "line3d", "line2d"):
            n = nist["direction"]
            t = -_dot(nist["point"], n)
            nist["point"] = [x + t * m for x, m in zip(nist["point"], n)]
            if feature == "cone":
                nist["radius"] = nist["radius"] + t * mp.tan(_half_angle(nist["apex_angle_deg"]))
        elif feature == "plane":
            n = nist["normal"]
            off = _dot(nist["point"], n)
            nist["point"] = [off * m for m in n]
        c_n = _flatten(feat, nist)
        c_o = _flatten(feat, ours)
        dc = np.array([float(a - b) for a, b in zip(c_n, c_o)])
        G = canonical_jacobian(feat, q, chart)
        dq, *_ = np.linalg.lstsq(G, dc, rcond=None)
        gap = float(np.max(np.abs(G @ dq - dc))) if dc.size else 0.0
        q_n = [mp.mpf(x) + mp.mpf(float(d)) for x, d in zip(q, dq)]
        _, _, centred, _ = prepare_points(points_rows, feat.dim)
        X = MP.array(centred)
        E_n, F_n, J_n = feat.system(q_n, chart, X, MP, 2)
        E_o, F_o, _ = feat.system([mp.mpf(x) for x in q], chart, X, MP, 1)
        s = mp.lu_solve(mp.matrix(J_n.tolist()), -mp.matrix(list(F_n)))
        step = np.array([float(s[i]) for i in range(len(q))])
        offset = np.abs(G @ step)
        bounds = []
        for k, m in feat.canonical_shape.items():
            b = result.bounds.get(k)
            bounds.extend([float(x) for x in b] if m else [float(b)])
        return Diagnosis(
            names=canonical_names(feat),
            nist_offset=tuple(float(x) for x in offset),
            ours_bound=tuple(bounds),
            gradient_nist=float(max(abs(x) for x in F_n)),
            gradient_ours=float(max(abs(x) for x in F_o)),
            objective_excess=float(E_n - E_o),
            representation_gap=gap,
        )
