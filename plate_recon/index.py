"""The topological index of Song et al. 2020 (eq. 1-2): 1 inside the plate, < 1 on its boundary.

How "sectors outside the surface" are decided (the paper leaves this open)
--------------------------------------------------------------------------
The neighbourhood P_c is projected on the plane that maximises its projected area (PCA:
normal = smallest principal axis) and Delaunay-triangulated (``scipy.spatial.Delaunay``).
The Delaunay triangulation covers the convex hull of the projection, so triangles that lie
outside the surface are peeled off it from the outside, repeatedly, as long as a triangle on
the current outer rim is

* **flat**: the angle opposite its open (rim) edge exceeds ``flat_angle_deg`` (160 deg). Such
  slivers join consecutive boundary points across a concave (or noisy, slightly inward)
  boundary; keeping one would add almost pi to the middle point and make it look interior;
* **long**: its open edge is longer than ``length_factor`` (2.5) times the local point
  spacing (the largest, over the triangle's corners, of the median length of the Delaunay
  edges at a corner). These bridge bays of concave edges and the gaps of sparse data.

Only rim triangles are ever removed, so a plate never gets holes, and interior triangles may
be long (anisotropic spacing of 1:5 plates). An edge-length rule (instead of a circumradius
or alpha rule) keeps the thin triangles between an interior point close to an edge and the
two boundary points beside it, unless the point is closer than ~0.13 spacing to the middle
of that edge (then its triangle is flat and the point counts as boundary: the paper, fig. 15,
calls such points ambiguous too).

``I_c`` = (sum of the angles at c of the kept triangles) / 2 pi. A point inside is surrounded
by a full fan of triangles: I_c = 1 exactly (float excess below 1e-9 is snapped). A point on a
straight edge gets ~0.5, a right-angle corner ~0.25, a point on a concave edge a bit more than
0.5. The index only uses angles and length ratios, so it is invariant to rigid motion and
scale.

Neighbourhoods: the whole plate (one plane, one triangulation) when ``n <=
config.full_neighbourhood_max``; otherwise the ``k`` nearest points of every point with its own
local plane, the per-point triangulations peeled together in one vectorised batch.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import Delaunay, QhullError

from plate_recon.config import DEFAULT_CONFIG, ReconConfig
from plate_recon.errors import InputError
from plate_recon.geometry.frames import as_points, knn, principal_frame, project_neighbourhoods
from plate_recon.geometry.triangulation import (
    PlateMesh,
    open_concave_corners,
    plate_mesh,
    surface_triangles,
)

FLAT_ANGLE_DEG = 160.0
"""Default: a rim triangle whose angle opposite the rim edge exceeds this is outside."""

LENGTH_FACTOR = 2.5
"""Default: a rim edge longer than this many local spacings bounds an outside triangle."""

_SNAP = 1e-9  # index values within this of 1 are exactly 1 (float excess of a full fan)
_CHUNK = 4096  # neighbourhoods triangulated and peeled per batch (bounds peak memory)


def topological_index(
    points: np.ndarray,
    *,
    k: int | None = None,
    config: ReconConfig = DEFAULT_CONFIG,
    mesh: PlateMesh | None = None,
    flat_angle_deg: float = FLAT_ANGLE_DEG,
    length_factor: float = LENGTH_FACTOR,
) -> np.ndarray:
    """Topological index of every point (see the module docstring for the method).

    Args:
        points: ``(n, 3)`` float coordinates (mm), duplicates already removed (an exact
            duplicate gets the index of its twin).
        k: neighbourhood size. None: the whole plate when ``n <= config.full_neighbourhood_max``,
            else ``config.index_k``. An int always uses the k nearest points with a local
            plane per point (clipped to n - 1).
        config: pipeline options (``full_neighbourhood_max``, ``index_k``).
        flat_angle_deg: peel rim triangles whose angle opposite the rim edge exceeds this.
        length_factor: peel rim triangles whose rim edge exceeds this many local spacings.
        mesh: the plate's triangulation (:func:`plate_recon.geometry.triangulation.plate_mesh`)
            when the caller has it; made here otherwise. Used for whole-plate neighbourhoods:
            its plane picture (unrolled for curved plates), its Delaunay triangles and its
            holes (triangles spanning a hole are left out like peeled ones, so a hole's rim
            points get an index below 1).

    Returns:
        ``(n,)`` float in [0, 1]: 1.0 inside, ~0.5 on a straight edge, ~0.25 at a
        right-angle corner.

    Raises:
        InputError: fewer than 4 points, non-finite values, or collinear / coincident points.
    """
    p = as_points(points, min_points=4)
    principal_frame(p)  # raises InputError for degenerate (collinear) input
    flat = np.deg2rad(flat_angle_deg)
    if k is None and len(p) <= config.full_neighbourhood_max:
        return _full_index(plate_mesh(p) if mesh is None else mesh, len(p), flat, length_factor)
    kk = config.index_k if k is None else int(k)
    if kk < 3:
        raise InputError(f"index neighbourhood k must be at least 3, got {kk}")
    return _knn_index(p, min(kk, len(p) - 1), flat, length_factor)


def _full_index(mesh: PlateMesh, n: int, flat: float, length_factor: float) -> np.ndarray:
    """Whole plate as the neighbourhood of every point: one plane picture, one triangulation."""
    alive, angles = surface_triangles(mesh.uv, mesh.simplices, mesh.neighbors, flat, length_factor)
    alive = open_concave_corners(mesh.uv, mesh.simplices, mesh.neighbors, alive, flat=flat,
                                 length_factor=length_factor).alive & ~mesh.hole
    total = np.bincount(
        mesh.simplices[alive].ravel(), weights=angles[alive].ravel(), minlength=n
    )
    index = _normalise(total)
    if len(mesh.coplanar):
        # qhull leaves exact duplicates out of the triangulation: give them their twin's value
        index[mesh.coplanar[:, 0]] = index[mesh.coplanar[:, 2]]
    return index


def _knn_index(p: np.ndarray, k: int, flat: float, length_factor: float) -> np.ndarray:
    """k nearest points with a local PCA plane per point, triangulated and peeled in batches."""
    n = len(p)
    _, idx = knn(p, k)
    out = np.zeros(n)
    m = k + 1  # vertices per neighbourhood, the centre is local vertex 0
    for start in range(0, n, _CHUNK):
        stop = min(n, start + _CHUNK)
        c = stop - start
        uv_n, _ = project_neighbourhoods(p[start:stop], p[idx[start:stop]])
        uv = np.concatenate([np.zeros((c, 1, 2)), uv_n], axis=1)
        scale = np.linalg.norm(uv, axis=2).max(axis=1)
        uv /= np.where(scale > 0, scale, 1.0)[:, None, None]  # O(1) for qhull, keeps angles
        simp, neigh, centre = [], [], np.arange(c, dtype=np.int64) * m
        ok = np.ones(c, dtype=bool)
        for i in range(c):
            try:
                tri = Delaunay(uv[i])
            except QhullError:
                # a collinear neighbourhood is a 1-D feature: no surface around it, index 0
                ok[i] = False
                continue
            simp.append(tri.simplices)
            neigh.append(tri.neighbors)
            if len(tri.coplanar):
                hit = tri.coplanar[:, 0] == 0  # the centre duplicated: use its twin vertex
                if hit.any():
                    centre[i] += tri.coplanar[hit, 2][0]
        if not simp:
            continue
        # offsets to stack the triangulations: vertices by neighbourhood, triangles by count
        counts = np.array([len(t) for t in simp])
        v_off = np.repeat(np.flatnonzero(ok) * m, counts)[:, None]
        t_off = np.repeat(np.cumsum(counts) - counts, counts)[:, None]
        tris = np.concatenate(simp).astype(np.int64) + v_off
        nb = np.concatenate(neigh).astype(np.int64)
        nbrs = np.where(nb >= 0, nb + t_off, -1)
        t_all = tris
        alive, angles = surface_triangles(uv.reshape(-1, 2), t_all, nbrs, flat, length_factor)
        at_centre = np.zeros(c * m, dtype=bool)
        at_centre[centre[ok]] = True
        hit = alive[:, None] & at_centre[t_all]
        total = np.bincount(t_all[hit] // m, weights=angles[hit], minlength=c)
        out[start:stop] = np.where(ok, _normalise(total), 0.0)
    return out


def _normalise(angle_sum: np.ndarray) -> np.ndarray:
    """Angle sums (rad) -> index in [0, 1], a full fan snapped to exactly 1."""
    index = np.clip(angle_sum / (2.0 * np.pi), 0.0, 1.0)
    index[index > 1.0 - _SNAP] = 1.0
    return index

