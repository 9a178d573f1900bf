"""``fitref generate``: regenerate dataset suites with a progress bar."""
from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated, Optional

import typer

__all__ = ["generate_command"]


def generate_command(
    suite: Annotated[
        Optional[list[str]],
        typer.Option("--suite", help="Suite to generate: open, stress, scale, scanned or nist (repeatable; default: all five)."),
    ] = None,
    out: Annotated[
        Optional[Path],
        typer.Option("--out", help="Directory that receives SUITE/ID.json and manifest.json (default: the package's datasets/)."),
    ] = None,
    only: Annotated[
        Optional[list[str]],
        typer.Option("--id", help="Generate only this dataset id (repeatable)."),
    ] = None,
    jobs: Annotated[int, typer.Option(help="Worker processes (the files are identical for any number).")] = 1,
) -> None:
    """Regenerate the certified datasets (null-space designs, simulated scans, NIST pairs) and update the manifest."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from reference.datasets.dataset_file import DATASETS_DIR
    from reference.errors import FitrefError
    from reference.datasets.suites import SUITES, suite_entries, write_suite

    names = list(dict.fromkeys(suite)) if suite else list(SUITES)   # a suite named twice is generated once
    root = out if out is not None else DATASETS_DIR
    if jobs < 1:
        typer.echo(f"fitref: jobs must be at least 1, got {jobs}", err=True)
        raise typer.Exit(2)
    if out is None and DATASETS_DIR.name == "_datasets":
        # an installed wheel's suite is the package's data, read by the service: regenerate elsewhere
        typer.echo(f"fitref: the datasets of an installed fitref are part of the package ({DATASETS_DIR}); "
                   "give --out DIR to write the regenerated files there", err=True)
        raise typer.Exit(2)
    try:
        counts = {}
        known = set()
        for name in names:
            entries = suite_entries(name)
            known.update(e.id for e in entries)
            counts[name] = len(entries) if not only else sum(e.id in set(only) for e in entries)
    except FitrefError as exc:
        typer.echo(f"fitref: {exc}", err=True)
        raise typer.Exit(2)
    unknown = [i for i in only or [] if i not in known]
    if unknown:
        typer.echo(f"fitref: no dataset {unknown[0]!r} in the suite{'s' if len(names) > 1 else ''} "
                   f"{', '.join(names)}", err=True)
        raise typer.Exit(2)
    root.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    total = 0
    failed = []
    with Progress(
        TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
        TextColumn("{task.fields[last]}"), transient=False,
    ) as bar:
        for name in names:
            task = bar.add_task(f"{name:6s}", total=counts[name], last="")
            try:
                rows = write_suite(
                    name, root, jobs=jobs, only=only,
                    progress=lambda e, task=task: bar.update(task, advance=1, last=e.id),
                )
                total += len(rows)
            except FitrefError as exc:
                # the other suites are still generated; the exit status says that one was not whole
                total += getattr(exc, "written", 0)
                failed.append(str(exc))
    typer.echo(f"{total} datasets written to {root} in {time.perf_counter() - t0:.1f} s")
    for message in failed:
        typer.echo(f"fitref: {message}", err=True)
    if failed:
        raise typer.Exit(1)
