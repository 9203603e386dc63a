"""`plate-recon evaluate DIR`: compare boundary classifiers on a folder of labelled plates.

The table follows the paper's Table 3 and Fig. 16: per method recall, precision and accuracy
of the boundary class (boundary + corner labels are positives), the confusion counts TP / FP /
TN / FN, the plates classified perfectly, and the plates whose four corners, chosen by the
pipeline's rule (:func:`plate_recon.ordering.boundary_chains`: order the predicted boundary,
take the four lowest-index points, kept apart along the loop), are exactly the four labelled
corners. Every figure is given per plate kind and over all plates.
"""

from __future__ import annotations

import csv
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..config import DEFAULT_CONFIG, ReconConfig
from ..errors import InputError, PlateReconError
from ..labels import CORNER, INTERIOR

if TYPE_CHECKING:
    from .synthetic import LabelledPlate

ALL = "all"

Classifier = Callable[[np.ndarray, np.ndarray, ReconConfig], np.ndarray]


@dataclass
class Counts:
    """Confusion counts (points) and plate tallies of one method on one group of plates."""

    plates: int = 0
    tp: int = 0
    fp: int = 0
    tn: int = 0
    fn: int = 0
    perfect: int = 0
    corners_right: int = 0
    errors: int = 0  # plates on which the method raised
    seconds: float = 0.0

    def add(self, other: Counts) -> None:
        for name in ("plates", "tp", "fp", "tn", "fn", "perfect", "corners_right", "errors"):
            setattr(self, name, getattr(self, name) + getattr(other, name))
        self.seconds += other.seconds

    @property
    def points(self) -> int:
        return self.tp + self.fp + self.tn + self.fn

    @property
    def recall(self) -> float:
        return self.tp / (self.tp + self.fn) if self.tp + self.fn else float("nan")

    @property
    def precision(self) -> float:
        return self.tp / (self.tp + self.fp) if self.tp + self.fp else float("nan")

    @property
    def accuracy(self) -> float:
        return (self.tp + self.tn) / self.points if self.points else float("nan")


@dataclass(frozen=True)
class PlateResult:
    """One method on one plate."""

    plate: str
    kind: str
    method: str
    counts: Counts
    predicted: np.ndarray  # (n,) bool
    corners: np.ndarray | None  # (4,) int chosen corners, None when ordering failed
    error: str | None = None


@dataclass
class EvaluationReport:
    """Results of :func:`evaluate_folder` (or :func:`evaluate_plates`).

    table[(method, kind)] = :class:`Counts`, with kind "all" for every plate together.
    """

    methods: list[str]
    kinds: list[str]
    table: dict[tuple[str, str], Counts]
    plates: list[PlateResult] = field(default_factory=list)
    source: str = ""

    COLUMNS = ("method", "kind", "plates", "points", "recall", "precision", "accuracy",
               "TP", "FP", "TN", "FN", "perfect", "corners_right", "errors", "seconds")

    def rows(self) -> list[dict]:
        """One dict per (kind, method), kinds in order then "all"; keys = :attr:`COLUMNS`."""
        out = []
        for kind in [*self.kinds, ALL]:
            for method in self.methods:
                c = self.table[(method, kind)]
                out.append({
                    "method": method, "kind": kind, "plates": c.plates, "points": c.points,
                    "recall": c.recall, "precision": c.precision, "accuracy": c.accuracy,
                    "TP": c.tp, "FP": c.fp, "TN": c.tn, "FN": c.fn, "perfect": c.perfect,
                    "corners_right": c.corners_right, "errors": c.errors,
                    "seconds": round(c.seconds, 3),
                })
        return out

    def to_markdown(self) -> str:
        """Markdown: one table per kind plus one over all plates (paper Table 3 / Fig. 16)."""
        lines = []
        if self.source:
            lines.append(f"Boundary classification on `{self.source}`\n")
        head = ("| method | recall | precision | accuracy | TP | FP | TN | FN "
                "| perfect plates | all 4 corners right |")
        for kind in [*self.kinds, ALL]:
            n = self.table[(self.methods[0], kind)].plates if self.methods else 0
            pts = self.table[(self.methods[0], kind)].points if self.methods else 0
            title = "all plates" if kind == ALL else f"kind `{kind}`"
            lines += [f"**{title}** ({n} plates, {pts} points)", "", head,
                      "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
            for method in self.methods:
                c = self.table[(method, kind)]
                err = f" ({c.errors} failed)" if c.errors else ""
                lines.append(
                    f"| {method} | {_pct(c.recall)} | {_pct(c.precision)} | {_pct(c.accuracy)} "
                    f"| {c.tp} | {c.fp} | {c.tn} | {c.fn} | {c.perfect}/{c.plates}{err} "
                    f"| {c.corners_right}/{c.plates} |"
                )
            lines.append("")
        return "\n".join(lines)

    def to_csv(self, path: str | Path) -> Path:
        """Write :meth:`rows` as CSV (header = :attr:`COLUMNS`); returns the path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        with tmp.open("w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=self.COLUMNS)
            writer.writeheader()
            for row in self.rows():
                writer.writerow({k: (f"{v:.6f}" if isinstance(v, float) else v)
                                 for k, v in row.items()})
        tmp.replace(path)
        return path


def _pct(x: float) -> str:
    return "-" if not np.isfinite(x) else f"{100 * x:.2f}%"


def confusion(truth: np.ndarray, predicted: np.ndarray) -> Counts:
    """(n,) bool truth and prediction (True = boundary) -> one plate's :class:`Counts`."""
    t = np.asarray(truth, dtype=bool)
    p = np.asarray(predicted, dtype=bool)
    if t.shape != p.shape:
        raise PlateReconError(f"prediction has shape {p.shape}, labels {t.shape}")
    c = Counts(plates=1, tp=int((t & p).sum()), fp=int((~t & p).sum()),
               tn=int((~t & ~p).sum()), fn=int((t & ~p).sum()))
    c.perfect = int(c.fp == 0 and c.fn == 0)
    return c


def pipeline_corners(
    points: np.ndarray, index: np.ndarray, predicted: np.ndarray, *, seed: int = 0
) -> np.ndarray:
    """The four corners the pipeline would pick from a classification -> (4,) int, sorted.

    Raises :class:`~plate_recon.errors.OrderingError` when the boundary cannot be ordered.
    """
    from ..ordering import boundary_chains

    chains = boundary_chains(points, index, predicted, seed=seed)
    return np.sort(np.asarray(chains.corners, dtype=int))


def evaluate_plate(
    points: np.ndarray, labels: np.ndarray, index: np.ndarray, *, method: str,
    name: str = "plate", kind: str = "unknown", config: ReconConfig = DEFAULT_CONFIG,
    classifier: Classifier | None = None,
) -> PlateResult:
    """Classify one labelled plate with ``method`` and score it.

    Args:
        points: (n, 3) float mm; labels: (n,) int 0/1/2; index: (n,) float topological index.
        classifier: ``(points, index, config) -> (n,) bool`` to use instead of the registry's
            ``method`` (``method`` then only names the row).
    """
    if classifier is None:
        from ..classifiers import classify_boundary

        def classifier(p, i, cfg):
            return classify_boundary(p, i, method=method, config=cfg)

    truth = np.asarray(labels) != INTERIOR
    true_corners = np.sort(np.flatnonzero(np.asarray(labels) == CORNER))
    t0 = time.perf_counter()
    try:
        predicted = np.asarray(classifier(points, index, config), dtype=bool)
    except PlateReconError as exc:
        c = Counts(plates=1, fn=int(truth.sum()), tn=int((~truth).sum()), errors=1,
                   seconds=time.perf_counter() - t0)
        return PlateResult(name, kind, method, c, np.zeros(len(truth), bool), None, str(exc))
    c = confusion(truth, predicted)
    c.seconds = time.perf_counter() - t0
    corners = None
    try:
        corners = pipeline_corners(points, index, predicted, seed=config.seed)
        c.corners_right = int(len(true_corners) == 4 and np.array_equal(corners, true_corners))
    except PlateReconError:
        c.corners_right = 0
    return PlateResult(name, kind, method, c, predicted, corners)


def evaluate_plates(
    plates: Sequence, *, methods: Sequence[str], config: ReconConfig = DEFAULT_CONFIG,
    source: str = "", classifiers: Mapping[str, Classifier] | None = None,
) -> EvaluationReport:
    """Evaluate ``methods`` on labelled plates (objects with ``.name``, ``.kind``,
    ``.points`` (n, 3) mm, ``.labels`` (n,) 0/1/2); the index is computed once per plate.

    ``classifiers`` maps method names to callables used instead of the registry."""
    from ..index import topological_index

    methods = list(methods)
    if not methods:
        raise InputError("no methods to evaluate")
    kinds = sorted({str(p.kind) for p in plates})
    table = {(m, k): Counts() for m in methods for k in [*kinds, ALL]}
    results = []
    for plate in plates:
        pts = np.asarray(plate.points, dtype=float)
        index = topological_index(pts, config=config)
        for method in methods:
            r = evaluate_plate(pts, plate.labels, index, method=method, name=plate.name,
                               kind=str(plate.kind), config=config,
                               classifier=(classifiers or {}).get(method))
            table[(method, str(plate.kind))].add(r.counts)
            table[(method, ALL)].add(r.counts)
            results.append(r)
    return EvaluationReport(methods=methods, kinds=kinds, table=table, plates=results,
                            source=source)


def read_labelled_folder(folder: str | Path) -> list[LabelledPlate]:
    """Every labelled point file in ``folder`` (and its sub-folders), sorted by path, read
    with :func:`plate_recon.lab.synthetic.read_plate`; ``name`` is the path below ``folder``.

    The kind is the file's ``# kind=NAME`` comment, else the sub-folder name, else "unknown".
    Raises :class:`InputError` for a file without a label column or a folder with no plates.
    """
    from ..io import POINT_SUFFIXES
    from .synthetic import read_plate

    folder = Path(folder)
    if not folder.is_dir():
        raise InputError("not a folder", path=folder)
    files = sorted(p for p in folder.rglob("*") if p.is_file()
                   and p.suffix.lower() in POINT_SUFFIXES)
    plates = []
    for path in files:
        plate = read_plate(path)
        rel = path.relative_to(folder)
        plate.name = str(rel)
        if plate.kind == "unknown" and len(rel.parts) > 1:
            plate.kind = rel.parts[0]
        plates.append(plate)
    if not plates:
        raise InputError("no labelled plate files found", path=folder)
    return plates


def evaluate_folder(
    folder: Path, *, methods: Sequence[str], config: ReconConfig = DEFAULT_CONFIG
) -> EvaluationReport:
    """Evaluate ``methods`` on every labelled plate (CSV x,y,z,label) in ``folder``."""
    return evaluate_plates(read_labelled_folder(folder), methods=methods, config=config,
                           source=str(folder))
