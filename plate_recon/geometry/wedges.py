"""Wedges the peeling cut out of a plate measured line by line obliquely to an edge.

Measured along straight lines that run obliquely across a plate, an edge is measured only
where the lines end on it, far apart, while the points along each line are close: near the
edge the last line runs inside it at a small angle, and the triangles between that line and
the edge are slivers that the peeling of
:func:`plate_recon.geometry.triangulation.surface_triangles` removes. The rim then leaves the
edge at one line end ``u``, runs along the measuring line, and comes back to the edge at the
next line end ``v``: a *wedge* of plate between the chord ``u -> v`` and the line is lost, and
the line's points are taken for the outline (and its turns for corners).

What tells such a wedge from an outline that truly turns in (a concave edge, a notch, the
step of an L-shaped plate): the points between ``u`` and ``v`` lie on one straight line to 1 %
(a measuring line; a concave edge bows), oblique to the chord by 3-45 deg (a notch's bottom
runs parallel to the edge); the plate's edge goes on straight through ``u`` or ``v`` along
the chord, closer to it than to the line (at an L-shaped plate's step the edge beyond goes on
along the step's side, which is the line); at the other end it goes on straight as well or
turns at a corner of the plate; and no other point lies inside the wedge.
"""

from __future__ import annotations

import numpy as np

from .polygons import points_in_polygon

#: A wedge's line has at least this many points and at most this many.
WEDGE_LINE_POINTS = (3, 15)
#: Its points lie within this fraction of its length of the straight line through its ends.
WEDGE_LINE_STRAIGHT = 0.01
#: The line runs oblique to the chord ``u -> v`` by between these (deg).
WEDGE_OBLIQUE_DEG = (3.0, 45.0)
#: The edge goes on along the chord through an end within this (deg), and within this share
#: of the line's obliquity (closer to the chord than to the line)...
WEDGE_CONTINUE_DEG = 10.0
WEDGE_CONTINUE_SHARE = 0.5
#: ...and at the other end the same, or it turns by at least this (deg): a corner.
WEDGE_CORNER_DEG = 60.0
#: Every point of the line lies at least this fraction of the chord's length inside it (a point
#: on the chord is the edge's own).
WEDGE_MIN_DEPTH = 0.01


def _turn_deg(d1: np.ndarray, d2: np.ndarray) -> float:
    """Unsigned angle (deg) from direction ``d1`` to ``d2`` (``(2,)`` each)."""
    cross = d1[0] * d2[1] - d1[1] * d2[0]
    return abs(float(np.degrees(np.arctan2(cross, float(d1 @ d2)))))


def line_wedges(uv: np.ndarray, outer: np.ndarray) -> list[np.ndarray]:
    """The wedges along the rim loop ``outer`` (``(k,) int`` into ``uv`` ``(N, 2)``,
    counter-clockwise): one polygon ``[u, line..., v]`` (point indices in loop order) per wedge
    (module docstring), none sharing a point; of wedges that overlap, the one with the fewest
    points is kept (a longer one takes an edge point on the line for part of it)."""
    n = len(outer)
    lo_k, hi_k = WEDGE_LINE_POINTS
    if n < lo_k + 5:
        return []
    q = uv[outer]
    others = np.ones(len(uv), dtype=bool)
    found: list[tuple[int, int, int]] = []  # (points, start, k)
    for i in range(n):
        for k in range(lo_k, min(hi_k, n - 4) + 1):
            if _is_wedge(uv, q, outer, others, i, k, n):
                found.append((k, i, k))
    taken = np.zeros(n, dtype=bool)
    out = []
    for _, i, k in sorted(found):
        span = np.arange(i, i + k + 2) % n
        if taken[span].any():
            continue
        taken[span] = True
        out.append(outer[span])
    return out


def _is_wedge(uv: np.ndarray, q: np.ndarray, outer: np.ndarray, others: np.ndarray, i: int,
              k: int, n: int) -> bool:
    j = (i + k + 1) % n
    line = np.arange(i + 1, i + k + 1) % n
    s0, s1 = q[line[0]], q[line[-1]]
    length = float(np.linalg.norm(s1 - s0))
    if length <= 0.0:
        return False
    along = (s1 - s0) / length
    off = np.abs((q[line] - s0) @ np.array([-along[1], along[0]]))
    if off.max() > WEDGE_LINE_STRAIGHT * length:
        return False
    chord = q[j] - q[i]
    span = float(np.linalg.norm(chord))
    chord = chord / span
    depth = (q[line] - q[i]) @ np.array([-chord[1], chord[0]])  # > 0: on the plate's side
    if depth.min() < WEDGE_MIN_DEPTH * span:
        return False
    oblique = _turn_deg(chord, along)
    if not WEDGE_OBLIQUE_DEG[0] <= oblique <= WEDGE_OBLIQUE_DEG[1]:
        return False
    go_on = min(WEDGE_CONTINUE_DEG, WEDGE_CONTINUE_SHARE * oblique)
    at_u = _turn_deg(q[i] - q[(i - 1) % n], chord)
    at_v = _turn_deg(chord, q[(j + 1) % n] - q[j])
    if not any(a <= go_on and (b <= go_on or b >= WEDGE_CORNER_DEG)
               for a, b in ((at_u, at_v), (at_v, at_u))):
        return False
    corners = outer[np.arange(i, i + k + 2) % n]
    inside = others.copy()
    inside[corners] = False
    return not points_in_polygon(uv[inside], uv[corners]).any()
