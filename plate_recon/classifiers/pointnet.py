"""PN_I and PN_xyz: the PointNet part-segmentation network of Song et al. 2020 (section 2.2).

The network classifies every point of one plate as boundary or interior from its coordinates
(x, y, z) and, for PN_I, the topological index I (eq. 1). PN_xyz is the ablation without the
index. torch is imported only inside this module (and :mod:`plate_recon.lab.training`), so the rest
of the package works without loading it.

Architecture (paper Fig. 3, Qi et al. 2017a part segmentation), every layer a 1x1 convolution
per point (or a fully connected layer on the pooled vector) followed by batch norm and ReLU:

    input T-Net (3x3 on x, y, z; the index, a rigid-motion invariant, is not transformed)
    -> 64 -> 128 -> 128 (out1, out2, out3)
    -> feature T-Net (128x128) -> out3t
    -> 512 (out4) -> 2048 (out5) -> max-pool over the points = global feature (2048)
    -> per point: concat[global 2048, one-hot class 1, out1 64, out2 128, out3 128, out3t 128,
       out4 512] = 3009 channels
    -> 256 -> 256 -> 128 -> 2 scores (interior, boundary)

Paper versus reference implementations: the paper (section 2.2) gives a 3009-channel
concatenation, i.e. the global feature, the one-hot class vector (one class, so one channel),
the three first layers, the output of the feature transform and the 512 layer. The reference
TensorFlow code (charlesq34/pointnet, part_seg/pointnet_part_seg.py) concatenates instead
[global 2048 + one-hot 16, out1, out2, out3, out4 512, out5 2048] = 4944 channels: it adds the
per-point 2048 layer and omits the transformed features. We follow the paper (3009, see
:data:`CONCAT_CHANNELS`); the 4944 variant would add 0.5 M parameters to the head for a
per-point feature (out5) that only duplicates what the max-pool already summarises.

Inputs of any size. Training uses the paper's fixed 400 points per plate (plates are padded by
duplicating points, which leaves the max-pool unchanged, or subsampled). In inference, batch
norm runs on its stored statistics, so every per-point layer is independent of the other
points and the only coupling is through the three max-pools (input T-Net, feature T-Net,
global feature). :meth:`PointNetSeg.forward_chunked` therefore evaluates a cloud of any size N
exactly, in chunks of at most ``chunk`` points: pass 1 accumulates the input T-Net's max,
pass 2 the feature T-Net's max, pass 3 the global max, pass 4 runs the head per chunk. The
result equals one full pass (to float rounding) and memory stays O(chunk x 3009) floats
(about 60 MB for 4096 points) for 20 points as for 20,000 points.

Shipped weights are stored as float16 (half the size; the full-precision file of the 7.8 M
parameters would be 31 MB) and converted back to float32 on load; the reported metrics were
measured with the float16-rounded weights.
"""

from __future__ import annotations

import json
import os
import pickle
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from ..config import DEFAULT_CONFIG, ReconConfig
from ..errors import ClassificationError

GLOBAL_CHANNELS = 2048
ONE_HOT_CHANNELS = 1  # one object class ("hull plate")
CONCAT_CHANNELS = GLOBAL_CHANNELS + ONE_HOT_CHANNELS + 64 + 128 + 128 + 128 + 512  # = 3009
TRAIN_POINTS = 400  # the paper's fixed input size for training
DEFAULT_CHUNK = 4096

MODELS_DIR = Path(__file__).resolve().parent.parent / "models"

#: input feature sets: the per-point channels after x, y, z
VARIANT_FEATURES: dict[str, tuple[str, ...]] = {
    "pointnet": ("index",),
    "pointnet-xyz": (),
    "pointnet-topo": ("index", "gap", "rim", "dent", "topo"),
}

#: the per-point channels computed by :func:`local_features` (from the points alone)
LOCAL_FEATURES = ("gap", "rim", "dent", "topo")

_DENT_CAP = 3.0  # log1p of the dent score is capped here: past it every point is a clear dent


def _conv(c_in: int, c_out: int) -> nn.Sequential:
    """1x1 convolution per point + batch norm + ReLU: (B, c_in, N) -> (B, c_out, N)."""
    return nn.Sequential(nn.Conv1d(c_in, c_out, 1), nn.BatchNorm1d(c_out), nn.ReLU())


def _fc(c_in: int, c_out: int) -> nn.Sequential:
    """Fully connected + batch norm + ReLU on pooled vectors: (B, c_in) -> (B, c_out)."""
    return nn.Sequential(nn.Linear(c_in, c_out), nn.BatchNorm1d(c_out), nn.ReLU())


class TNet(nn.Module):
    """Alignment network: predicts a k x k matrix from a (B, k, N) point set.

    Per point 64-128-1024, max-pool, FC 512-256, then a k*k linear layer initialised to zero
    and added to the identity (as in the reference code), so training starts at no transform.
    """

    def __init__(self, k: int):
        super().__init__()
        self.k = k
        self.point = nn.Sequential(_conv(k, 64), _conv(64, 128), _conv(128, 1024))
        self.head = nn.Sequential(_fc(1024, 512), _fc(512, 256))
        self.out = nn.Linear(256, k * k)
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)

    def pooled_to_matrix(self, pooled: torch.Tensor) -> torch.Tensor:
        """(B, 1024) max-pooled point features -> (B, k, k) transform."""
        eye = torch.eye(self.k, dtype=pooled.dtype, device=pooled.device)
        return self.out(self.head(pooled)).view(-1, self.k, self.k) + eye

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.pooled_to_matrix(self.point(x).amax(dim=2))


class PointNetSeg(nn.Module):
    """PointNet part segmentation for boundary / interior points (two classes).

    Args:
        n_extra: per-point channels after x, y, z (1 for PN_I: the index; 0 for PN_xyz).

    Input ``x``: (B, 3 + n_extra, N) float, x, y, z normalised to the unit sphere first.
    Output: (B, 2, N) scores (logits) and the (B, 128, 128) feature transform (for the
    orthogonality regulariser of the reference implementation).
    """

    def __init__(self, n_extra: int = 1):
        super().__init__()
        self.n_extra = n_extra
        self.tnet_in = TNet(3)
        self.conv1 = _conv(3 + n_extra, 64)
        self.conv2 = _conv(64, 128)
        self.conv3 = _conv(128, 128)
        self.tnet_feat = TNet(128)
        self.conv4 = _conv(128, 512)
        self.conv5 = _conv(512, GLOBAL_CHANNELS)
        self.seg = nn.Sequential(
            _conv(CONCAT_CHANNELS, 256), _conv(256, 256), _conv(256, 128), nn.Conv1d(128, 2, 1)
        )

    # --- stages shared by the full and the chunked forward pass ---------------------------
    def _stage_a(self, x: torch.Tensor, t_in: torch.Tensor):
        """Aligned input -> out1, out2, out3 (B, 64|128|128, N)."""
        xyz = torch.bmm(t_in.transpose(1, 2), x[:, :3])  # rotate x, y, z only
        h = torch.cat([xyz, x[:, 3:]], dim=1)
        out1 = self.conv1(h)
        out2 = self.conv2(out1)
        out3 = self.conv3(out2)
        return out1, out2, out3

    def _stage_b(self, out3: torch.Tensor, t_feat: torch.Tensor):
        """Feature transform -> out3t (B, 128, N), out4 (B, 512, N)."""
        out3t = torch.bmm(t_feat.transpose(1, 2), out3)
        return out3t, self.conv4(out3t)

    def _head(self, glob: torch.Tensor, parts: Sequence[torch.Tensor]) -> torch.Tensor:
        """Tile the (B, 2048) global feature + one-hot over the points, concat, segment."""
        n = parts[0].shape[2]
        one_hot = torch.ones(glob.shape[0], ONE_HOT_CHANNELS, device=glob.device, dtype=glob.dtype)
        g = torch.cat([glob, one_hot], dim=1).unsqueeze(2).expand(-1, -1, n)
        return self.seg(torch.cat([g, *parts], dim=1))

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        t_in = self.tnet_in(x[:, :3])
        out1, out2, out3 = self._stage_a(x, t_in)
        t_feat = self.tnet_feat(out3)
        out3t, out4 = self._stage_b(out3, t_feat)
        glob = self.conv5(out4).amax(dim=2)
        return self._head(glob, [out1, out2, out3, out3t, out4]), t_feat

    @torch.no_grad()
    def forward_chunked(self, x: torch.Tensor, *, chunk: int = DEFAULT_CHUNK) -> torch.Tensor:
        """Exact eval-mode scores of one cloud of any size, ``chunk`` points at a time.

        ``x``: (1, C, N) -> (1, 2, N) logits. Requires eval mode (batch norm on its running
        statistics), where the max-pools are the only coupling between points.
        """
        if self.training:
            raise RuntimeError("forward_chunked needs eval mode (batch norm statistics fixed)")
        n = x.shape[2]
        if n <= chunk:
            return self.forward(x)[0]
        parts = [x[:, :, i : i + chunk] for i in range(0, n, chunk)]
        pooled = torch.stack([self.tnet_in.point(p[:, :3]).amax(dim=2) for p in parts]).amax(0)
        t_in = self.tnet_in.pooled_to_matrix(pooled)
        pooled = torch.stack(
            [self.tnet_feat.point(self._stage_a(p, t_in)[2]).amax(dim=2) for p in parts]
        ).amax(0)
        t_feat = self.tnet_feat.pooled_to_matrix(pooled)

        def per_point(p: torch.Tensor):
            out1, out2, out3 = self._stage_a(p, t_in)
            out3t, out4 = self._stage_b(out3, t_feat)
            return [out1, out2, out3, out3t, out4]

        glob = torch.stack([self.conv5(per_point(p)[-1]).amax(dim=2) for p in parts]).amax(0)
        return torch.cat([self._head(glob, per_point(p)) for p in parts], dim=2)


def feature_transform_regulariser(t_feat: torch.Tensor) -> torch.Tensor:
    """Mean ||I - A A^T||_F^2 over the batch (reference PointNet, weight 0.001 in training)."""
    eye = torch.eye(t_feat.shape[1], dtype=t_feat.dtype, device=t_feat.device)
    d = torch.bmm(t_feat, t_feat.transpose(1, 2)) - eye
    return (d**2).sum(dim=(1, 2)).mean()


def normalise_unit_sphere(points: np.ndarray) -> np.ndarray:
    """(n, 3) mm -> (n, 3) centred on the centroid and scaled so the farthest point is at 1.

    The unit-sphere normalisation of Qi et al. 2017a used by the paper; unitless.
    """
    p = np.asarray(points, dtype=np.float64)
    c = p - p.mean(axis=0)
    r = float(np.sqrt((c**2).sum(axis=1)).max()) if len(c) else 0.0
    return c / r if r > 0 else c


def local_features(points: np.ndarray) -> dict[str, np.ndarray]:
    """Per-point local channels of one plate that the index does not see: (n, 3) mm -> {name: (n,)}.

    All are invariant to rigid motion and scale (angles, ratios, memberships):

    * ``gap``: the widest empty angular sector among the 30 nearest neighbours on their
      tangent plane (:func:`plate_recon.classifiers.gap.largest_angular_gap`), / 2 pi.
    * ``rim``: 1 on the rim loop of the peeled Delaunay triangulation of the ``topo``
      classifier (145 deg sliver angle), else 0. Every true boundary point of the training
      and held-out plates lies on it; the rim's errors are interior points it exposes.
    * ``dent``: on the rim, ``log1p`` of the largest positive dent score of the point
      (:func:`plate_recon.classifiers.topological.chain_dent_scores`, single or as one of a
      pair, with the rim's first four corners), capped at 3; 0 elsewhere. > log 2: the topo
      classifier's dent test fires.
    * ``topo``: 1 on the final loop of :func:`~plate_recon.classifiers.topological.topo_boundary`
      (rim minus the dents it removed one by one), else 0.
    """
    from scipy.spatial import Delaunay

    from ..geometry.frames import as_points, noise_sigma, principal_frame
    from ..geometry.loops import pick_corners
    from ..geometry.triangulation import rim_loop, surface_triangles
    from . import topological as topo
    from .gap import largest_angular_gap

    p = as_points(points, min_points=5)
    n = len(p)
    centroid, axes, sv = principal_frame(p)
    uv = (p - centroid) @ axes[:2].T
    tri = Delaunay(uv / sv[0])
    alive, _ = surface_triangles(uv, tri.simplices, tri.neighbors,
                                 np.deg2rad(topo.FLAT_ANGLE_DEG), topo.LENGTH_FACTOR)
    loop = rim_loop(uv, tri.simplices[alive])
    rim = np.zeros(n)
    rim[loop] = 1.0
    dent = np.zeros(n)
    if len(loop) >= 4:
        sigma = noise_sigma(p)
        corners = pick_corners(uv, loop, n=4)
        k = len(loop)
        pos_c = np.sort([int(np.flatnonzero(loop == c)[0]) for c in corners])
        for j in range(4):
            a, b = pos_c[j], pos_c[(j + 1) % 4]
            span = np.arange(a, b + 1 if b > a else b + k + 1) % k
            _, single, pair = topo.chain_dent_scores(uv, loop[span], sigma=sigma)
            score = np.clip(single, 0.0, None)
            if len(pair):
                score[:-1] = np.maximum(score[:-1], pair)
                score[1:] = np.maximum(score[1:], pair)
            idx = loop[span]
            dent[idx] = np.maximum(dent[idx], np.minimum(np.log1p(score), _DENT_CAP))
    final = np.zeros(n)
    final[topo.topo_boundary(p).is_boundary] = 1.0
    gap = largest_angular_gap(p, k=30) / (2.0 * np.pi)
    return {"gap": gap, "rim": rim, "dent": dent, "topo": final}


def point_features(
    points: np.ndarray, index: np.ndarray | None, *, features: Sequence[str],
    local: dict[str, np.ndarray] | None = None,
) -> np.ndarray:
    """Network input of one plate: (n, 3) mm points + (n,) index -> (n, 3 + len(features)).

    Columns: normalised x, y, z, then the named features in order ("index": I in [0, 1];
    the names of :data:`LOCAL_FEATURES`: see :func:`local_features`, computed here unless
    ``local`` gives them).
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ClassificationError(f"points must be (n, 3), got {pts.shape}")
    cols = [normalise_unit_sphere(pts)]
    for name in features:
        if name == "index":
            if index is None:
                raise ClassificationError("this PointNet variant needs the topological index")
            idx = np.asarray(index, dtype=np.float64).reshape(-1)
            if idx.shape[0] != pts.shape[0]:
                raise ClassificationError(
                    f"index has {idx.shape[0]} values for {pts.shape[0]} points"
                )
            cols.append(idx[:, None])
        elif name in LOCAL_FEATURES:
            if local is None:
                local = local_features(pts)
            cols.append(np.asarray(local[name], dtype=np.float64)[:, None])
        else:
            raise ClassificationError(f"unknown PointNet input feature {name!r}")
    return np.concatenate(cols, axis=1).astype(np.float32)


@dataclass(frozen=True)
class LoadedModel:
    """A network ready for inference with the metadata it was saved with."""

    model: PointNetSeg
    features: tuple[str, ...]
    meta: dict


def save_checkpoint(model: PointNetSeg, path: Path, *, meta: dict, half: bool = True) -> Path:
    """Write ``path`` (.pt: state dict + metadata) and ``path.with_suffix('.json')`` (metadata).

    ``half``: store floating tensors as float16 (batch-norm counters stay int64) to halve
    the file; :func:`load_checkpoint` converts back to float32.
    """
    from ..io import atomic_write, write_text_atomic

    path = Path(path)
    state = {
        k: (v.detach().half() if half and v.is_floating_point() else v.detach()).clone()
        for k, v in model.state_dict().items()
    }
    meta = dict(meta, n_extra=model.n_extra, stored_dtype="float16" if half else "float32")
    with atomic_write(path) as tmp:
        torch.save({"state_dict": state, "meta": _finite(meta)}, tmp)
    write_text_atomic(path.with_suffix(".json"), json.dumps(_finite(meta), indent=2, sort_keys=True) + "\n")
    return path


def _finite(obj):
    """Metadata with NaN / inf floats replaced by None, so the .json sidecar is strict JSON."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


def load_checkpoint(path: Path) -> LoadedModel:
    """Read a checkpoint written by :func:`save_checkpoint` into an eval-mode float32 model."""
    path = Path(path)
    if not path.is_file():
        raise ClassificationError(
            f"PointNet weights not found: {path} (train them with `plate-recon train`)"
        )
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
        meta = ckpt["meta"]
        model = PointNetSeg(n_extra=int(meta["n_extra"]))
        model.load_state_dict({k: v.float() if v.is_floating_point() else v
                               for k, v in ckpt["state_dict"].items()})
    except (OSError, RuntimeError, KeyError, ValueError, pickle.UnpicklingError) as exc:
        raise ClassificationError(f"cannot load PointNet weights {path}: {exc}") from exc
    model.eval()
    return LoadedModel(model=model, features=tuple(meta["features"]), meta=meta)


_CACHE: dict[str, LoadedModel] = {}
_CACHE_LOCK = threading.Lock()


def shipped_weights(variant: str) -> Path:
    """Path of the shipped weights of ``variant`` ("pointnet" or "pointnet-xyz")."""
    if variant not in VARIANT_FEATURES:
        raise ClassificationError(f"unknown PointNet variant {variant!r}")
    return MODELS_DIR / f"{variant}.pt"


def load_shipped(variant: str) -> LoadedModel:
    """The shipped model of ``variant``, loaded once per process (CPU, eval mode)."""
    with _CACHE_LOCK:
        if variant not in _CACHE:
            _CACHE[variant] = load_checkpoint(shipped_weights(variant))
        return _CACHE[variant]


def _threads() -> int:
    """Torch intra-op threads for inference: $PLATE_RECON_TORCH_THREADS, default 2."""
    try:
        return max(1, int(os.environ.get("PLATE_RECON_TORCH_THREADS", "2")))
    except ValueError:
        return 2


def predict_proba(
    loaded: LoadedModel, points: np.ndarray, index: np.ndarray | None, *,
    chunk: int = DEFAULT_CHUNK, local: dict[str, np.ndarray] | None = None,
) -> np.ndarray:
    """Boundary probability per point: (n, 3) mm + (n,) index -> (n,) float in [0, 1].

    ``local``: precomputed :func:`local_features` of the points (else computed if needed).
    """
    feats = point_features(points, index, features=loaded.features, local=local)
    n = feats.shape[0]
    if n < 2:
        raise ClassificationError(f"PointNet needs at least 2 points, got {n}")
    old = torch.get_num_threads()
    torch.set_num_threads(min(old, _threads()))
    try:
        with torch.no_grad():
            x = torch.from_numpy(feats.T.copy()).unsqueeze(0)
            logits = loaded.model.forward_chunked(x, chunk=chunk)[0]
            prob = torch.softmax(logits, dim=0)[1].numpy().astype(np.float64)
    finally:
        torch.set_num_threads(old)
    if not np.all(np.isfinite(prob)):
        raise ClassificationError("PointNet produced non-finite scores")
    return prob


def _classify(variant: str, points: np.ndarray, index: np.ndarray | None) -> np.ndarray:
    return predict_proba(load_shipped(variant), points, index) > 0.5


def classify_pointnet(
    points: np.ndarray, index: np.ndarray, config: ReconConfig = DEFAULT_CONFIG
) -> np.ndarray:
    """PN_I: (n, 3) mm points + (n,) index -> (n,) bool, True = boundary (shipped weights)."""
    return _classify("pointnet", points, index)


def classify_pointnet_xyz(
    points: np.ndarray, index: np.ndarray | None = None, config: ReconConfig = DEFAULT_CONFIG
) -> np.ndarray:
    """PN_xyz: (n, 3) mm points -> (n,) bool, True = boundary; the index is ignored."""
    return _classify("pointnet-xyz", points, None)


def classify_pointnet_topo(
    points: np.ndarray, index: np.ndarray, config: ReconConfig = DEFAULT_CONFIG
) -> np.ndarray:
    """PN_topo: (n, 3) mm points + (n,) index -> (n,) bool, True = boundary.

    The network sees x, y, z, the index and the local channels of :func:`local_features`
    (widest angular gap, rim membership, dent score, topo's loop). Topological check after
    it: a plate's boundary is one closed loop, and every boundary point lies on the rim of
    the peeled triangulation, so a point off the rim is interior whatever the network says;
    the rim minus the points the network calls interior is still one closed loop.
    """
    pts = np.asarray(points, dtype=np.float64)
    local = local_features(pts)
    prob = predict_proba(load_shipped("pointnet-topo"), pts, index, local=local)
    return (prob > 0.5) & (local["rim"] > 0)
