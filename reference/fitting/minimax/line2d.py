"""Minimum-zone (Chebyshev) straight line in 2D, with a global certificate.

The minimum zone of a planar point set is the narrowest strip between two
parallel lines containing every point; its width is the *minimum width* of the
set.  The width of a convex polygon in a direction is the distance between the
two supporting lines perpendicular to it, and the minimum over all directions is
attained with one of the two lines through an edge of the convex hull and the
other through a vertex antipodal to it (Houle & Toussaint, "Computing the width
of a set", IEEE PAMI 10 (1988); Toussaint's rotating calipers, 1983).

How the answer is proven (every step exact integer arithmetic, see
:mod:`reference.fitting.minimax._flat`):

1. scipy's ConvexHull (Qhull, float64) *proposes* the hull's vertices; the
   proposal is accepted only if every turn is strictly to the left and the edge
   directions wind once around (exact orientation tests).  Otherwise Andrew's
   monotone chain is run exactly on all points.
2. For every hull edge the farthest vertex is found by rotating calipers and
   checked to be a local maximum of the distance, which on a strictly convex
   polygon is the global maximum (the distance along the boundary is unimodal).
   The smallest of these widths is picked by exact rational comparison.
3. Every point is checked to lie in the resulting strip.  The hull vertices are
   data points, so the width of their hull is at most the data's minimum width,
   and a strip of that width containing all points shows equality whatever the
   float proposal was.
4. A minimum width reached by two non-parallel edges means the zone is not
   unique; that is refused, never decided by luck.

The line published is the strip's middle line; its ``point`` is the foot of the
frame origin, its ``direction`` the edge's (largest component positive), and
``zone`` the strip's full width.  The point is an exact rational; direction and
zone carry one square root, enclosed with arb.
"""
from __future__ import annotations

from flint import arb, fmpq, fmpz

from reference.errors import DegenerateDataError
from reference.fitting.minimax import _flat
from reference.fitting.minimax.common import ContactSolution

__all__ = ["SOLVERS", "calipers", "solve_minimum_zone"]


def _cross(o, a, b) -> int:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _half(v) -> int:
    return 0 if (v[1] > 0 or (v[1] == 0 and v[0] > 0)) else 1


def _angle_less(a, b) -> bool:
    ha, hb = _half(a), _half(b)
    if ha != hb:
        return ha < hb
    return a[0] * b[1] - a[1] * b[0] > 0


def strictly_convex(N, cycle) -> bool:
    """Exact test: the cyclic vertex list is a strictly convex counter-clockwise polygon."""
    m = len(cycle)
    if m < 3:
        return False
    P = [N[i] for i in cycle]
    edges = [(P[(i + 1) % m][0] - P[i][0], P[(i + 1) % m][1] - P[i][1]) for i in range(m)]
    for i in range(m):
        a, b = edges[i], edges[(i + 1) % m]
        if a[0] * b[1] - a[1] * b[0] <= 0:
            return False
    # every turn is in (0, π): the turning adds up to 2π times the number of wraps of the edge angle
    wraps = sum(1 for i in range(m) if _angle_less(edges[(i + 1) % m], edges[i]))
    return wraps == 1


def exact_hull(N) -> list:
    """Andrew's monotone chain in exact integers: strictly convex, counter-clockwise."""
    order = sorted(set(range(len(N))), key=lambda i: N[i])
    uniq = []
    for i in order:
        if not uniq or N[uniq[-1]] != N[i]:
            uniq.append(i)
    if len(uniq) < 3:
        return uniq
    lower, upper = [], []
    for i in uniq:
        while len(lower) >= 2 and _cross(N[lower[-2]], N[lower[-1]], N[i]) <= 0:
            lower.pop()
        lower.append(i)
    for i in reversed(uniq):
        while len(upper) >= 2 and _cross(N[upper[-2]], N[upper[-1]], N[i]) <= 0:
            upper.pop()
        upper.append(i)
    return lower[:-1] + upper[:-1]


def _proposed_hull(ip) -> list | None:
    try:
        from scipy.spatial import ConvexHull

        hull = ConvexHull(ip.floats)
    except Exception:       # Qhull refuses (flat, too few, precision): the exact chain decides
        return None
    cycle = [int(i) for i in hull.vertices]    # counter-clockwise in 2D
    return cycle if strictly_convex(ip.N, cycle) else None


def calipers(N, cycle):
    """For each edge i of the strictly convex polygon: (f_i, |e_i|², j) with f_i = max cross."""
    m = len(cycle)
    P = [N[i] for i in cycle]
    out = []
    j = 0

    def f(i, jj):
        return _cross(P[i], P[(i + 1) % m], P[jj % m])

    j = max(range(m), key=lambda jj: f(0, jj))
    for i in range(m):
        steps = 0
        while steps < m and f(i, j + 1) > f(i, j):
            j += 1
            steps += 1
        jj = j % m
        # unimodality on a strictly convex polygon: a local maximum is the maximum
        if not (f(i, jj) >= f(i, jj - 1) and f(i, jj) >= f(i, jj + 1)):
            jj = max(range(m), key=lambda q: f(i, q))
        e = (P[(i + 1) % m][0] - P[i][0], P[(i + 1) % m][1] - P[i][1])
        out.append((f(i, jj), e[0] * e[0] + e[1] * e[1], jj, e))
    return out


def _strip_values(ip, e, v):
    """cross(e, p − v) for every point, exactly."""
    E = ip.extent
    arr = _flat.int_array(ip.N, 8 * E * E + 8)
    ex, ey = e
    return ex * (arr[:, 1] - v[1]) - ey * (arr[:, 0] - v[0])


def _collinear(ip):
    N = ip.N
    p0 = N[0]
    q = next((p for p in N if p != p0), None)
    if q is None:
        raise DegenerateDataError("all points coincide, so they do not determine a line")
    if all(_cross(p0, q, p) == 0 for p in N):
        return (q[0] - p0[0], q[1] - p0[1]), p0
    return None


def _publish(ip, e, v, f, digits, contacts, certificate, margin_num):
    """Parameters and bounds of the strip between cross(e, x − v) = 0 and = f."""
    offset = f
    if _flat.canonical_sign(e) != tuple(e):
        e, offset = _flat.canonical_sign(e), -f       # cross(−e, x − v) runs over [−f, 0]
    sig = digits + 6
    n = (-e[1], e[0])                                    # cross(e, w) = n · w
    ee = e[0] * e[0] + e[1] * e[1]
    with _flat.with_precision(digits):
        # the middle line: n·x = n·v + offset/2
        nv = n[0] * v[0] + n[1] * v[1]
        mid = fmpq(nv) + fmpq(offset, 2)
        foot = [mid * n[0] / ee, mid * n[1] / ee]
        point = _flat.position(ip, foot)
        pub_p = _flat.publish_rational(point, _flat.position_scale(ip, point), sig)
        pub_d = _flat.publish_arb(_flat.unit(e), fmpq(1), sig)
        zone = arb(fmpz(f)) / arb(fmpz(ee)).sqrt()
        scale10 = fmpq(10) ** ip.k
        zone_units = zone / arb(scale10)
        zmid = zone_units.mid()
        pub_z = _flat.publish_arb([zone_units], _flat.fmpq_of_arb(zmid) if f else fmpq(1), sig)
        if margin_num is None:
            margin = "0"
        else:
            margin = _flat.lower_decimal(arb(fmpz(margin_num)) / arb(fmpz(ee)).sqrt() / arb(scale10))
    return ContactSolution(
        feature="line2d",
        criterion="minimum_zone",
        parameters={"point": pub_p.text, "direction": pub_d.text, "zone": pub_z.text[0]},
        bounds={"point": pub_p.bound, "direction": pub_d.bound, "zone": pub_z.bound[0]},
        optimality="global",
        contacts=tuple(contacts),
        multipliers=(),
        margin=margin,
        certificate=certificate,
    )


def solve_minimum_zone(points, *, digits: int = 30) -> ContactSolution:
    """The narrowest strip containing every point, certified globally (see the module text)."""
    ip = _flat.integer_points(points, 2, "line2d", 2)
    line = _collinear(ip)
    if line is not None:
        e, p0 = line
        return _publish(ip, e, p0, 0, digits, tuple(range(len(ip.N))),
                        "exact: all points are collinear (exact orientation tests), so the zone has width 0.",
                        None)
    cycle = _proposed_hull(ip)
    proposed = cycle is not None
    for attempt in range(2):
        if cycle is None:
            cycle = exact_hull(ip.N)
        cand = calipers(ip.N, cycle)
        best = 0
        for i in range(1, len(cand)):
            fi, ei = cand[i][0], cand[i][1]
            fb, eb = cand[best][0], cand[best][1]
            if fi * fi * eb < fb * fb * ei:
                best = i
        fb, eb, jb, e = cand[best]
        ties = [c for c in cand if c[0] * c[0] * eb == fb * fb * c[1]]
        for c in ties:
            if c[3][0] * e[1] - c[3][1] * e[0] != 0:
                raise DegenerateDataError(
                    "the minimum zone is not unique: two hull edges of different directions give the same width")
        m = len(cycle)
        i_b = best
        v = ip.N[cycle[i_b]]
        s = _strip_values(ip, e, v)
        if s.min() >= 0 and s.max() <= fb:
            break
        # the proposal missed an extreme point: the exact chain over all points decides
        cycle = None
        proposed = False
    else:  # pragma: no cover - the exact hull always contains every point
        raise DegenerateDataError("the exact convex hull does not contain every point")
    s_list = [int(x) for x in s]
    contacts = [i for i, x in enumerate(s_list) if x == 0 or x == fb]
    inside = [min(x, fb - x) for x in s_list if 0 < x < fb]
    # the edge's endpoints and the antipodal vertex, and where the vertex projects
    a, b, w = cycle[i_b], cycle[(i_b + 1) % m], cycle[jb]
    pa, pb, pw = ip.N[a], ip.N[b], ip.N[w]
    t_num = (pw[0] - pa[0]) * e[0] + (pw[1] - pa[1]) * e[1]
    where = "inside" if 0 < t_num < eb else "at an end of"
    cert = (f"exact: the convex hull ({m} vertices, {'Qhull proposal verified' if proposed else 'exact monotone chain'}"
            f" by exact orientation tests) has its minimum width at the edge through points {a} and {b}, with the "
            f"antipodal vertex {w} projecting {where} that edge; every point lies in the zone (exact integer test).")
    return _publish(ip, e, v, fb, digits, contacts, cert, min(inside) if inside else None)


SOLVERS = {"minimum_zone": solve_minimum_zone}
