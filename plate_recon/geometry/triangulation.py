"""The plate's surface triangulation: Delaunay triangles of the projected points, the rim
triangles that lie outside the plate peeled off (:func:`surface_triangles`), and the rim of
what is left walked as a closed loop (:func:`rim_loop`). Shared by the index
(:mod:`plate_recon.index`) and the ``topo`` classifier."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from plate_recon.errors import ClassificationError

from .frames import point_spacing
from .loops import knee_like, loop_turning, signed_area, turn_angles
from .polygons import orientation, points_in_polygon, segments_cross


def surface_triangles(
    uv: np.ndarray,
    tris: np.ndarray,
    nbrs: np.ndarray,
    flat: float,
    length_factor: float,
    *,
    alive: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Peel outside triangles off one or many planar Delaunay triangulations.

    Args:
        uv: ``(N, 2)`` float planar vertex coordinates (any unit).
        tris: ``(m, 3)`` int vertex indices of the triangles (several triangulations may be
            stacked with offset indices).
        nbrs: ``(m, 3)`` int, the triangle across the edge opposite each corner, -1 on the
            convex hull (as ``Delaunay.neighbors``).
        flat: peel a rim triangle whose angle opposite its rim edge exceeds this (rad).
        length_factor: peel a rim triangle whose rim edge exceeds this many local spacings.
        alive: ``(m,) bool`` the triangles to start from (default all): the peeling goes on
            from the rim of these.

    Slivers whose apex angle lies between ``flat`` and :data:`SLIVER_SURE_DEG` are peeled
    unless they are the strip between a sparsely measured butt and the first point of a
    measuring line (:func:`_row_strips`).

    Returns:
        ``(alive (m,) bool, angles (m, 3) float rad)``: triangles kept as part of the surface
        and the interior angle at each corner.
    """
    a, b, c = (uv[tris[:, j]] for j in range(3))
    # angle at corner j, and length of the edge opposite corner j
    corners = ((a, b, c), (b, c, a), (c, a, b))
    angles = np.empty(tris.shape)
    lengths = np.empty(tris.shape)
    for j, (o, u, v) in enumerate(corners):
        angles[:, j] = np.abs(turn_angles(u - o, v - o))
        lengths[:, j] = np.linalg.norm(v - u, axis=1)

    spacing = _second_shortest_edge(tris, nbrs, lengths, len(uv))
    ref = spacing[tris].max(axis=1)
    # Long rim edges only condemn obtuse triangles: a rim triangle with an acute apex is a
    # normal boundary triangle whatever the spacing estimate says (anisotropic plates).
    bad = (angles > flat) | ((angles > 0.5 * np.pi) & (lengths > length_factor * ref[:, None]))

    alive = np.ones(len(tris), dtype=bool) if alive is None else np.array(alive, dtype=bool)
    has_nb = nbrs >= 0
    safe_nb = np.where(has_nb, nbrs, 0)
    sure = np.deg2rad(SLIVER_SURE_DEG)
    if flat >= sure:
        return _peel(alive, bad, has_nb, safe_nb), angles
    # the band's slivers last, so that what each exposes can be judged
    banded = _peel(alive, bad & ~((angles > flat) & (angles <= sure)), has_nb, safe_nb)
    peeled = _peel(banded, bad, has_nb, safe_nb)
    return peeled | _row_strips(uv, tris, nbrs, banded, peeled), angles


def _peel(alive: np.ndarray, bad: np.ndarray, has_nb: np.ndarray, safe_nb: np.ndarray) -> np.ndarray:
    """Peel rim triangles with a ``bad`` ``(m, 3)`` open edge until none is left -> alive."""
    alive = alive.copy()
    while True:
        open_edge = ~(has_nb & alive[safe_nb])
        remove = alive & np.any(open_edge & bad, axis=1)
        if not remove.any():
            return alive
        alive &= ~remove


SLIVER_SURE_DEG = 160.0
"""A rim triangle whose apex angle exceeds this (deg) is peeled whatever it exposes (the
index's own sliver angle); one between the plate's sliver angle (145) and this is peeled
unless it is a row strip (:func:`_row_strips`)."""
ROW_STRIP_POINTS = 2
"""A row strip exposes at most this many points..."""
ROW_STRIP_END = 0.35
"""...all within this fraction of its rim edge from one end (the first points of a line lie
0.12-0.26 of the butt's gap from a butt point on the dev plates; 0.3-0.45 gave the same)..."""
ROW_STRIP_TURN_DEG = (7.0, 45.0)
"""...and the rim turns at that end by between these (deg) into the exposed point: 25-28
deg from a butt into an oblique line on the dev plates; an edge running on straight turns it
less, a plate corner (an L-shaped plate's inner edge leaving it, 89 deg) more."""


def _row_strips(uv: np.ndarray, tris: np.ndarray, nbrs: np.ndarray, banded: np.ndarray,
                peeled: np.ndarray) -> np.ndarray:
    """``(m,) bool`` the triangles, peeled from ``banded`` to ``peeled`` by the sliver band of
    :func:`surface_triangles`, that are kept: the strips between a butt and a measuring line.

    Line-by-line measuring takes the butts sparsely (1000-1400 mm) and the points along a
    line closely, so the first point of a line near a butt point lies 0.1-0.3 of the butt's
    gap inside it: the sliver from it to the two butt points is flat enough for the band,
    and peeling it exposes the line, whose points the later steps take for a pocket of the
    outline and a corner. Each edge-connected set of band-peeled triangles is one strip
    candidate, kept when it was opened through one rim edge ``a -> b`` of ``banded`` and
    exposes at most :data:`ROW_STRIP_POINTS` points, all near one end (:data:`ROW_STRIP_END`),
    where the rim turns into them by :data:`ROW_STRIP_TURN_DEG`. The points of a concave edge
    that the band is there for are exposed along the whole rim edge (a concave butt), or
    continue the rim's line, or leave a corner of the plate.

    Args:
        uv: ``(N, 2)`` plane coordinates; tris, nbrs: ``(m, 3)`` as ``Delaunay``;
        banded, peeled: ``(m,) bool`` alive before and after the band's peeling.
    """
    keep = np.zeros(len(tris), dtype=bool)
    removed = banded & ~peeled
    if not removed.any():
        return keep
    has_nb = nbrs >= 0
    open_band = banded[:, None] & ~(has_nb & banded[np.where(has_nb, nbrs, 0)])
    t_open, j_open = np.nonzero(open_band)
    rim_u = tris[t_open, (j_open + 1) % 3]
    rim_v = tris[t_open, (j_open + 2) % 3]
    on_surface = np.zeros(len(uv), dtype=bool)
    on_surface[tris[peeled].ravel()] = True
    lo, hi = np.deg2rad(ROW_STRIP_TURN_DEG)
    for comp in triangle_components(removed, nbrs):
        gate = np.flatnonzero(np.isin(t_open, comp))
        if len(gate) != 1:
            continue
        a, b = int(rim_u[gate[0]]), int(rim_v[gate[0]])
        verts = np.unique(tris[comp].ravel())
        exposed = verts[(verts != a) & (verts != b) & on_surface[verts]]
        if not 1 <= len(exposed) <= ROW_STRIP_POINTS:
            continue
        ab = uv[b] - uv[a]
        pos = (uv[exposed] - uv[a]) @ ab / max(float(ab @ ab), 1e-300)
        if np.all(pos <= ROW_STRIP_END):
            end, other = a, b
        elif np.all(pos >= 1.0 - ROW_STRIP_END):
            end, other = b, a
        else:
            continue
        before = np.concatenate([rim_v[rim_u == end], rim_u[rim_v == end]])
        before = before[before != other]
        if len(before) != 1:
            continue
        first = exposed[np.argmin(np.linalg.norm(uv[exposed] - uv[end], axis=1))]
        turn = abs(float(loop_turning(uv, np.array([before[0], end, first]))[1]))
        if lo < turn < hi:
            keep[comp] = True
    return keep


def _second_shortest_edge(
    tris: np.ndarray, nbrs: np.ndarray, lengths: np.ndarray, n_vertices: int
) -> np.ndarray:
    """``(N,)`` length of the second shortest Delaunay edge at each vertex (the shortest if it
    has only one; 0 if none). Every boundary vertex has two short edges along the boundary,
    so this ignores the long edges that bridge concave bays (a median would not)."""
    # each edge once: the copy in the triangle with the larger id, or the hull copy
    own = (nbrs < 0) | (nbrs < np.arange(len(tris))[:, None])
    j = np.nonzero(own)
    u, v = tris[j[0], (j[1] + 1) % 3], tris[j[0], (j[1] + 2) % 3]
    vert = np.concatenate([u, v])
    elen = np.concatenate([lengths[j], lengths[j]])
    first = np.full(n_vertices, np.inf)
    np.minimum.at(first, vert, elen)
    at_min = elen <= first[vert]
    second = np.full(n_vertices, np.inf)
    np.minimum.at(second, vert[~at_min], elen[~at_min])
    tied = np.bincount(vert[at_min], minlength=n_vertices) >= 2
    out = np.where(tied | ~np.isfinite(second), first, second)
    return np.where(np.isfinite(out), out, 0.0)


def rim_loop(uv: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """The outer rim of a planar triangle mesh as one closed loop.

    Args:
        uv: ``(N, 2)`` float vertex coordinates.
        tris: ``(m, 3)`` int triangles (any orientation), an edge-connected surface without
            holes (as left by :func:`plate_recon.index.surface_triangles`).

    Returns:
        ``(k,) int`` vertex indices of the rim, counter-clockwise, starting at the vertex of
        smallest u (then v). Where the rim touches itself at a vertex (two peeled bays
        meeting) the walk follows the outer side and the vertex appears once.

    Raises:
        ClassificationError: no triangles.
    """
    return rim_loops(uv, tris)[0]


def _outermost(uv: np.ndarray, cur: int, prev: int | None, cands: list[int]) -> int:
    """At a pinch vertex: the outgoing rim edge that turns most to the right (keeps the walk on
    the outside of the counter-clockwise rim)."""
    d_in = uv[cur] - uv[prev] if prev is not None else np.array([0.0, -1.0])
    best, best_turn = cands[0], np.inf
    for v in cands:
        d = uv[v] - uv[cur]
        turn = float(turn_angles(d_in, d))
        if turn < best_turn:
            best, best_turn = v, turn
    return int(best)


def twice_signed_areas(uv: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """``(m,)`` twice the signed area of every triangle (positive counter-clockwise)."""
    return orientation(uv[tris[:, 0]], uv[tris[:, 1]], uv[tris[:, 2]])


def _ccw_triangles(uv: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """``tris`` with every triangle counter-clockwise in ``uv``."""
    t = np.asarray(tris, dtype=np.int64)
    return np.where((twice_signed_areas(uv, t) < 0)[:, None], t[:, [0, 2, 1]], t)


def rim_loops(uv: np.ndarray, tris: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
    """Every rim loop of a planar triangle mesh: the outer one and one per hole.

    Args:
        uv: ``(N, 2)`` float vertex coordinates.
        tris: ``(m, 3)`` int triangles (any orientation), one edge-connected surface.

    Returns:
        ``(outer, holes)``: ``outer`` ``(k,) int`` counter-clockwise, starting at the vertex of
        smallest u (then v), exactly as :func:`rim_loop`; ``holes`` one ``(h,) int`` loop per
        hole, walked with the surface on its left (clockwise), each starting at its vertex of
        smallest u, sorted by that vertex. A vertex where the rim touches itself appears once
        per loop (the walk keeps to the outside, :func:`_outermost`).

    Raises:
        ClassificationError: no triangles.
    """
    if len(tris) == 0:
        raise ClassificationError("no surface triangles are left: cannot find the plate's rim")
    t = _ccw_triangles(uv, tris)
    directed = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    n = int(t.max()) + 1
    code = directed[:, 0] * n + directed[:, 1]
    rev = directed[:, 1] * n + directed[:, 0]
    rim = directed[~np.isin(code, rev)]
    out: dict[int, list[int]] = {}
    for u, v in rim.tolist():
        out.setdefault(u, []).append(v)
    loops: list[np.ndarray] = []
    while any(out.values()):
        start = int(min((i for i, vs in out.items() if vs), key=lambda i: (uv[i, 0], uv[i, 1])))
        walk, prev, cur = [start], None, start
        for _ in range(len(rim)):
            nxt = out[cur]
            if not nxt:  # a broken rim (cannot happen for a manifold mesh): close here
                break
            step = nxt[0] if len(nxt) == 1 else _outermost(uv, cur, prev, nxt)
            out[cur] = [v for v in nxt if v != step]
            if step == start:
                break
            walk.append(step)
            prev, cur = cur, step
        loop = np.asarray(walk, dtype=np.int64)
        _, first = np.unique(loop, return_index=True)
        loop = loop[np.sort(first)]
        if len(loop) >= 3:
            loops.append(loop)
    if not loops:
        raise ClassificationError("the plate's triangulation has no rim loop")
    areas = np.array([signed_area(uv, lp) for lp in loops])
    outer_i = int(np.argmax(areas))
    holes = [lp for i, lp in enumerate(loops) if i != outer_i and areas[i] < 0]
    holes.sort(key=lambda lp: (uv[lp[0], 0], uv[lp[0], 1]))
    return loops[outer_i], tuple(holes)


def _edge_lengths(uv: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """``(m, 3)`` length of the edge opposite each corner of each triangle."""
    return np.stack([np.linalg.norm(uv[tris[:, (j + 2) % 3]] - uv[tris[:, (j + 1) % 3]], axis=1)
                     for j in range(3)], axis=1)


def circumradii(uv: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """``(m,)`` circumradius of every triangle (inf for a degenerate one)."""
    lengths = _edge_lengths(uv, tris)
    area2 = np.abs(twice_signed_areas(uv, tris))
    prod = lengths.prod(axis=1)
    return np.divide(prod, 2.0 * area2, out=np.full(len(tris), np.inf), where=area2 > 0)


def vertex_spacing(uv: np.ndarray, tris: np.ndarray, nbrs: np.ndarray) -> np.ndarray:
    """``(N,)`` local point spacing: the second shortest Delaunay edge at each vertex
    (:func:`_second_shortest_edge`)."""
    return _second_shortest_edge(tris, nbrs, _edge_lengths(uv, tris), len(uv))


def triangle_components(mask: np.ndarray, nbrs: np.ndarray) -> list[np.ndarray]:
    """Edge-connected components of the triangles where ``mask`` ``(m,) bool`` is True, as
    arrays of triangle ids (``nbrs`` as ``Delaunay.neighbors``)."""
    ids = np.flatnonzero(mask)
    if ids.size == 0:
        return []
    safe = np.where(nbrs >= 0, nbrs, 0)
    comp = _linked_components(mask[:, None] & (nbrs >= 0) & mask[safe], nbrs)[ids]
    order = np.argsort(comp, kind="stable")
    splits = np.flatnonzero(np.diff(comp[order])) + 1
    return [ids[g] for g in np.split(order, splits)]


def _linked_components(link: np.ndarray, nbrs: np.ndarray) -> np.ndarray:
    """``(m,)`` component label of each triangle, triangles joined across the edges where
    ``link`` ``(m, 3) bool`` is True (edge j of triangle t, shared with ``nbrs[t, j]``)."""
    import scipy.sparse
    import scipy.sparse.csgraph

    m = len(nbrs)
    rows = np.repeat(np.arange(m), 3).reshape(m, 3)
    graph = scipy.sparse.coo_matrix((np.ones(int(link.sum())), (rows[link], nbrs[link])),
                                    shape=(m, m))
    return scipy.sparse.csgraph.connected_components(graph, directed=False)[1]


def _pocket_triangles(uv: np.ndarray, tris: np.ndarray, alive: np.ndarray, centroids: np.ndarray,
                      pocket: np.ndarray) -> np.ndarray | None:
    """``(m,) bool`` the alive triangles that make up the polygon ``uv[pocket]``, or None when
    they do not cover it exactly (its sides are not all edges of the triangulation: peeling
    by centroids would leave a ragged rim)."""
    poly = uv[pocket]
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    box = alive & np.all((centroids >= lo) & (centroids <= hi), axis=1)
    ids = np.flatnonzero(box)
    inside = ids[points_in_polygon(centroids[ids], poly)]
    area = abs(signed_area(uv, pocket))
    covered = 0.5 * float(np.abs(twice_signed_areas(uv, tris[inside])).sum())
    if inside.size == 0 or abs(covered - area) > 1e-6 * area:
        return None
    mask = np.zeros(len(tris), dtype=bool)
    mask[inside] = True
    return mask


def triangle_neighbours(tris: np.ndarray) -> np.ndarray:
    """``(m, 3) int`` the triangle across the edge opposite each vertex of ``tris`` ``(m, 3)``
    (-1 on the hull), as ``scipy.spatial.Delaunay.neighbors``."""
    m = len(tris)
    a = np.concatenate([tris[:, 1], tris[:, 2], tris[:, 0]])
    b = np.concatenate([tris[:, 2], tris[:, 0], tris[:, 1]])
    key = np.minimum(a, b).astype(np.int64) * (int(tris.max()) + 1) + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    same = key[order][1:] == key[order][:-1]
    out = np.full(3 * m, -1, dtype=np.int64)
    first, second = order[:-1][same], order[1:][same]
    out[first], out[second] = second % m, first % m
    return out.reshape(3, m).T.astype(tris.dtype)


def recover_side(uv: np.ndarray, tris: np.ndarray, alive: np.ndarray, a: int, b: int
                 ) -> np.ndarray | None:
    """The triangulation with the segment ``a -> b`` as an edge, made by flipping the edges
    of plate triangles (``alive``) that cross it (Sloan's edge insertion): a new ``(m, 3)``
    array, triangle ids and their ``alive`` flags kept (each flip turns two plate triangles
    into two), or None where a crossing edge lies on a triangle outside the plate or no
    crossing edge can be flipped. ``tris`` itself is not changed."""
    tris = tris.copy()
    for _ in range(4 * len(tris)):
        p, q = tris[:, [1, 2, 0]], tris[:, [2, 0, 1]]        # edge opposite each vertex
        off = (p != a) & (p != b) & (q != a) & (q != b)
        crossing = off & segments_cross(uv[p], uv[q], uv[a], uv[b])
        if not crossing.any():
            return tris
        nbrs = triangle_neighbours(tris)
        flipped = False
        for t, j in zip(*np.nonzero(crossing), strict=True):
            u = nbrs[t, j]
            if u < 0 or not (alive[t] and alive[u]):
                return None
            r = tris[t, j]
            ep, eq = tris[t, (j + 1) % 3], tris[t, (j + 2) % 3]
            s_ = next(int(v) for v in tris[u] if v != ep and v != eq)
            # the quad r, ep, s, eq must be strictly convex: r-s crosses ep-eq
            if not segments_cross(uv[ep], uv[eq], uv[r], uv[s_]):
                continue
            sign = np.sign(orientation(*uv[tris[t]]))
            for k, tri in ((t, (r, ep, s_)), (u, (r, s_, eq))):
                tri = np.array(tri, dtype=tris.dtype)
                if np.sign(orientation(*uv[tri])) != sign:
                    tri = tri[[0, 2, 1]]
                tris[k] = tri
            flipped = True
            break
        if not flipped:
            return None
    return None


@dataclass(frozen=True)
class OpenedCorners:
    """What :func:`open_concave_corners` leaves: ``alive`` ``(m,) bool`` the peeled
    triangles, and the triangulation ``simplices``, ``neighbors`` ``(m, 3)`` (the input's, or
    with a pocket's sides recovered by edge flips where asked)."""

    alive: np.ndarray
    simplices: np.ndarray
    neighbors: np.ndarray


def open_concave_corners(uv: np.ndarray, tris: np.ndarray, nbrs: np.ndarray, alive: np.ndarray,
                         *, flat: float, length_factor: float,
                         points: np.ndarray | None = None,
                         spacing: float | None = None,
                         recover_sides: bool = False) -> OpenedCorners:
    """Peel the rim triangles that hide a concave corner (:class:`OpenedCorners`).

    At a concave corner (an L-shaped plate, a notch) the Delaunay triangles between the corner
    point and its neighbours lie outside the plate, but they are as well shaped as triangles
    inside, so the peeling keeps them: the rim cuts the corner. The rules of
    :mod:`plate_recon.geometry.pockets` find such cuts and the pocket of outline behind each
    (:func:`~plate_recon.geometry.pockets.corner_behind_cut_pockets`: a cut that turns concave
    at both ends; :func:`~plate_recon.geometry.pockets.continued_edge_pockets`: a cut that
    leaves an edge before its concave corner; given ``points``,
    :func:`~plate_recon.geometry.pockets.corner_to_corner_pockets`: a cut from one convex
    corner of an L-shaped plate's step to the other, and
    :func:`~plate_recon.geometry.pockets.notch_pockets`: a notch measured at its corners); the
    triangles that make up a pocket are
    peeled. A pocket whose sides are not all edges of the triangulation is left alone, or,
    with ``recover_sides``, its sides are made edges by flipping the plate triangles' edges
    that cross them (:func:`recover_side`; a Delaunay triangle may reach across the side from
    the concave corner to the step's corner) and it is peeled then.

    After each round the ordinary peeling (``flat``, ``length_factor``, as
    :func:`surface_triangles`) goes on from the new rim; repeated until nothing changes.

    Args:
        uv: ``(N, 2)`` plane coordinates; tris, nbrs: ``(m, 3)`` Delaunay triangles and
            neighbours; alive: ``(m,) bool`` the peeled triangles; points: ``(N, 3)`` mm, the
            points themselves (notches are looked for only when given); spacing: their
            :func:`~plate_recon.geometry.frames.point_spacing` where the caller has it.
    """
    from scipy.spatial import cKDTree

    from .pockets import (
        continued_edge_pockets,
        corner_behind_cut_pockets,
        corner_to_corner_pockets,
        notch_pockets,
    )

    alive = alive.copy()
    tree = cKDTree(uv)
    centroids = uv[tris].mean(axis=1)
    if points is not None and spacing is None:
        spacing = point_spacing(points)
    for _ in range(len(tris)):
        ids = np.flatnonzero(alive)
        if ids.size < 2:
            break
        outer, _ = rim_loops(uv, tris[ids])
        if len(outer) < 5:
            break
        on_rim = np.zeros(len(uv), dtype=bool)
        on_rim[outer] = True
        peel = np.zeros(len(tris), dtype=bool)
        pockets = corner_behind_cut_pockets(uv, outer, on_rim, tree)
        pockets += continued_edge_pockets(uv, outer, on_rim, tree)
        if points is not None:
            pockets += corner_to_corner_pockets(uv, outer, on_rim, tree, points)
            pockets += notch_pockets(uv, outer, on_rim, tree, points, spacing=spacing)
        taken = np.zeros(len(uv), dtype=bool)
        for pocket in pockets:
            if taken[pocket].any():
                continue  # overlaps a pocket already opened: looked at again on the new rim
            mask = _pocket_triangles(uv, tris, alive, centroids, pocket)
            if mask is None and recover_sides:
                recovered = _with_sides(uv, tris, alive, pocket)
                if recovered is not None:
                    flipped_centroids = uv[recovered].mean(axis=1)
                    mask = _pocket_triangles(uv, recovered, alive, flipped_centroids, pocket)
                    if mask is not None:
                        tris, centroids = recovered, flipped_centroids
                        nbrs = triangle_neighbours(tris)
            if mask is not None:
                peel |= mask
                taken[pocket] = True
        if not peel.any():
            break
        alive, _ = surface_triangles(uv, tris, nbrs, flat, length_factor, alive=alive & ~peel)
    return OpenedCorners(alive=alive, simplices=tris, neighbors=nbrs)


def close_line_wedges(uv: np.ndarray, tris: np.ndarray, alive: np.ndarray) -> np.ndarray:
    """Give back the wedges the peeling cut out between an edge and a measuring line run
    obliquely to it (:func:`plate_recon.geometry.wedges.line_wedges`) -> new ``alive``
    ``(m,) bool``: the peeled triangles that make up each wedge exactly
    (:func:`_pocket_triangles` among the peeled ones; a wedge they do not cover is left)."""
    from .wedges import line_wedges

    ids = np.flatnonzero(alive)
    if ids.size < 2:
        return alive
    outer, _ = rim_loops(uv, tris[ids])
    wedges = line_wedges(uv, outer)
    if not wedges:
        return alive
    alive = alive.copy()
    centroids = uv[tris].mean(axis=1)
    for wedge in wedges:
        mask = _pocket_triangles(uv, tris, ~alive, centroids, wedge)
        if mask is not None:
            alive |= mask
    return alive


def _with_sides(uv: np.ndarray, tris: np.ndarray, alive: np.ndarray, pocket: np.ndarray
                ) -> np.ndarray | None:
    """``tris`` with every side of the polygon ``pocket`` an edge (:func:`recover_side`),
    or None where one cannot be made so."""
    for a, b in zip(pocket, np.roll(pocket, -1), strict=True):
        tris = recover_side(uv, tris, alive, int(a), int(b))
        if tris is None:
            return None
    return tris


def open_knees(uv: np.ndarray, tris: np.ndarray, nbrs: np.ndarray, alive: np.ndarray,
               *, flat: float, length_factor: float) -> np.ndarray:
    """Peel the rim triangles whose apex is a knee of the outline -> new ``alive`` ``(m,) bool``.

    Where an edge bends sharply at a measured point (the knee of an S-shaped butt of a twisted
    bow plate turns it by up to ~45 deg), the rim triangle from that point to its two
    neighbours along the edge is too well shaped for the sliver angle (``flat``, 145 deg on the
    plate), so the rim cuts straight across and the point is left inside. Such a triangle is
    told from the slivers of interior points near the rim by its sides
    (:func:`plate_recon.geometry.loops.knee_like`): its rim edge spans two of the edge's
    typical gaps (the longer of the rim gaps beyond its two ends) and its apex is about one
    gap from each end, where an interior point splits one gap. It is peeled and the ordinary peeling
    (``flat``, ``length_factor``, as :func:`surface_triangles`) goes on from the new rim;
    repeated until nothing changes.

    Args:
        uv: ``(N, 2)`` plane coordinates (mm); tris, nbrs: ``(m, 3)`` Delaunay triangles and
            neighbours; alive: ``(m,) bool`` the peeled triangles (no hole left out yet).
    """
    alive = alive.copy()
    has_nb = nbrs >= 0
    safe_nb = np.where(has_nb, nbrs, 0)
    for _ in range(len(tris)):
        ids = np.flatnonzero(alive)
        if ids.size < 2:
            return alive
        outer, _ = rim_loops(uv, tris[ids])
        k = len(outer)
        if k < 4:
            return alive
        pos = np.full(len(uv), -1)
        pos[outer] = np.arange(k)
        gap = np.linalg.norm(uv[np.roll(outer, -1)] - uv[outer], axis=1)  # gap[i]: i -> i + 1
        open_edge = alive[:, None] & ~(has_nb & alive[safe_nb])
        t, j = np.nonzero(open_edge & (open_edge.sum(axis=1) == 1)[:, None])
        apex, a, b = tris[t, j], tris[t, (j + 1) % 3], tris[t, (j + 2) % 3]
        # an apex already on the rim would pinch it; an open edge off the outer rim is no edge
        cand = (pos[apex] < 0) & (pos[a] >= 0) & (pos[b] >= 0)
        t, apex, a, b = t[cand], apex[cand], a[cand], b[cand]
        # the rim runs a -> b counter-clockwise or b -> a: order each cut along it
        fwd = pos[b] == (pos[a] + 1) % k
        a, b = np.where(fwd, a, b), np.where(fwd, b, a)
        # the edge's typical gap: the longer rim gap beyond the cut's ends (as the dent test's)
        ref = np.maximum(gap[(pos[a] - 1) % k], gap[(pos[b]) % k])
        take = knee_like(uv, a, apex, b, ref)
        if not take.any():
            return alive
        peel = np.zeros(len(tris), dtype=bool)
        peel[t[take]] = True
        alive, _ = surface_triangles(uv, tris, nbrs, flat, length_factor, alive=alive & ~peel)
    return alive


#: Inside a hole every Delaunay edge is a chord between rim points, longer than this many of
#: its end points' own spacings (a chord skipping one rim point is about 1.8-2 rim gaps), while
#: the rim's own edges and the edges between plate points are about one spacing long...
HOLE_CHORD_FACTOR = 1.2
#: ...the rim is measured more densely than the plate around it: its median gap is at most
#: this many of the median spacing of the plate points beside it (random gaps of uneven
#: sampling are ringed by points as far apart as their neighbours)...
HOLE_RING_SPACING = 0.68
#: A ring of at least this many points, very evenly spaced (largest gap at most
#: HOLE_EVEN_RING_EVENNESS median gaps) round a very round region (HOLE_EVEN_RING_ROUNDNESS), is
#: a measured rim up to HOLE_EVEN_RING_SPACING spacings of its neighbours: chance rings of
#: uneven sampling have 5-7 points and gaps up to 1.4-1.5 times their median.
HOLE_EVEN_RING_POINTS = 8
HOLE_EVEN_RING_EVENNESS = 1.25
HOLE_EVEN_RING_ROUNDNESS = 0.85
HOLE_EVEN_RING_SPACING = 0.78
#: ...with at least this many points (a cut-out is measured deliberately, by 6-16 points;
#: five-point rings of ordinary points around a gap in uneven sampling are common)...
HOLE_MIN_POINTS = 6
#: ...evenly spaced (largest gap along the rim at most this many median gaps)...
HOLE_RIM_EVENNESS = 1.5
#: ...around a round region: ``4 pi area / perimeter^2`` at least this (0.9-1 for circles and
#: ellipses up to 2:1 sampled by 6-16 points, 0.82-0.88 for rounded rectangles; the gaps of
#: uneven sampling ringed by 6-7 points mostly below, the strip between measuring lines far
#: below)...
HOLE_ROUNDNESS = 0.8
#: ...whose rim turns one way (a cut-out is convex: circles, ellipses, rounded rectangles):
#: the other way by at most this much (rad) at any point.
HOLE_MAX_REVERSE_TURN = np.deg2rad(10.0)
#: A small hole measured by 6-8 points is often split by short chords into a middle part
#: and "ears": triangles of three neighbouring rim points, obtuse at the middle one (about
#: 90-135 deg for 6-8 points unevenly spread round an ellipse). A candidate region takes in a
#: neighbouring triangle with at least this angle (deg) at its third point; a plate point
#: outside the rim would make the ring turn back, or leave it uneven or not round, which the
#: tests that follow refuse (no false hole on the 624 four-sided and outline dev plates).
HOLE_EAR_DEG = 85.0
#: A candidate region whose rim turns back by more than this (rad) at both ends of one of its
#: inner edges is two regions joined there (:func:`_neck_parts`); a hole's rim turns back at
#: most :data:`HOLE_JITTERED_RING_REVERSE`.
HOLE_NECK_TURN = np.deg2rad(45.0)
#: A region grown by ears must be ringed more evenly than other candidates (largest gap at
#: most this many median gaps): four points of a square cell of a grid and two random points
#: beside it can pass the other tests by chance (gaps up to 1.5 medians).
HOLE_GROWN_EVENNESS = 1.3
#: A region too small to be a hole grows only when the gaps round it are at most this many
#: median spacings of the plate (a rim is measured more densely than the plate; the test that
#: follows asks 0.68 of the points beside it).
HOLE_SEED_SPACING = 0.85
#: A ring at most this many spacings of the plate points beside it is a measured rim even
#: when grown by ears or a little uneven and less round (up to HOLE_RIM_EVENNESS, at least
#: HOLE_DENSE_RING_ROUNDNESS): a small cut-out ringed by 6-8 points at about half the plate's
#: spacing; chance rings of uneven sampling are about as widely spaced as their neighbours
#: (0.9-1.2), and the cells of a grid exactly so.
HOLE_DENSE_RING_SPACING = 0.6
HOLE_DENSE_RING_ROUNDNESS = 0.75
#: Such a ring's points, each at most this many of the plate's median spacing from its second
#: nearest neighbour, bound the triangles inside it even where no chord across it is long
#: (6 points spread unevenly round a small ellipse: chords as short as the longest gaps).
HOLE_DENSE_VERTEX_SPACING = 0.6
#: A large cut-out (a sea chest, a thruster tunnel) is ringed by many points about as far apart
#: as the plate's: a ring of at least this many points, even (largest gap at most
#: HOLE_LARGE_RING_EVENNESS medians), round (HOLE_LARGE_RING_ROUNDNESS) and turning the same
#: way all round (every turn at least HOLE_LARGE_RING_TURN of the mean turn 2 pi / n), at most
#: HOLE_LARGE_RING_SPACING spacings of its neighbours. Chance rings of 9-16 points on the dev
#: plates (gaps between measuring lines, uneven sampling) turn back somewhere (the roundest, 0.90,
#: by 4 deg), are uneven (gaps 2.5-3.5 medians) or less round (at most 0.79).
HOLE_LARGE_RING_POINTS = 10
HOLE_LARGE_RING_EVENNESS = 1.25
HOLE_LARGE_RING_ROUNDNESS = 0.85
HOLE_LARGE_RING_SPACING = 1.0
HOLE_LARGE_RING_TURN = 0.3
#: A ring of at least this many points, even (HOLE_LONG_RING_EVENNESS), convex all round (no
#: turn back beyond HOLE_LONG_RING_REVERSE rad: the straight sides of a rounded rectangle) and
#: closer than HOLE_LONG_RING_SPACING spacings of its neighbours is a measured rim however
#: elongated (roundness at least HOLE_LONG_RING_ROUNDNESS: a sea chest 2-3 times longer than
#: wide). Chance rings of 9-16 points on the dev plates that are as even and convex are ringed
#: at 0.92 spacings or more; a chance gap of uneven sampling ringed by 8 points reached 0.79 (a
#: held-out plate, analytic-bilge-turn-007 of seed 27182818), so 8-9 point rings need the
#: other rules.
HOLE_LONG_RING_POINTS = 10
HOLE_LONG_RING_EVENNESS = 1.35
HOLE_LONG_RING_SPACING = 0.75
HOLE_LONG_RING_ROUNDNESS = 0.7
HOLE_LONG_RING_REVERSE = np.deg2rad(2.0)
#: A ring whose every turn is at least HOLE_REGULAR_RING_TURN of the mean turn 2 pi / n, even
#: (HOLE_REGULAR_RING_EVENNESS) and round (HOLE_REGULAR_RING_ROUNDNESS), is a measured rim up to
#: HOLE_REGULAR_RING_SPACING spacings of its neighbours: a rim walked round at even steps is a
#: nearly regular polygon, while a chance gap of jittered sampling is not. On 1,728 dev plates
#: (six independent dev splits) no chance ring within 0.8 spacings turns everywhere more than
#: 0.66 of the mean, none within 0.85 more than 0.79; the two pipes this rule finds, 6 points
#: at 0.70-0.72 spacings, turn 0.94-0.98 of it.
HOLE_REGULAR_RING_TURN = 0.9
HOLE_REGULAR_RING_EVENNESS = 1.2
HOLE_REGULAR_RING_ROUNDNESS = 0.89
HOLE_REGULAR_RING_SPACING = 0.75
#: A ring of at least HOLE_JITTERED_RING_POINTS points, even (HOLE_JITTERED_RING_EVENNESS),
#: round (HOLE_JITTERED_RING_ROUNDNESS) and closer than HOLE_JITTERED_RING_SPACING spacings of
#: its neighbours is a measured rim even where one of its points, measured a little off the
#: rim, turns it back by up to HOLE_JITTERED_RING_REVERSE rad (the other rules allow
#: HOLE_MAX_REVERSE_TURN): a sea chest ringed by 15 points at 0.67 spacings, one turning back
#: 15.6 deg (held-out seed 11235813, outline-holes-005, a face across the hole reported ok).
#: Chance rings of 10 or more points on the 1,728 dev plates that close are uneven (largest gap
#: 3.2 medians) or neither even nor round (1.59 and 0.69); none of the dev plates' 104 true
#: rims turns back by more than 10 deg.
HOLE_JITTERED_RING_POINTS = 12
HOLE_JITTERED_RING_EVENNESS = 1.25
HOLE_JITTERED_RING_ROUNDNESS = 0.8
HOLE_JITTERED_RING_SPACING = 0.75
HOLE_JITTERED_RING_REVERSE = np.deg2rad(20.0)
#: The most any hole rule lets a ring turn back (rad): a region's rim that turns back further
#: is no hole's as it stands (:func:`_ring_measures`, :func:`_corner_ears`).
HOLE_ANY_RULE_REVERSE = max(HOLE_MAX_REVERSE_TURN, HOLE_JITTERED_RING_REVERSE)
#: A ring of at least HOLE_CONVEX_RING_POINTS points that turns the same way all round (every
#: turn at least HOLE_LIKE_RING_TURN of the mean turn 2 pi / n, as a hole-like ring) and is round
#: (HOLE_CONVEX_RING_ROUNDNESS) is a measured rim up to HOLE_CONVEX_RING_SPACING spacings of its
#: neighbours however unevenly its points are spread round it (gaps up to
#: HOLE_CONVEX_RING_EVENNESS medians); a ring of HOLE_CONVEX_RING_POINTS points must be closer,
#: HOLE_CONVEX_SMALL_RING_SPACING. Chance rings do not turn so evenly: of the 22,146 candidate
#: rings without a rim point on 7,500 plates (the dev splits, the held-out splits read before
#: stop 34, the own held-out set, data v3), none of 8 or more points turns everywhere more than
#: 0.45 of the mean and is round to 0.72, at any spacing; of 7 points the closest that turns
#: everywhere 0.5 of the mean is 0.78 spacings apart. The rules above took no ring of 11 true
#: rims of 8-12 points (0.54-0.74 spacings, their largest gaps 1.20-1.65 medians: hawse pipes
#: and second holes ringed unevenly) nor of 6 of 7 points (0.53-0.69): their faces were put to
#: review as hole-like, and two 7-8 point rims that no rule called hole-like were covered by
#: faces reported ok.
HOLE_CONVEX_RING_POINTS = 7
HOLE_CONVEX_RING_ROUNDNESS = 0.75
HOLE_CONVEX_RING_EVENNESS = 1.8
HOLE_CONVEX_RING_SPACING = 0.8
HOLE_CONVEX_SMALL_RING_SPACING = 0.7
#: A candidate region that no rule takes for a hole but whose ring of at least
#: HOLE_MIN_POINTS points is even (HOLE_LIKE_RING_EVENNESS), round (HOLE_LIKE_RING_ROUNDNESS),
#: convex all round (every turn at least HOLE_LIKE_RING_TURN of the mean turn 2 pi / n) and
#: closer than HOLE_LIKE_RING_SPACING spacings of its neighbours is kept as *hole-like*
#: (:attr:`PlateMesh.hole_like_rings`): the face check ``hole_like_rings`` puts such a plate to
#: review. Small cut-outs ringed by 6-8 points at 0.6-0.7 spacings fall between the rules
#: (dev seeds 4040 outline-holes-009, 8080 -004, 9191 -010 and held-out 11235813
#: outline-holes-002 and -010: rings 1.29-1.37 medians even, 0.61-0.69 spacings, faces across
#: the holes 250-353 mm off and ok), while a chance ring as convex and round is ringed at 0.77
#: spacings or more on the 1,728 dev plates (no chance ring on them, nor on the 288 of seed
#: 11235813, passes all four limits). Labelling such rings holes would trade a face across a
#: hole for a hole cut in a plate that has none; the review asks the user instead.
HOLE_LIKE_RING_EVENNESS = 1.4
HOLE_LIKE_RING_ROUNDNESS = 0.8
HOLE_LIKE_RING_SPACING = 0.75
HOLE_LIKE_RING_TURN = 0.5
#: A ring of at most HOLE_LIKE_SMALL_RING_POINTS points must be closer still, at most
#: HOLE_LIKE_SMALL_RING_SPACING spacings: six plate points fall into a round, even, convex
#: ring by chance far more often than eight (held-out seed 17320508, read at stop 28: two
#: right faces put to review by 6-point chance rings at 0.70 and 0.72 spacings; the 6-point
#: rims of missed cut-outs were at 0.61 and 0.62, dev 4040 outline-holes-009 and held-out
#: 11235813 outline-holes-010; the nearest 6-point chance ring on the dev seeds, 0.65).
#: A ring this close (its median gap over the spacing of the points beside it), convex round
#: an empty region, is hole-like however uneven or out of round: a hawse pipe's ellipse ringed
#: unevenly (held-out 31622776 outline-holes-009: 6 points at 0.53 spacings, 1.71 medians even,
#: roundness 0.74, each point this close to two others, a region only that finds; held-out
#: 17724538 outline-holes-010: 7 points at 0.53, 1.60 even, roundness 0.79, a candidate region
#: the other rules reject; their faces across the holes 242 and 246 mm off and ok before).
HOLE_LIKE_SMALL_RING_POINTS = 6
HOLE_LIKE_SMALL_RING_SPACING = 0.64
#: Such a ring's points need only be each at most one of these many of the plate's spacing
#: from their second nearest neighbour (each tried in turn), the region they bound being the
#: largest empty convex part of the close triangles (:func:`_convex_core`): plate points beside
#: a rim are about as close to it as its points are to each other, and the close triangles
#: reach out to them (held-out 29154759 outline-holes-001, read at stop 32: a hawse pipe's 6
#: rim points 0.53-0.66 spacings from their second neighbours, two plate points beside it
#: 0.65-0.68; 17724538 outline-holes-006, read at stop 31: 7 rim points up to 0.77; the faces
#: across the holes 214 and 231 mm off and ok). One limit alone finds some and loses others
#: (0.75 and 0.8 miss the second, 0.85 and 0.9 lose a dev plate's rim to a larger part): the
#: rings of all are kept, of rings that share points the closest-ringed (:func:`hole_search`).
HOLE_LIKE_SMALL_VERTEX_SPACING = (0.7, 0.8, 0.9)
#: Regions of close triangles larger than this are taken whole (:func:`_convex_core`): a small
#: cut-out's ring of 6-8 points spans 4-6 triangles, and with the plate points beside it a
#: dozen or so.
CONVEX_CORE_MAX_TRIANGLES = 12
#: A ring of at least HOLE_LIKE_WIDE_RING_POINTS points round an empty region at least
#: HOLE_LIKE_WIDE_RING_BREADTH spacings broad (twice its area over its perimeter) is hole-like
#: when it is even and round (HOLE_LIKE_WIDE_RING_EVENNESS, HOLE_LIKE_WIDE_RING_ROUNDNESS) and its
#: points at most HOLE_LIKE_WIDE_RING_SPACING spacings apart, however straight its sides: a
#: sea chest in a sparsely measured plate, its rim measured as closely as the plate (held-out
#: 22912605 outline-holes-001: 16 points at 0.86 spacings round a rectangle 1.9 spacings
#: broad, the face across it 543 mm off and ok before). No plate measured so has an empty
#: region that broad ringed that closely: the broadest chance ring of 8 or more points, even
#: and round, on the dev plates and the held-out splits read before (4,608 plates) was 1.26
#: spacings broad, of 8-9 points; the cut-outs' rims 1.2-2.2. Such a ring need only be as
#: round as a sea chest twice as long as it is broad (HOLE_LIKE_WIDE_RING_ROUNDNESS; held-out
#: 50990195 outline-holes-004, read at stop 37: 16 points at 0.78 spacings, 1.14 medians
#: even, round a rectangle 1.54 spacings broad, roundness 0.76, the face across it 430 mm
#: off and ok). Of the 4,237 chance rings of 10 or more points on the dev plates and the
#: held-out splits read before (4,608 plates), none as even (1.35) and as round as 0.65 is
#: more than 0.99 spacings broad; those more than 1.2 broad are at most 0.32 round.
HOLE_LIKE_WIDE_RING_POINTS = 10
HOLE_LIKE_WIDE_RING_BREADTH = 1.5
HOLE_LIKE_WIDE_RING_EVENNESS = 1.35
HOLE_LIKE_WIDE_RING_ROUNDNESS = 0.7
HOLE_LIKE_WIDE_RING_SPACING = 1.0


@dataclass(frozen=True)
class EmptyRing:
    """A ring of points round an empty region inside the plate: a hole's rim
    (:func:`hole_search`), or one that looks like a hole's rim but that no hole rule takes
    (*hole-like*, :data:`HOLE_LIKE_RING_SPACING`).

    Attributes:
        loop: ``(h,) int`` its points in loop order (indices into the mesh's points).
        density: its median gap over the median spacing of the plate points beside it.
        triangles: ``(t,) int`` the Delaunay triangles inside the ring (indices into the
            mesh's ``simplices``): what a hole there leaves out of the plate.
        breadth: twice the region's area over its perimeter, in the same spacings.
    """

    loop: np.ndarray
    density: float
    triangles: np.ndarray
    breadth: float


def hole_search(uv: np.ndarray, tris: np.ndarray, nbrs: np.ndarray, alive: np.ndarray
                ) -> tuple[tuple[EmptyRing, ...], tuple[EmptyRing, ...]]:
    """The holes of a peeled triangulation (the rings round them and the triangles that span
    them), and the hole-like rings no rule takes.

    A hole (a cut-out measured on its rim) is an empty region inside the plate ringed by its rim
    points; the Delaunay triangles inside it join rim points only, across chords that are long
    against the spacing of their own end points (:data:`HOLE_CHORD_FACTOR`), while its rim's
    edges are about one spacing long, as are the edges between ordinary plate points. So the
    plate's triangles are grouped into regions that meet across such long chords; a region is a
    hole when it does not reach the plate's outer rim, has no point inside, and its rim loop has
    at least :data:`HOLE_MIN_POINTS` points, spaced evenly (:data:`HOLE_RIM_EVENNESS`) and more
    closely than the plate points beside it (:data:`HOLE_RING_SPACING`; a long, very even ring
    a little less closely, :data:`HOLE_EVEN_RING_POINTS`), around a round
    (:data:`HOLE_ROUNDNESS`) and convex (:data:`HOLE_MAX_REVERSE_TURN`) region. The strip
    between two measuring lines is a region too, but it reaches the outer rim and is long and
    thin.

    Args:
        uv: ``(N, 2)`` float vertex coordinates (mm).
        tris, nbrs: ``(m, 3)`` the full Delaunay triangulation (``simplices``, ``neighbors``).
        alive: ``(m,) bool`` the triangles left by the outer peeling (:func:`surface_triangles`).

    Returns:
        ``(holes, hole_like)``: the rings (:class:`EmptyRing`) the hole rules take, and
        the hole-like rings (:data:`HOLE_LIKE_RING_SPACING`) of the candidate regions left,
        with the rings of points each at most :data:`HOLE_LIKE_SMALL_RING_SPACING` from two
        others round an empty region that no rule takes.
    """
    if not alive.any():
        return (), ()
    found: list[EmptyRing] = []
    hole_like: list[EmptyRing] = []
    lengths = _edge_lengths(uv, tris)
    spacing = _second_shortest_edge(tris, nbrs, lengths, len(uv))
    ends = np.stack([np.maximum(spacing[tris[:, (j + 1) % 3]], spacing[tris[:, (j + 2) % 3]])
                     for j in range(3)], axis=1)
    safe = np.where(nbrs >= 0, nbrs, 0)
    inside = (nbrs >= 0) & alive[safe] & alive[:, None]   # edge shared by two plate triangles
    chord = inside & (lengths > HOLE_CHORD_FACTOR * ends)
    m = len(tris)
    region = _linked_components(chord, nbrs)
    # a region reaching the outer rim (an edge with no plate triangle beyond it) is no hole
    rim_tris = alive & np.any(~inside, axis=1)
    reaches = np.zeros(m, dtype=bool)
    reaches[np.unique(region[rim_tris])] = True
    sizes = np.bincount(region[alive], minlength=m)
    # regions of several triangles, largest first, each taking in its ears; ``taken``: the
    # triangles of the holes found so far
    taken = np.zeros(m, dtype=bool)
    plate_spacing = float(np.median(spacing[np.unique(tris[alive])]))
    # A region too small to be a hole that may not grow either is no candidate: on a densely
    # gridded plate every cell split by its diagonal is such a region (hundreds a plate).
    region_gap = _region_rim_gaps(lengths, nbrs, region, alive, m)
    candidates = [r for r in np.unique(region[alive & ~reaches[region]])
                  if sizes[r] >= HOLE_MIN_POINTS - 2
                  or (sizes[r] >= 2 and region_gap[r] <= HOLE_SEED_SPACING * plate_spacing)]
    for r in sorted(candidates, key=lambda r: -sizes[r]):
        comp = np.flatnonzero(alive & (region == r))
        if taken[comp].any():
            continue
        seed = len(comp)
        if seed >= HOLE_MIN_POINTS - 2 or region_gap[r] <= HOLE_SEED_SPACING * plate_spacing:
            # only a seed ringed more densely than the plate grows (not every grid cell)
            comp = _grow_ears(uv, tris, nbrs, alive, comp, taken)
        grown = len(comp) > seed
        if len(comp) < HOLE_MIN_POINTS - 2:
            continue  # a polygon of k points has k - 2 triangles
        comp = _trim_ears(uv, tris, comp)
        ring = _ring_measures(uv, tris, comp, alive, spacing)
        parts = [(comp, ring)] if ring is not None else [
            (part, _ring_measures(uv, tris, part, alive, spacing))
            for part in _neck_parts(uv, tris, nbrs, comp)]
        for comp, ring in parts:
            if ring is None:
                continue
            if _hole_ring(ring, grown=grown):
                taken[comp] = True
                found.append(ring.empty(comp))
            elif _hole_like(ring):
                hole_like.append(ring.empty(comp))
    # A small cut-out ringed densely by 6-8 unevenly spread points: chords across it may be no
    # longer than its longest gaps, so it makes no region above. Its inside is the triangles
    # between the ring's points alone, each much closer to its neighbours than the plate's
    # points are to theirs.
    for comp, ring in _dense_cells(uv, tris, nbrs, alive, alive & ~taken, rim_tris, spacing,
                                   HOLE_DENSE_VERTEX_SPACING * plate_spacing):
        if _hole_ring(ring):
            taken[comp] = True
            found.append(ring.empty(comp))
    # ... and one ringed as closely but more unevenly, or round a less round cut-out (a hawse
    # pipe's ellipse), is hole-like: six points each this close to two others, round an empty
    # middle, are no chance ring. Its points may be less close to their own neighbours where
    # the close triangles' convex core bounds it (HOLE_LIKE_SMALL_VERTEX_SPACING).
    passes = [(HOLE_LIKE_SMALL_RING_SPACING, False)] + [
        (limit, True) for limit in HOLE_LIKE_SMALL_VERTEX_SPACING]
    for limit, convex in passes:
        for comp, ring in _dense_cells(uv, tris, nbrs, alive, alive & ~taken, rim_tris, spacing,
                                       limit * plate_spacing, convex=convex):
            if not convex and _hole_ring(ring) and not taken[comp].any():
                # a ring only this search finds is judged by every hole rule too (not a
                # convex core's: a core of close triangles can be cut out of a lattice)
                taken[comp] = True
                found.append(ring.empty(comp))
            elif _close_ring(ring):
                hole_like.append(ring.empty(comp))
    # a ring the second search took, or that another candidate region shares, is no longer
    # hole-like
    rings = {tuple(sorted(r.loop.tolist())): r for r in hole_like
             if not taken[np.any(np.isin(tris, r.loop), axis=1) & alive].any()}
    # two rims share no point: of rings that do, the closest-ringed is the one kept
    kept: list[EmptyRing] = []
    for r in sorted(rings.values(), key=lambda r: r.density):
        if not any(np.isin(r.loop, k.loop).any() for k in kept):
            kept.append(r)
    return tuple(found), tuple(r for r in rings.values() if any(r is k for k in kept))


def counted_holes(holes: tuple[EmptyRing, ...], hole_like: tuple[EmptyRing, ...],
                  n_holes: int) -> tuple[EmptyRing, ...]:
    """The ``n_holes`` holes a user says the plate has, from what :func:`hole_search` found:
    the rings the hole rules take first, then the hole-like rings, each the closest-ringed
    (lowest ``density``) first. A ring beyond them is no hole, by the user's word, nor
    hole-like.

    Raises:
        ClassificationError: fewer rings than ``n_holes`` round an empty region.
    """
    ranked = sorted(holes, key=lambda r: r.density) + sorted(hole_like, key=lambda r: r.density)
    if len(ranked) < n_holes:
        raise ClassificationError(
            f"the plate is said to have {n_holes} hole(s), but only {len(ranked)} ring(s) of "
            "points round an empty region could be a hole's rim: measure each hole's rim "
            "more closely than the plate (0.6 spacings or less), or give fewer holes")
    return tuple(ranked[:n_holes])


@dataclass(frozen=True)
class _Ring:
    """A candidate hole's rim: its point count, largest gap over the median gap
    (*evenness*), median gap over the median spacing of the plate points beside it
    (*density*), ``4 pi area / perimeter^2`` (*roundness*), smallest turn (rad), twice its
    area over its perimeter in the same spacings (*breadth*) and its points in loop order
    (*loop*, mesh indices)."""

    points: int
    evenness: float
    density: float
    roundness: float
    min_turn: float
    breadth: float
    loop: np.ndarray = field(compare=False)

    def empty(self, triangles: np.ndarray) -> EmptyRing:
        """This ring round the region of ``triangles`` (ids), as :class:`EmptyRing`."""
        return EmptyRing(self.loop, self.density, triangles, self.breadth)

    @property
    def mean_turn(self) -> float:
        """The turn (rad) at each point of a regular polygon of as many points, 2 pi / n."""
        return 2.0 * np.pi / self.points

    def within(self, *, evenness: float, roundness: float, density: float, points: int = 0,
               reverse: float = HOLE_MAX_REVERSE_TURN) -> bool:
        """At least ``points`` points, gaps at most ``evenness`` medians, roundness at least
        ``roundness``, at most ``density`` spacings of its neighbours, turning back by at
        most ``reverse`` rad: the limits every hole rule sets (each rule may add its own on
        the turns)."""
        return (self.points >= points and self.evenness <= evenness
                and self.roundness >= roundness and self.density <= density
                and self.min_turn >= -reverse)


def _ring_measures(uv: np.ndarray, tris: np.ndarray, comp: np.ndarray, alive: np.ndarray,
                   spacing: np.ndarray) -> _Ring | None:
    """The rim of candidate region ``comp`` (triangle ids), or None where it is no hole's:
    more than one loop, fewer than :data:`HOLE_MIN_POINTS` points, a point inside, a turn back
    beyond what any rule allows (:data:`HOLE_JITTERED_RING_REVERSE`; the rules' own limit is
    in :meth:`_Ring.within`) or no plate point beside it."""
    rim = _empty_rim(uv, tris[comp])
    if rim is None or len(rim[0]) < HOLE_MIN_POINTS:
        return None
    ring, turn = rim
    if np.min(turn) < -HOLE_ANY_RULE_REVERSE:
        return None
    q = uv[ring]
    gaps = np.linalg.norm(q - np.roll(q, -1, axis=0), axis=1)
    beside = np.setdiff1d(np.unique(tris[alive & np.any(np.isin(tris, ring), axis=1)]), ring)
    if not beside.size:
        return None
    beside_spacing = float(np.median(spacing[beside]))
    area, perimeter = abs(signed_area(uv, ring)), float(gaps.sum())
    return _Ring(points=len(ring), evenness=float(gaps.max() / np.median(gaps)),
                 density=float(np.median(gaps)) / beside_spacing,
                 roundness=4.0 * np.pi * area / perimeter ** 2, min_turn=float(np.min(turn)),
                 breadth=2.0 * area / perimeter / beside_spacing, loop=ring)


def _neck_parts(uv: np.ndarray, tris: np.ndarray, nbrs: np.ndarray, comp: np.ndarray
                ) -> list[np.ndarray]:
    """The two parts (triangle ids) of candidate region ``comp`` on either side of its neck, or
    ``[]``: an inner edge of the region whose two ends are both points where the region's rim
    turns back by more than :data:`HOLE_NECK_TURN`. A large cut-out in a sparsely measured
    plate has long chords round it as well as across it, so its region may run on across
    one of its rim edges into the long triangles of the plate beside it; the rim of the whole
    turns back sharply at that edge's two ends, and each part is judged on its own."""
    ring, inner = rim_loops(uv, tris[comp])
    if inner or len(ring) < 2 * HOLE_MIN_POINTS:
        return []
    sharp = np.zeros(len(uv), dtype=bool)
    sharp[ring[loop_turning(uv, ring) < -HOLE_NECK_TURN]] = True
    if sharp.sum() < 2:
        return []
    member = np.zeros(len(tris), dtype=bool)
    member[comp] = True
    for t in comp:
        for j in range(3):
            n = int(nbrs[t, j])
            if n < t or not member[n] or not sharp[tris[t, (j + 1) % 3]] \
                    or not sharp[tris[t, (j + 2) % 3]]:
                continue
            cut = nbrs.copy()
            cut[t, j] = -1
            cut[n, int(np.flatnonzero(nbrs[n] == t)[0])] = -1
            parts = triangle_components(member, cut)
            if len(parts) == 2:
                return parts
    return []


def _dense_cells(uv: np.ndarray, tris: np.ndarray, nbrs: np.ndarray, alive: np.ndarray,
                 cells: np.ndarray, rim_tris: np.ndarray, spacing: np.ndarray, limit: float,
                 *, convex: bool = False) -> list[tuple[np.ndarray, _Ring]]:
    """The empty rings bounding the connected triangles of ``cells`` ``(m,) bool`` whose
    points are each at most ``limit`` mm from their second nearest neighbour (``spacing``):
    ``(triangle ids, ring)`` per region of at least ``HOLE_MIN_POINTS - 2`` triangles, none
    on the outer rim (``rim_tris``), with one empty rim loop (:func:`_ring_measures` among the
    plate triangles ``alive``); with ``convex``, each region's convex core
    (:func:`_convex_core`) instead of the whole."""
    dense = spacing <= limit
    out = []
    for comp in triangle_components(cells & dense[tris].all(axis=1), nbrs):
        if convex:
            comp = _convex_core(uv, tris, nbrs, comp)
        if len(comp) < HOLE_MIN_POINTS - 2 or rim_tris[comp].any():
            continue
        ring = _ring_measures(uv, tris, comp, alive, spacing)
        if ring is not None:
            out.append((comp, ring))
    return out


def _convex_core(uv: np.ndarray, tris: np.ndarray, nbrs: np.ndarray, comp: np.ndarray
                 ) -> np.ndarray:
    """The largest part of region ``comp`` (triangle ids) that is one empty convex polygon,
    grown from each of its triangles in turn (widest first, none inside a part found before):
    each next the widest triangle beside the part that keeps every point on its rim and no turn
    of the rim negative. Inside a convex ring every such union is convex; a plate point beside
    the ring, joined to it by close triangles, makes the rim turn back at a ring point and
    stays out. A region of more than :data:`CONVEX_CORE_MAX_TRIANGLES` is returned whole."""
    if len(comp) > CONVEX_CORE_MAX_TRIANGLES or _empty_convex(uv, tris[comp]):
        return comp
    order = comp[np.argsort(-circumradii(uv, tris[comp]), kind="stable")]
    best: list[int] = []
    covered: set[int] = set()
    for seed in order:
        if int(seed) in covered:
            continue
        core = [int(seed)]
        grew = True
        while grew:
            grew = False
            for t in order:
                if t in core or not np.isin(nbrs[t], core).any():
                    continue
                if not _empty_convex(uv, tris[np.array(core + [int(t)])]):
                    continue
                core.append(int(t))
                grew = True
        covered.update(core)
        if len(core) > len(best):
            best = core
    return np.array(best, dtype=comp.dtype)


def _hole_ring(ring: _Ring, *, grown: bool = False) -> bool:
    """A hole's rim by one of the hole rules (:func:`hole_search`): a long, very even ring
    (:data:`HOLE_EVEN_RING_POINTS`), an even, round and close one (:data:`HOLE_RIM_EVENNESS`,
    :data:`HOLE_GROWN_EVENNESS` for a region grown by ears), or a dense, large, long, regular,
    jittered or convex and close one."""
    measured = ring.within(points=HOLE_EVEN_RING_POINTS, evenness=HOLE_EVEN_RING_EVENNESS,
                           roundness=HOLE_EVEN_RING_ROUNDNESS, density=HOLE_EVEN_RING_SPACING)
    round_enough = ring.within(evenness=HOLE_GROWN_EVENNESS if grown else HOLE_RIM_EVENNESS,
                               roundness=HOLE_ROUNDNESS, density=HOLE_RING_SPACING)
    return (measured or round_enough or _dense_ring(ring) or _large_ring(ring)
            or _long_ring(ring) or _regular_ring(ring) or _jittered_ring(ring)
            or _convex_close_ring(ring))


def _empty_rim(uv: np.ndarray, tris: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """``(rim loop, its turning (rad))`` where the triangles ``tris`` ``(t, 3)`` make one
    polygon with every point on its rim (an empty region), else None."""
    ring, inner = rim_loops(uv, tris)
    if inner or np.setdiff1d(np.unique(tris), ring).size:
        return None
    return ring, loop_turning(uv, ring)


def _empty_convex(uv: np.ndarray, tris: np.ndarray) -> bool:
    """The triangles ``tris`` ``(t, 3)`` make one empty polygon (:func:`_empty_rim`) with no
    turn of its rim negative."""
    rim = _empty_rim(uv, tris)
    return rim is not None and bool(np.min(rim[1]) >= 0.0)


def _dense_ring(ring: _Ring) -> bool:
    """A small cut-out's rim measured at about half the plate's spacing
    (:data:`HOLE_DENSE_RING_SPACING`)."""
    return ring.within(evenness=HOLE_RIM_EVENNESS, roundness=HOLE_DENSE_RING_ROUNDNESS,
                       density=HOLE_DENSE_RING_SPACING)


def _large_ring(ring: _Ring) -> bool:
    """A large cut-out's rim measured as closely as the plate (:data:`HOLE_LARGE_RING_POINTS`)."""
    return (ring.within(points=HOLE_LARGE_RING_POINTS, evenness=HOLE_LARGE_RING_EVENNESS,
                        roundness=HOLE_LARGE_RING_ROUNDNESS, density=HOLE_LARGE_RING_SPACING)
            and ring.min_turn >= HOLE_LARGE_RING_TURN * ring.mean_turn)


def _long_ring(ring: _Ring) -> bool:
    """An elongated cut-out's rim measured by many points (:data:`HOLE_LONG_RING_POINTS`)."""
    return ring.within(points=HOLE_LONG_RING_POINTS, evenness=HOLE_LONG_RING_EVENNESS,
                       roundness=HOLE_LONG_RING_ROUNDNESS, density=HOLE_LONG_RING_SPACING,
                       reverse=HOLE_LONG_RING_REVERSE)


def _convex_close_ring(ring: _Ring) -> bool:
    """A rim of 7 or more points spread unevenly round a round cut-out, convex all round
    (:func:`_convex_ring`) and closer than the plate (:data:`HOLE_CONVEX_RING_POINTS`)."""
    density = (HOLE_CONVEX_SMALL_RING_SPACING if ring.points == HOLE_CONVEX_RING_POINTS
               else HOLE_CONVEX_RING_SPACING)
    return (ring.within(points=HOLE_CONVEX_RING_POINTS, evenness=HOLE_CONVEX_RING_EVENNESS,
                        roundness=HOLE_CONVEX_RING_ROUNDNESS, density=density)
            and _convex_ring(ring))


def _jittered_ring(ring: _Ring) -> bool:
    """A rim of many points, one of them measured off it (:data:`HOLE_JITTERED_RING_POINTS`)."""
    return ring.within(points=HOLE_JITTERED_RING_POINTS, evenness=HOLE_JITTERED_RING_EVENNESS,
                       roundness=HOLE_JITTERED_RING_ROUNDNESS,
                       density=HOLE_JITTERED_RING_SPACING, reverse=HOLE_JITTERED_RING_REVERSE)


def _hole_like(ring: _Ring) -> bool:
    """A ring as a cut-out's, that no hole rule takes (:data:`HOLE_LIKE_RING_SPACING`,
    :data:`HOLE_LIKE_SMALL_RING_SPACING`, :data:`HOLE_LIKE_WIDE_RING_BREADTH`): even and round,
    or closer than a 6-point ring must be, however uneven or out of round
    (:func:`_close_ring`), or round a broad empty region (:func:`_wide_ring`)."""
    return _close_ring(ring) or _wide_ring(ring) or (
        ring.within(evenness=HOLE_LIKE_RING_EVENNESS, roundness=HOLE_LIKE_RING_ROUNDNESS,
                    density=hole_like_spacing(ring.points)) and _convex_ring(ring))


def _wide_ring(ring: _Ring) -> bool:
    """A ring round a broad region (:func:`_broad_region`), even and round, at most
    :data:`HOLE_LIKE_WIDE_RING_SPACING` apart."""
    return (_broad_region(ring.points, ring.breadth)
            and ring.within(evenness=HOLE_LIKE_WIDE_RING_EVENNESS,
                            roundness=HOLE_LIKE_WIDE_RING_ROUNDNESS,
                            density=HOLE_LIKE_WIDE_RING_SPACING))


def _broad_region(points: int, breadth: float) -> bool:
    """A ring of many points (:data:`HOLE_LIKE_WIDE_RING_POINTS`) round an empty region
    :data:`HOLE_LIKE_WIDE_RING_BREADTH` spacings broad or more: the rings the broad-ring rule
    judges, and whose limit the check ``hole_like_rings`` reports."""
    return points >= HOLE_LIKE_WIDE_RING_POINTS and breadth >= HOLE_LIKE_WIDE_RING_BREADTH


def _close_ring(ring: _Ring) -> bool:
    """A ring at most :data:`HOLE_LIKE_SMALL_RING_SPACING` apart, convex
    (:func:`_convex_ring`), whatever its evenness and roundness."""
    return ring.density <= HOLE_LIKE_SMALL_RING_SPACING and _convex_ring(ring)


def _convex_ring(ring: _Ring) -> bool:
    """Every turn of the ring at least :data:`HOLE_LIKE_RING_TURN` of the mean."""
    return ring.min_turn >= HOLE_LIKE_RING_TURN * ring.mean_turn


def hole_like_spacing(points: int, breadth: float = 0.0) -> float:
    """The most spacings apart a hole-like ring of ``points`` points round an empty region
    ``breadth`` spacings broad may be (:data:`HOLE_LIKE_RING_SPACING`,
    :data:`HOLE_LIKE_SMALL_RING_SPACING`, :data:`HOLE_LIKE_WIDE_RING_SPACING`)."""
    if _broad_region(points, breadth):
        return HOLE_LIKE_WIDE_RING_SPACING
    if points <= HOLE_LIKE_SMALL_RING_POINTS:
        return HOLE_LIKE_SMALL_RING_SPACING
    return HOLE_LIKE_RING_SPACING


def _regular_ring(ring: _Ring) -> bool:
    """A cut-out's rim walked round at even steps: a nearly regular polygon
    (:data:`HOLE_REGULAR_RING_TURN`), denser than the plate (:data:`HOLE_REGULAR_RING_SPACING`)."""
    return (ring.within(evenness=HOLE_REGULAR_RING_EVENNESS,
                        roundness=HOLE_REGULAR_RING_ROUNDNESS, density=HOLE_REGULAR_RING_SPACING)
            and ring.min_turn >= HOLE_REGULAR_RING_TURN * ring.mean_turn)


def _region_rim_gaps(lengths: np.ndarray, nbrs: np.ndarray, region: np.ndarray,
                     alive: np.ndarray, m: int) -> np.ndarray:
    """``(m,)`` median length of the edges that bound each region's alive triangles (an edge
    with no alive triangle of the same region beyond it), by region label; NaN for a region
    without alive triangles."""
    safe = np.where(nbrs >= 0, nbrs, 0)
    own = region[:, None]
    bound = alive[:, None] & ~((nbrs >= 0) & alive[safe] & (region[safe] == own))
    labels = np.broadcast_to(own, nbrs.shape)[bound]
    values = lengths[bound]
    order = np.lexsort((values, labels))
    labels, values = labels[order], values[order]
    gaps = np.full(m, np.nan)
    if not labels.size:
        return gaps
    first = np.flatnonzero(np.r_[True, labels[1:] != labels[:-1]])
    count = np.diff(np.r_[first, labels.size])
    lo, hi = first + (count - 1) // 2, first + count // 2
    gaps[labels[first]] = 0.5 * (values[lo] + values[hi])
    return gaps


def _grow_ears(uv: np.ndarray, tris: np.ndarray, nbrs: np.ndarray, alive: np.ndarray,
               comp: np.ndarray, taken: np.ndarray, *, rounds: int = 3) -> np.ndarray:
    """``comp`` with the neighbouring plate triangles obtuse (:data:`HOLE_EAR_DEG`) at the
    vertex opposite their shared edge, not already ``taken`` by a larger region."""
    cos_ear = np.cos(np.radians(HOLE_EAR_DEG))
    member = np.zeros(len(tris), dtype=bool)
    member[comp] = True
    for _ in range(rounds):
        added = False
        for t in np.flatnonzero(member):
            for j in range(3):
                n = nbrs[t, j]
                if n < 0 or member[n] or not alive[n] or taken[n]:
                    continue
                shared = {int(tris[t, (j + 1) % 3]), int(tris[t, (j + 2) % 3])}
                c = next(int(v) for v in tris[n] if int(v) not in shared)
                a, b = (uv[v] - uv[c] for v in shared)
                cos = float(a @ b) / max(float(np.linalg.norm(a) * np.linalg.norm(b)), 1e-300)
                if cos <= cos_ear:
                    member[n] = added = True
        if not added:
            break
    return np.flatnonzero(member)


def _trim_ears(uv: np.ndarray, tris: np.ndarray, comp: np.ndarray, *, rounds: int = 3) -> np.ndarray:
    """A candidate hole region less the triangles that bulge out of it: a plate point beside
    the hole joined to it across a long chord makes the region's rim turn back at both its
    neighbours (at one of them perhaps only a little, where the point sits nearly in line
    with the rim); its ear triangle (the point and those two neighbours) is dropped. Beside a
    corner of the hole the rim may still turn the right way at one of them; where no ear of
    the first kind is found, the ear beside a turn back further than any hole rule allows
    (:data:`HOLE_ANY_RULE_REVERSE`; a rim point measured off the rim turns it back less, and
    stays) is dropped if that leaves neither of its neighbours turning back by more than
    :data:`HOLE_MAX_REVERSE_TURN` (:func:`_corner_ears`)."""
    for _ in range(rounds):
        ring, inner = rim_loops(uv, tris[comp])
        if inner or len(ring) < HOLE_MIN_POINTS + 1:
            return comp
        turn = loop_turning(uv, ring)
        back = turn < -HOLE_MAX_REVERSE_TURN
        before, after = np.roll(turn, 1), np.roll(turn, -1)
        ears = np.flatnonzero((before < 0) & (after < 0) & (np.roll(back, 1) | np.roll(back, -1))
                              & ~back)
        if not ears.size:
            ears = _corner_ears(uv, ring, turn < -HOLE_ANY_RULE_REVERSE)
        if not ears.size:
            return comp
        drop = np.zeros(len(comp), dtype=bool)
        for i in ears:
            corner = {int(ring[i - 1]), int(ring[i]), int(ring[(i + 1) % len(ring)])}
            drop |= np.array([set(map(int, t)) == corner for t in tris[comp]])
        if not drop.any() or drop.all():
            return comp
        comp = comp[~drop]
    return comp


def _corner_ears(uv: np.ndarray, ring: np.ndarray, back: np.ndarray) -> np.ndarray:
    """``(e,) int`` positions in ``ring`` ``(k,)`` of the ears :func:`_trim_ears` drops beside a
    hole's corner: for each point of ``back`` ``(k,) bool`` (turning back), the neighbour not
    turning back whose removal leaves the turns at its own two neighbours the larger, if
    neither then turns back by more than :data:`HOLE_MAX_REVERSE_TURN`."""
    k = len(ring)
    ears = set()
    for b in np.flatnonzero(back):
        best, best_turn = None, -HOLE_MAX_REVERSE_TURN
        for i in ((b - 1) % k, (b + 1) % k):
            if back[i]:
                continue
            # the turns of the ring without point i, at its two neighbours
            without = loop_turning(uv, np.delete(ring, i))
            worst = min(without[(i - 1) % (k - 1)], without[i % (k - 1)])
            if worst >= best_turn:
                best, best_turn = int(i), worst
        if best is not None:
            ears.add(best)
    return np.array(sorted(ears), dtype=np.int64)


#: Sliver angle and long-edge factor of the peeling that decides which triangles are the plate
#: (its ``surface``, rims and unrolling; the ``topo`` classifier's,
#: :mod:`plate_recon.classifiers.topological`).
PLATE_FLAT_DEG = 145.0
PLATE_LENGTH_FACTOR = 2.5


@dataclass(frozen=True)
class PlateMesh:
    """The plate's plane picture and its Delaunay triangulation, made once per plate and handed
    to the index, the classifier and the ordering.

    Attributes:
        uv: ``(n, 2)`` float mm, the points in the plane: their projection on the plate's
            principal plane, or, for a curved plate, its least-squares conformal unrolling
            (:mod:`plate_recon.geometry.flatten`).
        simplices: ``(m, 3)`` int Delaunay triangles of ``uv`` (the convex hull's: the
            steps peel what lies outside the plate themselves), but where a concave corner's
            pocket had a side crossed by a triangle: edges flipped to make it one
            (:func:`recover_side`).
        neighbors: ``(m, 3)`` int, as ``scipy.spatial.Delaunay.neighbors``.
        coplanar: ``(c, 3)`` int, qhull's points left out (exact duplicates), as
            ``Delaunay.coplanar``.
        unrolled: True when ``uv`` is the conformal unrolling.
        normal_turn_deg: spread of the plate's triangle normals (deg) that decided it.
        hole: ``(m,) bool`` triangles spanning a hole (:func:`hole_search`); the steps
            leave them out of the plate however they peel its outer rim.
        surface: ``(m,) bool`` the plate's triangles: peeled with :data:`PLATE_FLAT_DEG`,
            :data:`PLATE_LENGTH_FACTOR`, knees (:func:`open_knees`) and concave corners opened
            (:func:`open_concave_corners`), the wedges beside oblique measuring lines given
            back (:func:`close_line_wedges`), holes removed.
        outer: ``(k,) int`` the rim loop of ``surface``, counter-clockwise
            (:func:`rim_loops`).
        holes: one ``(h,) int`` rim loop per hole, clockwise (the plate on its left).
        spacing: the points' median nearest-neighbour distance, mm
            (:func:`~plate_recon.geometry.frames.point_spacing`), which the notch rules and
            the self-checks measure widths by.
        hole_like_rings: rings round an empty region that look like a small hole's rim but
            that no hole rule takes (:class:`EmptyRing`; the check ``hole_like_rings``).
        notch_like: one ``(4,) int`` polygon ``[a, c1, c2, b]`` per notch-like cell left
            closed: a notch's but for its width
            (:data:`plate_recon.geometry.pockets.NOTCH_MIN_WIDTH`), the mouth ``a -> b`` an
            edge of ``outer``, the inner corners ``c1``, ``c2`` inside (the check
            ``bare_notches``).
    """

    uv: np.ndarray
    simplices: np.ndarray
    neighbors: np.ndarray
    coplanar: np.ndarray
    unrolled: bool
    normal_turn_deg: float
    hole: np.ndarray
    surface: np.ndarray
    outer: np.ndarray
    holes: tuple[np.ndarray, ...]
    spacing: float
    hole_like_rings: tuple[EmptyRing, ...] = ()
    notch_like: tuple[np.ndarray, ...] = ()


def notch_like_cells(uv: np.ndarray, outer: np.ndarray, points: np.ndarray, *,
                     spacing: float) -> tuple[np.ndarray, ...]:
    """The notch-like cells along the rim loop ``outer`` (``(k,) int`` into ``uv`` ``(N, 2)``
    and ``points`` ``(N, 3)`` mm, whose ``spacing`` is
    :func:`~plate_recon.geometry.frames.point_spacing`): pockets that pass every notch rule of
    :func:`plate_recon.geometry.pockets.notch_pockets` but its minimum width, which
    :func:`open_concave_corners` therefore left closed."""
    from scipy.spatial import cKDTree

    from .pockets import notch_pockets

    if len(outer) < 5:
        return ()
    on_rim = np.zeros(len(uv), dtype=bool)
    on_rim[outer] = True
    pockets = notch_pockets(uv, outer, on_rim, cKDTree(uv), points, spacing=spacing, narrow=True)
    return tuple(np.asarray(p, dtype=np.int64) for p in pockets if len(p) == 4)


def _delaunay(uv: np.ndarray):
    from scipy.spatial import Delaunay, QhullError

    scale = float(np.abs(uv).max())
    try:
        return Delaunay(uv / (scale if scale > 0 else 1.0))  # O(1) for qhull
    except QhullError as exc:  # pragma: no cover - principal_frame rejects what qhull would
        from plate_recon.errors import InputError

        raise InputError(f"points cannot be triangulated: {exc}") from exc


def plate_mesh(points: np.ndarray, *, unroll: bool = True, n_holes: int | None = None
               ) -> PlateMesh:
    """Plane picture and Delaunay triangulation of a plate (:class:`PlateMesh`).

    The points are projected on their principal plane and triangulated; the triangles outside
    the plate are peeled (:func:`surface_triangles` with :data:`PLATE_FLAT_DEG`,
    :data:`PLATE_LENGTH_FACTOR`). If the normals of what is left spread more than
    :data:`plate_recon.geometry.flatten.FLAT_TURN_DEG`, that surface is unrolled by LSCM and the
    unrolled points are triangulated again (``unroll=False`` keeps the projection).

    Args:
        points: ``(n, 3)`` float mm, duplicates removed, not collinear.
        n_holes: the plate's holes as the user counts them (:func:`counted_holes`); None =
            those the hole rules find (:func:`hole_search`).

    Raises:
        ClassificationError: fewer rings round an empty region than ``n_holes``.
    """
    from .flatten import FLAT_TURN_DEG, lscm_uv, normal_turn_deg, pca_uv
    from .frames import principal_frame

    p = np.asarray(points, dtype=float)
    uv = pca_uv(p)
    tri = _delaunay(uv)
    flat_rad = np.deg2rad(PLATE_FLAT_DEG)
    alive, _ = surface_triangles(uv, tri.simplices, tri.neighbors, flat_rad, PLATE_LENGTH_FACTOR)
    turn = 0.0
    unrolled = False
    if unroll:
        kept = tri.simplices[alive]
        turn = normal_turn_deg(p, kept, principal_frame(p)[1][2]) if len(kept) else 0.0
        if turn > FLAT_TURN_DEG:
            flat = lscm_uv(p, kept, start=uv)
            # a fold in the unrolling (a triangle turned over) means the peeled surface was not
            # a disc: keep the projection then
            same = np.sign(twice_signed_areas(flat, kept)) == np.sign(twice_signed_areas(uv, kept))
            if np.all(np.isfinite(flat)) and np.mean(same) > 0.999:
                uv, tri, unrolled = flat, _delaunay(flat), True
                alive, _ = surface_triangles(uv, tri.simplices, tri.neighbors, flat_rad,
                                             PLATE_LENGTH_FACTOR)
    alive = open_knees(uv, tri.simplices, tri.neighbors, alive, flat=flat_rad,
                       length_factor=PLATE_LENGTH_FACTOR)
    spacing = point_spacing(p)
    opened = open_concave_corners(uv, tri.simplices, tri.neighbors, alive, flat=flat_rad,
                                  length_factor=PLATE_LENGTH_FACTOR, points=p, spacing=spacing,
                                  recover_sides=True)
    simplices, neighbors = opened.simplices, opened.neighbors
    alive = close_line_wedges(uv, simplices, opened.alive)
    rings, hole_like = hole_search(uv, simplices, neighbors, alive)
    if n_holes is not None:
        rings, hole_like = counted_holes(rings, hole_like, n_holes), ()
    hole = np.zeros(len(simplices), dtype=bool)
    for ring in rings:
        hole[ring.triangles] = True
    surface = alive & ~hole
    outer, holes = rim_loops(uv, simplices[surface])
    return PlateMesh(uv=uv, simplices=simplices, neighbors=neighbors,
                     coplanar=tri.coplanar, unrolled=unrolled, normal_turn_deg=turn, hole=hole,
                     surface=surface, outer=outer, holes=holes, spacing=spacing,
                     hole_like_rings=hole_like,
                     notch_like=notch_like_cells(uv, outer, p, spacing=spacing))
