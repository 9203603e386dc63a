"""Label codes and what the labelling leaves unexplained (plate_recon.labels)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from plate_recon.labels import (
    BOUNDARY,
    CORNER,
    HOLE,
    INTERIOR,
    is_boundary_label,
    label_names,
    unlabelled_notch_cells,
    unlabelled_rings,
)


def test_label_names_and_boundary_flags():
    codes = np.array([INTERIOR, BOUNDARY, CORNER, HOLE])
    assert label_names(codes) == ["interior", "boundary", "corner", "hole"]
    assert is_boundary_label(codes).tolist() == [False, True, True, True]


def test_only_rings_of_interior_points_are_left_unexplained():
    labels = np.array([INTERIOR] * 6 + [HOLE] * 6)
    inside = SimpleNamespace(loop=np.arange(6))
    holed = SimpleNamespace(loop=np.arange(6, 12))
    mixed = SimpleNamespace(loop=np.arange(3, 9))
    assert unlabelled_rings((inside, holed, mixed), labels) == (inside,)


def test_a_notch_like_cell_counts_while_its_mouth_is_a_rim_step_and_its_corners_interior():
    # the rim loop 0 -> 1 -> 2 -> 3 -> 4 -> 5, points 6 and 7 inside
    loop = np.arange(6)
    labels = np.array([BOUNDARY] * 6 + [INTERIOR] * 2)
    on_step = np.array([1, 6, 7, 2])
    backwards = np.array([2, 7, 6, 1])
    across = np.array([1, 6, 7, 3])      # 1 -> 3 is no step of the loop: the rim moved on
    assert [c.tolist() for c in unlabelled_notch_cells((on_step, backwards, across), labels,
                                                       loop)] == [[1, 6, 7, 2], [2, 7, 6, 1]]
    opened = labels.copy()
    opened[[6, 7]] = CORNER              # the classification took the notch
    assert unlabelled_notch_cells((on_step,), opened, loop) == ()
