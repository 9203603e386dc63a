"""As-built against design (issue 13): registration, deviations, verdicts, face choice, bad input,
the command line and ``batch --design``. Designs and formed plates are generated here by
``plate_recon.lab.formed`` (OCCT evaluation, separate from the code under test)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cad_export import write_step
from plate_recon.asbuilt import CompareConfig, compare
from plate_recon.cli import main
from plate_recon.errors import DesignError, InputError
from plate_recon.lab.formed import formed_pair

OFFSET = np.array([52000.0, 7000.0, 3000.0])


def _patch(length=6000.0, width=2500.0, shift=0.0, flat=False):
    """An analytic plate-sized patch (uv on [0, 1]^2 -> mm): doubly curved (or flat), sheared."""

    def surface(uv):
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        u, v = uv[:, 0], uv[:, 1]
        x = length * u + 250.0 * v + shift
        y = width * v + 120.0 * u * u
        z = 0.0 * u if flat else 180.0 * (u - 0.5) ** 2 + 260.0 * (v - 0.4) ** 2 + 40.0 * u * v
        return np.column_stack([x, y, z]) + OFFSET

    return surface


def _pair(seed=0, *, amplitude=5.0, noise=0.0, placement="in place", flat=False, shift=0.0,
          length=6000.0):
    return formed_pair(_patch(length=length, shift=shift, flat=flat), np.random.default_rng(seed),
                       name=f"p{seed}", source="test", amplitude_mm=amplitude, noise_mm=noise,
                       placement_kind=placement, spacing_mm=700.0)


def _files(pair, folder):
    points, design, _ = pair.write(folder)
    return points, design


def _rotation_error_deg(transform):
    r = transform[:3, :3]
    return float(np.degrees(np.arccos(np.clip((np.trace(r) - 1) / 2, -1, 1))))


@pytest.fixture(scope="module")
def rigid(tmp_path_factory):
    """A plate with no forming error and no noise, moved far (tens of degrees, metres)."""
    folder = tmp_path_factory.mktemp("rigid")
    pair = _pair(1, amplitude=0.0, placement="far")
    return pair, *_files(pair, folder)


@pytest.fixture(scope="module")
def formed(tmp_path_factory):
    """A plate with a 6 mm forming error, no noise, misplaced by a few degrees."""
    folder = tmp_path_factory.mktemp("formed")
    pair = _pair(10, amplitude=6.0, placement="near")
    return pair, *_files(pair, folder)


# ----------------------------------------------------------------------- registration


@pytest.mark.parametrize("align", ["best-fit", "boundary"])
def test_registration_recovers_a_rigid_motion_exactly(rigid, align):
    pair, points, design = rigid
    assert _rotation_error_deg(pair.placement) > 19.0  # the start is really far off
    result = compare(points, design, config=CompareConfig(align=align))
    undo = result.transform @ pair.placement          # identity when the motion is undone
    assert _rotation_error_deg(undo) < 1e-5
    assert np.abs(undo[:3, 3] + undo[:3, :3] @ OFFSET - OFFSET).max() < 1e-3
    assert np.abs(result.deviations).max() < 1e-3


def test_align_none_is_the_identity(tmp_path):
    pair = _pair(3, amplitude=4.0, placement="in place")
    points, design = _files(pair, tmp_path)
    result = compare(points, design, config=CompareConfig(align="none"))
    assert np.array_equal(result.transform, np.eye(4))
    assert np.abs(result.deviations - pair.forming_error).max() < 1e-3


def test_registration_with_noise_is_within_tolerance(tmp_path):
    pair = _pair(4, amplitude=5.0, noise=0.2, placement="near")
    points, design = _files(pair, tmp_path)
    result = compare(points, design)
    undo = result.transform @ pair.placement
    centre = pair.points.mean(axis=0)
    moved = np.linalg.norm(undo[:3, :3] @ centre + undo[:3, 3] - centre)
    assert _rotation_error_deg(undo) < 0.02
    assert moved < 0.5
    err = result.deviations - pair.forming_error
    assert np.sqrt(np.mean(err**2)) < 0.3            # the noise is 0.2 mm
    assert result.registration.residual_mm < 0.5


def test_boundary_deviations_equal_the_forming_error_and_best_fit_absorbs_part(formed):
    pair, points, design = formed
    boundary = compare(points, design)
    assert np.abs(boundary.deviations - pair.forming_error).max() < 0.02
    # best-fit lifts and tilts the plate into the error (its mean goes to 0): it gives the
    # best-fit truth, not the forming error
    best = compare(points, design, config=CompareConfig(align="best-fit"))
    assert np.abs(best.deviations - pair.bestfit_error).max() < 0.05
    assert abs(np.mean(pair.forming_error)) > 0.5
    assert abs(np.mean(best.deviations)) < 0.05
    assert best.rms_mm < boundary.rms_mm


def test_flat_design_in_plane_placement_comes_from_the_outline(tmp_path):
    """A flat face cannot see a slide or a turn within its plane: the outline fixes them."""
    pair = _pair(5, amplitude=3.0, placement="near", flat=True)
    points, design = _files(pair, tmp_path)
    result = compare(points, design, config=CompareConfig(align="best-fit"))
    assert result.registration.free_directions == 3
    undo = result.transform @ pair.placement
    centre = pair.points.mean(axis=0)
    assert _rotation_error_deg(undo) < 0.05
    assert np.linalg.norm(undo[:3, :3] @ centre + undo[:3, 3] - centre) < 2.0
    assert np.abs(result.deviations - pair.bestfit_error).max() < 0.05


def test_interior_points_fix_only_what_the_outline_leaves_free(tmp_path):
    """Boundary points on two straight parallel edges only (no corners): the outline cannot
    see a slide along them, the interior (a bump that varies along them) fixes it."""
    from plate_recon.asbuilt.design import read_design
    from plate_recon.asbuilt.registration import register

    def patch(uv):
        u, v = uv[:, 0], uv[:, 1]
        z = 200.0 * (v - 0.5) ** 2 + 1200.0 * v * (1 - v) * (u - 0.5) ** 2
        return np.column_stack([6000.0 * u, 2500.0 * v, z]) + OFFSET

    pair = formed_pair(patch, np.random.default_rng(40), name="slide", source="test",
                       amplitude_mm=0.0, noise_mm=0.0, placement_kind="in place", spacing_mm=700.0)
    design = write_step(pair.design_face, tmp_path / "slide.step")
    face = read_design(design).faces[0]
    long_edges = (pair.labels == 1) & ((pair.uv[:, 1] < 1e-9) | (pair.uv[:, 1] > 1 - 1e-9))
    moved = pair.points + [150.0, 0.0, 0.0]
    reg = register(moved, face, align="boundary", boundary=long_edges, corners=None,
                   config=CompareConfig())
    assert reg.free_directions == 1
    np.testing.assert_allclose(reg.apply(moved), pair.points, atol=1e-3)


def _pentagon(tmp_path):
    """A flat five-sided plate (a trimmed plane face, tilted in space) and its points: boundary
    points about 500 mm apart, a 500 mm grid inside."""
    from matplotlib.path import Path as Polygon
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakePolygon
    from OCP.gp import gp_Pnt

    corners2 = np.array([[0, 0], [6000, 0], [6500, 1500], [3000, 3000], [-300, 2000]], float)
    c, s = np.cos(0.4), np.sin(0.4)
    frame = np.array([[1.0, 0.0, 0.0], [0.0, c, s]])            # plane spanned by the rows

    def lift(xy):
        return xy @ frame + OFFSET

    wire = BRepBuilderAPI_MakePolygon()
    for p in lift(corners2):
        wire.Add(gp_Pnt(*p.tolist()))
    wire.Close()
    face = BRepBuilderAPI_MakeFace(wire.Wire(), True).Face()
    design = write_step(face, tmp_path / "pentagon.step")
    edge = []
    for a, b in zip(corners2, np.roll(corners2, -1, axis=0)):
        k = int(np.ceil(np.linalg.norm(b - a) / 500.0))
        edge += [a + (b - a) * t for t in np.arange(k) / k]
    g = np.stack(np.meshgrid(np.arange(-250, 6600, 500.0), np.arange(250, 3000, 500.0)), -1)
    g = g.reshape(-1, 2)
    inside = Polygon(corners2).contains_points(g, radius=-200.0) & \
        Polygon(corners2).contains_points(g, radius=200.0)
    return design, lift(np.vstack([np.array(edge), g[inside]]))


def test_a_five_sided_trimmed_flat_design(tmp_path):
    """Five corners on both sides (a trimmed plane face): the corner starts pair them in all
    five shifts; far off, the plate comes back exactly."""
    from plate_recon.asbuilt.registration import rotation_vector_matrix

    design, points = _pentagon(tmp_path)
    rot = rotation_vector_matrix(np.radians(70.0) * np.array([0.3, -0.5, 0.8]) / np.sqrt(0.98))
    moved = (points - OFFSET) @ rot.T + OFFSET + [2500.0, -4000.0, 1200.0]
    for align in ("boundary", "best-fit"):
        result = compare(moved, design, config=CompareConfig(align=align))
        assert len(result.corners) == 5 and len(result.face.outline.corners) == 5
        assert not result.face.natural
        np.testing.assert_allclose(result.registered, points, atol=1e-3)
        assert np.abs(result.deviations).max() < 1e-3
    assert result.registration.free_directions == 3        # a flat face: the outline places it
    # the five-sided plate is reconstructed as a trimmed face: one edge a side, on the design
    assert result.reconstruction_error is None
    diff = result.difference
    assert len(diff.edge_max_per_edge_mm) == 5
    assert diff.max_normal_mm < 0.01 and diff.edge_max_mm < 1.0
    assert abs(diff.area_difference_mm2) < 1e-3 * diff.design_area_mm2


# ---------------------------------------------------------------------- sign, verdict


def _normal_offset_points(design_face, offset_mm):
    """Points 5 mm off a face along its own normal (OCCT's normal, the face's orientation)."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepGProp import BRepGProp_Face
    from OCP.gp import gp_Pnt, gp_Vec

    surface = BRep_Tool.Surface_s(design_face)
    prop = BRepGProp_Face(design_face)
    out = []
    for u in np.linspace(0.05, 0.95, 6):
        for v in np.linspace(0.05, 0.95, 5):
            p, n = gp_Pnt(), gp_Vec()
            prop.Normal(float(u), float(v), p, n)       # oriented like the face
            n.Normalize()
            q = surface.Value(float(u), float(v))
            out.append([q.X() + offset_mm * n.X(), q.Y() + offset_mm * n.Y(),
                        q.Z() + offset_mm * n.Z()])
    return np.array(out)


@pytest.mark.parametrize("reverse", [False, True])
def test_deviation_sign_follows_the_design_normal(tmp_path, reverse):
    from OCP.TopoDS import TopoDS

    pair = _pair(6, amplitude=0.0)
    face = TopoDS.Face(pair.design_face.Reversed()) if reverse else pair.design_face
    design = write_step(face, tmp_path / "design.step")
    points = _normal_offset_points(face, 5.0)
    result = compare(points, design, config=CompareConfig(align="none", reconstruct=False))
    np.testing.assert_allclose(result.deviations, 5.0, atol=1e-4)
    # The same points against the other orientation read -5 mm.
    other = write_step(TopoDS.Face(face.Reversed()), tmp_path / "other.step")
    flipped = compare(points, other, config=CompareConfig(align="none", reconstruct=False))
    np.testing.assert_allclose(flipped.deviations, -5.0, atol=1e-4)


def test_verdict_and_points_outside(formed):
    pair, points, design = formed
    worst = float(np.abs(pair.forming_error).max())
    inside = compare(points, design, config=CompareConfig(tolerance_mm=worst + 0.1))
    assert inside.within_tolerance and inside.outside.size == 0
    outside = compare(points, design, config=CompareConfig(tolerance_mm=worst - 0.5))
    assert not outside.within_tolerance
    expected = np.flatnonzero(np.abs(pair.forming_error) > worst - 0.5)
    np.testing.assert_array_equal(outside.outside, expected)
    assert outside.report()["outside_tolerance"] == expected.tolist()


def test_report_has_the_named_keys(formed):
    pair, points, design = formed
    report = compare(points, design).report()
    for key in ("deviations_mm", "transform", "rms_mm", "max_mm", "p95_mm", "within_tolerance",
                "outside_tolerance", "align", "registration", "reconstructed"):
        assert key in report
    assert len(report["deviations_mm"]) == len(pair.points)
    assert np.asarray(report["transform"]).shape == (4, 4)
    assert report["registration"]["residual_mm"] < 0.05
    rec = report["reconstructed"]
    assert set(rec) >= {"max_normal_mm", "rms_normal_mm", "area_difference_mm2", "edge_offsets_mm"}
    # the reconstructed face follows the formed plate: about the forming error from the design
    assert 0.5 * np.abs(pair.forming_error).max() < rec["max_normal_mm"] < 1.3 * 6.0
    assert rec["edge_offsets_mm"]["max"] < 2.0
    assert abs(rec["area_difference_mm2"]) < 2e-3 * rec["design_area_mm2"]
    json.dumps(report)


# ------------------------------------------------------------------------- face choice


@pytest.fixture(scope="module")
def shell(tmp_path_factory):
    """Three plates side by side along the ship (3 different lengths), one design STEP of the
    three faces, and the middle plate's formed points."""
    folder = tmp_path_factory.mktemp("shell")
    pairs = [_pair(10 + k, amplitude=3.0, shift=shift, length=length)
             for k, (shift, length) in enumerate(((-5600.0, 5000.0), (0.0, 6000.0),
                                                   (6600.0, 7000.0)))]
    design = write_step([p.design_face for p in pairs], folder / "shell.step")
    middle = pairs[1]
    points, _, _ = middle.write(folder)
    return pairs, design, points


def test_face_of_a_shell_chosen_by_position_and_by_face(shell):
    pairs, design, points = shell
    result = compare(points, design)
    assert result.face.index == 1 and result.face_choice == "nearest"
    assert np.abs(result.deviations - pairs[1].forming_error).max() < 0.02
    with pytest.raises(DesignError, match="far from every face"):
        compare(points, design, config=CompareConfig(align="none", face=2))
    with pytest.raises(DesignError, match="no face 3"):
        compare(points, design, config=CompareConfig(face=3))


def test_face_of_a_shell_chosen_by_registration_when_far_off(shell, tmp_path):
    pairs, design, _ = shell
    far = formed_pair(_patch(length=6000.0), np.random.default_rng(11), name="far",
                      source="test", amplitude_mm=3.0, noise_mm=0.0, placement_kind="far",
                      spacing_mm=700.0)
    points, _, _ = far.write(tmp_path)
    result = compare(points, design)
    assert result.face.index == 1 and result.face_choice == "registration"
    assert np.abs(result.deviations - far.forming_error).max() < 0.02


def test_package_name_does_not_shadow_the_function():
    import plate_recon
    import plate_recon.asbuilt.design  # noqa: F401 - the subpackage imported first

    assert callable(plate_recon.compare) and plate_recon.compare is compare


# ---------------------------------------------------------------------------- bad input


def _iges_with_units(tmp_path, face, flag_and_name: str):
    from cad_export import write_iges

    path = write_iges(face, tmp_path / "design.igs")
    lines = path.read_text().splitlines()
    for i, line in enumerate(lines):
        if line[72:73] == "G" and ",2,2HMM," in line:
            body = line[:72].replace(",2,2HMM,", f",{flag_and_name},").rstrip()
            assert len(body) <= 72
            lines[i] = body.ljust(72) + line[72:]
    path.write_text("\n".join(lines) + "\n")
    return path


def _bad_designs(tmp_path, face):
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge
    from OCP.gp import gp_Pnt

    garbage = tmp_path / "garbage.step"
    garbage.write_text("ISO-10303-21;\nHEADER;\n/* LENGTH_UNIT */\nthis is not STEP\n")
    edge = BRepBuilderAPI_MakeEdge(gp_Pnt(0, 0, 0), gp_Pnt(1000, 0, 0)).Edge()
    no_face = write_step(edge, tmp_path / "edge.step")
    no_unit = tmp_path / "no_unit.step"
    text = write_step(face, tmp_path / "with_unit.step").read_text()
    no_unit.write_text("\n".join(line for line in text.splitlines() if "LENGTH_UNIT" not in line))
    return {
        "missing": (tmp_path / "nothere.step", "no such design file"),
        "unreadable": (garbage, "cannot read"),
        "no face": (no_face, "no face"),
        "no unit": (no_unit, "declares no length unit"),
        "unknown IGES unit": (_iges_with_units(tmp_path, face, "3,7HFURLONG"), "unknown IGES unit"),
        "unknown IGES flag": (_iges_with_units(tmp_path, face, "12,2HMM"), "units flag 12"),
    }


@pytest.mark.parametrize("case", ["missing", "unreadable", "no face", "no unit",
                                  "unknown IGES unit", "unknown IGES flag"])
def test_bad_design_names_the_file_and_writes_nothing(formed, tmp_path, capsys, case):
    pair, points, _ = formed
    design, problem = _bad_designs(tmp_path, pair.design_face)[case]
    out = tmp_path / "report.json"
    assert main(["compare", str(points), str(design), "-o", str(out),
                 "--plot", str(tmp_path / "dev.png")]) == 1
    err = capsys.readouterr().err
    assert str(design) in err and problem in err
    assert not out.exists() and not (tmp_path / "dev.png").exists()


def test_points_far_from_every_face_and_too_few_points(formed, tmp_path, capsys):
    pair, points, design = formed
    out = tmp_path / "report.json"
    away = tmp_path / "away.csv"  # a metre off the design
    away.write_text("x,y,z\n" + "\n".join(",".join(map(str, p + [0.0, 0.0, 1000.0]))
                                           for p in pair.points) + "\n")
    assert main(["compare", str(away), str(design), "-o", str(out), "--align", "none"]) == 1
    err = capsys.readouterr().err
    assert str(away) in err and "far from every face" in err
    few = tmp_path / "few.csv"
    few.write_text("x,y,z\n" + "\n".join(",".join(map(str, p)) for p in pair.points[:5]) + "\n")
    assert main(["compare", str(few), str(design), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert str(few) in err and "needs at least 9 points, got 5" in err
    assert not out.exists()
    with pytest.raises(InputError, match="needs at least 6 points"):
        compare(pair.points[:5], design, config=CompareConfig(align="best-fit"))


def test_points_of_another_plate_fail_registration_with_a_message(formed, tmp_path, capsys):
    _, points, _ = formed
    other = _pair(30, amplitude=2.0, length=4000.0)           # 4 m long, the points are 6 m
    design = write_step(other.design_face, tmp_path / "other.step")
    out = tmp_path / "r.json"
    assert main(["compare", str(points), str(design), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert str(points) in err and "registration left a residual" in err and str(design) in err
    assert not out.exists()


# ------------------------------------------------------------------------ command line


def test_cli_compare_end_to_end(formed, tmp_path, capsys):
    pair, points, design = formed
    out, png = tmp_path / "r.json", tmp_path / "dev.png"
    tol = float(np.abs(pair.forming_error).max()) - 1.0
    assert main(["compare", str(points), str(design), "-o", str(out), "--tolerance", str(tol),
                 "--plot", str(png)]) == 0
    assert "OUT OF TOLERANCE" in capsys.readouterr().out
    report = json.loads(out.read_text())
    assert report["align"] == "boundary" and report["within_tolerance"] is False
    np.testing.assert_allclose(report["deviations_mm"], pair.forming_error, atol=0.02)
    assert report["outputs"] == [str(png)]
    from PIL import Image

    with Image.open(png) as image:
        assert image.size[0] > 600 and image.size[1] > 400


def test_deviation_map_circles_the_points_outside(formed, tmp_path):
    from plate_recon.asbuilt.plotting import plot_deviation_map

    pair, points, design = formed
    result = compare(points, design, config=CompareConfig(tolerance_mm=3.0))
    info = plot_deviation_map(result, tmp_path / "map.png")
    np.testing.assert_array_equal(info.outside, result.outside)
    assert info.outside.size > 0 and info.contoured
    assert info.limit_mm >= result.max_mm and info.tolerance_mm == 3.0


def test_batch_design_folder_matched_by_name(tmp_path):
    from plate_recon.batch import read_summary, run_batch

    plates, designs = tmp_path / "plates", tmp_path / "designs"
    pairs = [_pair(20, amplitude=2.0, placement="near"), _pair(21, amplitude=7.0)]
    for pair in pairs:
        points, design, _ = pair.write(tmp_path / "all")
        (plates / points.name).parent.mkdir(exist_ok=True)
        (designs / design.name).parent.mkdir(exist_ok=True)
        points.rename(plates / points.name)
        design.rename(designs / design.name)
    lonely = plates / "nodesign.csv"
    lonely.write_text((plates / "p20.csv").read_text())
    out = tmp_path / "out"
    summary = run_batch(plates, out, design=designs, compare=CompareConfig(tolerance_mm=4.0),
                        workers=1, progress=False)
    rows = {r["name"]: r for r in read_summary(summary.summary_path)}
    assert rows["p20"]["verdict"] == "within" and rows["p21"]["verdict"] == "outside"
    assert float(rows["p21"]["dev_max_mm"]) == pytest.approx(np.abs(pairs[1].forming_error).max(),
                                                             abs=0.05)
    assert rows["nodesign"]["status"] == "failed" and "no design file" in rows["nodesign"]["error"]
    assert not (out / "nodesign.json").exists() and not (out / "nodesign.step").exists()
    report = json.loads((out / "p21.json").read_text())
    assert len(report["compare"]["deviations_mm"]) == len(pairs[1].points)
    # a rerun skips what was compared alike, and redoes it with another tolerance
    again = run_batch(plates, out, design=designs, compare=CompareConfig(tolerance_mm=4.0),
                      workers=1, progress=False)
    assert again.count("skipped") == 2
    rows = {r["name"]: r for r in read_summary(again.summary_path)}
    assert rows["p21"]["verdict"] == "outside" and rows["p21"]["tolerance_mm"] == "4.0"
    other = run_batch(plates, out, design=designs, compare=CompareConfig(tolerance_mm=9.0),
                      workers=1, progress=False)
    assert other.count("ok") == 2
    rows = {r["name"]: r for r in read_summary(other.summary_path)}
    assert rows["p21"]["verdict"] == "within"


def test_batch_design_shell_matched_by_position(shell, tmp_path):
    from plate_recon.batch import read_summary, run_batch

    pairs, design, _ = shell
    plates = tmp_path / "plates"
    for pair in (pairs[0], pairs[2]):
        pair.write(tmp_path / "all")
        plates.mkdir(exist_ok=True)
        (tmp_path / "all" / f"{pair.name}.csv").rename(plates / f"{pair.name}.csv")
    summary = run_batch(plates, tmp_path / "out", design=design, workers=1, progress=False)
    rows = {r["name"]: r for r in read_summary(summary.summary_path)}
    assert rows[pairs[0].name]["face"] == "0" and rows[pairs[2].name]["face"] == "2"
    for pair in (pairs[0], pairs[2]):
        report = json.loads((tmp_path / "out" / f"{pair.name}.json").read_text())["compare"]
        assert report["face_choice"] == "nearest"
        np.testing.assert_allclose(report["deviations_mm"], pair.forming_error, atol=0.02)
