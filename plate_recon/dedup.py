"""Step 1: remove duplicate points (closer than delta), keeping a map back to every input point."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .errors import InputError
from .geometry.frames import point_spacing

__all__ = ["Dedup", "point_spacing", "remove_duplicates"]


@dataclass(frozen=True)
class Dedup:
    """Result of :func:`remove_duplicates`.

    Attributes:
        points: ``(u, 3) float`` the unique points, in input order of their first occurrence.
        kept: ``(u,) int`` input index of each unique point.
        inverse: ``(n,) int`` for every input point, the unique point it is (or duplicates).
        delta_mm: the duplicate distance used.
    """

    points: np.ndarray
    kept: np.ndarray
    inverse: np.ndarray
    delta_mm: float

    @property
    def removed(self) -> int:
        """Number of input points dropped as duplicates."""
        return len(self.inverse) - len(self.kept)


def remove_duplicates(
    points: np.ndarray, *, delta_mm: float | None = None, delta_rel: float = 1e-3
) -> Dedup:
    """Merge points closer than ``delta_mm`` (the first occurrence is kept).

    Clusters are transitive: if a-b and b-c are closer than delta, a, b and c become one point.

    Args:
        points: ``(n, 3) float`` mm.
        delta_mm: duplicate distance in mm; None = ``delta_rel`` x :func:`point_spacing`.
        delta_rel: relative duplicate distance used when ``delta_mm`` is None.

    Raises:
        InputError: a negative delta.
    """
    points = np.asarray(points, dtype=float)
    n = len(points)
    if delta_mm is None:
        delta_mm = delta_rel * point_spacing(points)
    if delta_mm < 0 or not np.isfinite(delta_mm):
        raise InputError(f"duplicate distance delta must be >= 0 mm, got {delta_mm}")
    parent = np.arange(n)
    if n > 1:
        tree = cKDTree(points)
        # Exact coincidences count even with delta 0.
        pairs = tree.query_pairs(max(delta_mm, 0.0), output_type="ndarray")
        if delta_mm > 0:
            close = np.linalg.norm(points[pairs[:, 0]] - points[pairs[:, 1]], axis=1) < delta_mm
            pairs = pairs[close]
        if len(pairs):
            parent = _union_find_roots(n, pairs)
    roots, kept_first = np.unique(parent, return_index=True)
    order = np.argsort(kept_first)
    kept = kept_first[order]
    root_to_unique = np.empty(n, dtype=np.intp)
    root_to_unique[roots[order]] = np.arange(len(kept))
    inverse = root_to_unique[parent]
    return Dedup(points=points[kept], kept=kept, inverse=inverse, delta_mm=float(delta_mm))


def _union_find_roots(n: int, pairs: np.ndarray) -> np.ndarray:
    """Connected components of ``pairs``: each node's root is its component's smallest index."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, comp = connected_components(graph, directed=False)
    smallest = np.full(comp.max() + 1, n, dtype=np.intp)
    np.minimum.at(smallest, comp, np.arange(n))
    return smallest[comp]
