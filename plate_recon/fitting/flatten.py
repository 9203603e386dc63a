"""Start parameters of a trimmed plate's points: the plate flattened into a plane.

A plane projection compresses a plate that turns by 85 deg across its girth by up to
``cos 42.5 deg = 0.74`` at its sides: the fairing, isotropic in the parameters, would then
not be isotropic on the plate, and the control points would crowd where the plate turns away.
Shell plates are close to developable, so a conformal flattening of the measured points is
close to an isometry: the least-squares conformal map (LSCM, Levy et al. 2002) of their
triangulation (Delaunay in the best-fit plane, triangles outside the outline or inside a hole
dropped), scaled to the triangles' edge lengths. A map that flips a triangle (a mesh too
poor to flatten) falls back to the plane projection; the surface fit's foot-point rounds
correct the rest either way. Lengths in mm.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse
import scipy.sparse.linalg
from scipy.spatial import ConvexHull, Delaunay, QhullError

from plate_recon.geometry.frames import plate_frame
from plate_recon.geometry.polygons import points_in_polygon, signed_area

#: Weight of the pull toward the plane projection, relative to the conformal energy's mean
#: diagonal: fixes the similarity the conformal energy leaves free and places points no kept
#: triangle touches, without measurably bending the map.
PROJECTION_PULL = 1e-4


def _tri_area2(uv: np.ndarray, tris: np.ndarray) -> np.ndarray:
    a, b, c = uv[tris[:, 0]], uv[tris[:, 1]], uv[tris[:, 2]]
    return (b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]


def plate_triangles(proj: np.ndarray, outer: np.ndarray, holes: list[np.ndarray]) -> np.ndarray:
    """Delaunay triangles ``(t, 3)`` of plane coordinates ``(n, 2)`` whose centroid lies inside
    the outline polygon ``outer`` (indices into ``proj``) and outside every hole polygon,
    each counter-clockwise."""
    try:
        tris = Delaunay(proj).simplices
    except QhullError:
        return np.zeros((0, 3), dtype=int)
    cent = proj[tris].mean(axis=1)
    keep = points_in_polygon(cent, proj[outer])
    for h in holes:
        keep &= ~points_in_polygon(cent, proj[h])
    tris = tris[keep]
    flip = _tri_area2(proj, tris) < 0
    tris[flip] = tris[flip][:, [0, 2, 1]]
    return tris


def conformal_flattening(points: np.ndarray, proj: np.ndarray, tris: np.ndarray) -> np.ndarray | None:
    """LSCM of a triangle mesh: ``(n, 2)`` plane coordinates, or None where the map flips a
    triangle or there are no triangles.

    Minimises ``sum_T A_T |grad u - R90 grad v|^2`` (the Cauchy-Riemann residual of the
    piecewise-linear map, each triangle in its own 3-D plane) plus ``PROJECTION_PULL`` times
    ``|uv - proj|^2``, then scales the result so that the triangles' edges keep their 3-D
    length in total.

    Args:
        points: ``(n, 3)`` mm.
        proj: ``(n, 2)`` their plane projection, mm (the orientation the map keeps).
        tris: ``(t, 3)`` counter-clockwise (in ``proj``) triangles.
    """
    n = len(points)
    if len(tris) == 0:
        return None
    p0, p1, p2 = (points[tris[:, k]] for k in range(3))
    e1 = p1 - p0
    len1 = np.linalg.norm(e1, axis=1)
    d = p2 - p0
    ex = e1 / np.maximum(len1, 1e-300)[:, None]
    x2 = np.einsum("ij,ij->i", d, ex)
    y2 = np.linalg.norm(d - x2[:, None] * ex, axis=1)
    area2 = len1 * y2                                        # twice the 3-D area
    ok = area2 > 1e-12 * max(float(np.max(area2)), 1e-300)
    tris, len1, x2, y2, area2 = tris[ok], len1[ok], x2[ok], y2[ok], area2[ok]
    if len(tris) == 0:
        return None
    # Local vertex coordinates (0,0), (len1,0), (x2,y2); gradient of the hat function of vertex
    # j is perp(x_{j+2} - x_{j+1}) / (2A), perp(a, b) = (-b, a).
    lx = np.stack([np.zeros_like(len1), len1, x2], axis=1)
    ly = np.stack([np.zeros_like(len1), np.zeros_like(len1), y2], axis=1)
    gx = -(np.roll(ly, -2, axis=1) - np.roll(ly, -1, axis=1)) / area2[:, None]
    gy = (np.roll(lx, -2, axis=1) - np.roll(lx, -1, axis=1)) / area2[:, None]
    w = np.sqrt(0.5 * area2)[:, None]
    t = len(tris)
    rows = np.repeat(np.arange(t), 3)
    cols = tris.ravel()
    # Residual 1: u_x - v_y; residual 2: u_y + v_x (unknowns: u then v).
    sp = scipy.sparse
    r1 = sp.csr_matrix((np.concatenate([(w * gx).ravel(), -(w * gy).ravel()]),
                        (np.concatenate([rows, rows]), np.concatenate([cols, cols + n]))),
                       shape=(t, 2 * n))
    r2 = sp.csr_matrix((np.concatenate([(w * gy).ravel(), (w * gx).ravel()]),
                        (np.concatenate([rows, rows]), np.concatenate([cols, cols + n]))),
                       shape=(t, 2 * n))
    a = sp.vstack([r1, r2]).tocsr()
    ata = (a.T @ a).tocsc()
    eps = PROJECTION_PULL * float(ata.diagonal().mean())
    target = np.concatenate([proj[:, 0], proj[:, 1]])
    x = scipy.sparse.linalg.spsolve(ata + eps * sp.identity(2 * n, format="csc"), eps * target)
    uv = np.stack([x[:n], x[n:]], axis=1)
    if not np.all(np.isfinite(uv)) or np.any(_tri_area2(uv, tris) <= 0):
        return None
    edges = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    len3 = np.linalg.norm(points[edges[:, 0]] - points[edges[:, 1]], axis=1).sum()
    len2 = np.linalg.norm(uv[edges[:, 0]] - uv[edges[:, 1]], axis=1).sum()
    if not len2 > 0:
        return None
    centre = uv.mean(axis=0)
    return (uv - centre) * (len3 / len2) + proj.mean(axis=0)


def min_area_rotation(uv: np.ndarray) -> np.ndarray:
    """``(2, 2)`` rotation whose axes give the smallest bounding rectangle of ``uv``
    ``(n, 2)`` (one of the convex hull's edge directions; rotating calipers)."""
    try:
        hull = uv[ConvexHull(uv).vertices]
    except QhullError:
        return np.eye(2)
    edges = np.roll(hull, -1, axis=0) - hull
    ang = np.mod(np.arctan2(edges[:, 1], edges[:, 0]), 0.5 * np.pi)
    best, best_area = np.eye(2), np.inf
    for a in ang:
        rot = np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]])
        q = hull @ rot.T
        area = float(np.prod(np.ptp(q, axis=0)))
        if area < best_area - 1e-9 * abs(best_area if np.isfinite(best_area) else 0.0):
            best, best_area = rot, area
    return best


def flatten_plate(points: np.ndarray, outer: np.ndarray, holes: list[np.ndarray]
                  ) -> tuple[np.ndarray, bool]:
    """Plane coordinates of a plate's points, mm, the outline counter-clockwise.

    Args:
        points: ``(n, 3)`` mm.
        outer: ``(k,)`` int indices of the outline in loop order.
        holes: per hole ``(h,)`` int indices of its rim in loop order.

    Returns:
        ``(uv (n, 2) mm, conformal)``: the coordinates rotated so that their bounding
        rectangle is the smallest, the outline counter-clockwise in them; ``conformal`` says
        whether the LSCM was used (False: the plane projection).
    """
    centroid, frame = plate_frame(points)
    proj = (points - centroid) @ frame[:2].T
    if signed_area(proj[outer]) < 0:
        proj[:, 0] = -proj[:, 0]                   # outline counter-clockwise in the plane
    tris = plate_triangles(proj, outer, holes)
    uv = conformal_flattening(points, proj, tris)
    conformal = uv is not None
    if uv is None:
        uv = proj
    uv = uv @ min_area_rotation(uv).T
    if signed_area(uv[outer]) < 0:                 # a rotation keeps it; guard anyway
        uv[:, 0] = -uv[:, 0]
    return uv, conformal
