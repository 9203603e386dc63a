"""Planar closed polygons: signed area, point containment, crossings and gaps.

Used on a plate's loops flattened into a plane (the outline and the holes, sampled as closed
polylines). A polygon is ``(k, 2)`` float vertices, closed implicitly (the last vertex joins
the first; no repeated first vertex). Lengths are in the units of the input (mm).
"""

from __future__ import annotations

import numpy as np

from . import loops


def signed_area(poly: np.ndarray) -> float:
    """Shoelace area of a closed polygon ``(k, 2)``: positive when counter-clockwise
    (:func:`plate_recon.geometry.loops.signed_area` of the whole polygon)."""
    p = np.asarray(poly, dtype=float)
    return loops.signed_area(p, np.arange(len(p)))


def points_in_polygon(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """``(m,) bool``: which of ``points`` ``(m, 2)`` lie inside the closed polygon ``(k, 2)``
    (even-odd rule; points on an edge may go either way).

    Ray casting along +x, with the points sorted by y so that each edge meets only the points
    in its own y band: ``O((m + k) log m + crossings)`` time and memory, not ``O(m k)``.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    a = np.asarray(poly, dtype=float)
    b = np.roll(a, -1, axis=0)
    order = np.argsort(pts[:, 1], kind="stable")
    ys = pts[order, 1]
    # An edge straddles y when min(ya, yb) <= y < max(ya, yb) (half-open: vertices count once).
    lo = np.searchsorted(ys, np.minimum(a[:, 1], b[:, 1]), side="left")
    hi = np.searchsorted(ys, np.maximum(a[:, 1], b[:, 1]), side="left")
    count = hi - lo
    edge = np.repeat(np.arange(len(a)), count)
    start = np.repeat(lo - (np.cumsum(count) - count), count)
    idx = order[np.arange(int(count.sum())) + start]
    ea, eb = a[edge], b[edge]
    y = pts[idx, 1]
    x_cross = ea[:, 0] + (y - ea[:, 1]) * (eb[:, 0] - ea[:, 0]) / (eb[:, 1] - ea[:, 1])
    hits = np.bincount(idx[pts[idx, 0] < x_cross], minlength=len(pts))
    return (hits % 2) == 1


def points_in_region(points: np.ndarray, outer: np.ndarray, holes=()) -> np.ndarray:
    """``(m,) bool``: which of ``points`` ``(m, 2)`` lie inside the polygon ``outer`` and
    outside every polygon of ``holes`` (:func:`points_in_polygon` each)."""
    inside = points_in_polygon(points, outer)
    for hole in holes:
        inside &= ~points_in_polygon(points, hole)
    return inside


def _segments(poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p = np.asarray(poly, dtype=float)
    return p, np.roll(p, -1, axis=0)


def orientation(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Twice the signed area of the triangles ``o, a, b`` (``(..., 2)`` points each,
    broadcast): positive where they run counter-clockwise."""
    return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (
        b[..., 0] - o[..., 0])


def segments_cross(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray
                   ) -> np.ndarray:
    """``(...) bool``: segment ``p0 -> p1`` properly crosses ``q0 -> q1`` (``(..., 2)`` points
    each, broadcast; touching end points do not count)."""
    return ((orientation(q0, q1, p0) * orientation(q0, q1, p1) < 0)
            & (orientation(p0, p1, q0) * orientation(p0, p1, q1) < 0))


def crossing_pairs(poly_a: np.ndarray, poly_b: np.ndarray | None = None) -> np.ndarray:
    """Pairs of edges that properly cross: ``(c, 2) int`` edge indices (edge ``i`` runs from
    vertex ``i`` to ``i + 1``).

    With one polygon: its self-crossings (edges sharing a vertex are not tested). With two:
    crossings of an edge of ``poly_a`` with an edge of ``poly_b``. Touching end points do not
    count as a proper crossing; :func:`polygon_gap` measures how close loops come.
    """
    a0, a1 = _segments(poly_a)
    same = poly_b is None
    b0, b1 = (a0, a1) if same else _segments(poly_b)
    hit = segments_cross(a0[:, None], a1[:, None], b0[None], b1[None])
    if same:
        k = len(a0)
        i, j = np.indices((k, k))
        gap = (j - i) % k
        hit &= (i < j) & (gap != 1) & (gap != k - 1)
    return np.argwhere(hit)


def point_polyline_distances(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """``(m,)`` distance of each point ``(m, d)`` to the closed polygon's edges ``(k, d)``
    (any dimension ``d``: a closed 3-D polyline too)."""
    poly = np.asarray(poly, dtype=float)
    pts = np.asarray(points, dtype=float).reshape(-1, poly.shape[1])
    a, b = _segments(poly)
    ab = b - a
    ab2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    out = np.empty(len(pts))
    for start in range(0, len(pts), 256):                 # bounded memory
        p = pts[start:start + 256, None, :]
        t = np.clip(np.einsum("mkj,kj->mk", p - a, ab) / ab2, 0.0, 1.0)
        d = a + t[..., None] * ab - p
        out[start:start + 256] = np.sqrt(np.min(np.einsum("mkj,mkj->mk", d, d), axis=1))
    return out


def polygon_gap(poly_a: np.ndarray, poly_b: np.ndarray) -> float:
    """Smallest distance between the edges of two closed polygons (or closed 3-D polylines)
    that do not cross (0 when they touch); vertex-to-edge distances both ways, exact for
    non-crossing polygons."""
    return float(min(point_polyline_distances(poly_a, poly_b).min(),
                     point_polyline_distances(poly_b, poly_a).min()))
