"""Training: batching, folds, a tiny run that learns, reproducibility, checkpoint metadata."""

from __future__ import annotations

import io
import json
from dataclasses import dataclass

import numpy as np
import pytest
import torch

from plate_recon.classifiers import pointnet as pn
from plate_recon.lab import training as tr


@dataclass
class _Plate:
    name: str
    kind: str
    points: np.ndarray
    labels: np.ndarray


def _plates(count: int, seed: int = 0) -> list[_Plate]:
    """Small curved grid plates (mm) with exact labels, random sizes and rotations."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        g = int(rng.integers(5, 9))
        u, v = (a.ravel() for a in np.meshgrid(np.linspace(0, 1, g), np.linspace(0, 1, g)))
        edge = (np.isin(u, [0, 1]).astype(int) + np.isin(v, [0, 1]).astype(int))
        jitter = 0.3 / g * rng.uniform(-1, 1, (len(u), 2)) * (edge == 0)[:, None]
        u2, v2 = u + jitter[:, 0], v + jitter[:, 1]
        pts = np.column_stack([2500 * u2, 7000 * v2, 400 * rng.uniform(-1, 1) * u2**2])
        q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
        out.append(_Plate(f"p{i}", "grid", pts @ q.T, np.minimum(edge, 2)))
    return out


def test_make_batch_pads_and_subsamples():
    plates = _plates(3)
    samples = tr.prepare_samples(plates, features=("index",))
    assert samples[0].features.shape[1] == 4
    assert set(np.unique(samples[0].target)) == {0, 1}
    rng = np.random.default_rng(0)
    x, y, w = tr.make_batch(samples, rng, max_points=400)
    m = max(s.features.shape[0] for s in samples)
    assert x.shape == (3, 4, m) and y.shape == (3, m) and w.shape == (3, m)
    for s, wi in zip(samples, w):
        assert int(wi.sum()) == s.features.shape[0]  # duplicates carry no loss weight
    x, y, w = tr.make_batch(samples, rng, max_points=20)
    assert x.shape == (3, 4, 20) and float(w.min()) == 1.0
    # rotation augmentation keeps points on the unit sphere ball and leaves the index alone
    x, _, _ = tr.make_batch(samples[:1], rng, max_points=400, augment=True)
    n0 = samples[0].features.shape[0]
    np.testing.assert_allclose(np.linalg.norm(x[0, :3, :n0].numpy(), axis=0),
                               np.linalg.norm(samples[0].features[:, :3], axis=1), atol=1e-5)
    np.testing.assert_array_equal(x[0, 3, :n0].numpy(), samples[0].features[:, 3])


def test_fold_splits_partition():
    splits = tr.fold_splits(23, 5, seed=1)
    vals = np.concatenate([v for _, v in splits])
    assert sorted(vals.tolist()) == list(range(23))
    for t, v in splits:
        assert not set(t) & set(v) and len(t) + len(v) == 23
    (t, v), = tr.fold_splits(20, 1, seed=1)
    assert len(v) == 2 and len(t) == 18


def test_tiny_training_lowers_loss():
    samples = tr.prepare_samples(_plates(10), features=("index",))
    torch.set_num_threads(1)
    _, history = tr.train_model(samples, [], n_extra=1, epochs=3, batch_size=5, lr=1e-3,
                                weight_decay=1e-4, lr_step=20, seed=0, max_points=400)
    losses = [h["train_loss"] for h in history]
    assert losses[-1] < losses[0]
    assert history[-1]["train_acc"] > history[0]["train_acc"]


def test_train_reproducible_with_metadata(tmp_path):
    plates = _plates(6, seed=2)
    kw = dict(variant="pointnet", n_plates=0, epochs=2, batch_size=3, folds=2, seed=7,
              threads=1, plates=plates)
    log = io.StringIO()
    a = tr.train(out_dir=tmp_path / "a", progress=True, stream=log, **kw)
    b = tr.train(out_dir=tmp_path / "b", progress=False, **kw)
    assert "fold 2/2 epoch 2/2" in log.getvalue()  # plain lines when not a terminal
    assert len(a.folds) == 2 and len(a.fold_checkpoints) == 2
    sa = pn.load_checkpoint(a.checkpoint).model.state_dict()
    sb = pn.load_checkpoint(b.checkpoint).model.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    assert [f.val_acc for f in a.folds] == [f.val_acc for f in b.folds]
    meta = json.loads(a.checkpoint.with_suffix(".json").read_text())
    assert meta["variant"] == "pointnet" and meta["features"] == ["index"]
    assert meta["seed"] == 7 and meta["data"]["n_plates"] == 6
    assert meta["parameter_count"] == sum(p.numel() for p in pn.PointNetSeg(1).parameters())
    assert meta["torch_version"] == torch.__version__
    assert meta["training"]["epochs"] == 2 and meta["training"]["lr"] == 1e-3
    assert len(meta["metrics"]["epochs"]) == 2
    assert meta["cross_validation"]["selected_fold"] in (1, 2)
    assert "val acc" in str(a)


def test_unknown_variant(tmp_path):
    with pytest.raises(ValueError):
        tr.train(out_dir=tmp_path, variant="nope", n_plates=1)


def test_generate_plates_single_kind_sources():
    plates, recipe = tr.generate_plates(6, seed=3, mix={"paper": 0.5, "near-edge": 0.5},
                                        hulls=None)
    assert {k: v for k, v in recipe["counts"].items() if v} == {"paper": 3, "near-edge": 3}
    assert recipe["kinds"]["near-edge"] == 3
    assert sum(recipe["kinds"].values()) == 6
    again, _ = tr.generate_plates(6, seed=3, mix={"paper": 0.5, "near-edge": 0.5}, hulls=None)
    assert all(np.array_equal(a.points, b.points) for a, b in zip(plates, again))
    with pytest.raises(ValueError, match="unknown data sources"):
        tr.generate_plates(2, seed=0, mix={"bogus": 1.0}, hulls=None)


def test_time_budget_stops_after_one_epoch():
    samples = tr.prepare_samples(_plates(4), features=("index",))
    torch.set_num_threads(1)
    _, history = tr.train_model(samples, [], n_extra=1, epochs=5, batch_size=2, lr=1e-3,
                                weight_decay=1e-4, lr_step=20, seed=0, max_seconds=0.0)
    assert len(history) == 1
