"""Every point ``topo`` takes off its rim loop as a dent, against the truth (issue 10).

One command (about 4 minutes for the six dev seeds on this 2-core machine)::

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
from plate_recon.io import POINT_SUFFIXES  # noqa: E402
from plate_recon.lab.plates import read_plate  # noqa: E402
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


def plate_dents(path: str | Path) -> list[Dent]:
    """The dents of one labelled plate file (``[]`` where ``topo`` cannot label it)."""
    plate = read_plate(path)
    distinct = remove_duplicates(plate.points)
    truth = np.asarray(plate.labels)[distinct.kept]
    mesh = plate_mesh(distinct.points)
    try:
        found = topo_boundary(distinct.points, mesh=mesh)
    except PlateReconError:
        return []
    uv, loop = mesh.uv, found.loop
    gaps = np.linalg.norm(uv[loop] - uv[np.roll(loop, -1)], axis=1)
    ref = float(np.median(gaps))
    corners = set(found.corners.tolist())
    out = []
    for dent in found.dents.tolist():
        place = place_on_loops(uv, [loop], np.array([dent]))[1][0]
        i = int(np.floor(place)) % len(loop)
        a, b = int(loop[i]), int(loop[(i + 1) % len(loop)])
        out.append(Dent(str(path), str(plate.kind), int(dent), bool(truth[dent] == INTERIOR),
                        a in corners or b in corners,
                        float(np.linalg.norm(uv[b] - uv[a]) / ref)))
    return out


def labelled_files(folders: list[str]) -> list[str]:
    files = []
    for folder in folders:
        files += sorted(str(p) for p in Path(folder).rglob("*")
                        if p.is_file() and p.suffix.lower() in POINT_SUFFIXES)
    return files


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
    files = labelled_files(args.folders)
    if not files:
        print(f"no labelled plate files in {', '.join(args.folders)}", file=sys.stderr)
        return 1
    with ProcessPoolExecutor(args.workers) as pool:
        dents = [d for found in pool.map(plate_dents, files, chunksize=8) for d in found]
    text = "\n".join([f"{len(files)} plates, {len(dents)} dents", "", *table(dents), ""])
    print(text)
    if args.markdown:
        Path(args.markdown).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
