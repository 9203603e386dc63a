"""Regenerate the bundled sample plates (samples/) and the small test files (tests/data/).

    python samples/make_samples.py [--hulls ../shared/hulls]

Every file comes from a fixed seed, so running this again gives the same files. The bilge
and side plates are cut from the real KCS hull (needs the hull folder); everything else is
generated. The tests never run this script: they read the files it wrote.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from plate_recon.lab import hulls, synthetic
from plate_recon.lab.plates import write_plate

ROOT = Path(__file__).resolve().parent.parent
SAMPLES = ROOT / "samples"
TEST_DATA = ROOT / "tests" / "data"


def tiny_hull_shape():
    """A small model-scale hull piece (mm in OCCT): a 600 mm bilge strake B-spline face
    (6 x 5 poles, section turning from side to bottom, tapering fore and aft), a 20 x 20 mm
    B-spline face (too small for a plate) and a revolution face (skipped by usable_faces)."""
    from OCP.BRep import BRep_Builder
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
    from OCP.Geom import Geom_Line, Geom_SurfaceOfRevolution, Geom_TrimmedCurve
    from OCP.gp import gp_Ax1, gp_Dir, gp_Pnt
    from OCP.TopoDS import TopoDS_Compound

    nx, ng = 6, 5
    poles = np.zeros((nx, ng, 3))
    for i in range(nx):
        x = -300.0 + 600.0 * i / (nx - 1)
        taper = 1.0 - 0.15 * (x / 300.0) ** 2
        for j in range(ng):
            th = 0.5 * np.pi * j / (ng - 1)
            poles[i, j] = (x, taper * (80.0 + 100.0 * np.cos(th)), 20.0 + 100.0 * np.sin(th))
    small = np.array([[[0, 0, 0], [0, 20, 0]], [[20, 0, 0], [20, 20, 1]]], dtype=float) + 500.0
    line = Geom_TrimmedCurve(Geom_Line(gp_Pnt(0, 50, 0), gp_Dir(0, 0.2, 1)), 0.0, 30.0)
    rev = Geom_SurfaceOfRevolution(line, gp_Ax1(gp_Pnt(-400, 0, 0), gp_Dir(0, 0, 1)))
    builder, comp = BRep_Builder(), TopoDS_Compound()
    builder.MakeCompound(comp)
    for surf, bounds in (
        (hulls.bspline_surface(poles), None),
        (hulls.bspline_surface(small, degree=1), None),
        (rev, (0.0, 2 * np.pi, 0.0, 30.0)),
    ):
        mk = (
            BRepBuilderAPI_MakeFace(surf, 1e-6)
            if bounds is None
            else BRepBuilderAPI_MakeFace(surf, *bounds, 1e-6)
        )
        if not mk.IsDone():
            raise RuntimeError("face construction failed")
        builder.Add(comp, mk.Face())
    return comp


def write_tiny_hull(path: Path) -> Path:
    """Write :func:`tiny_hull_shape` as IGES in metres (like the public hull files)."""
    from OCP.IGESControl import IGESControl_Writer

    writer = IGESControl_Writer("M", 0)
    if not writer.AddShape(tiny_hull_shape()):
        raise RuntimeError("IGES AddShape failed")
    writer.ComputeModel()
    if not writer.Write(str(path)):
        raise RuntimeError(f"IGES write failed: {path}")
    return path


def write_xyz(plate: synthetic.LabelledPlate, path: Path) -> Path:
    """Points only, space separated ``x y z`` (mm), with a leading ``#`` comment line."""
    lines = [f"# {plate.name} ({plate.kind}), mm, no labels"]
    lines += [" ".join(f"{c:.4f}" for c in p) for p in plate.points]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def kcs_plates(hull_dir: Path) -> list[synthetic.LabelledPlate]:
    """The two KCS plates: a flat side plate of the parallel mid-body (face 11) and a
    double-curvature fore bilge plate (face 32: radii about 8 m and 100 m) measured along
    frame lines."""
    faces = hulls.load_hull(hull_dir / "kcs.iges")
    side = hulls.hull_plate(faces[11], 11, size_mm=(2600.0, 8000.0), spacing_mm=480.0)
    side.name, side.kind = "kcs_side_plate", "hull"
    bilge = hulls.hull_plate(faces[32], 32, size_mm=(2400.0, 7000.0), spacing_mm=520.0, layout="lines")
    bilge.name = "kcs_bilge_plate"
    return [side, bilge]


def kcs_outline_plates(hull_dir: Path) -> list:
    """Two KCS side plates of other outlines (face 11, 8 x 3 m, about 75 points): an L-shaped
    plate (one concave corner, as beside a stern frame) and a plate with an elliptical cut-out
    (a sea chest) measured by 8 rim points (``lab.outlines.hull_outline_plate``, seeds 0 and 2;
    seeds 0 and 1 of the hole plate give 6-point rims as sparse as the plate, which the
    classifier misses: README, "Plates of any outline")."""
    from plate_recon.lab.outlines import hull_outline_plate
    from plate_recon.lab.plates import LabelledPlate

    faces = hulls.load_hull(hull_dir / "kcs.iges")
    out = []
    for name, kind, seed in (("kcs_l_plate", "L", 0), ("kcs_hole_plate", "hole1", 2)):
        p = hull_outline_plate(faces[11], seed, kind=kind, size=(8000.0, 3000.0), n_points=90)
        out.append(LabelledPlate(name=name, kind=p.kind, points=p.points, labels=p.labels,
                                 corners=p.corners, loop=p.loop, holes=list(p.holes),
                                 meta={"hull": "kcs", "shape": kind}))
    return out


def generated_plates() -> list[synthetic.LabelledPlate]:
    """Generated full-scale plates: long thin, noisy, concave edge, curved edge."""
    out = []
    for name, kind, seed in (
        ("long_thin_plate", "long-thin", 4),
        ("noisy_plate", "noisy", 7),
        ("concave_edge_plate", "concave-edge", 3),
        ("curved_edge_plate", "curved-edge", 5),
    ):
        plate = synthetic.realistic_plate(seed, kind=kind)
        plate.name = name
        out.append(plate)
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hulls", type=Path, default=Path("../shared/hulls"))
    args = ap.parse_args(argv)
    TEST_DATA.mkdir(parents=True, exist_ok=True)
    write_tiny_hull(TEST_DATA / "tiny_hull.iges")
    plates = generated_plates()
    if (args.hulls / "kcs.iges").is_file():
        plates = kcs_plates(args.hulls) + kcs_outline_plates(args.hulls) + plates
    else:
        print(f"no {args.hulls / 'kcs.iges'}: the KCS samples are left as they are")
    for plate in plates:
        if plate.name == "curved_edge_plate":
            path = write_xyz(plate, SAMPLES / f"{plate.name}.xyz")
        elif plate.name in ("kcs_l_plate", "kcs_hole_plate"):
            path = write_plate(plate, SAMPLES / f"{plate.name}.csv")
        else:
            path = synthetic.write_plate(plate, SAMPLES / f"{plate.name}.csv")
        if plate.name == "kcs_bilge_plate":
            synthetic.write_plate(plate, TEST_DATA / "kcs_bilge_plate.csv")
        n_b = int((plate.labels != 0).sum())
        print(f"{path.relative_to(ROOT)}: {len(plate.points)} points ({n_b} boundary), "
              f"kind {plate.kind}")


if __name__ == "__main__":
    main()
