"""POST /v1/fits: a certified reference fit of the caller's own points."""
from __future__ import annotations

from typing import Annotated

import anyio
from fastapi import APIRouter, Body, Request
from fastapi.responses import JSONResponse, Response

from reference.geometry import FIT_CRITERIA

from ...errors import LimitExceeded, error_responses
from ...schemas import FitCreate, FitPublic
from ...services.fitting import fit_answer, fit_request
from ...services.test_runs import refuse_open_blind_points
from ..decimal_json import DecimalRoute
from ..deps import SettingsDep
from ..examples import FIT_EXAMPLES

router = APIRouter(prefix="/fits", tags=["fits"], route_class=DecimalRoute)

@router.post("", operation_id="create_fit", response_model=FitPublic, summary="Fit your own points",
             responses=error_responses(400, 409, 413, 503))
async def create_fit(body: Annotated[FitCreate, Body(openapi_examples=FIT_EXAMPLES)], settings: SettingsDep,
                     request: Request):
    """Certified reference fit of the points sent (least squares, or a contact-based criterion: minimum zone,
    minimum circumscribed, maximum inscribed), within the service's size and time limits.

    The fit is a job on the service's queue, computed in a separate process; it is stopped, and the request
    answered with 422, when it exceeds the time limit, and stopped when the client hangs up.  When the queue is
    full the answer is 503 with Retry-After.  The points of a blind dataset of a test run still open, and near
    copies of them (shifted, reordered, rotated, a point dropped), are refused with 409 until the run's results
    are in: the service is no oracle for its own blind test.
    """
    n = len(body.points)
    if n > settings.fit_max_points:
        raise LimitExceeded(f"a reference fit takes at most {settings.fit_max_points} points, got {n}")
    if body.digits > settings.fit_max_digits:
        raise LimitExceeded(f"a reference fit certifies at most {settings.fit_max_digits} digits, got {body.digits}")
    points = [[str(x) for x in row] for row in body.points]

    def check():
        with request.app.state.engine.connect() as conn:
            refuse_open_blind_points(connection=conn, points=points, coordinates=body.coordinates)

    await anyio.to_thread.run_sync(check)
    # no criterion: the feature's first (a paraboloid has only height); an unknown feature is the fit's to refuse
    criterion = body.criterion if body.criterion is not None else FIT_CRITERIA.get(body.feature, ("orthogonal",))[0]
    job = fit_request(feature=body.feature, points=points, criterion=criterion, coordinates=body.coordinates,
                      radius=None if body.radius is None else str(body.radius), digits=body.digits, sigma=body.sigma,
                      dimension=body.dimension)
    answer = await request.app.state.jobs.run_async(job, settings.fit_timeout_s, request.is_disconnected)
    if answer is None:      # the client hung up: the job was revoked (stopped if it ran), nobody reads this
        return Response(status_code=499)
    return JSONResponse(fit_answer(None if answer.get("status") == "timeout" else answer, settings.fit_timeout_s))
