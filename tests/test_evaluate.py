"""evaluate_folder: confusion counts, perfect plates and corners on a folder with known answers."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from plate_recon.errors import ClassificationError, InputError
from plate_recon.lab import evaluate as ev

GRID = 6  # 6 x 6 grid: 36 points, 20 on the boundary (4 corners), 16 inside


def _grid_plate(seed: int, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """A gently curved grid plate (mm) with exact labels, shuffled."""
    u, v = np.meshgrid(np.linspace(0, 1, GRID), np.linspace(0, 1, GRID), indexing="ij")
    u, v = u.ravel(), v.ravel()
    pts = np.column_stack([scale * 3000 * u, scale * 8000 * v, 200 * u**2 + 50 * v])
    edge = (np.isclose(u, 0) | np.isclose(u, 1)).astype(int) + (
        np.isclose(v, 0) | np.isclose(v, 1)).astype(int)
    labels = np.minimum(edge, 2)  # 0 inside, 1 edge, 2 corner (on two edges)
    perm = np.random.default_rng(seed).permutation(len(pts))
    return pts[perm], labels[perm]


def _write(path: Path, pts: np.ndarray, labels: np.ndarray, kind: str | None) -> None:
    lines = ([f"# kind={kind}"] if kind else []) + ["x,y,z,label"]
    lines += [f"{x:.6f},{y:.6f},{z:.6f},{lab}" for (x, y, z), lab in zip(pts, labels)]
    path.write_text("\n".join(lines) + "\n")


@pytest.fixture()
def folder(tmp_path: Path) -> Path:
    for i, kind in enumerate(["flat", "flat", "long"]):
        pts, labels = _grid_plate(i, 1.0 + i)
        _write(tmp_path / f"p{i}.csv", pts, labels, kind)
    return tmp_path


def _ring(points, index, config):
    """Oracle: boundary = extreme rows / columns of the grid (in the plate's x, y)."""
    x, y = points[:, 0], points[:, 1]
    return np.isclose(x, x.min()) | np.isclose(x, x.max()) | np.isclose(y, y.min()) | np.isclose(
        y, y.max())


def _none(points, index, config):
    return np.zeros(len(points), dtype=bool)


def _all(points, index, config):
    return np.ones(len(points), dtype=bool)


def _fails(points, index, config):
    raise ClassificationError("deliberate")


CLASSIFIERS = {"ring": _ring, "none": _none, "all": _all, "fails": _fails}


def _report(folder: Path) -> ev.EvaluationReport:
    plates = ev.read_labelled_folder(folder)
    return ev.evaluate_plates(plates, methods=list(CLASSIFIERS), classifiers=CLASSIFIERS,
                              source=str(folder))


def test_read_folder_kinds_and_labels(folder):
    plates = ev.read_labelled_folder(folder)
    assert [p.kind for p in plates] == ["flat", "flat", "long"]
    assert all(p.points.shape == (36, 3) for p in plates)
    assert all((p.labels == 2).sum() == 4 and (p.labels == 1).sum() == 16 for p in plates)


def test_counts_are_exact(folder):
    rep = _report(folder)
    assert rep.kinds == ["flat", "long"]
    t = rep.table
    ring, none, all_, fails = (t[(m, "all")] for m in ("ring", "none", "all", "fails"))
    assert (ring.tp, ring.fp, ring.tn, ring.fn, ring.perfect) == (60, 0, 48, 0, 3)
    assert ring.recall == 1.0 and ring.precision == 1.0 and ring.accuracy == 1.0
    # the four lowest-index points of a correctly classified grid are its corners
    assert ring.corners_right == 3
    assert (none.tp, none.fp, none.tn, none.fn, none.perfect) == (0, 0, 48, 60, 0)
    assert none.corners_right == 0 and np.isnan(none.precision) and none.recall == 0.0
    assert (all_.tp, all_.fp, all_.tn, all_.fn, all_.perfect) == (60, 48, 0, 0, 0)
    assert all_.precision == pytest.approx(60 / 108)
    assert fails.errors == 3 and fails.fn == 60 and fails.perfect == 0
    flat = t[("ring", "flat")]
    assert flat.plates == 2 and flat.tp == 40 and flat.tn == 32
    assert t[("all", "long")].fp == 16


def test_markdown_and_csv(folder, tmp_path):
    rep = _report(folder)
    md = rep.to_markdown()
    assert "**all plates** (3 plates, 108 points)" in md
    assert "| ring | 100.00% | 100.00% | 100.00% | 60 | 0 | 48 | 0 | 3/3 | 3/3 |" in md
    assert "| fails |" in md and "(3 failed)" in md
    path = rep.to_csv(tmp_path / "out" / "table.csv")
    rows = list(csv.DictReader(path.open()))
    assert len(rows) == 3 * len(CLASSIFIERS)  # kinds flat, long + all
    row = next(r for r in rows if r["method"] == "all" and r["kind"] == "all")
    assert (row["TP"], row["FP"], row["TN"], row["FN"]) == ("60", "48", "0", "0")
    assert float(row["precision"]) == pytest.approx(60 / 108, abs=1e-6)
    assert list(rows[0]) == list(ev.EvaluationReport.COLUMNS)


def test_confusion_and_errors(tmp_path):
    c = ev.confusion(np.array([1, 1, 0, 0], bool), np.array([1, 0, 1, 0], bool))
    assert (c.tp, c.fn, c.fp, c.tn, c.perfect) == (1, 1, 1, 1, 0)
    with pytest.raises(InputError):
        ev.read_labelled_folder(tmp_path)  # empty
    (tmp_path / "a.csv").write_text("x,y,z\n0,0,0\n1,0,0\n0,1,0\n")
    with pytest.raises(InputError, match="label"):
        ev.read_labelled_folder(tmp_path)
