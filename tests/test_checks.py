"""Self-checks and plate statuses (plate_recon.checks, issue 11): ok / review / failed."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import warped_grid_plate

from plate_recon import classifiers
from plate_recon.batch import read_summary, run_batch
from plate_recon.checks import FAILED, OK, REVIEW, check_face, cloud_checks, status_of
from plate_recon.checks.base import Check
from plate_recon.checks.cloud import single_cloud
from plate_recon.checks.face import edges_between_points, face_shape, sampling
from plate_recon.checks.limits import (
    BEND_FRACTION,
    CLOUD_GAP_RATIO,
    CURVATURE_CHANGE_FRACTION,
    ONE_ROW_BAND,
    ONE_ROW_BEND_FRACTION,
)
from plate_recon.checks.measures import (
    bend_between_points,
    cloud_gap,
    curvature_change,
    inside_margins,
    normal_spread_deg,
    one_row_across,
)
from plate_recon.cli import EXIT_ERROR, EXIT_OK, EXIT_REVIEW, main
from plate_recon.config import ReconConfig
from plate_recon.errors import CheckError, ClassificationError
from plate_recon.fitting import surface_distances
from plate_recon.io import read_points
from plate_recon.labels import HOLE
from plate_recon.pipeline import _evidence, classify, reconstruct

SAMPLE = Path(__file__).resolve().parent / "data" / "kcs_bilge_plate.csv"


def kcs() -> np.ndarray:
    return read_points(SAMPLE).points


def sphere(n: int = 300, radius: float = 1500.0) -> np.ndarray:
    v = np.random.default_rng(0).normal(size=(n, 3))
    return radius * v / np.linalg.norm(v, axis=1, keepdims=True) + [50000.0, 2000.0, -8000.0]


def xyz_file(path: Path, points: np.ndarray) -> Path:
    path.write_text("".join(f"{x:.4f} {y:.4f} {z:.4f}\n" for x, y, z in points))
    return path


# ------------------------------------------------------------------------------- statuses


def test_status_of_composes_the_checks():
    ok = Check("a", 1.0, 2.0, True, "fine")
    review = Check("b", 3.0, 2.0, False, "doubt")
    failed = Check("c", 9.0, 6.0, False, "not one plate", on_fail=FAILED)
    assert status_of([ok]) == OK and status_of([ok, review]) == REVIEW
    assert status_of([review, failed]) == FAILED
    assert review.report() == {"name": "b", "value": 3.0, "limit": 2.0, "unit": "mm",
                               "passed": False, "message": "doubt"}
    # a check that names where one point more would settle it reports the place (ship mm)
    placed = Check("b", 3.0, 2.0, False, "doubt", where=(81168.436, 2945.3281, -10298.35))
    assert placed.report()["measure_at"] == [81168.4, 2945.3, -10298.4]


def test_a_good_plate_is_ok_and_reports_every_check(tmp_path):
    result = reconstruct(kcs())
    assert result.status == OK and result.reason == "" and result.repairs == ()
    names = [c.name for c in result.checks]
    assert names == ["single_cloud", "one_sided", "interior_inside", "points_rms", "points_max",
                     "between_points", "sampling", "edges_between_points", "edge_sampling",
                     "edge_error", "bare_edges", "rim_loop", "corner_angles", "bare_notches",
                     "shallow_notches", "hole_like_rings", "face_folds", "face_turn"]
    assert all(c.passed for c in result.checks)
    report = result.report()
    assert report["status"] == "ok" and report["reason"] == ""
    assert [c["name"] for c in report["checks"]] == names
    assert all({"value", "limit", "unit", "passed", "message"} <= set(c) for c in report["checks"])
    json.dumps(report)  # JSON-ready (no NaN or numpy scalars)
    assert "checks" in result.timings_s


def test_a_hole_ring_labelled_interior_puts_the_face_to_review(monkeypatch):
    # An independent-generator dev plate (lab.fieldplates, seed 8080, outline-holes-004): a
    # sea chest found as a hole, and a small cut-out ringed by 8 points 0.66 spacings apart
    # that no hole rule took before stop 34 (a grown ring 1.33 medians even); its face spans
    # the small hole (reported ok before stop 28). The ring is reported hole-like, and the face
    # is to review. Since stop 34 the convex close-ring rule takes it for a hole
    # (test_triangulation); here the rules as they were, for the check.
    from plate_recon.geometry import triangulation

    monkeypatch.setattr(triangulation, "_convex_close_ring", lambda ring: False)
    path = Path(__file__).parent / "data" / "dev_holes_missed_ring.csv"
    rims = [sorted(int(i) for i in h.split(",")) for h in read_points(path).meta["holes"].split(";")]
    result = reconstruct(path)
    assert [sorted(h.tolist()) for h in result.holes] == [rims[0]]
    ring = next(c for c in result.checks if c.name == "hole_like_rings")
    assert not ring.passed and ring.value == pytest.approx(0.66, abs=0.01)
    assert result.status == REVIEW and "hole_like_rings" in result.reason
    assert "8 points" in ring.message and "--holes N" in ring.message
    # the ring's points are the small hole's rim, all labelled interior
    (like,) = result.hole_like_rings
    kept = result.dedup.kept
    assert sorted(kept[like.loop].tolist()) == rims[1]
    assert np.all(result.labels[rims[1]] == 0)



def test_a_sea_chest_ringed_as_closely_as_a_sparse_plate_puts_the_face_to_review():
    # The held-out plate of test_triangulation's sea-chest-at-its-neck test (seed 22912605,
    # outline-holes-001): reported ok before, the face across the sea chest 543 mm off. Its
    # ring, 16 points 0.86 spacings apart round a region 1.9 spacings broad, is hole-like with
    # the broad ring's limit (one spacing), and the face is to review.
    path = Path(__file__).parent / "data" / "heldout_sea_chest_sparse.csv"
    result = reconstruct(path)
    ring = next(c for c in result.checks if c.name == "hole_like_rings")
    assert not ring.passed and ring.value == pytest.approx(0.86, abs=0.01) and ring.limit == 1.0
    assert "16 points" in ring.message and "--holes N" in ring.message
    assert result.status == REVIEW and "hole_like_rings" in result.reason
    holed = reconstruct(path, config=ReconConfig(n_holes=1))
    assert holed.status == OK and len(holed.holes) == 1 and len(holed.holes[0]) == 16


def test_an_oblong_sea_chest_beside_a_plate_point_puts_the_face_to_review():
    # The held-out plate of test_triangulation's oblong sea-chest test (seed 50990195,
    # outline-holes-004): reported ok at stop 37, the face across the sea chest 430 mm off
    # while 0.0003 mm RMS from the true plate elsewhere. Its ring is hole-like with the broad
    # ring's limit; told the plate has a hole, the face is trimmed by it and ok.
    path = Path(__file__).parent / "data" / "heldout_sea_chest_oblong.csv"
    result = reconstruct(path)
    ring = next(c for c in result.checks if c.name == "hole_like_rings")
    assert not ring.passed and ring.value == pytest.approx(0.78, abs=0.01) and ring.limit == 1.0
    assert "16 points" in ring.message
    assert result.status == REVIEW and result.reason.startswith("hole_like_rings")
    holed = reconstruct(path, config=ReconConfig(n_holes=1))
    assert holed.status == OK and len(holed.holes) == 1 and len(holed.holes[0]) == 16

def test_a_hawse_pipe_ringed_unevenly_puts_the_face_to_review():
    # The held-out plate of test_triangulation's hawse-pipe test (seed 29154759,
    # outline-holes-001): reported ok before, the face across the hawse pipe 214 mm off. Its
    # 6-point ring is hole-like at the small ring's limit (0.64 spacings); told the plate has
    # two holes, the face is trimmed by both and ok.
    path = Path(__file__).parent / "data" / "heldout_hawse_uneven.csv"
    result = reconstruct(path)
    ring = next(c for c in result.checks if c.name == "hole_like_rings")
    assert not ring.passed and ring.value == pytest.approx(0.58, abs=0.01)
    assert result.status == REVIEW and "hole_like_rings" in result.reason
    assert len(result.holes) == 1
    holed = reconstruct(path, config=ReconConfig(n_holes=2))
    assert holed.status == OK and sorted(len(h) for h in holed.holes) == [6, 6]


def test_the_user_can_say_how_many_holes_the_plate_has(tmp_path):
    # The plate above: told it has two holes, the hole-like ring is the second hole's rim, the
    # face is trimmed by both and ok; told it has none, both are covered, by the user's word.
    path = Path(__file__).parent / "data" / "dev_holes_missed_ring.csv"
    rims = sorted(sorted(int(i) for i in h.split(","))
                  for h in read_points(path).meta["holes"].split(";"))
    two = reconstruct(path, config=ReconConfig(n_holes=2))
    assert sorted(sorted(h.tolist()) for h in two.holes) == rims
    assert two.status == OK and two.hole_like_rings == () and two.trimmed
    assert np.all(two.labels[np.concatenate([np.array(r) for r in rims])] == HOLE)
    from plate_recon.fitting.occ_trimmed import wire_counts

    assert wire_counts(two.occ_face()) == (1, 2)
    # whichever classifier labels the rest (pointnet-topo finds neither hole by itself)
    assert len(classify(path, method="pointnet-topo").holes) == 0
    assert len(classify(path, method="pointnet-topo", config=ReconConfig(n_holes=2)).holes) == 2
    none = reconstruct(path, config=ReconConfig(n_holes=0))
    assert none.holes == () and none.hole_like_rings == () and not none.trimmed
    with pytest.raises(ClassificationError, match=f"{path}: the plate is said to have 3 hole"):
        reconstruct(path, config=ReconConfig(n_holes=3))


def test_a_six_point_chance_ring_needs_a_closer_ring(monkeypatch):
    # A held-out plate of the independent generator (seed 17320508, analytic-concave-003, read
    # at stop 28): no hole, but six interior points ring an empty region 0.72 spacings apart,
    # even, round and convex, and at the 8-point limit (0.75) the right face went to review.
    # Six points fall into such a ring by chance far more often than eight: they must be
    # closer (HOLE_LIKE_SMALL_RING_SPACING).
    import plate_recon.geometry.triangulation as tri

    path = Path(__file__).parent / "data" / "heldout_chance_ring6.csv"
    result = reconstruct(path)
    ring = next(c for c in result.checks if c.name == "hole_like_rings")
    assert ring.passed and ring.value == 0.0 and result.hole_like_rings == ()
    assert result.status == OK
    monkeypatch.setattr(tri, "HOLE_LIKE_SMALL_RING_SPACING", tri.HOLE_LIKE_RING_SPACING)
    before = reconstruct(path)
    (like,) = before.hole_like_rings
    assert len(like.loop) == 6 and like.density == pytest.approx(0.715, abs=0.005)
    assert before.status == REVIEW and "hole_like_rings" in before.reason


def test_self_checks_off_gives_no_checks():
    result = reconstruct(kcs(), config=ReconConfig(self_checks=False))
    assert result.status == OK and result.checks == ()


# ------------------------------------------------------------------ not one plate: failed


@pytest.mark.parametrize(("cloud", "check", "words"), [
    ("two plates", "single_cloud", "two plates in one file"),
    ("sphere", "one_sided", "do not lie on one plate seen from one side"),
    ("random cloud", "one_sided", "do not lie on one plate seen from one side"),
])
def test_a_cloud_that_is_not_one_plate_fails_by_name(tmp_path, cloud, check, words):
    rng = np.random.default_rng(4)
    points = {"two plates": np.vstack([kcs(), kcs() + [0.0, 60000.0, 0.0]]),
              "sphere": sphere(),
              "random cloud": rng.uniform(0, 3000, (200, 3)) + [50000.0, 2000.0, -8000.0]}[cloud]
    f = xyz_file(tmp_path / "cloud.xyz", points)
    with pytest.raises(CheckError) as err:
        reconstruct(f)
    assert str(f) in str(err.value) and words in str(err.value)
    assert [c.name for c in err.value.checks if not c.passed] == [check]
    # The command line writes nothing and exits 1, naming the file and the reason.
    out = tmp_path / "o.step"
    assert main(["reconstruct", str(f), "-o", str(out), "--report", str(tmp_path / "r.json")]) \
        == EXIT_ERROR
    assert not out.exists() and not (tmp_path / "r.json").exists()
    assert main(["classify", str(f)]) == EXIT_ERROR


def test_a_corner_far_from_the_measuring_lines_is_one_plate():
    """A plate measured along eight lines 626 mm apart, every 205 mm along them, with four points at
    a corner 1.25 m from the nearest line (lab.fieldplates rows-oblique plates leave such a
    corner): the gap is 6 times the median link, but 4 times the spacing of an even
    measurement of the plate's area, so the file is one cloud."""
    lines = [(x, y, 0.0) for x in np.arange(0.0, 4400.0, 626.0) for y in np.arange(0.0, 2000.0, 205.0)]
    corner = [(-1250.0 - 200.0 * i, 1025.0 + 100.0 * (i % 2), 0.0) for i in range(4)]
    points = np.array(lines + corner)
    gap, ratio, smaller = cloud_gap(points - points.mean(axis=0))
    assert gap == pytest.approx(1250.0) and smaller == 4
    assert gap / 205.0 > CLOUD_GAP_RATIO > ratio == pytest.approx(1250.0 / np.sqrt(
        4382.0 * 1845.0 / len(lines)), rel=1e-6)
    assert single_cloud(points).passed


def test_cloud_measures():
    two = np.vstack([kcs(), kcs() + [0.0, 60000.0, 0.0]])
    gap, ratio, smaller = cloud_gap(two - two.mean(axis=0))
    assert smaller == len(kcs()) and gap > 50000 and ratio > 50
    assert cloud_gap(kcs() - kcs().mean(axis=0))[1] < 3
    assert normal_spread_deg(sphere()) > 80 and normal_spread_deg(kcs()) < 30
    assert all(c.passed for c in cloud_checks(kcs() - kcs().mean(axis=0)))


# ---------------------------------------------------------------- a face that may be wrong


def _missing_boundary_point(monkeypatch, which):
    """Make the classifier miss boundary points: ``which(points, is_boundary)`` -> indices."""
    original = classifiers.classify_boundary

    def leaky(points, index, **kw):
        b = np.asarray(original(points, index, **kw)).copy()
        b[which(points, b)] = False
        return b

    monkeypatch.setattr(classifiers, "classify_boundary", leaky)


def test_boundary_point_labelled_interior_is_relabelled_and_refitted(monkeypatch):
    points, labels, _ = warped_grid_plate()
    # An edge point in the middle of a straight edge: it lies on the face's edge.
    edge = np.flatnonzero(labels == 1)
    target = edge[np.argmin(np.abs(points[edge, 0] - points[:, 0].min()) +
                            np.abs(points[edge, 1] - np.median(points[:, 1])))]

    def nearest_to_target(local, b):
        d = np.linalg.norm(local - (points[target] - points.mean(axis=0)), axis=1)
        return [int(np.argmin(d))]

    _missing_boundary_point(monkeypatch, nearest_to_target)
    result = reconstruct(points - points.mean(axis=0))
    assert result.labels[target] != 0                      # relabelled boundary
    assert result.repairs and "relabelled boundary" in result.repairs[0]
    assert result.status == OK
    # Without the repair the same plate is put to review by interior_inside.
    cls_result = reconstruct(points - points.mean(axis=0), config=ReconConfig(self_checks=False))
    assert cls_result.labels[target] == 0
    ev = _evidence(cls_result, cls_result.surface,
                   cls_result.distances[cls_result.dedup.kept])
    verdict = check_face(None, ev, config=ReconConfig())
    inside = next(c for c in verdict.checks if c.name == "interior_inside")
    assert not inside.passed and "boundary point labelled interior" in inside.message
    assert inside.value < inside.limit


def test_inside_margins_are_signed():
    result = reconstruct(kcs() - kcs().mean(axis=0), config=ReconConfig(self_checks=False))
    fit = result.surface
    inside = fit.evaluate(np.array([[0.5, 0.5], [0.1, 0.5]]))
    m = inside_margins(fit, inside)
    assert m[0] > m[1] > 100
    # A point 200 mm beyond the v = 0 edge, in the tangent plane.
    d = fit.evaluate(np.array([[0.5, 0.0]]))[0]
    tangent = fit.evaluate(np.array([[0.5, 0.001]]))[0] - d
    beyond = d - 200.0 * tangent / np.linalg.norm(tangent)
    assert inside_margins(fit, beyond[None])[0] == pytest.approx(-200.0, rel=0.05)
    with pytest.raises(TypeError, match="no inside test"):
        inside_margins(object(), inside)


def _with_poles(result, poles):
    """The evidence of ``result`` with its face's control net replaced (distances redone)."""
    fit = replace(result.surface, poles=poles)
    local = result.dedup.points - result.origin
    d, uv = surface_distances(fit, fit.points)
    fit = replace(fit, distances=d, uv=uv)
    dist = surface_distances(fit, local)[0]
    return _evidence(result, fit, dist)


def test_an_edge_bulging_between_its_points_is_seen():
    result = reconstruct(kcs(), config=ReconConfig(self_checks=False))
    poles = result.surface.poles.copy()
    mid = poles.shape[0] // 2
    # Push the v = 0 edge's middle control point 60 mm outward within the plate.
    outward = poles[mid, 0] - poles[mid, 1]
    poles[mid, 0] += 60.0 * outward / np.linalg.norm(outward)
    bulged = edges_between_points(_with_poles(result, poles), 0.0, ReconConfig())
    assert not bulged.passed and bulged.value > 10.0 and "edge 1" in bulged.message
    assert edges_between_points(_with_poles(result, result.surface.poles), 0.0, ReconConfig()).passed


def test_a_folded_face_is_seen():
    result = reconstruct(kcs(), config=ReconConfig(self_checks=False))
    poles = result.surface.poles.copy()
    poles[:, -2:] = poles[:, -2:][:, ::-1]          # the last two rows swapped: a fold
    fold, _ = face_shape(_with_poles(result, poles))
    assert not fold.passed and fold.value < 0 and "folds" in fold.message


def _bezier_height(heights: list[float], size: float = 1000.0) -> SimpleNamespace:
    """A bicubic Bezier patch over ``size x size`` mm whose height along x has the Bernstein
    coefficients ``heights`` (mm) and does not vary along y."""
    t = np.linspace(0.0, 1.0, 4)
    poles = np.stack(np.meshgrid(size * t, size * t, indexing="ij"), axis=-1)
    poles = np.concatenate([poles, np.broadcast_to(np.asarray(heights)[:, None, None],
                                                   (4, 4, 1))], axis=-1)
    knots = np.r_[np.zeros(4), np.ones(4)]
    return SimpleNamespace(poles=poles, knots_u=knots, knots_v=knots)


def test_curvature_change_is_the_third_derivative_of_a_shallow_face():
    # z = a x^3 over a 1 m square (a = 1e-9 / mm^2, slopes under 0.3 %): the curvature
    # 6 a x changes by 6 a per mm everywhere.
    cubic = _bezier_height([0.0, 0.0, 0.0, 1.0])
    uv = np.random.default_rng(1).uniform(0.05, 0.95, size=(40, 2))
    assert np.allclose(curvature_change(cubic, uv), 6e-9, rtol=1e-3)
    # z = c x^2 (c = 1e-6 / mm): bent almost the same everywhere; its curvature
    # 2 c / (1 + 4 c^2 x^2)^1.5 changes by only 24 c^3 x / (1 + 4 c^2 x^2)^2.5 per mm.
    parabola = _bezier_height([0.0, 0.0, 1.0 / 3.0, 1.0])
    x = 1000.0 * np.clip(uv[:, 0], 1e-3, 1 - 1e-3)
    exact = 24e-18 * x / (1 + 4e-12 * x ** 2) ** 2.5
    assert np.allclose(curvature_change(parabola, uv), exact, rtol=1e-3)
    points = np.column_stack([np.random.default_rng(2).uniform(0, 1000, (30, 2)), np.zeros(30)])
    bend = bend_between_points(parabola, points)
    assert bend.kappa == pytest.approx(2e-6, rel=1e-4)
    assert bend.sagitta == pytest.approx(bend.kappa * bend.gap ** 2 / 8)
    assert bend.change_over_gap < 1e-4 * bend.sagitta
    assert bend_between_points(cubic, points).change_over_gap == pytest.approx(
        6e-9 * bend.gap ** 3, rel=1e-3)


def test_a_sparse_bilge_plate_is_put_to_review():
    # A quarter cylinder of 2.5 m radius, 6 m long, measured on a 4 x 4 grid: every point
    # lies on the face, but between them it bends by ~100 mm.
    u, v = np.meshgrid(np.linspace(0, np.pi / 2, 4), np.linspace(0, 6000, 4))
    u, v = u.ravel(), v.ravel()
    points = np.column_stack([2500 * np.cos(u), v, 2500 * np.sin(u)])
    result = reconstruct(points)
    assert result.status == REVIEW
    check = next(c for c in result.checks if c.name == "sampling")
    assert not check.passed and check.value > check.limit
    assert "sampling" in result.reason and "too few points for this curvature" in result.reason
    # where to measure: on the face, in a gap between the points (the grid's cells are
    # 1.3 m x 2 m: the middle of one is 1.2 m from its corners), where the face bends
    at = np.asarray(check.where)
    assert abs(np.hypot(at[0], at[2]) - 2500.0) < 20.0 and 0.0 < at[1] < 6000.0
    assert np.linalg.norm(points - at, axis=1).min() > 600.0
    assert f"round ({at[0]:.1f}, {at[1]:.1f}, {at[2]:.1f}) mm" in check.message
    # The same plate measured densely is ok.
    u, v = np.meshgrid(np.linspace(0, np.pi / 2, 12), np.linspace(0, 6000, 14))
    u, v = u.ravel(), v.ravel()
    dense = np.column_stack([2500 * np.cos(u), v, 2500 * np.sin(u)])
    assert reconstruct(dense).status == OK
    assert sampling(_evidence(result, result.surface, result.distances[result.dedup.kept]),
                    ReconConfig(check_rms_mm=1e3)).passed


def test_a_sparse_plate_whose_bend_changes_between_its_points_is_put_to_review():
    # Dev seed 8080 hull-side-008 (independent generator, Wigley side, 36 points, gaps up to
    # 1.4 m): the face passes through its points, bends only 32 mm between them, and is
    # 3.4 mm RMS from the true plate: the change of its bend shows it, the bend alone not.
    data = Path(__file__).resolve().parent / "data"
    truth = np.loadtxt(data / "dev_sparse_side_bend_truth.csv", delimiter=",", skiprows=2)
    result = reconstruct(read_points(data / "dev_sparse_side_bend.csv"))
    assert np.sqrt(np.mean(surface_distances(result.world_surface(), truth)[0] ** 2)) > 3.0
    assert result.status == REVIEW and result.reason.startswith("sampling:")
    check = next(c for c in result.checks if c.name == "sampling")
    evidence = _evidence(result, result.surface, result.distances[result.dedup.kept])
    bend = bend_between_points(evidence.fit, evidence.points, evidence.loop)
    assert BEND_FRACTION * bend.sagitta < check.limit < CURVATURE_CHANGE_FRACTION * bend.change_over_gap
    # its 10 interior points also lie on one row across it: a quarter of the bend is more
    assert one_row_across(evidence.fit, ONE_ROW_BAND)
    assert check.value == pytest.approx(ONE_ROW_BEND_FRACTION * bend.sagitta)
    assert "change of its bend" in check.message


def _rows_plate(rows: int, a: float = 6e-9) -> tuple[np.ndarray, np.ndarray]:
    """A 6 m x 2.4 m plate flat along x whose height across it is z = a y^3 (mm; its bend
    grows from nothing at y = 0, as a side plate's turning into the bilge), measured every
    400 mm along ``rows`` lines across y (the two seams among them). Returns the points and
    samples of the true surface inside the plate, both ``(n, 3)`` mm."""
    x, y = np.meshgrid(np.linspace(0.0, 6000.0, 16), np.linspace(0.0, 2400.0, rows))
    sx, sy = np.meshgrid(np.linspace(0.0, 6000.0, 31), np.linspace(0.0, 2400.0, 25))

    def lift(px, py):
        return np.column_stack([px.ravel(), py.ravel(), a * py.ravel() ** 3])

    return lift(x, y), lift(sx, sy)


def test_one_row_of_interior_points_across_a_face():
    rng = np.random.default_rng(3)
    rim = rng.uniform(0.0, 1.0, (12, 2))
    line = np.column_stack([rng.uniform(0.1, 0.9, 10), 0.5 + rng.uniform(-0.05, 0.05, 10)])
    grid = np.column_stack([rng.uniform(0.1, 0.9, 10), rng.uniform(0.2, 0.8, 10)])

    def fit(inner):
        return SimpleNamespace(uv=np.vstack([rim, inner]), n_rim=len(rim))

    assert one_row_across(fit(line), ONE_ROW_BAND)           # spread 0.1, 0.45 from the edge
    assert one_row_across(fit(line[:, ::-1]), ONE_ROW_BAND)  # the other direction
    assert not one_row_across(fit(grid), ONE_ROW_BAND)
    assert not one_row_across(fit(np.empty((0, 2))), ONE_ROW_BAND)


def test_a_plate_measured_on_three_rows_whose_bend_changes_across_is_put_to_review():
    # Along the two seams and one line between them: the face bends between the rows as the
    # three rows show, a parabola across, and is more than 2 mm RMS off the cubic plate; the
    # change of its bend is not there to see (64031242 hull-side-009, stop 41).
    points, truth = _rows_plate(3)
    result = reconstruct(points)
    off = np.sqrt(np.mean(surface_distances(result.world_surface(), truth)[0] ** 2))
    assert off > 2.0
    check = next(c for c in result.checks if c.name == "sampling")
    evidence = _evidence(result, result.surface, result.distances[result.dedup.kept])
    bend = bend_between_points(evidence.fit, evidence.points, evidence.loop)
    assert one_row_across(evidence.fit, ONE_ROW_BAND)
    assert check.value == pytest.approx(ONE_ROW_BEND_FRACTION * bend.sagitta)
    assert max(BEND_FRACTION * bend.sagitta,
               CURVATURE_CHANGE_FRACTION * bend.change_over_gap) < check.limit < check.value
    assert result.status == REVIEW and "one row across" in check.message
    # Five rows show the change: the face follows it and the estimate is the parts' above.
    points, truth = _rows_plate(5)
    dense = reconstruct(points)
    assert np.sqrt(np.mean(surface_distances(dense.world_surface(), truth)[0] ** 2)) < 0.5
    check = next(c for c in dense.checks if c.name == "sampling")
    assert check.passed and "one row across" not in check.message


def test_an_outlier_point_puts_the_plate_to_review():
    points = kcs().copy()
    inner = np.flatnonzero(read_points(SAMPLE).labels == 0)[5]
    points[inner, 2] += 80.0
    result = reconstruct(points)
    assert result.status == REVIEW
    assert "points_max" in result.reason and f"point {inner + 1} is" in result.reason


def test_strict_turns_review_into_failure(tmp_path):
    points = kcs().copy()
    points[np.flatnonzero(read_points(SAMPLE).labels == 0)[5], 2] += 80.0
    with pytest.raises(CheckError, match="strict: nothing written"):
        reconstruct(points, config=ReconConfig(strict=True))
    f = xyz_file(tmp_path / "outlier.xyz", points)
    out = tmp_path / "p.step"
    assert main(["reconstruct", str(f), "-o", str(out), "--report", str(tmp_path / "r.json")]) \
        == EXIT_REVIEW
    report = json.loads((tmp_path / "r.json").read_text())
    assert out.exists() and report["status"] == "review" and "points_max" in report["reason"]
    out.unlink()
    assert main(["reconstruct", str(f), "-o", str(out), "--strict"]) == EXIT_ERROR
    assert not out.exists()
    good = xyz_file(tmp_path / "good.xyz", kcs())
    assert main(["reconstruct", str(good), "-o", str(out), "--strict"]) == EXIT_OK


def test_tighter_limits_put_a_noisy_plate_to_review():
    points = kcs() + np.random.default_rng(2).normal(0, 1.0, kcs().shape)
    assert reconstruct(points).status == OK
    tight = reconstruct(points, config=ReconConfig(check_rms_mm=0.05))
    assert tight.status == REVIEW and "between_points" in tight.reason


def test_batch_writes_review_plates_and_counts_them_apart(tmp_path, capsys):
    folder = tmp_path / "in"
    folder.mkdir()
    xyz_file(folder / "a_good.xyz", kcs())
    points = kcs().copy()
    points[np.flatnonzero(read_points(SAMPLE).labels == 0)[5], 2] += 80.0
    xyz_file(folder / "b_outlier.xyz", points)
    xyz_file(folder / "c_sphere.xyz", sphere())
    out = tmp_path / "out"
    summary = run_batch(folder, out, workers=1, progress=False)
    status = {o.name: o.status for o in summary.outcomes}
    assert status == {"a_good": "ok", "b_outlier": "review", "c_sphere": "failed"}
    assert (out / "b_outlier.step").exists() and not (out / "c_sphere.step").exists()
    rows = {r["name"]: r for r in read_summary(out / "summary.csv")}
    assert "points_max" in rows["b_outlier"]["reason"] and rows["a_good"]["reason"] == ""
    assert "one_sided" in rows["c_sphere"]["error"]
    assert "; 1 to review (1 ok)" in summary.describe()
    # Exit status: 1 while a plate fails; 3 once only the review remains (skipped, still review).
    assert main(["batch", str(folder), "-o", str(out)]) == EXIT_ERROR
    (folder / "c_sphere.xyz").unlink()
    assert main(["batch", str(folder), "-o", str(out)]) == EXIT_REVIEW
    rows = {r["name"]: r for r in read_summary(out / "summary.csv")}
    assert rows["b_outlier"]["status"] == "skipped" and "points_max" in rows["b_outlier"]["reason"]
    assert "review: b_outlier: points_max" in capsys.readouterr().err
    assert main(["batch", str(folder), "-o", str(out), "--strict", "--force"]) == EXIT_ERROR
    assert not (out / "b_outlier.step").exists()


def _cut_corner_plate(cut_mm: float, *, long_edge_radius_mm: float | None = None):
    """A five-sided flat plate (z = 0): a 4 x 2 m rectangle with one corner cut off by cut_mm
    along both edges, the cut measured only at its two ends, every other edge at 5 points;
    with ``long_edge_radius_mm`` its two long edges bow out along circles of that radius."""
    from plate_recon.checks.face import FaceEvidence

    corners = np.array([[0.0, 0, 0], [4000, 0, 0], [4000, 2000 - cut_mm, 0],
                        [4000 - cut_mm, 2000, 0], [0, 2000, 0]])
    points, chains = [], []
    for i, (a, b) in enumerate(zip(corners, np.roll(corners, -1, axis=0))):
        n = 2 if i == 2 else 5            # the cut (edge 3): its two ends only
        chains.append(len(points) + np.arange(n))
        for t in np.linspace(0, 1, n)[:-1]:
            p = a + (b - a) * t
            if long_edge_radius_mm and i in (0, 4) and 0 < t:
                # the circle through a and b of that radius, bowing away from the plate
                half = 0.5 * np.linalg.norm(b - a)
                x = (t - 0.5) * 2 * half
                bow = np.sqrt(long_edge_radius_mm ** 2 - x ** 2) - np.sqrt(
                    long_edge_radius_mm ** 2 - half ** 2)
                p = p + np.array([0.0, -bow if i == 0 else bow, 0.0])
            points.append(p)
    flat = _bezier_height([0.0, 0.0, 0.0, 0.0], size=6000.0)
    flat.poles[..., :2] -= 1000.0                   # the plane over -1..5 m both ways
    return FaceEvidence(points=np.array(points), labels=None, loop=None, corners=None,
                        chains=tuple(c % len(points) for c in chains), fit=flat,
                        distances=None, input_index=None, spacing=1000.0)


def test_bare_edges_asks_for_a_point_on_a_long_edge_measured_only_at_its_corners():
    from plate_recon.checks.face import bare_edges
    from plate_recon.checks.limits import BARE_EDGE_RADIUS_MM

    cut = 1300.0 / np.sqrt(2.0)          # a bare edge 1.3 m long: may bow 15.1 mm
    failing = bare_edges(_cut_corner_plate(cut), ReconConfig())
    assert not failing.passed and "edge 3" in failing.message
    assert failing.value == pytest.approx(1300.0 ** 2 / (8 * BARE_EDGE_RADIUS_MM))
    assert failing.value == pytest.approx(15.09, abs=0.01)
    assert "the tightest the check assumes" in failing.message
    assert bare_edges(_cut_corner_plate(cut), ReconConfig(check_max_mm=16.0)).passed
    # where to measure: on the face, half way between the bare edge's corners
    assert failing.where == pytest.approx((4000.0 - cut / 2, 2000.0 - cut / 2, 0.0), abs=1e-6)
    assert "measure a point on it, near (3540.4, 1540.4, 0.0) mm" in failing.message
    assert bare_edges(_cut_corner_plate(cut), ReconConfig(check_max_mm=16.0)).where is None
    assert bare_edges(_cut_corner_plate(800.0 / np.sqrt(2.0)), ReconConfig()).passed  # 5.7 mm


def test_a_bare_edge_may_turn_as_tightly_as_the_measured_edges_of_its_plate():
    from plate_recon.checks.face import bare_edges
    from plate_recon.checks.measures import edge_turn_radius

    # the long edges bow along 6 m circles in the plate: a 0.8 m bare edge that would pass
    # at the check's own 14 m (5.7 mm) may bow 0.8^2 / (8 x 6) m = 13.3 mm
    cut = 800.0 / np.sqrt(2.0)
    bowed = _cut_corner_plate(cut, long_edge_radius_mm=6000.0)
    radius = edge_turn_radius(bowed.fit, bowed.chains_xyz())
    assert radius == pytest.approx(6000.0, rel=0.03)
    failing = bare_edges(bowed, ReconConfig())
    assert not failing.passed
    assert failing.value == pytest.approx(800.0 ** 2 / (8 * radius))
    assert "6 m radius (as the plate's measured edges turn in its surface)" in failing.message
    # straight edges turn nowhere in the plate
    assert edge_turn_radius(bowed.fit, _cut_corner_plate(cut).chains_xyz()) > 1e12


def test_edge_turn_radius_leaves_out_the_bend_the_face_gives_an_edge():
    from plate_recon.checks.measures import edge_turn_radius

    # z = x^2 / 2000 over a 1 m square: an edge along x follows the face's bend (normal
    # curvature up to 1 / 1 m) but runs straight within the face
    bent = _bezier_height([0.0, 0.0, 1000.0 / 6.0, 500.0])
    x = np.linspace(0.0, 1000.0, 6)
    along = np.column_stack([x, np.full_like(x, 500.0), x ** 2 / 2000.0])
    assert edge_turn_radius(bent, [along]) > 1e6           # over 1 km
    # a circle of 2 m radius on a flat face turns within it at that radius
    flat = _bezier_height([0.0, 0.0, 0.0, 0.0])
    t = np.linspace(-0.2, 0.2, 6)
    arc = np.column_stack([500.0 + 2000.0 * np.sin(t), 2100.0 - 2000.0 * np.cos(t), np.zeros(6)])
    assert edge_turn_radius(flat, [np.c_[along[:, :2], np.zeros(6)],
                                   arc]) == pytest.approx(2000.0, rel=0.01)


def test_a_bare_edge_beside_turning_butts_puts_the_face_to_review():
    # Held-out 55677643 outline-l-shape-005 (stop 39): the L's inner edge, 0.9 m, is measured
    # only at its corners; the plate's butts turn within its surface at about 6.8 m radius
    # and the inner edge with them, 17 mm off the face's edge, which was ok (7.2 mm at 14 m).
    path = Path(__file__).parent / "data" / "heldout_l_shape_turning_bare_edge.csv"
    result = reconstruct(path)
    bare = next(c for c in result.checks if c.name == "bare_edges")
    assert not bare.passed and bare.value == pytest.approx(14.76, abs=0.05)
    assert "0.9 m apart" in bare.message and "6.8 m radius" in bare.message
    assert result.status == REVIEW and result.reason.startswith("bare_edges")
    assert [c.name for c in result.checks if not c.passed] == ["bare_edges"]
    # the report says where to measure, at ship coordinates: on the face, by the edge's middle
    reported = next(c for c in result.report()["checks"] if c["name"] == "bare_edges")
    at = np.array(reported["measure_at"])
    chain = next(ch for ch in result.chains if len(ch) == 2)
    middle = result.points[chain].mean(axis=0)
    assert np.linalg.norm(at - middle) < 2.0          # the face bends 0.9 mm off the chord there
    assert abs(surface_distances(result.world_surface(), at[None])[0][0]) < 0.06


def _notched_plate(width_mm: float, *, depth_mm: float = 1000.0, side_point: bool = False):
    """A 6 x 3 m flat plate, points every 1 m on its edges, with a notch depth_mm deep and
    width_mm wide cut into its top edge; its sides measured at their ends only, or
    (side_point) the first side also half way."""
    from plate_recon.checks.face import FaceEvidence

    x0, x1 = 3000.0 - width_mm / 2, 3000.0 + width_mm / 2
    bottom = 3000.0 - depth_mm
    corners = [[0.0, 0], [6000, 0], [6000, 3000], [x1, 3000], [x1, bottom], [x0, bottom],
               [x0, 3000], [0, 3000]]
    points, chains = [], []
    for i, (a, b) in enumerate(zip(corners, corners[1:] + corners[:1])):
        a, b = np.array(a), np.array(b)
        n = 3 if (i == 3 and side_point) else 2 if i in (3, 4, 5) else \
            int(round(np.linalg.norm(b - a) / 1000.0)) + 1
        chains.append(len(points) + np.arange(n))
        points += [a + (b - a) * t for t in np.linspace(0, 1, n)[:-1]]
    points = np.c_[np.array(points), np.zeros(len(points))]
    chains = tuple(c % len(points) for c in chains)
    return FaceEvidence(points=points, labels=None, loop=np.arange(len(points)),
                        corners=np.array([c[0] for c in chains]), chains=chains, fit=None,
                        distances=None, input_index=np.arange(len(points)) + 100,
                        spacing=1000.0)


def _corner_angles(ev) -> np.ndarray:
    from plate_recon.checks.measures import loop_geometry

    return loop_geometry(ev.points, ev.loop, ev.corners)[1]


def test_bare_notches_doubts_a_notch_one_spacing_wide_measured_only_at_its_corners():
    from plate_recon.checks.face import bare_notches
    from plate_recon.checks.limits import NOTCH_BARE_MAX_WIDTH

    def judged(width_mm, side_point=False):
        ev = _notched_plate(width_mm, side_point=side_point)
        return bare_notches(ev, _corner_angles(ev))

    one_cell = judged(1000.0)
    assert not one_cell.passed and one_cell.value == pytest.approx(1.0)
    assert one_cell.limit == NOTCH_BARE_MAX_WIDTH
    assert "inner corners at points" in one_cell.message and "measure a point" in one_cell.message
    wide = judged(1500.0)
    assert wide.passed and wide.value == pytest.approx(1.5)
    pinned = judged(1000.0, side_point=True)
    assert pinned.passed and pinned.value == 0.0 and pinned.message.startswith("no notch")


def test_shallow_notches_doubts_a_notch_as_shallow_as_the_first_points_of_measuring_lines():
    from plate_recon.checks.face import shallow_notches
    from plate_recon.checks.limits import NOTCH_BARE_MIN_DEPTH

    def judged(width_mm, depth_mm, side_point=False):
        ev = _notched_plate(width_mm, depth_mm=depth_mm, side_point=side_point)
        return shallow_notches(ev, _corner_angles(ev))

    strip = judged(2000.0, 700.0)            # 0.35 of its width deep
    assert not strip.passed and strip.value == pytest.approx(0.35)
    assert strip.limit == NOTCH_BARE_MIN_DEPTH == pytest.approx(0.42)
    assert "inner corners at points 112 and 113" in strip.message
    assert "measure a point on each of its sides" in strip.message
    stiffener = judged(2000.0, 1000.0)        # 0.5 deep
    assert stiffener.passed and stiffener.value == pytest.approx(0.5)
    pinned = judged(2000.0, 700.0, side_point=True)
    assert pinned.passed and pinned.value == 0.0 and pinned.message.startswith("no notch")


def test_a_notch_taken_from_the_ends_of_measuring_lines_puts_the_face_to_review():
    # Held-out 56568542 analytic-long-001 (stop 39): a 14 m plate measured along 4 lines 870 mm
    # apart, every 290 mm on a line. At one butt the rim ran in along two lines to their second
    # points and back (a notch 0.75 m wide, 0.29 m deep, measured only at its corners); the
    # lines bend 3.4 deg there, past the 3 deg that tells the classification they go on, so the
    # notch was opened, the face 292 mm short of the butt and ok. shallow_notches doubts it.
    result = reconstruct(Path(__file__).parent / "data" / "heldout_long_rows_shallow_notch.csv")
    assert len(result.corners) == 8
    shallow = next(c for c in result.checks if c.name == "shallow_notches")
    assert not shallow.passed and shallow.value == pytest.approx(0.39, abs=0.01)
    assert "points 163 and 81" in shallow.message
    assert result.status == REVIEW and [c.name for c in result.checks if not c.passed] == [
        "shallow_notches"]


def test_rim_loop_steps_are_judged_by_the_coarser_spacing_of_a_plate_measured_in_lines():
    from plate_recon.checks.face import FaceEvidence, rim_loop

    def evidence(along_mm, across_mm, skip=0):
        # a 6 x 4.5 m plate measured along lines across_mm apart, every along_mm on a line;
        # its rim loop counter-clockwise, leaving out `skip` points of its first edge
        x = np.arange(0.0, 6000.0 + 1, along_mm)
        y = np.arange(0.0, 4500.0 + 1, across_mm)
        gx, gy = np.meshgrid(x, y, indexing="ij")
        points = np.c_[gx.ravel(), gy.ravel(), np.zeros(gx.size)]
        index = np.arange(gx.size).reshape(gx.shape)
        rim = np.concatenate([index[:, 0], index[-1, 1:], index[-2::-1, -1], index[0, -2:0:-1]])
        loop = np.concatenate([rim[:1], rim[1 + skip:]])
        corners = np.array([index[0, 0], index[-1, 0], index[-1, -1], index[0, -1]])
        return FaceEvidence(points=points, labels=None, loop=loop, corners=corners, chains=(),
                            fit=None, distances=None, input_index=np.arange(len(points)),
                            spacing=min(along_mm, across_mm))

    lines = rim_loop(evidence(300.0, 1500.0))[0]   # butts step 5 x the along-line spacing
    assert lines.passed and lines.value == pytest.approx(1500.0 / (np.hypot(300, 1500) / np.sqrt(2)))
    even = rim_loop(evidence(300.0, 300.0))[0]
    assert even.passed and even.value == pytest.approx(1.0)
    jump = rim_loop(evidence(300.0, 300.0, skip=5))[0]   # a step of 6 spacings on an edge
    assert not jump.passed and jump.value == pytest.approx(6.0)


def test_a_notch_like_cell_on_a_sparse_plate_is_left_closed_and_doubted(monkeypatch):
    # An independent-generator dev plate (lab.fieldplates, dev seed 8080, hard-sparse-006:
    # 39 points 1.17 m apart, no notch): two points of the row next to an edge make a notch's
    # inner corners with the edge points beside them, 1.03 spacings wide. Since stop 30 a notch
    # so narrow is left closed: the labels and the face are right, and bare_notches still puts
    # the face to review (a notch there would look the same).
    path = Path(__file__).resolve().parent / "data" / "dev_false_notch.csv"
    result = reconstruct(path)
    truth = read_points(path).labels
    assert len(result.corners) == 4
    assert np.array_equal(result.labels != 0, truth != 0)
    assert result.status == REVIEW
    # (and, since stop 41, sampling: its interior points lie on one row across it, and the
    # face bends 23.5 mm between the rows)
    assert [c.name for c in result.checks if not c.passed] == ["sampling", "bare_notches"]
    doubt = {c.name: c for c in result.checks}["bare_notches"]
    assert doubt.value == pytest.approx(1.03, abs=0.01)
    assert "points 4 and 38 could be the inner corners of a notch 1.03 spacings wide" in doubt.message
    # the rule set aside, the classifier opens the notch (8 corners) and the same check doubts
    # the face for the opened notch instead
    from plate_recon.geometry import pockets

    monkeypatch.setattr(pockets, "NOTCH_MIN_WIDTH", 0.9)
    opened = reconstruct(path)
    assert len(opened.corners) == 8 and opened.status == REVIEW
    assert [c.name for c in opened.checks if not c.passed] == ["bare_edges", "bare_notches"]
    assert "is measured only at its corners" in {c.name: c for c in opened.checks}["bare_notches"].message


def test_edge_sagitta_sees_a_sparse_edge_that_could_hide_a_corner():
    from plate_recon.checks.measures import edge_sagitta

    # Three points 1.5 m apart with a 30 deg turn at the middle one: straight with a corner,
    # or a smooth bow? The two differ by ~100 mm between the points.
    turn = np.radians(30.0)
    sparse = np.array([[0.0, 0, 0], [1500.0, 0, 0],
                       [1500.0 + 1500 * np.cos(turn), 1500 * np.sin(turn), 0]])
    bow, chain = edge_sagitta([np.array([[0.0, -9e3, 0], [0.0, 0, 0]]), sparse])
    assert chain == 1 and 60.0 < bow < 150.0
    # The same smooth bend measured every 150 mm bows a millimetre or two between points.
    t = np.linspace(0.0, 1.0, 21)
    arc = np.column_stack([3000 * t, 400 * t ** 2, 0 * t])
    assert edge_sagitta([arc])[0] < 2.0


def test_edge_courses_measure_the_bend_and_its_change_between_points():
    from plate_recon.checks.measures import edge_courses

    # A shallow cubic edge y = a x^3 measured every 500 mm: the not-a-knot cubic through its
    # points is the cubic itself (to the chord-length parameters' 1e-4), so the change of its
    # bend over one segment, |C'''| h^3, is 6 a h^3 on every segment.
    a, h = 1e-9, 500.0
    x = np.arange(0.0, 3000.0 + 1, h)
    courses = edge_courses([np.column_stack([x, a * x ** 3, 0 * x])])
    assert courses.change[0] == pytest.approx(6 * a * h ** 3, rel=2e-3)
    # A shallow parabola bends, but its bend hardly changes (only by the chord-length
    # parameters); through three points the curve is a parabola, through two a line.
    arc = np.column_stack([x, 2e-6 * x ** 2, 0 * x])
    bent = edge_courses([arc, arc[:3], arc[:2]])
    assert bent.bow[0] == pytest.approx(2e-6 * h ** 2 / 4, rel=1e-3)
    assert bent.change[0] < 0.02 * bent.bow[0]
    assert bent.bow[1] > 0 and bent.change[1] == 0.0
    assert bent.bow[2] == 0.0 and bent.change[2] == 0.0


def test_edge_courses_say_which_segment_is_least_sure_and_where_it_runs():
    from plate_recon.checks.face import _unsure_middle
    from plate_recon.checks.limits import EDGE_BOW_FRACTION, EDGE_CHANGE_FRACTION, EDGE_END_FRACTION
    from plate_recon.checks.measures import edge_courses

    # A circular edge (R = 6 m) measured every 800 mm: per segment, the three figures, whose
    # largest are the chain's; the runs into the corners part most next to a corner, and
    # there, halfway along the segment on the curve, is where a point would pin the edge.
    x = np.arange(0.0, 4000.0 + 1, 800.0)
    arc = np.column_stack([6000.0 * np.sin(x / 6000.0), 6000.0 * (1 - np.cos(x / 6000.0)), 0 * x])
    line = np.column_stack([x, 0.5 * x, 0 * x])[:2]
    courses = edge_courses([arc, line])
    assert courses.segments[0].shape == (5, 3)
    np.testing.assert_array_equal(courses.segments[0].max(axis=0),
                                  [courses.bow[0], courses.change[0], courses.ends[0]])
    # weighed as edge_unsure weighs them, the ends decide (5.3 mm against the bow's 3.3)
    assert EDGE_END_FRACTION * courses.ends[0] > max(EDGE_BOW_FRACTION * courses.bow[0],
                                                     EDGE_CHANGE_FRACTION * courses.change[0])
    assert np.argmax(courses.segments[0][:, 2]) in (0, 4)
    middle = _unsure_middle(courses, 0)
    assert np.any([np.allclose(middle, courses.middles[0][i]) for i in (0, 4)])
    # the middles lie on the curve: on the circle, between their segment's points
    radius = np.linalg.norm(courses.middles[0] - [0.0, 6000.0, 0.0], axis=1)
    np.testing.assert_allclose(radius, 6000.0, atol=0.05)
    assert np.all(np.diff(courses.middles[0][:, 0]) > 0)
    # a two-point chain has no curve: no figures, its chord's middle
    np.testing.assert_array_equal(courses.segments[1], np.zeros((1, 3)))
    np.testing.assert_allclose(courses.middles[1], [[400.0, 200.0, 0.0]])


def test_widest_gap_centre_is_where_a_point_is_missing():
    from plate_recon.checks.measures import widest_gap_centre

    # a 5 x 5 grid 1 m apart (jittered 1 mm), its middle point left out: the widest empty
    # circle between the points is round where it was
    rng = np.random.default_rng(2)
    grid = np.array([[i * 1000.0, j * 1000.0, 0.0] for i in range(5) for j in range(5)
                     if (i, j) != (2, 2)])
    grid[:, :2] += rng.normal(scale=1.0, size=(len(grid), 2))
    ring = [k for k, p in enumerate(grid) if p[0] < 10 or p[0] > 3990 or p[1] < 10 or p[1] > 3990]
    ring = np.array(sorted(ring, key=lambda k: np.arctan2(grid[k, 1] - 2000, grid[k, 0] - 2000)))
    centre = widest_gap_centre(grid, ring)
    assert np.linalg.norm(centre[:2] - [2000.0, 2000.0]) < 5.0 and abs(centre[2]) < 1e-6


def test_edge_courses_part_the_two_smoothest_runs_into_the_corners():
    from scipy.interpolate import make_interp_spline

    from plate_recon.checks.measures import edge_courses

    # A circular edge (R = 6 m) measured every 800 mm: the not-a-knot curve runs into its
    # corners on the bend of the points, the natural spline straightens there; they part
    # most in the segment next to a corner, by about what the bend carries the edge over it.
    x = np.arange(0.0, 4000.0 + 1, 800.0)
    arc = np.column_stack([6000.0 * np.sin(x / 6000.0), 6000.0 * (1 - np.cos(x / 6000.0)), 0 * x])
    ends = edge_courses([arc]).ends[0]
    chord = np.linalg.norm(np.diff(arc, axis=0), axis=1)
    tt = np.r_[0.0, np.cumsum(chord)]
    ss = (tt[:-1, None] + np.linspace(0, 1, 9)[1:-1][None, :] * chord[:, None]).ravel()
    reference = np.linalg.norm(make_interp_spline(tt, arc, k=3, bc_type="natural")(ss)
                               - make_interp_spline(tt, arc, k=3)(ss), axis=1).max()
    assert ends == pytest.approx(reference, rel=1e-6)
    assert 0.5 < ends < 800.0 ** 2 / 6000.0 / 2
    # Four times as dense, far less open; straight or through three points, nothing.
    dense = np.column_stack([6000.0 * np.sin(x / 24000.0), 6000.0 * (1 - np.cos(x / 24000.0)),
                             0 * x])
    assert edge_courses([dense]).ends[0] < ends / 10
    line = np.column_stack([x, 0.5 * x, 0 * x])
    assert edge_courses([line, arc[:3]]).ends.tolist() == [pytest.approx(0.0, abs=1e-9), 0.0]


def test_an_edge_that_runs_off_between_its_last_point_and_a_corner_is_review():
    """A held-out plate (independent generator, seed 48989794 analytic-concave-008, read at
    stop 37): a concave edge measured at its corners and two points 900 mm apart runs 16 mm
    beyond the true edge in the segment next to a corner. The bow and the change of the bend
    estimated 8.7 mm and the face was `ok`; how far its two smoothest runs into the corners
    part sends it to `review`."""
    path = Path(__file__).resolve().parent / "data" / "heldout_concave_end_segment.csv"
    result = reconstruct(path)
    checks = {c.name: c for c in result.checks}
    assert result.status == REVIEW and result.reason.startswith("edge_sampling")
    assert checks["edge_sampling"].value == pytest.approx(15.1, abs=0.2)
    assert "smoothest runs into its corners part by 15.1 mm" in checks["edge_sampling"].message
    assert checks["edges_between_points"].passed and checks["sampling"].passed
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("plate_recon.checks.face.EDGE_END_FRACTION", 0.0)
        before = reconstruct(path)
    assert before.status == OK
    assert {c.name: c for c in before.checks}["edge_sampling"].value == pytest.approx(8.7, abs=0.1)


def test_edge_error_adds_the_two_edge_figures_edge_by_edge():
    from plate_recon.checks.face import edge_error, edge_sampling
    from plate_recon.checks.limits import EDGE_BOW_FRACTION
    from plate_recon.checks.measures import EdgeCourses

    # An independent-generator dev plate (lab.fieldplates, dev hull-bow-twisted-002, noise-free):
    # an S-shaped butt whose face passes through every point but runs 15.9 mm off the true
    # edge near a corner. The face strays 9.8 mm from the smoothest curve through the edge's
    # points; that curve bows 45 mm and the change of its bend carries it 421 mm over a
    # segment (12.6 mm by those two parts), and its two smoothest runs into the corners part
    # by 26.6 mm: estimated 26.6 mm off; together 28.3 mm.
    result = reconstruct(Path(__file__).resolve().parent / "data" / "dev_bow_twisted_002.csv")
    checks = {c.name: c for c in result.checks}
    assert result.status == REVIEW and result.reason.startswith("edge_sampling")
    assert checks["edges_between_points"].passed
    assert checks["edges_between_points"].value == pytest.approx(9.8, abs=0.1)
    assert not checks["edge_sampling"].passed
    assert checks["edge_sampling"].value == pytest.approx(26.6, abs=0.1)
    both = checks["edge_error"]
    assert not both.passed and both.value == pytest.approx(28.3, abs=0.3)
    # where to measure: on the face (at ship coordinates), in the butt's least sure segment,
    # between two of its points
    for failed in (checks["edge_sampling"], both):
        at = np.asarray(failed.where)
        assert abs(surface_distances(result.world_surface(), at[None])[0][0]) < 0.05
        assert f"{at[0]:.1f}, {at[1]:.1f}, {at[2]:.1f}" in failed.message
        butt = result.points[result.chains[int(failed.message.split()[1]) - 1]]
        gaps = np.linalg.norm(np.diff(butt, axis=0), axis=1)
        assert np.linalg.norm(butt - at, axis=1).min() < gaps.max()
    # Per edge, in quadrature: two parts each under the limit fail together, and a large
    # estimate on one edge does not add to another edge's deviation.
    ev = _evidence(result, result.surface, result.distances[result.dedup.kept])
    k = len(result.chains)
    dev, bow = np.zeros(k), np.zeros(k)
    dev[1], bow[1], bow[2] = 9.0, 6.0 / EDGE_BOW_FRACTION, 9.0 / EDGE_BOW_FRACTION
    courses = EdgeCourses(bow, np.zeros(k), np.zeros(k))
    joint = edge_error(ev, 0.0, ReconConfig(), deviation=dev, courses=courses)
    assert not joint.passed and joint.value == pytest.approx(np.hypot(9.0, 6.0))
    assert edge_sampling(ev, ReconConfig(), courses=courses).value == pytest.approx(9.0)
    dev[1] = 0.0
    assert edge_error(ev, 0.0, ReconConfig(), deviation=dev, courses=courses).value == \
        pytest.approx(9.0)


def test_a_trimmed_face_judges_its_interior_points_at_its_own_foot_points():
    from plate_recon.checks.face import _interior_margins

    # A plate with a cut-out (bundled, from the independent dev split): a trimmed face.
    result = reconstruct(Path(__file__).resolve().parent / "data" / "dev_holes_004.csv")
    assert result.trimmed and len(result.holes) == 2
    fit = result.surface
    ev = _evidence(result, fit, surface_distances(fit, result.dedup.points - result.origin)[0])
    inner, margins = _interior_margins(ev)
    first = fit.n_rim
    np.testing.assert_array_equal(fit.points[first:], ev.points[inner])
    # The fit's foot points (no second projection) give the margins a fresh projection gives.
    np.testing.assert_allclose(margins, inside_margins(fit, ev.points[inner]), atol=1e-6)
    np.testing.assert_allclose(margins, inside_margins(fit, ev.points[inner], fit.uv[first:]),
                               atol=0)
    assert margins.min() > 0


def test_noise_the_points_cannot_show_is_credited_up_to_the_tolerance():
    # Where the smoother has too few residual degrees of freedom to tell noise from shape, the
    # points' RMS distance to the face bounds the noise; taken whole it would excuse any face.
    from plate_recon.checks.face import noise_of
    from plate_recon.fitting.loo import LeaveOneOut

    ev = SimpleNamespace(distances=np.array([3.0, -4.0, 5.0, 0.0]))   # RMS 3.54 mm
    unknown = LeaveOneOut(errors=np.zeros(4), leverage=np.zeros(4), noise=None)
    assert noise_of(unknown, ev, ReconConfig()) == 2.0
    assert noise_of(unknown, ev, ReconConfig(check_rms_mm=5.0)) == pytest.approx(np.sqrt(12.5))
    measured = LeaveOneOut(errors=np.zeros(4), leverage=np.zeros(4), noise=3.0)
    assert noise_of(measured, ev, ReconConfig()) == 3.0


def test_a_face_far_from_its_points_is_not_excused_as_noise(monkeypatch):
    # An independent-generator held-out plate (seed 51961524, hard-sparse-uneven-003, read at
    # stop 38): 20 noise-free points on a twisted plate 4.8 times longer than wide, fitted by
    # one 4 x 4 patch 5.45 mm RMS from them (11.7 mm at a corner); the face is 11.7 mm off the
    # true plate at an edge. The smoother could not tell noise from shape, and the noise was
    # taken to be the whole 5.45 mm: points_rms's limit came to 5.80 and between_points took
    # it all out, and the face was ok. With at most check_rms_mm credited as noise it is
    # review, by points_rms.
    from plate_recon.checks import face

    path = Path(__file__).parent / "data" / "heldout_sparse_face_off_points.csv"
    result = reconstruct(path)
    rms = next(c for c in result.checks if c.name == "points_rms")
    assert not rms.passed and rms.value == pytest.approx(5.45, abs=0.01)
    assert rms.limit == pytest.approx(np.hypot(2.0, 2.0))
    assert "noise allowed 2.00 mm" in rms.message
    assert result.status == REVIEW and result.reason.startswith("points_rms")
    uncapped = face.noise_of
    monkeypatch.setattr(face, "noise_of", lambda loo, ev, config: uncapped(
        loo, ev, replace(config, check_rms_mm=np.inf)))
    assert reconstruct(path).status == OK
