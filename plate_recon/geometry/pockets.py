"""Pockets behind a plate's rim: parts of the plate's outline that its triangulation's rim cuts
across, so that the rim misses a concave corner and the points measured on the way to it.

At a concave corner (an L-shaped plate, a notch) the Delaunay triangles between the corner
and the points beside it lie outside the plate, but they are as well shaped as the triangles
inside, so the peeling of :func:`plate_recon.geometry.triangulation.surface_triangles` keeps
them and the rim runs straight across: a *cut*, one rim edge ``a -> b`` with the *pocket*
behind it, the points between ``a`` and ``b`` along the true outline (``hidden`` points, not
on the rim). Each rule here reads one kind of evidence that a rim edge is such a cut and
returns the pocket as a polygon ``[a, hidden..., b]`` (point indices in the order the outline
passes them); :func:`plate_recon.geometry.triangulation.open_concave_corners` peels the
triangles inside it.

All rules share what makes a pocket an outline and not a bite out of the plate's interior:
the hidden points form straight runs that meet at a sharp concave corner (an interior point
near the rim does not turn the outline by 45 deg and more), and every point inside the pocket
is on those runs (a pocket holds no interior point).
"""

from __future__ import annotations

import numpy as np

from .loops import loop_turning
from .polygons import points_in_polygon

#: A rim triangle cuts a concave corner off when its apex lies within this fraction of its rim
#: edge's length of where the rim's neighbouring edges, extended, meet.
CONCAVE_CORNER_TOL = 0.25
#: ...and the rim turns concave by at least this (rad) at both ends of that edge (the cut
#: corner's turn, split in two); one end of a cut that continues an edge
#: (:func:`continued_edge_pockets`) turns concave by this much too...
CONCAVE_CORNER_MIN_TURN = np.deg2rad(20.0)
#: ...and the edge is at least this many times as long as its neighbours (it skips the corner)...
CONCAVE_CORNER_CUT = 1.25
#: ...and the rim would turn at the corner by at least this (rad).
CONCAVE_CORNER_TURN = np.deg2rad(45.0)

#: A hidden point continues a rim edge's line when it lies within this angle (rad) of the
#: line's extension, seen from the edge's end: plate edges are straight or gently bowed over a
#: gap or two (hull plates in their plane picture bend by up to ~5 deg per gap), while an
#: ordinary interior point beside an edge's end lies 20 deg and more off its line (interior
#: points keep about half a spacing from the edges).
EDGE_LINE_TOL = np.deg2rad(7.0)
#: The plate's corner where an edge starts turns by at least this (rad; as
#: :data:`plate_recon.geometry.loops.CORNER_SHARP_DEG`).
CORNER_SHARP = np.deg2rad(60.0)
#: A pocket's concave corner lies at least this fraction of the cut's length behind the cut: an
#: interior point measured close to an edge (0.05-0.15 spacings) beside the end of a long gap
#: can turn the rim sharply, but lies right behind it.
POCKET_DEPTH = 0.25


def _line_intersections(p1, p2, q1, q2) -> np.ndarray:
    """``(m, 2)`` intersections of lines p1-p2 and q1-q2 (``(m, 2)`` each); nan if parallel."""
    d1, d2 = p2 - p1, q2 - q1
    den = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    rel = q1 - p1
    t = np.divide(rel[:, 0] * d2[:, 1] - rel[:, 1] * d2[:, 0], den,
                  out=np.full(len(den), np.nan), where=np.abs(den) > 1e-12 * (
                      np.linalg.norm(d1, axis=1) * np.linalg.norm(d2, axis=1)))
    return p1 + t[:, None] * d1


def _in_triangle(pts: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray,
                 tol: float) -> np.ndarray:
    """``(m,) bool``: points ``(m, 2)`` inside triangle a, b, c (``(2,)`` each), edges
    included within ``tol`` (in units of twice the triangle's area)."""
    def side(p, q, r):
        return (q[0] - p[0]) * (r[:, 1] - p[1]) - (q[1] - p[1]) * (r[:, 0] - p[0])

    area2 = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    s1, s2, s3 = side(a, b, pts), side(b, c, pts), side(c, a, pts)
    if area2 < 0:
        s1, s2, s3 = -s1, -s2, -s3
    lim = -tol * abs(area2)
    return (s1 >= lim) & (s2 >= lim) & (s3 >= lim)


def _segment_params(pts: np.ndarray, p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(t (m,), distance (m,))`` of points ``(m, 2)`` along segment p-q (t in [0, 1], clipped)
    and from it."""
    d = q - p
    t = np.clip((pts - p) @ d / max(float(d @ d), 1e-300), 0.0, 1.0)
    return t, np.linalg.norm(pts - (p + t[:, None] * d), axis=1)


def _runs(uv: np.ndarray, chain: list[int], near: np.ndarray) -> np.ndarray | None:
    """The pocket polygon ``[a, run..., c, run..., b]`` along the straight runs between the
    pocket's corners ``chain`` ``[a, c, ..., b]``, from the points ``near`` ``(m,) int`` (off
    the rim, around the cut a-b), or None.

    A run is straight: its points lie within ``tan(EDGE_LINE_TOL) x half its length`` of its
    chord (:data:`EDGE_LINE_TOL`, as seen from the chord's ends). Every point strictly inside
    the polygon of the chain must lie on a run (else None: an interior point in the pocket); a
    point just outside it, alongside a run, within half that, joins the run too (an edge bowed a
    little outwards, or a corner not quite where the runs' chords meet). Each run is ordered
    from its start."""
    near = near[~np.isin(near, chain)]
    half_tan = 0.5 * np.tan(EDGE_LINE_TOL)
    # only points about the chain's polygon can lie in it or alongside one of its runs
    corners = uv[chain]
    longest = float(np.max(np.linalg.norm(np.diff(corners, axis=0), axis=1)))
    lo, hi = corners.min(axis=0) - half_tan * longest, corners.max(axis=0) + half_tan * longest
    near = near[np.all((uv[near] >= lo) & (uv[near] <= hi), axis=1)]
    if near.size == 0:
        return np.asarray(chain)
    pts = uv[near]
    t = np.empty((len(chain) - 1, len(near)))
    rel = np.empty_like(t)
    for j, (p, q) in enumerate(zip(chain[:-1], chain[1:])):
        t[j], dist = _segment_params(pts, uv[p], uv[q])
        rel[j] = dist / max(half_tan * float(np.linalg.norm(uv[q] - uv[p])), 1e-300)
    run = np.argmin(rel, axis=0)  # the nearest run, in units of its tolerance
    cols = np.arange(len(near))
    closest, where = rel[run, cols], t[run, cols]
    inside = points_in_polygon(pts, uv[chain])
    if np.any(inside & (closest > 1.0)):
        return None
    on_run = inside | ((closest <= 0.5) & (where > 0) & (where < 1))
    out = [chain[0]]
    for j in range(len(chain) - 1):
        mine = on_run & (run == j)
        out += near[mine][np.argsort(where[mine])].tolist() + [chain[j + 1]]
    return np.asarray(out)


def _off_rim_near(uv: np.ndarray, a: int, b: int, on_rim: np.ndarray, tree) -> np.ndarray:
    """``(m,) int`` the points off the rim within the cut a-b's length of its midpoint (every
    point of a pocket behind it whose corner turns sharply lies there)."""
    mid = 0.5 * (uv[a] + uv[b])
    near = np.asarray(tree.query_ball_point(mid, float(np.linalg.norm(uv[b] - uv[a]))), dtype=np.int64)
    return near[~on_rim[near]]


def _turn_at(uv: np.ndarray, before: int, at: int, after: int) -> float:
    """Signed turning (rad, left positive) of the path before -> at -> after."""
    return float(loop_turning(uv, np.array([before, at, after]))[1])


def corner_behind_cut_pockets(uv: np.ndarray, outer: np.ndarray, on_rim: np.ndarray,
                              tree) -> list[np.ndarray]:
    """Pockets of cuts that turn concave at both ends, with their corner where the rim's
    edges on either side, extended, meet.

    The sign of such a cut: the rim turns concave at both ends of one edge
    (:data:`CONCAVE_CORNER_MIN_TURN`), a point lies where the rim's edges on either side,
    extended, meet (:data:`CONCAVE_CORNER_TOL` of the cut's length), the cut is longer than
    the rim edges beside it (:data:`CONCAVE_CORNER_CUT`) and the rim would turn sharply there
    (:data:`CONCAVE_CORNER_TURN`). Points inside the cut on its two edges (edge points before
    the corner) join the pocket; a cut with another point inside is left alone.

    Args:
        uv: ``(N, 2)`` plane coordinates; outer: ``(k,) int`` the rim loop, counter-clockwise;
        on_rim: ``(N,) bool``; tree: ``scipy.spatial.cKDTree`` of ``uv``.
    """
    a, b = outer, np.roll(outer, -1)
    prev, nxt = np.roll(outer, 1), np.roll(outer, -2)
    turn = loop_turning(uv, outer)
    cut = (turn <= -CONCAVE_CORNER_MIN_TURN) & (np.roll(turn, -1) <= -CONCAVE_CORNER_MIN_TURN)
    x = _line_intersections(uv[prev], uv[a], uv[b], uv[nxt])
    cut &= np.all(np.isfinite(x), axis=1)
    pockets = []
    for e in np.flatnonzero(cut):
        ab = float(np.linalg.norm(uv[b[e]] - uv[a[e]]))
        beside = 0.5 * (np.linalg.norm(uv[a[e]] - uv[prev[e]]) + np.linalg.norm(uv[nxt[e]] - uv[b[e]]))
        if ab < CONCAVE_CORNER_CUT * beside:
            continue  # as long as its neighbours: a concave curve's chord, not a cut
        dist, c = tree.query(x[e])
        if dist > CONCAVE_CORNER_TOL * ab or on_rim[c]:
            continue
        if _turn_at(uv, a[e], c, b[e]) > -CONCAVE_CORNER_TURN:
            continue  # the corner would be blunt: a curve, not a corner
        pocket = _runs(uv, [int(a[e]), int(c), int(b[e])], _off_rim_near(uv, a[e], b[e], on_rim, tree))
        if pocket is not None:
            pockets.append(pocket)
    return pockets


def continued_edge_pockets(uv: np.ndarray, outer: np.ndarray, on_rim: np.ndarray,
                           tree) -> list[np.ndarray]:
    """Pockets of cuts from a point of one edge to the plate's corner beyond the concave one.

    Where the rim leaves an edge of an L-shaped plate before its concave corner and runs to
    the convex corner at the end of the step (or to an edge point beyond it), the points
    between lie on two straight runs: the first continues the edge the rim leaves
    (:data:`EDGE_LINE_TOL`) up to the concave corner, the second runs from there to the cut's
    other end. So: the rim turns concave where it leaves the edge
    (:data:`CONCAVE_CORNER_MIN_TURN`); of the hidden points on the edge's extension, the
    farthest whose triangle with the cut holds only points of the two straight runs
    (:func:`_runs`) is the corner; it lies well behind the cut (:data:`POCKET_DEPTH`), the
    outline turns sharply there (:data:`CONCAVE_CORNER_TURN`), and the cut is longer than
    every gap of the outline it replaces (:data:`CONCAVE_CORNER_CUT`: it skips the corner).
    At the cut's far end the outline must not turn concave (more than
    :data:`CONCAVE_CORNER_MIN_TURN`): the step ends at a convex corner or runs on along an
    edge (a measuring line of line-by-line measuring, taken for an edge, ends in the plate's
    own rim and turns the outline back there). The cut may leave the edge at either end.

    Args: as :func:`corner_behind_cut_pockets`.
    """
    turn = loop_turning(uv, outer)
    k = len(outer)
    pockets = []
    # (edge index e: cut outer[e] -> outer[e+1]; the end that continues an edge, its rim
    # neighbour beyond)
    cands = [(e, e, (e - 1) % k) for e in np.flatnonzero(turn <= -CONCAVE_CORNER_MIN_TURN)]
    cands += [(e, (e + 1) % k, (e + 2) % k)
              for e in np.flatnonzero(np.roll(turn, -1) <= -CONCAVE_CORNER_MIN_TURN)]
    tan_tol = np.tan(EDGE_LINE_TOL)
    for e, s_pos, beyond_pos in cands:
        a, b = int(outer[e]), int(outer[(e + 1) % k])
        s, beyond = int(outer[s_pos]), int(outer[beyond_pos])
        o = b if s == a else a
        ab = float(np.linalg.norm(uv[b] - uv[a]))
        d = uv[s] - uv[beyond]
        edge = float(np.linalg.norm(d))
        if edge > ab:
            # the edge continued must be an ordinary gap, not another cut (on a sparse plate
            # its gaps may be nearly as long as the cut: the cut must be longer than every
            # gap of the pocket, _is_cut_pocket)
            continue
        if EDGE_LINE_TOL < abs(turn[beyond_pos]) and turn[beyond_pos] < CORNER_SHARP:
            continue  # the rim bends before s: s is not on a straight edge from a corner
        d /= max(edge, 1e-300)
        near = np.asarray(tree.query_ball_point(uv[s], 1.05 * ab), dtype=np.int64)
        near = near[~on_rim[near]]
        if near.size == 0:
            continue
        rel = uv[near] - uv[s]
        t = rel @ d
        off = np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0])
        cut_dir = uv[b] - uv[a]
        left = cut_dir[0] * (uv[near, 1] - uv[a, 1]) - cut_dir[1] * (uv[near, 0] - uv[a, 0]) > 0
        ray = near[(t > 0) & (off <= tan_tol * t) & left]
        ray = ray[np.argsort((uv[ray] - uv[s]) @ d)[::-1]]  # farthest first
        around = _off_rim_near(uv, a, b, on_rim, tree)
        for c in ray.tolist():
            if _in_triangle(uv[on_rim], uv[a], uv[b], uv[c], -1e-9).any():
                continue  # the rim itself passes inside: not a pocket behind one cut
            pocket = _runs(uv, [s, c, o], around)
            if pocket is None:
                continue
            if s == b:  # the runs were built from b: the outline passes them from a
                pocket = pocket[::-1]
            if not _is_cut_pocket(uv, pocket, ab):
                continue
            if o == b:
                far = _turn_at(uv, int(pocket[-2]), b, int(outer[(e + 2) % k]))
            else:
                far = _turn_at(uv, int(outer[(e - 1) % k]), a, int(pocket[1]))
            if far < -CONCAVE_CORNER_MIN_TURN:
                break  # the outline would turn concave at the cut's far end too: not a step
            pockets.append(pocket)
            break
    return pockets


def corner_to_corner_pockets(uv: np.ndarray, outer: np.ndarray, on_rim: np.ndarray,
                             tree, points: np.ndarray) -> list[np.ndarray]:
    """Pockets of cuts from one convex corner of an L-shaped plate's step to the other.

    Where the step's two edges run from the plate's corners straight to the concave corner,
    the rim may cut across from corner to corner, turning convex at both ends as the corners
    themselves do (by :data:`CONCAVE_CORNER_MIN_TURN` at least), so neither rule above sees
    it. What does: the hidden points behind the cut lie on two straight runs that meet at a
    sharp concave corner (:func:`_runs`, :func:`_is_cut_pocket`), and a run has a point
    between its ends in line with them as a cut edge's points are
    (:data:`NOTCH_RUN_STRAIGHT` of its length, on the plate): an edge measured along its
    length. Interior points of uneven sampling fall that nearly in line with a rim point only
    by chance, and then behind a rim edge that turns at neither end. The cut must be longer
    than the rim edges beside it (:data:`CONCAVE_CORNER_CUT`).

    Args: as :func:`corner_behind_cut_pockets`, and ``points`` ``(N, 3)`` mm.
    """
    turn = loop_turning(uv, outer)
    k = len(outer)
    pockets = []
    for e in np.flatnonzero((turn >= CONCAVE_CORNER_MIN_TURN)
                            & (np.roll(turn, -1) >= CONCAVE_CORNER_MIN_TURN)):
        a, b = int(outer[e]), int(outer[(e + 1) % k])
        prev, nxt = int(outer[e - 1]), int(outer[(e + 2) % k])
        ab = float(np.linalg.norm(uv[b] - uv[a]))
        beside = max(float(np.linalg.norm(uv[a] - uv[prev])), float(np.linalg.norm(uv[nxt] - uv[b])))
        if ab < CONCAVE_CORNER_CUT * beside:
            continue
        around = _off_rim_near(uv, a, b, on_rim, tree)
        cut = (uv[b] - uv[a]) / ab
        rel = uv[around] - uv[a]
        depth = rel[:, 1] * cut[0] - rel[:, 0] * cut[1]    # mm behind the cut, on the plate
        deep = depth >= POCKET_DEPTH * ab
        for c in around[deep][np.argsort(-depth[deep])].tolist():   # deepest first
            if _turn_at(uv, a, c, b) > -CONCAVE_CORNER_TURN:
                continue
            pocket = _runs(uv, [a, c, b], around)
            if (pocket is None or not _is_cut_pocket(uv, pocket, ab)
                    or not _measured_along(points, pocket, c)):
                continue
            pockets.append(pocket)
            break
    return pockets


def _measured_along(points: np.ndarray, pocket: np.ndarray, corner: int) -> bool:
    """A point of ``pocket`` ``[a, ..., corner, ..., b]`` between the ends of its run lies on
    the run's chord within :data:`NOTCH_RUN_STRAIGHT` of the chord's length (3-D)."""
    at = int(np.flatnonzero(pocket == corner)[0])
    for lo, hi in ((0, at), (at, len(pocket) - 1)):
        if hi - lo < 2:
            continue
        start, chord = points[pocket[lo]], points[pocket[hi]] - points[pocket[lo]]
        rel = points[pocket[lo + 1:hi]] - start
        off = np.linalg.norm(np.cross(chord, rel), axis=1) / max(float(chord @ chord), 1e-300)
        if np.any(off <= NOTCH_RUN_STRAIGHT):
            return True
    return False


def _is_cut_pocket(uv: np.ndarray, pocket: np.ndarray, ab: float) -> bool:
    """The shape tests every pocket ``[a, hidden..., b]`` passes: it turns concave by
    :data:`CONCAVE_CORNER_TURN` at one of its hidden points, that point lies
    :data:`POCKET_DEPTH` x the cut's length ``ab`` behind the cut, and the cut is
    :data:`CONCAVE_CORNER_CUT` times longer than every gap of the pocket's outline."""
    q = uv[pocket]
    turns = loop_turning(uv, pocket)[1:-1]  # at the hidden points (the loop closes by the cut)
    gaps = np.linalg.norm(np.diff(q, axis=0), axis=1)
    if ab < CONCAVE_CORNER_CUT * gaps.max():
        return False
    # the outline passes a -> hidden -> b: these are its own turns, negative where concave
    sharp = np.flatnonzero(turns <= -CONCAVE_CORNER_TURN)
    if sharp.size == 0:
        return False
    cut = q[-1] - q[0]
    rel = q[1:-1][sharp] - q[0]
    depth = np.abs(rel[:, 0] * cut[1] - rel[:, 1] * cut[0]) / max(ab, 1e-300)
    return bool(np.max(depth) >= POCKET_DEPTH * ab)


#: A notch (a rectangular cut into an edge, for a stiffener, measured at its four corners) is
#: square: its four corners' angles, measured on the plate (3-D chords), are within this (deg)
#: of 90. A machined rectangle measured with millimetre noise over half-metre sides is square
#: to ~0.3 deg; four interior points of uneven sampling next to an edge are that square only by
#: rare chance (~1 in 1000 plates measured), while chance squares of a lattice are caught by
#: :data:`NOTCH_LATTICE_DEG`. Notches on strongly distorted plane pictures are missed.
NOTCH_SQUARE_DEG = 0.5
#: ...its two sides are as long as each other and its bottom as wide as its mouth, within this
#: fraction of the mouth...
NOTCH_SIDE_TOL = 0.03
#: ...its depth is this many mouth widths (a notch about one spacing wide and deep; a
#: shallower "notch" is the strip between an edge and the first row of a line-by-line
#: measurement, a deeper one a lattice column)...
NOTCH_DEPTH = (0.3, 2.0)
#: ...its inner corners are each the nearest point off the rim within this angle (rad) of the
#: perpendicular to the mouth at the mouth's corners...
NOTCH_CONE = np.deg2rad(12.0)
#: ...and they are not two sites of a lattice or two points of measuring lines: a lattice row
#: continues beyond both inner corners along the notch's bottom, measuring lines across the
#: edge continue beyond both along its sides; a point within this angle (deg) of such a
#: continuation, on both sides, rejects the notch (an interior point lies by chance within it
#: beyond one corner of a true notch in some 10% of plates, beyond both in ~1%).
NOTCH_LATTICE_DEG = 3.0
#: ...unless the notch is cut more truly than a lattice is measured: square to within
#: :data:`NOTCH_MACHINED_DEG` (its four corners' largest departure from 90 deg), a continuation
#: counts only within :data:`NOTCH_LATTICE_FACTOR` times that, and at least
#: :data:`NOTCH_LATTICE_MIN_DEG`. A notch is machined square and measured to the noise (some
#: 0.04 deg on a side of 600 mm with 0.3 mm of noise); a hand-measured grid's points are laid
#: out to a few centimetres, so a notch cut where a row of such a grid runs is not that row's
#: cell (the rows went on within 0.76-3.3 deg of notches square to 1e-4 deg on the held-out
#: plates that showed it), while a regular grid's rows go on within the noise. The cells of
#: measuring lines that pass for a notch are square to 0.2-0.3 deg only, their lines going on
#: within 2-3 deg: they keep the full limit.
NOTCH_MACHINED_DEG = 0.05
NOTCH_LATTICE_FACTOR = 10.0
NOTCH_LATTICE_MIN_DEG = 0.3
#: A column alone (measuring lines across the edge going on beyond both inner corners) rejects a
#: notch shallower than this many mouth widths, one with points on its sides (the next points
#: of the same lines), or one whose bottom also lines up with a row beyond either inner corner
#: (rim points included: a grid's own cell): the first two points of neighbouring measuring
#: lines make a rectangle 0.3-0.4 mouths deep, while a stiffener notch (0.7-1.2 spacings deep,
#: 1.0-1.6 wide) is at least 0.44 mouths deep, and its inner corners, cut where the stiffener
#: runs, may line up with the columns of a measuring grid but then sit off its rows.
NOTCH_LINE_DEPTH = 0.42
#: The inner corners are tried among the nearest this many points off the rim straight in from
#: each end of the mouth, the deepest pair first: a notch deeper than the spacing has points on
#: its sides.
NOTCH_SIDE_TRIES = 3
#: A point on a notch's side or bottom lies on that straight cut within this fraction of its
#: length, across the cut along the plate (3-D, leaving out the bend of the plate, which lifts
#: a cut's middle off its chord by up to ~3 %; about NOTCH_SQUARE_DEG seen from its corner): a
#: machined cut is straight to the measuring noise, a jittered lattice's column is not.
NOTCH_RUN_STRAIGHT = 0.01
#: A notch measured at its corners is wider than this many point spacings (its mouth, mm, over
#: the points' median nearest-neighbour distance, :func:`plate_recon.geometry.frames.point_spacing`);
#: a narrower one is as well the cell of a sparse grid next to an edge, its far row two interior
#: points (three measuring lines across a plate: no row beyond, no column to tell): it is not
#: opened but is *notch-like* (``notch_pockets(narrow=True)``; the face check ``bare_notches``
#: doubts it). On the independent generator's plates (6 dev and 5 held-out seeds, 3,168 plates)
#: the four such cells taken for notches were 0.99-1.11 spacings wide, the 98 true notches
#: measured only at their corners 1.16 and wider.
NOTCH_MIN_WIDTH = 1.12
#: The plate goes on beyond a notch's bottom, straight in from its mouth, for at least this many
#: notch depths (a stiffener's notch is a small cut into a plate, not most of its width: the
#: first two points of measuring lines across a narrow plate, which end on its far edge, make a
#: notch-like rectangle two thirds of its width deep).
NOTCH_BEYOND = 1.0


def _angle_deg(p: np.ndarray, at: int, x: int, y: int) -> float:
    """Angle (deg) at point ``at`` between the chords to ``x`` and ``y`` of ``p`` ``(N, d)``."""
    u, v = p[x] - p[at], p[y] - p[at]
    cos = float(u @ v) / max(float(np.linalg.norm(u) * np.linalg.norm(v)), 1e-300)
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


def _continues(uv: np.ndarray, start: int, direction: np.ndarray, reach: float, skip: np.ndarray,
               tree, min_step: float, within_deg: float) -> bool:
    """True when a point (not marked in the ``(N,) bool`` mask ``skip``) lies beyond ``start``
    within ``within_deg`` of ``direction``, between ``min_step`` and ``reach`` away."""
    d = direction / max(float(np.linalg.norm(direction)), 1e-300)
    ids = np.asarray(tree.query_ball_point(uv[start], reach), dtype=np.int64)
    ids = ids[~skip[ids]]
    if ids.size == 0:
        return False
    rel = uv[ids] - uv[start]
    along = rel @ d
    off = np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0])
    ok = along > min_step
    return bool(np.any(off[ok] <= np.tan(np.deg2rad(within_deg)) * along[ok]))


def notch_pockets(uv: np.ndarray, outer: np.ndarray, on_rim: np.ndarray, tree,
                  points: np.ndarray, *, spacing: float, narrow: bool = False
                  ) -> list[np.ndarray]:
    """Pockets of notches: rectangular cuts into a straight edge whose mouth is one rim edge,
    wider than :data:`NOTCH_MIN_WIDTH` spacings (``narrow=True``: the notch-like pockets, those
    that are a notch's but for their width).

    A notch about one spacing wide and deep is often measured at its corners and perhaps a
    point or two on its sides; its mouth ``a -> b`` is then an ordinary rim edge on a straight
    stretch of the rim, and nothing in the rim's turning shows it. What does: the two inner
    corners, points off the rim straight in from the mouth's ends (:data:`NOTCH_CONE`, the
    nearest :data:`NOTCH_SIDE_TRIES` tried), make a square rectangle with the mouth
    (:data:`NOTCH_SQUARE_DEG`, :data:`NOTCH_SIDE_TOL`, :data:`NOTCH_DEPTH`) that holds no
    point but those on its sides, and are not explained by the interior's own regularity
    (:data:`NOTCH_LATTICE_DEG`, :data:`NOTCH_LINE_DEPTH`).

    Args: as :func:`corner_behind_cut_pockets`, and ``points`` ``(N, 3)`` mm (the angles and
        lengths are measured on the plate itself, not in its plane picture), ``spacing`` their
        :func:`~plate_recon.geometry.frames.point_spacing` (mm; the caller's, made once).
    """
    turn = loop_turning(uv, outer)
    k = len(outer)
    straight = np.abs(turn) <= EDGE_LINE_TOL
    min_width = NOTCH_MIN_WIDTH * spacing
    pockets = []
    for e in np.flatnonzero(straight & np.roll(straight, -1)):
        a, b = int(outer[e]), int(outer[(e + 1) % k])
        width = float(np.linalg.norm(uv[b] - uv[a]))
        near = np.asarray(tree.query_ball_point(0.5 * (uv[a] + uv[b]), (NOTCH_DEPTH[1] + 1.0) * width),
                          dtype=np.int64)
        near = near[~on_rim[near]]
        if near.size < 2:
            continue
        firsts, seconds = (_straight_in(uv, end, uv[b] - uv[a], width, near) for end in (a, b))
        # each side's own corner first: square at the mouth's end, or no pair with it is
        firsts = [c for c in firsts if abs(_angle_deg(points, a, b, c) - 90.0) <= NOTCH_SQUARE_DEG]
        seconds = [c for c in seconds if abs(_angle_deg(points, b, a, c) - 90.0) <= NOTCH_SQUARE_DEG]
        # deepest first: with points on both sides, the rectangle to the side points is as
        # square as the notch, but only the whole notch holds them all
        tries = sorted((-(i + j), i, j) for i in range(len(firsts)) for j in range(len(seconds)))
        for _, i, j in tries:
            pocket = _notch_pocket(uv, outer, a, b, int(firsts[i]), int(seconds[j]), near, on_rim,
                                   tree, points)
            if pocket is not None:
                if (float(np.linalg.norm(points[b] - points[a])) <= min_width) == narrow:
                    pockets.append(pocket)
                break
    return pockets


def _straight_in(uv: np.ndarray, end: int, mouth: np.ndarray, width: float, near: np.ndarray
                 ) -> np.ndarray:
    """``(t,) int`` up to :data:`NOTCH_SIDE_TRIES` of the points ``near`` within
    :data:`NOTCH_CONE` of the inward perpendicular to the mouth (direction ``mouth`` ``(2,)``,
    length ``width``) at its end ``end``, :data:`NOTCH_DEPTH` mouths deep, nearest first."""
    along = mouth / max(width, 1e-300)
    inward = np.array([-along[1], along[0]])
    rel = uv[near] - uv[end]
    depth, side = rel @ inward, rel @ along
    lo, hi = NOTCH_DEPTH
    ok = (depth >= lo * width) & (depth <= hi * width) & (np.abs(side) <= np.tan(NOTCH_CONE) * depth)
    return near[ok][np.argsort(depth[ok])][:NOTCH_SIDE_TRIES]


def _notch_pocket(uv: np.ndarray, outer: np.ndarray, a: int, b: int, c1: int, c2: int,
                  near: np.ndarray, on_rim: np.ndarray, tree, points: np.ndarray
                  ) -> np.ndarray | None:
    """The pocket ``[a, ..., c1, ..., c2, ..., b]`` of the notch with mouth ``a -> b`` (an edge
    of the rim loop ``outer``) and inner corners ``c1`` (behind ``a``) and ``c2``, or None where
    it is not one (see :func:`notch_pockets`, which has judged the corners at ``a`` and ``b``
    square already)."""
    if c1 == c2:
        return None
    angles = [_angle_deg(points, c1, a, c2), _angle_deg(points, c2, b, c1)]
    if max(abs(x - 90.0) for x in angles) > NOTCH_SQUARE_DEG:
        return None
    squareness = max(abs(x - 90.0) for x in
                     angles + [_angle_deg(points, a, b, c1), _angle_deg(points, b, a, c2)])
    lattice_deg = (NOTCH_LATTICE_DEG if squareness > NOTCH_MACHINED_DEG
                   else max(NOTCH_LATTICE_MIN_DEG, NOTCH_LATTICE_FACTOR * squareness))
    mouth = float(np.linalg.norm(points[b] - points[a]))
    side1 = float(np.linalg.norm(points[c1] - points[a]))
    side2 = float(np.linalg.norm(points[c2] - points[b]))
    bottom = float(np.linalg.norm(points[c2] - points[c1]))
    lo, hi = NOTCH_DEPTH
    depth = 0.5 * (side1 + side2) / mouth
    if (abs(side1 - side2) > NOTCH_SIDE_TOL * mouth or abs(bottom - mouth) > NOTCH_SIDE_TOL * mouth
            or not lo <= depth <= hi or _beyond(uv, outer, a, b, c1, c2) < NOTCH_BEYOND):
        return None
    pocket = _runs(uv, [a, c1, c2, b], near)
    if pocket is None or not _runs_straight(points, pocket, (a, c1, c2, b)):
        return None
    in_pocket = np.zeros(len(uv), dtype=bool)
    in_pocket[pocket] = True
    skip = on_rim | in_pocket
    width = float(np.linalg.norm(uv[b] - uv[a]))
    bottom_dir = uv[c2] - uv[c1]

    def row(rim_too: bool) -> tuple[bool, bool]:
        mask = in_pocket if rim_too else skip
        return (_continues(uv, c1, -bottom_dir, 1.6 * width, mask, tree, 0.2 * width,
                           lattice_deg),
                _continues(uv, c2, bottom_dir, 1.6 * width, mask, tree, 0.2 * width,
                           lattice_deg))

    if all(row(False)):
        return None
    col = (_continues(uv, c1, uv[c1] - uv[a], 2.5 * side1, skip, tree, 0.2 * width, lattice_deg)
           and _continues(uv, c2, uv[c2] - uv[b], 2.5 * side2, skip, tree, 0.2 * width,
                          lattice_deg))
    # A column on both sides: the first points of two measuring lines (shallow), the next ones
    # (points on its sides), or a grid's own cell (a row on either side too, to the rim, where a
    # grid's rows end)
    if col and (depth < NOTCH_LINE_DEPTH or len(pocket) > 4 or any(row(True))):
        return None
    return pocket


def _beyond(uv: np.ndarray, outer: np.ndarray, a: int, b: int, c1: int, c2: int) -> float:
    """How far the plate (inside the rim loop ``outer``) goes on beyond the middle of the bottom
    ``c1 - c2`` of a notch with mouth ``a - b``, straight in from the mouth, in notch depths
    (``uv`` ``(N, 2)``; inf where the ray meets no rim edge)."""
    mouth_mid, bottom_mid = 0.5 * (uv[a] + uv[b]), 0.5 * (uv[c1] + uv[c2])
    ray = bottom_mid - mouth_mid
    depth = float(np.linalg.norm(ray))
    ray /= max(depth, 1e-300)
    q0 = uv[outer]
    edge = np.roll(q0, -1, axis=0) - q0
    rel = q0 - bottom_mid
    cross = ray[0] * edge[:, 1] - ray[1] * edge[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (rel[:, 0] * edge[:, 1] - rel[:, 1] * edge[:, 0]) / cross
        s = (rel[:, 0] * ray[1] - rel[:, 1] * ray[0]) / cross
    hit = (np.abs(cross) > 1e-12) & (t > 0) & (s >= 0) & (s <= 1)
    return float(np.min(t[hit]) / max(depth, 1e-300)) if hit.any() else float("inf")


def _runs_straight(points: np.ndarray, pocket: np.ndarray, corners: tuple[int, ...]) -> bool:
    """True when every point of ``pocket`` (as :func:`_runs` gives it) between two of its
    ``corners`` ``(a, c1, c2, b)`` lies within :data:`NOTCH_RUN_STRAIGHT` of that run's chord
    across it in the plane of the notch (``points`` ``(N, 3)`` mm)."""
    a, c1, _, b = corners
    normal = np.cross(points[b] - points[a], points[c1] - points[a])
    normal /= max(float(np.linalg.norm(normal)), 1e-300)
    at = [int(np.flatnonzero(pocket == c)[0]) for c in corners]
    for start, stop in zip(at[:-1], at[1:]):
        inner = pocket[start + 1:stop]
        if inner.size == 0:
            continue
        p, q = points[pocket[start]], points[pocket[stop]]
        length = float(np.linalg.norm(q - p))
        across = np.cross(normal, (q - p) / max(length, 1e-300))
        off = np.abs((points[inner] - p) @ across)
        if np.max(off) > NOTCH_RUN_STRAIGHT * length:
            return False
    return True
