"""Distances to polylines (mm): exact per segment, vectorised, bounded memory."""

from __future__ import annotations

import numpy as np

__all__ = ["polyline_offsets"]


def polyline_offsets(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Offsets ``(m, 3)`` from points ``(m, 3)`` to their nearest points on a polyline
    ``(k, 3)`` (exact per segment), so ``norm(offsets, axis=1)`` is the distance."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    a = np.asarray(line, dtype=float)[:-1]
    ab = np.asarray(line, dtype=float)[1:] - a
    ab2 = np.maximum(np.sum(ab * ab, -1), 1e-300)
    out = np.empty_like(pts)
    for start in range(0, len(pts), 64):             # bounded memory: 64 x k x 3 at a time
        p = pts[start:start + 64, None, :]
        t = np.clip(np.sum((p - a) * ab, -1) / ab2, 0.0, 1.0)
        off = a + t[..., None] * ab - p
        best = np.argmin(np.sum(off * off, -1), axis=1)
        out[start:start + 64] = off[np.arange(len(best)), best]
    return out
