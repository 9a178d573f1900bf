"""The test-run certificate: signed JSON (the record), and HTML (Jinja2) and PDF (fpdf2) renderings of it."""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from fpdf import FPDF

from .. import __version__
from ..web.templating import templates, when

__all__ = ["content", "verification_text", "html", "pdf", "FORMAT"]

FORMAT = "fitref-certificate/1"


def content(*, report: dict, references: dict, serial: str, issuer_url: str, previous_sha256: str, key_id: str) -> dict:
    """The certificate's signed content: the report, who and what was tested, and per dataset the points hash, the
    reference and the submitted values.

    ``references`` maps each dataset id to its (now revealed) reference; ``previous_sha256`` is the ledger's head
    when the certificate is issued (``service.ledger``).
    """
    datasets = []
    for e in report["evaluations"]:
        ref = references[e["dataset_id"]]
        datasets.append({
            "dataset_id": e["dataset_id"], "feature": e["feature"], "criterion": e["criterion"],
            "points_sha256": e["points_sha256"],
            "reference": {"parameters": ref["parameters"], "bounds": ref.get("bounds"),
                          "certified_digits": ref.get("certified_digits")},
            "submitted": {"parameters": e["submission"]["parameters"], "convention": e["submission"]["convention"]},
            "verdict": e.get("verdict"),
        })
    return {
        "format": FORMAT,
        "serial": serial,
        "issued_at": report["completed_at"],
        "issuer": {"service": "fitref", "version": __version__, "url": issuer_url, "key_id": key_id},
        "test_run_id": report["test_run_id"],
        "participant": report["participant"],
        "software": report["software"],
        "difficulty": report.get("difficulty"),
        "data": report.get("data"),
        "mpe": report.get("mpe"),
        "verdict": report.get("verdict"),
        "attests": "the results the participant submitted for the software named, scored against references that "
                   "were not readable before the results were in; not that the software computed them",
        "datasets": datasets,
        "report": report,
        "chain": {"previous_sha256": previous_sha256,
                  "note": "the hash of the service's record chain (fitref audit) before this certificate"},
        "signature_scheme": "Ed25519 over the RFC 8785 (JSON Canonicalization Scheme) form of this 'certificate' "
                            "member, UTF-8; the public keys are at GET /v1/keys",
    }


def verification_text(signed: dict) -> str:
    """One sentence: how anyone checks this certificate."""
    c = signed["certificate"]
    url, run = c["issuer"]["url"], c["test_run_id"]
    return (f"Download {url}/v1/test-runs/{run}/certificate?format=json and run "
            f"'fitref verify fitref-certificate-{run}.json --server {url}', or offline "
            f"'--key' with the public key {signed['signature']['key_id']} from {url}/v1/keys: the Ed25519 signature "
            f"covers the RFC 8785 canonical form of the certificate.")


def html(report: dict, signed: dict | None = None) -> str:
    """The certificate page."""
    return templates.get_template("certificate.html").render(
        r=report, c=signed["certificate"] if signed else None, sig=signed["signature"] if signed else None,
        verify=verification_text(signed) if signed else None)


@lru_cache
def _fonts() -> dict[str, Path]:
    import matplotlib

    ttf = Path(matplotlib.get_data_path()) / "fonts" / "ttf"
    return {"": ttf / "DejaVuSans.ttf", "B": ttf / "DejaVuSans-Bold.ttf", "mono": ttf / "DejaVuSansMono.ttf"}


def _t(s) -> str:
    return "" if s is None else str(s)


def pdf(report: dict, signed: dict | None = None) -> bytes:
    """The certificate as a PDF document, in DejaVu (Unicode) so that it says what the HTML says."""
    doc = FPDF(orientation="P", unit="mm", format="A4")
    fonts = _fonts()
    doc.add_font("DejaVu", "", str(fonts[""]))
    doc.add_font("DejaVu", "B", str(fonts["B"]))
    doc.add_font("DejaVuMono", "", str(fonts["mono"]))
    doc.set_auto_page_break(auto=True, margin=15)
    doc.set_title(_t(f"fitref certificate {report['test_run_id']}"))
    doc.set_creator("fitref")
    doc.add_page()
    doc.set_font("DejaVu", "B", 16)
    doc.cell(0, 10, "fitref test certificate", new_x="LMARGIN", new_y="NEXT")
    doc.set_font("DejaVu", "", 10)
    mpe = report.get("mpe") or {}
    sw = report.get("software") or {}
    rows = [
        ("test run", report["test_run_id"]),
        ("participant", report.get("participant")),
        ("software", f"{sw.get('name', '')} {sw.get('version', '')}".strip()),
        ("ordered", when(report.get("created_at"))),
        ("results received", when(report.get("completed_at"))),
        ("difficulty", report.get("difficulty")),
        ("data", {"scanned": "simulated scans of sphere targets (polar range readings)"}.get(
            report.get("data"), "designed by the null-space method")),
        ("MPE", "; ".join(f"{k}: {v} {'mm' if k == 'length' else 'rad'}" for k, v in mpe.items()) or "none stated"),
        ("overall verdict", report.get("verdict") or "no MPE stated"),
        ("report SHA-256", report.get("certificate_sha256")),
    ]
    if signed:
        rows[:0] = [("serial", signed["certificate"]["serial"]), ("issued", signed["certificate"]["issued_at"])]
        rows.append(("signing key id", signed["signature"]["key_id"]))
    for k, v in rows:
        doc.set_font("DejaVu", "B", 10)
        doc.cell(40, 6, _t(k))
        doc.set_font("DejaVu", "", 10)
        doc.multi_cell(0, 6, _t(v), new_x="LMARGIN", new_y="NEXT")
    for e in report.get("evaluations", []):
        doc.ln(3)
        doc.set_font("DejaVu", "B", 11)
        doc.multi_cell(0, 6, _t(f"{e['dataset_id']} ({e['feature']}, {e['criterion']}): {e.get('verdict') or '—'}"),
                       new_x="LMARGIN", new_y="NEXT")
        doc.set_font("DejaVuMono", "", 7)
        doc.multi_cell(0, 4, _t(f"points SHA-256 {e['points_sha256']}"), new_x="LMARGIN", new_y="NEXT")
        doc.set_font("DejaVu", "", 8)
        with doc.table(col_widths=(34, 38, 20, 20, 20, 12, 18, 28), text_align="LEFT", line_height=4.5) as table:
            table.row([_t(h) for h in ("measure", "value", "u", "U", "bound", "unit", "MPE", "verdict")])
            for name, m in e["measures"].items():
                table.row([_t(x) for x in (name, m.get("value"), m.get("uncertainty"), m.get("expanded_uncertainty", ""),
                                           m.get("bound"), m.get("unit"), m.get("mpe") or "—", m.get("verdict") or "—")])
    doc.ln(4)
    doc.set_font("DejaVu", "", 8)
    doc.multi_cell(0, 4, _t(
        "Measures compare the submitted fit with the certified reference over the dataset's points; each measure, "
        "the quantization of a submitted number and the verdict rule are defined in fitref's docs/conventions.md "
        "(served at /conventions). Uncertainty from the reference's certified bounds and the submission's "
        "quantization; verdicts after ISO 14253-1 with k = 2. " + (verification_text(signed) if signed else
                     f"Verify with GET /v1/test-runs/{report['test_run_id']}/report.")), new_x="LMARGIN", new_y="NEXT")
    return bytes(doc.output())
