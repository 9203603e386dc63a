"""The batch report page (plate_recon.html_report): rows, order, thumbnails, sorting script."""

from __future__ import annotations

import base64
import json
import re
from html.parser import HTMLParser

import pytest

from plate_recon.errors import PlateReconError
from plate_recon.html_report import collect_rows, write_html_report

# A 1 x 1 PNG, enough for a thumbnail file that exists.
PNG = base64.b64decode("iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mP8/5+hHgAHggJ/"
                       "PchI7wAAAABJRU5ErkJggg==")


class _Table(HTMLParser):
    """Rows of the report's table: class, cells' data-v and text, images' src."""

    def __init__(self) -> None:
        super().__init__()
        self.rows: list[dict] = []
        self.scripts = 0
        self.external: list[str] = []
        self._cell: dict | None = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "tr" and "class" in a:
            self.rows.append({"class": a["class"], "cells": [], "img": []})
        elif tag == "td" and self.rows:
            self._cell = {"v": a.get("data-v"), "text": ""}
            self.rows[-1]["cells"].append(self._cell)
        elif tag == "img":
            self.rows[-1]["img"].append(a["src"])
        elif tag == "script":
            self.scripts += 1
            if "src" in a:
                self.external.append(a["src"])
        elif tag == "link" and "href" in a:
            self.external.append(a["href"])

    def handle_endtag(self, tag):
        if tag == "td":
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell["text"] += data


def _report(points: int, rmse: float, max_error: float, seconds: float, *, corners: int = 4,
            holes: int = 0) -> dict:
    labels = ["interior"] * (points - 10) + ["boundary"] * (10 - corners) + ["corner"] * corners
    return {"input": "in.xyz", "points": points, "labels": labels,
            "corners": list(range(points - corners, points)),
            "holes": [[0, 1, 2]] * holes,
            "surface": {"rmse": rmse, "max_error": max_error}, "timings_s": {"total": seconds}}


@pytest.fixture
def batch_dir(tmp_path):
    """A batch output folder: 3 good plates (one skipped this run), 2 failures."""
    reports = {"A01": _report(120, 0.21, 0.9, 1.5), "B07": _report(300, 0.05, 0.2, 3.25),
               "C02": _report(80, 0.5, 1.7, 0.8, corners=5, holes=1)}
    for name, rep in reports.items():
        (tmp_path / f"{name}.json").write_text(json.dumps(rep))
        (tmp_path / f"{name}.png").write_bytes(PNG)
    (tmp_path / "summary.csv").write_text(
        "name,status,error,points,boundary_points,rmse,max_error,seconds\n"
        "A01,ok,,120,10,0.21,0.9,1.5\n"
        "B07,skipped,,,,,,\n"
        "C02,ok,,80,10,0.5,1.7,0.8\n"
        "Z_empty,failed,empty file,,,,,0.01\n"
        'M_line,failed,"the points lie on a line, or nearly",40,,,,0.2\n'
    )
    return tmp_path


def _parse(path) -> _Table:
    table = _Table()
    table.feed(path.read_text(encoding="utf-8"))
    return table


def test_one_row_per_plate_failures_first(batch_dir):
    path = write_html_report(batch_dir)
    assert path == batch_dir / "report.html"
    table = _parse(path)
    names = [r["cells"][0]["text"] for r in table.rows]
    assert names == ["M_line", "Z_empty", "B07", "A01", "C02"]  # failed, skipped, ok; by name
    assert [r["class"] for r in table.rows] == ["failed", "failed", "skipped", "ok", "ok"]
    assert table.rows[0]["cells"][-3]["text"] == "the points lie on a line, or nearly"


def test_review_plates_first_with_their_reason(batch_dir):
    """A plate put to review this run (summary) and one put to review by an earlier run
    (its report; skipped now) come before the failures, each with the checks' reason."""
    review = dict(_report(90, 0.3, 1.1, 0.7), status="review", reason="face_folds: folds")
    (batch_dir / "D04.json").write_text(json.dumps(review))
    # E05 was done by an earlier run told its holes (--plate-options): the report says so
    (batch_dir / "E05.json").write_text(json.dumps(dict(review, plate_options={"holes": 2})))
    (batch_dir / "summary.csv").write_text(
        "name,status,error,reason,points,boundary_points,rmse,max_error,seconds,input,options\n"
        "A01,ok,,,120,10,0.21,0.9,1.5,,\n"
        "D04,review,,sampling: bends 60 mm,90,10,0.3,1.1,0.7,,corners=5;outline=trimmed\n"
        "E05,skipped,,,,,,,,,\n"
        "Z_empty,failed,empty file,,,,,,0.01,,\n"
    )
    table = _parse(write_html_report(batch_dir))
    names = [r["cells"][0]["text"] for r in table.rows]
    assert names == ["D04", "E05", "Z_empty", "A01", "B07", "C02"]
    assert [r["class"] for r in table.rows[:3]] == ["review", "review", "failed"]
    assert table.rows[0]["cells"][-2]["text"] == "sampling: bends 60 mm"
    assert table.rows[1]["cells"][-2]["text"] == "face_folds: folds"
    # the plate's own options, from this run's summary or from the report of the run that did it
    assert [r["cells"][-1]["text"] for r in table.rows[:4]] == [
        "corners=5;outline=trimmed", "holes=2", "", ""]
    assert "2 review, 1 failed" in (batch_dir / "report.html").read_text(encoding="utf-8")


def test_numbers_from_summary_and_reports(batch_dir):
    rows = {r.name: r for r in collect_rows(batch_dir)}
    assert (rows["A01"].points, rows["A01"].boundary, rows["A01"].rmse) == (120, 10, 0.21)
    # B07 was skipped this run: its numbers come from its JSON report.
    assert (rows["B07"].points, rows["B07"].boundary, rows["B07"].rmse,
            rows["B07"].max_error, rows["B07"].seconds) == (300, 10, 0.05, 0.2, 3.25)
    assert rows["Z_empty"].rmse is None and rows["Z_empty"].seconds == 0.01
    table = _parse(write_html_report(batch_dir))
    b07 = next(r for r in table.rows if r["cells"][0]["text"] == "B07")
    assert [c["text"] for c in b07["cells"][2:9]] == ["300", "10", "4", "0", "0.050", "0.200",
                                                      "3.25"]
    assert b07["cells"][6]["v"] == "0.05"  # the sort key is the full value
    # corners and holes per plate (a five-sided plate with a hole)
    c02 = next(r for r in table.rows if r["cells"][0]["text"] == "C02")
    assert [c["text"] for c in c02["cells"][4:6]] == ["5", "1"]


def test_thumbnails_are_relative_links_that_exist(batch_dir):
    table = _parse(write_html_report(batch_dir))
    for row in table.rows:
        name = row["cells"][0]["text"]
        if row["class"] == "failed":
            assert row["img"] == []
        else:
            assert row["img"] == [f"{name}.png"]
            assert (batch_dir / row["img"][0]).read_bytes() == PNG


def test_embedded_thumbnails_need_no_files(batch_dir, tmp_path_factory):
    elsewhere = tmp_path_factory.mktemp("mail") / "page.html"
    table = _parse(write_html_report(batch_dir, path=elsewhere, embed=True))
    imgs = [src for r in table.rows for src in r["img"]]
    assert len(imgs) == 3
    assert all(base64.b64decode(s.split(",", 1)[1]) == PNG for s in imgs)


def test_page_is_offline_and_sortable(batch_dir):
    path = write_html_report(batch_dir)
    text = path.read_text(encoding="utf-8")
    table = _parse(path)
    assert table.scripts == 1 and table.external == []  # inline script, nothing fetched
    assert "http" not in text
    assert re.search(r"addEventListener\(\"click\"", text)
    assert len(re.findall(r"<th>", text)) == 13
    # Every row has a cell per column, each with its sort key.
    assert all(len(r["cells"]) == 13 and all(c["v"] is not None for c in r["cells"])
               for r in table.rows)


def test_reports_without_summary_and_escaping(tmp_path):
    (tmp_path / "P<1>.json").write_text(json.dumps(_report(50, 0.1, 0.3, 0.5)))
    (tmp_path / "P2.json").write_text("{ truncated")
    text = write_html_report(tmp_path).read_text(encoding="utf-8")
    assert "P&lt;1&gt;" in text and "<1>" not in text
    rows = collect_rows(tmp_path)
    assert [(r.name, r.status) for r in rows] == [("P2", "failed"), ("P<1>", "ok")]
    assert rows[0].error.startswith("unreadable report")


def test_empty_folder_is_an_error(tmp_path):
    with pytest.raises(PlateReconError, match="no summary.csv"):
        write_html_report(tmp_path)
    assert not (tmp_path / "report.html").exists()
