"""The ``fitref`` command line.

Exit status: 0 when the fit is certified, 1 when a result was printed but is
not certified (its ``status`` says why), 2 for bad input (one sentence on
stderr, nothing on stdout).
"""
from __future__ import annotations

import json
from dataclasses import replace
from typing import Annotated, Optional

import typer

from reference.errors import FitrefError
from reference.geometry import CRITERIA, FEATURES, get_feature
from reference.io import AXIS_NAMES, read_points, select_columns

app = typer.Typer(add_completion=False, no_args_is_help=True, help="Certified reference fits for geometric fitting software.")

EXIT_NOT_CERTIFIED = 1
EXIT_BAD_INPUT = 2


@app.callback()
def _root() -> None:
    """fitref: certified reference fits, datasets and scoring."""


def _fail(message: str) -> None:
    typer.echo(f"fitref: {message}", err=True)
    raise typer.Exit(EXIT_BAD_INPUT)


@app.command("fit")
def fit_command(
    feature: Annotated[str, typer.Argument(help=f"Feature to fit: {', '.join(FEATURES)}.", show_default=False)],
    points_file: Annotated[
        str,
        typer.Argument(
            help="Points: one 'x y' or 'x y z' per line (whitespace or commas; '#' comments), or a NIST .ds file.",
            show_default=False,
        ),
    ],
    digits: Annotated[int, typer.Option(help="Significant digits to certify.")] = 30,
    criterion: Annotated[str, typer.Option(help="Fit criterion, e.g. orthogonal, or projected for circle3d.")] = "orthogonal",
    sigma: Annotated[
        Optional[float],
        typer.Option(help="Coordinate standard uncertainty for the covariance (default: from the residuals)."),
    ] = None,
    columns: Annotated[
        Optional[str],
        typer.Option(help="Coordinates to use, e.g. 'x,z' or '1,3' (a 2D feature on 3-column points)."),
    ] = None,
    trace: Annotated[bool, typer.Option(help="Include the iteration trace in the JSON.")] = False,
) -> None:
    """Certified least-squares fit of FEATURE to the points in POINTS_FILE, printed as JSON."""
    from reference.fit import fit

    try:
        # check names before reading a possibly large file
        feat = get_feature(feature, criterion)
        pts = read_points(points_file)
        rows, used, dropped = select_columns(pts, feat.dim, columns)
        result = fit(feature, rows, criterion=criterion, digits=digits, sigma=sigma)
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
        "columns": [AXIS_NAMES[i] for i in used],
        "fixed": {AXIS_NAMES[j]: v for j, v in dropped.items()},
    }
    typer.echo(json.dumps(doc, indent=2))
    if result.status != "certified":
        raise typer.Exit(EXIT_NOT_CERTIFIED)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
