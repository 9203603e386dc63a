"""plate_recon.geometry.loops: turning angles."""

from __future__ import annotations

import numpy as np
import pytest

from plate_recon.geometry import loops
from plate_recon.geometry.loops import butt_knees, loop_turning, pick_corners, turn_angles


def test_turn_angles_are_signed_left_positive_and_broadcast():
    e_in = np.array([[1.0, 0.0], [1.0, 0.0], [2.0, 0.0], [0.0, 3.0]])
    e_out = np.array([[0.0, 5.0], [0.0, -1.0], [4.0, 0.0], [-1.0, -1.0]])
    np.testing.assert_allclose(turn_angles(e_in, e_out),
                               [np.pi / 2, -np.pi / 2, 0.0, 3 * np.pi / 4], atol=1e-12)
    # any leading shape: one angle per pair of edges
    assert turn_angles(e_in.reshape(2, 2, 2), e_out.reshape(2, 2, 2)).shape == (2, 2)
    assert turn_angles(e_in[0], e_out[0]) == pytest.approx(np.pi / 2)


def test_a_counter_clockwise_square_turns_a_quarter_at_each_corner():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    np.testing.assert_allclose(loop_turning(square, np.arange(4)), np.full(4, np.pi / 2))
    # clockwise: every corner turns right
    np.testing.assert_allclose(loop_turning(square, np.arange(4)[::-1]), np.full(4, -np.pi / 2))


def _polygon(points, per_edge=4):
    """A closed loop through ``points`` ``(c, 2)`` mm with ``per_edge - 1`` points evenly
    between each two: ``(uv (c * per_edge, 2), corner positions (c,))``."""
    pts = np.asarray(points, dtype=float)
    nxt = np.roll(pts, -1, axis=0)
    t = np.arange(per_edge)[:, None, None] / per_edge
    uv = (pts[None] + t * (nxt - pts)[None]).transpose(1, 0, 2).reshape(-1, 2)
    return uv, np.arange(len(pts)) * per_edge


def test_the_knee_of_a_short_butt_between_two_corners_is_no_corner(monkeypatch):
    # A 6 m x 2 m plate whose right-hand butt bends at one measured point 300 mm out of line:
    # its two corners turn alike (72 and 75 deg), the knee between them 34 deg.
    butt = [(6000.0, 0.0), (6300.0, 900.0), (6000.0, 2000.0)]
    uv = np.array([*[(x, 0.0) for x in range(0, 6000, 1000)], *butt,
                   *[(x, 2000.0) for x in range(5000, 0, -1000)], (0.0, 2000.0), (0.0, 1000.0)])
    loop = np.arange(len(uv))
    turn = np.degrees(loop_turning(uv, loop))
    knee, ends = 7, (6, 8)
    assert turn[knee] == pytest.approx(33.7, abs=0.1)
    assert turn[list(ends)] == pytest.approx([71.6, 74.7], abs=0.1)
    found = pick_corners(uv, loop)
    np.testing.assert_array_equal(found, [0, 6, 8, 14])
    monkeypatch.setattr(loops, "BUTT_KNEE_DEG", 0.0)       # the rule off: a fifth corner
    np.testing.assert_array_equal(pick_corners(uv, loop), [0, 6, 7, 8, 14])
    monkeypatch.undo()
    # the rule alone: given the knee with its corners, it names the knee
    picked = np.array([0, 6, 7, 8, 14])
    np.testing.assert_array_equal(butt_knees(np.radians(np.abs(turn)), turn > 0, picked),
                                  [False, False, True, False, False])
    # ...but never leaves fewer than four corners
    assert not butt_knees(np.radians(np.abs(turn)), turn > 0, picked[1:]).any()


def test_a_cut_off_corner_keeps_both_its_corners():
    # A rectangle's corner cut off at 51 / 39 deg (a five-sided plate): the cut's corners turn
    # unlike each other's neighbours (the plate's corner beside one, the cut's other end beside
    # the other), so both stay.
    uv, corners = _polygon([(0, 0), (6000, 0), (6000, 1200), (5000, 2000), (0, 2000)])
    loop = np.arange(len(uv))
    turn = np.degrees(loop_turning(uv, loop))
    assert turn[corners] == pytest.approx([90.0, 90.0, 51.3, 38.7, 90.0], abs=0.1)
    np.testing.assert_array_equal(pick_corners(uv, loop), corners)
