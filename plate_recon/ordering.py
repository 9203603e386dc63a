"""Steps 4-5: order the boundary points into closed loops and split the outline into chains.

Two orderings:

* **along the rims** (when the plate's triangulation is given, as the pipeline does): the
  boundary points are ordered along the rim loops of the plate's surface triangulation
  (:class:`plate_recon.geometry.triangulation.PlateMesh`: the outline and one loop per hole),
  a point off the rims at the place of its nearest rim segment (:func:`rim_order`). The rim
  is a hard constraint: a loop never crosses the plate, and holes get loops of their own.
* **the paper's tour**: the shortest closed tour through the boundary points (a
  travelling-salesman tour; the paper uses simulated annealing). On the sizes of a plate's
  boundary (tens to a few hundred points) a 2-opt + Or-opt local search from two starts,
  followed by seeded double-bridge kicks (iterated local search), finds the optimum or a tour
  within a fraction of a percent of it, deterministically for a given seed
  (:func:`order_boundary`). One loop only: no holes.

The outline is split at its corners (:func:`select_corners`; four by the paper's rule, any
number by the outline's shape) into corner-to-corner chains.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import CORNER_RULES
from .errors import ClassificationError, OrderingError
from .geometry.frames import plate_frame
from .geometry.loops import MIN_CORNERS, pick_corners, place_on_loops, signed_area
from .geometry.triangulation import PlateMesh


@dataclass(frozen=True)
class BoundaryChains:
    """The ordered boundary of a plate.

    Attributes:
        loop: ``(k,) int`` indices into the points, the outline in loop order, starting at
            ``corners[0]``, counter-clockwise seen from the plate normal (:func:`plate_frame`).
        corners: ``(c,) int`` indices into the points, in loop order (four on a four-sided
            plate).
        chains: ``c`` arrays ``(k_i,) int``; ``chains[i]`` runs from ``corners[i]`` to
            ``corners[(i + 1) % c]`` in loop order, both ends included.
        holes: one ``(h,) int`` array per hole, its rim in loop order, the plate on its left
            seen from the plate normal (clockwise).
    """

    loop: np.ndarray
    corners: np.ndarray
    chains: tuple[np.ndarray, ...]
    holes: tuple[np.ndarray, ...] = ()


def tour_length(points: np.ndarray, tour: np.ndarray) -> float:
    """Length (mm) of the closed tour ``tour`` ``(k,) int`` through ``points`` ``(m, 3)``."""
    p = points[tour]
    return float(np.linalg.norm(p - np.roll(p, -1, axis=0), axis=1).sum())


def _two_opt(dist: np.ndarray, tour: np.ndarray) -> np.ndarray:
    """Best-improvement 2-opt until no move shortens the tour (vectorised over all pairs)."""
    k = len(tour)
    if k < 4:
        return tour
    ii, jj = np.triu_indices(k, 2)
    valid = ~((ii == 0) & (jj == k - 1))
    ii, jj = ii[valid], jj[valid]
    for _ in range(20 * k):
        a = tour
        b = np.roll(tour, -1)
        gain = dist[a[ii], b[ii]] + dist[a[jj], b[jj]] - dist[a[ii], a[jj]] - dist[b[ii], b[jj]]
        best = int(np.argmax(gain))
        if gain[best] <= 1e-12 * (1.0 + dist[a[ii[best]], b[ii[best]]]):
            break
        i, j = ii[best], jj[best]
        tour = np.concatenate([tour[: i + 1], tour[i + 1 : j + 1][::-1], tour[j + 1 :]])
    return tour


def _or_opt(dist: np.ndarray, tour: np.ndarray) -> tuple[np.ndarray, bool]:
    """Or-opt: move segments of 1-3 points (possibly reversed) to their best place.

    All (segment, insertion edge) pairs are scored at once; the best move is applied and the
    scoring repeated until no move shortens the tour.
    """
    k = len(tour)
    improved = False
    for _ in range(4 * k):
        best_gain, best_move = 1e-12, None
        for seg_len in (1, 2, 3):
            if k < seg_len + 3:
                continue
            pos = np.arange(k)
            first, last = tour[pos], tour[(pos + seg_len - 1) % k]
            prev, nxt = tour[(pos - 1) % k], tour[(pos + seg_len) % k]
            removal = dist[prev, first] + dist[last, nxt] - dist[prev, nxt]
            a, b = tour, np.roll(tour, -1)  # insertion edge j: (tour[j], tour[j+1])
            fwd = dist[a[None, :], first[:, None]] + dist[last[:, None], b[None, :]] - dist[a, b][None, :]
            rev = dist[a[None, :], last[:, None]] + dist[first[:, None], b[None, :]] - dist[a, b][None, :]
            # edge j may not touch the segment: j in [i-1, i+seg_len-1] is excluded
            offset = (pos[None, :] - pos[:, None]) % k
            forbidden = (offset >= k - 1) | (offset <= seg_len - 1)
            cost = np.where(forbidden, np.inf, np.minimum(fwd, rev))
            gain = removal[:, None] - cost
            i, j = np.unravel_index(int(np.argmax(gain)), gain.shape)
            if gain[i, j] > best_gain * (1.0 + removal[i]):
                best_gain = gain[i, j] / (1.0 + removal[i])
                best_move = (i, j, seg_len, fwd[i, j] <= rev[i, j])
        if best_move is None:
            break
        i, j, seg_len, forward = best_move
        rolled = np.roll(tour, -i)
        seg, rest = rolled[:seg_len], rolled[seg_len:]
        at = int(np.flatnonzero(rest == tour[j])[0])
        tour = np.concatenate([rest[: at + 1], seg if forward else seg[::-1], rest[at + 1 :]])
        improved = True
    return tour, improved


def _local_search(dist: np.ndarray, tour: np.ndarray) -> np.ndarray:
    for _ in range(50):
        tour = _two_opt(dist, tour)
        tour, improved = _or_opt(dist, tour)
        if not improved:
            break
    return tour


def _length(dist: np.ndarray, tour: np.ndarray) -> float:
    return float(dist[tour, np.roll(tour, -1)].sum())


def order_boundary(points: np.ndarray, *, seed: int = 0, kicks: int | None = None) -> np.ndarray:
    """Shortest closed tour through ``points`` ``(k, 3)`` -> ``(k,) int`` visiting order.

    Starts from the angular order around the centroid in the plate plane and from the
    nearest-neighbour tour; each is improved by 2-opt and Or-opt, then ``kicks`` seeded
    double-bridge perturbations (default ``min(8, 600 // k)``) are tried, keeping any that
    lead to a shorter tour. The result is rotated to start at point 0; the same input and
    seed give the same tour.

    Raises:
        OrderingError: fewer than 3 points.
    """
    points = np.asarray(points, dtype=float)
    k = len(points)
    if k < 3:
        raise OrderingError(f"need at least 3 boundary points to make a loop, got {k}")
    diff = points[:, None, :] - points[None, :, :]
    dist = np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))
    centroid, frame = plate_frame(points)
    local = (points - centroid) @ frame[:2].T
    angular = np.argsort(np.arctan2(local[:, 1], local[:, 0]), kind="stable")
    nearest = [0]
    free = np.ones(k, dtype=bool)
    free[0] = False
    for _ in range(k - 1):
        d = np.where(free, dist[nearest[-1]], np.inf)
        nxt = int(np.argmin(d))
        nearest.append(nxt)
        free[nxt] = False
    best, best_len = None, np.inf
    for start in (angular, np.asarray(nearest)):
        tour = _local_search(dist, start)
        length = _length(dist, tour)
        if length < best_len - 1e-9:
            best, best_len = tour, length
    rng = np.random.default_rng(seed)
    n_kicks = (min(8, 600 // k) if k > 8 else 0) if kicks is None else kicks
    for _ in range(n_kicks):
        cut = np.sort(rng.choice(np.arange(1, k), size=3, replace=False))
        a, b, c = cut
        kicked = np.concatenate([best[:a], best[b:c], best[a:b], best[c:]])
        tour = _local_search(dist, kicked)
        length = _length(dist, tour)
        if length < best_len - 1e-9 * best_len:
            best, best_len = tour, length
    start = int(np.argmin(best))
    return np.roll(best, -start)


def _ccw_seen_from_normal(points: np.ndarray, loop: np.ndarray) -> bool:
    """True when ``loop`` runs counter-clockwise seen from the plate normal (:func:`plate_frame`
    of all ``points``)."""
    centroid, frame = plate_frame(points)
    return signed_area((points - centroid) @ frame[:2].T, loop) >= 0


def _orient_ccw(points: np.ndarray, loop: np.ndarray, frame_points: np.ndarray) -> np.ndarray:
    """Reverse ``loop`` if it runs clockwise seen from the plate normal."""
    centroid, frame = plate_frame(frame_points)
    if signed_area((points - centroid) @ frame[:2].T, loop) >= 0:
        return loop
    return np.concatenate([loop[:1], loop[1:][::-1]])


def select_corners(
    index: np.ndarray,
    loop: np.ndarray,
    *,
    rule: str = "lowest-index",
    min_separation: int | None = None,
    uv: np.ndarray | None = None,
    n_corners: int | None = None,
) -> np.ndarray:
    """Pick the corners on the outline -> ``(c,) int`` point indices in loop order.

    ``rule="lowest-index"`` is the paper's: the four boundary points of lowest index (an
    interior angle of theta gives I = theta / 2 pi, so convex corners are lowest).
    ``rule="turning"`` ranks by ``|I - 0.5|``, the departure from a straight edge, so concave
    corners (I ~ 0.75) count too. For both, two corners must lie at least ``min_separation``
    loop steps apart (default ``max(1, k // 16)``, relaxed if four cannot be found), so that
    one blunt corner sampled by two points does not take two of the four places; ``n_corners``
    other than four takes that many instead. ``rule="shape"`` takes the points where the
    outline turns in the plane picture ``uv`` (:func:`plate_recon.geometry.loops.pick_corners`):
    as many as it turns at, or ``n_corners``.

    Args:
        index: ``(m,) float`` index of every point (indexed by the loop's entries).
        loop: ``(k,) int`` the ordered boundary, counter-clockwise in ``uv``.
        uv: ``(m, 2) float`` plane picture of the points, needed by ``"shape"``.

    Raises:
        OrderingError: too few boundary points, an unknown rule, or ``"shape"`` without ``uv``.
    """
    loop = np.asarray(loop)
    k = len(loop)
    want = 4 if n_corners is None else int(n_corners)
    if rule not in CORNER_RULES:
        raise OrderingError(f"unknown corner rule {rule!r}; use one of {', '.join(CORNER_RULES)}")
    if want < MIN_CORNERS:
        raise OrderingError(f"an outline needs at least {MIN_CORNERS} corners, got {want}")
    if k < max(want, 4):
        raise OrderingError(f"need at least {max(want, 4)} boundary points for {want} corners, "
                            f"got {k}")
    if rule == "shape":
        if uv is None:
            raise OrderingError("the 'shape' corner rule needs the plate's plane picture")
        try:
            return pick_corners(uv, loop, n=n_corners)
        except ClassificationError as exc:
            raise OrderingError(str(exc)) from exc
    values = np.asarray(index, dtype=float)[loop]
    score = values if rule == "lowest-index" else -np.abs(values - 0.5)
    ranking = np.argsort(score, kind="stable")
    sep = max(1, k // (4 * want)) if min_separation is None else min_separation
    while True:
        chosen: list[int] = []
        for pos in ranking:
            gaps = [min(abs(pos - c), k - abs(pos - c)) for c in chosen]
            if all(g >= sep for g in gaps):
                chosen.append(int(pos))
                if len(chosen) == want:
                    break
        if len(chosen) == want or sep <= 1:
            break
        sep -= 1
    chosen.sort()
    return loop[np.asarray(chosen)]


def split_chains(
    loop: np.ndarray, corners: np.ndarray, holes: tuple[np.ndarray, ...] = ()
) -> BoundaryChains:
    """Split ``loop`` at ``corners`` (in loop order) into corner-to-corner chains."""
    loop = np.asarray(loop)
    positions = np.array([int(np.flatnonzero(loop == c)[0]) for c in corners])
    c = len(positions)
    if len(set(positions.tolist())) != c or c < MIN_CORNERS:
        raise OrderingError(f"the corners must be at least {MIN_CORNERS} different boundary points")
    order = np.argsort(positions)
    positions, corners = positions[order], np.asarray(corners)[order]
    loop = np.roll(loop, -positions[0])
    positions = positions - positions[0]
    k = len(loop)
    chains = []
    for i in range(c):
        start, stop = positions[i], positions[(i + 1) % c] if i < c - 1 else k
        chain = loop[start : stop + 1] if i < c - 1 else np.append(loop[start:], loop[0])
        chains.append(chain)
    return BoundaryChains(loop=loop, corners=corners, chains=tuple(chains), holes=tuple(holes))


def rim_order(
    mesh: PlateMesh, is_boundary: np.ndarray
) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
    """Order boundary points along the rim loops of the plate's triangulation.

    A boundary point on a rim takes its place on it; one off the rims (a classifier may call an
    interior point next to the edge boundary, or the peeling leave a sharp corner's apex in no
    triangle) the place of the nearest rim segment in the plane picture
    (:func:`~plate_recon.geometry.loops.place_on_loops`); rim points that are not boundary
    points are left out. Hole loops with fewer than
    three boundary points are dropped (their points join the nearest other loop).

    Args:
        mesh: the plate's triangulation (its ``uv``, ``outer`` and ``holes``).
        is_boundary: ``(n,) bool``.

    Returns:
        ``(outer (k,) int, holes)``: the outline counter-clockwise in ``mesh.uv`` and each hole
        clockwise (the plate on its left), as the rims run.
    """
    uv = mesh.uv
    boundary = np.flatnonzero(is_boundary)
    loops = [mesh.outer, *mesh.holes]
    while True:
        pos = np.full(len(uv), np.nan)
        owner = np.full(len(uv), -1)
        for li, lp in enumerate(loops):
            pos[lp] = np.arange(len(lp), dtype=float)
            owner[lp] = li
        off = boundary[owner[boundary] < 0]
        if off.size:
            owner[off], pos[off] = place_on_loops(uv, loops, off)
        ordered = []
        for li in range(len(loops)):
            members = boundary[owner[boundary] == li]
            ordered.append(members[np.argsort(pos[members], kind="stable")])
        short = [li for li in range(1, len(loops)) if len(ordered[li]) < 3]
        if not short:
            return ordered[0], tuple(ordered[1:])
        loops = [lp for li, lp in enumerate(loops) if li not in short]


def boundary_chains(
    points: np.ndarray,
    index: np.ndarray,
    is_boundary: np.ndarray,
    *,
    seed: int = 0,
    corner_rule: str = "lowest-index",
    mesh: PlateMesh | None = None,
    n_corners: int | None = None,
) -> BoundaryChains:
    """Order the boundary points, pick the corners and split the outline into chains.

    Args:
        points: ``(n, 3) float`` all points of the plate (mm).
        index: ``(n,) float`` topological index of every point.
        is_boundary: ``(n,) bool`` boundary classification (outline and hole rims).
        seed: seed of the paper's tour (without ``mesh``).
        corner_rule: one of :data:`CORNER_RULES`.
        mesh: the plate's triangulation: order along its rim loops (:func:`rim_order`), holes
            included; None = the paper's shortest tour through all boundary points, one loop.
        n_corners: corners wanted (None: four, or as the outline's shape says with ``"shape"``).

    Returns:
        :class:`BoundaryChains` with indices into ``points``; the outline runs
        counter-clockwise seen from the plate normal and starts at the corner nearest the plate
        frame's (-e1, -e2) direction, so the result does not depend on the input order.

    Raises:
        OrderingError: too few boundary points for the corners.
    """
    points = np.asarray(points, dtype=float)
    boundary = np.flatnonzero(is_boundary)
    if len(boundary) < 4:
        raise OrderingError(
            f"need at least 4 boundary points to split the outline into chains, got {len(boundary)}"
        )
    holes: tuple[np.ndarray, ...] = ()
    if mesh is None:
        loop = _orient_ccw(points, boundary[order_boundary(points[boundary], seed=seed)], points)
        centroid, frame = plate_frame(points)
        uv = (points - centroid) @ frame[:2].T
    else:
        uv = mesh.uv
        loop, holes = rim_order(mesh, is_boundary)
        if len(loop) < 4:
            raise OrderingError(
                f"need at least 4 points on the outline to split it into chains, got {len(loop)}"
            )
    corners = select_corners(index, loop, rule=corner_rule, uv=uv, n_corners=n_corners)
    if not _ccw_seen_from_normal(points, loop):
        # loops are walked in the picture; the report's sense is the plate normal's
        loop = np.concatenate([loop[:1], loop[1:][::-1]])
        holes = tuple(np.concatenate([h[:1], h[1:][::-1]]) for h in holes)
    centroid, frame = plate_frame(points)
    local = (points[corners] - centroid) @ frame[:2].T
    first = corners[int(np.argmin(local[:, 0] + local[:, 1]))]
    loop = np.roll(loop, -int(np.flatnonzero(loop == first)[0]))
    corner_set = set(corners.tolist())
    corners = np.array([c for c in loop if c in corner_set])
    return split_chains(loop, corners, holes)
