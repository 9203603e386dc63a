"""Pictures of a plate (plate_recon.plotting), rendered headless and checked pixel by pixel."""

from __future__ import annotations

import sys
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from plate_recon.dedup import remove_duplicates  # noqa: E402
from plate_recon.errors import PlateReconError  # noqa: E402
from plate_recon.geometry.bspline import clamped_uniform_knots, greville_abscissae  # noqa: E402
from plate_recon.geometry.frames import plate_frame  # noqa: E402
from plate_recon.labels import BOUNDARY, CORNER, INTERIOR  # noqa: E402
from plate_recon.ordering import boundary_chains  # noqa: E402
from plate_recon.pipeline import Classification, ReconstructionResult  # noqa: E402
from plate_recon.plotting import (  # noqa: E402
    CHAIN_COLORS,
    CORNER_COLOR,
    HOLE_LIKE_COLOR,
    plate_drawing,
    plot_plate,
    surface_outline,
)

OFFSET = np.array([52_000.0, 3_000.0, 1_500.0])  # ship coordinates, mm


def _shape(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """A gently curved 3000 x 2000 mm plate, (..., 3) mm at ship coordinates."""
    return np.stack([3000 * u + 150 * v, 2000 * v + 80 * u**2, 60 * np.sin(np.pi * u) + 30 * v],
                    axis=-1) + OFFSET


def make_result(*, surface: bool = True) -> Classification:
    """A hand-made result of an 11 x 8 grid plate (one duplicate point), as the pipeline builds it."""
    u, v = np.meshgrid(np.linspace(0, 1, 11), np.linspace(0, 1, 8), indexing="ij")
    points = _shape(u, v).reshape(-1, 3)
    on_u, on_v = (u == 0) | (u == 1), (v == 0) | (v == 1)
    index_grid = np.where(on_u & on_v, 0.25, np.where(on_u | on_v, 0.5, 1.0)).ravel()
    points = np.vstack([points, points[5]])  # a duplicate of an edge point
    dedup = remove_duplicates(points)
    origin = np.round(dedup.points.mean(axis=0))
    local = dedup.points - origin
    index_u = index_grid[dedup.kept]
    boundary_u = index_u < 1.0
    ordering = boundary_chains(local, index_u, boundary_u)
    labels_u = np.where(boundary_u, BOUNDARY, INTERIOR).astype(np.int8)
    labels_u[ordering.corners] = CORNER
    kept = dedup.kept
    fields = dict(
        points=points, labels=labels_u[dedup.inverse], index=index_u[dedup.inverse],
        corners=kept[ordering.corners], chains=tuple(kept[c] for c in ordering.chains),
        dedup=dedup, ordering=ordering, origin=origin, method="index", source="/data/P12.xyz",
    )
    if not surface:
        return Classification(**fields)
    ku, kv = clamped_uniform_knots(6), clamped_uniform_knots(5)
    gu, gv = np.meshgrid(greville_abscissae(ku), greville_abscissae(kv), indexing="ij")
    fit = SimpleNamespace(poles=_shape(gu, gv) - origin, knots_u=ku, knots_v=kv, degree=3)
    distances = 0.8 * np.sin(7 * points[:, 0] / 3000) * np.cos(5 * points[:, 1] / 2000)
    return ReconstructionResult(**fields, surface=fit, distances=distances)


def _rgb(hex_color: str) -> np.ndarray:
    return np.array([int(hex_color[i:i + 2], 16) for i in (1, 3, 5)], dtype=float)


def _image(path) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGB"), dtype=float)


def _colour_near(img: np.ndarray, xy: np.ndarray, color: str, *, radius: int = 2,
                 tol: float = 40.0) -> bool:
    x, y = int(round(xy[0])), int(round(xy[1]))
    patch = img[y - radius:y + radius + 1, x - radius:x + radius + 1].reshape(-1, 3)
    return bool((np.linalg.norm(patch - _rgb(color), axis=1) < tol).any())


@pytest.fixture(scope="module")
def reconstruction():
    return make_result()


@pytest.fixture(scope="module")
def picture(reconstruction, tmp_path_factory):
    path = tmp_path_factory.mktemp("plot") / "P12.png"
    return plot_plate(reconstruction, path), _image(path)


def test_writes_png_of_the_reported_size(picture):
    info, img = picture
    assert info.path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert info.panels == 2
    assert info.size_px == (1500, 650)
    assert img.shape == (650, 1500, 3)
    assert not list(info.path.parent.glob(".*.part"))  # atomic write left no temporary file


def test_corner_markers_land_on_the_corners(picture, reconstruction):
    info, img = picture
    # Expected pixels from the corners' own plane coordinates and the axes box, independent
    # of matplotlib's transform.
    centroid, frame = plate_frame(reconstruction.dedup.points)
    plane = (reconstruction.points[reconstruction.corners] - centroid) @ frame[:2].T
    np.testing.assert_allclose(info.corner_plane, plane, atol=1e-9)
    left, top, right, bottom = info.axes_px
    (x0, x1), (y0, y1) = info.xlim, info.ylim
    expected = np.column_stack([left + (plane[:, 0] - x0) / (x1 - x0) * (right - left),
                                bottom - (plane[:, 1] - y0) / (y1 - y0) * (bottom - top)])
    np.testing.assert_allclose(info.corner_pixels, expected, atol=1.0)
    # The grid's corners are the plate's corners: lower left first, counter-clockwise.
    assert plane[0, 0] < 0 and plane[0, 1] < 0 and plane[2, 0] > 0 and plane[2, 1] > 0
    for xy in info.corner_pixels:
        assert _colour_near(img, xy, CORNER_COLOR, radius=1, tol=30)
    # ... and nowhere else: a point in the middle of the plate is not a corner colour.
    centre = expected.mean(axis=0)
    assert not _colour_near(img, centre, CORNER_COLOR, radius=3)


def test_each_chain_has_its_own_colour(picture, reconstruction):
    info, img = picture
    assert len(set(CHAIN_COLORS)) == 4 and CORNER_COLOR not in CHAIN_COLORS
    centroid, frame = plate_frame(reconstruction.dedup.points)
    left, top, right, bottom = info.axes_px
    (x0, x1), (y0, y1) = info.xlim, info.ylim
    for i, chain in enumerate(reconstruction.chains):
        xy = (reconstruction.points[chain] - centroid) @ frame[:2].T
        # Between the first two points of the chain (markers are at the points, the
        # direction arrow at the chain's middle).
        mid = 0.5 * (xy[0] + xy[1]) if len(xy) > 3 else 0.75 * xy[0] + 0.25 * xy[1]
        px = np.array([left + (mid[0] - x0) / (x1 - x0) * (right - left),
                       bottom - (mid[1] - y0) / (y1 - y0) * (bottom - top)])
        assert _colour_near(img, px, CHAIN_COLORS[i], radius=3), f"chain {i}"
        for j in set(range(4)) - {i}:
            assert not _colour_near(img, px, CHAIN_COLORS[j], radius=3), f"chain {i} vs {j}"


def test_deviation_panel_uses_a_symmetric_diverging_map(picture, reconstruction):
    info, img = picture
    d = reconstruction.distances
    assert info.rmse == pytest.approx(np.sqrt(np.mean(d**2)))
    assert info.max_error == pytest.approx(np.abs(d).max())
    right_half = img[:, 760:]
    red = (right_half[..., 0] > 150) & (right_half[..., 2] < 110)
    blue = (right_half[..., 2] > 150) & (right_half[..., 0] < 110)
    assert red.sum() > 200 and blue.sum() > 200  # both signs shown, in red and in blue


def test_outline_follows_the_surface_edges(reconstruction):
    outline = surface_outline(reconstruction.surface) + reconstruction.origin
    assert outline.shape == (801, 3)
    np.testing.assert_allclose(outline[0], outline[-1])
    # Clamped B-spline: the outline passes through the control net's corners, which are the
    # plate's corners (the Greville net interpolates the shape at the parameter corners).
    np.testing.assert_allclose(outline[[0, 200, 400, 600]],
                               _shape(np.array([0.0, 1, 1, 0]), np.array([0.0, 0, 1, 1])),
                               atol=1e-9)


def test_classification_gets_one_panel(tmp_path):
    info = plot_plate(make_result(surface=False), tmp_path / "c.png", title="P12 labels")
    assert info.panels == 1 and info.size_px == (800, 650)
    assert info.rmse is None
    img = _image(tmp_path / "c.png")
    assert img.shape == (650, 800, 3)
    for xy in info.corner_pixels:
        assert _colour_near(img, xy, CORNER_COLOR, radius=1, tol=30)


def test_missing_matplotlib_names_the_extra(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)
    with pytest.raises(PlateReconError, match=r"pip install plate-recon\[plot\]"):
        plot_plate(make_result(surface=False), tmp_path / "x.png")
    assert not (tmp_path / "x.png").exists()


def _batch_outputs(tmp_path, monkeypatch, result):
    """What a batch run leaves for one plate: input file, JSON report, a face file."""
    import json

    import cad_export
    from plate_recon.fitting import occ_face

    src = tmp_path / "P12.xyz"
    src.write_text("\n".join(" ".join(f"{c:.6f}" for c in p) for p in result.points))
    report = Classification.report(result)
    report.update(input=str(src), surface={"rmse": 0.1, "max_error": 0.2},
                  outputs=[str(tmp_path / "P12.step")])
    (tmp_path / "P12.json").write_text(json.dumps(report))
    world = SimpleNamespace(poles=result.surface.poles + result.origin,
                            knots_u=result.surface.knots_u, knots_v=result.surface.knots_v,
                            degree=3)
    read = []
    # The face cad_export.read_faces would read back from P12.step (written by the batch).
    monkeypatch.setattr(cad_export, "read_faces", lambda path: read.append(path) or
                        [occ_face(world)], raising=False)
    return read


def test_batch_pictures_from_the_written_outputs(tmp_path, monkeypatch, reconstruction):
    from plate_recon.plotting import draw_plate, drawing_from_report, plot_batch

    read = _batch_outputs(tmp_path, monkeypatch, reconstruction)
    (tmp_path / "failed.json").write_text('{"status": "failed", "error": "empty file"}')
    assert plot_batch(tmp_path) == {}
    assert read == [tmp_path / "P12.step"]
    assert (tmp_path / "P12.png").exists() and not (tmp_path / "failed.png").exists()
    assert plot_batch(tmp_path) == {} and len(read) == 1  # up to date: not redrawn
    drawing = drawing_from_report(tmp_path / "P12.json")
    np.testing.assert_array_equal(drawing.labels, reconstruction.labels)
    # The face interpolates the plate's corners: distance 0 there, outline through them.
    np.testing.assert_allclose(drawing.distances[reconstruction.corners], 0.0, atol=1e-6)
    corners = drawing.plane[reconstruction.corners]
    np.testing.assert_allclose(drawing.outline[[0, 200, 400, 600]], corners, atol=1e-6)
    assert np.abs(drawing.distances).max() < 25.0  # the Greville net of a gently curved plate
    info = draw_plate(drawing, tmp_path / "again.png", dpi=72)
    assert info.size_px == (1080, 468)
    img = _image(tmp_path / "again.png")
    for xy in info.corner_pixels:
        assert _colour_near(img, xy, CORNER_COLOR, radius=1, tol=30)


def test_batch_picture_failure_costs_one_plate(tmp_path, monkeypatch, reconstruction):
    from plate_recon.plotting import plot_batch

    _batch_outputs(tmp_path, monkeypatch, reconstruction)
    (tmp_path / "P12.xyz").write_text("1 2 3\n4 5 6\n7 8 10\n1 1 1\n")  # changed since the run
    failures = plot_batch(tmp_path)
    assert list(failures) == ["P12"] and "the file changed" in failures["P12"]
    assert not (tmp_path / "P12.png").exists()


def _scene_data(path) -> dict:
    import json
    import re

    text = path.read_text(encoding="utf-8")
    assert "http" not in text and "<canvas" in text
    match = re.search(r'<script id="scene" type="application/json">(.*?)</script>', text, re.S)
    return json.loads(match.group(1))


def test_view_html_holds_points_and_surface(tmp_path, reconstruction):
    from plate_recon.viewer import ISO_LINES, ISO_SAMPLES, scene_from_result, write_view_html

    scene = scene_from_result(reconstruction)
    data = _scene_data(write_view_html(scene, tmp_path / "v.html"))
    n = len(reconstruction.points)
    assert len(data["points"]) == n and data["labels"] == [int(v) for v in reconstruction.labels]
    assert np.array(data["lines"]).shape == (2 * ISO_LINES, ISO_SAMPLES, 3)
    assert data["dlim"] == pytest.approx(np.abs(reconstruction.distances).max())
    # Coordinates are relative to the centre: corner 0 of the surface is the plate's corner.
    corner = np.array(data["lines"])[0, 0] + data["centre"]
    np.testing.assert_allclose(corner, _shape(np.array(0.0), np.array(0.0)), atol=1e-2)


def test_view_of_a_face_file(tmp_path, monkeypatch, reconstruction):
    from plate_recon.viewer import view

    _batch_outputs(tmp_path, monkeypatch, reconstruction)
    out = view(tmp_path / "P12.step")
    assert out == tmp_path / "P12_view.html"
    data = _scene_data(out)
    assert data["points"] == [] and len(data["lines"]) == 22


def test_cli_classify_plot(tmp_path, capsys):
    from plate_recon.cli import main

    src = tmp_path / "P12.xyz"
    points = make_result(surface=False).points[:-1]
    src.write_text("\n".join(" ".join(f"{c:.6f}" for c in p) for p in points))
    assert main(["classify", str(src), "--report", str(tmp_path / "r.json"),
                 "--plot", str(tmp_path / "P12.png")]) == 0
    img = _image(tmp_path / "P12.png")
    assert img.shape == (650, 800, 3)
    assert "P12.png" in capsys.readouterr().err


def test_a_hole_like_ring_is_drawn_for_the_user_to_count(tmp_path):
    # The bundled held-out plate whose hawse pipe the classifier misses (29154759
    # outline-holes-001): its ring is drawn in its own colour; told the plate has two holes, it
    # is a hole instead.
    from pathlib import Path

    from plate_recon.config import ReconConfig
    from plate_recon.io import read_points
    from plate_recon.pipeline import reconstruct

    path = Path(__file__).parent / "data" / "heldout_hawse_uneven.csv"
    rim = sorted(int(i) for i in read_points(path).meta["holes"].split(";")[1].split(","))
    result = reconstruct(path)
    drawing = plate_drawing(result)
    (ring,) = drawing.hole_like
    assert sorted(ring.tolist()) == rim and len(drawing.holes) == 1
    info = plot_plate(result, tmp_path / "p.png")
    img = _image(info.path)
    left, top, right, bottom = info.axes_px
    (x0, x1), (y0, y1) = info.xlim, info.ylim
    xy = drawing.plane[ring]
    mid = 0.5 * (xy[0] + xy[1])
    px = np.array([left + (mid[0] - x0) / (x1 - x0) * (right - left),
                   bottom - (mid[1] - y0) / (y1 - y0) * (bottom - top)])
    assert _colour_near(img, px, HOLE_LIKE_COLOR, radius=3)
    counted = plate_drawing(reconstruct(path, config=ReconConfig(n_holes=2)))
    assert counted.hole_like == () and len(counted.holes) == 2


def test_a_notch_like_cell_is_drawn(tmp_path):
    # The bundled dev plate whose edge cell a notch 1.03 spacings wide would draw too (8080
    # hard-sparse-006): the cell, left closed, is drawn as a dashed line from mouth corner to
    # mouth corner through the two interior points, in the hole-like colour.
    from pathlib import Path

    from plate_recon.pipeline import reconstruct

    result = reconstruct(Path(__file__).parent / "data" / "dev_false_notch.csv")
    drawing = plate_drawing(result)
    (cell,) = drawing.notch_like
    assert sorted(cell[1:3].tolist()) == [4, 38] and np.all(result.labels[cell[1:3]] == 0)
    info = plot_plate(result, tmp_path / "p.png")
    img = _image(info.path)
    left, top, right, bottom = info.axes_px
    (x0, x1), (y0, y1) = info.xlim, info.ylim
    xy = drawing.plane[cell]
    for mid in (0.5 * (xy[0] + xy[1]), 0.5 * (xy[2] + xy[3])):   # the two sides of the notch
        px = np.array([left + (mid[0] - x0) / (x1 - x0) * (right - left),
                       bottom - (mid[1] - y0) / (y1 - y0) * (bottom - top)])
        assert _colour_near(img, px, HOLE_LIKE_COLOR, radius=4)


def test_batch_pictures_show_hole_like_rings_and_notch_like_cells(tmp_path):
    # Two bundled plates in review for a ring or a cell the user may know better: the
    # reports carry them (input indices), and the batch pictures, drawn from the reports, show
    # them as the in-process pictures do.
    import io
    import json
    import shutil
    from pathlib import Path

    from plate_recon.batch import run_batch
    from plate_recon.pipeline import reconstruct
    from plate_recon.plotting import drawing_from_report

    data = Path(__file__).parent / "data"
    folder = tmp_path / "in"
    folder.mkdir()
    for name in ("heldout_hawse_uneven.csv", "dev_false_notch.csv"):
        shutil.copy(data / name, folder / name)
    out = tmp_path / "out"
    summary = run_batch(folder, out, workers=1, stream=io.StringIO())
    assert [o.status for o in summary.outcomes] == ["review", "review"]
    for name, key, field in (("heldout_hawse_uneven", "hole_like", "hole_like"),
                             ("dev_false_notch", "notch_like", "notch_like")):
        in_process = getattr(plate_drawing(reconstruct(folder / f"{name}.csv")), field)
        report = json.loads((out / f"{name}.json").read_text())
        assert [list(x) for x in in_process] == report[key] and len(report[key]) == 1
        drawn = getattr(drawing_from_report(out / f"{name}.json"), field)
        assert [x.tolist() for x in drawn] == report[key]
    assert json.loads((out / "dev_false_notch.json").read_text())["hole_like"] == []
