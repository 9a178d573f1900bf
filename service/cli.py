"""The ``fitref`` command line."""
from __future__ import annotations

import typer

from .cli_service import register as _register_service

app = typer.Typer(add_completion=False, no_args_is_help=True, help="Certified reference fits for geometric fitting software.")


@app.callback()
def _root() -> None:
    """fitref: certified reference fits, datasets and scoring."""


_register_service(app)


# --- fitref compare ------------------------------------------------------------

def _compare_fail(message: str):
    typer.echo(f"fitref: {message}", err=True)
    raise typer.Exit(2)


def _read_result(path: str, feature: str) -> dict:
    """A result document from JSON, its numbers kept as written."""
    import json
    from decimal import Decimal
    from pathlib import Path

    from reference.errors import InputError, NotFoundError

    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise NotFoundError(f"no result file at {path!r}") from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as exc:
        raise InputError(f"the result file {path!r} cannot be read ({exc.__class__.__name__})") from None
    try:
        # Decimal keeps the digits as written: they set the quantization
        return json.loads(text, parse_float=Decimal, parse_int=Decimal)
    except json.JSONDecodeError as exc:
        raise InputError(f"the result file {path!r} is not valid JSON (line {exc.lineno})") from None


def _compare_table(doc: dict, ref: dict) -> str:
    head = (f"dataset {doc['dataset_id']}: {doc['feature']}, {doc['criterion']} criterion; "
            f"reference certified to {ref.get('certified_digits', '?')} digits")
    rows = [("measure", "value", "unit", "u", f"U (k={doc['coverage_factor']})", "bound", "MPE", "verdict")]
    for name, m in doc["measures"].items():
        rows.append((name, m["value"], m["unit"], m["uncertainty"], m["expanded_uncertainty"], m["bound"],
                     m["mpe"] or "-", m["verdict"] or "-"))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = [head, ""]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    lines.append("")
    digits = "; ".join(f"{k} {' '.join(v) if isinstance(v, list) else v}" for k, v in doc["digits"].items())
    lines.append(f"digits of agreement: {digits}")
    lines.append(f"objective excess (Σd² relative to the reference's): {doc['objective_excess']}")
    if "objective_excess_plane" in doc:
        lines.append(f"objective excess of the plane stage: {doc['objective_excess_plane']}")
    lines.append("uncertainty: " + doc["uncertainty_sources"])
    lines.append(f"verdict: {doc['verdict'] or 'not assessed (no MPE given)'}")
    lines += [f"warning: {w}" for w in doc["warnings"]]
    return "\n".join(lines)


@app.command("compare")
def compare_command(
    dataset: str = typer.Argument(..., help="A dataset id from datasets/manifest.json, or a dataset file."),
    result: str = typer.Argument(..., help="Your fit: JSON {\"feature\", \"parameters\"}."),
    mpe_length: str = typer.Option(None, "--mpe-length", help="MPE for separation and radii, in data units."),
    mpe_angle: str = typer.Option(None, "--mpe-angle", help="MPE for tilt and apex angle, in radians."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON document instead of a table."),
) -> None:
    """Score RESULT against the certified reference of DATASET.

    Exit status 0 when every verdict is conformance or no MPE was given, 1 on
    any non-conformance or undecided verdict, 2 on bad input.
    """
    import json

    from reference.compare import compare_dataset
    from reference.dataset_file import load_dataset
    from reference.errors import FitrefError

    try:
        ds = load_dataset(dataset)
        sub = _read_result(result, ds.get("feature"))
        cmp = compare_dataset(ds, sub, mpe_length=mpe_length, mpe_angle=mpe_angle)
    except FitrefError as exc:
        _compare_fail(str(exc))
    doc = cmp.to_dict(ds.get("id"))
    typer.echo(json.dumps(doc, indent=2) if as_json else _compare_table(doc, ds["reference"]))
    if cmp.verdict not in (None, "conformance"):
        raise typer.Exit(1)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
