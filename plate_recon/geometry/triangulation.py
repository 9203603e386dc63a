"""The plate's surface triangulation: Delaunay triangles of the projected points, the rim
triangles that lie outside the plate peeled off (:func:`surface_triangles`), and the rim of
what is left walked as a closed loop (:func:`rim_loop`). Shared by the index
(:mod:`plate_recon.index`) and the ``topo`` classifier."""

from __future__ import annotations

import numpy as np

from plate_recon.errors import ClassificationError


def surface_triangles(
    uv: np.ndarray,
    tris: np.ndarray,
    nbrs: np.ndarray,
    flat: float,
    length_factor: float,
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
        e1, e2 = u - o, v - o
        cross = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
        angles[:, j] = np.arctan2(cross, np.einsum("ij,ij->i", e1, e2))
        lengths[:, j] = np.linalg.norm(v - u, axis=1)

    spacing = _second_shortest_edge(tris, nbrs, lengths, len(uv))
    ref = spacing[tris].max(axis=1)
    # Long rim edges only condemn obtuse triangles: a rim triangle with an acute apex is a
    # normal boundary triangle whatever the spacing estimate says (anisotropic plates).
    bad = (angles > flat) | ((angles > 0.5 * np.pi) & (lengths > length_factor * ref[:, None]))

    alive = np.ones(len(tris), dtype=bool)
    has_nb = nbrs >= 0
    safe_nb = np.where(has_nb, nbrs, 0)
    while True:
        open_edge = ~(has_nb & alive[safe_nb])
        remove = alive & np.any(open_edge & bad, axis=1)
        if not remove.any():
            return alive, angles
        alive &= ~remove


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
    if len(tris) == 0:
        raise ClassificationError("no surface triangles are left: cannot find the plate's rim")
    t = np.asarray(tris, dtype=np.int64)
    a, b, c = uv[t[:, 0]], uv[t[:, 1]], uv[t[:, 2]]
    cw = ((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]) < 0
    t = np.where(cw[:, None], t[:, [0, 2, 1]], t)  # every triangle counter-clockwise
    directed = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    # a rim edge is one whose reverse is not an edge of another kept triangle
    n = int(t.max()) + 1
    code = directed[:, 0] * n + directed[:, 1]
    rev = directed[:, 1] * n + directed[:, 0]
    rim = directed[~np.isin(code, rev)]
    out: dict[int, list[int]] = {}
    for u, v in rim.tolist():
        out.setdefault(u, []).append(v)
    start = int(min(out, key=lambda i: (uv[i, 0], uv[i, 1])))
    walk = [start]
    prev = None
    cur = start
    for _ in range(len(rim)):
        nxt = out[cur]
        if len(nxt) == 1 or prev is None:
            step = nxt[0] if len(nxt) == 1 else _outermost(uv, cur, None, nxt)
        else:
            step = _outermost(uv, cur, prev, nxt)
        out[cur] = [v for v in nxt if v != step]
        if step == start:
            break
        walk.append(step)
        prev, cur = cur, step
    loop = np.asarray(walk, dtype=np.int64)
    _, first = np.unique(loop, return_index=True)
    return loop[np.sort(first)]


def _outermost(uv: np.ndarray, cur: int, prev: int | None, cands: list[int]) -> int:
    """At a pinch vertex: the outgoing rim edge that turns most to the right (keeps the walk on
    the outside of the counter-clockwise rim)."""
    d_in = uv[cur] - uv[prev] if prev is not None else np.array([0.0, -1.0])
    best, best_turn = cands[0], np.inf
    for v in cands:
        d = uv[v] - uv[cur]
        turn = np.arctan2(d_in[0] * d[1] - d_in[1] * d[0], d_in @ d)
        if turn < best_turn:
            best, best_turn = v, turn
    return int(best)


def loop_turning(uv: np.ndarray, loop: np.ndarray) -> np.ndarray:
    """``(k,)`` signed turning angle (rad) at every point of a counter-clockwise loop of
    ``(N, 2)`` points: positive where the loop turns left (a convex corner), ~0 on a straight
    edge, negative at a concave point."""
    q = uv[loop]
    e_in = q - np.roll(q, 1, axis=0)
    e_out = np.roll(q, -1, axis=0) - q
    cross = e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0]
    return np.arctan2(cross, np.einsum("ij,ij->i", e_in, e_out))
