"""evaluate: pipeline labels scored against the files' labels, by set, kind and density."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from plate_recon.errors import ClassificationError, InputError
from plate_recon.lab import evaluate as ev
from plate_recon.labels import CORNER, HOLE, INTERIOR

GRID = 6  # 6 x 6 grid: 36 points, 20 on the boundary (4 corners), 16 inside


def _grid_plate(seed: int, scale: float, n: int = GRID) -> tuple[np.ndarray, np.ndarray]:
    """A gently curved grid plate (mm) with exact labels, shuffled."""
    u, v = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="ij")
    u, v = u.ravel(), v.ravel()
    pts = np.column_stack([scale * 3000 * u, scale * 8000 * v, 200 * u**2 + 50 * v])
    edge = (np.isclose(u, 0) | np.isclose(u, 1)).astype(int) + (
        np.isclose(v, 0) | np.isclose(v, 1)).astype(int)
    labels = np.minimum(edge, 2)  # 0 inside, 1 edge, 2 corner (on two edges)
    perm = np.random.default_rng(seed).permutation(len(pts))
    return pts[perm], labels[perm]


def _write(path: Path, pts: np.ndarray, labels: np.ndarray, kind: str | None,
           set_name: str | None = None) -> None:
    lines = ([f"# kind={kind}"] if kind else []) + ([f"# set={set_name}"] if set_name else [])
    lines += ["x,y,z,label"]
    lines += [f"{x:.6f},{y:.6f},{z:.6f},{lab}" for (x, y, z), lab in zip(pts, labels)]
    path.write_text("\n".join(lines) + "\n")


@pytest.fixture()
def folder(tmp_path: Path) -> Path:
    root = tmp_path / "mine"
    root.mkdir()
    for i, kind in enumerate(["flat", "flat", "long"]):
        pts, labels = _grid_plate(i, 1.0 + i)
        _write(root / f"p{i}.csv", pts, labels, kind)
    # one dense plate (10 x 10 = 100 points) with a hole label on two interior points
    pts, labels = _grid_plate(7, 1.0, n=10)
    inner = np.flatnonzero(labels == INTERIOR)[:2]
    labels[inner] = HOLE
    _write(root / "h.csv", pts, labels, "holed", set_name="other")
    return root


TRUTH: dict[bytes, np.ndarray] = {}


def _remember(folder: Path) -> None:
    for plate in ev.read_labelled_folder(folder):
        TRUTH[np.round(plate.points, 3).tobytes()] = plate.labels.copy()


def _perfect(points):
    """Oracle: the file's own labels."""
    return TRUTH[np.round(points, 3).tobytes()]


def _one_corner_wrong(points):
    """Right boundary, but one corner labelled boundary and one boundary point labelled corner."""
    lab = _perfect(points).copy()
    corners = np.flatnonzero(lab == CORNER)
    edge = np.flatnonzero(lab == 1)
    lab[corners[0]], lab[edge[0]] = 1, CORNER
    return lab


def _no_holes(points):
    """Hole-rim points called boundary (what a four-corner pipeline does)."""
    lab = _perfect(points).copy()
    lab[lab == HOLE] = 1
    return lab


def _none(points):
    return np.zeros(len(points), dtype=np.int8)


def _fails(points):
    raise ClassificationError("deliberate")


LABELLERS = {"perfect": _perfect, "corner": _one_corner_wrong, "noholes": _no_holes,
             "none": _none, "fails": _fails}


def _report(folder: Path) -> ev.EvaluationReport:
    _remember(folder)
    plates = ev.read_labelled_folder(folder)
    return ev.evaluate_plates(plates, methods=list(LABELLERS), labellers=LABELLERS,
                              source=str(folder))


def test_read_folder_kinds_sets_and_labels(folder):
    plates = ev.read_labelled_folder(folder)
    assert [p.kind for p in plates] == ["holed", "flat", "flat", "long"]
    assert [p.set_name for p in plates] == ["other", "mine", "mine", "mine"]
    assert all(p.points.shape == (36, 3) for p in plates[1:])
    assert all((p.labels == 2).sum() == 4 and (p.labels == 1).sum() == 16 for p in plates[1:])
    assert (plates[0].labels == HOLE).sum() == 2


def test_counts_are_exact(folder):
    rep = _report(folder)
    assert rep.sets == ["other", "mine"] and rep.kinds["mine"] == ["flat", "long"]
    perfect = rep.counts("perfect")
    assert (perfect.plates, perfect.perfect, perfect.corners_right) == (4, 4, 4)
    assert (perfect.hole_plates, perfect.holes_right) == (1, 1)
    assert perfect.recall == 1.0 and perfect.precision == 1.0 and perfect.fp == 0
    # 3 x 20 + 36 boundary points (34 rim + 2 hole), 3 x 16 + 62 interior
    assert (perfect.tp, perfect.tn) == (3 * 20 + 38, 3 * 16 + 62)
    corner = rep.counts("corner")
    assert corner.perfect == 0 and corner.corners_right == 0 and corner.recall == 1.0
    noholes = rep.counts("noholes")
    assert noholes.perfect == 3 and noholes.corners_right == 4 and noholes.holes_right == 0
    none = rep.counts("none")
    assert (none.tp, none.fp, none.fn, none.perfect) == (0, 0, 98, 0)
    assert none.corners_right == 0 and np.isnan(none.precision) and none.recall == 0.0
    fails = rep.counts("fails")
    assert fails.errors == 4 and fails.fn == 98 and fails.perfect == 0 and fails.hole_plates == 1
    # groups: by set and kind, and by density (36-point plates < 70, the 100-point one >= 70)
    assert rep.counts("perfect", "mine", "flat").plates == 2
    assert rep.counts("perfect", "mine", "long").tp == 20
    assert rep.counts("perfect", "all", ev.SPARSE_GROUP).plates == 3
    assert rep.counts("noholes", "all", ev.DENSE_GROUP).perfect == 0
    assert rep.counts("noholes", "other", ev.DENSE_GROUP).plates == 1


def test_markdown_and_csv(folder, tmp_path):
    rep = _report(folder)
    md = rep.to_markdown()
    assert "| mine | flat | 2 | 2 / 2 | 0 / 0 | 2 / 2 | 0 / 0 | 0 / 0 (2 failed) |" in md
    assert "| **all** | **all** | 4 | 4 / 4 | 0 / 0 | 3 / 4 | 0 / 0 | 0 / 0 (4 failed) |" in md
    assert "| other | 1 | 1 | 1 | 0 | 0 | 0 |" in md  # holes right: perfect 1, corner 1, rest 0
    path = rep.to_csv(tmp_path / "out" / "table.csv")
    rows = list(csv.DictReader(path.open()))
    assert list(rows[0]) == list(ev.EvaluationReport.COLUMNS)
    row = next(r for r in rows if r["method"] == "none" and r["set"] == "all" and r["group"] == "all")
    assert (row["TP"], row["FN"], row["perfect"]) == ("0", "98", "0")
    # every (set, group) with plates, once per method
    groups = {(r["set"], r["group"]) for r in rows}
    assert ("mine", "flat") in groups and ("all", ev.DENSE_GROUP) in groups
    assert len(rows) == len(groups) * len(LABELLERS)


def test_score_labels_and_errors(tmp_path):
    c = ev.confusion(np.array([1, 1, 0, 0], bool), np.array([1, 0, 1, 0], bool))
    assert (c.tp, c.fn, c.fp, c.tn, c.perfect) == (1, 1, 1, 1, 0)
    s = ev.score_labels(np.array([2, 1, 1, 2, 0, 3]), np.array([2, 1, 2, 1, 0, 1]))
    assert (s.perfect, s.corners_right, s.hole_plates, s.holes_right) == (0, 0, 1, 0)
    assert s.tp == 5 and s.fn == 0  # the boundary split itself is right
    with pytest.raises(InputError):
        ev.read_labelled_folder(tmp_path)  # empty
    (tmp_path / "a.csv").write_text("x,y,z\n0,0,0\n1,0,0\n0,1,0\n")
    with pytest.raises(InputError, match="label"):
        ev.read_labelled_folder(tmp_path)
    (tmp_path / "a.csv").write_text("x,y,z,label\n0,0,0,1\n1,0,0,1\n0,1,0,1\n")
    plates = ev.read_labelled_folder(tmp_path)
    with pytest.raises(InputError, match="unknown method"):
        ev.evaluate_plates(plates, methods=["no-such-method"])


def test_pipeline_is_what_is_measured(folder):
    """Without labellers the pipeline's classify() labels are scored: on a clean grid the
    default method gets the four-sided plates right and cannot label the hole rim."""
    plates = [p for p in ev.read_labelled_folder(folder)]
    rep = ev.evaluate_plates(plates, methods=["topo"])
    mine = rep.counts("topo", "mine")
    assert mine.perfect == 3 and mine.corners_right == 3
    assert rep.counts("topo", "other").holes_right == 0
