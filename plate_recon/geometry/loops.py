"""Closed loops of plane points (a plate's outline or a hole's rim): signed area, turning and
the corners where an outline turns."""

from __future__ import annotations

import numpy as np

from plate_recon.errors import ClassificationError

CORNER_TURN_DEG = 30.0
"""Where the number of corners is not given (:func:`corner_like`), a corner is a loop point
turning by at least this much (deg), convex or concave (plate corners turn 50-130 deg, a
chamfer's two corners 30-45 each)..."""

CORNER_SHARP_DEG = 60.0
"""...always, where it turns by this much (deg)..."""

CORNER_EXCESS_DEG = 25.0
"""...and otherwise only where it turns by this much more than one of its neighbours (deg)."""

MIN_CORNERS = 3
"""An outline has at least three corners."""


def signed_area(uv: np.ndarray, loop: np.ndarray) -> float:
    """Signed area (positive counter-clockwise) of the polygon ``uv[loop]``, in uv units^2."""
    x, y = uv[loop, 0], uv[loop, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def loop_turning(uv: np.ndarray, loop: np.ndarray) -> np.ndarray:
    """``(k,)`` signed turning angle (rad) at every point of a counter-clockwise loop of
    ``(N, 2)`` points: positive where the loop turns left (a convex corner), ~0 on a straight
    edge, negative at a concave point."""
    q = uv[loop]
    e_in = q - np.roll(q, 1, axis=0)
    e_out = np.roll(q, -1, axis=0) - q
    cross = e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0]
    return np.arctan2(cross, np.einsum("ij,ij->i", e_in, e_out))


def corner_like(turn: np.ndarray) -> np.ndarray:
    """``(k,) bool``: loop points that turn like a corner, from the sizes of their turning
    ``(k,) rad`` (dents already set to 0): a sharp turn (:data:`CORNER_SHARP_DEG`), or a turn of
    :data:`CORNER_TURN_DEG` that stands out from at least one neighbour by
    :data:`CORNER_EXCESS_DEG` (the knee of an S-shaped butt turns its neighbours too; a corner,
    even one of a short chamfer, has a straight edge on one side)."""
    beside = np.minimum(np.roll(turn, 1), np.roll(turn, -1))
    sharp = turn >= np.deg2rad(CORNER_SHARP_DEG)
    return sharp | ((turn >= np.deg2rad(CORNER_TURN_DEG))
                    & (turn - beside >= np.deg2rad(CORNER_EXCESS_DEG)))


def pick_corners(
    uv: np.ndarray, loop: np.ndarray, *, n: int | None = None, min_separation: int = 2
) -> np.ndarray:
    """Corners of a counter-clockwise loop of ``(N, 2)`` points -> ``(c,) int`` in loop order.

    Points are ranked by the size of their turning (:func:`loop_turning`; convex and concave
    alike) and taken greedily at least ``min_separation`` loop steps apart (relaxed if
    needed). ``n`` corners when given; otherwise every point turning by at least
    :data:`CORNER_TURN_DEG`, and at least three. A point that turns inwards while its two
    neighbours turn it back (the three turns sum to less than half its own) is a dent, an
    interior point on the rim, not a concave corner: it is never taken.
    """
    k = len(loop)
    want = MIN_CORNERS if n is None else int(n)
    if want < MIN_CORNERS:
        raise ClassificationError(f"an outline needs at least {MIN_CORNERS} corners, got {want}")
    if k < max(want, 4):
        raise ClassificationError(
            f"need at least {max(want, 4)} boundary points for {want} corners, got {k}"
        )
    signed = loop_turning(uv, loop)
    back = np.roll(signed, 1) + signed + np.roll(signed, -1)
    dent = (signed < 0) & (np.abs(back) < 0.5 * np.abs(signed))
    turn = np.where(dent, 0.0, np.abs(signed))
    like = corner_like(turn)
    # points that turn like corners first, each group by the size of its turn
    ranking = np.lexsort((-turn, ~like))
    if n is None:
        want = max(MIN_CORNERS, int(np.sum(like)))
    sep = min(min_separation, max(k // want, 1))
    while True:
        chosen: list[int] = []
        for pos in ranking.tolist():
            if all(min(abs(pos - c), k - abs(pos - c)) >= sep for c in chosen):
                chosen.append(pos)
                if len(chosen) == want:
                    break
        if n is None and len(chosen) < want:
            # fewer well separated points turn that much than counted: those are the corners
            want = max(MIN_CORNERS, len(chosen))
            chosen = chosen[:want]
        if len(chosen) == want or sep <= 1:
            break
        sep -= 1
    return loop[np.sort(np.asarray(chosen[:want]))]
