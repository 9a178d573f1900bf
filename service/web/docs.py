"""The user documentation the service shows: ``docs/conventions.md`` rendered at ``/conventions``."""
from __future__ import annotations

import re
from functools import lru_cache
from importlib import resources
from pathlib import Path

from markdown_it import MarkdownIt

__all__ = ["conventions_html", "slug"]


def _docs_dir() -> Path:
    """``docs/`` as package data of ``service._docs`` (a wheel), else beside the package (a checkout)."""
    try:
        manifest = resources.files("service._docs").joinpath("conventions.md")
        if manifest.is_file():
            return Path(str(manifest)).parent
    except ModuleNotFoundError:
        pass
    return Path(__file__).resolve().parents[2] / "docs"


def slug(text: str) -> str:
    """A heading's anchor as GitHub makes it: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", text.strip().lower()).replace(" ", "-")


@lru_cache
def conventions_html() -> tuple[str, str]:
    """(title, body HTML) of docs/conventions.md; every heading gets its GitHub anchor as id."""
    text = (_docs_dir() / "conventions.md").read_text(encoding="utf-8")
    md = MarkdownIt("commonmark", {"html": False}).enable("table")
    tokens = md.parse(text)
    title = "Conventions"
    for i, tok in enumerate(tokens):
        if tok.type == "heading_open":
            inline = tokens[i + 1].content
            tok.attrSet("id", slug(inline))
            if tok.tag == "h1":
                title = inline
    # links between the docs' own pages point at the rendered page
    html = md.renderer.render(tokens, md.options, {}).replace('href="conventions.md#', 'href="/conventions#')
    return title, html
