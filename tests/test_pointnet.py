"""PointNet model: shapes for any size, exact chunked inference, checkpoints, shipped weights."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from plate_recon.classifiers import pointnet as pn
from plate_recon.errors import ClassificationError


def _plate(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A curved 2 m x 6 m patch (mm) with a fake index in [0, 1]."""
    rng = np.random.default_rng(seed)
    uv = rng.random((n, 2))
    pts = np.column_stack([2000 * uv[:, 0], 6000 * uv[:, 1], 300 * uv[:, 0] ** 2])
    return pts + [1e4, 3e3, -2e3], rng.random(n)


@pytest.fixture(scope="module")
def model() -> pn.PointNetSeg:
    torch.manual_seed(0)
    m = pn.PointNetSeg(n_extra=1)
    # a few training-mode passes give batch norm non-trivial running statistics
    with torch.no_grad():
        for _ in range(3):
            m(torch.randn(4, 4, 64))
    return m.eval()


def test_architecture_matches_paper():
    m = pn.PointNetSeg(n_extra=1)
    assert pn.CONCAT_CHANNELS == 3009
    assert m.seg[0][0].in_channels == 3009
    assert m.conv5[0].out_channels == 2048
    assert [m.conv1[0].out_channels, m.conv2[0].out_channels, m.conv3[0].out_channels,
            m.conv4[0].out_channels] == [64, 128, 128, 512]
    assert m.tnet_feat.k == 128 and m.tnet_in.k == 3
    assert m.seg[-1].out_channels == 2
    assert m.conv1[0].in_channels == 4
    assert pn.PointNetSeg(n_extra=0).conv1[0].in_channels == 3
    # 7.84 M parameters: float16 storage keeps the shipped file under 16 MB
    assert 7_800_000 < sum(p.numel() for p in m.parameters()) < 7_900_000


def test_tnets_start_at_identity():
    m = pn.PointNetSeg(n_extra=1).eval()
    x = torch.randn(2, 4, 50)
    assert torch.allclose(m.tnet_in(x[:, :3]), torch.eye(3).expand(2, 3, 3))


@pytest.mark.parametrize("n", [20, 400, 2000, 20000])
def test_any_size_gives_one_score_per_point(model, n):
    pts, idx = _plate(n)
    loaded = pn.LoadedModel(model=model, features=("index",), meta={})
    prob = pn.predict_proba(loaded, pts, idx, chunk=4096)
    assert prob.shape == (n,)
    assert np.all((prob >= 0) & (prob <= 1))


def test_chunked_inference_equals_one_pass(model):
    feats = pn.point_features(*_plate(2000, seed=3), features=("index",))
    x = torch.from_numpy(feats.T.copy()).unsqueeze(0)
    with torch.no_grad():
        full = model(x)[0]
    chunked = model.forward_chunked(x, chunk=300)
    assert chunked.shape == (1, 2, 2000)
    assert torch.allclose(full, chunked, atol=1e-4, rtol=1e-4)


def test_permutation_equivariant_and_deterministic(model):
    pts, idx = _plate(300, seed=5)
    loaded = pn.LoadedModel(model=model, features=("index",), meta={})
    a = pn.predict_proba(loaded, pts, idx)
    perm = np.random.default_rng(1).permutation(300)
    b = pn.predict_proba(loaded, pts[perm], idx[perm])
    np.testing.assert_allclose(a[perm], b, atol=1e-5)
    np.testing.assert_array_equal(a, pn.predict_proba(loaded, pts, idx))


def test_unit_sphere_normalisation():
    pts, _ = _plate(100)
    q = pn.normalise_unit_sphere(pts)
    np.testing.assert_allclose(q.mean(axis=0), 0, atol=1e-12)
    assert np.isclose(np.linalg.norm(q, axis=1).max(), 1.0)
    # invariant to translation and scale
    np.testing.assert_allclose(pn.normalise_unit_sphere(3 * pts - 50), q, atol=1e-12)


def test_features_validate():
    pts, idx = _plate(10)
    assert pn.point_features(pts, idx, features=("index",)).shape == (10, 4)
    assert pn.point_features(pts, None, features=()).shape == (10, 3)
    with pytest.raises(ClassificationError):
        pn.point_features(pts, None, features=("index",))
    with pytest.raises(ClassificationError):
        pn.point_features(pts, idx[:5], features=("index",))
    with pytest.raises(ClassificationError):
        pn.point_features(pts[:, :2], idx, features=("index",))


def test_checkpoint_round_trip(model, tmp_path):
    path = pn.save_checkpoint(model, tmp_path / "m.pt",
                              meta={"variant": "pointnet", "features": ["index"], "x": float("nan")})
    meta = json.loads(path.with_suffix(".json").read_text())
    assert meta["n_extra"] == 1 and meta["stored_dtype"] == "float16" and meta["x"] is None
    loaded = pn.load_checkpoint(path)
    assert loaded.features == ("index",) and not loaded.model.training
    for (k, a), b in zip(model.state_dict().items(), loaded.model.state_dict().values()):
        if a.is_floating_point():
            torch.testing.assert_close(a.half().float(), b, msg=k)
        else:
            assert torch.equal(a, b)
    assert path.stat().st_size < 30e6


def test_missing_weights_raise(tmp_path):
    with pytest.raises(ClassificationError, match="not found"):
        pn.load_checkpoint(tmp_path / "none.pt")
    with pytest.raises(ClassificationError):
        pn.shipped_weights("nope")


@pytest.mark.parametrize("variant", ["pointnet", "pointnet-xyz"])
def test_shipped_weights_load_and_classify(variant):
    path = pn.shipped_weights(variant)
    if not path.exists():
        pytest.skip("shipped weights not trained yet")
    assert path.stat().st_size < 30e6
    loaded = pn.load_shipped(variant)
    assert loaded is pn.load_shipped(variant)  # cached
    assert loaded.meta["variant"] == variant
    assert loaded.meta["parameter_count"] > 7e6
    pts, idx = _plate(150)
    fn = pn.classify_pointnet if variant == "pointnet" else pn.classify_pointnet_xyz
    out = fn(pts, idx)
    assert out.shape == (150,) and out.dtype == bool


def _near_edge_plate(seed: int = 3):
    from plate_recon.lab import synthetic

    return synthetic.realistic_plate(np.random.default_rng(seed), kind="near-edge")


def test_local_features_ranges_and_rim_holds_the_boundary():
    plate = _near_edge_plate()
    loc = pn.local_features(plate.points)
    n = len(plate.points)
    assert set(loc) == set(pn.LOCAL_FEATURES)
    assert all(v.shape == (n,) for v in loc.values())
    truth = plate.labels != 0
    rim = loc["rim"] > 0
    assert np.all(rim[truth])  # every boundary point is on the rim
    assert np.all(loc["dent"][~rim] == 0) and np.all(loc["dent"] <= 3.0)
    assert np.all((loc["gap"] > 0) & (loc["gap"] <= 1))
    assert np.all(loc["topo"][loc["topo"] > 0] * rim[loc["topo"] > 0])  # topo loop on the rim
    # interior points exposed on the rim of a near-edge plate score as dents, true ones not
    exposed = rim & ~truth
    if exposed.any():
        assert loc["dent"][exposed].max() > loc["dent"][truth].mean()


def test_local_features_invariant_to_rigid_motion_and_scale():
    plate = _near_edge_plate(5)
    q, _ = np.linalg.qr(np.random.default_rng(0).standard_normal((3, 3)))
    a = pn.local_features(plate.points)
    b = pn.local_features(0.001 * plate.points @ q.T + [5.0, -2.0, 1.0])
    for name in ("rim", "topo"):
        assert np.array_equal(a[name], b[name])
    for name in ("gap", "dent"):
        np.testing.assert_allclose(a[name], b[name], atol=1e-6)


def test_point_features_local_columns():
    plate = _near_edge_plate()
    feats = pn.point_features(plate.points, np.zeros(len(plate.points)),
                              features=pn.VARIANT_FEATURES["pointnet-topo"])
    loc = pn.local_features(plate.points)
    assert feats.shape == (len(plate.points), 8)
    np.testing.assert_allclose(feats[:, 4], loc["gap"], rtol=1e-6)
    assert np.array_equal(feats[:, 5], loc["rim"].astype(np.float32))
    assert np.array_equal(feats[:, 7], loc["topo"].astype(np.float32))


def test_shipped_pointnet_topo_classifies_near_edge_plate():
    path = pn.shipped_weights("pointnet-topo")
    if not path.exists():
        pytest.skip("shipped weights not trained yet")
    assert path.stat().st_size < 20e6
    from plate_recon.index import topological_index

    plate = _near_edge_plate()
    loaded = pn.load_shipped("pointnet-topo")
    assert loaded.meta["features"] == list(pn.VARIANT_FEATURES["pointnet-topo"])
    out = pn.classify_pointnet_topo(plate.points, topological_index(plate.points))
    assert out.dtype == bool
    assert np.array_equal(out, plate.labels != 0)
    assert np.all(pn.local_features(plate.points)["rim"][out] > 0)  # the topological check
