"""`plate-recon evaluate DIR [DIR ...]`: compare boundary classifiers on labelled plates.

What is measured is what the PIPELINE outputs: every plate goes through
:func:`plate_recon.classify` with each method, and its ``labels`` (0 interior, 1 boundary,
2 corner, 3 hole rim, one per input point) are compared with the file's labels, whatever the
classifier does with corners (any count) and holes. Per method and per group of plates:

* plates perfectly labelled: every point's label right (the hole label included);
* plates with all corners right: the set of points labelled corner equals the true set
  (none missed, none extra, whatever the count);
* plates with holes whose hole-rim set is exactly right;
* recall / precision / accuracy of the boundary class (labels 1, 2, 3 as positives) and the
  confusion counts TP / FP / TN / FN;
* plates on which the pipeline raised (counted as not perfect, every boundary point missed).

Groups: every set (a file's ``# set=`` line, else the name of the folder given) by kind, the
set as a whole, the set split by density (fewer than 70 points, 70 or more: the paper's real
plates had 72-181), and the same over all plates.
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
from ..labels import CORNER, HOLE, INTERIOR

if TYPE_CHECKING:
    from .plates import LabelledPlate

ALL = "all"
#: Plates with fewer points than this are "sparse" in the density split.
DENSE_FROM = 70
SPARSE_GROUP = f"points < {DENSE_FROM}"
DENSE_GROUP = f"points >= {DENSE_FROM}"

Labeller = Callable[[np.ndarray], np.ndarray]
"""Points (n, 3) mm -> labels (n,) int 0/1/2/3 (what the pipeline's classify returns)."""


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
    hole_plates: int = 0  # plates with at least one hole-rim point
    holes_right: int = 0  # of those, plates whose hole-rim set is exactly right
    errors: int = 0  # plates on which the pipeline raised
    seconds: float = 0.0

    _SUMMED = ("plates", "tp", "fp", "tn", "fn", "perfect", "corners_right", "hole_plates",
               "holes_right", "errors")

    def add(self, other: Counts) -> None:
        for name in self._SUMMED:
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
    set_name: str
    kind: str
    n_points: int
    method: str
    counts: Counts
    labels: np.ndarray | None  # (n,) int8 predicted labels, None when the pipeline raised
    error: str | None = None


def confusion(truth: np.ndarray, predicted: np.ndarray) -> Counts:
    """(n,) bool truth and prediction (True = boundary) -> one plate's :class:`Counts`
    (``perfect`` here means the boundary / interior split is right)."""
    t = np.asarray(truth, dtype=bool)
    p = np.asarray(predicted, dtype=bool)
    if t.shape != p.shape:
        raise PlateReconError(f"prediction has shape {p.shape}, labels {t.shape}")
    c = Counts(plates=1, tp=int((t & p).sum()), fp=int((~t & p).sum()),
               tn=int((~t & ~p).sum()), fn=int((t & ~p).sum()))
    c.perfect = int(c.fp == 0 and c.fn == 0)
    return c


def score_labels(truth: np.ndarray, predicted: np.ndarray) -> Counts:
    """Truth and predicted labels (n,) int 0/1/2/3 -> one plate's :class:`Counts`: confusion
    of the boundary class, perfect = every label equal, corners right = the same set of
    corner points, holes right = the same set of hole-rim points (plates with holes)."""
    t = np.asarray(truth).astype(int)
    p = np.asarray(predicted).astype(int)
    if t.shape != p.shape:
        raise PlateReconError(f"prediction has shape {p.shape}, labels {t.shape}")
    c = confusion(t != INTERIOR, p != INTERIOR)
    c.perfect = int(np.array_equal(t, p))
    c.corners_right = int(np.array_equal(t == CORNER, p == CORNER))
    if (t == HOLE).any():
        c.hole_plates = 1
        c.holes_right = int(np.array_equal(t == HOLE, p == HOLE))
    return c


def pipeline_labeller(method: str, config: ReconConfig = DEFAULT_CONFIG) -> Labeller:
    """The pipeline's labels with ``method``: ``plate_recon.classify(points).labels``."""
    from ..pipeline import classify

    def label(points: np.ndarray) -> np.ndarray:
        return classify(points, method=method, config=config).labels

    return label


def evaluate_plate(plate: LabelledPlate, *, method: str, config: ReconConfig = DEFAULT_CONFIG,
                   labeller: Labeller | None = None) -> PlateResult:
    """Label one plate with ``method`` through the pipeline (or ``labeller``) and score it."""
    label = labeller or pipeline_labeller(method, config)
    truth = np.asarray(plate.labels)
    set_name = plate.set_name or "unknown"
    t0 = time.perf_counter()
    try:
        predicted = np.asarray(label(np.asarray(plate.points, dtype=float)), dtype=np.int8)
        if predicted.shape != truth.shape:
            raise PlateReconError(f"{len(predicted)} labels for {len(truth)} points")
    except Exception as exc:  # noqa: BLE001 - a classifier failing on a plate is a result to count
        c = Counts(plates=1, fn=int((truth != INTERIOR).sum()), tn=int((truth == INTERIOR).sum()),
                   errors=1, seconds=time.perf_counter() - t0)
        if (truth == HOLE).any():
            c.hole_plates = 1
        return PlateResult(plate.name, set_name, str(plate.kind), len(truth), method, c, None,
                           f"{type(exc).__name__}: {exc}")
    c = score_labels(truth, predicted)
    c.seconds = time.perf_counter() - t0
    return PlateResult(plate.name, set_name, str(plate.kind), len(truth), method, c, predicted)


@dataclass
class EvaluationReport:
    """Results of :func:`evaluate_plates` / :func:`evaluate_folders`.

    ``table[(method, set, group)]`` = :class:`Counts`; ``set`` is a set name or "all";
    ``group`` a kind, "all", :data:`SPARSE_GROUP` or :data:`DENSE_GROUP`.
    """

    methods: list[str]
    sets: list[str]
    kinds: dict[str, list[str]]
    table: dict[tuple[str, str, str], Counts]
    plates: list[PlateResult] = field(default_factory=list)
    source: str = ""

    COLUMNS = ("set", "group", "method", "plates", "points", "recall", "precision", "accuracy",
               "TP", "FP", "TN", "FN", "perfect", "corners_right", "hole_plates", "holes_right",
               "errors", "seconds")

    def groups(self, set_name: str) -> list[str]:
        """Groups of a set in table order: its kinds, all, then the density split."""
        kinds = self.kinds.get(set_name, []) if set_name != ALL else []
        return [*kinds, ALL, SPARSE_GROUP, DENSE_GROUP]

    def counts(self, method: str, set_name: str = ALL, group: str = ALL) -> Counts:
        """The counts of one cell (empty counts for a group with no plate)."""
        return self.table.get((method, set_name, group), Counts())

    def rows(self) -> list[dict]:
        """One dict per (set, group, method) with plates; keys = :attr:`COLUMNS`."""
        out = []
        for s in [*self.sets, ALL]:
            for g in self.groups(s):
                for m in self.methods:
                    c = self.counts(m, s, g)
                    if not c.plates:
                        continue
                    out.append({
                        "set": s, "group": g, "method": m, "plates": c.plates, "points": c.points,
                        "recall": c.recall, "precision": c.precision, "accuracy": c.accuracy,
                        "TP": c.tp, "FP": c.fp, "TN": c.tn, "FN": c.fn, "perfect": c.perfect,
                        "corners_right": c.corners_right, "hole_plates": c.hole_plates,
                        "holes_right": c.holes_right, "errors": c.errors,
                        "seconds": round(c.seconds, 3),
                    })
        return out

    def to_markdown(self) -> str:
        """Markdown: plates perfect / corners right by set, kind and density (one column per
        method), then recall / precision by set."""
        lines = []
        if self.source:
            lines += [f"Pipeline labels (`plate_recon.classify`) on {self.source}", ""]
        heads = " | ".join(self.methods)
        lines += [
            "**Plates perfectly labelled / plates with all corners right** (perfect: every "
            "point's label right, hole label included; corners: the predicted corner set is "
            "the true one)",
            "",
            f"| set | group | plates | {heads} |",
            "|---|---|---:|" + "---:|" * len(self.methods),
        ]
        for s in [*self.sets, ALL]:
            for g in self.groups(s):
                first = self.counts(self.methods[0], s, g)
                if not first.plates:
                    continue
                cells = []
                for m in self.methods:
                    c = self.counts(m, s, g)
                    err = f" ({c.errors} failed)" if c.errors else ""
                    cells.append(f"{c.perfect} / {c.corners_right}{err}")
                name = f"**{s}**" if s == ALL else s
                group = f"**{g}**" if g == ALL else g
                lines.append(f"| {name} | {group} | {first.plates} | " + " | ".join(cells) + " |")
        lines.append("")
        holes = any(self.counts(m, s, ALL).hole_plates for m in self.methods for s in self.sets)
        if holes:
            lines += ["**Plates with holes whose hole-rim points are all labelled hole, and "
                      "only they**", "", f"| set | plates with holes | {heads} |",
                      "|---|---:|" + "---:|" * len(self.methods)]
            for s in [*self.sets, ALL]:
                first = self.counts(self.methods[0], s, ALL)
                if first.hole_plates:
                    cells = [str(self.counts(m, s, ALL).holes_right) for m in self.methods]
                    lines.append(f"| {s} | {first.hole_plates} | " + " | ".join(cells) + " |")
            lines.append("")
        lines += ["**Boundary points (labels 1, 2, 3 as positives): recall / precision**", "",
                  f"| set | plates | points | {heads} |",
                  "|---|---:|---:|" + "---:|" * len(self.methods)]
        for s in [*self.sets, ALL]:
            first = self.counts(self.methods[0], s, ALL)
            cells = [f"{_pct(self.counts(m, s, ALL).recall)} / {_pct(self.counts(m, s, ALL).precision)}"
                     for m in self.methods]
            lines.append(f"| {s} | {first.plates} | {first.points} | " + " | ".join(cells) + " |")
        lines.append("")
        return "\n".join(lines)

    def to_csv(self, path: str | Path) -> Path:
        """Write :meth:`rows` as CSV (header = :attr:`COLUMNS`), atomically; returns the path."""
        import io

        from ..io import write_text_atomic

        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=self.COLUMNS, lineterminator="\n")
        writer.writeheader()
        for row in self.rows():
            writer.writerow({k: (f"{v:.6f}" if isinstance(v, float) else v) for k, v in row.items()})
        return write_text_atomic(path, buf.getvalue())


def _pct(x: float) -> str:
    return "-" if not np.isfinite(x) else f"{100 * x:.2f}%"


def evaluate_plates(
    plates: Sequence[LabelledPlate], *, methods: Sequence[str],
    config: ReconConfig = DEFAULT_CONFIG, source: str = "",
    labellers: Mapping[str, Labeller] | None = None,
    progress: Callable[[str], None] | None = None,
) -> EvaluationReport:
    """Evaluate ``methods`` on labelled plates (``.name``, ``.kind``, ``.set_name``,
    ``.points`` (n, 3) mm, ``.labels`` (n,) 0/1/2/3).

    ``labellers`` maps method names to ``points -> labels`` callables used instead of the
    pipeline (tests, or a classifier not yet in the registry). ``progress`` gets a line per set.
    """
    methods = list(methods)
    if not methods:
        raise InputError("no methods to evaluate")
    sets: list[str] = []
    kinds: dict[str, list[str]] = {}
    for p in plates:
        s = p.set_name or "unknown"
        if s not in kinds:
            sets.append(s)
            kinds[s] = []
        if str(p.kind) not in kinds[s]:
            kinds[s].append(str(p.kind))
    for s in sets:
        kinds[s].sort()
    table: dict[tuple[str, str, str], Counts] = {}
    labellers = dict(labellers or {})
    from ..classifiers import available_methods

    unknown = [m for m in methods if m not in labellers and m not in available_methods()]
    if unknown:
        raise InputError(f"unknown method(s) {', '.join(unknown)}; known: "
                         f"{', '.join(available_methods())}")
    for m in methods:
        labellers.setdefault(m, pipeline_labeller(m, config))
    results = []
    done_sets: set[str] = set()
    for plate in plates:
        s = plate.set_name or "unknown"
        if progress is not None and s not in done_sets:
            done_sets.add(s)
            progress(f"evaluating set {s}")
        density = SPARSE_GROUP if plate.n < DENSE_FROM else DENSE_GROUP
        for m in methods:
            r = evaluate_plate(plate, method=m, config=config, labeller=labellers[m])
            for key in ((m, s, str(plate.kind)), (m, s, ALL), (m, s, density), (m, ALL, ALL),
                        (m, ALL, density)):
                table.setdefault(key, Counts()).add(r.counts)
            results.append(r)
    return EvaluationReport(methods=methods, sets=sets, kinds=kinds, table=table,
                            plates=results, source=source)


def read_labelled_folder(folder: str | Path) -> list[LabelledPlate]:
    """Every labelled point file in ``folder`` (and its sub-folders), sorted by path, read
    with :func:`plate_recon.lab.plates.read_plate`; ``name`` is the path below ``folder``.

    The kind is the file's ``# kind=`` line, else the sub-folder name, else "unknown"; the set
    is the file's ``# set=`` line, else the folder's own name. Truth files (``.npz``) are not
    point files and are skipped. Raises :class:`InputError` for a file without a label column
    or a folder with no plates.
    """
    from ..io import POINT_SUFFIXES
    from .plates import read_plate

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
        if not plate.set_name:
            plate.set_name = folder.resolve().name
        plates.append(plate)
    if not plates:
        raise InputError("no labelled plate files found", path=folder)
    return plates


def evaluate_folders(
    folders: Sequence[str | Path], *, methods: Sequence[str], config: ReconConfig = DEFAULT_CONFIG,
    progress: Callable[[str], None] | None = None,
) -> EvaluationReport:
    """Evaluate ``methods`` on every labelled plate in ``folders`` (each read with
    :func:`read_labelled_folder`)."""
    plates = [p for f in folders for p in read_labelled_folder(f)]
    source = ", ".join(f"`{f}`" for f in folders)
    return evaluate_plates(plates, methods=methods, config=config, source=source,
                           progress=progress)


def evaluate_folder(
    folder: str | Path, *, methods: Sequence[str], config: ReconConfig = DEFAULT_CONFIG
) -> EvaluationReport:
    """Evaluate ``methods`` on every labelled plate in ``folder``."""
    return evaluate_folders([folder], methods=methods, config=config)
