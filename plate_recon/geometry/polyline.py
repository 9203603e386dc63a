"""Distances to polylines (mm): exact per segment, vectorised, bounded memory."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["polyline_offsets"]

#: Above this many vertices only the segments near each point are tried (k-d tree); below it
#: every segment is (vectorised, 64 points at a time). Both are exact.
_TREE_VERTICES = 256


def polyline_offsets(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Offsets ``(m, 3)`` from points ``(m, 3)`` to their nearest points on a polyline
    ``(k, 3)`` (exact per segment), so ``norm(offsets, axis=1)`` is the distance.

    On a long polyline only the segments that can hold the nearest point are tried: one with
    an end within (distance to the nearest vertex + half the longest segment) of the point
    (every point of a segment is within half its length of one of its ends)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    line = np.asarray(line, dtype=float).reshape(-1, 3)
    a, ab = line[:-1], np.diff(line, axis=0)
    ab2 = np.maximum(np.sum(ab * ab, -1), 1e-300)
    out = np.empty_like(pts)
    if not len(pts):
        return out
    if len(line) <= _TREE_VERTICES:
        for start in range(0, len(pts), 64):             # bounded memory: 64 x k x 3 at a time
            p = pts[start:start + 64, None, :]
            t = np.clip(np.sum((p - a) * ab, -1) / ab2, 0.0, 1.0)
            off = a + t[..., None] * ab - p
            best = np.argmin(np.sum(off * off, -1), axis=1)
            out[start:start + 64] = off[np.arange(len(best)), best]
        return out
    tree = cKDTree(line)
    radius = tree.query(pts)[0] + 0.5 * float(np.sqrt(ab2.max())) * (1 + 1e-9) + 1e-9
    for i, verts in enumerate(tree.query_ball_point(pts, radius)):
        seg = np.unique(np.clip(np.concatenate([np.asarray(verts) - 1, verts]), 0, len(a) - 1))
        t = np.clip(np.sum((pts[i] - a[seg]) * ab[seg], -1) / ab2[seg], 0.0, 1.0)
        off = a[seg] + t[:, None] * ab[seg] - pts[i]
        out[i] = off[np.argmin(np.sum(off * off, -1))]
    return out
