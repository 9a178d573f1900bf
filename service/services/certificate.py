"""The test-run certificate, as HTML (Jinja2) and as PDF (fpdf2, pure Python)."""
from __future__ import annotations

from fpdf import FPDF

from ..web.templating import templates, when

__all__ = ["html", "pdf"]


def html(report: dict) -> str:
    """The certificate page."""
    return templates.get_template("certificate.html").render(r=report)


def _t(s) -> str:
    # the core PDF fonts are Latin-1; keep what they cannot show legible
    s = "" if s is None else str(s)
    return s.replace("−", "-").replace("·", "*").replace("…", "...").encode("latin-1", "replace").decode("latin-1")


def pdf(report: dict) -> bytes:
    """The certificate as a PDF document."""
    doc = FPDF(orientation="P", unit="mm", format="A4")
    doc.set_auto_page_break(auto=True, margin=15)
    doc.set_title(_t(f"fitref certificate {report['test_run_id']}"))
    doc.set_creator("fitref")
    doc.add_page()
    doc.set_font("Helvetica", "B", 16)
    doc.cell(0, 10, "fitref test certificate", new_x="LMARGIN", new_y="NEXT")
    doc.set_font("Helvetica", "", 10)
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
    for k, v in rows:
        doc.set_font("Helvetica", "B", 10)
        doc.cell(40, 6, _t(k))
        doc.set_font("Helvetica", "", 10)
        doc.multi_cell(0, 6, _t(v), new_x="LMARGIN", new_y="NEXT")
    for e in report.get("evaluations", []):
        doc.ln(3)
        doc.set_font("Helvetica", "B", 11)
        doc.multi_cell(0, 6, _t(f"{e['dataset_id']} ({e['feature']}, {e['criterion']}): {e.get('verdict') or '-'}"),
                       new_x="LMARGIN", new_y="NEXT")
        doc.set_font("Courier", "", 7)
        doc.multi_cell(0, 4, _t(f"points SHA-256 {e['points_sha256']}"), new_x="LMARGIN", new_y="NEXT")
        doc.set_font("Helvetica", "", 8)
        with doc.table(col_widths=(34, 38, 20, 20, 20, 12, 18, 28), text_align="LEFT", line_height=4.5) as table:
            table.row([_t(h) for h in ("measure", "value", "u", "U", "bound", "unit", "MPE", "verdict")])
            for name, m in e["measures"].items():
                table.row([_t(x) for x in (name, m.get("value"), m.get("uncertainty"), m.get("expanded_uncertainty", ""),
                                           m.get("bound"), m.get("unit"), m.get("mpe") or "-", m.get("verdict") or "-")])
    doc.ln(4)
    doc.set_font("Helvetica", "", 8)
    doc.multi_cell(0, 4, _t(
        "Measures compare the submitted fit with the certified reference over the dataset's points; each measure, "
        "the quantization of a submitted number and the verdict rule are defined in fitref's docs/conventions.md "
        "(served at /conventions). Uncertainty from the reference's certified bounds and the submission's "
        "quantization; verdicts after ISO 14253-1 with "
        f"k = 2. Verify with GET /v1/test-runs/{report['test_run_id']}/report."), new_x="LMARGIN", new_y="NEXT")
    return bytes(doc.output())
