"""Boundary ordering: shortest tour, corners, four chains."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from plate_recon.errors import OrderingError
from plate_recon.ordering import (
    boundary_chains,
    order_boundary,
    select_corners,
    split_chains,
    tour_length,
)


def rectangle_boundary(nx=11, ny=21, w=3000.0, h=8000.0):
    xs, ys = np.linspace(0, w, nx), np.linspace(0, h, ny)
    pts = [(x, ys[0], 0) for x in xs] + [(xs[-1], y, 0) for y in ys[1:]]
    pts += [(x, ys[-1], 0) for x in xs[-2::-1]] + [(xs[0], y, 0) for y in ys[-2:0:-1]]
    return np.array(pts, float)


def brute_force_shortest(points):
    n = len(points)
    best = np.inf
    for perm in itertools.permutations(range(1, n)):
        best = min(best, tour_length(points, np.array((0, *perm))))
    return best


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_tour_is_optimal_on_small_random_sets(seed):
    rng = np.random.default_rng(seed)
    pts = np.column_stack([rng.uniform(0, 1000, (8, 2)), np.zeros(8)])
    tour = order_boundary(pts)
    assert sorted(tour.tolist()) == list(range(8))
    assert tour_length(pts, tour) == pytest.approx(brute_force_shortest(pts), rel=1e-9)


def test_rectangle_boundary_tour_is_the_perimeter_and_deterministic():
    pts = rectangle_boundary()
    rng = np.random.default_rng(3)
    shuffled = pts[rng.permutation(len(pts))]
    tour = order_boundary(shuffled, seed=5)
    assert tour_length(shuffled, tour) == pytest.approx(2 * (3000 + 8000))
    np.testing.assert_array_equal(tour, order_boundary(shuffled, seed=5))
    assert tour[0] == 0


def test_select_corners_lowest_index_with_separation():
    loop = np.arange(40)
    index = np.full(40, 0.5)
    index[[0, 10, 20, 30]] = 0.25
    index[1] = 0.26  # next to a corner: must not take a corner's place
    np.testing.assert_array_equal(select_corners(index, loop), [0, 10, 20, 30])


def test_select_corners_turning_rule_finds_concave_corner():
    loop = np.arange(40)
    index = np.full(40, 0.5)
    index[[0, 10, 20]] = 0.25
    index[30] = 0.75  # concave corner
    index[5] = 0.45
    np.testing.assert_array_equal(select_corners(index, loop, rule="turning"), [0, 10, 20, 30])
    assert 30 not in select_corners(index, loop, rule="lowest-index")


def test_split_chains_corner_to_corner():
    bc = split_chains(np.arange(12), np.array([3, 0, 9, 6]))
    assert [c.tolist() for c in bc.chains] == [[0, 1, 2, 3], [3, 4, 5, 6], [6, 7, 8, 9],
                                               [9, 10, 11, 0]]
    for a, b in zip(bc.chains, bc.chains[1:] + bc.chains[:1]):
        assert a[-1] == b[0]


def test_boundary_chains_on_a_rectangle_plate():
    pts = rectangle_boundary()
    interior = np.array([[1500.0, 4000.0, 0.0], [700.0, 900.0, 0.0]])
    allpts = np.vstack([interior, pts])
    rng = np.random.default_rng(0)
    perm = rng.permutation(len(allpts))
    allpts = allpts[perm]
    index = np.full(len(allpts), 0.5)
    corner_xy = [(0, 0), (3000, 0), (3000, 8000), (0, 8000)]
    corner_ids = [int(np.argmin(np.linalg.norm(allpts[:, :2] - c, axis=1))) for c in corner_xy]
    index[corner_ids] = 0.25
    is_b = np.ones(len(allpts), bool)
    inner = [int(np.flatnonzero(perm == i)[0]) for i in (0, 1)]
    is_b[inner] = False
    index[inner] = 1.0
    bc = boundary_chains(allpts, index, is_b)
    assert sorted(bc.corners.tolist()) == sorted(corner_ids)
    assert sorted(len(c) for c in bc.chains) == [11, 11, 21, 21]
    assert len(bc.loop) == len(pts)
    assert set(bc.loop.tolist()).isdisjoint(inner)
    # counter-clockwise seen from the normal, which points to +z here
    xy = allpts[bc.loop][:, :2]
    area = 0.5 * np.sum(xy[:, 0] * np.roll(xy[:, 1], -1) - np.roll(xy[:, 0], -1) * xy[:, 1])
    assert area == pytest.approx(3000 * 8000)
    # input order does not change the answer (as a set of chains)
    perm2 = rng.permutation(len(allpts))
    bc2 = boundary_chains(allpts[perm2], index[perm2], is_b[perm2])
    assert [perm2[c].tolist() for c in bc2.chains] == [c.tolist() for c in bc.chains]


def test_too_few_boundary_points():
    with pytest.raises(OrderingError, match="at least 4 boundary points"):
        pts = np.zeros((5, 3)) + np.arange(5)[:, None]
        boundary_chains(pts, np.ones(5), np.array([1, 1, 1, 0, 0], bool))


def test_rim_order_places_off_rim_points_and_follows_holes():
    from plate_recon.geometry.triangulation import plate_mesh

    xs, ys = np.linspace(0, 8000, 9), np.linspace(0, 4000, 5)
    x, y = np.meshgrid(xs, ys, indexing="ij")
    pts = np.c_[x.ravel(), y.ravel(), np.zeros(45)]
    pts = pts[np.hypot(pts[:, 0] - 4000, pts[:, 1] - 2000) > 700]   # room for a hole
    t = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    hole = np.c_[4000 + 500 * np.cos(t), 2000 + 500 * np.sin(t), np.zeros(8)]
    near = np.array([[4500.0, 120.0, 0.0]])                          # just inside the bottom edge
    pts = np.vstack([pts, hole, near])
    mesh = plate_mesh(pts)
    on_rim = np.zeros(len(pts), bool)
    on_rim[mesh.outer] = True
    is_b = on_rim.copy()
    is_b[len(pts) - 9:] = True                                       # the hole and the near point
    bc = boundary_chains(pts, np.ones(len(pts)), is_b, mesh=mesh, corner_rule="shape")
    assert len(bc.corners) == 4 and len(bc.holes) == 1
    assert sorted(bc.holes[0].tolist()) == list(range(len(pts) - 9, len(pts) - 1))
    near_id = len(pts) - 1
    pos = int(np.flatnonzero(bc.loop == near_id)[0])
    # placed between its rim neighbours x = 4000 and x = 5000 on the bottom edge
    assert {tuple(pts[bc.loop[pos - 1], :2]), tuple(pts[bc.loop[(pos + 1) % len(bc.loop)], :2])} \
        == {(4000.0, 0.0), (5000.0, 0.0)}
    # every chain runs corner to corner and the loop is counter-clockwise seen from the normal
    for i, chain in enumerate(bc.chains):
        assert chain[0] == bc.corners[i] and chain[-1] == bc.corners[(i + 1) % 4]


def test_rim_order_puts_a_point_beyond_a_sharp_corner_between_its_edges():
    """A 20-degree apex the rim left out (the sliver triangle at it peeled off) is as near
    the two rim segments meeting at the next point; it goes where the loop stays one loop,
    between the two edges' ends, not folded back onto one of them."""
    from types import SimpleNamespace

    from plate_recon.ordering import rim_order

    apex = np.array([[0.0, 0.0]])
    bottom = np.c_[300.0 + 400.0 * np.arange(6), np.zeros(6)]
    r = 700.0 + 400.0 * np.arange(6)
    top = np.c_[r * np.cos(np.radians(20.0)), r * np.sin(np.radians(20.0))][::-1]
    uv = np.vstack([bottom, top, apex])
    mesh = SimpleNamespace(uv=uv, outer=np.arange(12), holes=())   # the rim without the apex
    loop, holes = rim_order(mesh, np.ones(13, bool))
    assert holes == () and sorted(loop.tolist()) == list(range(13))
    at = int(np.flatnonzero(loop == 12)[0])
    assert {int(loop[at - 1]), int(loop[(at + 1) % 13])} == {0, 11}    # bottom's and top's ends
