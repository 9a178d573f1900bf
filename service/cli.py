"""The ``fitref`` command line."""
from __future__ import annotations

import typer

from .cli_service import register as _register_service

app = typer.Typer(add_completion=False, no_args_is_help=True, help="Certified reference fits for geometric fitting software.")


@app.callback()
def _root() -> None:
    """fitref: certified reference fits, datasets and scoring."""


_register_service(app)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
