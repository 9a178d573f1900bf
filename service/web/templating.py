"""The one Jinja2 environment of the pages and certificates."""
from datetime import datetime, timezone
from pathlib import Path

from fastapi.templating import Jinja2Templates

TEMPLATES_DIR = Path(__file__).resolve().parents[1] / "templates"
templates = Jinja2Templates(directory=str(TEMPLATES_DIR))


def when(value) -> str:
    """A stored ISO timestamp as people read it: ``2026-12-16 22:37:37 UTC`` (seconds, no microseconds)."""
    if not value:
        return "—"
    try:
        t = datetime.fromisoformat(str(value))
    except ValueError:
        return str(value)
    if t.tzinfo is not None:
        t = t.astimezone(timezone.utc)
    return t.strftime("%Y-%m-%d %H:%M:%S") + " UTC"


templates.env.filters["when"] = when
