"""Server-rendered pages for people (no JavaScript): home, catalogue, dataset, submission, report."""
from __future__ import annotations

import json
from pathlib import Path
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
from ..security import same_origin
from ..services.datasets import dataset_info, public_document
from ..services.evaluations import create, stored_document
from .pictures import chart_svg, dataset_svg
from .templating import templates

router = APIRouter(include_in_schema=False)

SVG = "image/svg+xml"
STATIC_DIR = Path(__file__).resolve().parents[1] / "static"


@router.get("/favicon.svg")
@router.get("/favicon.ico")
def favicon():
    """The site's icon (browsers ask for /favicon.ico on every page that names none)."""
    return Response((STATIC_DIR / "favicon.svg").read_bytes(), media_type=SVG,
                    headers={"Cache-Control": "public, max-age=86400"})


@router.get("/", response_class=HTMLResponse)
def home(request: Request, session: SessionDep):
    counts = session.execute(select(Dataset.feature, func.count()).where(Dataset.blind.is_(False))
                             .group_by(Dataset.feature).order_by(Dataset.feature)).all()
    return templates.TemplateResponse(request, "home.html", {"counts": counts})


@router.get("/conventions", response_class=HTMLResponse)
def conventions(request: Request):
    """docs/conventions.md: canonical parameters, accepted forms, measures, quantization, verdicts."""
    from .docs import conventions_html

    title, body = conventions_html()
    return templates.TemplateResponse(request, "conventions.html", {"title": title, "body": body})


@router.get("/datasets", response_class=HTMLResponse)
def catalogue(
    request: Request, session: SessionDep,
    feature: Annotated[str | None, Query(max_length=40)] = None,
    criterion: Annotated[str | None, Query(max_length=40)] = None,
    difficulty: Annotated[str | None, Query(max_length=40)] = None,
    suite: Annotated[str | None, Query(max_length=60)] = None,
    coordinates: Annotated[str | None, Query(max_length=20)] = None,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
):
    from ..errors import ValidationFailed
    from ..services.catalogue import check_filters

    filters = {"feature": feature or None, "criterion": criterion or None, "difficulty": difficulty or None,
               "suite": suite or None, "coordinates": coordinates or None}
    check_filters(session=session, feature=filters["feature"], criterion=filters["criterion"],
                  difficulty=filters["difficulty"], suite=filters["suite"])
    if filters["coordinates"] not in (None, "cartesian", "polar"):
        raise ValidationFailed(f"unknown coordinates {coordinates!r}; known coordinates: cartesian, polar")
    limit = 100
    rows, count = crud.list_datasets(session=session, limit=limit, offset=offset, **filters)
    base = {k: v for k, v in filters.items() if v}

    def page(o):
        return "/datasets?" + urlencode({**base, "offset": o})

    return templates.TemplateResponse(request, "catalogue.html", {
        "rows": rows, "count": count, "sizes": {r.id: _size_text(session, r.id, r.points_sha256) for r in rows}, "offset": offset, "filters": filters, "features": FEATURES,
        "criteria": sorted({c for cs in CRITERIA.values() for c in cs}),
        "suites": list(session.scalars(select(Dataset.suite).where(Dataset.blind.is_(False)).distinct().order_by(Dataset.suite))),
        "prev_url": page(max(0, offset - limit)) if offset > 0 else None,
        "next_url": page(offset + limit) if offset + limit < count else None,
    })


def _size_text(session, dataset_id: str, points_sha256: str) -> str:
    """The catalogue's size column, computed once per dataset version (the document is parsed only then)."""
    hit = _SIZES.get((dataset_id, points_sha256))
    if hit is None:
        doc = json.loads(session.scalar(select(Dataset.document).where(Dataset.id == dataset_id)) or "{}")
        hit = _SIZES[(dataset_id, points_sha256)] = size_text(doc)
    return hit


_SIZES: dict = {}


def _short(x: float) -> str:
    """Whole units from 100 up (1,214 rather than 1.21e+03), three significant digits below."""
    return f"{x:,.0f}" if 100 <= abs(x) < 1e9 else f"{x:.3g}"


def size_text(doc: dict) -> str:
    """'r 3.84 · 200° · 14.2 across': the feature's size, the arc, cap or sector the points cover (designed
    datasets), and the diagonal of the points' bounding box, in the data's units."""
    from .pictures import cartesian_points

    parts = []
    params = (doc.get("reference") or {}).get("parameters") or {}
    for name, label in (("radius", "r"), ("major_radius", "R")):
        if isinstance(params.get(name), str):
            parts.append(f"{label} {_short(float(params[name]))}")
            break
    extent = (doc.get("design") or {}).get("extent_deg")
    if extent is not None:
        parts.append(f"{float(extent):g}°")
    try:
        P = cartesian_points(doc.get("points") or [], doc.get("coordinates", "cartesian"))
        if len(P):
            parts.append(f"{_short(float(((P.max(axis=0) - P.min(axis=0)) ** 2).sum() ** 0.5))} across")
    except (TypeError, ValueError):
        pass
    return " · ".join(parts) or "—"


@router.get("/datasets/{dataset_id}", response_class=HTMLResponse)
def dataset_page(dataset_id: str, request: Request, session: SessionDep):
    info = dataset_info(session=session, dataset_id=dataset_id)
    doc = public_document(info)
    ref = doc.get("reference")
    return templates.TemplateResponse(request, "dataset.html", {
        "d": info, "reference": ref, "noise_u": _noise_uncertainties(ref), "nist": doc.get("nist") if ref else None})


def _noise_uncertainties(ref) -> dict:
    """Each canonical entry's standard uncertainty from the data's noise: √ of the covariance's diagonal."""
    cov = (ref or {}).get("covariance") or {}
    names, matrix = cov.get("parameters") or [], cov.get("matrix") or []
    out: dict = {}
    for i, label in enumerate(names):
        name, _, index = label.partition("[")
        try:
            var = float(matrix[i][i])
        except (IndexError, TypeError, ValueError):
            var = float("nan")
        text = f"{var ** 0.5:.2g}" if var == var and var >= 0 else "—"
        if index:
            out.setdefault(name, []).append(text)
        else:
            out[name] = text
    return out


@router.get("/datasets/{dataset_id}/picture.svg")
def dataset_picture(dataset_id: str, session: SessionDep):
    info = dataset_info(session=session, dataset_id=dataset_id)
    ref = public_document(info).get("reference")
    svg = dataset_svg(points=info.document["points"], feature=info.feature, coordinates=info.coordinates,
                      reference=ref.get("parameters") if ref else None,
                      title=f"{info.id}: {info.n_points} points" + (" and the reference fit" if ref else ""))
    return Response(svg, media_type=SVG, headers={"Cache-Control": "public, max-age=3600"})


def example_parameters(feature: str) -> str:
    """A placeholder result in the feature's canonical parameters (the form's hint follows the dataset)."""
    from reference.geometry import get_feature

    feat = get_feature(feature, CRITERIA[feature][0])
    values = {"position": ["1.23456", "2.34567", "3.45678"], "direction": ["0.0", "0.0", "1.0"]}
    out = {}
    for name, length in feat.canonical_shape.items():
        if name == "apex_angle_deg":
            out[name] = "30.0"
        elif name == "coefficients":        # the paraboloid's p1 … p6
            out[name] = ["0.01", "0.0", "0.01", "0.5", "-0.25", "12.5"]
        elif length:
            kind = "position" if name in ("center", "point") else "direction"
            out[name] = values[kind][:length] if kind == "position" or length == 3 else ["1.0", "0.0"]
        else:
            out[name] = "10.00001"
    return json.dumps(out)


@router.get("/datasets/{dataset_id}/residuals.svg")
def dataset_residuals(dataset_id: str, session: SessionDep):
    """Each point's orthogonal distance to the reference (open datasets of the orthogonal criterion)."""
    from ..errors import FormatUnavailable
    from .pictures import residuals_svg, signed_distances

    info = dataset_info(session=session, dataset_id=dataset_id)
    ref = public_document(info).get("reference")
    d = None
    if ref and info.coordinates == "cartesian" and info.criterion == "orthogonal":
        d = signed_distances(info.feature, ref["parameters"], info.document["points"], ref.get("frame_origin"))
    if d is None:
        raise FormatUnavailable(f"dataset {info.id!r} has no residual plot (only open datasets fitted by orthogonal "
                                "least squares to Cartesian points have one)")
    svg = residuals_svg(residuals=d, units=info.units, title=f"{info.id}: residuals of the reference",
                        signed=info.feature not in ("line2d", "line3d", "circle3d"))
    return Response(svg, media_type=SVG, headers={"Cache-Control": "public, max-age=3600"})


def _form_page(request, session, form, error=None, status=200):
    ids = list(session.scalars(select(Dataset.id).where(Dataset.blind.is_(False)).order_by(Dataset.id).limit(1000)))
    feature = session.scalar(select(Dataset.feature).where(Dataset.id == (form.get("dataset_id") or "").strip()))
    placeholder = example_parameters(feature or "sphere")
    return templates.TemplateResponse(request, "submit.html", {"form": form, "error": error, "dataset_ids": ids,
                                                               "feature": feature, "placeholder": placeholder},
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
    if not same_origin(request.headers, request.app.state.settings.public_url):
        # a strict Origin check instead of a CSRF token: browsers send Origin with every form POST
        return _form_page(request, session, form, "the form must be sent from this service's own page (the "
                                                  "request's Origin names another site, or none)", 403)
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
                                                        participant_id=None, batch=False,
                                                        pool=request.app.state.scoring_pool))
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
    measures = e.get("measures", {}).values()
    # what each "—" of the tables stands for, said under them
    missing_mpe = sorted({"angles" if m.get("unit") == "rad" else "lengths" for m in measures if not m.get("mpe")})
    missing_noise = bool(e.get("measurement_noise")) and any(not m.get("noise_uncertainty") for m in measures)
    return templates.TemplateResponse(request, "report.html", {"e": e, "submitted": submitted,
                                                               "missing_mpe": missing_mpe, "missing_noise": missing_noise})


@router.get("/evaluations/{evaluation_id}/chart.svg")
def report_chart(evaluation_id: str, session: SessionDep):
    e = json.loads(stored_document(session=session, evaluation_id=evaluation_id))
    svg = chart_svg(measures=e["measures"], title=f"{e['dataset_id']}: |deviation| against MPE")
    return Response(svg, media_type=SVG, headers={"Cache-Control": "public, max-age=86400, immutable"})
