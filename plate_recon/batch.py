"""Batch conversion at shipyard scale: many point files -> STEP / IGES + a JSON report each.

A yard converts a whole block's plates overnight, so one bad file must cost one plate, not
the night:

* every plate runs in :func:`convert_plate`, which never raises for a bad plate: it returns a
  :class:`PlateOutcome` saying why, and leaves no output file for it;
* every write is atomic (temporary file, then rename), and a plate is *done* only when its
  JSON report exists (written last, after the geometry), so an interrupted run resumes where
  it stopped and ends with the same files as a clean run;
* plates run in worker processes (each loads the model and OCCT once); a worker that dies in
  native code costs only the plate it was converting;
* the same job runs on Dask distributed (a local cluster on loopback or a scheduler address),
  workers reading and writing a shared folder.

``OUT_DIR/summary.csv`` (:data:`SUMMARY_COLUMNS`) is rewritten atomically as plates finish,
and with it ``OUT_DIR/measure_here.csv`` (:data:`MEASURE_COLUMNS`): the places where one point
more, measured on a plate put to review, would settle a check that doubts it (a stakeout list
for the survey).
"""

from __future__ import annotations

import atexit
import contextlib
import csv
import glob
import io
import json
import multiprocessing
import os
import signal
import sys
import tempfile
import threading
import time
import uuid
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from .config import DEFAULT_CONFIG, DEFAULT_CORNER_RULE, DEFAULT_METHOD, ReconConfig
from .errors import PlateReconError
from .io import POINT_SUFFIXES, find_point_files, write_text_atomic

__all__ = [
    "FORMATS",
    "MEASURE_COLUMNS",
    "SUMMARY_COLUMNS",
    "BatchError",
    "BatchOptions",
    "BatchSummary",
    "PlateOutcome",
    "PlateTask",
    "collect_inputs",
    "convert_plate",
    "default_workers",
    "read_summary",
    "run_batch",
]

#: Output format -> file suffix.
FORMATS = {"step": ".step", "iges": ".igs"}
REPORT_SUFFIX = ".json"
SUMMARY_NAME = "summary.csv"
MEASURE_NAME = "measure_here.csv"
#: Columns of ``measure_here.csv``: one row per place on a plate put to review where a point
#: measured would settle the checks named (``;``-joined; the report's ``measure_at``): ``x``,
#: ``y``, ``z`` mm at ship coordinates, on the fitted face, to 0.1 mm. Plates in input order.
MEASURE_COLUMNS = ("name", "checks", "x", "y", "z", "input")
#: Key of a plate's report that holds its own options (``--plate-options``), when it has any.
PLATE_OPTIONS_KEY = "plate_options"
#: Columns of ``summary.csv``: one row per input plate, in input order. ``status`` is ``ok``,
#: ``review`` (written, but a self-check says the face may be wrong), ``skipped`` (done by an
#: earlier run) or ``failed`` (nothing written; ``error`` says why); ``reason`` names the
#: checks that put a plate to review, with their figures (also for a skipped plate that was
#: put to review when it was converted); ``points`` counts the input points,
#: ``boundary_points`` those labelled boundary, corner or hole, ``corners`` and ``holes`` the
#: outline's corners and the holes found, ``face`` ``coons`` or ``trimmed``, ``rmse`` and
#: ``max_error`` are the orthogonal point-to-surface distances (mm), ``seconds`` the wall
#: time of the plate in this run (0 for a skipped plate), ``input`` the point file,
#: ``options`` the plate's own options (``--plate-options``: ``holes=2;outline=trimmed``).
SUMMARY_COLUMNS = (
    "name", "status", "error", "reason", "points", "boundary_points", "corners", "holes", "face",
    "rmse", "max_error", "seconds", "input", "options",
)  # fmt: skip
#: Suffixes of a text file that lists point files, one path a line.
LIST_SUFFIXES = (".lst", ".list", ".txt")
#: Environment that keeps every worker on one thread: N workers on N cores, not N x N threads.
SINGLE_THREAD_ENV = {
    "OPENBLAS_NUM_THREADS": "1",
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "PLATE_RECON_TORCH_THREADS": "1",
}
_ERROR_CHARS = 400  # a summary error is one line of at most this many characters
#: Seconds to wait for a Dask scheduler given by address.
DASK_CONNECT_TIMEOUT_S = 30.0


class BatchError(PlateReconError):
    """The batch as a whole cannot run (no inputs, bad options, Dask unavailable)."""


ReconstructFn = Callable[..., Any]


@dataclass(frozen=True)
class BatchOptions:
    """How every plate of a batch is converted (picklable: it travels to the workers).

    Attributes:
        method: boundary classifier.
        config: tolerances and options of the pipeline.
        units: unit of the input coordinates.
        formats: output formats, a subset of :data:`FORMATS` (``"step"``, ``"iges"``).
        corner_rule: one of ``plate_recon.config.CORNER_RULES``.
        schema: STEP schema, ``"AP214"`` or ``"AP242"``.
        design: compare every plate with its design: a folder (matched by file name) or one
            STEP / IGES file (matched by position); None = no comparison.
        compare: the comparison's options (a ``plate_recon.asbuilt.CompareConfig``).
    """

    method: str = DEFAULT_METHOD
    config: ReconConfig = DEFAULT_CONFIG
    units: str = "mm"
    formats: tuple[str, ...] = ("step",)
    corner_rule: str = DEFAULT_CORNER_RULE
    schema: str = "AP214"
    design: str | None = None
    compare: Any = None

    def __post_init__(self) -> None:
        formats = tuple(dict.fromkeys(f.strip().lower() for f in self.formats if f.strip()))
        unknown = [f for f in formats if f not in FORMATS]
        if unknown or not formats:
            raise BatchError(
                f"unknown output format {', '.join(map(repr, unknown)) or '(none)'}; "
                f"use one or more of {', '.join(FORMATS)}"
            )
        object.__setattr__(self, "formats", formats)

    def output_names(self, name: str) -> list[str]:
        """File names (in the output folder) of the geometry of plate ``name``."""
        return [f"{name}{FORMATS[f]}" for f in self.formats]


@dataclass(frozen=True)
class PlateTask:
    """One plate: its output name (the file stem), its point file, and its own options where
    they differ from the batch's (``(option, value)`` pairs of
    :data:`plate_recon.plate_options.PLATE_OPTIONS`, from ``--plate-options``)."""

    name: str
    path: Path
    options: tuple[tuple[str, int | str], ...] = ()

    @property
    def options_text(self) -> str:
        """Its own options as ``summary.csv`` gives them (``holes=2;outline=trimmed``)."""
        from .plate_options import options_text

        return options_text(dict(self.options))

    def config(self, base: ReconConfig) -> ReconConfig:
        """The pipeline options of this plate: the batch's ``base`` with its own set."""
        from .plate_options import plate_config

        return plate_config(base, dict(self.options))


@dataclass(frozen=True)
class PlateOutcome:
    """What happened to one plate (a row of ``summary.csv``).

    Attributes:
        name: output name (file stem).
        status: ``"ok"`` (converted now), ``"review"`` (converted now, but a self-check
            says the face may be wrong), ``"skipped"`` (done by an earlier run) or
            ``"failed"``.
        error: one-line reason of a failure, else ``""``.
        reason: the failed self-checks of a plate put to review (now or when it was
            converted), else ``""``.
        points: input points; None when the plate failed.
        boundary_points: points labelled boundary, corner or hole.
        corners: corners of the outline.
        holes: holes of the plate.
        face: ``"coons"`` (four-sided patch) or ``"trimmed"``.
        rmse: RMS orthogonal distance of the points to the surface (mm).
        max_error: largest orthogonal distance (mm).
        seconds: wall time in this run (s).
        input: the point file.
        outputs: file names written in the output folder (geometry, then the report).
        options: the plate's own options (``--plate-options``) as ``option=value`` joined by
            ``;``, else ``""``.
        spots: a plate put to review: ``(checks, (x, y, z))`` where one point more would settle
            those checks (``;``-joined names; the report's ``measure_at``, ship mm).
    """

    name: str
    status: str
    error: str = ""
    reason: str = ""
    points: int | None = None
    boundary_points: int | None = None
    corners: int | None = None
    holes: int | None = None
    face: str = ""
    rmse: float | None = None
    max_error: float | None = None
    seconds: float = 0.0
    input: str = ""
    outputs: tuple[str, ...] = ()
    compare: dict[str, str] | None = None  # COMPARE_COLUMNS of a batch with --design
    options: str = ""
    spots: tuple[tuple[str, tuple[float, float, float]], ...] = ()

    @property
    def converted(self) -> bool:
        """True when the plate's outputs exist (converted now or earlier)."""
        return self.status in ("ok", "review", "skipped")

    @property
    def needs_review(self) -> bool:
        """Converted (now or earlier) with a self-check doubting the face."""
        return self.status == "review" or (self.status == "skipped" and bool(self.reason))

    def row(self) -> dict[str, str]:
        """The ``summary.csv`` row, every value a string."""

        def fmt(value: object) -> str:
            return "" if value is None else str(value)

        return {
            "name": self.name,
            "status": self.status,
            "error": self.error,
            "reason": self.reason,
            "points": fmt(self.points),
            "boundary_points": fmt(self.boundary_points),
            "corners": fmt(self.corners),
            "holes": fmt(self.holes),
            "face": self.face,
            "rmse": fmt(self.rmse),
            "max_error": fmt(self.max_error),
            "seconds": f"{self.seconds:.3f}",
            "input": self.input,
            "options": self.options,
            **(self.compare or {}),
        }


@dataclass
class BatchSummary:
    """Outcome of :func:`run_batch`: one :class:`PlateOutcome` per input, in input order."""

    outcomes: list[PlateOutcome] = field(default_factory=list)
    output_dir: Path | None = None
    seconds: float = 0.0
    workers: int = 1

    @property
    def all_ok(self) -> bool:
        """True when every plate is converted (now or by an earlier run)."""
        return all(o.converted for o in self.outcomes)

    @property
    def failed(self) -> list[PlateOutcome]:
        return [o for o in self.outcomes if o.status == "failed"]

    @property
    def to_review(self) -> list[PlateOutcome]:
        """Plates written whose self-checks doubt the face (now or in an earlier run)."""
        return [o for o in self.outcomes if o.needs_review]

    def count(self, status: str) -> int:
        return sum(o.status == status for o in self.outcomes)

    @property
    def summary_path(self) -> Path | None:
        return None if self.output_dir is None else self.output_dir / SUMMARY_NAME

    def describe(self) -> str:
        """One line: counts, time and throughput."""
        done = self.count("ok") + self.count("review")
        rate = f", {done / self.seconds:.2f} plates/s" if done and self.seconds > 0 else ""
        review = len(self.to_review)
        return (
            f"{done} converted, {self.count('skipped')} already done, {self.count('failed')} failed "
            f"of {len(self.outcomes)} plates in {self.seconds:.1f} s with {self.workers} "
            f"worker{'s' if self.workers != 1 else ''}{rate}"
            + (f"; {review} to review ({self.count('ok')} ok)" if review else "")
        )


# ----------------------------------------------------------------------------------- inputs


def _one_line(text: str) -> str:
    line = " ".join(str(text).split())
    return line if len(line) <= _ERROR_CHARS else line[: _ERROR_CHARS - 3] + "..."


def _is_point_line(line: str) -> bool:
    """A data line of a point file: at least three numbers."""
    count = 0
    for token in line.replace(",", " ").replace(";", " ").split():
        try:
            float(token)
        except ValueError:
            continue
        count += 1
    return count >= 3


def _looks_like_list(path: Path) -> bool:
    """True when ``path`` lists paths rather than holding points (first data line decides)."""
    if path.suffix.lower() not in POINT_SUFFIXES:
        return True
    if path.suffix.lower() not in LIST_SUFFIXES:
        return False
    try:
        with path.open("r", encoding="utf-8", errors="replace") as handle:
            for raw in handle:
                line = raw.strip()
                if line and not line.startswith(("#", "//")):
                    return not _is_point_line(line)
    except OSError:
        return False
    return False


def _read_list(path: Path) -> list[Path]:
    """Paths listed in ``path``, one a line (``#`` comments); relative ones are relative to it."""
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise BatchError(f"{path}: cannot read the list of point files: {exc.strerror or exc}") from None
    paths = []
    for raw in text.splitlines():
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        p = Path(line).expanduser()
        paths.append(p if p.is_absolute() else path.parent / p)
    if not paths:
        raise BatchError(f"{path}: the list of point files is empty")
    return paths


def collect_inputs(spec: str | os.PathLike | Sequence[str | os.PathLike]) -> list[Path]:
    """The point files of a batch, in order.

    Args:
        spec: a folder (its point files, sorted by name), a glob pattern (``"block7/*.xyz"``,
            ``"**"`` recursive; sorted), a text file listing point files one a line (``#``
            comments, paths relative to the list file), a single point file, or a sequence of
            paths.

    Raises:
        BatchError: nothing to convert, or no such folder, file or pattern.
    """
    if not isinstance(spec, (str, os.PathLike)):
        paths = [Path(p) for p in spec]
        if not paths:
            raise BatchError("no point files given")
        return paths
    path = Path(spec).expanduser()
    if path.is_dir():
        paths = find_point_files(path)
        if not paths:
            raise BatchError(f"{path}: no point files ({' '.join(POINT_SUFFIXES)}) in this folder")
        return paths
    if path.is_file():
        return _read_list(path) if _looks_like_list(path) else [path]
    text = os.fspath(spec)
    if glob.has_magic(text):
        paths = sorted(Path(p) for p in glob.glob(os.path.expanduser(text), recursive=True))
        paths = [p for p in paths if p.is_file()]
        if not paths:
            raise BatchError(f"the pattern {text!r} matches no files")
        return paths
    raise BatchError(f"{text}: no such folder, file or pattern")


def _plan(paths: Sequence[Path]) -> tuple[list[PlateTask], dict[int, PlateOutcome]]:
    """Tasks named by file stem; a later input with a stem already taken fails (outputs collide)."""
    tasks: list[PlateTask] = []
    failures: dict[int, PlateOutcome] = {}
    first: dict[str, Path] = {}
    for i, path in enumerate(paths):
        task = PlateTask(name=path.stem, path=path)
        tasks.append(task)
        if task.name in first:
            failures[i] = PlateOutcome(
                task.name, "failed",
                _one_line(f"{path}: another input, {first[task.name]}, has the same name "
                          f"{task.name!r}: their outputs would overwrite each other; rename one"),
                input=str(path),
            )  # fmt: skip
        else:
            first[task.name] = path
    return tasks, failures


def _with_plate_options(tasks: list[PlateTask],
                        plate_options: str | os.PathLike | Mapping[str, Mapping[str, int | str]]
                        ) -> list[PlateTask]:
    """``tasks`` with their own options (:mod:`plate_recon.plate_options`), checked before
    anything is converted."""
    from .errors import InputError
    from .plate_options import parse_option, plate_name, read_plate_options

    source = None
    if isinstance(plate_options, (str, os.PathLike)):
        source = Path(plate_options)
        table = read_plate_options(source)
    else:
        try:
            table = {plate_name(str(name)): {c: parse_option(c, v) for c, v in opts.items()}
                     for name, opts in plate_options.items()}
        except ValueError as exc:
            raise BatchError(f"plate options: {exc}") from None
    names = {task.name for task in tasks}
    missing = [name for name in table if name not in names]
    if missing:
        shown = ", ".join(map(repr, missing[:5])) + (" ..." if len(missing) > 5 else "")
        problem = (f"{len(missing)} plate(s) named in the plate options are not among the "
                   f"inputs: {shown}")
        if source is None:
            raise BatchError(problem)
        raise InputError(problem, path=source)
    return [replace(task, options=tuple(sorted(table.get(task.name, {}).items())))
            for task in tasks]


# ------------------------------------------------------------------------------ one plate


def _report_outcome(task: PlateTask, report: dict, status: str, seconds: float) -> PlateOutcome:
    surface = report.get("surface") or {}
    labels = report.get("labels") or []
    review = report.get("status") == "review"
    return PlateOutcome(
        name=task.name,
        status="review" if review and status == "ok" else status,
        reason=_one_line(report.get("reason", "")) if review else "",
        points=int(report["points"]) if "points" in report else None,
        boundary_points=sum(1 for lab in labels if lab != "interior"),
        corners=len(report["corners"]) if "corners" in report else None,
        holes=len(report.get("holes", [])) if "corners" in report else None,
        face=str(surface.get("kind", "")),
        rmse=surface.get("rmse"),
        max_error=surface.get("max_error"),
        seconds=round(seconds, 3),
        input=str(task.path),
        outputs=(*report.get("outputs", ()), f"{task.name}{REPORT_SUFFIX}"),
        compare=_compare_fields(report),
        spots=_spots(report) if review else (),
    )


def _spots(report: dict) -> tuple[tuple[str, tuple[float, float, float]], ...]:
    """The report's failed checks that name where to measure, one entry per place (checks
    naming the same place joined by ``;``), in the report's order."""
    places: dict[tuple[float, float, float], list[str]] = {}
    for check in report.get("checks", ()):
        if not check.get("passed", True) and check.get("measure_at"):
            places.setdefault(tuple(float(x) for x in check["measure_at"]), []).append(check["name"])
    return tuple((";".join(names), at) for at, names in places.items())


def _measure_text(outcomes: Sequence[PlateOutcome]) -> str:
    """``measure_here.csv``: :data:`MEASURE_COLUMNS`, a row per place of each review plate."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(MEASURE_COLUMNS)
    for o in outcomes:             # only a plate put to review has spots (_report_outcome)
        for checks, (x, y, z) in o.spots:
            writer.writerow([o.name, checks, f"{x:.1f}", f"{y:.1f}", f"{z:.1f}", o.input])
    return buf.getvalue()


def _compare_fields(report: dict) -> dict[str, str] | None:
    if "compare" not in report:
        return None
    from .asbuilt.batch import summary_fields

    return summary_fields(report["compare"])


def _done_report(out_dir: Path, task: PlateTask, options: BatchOptions) -> dict | None:
    """The report of a plate converted earlier into every requested format with the same
    per-plate options, else None."""
    name = task.name
    report_path = out_dir / f"{name}{REPORT_SUFFIX}"
    try:
        report = json.loads(report_path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(report, dict) or report.get(PLATE_OPTIONS_KEY, {}) != dict(task.options):
        return None
    outputs = set(report.get("outputs") or ())
    for fname in options.output_names(name):
        if fname not in outputs or not (out_dir / fname).is_file():
            return None
    if options.design is not None:  # compared, with the same design, mode and tolerance
        from .asbuilt.batch import compared_alike

        if not compared_alike(report.get("compare"), name, options.design, options.compare):
            return None
    return report


def _plate_files(out_dir: Path, name: str) -> list[Path]:
    return [out_dir / f"{name}{s}" for s in (*FORMATS.values(), REPORT_SUFFIX)]


def _remove_partials(out_dir: Path, name: str) -> None:
    """Temporary files of this plate left by a killed run (atomic_write names them .NAME.*.part)."""
    for target in _plate_files(out_dir, name):
        for tmp in out_dir.glob(f".{glob.escape(target.name)}.*.part"):
            with contextlib.suppress(OSError):
                tmp.unlink()


def _remove_outputs(out_dir: Path, name: str) -> None:
    """No output file may remain for a failed plate, not even one of an earlier run."""
    for target in _plate_files(out_dir, name):
        with contextlib.suppress(FileNotFoundError):
            target.unlink()


def _default_reconstruct(path: Path, **kwargs: Any) -> Any:
    from .pipeline import reconstruct

    return reconstruct(path, **kwargs)


# Worker-process state. A signal interrupts the plate being converted (atomic writes clean up
# after themselves); between plates it is ignored so that the parent shuts the pool down in
# order instead of workers dying with tracebacks.
_IN_TASK = False
_INTERRUPTED = False
_WARM: set[tuple] = set()


def _on_worker_signal(signum: int, frame: object) -> None:
    global _INTERRUPTED
    if _IN_TASK and not _INTERRUPTED:
        _INTERRUPTED = True  # once: a second signal must not break the clean-up of the first
        raise KeyboardInterrupt


def _warmup_points() -> np.ndarray:
    """``(36, 3) float``: a gently curved 6 x 6 grid plate, 1000 mm across."""
    u, v = np.meshgrid(np.linspace(0.0, 1000.0, 6), np.linspace(0.0, 800.0, 6))
    z = 2e-5 * (u - 500.0) ** 2 + 1e-5 * (v - 400.0) ** 2
    return np.column_stack([u.ravel(), v.ravel(), z.ravel()])


def warm_up(options: BatchOptions) -> None:
    """Load what every plate needs once per process: OCCT and its STEP / IGES translators, torch
    and the classifier's model.

    A small plate is reconstructed and written to a temporary folder, which loads the model
    through the classifier's own per-process cache and initialises the translators, so that the
    first real plate is timed like the others. A failure here is ignored on purpose: the first
    real plate reports it, with its name.
    """
    key = (options.method, options.config, options.corner_rule, options.formats)
    if key in _WARM:
        return
    _WARM.add(key)
    try:
        from .pipeline import reconstruct

        result = reconstruct(_warmup_points(), method=options.method, config=options.config,
                             corner_rule=options.corner_rule)
        with tempfile.TemporaryDirectory(prefix="plate-recon-warmup-") as tmp:
            if "step" in options.formats:
                result.write_step(Path(tmp) / "w.step", schema=options.schema)
            if "iges" in options.formats:
                result.write_iges(Path(tmp) / "w.igs")
    except Exception:  # noqa: BLE001, S110 - see the docstring
        pass


def _exit_now() -> None:
    """A worker's last act: flush its streams and leave without the interpreter's clean-up.

    Tearing down the OCCT bindings' thousands of Python types takes 0.3-0.6 s a process, which
    the parent waits for at the end of every batch. Nothing is lost: a worker's results went
    back through a synchronous pipe and every file it wrote is complete and closed before its
    plate is reported.
    """
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    os._exit(0)


def _init_worker(options: BatchOptions, do_warm_up: bool) -> None:
    """ProcessPoolExecutor initializer: signals, one thread, the model loaded once, a quick
    exit (:func:`_exit_now`)."""
    atexit.register(_exit_now)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _on_worker_signal)
    os.environ.update(SINGLE_THREAD_ENV)
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)
    if do_warm_up:
        warm_up(options)


def convert_plate(
    task: PlateTask,
    out_dir: str | os.PathLike,
    options: BatchOptions,
    reconstruct_fn: ReconstructFn | None = None,
) -> PlateOutcome:
    """Convert one plate: geometry files first, then the JSON report that marks it done.

    Never raises for a bad plate: a :class:`~plate_recon.errors.PlateReconError` (bad input,
    classification, ordering, fit, export) or any other exception gives a ``"failed"``
    outcome with a one-line reason, and every output file of the plate is removed.
    ``KeyboardInterrupt`` (Ctrl-C, SIGTERM in a worker) propagates: the plate is then not
    done, and the next run converts it again.

    Args:
        task: the plate.
        out_dir: output folder (shared by all workers).
        options: conversion options.
        reconstruct_fn: replaces :func:`plate_recon.reconstruct` (same signature), for tests.
    """
    global _IN_TASK, _INTERRUPTED
    out = Path(out_dir)
    start = time.perf_counter()
    _IN_TASK, _INTERRUPTED = True, False
    try:
        _remove_partials(out, task.name)
        # The report marks the plate done: drop an old one before touching the geometry, so
        # that a crash part-way through a redo cannot leave an old report beside new files.
        (out / f"{task.name}{REPORT_SUFFIX}").unlink(missing_ok=True)
        fn = reconstruct_fn or _default_reconstruct
        result = fn(task.path, method=options.method, config=task.config(options.config),
                    units=options.units, corner_rule=options.corner_rule)
        outputs = []
        for fmt, fname in zip(options.formats, options.output_names(task.name)):
            if fmt == "step":
                result.write_step(out / fname, schema=options.schema)
            else:
                result.write_iges(out / fname)
            outputs.append(fname)
        # File names relative to the output folder: the folder can move, or be mounted at
        # another path on a Dask worker, and the reports stay right.
        report = result.report(outputs=outputs)
        if task.options:
            report[PLATE_OPTIONS_KEY] = dict(task.options)
        if options.design is not None:
            from .asbuilt.batch import compare_in_batch

            report["compare"] = compare_in_batch(task.name, task.path, result,
                                                 design=options.design, config=options.compare)
        write_text_atomic(out / f"{task.name}{REPORT_SUFFIX}", json.dumps(report, indent=1))
        return _report_outcome(task, report, "ok", time.perf_counter() - start)
    except Exception as exc:  # noqa: BLE001 - one bad plate must not stop the batch
        _remove_outputs(out, task.name)
        if isinstance(exc, PlateReconError):
            message = str(exc)
            if str(task.path) not in message:  # the reader names the file; later steps do not
                message = f"{task.path}: {message}"
        else:
            message = f"{task.path}: internal error: {type(exc).__name__}: {exc}"
        return PlateOutcome(task.name, "failed", _one_line(message),
                            seconds=round(time.perf_counter() - start, 3), input=str(task.path))
    finally:
        _IN_TASK = False


# ------------------------------------------------------------------------------- summary


def _summary_text(outcomes: Sequence[PlateOutcome], columns: Sequence[str] = SUMMARY_COLUMNS) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    for outcome in outcomes:
        writer.writerow(outcome.row())
    return buffer.getvalue()


def read_summary(path: str | os.PathLike) -> list[dict[str, str]]:
    """Rows of a ``summary.csv`` (every value a string)."""
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


class _Progress:
    """A progress bar with ETA on a terminal, one plain line per plate otherwise (a log)."""

    def __init__(self, total: int, *, stream: TextIO, bar: bool) -> None:
        self.total = total
        self.stream = stream
        self.bar = bar
        self.done = 0
        self.start = time.perf_counter()
        self._drawn = False

    def _eta(self) -> str:
        elapsed = time.perf_counter() - self.start
        if not self.done:
            return "ETA --:--"
        left = elapsed / self.done * (self.total - self.done)
        return f"ETA {int(left // 3600)}:{int(left % 3600 // 60):02d}:{int(left % 60):02d}"

    def update(self, outcome: PlateOutcome) -> None:
        self.done += 1
        if outcome.status == "ok":
            what = f"ok {outcome.seconds:.2f} s, rmse {outcome.rmse} mm"
        elif outcome.status == "review":
            what = f"review {outcome.seconds:.2f} s, rmse {outcome.rmse} mm: {outcome.reason}"
        else:
            what = f"{outcome.status} {outcome.error}".rstrip()
        if not self.bar:
            print(f"[{self.done}/{self.total}] {outcome.name}: {what}", file=self.stream, flush=True)
            return
        if outcome.status in ("failed", "review"):
            print(f"\r\033[K{outcome.name}: {what}", file=self.stream)
        width = 30
        filled = int(width * self.done / max(self.total, 1))
        elapsed = time.perf_counter() - self.start
        rate = self.done / elapsed if elapsed > 0 else 0.0
        print(f"\r\033[K[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} "
              f"{rate:.2f} plates/s {self._eta()}", end="", file=self.stream, flush=True)
        self._drawn = True

    def close(self) -> None:
        if self._drawn:
            print(file=self.stream, flush=True)


# ------------------------------------------------------------------------------ executors


def default_workers() -> int:
    """Worker processes by default: the cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


@contextlib.contextmanager
def _single_threaded_children() -> Iterator[None]:
    """Child processes started inside inherit :data:`SINGLE_THREAD_ENV`.

    The variables must be set before a child imports numpy (BLAS reads them once, at load), so
    they are set here, in the parent, for as long as children are being started. The parent
    has numpy loaded already and is not affected.
    """
    saved = {k: os.environ.get(k) for k in SINGLE_THREAD_ENV}
    os.environ.update(SINGLE_THREAD_ENV)
    try:
        yield
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


@contextlib.contextmanager
def _signal_handlers(handler: Callable[[int, object], None],
                     signals: Sequence[signal.Signals]) -> Iterator[None]:
    """``handler`` for ``signals`` while the block runs, the previous handlers after it (a no-op
    off the main thread, where signals cannot be caught)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {sig: signal.signal(sig, handler) for sig in signals}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM to the batch behaves as Ctrl-C: stop, clean up, keep what is done."""

    def handler(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    with _signal_handlers(handler, (signal.SIGTERM,)):
        yield


@contextlib.contextmanager
def _signals_as_event() -> Iterator[threading.Event]:
    """Ctrl-C and SIGTERM set the yielded event instead of raising (off the main thread, where
    signals cannot be caught, it is never set).

    The pool loop polls the event between waits: a ``KeyboardInterrupt`` raised wherever the
    signal lands could leave a lock of ``concurrent.futures.wait`` held, so that the pool's
    manager thread, setting a finished plate's result, and then its shutdown would hang for
    ever. (A 2-worker interrupt test hung once so on a busy machine; its cause was not
    confirmed, and this is the one place found where a signal could leave a lock held.)
    """
    event = threading.Event()
    with _signal_handlers(lambda signum, frame: event.set(), (signal.SIGINT, signal.SIGTERM)):
        yield event


#: Seconds between the pool loop's looks at the stop event (an interrupt's latency).
_POLL_S = 0.05

Item = tuple[int, PlateTask]
OnDone = Callable[[int, PlateOutcome], None]


def _crash_outcome(task: PlateTask, detail: str) -> PlateOutcome:
    return PlateOutcome(task.name, "failed",
                        _one_line(f"{task.path}: the worker process died while converting this "
                                  f"plate ({detail})"),
                        input=str(task.path))  # fmt: skip


def _run_serial(items: Sequence[Item], out: Path, options: BatchOptions,
                fn: ReconstructFn | None, on_done: OnDone) -> None:
    if fn is None:
        warm_up(options)
    for i, task in items:
        on_done(i, convert_plate(task, out, options, fn))


def _pool_pass(queue: deque[Item], workers: int, out: Path, options: BatchOptions,
               fn: ReconstructFn | None, on_done: OnDone) -> list[Item]:
    """Run the queue on a fresh pool; on a worker crash return the plates in flight."""
    ctx = multiprocessing.get_context("spawn")  # fork would copy the parent's threads and locks
    before = set(multiprocessing.active_children())
    executor = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker,
                                   initargs=(options, fn is None))
    # At most `workers` plates are submitted at a time, so the plates in flight when a worker
    # dies are the only suspects, and an interrupt has almost nothing to cancel.
    inflight: dict[Future, Item] = {}
    # Signals set `stop` (polled between waits) instead of raising inside `wait`.
    with _signals_as_event() as stop:
        try:
            while queue or inflight:
                if stop.is_set():
                    raise KeyboardInterrupt
                while queue and len(inflight) < workers:
                    item = queue.popleft()
                    inflight[executor.submit(convert_plate, item[1], out, options, fn)] = item
                done, _ = wait(inflight, timeout=_POLL_S, return_when=FIRST_COMPLETED)
                for future in done:
                    item = inflight.pop(future)
                    try:
                        outcome = future.result()
                    except BrokenProcessPool:
                        return [item, *inflight.values()]
                    except Exception as exc:  # noqa: BLE001 - e.g. an unpicklable result
                        outcome = PlateOutcome(item[1].name, "failed",
                                               _one_line(f"{item[1].path}: worker error: "
                                                         f"{type(exc).__name__}: {exc}"),
                                               input=str(item[1].path))  # fmt: skip
                    on_done(item[0], outcome)
            return []
        except BaseException:
            # Ctrl-C or SIGTERM: interrupt the plates being converted (their atomic writes clean up)
            # and stop the pool without starting anything new.
            executor.shutdown(wait=False, cancel_futures=True)
            children = [p for p in multiprocessing.active_children() if p not in before]
            for p in children:
                with contextlib.suppress(OSError):
                    os.kill(p.pid, signal.SIGINT)
            deadline = time.monotonic() + 10.0
            for p in children:
                p.join(max(0.0, deadline - time.monotonic()))
                if p.is_alive():
                    p.kill()
            executor.shutdown(wait=True, cancel_futures=True)
            # Plates that finished while stopping are done: say so in the summary.
            for future, item in inflight.items():
                if future.done() and not future.cancelled() and future.exception() is None:
                    on_done(item[0], future.result())
            raise
        finally:
            executor.shutdown(wait=True, cancel_futures=True)


def _run_pool(items: Sequence[Item], workers: int, out: Path, options: BatchOptions,
              fn: ReconstructFn | None, on_done: OnDone) -> None:
    queue: deque[Item] = deque(items)
    while queue:
        suspects = _pool_pass(queue, workers, out, options, fn, on_done)
        if len(suspects) == 1:
            on_done(suspects[0][0], _crash_outcome(suspects[0][1], "a crash in native code?"))
            continue
        # Several plates were in flight: run each alone to pin the crash on the one causing it.
        for item in suspects:
            again = _pool_pass(deque([item]), 1, out, options, fn, on_done)
            if again:
                on_done(item[0], _crash_outcome(item[1], "it crashed the worker twice"))


def _run_dask(items: Sequence[Item], workers: int, scheduler: str | None, out: Path,
              options: BatchOptions, fn: ReconstructFn | None, on_done: OnDone) -> None:
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise BatchError(
            "Dask is not installed: pip install 'plate-recon[dask]' (dask[distributed])"
        ) from None
    cluster = None
    try:
        if scheduler is None:
            # Loopback only: the local cluster is not reachable from the network.
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   host="127.0.0.1", dashboard_address=None)
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout=DASK_CONNECT_TIMEOUT_S)
            except (OSError, TimeoutError) as exc:
                raise BatchError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
    except BaseException:
        if cluster is not None:
            cluster.close()
        raise
    token = uuid.uuid4().hex[:12]
    futures: dict[Any, Item] = {}
    try:
        for i, task in items:
            # Workers read the point file and write the outputs themselves: the folders must be
            # shared (the same paths on every worker).
            fut = client.submit(convert_plate, task, str(out), options, fn,
                                key=f"plate-recon-{token}-{i}", pure=False)
            futures[fut] = (i, task)
        for fut in as_completed(list(futures)):
            i, task = futures[fut]
            try:
                outcome = fut.result()
            except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker after repeated crashes
                outcome = PlateOutcome(task.name, "failed",
                                       _one_line(f"{task.path}: Dask worker error: "
                                                 f"{type(exc).__name__}: {exc}"),
                                       input=str(task.path))  # fmt: skip
            on_done(i, outcome)
    finally:
        with contextlib.suppress(Exception):
            client.cancel(list(futures))
        client.close()
        if cluster is not None:
            cluster.close()


# ---------------------------------------------------------------------------------- batch


def run_batch(
    inputs: str | os.PathLike | Sequence[str | os.PathLike],
    output_dir: str | os.PathLike,
    *,
    method: str = DEFAULT_METHOD,
    config: ReconConfig = DEFAULT_CONFIG,
    units: str = "mm",
    formats: Sequence[str] = ("step",),
    force: bool = False,
    corner_rule: str = DEFAULT_CORNER_RULE,
    schema: str = "AP214",
    workers: int | None = None,
    dask: bool = False,
    scheduler: str | None = None,
    progress: bool | None = None,
    stream: TextIO | None = None,
    reconstruct_fn: ReconstructFn | None = None,
    design: str | os.PathLike | None = None,
    compare: Any = None,
    plate_options: str | os.PathLike | Mapping[str, Mapping[str, int | str]] | None = None,
) -> BatchSummary:
    """Convert many plates: ``OUT_DIR/<name>.step`` (``.igs``), ``<name>.json``, ``summary.csv``,
    ``measure_here.csv`` (where to measure one point more on the plates put to review).

    Plates whose report exists (with every requested format) are skipped unless ``force``; a
    failed plate leaves no output and is retried by the next run. ``summary.csv`` is rewritten
    atomically as plates finish and once more at the end, also after Ctrl-C / SIGTERM, which
    re-raise ``KeyboardInterrupt`` once the workers have stopped.

    Args:
        inputs: a folder, a glob pattern, a file listing point files, or a sequence of paths
            (see :func:`collect_inputs`).
        output_dir: output folder (created).
        method, config, units, corner_rule: passed to :func:`plate_recon.reconstruct`.
        formats: ``"step"`` and/or ``"iges"``.
        force: convert again plates already done.
        schema: STEP schema.
        workers: worker processes (None: :func:`default_workers`; 1 without Dask: in this
            process).
        dask: run on a local Dask cluster on loopback (``workers`` processes).
        scheduler: run on the Dask scheduler at this address (``tcp://host:8786``); the input
            and output folders must be shared with its workers.
        progress: progress bar with ETA (True), plain lines (False); None: a bar when
            ``stream`` is a terminal.
        stream: where progress goes (default stdout).
        reconstruct_fn: replaces :func:`plate_recon.reconstruct` (picklable for workers), for
            tests.
        design: compare every plate with its design (a folder of STEP / IGES files named like
            the plates, or one file whose faces the plates are matched to by position);
            ``summary.csv`` then has the :data:`plate_recon.asbuilt.batch.COMPARE_COLUMNS` too.
        compare: options of the comparison (``plate_recon.asbuilt.CompareConfig``; default
            its defaults).
        plate_options: the plates whose options differ from the batch's: a table
            (:mod:`plate_recon.plate_options`) or plate name -> ``{"holes": 2, "corners": 5,
            "outline": "trimmed"}`` (any of the three). A plate done earlier with other
            options of its own is done again.

    Raises:
        BatchError: no inputs or bad options (nothing is converted).
        InputError: a bad plate options table, or one naming a plate that is not an input
            (nothing is converted; the message names the table).
    """
    start = time.perf_counter()
    columns: tuple[str, ...] = SUMMARY_COLUMNS
    if design is not None:
        from .asbuilt import CompareConfig
        from .asbuilt.batch import COMPARE_COLUMNS

        if not Path(design).exists():
            raise BatchError(f"{design}: no such design file or folder")
        compare = CompareConfig(units=units, method=method, recon=config) if compare is None else compare
        columns = SUMMARY_COLUMNS + COMPARE_COLUMNS
        design = str(design)
    options = BatchOptions(method=method, config=config, units=units, formats=tuple(formats),
                           corner_rule=corner_rule, schema=schema, design=design, compare=compare)
    if workers is not None and workers < 1:
        raise BatchError(f"workers must be at least 1, got {workers}")
    paths = collect_inputs(inputs)
    tasks, outcomes = _plan(paths)
    if plate_options is not None:
        tasks = _with_plate_options(tasks, plate_options)
    out = Path(output_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BatchError(f"{out}: cannot create the output folder: {exc.strerror or exc}") from None
    for tmp in out.glob(f".{SUMMARY_NAME}.*.part"):
        with contextlib.suppress(OSError):
            tmp.unlink()

    todo: list[Item] = []
    for i, task in enumerate(tasks):
        if i in outcomes:
            continue
        report = None if force else _done_report(out, task, options)
        if report is not None:
            outcomes[i] = replace(_report_outcome(task, report, "skipped", 0.0),
                                  options=task.options_text)
        else:
            todo.append((i, task))

    n_workers = min(workers or default_workers(), max(1, len(todo)))
    stream = sys.stdout if stream is None else stream
    bar = progress if progress is not None else bool(getattr(stream, "isatty", lambda: False)())
    reporter = _Progress(len(todo), stream=stream, bar=bar)
    last_write = [0.0]

    def write_summary() -> None:
        done = [outcomes[i] for i in sorted(outcomes)]
        write_text_atomic(out / SUMMARY_NAME, _summary_text(done, columns))
        write_text_atomic(out / MEASURE_NAME, _measure_text(done))
        last_write[0] = time.monotonic()

    def on_done(i: int, outcome: PlateOutcome) -> None:
        outcomes[i] = replace(outcome, options=tasks[i].options_text)
        reporter.update(outcome)
        if time.monotonic() - last_write[0] > 1.0:  # a current summary, without O(n^2) writes
            write_summary()

    try:
        with _sigterm_as_interrupt():
            write_summary()
            if not todo:
                pass
            elif dask or scheduler is not None:
                with _single_threaded_children():
                    _run_dask(todo, n_workers, scheduler, out, options, reconstruct_fn, on_done)
            elif n_workers == 1:
                _run_serial(todo, out, options, reconstruct_fn, on_done)
            else:
                with _single_threaded_children():
                    _run_pool(todo, n_workers, out, options, reconstruct_fn, on_done)
    finally:
        reporter.close()
        write_summary()
    return BatchSummary(outcomes=[outcomes[i] for i in range(len(tasks))], output_dir=out,
                        seconds=time.perf_counter() - start, workers=n_workers)
