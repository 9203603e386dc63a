"""A plane picture of a curved plate: points -> ``(n, 2)`` coordinates that keep the plate's
own angles and lengths (approximately), for triangulation, the index and the rim loops.

A projection on the plate's best-fit plane (PCA) is enough for ordinary plates, but a bilge
plate turning 85 deg across its girth is seen in that plane with its sides shortened by
``cos 42 deg ~ 0.74`` against its middle: triangles near the sides are squashed, their angles
and the index change, and short sides fold onto the corners. :func:`flatten_points` therefore
unrolls such a plate with least-squares conformal maps (LSCM, Levy et al. 2002) on a
triangulation of the projected points: every triangle is kept as similar to its 3-D self as the
whole allows, so angles (what the index and the rim tests measure) are preserved to first order
on any smooth plate, developable or not, whatever its outline (concave edges, holes).
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.sparse
import scipy.sparse.linalg

from .frames import principal_frame

#: Plates whose surface normals turn less than this (deg) between the most different local
#: planes are seen in their PCA plane: the projection shortens lengths near the sides by at most
#: 1 - cos(turn / 2) (under 10 % here), which the index and the rim tests tolerate, and keeps
#: an ordinary plate's picture exactly as the paper's method sees it. More curved plates (bilge
#: plates turn up to 85 deg) are unrolled by LSCM, whose own distortion (zero on developable
#: plates) is then the smaller one.
FLAT_TURN_DEG = 50.0
#: A triangle whose area is below this fraction of the largest one's is degenerate (its three
#: points on one line in 3-D): the unrolling leaves it out.
DEGENERATE_AREA_REL = 1e-9


def pca_uv(points: np.ndarray) -> np.ndarray:
    """``(n, 3)`` mm -> ``(n, 2)`` mm coordinates in the plate's principal plane."""
    centroid, axes, _ = principal_frame(points)
    return (points - centroid) @ axes[:2].T


def triangle_normals(points: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """Unit normals ``(m, 3)`` of triangles ``(m, 3) int`` of ``points`` ``(n, 3)`` (zero
    where a triangle is degenerate)."""
    a, b, c = (points[tris[:, j]] for j in range(3))
    nrm = np.cross(b - a, c - a)
    length = np.linalg.norm(nrm, axis=1, keepdims=True)
    return np.divide(nrm, length, out=np.zeros_like(nrm), where=length > 0)


def normal_turn_deg(points: np.ndarray, tris: np.ndarray, reference: np.ndarray) -> float:
    """Largest angle (deg) between the normals of the (non-degenerate) triangles and the
    ``reference`` ``(3,)`` unit normal, taken twice: the spread of the plate's normals."""
    nrm = triangle_normals(points, tris)
    ok = np.linalg.norm(nrm, axis=1) > 0
    if not ok.any():
        return 0.0
    cos = np.abs(nrm[ok] @ reference)
    return float(2.0 * np.degrees(np.arccos(np.clip(cos.min(), -1.0, 1.0))))


def lscm_uv(points: np.ndarray, tris: np.ndarray, *, start: np.ndarray) -> np.ndarray:
    """Least-squares conformal map of a triangulated surface.

    Args:
        points: ``(n, 3)`` float mm.
        tris: ``(m, 3)`` int triangles, a connected surface without folds.
        start: ``(n, 2)`` a rough plane picture (the PCA projection): two far apart vertices
            are pinned at their places in it, which fixes the map's similarity; the result is
            then scaled to the 3-D edge lengths and turned onto its own principal axes.

    Returns:
        ``(n, 2)`` float mm. Vertices in no triangle keep their ``start`` position; those
        only in degenerate triangles (:data:`DEGENERATE_AREA_REL`: three points on one line,
        which the map leaves out) are NaN, as is everything after a singular solve.
    """
    n = len(points)
    tris = np.asarray(tris).reshape(-1, 3)
    a, b, c = (points[tris[:, j]] for j in range(3))
    # A triangle of three points on one straight edge (a sliver of the plane picture's
    # Delaunay) has no shape to keep and would make the system non-finite: it is left out.
    area2 = np.linalg.norm(np.cross(b - a, c - a), axis=1)
    solid = area2 > DEGENERATE_AREA_REL * (float(area2.max()) if area2.size else 0.0)
    if not solid.all():
        alone = np.setdiff1d(np.unique(tris), np.unique(tris[solid]))
        tris, a, b, c = tris[solid], a[solid], b[solid], c[solid]
    else:
        alone = np.zeros(0, dtype=int)
    if not len(tris):
        return np.full((n, 2), np.nan)
    used = np.unique(tris)
    # each triangle in its own orthonormal frame: a at 0, b on the x axis
    e1 = b - a
    l1 = np.linalg.norm(e1, axis=1)
    x_axis = e1 / l1[:, None]
    nrm = np.cross(e1, c - a)
    area2 = np.linalg.norm(nrm, axis=1)  # twice the area
    y_axis = np.cross(nrm / area2[:, None], x_axis)
    local = np.zeros((len(tris), 3, 2))
    local[:, 1, 0] = l1
    local[:, 2, 0] = np.einsum("ij,ij->i", c - a, x_axis)
    local[:, 2, 1] = np.einsum("ij,ij->i", c - a, y_axis)
    # complex W_j = (x_{j+2} - x_{j+1}) + i (y_{j+2} - y_{j+1}), weighted by 1 / sqrt(2 A)
    w = np.roll(local, -2, axis=1) - np.roll(local, -1, axis=1)  # (m, 3, 2)
    w /= np.sqrt(area2)[:, None, None]
    m = len(tris)
    rows_re = np.repeat(np.arange(m), 3)
    cols = tris.reshape(-1)
    wr, wi = w[:, :, 0].reshape(-1), w[:, :, 1].reshape(-1)
    # Re(sum W U) = sum wr u - wi v ; Im(sum W U) = sum wi u + wr v
    mat = scipy.sparse.coo_matrix(
        (np.concatenate([wr, -wi, wi, wr]),
         (np.concatenate([rows_re, rows_re, rows_re + m, rows_re + m]),
          np.concatenate([cols, cols + n, cols, cols + n]))),
        shape=(2 * m, 2 * n),
    ).tocsc()
    # pin two far apart vertices, chosen in 3-D (the result must not depend on the start
    # picture's axes, which flip with the cloud's orientation)
    q = points[used]
    i0 = used[int(np.argmax(np.linalg.norm(q - q.mean(axis=0), axis=1)))]
    i1 = used[int(np.argmax(np.linalg.norm(q - points[i0], axis=1)))]
    pinned = np.array([i0, i1, i0 + n, i1 + n])
    values = np.array([start[i0, 0], start[i1, 0], start[i0, 1], start[i1, 1]])
    free = np.setdiff1d(np.concatenate([used, used + n]), pinned)
    a_free = mat[:, free]
    rhs = -(mat[:, pinned] @ values)
    # normal equations: 2 (n - 2) unknowns at most ~1,000 for a plate, sparse and well posed
    with warnings.catch_warnings():
        # a singular system (a surface in pieces) gives non-finite values, handled below
        warnings.simplefilter("ignore", scipy.sparse.linalg.MatrixRankWarning)
        sol = scipy.sparse.linalg.spsolve((a_free.T @ a_free).tocsc(), a_free.T @ rhs)
    uv = np.asarray(start, dtype=float).copy()
    flat = np.concatenate([uv[:, 0], uv[:, 1]])
    flat[free] = sol
    flat[pinned] = values
    uv[:, 0], uv[:, 1] = flat[:n], flat[n:]
    # The two pins fix only a similarity: give the picture the 3-D edge lengths' scale and the
    # start picture's axes (the unrolled points' principal axes turned onto u, v).
    e3 = np.concatenate([l1, np.linalg.norm(c - b, axis=1), np.linalg.norm(c - a, axis=1)])
    e2 = np.concatenate([np.linalg.norm(uv[tris[:, 1]] - uv[tris[:, 0]], axis=1),
                         np.linalg.norm(uv[tris[:, 2]] - uv[tris[:, 1]], axis=1),
                         np.linalg.norm(uv[tris[:, 2]] - uv[tris[:, 0]], axis=1)])
    uv[alone] = np.nan     # placed by no triangle: callers keep their projection
    if not np.all(np.isfinite(uv[used])):
        return uv  # a singular solve: callers keep their projection
    centre = uv[used].mean(axis=0)
    _, _, axes = np.linalg.svd(uv[used] - centre, full_matrices=False)
    if np.linalg.det(axes) < 0:
        axes[1] = -axes[1]
    return (uv - centre) @ axes.T * (e3.sum() / e2.sum())
