"""The contact-based criteria's published result: a :class:`ContactSolution` made a :class:`FitResult`.

:func:`reference.fitting.fit.fit` hands a contact-based criterion
(``minimum_zone``, ``minimum_circumscribed``, ``maximum_inscribed``) to the
solver that :mod:`reference.fitting.minimax` registers for the feature, and
this module turns its answer into the same record a least-squares fit
publishes: the parameters with their verified bounds, ``certified_digits`` by
the same rule (the worst parameter's significant digits, a position judged
against the data's extent about their centroid), plus ``optimality`` and the
contacts.  There is no covariance: a contact-based optimum depends on a few
points only, and no propagation through the contacts' equations is offered.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from mpmath import mp

from ..errors import CertificationError, InputError
from ..geometry import get_feature
from ..numerics.arith import F64
from .minimax import get_solver

__all__ = ["contact_fit", "NO_COVARIANCE"]

NO_COVARIANCE = ("no covariance is given for a contact-based criterion: the optimum is decided by the contact "
                 "points alone, and its uncertainty is not a propagation of independent noise over all points")


def _digits(feat, name, values, bounds, extent) -> int:
    vals = values if isinstance(values, list) else [values]
    bnds = bounds if isinstance(bounds, list) else [bounds]
    mids = [abs(mp.mpf(v)) for v in vals]
    if name in feat.position_entries:
        scale = max(max(mids), mp.mpf(extent))
    elif name == feat.direction_entry:
        scale = mp.mpf(1)
    else:
        scale = max(mids) or mp.mpf(extent)
    worst = max(mp.mpf(b) for b in bnds)
    if worst == 0:
        return 10**6
    return int(math.floor(float(mp.log10(scale / worst))))


def _rms(feat, params, X) -> str:
    """The rms orthogonal distance of the points to the published feature, in float64 (an indication).

    Far from the origin a float64 distance can cancel to the square root of a
    negative number (a line in space 10⁵ mm out); then the points and the
    feature's position are taken about the points' mean first.  Where the
    direct sum is finite it is kept as it is, so published values do not move.
    """
    def rms(X, shift):
        with np.errstate(all="ignore"):
            p64 = {k: (np.array([float(x) for x in v]) if isinstance(v, list) else float(v))
                   for k, v in params.items() if k != "zone"}
            for k in feat.position_entries:
                if k in p64:
                    p64[k] = p64[k] - shift
            chart = feat.chart_for(p64)
            q = feat.from_canonical(p64, chart)
            r = np.asarray(feat.residuals(q, chart, X - shift, F64), dtype=float)
        return f"{float(np.sqrt(np.mean(r ** 2))):.6e}" if np.all(np.isfinite(r)) else ""

    return rms(X, 0.0) or rms(X, X.mean(axis=0))


def contact_fit(feature, points, *, criterion, coordinates, radius, digits, sigma):
    """The certified contact-based fit of ``feature`` to ``points`` as a :class:`FitResult`."""
    from .fit import STATUS_MESSAGES, FitResult, _failure

    feat = get_feature(feature, criterion, coordinates)
    solve = get_solver(feature, criterion)
    if coordinates != "cartesian":
        raise InputError(f"the {criterion} criterion takes cartesian points, not {coordinates} range data")
    if radius is not None:
        raise InputError(f"a known radius does not apply to the {criterion} criterion, whose radius is its answer")
    if not isinstance(digits, int) or isinstance(digits, bool) or not 1 <= digits <= 200:
        raise InputError(f"digits must be an integer from 1 to 200, got {digits!r}")
    try:
        rows = [list(r) for r in points]
    except TypeError:
        raise InputError("the points must be a list of coordinate rows") from None
    n = len(rows)
    try:
        sol = solve(rows, digits=digits)
    except CertificationError as exc:
        # the solver's sentence says which proof failed (a hull, a sign, the contacts' conditions): lead with
        # it, not with the least-squares wording about an enclosure
        return replace(_failure(feat, criterion, n, "uncertified", str(exc)),
                       message=f"the {criterion} {feature} could not be certified: {exc}")
    # the solver has read every coordinate exactly; float64 copies suffice for the extent and the rms
    X = np.array([[float(v) for v in r] for r in rows], dtype=float)
    Xc = X - X.mean(axis=0)
    extent = max(float(np.max(np.abs(Xc))), 1e-300)
    certified = min(_digits(feat, k, v, sol.bounds[k], extent) for k, v in sol.parameters.items())
    certified = min(certified, digits + 6)
    status = "certified" if certified >= digits else "uncertified"
    message = STATUS_MESSAGES[status] if status == "certified" else (
        f"the optimality of the contacts is proven, but the parameters are certified to {certified} of the "
        f"{digits} requested digits")
    objective_name = "zone" if criterion == "minimum_zone" else "radius"
    return FitResult(
        feature=feature, criterion=criterion, n_points=n,
        parameters=dict(sol.parameters), bounds=dict(sol.bounds), certified_digits=certified,
        rms_residual=_rms(feat, sol.parameters, X), objective=sol.parameters[objective_name],
        condition=math.nan, status=status, message=message,
        covariance=[], covariance_parameters=(), sigma=math.nan, sigma_source="none",
        working_digits=digits + 40, starts=0, distinct_minima=1, mode=None, ill_conditioned=False,
        warnings=tuple(sol.warnings) + (NO_COVARIANCE,) + (
            ("the stated sigma is not used, since no covariance is given",) if sigma is not None else ()),
        optimality=sol.optimality,
        contact={"points": list(sol.contacts), "multipliers": list(sol.multipliers), "margin": sol.margin,
                 "certificate": sol.certificate},
        internal={"contact_solution": sol},
    )

