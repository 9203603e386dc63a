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


def _turn_deg(d1: np.ndarray, d2: np.ndarray) -> np.ndarray:
    """Unsigned angles (deg) from directions ``d1`` to ``d2`` (``(m, 2)`` each)."""
    cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    return np.abs(np.degrees(np.arctan2(cross, np.einsum("ij,ij->i", d1, d2))))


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
    found: list[tuple[int, int]] = []  # (points, start)
    for k in range(lo_k, min(hi_k, n - 4) + 1):
        found += [(k, int(i)) for i in _wedge_starts(uv, q, outer, k)]
    taken = np.zeros(n, dtype=bool)
    out = []
    for k, i in sorted(found):
        span = np.arange(i, i + k + 2) % n
        if taken[span].any():
            continue
        taken[span] = True
        out.append(outer[span])
    return out


def _wedge_starts(uv: np.ndarray, q: np.ndarray, outer: np.ndarray, k: int) -> np.ndarray:
    """The loop positions ``i`` where the ``k`` rim points after ``i`` make a wedge's line
    and ``i``, ``i + k + 1`` its ends (all positions at once)."""
    n = len(q)
    start = np.arange(n)
    line = (start[:, None] + 1 + np.arange(k)) % n            # (n, k)
    end = (start + k + 1) % n
    s0, s1 = q[line[:, 0]], q[line[:, -1]]
    length = np.linalg.norm(s1 - s0, axis=1)
    ok = length > 0.0
    along = (s1 - s0) / np.where(ok, length, 1.0)[:, None]
    rel = q[line] - s0[:, None]
    off = np.abs(rel[..., 0] * along[:, None, 1] - rel[..., 1] * along[:, None, 0])
    ok &= off.max(axis=1) <= WEDGE_LINE_STRAIGHT * length
    chord = q[end] - q[start]
    span = np.linalg.norm(chord, axis=1)
    chord = chord / np.where(span > 0, span, 1.0)[:, None]
    rel = q[line] - q[start][:, None]
    depth = chord[:, None, 0] * rel[..., 1] - chord[:, None, 1] * rel[..., 0]  # > 0: plate side
    ok &= depth.min(axis=1) >= WEDGE_MIN_DEPTH * span
    oblique = _turn_deg(chord, along)
    ok &= (oblique >= WEDGE_OBLIQUE_DEG[0]) & (oblique <= WEDGE_OBLIQUE_DEG[1])
    go_on = np.minimum(WEDGE_CONTINUE_DEG, WEDGE_CONTINUE_SHARE * oblique)
    at_u = _turn_deg(q[start] - q[(start - 1) % n], chord)
    at_v = _turn_deg(chord, q[(end + 1) % n] - q[end])

    def goes_on(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return (a <= go_on) & ((b <= go_on) | (b >= WEDGE_CORNER_DEG))

    ok &= goes_on(at_u, at_v) | goes_on(at_v, at_u)
    keep = []
    for i in np.flatnonzero(ok):
        corners = outer[np.arange(i, i + k + 2) % n]
        inside = np.ones(len(uv), dtype=bool)
        inside[corners] = False
        if not points_in_polygon(uv[inside], uv[corners]).any():
            keep.append(i)
    return np.asarray(keep, dtype=int)
