"""The ``fitref`` command line."""
from __future__ import annotations

import typer

app = typer.Typer(add_completion=False, no_args_is_help=True, help="Certified reference fits for geometric fitting software.")


@app.callback()
def _root() -> None:
    """fitref: certified reference fits, datasets and scoring."""


from service.cli_generate import generate_command  # noqa: E402

app.command("generate")(generate_command)


def main() -> None:
    app()
