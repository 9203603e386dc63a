"""Shared geometry helpers of the index and the boundary classifiers.

Neighbour search (cKDTree, never an n x n array), batched local tangent planes (PCA) and
projection of neighbourhoods onto them. All lengths are in the units of the input (mm).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from plate_recon.errors import InputError

# A cloud whose second principal extent is below this fraction of the first is a line.
_COLLINEAR_REL = 1e-9


def as_points(points: np.ndarray, *, min_points: int = 4) -> np.ndarray:
    """Check and convert a point array.

    Args:
        points: ``(n, 3)`` float coordinates (mm).
        min_points: fewest points accepted.

    Returns:
        ``(n, 3)`` float64 copy-free view where possible.

    Raises:
        InputError: wrong shape, non-finite values or fewer than ``min_points`` points.
    """
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise InputError(f"points must be an (n, 3) array, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise InputError("points contain NaN or infinite coordinates")
    if len(p) < min_points:
        raise InputError(f"need at least {min_points} points, got {len(p)}")
    return p


def principal_frame(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """PCA frame of a cloud.

    Args:
        points: ``(n, 3)`` float (mm).

    Returns:
        ``(centroid (3,), axes (3, 3), extents (3,))``: rows of ``axes`` are the principal
        directions by decreasing spread, the last row is the normal of the plane that
        maximises the projected area; ``extents`` are the singular values. Except for a
        plate bent along its length further than it is wide, whose thinnest axis lies in the
        plate: its normal is then the mean of its local normals (:func:`sheet_normal`), the
        first axis the largest one made square to it, and ``extents`` the root sum of
        squares of the points along the three.

    Raises:
        InputError: the points are (numerically) all equal or collinear.
    """
    centroid = points.mean(axis=0)
    _, sv, vt = np.linalg.svd(points - centroid, full_matrices=False)
    if sv[0] <= 0.0 or sv[1] <= _COLLINEAR_REL * sv[0]:
        raise InputError(
            "points are degenerate (all equal or collinear): no plane to project them on"
        )
    if sv[2] > _THICK_REL * sv[1] and len(points) > _SHEET_NEIGHBOURS:
        normal = sheet_normal(local_normals(points, _SHEET_NEIGHBOURS))
        if abs(normal @ vt[2]) < _EDGE_ON_COS:
            # a long plate bent along its length further than it is wide: its cloud's
            # thinnest axis lies in the plate; the local normals' mean is the plate's normal
            e1 = vt[0] - (vt[0] @ normal) * normal
            e1 /= np.linalg.norm(e1)
            vt = np.vstack([e1, np.cross(normal, e1), normal])
            sv = np.linalg.norm((points - centroid) @ vt.T, axis=0)
    return centroid, vt, sv


#: principal_frame looks at the local normals only when the cloud's thinnest extent is more
#: than this fraction of its middle one (a flat or gently curved plate is far thinner) ...
_THICK_REL = 0.3
#: ... and takes their mean for the normal when it is more than acos(_EDGE_ON_COS) = 60 deg
#: from the cloud's thinnest axis: the plane of the cloud's two largest axes then sees the
#: plate edge-on.
_EDGE_ON_COS = 0.5
#: Neighbours of each point for its local normal (sheet_normal).
_SHEET_NEIGHBOURS = 10


def local_normals(points: np.ndarray, k: int) -> np.ndarray:
    """``(n, 3)`` unit normals, unsigned: the smallest principal axis of each point with its
    ``k`` nearest neighbours (``points`` ``(n, 3)`` mm)."""
    p = np.asarray(points, dtype=float)
    _, idx = knn(p, k)
    return local_frames(np.concatenate([p[:, None, :], p[idx]], axis=1))[:, 2]


def sheet_normal(normals: np.ndarray) -> np.ndarray:
    """The mean ``(3,)`` of unsigned unit normals ``(n, 3)``: the largest principal axis of
    their scatter, which their signs do not change."""
    return np.linalg.eigh(normals.T @ normals)[1][:, -1]


def knn(points: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``k`` nearest other points of every point.

    Args:
        points: ``(n, 3)`` float (mm).
        k: neighbours wanted; clipped to ``n - 1``.

    Returns:
        ``(dist (n, k) float mm, idx (n, k) int)`` sorted by distance, the point itself
        excluded (duplicates of it may appear at distance 0).
    """
    n = len(points)
    k = int(min(k, n - 1))
    dist, idx = cKDTree(points).query(points, k=k + 1)
    # Column 0 is normally the point itself; when exact duplicates exist the query may put
    # a duplicate first, so drop the entry equal to the query index (or the last column).
    own = idx == np.arange(n)[:, None]
    has_own = own.any(axis=1)
    own[~has_own, -1] = True
    keep = ~own
    return dist[keep].reshape(n, k), idx[keep].reshape(n, k)


def local_frames(neigh_xyz: np.ndarray) -> np.ndarray:
    """Batched PCA tangent frames.

    Args:
        neigh_xyz: ``(n, m, 3)`` float, m points of each neighbourhood (mm).

    Returns:
        ``(n, 3, 3)`` float: for each neighbourhood the rows are the two tangent directions
        (largest spread first) and the normal (smallest principal axis).
    """
    centred = neigh_xyz - neigh_xyz.mean(axis=1, keepdims=True)
    cov = np.einsum("nmi,nmj->nij", centred, centred)
    _, vecs = np.linalg.eigh(cov)  # ascending eigenvalues, eigenvectors in columns
    return np.ascontiguousarray(np.transpose(vecs[:, :, ::-1], (0, 2, 1)))


def project_neighbourhoods(
    centres: np.ndarray, neigh_xyz: np.ndarray, *, include_self: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Project every neighbourhood onto its own PCA plane, the centre point at the origin.

    Args:
        centres: ``(n, 3)`` float, the points whose neighbourhoods these are (mm).
        neigh_xyz: ``(n, k, 3)`` float, their neighbours (mm).
        include_self: fit the plane to the point and its neighbours (True) or to the
            neighbours only.

    Returns:
        ``(uv (n, k, 2) float mm, normals (n, 3) float)``: planar coordinates of the
        neighbours relative to the projected centre point, and the unit plane normals.
    """
    centre = centres[:, None, :]
    fit = np.concatenate([centre, neigh_xyz], axis=1) if include_self else neigh_xyz
    frames = local_frames(fit)
    uv = np.einsum("nkj,nij->nki", neigh_xyz - centre, frames[:, :2, :])
    return uv, frames[:, 2, :]


def point_spacing(points: np.ndarray) -> float:
    """Median distance (mm) from each point to its nearest distinct neighbour.

    Coincident points are ignored, so the spacing of a cloud with duplicates is that of its
    distinct points. Returns 0.0 when all points coincide.
    """
    points = np.asarray(points, dtype=float)
    if len(points) < 2:
        return 0.0
    tree = cKDTree(points)
    k = min(len(points), 8)
    dist, _ = tree.query(points, k=k)
    dist = np.where(dist > 0, dist, np.inf)[:, 1:]
    nearest = dist.min(axis=1)
    nearest = nearest[np.isfinite(nearest)]
    return float(np.median(nearest)) if len(nearest) else 0.0


def noise_sigma(points: np.ndarray, *, k: int = 12) -> float:
    """Robust estimate of the measurement noise (standard deviation, mm) of a smooth plate.

    Every point's height over its local tangent plane is predicted by a quadric fitted to its
    ``k`` nearest neighbours (the point itself left out); the prediction error of a point
    has variance ``sigma^2 (1 + leverage)``, so the median absolute error, scaled by 1.4826
    and by that factor, estimates sigma. Isotropic noise has the same sigma in the plane (where
    the boundary tests need it) as across it (where it is measured here), and the height of a
    smooth plate is almost exactly quadric over a couple of spacings, so a noise-free plate gives
    a small fraction of the noise levels that matter (about 0.1 mm on hull plates).

    Args:
        points: ``(n, 3)`` float (mm), n >= 8.
        k: neighbours per quadric fit (clipped to n - 1, at least 7 needed).

    Returns:
        sigma in mm (0.0 when there are too few points to tell).
    """
    p = as_points(points, min_points=4)
    k = int(min(k, len(p) - 1))
    if k < 7:
        return 0.0
    _, idx = knn(p, k)
    nb = p[idx]
    frames = local_frames(np.concatenate([p[:, None, :], nb], axis=1))
    rel = nb - p[:, None, :]
    u = np.einsum("nkj,nj->nk", rel, frames[:, 0])
    v = np.einsum("nkj,nj->nk", rel, frames[:, 1])
    h = np.einsum("nkj,nj->nk", rel, frames[:, 2])
    scale = np.sqrt(np.mean(u**2 + v**2, axis=1, keepdims=True))
    scale = np.where(scale > 0, scale, 1.0)
    u, v = u / scale, v / scale  # unit-size neighbourhoods for conditioning
    x = np.stack([np.ones_like(u), u, v, u * u, u * v, v * v], axis=2)  # (n, k, 6)
    xtx = np.einsum("nki,nkj->nij", x, x)
    xth = np.einsum("nki,nk->ni", x, h)
    ok = np.linalg.cond(xtx) < 1e10
    if not ok.any():
        return 0.0
    sol = np.linalg.solve(xtx[ok], xth[ok][..., None])[..., 0]
    inv00 = np.linalg.inv(xtx[ok])[:, 0, 0]
    err = np.abs(sol[:, 0]) / np.sqrt(1.0 + inv00)  # the point's own height is 0
    return float(1.4826 * np.median(err))


def plate_frame(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centroid ``(3,)`` and orthonormal frame ``(3, 3)`` (rows e1, e2, normal) of a plate.

    The principal frame (:func:`plate_recon.geometry.frames.principal_frame`): e1, e2 span
    the best-fit plane, the normal is the smallest axis, signed so that its largest component is
    positive, and e1 x e2 = normal. The same points in any order give the same frame.
    """
    centroid, axes, _ = principal_frame(np.asarray(points, dtype=float))
    e1, normal = axes[0], axes[2]
    if normal[np.argmax(np.abs(normal))] < 0:
        normal = -normal
    if e1[np.argmax(np.abs(e1))] < 0:
        e1 = -e1
    e2 = np.cross(normal, e1)
    return centroid, np.vstack([e1, e2, normal])


def planar_hull_area(points: np.ndarray) -> float:
    """Area (mm^2) of the convex hull of ``points`` ``(n, 3)`` mm on their best-fitting plane
    (:func:`plate_frame`). Raises ``scipy.spatial.QhullError`` for fewer than three points or
    points all on one line."""
    from scipy.spatial import ConvexHull

    centroid, frame = plate_frame(points)
    return float(ConvexHull((points - centroid) @ frame[:2].T).volume)
