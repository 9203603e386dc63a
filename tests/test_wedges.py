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


def _sawtooth_rim():
    """A 10 x 10 counter-clockwise rim whose right edge, measured at its corners and at
    y = 5 only, is run in along two oblique lines, one from each corner, end to end: the rim
    leaves the corner (10, 0) along the first, comes back to the edge at (10, 5), leaves it at
    once along the second and comes back at the corner (10, 10)."""
    first = np.array([[9.5, 1.25], [9.0, 2.5], [8.5, 3.75]])     # 22 deg off the edge
    second = np.array([[9.5, 6.25], [9.0, 7.5], [8.5, 8.75]])
    rim = np.vstack([[[0, 0], [5, 0], [10, 0]], first, [[10, 5]], second,
                     [[10, 10], [5, 10], [0, 10], [0, 5]]]).astype(float)
    inner = np.array([[3.0, 3.0], [6.0, 4.0], [4.0, 7.0], [6.5, 7.0]])
    return np.vstack([rim, inner]), np.arange(len(rim))


def test_two_wedges_end_to_end_along_an_edge_are_both_wedges(monkeypatch):
    # Each wedge's edge goes on beyond its inner end along the other's chord, not along the
    # rim (which turns into the other's line there): read so, each is a wedge whose other end
    # is a corner of the plate. Read along the rim alone, neither is.
    from plate_recon.geometry import wedges

    uv, outer = _sawtooth_rim()
    assert sorted(w.tolist() for w in line_wedges(uv, outer)) == [[2, 3, 4, 5, 6],
                                                                  [6, 7, 8, 9, 10]]
    rim_only = wedges._going_on
    monkeypatch.setattr(wedges, "_going_on", lambda found: [c for c in found if rim_only([c])])
    assert line_wedges(uv, outer) == []


def test_a_wedge_beside_a_chord_that_does_not_go_on_is_no_wedge():
    # The same rim with the second line bent back towards the first: the second run is no
    # straight line, so no chord goes on beyond (10, 5) and the first run is no wedge either.
    uv, outer = _sawtooth_rim()
    uv[8] = [9.6, 7.5]
    assert line_wedges(uv, outer) == []


def test_a_plate_measured_along_oblique_lines_keeps_a_butt_cut_into_two_wedges(monkeypatch):
    # An independent-generator held-out plate (lab.fieldplates, seed 34641016, hard-rows-001,
    # read at stop 33): lines 22 deg oblique to a butt measured only at its corners and where
    # two lines end on it. The rim ran from the corner along one line to the butt, and from
    # there at once along the next to the other corner (the first wedge's edge does not go on
    # along the rim but along the second wedge's chord): corners were taken on the lines, the
    # face 820 mm off. Both wedges are given back; the corners are the plate's.
    from plate_recon.geometry import wedges
    from plate_recon.pipeline import classify

    path = Path(__file__).parent / "data" / "heldout_rows_wedge_row.csv"
    truth = sorted(int(i) for i in read_points(path).meta["corners"].split(","))
    assert sorted(classify(path).corners.tolist()) == truth
    rim_only = wedges._going_on
    monkeypatch.setattr(wedges, "_going_on", lambda found: [c for c in found if rim_only([c])])
    assert sorted(classify(path).corners.tolist()) != truth
