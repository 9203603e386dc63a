"""The ``plate-recon`` command line. It only parses arguments and calls the library.

Heavy modules (torch, OCP) are imported inside the commands that need them, so
``plate-recon --help`` starts at once.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from .config import (
    CORNER_RULES,
    DEFAULT_CORNER_RULE,
    DEFAULT_METHOD,
    MIN_GIVEN_CORNERS,
    MIN_GIVEN_HOLES,
    OUTLINES,
)

EXIT_OK = 0
EXIT_ERROR = 1  # a plate failed (bad input, fit failure, not one plate); the message says why
EXIT_USAGE = 2  # argparse's own exit code for bad arguments
EXIT_REVIEW = 3  # written, but a self-check says a face may be wrong (docs/statuses.md)


def _columns(text: str) -> tuple[int, int, int]:
    """``--columns``: 0-based (x, y, z); a bad value is a usage error (exit status 2)."""
    from .errors import InputError
    from .io import parse_columns

    try:
        return parse_columns(text)
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _at_least(minimum: int):
    """An ``int`` argument of at least ``minimum``; another value is a usage error (exit
    status 2, not a failed plate)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or value < minimum:
            raise argparse.ArgumentTypeError(
                f"expected a whole number of at least {minimum}, got {text!r}")
        return value
    return parse


def _point(text: str) -> tuple[float, float, float]:
    """``--normal-towards``: ``X,Y,Z`` in mm; a bad value is a usage error (exit status 2)."""
    try:
        values = tuple(float(v) for v in text.replace(";", ",").split(","))
    except ValueError:
        values = ()
    if len(values) != 3 or not all(map(math.isfinite, values)):
        raise argparse.ArgumentTypeError(f"expected three numbers X,Y,Z (mm), got {text!r}")
    return values  # type: ignore[return-value]


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--method", default=DEFAULT_METHOD,
                   help="boundary classifier: topo (rim of the triangulation, dent test), index (the "
                        "paper's PO_I), pointnet (PN_I), pointnet-xyz, bpd, gap (default: %(default)s)")
    p.add_argument("--units", default="mm", help="unit of the input coordinates: mm, cm, m, in "
                                                 "(default: %(default)s)")
    p.add_argument("--delta", type=float, default=None, metavar="MM",
                   help="duplicate distance in mm (default: 1e-3 x point spacing)")
    p.add_argument("--corner-rule", default=DEFAULT_CORNER_RULE, choices=list(CORNER_RULES),
                   help="corners: shape (where the outline turns, convex or concave, as many as it "
                        "has), lowest-index (the paper's four), turning (four of largest |I - 0.5|) "
                        "(default: %(default)s)")
    p.add_argument("--corners", type=_at_least(MIN_GIVEN_CORNERS), default=None, metavar="N",
                   help="the outline has N corners (default: as many as it turns at)")
    p.add_argument("--holes", type=_at_least(MIN_GIVEN_HOLES), default=None, metavar="N",
                   help="the plate has N holes: the N rings of points round an empty region "
                        "most like a hole's rim are holes (default: those the hole rules find)")
    p.add_argument("--seed", type=int, default=0, help="seed of the boundary tour")
    p.add_argument("--columns", default=None, metavar="X,Y,Z", type=_columns,
                   help="which columns of a text point file are x, y, z (from 1): 2,3,4 or "
                        "x=2,y=3,z=4 (default: from the header, or the file's layout)")


def _add_fit(p: argparse.ArgumentParser) -> None:
    p.add_argument("--tau", type=float, default=None, metavar="MM",
                   help="stop iterating when the RMS distance is below this (mm)")
    p.add_argument("--control-points", type=int, default=None, metavar="M",
                   help="control points per direction (default: chosen by --sizing)")
    p.add_argument("--fit-tolerance", type=float, default=None, metavar="MM",
                   help="add control points until the RMS distance is below this (mm)")
    p.add_argument("--max-rmse", type=float, default=None, metavar="MM",
                   help="fail (and write nothing) when the face is further than this from the "
                        "points (RMS, mm): a quality gate for batch jobs")
    p.add_argument("--fixed-boundary", action="store_true",
                   help="the paper's fit: boundary curves fixed, no final joint round")
    p.add_argument("--fairing", type=float, default=None, metavar="W",
                   help="fairing weight (default: chosen automatically)")
    p.add_argument("--sizing", default=None, choices=["cv", "eq4"],
                   help="control points when --control-points is not given: cv = the net that "
                        "best predicts left-out points (default), eq4 = the paper's eq. 4")
    p.add_argument("--fairing-criterion", default=None, choices=["hybrid", "loo", "gcv"],
                   help="how the automatic fairing weight is chosen (default hybrid; gcv with "
                        "--sizing eq4 is the fit before issue 10)")
    p.add_argument("--outline", default="auto", choices=list(OUTLINES),
                   help="face: coons (four-sided, the paper's), trimmed (one surface trimmed by the "
                        "outline and holes), auto (coons for four corners and no hole, else trimmed) "
                        "(default: %(default)s)")
    p.add_argument("--normal-towards", type=_point, default=None, metavar="X,Y,Z",
                   help="the face normal points towards this point (ship coordinates, mm; "
                        "default: away from the centre plane y = 0, down on flat bottoms)")
    p.add_argument("--strict", action="store_true",
                   help="a plate the self-checks put to review fails instead: nothing is written")
    p.add_argument("--check-rms", type=float, default=None, metavar="MM",
                   help="RMS error the self-checks allow a face (default: 2 mm)")
    p.add_argument("--check-max", type=float, default=None, metavar="MM",
                   help="largest single error the self-checks allow (default: 10 mm)")


def _add_compare(p: argparse.ArgumentParser) -> None:
    p.add_argument("--tolerance", type=float, default=3.0, metavar="MM",
                   help="a plate is within tolerance when every |deviation| <= this "
                        "(default: %(default)s mm)")
    p.add_argument("--align", default="boundary", choices=["boundary", "best-fit", "none"],
                   help="boundary: edges and corners onto the design's (the plate is cut before "
                        "it is formed); best-fit: least squares of all points to the face; none: "
                        "the points are in the design's coordinates (default: %(default)s)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="plate-recon",
        description="Measured points on a ship hull shell plate -> NURBS face in STEP / IGES.",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("reconstruct", help="fit one plate and write STEP (and IGES, report)")
    p.add_argument("input", type=Path, help="point file (.xyz .txt .csv .ply .npy)")
    p.add_argument("-o", "--output", type=Path, required=True, help="STEP file to write")
    p.add_argument("--iges", type=Path, default=None, help="also write this IGES file")
    p.add_argument("--report", type=Path, default=None, help="write the JSON report here")
    p.add_argument("--plot", type=Path, default=None, metavar="PNG",
                   help="also draw the classification and deviation picture here")
    p.add_argument("--schema", default="AP214", choices=["AP214", "AP242"], help="STEP schema")
    _add_common(p)
    _add_fit(p)

    p = sub.add_parser("classify", help="label the points of one plate (no surface)")
    p.add_argument("input", type=Path, help="point file")
    p.add_argument("--report", type=Path, default=None,
                   help="write the JSON report here (default: print it)")
    p.add_argument("--plot", type=Path, default=None, metavar="PNG",
                   help="also draw the classification picture here")
    _add_common(p)

    p = sub.add_parser("batch", help="reconstruct many plates: a folder, a glob or a list file",
                       description="Convert every plate of INPUT into OUT_DIR/<name>.step (.igs), "
                                   "<name>.json (the report, written last: it marks the plate done) "
                                   "and OUT_DIR/summary.csv. Plates already done are skipped unless "
                                   "--force. Exit status 0 when every plate is converted ok, 3 when "
                                   "all are converted but some are to review, 1 when any failed.")
    p.add_argument("input", help="folder of point files, a glob pattern (quote it), or a text file "
                                 "listing point files one a line")
    p.add_argument("-o", "--output", type=Path, required=True, help="output folder")
    p.add_argument("--format", default="step", help="comma-separated: step, iges (default: step)")
    p.add_argument("--schema", default="AP214", choices=["AP214", "AP242"], help="STEP schema")
    p.add_argument("--force", action="store_true", help="redo plates already converted")
    p.add_argument("--html", action="store_true",
                   help="also draw OUT_DIR/<name>.png per plate and write OUT_DIR/report.html")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes (default: one per core)")
    dask = p.add_mutually_exclusive_group()
    dask.add_argument("--dask", action="store_true",
                      help="run on a local Dask cluster on loopback (N worker processes)")
    dask.add_argument("--scheduler", default=None, metavar="ADDRESS",
                      help="run on the Dask scheduler at ADDRESS (tcp://host:8786); its workers "
                           "must see INPUT and OUT_DIR at the same paths")
    p.add_argument("--design", default=None, metavar="DIR_OR_FILE",
                   help="also compare every plate with its design: a folder of STEP/IGES files "
                        "named like the plates, or one file (a shell) whose faces the plates are "
                        "matched to by position (see compare; --tolerance, --align)")
    _add_compare(p)
    p.add_argument("--plate-options", type=Path, default=None, metavar="TABLE",
                   help="a CSV table of the plates whose options differ from the batch's: a "
                        "'plate' column (the point file's name) and any of 'holes', 'corners', "
                        "'outline' (as --holes, --corners, --outline; an empty cell keeps the "
                        "batch's); a plate done with other options of its own is done again")
    bar = p.add_mutually_exclusive_group()
    bar.add_argument("--progress", dest="progress", action="store_true", default=None,
                     help="progress bar with ETA (default on a terminal)")
    bar.add_argument("--no-progress", dest="progress", action="store_false",
                     help="one plain line per plate (default when not on a terminal)")
    _add_common(p)
    _add_fit(p)

    p = sub.add_parser("compare", help="check a formed plate's points against its design face",
                       description="Register the measured points of a formed plate on its design "
                                   "face (STEP/IGES: one face, or a shell whose face the points "
                                   "belong to is found) and write every point's deviation along "
                                   "the design normal, the verdict and the transform to a JSON "
                                   "report (docs/compare.md). Exit status 0 when the comparison "
                                   "is done, whatever the verdict (it is in the report).")
    p.add_argument("input", type=Path, help="point file (.xyz .txt .csv .ply .npy)")
    p.add_argument("design", type=Path, help="design STEP or IGES file")
    p.add_argument("-o", "--output", type=Path, required=True, help="JSON report to write")
    _add_compare(p)
    p.add_argument("--face", type=int, default=None, metavar="N",
                   help="compare with face N of the design (0-based, file order; default: the "
                        "face the points belong to)")
    p.add_argument("--plot", type=Path, default=None, metavar="PNG",
                   help="also draw the deviation map here")
    p.add_argument("--units", default="mm", help="unit of the input coordinates: mm, cm, m, in "
                                                 "(default: %(default)s)")
    p.add_argument("--method", default=DEFAULT_METHOD, help="boundary classifier (default: "
                                                            "%(default)s)")

    p = sub.add_parser("view", help="interactive 3D view (HTML) of a point file or STEP/IGES")
    p.add_argument("input", type=Path, help="point file (reconstructed first) or .step/.igs")
    p.add_argument("-o", "--output", type=Path, default=None,
                   help="HTML file to write (default: <input stem>_view.html beside it)")
    p.add_argument("--open", action="store_true", help="open the page in the web browser")
    p.add_argument("--ocp-vscode", action="store_true",
                   help="also show the face in a running ocp-vscode viewer")
    _add_common(p)

    p = sub.add_parser("train", help="train the PointNet classifier on synthetic plates")
    p.add_argument("-o", "--output", type=Path, required=True, help="folder for checkpoints")
    p.add_argument("--variant", default="pointnet", choices=["pointnet", "pointnet-xyz", "pointnet-topo"],
                   help="pointnet = PN_I on (x,y,z,I); pointnet-xyz = PN_xyz; pointnet-topo = PN on "
                        "(x,y,z,I) + local topological inputs (default: %(default)s)")
    p.add_argument("--lr-step", type=int, default=20,
                   help="halve the learning rate every this many epochs (default: %(default)s)")
    p.add_argument("--plates", type=int, default=1000, help="number of training plates")
    p.add_argument("--epochs", type=int, default=50)
    p.add_argument("--batch-size", type=int, default=5)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--weight-decay", type=float, default=1e-4)
    p.add_argument("--folds", type=int, default=5, help="cross-validation folds (1 = no CV)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-progress", action="store_true")

    p = sub.add_parser("make-dataset", help="write the held-out labelled plates for evaluate")
    p.add_argument("output", type=Path, help="folder to write labelled CSV plates into")
    p.add_argument("--seed", type=int, default=None,
                   help="seed (default: the README's held-out seed; with --generator independent "
                        "the split's seed, and another seed makes a fresh split)")
    p.add_argument("--per-kind", type=int, default=None,
                   help="plates per kind (default: 30 per realistic kind; the independent sets' own counts)")
    p.add_argument("--hull-plates", type=int, default=60,
                   help="plates cut from the real hulls (needs --hulls)")
    p.add_argument("--hulls", type=Path, default=None,
                   help="folder of hull IGES files (default: $PLATE_RECON_HULLS or ../shared/hulls)")
    p.add_argument("--generator", choices=("training", "independent"), default="training",
                   help="training: the project's own held-out set (default); independent: the "
                        "field-plate sets of docs/evaluation.md, with truth files")
    p.add_argument("--split", choices=("heldout", "dev"), default="heldout",
                   help="independent generator: heldout (report only) or dev (tune on it)")
    p.add_argument("--sets", default=None,
                   help="independent generator: comma-separated sets (default: analytic,hull,hard,outline)")
    p.add_argument("--kinds", default=None,
                   help="independent generator: comma-separated kinds of those sets (default: all); "
                        "other kinds' files are left as they are")

    p = sub.add_parser("evaluate", help="compare classifiers on folders of labelled plates")
    p.add_argument("input", type=Path, nargs="+",
                   help="folders of labelled plates (CSV x,y,z,label; searched recursively)")
    p.add_argument("--methods", default="topo,pointnet-topo,index,gap,bpd,pointnet,pointnet-xyz",
                   help="comma-separated methods (default: %(default)s)")
    p.add_argument("--markdown", type=Path, default=None, help="write the Markdown table here")
    p.add_argument("--csv", type=Path, default=None, help="write the CSV table here")
    return parser


def _config(args: argparse.Namespace):
    from .config import ReconConfig

    changes = {"seed": args.seed, "delta_mm": args.delta}
    if getattr(args, "fixed_boundary", False):
        changes["joint_boundary"] = False
    if getattr(args, "strict", False):
        changes["strict"] = True
    if getattr(args, "columns", None) is not None:
        changes["columns"] = args.columns
    for attr, name in (("tau", "tau_mm"), ("control_points", "n_ctrl"),
                       ("fit_tolerance", "fit_tolerance_mm"), ("fairing", "fairing_weight"),
                       ("max_rmse", "max_rmse_mm"), ("corners", "n_corners"),
                       ("holes", "n_holes"),
                       ("outline", "outline"), ("check_rms", "check_rms_mm"),
                       ("check_max", "check_max_mm"), ("normal_towards", "normal_towards"),
                       ("sizing", "sizing"), ("fairing_criterion", "fairing_criterion")):
        value = getattr(args, attr, None)
        if value is not None:
            changes[name] = value
    return ReconConfig(**changes)


def _cmd_reconstruct(args: argparse.Namespace) -> int:
    from .io import write_text_atomic
    from .pipeline import reconstruct

    result = reconstruct(args.input, method=args.method, config=_config(args), units=args.units,
                         corner_rule=args.corner_rule)
    outputs = [str(result.write_step(args.output, schema=args.schema))]
    if args.iges is not None:
        outputs.append(str(result.write_iges(args.iges)))
    if args.plot is not None:
        from .plotting import plot_plate

        outputs.append(str(plot_plate(result, args.plot).path))
    report = result.report(outputs=outputs)
    if args.report is not None:
        write_text_atomic(args.report, json.dumps(report, indent=1))
    s = report["surface"]
    print(f"{args.input}: {report['points']} points, "
          f"{sum(1 for lab in report['labels'] if lab != 'interior')} on the boundary, "
          f"{len(report['corners'])} corners, {len(report['holes'])} hole(s); "
          f"{s['kind']} surface {s['control_points'][0]}x{s['control_points'][1]} control points, "
          f"RMS {s['rmse']:.3f} mm, max {s['max_error']:.3f} mm; status {result.status} "
          f"-> {', '.join(outputs)}")
    if result.status == "review":
        print(f"plate-recon: review: {args.input}: {result.reason}", file=sys.stderr)
        return EXIT_REVIEW
    return EXIT_OK


def _cmd_classify(args: argparse.Namespace) -> int:
    from .io import write_text_atomic
    from .pipeline import classify

    result = classify(args.input, method=args.method, config=_config(args), units=args.units,
                      corner_rule=args.corner_rule)
    text = json.dumps(result.report(), indent=1)
    if args.plot is not None:
        from .plotting import plot_plate

        print(f"picture -> {plot_plate(result, args.plot).path}", file=sys.stderr)
    if args.report is None:
        print(text)
    else:
        write_text_atomic(args.report, text)
        n_b = int(result.is_boundary.sum())
        print(f"{args.input}: {len(result.points)} points, {n_b} on the boundary -> {args.report}")
    return EXIT_OK


def _cmd_batch(args: argparse.Namespace) -> int:
    from .batch import run_batch

    if args.workers is not None and args.workers < 1:
        print(f"plate-recon: error: --workers must be at least 1, got {args.workers}", file=sys.stderr)
        return EXIT_USAGE
    formats = tuple(f.strip().lower() for f in args.format.split(",") if f.strip())
    compare = None
    if args.design is not None:
        from .asbuilt import CompareConfig

        compare = CompareConfig(align=args.align, tolerance_mm=args.tolerance, units=args.units,
                                method=args.method, recon=_config(args))
    summary = run_batch(args.input, args.output, method=args.method, config=_config(args),
                        units=args.units, formats=formats, force=args.force,
                        corner_rule=args.corner_rule, schema=args.schema, workers=args.workers,
                        dask=args.dask, scheduler=args.scheduler, progress=args.progress,
                        design=args.design, compare=compare, plate_options=args.plate_options)
    print(f"{summary.describe()} -> {summary.summary_path}")
    for outcome in summary.failed:
        print(f"failed: {outcome.name}: {outcome.error}", file=sys.stderr)
    for outcome in summary.to_review:
        print(f"review: {outcome.name}: {outcome.reason}", file=sys.stderr)
    if args.html:
        from .html_report import write_html_report
        from .plotting import plot_batch

        for name, error in plot_batch(args.output, force=args.force).items():
            print(f"no picture: {name}: {error}", file=sys.stderr)
        print(f"report -> {write_html_report(args.output)}")
    if not summary.all_ok:
        return EXIT_ERROR
    return EXIT_REVIEW if summary.to_review else EXIT_OK


def _cmd_compare(args: argparse.Namespace) -> int:
    from .asbuilt import CompareConfig, compare
    from .io import write_text_atomic

    config = CompareConfig(align=args.align, tolerance_mm=args.tolerance, face=args.face,
                           units=args.units, method=args.method)
    result = compare(args.input, args.design, config=config)
    outputs = []
    if args.plot is not None:
        from .asbuilt.plotting import plot_deviation_map

        outputs.append(str(plot_deviation_map(result, args.plot).path))
    write_text_atomic(args.output, json.dumps(result.report(outputs=outputs), indent=1))
    verdict = ("within" if result.within_tolerance else
               f"OUT OF TOLERANCE ({result.outside.size} points outside)")
    print(f"{args.input}: {len(result.points)} points against {args.design} face "
          f"{result.face.index} ({args.align}): RMS {result.rms_mm:.2f} mm, max {result.max_mm:.2f} "
          f"mm, p95 {result.p95_mm:.2f} mm; +-{args.tolerance:g} mm: {verdict} -> "
          f"{', '.join([str(args.output), *outputs])}")
    return EXIT_OK


def _cmd_view(args: argparse.Namespace) -> int:
    from .viewer import view

    page = view(args.input, output=args.output, ocp_vscode=args.ocp_vscode, method=args.method,
                config=_config(args), units=args.units, corner_rule=args.corner_rule)
    print(f"{args.input}: view -> {page}")
    if args.open:
        import webbrowser

        webbrowser.open(page.resolve().as_uri())
    return EXIT_OK


def _cmd_train(args: argparse.Namespace) -> int:
    from .lab.training import train

    result = train(out_dir=args.output, variant=args.variant, n_plates=args.plates,
                   epochs=args.epochs, batch_size=args.batch_size, lr=args.lr,
                   weight_decay=args.weight_decay, folds=args.folds, seed=args.seed,
                   progress=not args.no_progress, lr_step=args.lr_step)
    print(result)
    return EXIT_OK


def _cmd_make_dataset(args: argparse.Namespace) -> int:
    from .lab.datasets import DEFAULT_HULL_DIR, HELDOUT_SEED, write_dataset

    if args.generator == "independent":
        from .lab.fieldplates import write_sets

        sets = None if args.sets is None else [s.strip() for s in args.sets.split(",") if s.strip()]
        kinds = None if args.kinds is None else [k.strip() for k in args.kinds.split(",") if k.strip()]
        paths = write_sets(args.output, split=args.split, sets=sets, per_kind=args.per_kind, kinds=kinds,
                           hull_dir=DEFAULT_HULL_DIR if args.hulls is None else args.hulls,
                           seed=args.seed,
                           log=lambda msg: print(f"plate-recon: {msg}", file=sys.stderr))
        print(f"{len(paths)} labelled plates ({args.split}) -> {args.output}")
        return EXIT_OK
    paths = write_dataset(args.output, seed=HELDOUT_SEED if args.seed is None else args.seed,
                          per_kind=30 if args.per_kind is None else args.per_kind,
                          hull_plates=args.hull_plates, hull_dir=args.hulls)
    print(f"{len(paths)} labelled plates -> {args.output}")
    return EXIT_OK


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from .config import ReconConfig
    from .io import write_text_atomic
    from .lab.evaluate import evaluate_folders

    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    report = evaluate_folders(args.input, methods=methods, config=ReconConfig(),
                              progress=lambda msg: print(msg, file=sys.stderr))
    markdown = report.to_markdown()
    print(markdown)
    if args.markdown is not None:
        write_text_atomic(args.markdown, markdown)
    if args.csv is not None:
        report.to_csv(args.csv)
    return EXIT_OK


COMMANDS = {
    "reconstruct": _cmd_reconstruct,
    "classify": _cmd_classify,
    "batch": _cmd_batch,
    "compare": _cmd_compare,
    "train": _cmd_train,
    "evaluate": _cmd_evaluate,
    "make-dataset": _cmd_make_dataset,
    "view": _cmd_view,
}


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``plate-recon``; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    from .errors import PlateReconError

    try:
        return COMMANDS[args.command](args)
    except PlateReconError as exc:
        print(f"plate-recon: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print("plate-recon: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - last resort: a message, not a traceback
        if args.debug:
            raise
        print(f"plate-recon: internal error: {type(exc).__name__}: {exc} "
              "(run with --debug for the traceback)", file=sys.stderr)
        return EXIT_ERROR


if __name__ == "__main__":
    sys.exit(main())
