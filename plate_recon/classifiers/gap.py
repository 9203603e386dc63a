"""Widest angular gap boundary test (as PCL's ``BoundaryEstimation``).

A point is on the boundary when, seen from it on its local tangent plane, its neighbours
leave an empty angular sector wider than ``max_gap`` (PCL's default pi/2).
"""

from __future__ import annotations

import numpy as np

from plate_recon.config import DEFAULT_CONFIG, ReconConfig
from plate_recon.geometry.frames import as_points, knn, project_neighbourhoods


def largest_angular_gap(points: np.ndarray, *, k: int = 30) -> np.ndarray:
    """Widest empty angular sector around every point.

    Args:
        points: ``(n, 3)`` float (mm), n >= 4.
        k: neighbours used (clipped to n - 1): the k nearest, projected on the PCA plane of
            the point and its neighbours.

    Returns:
        ``(n,)`` float, the widest gap between angularly consecutive neighbours (rad, in
        (0, 2 pi]).
    """
    p = as_points(points, min_points=4)
    _, idx = knn(p, k)
    uv, _ = project_neighbourhoods(p, p[idx])
    theta = np.sort(np.arctan2(uv[..., 1], uv[..., 0]), axis=1)
    # gaps between consecutive directions, plus the wrap-around gap
    gaps = np.diff(theta, axis=1, append=theta[:, :1] + 2.0 * np.pi)
    return gaps.max(axis=1)


def classify_gap(
    points: np.ndarray,
    index: np.ndarray | None = None,
    config: ReconConfig = DEFAULT_CONFIG,
    *,
    k: int = 30,
    max_gap: float = 0.5 * np.pi,
) -> np.ndarray:
    """Boundary where the widest angular gap between neighbours exceeds ``max_gap``.

    Args:
        points: ``(n, 3)`` float (mm).
        index: unused (the test is purely geometric); kept for the classifier signature.
        config: unused; kept for the classifier signature.
        k: neighbours (default 30, fewer on plates with fewer points).
        max_gap: gap threshold (rad), PCL's default pi/2.

    Returns:
        ``(n,)`` bool, True = boundary.
    """
    return largest_angular_gap(points, k=k) > max_gap
