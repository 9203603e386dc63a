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
turns at a corner of the plate; and no other point lies inside the wedge. Where lines from both
ends of an edge meet it at one point, the edge is cut into two wedges end to end, and at the
point they share the rim turns into the next line: there the edge goes on along the next
wedge's chord.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .loops import turn_angles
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
    return np.abs(np.degrees(turn_angles(d1, d2)))


def line_wedges(uv: np.ndarray, outer: np.ndarray) -> list[np.ndarray]:
    """The wedges along the rim loop ``outer`` (``(k,) int`` into ``uv`` ``(N, 2)``,
    counter-clockwise): one polygon ``[u, line..., v]`` (point indices in loop order) per wedge
    (module docstring); two wedges may share an end, none a line point; of wedges that
    overlap, the one with the fewest points is kept (a longer one takes an edge point on the
    line for part of it)."""
    n = len(outer)
    lo_k, hi_k = WEDGE_LINE_POINTS
    if n < lo_k + 5:
        return []
    q = uv[outer]
    found = [c for k in range(lo_k, min(hi_k, n - 4) + 1) for c in _candidates(q, k)]
    found = _going_on([c for c in found if _empty(uv, outer[c.span(n)])])
    taken_line = np.zeros(n, dtype=bool)
    taken_end = np.zeros(n, dtype=bool)
    out = []
    for wedge in sorted(found, key=lambda c: (c.points, c.start)):
        span = wedge.span(n)
        line, ends = span[1:-1], span[[0, -1]]
        if taken_line[span].any() or taken_end[line].any():
            continue
        taken_line[line] = True
        taken_end[ends] = True
        out.append(outer[span])
    return out


@dataclass(frozen=True)
class _Candidate:
    """A run of ``points`` rim points after loop position ``start`` that is a straight line
    oblique to the chord from ``start`` to ``end`` and inside it (every test of a wedge but
    how the edge goes on at its ends and whether it is empty): the chord's direction
    ``chord`` ``(2,)``, the rim's turns (deg) from the edge before ``start`` into the chord
    (``at_u``) and from the chord into the edge after ``end`` (``at_v``), and the most an edge
    that goes on along the chord may turn (``go_on``, deg)."""

    start: int
    end: int
    points: int
    chord: np.ndarray
    at_u: float
    at_v: float
    go_on: float

    def span(self, n: int) -> np.ndarray:
        """Its loop positions, ``start`` to ``end``, on a rim of ``n`` points."""
        return np.arange(self.start, self.start + self.points + 2) % n


def _empty(uv: np.ndarray, polygon: np.ndarray) -> bool:
    """No point of ``uv`` but the polygon's own (``polygon``: indices) inside it."""
    inside = np.ones(len(uv), dtype=bool)
    inside[polygon] = False
    return not points_in_polygon(uv[inside], uv[polygon]).any()


def _candidates(q: np.ndarray, k: int) -> list[_Candidate]:
    """The runs of ``k`` rim points (rim ``q`` ``(n, 2)`` in loop order) that could be a
    wedge's line (:class:`_Candidate`), all positions tested at once."""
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
    return [_Candidate(int(i), int(end[i]), k, chord[i], float(at_u[i]), float(at_v[i]),
                       float(go_on[i])) for i in np.flatnonzero(ok)]


def _going_on(found: list[_Candidate]) -> list[_Candidate]:
    """The candidates at whose ends the plate's edge goes on along the chord (or turns at a
    corner) as the module docstring asks. Where the next (or previous) stretch of the edge is
    itself a candidate's chord, the edge may be read along that chord: an edge crossed by
    several measuring lines is cut into a row of wedges, end to end, and the rim between two of
    them runs along the next line, not along the edge."""
    into: dict[int, list[np.ndarray]] = {}      # chords coming into a loop position
    out_of: dict[int, list[np.ndarray]] = {}    # chords leaving it
    for c in found:
        into.setdefault(c.end, []).append(c.chord)
        out_of.setdefault(c.start, []).append(c.chord)
    kept = []
    for c in found:
        # the edge goes on along the rim or along a neighbour's chord; a corner is the rim's
        u_on = min(c.at_u, _least_turn(into.get(c.start, []), [c.chord])) <= c.go_on
        v_on = min(c.at_v, _least_turn([c.chord], out_of.get(c.end, []))) <= c.go_on
        u_corner, v_corner = c.at_u >= WEDGE_CORNER_DEG, c.at_v >= WEDGE_CORNER_DEG
        if (u_on and (v_on or v_corner)) or (v_on and u_corner):
            kept.append(c)
    return kept


def _least_turn(first: list[np.ndarray], then: list[np.ndarray]) -> float:
    """The least unsigned turn (deg) from a direction of ``first`` into one of ``then``
    (``(2,)`` unit vectors each); 180 where either list is empty."""
    if not first or not then:
        return 180.0
    a = np.repeat(np.array(first), len(then), axis=0)
    b = np.tile(np.array(then), (len(first), 1))
    return float(_turn_deg(a, b).min())
