"""Trimmed faces of plates of any outline against the TRUE plate (issue 12).

One command::

    OPENBLAS_NUM_THREADS=1 python benchmarks/trimmed.py        # writes the tables into docs/trimmed.md

Plates, each fitted with its TRUE loops (``lab.labelled.fit_labelled_trimmed``: the fit alone,
no classification), then built as an OCCT face (``fitting.occ_trimmed_face``):

* ``--analytic N`` plates per shape of :mod:`plate_recon.lab.outlines` (3, 5, 6 with one concave
  corner, 8 with a notch, 4 corners, 4 with one or two holes) on rolled (girth turn 0-85 deg),
  rolled-and-bent and saddle surfaces at ship coordinates, 20-150 points, each noise-free and
  with the ``--noise`` levels;
* ``--hull-plates N`` per shape cut from the real hulls in ``--hulls`` (skipped without them);
* ``--independent DIR``: the outline set of the independent generator (``<name>.csv`` with
  ``# corners=``, ``# loop=``, ``# holes=`` lines and ``<name>.truth.npz`` beside it), fitted
  with its true loops. Report only: never tune on a held-out set.

Measures per plate (:func:`plate_recon.lab.truth.face_deviation`): area error, true-surface RMS
(dense samples of the true surface inside the plate to the fitted surface), edge offset (true
outline to the face's outline, 3-D RMS), hole edge offset, holes open (samples deep inside each
true hole are outside the face, ``BRepClass_FaceClassifier``), valid (BRepCheck, one outer wire,
one inner wire per hole), time (fit + face, in process, one thread). On four-sided plates the
Coons path (``fit_labelled`` + ``occ_face``) is measured on the same plates.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from plate_recon.errors import PlateReconError  # noqa: E402
from plate_recon.fitting import occ_face, occ_trimmed_face  # noqa: E402
from plate_recon.lab.labelled import fit_labelled, fit_labelled_trimmed  # noqa: E402
from plate_recon.lab.outlines import (  # noqa: E402
    SHAPES,
    SURFACES,
    analytic_outline_plate,
    hull_outline_plate,
)
from plate_recon.lab.truth import FaceDeviation, FaceTruth, face_deviation  # noqa: E402

START, END = "<!-- trimmed benchmark: start -->", "<!-- trimmed benchmark: end -->"


@dataclass
class Row:
    source: str
    shape: str
    name: str
    corners: int
    n: int
    sigma: float
    path: str            # "trimmed" or "coons"
    dev: FaceDeviation | None
    seconds: float
    cpu_seconds: float
    error: str = ""


def fit_and_measure(plate, truth: FaceTruth, *, path: str = "trimmed"):
    """``(FaceDeviation or None, wall seconds, CPU seconds, error message)`` of one plate's
    fit + face (CPU time: the wall time of a loaded shared machine says little)."""
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        if path == "trimmed":
            fit = fit_labelled_trimmed(plate)
            face = occ_trimmed_face(fit)
        else:
            fit = fit_labelled(plate)
            face = occ_face(fit)
    except PlateReconError as exc:
        return None, time.perf_counter() - t0, time.process_time() - c0, str(exc)
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    return face_deviation(fit, face, truth), seconds, cpu, ""


def analytic_plates(per_shape: int, sigmas, seed: int):
    rng = np.random.default_rng(seed)
    for shape in SHAPES:
        for i in range(per_shape):
            sk = SURFACES[i % len(SURFACES)]
            n = int(rng.integers(20, 151))
            s = int(rng.integers(1 << 30))
            for sigma in sigmas:
                plate = analytic_outline_plate(s, kind=shape, surface_kind=sk, n_points=n,
                                               noise_mm=sigma)
                plate.name = f"{sk}-{shape}-{i:02d}"
                yield "analytic", shape, sigma, plate, plate.truth()


def hull_plates(hull_dir: Path, per_shape: int, sigmas, seed: int):
    from plate_recon.lab.hulls import HULL_SCALES, load_hull, usable_faces

    files = sorted(p for p in hull_dir.glob("*.iges") if p.stem in HULL_SCALES)
    if not files:
        print(f"no hulls in {hull_dir}: analytic plates only", file=sys.stderr)
        return
    faces = [f for p in files for f in usable_faces(load_hull(p)) if f.area_mm2 > 4e7]
    rng = np.random.default_rng(seed)
    for shape in SHAPES:
        made = 0
        for _attempt in range(20 * per_shape):
            if made == per_shape:
                break
            face = faces[int(rng.integers(len(faces)))]
            size = (float(rng.uniform(5e3, 9e3)), float(rng.uniform(2.5e3, 3.5e3)))
            n = int(rng.integers(20, 151))
            s = int(rng.integers(1 << 30))
            try:
                plates = [hull_outline_plate(face, s, kind=shape, size=size, n_points=n,
                                             noise_mm=sigma) for sigma in sigmas]
            except PlateReconError:
                continue
            for sigma, plate in zip(sigmas, plates, strict=True):
                plate.name = f"{face.name}-{shape}-{made:02d}"
                yield "hull", shape, sigma, plate, plate.truth()
            made += 1


def read_independent(path: Path):
    """One plate of the independent generator's outline set: ``(plate, FaceTruth, meta)``
    (``lab.plates.read_plate`` and ``lab.fieldplates.read_truth``)."""
    from plate_recon.lab.fieldplates.truthfile import read_truth
    from plate_recon.lab.plates import read_plate

    plate = read_plate(path)
    t = read_truth(path)
    truth = FaceTruth(surface_points=t.surface_points, outline=t.outline, holes=t.holes,
                      area_mm2=t.area_mm2)
    return plate, truth, dict(plate.meta, kind=plate.kind)


def independent_plates(folder: Path):
    """The plates of one folder, as source ``independent-<split>`` (the folder's parent:
    ``dev`` or ``heldout``)."""
    source = f"independent-{folder.resolve().parent.name}"
    for path in sorted(folder.glob("*.csv")):
        plate, truth, meta = read_independent(path)
        yield source, meta.get("kind", "?"), float(meta.get("noise_mm", 0.0)), plate, truth


def evaluate(source_iter, *, coons: bool = True) -> list[Row]:
    rows = []
    for source, shape, sigma, plate, truth in source_iter:
        dev, sec, cpu, err = fit_and_measure(plate, truth)
        corners = len(plate.corners)
        rows.append(Row(source, shape, plate.name, corners, len(plate.points), sigma, "trimmed",
                        dev, sec, cpu, err))
        if err:
            print(f"  {plate.name} sigma {sigma}: FAILED {err}", file=sys.stderr)
        if coons and len(plate.corners) == 4 and not len(getattr(plate, "holes", ())):
            dev, sec, cpu, err = fit_and_measure(plate, truth, path="coons")
            rows.append(Row(source, shape, plate.name, corners, len(plate.points), sigma,
                            "coons", dev, sec, cpu, err))
    return rows


def summarise(rows: list[Row]) -> dict:
    ok = [r for r in rows if r.dev is not None]
    area = np.array([abs(r.dev.area_error) * 100 for r in ok]) if ok else np.zeros(0)
    true = np.array([r.dev.true_rms for r in ok]) if ok else np.zeros(0)
    holes = [r.dev.hole_edge_rms for r in ok if np.isfinite(r.dev.hole_edge_rms)]

    def med(a):
        return float(np.median(a)) if len(a) else float("nan")

    return {
        "plates": len(rows),
        "failed": len(rows) - len(ok),
        "valid": sum(r.dev.valid for r in ok),
        "open": sum(r.dev.holes_open for r in ok),
        "area1": int(np.sum(area <= 1.0)), "area2": int(np.sum(area <= 2.0)),
        "area_med": med(area), "area_max": float(area.max()) if len(area) else float("nan"),
        "true_med": med(true), "true_max": float(true.max()) if len(true) else float("nan"),
        "edge_med": med([r.dev.edge_rms for r in ok]),
        "hole_med": med(holes),
        "ms": 1e3 * med([r.seconds for r in rows]),
        "cpu_ms": 1e3 * med([r.cpu_seconds for r in rows]),
        "n_range": f"{min(r.n for r in rows)}-{max(r.n for r in rows)}" if rows else "",
    }


HEAD = ("| set | shape | corners | sigma | plates | points | failed | valid | holes open | "
        "area <= 1 % | area <= 2 % | area err median / max (%) | true RMS median / max | "
        "edge RMS median | hole edge RMS median | CPU ms |")


def table(rows: list[Row], key) -> list[str]:
    lines = [HEAD, "|" + "---|" * (HEAD.count("|") - 1)]
    groups: dict = {}
    for r in rows:
        if r.path == "trimmed":
            groups.setdefault(key(r), []).append(r)
    for k in sorted(groups, key=lambda k: (k[0], SHAPES.index(k[1]) if k[1] in SHAPES else 99,
                                           k[1], k[2])):
        s = summarise(groups[k])
        corners = "/".join(str(c) for c in sorted({r.corners for r in groups[k]}))
        lines.append(
            f"| {k[0]} | {k[1]} | {corners} | {k[2]:g} | {s['plates']} | {s['n_range']} | "
            f"{s['failed']} | {s['valid']} | {s['open']} | {s['area1']} | {s['area2']} | "
            f"{s['area_med']:.3f} / {s['area_max']:.3f} | {s['true_med']:.3f} / "
            f"{s['true_max']:.3f} | {s['edge_med']:.3f} | {s['hole_med']:.3f} | {s['cpu_ms']:.0f} |")
    return lines


def totals(rows: list[Row]) -> list[str]:
    lines = ["| set | sigma | plates | valid and holes open | area <= 1 % | area <= 2 % | "
             "median true RMS | median edge RMS | median CPU ms | median wall ms |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for source in sorted({r.source for r in rows}):
        for sigma in sorted({r.sigma for r in rows if r.source == source}):
            sel = [r for r in rows if r.path == "trimmed" and r.source == source and r.sigma == sigma]
            s = summarise(sel)
            good = sum(r.dev is not None and r.dev.valid and r.dev.holes_open for r in sel)
            lines.append(f"| {source} | {sigma:g} | {s['plates']} | {good} | {s['area1']} | "
                         f"{s['area2']} | {s['true_med']:.3f} | {s['edge_med']:.3f} | "
                         f"{s['cpu_ms']:.0f} | {s['ms']:.0f} |")
    return lines


def versus_coons(rows: list[Row]) -> list[str]:
    lines = ["| set | sigma | plates | true RMS median trimmed / Coons | true RMS max trimmed / Coons | "
             "edge RMS median trimmed / Coons | area err median trimmed / Coons (%) | "
             "CPU ms trimmed / Coons |",
             "|---|---|---|---|---|---|---|---|"]
    pairs: dict = {}
    for r in rows:
        if r.dev is not None:
            pairs.setdefault((r.source, r.sigma, r.name), {})[r.path] = r
    keys = sorted({(s, sg) for (s, sg, _), p in pairs.items() if len(p) == 2})
    if not keys:
        lines.append("| (no four-sided plates without holes) | | | | | | | |")
    for source, sigma in keys:
        sel = [p for (s, sg, _), p in pairs.items() if (s, sg) == (source, sigma) and len(p) == 2]

        def both(f, how=np.median, fmt="{:.3f}", sel=sel):
            return " / ".join(fmt.format(float(how([f(p[path]) for p in sel])))
                              for path in ("trimmed", "coons"))

        lines.append(
            f"| {source} | {sigma:g} | {len(sel)} | {both(lambda r: r.dev.true_rms)} | "
            f"{both(lambda r: r.dev.true_rms, np.max)} | {both(lambda r: r.dev.edge_rms)} | "
            f"{both(lambda r: abs(r.dev.area_error) * 100)} | "
            f"{both(lambda r: r.cpu_seconds * 1e3, fmt='{:.0f}')} |")
    return lines


def markdown(rows: list[Row], args, wall: float) -> str:
    cmd = "python benchmarks/trimmed.py " + " ".join(args.argv)
    lines = [START, "", f"Command: `{cmd.strip()}` ({wall:.0f} s wall on this 2-core machine, "
             "shared with other jobs: times are noisy). Every plate fitted with its TRUE loops; "
             "lengths in mm.", "", "### Totals", ""] + totals(rows) + [
        "", "### By shape", ""] + table(rows, lambda r: (r.source, r.shape, r.sigma)) + [
        "", "### Four-sided plates: trimmed path against the Coons path (same plates)", ""] + \
        versus_coons(rows)
    failed = [r for r in rows if r.error]
    if failed:
        lines += ["", "### Plates that raised FitError", ""] + [
            f"- {r.source} {r.name} (sigma {r.sigma:g}, {r.path}): {r.error}" for r in failed]
    lines += ["", END]
    return "\n".join(lines) + "\n"


def write_between_markers(path: Path, block: str, *, start: str = START, end: str = END) -> None:
    """Replace the part of ``path`` from ``start`` to ``end`` (both in ``block``) by ``block``,
    or append ``block`` when the file has no such part (atomically)."""
    from plate_recon.io import write_text_atomic

    text = path.read_text() if path.exists() else ""
    if start in text and end in text:
        text = text[:text.index(start)] + block.rstrip("\n") + text[text.index(end) + len(end):]
    else:
        text = (text.rstrip("\n") + "\n\n" if text else "") + block
    write_text_atomic(path, text)


def add_plate_arguments(ap: argparse.ArgumentParser, *, analytic: int, noise: str,
                        hull_plates: int, seed: int) -> None:
    """The options that choose the plates (this benchmark's and ``outlines.py``'s)."""
    ap.add_argument("--analytic", type=int, default=analytic, help="analytic plates per shape")
    ap.add_argument("--noise", default=noise, help="noise sigmas (mm), comma-separated")
    ap.add_argument("--hulls", type=Path, default=Path(os.environ.get(
        "PLATE_RECON_HULLS", ROOT.parent / "shared" / "hulls")))
    ap.add_argument("--hull-plates", type=int, default=hull_plates,
                    help="hull-cut plates per shape")
    ap.add_argument("--independent", type=Path, action="append", default=[],
                    help="a folder of the independent outline set (may repeat)")
    ap.add_argument("--seed", type=int, default=seed)


def plate_sources(args: argparse.Namespace) -> list:
    """The plate generators the options of :func:`add_plate_arguments` ask for: analytic,
    hull-cut (when ``--hulls`` is a folder) and each independent folder, in that order."""
    sigmas = [float(s) for s in args.noise.split(",") if s.strip()]
    sources = []
    if args.analytic > 0:
        sources.append(analytic_plates(args.analytic, sigmas, args.seed))
    if args.hull_plates > 0 and args.hulls.is_dir():
        sources.append(hull_plates(args.hulls, args.hull_plates, sigmas, args.seed))
    return sources + [independent_plates(folder) for folder in args.independent]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_plate_arguments(ap, analytic=6, noise="0,1", hull_plates=3, seed=12)
    ap.add_argument("--markdown", type=Path, default=ROOT / "docs" / "trimmed.md")
    ap.add_argument("--no-coons", action="store_true")
    args = ap.parse_args(argv)
    args.argv = list(argv if argv is not None else sys.argv[1:])
    if args.hull_plates > 0 and not args.hulls.is_dir():
        print(f"no hulls at {args.hulls}: analytic plates only", file=sys.stderr)
    t0 = time.perf_counter()
    rows = [row for source in plate_sources(args) for row in evaluate(source, coons=not args.no_coons)]
    block = markdown(rows, args, time.perf_counter() - t0)
    print(block)
    write_between_markers(args.markdown, block)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
