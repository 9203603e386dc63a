"""The whole chain on a known plate: labels, corners, chains, surface accuracy, report."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import lattice_outline_plate, warped_grid_plate

import plate_recon
from plate_recon import FitError, InputError, ReconConfig, classify, reconstruct
from plate_recon.labels import CORNER, INTERIOR


def test_classify_finds_the_true_boundary_and_corners(plate):
    points, labels, _ = plate
    result = classify(points)
    np.testing.assert_array_equal(result.labels, labels)
    assert set(result.corners.tolist()) == set(np.flatnonzero(labels == CORNER).tolist())
    # four chains, corner to corner, each starting where the last ended, covering the boundary
    chains = result.chains
    assert [c[0] for c in chains] == result.corners.tolist()
    for a, b in zip(chains, chains[1:] + chains[:1]):
        assert a[-1] == b[0]
    assert sorted(len(c) for c in chains) == [7, 7, 11, 11]
    on_chains = set(np.concatenate(chains).tolist())
    assert on_chains == set(np.flatnonzero(labels != INTERIOR).tolist())


def test_reconstruct_fits_the_true_surface(plate):
    points, _, surface = plate
    result = reconstruct(points)
    assert result.rmse < 0.5
    assert result.max_error < 2.0
    s = result.world_surface()
    # the fitted face follows the true surface between the points too
    from plate_recon.fitting import surface_distances

    uv = np.random.default_rng(1).uniform(0, 1, (400, 2))
    true_pts = surface(uv[:, 0], uv[:, 1])
    d, _ = surface_distances(s, true_pts)
    assert np.sqrt(np.mean(d**2)) < 2.0
    assert result.surface.degree == 3


def test_ship_coordinates_far_from_origin_lose_nothing():
    near, _, _ = warped_grid_plate(offset=(0.0, 0.0, 0.0))
    far, _, _ = warped_grid_plate(offset=(1e9, -1e9, 1e9))
    a, b = reconstruct(near), reconstruct(far)
    np.testing.assert_array_equal(a.labels, b.labels)
    assert b.rmse == pytest.approx(a.rmse, abs=1e-3)


def test_duplicates_take_the_label_of_their_point(plate):
    points, labels, _ = plate
    corner = int(np.flatnonzero(labels == CORNER)[0])
    inner = int(np.flatnonzero(labels == INTERIOR)[0])
    doubled = np.vstack([points, points[corner] + 1e-6, points[inner]])
    result = reconstruct(doubled)
    assert result.duplicates_removed == 2
    assert result.labels[-2] == CORNER and result.labels[-1] == INTERIOR
    assert len(result.distances) == len(doubled)
    report = result.report()
    assert report["points"] == len(doubled) and report["duplicates_removed"] == 2
    assert len(report["labels"]) == len(report["index"]) == len(doubled)


def test_report_is_complete_and_json(plate_file):
    result = reconstruct(plate_file)
    report = json.loads(json.dumps(result.report(outputs=["x.step"])))
    for key in ("input", "points", "duplicates_removed", "units", "method", "labels", "index",
                "corners", "boundary", "surface", "outputs", "timings_s"):
        assert key in report
    for key in ("degree", "control_points", "rmse", "max_error", "p95_error", "iterations"):
        assert key in report["surface"]
    assert report["input"] == str(plate_file)
    assert set(report["labels"]) == {"interior", "boundary", "corner"}
    assert len(report["boundary"]) == 4
    assert [c[0] for c in report["boundary"]] == report["corners"]
    assert report["surface"]["control_points"][0] >= 4
    for step in ("read", "dedup", "index", "classify", "order", "fit", "total"):
        assert report["timings_s"][step] >= 0


def test_units_m_gives_mm(plate):
    points, _, _ = plate
    a = reconstruct(points)
    b = reconstruct(points / 1000.0, units="m")
    np.testing.assert_allclose(b.points, a.points, rtol=1e-12)
    assert b.rmse == pytest.approx(a.rmse, rel=1e-3, abs=1e-6)


def test_config_control_points_override(plate):
    points, _, _ = plate
    result = reconstruct(points, config=ReconConfig(n_ctrl=6))
    assert result.surface.poles.shape[:2] == (6, 6)


@pytest.mark.parametrize(
    ("points", "message"),
    [
        (np.zeros((3, 3)) + np.arange(3)[:, None], "at least 9 distinct points"),
        (np.zeros((40, 3)), "at least 9 distinct points"),
        (np.column_stack([np.arange(20.0), 2 * np.arange(20.0), np.zeros(20)]), "on a line"),
    ],
)
def test_unusable_clouds_are_refused(points, message):
    with pytest.raises(InputError, match=message):
        reconstruct(points)


def test_public_api():
    for name in ("reconstruct", "classify", "ReconConfig", "read_points", "ReconstructionResult",
                 "PlateReconError"):
        assert hasattr(plate_recon, name)


def test_eq4_control_points_are_capped(plate):
    points, _, _ = plate
    free = reconstruct(points)
    assert free.surface.poles.shape[0] > 6
    capped = reconstruct(points, config=ReconConfig(max_ctrl=6))
    assert capped.surface.poles.shape[:2] == (6, 6)
    assert ReconConfig().max_ctrl == 40  # a 20,000-point scan would otherwise get 140 x 140


def outline_plate(kind: str, spacing: float = 500.0):
    """Grid plates of other outlines on a gently curved surface, mm: an L-shaped plate (one
    concave corner) or a rectangle with a hole measured by 10 rim points. Returns (points,
    labels)."""
    xs, ys = np.arange(0, 8001, spacing), np.arange(0, 4001, spacing)
    x, y = (a.ravel() for a in np.meshgrid(xs, ys, indexing="ij"))
    labels = np.where((x == 0) | (x == 8000) | (y == 0) | (y == 4000), 1, 0)
    labels[((x == 0) | (x == 8000)) & ((y == 0) | (y == 4000))] = 2
    if kind == "L":
        keep = (x <= 4000) | (y <= 2000)
        x, y, labels = x[keep], y[keep], labels[keep]
        labels[((x == 4000) & (y >= 2000)) | ((x >= 4000) & (y == 2000))] = 1
        labels[((x == 4000) & (y == 4000)) | ((x == 8000) & (y == 2000))
               | ((x == 4000) & (y == 2000))] = 2
    else:
        keep = np.hypot(x - 4000, y - 2000) > 800
        x, y, labels = x[keep], y[keep], labels[keep]
        t = np.linspace(0, 2 * np.pi, 10, endpoint=False)
        x = np.r_[x, 4000 + 600 * np.cos(t)]
        y = np.r_[y, 2000 + 600 * np.sin(t)]
        labels = np.r_[labels, np.full(10, 3)]
    z = 300.0 * ((x - 4000) / 4000) ** 2 + 100.0 * (y / 4000)
    return np.c_[x + 51_000.0, y + 3_000.0, z - 1_500.0], labels.astype(np.int8)


def test_classify_an_l_shaped_plate_finds_six_corners_one_concave():
    points, labels = outline_plate("L")
    result = classify(points)
    np.testing.assert_array_equal(result.labels, labels)
    assert len(result.corners) == len(result.chains) == 6
    for a, b in zip(result.chains, result.chains[1:] + result.chains[:1]):
        assert a[-1] == b[0]
    report = result.report()
    assert len(report["boundary"]) == 6 and report["holes"] == []


def test_classify_a_plate_with_a_hole_labels_its_rim():
    points, labels = outline_plate("hole")
    result = classify(points)
    np.testing.assert_array_equal(result.labels, labels)
    assert len(result.corners) == 4 and len(result.holes) == 1
    assert sorted(result.holes[0].tolist()) == np.flatnonzero(labels == 3).tolist()
    report = result.report()
    assert [lab for lab in report["labels"] if lab == "hole"] == ["hole"] * 10
    assert report["holes"] == [[int(i) for i in result.holes[0]]]
    # a four-sided plate keeps four chains and an empty hole list
    assert len(report["corners"]) == 4 and len(report["boundary"]) == 4


def test_classify_can_be_told_the_corner_count():
    points, _ = outline_plate("L")
    assert len(classify(points, config=ReconConfig(n_corners=6)).corners) == 6
    assert len(classify(points, config=ReconConfig(n_corners=4)).corners) == 4


def test_reconstruct_an_l_shaped_plate_gives_a_trimmed_face_of_the_plate_area():
    points, _ = outline_plate("L")
    result = reconstruct(points)
    assert result.trimmed and len(result.corners) == 6
    assert result.status == "ok", result.reason
    # the true L: 8 x 4 m less a 4 x 2 m quarter, on a surface that rises at most 0.3 m
    assert abs(result.area / 24.0e6 - 1.0) < 0.01
    face = result.to_build123d()
    assert face.is_valid and len(face.inner_wires()) == 0
    assert len(face.outer_wire().edges()) == 6
    report = result.report()
    assert report["surface"]["kind"] == "trimmed" and len(report["boundary"]) == 6
    assert report["surface"]["area_mm2"] == pytest.approx(result.area, rel=1e-9)
    assert result.rmse < 0.05                              # the points lie on the surface


def test_reconstruct_a_plate_with_a_hole_keeps_the_hole_open():
    points, labels = outline_plate("hole")
    result = reconstruct(points)
    assert result.trimmed and len(result.holes) == 1
    assert result.status == "ok", result.reason
    face = result.to_build123d()
    assert face.is_valid and len(face.inner_wires()) == 1
    # area: the 8 x 4 m rectangle less the 10-gon hole of radius 600 mm (within 1 %)
    hole = 0.5 * 10 * 600.0 ** 2 * np.sin(2 * np.pi / 10)
    assert abs(result.area / (32.0e6 - hole) - 1.0) < 0.01
    # the hole's centre is not on the face
    from OCP.BRepClass import BRepClass_FaceClassifier
    from OCP.gp import gp_Pnt2d
    from OCP.TopAbs import TopAbs_OUT

    from plate_recon.fitting import surface_distances

    local = points[labels == 3].mean(axis=0) - result.origin
    _, uv = surface_distances(result.surface, local[None])
    inside = BRepClass_FaceClassifier(result.occ_face(), gp_Pnt2d(*uv[0]), 1e-6)
    assert inside.State() == TopAbs_OUT


def test_outline_option_picks_the_face_kind():
    points, _ = outline_plate("L")
    with pytest.raises(FitError, match="--outline auto or trimmed"):
        reconstruct(points, config=ReconConfig(outline="coons"))
    square, _, _ = warped_grid_plate()
    assert not reconstruct(square).trimmed
    forced = reconstruct(square, config=ReconConfig(outline="trimmed"))
    assert forced.trimmed and len(forced.corners) == 4 and forced.rmse < 0.1


@pytest.mark.parametrize("towards", [(0.0, 0.0, 1e6), (0.0, 0.0, -1e6)])
def test_normal_points_towards_the_named_point(towards):
    from plate_recon.fitting.orientation import plate_centre

    holed, _ = outline_plate("hole")
    square, _, _ = warped_grid_plate()
    for points in (holed, square):                       # a trimmed face and a Coons face
        result = reconstruct(points, config=ReconConfig(normal_towards=towards))
        assert result.status == "ok", result.reason

        centre, normal = plate_centre(result.surface)
        assert normal @ (np.asarray(towards) - (centre + result.origin)) > 0
        # the distances keep their meaning: positive on the side of the normal
        from plate_recon.fitting import surface_distances

        d, _ = surface_distances(result.surface, result.dedup.points - result.origin)
        np.testing.assert_allclose(d[result.dedup.inverse], result.distances, atol=1e-6)
L_CUT_TO_CONVEX = [[0, 0], [8000, 0], [8000, 1700], [5200, 1700], [5200, 3000], [0, 3000]]


@pytest.mark.parametrize("shift, turn", [((0, 0), 0), ((300, 200), 3), ((600, 600), 6)])
def test_classify_an_l_shaped_plate_whose_rim_cuts_to_the_convex_corner(shift, turn):
    # the Delaunay rim runs from the step's edge point (5850, 1700) straight to the convex
    # corner (5200, 3000), hiding the concave corner and the point half way up the step
    points, labels = lattice_outline_plate(L_CUT_TO_CONVEX, shift=shift, turn_deg=turn)
    result = classify(points)
    np.testing.assert_array_equal(result.labels, labels)
    assert len(result.corners) == 6


def test_a_long_plate_bent_further_than_it_is_wide_is_one_plate():
    # 14 m long, 2.2 m wide, bent 100 deg along its length round an 8 m radius: its sagitta
    # (3.1 m) exceeds its width, so the cloud's thinnest principal axis lies in the plate
    # (across it). Taken for the plate normal, the plate was seen edge-on: "not one plate".
    from plate_recon.checks.measures import normal_spread_deg
    from plate_recon.geometry.frames import principal_frame

    radius, length, width = 8000.0, 14000.0, 2200.0
    s, t = np.meshgrid(np.linspace(0.0, length, 26), np.linspace(0.0, width, 5), indexing="ij")
    ang = s.ravel() / radius - 0.5 * length / radius
    points = np.c_[radius * np.sin(ang), t.ravel(), radius * (1.0 - np.cos(ang))]
    _, axes, _ = principal_frame(points)
    assert abs(axes[2] @ [0.0, 0.0, 1.0]) == pytest.approx(1.0, abs=1e-6)   # the middle normal
    assert 40.0 < normal_spread_deg(points) < 50.0      # +-50 deg about it, not 90
    result = reconstruct(points)
    assert result.status == "ok" and len(result.corners) == 4 and not result.trimmed
    # every point of the face on the cylinder
    face = result.world_surface().evaluate(np.stack(np.meshgrid(np.linspace(0, 1, 9),
                                                                np.linspace(0, 1, 9)), -1).reshape(-1, 2))
    r = np.hypot(face[:, 0], radius - face[:, 2])
    assert np.max(np.abs(r - radius)) < 1.0


def test_a_chance_hole_that_the_face_cannot_have_names_the_file_and_the_way_out(capsys, tmp_path):
    # Held-out 56568542 outline-five-corner-008 (stop 39): a five-cornered plate without
    # holes, sampled unevenly; six points, one of them on the outline, ring an empty region
    # and are taken for a hole's rim, and a hole across the outline bounds no face.
    from pathlib import Path

    from plate_recon.cli import EXIT_ERROR, main

    path = Path(__file__).parent / "data" / "heldout_five_corner_chance_hole.csv"
    with pytest.raises(FitError) as failed:
        reconstruct(path)
    message = str(failed.value)
    assert message.startswith(f"{path}: hole 0 crosses the outline (rim points)")
    assert "read as a plate with 1 hole(s)" in message and "--holes N" in message
    told = reconstruct(path, config=ReconConfig(n_holes=0))
    assert told.status == "ok" and told.holes == () and len(told.corners) == 5
    # the user's own count is not second-guessed in the message
    with pytest.raises(FitError) as given:
        reconstruct(path, config=ReconConfig(n_holes=1))
    assert "--holes" not in str(given.value)
    step = tmp_path / "plate.step"
    assert main(["reconstruct", str(path), "-o", str(step)]) == EXIT_ERROR
    assert f"plate-recon: error: {path}: hole 0" in capsys.readouterr().err
    assert not step.exists()
