"""The ``fitref`` command line.

Exit status: 0 when the fit is certified, 1 when a result was printed but is
not certified (its ``status`` says why), 2 for bad input (one sentence on
stderr, nothing on stdout).
"""
from __future__ import annotations

import json
from dataclasses import replace
from typing import Annotated, Optional

import numpy as np
import typer

from reference.errors import FitrefError, InputError
from reference.geometry import FIT_CRITERIA, FIT_FEATURES, NDIM_FEATURES, get_feature
from reference.formats.io import AXIS_NAMES, POLAR_NAMES, axis_names, read_points, select_columns

from .cli_client import register as _register_client
from .cli_generate import generate_command
from .cli_service import register as _register_service
from .cli_trust import register as _register_trust

app = typer.Typer(add_completion=False, no_args_is_help=True, help="Certified reference fits for geometric fitting software.")

EXIT_NOT_CERTIFIED = 1
EXIT_BAD_INPUT = 2
# the columns of range data: range, azimuth, elevation (seed 000, eq. 3.1.1)


@app.callback()
def _root() -> None:
    """fitref: certified reference fits, datasets and scoring."""


def _fail(message: str) -> None:
    typer.echo(f"fitref: {message}", err=True)
    raise typer.Exit(EXIT_BAD_INPUT)


@app.command("fit")
def fit_command(
    feature: Annotated[str, typer.Argument(help=f"Feature to fit: {', '.join(FIT_FEATURES)}.", show_default=False)],
    points_file: Annotated[
        str,
        typer.Argument(
            help="Points: one 'x y' or 'x y z' per line (or x1 … xn for hyperplane and hypersphere; whitespace or commas; '#' comments), or a NIST .ds file.",
            show_default=False,
        ),
    ],
    digits: Annotated[int, typer.Option(help="Significant digits to certify.")] = 30,
    criterion: Annotated[Optional[str], typer.Option(help="Fit criterion (default: the feature's first, orthogonal but for the paraboloid's height): orthogonal (least squares), projected for circle3d, height, squared_lengths, quadratic_coefficients, or minimum_zone, minimum_circumscribed, maximum_inscribed where the feature has them.", show_default=False)] = None,
    sigma: Annotated[
        Optional[float],
        typer.Option(help="Coordinate standard uncertainty for the covariance (default: from the residuals)."),
    ] = None,
    columns: Annotated[
        Optional[str],
        typer.Option(help="Coordinates to use, e.g. 'x,z' or '1,3' (a 2D feature on 3-column points)."),
    ] = None,
    trace: Annotated[bool, typer.Option(help="Include the iteration trace in the JSON.")] = False,
    polar: Annotated[
        bool,
        typer.Option(help="Rows are range data 'd φ θ' (radians; θ from the x-y plane) from a scanner at the origin."),
    ] = False,
    radius: Annotated[
        Optional[str],
        typer.Option(help="A known sphere radius, held fixed (range data: seed 000's case).", show_default=False),
    ] = None,
    dimension: Annotated[
        Optional[int],
        typer.Option(help="A flat's dimension k (1 to n − 2 for points of n columns); required for 'flat'.",
                     show_default=False),
    ] = None,
) -> None:
    """Certified reference fit of FEATURE to the points in POINTS_FILE (least squares by default), printed as JSON."""
    from reference.fitting.fit import fit

    coordinates = "polar" if polar else "cartesian"
    if criterion is None:       # the feature's first criterion (a paraboloid has only height)
        criterion = FIT_CRITERIA[feature][0] if feature in FIT_CRITERIA else "orthogonal"
    try:
        # check names before reading a possibly large file
        feat = get_feature(feature, criterion, coordinates)
        if radius is not None:
            feat = feat.with_known(radius=radius)
        if polar and columns is not None:
            raise InputError("--columns does not apply to polar range data, whose rows are always d φ θ")
        pts = read_points(points_file)
        if polar and pts.n_columns != 3:
            raise InputError(f"polar range data need 3 values per line (d φ θ), but {points_file} has {pts.n_columns}")
        if feature in NDIM_FEATURES:            # issue 15: the points' width is the n-D feature's dimension
            feat = get_feature(feature, criterion, coordinates, dim=pts.n_columns if columns is None
                               else len(columns.split(",")), k=dimension)
        rows, used, dropped = select_columns(pts, feat.dim, columns)
        # the float64 starts may divide by zero or overflow on a degenerate start (a point on a cone's axis):
        # such a start gives a non-finite objective and is dropped, and the result is certified in intervals
        # whatever the starts, so numpy's RuntimeWarnings say nothing to the user
        with np.errstate(all="ignore"):
            result = fit(feature, rows, criterion=criterion, coordinates=coordinates, radius=radius, digits=digits,
                         sigma=sigma, dimension=dimension)
    except FitrefError as exc:
        _fail(str(exc))
    notes = []
    for j, value in dropped.items():
        kept = " and ".join(AXIS_NAMES[i] for i in used)
        notes.append(
            f"the points have 3 columns and {AXIS_NAMES[j]} is {value} on every line, "
            f"so the {feature} is fitted in the {kept} coordinates"
        )
    if notes:
        result = replace(result, warnings=tuple(notes) + tuple(result.warnings))
    doc = result.to_dict(include_trace=trace)
    doc["input"] = {
        "file": points_file,
        "format": "nist-ds" if pts.format == "ds" else "table",
        "columns": list(POLAR_NAMES) if polar else [axis_names(pts.n_columns)[i] for i in used],
        "dimension": len(used),
        "fixed": {AXIS_NAMES[j]: v for j, v in dropped.items()},
    }
    typer.echo(json.dumps(doc, indent=2))
    if result.status != "certified":
        raise typer.Exit(EXIT_NOT_CERTIFIED)


# --- fitref compare ------------------------------------------------------------

def _read_result(path: str, feature: str) -> dict:
    """A result document from JSON (numbers kept as written) or a NIST ``.fit`` file."""
    from pathlib import Path

    from reference.numerics.numbers import JSONNumber

    from reference.compare.submission import submission_from_nist
    from reference.formats.io import read_fit, read_json

    p = Path(path)
    if p.suffix.lower() == ".fit":
        return submission_from_nist(feature, read_fit(path, feature))
    # JSONNumber keeps the digits as written and says they came as a JSON number: the binary64 double it denotes
    return read_json(path, "result file", parse_float=JSONNumber, parse_int=JSONNumber)


def _compare_table(doc: dict, ref: dict) -> str:
    head = (f"dataset {doc['dataset_id']}: {doc['feature']}, {doc['criterion']} criterion; "
            f"reference certified to {ref.get('certified_digits', '?')} digits")
    noise = doc.get("measurement_noise")
    rows = [("measure", "value", "unit", "u", f"U (k={doc['coverage_factor']})", "bound", "MPE", "verdict")
            + (("u noise", "|value|/u noise") if noise else ())]
    for name, m in doc["measures"].items():
        rows.append((name, m["value"], m["unit"], m["uncertainty"], m["expanded_uncertainty"], m["bound"],
                     m["mpe"] or "-", m["verdict"] or "-")
                    + ((m["noise_uncertainty"] or "-", m["deviation_to_noise"] or "-") if noise else ()))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = [head, ""]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    lines.append("")
    digits = "; ".join(f"{k} {' '.join(v) if isinstance(v, list) else v}" for k, v in doc["digits"].items())
    lines.append(f"digits of agreement: {digits}")
    from reference.compare.algebraic import OBJECTIVE_TEXT

    what = OBJECTIVE_TEXT.get(doc["criterion"], "Σd²")
    lines.append(f"objective excess, relative ((E_T − E_R)/E_R, E = {what}): {doc['objective_excess']}")
    if doc.get("deviation_assessment"):
        lines.append(doc["deviation_assessment"])
    if "objective_excess_plane" in doc:
        lines.append(f"objective excess of the plane stage: {doc['objective_excess_plane']}")
    lines.append("uncertainty: " + doc["uncertainty_sources"])
    if noise:
        lines.append(f"beside the {noise['noise']}: {noise['assessment']}")
    lines.append(f"verdict: {doc['verdict'] or 'not assessed (no MPE given)'}")
    lines += [f"why: {m['why_undecided']}" for m in doc["measures"].values() if m.get("why_undecided")]
    lines += [f"warning: {w}" for w in doc["warnings"]]
    return "\n".join(lines)


@app.command("compare")
def compare_command(
    dataset: str = typer.Argument(..., help="A dataset id from datasets/manifest.json, or a dataset file."),
    result: str = typer.Argument(..., help="Your fit: JSON {\"feature\", \"parameters\"} or a NIST .fit file."),
    mpe_length: str = typer.Option(None, "--mpe-length", help="MPE for separation and radii, in data units."),
    mpe_angle: str = typer.Option(None, "--mpe-angle", help="MPE for tilt and apex angle, in radians."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON document instead of a table."),
    numbers: str = typer.Option(
        None, "--numbers",
        help="How RESULT's numbers are read: 'binary64' (strings too, and a .fit file's numbers, are the doubles "
             "they denote) or 'decimal' (every number at its written digits). Default: a JSON number is the "
             "double it denotes, a string counts at its written digits."),
) -> None:
    """Score RESULT against the certified reference of DATASET.

    Exit status 0 when every verdict is conformance or no MPE was given, 1 on
    any non-conformance or undecided verdict, 2 on bad input.
    """
    from reference.compare import compare_dataset
    from reference.datasets.dataset_file import load_dataset

    try:
        ds = load_dataset(dataset)
        sub = _read_result(result, ds.get("feature"))
        if numbers is not None and isinstance(sub, dict):
            sub = {**sub, "numbers": numbers}
        cmp = compare_dataset(ds, sub, mpe_length=mpe_length, mpe_angle=mpe_angle)
    except FitrefError as exc:
        _fail(str(exc))
    doc = cmp.to_dict(ds.get("id"))
    typer.echo(json.dumps(doc, indent=2) if as_json else _compare_table(doc, ds["reference"]))
    if cmp.verdict not in (None, "conformance"):
        raise typer.Exit(1)


app.command("generate")(generate_command)
_register_service(app)
_register_client(app)
_register_trust(app)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
