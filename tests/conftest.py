"""Shared fixtures: small plates made on the fly (tests read no data from outside the checkout)."""

from __future__ import annotations

import os

import numpy as np
import pytest

# Tiny BLAS calls run erratically with threaded OpenBLAS on this 2-core machine.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")


def warped_grid_plate(
    nx: int = 7, ny: int = 11, *, width: float = 2500.0, length: float = 8000.0,
    n_random: int = 15, seed: int = 0, offset=(52000.0, 7000.0, 3000.0),
):
    """A hull-like plate: an nx x ny grid (+ random interior points) on a doubly curved surface.

    Returns ``(points (n, 3) mm, labels (n,) int8, surface)``, where ``surface(u, v)`` maps
    ``[0, 1]^2`` to the true surface, for accuracy checks.
    """
    rng = np.random.default_rng(seed)

    def surface(u, v):
        x = u * width
        y = v * length
        z = 400.0 * (u - 0.5) ** 2 + 150.0 * (v - 0.5) ** 2 + 60.0 * u * v
        return np.stack([x + offset[0], y + offset[1], z + offset[2]], axis=-1)

    u, v = np.meshgrid(np.linspace(0, 1, nx), np.linspace(0, 1, ny), indexing="ij")
    u, v = u.ravel(), v.ravel()
    labels = np.zeros(len(u), np.int8)
    on_edge = (u == 0) | (u == 1) | (v == 0) | (v == 1)
    labels[on_edge] = 1
    labels[((u == 0) | (u == 1)) & ((v == 0) | (v == 1))] = 2
    ru = rng.uniform(0.08, 0.92, n_random)
    rv = rng.uniform(0.06, 0.94, n_random)
    uu, vv = np.concatenate([u, ru]), np.concatenate([v, rv])
    labels = np.concatenate([labels, np.zeros(n_random, np.int8)])
    perm = rng.permutation(len(uu))
    return surface(uu[perm], vv[perm]), labels[perm], surface


@pytest.fixture
def plate():
    """(points, labels, surface) of a 7 x 11 grid plate with 15 random interior points."""
    return warped_grid_plate()


@pytest.fixture
def plate_file(tmp_path, plate):
    """The same plate as a CSV point file with a label column."""
    points, labels, _ = plate
    path = tmp_path / "plate.csv"
    lines = ["x,y,z,label"] + [f"{x!r},{y!r},{z!r},{int(lab)}" for (x, y, z), lab in
                               zip(points.tolist(), labels)]
    path.write_text("\n".join(lines) + "\n")
    return path


def lattice_outline_plate(corners, *, spacing: float = 650.0, shift=(0.0, 0.0),
                          turn_deg: float = 0.0, clearance: float = 0.45, holes=(),
                          jitter: float = 0.0, seed: int = 0):
    """A plate of any outline, measured as a crew measures: every corner, points along every
    edge about ``spacing`` mm apart, and an interior lattice of ``spacing`` (shifted by
    ``shift`` mm, turned by ``turn_deg``, each point moved by a Gaussian of ``jitter``
    spacings) that keeps ``clearance`` spacings from every edge and hole rim. ``corners``
    ``(c, 2)`` mm counter-clockwise; ``holes``: ``(cx, cy, rx, ry, k)`` ellipses measured by k
    evenly spread rim points. Lifted onto a gently curved surface far from the origin.

    Returns ``(points (n, 3) mm, labels (n,) int8)``: 0 interior, 1 edge, 2 corner, 3 hole.
    """
    from plate_recon.geometry.polygons import points_in_polygon

    corners = np.asarray(corners, dtype=float)
    pts, labels = [], []
    for a, b in zip(corners, np.roll(corners, -1, axis=0)):
        k = max(1, int(round(np.linalg.norm(b - a) / spacing)))
        pts += [a + (b - a) * j / k for j in range(k)]
        labels += [2] + [1] * (k - 1)
    edges = [(a, b) for a, b in zip(corners, np.roll(corners, -1, axis=0))]
    rims = []
    for cx, cy, rx, ry, k in holes:
        t = np.linspace(0, 2 * np.pi, int(k), endpoint=False) + 0.3
        rims.append(np.c_[cx + rx * np.cos(t), cy + ry * np.sin(t)])
    rng = np.random.default_rng(seed)
    g = np.arange(-60, 61) * spacing
    x, y = np.meshgrid(g + shift[0], g + shift[1])
    c, s = np.cos(np.radians(turn_deg)), np.sin(np.radians(turn_deg))
    q = np.c_[x.ravel(), y.ravel()] @ np.array([[c, -s], [s, c]]).T
    q = q[points_in_polygon(q, corners)]
    q = q + rng.normal(0.0, jitter * spacing, q.shape)

    def dist(p, a, b):
        d = b - a
        t = np.clip((p - a) @ d / (d @ d), 0.0, 1.0)
        return np.linalg.norm(p - (a + t[:, None] * d), axis=1)

    clear = np.full(len(q), np.inf)
    for a, b in edges + [(r[i], r[(i + 1) % len(r)]) for r in rims for i in range(len(r))]:
        clear = np.minimum(clear, dist(q, a, b))
    for r in rims:
        clear[points_in_polygon(q, r)] = 0.0
    q = q[clear > clearance * spacing]
    uv = np.vstack([np.array(pts), q, *rims])
    lab = np.r_[labels, np.zeros(len(q), int), np.full(sum(len(r) for r in rims), 3)]
    z = 250.0 * (uv[:, 0] / 8000.0) ** 2 + 80.0 * (uv[:, 1] / 4000.0)
    return np.c_[uv[:, 0] + 51_000.0, uv[:, 1] + 3_000.0, z - 1_500.0], lab.astype(np.int8)
