"""Boundary point detection of Mineo, Pierce & Summan (2019), reimplemented from its
published description (the paper's algorithm text is not bundled; Song et al. 2020 section 1
summarise it). Our reading, step by step:

1. **Local resolution.** For every point the k = 30 nearest neighbours (fewer on tiny
   plates) are found; the local cloud resolution ``beta`` is the mean nearest-neighbour
   distance over the point and those neighbours (Mineo's cloud resolution, taken locally).
2. **Candidates.** The neighbourhood is projected on its PCA plane; a point whose projected
   neighbours' centroid lies farther than ``shift_factor * beta`` from it has its neighbours
   on one side and is a boundary candidate. Other points are interior.
3. **Enclosing path.** For a candidate, its neighbours are written in polar coordinates with
   the candidate as the pole. A path starts at the nearest neighbour and repeatedly steps,
   among the not yet visited neighbours that lie within ``link_factor * beta`` of the current
   one and advance the polar angle counter-clockwise by more than 0 and at most ``max_step``,
   to the one closest to the pole (the tightest path around it); the advances Delta alpha
   are summed. The walk stops when no neighbour
   qualifies or the sum reaches 2 pi (the start may be revisited to close the path). A sum
   of 2 pi means the pole is enclosed by a path of neighbours: interior; otherwise boundary.

Mineo's last step (points on the rim of holes of radius ~beta) is not needed for hull plates,
which have no holes, and is left out. The parameters are ours; the paper does not give them.
"""

from __future__ import annotations

import numpy as np

from plate_recon.config import DEFAULT_CONFIG, ReconConfig
from plate_recon.geometry.frames import as_points, knn, project_neighbourhoods

_EPS = 1e-12


def local_resolution(dist: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``(n,)`` local cloud resolution beta (mm): the mean nearest-neighbour distance of a
    point and its neighbours. ``dist``/``idx``: ``(n, k)`` from :func:`common.knn`."""
    nn = dist[:, 0]
    return (nn + nn[idx].sum(axis=1)) / (idx.shape[1] + 1)


def enclosed_by_path(
    uv: np.ndarray, link: np.ndarray, *, max_step: float
) -> np.ndarray:
    """Whether a counter-clockwise path of neighbours encloses the pole (step 3 above).

    Args:
        uv: ``(c, k, 2)`` float, neighbours in the tangent plane, the pole at the origin (mm).
        link: ``(c,)`` float, longest allowed path step (mm).
        max_step: largest polar-angle advance of one step (rad).

    Returns:
        ``(c,)`` bool, True = enclosed (interior).
    """
    c, k, _ = uv.shape
    r = np.linalg.norm(uv, axis=2)
    theta = np.arctan2(uv[..., 1], uv[..., 0])
    usable = r > _EPS * np.maximum(r.max(axis=1, keepdims=True), _EPS)  # off the pole
    cur = np.argmin(np.where(usable, r, np.inf), axis=1)
    visited = np.zeros((c, k), dtype=bool)  # the start stays open so the path can close
    total = np.zeros(c)
    active = usable.any(axis=1)
    enclosed = np.zeros(c, dtype=bool)
    for _ in range(k + 1):
        if not active.any():
            break
        a = np.flatnonzero(active)
        here = uv[a, cur[a]]
        step = np.linalg.norm(uv[a] - here[:, None, :], axis=2)
        adv = np.mod(theta[a] - theta[a, cur[a]][:, None], 2.0 * np.pi)
        ok = (
            usable[a]
            & ~visited[a]
            & (step <= link[a, None])
            & (adv > 1e-9)
            & (adv <= max_step)
        )
        stuck = ~ok.any(axis=1)
        active[a[stuck]] = False
        go = a[~stuck]
        # the path hugs the pole: of the admissible neighbours take the closest to it
        nxt = np.argmin(np.where(ok, r[a], np.inf), axis=1)[~stuck]
        total[go] += adv[~stuck, nxt]
        visited[go, nxt] = True
        cur[go] = nxt
        done = total[go] >= 2.0 * np.pi - 1e-9
        enclosed[go[done]] = True
        active[go[done]] = False
    return enclosed


def classify_bpd(
    points: np.ndarray,
    index: np.ndarray | None = None,
    config: ReconConfig = DEFAULT_CONFIG,
    *,
    k: int = 30,
    shift_factor: float = 0.25,
    link_factor: float = 2.5,
    max_step: float = 2.0 * np.pi / 3.0,
) -> np.ndarray:
    """Mineo et al. 2019 boundary point detection (see the module docstring).

    Args:
        points: ``(n, 3)`` float (mm).
        index: unused (the method is purely geometric); kept for the classifier signature.
        config: unused; kept for the classifier signature.
        k: neighbours per point (30 as in the paper; clipped to n - 1).
        shift_factor: candidate when the neighbours' centroid is farther than this many beta.
        link_factor: longest path step, in beta.
        max_step: largest polar-angle advance of one path step (rad).

    Returns:
        ``(n,)`` bool, True = boundary.
    """
    p = as_points(points, min_points=4)
    dist, idx = knn(p, k)
    beta = local_resolution(dist, idx)
    uv, _ = project_neighbourhoods(p, p[idx])
    shift = np.linalg.norm(uv.mean(axis=1), axis=1)
    boundary = shift > shift_factor * beta
    cand = np.flatnonzero(boundary)
    if len(cand):
        enclosed = enclosed_by_path(uv[cand], link_factor * beta[cand], max_step=max_step)
        boundary[cand[enclosed]] = False
    return boundary
