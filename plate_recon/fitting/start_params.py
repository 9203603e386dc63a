"""Start parameters of a trimmed plate's points: the plate unrolled into a plane.

A plane projection compresses a plate that turns by 85 deg across its girth by up to
``cos 42.5 deg = 0.74`` at its sides: the fairing, isotropic in the parameters, would then
not be isotropic on the plate, and the control points would crowd where the plate turns away.
Shell plates are close to developable, so the measured points are unrolled by the
least-squares conformal map (:func:`plate_recon.geometry.flatten.lscm_uv`) of their
triangulation (Delaunay in the best-fit plane, the triangles outside the known outline or inside
a known hole dropped), scaled to the triangles' edge lengths: close to an isometry. A map that
turns a triangle over (a mesh too poor to unroll) falls back to the plane projection; the
surface fit's foot-point rounds correct the rest either way. Lengths in mm.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, Delaunay, QhullError

from plate_recon.geometry.flatten import lscm_uv, pca_uv
from plate_recon.geometry.polygons import points_in_region, signed_area
from plate_recon.geometry.triangulation import twice_signed_areas


def plate_triangles(proj: np.ndarray, outer: np.ndarray, holes: list[np.ndarray]) -> np.ndarray:
    """Delaunay triangles ``(t, 3)`` of plane coordinates ``(n, 2)`` whose centroid lies inside
    the outline polygon ``outer`` (indices into ``proj``) and outside every hole polygon."""
    try:
        tris = Delaunay(proj).simplices
    except QhullError:
        return np.zeros((0, 3), dtype=int)
    cent = proj[tris].mean(axis=1)
    return tris[points_in_region(cent, proj[outer], [proj[h] for h in holes])]


def min_area_rotation(uv: np.ndarray) -> np.ndarray:
    """``(2, 2)`` rotation whose axes give the smallest bounding rectangle of ``uv``
    ``(n, 2)`` (one of the convex hull's edge directions; rotating calipers)."""
    try:
        hull = uv[ConvexHull(uv).vertices]
    except QhullError:
        return np.eye(2)
    edges = np.roll(hull, -1, axis=0) - hull
    best, best_area = np.eye(2), np.inf
    for a in np.mod(np.arctan2(edges[:, 1], edges[:, 0]), 0.5 * np.pi):
        rot = np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]])
        area = float(np.prod(np.ptp(hull @ rot.T, axis=0)))
        if area < best_area:
            best, best_area = rot, area
    return best


def start_parameters(points: np.ndarray, outer: np.ndarray, holes: list[np.ndarray]
                     ) -> tuple[np.ndarray, bool]:
    """Plane coordinates of a plate's points, mm, the outline counter-clockwise.

    Args:
        points: ``(n, 3)`` mm.
        outer: ``(k,)`` int indices of the outline in loop order.
        holes: per hole ``(h,)`` int indices of its rim in loop order.

    Returns:
        ``(uv (n, 2) mm, conformal)``: the coordinates rotated so that their bounding
        rectangle is the smallest, the outline counter-clockwise in them; ``conformal`` says
        whether the LSCM unrolling was used (False: the plane projection).
    """
    proj = pca_uv(points)
    tris = plate_triangles(proj, outer, holes)
    uv, conformal = proj, False
    if len(tris):
        flat = lscm_uv(points, tris, start=proj)
        same = np.sign(twice_signed_areas(flat, tris)) == np.sign(twice_signed_areas(proj, tris))
        # Every point in a kept triangle, none turned over: else keep the projection.
        if np.all(np.isfinite(flat)) and same.all() and np.unique(tris).size == len(points):
            uv, conformal = flat, True
    uv = uv @ min_area_rotation(uv).T
    if signed_area(uv[outer]) < 0:
        uv[:, 0] = -uv[:, 0]                           # the outline counter-clockwise
    return uv, conformal
