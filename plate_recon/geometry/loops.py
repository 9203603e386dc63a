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

CORNER_BLUNT_DEG = 25.0
"""...or where it turns convex by this much (deg) between two straight edges: a corner cut off
at a blunt angle (a five-sided plate's), whose neighbours both turn by at most
:data:`CORNER_STRAIGHT_DEG`. The knees of short curved butts that turn as much have a corner,
or a bend of the butt, beside them; a concave knee so turning between straight stretches is
the S of a butt measured by three points (independent generator: 5 blunt corners of 26.7-28.7
deg found so on 3,456 plates, one S-knee of -29.5 deg left out)."""

CORNER_STRAIGHT_DEG = 5.0
"""A loop point turning by at most this (deg) lies on a straight stretch of edge."""

MIN_CORNERS = 3
"""An outline has at least three corners."""

DENT_SHARE = 0.25
"""A dent (an interior point exposed on the rim) turns the loop inwards and each of its two
neighbours outwards by about half as much; a sharp concave turn (:data:`CORNER_SHARP_DEG`)
with a neighbour turning back by less than this share of it is a concave corner (the inner
corner of a step) instead."""


S_BEND_SHARE = 0.5
"""An edge with an inflection (an S-shaped butt) turns one way at one knee and back at the
other: a turn short of :data:`CORNER_SHARP_DEG` that the loop gives back (turns the other
way by at least this share of it) within :data:`S_BEND_REACH` points, no sharp turn between,
is the S of an edge, not a corner (a chamfer's corners turn one way between straight edges;
a step's or notch's concave corners turn sharply)..."""

S_BEND_REACH = 2
"""...points on either side (a butt measured by three to five points has its two knees one
or two steps apart)."""

BUTT_KNEE_DEG = 55.0
"""Where the number of corners is not given, a convex corner turning less than this (deg)
between two corners that each turn at least this much and within :data:`BUTT_KNEE_ALIKE_DEG`
of each other, both within :data:`BUTT_KNEE_REACH` loop steps, is the knee of a short curved
butt between the two, not a fifth corner; it is dropped where four corners or more stay. A
twisted bow plate's S-shaped butt, measured by two to five points, bends at one of them by
31-51 deg while its two corners turn 60-83 deg, within 17 deg of each other (15 such knees
on the six dev seeds and the nine seen held-out splits of stops 39-40). A corner cut off (a
five-sided plate's chamfer) turns 27-44 deg between its partner (50-62 deg) and the plate's
corner (79-98 deg): its neighbours differ by 27 deg or more (286 chamfer corners, none
dropped). A chamfer of a plate skewed so that its partner and the next corner turned within
20 deg of each other would be dropped too."""

BUTT_KNEE_ALIKE_DEG = 20.0
"""See :data:`BUTT_KNEE_DEG` (deg)."""

BUTT_KNEE_REACH = 3
"""See :data:`BUTT_KNEE_DEG` (loop steps)."""


def place_on_loops(uv: np.ndarray, loops: list[np.ndarray], off: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Where points that lie on none of the ``loops`` go on them: the segment nearest each.

    A point beyond a loop's vertex is as near the two segments that meet there; it goes on
    the one it lengthens the loop least (at a sharp corner the other would fold the loop back
    on itself), and strictly inside it, so that sorting by place never ties it with the vertex.

    Args:
        uv: ``(n, 2)`` float mm, the plane picture.
        loops: closed loops, ``(k_i,)`` int indices into ``uv`` each.
        off: ``(m,)`` int indices of the points to place (on no loop).

    Returns:
        ``(owner (m,) int, place (m,) float)``: the loop each goes on, and its place along it
        (segment ``j``, from vertex ``j`` to ``j + 1``, gives places in ``(j, j + 1)``).
    """
    segs_a = np.concatenate([uv[lp] for lp in loops])
    segs_b = np.concatenate([uv[np.roll(lp, -1)] for lp in loops])
    seg_loop = np.concatenate([np.full(len(lp), li) for li, lp in enumerate(loops)])
    seg_pos = np.concatenate([np.arange(len(lp), dtype=float) for lp in loops])
    d = segs_b - segs_a
    rel = uv[off][:, None, :] - segs_a[None, :, :]
    t = np.clip(np.einsum("psk,sk->ps", rel, d) / np.maximum(np.einsum("sk,sk->s", d, d),
                                                              1e-300), 0.0, 1.0)
    dist = np.linalg.norm(rel - t[:, :, None] * d[None, :, :], axis=2)
    added = (np.linalg.norm(rel, axis=2)
             + np.linalg.norm(uv[off][:, None, :] - segs_b[None, :, :], axis=2)
             - np.linalg.norm(d, axis=1)[None, :])
    nearest = dist <= dist.min(axis=1, keepdims=True) * (1.0 + 1e-9) + 1e-12
    best = np.argmin(np.where(nearest, added, np.inf), axis=1)
    place = seg_pos[best] + np.clip(t[np.arange(len(off)), best], 1e-6, 1.0 - 1e-6)
    return seg_loop[best], place


def loop_knees(uv: np.ndarray, loop: np.ndarray) -> np.ndarray:
    """``(k,) bool``: the knees of a closed loop (:func:`knee_like`), each measured against the
    longer of the two gaps beyond its neighbours (its edge's own spacing; the gaps beside it
    are what is tested)."""
    if len(loop) < 5:
        return np.zeros(len(loop), dtype=bool)
    gap = np.linalg.norm(uv[np.roll(loop, -1)] - uv[loop], axis=1)  # gap[i]: i -> i + 1
    ref = np.maximum(np.roll(gap, 2), np.roll(gap, -1))  # gaps i - 2 -> i - 1, i + 1 -> i + 2
    return knee_like(uv, np.roll(loop, 1), loop, np.roll(loop, -1), ref)


def s_bends(signed: np.ndarray) -> np.ndarray:
    """``(k,) bool``: loop points whose turning (``(k,)`` rad, signed as
    :func:`loop_turning`, dents set to 0) is the bend of an S-shaped edge
    (:data:`S_BEND_SHARE`, :data:`S_BEND_REACH`)."""
    size = np.abs(signed)
    sharp = size >= np.deg2rad(CORNER_SHARP_DEG)
    bend = np.zeros(len(signed), dtype=bool)
    for step in (1, -1):
        blocked = np.zeros(len(signed), dtype=bool)
        for r in range(1, S_BEND_REACH + 1):
            other = np.roll(signed, -step * r)
            blocked |= np.roll(sharp, -step * r)
            bend |= ~blocked & (other * signed < 0) & (np.abs(other) >= S_BEND_SHARE * size)
    return bend & ~sharp


def signed_area(uv: np.ndarray, loop: np.ndarray) -> float:
    """Signed area (positive counter-clockwise) of the polygon ``uv[loop]``, in uv units^2."""
    x, y = uv[loop, 0], uv[loop, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def turn_angles(e_in: np.ndarray, e_out: np.ndarray) -> np.ndarray:
    """Signed angle (rad) from ``e_in`` to ``e_out``, ``(..., 2)`` each (e.g. an edge into a
    point and the edge out of it): positive where the path turns left, in ``(-pi, pi]``; its
    absolute value is the angle between the two vectors."""
    cross = e_in[..., 0] * e_out[..., 1] - e_in[..., 1] * e_out[..., 0]
    return np.arctan2(cross, np.einsum("...i,...i->...", e_in, e_out))


def loop_turning(uv: np.ndarray, loop: np.ndarray) -> np.ndarray:
    """``(k,)`` signed turning angle (rad) at every point of a counter-clockwise loop of
    ``(N, 2)`` points: positive where the loop turns left (a convex corner), ~0 on a straight
    edge, negative at a concave point."""
    q = uv[loop]
    return turn_angles(q - np.roll(q, 1, axis=0), np.roll(q, -1, axis=0) - q)


def corner_like(turn: np.ndarray, convex: np.ndarray | None = None) -> np.ndarray:
    """``(k,) bool``: loop points that turn like a corner, from the sizes of their turning
    ``(k,) rad`` (dents already set to 0): a sharp turn (:data:`CORNER_SHARP_DEG`), a turn of
    :data:`CORNER_TURN_DEG` that stands out from at least one neighbour by
    :data:`CORNER_EXCESS_DEG` (the knee of an S-shaped butt turns its neighbours too; a corner,
    even one of a short chamfer, has a straight edge on one side), or a convex turn of
    :data:`CORNER_BLUNT_DEG` between two straight edges (a corner cut off at a blunt angle).

    ``convex`` ``(k,) bool`` (where the loop turns left): a convex point of
    :data:`CORNER_TURN_DEG` between two corners (by the rules above) is a corner too. That is a chamfer's
    corner where the chamfer and the edge beyond it are single gaps (no point between the
    corners): its neighbours turn sharply because they are corners themselves, not because the
    edge bends there. (A concave point between two corners may be the middle of a concave edge
    sampled by one point, which turns up to ~35 deg: it is not taken.) With ``convex``, a
    concave point short of sharp must stand out from *both* neighbours. A short edge that
    bends inwards (a butt or seam cut along a curve, measured by a few points) turns concave
    at one or two points, beside a corner or beside each other: 31-40 deg on five dev hull
    plates, next to corners of 95-115 deg or to a -27 deg neighbour. An obtuse concave
    corner between straight edges stands out from both."""
    sharp = turn >= np.deg2rad(CORNER_SHARP_DEG)
    before, after = np.roll(turn, 1), np.roll(turn, -1)
    beside = np.minimum(before, after)
    if convex is not None:
        # a concave turn short of sharp must stand out from both neighbours (docstring)
        beside = np.where(convex, beside, np.maximum(before, after))
    like = sharp | ((turn >= np.deg2rad(CORNER_TURN_DEG))
                    & (turn - beside >= np.deg2rad(CORNER_EXCESS_DEG)))
    # a convex blunt corner between two straight edges (CORNER_BLUNT_DEG); a concave point so
    # turning is as often the knee of an S-shaped butt measured by three points
    blunt = ((turn >= np.deg2rad(CORNER_BLUNT_DEG))
             & (np.maximum(before, after) <= np.deg2rad(CORNER_STRAIGHT_DEG)))
    like |= blunt if convex is None else blunt & convex
    if convex is not None:
        between = np.roll(like, 1) & np.roll(like, -1)
        like |= convex & between & (turn >= np.deg2rad(CORNER_TURN_DEG))
    return like


def pick_corners(
    uv: np.ndarray, loop: np.ndarray, *, n: int | None = None, min_separation: int | None = None
) -> np.ndarray:
    """Corners of a counter-clockwise loop of ``(N, 2)`` points -> ``(c,) int`` in loop order.

    Points are ranked by the size of their turning (:func:`loop_turning`; convex and concave
    alike) and taken greedily at least ``min_separation`` loop steps apart (relaxed if
    needed). ``n`` corners when given (two steps apart by default, so that a blunt corner
    sampled by two points does not take two places); otherwise every point that turns like a
    corner (:func:`corner_like`), and at least three. Corners found by their own turning may be
    neighbours (by default one step apart): a chamfer, a notch or a short step of an outline
    is one gap between two corners. A point that turns inwards while its two
    neighbours turn it back (the three turns sum to less than half its own) is a dent, an
    interior point on the rim, not a concave corner: it is never taken (a sharp turn only where
    each neighbour turns it back by :data:`DENT_SHARE` of it), unless it is a knee
    (:func:`loop_knees`). The knees of an S-shaped edge (:func:`s_bends`) do not turn like
    corners, nor (``n`` not given) does the bend of a short butt between two corners that
    turn alike (:func:`butt_knees`).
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
    before, after = np.roll(signed, 1), np.roll(signed, -1)
    back = before + signed + after
    # a sharp concave turn taken back by one neighbour alone is a step's inner corner (a
    # straight edge on its other side), not a dent, whose two neighbours share the turn back
    shared = np.minimum(before, after) > DENT_SHARE * np.abs(signed)
    dent = ((signed < 0) & (np.abs(back) < 0.5 * np.abs(signed))
            & (shared | (np.abs(signed) < np.deg2rad(CORNER_SHARP_DEG))))
    # ...but a knee, spaced along its edge as the edge's points are, is the edge's own point
    dent &= ~loop_knees(uv, loop)
    turn = np.where(dent, 0.0, np.abs(signed))
    # the knees of an S-shaped edge turn like a chamfer's corners, but both ways
    like = corner_like(turn, signed > 0) & ~s_bends(np.where(dent, 0.0, signed))
    # points that turn like corners first, each group by the size of its turn
    ranking = np.lexsort((-turn, ~like))
    if n is None:
        want = max(MIN_CORNERS, int(np.sum(like)))
    if min_separation is None:
        min_separation = 2 if n is not None else 1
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
    picked = np.sort(np.asarray(chosen[:want]))
    if n is None:
        picked = picked[~butt_knees(turn, signed > 0, picked)]
    return loop[picked]


def butt_knees(turn: np.ndarray, convex: np.ndarray, picked: np.ndarray) -> np.ndarray:
    """``(c,) bool``: which of the corners ``picked`` (``(c,) int`` loop positions, sorted)
    are the knees of short curved butts (:data:`BUTT_KNEE_DEG`), from the loop's turning
    ``(k,) rad`` (sizes, dents at 0) and where it turns left (``convex``, ``(k,) bool``).
    No corner is a knee where fewer than four would stay."""
    c, k = len(picked), len(turn)
    at, before, after = turn[picked], np.roll(turn[picked], 1), np.roll(turn[picked], -1)
    steps_before = (picked - np.roll(picked, 1)) % k
    steps_after = (np.roll(picked, -1) - picked) % k
    limit = np.deg2rad(BUTT_KNEE_DEG)
    knee = (convex[picked] & (at < limit) & (np.minimum(before, after) >= limit)
            & (np.abs(before - after) < np.deg2rad(BUTT_KNEE_ALIKE_DEG))
            & (np.maximum(steps_before, steps_after) <= BUTT_KNEE_REACH))
    return knee if c - int(np.sum(knee)) >= 4 else np.zeros(c, dtype=bool)


KNEE_ANGLE_DEG = 134.0
"""An edge bends at a measured point by at most this much less than straight (deg, the angle
between its two neighbours seen from it): the knee of an S-shaped butt of a twisted bow plate
turns the loop by up to ~45 deg at one point where the butt is measured by three to five
points (apex angles 137-145 deg on the dev hull plates); an interior point a gap's depth
inside the rim is seen under 100-125 deg, and up to 130 deg beside a long rim gap (the bundled
sample kcs_l_plate, point 13: 130.2 deg, so 130 was too low)."""

KNEE_CHORD = 1.55
"""Boundary points are measured about evenly along an edge: a point that splits one gap (an
interior point near the rim) has neighbours about one typical gap apart; a knee point, the
edge's own next point, has neighbours two gaps apart (1.7-2.0 typical gaps at a 40 deg knee).
A knee's neighbours are at least this many typical gaps apart..."""

KNEE_SIDE = 0.6
"""...and it is at least this many typical gaps from each (a point near one end of a long gap
splits it unevenly: it is no knee)."""


def _apex_cos(uv: np.ndarray, before: np.ndarray, at: np.ndarray, after: np.ndarray) -> np.ndarray:
    """``(m,)`` cosine of the angle at ``at`` between the directions to ``before`` and ``after``."""
    e1, e2 = uv[before] - uv[at], uv[after] - uv[at]
    return np.einsum("ij,ij->i", e1, e2) / np.maximum(
        np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1), 1e-300)


def knee_like(uv: np.ndarray, before: np.ndarray, at: np.ndarray, after: np.ndarray,
              ref: float | np.ndarray) -> np.ndarray:
    """``(m,) bool``: point ``at`` is a knee between ``before`` and ``after`` (``(m,) int``
    indices into ``uv`` ``(N, 2)`` mm), an edge's own point where the edge bends sharply, on an
    edge whose typical gap between measured points is ``ref`` (mm, a float or ``(m,)``).

    A knee is about one typical gap from each neighbour (at least :data:`KNEE_SIDE` x ref),
    its neighbours are two gaps apart (at least :data:`KNEE_CHORD` x ref), and the edge
    bends there no more than an edge does (the neighbours are seen from it under at least
    :data:`KNEE_ANGLE_DEG`). An interior point exposed on the rim splits one gap instead
    (:data:`KNEE_CHORD`); a sharper bend is a corner's (or an interior point's)."""
    ref = np.broadcast_to(np.asarray(ref, dtype=float), np.shape(at))
    l1 = np.linalg.norm(uv[before] - uv[at], axis=1)
    l2 = np.linalg.norm(uv[after] - uv[at], axis=1)
    chord = np.linalg.norm(uv[after] - uv[before], axis=1)
    return ((ref > 0) & (np.minimum(l1, l2) >= KNEE_SIDE * ref) & (chord >= KNEE_CHORD * ref)
            & (_apex_cos(uv, before, at, after) <= np.cos(np.deg2rad(KNEE_ANGLE_DEG))))


PAIR_KNEE_CHORD = 2.3
"""Two neighbouring knees (:func:`pair_knee_like`) have outer neighbours at least this many
typical gaps apart: three on a straight edge, 2.4 where both bend by the most an edge does
(:data:`KNEE_ANGLE_DEG`); two interior points side by side on the rim split gaps and are one to
two gaps apart."""


def pair_knee_like(uv: np.ndarray, before: np.ndarray, first: np.ndarray, second: np.ndarray,
                   after: np.ndarray, ref: float | np.ndarray) -> np.ndarray:
    """``(m,) bool``: the neighbouring points ``first``, ``second`` (between ``before`` and
    ``after``; ``(m,) int`` indices into ``uv`` ``(N, 2)`` mm) are the edge's own points where it
    bends in two steps, on an edge whose typical gap is ``ref`` (mm): the concave stretch of an
    S-shaped butt measured as evenly as the rest of it.

    As :func:`knee_like` for two points: each of the three gaps is at least :data:`KNEE_SIDE` x
    ref, the outer neighbours are :data:`PAIR_KNEE_CHORD` x ref apart, and the edge bends at
    each of the two no more than an edge does (:data:`KNEE_ANGLE_DEG`)."""
    ref = np.broadcast_to(np.asarray(ref, dtype=float), np.shape(first))
    path = (before, first, second, after)
    gaps = np.min([np.linalg.norm(uv[q] - uv[p], axis=1) for p, q in zip(path[:-1], path[1:])],
                  axis=0)
    chord = np.linalg.norm(uv[after] - uv[before], axis=1)
    straight = np.cos(np.deg2rad(KNEE_ANGLE_DEG))
    return ((ref > 0) & (gaps >= KNEE_SIDE * ref) & (chord >= PAIR_KNEE_CHORD * ref)
            & (_apex_cos(uv, before, first, second) <= straight)
            & (_apex_cos(uv, first, second, after) <= straight))
