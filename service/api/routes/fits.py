"""POST /v1/fits: a certified reference fit of the caller's own points."""
from __future__ import annotations

from typing import Annotated

import anyio
from fastapi import APIRouter, Body, Request
from fastapi.responses import JSONResponse

from ...errors import LimitExceeded, error_responses
from ...schemas import FitCreate, FitPublic
from ...services.fitting import run_fit
from ...services.test_runs import refuse_open_blind_points
from ..decimal_json import DecimalRoute
from ..deps import SettingsDep
from ..examples import FIT_EXAMPLES

router = APIRouter(prefix="/fits", tags=["fits"], route_class=DecimalRoute)

@router.post("", operation_id="create_fit", response_model=FitPublic, summary="Fit your own points",
             responses=error_responses(400, 409, 413))
async def create_fit(body: Annotated[FitCreate, Body(openapi_examples=FIT_EXAMPLES)], settings: SettingsDep,
                     request: Request):
    """Certified reference fit of the points sent (least squares, or a contact-based criterion: minimum zone,
    minimum circumscribed, maximum inscribed), within the service's size and time limits.

    The fit runs in a separate process; it is stopped, and the request answered
    with 422, when it exceeds the time limit.  The points of a blind dataset of a test run still open, and near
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
    async with request.app.state.fit_semaphore:
        doc = await anyio.to_thread.run_sync(
            lambda: run_fit(pool=request.app.state.fit_pool, feature=body.feature, points=points, criterion=body.criterion,
                            coordinates=body.coordinates, radius=None if body.radius is None else str(body.radius),
                            digits=body.digits, sigma=body.sigma, timeout_s=settings.fit_timeout_s)
        )
    return JSONResponse(doc)
