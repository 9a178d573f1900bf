"""Pictures rendered on the server with matplotlib (SVG): datasets and report charts.

Only the object-oriented API is used (``Figure`` without pyplot), which keeps
rendering free of global state; a lock serialises it anyway because parts of
matplotlib (font cache, mathtext) are not thread-safe.
"""
from __future__ import annotations

import io
import math
import threading

import numpy as np

__all__ = ["dataset_svg", "chart_svg", "residuals_svg", "signed_distances"]

_LOCK = threading.Lock()
MAX_DRAWN = 5000  # points drawn; larger datasets are thinned evenly


def Figure(*args, **kw):
    # imported on first use: matplotlib writes its font cache and config under $HOME when loaded
    from matplotlib.figure import Figure as _Figure

    return _Figure(*args, **kw)


def _svg(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="svg", bbox_inches="tight")
    return buf.getvalue()


def _vec(x) -> np.ndarray:
    return np.array([float(v) for v in x], float)


def _unit(v):
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


def _frame(n):
    """Two unit vectors completing n to an orthonormal frame."""
    n = _unit(n)
    a = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
    u = _unit(np.cross(n, a))
    return u, np.cross(n, u)


def _axial_range(P, a, n):
    t = (P - a) @ _unit(n)
    return float(t.min()), float(t.max())


def _draw_feature(ax, feature, p, P):
    """Draw the reference feature ``p`` (canonical, floats) over points P."""
    s = np.linspace(0, 2 * np.pi, 80)
    if feature == "circle2d":
        c, r = _vec(p["center"]), float(p["radius"])
        ax.plot(c[0] + r * np.cos(s), c[1] + r * np.sin(s), color="C3", lw=1.2, label="reference")
    elif feature == "line2d":
        a, n = _vec(p["point"]), _unit(_vec(p["direction"]))
        t0, t1 = _axial_range(P, a, n)
        seg = np.array([a + t0 * n, a + t1 * n])
        ax.plot(seg[:, 0], seg[:, 1], color="C3", lw=1.2, label="reference")
    elif feature == "sphere":
        c, r = _vec(p["center"]), float(p["radius"])
        u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 25), np.linspace(0, np.pi, 13))
        ax.plot_wireframe(c[0] + r * np.cos(u) * np.sin(v), c[1] + r * np.sin(u) * np.sin(v), c[2] + r * np.cos(v),
                          color="C3", lw=0.4, alpha=0.6)
    elif feature in ("circle3d", "torus"):
        c, n = _vec(p["center"]), _vec(p["normal"])
        u, v = _frame(n)
        r = float(p["radius"] if feature == "circle3d" else p["major_radius"])
        ring = c + r * (np.outer(np.cos(s), u) + np.outer(np.sin(s), v))
        ax.plot(ring[:, 0], ring[:, 1], ring[:, 2], color="C3", lw=1.2)
        if feature == "torus":
            rho = float(p["minor_radius"])
            nn = _unit(n)
            for phi in np.linspace(0, 2 * np.pi, 16, endpoint=False):
                e = np.cos(phi) * u + np.sin(phi) * v
                tube = c + r * e + rho * (np.outer(np.cos(s), e) + np.outer(np.sin(s), nn))
                ax.plot(tube[:, 0], tube[:, 1], tube[:, 2], color="C3", lw=0.4, alpha=0.6)
    elif feature == "line3d":
        a, n = _vec(p["point"]), _unit(_vec(p["direction"]))
        t0, t1 = _axial_range(P, a, n)
        seg = np.array([a + t0 * n, a + t1 * n])
        ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color="C3", lw=1.5)
    elif feature == "plane":
        a, n = _vec(p["point"]), _vec(p["normal"])
        u, v = _frame(n)
        du, dv = (P - a) @ u, (P - a) @ v
        gu, gv = np.meshgrid(np.linspace(du.min(), du.max(), 8), np.linspace(dv.min(), dv.max(), 8))
        X = a[0] + gu * u[0] + gv * v[0]
        Y = a[1] + gu * u[1] + gv * v[1]
        Z = a[2] + gu * u[2] + gv * v[2]
        ax.plot_wireframe(X, Y, Z, color="C3", lw=0.5, alpha=0.7)
    elif feature == "ellipse":
        c, (a, b), u = _vec(p["center"]), [float(x) for x in p["semi_axes"]], _unit(_vec(p["axis"]))
        w = np.array([-u[1], u[0]])
        curve = c + a * np.outer(np.cos(s), u) + b * np.outer(np.sin(s), w)
        ax.plot(curve[:, 0], curve[:, 1], color="C3", lw=1.2, label="reference")
    elif feature == "ellipsoid":
        c, semi = _vec(p["center"]), [float(x) for x in p["semi_axes"]]
        rows = _vec(p["axes"]).reshape(3, 3)
        rows = rows / np.linalg.norm(rows, axis=1)[:, None]
        uu, vv = np.meshgrid(np.linspace(0, 2 * np.pi, 25), np.linspace(0, np.pi, 13))
        loc = [semi[0] * np.cos(uu) * np.sin(vv), semi[1] * np.sin(uu) * np.sin(vv), semi[2] * np.cos(vv)]
        X, Y, Z = (c[k] + sum(loc[m] * rows[m][k] for m in range(3)) for k in range(3))
        ax.plot_wireframe(X, Y, Z, color="C3", lw=0.4, alpha=0.6)
    elif feature == "paraboloid":
        c = [float(x) for x in p["coefficients"]]
        gx, gy = np.meshgrid(np.linspace(P[:, 0].min(), P[:, 0].max(), 10), np.linspace(P[:, 1].min(), P[:, 1].max(), 10))
        Z = c[0] * gx**2 + c[1] * gx * gy + c[2] * gy**2 + c[3] * gx + c[4] * gy + c[5]
        ax.plot_wireframe(gx, gy, Z, color="C3", lw=0.5, alpha=0.7)
    elif feature in ("cylinder", "cone"):
        a, n = _vec(p["point"]), _unit(_vec(p["direction"]))
        u, v = _frame(n)
        t0, t1 = _axial_range(P, a, n)
        r0 = float(p["radius"])
        slope = math.tan(math.radians(float(p["apex_angle_deg"])) / 2) if feature == "cone" else 0.0
        for t in np.linspace(t0, t1, 7):
            r = max(r0 + slope * t, 0.0)
            ring = a + t * n + r * (np.outer(np.cos(s), u) + np.outer(np.sin(s), v))
            ax.plot(ring[:, 0], ring[:, 1], ring[:, 2], color="C3", lw=0.6, alpha=0.7)
        for phi in np.linspace(0, 2 * np.pi, 12, endpoint=False):
            e = np.cos(phi) * u + np.sin(phi) * v
            ends = np.array([a + t * n + max(r0 + slope * t, 0.0) * e for t in (t0, t1)])
            ax.plot(ends[:, 0], ends[:, 1], ends[:, 2], color="C3", lw=0.4, alpha=0.6)


def cartesian_points(points, coordinates: str = "cartesian") -> np.ndarray:
    """float64 coordinates of the rows; polar range readings d, φ, θ become x = d (cos φ cos θ, sin φ cos θ, sin θ)."""
    P = np.array([[float(x) for x in row] for row in points], float)
    if coordinates == "polar":
        from reference.geometry import get_feature

        # polar rows are range data of a sphere target: the range-data feature converts them
        P = get_feature("sphere", "orthogonal", "polar").cartesian(P)
    return P


def dataset_svg(*, points, feature: str, reference: dict | None, title: str, coordinates: str = "cartesian") -> bytes:
    """The points (polar range readings drawn where they are in space), and the reference feature when it may be shown."""
    P = cartesian_points(points, coordinates)
    if len(P) > MAX_DRAWN:
        P = P[np.linspace(0, len(P) - 1, MAX_DRAWN).astype(int)]
    with _LOCK:
        fig = Figure(figsize=(6.4, 5.2))
        if P.shape[1] == 2:
            ax = fig.add_subplot()
            ax.scatter(P[:, 0], P[:, 1], s=6, color="C0", label="points")
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_xlabel("x")
            ax.set_ylabel("y")
        else:
            ax = fig.add_subplot(projection="3d")
            ax.scatter(P[:, 0], P[:, 1], P[:, 2], s=4, color="C0", depthshade=False)
            names = ("x", "y", "z") if P.shape[1] == 3 else ("x1", "x2", "x3")
            ax.set_xlabel(names[0])
            ax.set_ylabel(names[1])
            ax.set_zlabel(names[2])
            if P.shape[1] > 3:      # n-D points (issue 15): their first three coordinates, no feature drawn
                ax.text2D(0.0, 1.0, f"the first 3 of the points' {P.shape[1]} coordinates", fontsize=8,
                          transform=ax.transAxes, va="top")
                reference = None
        if reference:
            try:
                _draw_feature(ax, feature, reference, P)
            except (KeyError, TypeError, ValueError):
                pass  # a representation this picture does not know: show the points alone
        if P.shape[1] == 3:
            from matplotlib.ticker import MaxNLocator

            lo, hi = P.min(axis=0), P.max(axis=0)
            mid, half = (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, 1e-12)
            if coordinates == "polar" or reference and feature == "sphere" and "radius" in reference:
                # the whole sphere, not only the scanned cap
                half = max(half, float(reference["radius"]) * 1.05) if reference else half
            ax.set_xlim(mid[0] - half, mid[0] + half)
            ax.set_ylim(mid[1] - half, mid[1] + half)
            ax.set_zlim(mid[2] - half, mid[2] + half)
            for axis in (ax.xaxis, ax.yaxis, ax.zaxis):  # large coordinates: few ticks, so labels never collide
                axis.set_major_locator(MaxNLocator(4))
            ax.tick_params(labelsize=8)
            if coordinates == "polar":
                # the scanner sits at the origin, far outside the picture: an arrow toward it, with its distance
                c = P.mean(axis=0)
                dist = float(np.linalg.norm(c))
                if dist > 0:
                    toward = -c / dist * half * 0.9
                    ax.quiver(*c, *toward, color="k", lw=1.2, arrow_length_ratio=0.15)
                    away = f"{dist / 1000:.1f} m" if dist >= 1000 else f"{dist:.0f} mm"
                    ax.text2D(0.0, 1.0, f"arrow: toward the scanner at the origin, {away} away", fontsize=8,
                              transform=ax.transAxes, va="top")
        ax.set_title(title, fontsize=10)
        return _svg(fig)


def _f(x):
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


UNIT_NAMES = {"mm": "lengths", "rad": "angles"}


def chart_svg(*, measures: dict, title: str) -> bytes:
    """|deviation| of each measure with its guaranteed bound, against its MPE (log scale, one panel per unit).

    The whisker spans |value| ± bound (clipped at the panel's floor), the x-range takes in every whisker
    and MPE, each bar is labelled with its value, and the legend sits below the panels, off the data.
    """
    groups: dict = {}
    for name, m in measures.items():
        groups.setdefault(m.get("unit") or "", []).append((name, m))
    with _LOCK:
        fig = Figure(figsize=(6.4, 1.3 + 0.6 * len(measures) + 0.7 * len(groups)), layout="constrained")
        axes = fig.subplots(len(groups), 1, squeeze=False)[:, 0]
        handles = {}
        for ax, (unit, items) in zip(axes, groups.items()):
            ys = np.arange(len(items))
            vals = [abs(_f(m.get("value")) or 0.0) for _, m in items]
            bounds = [_f(m.get("bound")) or 0.0 for _, m in items]
            mpes = [_f(m.get("mpe")) for _, m in items]
            positive = [v for v in vals + bounds + [m for m in mpes if m] if v > 0]
            floor = min(positive) / 10 if positive else 1e-16
            top = max([v + b for v, b in zip(vals, bounds)] + [m for m in mpes if m] + [floor * 10])
            shown = [max(v, floor) for v in vals]
            # a bar from the floor to |value| (none for an exact 0, whose whisker alone shows the bound)
            bars = ax.barh(ys, vals, left=floor, height=0.5, color="C0", alpha=0.8)
            handles["|deviation|"] = bars
            lo = [max(v - b, floor) for v, b in zip(vals, bounds)]
            hi = [max(v + b, floor) for v, b in zip(vals, bounds)]
            err = ax.errorbar(shown, ys, xerr=[np.subtract(shown, lo), np.subtract(hi, shown)], fmt="none",
                              ecolor="k", capsize=4, lw=1)
            handles["guaranteed bound (|value| ± bound)"] = err
            for y, mpe in zip(ys, mpes):
                if mpe:
                    (line,) = ax.plot([mpe, mpe], [y - 0.4, y + 0.4], color="C3", lw=2)
                    handles["MPE"] = line
            for y, v, h, (_, m) in zip(ys, vals, hi, items):
                ax.annotate(f"{v:.2g}" if v else "0", (h, y), xytext=(4, 0), textcoords="offset points",
                            va="center", fontsize=7, color="#333")
            ax.set_xscale("log")
            ax.set_xlim(floor, top * 30)
            ax.set_ylim(len(items) - 0.5, -0.5)
            ax.set_yticks(ys, [n for n, _ in items])
            label = UNIT_NAMES.get(unit, "measures")
            ax.set_title(f"{label} ({unit})" if unit else label, fontsize=9, loc="left")
            ax.set_xlabel(f"|deviation| ({unit})" if unit else "|deviation|")
        fig.suptitle(title, fontsize=10)
        fig.legend(list(handles.values()), list(handles), loc="outside lower center", ncol=len(handles), fontsize=7,
                   frameon=False)
        return _svg(fig)


def signed_distances(feature: str, p: dict, points, origin=None) -> np.ndarray | None:
    """Orthogonal distances of the points to the feature ``p`` (canonical), float64, signed where the feature
    has an outside (spheres, circles in their plane, cylinders, cones, tori, planes); None for a feature not
    drawn here.  Everything is shifted by ``origin`` exactly (in decimals) first, so that far-off data keep
    their small residuals."""
    from decimal import Decimal

    if feature not in ("sphere", "circle2d", "circle3d", "plane", "line2d", "line3d", "cylinder", "cone", "torus",
                       "ellipse", "ellipsoid", "hyperplane", "hypersphere", "flat"):
        return None
    o = [Decimal(x) for x in origin] if origin else [Decimal(0)] * len(points[0])
    P = np.array([[float(Decimal(x) - c) for x, c in zip(row, o)] for row in points], float)
    if feature in ("ellipse", "ellipsoid"):
        # in the principal frame, the foot point's root t (reference.geometry.quadric_distance); positive outside
        from reference.geometry.quadric_distance import distance_terms
        from reference.numerics.arith import F64

        c = np.array([float(Decimal(x) - k) for x, k in zip(p["center"], o)])
        if feature == "ellipse":
            u = _unit(_vec(p["axis"]))
            rows = np.array([u, [-u[1], u[0]]])
        else:
            rows = _vec(p["axes"]).reshape(3, 3)
            rows = rows / np.linalg.norm(rows, axis=1)[:, None]
        Y = [(P - c) @ r for r in rows]
        t, phi, _, _ = distance_terms(Y, [float(x) for x in p["semi_axes"]], F64, 0)
        return np.where(t >= 0, 1.0, -1.0) * np.sqrt(phi)

    def pos(name):
        return np.array([float(Decimal(x) - c) for x, c in zip(p[name], o)], float)

    if feature in ("sphere", "circle2d", "hypersphere"):
        return np.linalg.norm(P - pos("center"), axis=1) - float(p["radius"])
    if feature in ("plane", "hyperplane"):
        return (P - pos("point")) @ _unit(_vec(p["normal"]))
    if feature == "flat":            # the distance to the flat, across its directions (orthonormal rows)
        d = P - pos("point")
        B = np.array([[float(x) for x in row] for row in p["directions"]], float)
        return np.linalg.norm(d - (d @ B.T) @ B, axis=1)
    if feature in ("line2d", "line3d"):
        a, n = pos("point"), _unit(_vec(p["direction"]))
        d = P - a
        return np.linalg.norm(d - np.outer(d @ n, n), axis=1)
    centre = pos("center") if feature in ("circle3d", "torus") else pos("point")
    n = _unit(_vec(p["normal"] if feature in ("circle3d", "torus") else p["direction"]))
    d = P - centre
    h = d @ n
    rho = np.linalg.norm(d - np.outer(h, n), axis=1)
    if feature == "cylinder":
        return rho - float(p["radius"])
    if feature == "cone":
        half = math.radians(float(p["apex_angle_deg"])) / 2
        return (rho - float(p["radius"]) - h * math.tan(half)) * math.cos(half)
    if feature == "circle3d":
        return np.hypot(h, rho - float(p["radius"]))
    return np.hypot(h, rho - float(p["major_radius"])) - float(p["minor_radius"])


def residuals_svg(*, residuals: np.ndarray, units: str, title: str, signed: bool) -> bytes:
    """The reference's residual of every point, in point order, with ± the rms."""
    with _LOCK:
        fig = Figure(figsize=(6.4, 2.6), layout="constrained")
        ax = fig.add_subplot()
        idx = np.arange(1, len(residuals) + 1)
        ax.scatter(idx, residuals, s=6 if len(residuals) < 2000 else 1, color="C0")
        rms = float(np.sqrt(np.mean(residuals ** 2))) if len(residuals) else 0.0
        for y in ((rms, -rms) if signed else (rms,)):
            ax.axhline(y, color="C3", lw=0.8, ls="--")
        ax.axhline(0, color="k", lw=0.6)
        ax.set_xlabel("point")
        ax.set_ylabel(f"{'signed ' if signed else ''}distance ({units})")
        ax.set_title(title + f" (dashed: {'±' if signed else ''}rms = {rms:.3g} {units})", fontsize=9)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4))
        return _svg(fig)
