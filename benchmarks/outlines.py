"""The whole pipeline on plates of any outline against the TRUE plate (issue 12, "Done when").

One command::

    OPENBLAS_NUM_THREADS=1 python benchmarks/outlines.py \\
        --independent /work/data/independent/dev/outline --markdown docs/trimmed.md

Where ``benchmarks/trimmed.py`` fits each plate with its TRUE loops (the fit alone), this runs
``plate_recon.reconstruct`` with default options on the points alone, as a user would:
classification (corners, holes), trimmed or Coons face (``outline="auto"``), self-checks. Per
plate: labels all right (hole rims ``hole``), corners all found and none extra, holes found, the
status, and the face against the truth (:func:`plate_recon.lab.truth.face_deviation`: valid
with one outer and one inner wire a true hole, area error, holes open, true-surface RMS), CPU
time of ``reconstruct`` (one thread). Plates: ``--analytic N`` and ``--hull-plates N`` per shape
of :mod:`plate_recon.lab.outlines` (the generators ``benchmarks/trimmed.py`` uses), and every
``--independent DIR`` (the independent generator's outline set: report held-out splits only,
never tune on them).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections import defaultdict  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from trimmed import add_plate_arguments, plate_sources, write_between_markers  # noqa: E402

from plate_recon.errors import CheckError, PlateReconError  # noqa: E402
from plate_recon.lab.truth import face_deviation  # noqa: E402
from plate_recon.pipeline import reconstruct  # noqa: E402

START, END = "<!-- outlines benchmark: start -->", "<!-- outlines benchmark: end -->"
#: A face this far from the true plate (RMS, or its area off by more than 2 %) is wrong.
WRONG_RMS_MM = 2.0
AREA_LIMIT = 0.02


@dataclass
class Row:
    source: str
    shape: str
    name: str
    n: int
    sigma: float
    status: str                # ok / review / failed
    labels_right: bool = False
    corners_right: bool = False
    holes_right: bool = False
    valid: bool = False        # BRepCheck, one outer wire, one inner wire a true hole
    holes_open: bool = False
    area_error: float = float("nan")
    true_rms: float = float("nan")
    cpu_s: float = float("nan")
    error: str = ""

    @property
    def face_right(self) -> bool:
        return (self.valid and self.holes_open and abs(self.area_error) <= AREA_LIMIT
                and self.true_rms <= WRONG_RMS_MM)

    @property
    def all_right(self) -> bool:
        return self.labels_right and self.corners_right and self.face_right


def run_plate(source: str, shape: str, sigma: float, plate, truth) -> Row:
    row = Row(source, shape, plate.name, len(plate.points), sigma, "failed")
    c0 = time.process_time()
    try:
        result = reconstruct(plate.points)
    except (CheckError, PlateReconError) as exc:
        row.error = str(exc).splitlines()[0][:160]
        return row
    row.cpu_s = time.process_time() - c0
    row.status = result.status
    row.labels_right = bool(np.array_equal(result.labels, plate.labels))
    row.corners_right = set(map(int, result.corners)) == set(map(int, plate.corners))
    row.holes_right = len(result.holes) == len(truth.holes)
    try:
        dev = face_deviation(result.world_surface(), result.occ_face(), truth)
    except PlateReconError as exc:
        row.error = str(exc).splitlines()[0][:160]
        return row
    row.valid, row.holes_open = dev.valid, dev.holes_open
    row.area_error, row.true_rms = dev.area_error, dev.true_rms
    return row


def _pct(k: int, n: int) -> str:
    return f"{k}/{n} ({100.0 * k / max(n, 1):.0f} %)"


def table(rows: list[Row], key) -> list[str]:
    groups: dict[tuple, list[Row]] = defaultdict(list)
    for r in rows:
        groups[key(r)].append(r)
    lines = ["| set | shape | sigma | plates | labels right | corners right | face right | all right "
             "| ok | review | failed | wrong and ok | median true RMS | median CPU s |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for k in sorted(groups):
        sel = groups[k]
        n = len(sel)
        rms = [r.true_rms for r in sel if np.isfinite(r.true_rms)]
        cpu = [r.cpu_s for r in sel if np.isfinite(r.cpu_s)]
        wrong_ok = sum(r.status == "ok" and not r.face_right for r in sel)
        lines.append(
            f"| {k[0]} | {k[1]} | {k[2]:g} | {n} | {_pct(sum(r.labels_right for r in sel), n)} | "
            f"{_pct(sum(r.corners_right for r in sel), n)} | "
            f"{_pct(sum(r.face_right for r in sel), n)} | {_pct(sum(r.all_right for r in sel), n)} | "
            f"{sum(r.status == 'ok' for r in sel)} | {sum(r.status == 'review' for r in sel)} | "
            f"{sum(r.status == 'failed' for r in sel)} | {wrong_ok} | "
            f"{np.median(rms) if rms else float('nan'):.3f} | "
            f"{np.median(cpu) if cpu else float('nan'):.3f} |")
    return lines


def markdown(rows: list[Row], argv: list[str], wall: float) -> str:
    cmd = "python benchmarks/outlines.py " + " ".join(argv)
    wrong = [r for r in rows if r.status != "failed" and not r.face_right]
    lines = [START, "", f"Command: `{cmd.strip()}` ({wall:.0f} s wall). The whole pipeline with "
             "default options on the points alone. *Face right*: valid with one outer wire and "
             "one inner wire a true hole, holes open, area within 2 %, true-surface RMS <= 2 mm. "
             "*Wrong and ok*: a face not right whose status is `ok`.", "", "### By set", ""]
    lines += table(rows, lambda r: (r.source, "all", r.sigma))
    lines += ["", "### By shape", ""] + table(rows, lambda r: (r.source, r.shape, r.sigma))
    if wrong:
        lines += ["", "### Faces not right", ""]
        lines += [f"- {r.source} {r.name} (sigma {r.sigma:g}): status {r.status}, labels "
                  f"{'right' if r.labels_right else 'wrong'}, corners "
                  f"{'right' if r.corners_right else 'wrong'}, valid {r.valid}, holes open "
                  f"{r.holes_open}, area {100 * r.area_error:+.2f} %, true RMS {r.true_rms:.2f} mm"
                  for r in wrong]
    failed = [r for r in rows if r.status == "failed"]
    if failed:
        lines += ["", "### Failed plates", ""] + [f"- {r.source} {r.name}: {r.error}" for r in failed]
    return "\n".join(lines + ["", END]) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_plate_arguments(ap, analytic=0, noise="0", hull_plates=0, seed=29)
    ap.add_argument("--markdown", type=Path, default=None)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    rows = [run_plate(*item) for source in plate_sources(args) for item in source]
    block = markdown(rows, list(argv if argv is not None else sys.argv[1:]),
                     time.perf_counter() - t0)
    print(block)
    if args.markdown is not None:
        write_between_markers(args.markdown, block, start=START, end=END)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
