"""Plate statuses against the truth: is any wrong face reported ``ok``? (issue 11)

One command (a few minutes a set on this 2-core machine)::

    OPENBLAS_NUM_THREADS=1 python benchmarks/statuses.py \\
        --folders /work/data/independent/dev --own 6 --hulls ../shared/hulls \\
        --markdown docs/statuses.md

Runs the whole pipeline (``plate_recon.reconstruct``, default options) on labelled plates
and measures each face against the TRUE plate:

* folders of ``<name>.csv`` + ``<name>.truth.npz`` (the independent generator,
  ``plate_recon.lab.fieldplates``: ``surface_points`` dense true surface inside the outline,
  ``outline``, ``hole_*`` rims): every true surface sample's distance to the face
  (:func:`plate_recon.fitting.surface_distances`; a sample beyond the face's edge counts
  its distance to the edge), the face's edge to the true outline (a face larger than the
  plate), and each true hole the face spans (a face without the hole: its radius);
* ``--own N``: N plates per realistic kind of the training generator
  (:mod:`plate_recon.lab.synthetic`) and ``--hull-plates`` cut from ``--hulls``
  (:mod:`plate_recon.lab.hulls`), measured with :func:`plate_recon.lab.truth.true_deviation`
  (true surface and true edge).

*wrong*: more than 2 mm RMS or more than 10 mm anywhere from the true plate. Prints, and
with ``--markdown`` writes, the confusion of status against wrong per set and kind, the
checks that fired, and the time the checks take.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections import Counter, defaultdict  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from plate_recon.checks.measures import inside_margins  # noqa: E402
from plate_recon.errors import CheckError, PlateReconError  # noqa: E402
from plate_recon.fitting import surface_distances  # noqa: E402
from plate_recon.geometry.polyline import polyline_offsets  # noqa: E402
from plate_recon.lab.truth import face_loops  # noqa: E402
from plate_recon.pipeline import reconstruct  # noqa: E402

WRONG_RMS_MM = 2.0
WRONG_MAX_MM = 10.0
TRUTH_SUFFIX = ".truth.npz"


@dataclass
class Row:
    """One plate: where it comes from, its status, and how far its face is from the truth."""

    set: str
    kind: str
    name: str
    points: int
    status: str
    fired: tuple[str, ...] = ()
    true_rms: float = float("nan")
    true_max: float = float("nan")
    error: str = ""
    checks_s: float = 0.0
    total_s: float = 0.0
    detail: dict = field(default_factory=dict)

    @property
    def wrong(self) -> bool | None:
        """None for a failed plate (no face to be wrong)."""
        if self.status == "failed":
            return None
        return bool(self.true_rms > WRONG_RMS_MM or self.true_max > WRONG_MAX_MM)


def truth_file_deviation(fit, truth_path: Path) -> tuple[float, float, dict]:
    """RMS and max (mm) of a face (ship coordinates; four-sided or trimmed) against a
    ``.truth.npz``: the true surface samples' distances to the surface, the face's outline
    against the true one (both ways: a face larger or smaller than the plate), and the
    radius of any true hole the face covers."""
    with np.load(truth_path) as t:
        samples, outline = t["surface_points"], t["outline"]
        holes = [t[k] for k in sorted(t.files) if k.startswith("hole_")]
    d = np.abs(surface_distances(fit, samples)[0])
    ring = np.vstack([outline, outline[:1]])
    edge = face_loops(fit)[0]
    edge = np.vstack([edge, edge[:1]])
    beyond = float(max(np.linalg.norm(polyline_offsets(edge, ring), axis=1).max(),
                       np.linalg.norm(polyline_offsets(ring, edge), axis=1).max()))
    spanned = 0.0
    for rim in holes:
        centre = rim.mean(axis=0)
        if inside_margins(fit, centre[None])[0] > 0:          # the face covers the hole's centre
            spanned = max(spanned, float(np.linalg.norm(rim - centre, axis=1).min()))
    rms = float(np.sqrt(np.mean(d ** 2)))
    return rms, max(float(d.max()), beyond, spanned), {
        "surface_max": float(d.max()), "edge_beyond": beyond, "hole_spanned": spanned}


def _status_of(result) -> tuple[str, tuple[str, ...]]:
    return result.status, tuple(c.name for c in result.checks if not c.passed)


def run_file(args: tuple[str, str, str]) -> Row:
    set_name, kind, path = args
    p = Path(path)
    start = time.perf_counter()
    try:
        result = reconstruct(p)
    except CheckError as exc:
        return Row(set_name, kind, p.stem, 0, "failed", tuple(c.name for c in exc.checks
                                                              if not c.passed), error=str(exc))
    except PlateReconError as exc:
        return Row(set_name, kind, p.stem, 0, "failed", ("error",), error=str(exc))
    total = time.perf_counter() - start
    status, fired = _status_of(result)
    rms, mx, detail = truth_file_deviation(result.world_surface(), p.with_name(p.stem + TRUTH_SUFFIX))
    return Row(set_name, kind, p.stem, len(result.points), status, fired, rms, mx,
               checks_s=result.timings_s.get("checks", 0.0), total_s=total, detail=detail)


_HULL_PLATES: dict[tuple[str, int], list] = {}
#: Seeds of the own-generator plates (not the training seeds, not the held-out seed).
OWN_SEED = 7301


def run_generated(args: tuple[str, str, int, str | None, int]) -> Row:
    """A plate of the project's own generators, measured with lab.truth."""
    from plate_recon.lab.truth import true_deviation

    set_name, kind, seed, hull_dir, n_hull = args
    if set_name == "own-hull":
        from plate_recon.lab.hulls import hull_dataset

        key = (hull_dir, n_hull)
        if key not in _HULL_PLATES:      # once per worker process
            _HULL_PLATES[key] = hull_dataset(hull_dir, n_plates=n_hull, seed=OWN_SEED)
        plate = _HULL_PLATES[key][seed]
    else:
        from plate_recon.lab.synthetic import realistic_plate

        plate = realistic_plate(OWN_SEED + 37 * seed + sum(map(ord, kind)), kind=kind)
    start = time.perf_counter()
    try:
        result = reconstruct(plate.points)
    except CheckError as exc:
        return Row(set_name, kind, plate.name, plate.n, "failed",
                   tuple(c.name for c in exc.checks if not c.passed), error=str(exc))
    except PlateReconError as exc:
        return Row(set_name, kind, plate.name, plate.n, "failed", ("error",), error=str(exc))
    total = time.perf_counter() - start
    status, fired = _status_of(result)
    dev = true_deviation(result.world_surface(), plate, grid=41)
    return Row(set_name, kind, f"{plate.name}-{seed}", plate.n, status, fired, dev.true_rms,
               max(dev.true_max, dev.edge_max), checks_s=result.timings_s.get("checks", 0.0),
               total_s=total)


def _kind_of(path: Path) -> str:
    stem = path.stem
    head, _, tail = stem.rpartition("-")
    return head if tail.isdigit() else stem


def tasks_for(folder: Path, label: str) -> list[tuple[str, str, str]]:
    out = []
    for csv in sorted(folder.rglob("*.csv")):
        if csv.with_name(csv.stem + TRUTH_SUFFIX).exists():
            sub = csv.parent.name if csv.parent != folder else label
            out.append((f"{label}/{sub}", _kind_of(csv), str(csv)))
    return out


# --------------------------------------------------------------------------------- tables


def confusion(rows: list[Row], key) -> list[str]:
    groups: dict[str, list[Row]] = defaultdict(list)
    for r in rows:
        groups[key(r)].append(r)
    lines = ["| group | plates | ok | review | failed | wrong | wrong and ok | ok (%) | right faces ok (%) |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for name in sorted(groups) + ["all"]:
        sel = rows if name == "all" else groups[name]
        c = Counter(r.status for r in sel)
        wrong = sum(bool(r.wrong) for r in sel)
        wrong_ok = sum(bool(r.wrong) and r.status == "ok" for r in sel)
        right = [r for r in sel if r.wrong is False]
        right_ok = sum(r.status == "ok" for r in right)
        lines.append(f"| {'**all**' if name == 'all' else name} | {len(sel)} | {c['ok']} | "
                     f"{c['review']} | {c['failed']} | {wrong} | {wrong_ok} | "
                     f"{100.0 * c['ok'] / max(len(sel), 1):.1f} | "
                     f"{100.0 * right_ok / max(len(right), 1):.1f} |")
    return lines


def status_vs_truth(rows: list[Row]) -> list[str]:
    faces = [r for r in rows if r.status != "failed"]
    cells = Counter((r.status, bool(r.wrong)) for r in faces)
    return ["| status | right face | wrong face |", "|---|---:|---:|",
            f"| ok | {cells[('ok', False)]} | {cells[('ok', True)]} |",
            f"| review | {cells[('review', False)]} | {cells[('review', True)]} |",
            f"| failed (no face) | {sum(r.status == 'failed' for r in rows)} | |"]


def fired_table(rows: list[Row]) -> list[str]:
    count: dict[str, list[int]] = defaultdict(lambda: [0, 0, 0])
    for r in rows:
        for name in r.fired:
            count[name][0 if r.wrong is None else 1 + int(bool(r.wrong))] += 1
    lines = ["| check | on failed plates | on right faces | on wrong faces |",
             "|---|---:|---:|---:|"]
    for name in sorted(count):
        f, right, wrong = count[name]
        lines.append(f"| {name} | {f} | {right} | {wrong} |")
    return lines


def wrong_ok_list(rows: list[Row]) -> list[str]:
    bad = [r for r in rows if r.wrong and r.status == "ok"]
    if not bad:
        return ["No wrong face is reported ok."]
    lines = ["| plate | points | true RMS | true max | detail |", "|---|---:|---:|---:|---|"]
    for r in bad:
        detail = ", ".join(f"{k} {v:.1f}" for k, v in r.detail.items())
        lines.append(f"| {r.name} | {r.points} | {r.true_rms:.2f} | {r.true_max:.1f} | {detail} |")
    return lines


def timing(rows: list[Row]) -> str:
    t = np.array([r.checks_s for r in rows if r.status != "failed"])
    if not t.size:
        return ""
    return (f"Self-checks: median {1e3 * np.median(t):.0f} ms, 95th percentile "
            f"{1e3 * np.percentile(t, 95):.0f} ms a plate (in process, on a shared, busy 2-core "
            "machine: noisy).")


def report(rows: list[Row], title: str) -> list[str]:
    return [f"### {title}", "", *status_vs_truth(rows), "", "By set:", "",
            *confusion(rows, lambda r: r.set), "", "By kind:", "",
            *confusion(rows, lambda r: f"{r.set.split('/')[-1]} / {r.kind}"), "",
            "Checks that fired (a plate counts once per check):", "", *fired_table(rows), "",
            "Wrong faces reported ok:", "", *wrong_ok_list(rows), "", timing(rows), ""]


def intro() -> list[str]:
    """The statuses, the checks and their limits (from plate_recon.checks.limits)."""
    from plate_recon.checks import limits as lim
    from plate_recon.config import ReconConfig
    from plate_recon.geometry.triangulation import (
        HOLE_LIKE_RING_SPACING,
        HOLE_LIKE_SMALL_RING_POINTS,
        HOLE_LIKE_SMALL_RING_SPACING,
    )

    c = ReconConfig()
    return [
        "# Plate statuses and self-checks",
        "",
        "Every plate `plate_recon.reconstruct` (and `plate-recon reconstruct` / `batch`) converts "
        "gets a status (issue 11; code in `plate_recon/checks/`, limits in "
        "`plate_recon/checks/limits.py`, the tolerances a user sets in `ReconConfig`):",
        "",
        "| status | files | exit status | meaning |", "|---|---|---|---|",
        "| `ok` | written | 0 | no check doubts the face |",
        "| `review` | written | 3 | a check says the face may be wrong: `reason` (report, "
        "summary.csv) names it with its figure; report.html lists these plates first; "
        "`--strict` (`ReconConfig(strict=True)`) makes it `failed` |",
        "| `failed` | none | 1 | not one plate (or unusable input); the message names the file "
        "and the reason (`CheckError` in Python) |",
        "",
        "`batch` exits 1 when any plate failed, else 3 when any plate is to review (also one "
        "done by an earlier run: its report keeps its status), else 0; 2 is a usage error.",
        "",
        "## The checks",
        "",
        "Each is a small function returning a `Check(name, value, limit, passed, message)`; "
        "all of them are in the JSON report under `checks`. Lengths in mm.",
        "",
        "| check | figure | passes when | a failure means | status |", "|---|---|---|---|---|",
        "| `single_cloud` | longest link of the points' minimum spanning tree / the spacing "
        "(its median link, or sqrt(area / n) of the larger side where larger: measuring lines) | "
        f"<= {lim.CLOUD_GAP_RATIO:g} (or fewer than {lim.CLOUD_MIN_PART} points beyond it) | two "
        "plates in one file | failed |",
        f"| `one_sided` | 95th percentile angle of the local normals to their mean (deg; the "
        "mean: the largest principal axis of the unsigned normals' scatter) | "
        f"<= {lim.SHEET_NORMAL_SPREAD_DEG:g} | a sphere, a closed shape, a random cloud | failed |",
        f"| `interior_inside` | smallest margin of an interior point's foot inside the face's edge | "
        f">= max({lim.INSIDE_MIN_SPACING:g} x spacing, {lim.INSIDE_NOISE_FACTOR:g} x noise) | a "
        "boundary point labelled interior: relabelled boundary, re-ordered, refitted and checked "
        f"again (at most {lim.MAX_REPAIRS} rounds, kept only when fewer checks fail) | review |",
        f"| `points_rms` | RMS distance of the points to the face | <= sqrt(check_rms_mm^2 + "
        f"noise^2) = sqrt({c.check_rms_mm:g}^2 + noise^2) | the face does not follow its points "
        "(underfit, wrong outline) | review |",
        f"| `points_max` | largest point distance | <= check_max_mm + "
        f"{lim.POINTS_MAX_NOISE_FACTOR:g} x noise ({c.check_max_mm:g} + ...) | an outlier, or a "
        "face that misses part of the plate | review |",
        f"| `between_points` | closed-form leave-one-out error of the interior points along the "
        f"normal (hat matrix of the face's own fairing least squares), RMS, noise taken out | "
        f"<= check_rms_mm ({c.check_rms_mm:g}) | the points do not pin the face between them | "
        "review |",
        f"| `sampling` | {lim.CURVATURE_CHANGE_FRACTION:g} x how far the change of the face's "
        "bend takes it over a gap between neighbouring points (its 90th-percentile change of "
        "curvature x gap^3, over the 90th-percentile gap: the mean distance to 4 neighbours, "
        f"or the empty circles between rows of points, whichever is wider), or {lim.BEND_FRACTION:g} "
        "x how far it bends there (the sagitta of its 90th-percentile curvature over that gap), "
        f"whichever is larger | <= check_rms_mm ({c.check_rms_mm:g}) | too few points for the "
        "plate's curvature | review |",
        f"| `edges_between_points` | largest distance between each face edge and the C2 spline "
        f"through its boundary points | <= check_max_mm + {lim.EDGE_NOISE_FACTOR:g} x noise "
        f"({c.check_max_mm:g} + ...) | an edge that "
        "wiggles between its points, or a corner the outline missed | review |",
        f"| `edge_sampling` | {lim.EDGE_BOW_FRACTION:g} x the largest bow of that spline from the "
        "chord between two neighbouring boundary points, or "
        f"{lim.EDGE_CHANGE_FRACTION:g} x how far the change of its bend carries it over one "
        "segment (\\|C'''\\| h^3, h the chord), whichever is larger (edge by edge) | <= "
        f"check_max_mm ({c.check_max_mm:g}) | too few points on an edge: a blunt corner missed, "
        "a curve unpinned, an S-shaped butt | review |",
        f"| `edge_error` | per edge, d and that estimate e in quadrature: sqrt(d^2 + e^2), d the "
        f"face edge's distance from the spline | <= check_max_mm + {lim.EDGE_NOISE_FACTOR:g} x "
        "noise | an edge off the true one by the sum of both, though each is below its own "
        "limit (a face through its points that bows between them where an S-shaped butt's "
        "course is open) | review |",
        "| `bare_edges` | L^2 / (8 R): how far the longest edge measured only at its two "
        "corners (length L) may bow from the edge the face gives it, were it cut at radius R: "
        f"{lim.BARE_EDGE_RADIUS_MM / 1000:g} m, or the tighter radius at which the plate's "
        "measured edges turn within its surface (since stop 39) | <= check_max_mm "
        f"({c.check_max_mm:g}) | "
        "an edge whose course between its corners the points do not show | review |",
        f"| `rim_loop` | longest step of the rim loop / spacing (the spacing of the points' "
        "coarser direction where larger: the median longest edge of the triangles inside the "
        "rim over sqrt 2, so that a plate measured line by line may step from line to line "
        "along its butts; and the loop must not cross itself) | "
        f"<= {lim.RIM_MAX_STEP_SPACINGS:g} | the loop jumps over part of the outline | "
        "review |",
        f"| `corner_angles` | interior angles at the corners (deg); on a trimmed face a concave "
        f"corner's exterior angle | {lim.CORNER_MIN_DEG:g} to {lim.CORNER_MAX_DEG:g} | a corner "
        "on a straight edge, or a spike | review |",
        f"| `bare_notches` | width of the narrowest notch measured only at its four corners (two "
        "neighbouring concave corners, its bottom and both sides bare chains), or of a "
        "notch-like cell the classification left closed (a notch's but for its width), in "
        f"spacings; 0 where there is none | none, or an opened one wider than "
        f"{lim.NOTCH_BARE_MAX_WIDTH:g} | a notch so narrow and so measured and the row next to "
        "an edge of a sparse grid are drawn by the same points: the face runs straight past "
        "it, or stops a spacing short of the true edge | review |",
        "| `shallow_notches` | depth of the shallowest notch measured only at its four corners "
        "over its width; 0 where there is none | none, or an opened one at least "
        f"{lim.NOTCH_BARE_MIN_DEPTH:g} of its width deep | a notch so shallow and so measured "
        "and the first points of two measuring lines across an edge are drawn by the same "
        "points: the face stops short of the true edge | review |",
        "| `hole_like_rings` | median gap of the densest ring of interior points round an empty "
        "region that looks like a small hole's rim (6 or more points, even, round, convex all "
        "round) but that no hole rule takes, over the spacing of the points beside it; 0 where "
        f"there is none | none (such rings are closer than {HOLE_LIKE_RING_SPACING:g}; rings of "
        f"{HOLE_LIKE_SMALL_RING_POINTS} points, {HOLE_LIKE_SMALL_RING_SPACING:g}) | a small "
        "cut-out measured on its rim but labelled interior: the face spans the hole | review |",
        f"| `face_folds` | smallest area element of the face / its median (on a trimmed face: "
        f"inside its trim loops) | >= {lim.FACE_MIN_JACOBIAN:g} | a fold, or a pinched (180 deg) "
        "corner | review |",
        f"| `face_turn` | largest angle of the face normal to its mean (deg; trimmed: inside the "
        f"loops) | <= {lim.FACE_MAX_TURN_DEG:g} | the face bends back on itself | review |",
        f"| `rim_curves` (trimmed faces) | largest distance of an outline or hole-rim point's foot "
        "point from its trim curve (`TrimmedSurfaceFit.rim_offsets`) | <= check_max_mm + "
        f"{lim.EDGE_NOISE_FACTOR:g} x noise | the loop is not the one the points draw (a corner "
        "missed: a smooth edge cuts a concave corner) | review |",
        "",
        "*noise*: the noise sigma the face's own smoother sees in its residuals "
        "(RSS / (n - trace H)), or where it has fewer than 3 residual degrees of freedom the "
        "points' RMS distance. *spacing*: median nearest-neighbour distance. The two checks that "
        "depend on how the face is bounded (`inside_margins`, `edge_deviation` in "
        "`plate_recon/checks/measures.py`) dispatch on the fit's type: a trimmed face's margins "
        "are measured to its trim loops (in the near-isometric parameters of its flattening), "
        "its edges are its outline curves matched to the chains by their corners, and its "
        "leave-one-out errors come from the hat matrix of its whole-net fit (nothing held); the "
        "others read only `poles`, `knots_u`, `knots_v`, `uv` and the point distances, and take "
        "any number of corners and chains.",
        "",
        "## How the limits were set, and what they cannot see",
        "",
        "Tuned on the independent generator's `dev` split (and the project's own synthetic and "
        "hull-cut plates); the `heldout` split below was run once, with the limits fixed, and "
        "never tuned on. *wrong*: more than 2 mm RMS or more than 10 mm anywhere from the true "
        "plate (true surface samples to the face; the face's edge to the true outline; a true "
        "hole the face spans).",
        "",
        "Not seen by any check: a hole in the plate, or a notch about one point spacing wide, "
        "whose rim the classifier labels interior: the points then look like an evenly measured "
        "plate with a point or two missing, and the face spans the hole or the notch (these are "
        "the `outline-holes` and `outline-notched` wrong faces reported ok below). They need the "
        "classifier to label hole rims (label 3) and n corners, and a trimmed face; the checks "
        "then judge that face through the same dispatching functions.",
        "",
    ]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--folders", nargs="*", default=[], type=Path,
                    help="folders of <name>.csv + <name>.truth.npz (searched recursively)")
    ap.add_argument("--label", nargs="*", default=None,
                    help="a label per folder (default: the folder's name)")
    ap.add_argument("--own", type=int, default=0,
                    help="plates per realistic kind of the training generator")
    ap.add_argument("--hulls", type=Path, default=None, help="hull IGES folder (../shared/hulls)")
    ap.add_argument("--hull-plates", type=int, default=0, help="plates cut from --hulls")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--markdown", type=Path, default=None)
    ap.add_argument("--title", default=None, help="heading of the written section")
    args = ap.parse_args(argv)

    file_tasks = []
    for i, folder in enumerate(args.folders):
        label = args.label[i] if args.label else folder.name
        file_tasks += tasks_for(folder, label)
    gen_tasks = []
    if args.own:
        from plate_recon.lab.synthetic import REALISTIC_KINDS

        gen_tasks += [("own-synthetic", kind, s, None, 0) for kind in REALISTIC_KINDS
                      for s in range(args.own)]
    if args.hull_plates and args.hulls:
        gen_tasks += [("own-hull", "hull", s, str(args.hulls), args.hull_plates)
                      for s in range(args.hull_plates)]
    start = time.perf_counter()
    with ProcessPoolExecutor(max_workers=max(1, args.workers)) as pool:
        rows = list(pool.map(run_file, file_tasks)) + list(pool.map(run_generated, gen_tasks))
    elapsed = time.perf_counter() - start
    groups: dict[str, list[Row]] = defaultdict(list)
    for r in rows:
        groups[r.set.split("/")[0] if "/" in r.set else "own generators"].append(r)
    lines = [f"## {args.title or 'Statuses against the truth'}", "",
             f"`{' '.join(['python benchmarks/statuses.py', *(argv if argv is not None else sys.argv[1:])])}`"
             f" ({len(rows)} plates in {elapsed:.0f} s)", ""]
    for label, sel in groups.items():
        lines += report(sel, label)
    text = "\n".join(intro() + lines)
    print(text)
    if args.markdown is not None:
        from plate_recon.io import write_text_atomic

        write_text_atomic(args.markdown, text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
