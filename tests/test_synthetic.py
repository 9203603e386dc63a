"""Tests of plate_recon.lab.synthetic: the paper's generator and the realistic plate kinds."""

from __future__ import annotations

import numpy as np
import pytest

from plate_recon.errors import InputError
from plate_recon.lab import synthetic as syn
from plate_recon.labels import BOUNDARY, CORNER, INTERIOR

CORNER_UV = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def _check_structure(p: syn.LabelledPlate) -> None:
    """Labels, loop, corners and uv agree with each other."""
    assert p.points.shape == (p.n, 3) and p.labels.dtype == np.int8
    assert np.isfinite(p.points).all()
    assert (p.labels == CORNER).sum() == 4
    # the loop holds every boundary/corner point exactly once, starting at corner 0
    assert sorted(p.loop.tolist()) == np.flatnonzero(p.labels != INTERIOR).tolist()
    assert p.loop[0] == p.corners[0]
    pos = [int(np.flatnonzero(p.loop == c)[0]) for c in p.corners]
    assert pos == sorted(pos)
    np.testing.assert_allclose(p.uv[p.corners], CORNER_UV)
    # boundary points lie on the edge of the uv square, interior points strictly inside
    d_edge = np.min(np.column_stack([p.uv, 1 - p.uv]), axis=1)
    assert np.all(d_edge[p.labels != INTERIOR] < 1e-12)
    assert np.all(d_edge[p.labels == INTERIOR] > 1e-6)
    # the loop walks the four edges in order: its edge index never decreases
    uv = p.uv[p.loop]
    edge = np.select([uv[:, 1] == 0, uv[:, 0] == 1, uv[:, 1] == 1], [0, 1, 2], 3)
    edge[np.isin(p.loop, p.corners)] = [0, 1, 2, 3]
    assert np.all(np.diff(edge) >= 0)


@pytest.mark.parametrize("kind", syn.PAPER_KINDS)
def test_paper_plate_counts_and_structure(kind):
    p = syn.paper_plate(3, kind=kind, n_grid=11, n_random=7)
    _check_structure(p)
    assert (p.labels != INTERIOR).sum() == 4 * 10  # n points per edge, corners shared
    assert (p.labels == INTERIOR).sum() == 9 * 9 + 7
    assert p.kind == kind and p.meta["n_grid"] == 11
    # unit sphere, centred on the surface's centroid
    assert np.linalg.norm(p.points, axis=1).max() <= 1.0 + 1e-9
    np.testing.assert_allclose(p.surface(p.uv), p.points, atol=1e-12)


def test_paper_plate_default_grid_sizes():
    sizes = {syn.paper_plate(s, kind="plane").meta["n_grid"] for s in range(40)}
    assert sizes == set(syn.PAPER_GRID_SIZES)


def test_paper_depth_eq3():
    xy = np.array([[0.5, -0.2], [1.0, 1.0]])
    np.testing.assert_allclose(syn.paper_depth("plane", xy, a=0.5, b=0.5, c=1), [0, 0])
    np.testing.assert_allclose(
        syn.paper_depth("elliptic-paraboloid", xy, a=0.5, b=-0.4, c=0.3),
        0.3 * (xy[:, 0] ** 2 / 0.25 + xy[:, 1] ** 2 / 0.16),
    )
    np.testing.assert_allclose(
        syn.paper_depth("hyperbolic-paraboloid", xy, a=0.5, b=-0.4, c=0.3),
        0.3 * (xy[:, 1] ** 2 / 0.16 - xy[:, 0] ** 2 / 0.25),
    )
    np.testing.assert_allclose(
        syn.paper_depth("parabolic-cylinder", xy, a=1, b=1, c=0.3), 0.3 * xy[:, 0] ** 2
    )


def test_paper_plane_is_planar_and_curved_kinds_are_not():
    def flatness(p):
        x = p.points - p.points.mean(axis=0)
        return np.linalg.svd(x, compute_uv=False)[2]

    assert flatness(syn.paper_plate(1, kind="plane")) < 1e-12
    for kind in syn.PAPER_KINDS[1:]:
        p = syn.paper_plate(1, kind=kind)
        # (a, b, c) rejected while the depth range exceeds half the extent
        assert p.meta["c"] >= 0 and abs(p.meta["a"]) <= 1 and abs(p.meta["b"]) <= 1
        assert (flatness(p) > 1e-6) == (p.meta["c"] > 1e-3)


@pytest.mark.parametrize("kind", syn.REALISTIC_KINDS)
def test_realistic_kinds_structure_scale_and_reproducibility(kind):
    a = syn.realistic_plate(11, kind=kind)
    b = syn.realistic_plate(11, kind=kind)
    c = syn.realistic_plate(12, kind=kind)
    _check_structure(a)
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.labels, b.labels)
    np.testing.assert_array_equal(a.loop, b.loop)
    assert a.points.shape != c.points.shape or not np.array_equal(a.points, c.points)
    assert syn.N_POINTS[0] <= a.n <= syn.N_POINTS[1]
    assert syn.SPACING_MM[0] <= a.meta["spacing_mm"] <= syn.SPACING_MM[1]
    # ship coordinates: tens of metres from the origin
    assert np.linalg.norm(a.points.mean(axis=0)) > 5_000.0
    # full-scale size: the corner-to-corner chains
    lengths = []
    for e in range(4):
        t = np.linspace(0, 1, 200)
        lengths.append(syn._polyline_lengths(a.surface(syn.edge_uv(e, t)))[-1])
    long_, short = (lengths[0] + lengths[2]) / 2, (lengths[1] + lengths[3]) / 2
    assert 0.9 * syn.PLATE_LENGTH_MM[0] < long_ < 1.12 * syn.PLATE_LENGTH_MM[1]
    assert 0.9 * syn.PLATE_WIDTH_MM[0] < short < 1.12 * syn.PLATE_WIDTH_MM[1]
    if kind == "noisy":
        assert 0.5 <= a.meta["noise_mm"] <= 3.0
        res = a.points - a.surface(a.uv)
        assert res.std() == pytest.approx(a.meta["noise_mm"], rel=0.2)
    else:
        np.testing.assert_allclose(a.surface(a.uv), a.points, atol=1e-9)


def test_long_thin_aspect():
    for seed in range(5):
        p = syn.realistic_plate(seed, kind="long-thin")
        assert 4.0 <= p.meta["length_mm"] / p.meta["width_mm"] <= 6.0


def test_near_edge_has_interior_points_close_to_the_boundary():
    p = syn.realistic_plate(5, kind="near-edge")
    t = np.linspace(0, 1, 2000)
    edge = np.vstack([p.surface(syn.edge_uv(e, t)) for e in range(4)])
    inner = p.points[p.labels == INTERIOR]
    d = np.min(np.linalg.norm(inner[:, None] - edge[None], axis=2), axis=1)
    close = d < 0.21 * p.meta["spacing_mm"]
    assert 3 <= close.sum() <= 10
    assert d.min() > 15.0  # still interior, not on the edge


def test_line_by_line_points_lie_on_rows():
    p = syn.realistic_plate(2, kind="line-by-line")
    rows = np.unique(p.uv[:, 0])
    # every point sits on a frame line of constant u; rows hold several points each
    assert len(rows) <= p.n / 4
    assert rows[0] == 0.0 and rows[-1] == 1.0
    gaps = np.diff(rows)
    assert gaps.max() / gaps.min() > 1.1  # rows are not equally spaced


def test_uneven_density_varies_more_than_grid():
    def nn_spread(p):
        d = np.linalg.norm(p.points[:, None] - p.points[None], axis=2)
        np.fill_diagonal(d, np.inf)
        nn = d.min(axis=1)
        return np.percentile(nn, 90) / np.percentile(nn, 10)

    uneven = np.median([nn_spread(syn.realistic_plate(s, kind="uneven")) for s in range(4)])
    grid = np.median([nn_spread(syn.realistic_plate(s, kind="curved-edge")) for s in range(4)])
    assert uneven > 1.15 * grid


def test_hull_like_points_are_on_the_wigley_hull():
    p = syn.realistic_plate(4, kind="hull-like")
    x, y, z = p.points.T
    zw = z - syn.WIGLEY_T_MM
    expect = syn.WIGLEY_B_MM / 2 * (1 - (2 * x / syn.WIGLEY_L_MM) ** 2) * (1 - (zw / syn.WIGLEY_T_MM) ** 2)
    np.testing.assert_allclose(y, expect, atol=1e-6)


def test_concave_edge_bows_inwards():
    p = syn.realistic_plate(3, kind="concave-edge")
    for e in p.meta["concave_edges"]:
        assert p.meta["edge_sag_mm"][e] < -0.03 * min(p.meta["width_mm"], p.meta["length_mm"])


def test_make_dataset_is_balanced_and_reproducible():
    kinds = ("plane", "noisy", "uneven")
    a = syn.make_dataset(9, n_plates=7, kinds=kinds)
    b = syn.make_dataset(9, n_plates=7, kinds=kinds)
    assert [p.kind for p in a] == [kinds[i % 3] for i in range(7)]
    assert len({p.name for p in a}) == 7
    for pa, pb in zip(a, b):
        np.testing.assert_array_equal(pa.points, pb.points)
    with pytest.raises(ValueError, match="unknown kind"):
        syn.make_dataset(0, n_plates=1, kinds=("bogus",))


def test_unknown_kinds_raise():
    with pytest.raises(ValueError):
        syn.paper_plate(0, kind="noisy")
    with pytest.raises(ValueError):
        syn.realistic_plate(0, kind="plane")


def test_write_read_roundtrip(tmp_path):
    p = syn.realistic_plate(1, kind="curved-edge")
    path = syn.write_plate(p, tmp_path / "plate.csv")
    text = path.read_text().splitlines()
    assert text[0] == f"# name={p.name}" and text[1] == "# kind=curved-edge"
    assert "x,y,z,label" in text
    q = syn.read_plate(path)
    assert (q.name, q.kind) == (p.name, p.kind)
    np.testing.assert_allclose(q.points, p.points, atol=5e-5)
    np.testing.assert_array_equal(q.labels, p.labels)
    np.testing.assert_array_equal(q.corners, p.corners)
    np.testing.assert_array_equal(q.loop, p.loop)
    assert q.surface is None


def test_read_plate_errors(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y,z,label\n1,2,3\n")
    with pytest.raises(InputError, match="line 2"):
        syn.read_plate(bad)
    bad.write_text("x,y,z,label\n1,2,3,7\n")
    with pytest.raises(InputError, match="label '7' is not 0, 1, 2 or 3"):
        syn.read_plate(bad)
    bad.write_text("x,y,z\n1,2,3\n")
    with pytest.raises(InputError, match="no label column"):
        syn.read_plate(bad)
    with pytest.raises(InputError):
        syn.read_plate(tmp_path / "missing.csv")


def test_labelled_plate_validates_shapes():
    with pytest.raises(InputError):
        syn.LabelledPlate("x", "plane", np.zeros((3, 2)), np.zeros(3))
    p = syn.LabelledPlate("x", "plane", np.zeros((2, 3)), [BOUNDARY, INTERIOR])
    assert p.is_boundary.tolist() == [True, False]
