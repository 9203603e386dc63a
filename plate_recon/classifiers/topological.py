"""``topo``: the boundary as the rim loops of the plate's surface triangulation, checked for
smoothness.

PO_I (:mod:`index_threshold`) thresholds the topological index at its mean. That calls an
interior point close to an edge a boundary point (its sliver triangle to the two boundary
points beside it is peeled, so its index is ~0.5), and misses a boundary point of a strongly
concave edge (its sliver is kept, index 1). This classifier uses the same triangulation, but
reads the boundary off it as loops and checks them against what a plate boundary is: smooth
edges meeting at corners, around the plate and around each hole.

1. **Rims.** The plate's triangulation (:func:`plate_recon.geometry.triangulation.plate_mesh`:
   the points in the plate's PCA plane, or unrolled when the plate is strongly curved, and
   Delaunay-triangulated once for every step) is peeled as for the index
   (:func:`plate_recon.geometry.triangulation.surface_triangles`), with a lower sliver angle
   (``flat_angle_deg``, 145 deg against the index's 160 deg), so that boundary points of
   concave edges (which turn by up to ~25 deg per point on hull plates) are always on the rim,
   and the triangles spanning a hole are left out (the mesh's ``hole``); the strip between a
   sparsely measured butt and the first points of a measuring line is kept, though its
   slivers are flatter than that angle (:data:`plate_recon.geometry.triangulation.SLIVER_SURE_DEG`,
   ``_row_strips`` there); where an edge bends
   too sharply for that angle at a measured point (the knee of an S-shaped butt), the rim
   triangle across the knee is peeled too
   (:func:`plate_recon.geometry.triangulation.open_knees`). The rims of what is
   left are walked into closed loops (:func:`plate_recon.geometry.triangulation.rim_loops`):
   the outline and one loop per hole. A point the peeling leaves in no triangle (the apex of
   a corner so sharp, 20 deg, that its one triangle reads as a sliver) lies beyond the rim and
   goes on the outline where it lies (:func:`_with_peeled_points`).
2. **Corners.** The outline's points that turn most, convex or concave
   (:func:`plate_recon.geometry.loops.pick_corners`: as many as turn like corners, 60 deg and
   more, or 30 where that stands out from a neighbour; at least three; or ``n_corners``), kept
   apart along the loop. Where the count is not given, a blunt corner close between two
   corners that turn alike is the knee of a short curved butt and no corner
   (:data:`plate_recon.geometry.loops.BUTT_KNEE_DEG`).
3. **Dents.** Each corner-to-corner chain is a smooth curve. Every chain point but the corners
   is compared with the circle fitted to its two neighbours on each side
   (:func:`chain_residuals`; a circle follows an edge however much it bends). A point inside
   that circle by more than its tolerance, ``max(dent_sigma x noise sigma x sqrt(var),
   dent_rel x neighbour gap x gap factor)``, around which the loop also turns as a dent turns
   it (inwards at the point, outwards at both neighbours), is an interior point that the
   peeling exposed (:func:`chain_dent_scores`). The noise sigma is measured off the plate's
   own surface roughness (:func:`plate_recon.geometry.frames.noise_sigma`); the gap factor
   (:func:`_gap_factor`) makes a point whose neighbours are two typical gaps apart (a true
   point of an evenly sampled edge) harder to call a dent than one that splits a gap, unless
   the point is much nearer one neighbour than the other (:data:`UNEVEN_SPLIT`: the first point
   of a measuring line beside a sparsely measured butt splits the butt's gap so). Dents
   are taken off one at a time, the one whose removal leaves its chain smoothest first (a
   knee next to a corner, a point about one gap from each neighbour, which are two gaps
   apart, is never one: :func:`plate_recon.geometry.loops.knee_like`; nor is a knee along the
   edge whose bend a neighbour shares, :data:`KNEE_SHARED_TURN_DEG`: the S-bend of a twisted
   bow plate's butt), and
   the test repeated; two neighbouring dents, which hide each other, are tested as a pair
   once no single point is left (a pair beside a corner that keeps the edge's own gaps is the
   concave stretch of an S-shaped butt, no pair dent:
   :func:`plate_recon.geometry.loops.pair_knee_like`). Nor is a point beside a corner whose
   neighbours are further apart than a gap (:data:`BESIDE_CORNER_SPAN`: a butt leaving its
   corner bending inwards), where the corner turns like one without it.
4. The corners are picked again on the cleaned loop and step 3 repeated if they moved.

The result is exactly one closed outline with its corners and one loop per hole
(:class:`TopoBoundary`); the rest is interior. Tolerances are ratios, angles or multiples of
the measured noise, so the classifier is invariant to rigid motion and scale. Tuned on a seeded
set of 300 realistic and hull plates (``plate-recon make-dataset DIR --seed 7``) and measured on
another, the README's held-out set (``plate-recon make-dataset DIR`` then
``plate-recon evaluate DIR``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plate_recon.config import DEFAULT_CONFIG, ReconConfig
from plate_recon.errors import ClassificationError
from plate_recon.geometry.frames import as_points, noise_sigma
from plate_recon.geometry.loops import (
    CORNER_TURN_DEG,
    knee_like,
    pair_knee_like,
    pick_corners,
    place_on_loops,
    turn_angles,
)
from plate_recon.geometry.triangulation import (
    PLATE_FLAT_DEG,
    PLATE_LENGTH_FACTOR,
    PlateMesh,
    open_concave_corners,
    open_knees,
    plate_mesh,
    rim_loops,
    surface_triangles,
)

FLAT_ANGLE_DEG = PLATE_FLAT_DEG
"""Peel rim triangles whose angle opposite the rim edge exceeds this (deg): 145, the plate
triangulation's own (:data:`plate_recon.geometry.triangulation.PLATE_FLAT_DEG`)."""

LENGTH_FACTOR = PLATE_LENGTH_FACTOR
"""Peel obtuse rim triangles whose rim edge exceeds this many local spacings (2.5)."""

DENT_SIGMA = 5.0
"""A dent is deeper than this many noise standard deviations (of its residual)..."""

DENT_REL = 0.02
"""...and deeper than this fraction of the distance between its two loop neighbours (interior
points 0.04 x spacing inside an edge are about 0.035 of it; bends of real edges that a
circle misses stay below 0.02 where the sampling is even)."""

CORNER_DENT_FACTOR = 1.5
"""Dent tolerance factor of the points beside a corner."""

KNEE_SHARED_TURN_DEG = 3.0
"""A knee along an edge (not beside a corner) is the edge's own point, not a dent, when one of
its neighbours turns the loop outwards by at most this (deg): the S-bend of a twisted bow
plate's butt spreads its concave turn over neighbouring points, an interior point exposed
near an edge turns both neighbours outwards by about its depth over half a gap (17 deg at
0.15 spacing). Measured on the dev plates: 0-5 deg gave the same labels, 12 lost four of the
own generator's near-edge plates."""

_MAX_ROUNDS = 4  # corner / dent rounds (the corners settle after one or two)


@dataclass(frozen=True)
class TopoBoundary:
    """The boundary found by :func:`topo_boundary`.

    Attributes:
        is_boundary: ``(n,) bool``, True for the loop's points.
        loop: ``(k,) int`` point indices, the closed boundary loop, counter-clockwise in the
            plate's PCA plane (as :func:`plate_recon.geometry.frames.principal_frame`).
        corners: ``(c,) int`` point indices of the corners, in loop order (four unless the
            outline turns elsewhere too, :func:`pick_corners`).
        dents: ``(d,) int`` rim points taken off the loops as interior, in removal order.
        holes: one ``(h,) int`` loop per hole, the plate on its left (clockwise).
    """

    is_boundary: np.ndarray
    loop: np.ndarray
    corners: np.ndarray
    dents: np.ndarray
    holes: tuple[np.ndarray, ...] = ()


def classify_topo(
    points: np.ndarray,
    index: np.ndarray | None = None,
    config: ReconConfig = DEFAULT_CONFIG,
    *,
    mesh: PlateMesh | None = None,
) -> np.ndarray:
    """``topo`` classifier: ``(n, 3)`` mm points -> ``(n,) bool``, True = boundary (outline
    and hole rims).

    The index argument is not used (the rim is recomputed with the classifier's own sliver
    angle); it is kept for the classifier signature. ``mesh``: the plate's triangulation, made
    here when not given. See the module docstring.
    """
    return topo_boundary(points, mesh=mesh).is_boundary


def topo_boundary(
    points: np.ndarray,
    *,
    mesh: PlateMesh | None = None,
    n_corners: int | None = None,
    flat_angle_deg: float = FLAT_ANGLE_DEG,
    length_factor: float = LENGTH_FACTOR,
    dent_sigma: float = DENT_SIGMA,
    dent_rel: float = DENT_REL,
) -> TopoBoundary:
    """Boundary loops, corners and dents of a plate (see the module docstring).

    Args:
        points: ``(n, 3)`` float (mm), duplicates removed, n >= 5.
        mesh: the plate's triangulation (:func:`plate_recon.geometry.triangulation.plate_mesh`),
            made here when not given; its hole triangles are left out of the surface.
        n_corners: corners of the outline; None = as many as it turns at
            (:func:`plate_recon.geometry.loops.pick_corners`).
        flat_angle_deg: sliver angle of the rim peeling (deg).
        length_factor: long-edge factor of the rim peeling.
        dent_sigma: dent tolerance in robust standard deviations of the residuals.
        dent_rel: smallest dent tolerance, as a fraction of the neighbours' distance.

    Raises:
        InputError: too few, non-finite or collinear points.
        ClassificationError: the peeled triangulation has no rim loop with three corners.
    """
    p = as_points(points, min_points=5)
    mesh = plate_mesh(p) if mesh is None else mesh
    uv = mesh.uv
    sigma = noise_sigma(p)
    if flat_angle_deg == PLATE_FLAT_DEG and length_factor == PLATE_LENGTH_FACTOR:
        surface = mesh.surface  # the plate's own peeling: made once
    else:
        alive, _ = surface_triangles(
            uv, mesh.simplices, mesh.neighbors, np.deg2rad(flat_angle_deg), length_factor
        )
        alive = open_knees(uv, mesh.simplices, mesh.neighbors, alive,
                           flat=np.deg2rad(flat_angle_deg), length_factor=length_factor)
        surface = open_concave_corners(
            uv, mesh.simplices, mesh.neighbors, alive, flat=np.deg2rad(flat_angle_deg),
            length_factor=length_factor, points=p,
        ).alive & ~mesh.hole
    loop, holes = rim_loops(uv, mesh.simplices[surface])
    loop = _with_peeled_points(uv, loop, mesh.simplices, surface)
    if len(loop) < 4:
        raise ClassificationError(
            f"found {len(loop)} boundary point(s): the plate's rim needs at least 4 "
            "to split into chains between corners"
        )
    dents: list[int] = []
    corners = pick_corners(uv, loop, n=n_corners)
    for _ in range(_MAX_ROUNDS):
        loop, removed = remove_dents(
            uv, loop, corners, sigma=sigma, dent_sigma=dent_sigma, dent_rel=dent_rel
        )
        dents += removed
        again = pick_corners(uv, loop, n=n_corners)
        if np.array_equal(np.sort(again), np.sort(corners)):
            break
        corners = again
    # Hole loops are not dent-tested: the mesh's hole regions are convex rings of closely
    # measured points with no point inside (hole_search), and a rim's tight bends (the
    # rounded corners of a sea chest) would read as dents into the plate.
    kept_holes = [hole for hole in holes if len(hole) >= 3]
    is_boundary = np.zeros(len(p), dtype=bool)
    is_boundary[loop] = True
    for hole in kept_holes:
        is_boundary[hole] = True
    return TopoBoundary(
        is_boundary=is_boundary,
        loop=loop,
        corners=corners,
        dents=np.asarray(dents, dtype=np.int64),
        holes=tuple(kept_holes),
    )


def _with_peeled_points(uv: np.ndarray, loop: np.ndarray, tris: np.ndarray,
                        surface: np.ndarray) -> np.ndarray:
    """The outer rim ``loop`` with the points that no ``surface`` triangle of ``tris``
    ``(t, 3)`` holds put on it where they lie (:func:`~plate_recon.geometry.loops.place_on_loops`).

    Every measured point is on the plate; one the peeling leaves in no triangle lies beyond
    the rim: the apex of a corner sharp enough (20 deg) that its one triangle reads as a
    sliver. Left out, it would be an interior point outside the face. (A point in no
    triangle at all is one the triangulation left out as a duplicate.)
    """
    held = np.zeros(len(uv), dtype=bool)
    held[tris[surface].reshape(-1)] = True
    triangulated = np.zeros(len(uv), dtype=bool)
    triangulated[tris.reshape(-1)] = True
    peeled = np.flatnonzero(triangulated & ~held)
    if not peeled.size or len(loop) < 3:
        return loop
    _, place = place_on_loops(uv, [loop], peeled)
    order = np.argsort(np.concatenate([np.arange(len(loop), dtype=float), place]), kind="stable")
    return np.concatenate([loop, peeled])[order]


def _circle_residuals(
    uv: np.ndarray, chain: np.ndarray, left: np.ndarray, right: np.ndarray, fit: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Distance of chain points from the circle fitted to their neighbours.

    Args:
        uv: ``(N, 2)`` points (mm); chain: ``(m,) int`` point indices.
        left, right: ``(c,) int`` chain positions of the neighbours whose chord defines the
            local frame (x along it, y to its left, unit = half its length).
        fit: ``(c, w) int`` chain positions fitted per case, -1 = unused slot.

    Returns:
        ``(c, m) float`` signed distance (mm, positive to the left = inside) of EVERY chain
        point from each case's circle (callers take the columns they tested), and ``(c, m)``
        its variance in units of the noise variance (residual at a point not in the fit).
    """
    q = uv[chain]
    a, b = q[left], q[right]
    half = 0.5 * np.linalg.norm(b - a, axis=1)
    half = np.where(half > 0, half, 1.0)
    ex = (b - a) / (2.0 * half[:, None])
    ey = np.stack([-ex[:, 1], ex[:, 0]], axis=1)
    mid = 0.5 * (a + b)
    rel = (q[None, :, :] - mid[:, None, :]) / half[:, None, None]  # (c, m, 2)
    x = np.einsum("cmk,ck->cm", rel, ex)
    y = np.einsum("cmk,ck->cm", rel, ey)
    # circle y = kappa (x^2 + y^2) / 2 + alpha x + gamma, linear in (kappa, alpha, gamma);
    # kappa = 0 (a line) where only two points are fitted
    reg = np.stack([0.5 * (x * x + y * y), x, np.ones_like(x)], axis=2)  # (c, m, 3)
    w = np.zeros(x.shape)
    rows = np.arange(len(fit))[:, None]
    valid = fit >= 0
    w[np.broadcast_to(rows, fit.shape)[valid], fit[valid]] = 1.0
    n_fit = w.sum(axis=1)
    reg[n_fit < 3, :, 0] = 0.0
    xtx = np.einsum("cm,cmi,cmj->cij", w, reg, reg)
    xtx[n_fit < 3, 0, 0] = 1.0  # the curvature column is unused: keep the system regular
    xty = np.einsum("cm,cmi,cm->ci", w, reg, y)
    # pinv: a chain of coincident or collinear points leaves the system singular (fuzz test)
    inv = np.linalg.pinv(xtx)
    coef = np.einsum("cij,cj->ci", inv, xty)
    pred = np.einsum("cmi,ci->cm", reg, coef)
    grad = np.hypot(coef[:, 0, None] * x + coef[:, 1, None], coef[:, 0, None] * y - 1.0)
    resid = (y - pred) / np.maximum(grad, 1e-12) * half[:, None]
    var = 1.0 + np.einsum("cmi,cij,cmj->cm", reg, inv, reg)
    return resid, var


def chain_residuals(
    uv: np.ndarray, chain: np.ndarray, *, window: int = 2
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Deletion residuals of a corner-to-corner chain of a counter-clockwise loop.

    Every point of the chain but the corners is compared with a circle fitted (least squares)
    to its ``window`` neighbours on each side along the chain (fewer next to a corner; a line
    where only the two beside it remain), and every two neighbouring points together with the
    circle through the ``window`` points beyond them on each side. A circle follows a smooth
    edge however much it bends (hull plates seen in their PCA plane turn up to ~15 deg per
    point), and a dent, the points left out, does not pull it.

    Args:
        uv: ``(N, 2)`` float points (mm).
        chain: ``(m,) int`` point indices from one corner to the next, both included.
        window: neighbours fitted on each side.

    Returns:
        ``(single (m,), single_var (m,), pair (m - 1, 2), pair_var (m - 1, 2))`` float:
        ``single[i]``: distance of point i from its neighbours' circle, positive to the left
        (the plate's inside), mm; ``pair[i]``: of points i and i + 1 from the circle of the
        points beyond them; ``*_var``: their variance in units of the noise variance. Entries
        that involve a corner are 0 (corners are never dents).
    """
    m = len(chain)
    single, single_var = np.zeros(m), np.ones(m)
    pair, pair_var = np.zeros((max(m - 1, 0), 2)), np.ones((max(m - 1, 0), 2))
    if m < 3:
        return single, single_var, pair, pair_var
    offs = np.arange(1, window + 1)
    i = np.arange(1, m - 1)
    fit = np.concatenate([i[:, None] - offs[None, :], i[:, None] + offs[None, :]], axis=1)
    fit = np.where((fit >= 0) & (fit < m), fit, -1)
    r, v = _circle_residuals(uv, chain, i - 1, i + 1, fit)
    single[i], single_var[i] = r[np.arange(len(i)), i], v[np.arange(len(i)), i]
    if m >= 5:
        j = np.arange(1, m - 2)  # pairs (j, j + 1), no corner among them
        fit = np.concatenate([j[:, None] - offs[None, :], j[:, None] + 1 + offs[None, :]], axis=1)
        fit = np.where((fit >= 0) & (fit < m), fit, -1)
        r, v = _circle_residuals(uv, chain, j - 1, j + 2, fit)
        c = np.arange(len(j))
        pair[j] = np.stack([r[c, j], r[c, j + 1]], axis=1)
        pair_var[j] = np.stack([v[c, j], v[c, j + 1]], axis=1)
    return single, single_var, pair, pair_var


GAP_RATIO = 1.4
"""Boundary points are measured about evenly along an edge: a dent splits one gap, a true
point's neighbours are two gaps apart. Where a point's neighbours are more than this many
typical gaps apart, its dent tolerance grows (:func:`_gap_factor`)."""


UNEVEN_SPLIT = 0.3
"""A point nearer to one loop neighbour than this fraction of its distance to the other splits
the longer gap, wherever the two neighbours are: it gets no long-gap leniency
(:func:`_split_gaps`). The first point of a measuring line beside a sparsely measured butt
(rows sampling: 0.17 to 0.23 of the butt's gap from a butt point) lies so; true points of the
dev plates' edges split their two gaps 0.4 : 1 and more evenly (0.4 lost one, 0.2 and 0.3 gave
the same labels)."""


BESIDE_CORNER_SPAN = GAP_RATIO
"""A point beside a corner whose neighbours (the corner and the next point along the edge)
are further apart than this many outline gaps, as the gap factor reads it, splits no gap: it is
the edge's own point where the edge leaves the corner bending inwards (an S-shaped butt), not
an interior point exposed between two edge points (those are about one gap apart). It is no
dent alone, so long as the corner turns like one without it (at least
:data:`plate_recon.geometry.loops.CORNER_TURN_DEG`; an interior point beside an edge point
makes that point turn as sharply as a corner). On the 7,776 independent dev and seen held-out
plates (stop 35) every one of the 2,305 dents topo took off rightly was not so (all but one not
beside a corner, that one 0.7 gaps), against 49 butt points taken off wrongly; at 1.2 gaps two
near-edge plates of the training generator's seed-7 set lost an interior point to the edge."""


def _split_gaps(gaps: np.ndarray, span: np.ndarray) -> np.ndarray:
    """``(m - 2,)`` the distance between each inner chain point's neighbours as the gap factor
    reads it: ``span`` (that distance), or twice the point's shorter gap where it splits its
    gaps unevenly (:data:`UNEVEN_SPLIT`). ``gaps``: ``(m - 1,)`` the chain's gaps, ``span``:
    ``(m - 2,)``, mm."""
    short, long = np.minimum(gaps[:-1], gaps[1:]), np.maximum(gaps[:-1], gaps[1:])
    return np.where(short < UNEVEN_SPLIT * long, np.minimum(span, 2.0 * short), span)


def _gap_factor(gap: np.ndarray, ref: float) -> np.ndarray:
    """Tolerance factor >= 1 for points whose neighbours are ``gap`` apart on a chain whose
    typical gap is ``ref``: 1 up to :data:`GAP_RATIO` x ref, then growing 3 per ref."""
    if ref <= 0:
        return np.ones_like(gap)
    return 1.0 + 3.0 * np.clip(gap / ref - GAP_RATIO, 0.0, None)


def chain_dent_scores(
    uv: np.ndarray,
    chain: np.ndarray,
    *,
    sigma: float,
    dent_sigma: float = DENT_SIGMA,
    dent_rel: float = DENT_REL,
    pair_support: float = 0.4,
    knee_ref: float | None = None,
    beyond: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Dent scores of the points of one corner-to-corner chain (> 1: a dent).

    A point's residual (:func:`chain_residuals`) is divided by its tolerance
    ``max(dent_sigma * sigma * sqrt(var), dent_rel * gap * gap factor)``, gap the distance
    between its two neighbours (the gap factor, :func:`_gap_factor`, reads twice the shorter
    of its two gaps instead where it splits them unevenly: :func:`_split_gaps`). It scores
    as a dent only if the loop also turns the way a dent turns it:
    inwards at the point and outwards at both neighbours (each by about depth / half-gap; a
    bend of the edge itself turns the neighbours alike). Two neighbouring points score as a
    pair when both residuals from the circle beyond them exceed their tolerance, the turning
    says the same of the two, and each alone has at least ``pair_support`` of its tolerance
    (two dents side by side hide each other, but not completely).

    A knee (:func:`plate_recon.geometry.loops.knee_like` on the outline's typical gap
    ``knee_ref``: about one gap from each neighbour, which are two gaps apart) next to a
    corner is the edge's own point where it bends sharply, not an interior point splitting a
    gap: it never scores as a dent alone, however far the circle of its neighbours misses it
    (an S-shaped butt measured by three to five points bends too sharply for a circle). Only
    next to a corner: along an edge, interior points measured close to it look like knees
    (the own generator's near-edge plates: 5 of 30 lost when every knee was exempt).

    Args:
        uv: ``(N, 2)`` mm; chain: ``(m,) int`` point indices, corner to corner.
        sigma: noise standard deviation (mm).
        knee_ref: the outline's typical gap (mm); None tests no knee.
        beyond: ``(2, 2)`` mm, the loop's points beyond the chain's first and last corner
            (with ``knee_ref``: a point beside a corner that splits no gap is the edge's
            own, :data:`BESIDE_CORNER_SPAN`); None tests no such point.

    Returns:
        ``(raw (m,), single (m,), pair (m - 1,))`` float: raw residual / tolerance of every
        point, its dent score (raw where the turning agrees, else at most 0), and the dent
        score of every pair (i, i + 1) (0 where not a pair dent). Corners score 0.
    """
    m = len(chain)
    res, s_var, pair, p_var = chain_residuals(uv, chain)
    pts = uv[chain]
    gaps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    ref = float(np.median(gaps)) if m >= 2 else 0.0
    gap1 = np.zeros(m)
    split = np.zeros(m)
    if m >= 3:
        gap1[1:-1] = np.linalg.norm(pts[2:] - pts[:-2], axis=1)
        split[1:-1] = _split_gaps(gaps, gap1[1:-1])
    tol = np.maximum(dent_sigma * sigma * np.sqrt(s_var), dent_rel * gap1 * _gap_factor(split, ref))
    if m >= 3:
        # next to a corner the circle is fitted to one side only: the edge's own bend there (an
        # S-shaped butt leaving its corner) is less sure, so the point must dent deeper
        tol[[1, -2]] *= CORNER_DENT_FACTOR
    raw = np.where(tol > 0, res / np.where(tol > 0, tol, 1.0), 0.0)
    # turning inside the chain; the corners count as turning fully (they are never dents)
    turn = np.full(m, np.pi)
    if m >= 3:
        turn[1:-1] = turn_angles(pts[1:-1] - pts[:-2], pts[2:] - pts[1:-1])
    drop = np.zeros(m)
    if m >= 3:
        drop[1:-1] = np.minimum(turn[:-2], turn[2:]) - turn[1:-1]
    half = np.where(gap1 > 0, 0.5 * gap1, 1.0)
    single = np.where(drop > tol / half, raw, np.minimum(raw, 0.0))
    if knee_ref is not None and m >= 3:
        edge_gap = _edge_gaps(pts, knee_ref)              # (m - 2,): of inner points 1 .. m-2
        inner = np.arange(1, m - 1)
        knee = np.zeros(m, dtype=bool)
        knee[inner] = knee_like(uv, chain[inner - 1], chain[inner], chain[inner + 1],
                                edge_gap[inner - 1])
        # Next to a corner (the butt's first points) a knee is the edge's own. Along the edge
        # an interior point near it (own near-edge plates, 0.15 spacing inside) looks the
        # same, but a dent turns the loop outwards at both its neighbours, while the knee of
        # an S-shaped butt shares its bend with a neighbour that turns inwards too or runs on
        # straight (KNEE_SHARED_TURN_DEG).
        shared = np.zeros(m, dtype=bool)
        shared[inner] = np.minimum(turn[inner - 1], turn[inner + 1]) <= np.deg2rad(
            KNEE_SHARED_TURN_DEG)
        shared[[1, m - 2]] = True
        single = np.where(knee & shared, np.minimum(single, 0.0), single)
        if beyond is not None:
            # Beside a corner, a point whose neighbours (the corner and the next point) are
            # further apart than BESIDE_CORNER_SPAN outline gaps splits no gap: it is the
            # edge's own point where it leaves the corner bending inwards (an S-shaped
            # butt), so long as the corner turns like one without it (a dent turns the loop
            # at the point beside it too, and that turn is no corner).
            ends = np.array([1, m - 2])
            wide = (split[ends] > BESIDE_CORNER_SPAN * knee_ref) & _corners_stand(pts, beyond)
            single[ends[wide]] = np.minimum(single[ends[wide]], 0.0)
    s2 = np.zeros(max(m - 1, 0))
    if m >= 5:
        gap2 = np.zeros(m - 1)
        gap2[1:-1] = np.linalg.norm(pts[3:] - pts[:-3], axis=1)
        rel2 = dent_rel * gap2 * _gap_factor(gap2, ref)
        tol2 = np.maximum(dent_sigma * sigma * np.sqrt(p_var), rel2[:, None])
        s2 = np.where(tol2 > 0, pair / np.where(tol2 > 0, tol2, 1.0), 0.0).min(axis=1)
        s2 = np.where(np.minimum(raw[:-1], raw[1:]) > pair_support, s2, 0.0)
        drop2 = np.zeros(m - 1)
        drop2[1:-1] = np.minimum(turn[:-3], turn[3:]) - np.maximum(turn[1:-2], turn[2:-1])
        half2 = np.where(gap2 > 0, 0.5 * gap2, 1.0)
        s2 = np.where(drop2 > tol2.max(axis=1) / half2, s2, 0.0)
        if knee_ref is not None:
            # A pair next to a corner that keeps the edge's own gaps is the concave stretch
            # of an S-shaped butt (pair_knee_like), as a knee is for one point.
            j = np.unique([1, m - 3])                     # pairs (j, j + 1) beside a corner
            ref_j = np.maximum(edge_gap[j - 1], edge_gap[j])
            s2[j] = np.where(pair_knee_like(uv, chain[j - 1], chain[j], chain[j + 1],
                                            chain[j + 2], ref_j), 0.0, s2[j])
    return raw, single, s2


def _corners_stand(pts: np.ndarray, beyond: np.ndarray) -> np.ndarray:
    """``(2,) bool``: does the chain ``pts`` ``(m, 2)`` (m >= 3, corner to corner) turn at its
    first and at its last corner by at least
    :data:`~plate_recon.geometry.loops.CORNER_TURN_DEG`, convex or concave, with the point
    beside that corner left out? ``beyond``: ``(2, 2)`` the loop's points before the first
    corner and after the last."""
    e_in = np.stack([pts[0] - beyond[0], pts[-1] - pts[-3]])
    e_out = np.stack([pts[2] - pts[0], beyond[1] - pts[-1]])
    return np.abs(turn_angles(e_in, e_out)) >= np.deg2rad(CORNER_TURN_DEG)


def _edge_gaps(pts: np.ndarray, fallback: float) -> np.ndarray:
    """``(m - 2,)`` typical gap (mm) of the edge at each inner point of a chain ``pts``
    ``(m, 2)``: the longer of the two gaps beyond its neighbours (the two beside it are what
    the knee test measures; an edge is measured about evenly, butts and seams each at their
    own spacing), ``fallback`` (the outline's median gap) where the chain has neither. Not a
    median of the chain: interior points exposed along an edge split its gaps, as many as
    half of them on a near-edge plate."""
    gaps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    m = len(pts)
    out = np.full(max(m - 2, 0), -np.inf)
    if m >= 4:
        # inner point i + 1 has neighbours i, i + 2; beyond them: gaps i - 1 and i + 2
        out[1:] = np.maximum(out[1:], gaps[:-2])
        out[:-1] = np.maximum(out[:-1], gaps[2:])
    return np.where(np.isfinite(out), out, float(fallback))


def _loop_spans(loop: np.ndarray, corners: np.ndarray) -> list[tuple[np.ndarray, int, int]]:
    """The chains of a loop as ``(span, lo, hi)``: ``span`` loop positions (wrapping), and
    the span positions ``lo <= i < hi`` whose points are tested. Between corners a chain runs
    corner to corner (the corners are never tested); a loop without corners (a hole) is one
    closed chain, extended by :data:`_WRAP` points on each side so that every point has its
    neighbours."""
    k = len(loop)
    if len(corners) == 0:
        if k < 2 * _WRAP + 1:
            return []  # too short to test a point against neighbours that are not itself
        span = np.arange(-_WRAP, k + _WRAP) % k
        return [(span, _WRAP, _WRAP + k)]
    pos_c = np.sort([int(np.flatnonzero(loop == c)[0]) for c in corners])
    spans = []
    for j in range(len(pos_c)):
        a, b = pos_c[j], pos_c[(j + 1) % len(pos_c)]
        span = np.arange(a, b + 1 if b > a else b + k + 1) % k
        spans.append((span, 1, len(span) - 1))
    return spans


_WRAP = 3  # points a closed chain is extended by on each side (2 fitted + 1)


def remove_dents(
    uv: np.ndarray,
    loop: np.ndarray,
    corners: np.ndarray,
    *,
    sigma: float,
    dent_sigma: float = DENT_SIGMA,
    dent_rel: float = DENT_REL,
) -> tuple[np.ndarray, list[int]]:
    """Take interior points that dent the chains off the loop (step 3 of the module docstring)
    -> (cleaned loop ``(k',) int``, removed point indices in removal order).

    ``uv``: ``(N, 2)`` mm; ``corners``: the loop's corners (empty for a hole's loop, tested as
    one closed chain); ``sigma``: noise standard deviation (mm). Scores are those of
    :func:`chain_dent_scores`. Of the points scoring above 1 (pairs only once no single point
    does), the one removed is the one whose removal leaves its chain smoothest (least sum of
    squared positive raw scores): a dent also bends the circles of its neighbours, so a true
    point beside a dent may score above 1 too, but removing it leaves the dent, removing the
    dent clears both."""
    loop = np.asarray(loop, dtype=np.int64)
    corners = np.asarray(corners, dtype=np.int64)
    removed: list[int] = []
    # the outline's typical gap for the knee test: taken once, before any dent is removed
    gap = float(np.median(np.linalg.norm(uv[loop] - uv[np.roll(loop, -1)], axis=1)))
    opts = dict(sigma=sigma, dent_sigma=dent_sigma, dent_rel=dent_rel,
                knee_ref=gap if len(corners) else None)

    def roughness(chain: np.ndarray) -> float:
        raw = chain_dent_scores(uv, chain, **opts)[0]
        return float(np.sum(np.clip(raw, 0.0, None) ** 2))

    while len(loop) > max(len(corners) + 1, 4):
        singles: list[tuple[np.ndarray, list[int]]] = []
        pairs: list[tuple[np.ndarray, list[int]]] = []
        for span, lo, hi in _loop_spans(loop, corners):
            beyond = uv[loop[[(span[0] - 1) % len(loop), (span[-1] + 1) % len(loop)]]]
            _, single, s2 = chain_dent_scores(uv, loop[span], beyond=beyond, **opts)
            singles += [(span, [i]) for i in np.flatnonzero(single > 1.0).tolist() if lo <= i < hi]
            pairs += [(span, [i, i + 1]) for i in np.flatnonzero(s2 > 1.0).tolist()
                      if lo <= i < hi]
        cands = singles or pairs
        if not cands:
            break
        best = min(cands, key=lambda c: roughness(np.delete(loop[c[0]], c[1])))
        span, drop = best
        gone = np.unique(span[drop])
        removed += [int(loop[g]) for g in gone]
        loop = np.delete(loop, gone)
    return loop, removed
