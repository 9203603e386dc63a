"""The figures the self-checks judge: pure functions of the points and the fitted face.

Written against a face's ``poles / knots_u / knots_v`` and the point distances only, so they
hold for any number of corners; the one test that depends on how the face is bounded (is a
point inside it?) is :func:`inside_margins`, which dispatches on the fit's type so that a
trimmed face can register its own. Lengths in mm.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import singledispatch
from typing import NamedTuple

import numpy as np
import scipy.linalg
import scipy.sparse
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree
from scipy.spatial import Delaunay, QhullError, cKDTree

from plate_recon.fitting import SurfaceFit, TrimmedSurfaceFit, surface_distances
from plate_recon.fitting.loo import LeaveOneOut, interior_loo  # with the fit: it sizes nets by them
from plate_recon.fitting.trimmed import face_uv_sample
from plate_recon.geometry.bspline import (
    curve_points,
    interpolating_curve,
    natural_spline_points,
    surface_derivatives,
    surface_normals,
)
from plate_recon.geometry.frames import (
    knn,
    local_normals,
    planar_hull_area,
    plate_frame,
    sheet_normal,
)
from plate_recon.geometry.loops import turn_angles
from plate_recon.geometry.polygons import point_polyline_distances, points_in_polygon

__all__ = [
    "Bend",
    "LeaveOneOut",
    "bend_between_points",
    "one_row_across",
    "curvature_change",
    "largest_curvature",
    "cloud_gap",
    "EdgeCourses",
    "edge_courses",
    "edge_deviation",
    "edge_sagitta",
    "face_turning",
    "inside_margins",
    "interior_loo",
    "loop_geometry",
    "normal_spread_deg",
    "row_spacing",
    "widest_gap_centre",
    "widest_gaps",
    "bare_edge",
    "bare_notch",
    "shallow_notch",
    "edge_turn_radius",
]


# ------------------------------------------------------------------------------ the cloud


def cloud_gap(points: np.ndarray, *, k: int = 8) -> tuple[float, float, int]:
    """The widest gap that splits the cloud in two, against the spacing of the cloud.

    The minimum spanning tree of the ``k``-nearest-neighbour graph joins every point to the
    rest by its shortest links; where that graph falls apart, the parts are joined by their
    closest pair of points. A file holding two plates then has one link as long as the gap
    between them; one plate, even with a bay or sparse rows, none much longer than its
    spacing.

    Args:
        points: ``(n, 3)`` float mm, distinct, ``n >= 3``.

    Returns:
        ``(gap, ratio, smaller)``: the longest link (mm), its length over the spacing (the
        median link, or the spacing of an even measurement of the area of the cloud on the
        larger side of the gap where that is larger: :func:`_area_spacing`), and the number of
        points on the smaller side of it.
    """
    n = len(points)
    dist, idx = knn(points, min(k, n - 1))
    rows = np.repeat(np.arange(n), idx.shape[1])
    graph = scipy.sparse.coo_matrix((np.maximum(dist.ravel(), 1e-12), (rows, idx.ravel())),
                                    shape=(n, n)).tocsr()
    graph = graph.maximum(graph.T)
    tree = minimum_spanning_tree(graph).tocoo()
    links, a, b = list(tree.data), list(tree.row), list(tree.col)
    n_parts, part = connected_components(tree, directed=False)
    if n_parts > 1:
        # Join the parts by their closest pairs (nearest part to the largest, in turn).
        big = np.bincount(part).argmax()
        joined = part == big
        while not joined.all():
            kd = cKDTree(points[joined])
            d, j = kd.query(points[~joined])
            m = int(np.argmin(d))
            outer = np.flatnonzero(~joined)[m]
            links.append(float(d[m]))
            a.append(int(np.flatnonzero(joined)[j[m]]))
            b.append(int(outer))
            joined |= part == part[outer]
    links_arr = np.asarray(links)
    if links_arr.size == 0:
        return 0.0, 0.0, 0
    longest = int(np.argmax(links_arr))
    gap = float(links_arr[longest])
    keep = np.arange(links_arr.size) != longest
    rest = scipy.sparse.coo_matrix((np.ones(int(keep.sum())),
                                    (np.asarray(a)[keep], np.asarray(b)[keep])), shape=(n, n))
    _, comp = connected_components(rest, directed=False)
    sizes = np.bincount(comp)
    # the larger side's own area: the gap must not widen the spacing it is measured against
    spacing = max(float(np.median(links_arr)), _area_spacing(points[comp == sizes.argmax()]))
    return gap, gap / spacing if spacing > 0 else np.inf, int(sizes.min())


def _area_spacing(points: np.ndarray) -> float:
    """sqrt(area / n) (mm) of ``points`` ``(n, 3)``, the area that of their convex hull on their
    best-fitting plane: the spacing of an even measurement. Points measured along lines are
    closest along a line, so their median link is that step, a third of the distance between
    the lines or less; this spacing stays between the two."""
    try:
        area = planar_hull_area(points)
    except QhullError:  # fewer than three points, or all on one line
        return 0.0
    return float(np.sqrt(area / len(points)))


def normal_spread_deg(points: np.ndarray, *, k: int = 10) -> float:
    """The 95th percentile angle (deg) between the local normals and the plate normal.

    Each point's normal is the smallest principal axis of its ``k`` nearest neighbours
    (unsigned); the plate normal their mean: the largest principal axis of the normals'
    scatter, which the normals' signs do not change. (Not the smallest principal axis of the
    whole cloud: a long plate bent along its length, its sagitta larger than its width, has
    that axis in its own plane.) A plate, however bent, can be seen from one side: its normals
    stay within about 60 deg of the mean even on a bilge plate turning 90 deg; a sphere, a
    closed shell or a random cloud has normals in every direction, many near 90 deg.
    """
    normals = local_normals(points, int(min(k, len(points) - 1)))
    cos = np.abs(normals @ sheet_normal(normals))
    return float(np.degrees(np.arccos(np.clip(np.percentile(cos, 5), 0.0, 1.0))))


# ------------------------------------------------------------------------------- the face


@singledispatch
def inside_margins(fit, points: np.ndarray, uv: np.ndarray | None = None) -> np.ndarray:
    """Signed distance (mm) of each point's foot on the face to the face's edge: positive
    inside, about 0 on the edge, negative by how far the point lies beyond the edge.

    Dispatches on the type of ``fit``: a four-sided :class:`~plate_recon.fitting.SurfaceFit`
    is bounded by its parameter square; a trimmed face registers its own rule
    (``inside_margins.register``).

    Args:
        fit: the fitted face (local coordinates, as the points).
        points: ``(n, 3)`` float mm.
        uv: ``(n, 2)`` foot-point parameters when known (else projected).

    Returns:
        ``(n,)`` float mm.
    """
    raise TypeError(f"no inside test for a face of type {type(fit).__name__}")


def _feet(fit, points: np.ndarray, uv: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """``(points (n, 3), uv (n, 2))``: the points and their foot-point parameters on the face
    (projected when not given)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if uv is None:
        _, uv = surface_distances(fit, pts)
    return pts, np.asarray(uv, dtype=float)


@inside_margins.register
def _(fit: SurfaceFit, points: np.ndarray, uv: np.ndarray | None = None) -> np.ndarray:
    pts, uv = _feet(fit, points, uv)
    d = surface_derivatives(fit.poles, fit.knots_u, fit.knots_v, uv)
    lu = np.linalg.norm(d["Su"], axis=1)
    lv = np.linalg.norm(d["Sv"], axis=1)
    # Inside: the parameter distance to the nearest edge times the speed across it (first
    # order: exact where it matters, close to the edge).
    inside = np.minimum.reduce([uv[:, 0] * lu, (1 - uv[:, 0]) * lu, uv[:, 1] * lv,
                                (1 - uv[:, 1]) * lv])
    # Beyond: a foot clamped to an edge, the point offset outward within the tangent plane.
    r = pts - d["S"]
    n = np.cross(d["Su"], d["Sv"])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    t = r - np.einsum("ij,ij->i", r, n)[:, None] * n
    eu = d["Su"] / np.maximum(lu, 1e-300)[:, None]
    ev = d["Sv"] / np.maximum(lv, 1e-300)[:, None]
    tu, tv = np.einsum("ij,ij->i", t, eu), np.einsum("ij,ij->i", t, ev)
    eps = 1e-9
    out = np.zeros(len(pts))
    out = np.maximum(out, np.where(uv[:, 0] <= eps, -tu, 0.0))
    out = np.maximum(out, np.where(uv[:, 0] >= 1 - eps, tu, 0.0))
    out = np.maximum(out, np.where(uv[:, 1] <= eps, -tv, 0.0))
    out = np.maximum(out, np.where(uv[:, 1] >= 1 - eps, tv, 0.0))
    return np.where(out > 0, -out, inside)


@inside_margins.register
def _(fit: TrimmedSurfaceFit, points: np.ndarray, uv: np.ndarray | None = None) -> np.ndarray:
    # The trim loops in mm-scaled parameters (the domain is a near-isometric flattening of
    # the plate, fit.lengths mm across): the distance of a foot point to the nearest loop,
    # positive inside the face, negative outside the outline or inside a hole.
    pts, uv = _feet(fit, points, uv)
    scale = np.asarray(fit.lengths, dtype=float)
    dist = np.min([point_polyline_distances(uv * scale, loop * scale)
                   for loop in fit.loops_uv()], axis=0)
    return np.where(fit.contains_uv(uv), dist, -dist)


def face_turning(fit, *, grid: int = 15) -> tuple[float, float]:
    """How the face bends: ``(turn_deg, fold)``.

    ``turn_deg``: the largest angle (deg) between the face normal on a ``grid x grid`` sample
    and the mean normal. ``fold``: the smallest ``|Su x Sv|`` over the sample against its
    median, signed by the normal's side (below 0 the face folds over itself; near 0 it is
    pinched).
    """
    uv = face_uv_sample(fit, grid)
    d = surface_derivatives(fit.poles, fit.knots_u, fit.knots_v, uv)
    n = np.cross(d["Su"], d["Sv"])
    area = np.linalg.norm(n, axis=1)
    mean = n.sum(axis=0)
    mean /= max(np.linalg.norm(mean), 1e-300)
    cos = (n @ mean) / np.maximum(area, 1e-300)
    turn = float(np.degrees(np.arccos(np.clip(cos.min(), -1.0, 1.0))))
    med = float(np.median(area))
    signed = np.where(cos < 0, -area, area)
    fold = float(signed.min() / med) if med > 0 else 0.0
    return turn, fold


def loop_geometry(points: np.ndarray, loop: np.ndarray, corners: np.ndarray
                  ) -> tuple[float, np.ndarray, bool]:
    """The rim loop in the plate plane: ``(longest_step, corner_angles_deg, simple)``.

    ``longest_step``: the longest step of the loop (mm). ``corner_angles_deg``: at each corner
    the interior angle between the loop's directions to points about a tenth of the way
    along each adjacent chain (deg, < 180 convex). ``simple``: the loop does not cross
    itself.
    """
    centroid, frame = plate_frame(points)
    xy = (points[loop] - centroid) @ frame[:2].T
    steps = np.linalg.norm(np.roll(xy, -1, axis=0) - xy, axis=1)
    k = len(loop)
    pos = {int(p): i for i, p in enumerate(loop)}
    where = np.array([pos[int(c)] for c in corners])
    gaps = np.diff(np.append(where, where[0] + k))
    angles = []
    for j, i in enumerate(where):
        reach_f = max(1, int(round(0.2 * gaps[j])))
        reach_b = max(1, int(round(0.2 * gaps[j - 1])))
        a = xy[(i + reach_f) % k] - xy[i]
        b = xy[(i - reach_b) % k] - xy[i]
        ang = np.degrees(turn_angles(a, b))        # loop is counter-clockwise
        angles.append(ang % 360.0)
    return float(steps.max()), np.array(angles), _is_simple(xy)


def _is_simple(xy: np.ndarray) -> bool:
    """True when the closed polygon ``(k, 2)`` has no two non-adjacent edges crossing."""
    k = len(xy)
    if k < 4:
        return True
    a, b = xy, np.roll(xy, -1, axis=0)
    i, j = np.triu_indices(k, 2)
    keep = ~((i == 0) & (j == k - 1))
    i, j = i[keep], j[keep]

    def orient(p, q, r):
        return np.sign((q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1])
                       - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0]))

    o1 = orient(a[i], b[i], a[j])
    o2 = orient(a[i], b[i], b[j])
    o3 = orient(a[j], b[j], a[i])
    o4 = orient(a[j], b[j], b[i])
    return not bool(np.any((o1 * o2 < 0) & (o3 * o4 < 0)))


# ------------------------------------------------------------------ references between points


def _near_polyline_distance(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Distance (mm) of each point ``(m, 3)`` to a densely sampled polyline ``(q, 3)``: exact
    on the two segments at the nearest vertex (enough where the points lie within a few
    sample steps of the line, as here)."""
    _, j = cKDTree(line).query(points)
    best = np.full(len(points), np.inf)
    for lo in (j - 1, j):
        lo = np.clip(lo, 0, len(line) - 2)
        a, ab = line[lo], line[lo + 1] - line[lo]
        t = np.clip(np.einsum("ij,ij->i", points - a, ab) /
                    np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(a + t[:, None] * ab - points, axis=1))
    return best


@singledispatch
def edge_deviation(fit, chains_xyz: Sequence[np.ndarray], *, per_segment: int = 12) -> np.ndarray:
    """How far each edge of the face strays from the smoothest curve through its points.

    The reference for edge ``i`` is the C2 cubic spline interpolating its chain of boundary
    points (chord-length parameters, not-a-knot ends): between two measured points it is
    the least-bending continuation, so a face edge that bulges or cuts in between its points
    (an overfitted edge on unevenly spaced points) is seen even though it passes through
    every point. Both curves are sampled densely; the figure is the larger of the two
    one-sided distances (face edge to reference, reference to face edge).

    Dispatches on the type of ``fit`` (a trimmed face registers how its edges map to the
    chains); a four-sided :class:`~plate_recon.fitting.SurfaceFit` has edge ``i`` on chain
    ``i`` (``v=0, u=1, v=1, u=0``; chains 2 and 3 run against their edges).

    Returns:
        ``(k,)`` float mm, one per chain.
    """
    raise TypeError(f"no edge test for a face of type {type(fit).__name__}")


@edge_deviation.register
def _(fit: SurfaceFit, chains_xyz: Sequence[np.ndarray], *, per_segment: int = 6) -> np.ndarray:
    out = []
    s = np.linspace(0.0, 1.0, 101)
    z, o = np.zeros_like(s), np.ones_like(s)
    edges = ((s, z), (o, s), (s, o), (z, s))
    for i, chain in enumerate(chains_xyz):
        # The C2 interpolating cubic (not-a-knot ends; a parabola through three points).
        ref_xyz = _chain_reference(chain if i < 2 else chain[::-1], per_segment)
        if ref_xyz is None:
            out.append(0.0)
            continue
        face_xyz = fit.evaluate(np.column_stack(edges[i]))
        a = _near_polyline_distance(face_xyz, ref_xyz).max()
        b = _near_polyline_distance(ref_xyz, face_xyz).max()
        out.append(float(max(a, b)))
    return np.asarray(out)


def _chain_spline(chain: np.ndarray) -> tuple[np.ndarray, np.ndarray, tuple] | None:
    """The smoothest curve through a chain's points: the C2 interpolating cubic (chord-length
    parameters in mm, not-a-knot ends; a parabola through three points), as ``(seg, t,
    (control_points, knots, degree))`` with ``seg`` ``(k - 1,)`` the chords and ``t``
    ``(k,)`` the parameters; None for a chain of fewer than 3 points or with coinciding
    neighbours (a straight edge). Shared by :func:`edge_deviation` and :func:`edge_courses`,
    which judge the face's edge and the edge's course against the same curve."""
    pts = np.asarray(chain, dtype=float)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    if len(pts) < 3 or not np.all(seg > 0):
        return None
    t = np.concatenate([[0.0], np.cumsum(seg)])
    return seg, t, interpolating_curve(t, pts)


def _chain_reference(chain: np.ndarray, per_segment: int) -> np.ndarray | None:
    """The C2 interpolating cubic through a chain (:func:`_chain_spline`), sampled; None for
    a chain too short to have one."""
    spline = _chain_spline(chain)
    if spline is None:
        return None
    seg, t, (ctrl, knots, degree) = spline
    return curve_points(ctrl, knots, np.linspace(0.0, t[-1], per_segment * len(seg) + 1),
                        degree=degree)


@edge_deviation.register
def _(fit: TrimmedSurfaceFit, chains_xyz: Sequence[np.ndarray], *, per_segment: int = 6
      ) -> np.ndarray:
    # Each chain's edge is the trim curve whose ends lie on the chain's corners (the
    # orientation may have reversed the curves' order and sense).
    edges = [fit.evaluate(c.sample(32)) for c in fit.outer]
    ends = np.array([[e[0], e[-1]] for e in edges])
    out = []
    for chain in chains_xyz:
        ref_xyz = _chain_reference(chain, per_segment)
        if ref_xyz is None:
            out.append(0.0)
            continue
        a, b = np.asarray(chain[0], float), np.asarray(chain[-1], float)
        gap = np.minimum(np.linalg.norm(ends[:, 0] - a, axis=1) + np.linalg.norm(ends[:, 1] - b, axis=1),
                         np.linalg.norm(ends[:, 0] - b, axis=1) + np.linalg.norm(ends[:, 1] - a, axis=1))
        face_xyz = edges[int(np.argmin(gap))]
        out.append(float(max(_near_polyline_distance(face_xyz, ref_xyz).max(),
                             _near_polyline_distance(ref_xyz, face_xyz).max())))
    return np.asarray(out)


class Bend(NamedTuple):
    """How a face bends between neighbouring points (:func:`bend_between_points`).

    Attributes:
        sagitta: ``kappa gap^2 / 8`` (mm): how far the face curves away from a chord between
            two neighbouring points.
        kappa: the 90th percentile of the face's largest principal curvature (1/mm).
        gap: the wider gaps between points (mm).
        change: the 90th percentile of how fast that curvature changes along the face
            (1/mm per mm).
    """

    sagitta: float
    kappa: float
    gap: float
    change: float

    @property
    def change_over_gap(self) -> float:
        """``change gap^3`` (mm): the scale of how far the change of the face's curvature
        alone carries it, over one gap, away from a bend of constant curvature through two
        neighbouring points."""
        return self.change * self.gap ** 3


def largest_curvature(fit, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The face's largest principal curvature (absolute, 1/mm) at ``uv`` ``(m, 2)``, and
    ``(m, 2)`` the lengths of its parameter derivatives there (mm per unit parameter)."""
    d = surface_derivatives(fit.poles, fit.knots_u, fit.knots_v, uv)
    n = np.cross(d["Su"], d["Sv"])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    e, f, gg = (np.einsum("ij,ij->i", a, b) for a, b in ((d["Su"], d["Su"]), (d["Su"], d["Sv"]),
                                                        (d["Sv"], d["Sv"])))
    l_, m_, n_ = (np.einsum("ij,ij->i", d[k], n) for k in ("Suu", "Suv", "Svv"))
    det = np.maximum(e * gg - f * f, 1e-300)
    mean = (e * n_ - 2 * f * m_ + gg * l_) / (2 * det)
    gauss = (l_ * n_ - m_ * m_) / det
    k1 = np.abs(mean) + np.sqrt(np.maximum(mean * mean - gauss, 0.0))
    return k1, np.sqrt(np.column_stack([e, gg]))


def curvature_change(fit, uv: np.ndarray, *, step: float = 1e-3) -> np.ndarray:
    """``(m,)`` how fast the face's largest principal curvature changes along it at ``uv``
    ``(m, 2)`` (1/mm per mm): the length of its gradient, by central differences of ``step``
    in each parameter over the arc length they span (the samples kept ``step`` inside the
    parameter square)."""
    uv = np.clip(np.asarray(uv, dtype=float).reshape(-1, 2), step, 1.0 - step)
    shifts = step * np.array([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]])
    # the five samples in one evaluation of the surface (its cost is per call, not per point)
    k1, speed = largest_curvature(fit, (uv[None] + shifts[:, None]).reshape(-1, 2))
    k1, speed = k1.reshape(5, -1), speed.reshape(5, -1, 2)[0]
    slopes = [(k1[1 + 2 * axis] - k1[2 + 2 * axis]) / np.maximum(2.0 * step * speed[:, axis], 1e-300)
              for axis in range(2)]
    return np.hypot(*slopes)


def one_row_across(fit, band: float) -> bool:
    """Whether the interior points of a four-sided face (a Coons fit: ``fit.uv`` ``(n, 2)``
    parameters on the unit square, interior after ``fit.n_rim``) lie on one row across it in
    one parameter direction: their parameters in it spread over at most ``band`` x the
    distance from their band to the nearer edge. With the two edges that is three rows
    across, which show how the face bends there but not how that bend changes. False for a
    trimmed face (its parameters do not end at its edges) and for a plate without interior
    points."""
    if isinstance(fit, TrimmedSurfaceFit):
        return False
    inner = np.asarray(fit.uv, dtype=float)[fit.n_rim:]
    if not len(inner):
        return False
    low, high = inner.min(axis=0), inner.max(axis=0)
    to_edge = np.minimum(low, 1.0 - high)
    return bool(np.any((to_edge > 0.0) & (high - low <= band * to_edge)))


def bend_between_points(fit, points: np.ndarray, loop: np.ndarray | None = None, *,
                        grid: int = 15) -> Bend:
    """How much the face bends, and how fast its bend changes, between neighbouring points.

    On a ``grid x grid`` sample of the face: ``kappa``, the 90th percentile of its largest
    principal curvature (1/mm), and ``change``, of how fast that curvature changes
    (:func:`curvature_change`); ``gap``: the 90th percentile over the points of the mean
    distance to their 4 nearest neighbours, or (given the rim ``loop``) of the widest empty
    circles between the points (:func:`widest_gaps`: the gaps between rows), whichever is
    larger (mm, the wider gaps between points). The points fix the face at themselves;
    between them its shape is the fit's continuation, and the more it bends there, and the
    more that bend changes, the less the points pin it (a sparse bilge plate bends tens of mm
    between its points, a flat or densely measured plate almost nothing; a cylinder's bend is
    the same everywhere, a bilge turning into the flat side changes it).
    """
    uv = face_uv_sample(fit, grid)
    kappa = float(np.percentile(largest_curvature(fit, uv)[0], 90))
    change = float(np.percentile(curvature_change(fit, uv), 90))
    pts = np.asarray(points, dtype=float)
    k = int(min(4, len(pts) - 1))
    dist = cKDTree(pts).query(pts, k=k + 1)[0][:, 1:]
    gap = float(np.percentile(dist.mean(axis=1), 90))
    if loop is not None:
        gap = max(gap, widest_gaps(pts, loop))
    return Bend(kappa * gap * gap / 8.0, kappa, gap, change)


def edge_sagitta(chains_xyz: Sequence[np.ndarray], *, per_segment: int = 8) -> tuple[float, int]:
    """How far the smoothest curve through an edge's points bows away from the straight line
    between two neighbouring points: ``(sagitta_mm, chain)`` of the worst segment
    (:func:`edge_courses`; ``(0.0, -1)`` where no chain has three points).

    Between two measured points an edge may run straight (a corner at each point) or
    smoothly curved (the C2 spline through its points); where the two differ by more than
    the tolerance the points cannot tell the face's edge: a blunt corner missed in a sparse
    edge, or a curved edge measured too sparsely. Densely measured edges bow little between
    neighbours however curved they are.
    """
    return worst_edge(edge_courses(chains_xyz, per_segment=per_segment).bow)


def worst_edge(figures: np.ndarray) -> tuple[float, int]:
    """``(figure, chain)`` of the largest of a ``(k,)`` per-chain figure (mm; the bows of
    :func:`edge_courses`, or an estimate made of them), ``(0.0, -1)`` where every one is 0."""
    if not figures.size or not figures.max() > 0:
        return 0.0, -1
    where = int(np.argmax(figures))
    return float(figures[where]), where


class EdgeCourses(NamedTuple):
    """How the smoothest curve through an edge's points runs between them, one figure per
    chain (:func:`edge_courses`).

    Attributes:
        bow: ``(k,)`` mm, the largest bow of the curve from the chord between two
            neighbouring points (the second-order term: the edge's bend).
        change: ``(k,)`` mm, the largest ``|C'''| h^3`` over its segments (``h`` the
            segment's chord, ``C'''`` the third derivative by arc length there): how far
            the change of the bend alone carries the curve over one segment. Points placed
            on a bend show it; they do not show the bend changing between them (an
            S-shaped butt, an edge that tightens towards a corner).
        ends: ``(k,)`` mm, how far the curve and the natural cubic spline through the same
            points part (most in the segments next to the corners): the two smoothest ways
            to run an edge into its corners, on the bend of the points before them or
            unbent. Nothing beyond a corner says which, and the segment next to a corner is
            where edges run furthest from the true one (0 for a chain of fewer than 4
            points).
    """

    bow: np.ndarray
    change: np.ndarray
    ends: np.ndarray
    segments: tuple[np.ndarray, ...] = ()
    """Per chain ``(k_i - 1, 3)`` mm: the bow, change and ends figures of each segment (the
    figures above are their largest); zeros where the chain has no curve."""
    middles: tuple[np.ndarray, ...] = ()
    """Per chain ``(k_i - 1, 3)`` mm: the curve's point halfway along each segment (the
    chord's middle where the chain has no curve): where a point measured would pin it."""


def edge_courses(chains_xyz: Sequence[np.ndarray], *, per_segment: int = 8) -> EdgeCourses:
    """:class:`EdgeCourses` of the C2 interpolating cubic through each chain's points
    (:func:`_chain_spline`, the curve :func:`edge_deviation` measures the face's edges
    against): all 0 for a chain of fewer than 3 points or with coinciding neighbours (a
    straight edge), and the change and the ends 0 for one of 3 (a parabola)."""
    bow, change, ends = (np.zeros(len(chains_xyz)) for _ in range(3))
    segments, middles = [], []
    f = np.linspace(0.0, 1.0, per_segment + 1)[1:-1]
    for i, chain in enumerate(chains_xyz):
        pts = np.asarray(chain, dtype=float)
        figures = np.zeros((max(len(pts) - 1, 0), 3))
        segments.append(figures)
        middles.append(0.5 * (pts[:-1] + pts[1:]))
        spline = _chain_spline(chain)
        if spline is None:
            continue
        seg, t, (ctrl, knots, degree) = spline
        s = (t[:-1, None] + f[None, :] * seg[:, None]).ravel()
        chord = (pts[:-1, None, :] + f[None, :, None] * (pts[1:] - pts[:-1])[:, None, :]).reshape(-1, 3)
        # points and third derivatives in one evaluation (C''' is constant on each cubic
        # piece, so any sample of a segment gives its value)
        curve = curve_points(ctrl, knots, s, degree=degree, derivatives=degree)
        figures[:, 0] = np.linalg.norm(curve[0] - chord, axis=1).reshape(len(seg), -1).max(axis=1)
        middles[-1] = curve_points(ctrl, knots, t[:-1] + 0.5 * seg, degree=degree)
        if degree == 3:
            jerk = np.linalg.norm(curve[3], axis=1).reshape(len(seg), -1).max(axis=1)
            figures[:, 1] = jerk * seg ** 3
            figures[:, 2] = np.linalg.norm(natural_spline_points(t, pts, s) - curve[0],
                                           axis=1).reshape(len(seg), -1).max(axis=1)
        bow[i], change[i], ends[i] = figures.max(axis=0)
    return EdgeCourses(bow, change, ends, tuple(segments), tuple(middles))


def edge_turn_radius(fit, chains_xyz: Sequence[np.ndarray], *, per_segment: int = 8) -> float:
    """The tightest radius (mm) at which the plate's measured edges turn within its surface:
    over the chains of three or more points, the smallest of ``1 / median |kappa_g|``, the
    geodesic curvature of the smoothest curve through a chain's points (:func:`_chain_spline`,
    its curvature less the part along the face's normal), sampled ``per_segment`` times a
    segment; ``inf`` where no chain bends within the face. A plate whose edges were cut along
    curves of the plate, or along lines that the forming bent, turns its edges so; an edge
    measured only at its corners may turn as much (:func:`bare_edge`).

    Args:
        fit: the face (``poles``, ``knots_u``, ``knots_v``), in the chains' frame.
        chains_xyz: ``(k_i, 3)`` float mm per chain, corner to corner.
    """
    f = np.arange(per_segment) / per_segment
    curves = []                                   # (points, C', C'') of each chain's curve
    for chain in chains_xyz:
        spline = _chain_spline(chain)
        if spline is None:
            continue
        seg, t, (ctrl, knots, degree) = spline
        s = np.append((t[:-1, None] + f[None, :] * seg[:, None]).ravel(), t[-1])
        curves.append(curve_points(ctrl, knots, s, degree=degree, derivatives=2)[:3])
    if not curves:
        return np.inf
    # one projection for every chain's samples: its search of the face is the costly part
    uv = surface_distances(fit, np.vstack([c[0] for c in curves]))[1]
    normals = np.split(surface_normals(fit.poles, fit.knots_u, fit.knots_v, uv),
                       np.cumsum([len(c[0]) for c in curves])[:-1])
    radius = np.inf
    for (_, d1, d2), normal in zip(curves, normals):
        speed2 = np.einsum("ij,ij->i", d1, d1)
        tangent = d1 / np.sqrt(speed2)[:, None]
        curvature = (d2 - np.einsum("ij,ij->i", d2, tangent)[:, None] * tangent) / speed2[:, None]
        geodesic = curvature - np.einsum("ij,ij->i", curvature, normal)[:, None] * normal
        kappa = float(np.median(np.linalg.norm(geodesic, axis=1)))
        if kappa > 0.0:
            radius = min(radius, 1.0 / kappa)
    return float(radius)


def bare_edge(chains_xyz: Sequence[np.ndarray]) -> tuple[float, int]:
    """The longest edge measured only at its two corners: ``(length_mm, chain)``, ``(0.0, -1)``
    when every edge has a point between its corners. Between the two the points say nothing
    of the edge's course: the face takes it straight."""
    worst, where = 0.0, -1
    for i, chain in enumerate(chains_xyz):
        pts = np.asarray(chain, dtype=float)
        if len(pts) == 2:
            length = float(np.linalg.norm(pts[1] - pts[0]))
            if length > worst:
                worst, where = length, i
    return worst, where


def _bare_notches(points: np.ndarray, chains: Sequence[np.ndarray], angles_deg: np.ndarray
                  ) -> list[tuple[int, float, float]]:
    """The notches measured only at their corners, as ``(corner, width_mm, depth_mm)``: two
    neighbouring concave corners (interior angle above 180 deg, :func:`loop_geometry`) whose
    chain between them (the bottom) and the chains leading to them from the outline (the
    sides) hold only their corners. ``corner``: the position (in ``chains`` order) of the first
    of the two concave corners, whose chain is the bottom; ``width``: the bottom's length;
    ``depth``: the sides' mean length."""
    k = len(chains)
    concave = np.asarray(angles_deg) > 180.0
    bare = np.array([len(c) == 2 for c in chains])

    def length(chain: np.ndarray) -> float:
        return float(np.linalg.norm(points[chain[-1]] - points[chain[0]]))

    return [(j, length(chains[j]), 0.5 * (length(chains[j - 1]) + length(chains[(j + 1) % k])))
            for j in range(k)
            if concave[j] and concave[(j + 1) % k] and bare[j - 1] and bare[j] and bare[(j + 1) % k]]


def bare_notch(points: np.ndarray, chains: Sequence[np.ndarray], angles_deg: np.ndarray
               ) -> tuple[float, int]:
    """The narrowest notch measured only at its corners (:func:`_bare_notches`): ``(width_mm,
    corner)``, ``(0.0, -1)`` where there is none."""
    notches = _bare_notches(points, chains, angles_deg)
    if not notches:
        return 0.0, -1
    corner, width, _ = min(notches, key=lambda n: n[1])
    return width, corner


def shallow_notch(points: np.ndarray, chains: Sequence[np.ndarray], angles_deg: np.ndarray
                  ) -> tuple[float, int]:
    """The shallowest notch measured only at its corners (:func:`_bare_notches`), its depth
    over its width: ``(depth / width, corner)``, ``(0.0, -1)`` where there is none."""
    notches = [n for n in _bare_notches(points, chains, angles_deg) if n[1] > 0.0]
    if not notches:
        return 0.0, -1
    corner, width, depth = min(notches, key=lambda n: n[2] / n[1])
    return depth / width, corner


def _inside_triangles(points: np.ndarray, loop: np.ndarray) -> tuple | None:
    """The Delaunay triangles of the points in the plate plane whose centroids lie inside the
    rim loop: their corners ``a, b, c``, each ``(t, 2)`` mm, their edge lengths ``(t, 3)``
    mm (opposite ``a``, ``b``, ``c``), and the plane's ``(centroid (3,), frame (3, 3))``
    (:func:`~plate_recon.geometry.frames.plate_frame`) that lifts them back; None where
    there are none."""
    centroid, frame = plate_frame(points)
    xy = (points - centroid) @ frame[:2].T
    try:
        tri = Delaunay(xy)
    except Exception:  # noqa: BLE001 - degenerate projection
        return None
    a, b, c = (xy[tri.simplices[:, j]] for j in range(3))
    inside = points_in_polygon((a + b + c) / 3.0, xy[loop])
    if not inside.any():
        return None
    a, b, c = a[inside], b[inside], c[inside]
    lengths = np.stack([np.linalg.norm(p - q, axis=1) for p, q in ((b, c), (c, a), (a, b))], axis=1)
    return a, b, c, lengths, (centroid, frame)


def widest_gaps(points: np.ndarray, loop: np.ndarray) -> float:
    """The 90th percentile diameter (mm) of the empty circles between the points inside the
    rim: circumcircles of the Delaunay triangles (plate plane) whose centroids lie inside
    the rim loop, a sliver's capped by its longest edge. Rows of points measured along
    frames leave gaps between the rows that the distance to the nearest neighbours (all in
    the same row) does not see."""
    inside = _inside_triangles(points, loop)
    if inside is None:
        return 0.0
    return float(2.0 * np.percentile(_gap_radii(*inside[:4]), 90))


def _gap_radii(a: np.ndarray, b: np.ndarray, c: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """``(t,)`` mm: the triangles' circumradii, a sliver's capped by half its longest edge."""
    la, lb, lc = lengths.T
    area2 = np.abs((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))
    return np.minimum(la * lb * lc / np.maximum(2.0 * area2, 1e-300), 0.5 * lengths.max(axis=1))


def widest_gap_centre(points: np.ndarray, loop: np.ndarray) -> np.ndarray | None:
    """``(3,)`` mm on the plate plane: the centre of the widest empty circle between the
    points inside the rim (:func:`widest_gaps`; a sliver's: the middle of its longest edge),
    where one point more pins the face most; None where no triangle lies inside the rim."""
    inside = _inside_triangles(points, loop)
    if inside is None:
        return None
    a, b, c, lengths, (centroid, frame) = inside
    radii = _gap_radii(a, b, c, lengths)
    k = int(np.argmax(radii))
    corners = np.stack([a[k], b[k], c[k]])
    longest = int(np.argmax(lengths[k]))
    if radii[k] < 0.5 * lengths[k, longest]:            # a proper circumcircle
        d = corners[1:] - corners[0]
        rhs = 0.5 * np.einsum("ij,ij->i", d, d)
        xy = corners[0] + np.linalg.solve(d, rhs)
    else:                                              # the sliver's longest edge, halved
        xy = 0.5 * (corners[(longest + 1) % 3] + corners[(longest + 2) % 3])
    return centroid + xy @ frame[:2]


def row_spacing(points: np.ndarray, loop: np.ndarray) -> float:
    """The points' spacing in their coarser direction (mm): the median longest edge of the
    Delaunay triangles inside the rim over sqrt(2), the spacing of a square grid with such
    diagonals. About the nearest-neighbour spacing on an evenly measured plate; on a plate
    measured line by line, three times finer along the lines than across, about 2.2 times
    it (0.0 where no triangle lies inside the rim)."""
    inside = _inside_triangles(points, loop)
    if inside is None:
        return 0.0
    return float(np.median(inside[3].max(axis=1)) / np.sqrt(2.0))
