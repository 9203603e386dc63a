"""plate_recon.geometry.loops: turning angles."""

from __future__ import annotations

import numpy as np
import pytest

from plate_recon.geometry.loops import loop_turning, turn_angles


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
