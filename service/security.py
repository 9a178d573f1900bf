"""Hardening shared by the app: security headers, refusal of control characters in addresses and names, the form's
Origin check."""
from __future__ import annotations

import unicodedata
from urllib.parse import parse_qsl, urlsplit

__all__ = ["unsafe_character", "name_problem", "SecurityMiddleware", "same_origin", "CSP", "CSP_DOCS"]

# bidirectional embeddings, overrides and isolates, and the implicit marks: they make a name display as something
# other than its characters (U+202E turns "fit‮exe.pdf" around)
_BIDI = frozenset("\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069\u200e\u200f\u061c")


def unsafe_character(s: str) -> str | None:
    """The first control, line-separator or bidirectional-formatting character of ``s`` as 'U+XXXX', or None."""
    for ch in s:
        if ch in _BIDI or unicodedata.category(ch) in ("Cc", "Zl", "Zp"):
            return f"U+{ord(ch):04X}"
    return None


def name_problem(what: str, s: str) -> str | None:
    """One sentence when a name shown on certificates holds a character that would misrepresent it."""
    ch = unsafe_character(s)
    if ch is None:
        return None
    return (f"{what} holds a control or bidirectional-formatting character ({ch}), which would make a certificate "
            "show something other than what was sent")


CSP = ("default-src 'none'; img-src 'self' data:; style-src 'self' 'unsafe-inline'; font-src 'self'; "
       "form-action 'self'; frame-ancestors 'none'; base-uri 'none'")
# the interactive API documentation runs scripts (Swagger UI, ReDoc)
CSP_DOCS = ("default-src 'self'; script-src 'self' 'unsafe-inline' https://cdn.jsdelivr.net; "
            "style-src 'self' 'unsafe-inline' https://cdn.jsdelivr.net; img-src 'self' data: https://fastapi.tiangolo.com; "
            "worker-src 'self' blob:; frame-ancestors 'none'; base-uri 'none'; form-action 'self'")
_DOCS = ("/docs", "/redoc")

_HEADERS = [(b"x-content-type-options", b"nosniff"), (b"x-frame-options", b"DENY"),
            (b"referrer-policy", b"same-origin")]


def _control_in(s: str) -> bool:
    return any(ord(c) < 32 or ord(c) == 127 for c in s)


class SecurityMiddleware:
    """Security headers on every response; 404 for a path and 422 for a query holding a control character.

    Control characters (NUL above all: PostgreSQL cannot store it in text) never reach a route, so every database
    answers an id such as ``%00`` the same way: not found.
    """

    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        path = scope.get("path", "")
        csp = (CSP_DOCS if path.startswith(_DOCS) else CSP).encode()

        async def send_with_headers(message):
            if message["type"] == "http.response.start":
                have = {k.lower() for k, _ in message.get("headers", [])}
                extra = [(k, v) for k, v in _HEADERS + [(b"content-security-policy", csp)] if k not in have]
                message = {**message, "headers": list(message.get("headers", [])) + extra}
            await send(message)

        problem = None
        if _control_in(path):
            problem = (404, "NotFound", "there is nothing at this address: its path holds a control character")
        else:
            try:
                pairs = parse_qsl(scope.get("query_string", b"").decode("utf-8"), keep_blank_values=True)
            except UnicodeDecodeError:
                pairs, problem = [], (422, "ValidationFailed", "the query string is not UTF-8")
            for k, v in pairs:
                if _control_in(k) or _control_in(v):
                    problem = (422, "ValidationFailed",
                               f"query parameter {k.encode('unicode_escape').decode()!r} holds a control character")
                    break
        if problem is not None:
            from starlette.responses import JSONResponse

            status, kind, detail = problem
            return await JSONResponse({"error": kind, "detail": detail}, status_code=status)(scope, receive,
                                                                                            send_with_headers)
        return await self.app(scope, receive, send_with_headers)


def same_origin(headers, public_url: str | None = None) -> bool:
    """Whether a form POST comes from this service's own pages: its Origin (else Referer) names this host."""
    hosts = {headers.get("host", "").lower()}
    if public_url:
        hosts.add(urlsplit(public_url).netloc.lower())
    origin = headers.get("origin")
    source = origin if origin is not None else headers.get("referer")
    if not source or source == "null":
        return False
    return urlsplit(source).netloc.lower() in hosts
