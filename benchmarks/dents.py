"""Every point ``topo`` takes off its rim loop as a dent, against the truth (issue 10).

One command (about 40 s for the six dev seeds, 1,728 plates, on this 2-core machine)::

    OPENBLAS_NUM_THREADS=1 python benchmarks/dents.py /work/data/dev_* --markdown dents.md

On labelled plates (any folder ``plate-recon make-dataset`` writes: CSV with a label column)
it runs :func:`plate_recon.classifiers.topological.topo_boundary` on the distinct points and
reads each dent against the plate's true labels: *right* where the point is truly interior
(an interior point the peeling exposed), *wrong* where it is an edge or corner point taken off
the outline (the concave stretch of an S-shaped butt). For each dent it also says whether it
sits beside a corner of the final loop, and how far apart its two loop neighbours are in
outline gaps (an interior point exposed between two edge points splits one gap, ~1; an edge
point's neighbours are two gaps apart). Prints, and with ``--markdown`` writes, the counts by
kind and the spread of that span.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
from collections import defaultdict  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from plate_recon.classifiers.topological import topo_boundary  # noqa: E402
from plate_recon.dedup import remove_duplicates  # noqa: E402
from plate_recon.errors import PlateReconError  # noqa: E402
from plate_recon.geometry.loops import place_on_loops  # noqa: E402
from plate_recon.geometry.triangulation import plate_mesh  # noqa: E402
from plate_recon.lab.evaluate import read_labelled_folder  # noqa: E402
from plate_recon.lab.plates import LabelledPlate  # noqa: E402
from plate_recon.labels import INTERIOR  # noqa: E402


@dataclass(frozen=True)
class Dent:
    """One point ``topo`` took off the loop as interior."""

    plate: str
    kind: str
    point: int            # index among the plate's distinct points
    right: bool           # truly interior
    beside_corner: bool   # a loop neighbour is a corner
    span: float           # distance of its two loop neighbours over the outline's median gap


def plate_dents(plate: LabelledPlate) -> list[Dent]:
    """The dents of one labelled plate (``[]`` where ``topo`` cannot label it)."""
    distinct = remove_duplicates(plate.points)
    truth = np.asarray(plate.labels)[distinct.kept]
    try:
        mesh = plate_mesh(distinct.points)
        found = topo_boundary(distinct.points, mesh=mesh)
    except PlateReconError:
        return []
    if not found.dents.size:
        return []
    uv, loop = mesh.uv, found.loop
    gaps = np.linalg.norm(uv[loop] - uv[np.roll(loop, -1)], axis=1)
    i = np.floor(place_on_loops(uv, [loop], found.dents)[1]).astype(int) % len(loop)
    a, b = loop[i], loop[(i + 1) % len(loop)]
    beside = np.isin(a, found.corners) | np.isin(b, found.corners)
    span = np.linalg.norm(uv[b] - uv[a], axis=1) / float(np.median(gaps))
    return [Dent(plate.name, str(plate.kind), int(d), bool(truth[d] == INTERIOR), bool(c), float(g))
            for d, c, g in zip(found.dents.tolist(), beside, span)]


def table(dents: list[Dent]) -> list[str]:
    """Counts by kind (right / wrong, beside a corner) and the span's spread (5th, 50th,
    95th percentile) of the right dents and of the wrong ones beside a corner."""
    groups: dict[str, list[Dent]] = defaultdict(list)
    for d in dents:
        groups[d.kind].append(d)
    lines = ["| kind | dents | right | wrong | right beside a corner | wrong beside a corner |",
             "|---|---:|---:|---:|---:|---:|"]
    for name in sorted(groups) + ["all"]:
        sel = dents if name == "all" else groups[name]
        right = [d for d in sel if d.right]
        wrong = [d for d in sel if not d.right]
        lines.append(f"| {'**all**' if name == 'all' else name} | {len(sel)} | {len(right)} | "
                     f"{len(wrong)} | {sum(d.beside_corner for d in right)} | "
                     f"{sum(d.beside_corner for d in wrong)} |")

    def spread(sel: list[Dent]) -> str:
        if not sel:
            return "–"
        return " / ".join(f"{v:.2f}" for v in np.percentile([d.span for d in sel], [5, 50, 95]))

    wrong = [d for d in dents if not d.right]
    lines += ["", "| dents | span of the neighbours, outline gaps (5th / 50th / 95th percentile) |",
              "|---|---|",
              f"| right | {spread([d for d in dents if d.right])} |",
              f"| wrong, beside a corner | {spread([d for d in wrong if d.beside_corner])} |",
              f"| wrong, along an edge | {spread([d for d in wrong if not d.beside_corner])} |"]
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("folders", nargs="+", help="folders of labelled plates (searched recursively)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--markdown", help="write the tables here")
    args = ap.parse_args(argv)
    try:
        plates = [p for folder in args.folders for p in read_labelled_folder(folder)]
    except PlateReconError as exc:
        print(exc, file=sys.stderr)
        return 1
    with ProcessPoolExecutor(args.workers) as pool:
        dents = [d for found in pool.map(plate_dents, plates, chunksize=8) for d in found]
    text = "\n".join([f"{len(plates)} plates, {len(dents)} dents", "", *table(dents), ""])
    print(text)
    if args.markdown:
        Path(args.markdown).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
