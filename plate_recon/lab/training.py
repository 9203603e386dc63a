"""Training of the PN_I / PN_xyz boundary classifiers (`plate-recon train`, paper section 2.2.2).

Data: labelled plates from :mod:`plate_recon.lab.synthetic` (the paper's generator of section
2.2.1 and the realistic kinds) plus plates cut from the real hulls when ``../shared/hulls``
(or ``$PLATE_RECON_HULLS``) is present; the topological index is computed per plate with
:func:`plate_recon.index.topological_index`. Settings default to the paper's: Adam, learning
rate 1e-3 halved every 20 epochs, weight decay 1e-4, batch 5, 50 epochs, unit-sphere
normalisation, K = 5 fold cross validation, inputs of at most 400 points per plate.

Every random choice (data, folds, batches, augmentation, initialisation) derives from
``seed``; with the same seed and the same number of torch threads the run is bit-for-bit
reproducible. torch is imported only here and in :mod:`plate_recon.classifiers.pointnet`.
"""

from __future__ import annotations

import math
import os
import platform
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import IO

import numpy as np
import torch
import torch.nn.functional as F

from ..classifiers.pointnet import (
    CONCAT_CHANNELS,
    TRAIN_POINTS,
    VARIANT_FEATURES,
    PointNetSeg,
    feature_transform_regulariser,
    point_features,
    save_checkpoint,
)
from ..config import DEFAULT_CONFIG, ReconConfig
from ..errors import PlateReconError

FEATURE_TRANSFORM_WEIGHT = 1e-3  # reference PointNet's orthogonality regulariser weight

#: share of each data source in a generated training set (rest: the paper's generator)
DEFAULT_MIX = {"paper": 0.4, "realistic": 0.45, "hull": 0.15}


@dataclass(frozen=True)
class Sample:
    """One training plate, ready for the network.

    features: (n, C) float32, normalised x, y, z then the variant's extra channels.
    target: (n,) int64, 1 = boundary (labels 1 and 2), 0 = interior.
    kind: the plate kind (for reports).
    """

    features: np.ndarray
    target: np.ndarray
    kind: str


@dataclass
class FoldResult:
    """Final metrics of one fold (accuracies are point accuracies in [0, 1])."""

    fold: int
    n_train: int
    n_val: int
    train_loss: float
    train_acc: float
    val_loss: float
    val_acc: float
    val_plates_perfect: float
    checkpoint: Path
    history: list[dict] = field(default_factory=list)


@dataclass
class TrainResult:
    """What :func:`train` produced.

    checkpoint: the model to ship (the fold with the best validation accuracy, copied to
    ``out_dir / f"{variant}.pt"`` with its ``.json`` metadata); fold_checkpoints: one per fold.
    """

    variant: str
    checkpoint: Path
    fold_checkpoints: list[Path]
    folds: list[FoldResult]
    mean_val_acc: float
    mean_val_plates_perfect: float
    epoch_seconds: float
    wall_seconds: float
    meta: dict

    def __str__(self) -> str:
        folds = ", ".join(f"fold {r.fold}: val acc {r.val_acc:.4f}" for r in self.folds)
        return (f"{self.variant}: {self.checkpoint} (mean val acc {self.mean_val_acc:.4f}, "
                f"plates perfect {self.mean_val_plates_perfect:.3f}; {folds}; "
                f"{self.epoch_seconds:.1f} s/epoch, {self.wall_seconds:.0f} s in all)")


# --------------------------------------------------------------------------------------------
# data


def hulls_dir() -> Path | None:
    """Folder of hull IGES files (:data:`plate_recon.lab.datasets.DEFAULT_HULL_DIR`:
    $PLATE_RECON_HULLS or ../shared/hulls), None if absent."""
    from .datasets import DEFAULT_HULL_DIR

    path = DEFAULT_HULL_DIR
    return path if path.is_dir() and any(path.glob("*.ig*s")) else None


def generate_plates(
    n_plates: int, *, seed: int = 0, mix: dict[str, float] | None = None,
    hulls: Path | None = None,
) -> tuple[list, dict]:
    """A seeded list of labelled plates and the recipe that made it.

    ``mix`` gives the share of "paper" (section 2.2.1 generator), "realistic" (all
    realistic kinds in turn), "hull" (plates cut from ``hulls``; its share goes to
    "realistic" when no hull folder is given) and of any single realistic kind by its name
    (e.g. ``{"near-edge": 0.15}``: extra plates of that kind). Returns (plates, recipe dict).
    """
    from . import synthetic

    mix = dict(DEFAULT_MIX if mix is None else mix)
    known = {"paper", "realistic", "hull", *synthetic.REALISTIC_KINDS}
    if set(mix) - known:
        raise ValueError(f"unknown data sources {sorted(set(mix) - known)}; use {sorted(known)}")
    mix.setdefault("paper", 0.0)
    if hulls is None:
        mix["realistic"] = mix.get("realistic", 0.0) + mix.pop("hull", 0.0)
    total = sum(mix.values())
    counts = {k: int(math.floor(n_plates * v / total)) for k, v in mix.items()}
    counts["paper"] = n_plates - sum(v for k, v in counts.items() if k != "paper")
    # three fixed children (paper, realistic, hull) so that the recipes of earlier releases
    # draw the same plates; single-kind sources get further children, in kind order
    seeds = np.random.SeedSequence(seed).spawn(3 + len(synthetic.REALISTIC_KINDS))
    skipped: dict[str, int] = {}
    plates: list = _generated(seeds[0], counts["paper"], synthetic.PAPER_KINDS, skipped)
    plates += _generated(seeds[1], counts.get("realistic", 0), synthetic.REALISTIC_KINDS, skipped)
    for j, kind in enumerate(synthetic.REALISTIC_KINDS):
        if counts.get(kind, 0):
            plates += _generated(seeds[3 + j], counts[kind], (kind,), skipped)
    hull_note = None
    if counts.get("hull", 0):
        try:
            plates += _hull_plates(hulls, counts["hull"], seed=int(seeds[2].generate_state(1)[0]))
        except (ImportError, AttributeError, PlateReconError) as exc:
            # no hull cutter available: make up the share with realistic plates
            hull_note = f"hull plates unavailable ({exc}); replaced by realistic plates"
            plates += _generated(seeds[2], counts["hull"], synthetic.REALISTIC_KINDS, skipped)
    recipe = {
        "n_plates": len(plates),
        "seed": seed,
        "counts": counts,
        "kinds": _count_kinds(plates),
        "hulls": None if hulls is None else str(hulls),
        "hull_note": hull_note,
        "skipped_by_generator": skipped,
    }
    return plates, recipe


def _generated(ss: np.random.SeedSequence, count: int, kinds: Sequence[str],
               skipped: dict[str, int]) -> list:
    """``count`` plates of ``kinds`` in turn, one child seed per plate (as make_dataset);
    a generator failure (a rare impossible draw) is skipped, counted, and drawn again."""
    from . import synthetic

    plates: list = []
    children = iter(ss.spawn(4 * count + 16))
    i = 0
    while len(plates) < count:
        kind = kinds[i % len(kinds)]
        try:
            plate = synthetic.generate_plate(np.random.default_rng(next(children)), kind=kind)
        except PlateReconError:
            skipped[kind] = skipped.get(kind, 0) + 1
            continue
        plate.name = f"{kind}-{i:05d}"
        plates.append(plate)
        i += 1
    return plates


def _hull_plates(folder: Path, count: int, *, seed: int) -> list:
    """``count`` plates cut from the hull IGES files in ``folder`` (plate_recon.lab.hulls)."""
    from . import hulls as hull_mod

    return list(hull_mod.hull_dataset(folder, n_plates=count, seed=seed))


def _count_kinds(plates: Sequence) -> dict[str, int]:
    kinds: dict[str, int] = {}
    for p in plates:
        kinds[p.kind] = kinds.get(p.kind, 0) + 1
    return dict(sorted(kinds.items()))


def prepare_samples(
    plates: Sequence, *, features: Sequence[str], config: ReconConfig = DEFAULT_CONFIG
) -> list[Sample]:
    """Labelled plates (``.points`` (n, 3) mm, ``.labels`` (n,) 0/1/2, ``.kind``) -> samples.

    The index is computed per plate (only when the variant uses it).
    """
    samples = []
    for plate in plates:
        pts = np.asarray(plate.points, dtype=np.float64)
        index = None
        if "index" in features:
            from ..index import topological_index

            index = topological_index(pts, config=config)
        samples.append(
            Sample(
                features=point_features(pts, index, features=features),
                target=(np.asarray(plate.labels) != 0).astype(np.int64),
                kind=str(plate.kind),
            )
        )
    return samples


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random 3 x 3 rotation (QR of a Gaussian matrix, sign-fixed)."""
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def make_batch(
    samples: Sequence[Sample], rng: np.random.Generator, *, max_points: int = TRAIN_POINTS,
    augment: bool = True,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Stack plates of different sizes into (B, C, m) inputs, (B, m) targets, (B, m) weights.

    m = the largest plate in the batch, capped at ``max_points``. Larger plates are randomly
    subsampled to ``max_points``; smaller ones are padded by duplicating random points of the
    same plate (which leaves the max-pools unchanged) with loss weight 0. ``augment``: a
    random rotation of the normalised x, y, z per plate.
    """
    m = min(max_points, max(s.features.shape[0] for s in samples))
    xs, ys, ws = [], [], []
    for s in samples:
        n = s.features.shape[0]
        if n >= m:
            take = np.sort(rng.choice(n, size=m, replace=False))
            weight = np.ones(m, dtype=np.float32)
        else:
            take = np.concatenate([np.arange(n), rng.integers(0, n, size=m - n)])
            weight = np.concatenate([np.ones(n), np.zeros(m - n)]).astype(np.float32)
        x = s.features[take].copy()
        if augment:
            x[:, :3] = x[:, :3] @ _random_rotation(rng).T.astype(np.float32)
        xs.append(x.T)
        ys.append(s.target[take])
        ws.append(weight)
    return (
        torch.from_numpy(np.stack(xs)),
        torch.from_numpy(np.stack(ys)),
        torch.from_numpy(np.stack(ws)),
    )


# --------------------------------------------------------------------------------------------
# progress


class _Progress:
    """A one-line progress display on a terminal; plain lines (one per epoch) otherwise."""

    def __init__(self, enabled: bool, stream: IO[str] | None = None):
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self.tty = enabled and hasattr(self.stream, "isatty") and self.stream.isatty()

    def step(self, text: str, done: int, total: int) -> None:
        if not self.tty:
            return
        width = 24
        filled = int(width * done / max(total, 1))
        bar = "#" * filled + "." * (width - filled)
        self.stream.write(f"\r{text} [{bar}] {done}/{total}")
        self.stream.flush()

    def line(self, text: str) -> None:
        if not self.enabled:
            return
        if self.tty:
            self.stream.write("\r\033[K")
        self.stream.write(text + "\n")
        self.stream.flush()


# --------------------------------------------------------------------------------------------
# training


def _evaluate(model: PointNetSeg, samples: Sequence[Sample]) -> tuple[float, float, float]:
    """Eval-mode (mean loss, point accuracy, share of plates all right) on whole plates."""
    model.eval()
    loss_sum = correct = total = perfect = 0.0
    with torch.no_grad():
        for s in samples:
            x = torch.from_numpy(s.features.T.copy()).unsqueeze(0)
            y = torch.from_numpy(s.target).unsqueeze(0)
            logits = model.forward_chunked(x)
            loss_sum += float(F.cross_entropy(logits, y, reduction="sum"))
            right = int((logits.argmax(dim=1) == y).sum())
            correct += right
            total += y.numel()
            perfect += right == y.numel()
    n = max(len(samples), 1)
    return loss_sum / max(total, 1), correct / max(total, 1), perfect / n


def fold_splits(n: int, folds: int, *, seed: int, val_fraction: float = 0.1) -> list[
    tuple[np.ndarray, np.ndarray]
]:
    """(train, validation) index arrays: K shuffled folds, or one 90/10 split for folds=1."""
    order = np.random.default_rng(seed).permutation(n)
    if folds <= 1:
        n_val = max(1, int(round(val_fraction * n))) if n > 1 else 0
        return [(np.sort(order[n_val:]), np.sort(order[:n_val]))]
    parts = np.array_split(order, folds)
    return [
        (np.sort(np.concatenate([p for j, p in enumerate(parts) if j != i])), np.sort(parts[i]))
        for i in range(folds)
    ]


def _bucketed_batches(samples: Sequence[Sample], batch_size: int,
                      rng: np.random.Generator) -> list[np.ndarray]:
    """Shuffled batches of similar-sized plates (less padding, so faster on a CPU).

    Plates are shuffled, sorted by size within windows of 10 batches, cut into batches,
    and the batches shuffled again: every epoch sees a different random grouping.
    """
    order = rng.permutation(len(samples))
    window = 10 * batch_size
    sizes = np.array([s.features.shape[0] for s in samples])
    parts = []
    for w in range(0, len(order), window):
        chunk = order[w : w + window]
        parts.append(chunk[np.argsort(sizes[chunk], kind="stable")])
    order = np.concatenate(parts) if parts else order
    batches = [order[i : i + batch_size] for i in range(0, len(order), batch_size)]
    return [batches[i] for i in rng.permutation(len(batches))]


def train_model(
    train_set: Sequence[Sample], val_set: Sequence[Sample], *, n_extra: int, epochs: int,
    batch_size: int, lr: float, weight_decay: float, lr_step: int, seed: int,
    max_points: int = TRAIN_POINTS, augment: bool = True, progress: _Progress | None = None,
    label: str = "", on_epoch: Callable[[int, PointNetSeg], None] | None = None,
    max_seconds: float | None = None,
) -> tuple[PointNetSeg, list[dict]]:
    """Train one network; returns it (eval mode) and a per-epoch history of metrics.

    ``max_seconds``: stop after the epoch that ends past this wall time (s) since the start
    (a budget on a shared CPU; the history then has fewer than ``epochs`` entries).
    """
    t_start = time.perf_counter()
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    model = PointNetSeg(n_extra=n_extra)
    opt = torch.optim.Adam(model.parameters(), lr=lr, weight_decay=weight_decay)
    sched = torch.optim.lr_scheduler.StepLR(opt, step_size=max(1, lr_step), gamma=0.5)
    progress = progress or _Progress(False)
    history = []
    n_batches = math.ceil(len(train_set) / batch_size)
    for epoch in range(epochs):
        t0 = time.perf_counter()
        model.train()
        batches = _bucketed_batches(train_set, batch_size, rng)
        loss_sum = correct = count = 0.0
        for b, members in enumerate(batches):
            batch = [train_set[i] for i in members]
            if len(batch) < 2 and len(train_set) >= 2:
                # batch norm on the T-Nets' pooled vectors needs two plates: add one more
                batch.append(train_set[batches[0][0]])
            x, y, w = make_batch(batch, rng, max_points=max_points, augment=augment)
            logits, t_feat = model(x)
            per_point = F.cross_entropy(logits, y, reduction="none")
            loss = (per_point * w).sum() / w.sum()
            loss = loss + FEATURE_TRANSFORM_WEIGHT * feature_transform_regulariser(t_feat)
            opt.zero_grad()
            loss.backward()
            opt.step()
            with torch.no_grad():
                loss_sum += float((per_point * w).sum())
                correct += float(((logits.argmax(dim=1) == y).float() * w).sum())
                count += float(w.sum())
            progress.step(f"{label} epoch {epoch + 1}/{epochs}", b + 1, n_batches)
        lr_used = opt.param_groups[0]["lr"]
        sched.step()
        val_loss, val_acc, val_perfect = _evaluate(model, val_set) if val_set else (
            float("nan"), float("nan"), float("nan"))
        rec = {
            "epoch": epoch + 1,
            "lr": lr_used,
            "train_loss": loss_sum / max(count, 1),
            "train_acc": correct / max(count, 1),
            "val_loss": val_loss,
            "val_acc": val_acc,
            "val_plates_perfect": val_perfect,
            "seconds": time.perf_counter() - t0,
        }
        history.append(rec)
        progress.line(
            f"{label} epoch {epoch + 1}/{epochs}: loss {rec['train_loss']:.4f} "
            f"acc {rec['train_acc']:.4f} | val loss {val_loss:.4f} acc {val_acc:.4f} "
            f"perfect {val_perfect:.3f} | {rec['seconds']:.1f} s"
        )
        if on_epoch is not None:
            on_epoch(epoch + 1, model)
        if max_seconds is not None and time.perf_counter() - t_start > max_seconds:
            progress.line(f"{label}: time budget of {max_seconds:.0f} s spent after "
                          f"{epoch + 1} epochs")
            break
    model.eval()
    return model, history


def train(
    *,
    out_dir: Path,
    variant: str = "pointnet",
    n_plates: int,
    epochs: int = 50,
    batch_size: int = 5,
    lr: float = 1e-3,
    weight_decay: float = 1e-4,
    folds: int = 5,
    seed: int = 0,
    progress: bool = True,
    lr_step: int = 20,
    max_points: int = TRAIN_POINTS,
    augment: bool = True,
    threads: int | None = None,
    plates: Sequence | None = None,
    mix: dict[str, float] | None = None,
    hulls: Path | None | str = "auto",
    config: ReconConfig = DEFAULT_CONFIG,
    stream: IO[str] | None = None,
    max_seconds: float | None = None,
) -> TrainResult:
    """Train PN_I ("pointnet") or PN_xyz ("pointnet-xyz") with K-fold cross validation.

    Args:
        out_dir: where ``fold{i}.pt`` / ``.json`` and the selected ``{variant}.pt`` go.
        n_plates: size of the generated data set (ignored when ``plates`` is given).
        epochs, batch_size, lr, weight_decay, lr_step: the paper's Adam settings (the rate is
            halved every ``lr_step`` epochs).
        folds: K of the cross validation; 1 = a single 90 / 10 train / validation split.
        seed: seed of the data, the folds and the training.
        progress: a progress line on a terminal, one line per epoch otherwise.
        max_points: plates are subsampled to at most this many points per training step.
        augment: random rotation of every plate in every batch.
        threads: torch threads (default $PLATE_RECON_TORCH_THREADS or 2).
        plates: labelled plates to use instead of generating ``n_plates``.
        mix: data-source shares for :func:`generate_plates`.
        hulls: hull folder for hull-cut plates; "auto" = :func:`hulls_dir`, None = none.
        max_seconds: training time budget per fold (s): stop after the epoch that passes it.

    Returns:
        :class:`TrainResult`; the shipped candidate is the fold of best validation accuracy.
    """
    if variant not in VARIANT_FEATURES:
        raise ValueError(f"unknown variant {variant!r}; use one of {sorted(VARIANT_FEATURES)}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    features = VARIANT_FEATURES[variant]
    n_threads = threads or int(os.environ.get("PLATE_RECON_TORCH_THREADS", "2"))
    old_threads = torch.get_num_threads()
    torch.set_num_threads(n_threads)
    report = _Progress(progress, stream)
    t_start = time.perf_counter()
    try:
        if plates is None:
            hull_path = hulls_dir() if hulls == "auto" else (Path(hulls) if hulls else None)
            plates, recipe = generate_plates(n_plates, seed=seed, mix=mix, hulls=hull_path)
        else:
            plates = list(plates)
            recipe = {"n_plates": len(plates), "seed": seed, "given": True,
                      "kinds": _count_kinds(plates)}
        t_data = time.perf_counter()
        samples = prepare_samples(plates, features=features, config=config)
        recipe["index_seconds"] = round(time.perf_counter() - t_data, 2)
        recipe["points"] = int(sum(s.features.shape[0] for s in samples))
        report.line(f"{variant}: {len(samples)} plates, {recipe['points']} points "
                    f"(data {t_data - t_start:.1f} s, index {recipe['index_seconds']} s)")
        settings = {
            "epochs": epochs, "batch_size": batch_size, "lr": lr, "weight_decay": weight_decay,
            "lr_step": lr_step, "lr_gamma": 0.5, "folds": folds, "max_points": max_points,
            "augment": augment, "threads": n_threads,
            "feature_transform_weight": FEATURE_TRANSFORM_WEIGHT, "max_seconds": max_seconds,
        }
        results: list[FoldResult] = []
        for i, (tr, va) in enumerate(fold_splits(len(samples), folds, seed=seed)):
            model, history = train_model(
                [samples[j] for j in tr], [samples[j] for j in va], n_extra=len(features),
                epochs=epochs, batch_size=batch_size, lr=lr, weight_decay=weight_decay,
                lr_step=lr_step, seed=seed * 1000 + i, max_points=max_points, augment=augment,
                progress=report, label=f"{variant} fold {i + 1}/{max(folds, 1)}",
                max_seconds=max_seconds,
            )
            last = history[-1] if history else {}
            res = FoldResult(
                fold=i + 1, n_train=len(tr), n_val=len(va),
                train_loss=last.get("train_loss", float("nan")),
                train_acc=last.get("train_acc", float("nan")),
                val_loss=last.get("val_loss", float("nan")),
                val_acc=last.get("val_acc", float("nan")),
                val_plates_perfect=last.get("val_plates_perfect", float("nan")),
                checkpoint=out_dir / f"{variant}-fold{i + 1}.pt", history=history,
            )
            meta = _metadata(variant, features, model, recipe, settings, seed, res,
                             time.perf_counter() - t_start)
            save_checkpoint(model, res.checkpoint, meta=meta)
            results.append(res)
        best = max(results, key=lambda r: (np.nan_to_num(r.val_acc, nan=-1.0), -r.fold))
        epoch_s = [h["seconds"] for r in results for h in r.history]
        wall = time.perf_counter() - t_start
        summary = {
            "selected_fold": best.fold,
            "mean_val_acc": float(np.nanmean([r.val_acc for r in results])),
            "mean_val_plates_perfect": float(np.nanmean([r.val_plates_perfect for r in results])),
            "folds": [_fold_summary(r) for r in results],
            "epoch_seconds": float(np.mean(epoch_s)) if epoch_s else 0.0,
            "wall_seconds": round(wall, 1),
        }
        final = out_dir / f"{variant}.pt"
        from ..classifiers.pointnet import load_checkpoint

        chosen = load_checkpoint(best.checkpoint)
        meta = dict(chosen.meta, cross_validation=summary)
        save_checkpoint(chosen.model, final, meta=meta)
    finally:
        torch.set_num_threads(old_threads)
    report.line(f"{variant}: mean val acc {summary['mean_val_acc']:.4f}, "
                f"selected fold {best.fold} -> {final} ({wall:.0f} s)")
    return TrainResult(
        variant=variant, checkpoint=final, fold_checkpoints=[r.checkpoint for r in results],
        folds=results, mean_val_acc=summary["mean_val_acc"],
        mean_val_plates_perfect=summary["mean_val_plates_perfect"],
        epoch_seconds=summary["epoch_seconds"], wall_seconds=wall, meta=meta,
    )


def _fold_summary(r: FoldResult) -> dict:
    d = asdict(r)
    d["checkpoint"] = r.checkpoint.name
    d.pop("history")
    return d


def _metadata(variant, features, model, recipe, settings, seed, res: FoldResult, elapsed):
    return {
        "variant": variant,
        "features": list(features),
        "architecture": {
            "name": "PointNet part segmentation (Song et al. 2020, Fig. 3)",
            "concat_channels": CONCAT_CHANNELS,
            "per_point": [64, 128, 128, "feature T-Net 128x128", 512, 2048],
            "head": [256, 256, 128, 2],
        },
        "parameter_count": int(sum(p.numel() for p in model.parameters())),
        "torch_version": str(torch.__version__),
        "numpy_version": np.__version__,
        "python": platform.python_version(),
        "seed": seed,
        "data": recipe,
        "training": settings,
        "fold": res.fold,
        "metrics": {
            "train_loss": res.train_loss, "train_acc": res.train_acc,
            "val_loss": res.val_loss, "val_acc": res.val_acc,
            "val_plates_perfect": res.val_plates_perfect,
            "epochs": [{k: round(v, 5) if isinstance(v, float) else v for k, v in h.items()}
                       for h in res.history],
        },
        "elapsed_seconds": round(elapsed, 1),
    }
