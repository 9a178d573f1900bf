"""Server-rendered pages for people (no JavaScript): home, catalogue, dataset, submission, report."""
from __future__ import annotations

import json
from typing import Annotated
from urllib.parse import urlencode

from fastapi import APIRouter, File, Form, Query, Request, UploadFile
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from pydantic import ValidationError
from sqlalchemy import func, select

from reference.errors import FitrefError
from reference.geometry import CRITERIA, FEATURES

from .. import crud
from ..api.decimal_json import loads
from ..api.deps import SessionDep
from ..errors import ServiceError
from ..models import Dataset
from ..schemas import EvaluationCreate
from ..services.datasets import dataset_info, public_document
from ..services.evaluations import create, stored_document
from .pictures import chart_svg, dataset_svg
from .templating import templates

router = APIRouter(include_in_schema=False)

SVG = "image/svg+xml"


@router.get("/", response_class=HTMLResponse)
def home(request: Request, session: SessionDep):
    counts = session.execute(select(Dataset.feature, func.count()).where(Dataset.blind.is_(False))
                             .group_by(Dataset.feature).order_by(Dataset.feature)).all()
    return templates.TemplateResponse(request, "home.html", {"counts": counts})


@router.get("/datasets", response_class=HTMLResponse)
def catalogue(
    request: Request, session: SessionDep,
    feature: Annotated[str | None, Query(max_length=40)] = None,
    criterion: Annotated[str | None, Query(max_length=40)] = None,
    difficulty: Annotated[str | None, Query(max_length=40)] = None,
    suite: Annotated[str | None, Query(max_length=60)] = None,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
):
    filters = {"feature": feature or None, "criterion": criterion or None, "difficulty": difficulty or None,
               "suite": suite or None}
    limit = 100
    rows, count = crud.list_datasets(session=session, limit=limit, offset=offset, **filters)
    base = {k: v for k, v in filters.items() if v}

    def page(o):
        return "/datasets?" + urlencode({**base, "offset": o})

    return templates.TemplateResponse(request, "catalogue.html", {
        "rows": rows, "count": count, "offset": offset, "filters": filters, "features": FEATURES,
        "criteria": sorted({c for cs in CRITERIA.values() for c in cs}),
        "suites": list(session.scalars(select(Dataset.suite).where(Dataset.blind.is_(False)).distinct().order_by(Dataset.suite))),
        "prev_url": page(max(0, offset - limit)) if offset > 0 else None,
        "next_url": page(offset + limit) if offset + limit < count else None,
    })


@router.get("/datasets/{dataset_id}", response_class=HTMLResponse)
def dataset_page(dataset_id: str, request: Request, session: SessionDep):
    info = dataset_info(session=session, dataset_id=dataset_id)
    doc = public_document(info)
    return templates.TemplateResponse(request, "dataset.html", {"d": info, "reference": doc.get("reference")})


@router.get("/datasets/{dataset_id}/picture.svg")
def dataset_picture(dataset_id: str, session: SessionDep):
    info = dataset_info(session=session, dataset_id=dataset_id)
    ref = public_document(info).get("reference")
    svg = dataset_svg(points=info.document["points"], feature=info.feature, coordinates=info.coordinates,
                      reference=ref.get("parameters") if ref else None,
                      title=f"{info.id}: {info.n_points} points" + (" and the reference fit" if ref else ""))
    return Response(svg, media_type=SVG, headers={"Cache-Control": "public, max-age=3600"})


def _form_page(request, session, form, error=None, status=200):
    ids = list(session.scalars(select(Dataset.id).where(Dataset.blind.is_(False)).order_by(Dataset.id).limit(1000)))
    return templates.TemplateResponse(request, "submit.html", {"form": form, "error": error, "dataset_ids": ids},
                                      status_code=status)


@router.get("/submit", response_class=HTMLResponse)
def submit_form(request: Request, session: SessionDep, dataset_id: Annotated[str | None, Query(max_length=120)] = None):
    return _form_page(request, session, {"dataset_id": dataset_id})


@router.post("/submit", response_class=HTMLResponse)
async def submit_post(
    request: Request, session: SessionDep,
    dataset_id: Annotated[str, Form(max_length=120)] = "",
    parameters: Annotated[str, Form(max_length=1_000_000)] = "",
    mpe_length: Annotated[str, Form(max_length=60)] = "",
    mpe_angle: Annotated[str, Form(max_length=60)] = "",
    software: Annotated[str, Form(max_length=300)] = "",
    numbers: Annotated[str, Form(max_length=20)] = "",
    file: Annotated[UploadFile | None, File()] = None,
):
    form = {"dataset_id": dataset_id, "parameters": parameters, "mpe_length": mpe_length, "mpe_angle": mpe_angle,
            "software": software, "numbers": numbers}
    text = parameters.strip()
    if file is not None and file.filename:
        raw = await file.read()
        try:
            text = raw.decode("utf-8").strip()
        except UnicodeDecodeError:
            return _form_page(request, session, form, "the uploaded file is not UTF-8 text", 422)
        form["parameters"] = text
    try:
        item = _evaluation_from_form(dataset_id.strip(), text, mpe_length.strip(), mpe_angle.strip(), software.strip(),
                                     numbers.strip())
        from starlette.concurrency import run_in_threadpool

        ids, _ = await run_in_threadpool(lambda: create(engine=request.app.state.engine, items=[item],
                                                        participant_id=None, batch=False))
    except (FitrefError, ServiceError) as exc:
        return _form_page(request, session, form, getattr(exc, "message", None) or str(exc),
                          getattr(exc, "status_code", 422))
    return RedirectResponse(f"/evaluations/{ids[0]}", status_code=303)


def _evaluation_from_form(dataset_id, text, mpe_length, mpe_angle, software, numbers="") -> EvaluationCreate:
    if not dataset_id:
        raise ServiceError("give the id of the dataset the result was computed on", 422)
    if not text:
        raise ServiceError("paste the fitted parameters as JSON, or upload a result file", 422)
    try:
        params = loads(text)
    except json.JSONDecodeError as exc:
        raise ServiceError(f"the parameters are not valid JSON ({exc.msg}, line {exc.lineno})", 422) from None
    if isinstance(params, dict) and isinstance(params.get("parameters"), dict):
        # a whole result document: its own "numbers" rule, unless the form chooses one
        numbers = numbers or params.get("numbers") or ""
        params = params["parameters"]
    if not isinstance(params, dict):
        raise ServiceError('the parameters must be a JSON object such as {"center": [...], "radius": ...}', 422)
    mpe = {k: v for k, v in (("length", mpe_length), ("angle", mpe_angle)) if v}
    sw = None
    if software:
        name, _, version = software.rpartition(" ") if " " in software else (software, "", "")
        sw = {"name": name or software, "version": version}
    try:
        return EvaluationCreate(dataset_id=dataset_id, parameters=params, mpe=mpe or None, software=sw,
                                numbers=numbers or None)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"])
        raise ServiceError(f"{where} is invalid: {err['msg']}", 422) from None


@router.get("/evaluations/{evaluation_id}", response_class=HTMLResponse)
def report_page(evaluation_id: str, request: Request, session: SessionDep):
    e = json.loads(stored_document(session=session, evaluation_id=evaluation_id))
    submitted = json.dumps(e.get("submission", {}).get("parameters"))
    return templates.TemplateResponse(request, "report.html", {"e": e, "submitted": submitted})


@router.get("/evaluations/{evaluation_id}/chart.svg")
def report_chart(evaluation_id: str, session: SessionDep):
    e = json.loads(stored_document(session=session, evaluation_id=evaluation_id))
    svg = chart_svg(measures=e["measures"], title=f"{e['dataset_id']}: |deviation| against MPE")
    return Response(svg, media_type=SVG, headers={"Cache-Control": "public, max-age=86400, immutable"})
