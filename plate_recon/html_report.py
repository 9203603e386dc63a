"""OUT_DIR/report.html: one page listing every plate of a batch run (issue 6).

The page is self-contained: inline CSS and a few lines of inline JavaScript (click a column
header to sort), no network, no server; it opens from disk. Thumbnails are relative links
to OUT_DIR/<name>.png (see :func:`plate_recon.plotting.plot_batch`), or embedded as base64
with ``embed=True`` so the page can be mailed on its own.
"""

from __future__ import annotations

import base64
import csv
import html
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import PlateReconError
from .io import write_text_atomic

__all__ = ["PlateRow", "collect_rows", "write_html_report"]

#: Sort rank of a status: plates to review first (a face is written that may be wrong), then
#: failures, anything unexpected, skipped, ok.
STATUS_RANK = {"review": 0, "failed": 1, "skipped": 3, "ok": 4}
_UNKNOWN_RANK = 2

# PlateRow field -> summary.csv column (batch.SUMMARY_COLUMNS), where the two names differ.
_COLUMN = {"boundary": "boundary_points", "dev_rms": "dev_rms_mm", "dev_max": "dev_max_mm"}


@dataclass(frozen=True)
class PlateRow:
    """One line of the report. Numbers are None where unknown (e.g. a failed plate)."""

    name: str
    status: str
    error: str = ""
    reason: str = ""
    points: int | None = None
    boundary: int | None = None
    corners: int | None = None
    holes: int | None = None
    rmse: float | None = None
    max_error: float | None = None
    seconds: float | None = None
    picture: Path | None = None
    # batch --design: the comparison's figures (mm), verdict and deviation map
    verdict: str = ""
    dev_rms: float | None = None
    dev_max: float | None = None
    dev_picture: Path | None = None
    options: str = ""  # the plate's own options (batch --plate-options), "holes=2;..."

    @property
    def sort_key(self) -> tuple[int, str]:
        return STATUS_RANK.get(self.status, _UNKNOWN_RANK), self.name


def _number(text: Any, kind: type) -> Any:
    if text is None or (isinstance(text, str) and not text.strip()):
        return None
    try:
        value = float(text)
    except (TypeError, ValueError):
        return None
    if not math.isfinite(value):
        return None
    return int(value) if kind is int else value


def _read_summary(path: Path) -> dict[str, dict[str, str]]:
    """summary.csv (as :func:`plate_recon.batch.read_summary` reads it) -> {name: {field: text}}."""
    from .batch import read_summary

    fields = ("name", "status", "error", "reason", "points", "boundary", "corners", "holes",
              "rmse", "max_error", "seconds", "verdict", "dev_rms", "dev_max", "options")
    try:
        lines = read_summary(path)
    except (OSError, csv.Error, UnicodeDecodeError) as exc:
        raise PlateReconError(f"{path}: unreadable summary ({exc})") from exc
    if lines and "name" not in lines[0]:
        raise PlateReconError(f"{path}: no 'name' column")
    rows: dict[str, dict[str, str]] = {}
    for line in lines:
        row = {f: (line.get(_COLUMN.get(f, f)) or "").strip() for f in fields}
        if row["name"]:
            rows[row["name"]] = row
    return rows


def _from_report(path: Path) -> dict[str, Any]:
    """The fields of one JSON report; {"error": ...} when it cannot be read."""
    from .batch import PLATE_OPTIONS_KEY
    from .plate_options import options_text

    try:
        report = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        return {"status": "failed", "error": f"unreadable report: {exc}"}
    if not isinstance(report, dict):
        return {"status": "failed", "error": "unreadable report: not a JSON object"}
    surface = report.get("surface") or {}
    labels = report.get("labels")
    out: dict[str, Any] = {
        "points": report.get("points"),
        "boundary": None if labels is None else sum(1 for lab in labels if lab != "interior"),
        "corners": len(report["corners"]) if "corners" in report else None,
        "holes": len(report.get("holes", [])) if "corners" in report else None,
        "rmse": surface.get("rmse"),
        "max_error": surface.get("max_error"),
        "seconds": (report.get("timings_s") or {}).get("total"),
    }
    compare = report.get("compare")
    if isinstance(compare, dict):
        out.update(verdict="within" if compare.get("within_tolerance") else "outside",
                   dev_rms=compare.get("rms_mm"), dev_max=compare.get("max_mm"))
    if "status" in report:
        out["status"] = report["status"]
    elif surface:
        out["status"] = "ok"
    if report.get("error"):
        out["error"] = report["error"]
    if report.get("reason"):
        out["reason"] = report["reason"]
    if isinstance(report.get(PLATE_OPTIONS_KEY), dict):
        out["options"] = options_text(report[PLATE_OPTIONS_KEY])
    return out


def collect_rows(out_dir: str | os.PathLike) -> list[PlateRow]:
    """Every plate of ``out_dir``: summary.csv rows, completed by (or made from) the JSON
    reports; failures first, then by name.

    Raises:
        PlateReconError: ``out_dir`` has neither a summary.csv nor any report.
    """
    out = Path(out_dir)
    summary_path = out / "summary.csv"
    summary = _read_summary(summary_path) if summary_path.exists() else {}
    reports = {p.stem: p for p in out.glob("*.json")}
    names = sorted(set(summary) | set(reports))
    if not names:
        raise PlateReconError(f"{out}: no summary.csv and no plate reports (*.json) to list")
    rows = []
    for name in names:
        fields: dict[str, Any] = _from_report(reports[name]) if name in reports else {}
        # The summary is this run's word on status and error; the report fills in numbers
        # the summary leaves empty (e.g. a plate skipped because it was already done).
        report_status = fields.get("status")
        for key, text in summary.get(name, {}).items():
            if key != "name" and text != "":
                fields[key] = text
        # A plate done (and put to review) by an earlier run is still to review.
        if fields.get("status") == "skipped" and (report_status == "review" or fields.get("reason")):
            fields["status"] = "review"
        picture = out / f"{name}.png"
        dev_picture = out / f"{name}.dev.png"
        rows.append(PlateRow(
            name=name,
            status=str(fields.get("status", "unknown")).strip().lower(),
            error=str(fields.get("error", "")),
            reason=str(fields.get("reason", "")),
            points=_number(fields.get("points"), int),
            boundary=_number(fields.get("boundary"), int),
            corners=_number(fields.get("corners"), int),
            holes=_number(fields.get("holes"), int),
            rmse=_number(fields.get("rmse"), float),
            max_error=_number(fields.get("max_error"), float),
            seconds=_number(fields.get("seconds"), float),
            picture=picture if picture.exists() else None,
            verdict=str(fields.get("verdict") or ""),
            dev_rms=_number(fields.get("dev_rms"), float),
            dev_max=_number(fields.get("dev_max"), float),
            dev_picture=dev_picture if dev_picture.exists() else None,
            options=str(fields.get("options") or ""),
        ))
    return sorted(rows, key=lambda r: r.sort_key)


_STYLE = """
body { font: 14px/1.4 system-ui, sans-serif; margin: 1.5em; color: #222; }
table { border-collapse: collapse; }
th, td { border-bottom: 1px solid #ddd; padding: 4px 10px; text-align: right; vertical-align: middle; }
th { background: #f3f3f3; cursor: pointer; user-select: none; position: sticky; top: 0; }
th:hover { background: #e4e4e4; }
th.asc::after { content: " \\25B2"; } th.desc::after { content: " \\25BC"; }
td.name, td.error { text-align: left; } td.error { max-width: 32em; color: #a00; }
tr.failed { background: #fdecea; } tr.skipped { color: #666; } tr.review { background: #fff4d6; }
td.status { font-weight: bold; } tr.ok td.status { color: #1a7f37; } tr.failed td.status { color: #c00; }
td.verdict.outside { color: #c00; font-weight: bold; } td.verdict.within { color: #1a7f37; }
tr.review td.status { color: #9a6700; } td.reason { text-align: left; max-width: 32em; color: #7a5200; }
img { height: 90px; display: block; }
"""

# Sort on data-v (numbers numerically, empty cells last), stable so equal keys keep the
# current order; clicking the same header again reverses.
_SCRIPT = """
document.querySelectorAll("th").forEach(function (th, col) {
  th.addEventListener("click", function () {
    var body = th.closest("table").tBodies[0];
    var desc = th.classList.contains("asc");
    document.querySelectorAll("th").forEach(function (h) { h.classList.remove("asc", "desc"); });
    th.classList.add(desc ? "desc" : "asc");
    var rows = Array.prototype.slice.call(body.rows).map(function (r, i) { return [r, i]; });
    rows.sort(function (a, b) {
      var x = a[0].cells[col].dataset.v, y = b[0].cells[col].dataset.v;
      if (x === "" || y === "") { return (x === "") - (y === "") || a[1] - b[1]; }
      var nx = parseFloat(x), ny = parseFloat(y), c;
      c = (isNaN(nx) || isNaN(ny)) ? x.localeCompare(y) : nx - ny;
      return (desc ? -c : c) || a[1] - b[1];
    });
    rows.forEach(function (r) { body.appendChild(r[0]); });
  });
});
"""

_COLUMNS = ("plate", "status", "points", "boundary", "corners", "holes", "RMS (mm)", "max (mm)", "time (s)",
            "picture", "error", "reason", "options")
#: Added after "picture" when the batch compared the plates with their designs.
_COMPARE_COLUMNS = ("verdict", "deviation RMS (mm)", "deviation max (mm)", "deviation map")


def _cell(value: Any, text: str, cls: str = "") -> str:
    sort_value = "" if value is None else str(value)
    cls_attr = f' class="{cls}"' if cls else ""
    return f'<td{cls_attr} data-v="{html.escape(sort_value)}">{text}</td>'


def _fmt(value: float | int | None, spec: str) -> str:
    return "" if value is None else format(value, spec)


def _thumbnail(row: PlateRow, out: Path, embed: bool, picture: Path | None = None) -> str:
    picture = row.picture if picture is None else picture
    if picture is None:
        return ""
    if embed:
        data = base64.b64encode(picture.read_bytes()).decode("ascii")
        src = f"data:image/png;base64,{data}"
    else:
        src = html.escape(os.path.relpath(picture, out).replace(os.sep, "/"))
    return f'<a href="{src}"><img src="{src}" alt="{html.escape(row.name)}" loading="lazy"></a>'


def _row_html(row: PlateRow, out: Path, embed: bool, compared: bool = False) -> str:
    name = html.escape(row.name)
    cells = [
        _cell(row.name, name, "name"),
        _cell(STATUS_RANK.get(row.status, _UNKNOWN_RANK), html.escape(row.status), "status"),
        _cell(row.points, _fmt(row.points, "d")),
        _cell(row.boundary, _fmt(row.boundary, "d")),
        _cell(row.corners, _fmt(row.corners, "d")),
        _cell(row.holes, _fmt(row.holes, "d")),
        _cell(row.rmse, _fmt(row.rmse, ".3f")),
        _cell(row.max_error, _fmt(row.max_error, ".3f")),
        _cell(row.seconds, _fmt(row.seconds, ".2f")),
        _cell(1 if row.picture else 0, _thumbnail(row, out, embed)),
    ]
    if compared:
        cells += [
            _cell(row.verdict, html.escape(row.verdict), f"verdict {row.verdict}"),
            _cell(row.dev_rms, _fmt(row.dev_rms, ".2f")),
            _cell(row.dev_max, _fmt(row.dev_max, ".2f")),
            _cell(1 if row.dev_picture else 0,
                  _thumbnail(row, out, embed, row.dev_picture) if row.dev_picture else ""),
        ]
    cells.append(_cell(row.error, html.escape(row.error), "error"))
    cells.append(_cell(row.reason, html.escape(row.reason), "reason"))
    cells.append(_cell(row.options, html.escape(row.options), "options"))
    return f'<tr class="{html.escape(row.status)}" id="plate-{name}">' + "".join(cells) + "</tr>"


def write_html_report(out_dir: str | os.PathLike, *, path: str | os.PathLike | None = None,
                      title: str | None = None, embed: bool = False) -> Path:
    """Write the batch report page (default ``OUT_DIR/report.html``, atomically).

    Args:
        out_dir: a batch output folder (summary.csv, <name>.json, <name>.png).
        path: where to write the page.
        title: page title (default: the folder's name).
        embed: embed the thumbnails as base64 instead of linking the PNG files.

    Returns:
        the path written.

    Raises:
        PlateReconError: nothing to list in ``out_dir``.
    """
    out = Path(out_dir)
    rows = collect_rows(out)
    target = Path(path) if path is not None else out / "report.html"
    counts: dict[str, int] = {}
    for row in rows:
        counts[row.status] = counts.get(row.status, 0) + 1
    tally = ", ".join(f"{n} {s}" for s, n in sorted(counts.items(),
                                                      key=lambda kv: STATUS_RANK.get(kv[0], _UNKNOWN_RANK)))
    heading = html.escape(title if title is not None else f"plate-recon batch: {out.resolve().name}")
    compared = any(r.verdict for r in rows)
    columns = (_COLUMNS[:-3] + _COMPARE_COLUMNS + _COLUMNS[-3:]) if compared else _COLUMNS
    header = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = "\n".join(_row_html(r, target.parent, embed, compared) for r in rows)
    page = (
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
        f"<title>{heading}</title><style>{_STYLE}</style></head><body>\n"
        f"<h1>{heading}</h1>\n<p>{len(rows)} plates: {html.escape(tally)}. "
        "Click a column header to sort; click a picture to open it.</p>\n"
        f"<table><thead><tr>{header}</tr></thead><tbody>\n{body}\n</tbody></table>\n"
        f"<script>{_SCRIPT}</script>\n</body></html>\n"
    )
    return write_text_atomic(target, page)
