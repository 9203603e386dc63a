"""Accuracy of the fitted faces against the TRUE plate surface (issue 4).

One command::

    OPENBLAS_NUM_THREADS=1 python benchmarks/accuracy.py            # writes docs/accuracy.md

Plates: ``--hull-plates`` cut from the real hulls in ``--hulls`` (full scale, true surface =
the hull) and ``--analytic`` plates per realistic kind of :mod:`plate_recon.lab.synthetic`
(analytic true surface), each noise-free and with isotropic noise of sigma 1, 2, 3 mm added
to its points (seeded); and ``--regime-plates`` noise-free plates of each regime of issue 10
cut from the hulls (``lab.hulls.hull_regime_dataset``: sparse 20-50 points, long 4:1-8:1,
girth-curved 35-85 deg). Every plate is fitted twice: with its TRUE boundary loop and
corners (``lab.labelled.fit_labelled``: the fit alone) and through the whole pipeline
(``reconstruct``: classification and ordering too).

Measures (mm), per plate:

* true RMS / max: distance of a dense 41 x 41 sample of the true patch to the fitted face
  (orthogonal projection; a sample beyond the face's edge counts its distance to the edge);
* interior RMS: the same for the samples off the patch edge; edge RMS / max: distance of the
  true patch's edge samples to the fitted face's four boundary curves, and its parts along
  the true surface normal and within the tangent plane (:mod:`plate_recon.lab.truth`);
* in-plane floor: sigma x ``lab.truth.edge_inplane_floor``, the in-plane edge RMS below which no
  unbiased estimate from the plate's boundary points can go;
* point RMS: orthogonal distance of the (noisy) measured points to the face;
* peer: the noise-free plates also get the face a build123d user makes in two lines from
  the same TRUE chains and interior points, ``Face.make_surface(Wire(four splines),
  points)`` (OCCT plate filling; ``lab.peer``), measured against the true surface the same
  way (``lab.peer.face_true_deviation``).

Targets (issue 4): noise-free hull plates median true RMS <= 0.5 mm and none above 2 mm;
noisy plates true RMS not above sigma. Issue 10, on all noise-free real-hull plates
(hull and the regimes): median true RMS <= 0.35 mm and not above make_surface's, and within
1.25 x make_surface + 0.1 mm on at least 90 % of them.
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

from plate_recon.config import DEFAULT_CONFIG, ReconConfig  # noqa: E402
from plate_recon.errors import PlateReconError  # noqa: E402
from plate_recon.fitting import surface_distances  # noqa: E402
from plate_recon.lab.hulls import HULL_REGIMES, hull_dataset, hull_regime_dataset  # noqa: E402
from plate_recon.lab.labelled import fit_labelled  # noqa: E402
from plate_recon.lab.peer import (  # noqa: E402
    face_sample_distances,
    face_true_deviation,
    labelled_peer_face,
)
from plate_recon.lab.synthetic import LabelledPlate, realistic_plate  # noqa: E402
from plate_recon.lab.truth import TrueDeviation, edge_inplane_floor, true_deviation  # noqa: E402
from plate_recon.pipeline import reconstruct  # noqa: E402

GRID = 41
SIGMAS = (0.0, 1.0, 2.0, 3.0)
#: Sources measured with noise too; the regime plates are noise-free only.
NOISY_SOURCES = ("hull", "analytic")
#: Peer comparison (issue 10): ours is "within" when true RMS <= PEER_FACTOR x make_surface's
#: + PEER_SLACK_MM.
PEER_FACTOR, PEER_SLACK_MM = 1.25, 0.1
ANALYTIC_KINDS = ("curved-edge", "concave-edge", "uneven", "line-by-line", "near-edge",
                  "long-thin", "hull-like")


@dataclass
class Row:
    source: str
    name: str
    n: int
    sigma: float
    path: str
    dev: TrueDeviation
    inplane_floor: float
    point_rms: float
    n_ctrl: tuple[int, int]
    fairing: float
    fit_s: float
    peer: TrueDeviation | None = None


def point_rms(fit, plate: LabelledPlate) -> float:
    """RMS orthogonal distance (mm) of the plate's measured points to the fitted face."""
    pdev, _ = surface_distances(fit, plate.points)
    return float(np.sqrt(np.mean(pdev ** 2)))


def with_noise(plate: LabelledPlate, sigma: float, seed: int) -> LabelledPlate:
    if sigma == 0:
        return plate
    rng = np.random.default_rng(seed)
    return LabelledPlate(name=plate.name, kind=plate.kind,
                         points=plate.points + rng.normal(0.0, sigma, plate.points.shape),
                         labels=plate.labels, surface=plate.surface, corners=plate.corners,
                         loop=plate.loop, uv=plate.uv, meta=dict(plate.meta, noise_mm=sigma))


@dataclass
class IndependentPlate:
    """A plate of the independent sets (``plate_recon.lab.fieldplates``, another engineer's
    generator): its points, true boundary loop and corners, and the truth file's dense
    samples of the true surface inside the outline (mm)."""

    name: str
    kind: str
    points: np.ndarray
    loop: np.ndarray
    corners: np.ndarray
    truth: np.ndarray
    noise_mm: float

    @property
    def n(self) -> int:
        return len(self.points)


def independent_plates(folder: Path) -> list[IndependentPlate]:
    """The four-corner plates of one independent set folder (``<name>.csv`` with
    ``# corners=`` / ``# loop=`` lines and ``<name>.truth.npz`` beside it, key
    ``surface_points``); plates with holes or another corner count are left out."""
    from plate_recon.io import read_points

    plates = []
    for csv in sorted(Path(folder).glob("*.csv")):
        truth = csv.with_suffix(".truth.npz")
        cloud = read_points(csv)
        meta = cloud.meta or {}
        corners = [int(c) for c in str(meta.get("corners", "")).split(",") if c.strip()]
        if len(corners) != 4 or meta.get("holes") or not truth.exists():
            continue
        with np.load(truth) as z:
            samples = np.asarray(z["surface_points"], dtype=float)
        plates.append(IndependentPlate(
            name=csv.stem, kind=str(meta.get("kind", "")), points=cloud.points,
            loop=np.array([int(c) for c in str(meta["loop"]).split(",")]),
            corners=np.array(corners), truth=samples,
            noise_mm=float(meta.get("noise_mm", 0.0))))
    return plates


def sample_deviation(distances: np.ndarray) -> TrueDeviation:
    """A TrueDeviation from the distances (mm) of an independent plate's true samples to a
    face (only ``true_rms`` / ``true_max`` / ``interior_rms`` are meaningful: the truth file's
    samples are inside the outline, not on a uv grid)."""
    d = np.abs(np.asarray(distances, dtype=float))
    rms = float(np.sqrt(np.mean(d ** 2)))
    nan = float("nan")
    return TrueDeviation(true_rms=rms, true_max=float(d.max()), interior_rms=rms, edge_rms=nan,
                         edge_max=nan, edge_normal_rms=nan, edge_inplane_rms=nan)


def evaluate_independent(plates: list[IndependentPlate], source: str, *, pipeline: bool,
                         peer: bool = True, config: ReconConfig = DEFAULT_CONFIG) -> list[Row]:
    """Ours (true boundary and pipeline) and make_surface against an independent plate's
    true samples: the same distance of each sample to each face."""
    rows = []
    for plate in plates:
        peer_dev = None
        if peer:
            try:
                face = labelled_peer_face(plate)
                peer_dev = sample_deviation(face_sample_distances(face, plate.truth))
            except PlateReconError as exc:
                print(f"  {plate.name}: make_surface FAILED {exc}", file=sys.stderr)
        for path in ("labelled", "pipeline") if pipeline else ("labelled",):
            t0 = time.perf_counter()
            try:
                fit = fit_labelled(plate, config=config) if path == "labelled" else \
                    reconstruct(plate.points, config=config).world_surface()
            except PlateReconError as exc:
                print(f"  {plate.name} {path}: FAILED {exc}", file=sys.stderr)
                continue
            dt = time.perf_counter() - t0
            rows.append(Row(source, plate.name, plate.n, plate.noise_mm, path,
                            sample_deviation(surface_distances(fit, plate.truth)[0]),
                            inplane_floor=float("nan"), point_rms=point_rms(fit, plate),
                            n_ctrl=fit.n_ctrl, fairing=fit.fairing_weight, fit_s=dt,
                            peer=peer_dev))
    return rows


def peer_deviation(plate: LabelledPlate) -> TrueDeviation | None:
    """make_surface from the plate's true chains and interior points against its true
    surface (None, with a message, where OCCT cannot build it)."""
    try:
        return face_true_deviation(labelled_peer_face(plate), plate, grid=GRID)
    except PlateReconError as exc:
        print(f"  {plate.name}: make_surface FAILED {exc}", file=sys.stderr)
        return None


def evaluate(plates: list[tuple[str, LabelledPlate]], *, pipeline: bool,
             peer: bool = True, config: ReconConfig = DEFAULT_CONFIG) -> list[Row]:
    rows = []
    for k, (source, base) in enumerate(plates):
        floor = edge_inplane_floor(base)
        sigmas = SIGMAS if source in NOISY_SOURCES else (0.0,)
        for sigma in sigmas:
            plate = with_noise(base, sigma, seed=1000 * k + int(10 * sigma))
            peer_dev = peer_deviation(base) if peer and sigma == 0 else None
            paths = ("labelled", "pipeline") if pipeline else ("labelled",)
            for path in paths:
                t0 = time.perf_counter()
                try:
                    if path == "labelled":
                        fit = fit_labelled(plate, config=config)
                    else:
                        fit = reconstruct(plate.points, config=config).world_surface()
                except PlateReconError as exc:
                    print(f"  {base.name} sigma {sigma} {path}: FAILED {exc}", file=sys.stderr)
                    continue
                dt = time.perf_counter() - t0
                rows.append(Row(source, base.name, plate.n, sigma, path,
                                true_deviation(fit, base, grid=GRID),
                                inplane_floor=floor * sigma, point_rms=point_rms(fit, plate),
                                n_ctrl=fit.n_ctrl, fairing=fit.fairing_weight, fit_s=dt,
                                peer=peer_dev))
    return rows


def summary(rows: list[Row]) -> list[dict]:
    out = []
    keys = sorted({(r.source, r.path, r.sigma) for r in rows if not r.source.startswith("indep")})
    for source, path, sigma in keys:
        sel = [r for r in rows if (r.source, r.path, r.sigma) == (source, path, sigma)]
        tr = np.array([r.dev.true_rms for r in sel])
        ok = tr <= (2.0 if sigma == 0 else sigma)
        out.append({
            "source": source, "path": path, "sigma": sigma, "plates": len(sel),
            "true_rms_median": float(np.median(tr)), "true_rms_max": float(tr.max()),
            "true_max_median": float(np.median([r.dev.true_max for r in sel])),
            "interior_rms_median": float(np.median([r.dev.interior_rms for r in sel])),
            "edge_rms_median": float(np.median([r.dev.edge_rms for r in sel])),
            "edge_max_median": float(np.median([r.dev.edge_max for r in sel])),
            "edge_normal_median": float(np.median([r.dev.edge_normal_rms for r in sel])),
            "edge_inplane_median": float(np.median([r.dev.edge_inplane_rms for r in sel])),
            "inplane_floor_median": float(np.median([r.inplane_floor for r in sel])),
            "point_rms_median": float(np.median([r.point_rms for r in sel])),
            "target_met": f"{int(ok.sum())}/{len(sel)}",
            "fit_ms": 1e3 * float(np.median([r.fit_s for r in sel])),
        })
    return out


def peer_stats(sel: list[Row]) -> dict | None:
    """Ours against make_surface on the rows that have a peer: medians, worst, the share
    within PEER_FACTOR x peer + PEER_SLACK_MM, and who is worse by more than 1.5 x."""
    sel = [r for r in sel if r.peer is not None]
    if not sel:
        return None
    ours = np.array([r.dev.true_rms for r in sel])
    peer = np.array([r.peer.true_rms for r in sel])
    return {"plates": len(sel), "ours_median": float(np.median(ours)),
            "peer_median": float(np.median(peer)), "ours_max": float(ours.max()),
            "peer_max": float(peer.max()),
            "within": float(np.mean(ours <= PEER_FACTOR * peer + PEER_SLACK_MM)),
            "ours_worse": int(np.sum(ours > 1.5 * peer)),
            "peer_worse": int(np.sum(peer > 1.5 * ours))}


def peer_section(rows: list[Row]) -> list[str]:
    """Ours against make_surface, noise-free plates: per source and path, the pooled
    real-hull plates (issue 10's target set), and every real-hull plate."""
    rows = [r for r in rows if r.sigma == 0 and r.peer is not None]
    if not rows:
        return []
    lines = ["## Against make_surface (OCCT plate filling)", "",
             "Noise-free plates; the peer is `Face.make_surface(Wire(four splines through the "
             "TRUE boundary chains), interior points)` (`plate_recon.lab.peer`), measured against "
             "the true surface with the same samples and distances as ours. *within*: share of "
             f"plates where ours <= {PEER_FACTOR} x peer + {PEER_SLACK_MM} mm (issue 10 asks >= 90 % "
             "on the real-hull plates, median <= 0.35 mm and not above the peer's).", "",
             "| plates | boundary | n | ours median | peer median | ours worst | peer worst | "
             "within | ours > 1.5 x peer | peer > 1.5 x ours |", "|---|---|---|---|---|---|---|---|---|---|"]
    hull_sources = sorted({r.source for r in rows if r.source.startswith("hull")})
    groups = [(src, [src]) for src in sorted({r.source for r in rows})]
    if len(hull_sources) > 1:
        groups.append(("all real-hull", hull_sources))
    for label, sources in groups:
        for path in ("labelled", "pipeline"):
            st = peer_stats([r for r in rows if r.source in sources and r.path == path])
            if st:
                lines.append(f"| {label} | {path} | {st['plates']} | {st['ours_median']:.3f} | "
                             f"{st['peer_median']:.3f} | {st['ours_max']:.2f} | {st['peer_max']:.2f} | "
                             f"{100 * st['within']:.0f} % | {st['ours_worse']} | {st['peer_worse']} |")
    return lines


def peer_detail(rows: list[Row]) -> list[str]:
    """Ours against make_surface per real-hull plate (noise-free)."""
    rows = [r for r in rows if r.sigma == 0 and r.peer is not None]
    if not rows:
        return []
    detail = ["", "Per real-hull plate (true RMS, mm; *ratio* = ours (true boundary) / peer):", "",
              "| plate | n | ctrl | ours (true boundary) | ours (pipeline) | make_surface | ratio |",
              "|---|---|---|---|---|---|---|"]
    pipe = {r.name: r for r in rows if r.path == "pipeline"}
    for r in rows:
        if r.path == "labelled" and (r.source.startswith("hull") or r.source.endswith("-hull")):
            p = pipe.get(r.name)
            detail.append(f"| {r.name} | {r.n} | {r.n_ctrl[0]}x{r.n_ctrl[1]} | {r.dev.true_rms:.3f} | "
                          f"{'' if p is None else f'{p.dev.true_rms:.3f}'} | {r.peer.true_rms:.3f} | "
                          f"{r.dev.true_rms / max(r.peer.true_rms, 1e-12):.2f} |")
    return detail


COLUMNS = [("source", "source", "{}"), ("path", "boundary", "{}"), ("sigma", "sigma", "{:.0f}"),
           ("plates", "plates", "{}"), ("true_rms_median", "true RMS median", "{:.3f}"),
           ("true_rms_max", "true RMS max", "{:.3f}"), ("true_max_median", "true max median", "{:.2f}"),
           ("interior_rms_median", "interior RMS", "{:.3f}"), ("edge_rms_median", "edge RMS", "{:.3f}"),
           ("edge_max_median", "edge max", "{:.2f}"),
           ("edge_normal_median", "edge normal", "{:.3f}"),
           ("edge_inplane_median", "edge in-plane", "{:.3f}"),
           ("inplane_floor_median", "in-plane floor", "{:.3f}"),
           ("point_rms_median", "point RMS", "{:.3f}"),
           ("target_met", "target met", "{}"), ("fit_ms", "ms", "{:.0f}")]


def edge_section(summ: list[dict]) -> list[str]:
    """The edge against the interior, from the hull rows of the pipeline (or, without
    hulls, the analytic ones)."""
    source = "hull" if any(s["source"] == "hull" for s in summ) else "analytic"
    sel = [s for s in summ if s["source"] == source and s["path"] == "pipeline"] or \
        [s for s in summ if s["source"] == source]
    lines = ["## The edge against the interior", "",
             f"{source} plates, whole pipeline, medians (mm):", "",
             "| sigma | interior RMS | edge normal | edge in-plane | in-plane floor | "
             "floor / interior |", "|---|---|---|---|---|---|"]
    for s in sel:
        ratio = s["inplane_floor_median"] / s["interior_rms_median"] if s["sigma"] else 0.0
        lines.append(f"| {s['sigma']:.0f} | {s['interior_rms_median']:.3f} | "
                     f"{s['edge_normal_median']:.3f} | {s['edge_inplane_median']:.3f} | "
                     f"{s['inplane_floor_median']:.3f} | {ratio:.2f} |")
    above = [f"{s['sigma']:.0f}" for s in sel
             if s["sigma"] and s["inplane_floor_median"] >= s["interior_rms_median"]]
    lines += [
        "",
        "The interior is measured along the surface normal only (a face sliding within the "
        "surface is no error inside the plate); the edge has that error too and also an "
        "in-plane one, which only the boundary points see (5-25 an edge; the interior "
        "points lie inside it and cannot tell where it runs). Noise across the edge is "
        "averaged over the few points of that edge, noise off the surface over all the "
        "plate's points. The in-plane floor is what an estimate would reach that knew each "
        "edge's true shape and had only its offset and rotation to find.",
    ]
    if above:
        lines += ["", f"At sigma = {', '.join(above)} mm the floor of the in-plane part alone "
                  "is at or above the interior RMS: no unbiased estimate from these points "
                  "(one right on average whatever the true edge) puts the face's edge as "
                  "close to the true edge as its interior is to the true surface."]
    return lines


def markdown(summ: list[dict], rows: list[Row], args) -> str:
    head = "| " + " | ".join(c[1] for c in COLUMNS) + " |"
    lines = [head, "|" + "---|" * len(COLUMNS)]
    for s in summ:
        lines.append("| " + " | ".join(f.format(s[k]) for k, _, f in COLUMNS) + " |")
    detail = ["| plate | n | ctrl | true RMS | true max | interior RMS | edge RMS | edge max | "
              "edge normal | edge in-plane | point RMS | fairing (rel.) |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r.source == "hull" and r.sigma == 0 and r.path == "labelled":
            detail.append(f"| {r.name} | {r.n} | {r.n_ctrl[0]}x{r.n_ctrl[1]} | {r.dev.true_rms:.3f} | "
                          f"{r.dev.true_max:.2f} | "
                          f"{r.dev.interior_rms:.3f} | {r.dev.edge_rms:.3f} | {r.dev.edge_max:.2f} | "
                          f"{r.dev.edge_normal_rms:.3f} | {r.dev.edge_inplane_rms:.3f} | "
                          f"{r.point_rms:.3f} | {r.fairing:.1e} |")
    return "\n".join([
        "# Accuracy against the true surface",
        "",
        "Generated by `OPENBLAS_NUM_THREADS=1 python benchmarks/accuracy.py` "
        f"(hull plates: `hull_dataset({args.hulls!r}, n_plates={args.hull_plates}, "
        f"seed={args.seed}, noisy_fraction=0)`; analytic: `realistic_plate(seed, kind=...)`, "
        f"{args.analytic} per kind of {', '.join(ANALYTIC_KINDS)}; regime plates "
        f"`hull_regime_dataset(hulls, regime=..., n_plates={args.regime_plates}, seed={args.seed})`"
        f" of {', '.join(HULL_REGIMES)}, noise-free only; noise added to the points "
        "with a fixed seed). All lengths mm.",
        "",
        "*boundary*: `labelled` fits with the plate's true boundary loop and corners "
        "(`lab.labelled.fit_labelled`, the fit alone); `pipeline` runs `reconstruct` (default "
        "classifier, ordering, fit). *true RMS / max*: dense 41 x 41 sample of the true patch "
        "to the fitted face; *interior RMS*: the samples off the edge; *edge RMS / max*: the "
        "true patch's edge samples to the face's boundary curves, split into *edge normal* "
        "(along the true surface normal: the face's edge above or below the steel) and *edge "
        "in-plane* (within the true tangent plane: the face larger or smaller than the "
        "plate; `plate_recon.lab.truth.true_deviation`); *in-plane floor*: sigma x "
        "`lab.truth.edge_inplane_floor(plate)`, the smallest in-plane edge RMS of any unbiased "
        "estimate from the plate's boundary points, even one that knew each true edge but "
        "for an offset and a rotation; *point RMS*: the measured points to the face. *target "
        "met*: plates with true RMS <= 2 mm (noise-free) or <= sigma (noisy). Medians over "
        "the plates unless named max.",
        "",
        *lines,
        "",
        *edge_section(summ),
        "",
        *peer_section(rows),
        *peer_detail(rows),
        "",
        "## Noise-free hull plates, true boundary, per plate",
        "",
        *detail,
        "",
        "How the fit is made true to the plate (plate_recon/fitting/): minimum-jerk fairing "
        "(exact integral of the squared third derivatives) of the boundary curves and the "
        "surface, which leaves every quadratic (ordinary curved plate) unbiased and gives the "
        "smoothest continuation between sparse points; fairing weights chosen per plate by "
        "generalised cross-validation (the four curves pooled; the surface on re-projected "
        "parameters) or, where a net has as many control points as points, by the unbiased "
        "risk at the noise level measured on the boundary. `--fairing W` (relative weight) "
        "overrides it. After the paper's fixed-boundary rounds a joint round re-solves the "
        "whole net, boundary rows and corners included, against boundary and interior points "
        "together (`ReconConfig.joint_boundary`, default on; off = the paper's fit): the "
        "interior points near an edge set its height and slope and the corners are weighted, "
        "not interpolated. The edge's position within the plate's plane is seen only by the "
        "boundary points (section above). Tried on the 20 hull plates (true boundary) to "
        "bring the in-plane edge error down, and left out: the curves' fairing weight by the "
        "unbiased risk at the TRUE noise, one weight per curve (-6 % at sigma 1, -8 % at "
        "sigma 3, interior +3 %) or pooled (-2 %, -7 %); a fixed strong curve fairing "
        "(relative 10: -12 % at sigma 3 but +5 % at sigma 1 and 5 x the noise-free edge "
        "error); an in-plane-only jerk fairing of the boundary rows in the joint round "
        "(worse at every weight); fewer control points along the short edges (worse).",
        "",
    ])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--hulls", default=str(ROOT.parent / "shared" / "hulls"),
                    help="folder of hull IGES files (default: ../shared/hulls)")
    ap.add_argument("--hull-plates", type=int, default=20)
    ap.add_argument("--analytic", type=int, default=2, help="plates per analytic kind")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--regime-plates", type=int, default=10,
                    help="noise-free plates per regime of issue 10 (sparse, long, girth)")
    ap.add_argument("--no-pipeline", action="store_true", help="only the true-boundary fit")
    ap.add_argument("--no-peer", action="store_true", help="skip the make_surface peer")
    ap.add_argument("--independent", type=Path, action="append", default=[], metavar="DIR",
                    help="also measure the noise-free four-corner plates of an independent set "
                         "folder (lab.fieldplates files with .truth.npz), e.g. "
                         "/work/data/independent/heldout/hull; repeatable")
    ap.add_argument("--sizing", default=DEFAULT_CONFIG.sizing, choices=["cv", "eq4"],
                    help="ReconConfig.sizing (default: %(default)s; eq4 with --fairing-criterion "
                         "gcv is the fit before issue 10)")
    ap.add_argument("--fairing-criterion", default=DEFAULT_CONFIG.fairing_criterion,
                    choices=["hybrid", "loo", "gcv"],
                    help="ReconConfig.fairing_criterion (default: %(default)s)")
    ap.add_argument("--markdown", type=Path, default=ROOT / "docs" / "accuracy.md")
    args = ap.parse_args(argv)

    plates: list[tuple[str, LabelledPlate]] = []
    if args.hull_plates > 0 and Path(args.hulls).is_dir():
        plates += [("hull", p) for p in hull_dataset(args.hulls, n_plates=args.hull_plates,
                                                     seed=args.seed, noisy_fraction=0.0)]
    if args.regime_plates > 0 and Path(args.hulls).is_dir():
        for regime in HULL_REGIMES:
            plates += [(f"hull-{regime}", p) for p in hull_regime_dataset(
                args.hulls, regime=regime, n_plates=args.regime_plates, seed=args.seed)]
    else:
        print(f"no hull folder {args.hulls}: analytic plates only", file=sys.stderr)
    for kind in ANALYTIC_KINDS:
        for i in range(args.analytic):
            plates.append(("analytic", realistic_plate(args.seed * 100 + i, kind=kind,
                                                       noise_mm=0.0)))
    t0 = time.perf_counter()
    config = DEFAULT_CONFIG.with_(sizing=args.sizing, fairing_criterion=args.fairing_criterion)
    rows = evaluate(plates, pipeline=not args.no_pipeline, peer=not args.no_peer, config=config)
    for folder in args.independent:
        source = f"indep-{folder.parent.name}-{folder.name}"
        chosen = [p for p in independent_plates(folder) if p.noise_mm == 0]
        rows += evaluate_independent(chosen, source, pipeline=not args.no_pipeline,
                                     peer=not args.no_peer, config=config)
    summ = summary(rows)
    print(" ".join(f"{c[1]:>10s}" for c in COLUMNS))
    for s in summ:
        print(" ".join(f"{f.format(s[k]):>10s}" for k, _, f in COLUMNS))
    print("\n".join(line for line in peer_section(rows) if line.startswith("|")))
    print(f"{len(rows)} fits in {time.perf_counter() - t0:.1f} s")
    args.markdown.parent.mkdir(parents=True, exist_ok=True)
    args.markdown.write_text(markdown(summ, rows, args))
    print(f"wrote {args.markdown}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
