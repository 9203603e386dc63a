"""As-built against design (issue 13): accuracy of the deviations, verdicts and speed.

One command::

    OPENBLAS_NUM_THREADS=1 python benchmarks/compare.py     # writes the tables into docs/compare.md

Pairs: ``--analytic`` design faces on analytic patches, ``--hull-plates`` cut from the real
hulls in ``--hulls`` (full scale) and ``--large`` analytic ones measured densely (about 300-500
points), made by :mod:`plate_recon.lab.formed` on the held-out seed
(``--seed`` to tune on another, e.g. ``lab.formed.FORMED_DEV_SEED``): forming errors of 1-8 mm
vanishing at the edges, measuring noise 0.2 mm, half the plates out of place (35 % by 1-4 deg
and up to 300 mm, 15 % by 20-180 deg and 1-10 m). Every pair is written as a point file and a
STEP design, and compared from those files.

Per align mode:

* within 0.35 mm: plates whose deviations are within 0.35 mm RMS of the truth (the forming
  error for ``boundary``; what an ideal best fit leaves of it for ``best-fit``; ``none`` is
  judged on the plates in place only); target >= 95 %;
* verdicts: the tolerance (2-6 mm, drawn per plate) verdict against the true one, on the plates
  whose largest true error is more than 0.6 mm from the tolerance (target: every one);
* speed: every plate through the batch's per-plate function (``batch.convert_plate`` with a
  design folder: reading, reconstruction, STEP, comparison, report), seconds per plate of
  100-500 points, CPU and wall.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

import argparse  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from plate_recon.asbuilt import CompareConfig, compare  # noqa: E402
from plate_recon.errors import PlateReconError  # noqa: E402
from plate_recon.lab.datasets import DEFAULT_HULL_DIR  # noqa: E402
from plate_recon.lab.formed import FORMED_HELDOUT_SEED, FormedPair, formed_dataset  # noqa: E402

MODES = ("boundary", "best-fit", "none")
TARGET_RMS_MM = 0.35
TARGET_SHARE = 0.95
VERDICT_MARGIN_MM = 0.6
TOLERANCE_MM = (2.0, 6.0)
TIME_RANGE = (100, 500)
TARGET_S = 0.5
PICTURE_TOLERANCE_MM = 3.0
BEGIN = "<!-- benchmarks/compare.py: begin -->"
END = "<!-- benchmarks/compare.py: end -->"


@dataclass
class Row:
    name: str
    source: str
    placement: str
    mode: str
    n: int
    tolerance: float
    true_max: float
    err_rms: float | None
    verdict_ok: bool | None
    seconds: float
    cpu: float = 0.0
    error: str = ""

    @property
    def within(self) -> bool:
        return self.err_rms is not None and self.err_rms <= TARGET_RMS_MM

    @property
    def decidable(self) -> bool:
        return abs(self.true_max - self.tolerance) > VERDICT_MARGIN_MM


def _truth(pair: FormedPair, mode: str) -> np.ndarray:
    return pair.bestfit_error if mode == "best-fit" else pair.forming_error


def run_mode(pairs: list[FormedPair], files: dict[str, tuple[Path, Path]], tolerances: dict,
             mode: str) -> list[Row]:
    rows = []
    for pair in pairs:
        if mode == "none" and pair.placement_kind != "in place":
            continue
        truth = _truth(pair, mode)
        tol = tolerances[pair.name]
        true_max = float(np.abs(truth).max())
        points, design = files[pair.name]
        start, cpu = time.perf_counter(), time.process_time()
        try:
            result = compare(points, design, config=CompareConfig(align=mode, tolerance_mm=tol))
        except PlateReconError as exc:
            rows.append(Row(pair.name, pair.source, pair.placement_kind, mode, len(pair.points),
                            tol, true_max, None, None, time.perf_counter() - start,
                            time.process_time() - cpu, str(exc)))
            continue
        seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
        err = result.deviations - truth
        rows.append(Row(pair.name, pair.source, pair.placement_kind, mode, len(pair.points), tol,
                        true_max, float(np.sqrt(np.mean(err**2))),
                        result.within_tolerance == (true_max <= tol), seconds, cpu))
    return rows


def run_batch_timing(folder: Path, designs: Path) -> list[tuple[int, str, float, float]]:
    """Every plate through the batch's own per-plate function (``batch.convert_plate``, what
    ``plate-recon batch --design DIR`` runs in each worker, after the same warm-up), one at a
    time in this process: ``(points, status, wall s, CPU s)`` per plate."""
    from plate_recon.batch import BatchOptions, PlateTask, convert_plate, warm_up

    options = BatchOptions(design=str(designs), compare=CompareConfig(tolerance_mm=4.0))
    warm_up(options)
    out = folder / "batch-out"
    rows = []
    for path in sorted((folder / "points").glob("*.csv")):
        wall, cpu = time.perf_counter(), time.process_time()
        outcome = convert_plate(PlateTask(path.stem, path), out, options)
        rows.append((outcome.points or 0, outcome.status, time.perf_counter() - wall,
                     time.process_time() - cpu))
    return rows


@dataclass
class BatchRun:
    """``plate-recon batch --design`` run as a user runs it, on the plates of TIME_RANGE."""

    plates: int
    workers: int
    exit_code: int
    wall: float
    summary: str

    @property
    def per_plate(self) -> float:
        return self.wall / max(self.plates, 1)


def run_batch_command(folder: Path, designs: Path, names: list[str]) -> BatchRun:
    """The plates ``names`` (their point files copied to a folder of their own) through
    ``plate-recon batch FOLDER -o OUT --design DESIGNS`` in a fresh process with the default
    workers: the wall time from start to exit (interpreter, imports, workers started and warmed
    up, every plate converted and compared, summary.csv written), so start-up is included."""
    import shutil
    import subprocess

    from plate_recon.batch import default_workers

    chosen = folder / "batch-chosen"
    chosen.mkdir(exist_ok=True)
    for name in names:
        shutil.copy(folder / "points" / f"{name}.csv", chosen / f"{name}.csv")
    out = folder / "batch-command-out"
    cmd = [sys.executable, "-m", "plate_recon.cli", "batch", str(chosen), "-o", str(out),
           "--design", str(designs), "--tolerance", "4", "--no-progress"]
    start = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - start
    last = (done.stdout.strip().splitlines() or done.stderr.strip().splitlines() or [""])[-1]
    return BatchRun(len(names), default_workers(), done.returncode, wall, last)


def _pct(k: int, n: int) -> str:
    return f"{k}/{n} ({100.0 * k / n:.0f} %)" if n else "-"


def markdown(rows: list[Row], batch: list[tuple[int, str, float, float]], *, seed: int, n_pairs: int,
             command: str, load: tuple[float, float, float], picture: str | None,
             batch_run: BatchRun | None = None) -> str:
    lines = [
        f"Generated by `{command}` on {platform.machine()} with {os.cpu_count()} cores, Python "
        f"{platform.python_version()} ({time.strftime('%Y-%m-%d')}); seed {seed}, {n_pairs} pairs. "
        f"Load average when it started: {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} "
        "(the machine is shared: wall times are inflated by other jobs, CPU times less so).",
        "",
        "### Accuracy and verdicts",
        "",
        f"| align | plates | failed | within {TARGET_RMS_MM} mm RMS of the truth | median RMS | "
        f"worst RMS | verdicts right (max error > {VERDICT_MARGIN_MM} mm from the tolerance) | "
        "verdicts right (all) | target met |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for mode in MODES:
        mine = [r for r in rows if r.mode == mode]
        if not mine:
            continue
        ok = [r for r in mine if r.err_rms is not None]
        dec = [r for r in mine if r.decidable]
        share = sum(r.within for r in mine) / len(mine)
        met = share >= TARGET_SHARE and all(r.verdict_ok for r in dec)
        errs = np.array([r.err_rms for r in ok]) if ok else np.array([np.nan])
        lines.append(
            f"| {mode}{' (plates in place)' if mode == 'none' else ''} | {len(mine)} | "
            f"{len(mine) - len(ok)} | {_pct(sum(r.within for r in mine), len(mine))} | "
            f"{np.median(errs):.3f} | {np.max(errs):.3f} | "
            f"{_pct(sum(bool(r.verdict_ok) for r in dec), len(dec))} | "
            f"{_pct(sum(bool(r.verdict_ok) for r in mine), len(mine))} | {'yes' if met else 'no'} |")
    lines += ["", "By placement and source (plates within 0.35 mm RMS):", "",
              "| align | in place | near (1-4 deg, <= 300 mm) | far (20-180 deg, 1-10 m) | analytic | hull |",
              "|---|---:|---:|---:|---:|---:|"]
    for mode in MODES:
        mine = [r for r in rows if r.mode == mode]
        if not mine:
            continue
        cells = []
        for pick in (lambda r: r.placement == "in place", lambda r: r.placement == "near",
                     lambda r: r.placement == "far", lambda r: r.source.startswith("analytic"),
                     lambda r: r.source.startswith("hull")):
            sub = [r for r in mine if pick(r)]
            cells.append(_pct(sum(r.within for r in sub), len(sub)))
        lines.append(f"| {mode} | " + " | ".join(cells) + " |")
    bad = [r for r in rows if not r.within or (r.decidable and not r.verdict_ok)]
    if bad:
        lines += ["", "Plates that miss (RMS error above 0.35 mm, a failure, or a wrong decidable "
                  "verdict):", "", "| align | plate | source | placement | points | RMS error "
                  "(mm) | tolerance | true max | verdict | error |", "|---|---|---|---|---:|---:|"
                  "---:|---:|---|---|"]
        for r in bad:
            err = "" if r.err_rms is None else f"{r.err_rms:.3f}"
            verdict = "" if r.verdict_ok is None else ("right" if r.verdict_ok else "WRONG")
            lines.append(f"| {r.mode} | {r.name} | {r.source} | {r.placement} | {r.n} | {err} | "
                         f"{r.tolerance:.2f} | {r.true_max:.2f} | {verdict} | {r.error[:120]} |")
    if not batch:
        return "\n".join(lines) + "\n"
    ok = [b for b in batch if b[1] == "ok"]
    sized = [b for b in ok if TIME_RANGE[0] <= b[0] <= TIME_RANGE[1]]
    wall = np.array([b[2] for b in sized]) if sized else np.array([np.nan])
    cpu = np.array([b[3] for b in sized]) if sized else np.array([np.nan])
    lines += [
        "", "### Speed", "",
        "Every plate through `plate_recon.batch.convert_plate` (what each `plate-recon batch "
        "--design DIR` worker runs per plate, after the same warm-up): read the points, "
        "reconstruct, write the STEP, read the design, compare, write the report; one plate at a "
        "time. CPU seconds are this process's; wall seconds include waiting for the other jobs "
        "on the machine.", "",
        "| plates | converted and compared | of 100-500 points | median CPU s | 90th pct CPU s | "
        "max CPU s | median wall s | 90th pct wall s | max wall s | target <= 0.5 s a plate |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|",
        f"| {len(batch)} | {len(ok)} | {len(sized)} | {np.median(cpu):.3f} | "
        f"{np.percentile(cpu, 90):.3f} | {np.max(cpu):.3f} | {np.median(wall):.3f} | "
        f"{np.percentile(wall, 90):.3f} | {np.max(wall):.3f} | "
        f"median CPU {'met' if np.median(cpu) <= TARGET_S else 'not met'}, median wall "
        f"{'met' if np.median(wall) <= TARGET_S else 'not met'}; "
        f"{sum(c <= TARGET_S for c in cpu)}/{len(cpu)} plates within it (CPU) |",
        "", "By size (converted plates, medians):", "",
        "| points | plates | CPU s | wall s |", "|---|---:|---:|---:|",
    ]
    for lo, hi in ((0, 99), (100, 199), (200, 349), (350, 600)):
        band = [b for b in ok if lo <= b[0] <= hi]
        if band:
            lines.append(f"| {lo}-{hi} | {len(band)} | {np.median([b[3] for b in band]):.3f} | "
                         f"{np.median([b[2] for b in band]):.3f} |")
    if batch_run is not None:
        lines += [
            "", f"`plate-recon batch --design` as a user runs it, on the {batch_run.plates} "
            f"plates of {TIME_RANGE[0]}-{TIME_RANGE[1]} points in a folder of their own: one "
            "command in a fresh process with the default workers (one per core), timed from "
            "start to exit, so the interpreter, the imports, starting and warming up the "
            "workers and writing summary.csv are all in it.", "",
            "| plates | workers | exit | wall s | s / plate incl. start-up | target <= 0.5 s a "
            "plate |", "|---:|---:|---:|---:|---:|---|",
            f"| {batch_run.plates} | {batch_run.workers} | {batch_run.exit_code} | "
            f"{batch_run.wall:.1f} | {batch_run.per_plate:.3f} | "
            f"{'met' if batch_run.per_plate <= TARGET_S else 'not met'} |",
            "", f"Its last line: `{batch_run.summary}`"]
    per_mode = []
    for mode in MODES:
        mine = [r for r in rows if r.mode == mode and r.err_rms is not None
                and TIME_RANGE[0] <= r.n <= TIME_RANGE[1]]
        if mine:
            per_mode.append(f"{mode} {np.median([r.cpu for r in mine]):.3f} s CPU / "
                            f"{np.median([r.seconds for r in mine]):.3f} s wall")
    lines += ["", "`compare()` from the two files (medians, plates of 100-500 points, reading "
              "both files and reconstructing included): " + ", ".join(per_mode) + "."]
    if picture:
        lines += ["", f"The deviation map in \"The deviation map\" above is the first hull plate of this "
                  f"run ({picture})."]
    return "\n".join(lines) + "\n"


def write_section(path: Path, section: str) -> None:
    from plate_recon.io import write_text_atomic

    text = path.read_text(encoding="utf-8") if path.exists() else f"# Compare\n\n{BEGIN}\n{END}\n"
    if BEGIN not in text or END not in text:
        text = text.rstrip("\n") + f"\n\n{BEGIN}\n{END}\n"
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    write_text_atomic(path, f"{head}{BEGIN}\n{section}{END}{tail}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seed", type=int, default=FORMED_HELDOUT_SEED)
    parser.add_argument("--analytic", type=int, default=70, help="pairs on analytic patches")
    parser.add_argument("--hull-plates", type=int, default=50, help="pairs cut from the hulls")
    parser.add_argument("--large", type=int, default=14,
                        help="analytic pairs measured densely (about 300-500 points)")
    parser.add_argument("--hulls", type=Path, default=DEFAULT_HULL_DIR)
    parser.add_argument("--modes", default=",".join(MODES))
    parser.add_argument("--no-batch", action="store_true", help="skip the batch timing")
    parser.add_argument("--markdown", type=Path, default=ROOT / "docs" / "compare.md",
                        help="document whose benchmark section is rewritten")
    parser.add_argument("--picture", default=str(ROOT / "docs" / "compare_map.png"),
                        help="deviation map of one hull plate for the docs ('' for none)")
    args = parser.parse_args(argv)
    load = os.getloadavg()
    n_hull = args.hull_plates if args.hulls.is_dir() and any(args.hulls.glob("*.iges")) else 0
    if args.hull_plates and not n_hull:
        print(f"no hulls in {args.hulls}: analytic plates only", file=sys.stderr)
    t0 = time.perf_counter()
    pairs = formed_dataset(args.seed, n_analytic=args.analytic, n_hull=n_hull, hull_dir=args.hulls,
                           n_large=args.large)
    print(f"{len(pairs)} pairs in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    rng = np.random.default_rng(args.seed + 1)
    tolerances = {p.name: float(rng.uniform(*TOLERANCE_MM)) for p in pairs}
    with tempfile.TemporaryDirectory(prefix="compare-bench-") as tmp:
        folder = Path(tmp)
        files = {}
        for pair in pairs:
            points, design, _ = pair.write(folder / "all")
            (folder / "points").mkdir(exist_ok=True)
            (folder / "designs").mkdir(exist_ok=True)
            files[pair.name] = (points.rename(folder / "points" / points.name),
                                design.rename(folder / "designs" / design.name))
        rows: list[Row] = []
        for mode in [m.strip() for m in args.modes.split(",") if m.strip()]:
            t0 = time.perf_counter()
            rows += run_mode(pairs, files, tolerances, mode)
            print(f"{mode}: {time.perf_counter() - t0:.0f} s", file=sys.stderr)
        batch = [] if args.no_batch else run_batch_timing(folder, folder / "designs")
        batch_run = None
        if not args.no_batch:
            names = [p.name for p in pairs if TIME_RANGE[0] <= len(p.points) <= TIME_RANGE[1]]
            batch_run = run_batch_command(folder, folder / "designs", names)
            print(f"batch command: {batch_run.wall:.1f} s for {batch_run.plates} plates "
                  f"(exit {batch_run.exit_code})", file=sys.stderr)
        picture = None
        if args.picture:
            hull = next((p for p in pairs if p.source.startswith("hull")), pairs[0])
            from plate_recon.asbuilt.plotting import plot_deviation_map

            result = compare(files[hull.name][0], files[hull.name][1],
                             config=CompareConfig(tolerance_mm=PICTURE_TOLERANCE_MM))
            plot_deviation_map(result, args.picture, title=f"{hull.name} ({hull.source})", dpi=80)
            picture = os.path.relpath(args.picture, args.markdown.parent)
    command = "python benchmarks/compare.py" + (f" --seed {args.seed}" if args.seed != FORMED_HELDOUT_SEED
                                                else "")
    section = markdown(rows, batch, seed=args.seed, n_pairs=len(pairs), command=command, load=load,
                       picture=picture, batch_run=batch_run)
    print(section)
    write_section(args.markdown, section)
    return 0


if __name__ == "__main__":
    sys.exit(main())
