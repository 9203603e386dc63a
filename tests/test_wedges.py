"""The wedges a plate measured along oblique lines loses to the peeling
(plate_recon.geometry.wedges, plate_recon.geometry.triangulation.close_line_wedges)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from plate_recon.geometry.triangulation import plate_mesh
from plate_recon.geometry.wedges import line_wedges
from plate_recon.io import read_points


def _rim(inward):
    """A 10 x 10 counter-clockwise rim whose right edge, measured at y = 2 and y = 8, runs in
    along ``inward`` ``(k, 2)`` between them; and a few interior points."""
    rim = np.vstack([[[0, 0], [5, 0], [10, 0], [10, 2]], inward,
                     [[10, 8], [10, 10], [5, 10], [0, 10], [0, 5]]]).astype(float)
    inner = np.array([[3.0, 3.0], [6.0, 4.0], [4.0, 7.0], [7.0, 7.5]])
    uv = np.vstack([rim, inner])
    return uv, np.arange(len(rim))


def test_a_rim_run_along_an_oblique_line_inside_a_straight_edge_is_a_wedge():
    line = np.array([[9.8, 2.5], [9.4, 5.0], [9.0, 7.5]])  # straight, 9 deg off the edge
    uv, outer = _rim(line)
    (wedge,) = line_wedges(uv, outer)
    assert wedge.tolist() == [3, 4, 5, 6, 7]


@pytest.mark.parametrize("inward, why", [
    (np.array([[9.8, 2.5], [9.2, 5.0], [9.0, 7.5]]), "not straight: a concave edge bows"),
    (np.array([[9.7, 2.5], [9.7, 5.0], [9.7, 7.5]]), "parallel to the edge: a notch's bottom"),
    (np.array([[9.99, 2.5], [9.59, 5.0], [9.19, 7.5]]), "its first point on the edge itself"),
])
def test_runs_that_are_no_wedge(inward, why):
    uv, outer = _rim(inward)
    assert line_wedges(uv, outer) == [], why


def test_an_edge_that_goes_on_along_the_line_is_no_wedge(monkeypatch):
    # An L-shaped plate's step: the rim comes up the step's short side to its corner u, turns
    # at the concave corner (6, 1) and runs along the step's long side; the chord from u to a
    # point v on that side is 9.5 deg off it, and beyond v the edge goes on along the side
    # (the line), not along the chord: the step is outline, not a wedge.
    from plate_recon.geometry import wedges

    side = np.c_[np.arange(6.0, 13.0), np.ones(7)]          # (6, 1) ... (12, 1)
    rim = np.vstack([[[0, -5], [6, -5], [6, 0]], side, [[13, 1], [13, 10], [0, 10]]])
    outer = np.arange(len(rim))
    assert line_wedges(rim, outer) == []
    # (it would be taken if the edge beyond v had only to go on within 10 deg)
    monkeypatch.setattr(wedges, "WEDGE_CONTINUE_SHARE", 10.0)
    assert line_wedges(rim, outer) != []


def test_a_plate_measured_along_oblique_lines_keeps_its_butt(monkeypatch):
    # An independent-generator dev plate (lab.fieldplates, seed 4040, hard-rows-011, measured
    # along lines 18 deg oblique to a butt measured only where they end on it): the peeling
    # took the slivers between the butt and the last line, and the rim ran along that line,
    # its four points labelled boundary and one a corner. The wedge is given back.
    from plate_recon.geometry import wedges

    cloud = read_points(Path(__file__).parent / "data" / "dev_rows_oblique_wedge.csv")
    loop = [int(i) for i in cloud.meta["loop"].split(",")]
    outer = plate_mesh(cloud.points).outer.tolist()
    k = outer.index(loop[0])
    assert outer[k:] + outer[:k] in (loop, [loop[0]] + loop[:0:-1])
    monkeypatch.setattr(wedges, "line_wedges", lambda uv, outer: [])
    assert sorted(plate_mesh(cloud.points).outer.tolist()) != sorted(loop)
