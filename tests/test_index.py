"""Tests of plate_recon.index.topological_index."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from plate_recon.config import DEFAULT_CONFIG
from plate_recon.errors import InputError
from plate_recon.index import topological_index


def grid_plate(
    n: int = 9,
    m: int = 9,
    *,
    length: float = 8000.0,
    width: float = 8000.0,
    curve: float = 0.0,
    concave: float = 0.0,
    extra: int = 0,
    noise: float = 0.0,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """n x m grid plate (mm), optionally warped onto a paraboloid, with a concave edge v=0,
    random interior points and noise, rigidly moved. Returns (points (N,3), grid (N,2) int
    indices, -1 for the random points)."""
    rng = np.random.default_rng(seed)
    i, j = np.meshgrid(np.arange(n), np.arange(m), indexing="ij")
    ij = np.c_[i.ravel(), j.ravel()]
    uv = ij / [n - 1, m - 1]
    if extra:
        uv = np.r_[uv, rng.uniform(0.1, 0.9, (extra, 2))]
        ij = np.r_[ij, -np.ones((extra, 2), dtype=int)]
    x = uv[:, 0] * length
    y = uv[:, 1] * width + concave * width * np.sin(np.pi * uv[:, 0]) * (1 - uv[:, 1])
    z = curve * ((x - length / 2) ** 2 / length + (y - width / 2) ** 2 / width)
    p = np.c_[x, y, z] + rng.normal(0.0, noise, (len(x), 3))
    rot = Rotation.from_euler("xyz", [30, 40, 50], degrees=True)
    return rot.apply(p) + [1.0e5, 2.0e4, 3.0e3], ij


def kinds(ij: np.ndarray, n: int, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Masks (interior, edge, corner) of the grid points; random points count as interior."""
    on_i = (ij[:, 0] == 0) | (ij[:, 0] == n - 1)
    on_j = (ij[:, 1] == 0) | (ij[:, 1] == m - 1)
    corner = on_i & on_j
    edge = (on_i | on_j) & ~corner
    return ~(on_i | on_j), edge, corner


@pytest.mark.parametrize("curve", [0.0, 0.3])
def test_regular_grid_values(curve):
    p, ij = grid_plate(curve=curve)
    index = topological_index(p)
    inner, edge, corner = kinds(ij, 9, 9)
    assert index.shape == (81,)
    assert np.all(index[inner] == 1.0)  # exactly: a full fan is snapped to 1
    np.testing.assert_allclose(index[edge], 0.5, atol=1e-9)
    np.testing.assert_allclose(index[corner], 0.25, atol=1e-9)


@pytest.mark.parametrize("nu, nv, shape", [
    # random interior points, 3 mm noise and curvature on a square plate
    (11, 11, dict(length=10000, width=10000, curve=0.3, extra=40, noise=3.0)),
    # long thin: 1:5 plate with 21 x 5 points, 3 mm noise on 1 m spacing
    (21, 5, dict(length=20000, width=4000, extra=20, noise=3.0, seed=2)),
], ids=["noise-and-curvature", "long-thin"])
def test_noisy_plates_keep_the_ideal_index(nu, nv, shape):
    p, ij = grid_plate(nu, nv, **shape)
    index = topological_index(p)
    inner, edge, corner = kinds(ij, nu, nv)
    assert np.all(index[inner] == 1.0)
    np.testing.assert_allclose(index[edge], 0.5, atol=0.01)
    np.testing.assert_allclose(index[corner], 0.25, atol=0.01)


def test_concave_edge():
    # the v=0 edge bulges 25 % of the width into the plate: no sliver may close it
    p, ij = grid_plate(13, 9, length=12000, concave=0.25, curve=0.2, extra=30, seed=1)
    index = topological_index(p)
    inner, edge, corner = kinds(ij, 13, 9)
    assert np.all(index[inner] == 1.0)
    concave_edge = edge & (ij[:, 1] == 0)
    # on a concave edge the surface angle exceeds pi: index a little above 0.5
    assert np.all((index[concave_edge] > 0.5) & (index[concave_edge] < 0.6))
    assert np.all(index[corner] < 0.3)


def test_invariant_to_rigid_motion_and_scale():
    p, _ = grid_plate(11, 11, length=10000, width=10000, curve=0.3, extra=40, noise=3.0)
    index = topological_index(p)
    rot = Rotation.from_euler("zyx", [-70, 15, 110], degrees=True)
    moved = 0.001 * rot.apply(p) + [-5.0, 7.0, 1.0e3]  # mm -> m, rotated, shifted
    np.testing.assert_allclose(topological_index(moved), index, atol=1e-9)
    perm = np.random.default_rng(3).permutation(len(p))
    np.testing.assert_allclose(topological_index(p[perm]), index[perm], atol=1e-9)


def test_knn_path_agrees_with_full_path_in_the_interior():
    p, ij = grid_plate(30, 30, length=29000, width=29000, curve=0.2, noise=3.0)
    assert len(p) > DEFAULT_CONFIG.full_neighbourhood_max  # default: k-NN path
    knn_index = topological_index(p)
    full = topological_index(p, config=DEFAULT_CONFIG.with_(full_neighbourhood_max=10**6))
    inner, edge, corner = kinds(ij, 30, 30)
    assert np.all(knn_index[inner] == 1.0)
    np.testing.assert_array_equal(knn_index[inner], full[inner])
    np.testing.assert_allclose(knn_index[edge], full[edge], atol=0.01)
    np.testing.assert_allclose(knn_index[corner], 0.25, atol=0.01)
    # an explicit k on a small plate also takes the k-NN path
    small, ij9 = grid_plate()
    k_index = topological_index(small, k=20)
    inner9, edge9, _ = kinds(ij9, 9, 9)
    assert np.all(k_index[inner9] == 1.0)
    np.testing.assert_allclose(k_index[edge9], 0.5, atol=1e-9)


def test_duplicate_gets_twin_value():
    p, _ = grid_plate()
    index = topological_index(np.r_[p, p[[0, 40]]])
    assert index[-2] == pytest.approx(0.25) and index[-1] == 1.0


@pytest.mark.parametrize(
    ("points", "message"),
    [
        (np.zeros((3, 3)), "at least 4"),
        (np.c_[np.arange(10.0), 2 * np.arange(10.0), np.zeros(10)], "collinear"),
        (np.ones((6, 3)), "degenerate"),
        (np.zeros((5, 2)), "shape"),
        (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [np.nan, 1, 0]]), "NaN"),
    ],
)
def test_bad_input(points, message):
    with pytest.raises(InputError, match=message):
        topological_index(points)
