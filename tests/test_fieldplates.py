"""The independent plate generator (plate_recon.lab.fieldplates): every kind keeps its promises,
the truth files agree with the plates, plates are reproducible from the seed, files round-trip,
and `plate-recon make-dataset --generator independent` writes sets that `evaluate` reads."""

from __future__ import annotations

from functools import cache
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial import Delaunay, cKDTree

from plate_recon.cli import main
from plate_recon.lab import fieldplates as fp
from plate_recon.lab.fieldplates.hullcuts import HullLibrary
from plate_recon.lab.fieldplates.kinds import make_plate
from plate_recon.lab.fieldplates.sets import _seed
from plate_recon.lab.fieldplates.sheets import HullFace, analytic_sheet
from plate_recon.lab.plates import read_plate
from plate_recon.labels import BOUNDARY, CORNER, HOLE, INTERIOR

TINY = Path(__file__).parent / "data" / "tiny_hull.iges"
SEED = fp.DEV_SEED


@cache
def plate_of(set_name: str, kind: str, i: int = 0, seed: int = SEED) -> fp.FieldPlate:
    hulls = _tiny_hulls() if fp.sets.needs_hulls(set_name, kind, i) else None
    rng = np.random.default_rng(_seed(seed, set_name, kind, i))
    return make_plate(rng, kind, set_name=set_name, name=f"{set_name}-{kind}-{i:03d}", hulls=hulls)


@cache
def _tiny_hulls() -> HullLibrary:
    return HullLibrary(files={"tiny": TINY}, scales={"tiny": 40.0})


# --------------------------------------------------------------------------------------------
# helpers measuring a plate from its file contents and truth only


def _frame(truth: fp.PlateTruth) -> tuple[np.ndarray, np.ndarray]:
    c = truth.surface_points.mean(axis=0)
    _, _, vt = np.linalg.svd(truth.surface_points - c, full_matrices=False)
    n = truth.normals.mean(axis=0)
    e = vt[:2]
    if np.cross(e[0], e[1]) @ n < 0:
        e = e[::-1]
    return c, e  # projection e (2, 3), seen from the outward side


def _signed_area(xy: np.ndarray) -> float:
    x, y = xy.T
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _surface_offset(points: np.ndarray, truth: fp.PlateTruth, k: int = 12) -> np.ndarray:
    """Distance (mm) of each point from a quadric fitted to the nearest true surface samples
    (in their local frame)."""
    ref = truth.surface_points
    tree = cKDTree(ref)
    out = []
    for p in points:
        _, j = tree.query(p, k=k)
        q = ref[j]
        c = q.mean(axis=0)
        _, _, vt = np.linalg.svd(q - c)
        loc = (q - c) @ vt.T
        x, y, z = loc.T
        a = np.column_stack([np.ones_like(x), x, y, x * x, x * y, y * y])
        coef = np.linalg.lstsq(a, z, rcond=None)[0]
        px, py, pz = (p - c) @ vt.T
        out.append(abs(pz - np.array([1, px, py, px * px, px * py, py * py]) @ coef))
    return np.asarray(out)


def _polyline_distance(points: np.ndarray, line: np.ndarray, closed: bool = True) -> np.ndarray:
    a = line
    b = np.roll(line, -1, axis=0) if closed else line[1:]
    if not closed:
        a = line[:-1]
    ab = b - a
    out = []
    for p in points:
        s = np.clip(((p - a) * ab).sum(1) / np.maximum((ab**2).sum(1), 1e-300), 0, 1)
        out.append(np.linalg.norm(p - (a + s[:, None] * ab), axis=1).min())
    return np.asarray(out)


def _edges(truth: fp.PlateTruth) -> list[np.ndarray]:
    """The true outline split at its corners: one (k, 3) polyline per edge, corner to corner."""
    ci = list(truth.corner_index) + [len(truth.outline)]
    ring = np.vstack([truth.outline, truth.outline[:1]])
    return [ring[ci[i]:ci[i + 1] + 1] for i in range(len(ci) - 1)]


def _length(line: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(line, axis=0), axis=1).sum())


def _loop_edges(plate) -> list[np.ndarray]:
    """Loop positions split at the corners: point indices of each edge, corner to corner."""
    loop = list(plate.loop)
    pos = [loop.index(c) for c in plate.corners] + [len(loop)]
    ring = loop + loop[:1]
    return [np.asarray(ring[pos[i]:pos[i + 1] + 1]) for i in range(len(plate.corners))]


def _check_common(f: fp.FieldPlate) -> None:
    p, t = f.plate, f.truth
    lab = p.labels
    assert p.n == len(lab) == int(p.meta["points"])
    assert set(np.flatnonzero(lab == CORNER)) == set(p.corners.tolist())
    outer = np.flatnonzero((lab == BOUNDARY) | (lab == CORNER))
    assert sorted(p.loop.tolist()) == outer.tolist() and p.loop[0] == p.corners[0]
    pos = [list(p.loop).index(c) for c in p.corners]
    assert pos == sorted(pos)  # corners in loop order
    hole_pts = sorted(int(i) for h in p.holes for i in h)
    assert hole_pts == np.flatnonzero(lab == HOLE).tolist()
    # the loop is counter-clockwise seen from outside, and so is the truth outline
    c, e = _frame(t)
    assert _signed_area((p.points[p.loop] - c) @ e.T) > 0
    assert _signed_area((t.outline - c) @ e.T) > 0
    # corners are the true corners; outline points lie on the true outline, holes on theirs
    sigma = float(p.meta["noise_mm"])
    tol = 5 * sigma if sigma else 0.05
    assert np.linalg.norm(p.points[p.corners] - t.corners, axis=1).max() < tol
    assert _polyline_distance(p.points[p.loop], t.outline).max() < tol
    for h, rim in zip(p.holes, t.holes):
        assert _polyline_distance(p.points[h], rim).max() < tol
    # interior points lie on the true surface (rim points lie on the true rims, above)
    off = _surface_offset(p.points[lab == INTERIOR], t)
    assert off.max() < (6 * sigma if sigma else 0.05)
    # interior points are inside, away from the rims
    interior = p.points[lab == INTERIOR]
    rims = [t.outline, *t.holes]
    d = np.min([_polyline_distance(interior, r) for r in rims], axis=0)
    assert d.min() > (0.02 if p.kind != "near-edge" else 0.04) * float(p.meta["spacing_mm"])


# --------------------------------------------------------------------------------------------
# kinds


FOUR_SIDED = [("analytic", k) for k, _ in fp.SETS["analytic"]] + [("hard", k) for k, _ in fp.SETS["hard"]]


@pytest.mark.parametrize(("set_name", "kind"), FOUR_SIDED)
def test_four_sided_kinds_are_consistent(set_name, kind):
    f = plate_of(set_name, kind)
    assert f.plate.set_name == set_name and f.plate.kind == kind and len(f.plate.corners) == 4
    _check_common(f)
    lo, hi = {"sparse": (20, 50), "sparse-curved": (20, 50), "sparse-uneven": (20, 50),
              "sparse-hull": (20, 50), "rows": (70, 260), "long": (40, 200)}.get(kind, (70, 200))
    assert lo <= f.plate.n <= hi


def test_sparse_plates_have_one_to_three_points_on_short_edges():
    for kind in ("sparse", "sparse-curved"):
        for i in range(3):
            f = plate_of("hard", kind, i)
            p = f.plate
            assert 20 <= p.n <= 50
            edges = _loop_edges(p)
            lengths = [_length(e) for e in _edges(f.truth)]
            short = np.argsort(lengths)[:2]
            for e in short:
                assert 1 <= len(edges[e]) - 2 <= 3  # points between the two corners
            ring = p.points[np.append(p.loop, p.loop[0])]
            assert np.linalg.norm(np.diff(ring, axis=0), axis=1).max() < 1400 * 1.15
    assert plate_of("hard", "sparse-curved").plate.meta["girth_turn_deg"] >= 50


def _short_edge_counts(f: fp.FieldPlate) -> list[int]:
    """Points between the corners of the two shortest true edges."""
    edges = _loop_edges(f.plate)
    lengths = [_length(e) for e in _edges(f.truth)]
    return [len(edges[e]) - 2 for e in np.argsort(lengths)[:2]]


def _nn_cv(points: np.ndarray) -> float:
    """Coefficient of variation of the nearest-neighbour distances of a point set."""
    d, _ = cKDTree(points).query(points, k=2)
    return float(d[:, 1].std() / d[:, 1].mean())


#: Survey plates the tests draw: four analytic ones and two cut from the tiny hull (side, bilge).
SURVEY_PLATES = [("sparse-uneven", i) for i in range(4)] + [("sparse-hull", i) for i in range(2)]
#: Irregularity bound: nearest-neighbour distances vary more than on a jittered lattice.
IRREGULAR_CV = 0.15


@pytest.mark.parametrize(("kind", "i"), SURVEY_PLATES)
def test_survey_plates_keep_their_promises(kind, i):
    f = plate_of("hard", kind, i)
    p, t, m = f.plate, f.truth, f.plate.meta
    _check_common(f)
    assert m["pattern"] == "sparse-uneven" and 20 <= p.n <= 50
    # 1-3 points on each short edge, no gap along the outline over 1.4 m
    assert all(1 <= k <= 3 for k in _short_edge_counts(f))
    ring = p.points[np.append(p.loop, p.loop[0])]
    assert np.linalg.norm(np.diff(ring, axis=0), axis=1).max() <= 1400.0 + 1e-6
    lengths = [_length(e) for e in _edges(t)]
    assert (lengths[0] + lengths[2]) / (lengths[1] + lengths[3]) <= 6.0
    # irregular: not a lattice; a local spacing of 600-1400 mm that varies over the plate
    assert _nn_cv(p.points) > IRREGULAR_CV
    lo, hi = float(m["spacing_min_mm"]), float(m["spacing_max_mm"])
    assert 600.0 <= lo and hi <= 1400.0 and hi / lo >= 1.3
    # interior points: 0.42 local spacing from the outline, or near-edge points at 0.2-0.4
    interior = p.points[p.labels == INTERIOR]
    d = _polyline_distance(interior, t.outline)
    assert d.min() >= 0.2 * lo - 1.0
    near = [float(x) for x in str(m["near_edge_mm"]).split(",") if x]
    ratios = [float(x) for x in str(m["near_edge_ratio"]).split(",") if x]
    assert len(near) == len(ratios) == int(m["near_edge_points"]) <= 3
    assert all(0.2 - 1e-3 <= r <= 0.4 + 1e-3 for r in ratios)
    for depth in near:  # each is an interior point of the file at that distance from the edge
        assert np.min(np.abs(d - depth)) < 1.0
    assert np.sum(d < 0.42 * lo - 1.0) <= len(near)


def test_survey_kinds_mix_sheets_and_near_edge_points():
    plates = [plate_of("hard", k, i) for k, i in SURVEY_PLATES]
    assert any(int(f.plate.meta["near_edge_points"]) > 0 for f in plates)
    assert {f.plate.meta["cut"] for f in plates if f.plate.kind == "sparse-hull"} == {"side", "bilge"}
    assert all(f.plate.meta["hull"] == "tiny" for f in plates if f.plate.kind == "sparse-hull")
    for f in plates:
        if f.plate.kind != "sparse-uneven":
            continue
        strong = int(f.plate.name[-3:]) % 2 == 1
        assert f.plate.meta["curvature"] == ("strong" if strong else "gentle")
        if strong:  # the true surface turns by 15 deg or more
            n = f.truth.normals
            mean = n.mean(axis=0) / np.linalg.norm(n.mean(axis=0))
            assert 2 * np.degrees(np.arccos(np.clip(n @ mean, -1, 1)).max()) >= 15.0


def test_irregularity_bound_separates_the_lattice_kinds():
    """The coarse-lattice sparse kinds stay under the bound the survey kinds must exceed."""
    for kind in ("sparse", "sparse-curved"):
        for i in range(2):
            assert _nn_cv(plate_of("hard", kind, i).plate.points) < 0.7 * IRREGULAR_CV


def test_survey_hull_plates_need_hulls():
    # without hulls the hull kind is skipped, the analytic one still made (the same plate)
    made = list(fp.generate_set("hard", seed=SEED, per_kind=1, kinds=["sparse-uneven", "sparse-hull"]))
    assert [x.plate.name for x in made] == ["hard-sparse-uneven-000"]
    np.testing.assert_array_equal(made[0].plate.points, plate_of("hard", "sparse-uneven", 0).plate.points)
    with pytest.raises(LookupError):
        make_plate(np.random.default_rng(0), "sparse-hull", set_name="hard", name="hard-sparse-hull-000")


def test_long_plates_are_four_to_eight_to_one():
    for i in range(3):
        t = plate_of("analytic", "long", i).truth
        lengths = [_length(e) for e in _edges(t)]
        aspect = (lengths[0] + lengths[2]) / (lengths[1] + lengths[3])
        assert 4.0 <= aspect <= 8.0


def test_bilge_plates_turn_45_to_85_degrees_across_the_girth():
    turns = []
    for i in range(3):
        f = plate_of("analytic", "bilge-turn", i)
        t = f.truth
        mids = [e[len(e) // 2] for e in (_edges(t)[0], _edges(t)[2])]
        _, j = cKDTree(t.surface_points).query(mids)
        n = t.normals[j]
        turns.append(np.degrees(np.arccos(np.clip(n[0] @ n[1], -1, 1))))
        # nearest samples sit a little inside the edges: a little less turn than at the edges
        assert f.plate.meta["girth_turn_deg"] - 10 <= turns[-1] <= f.plate.meta["girth_turn_deg"]
        assert 45 <= f.plate.meta["girth_turn_deg"] <= 85


def test_concave_edges_have_a_sagitta_of_8_to_15_percent():
    for i in range(3):
        f = plate_of("analytic", "concave", i)
        t = f.truth
        centre = t.surface_points.mean(axis=0)
        ratios = []
        for e in _edges(t):
            chord = e[-1] - e[0]
            length = np.linalg.norm(chord)
            # distance of the edge from its chord, measured in the plate's tangent plane
            rel = e - e[0]
            perp = rel - np.outer(rel @ chord / length**2, chord)
            k = int(np.argmax(np.linalg.norm(perp, axis=1)))
            inward = np.linalg.norm(e[k] - centre) < np.linalg.norm(0.5 * (e[0] + e[-1]) - centre)
            ratios.append(np.linalg.norm(perp[k]) / length * (1 if inward else -1))
        assert 0.075 <= max(ratios) <= 0.16
        assert max(ratios) == pytest.approx(f.plate.meta["max_concave_sagitta_ratio"], abs=0.02)


def test_rows_are_three_times_finer_along_a_line():
    for i in range(4):
        p = plate_of("hard", "rows", i).plate
        pts = p.points[p.labels == INTERIOR]
        d, _ = cKDTree(pts).query(pts, k=2)
        along = np.median(d[:, 1])
        spacing = float(p.meta["line_spacing_mm"])
        assert along == pytest.approx(spacing / 3, rel=0.12)
        assert float(p.meta["along_line_mm"]) == pytest.approx(spacing / 3, rel=1e-3)


def test_near_edge_points_are_interior_within_015_spacing():
    for i in range(3):
        f = plate_of("hard", "near-edge", i)
        p, t = f.plate, f.truth
        s = float(p.meta["spacing_mm"])
        d = _polyline_distance(p.points[p.labels == INTERIOR], t.outline)
        close = d[d < 0.3 * s]
        assert len(close) >= 4 and len(close) == int(p.meta["near_edge_points"])
        assert close.max() <= 0.15 * s and close.min() >= 0.04 * s


def test_noise_only_on_the_noisy_kind():
    noisy = plate_of("analytic", "noisy")
    sigma = float(noisy.plate.meta["noise_mm"])
    assert 0.5 <= sigma <= 3.0
    off = _surface_offset(noisy.plate.points[noisy.plate.labels == INTERIOR], noisy.truth)
    assert np.sqrt(np.mean(off**2)) == pytest.approx(sigma, rel=0.35)
    for set_name, kind in FOUR_SIDED:
        if kind != "noisy":
            assert float(plate_of(set_name, kind).plate.meta["noise_mm"]) == 0.0


# --------------------------------------------------------------------------------------------
# outlines


CORNER_COUNTS = {"three-corner": 3, "five-corner": 5, "l-shape": 6, "notched": 8, "holes": 4}
CONCAVE = {"three-corner": 0, "five-corner": 0, "l-shape": 1, "notched": 2, "holes": 0}


@pytest.mark.parametrize("kind", fp.OUTLINE_KINDS)
def test_outline_kinds(kind):
    f = plate_of("outline", kind)
    p, t = f.plate, f.truth
    _check_common(f)
    assert 20 <= p.n <= 150
    assert len(p.corners) == len(t.corners) == CORNER_COUNTS[kind]
    # concave corners: the turn of the true outline at the corner, seen from outside
    c, e = _frame(t)
    xy = (t.outline - c) @ e.T
    turns = []
    for ci in t.corner_index:
        a, b, d = xy[ci - 3], xy[ci], xy[(ci + 3) % len(xy)]
        turns.append((b - a)[0] * (d - b)[1] - (b - a)[1] * (d - b)[0])
    assert sum(x < 0 for x in turns) == CONCAVE[kind]
    if kind == "holes":
        assert 1 <= len(p.holes) == len(t.holes) <= 2
        s = float(p.meta["spacing_mm"])
        for h, rim in zip(p.holes, t.holes):
            assert 6 <= len(h) <= 16
            assert _signed_area((rim - c) @ e.T) < 0  # holes run clockwise
            assert _signed_area((p.points[h] - c) @ e.T) < 0
            ring = p.points[np.append(h, h[0])]
            assert np.linalg.norm(np.diff(ring, axis=0), axis=1).max() < s
    else:
        assert p.holes == [] and t.holes == ()


@pytest.mark.parametrize("i", range(6))
def test_notches_are_square_and_true_to_size_on_the_plate(i):
    """A notch is cut square in the flat plate and stays so once formed: its four corners'
    chords meet at right angles on the plate itself (not only in the layout plane, a chart up
    to ~15 deg off square on twisted and hull sheets), its mouth and sides as wide and deep as
    drawn (the plates alternate analytic and hull sheets)."""
    f = plate_of("outline", "notched", i)
    assert f.plate.meta["notch_square_on"] == "sheet"
    c, e = _frame(f.truth)
    xy = (f.truth.corners - c) @ e.T
    k = len(xy)
    u, v = xy - np.roll(xy, 1, axis=0), np.roll(xy, -1, axis=0) - xy
    turn = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    concave = np.flatnonzero(turn < 0).tolist()
    assert len(concave) == 2 and (concave[1] - concave[0]) % k in (1, k - 1)
    first = concave[0] if (concave[1] - concave[0]) % k == 1 else concave[1]
    a, c1, c2, b = (f.truth.corners[(first + step) % k] for step in (-1, 0, 1, 2))

    def angle(at, x, y):
        u, v = x - at, y - at
        return np.degrees(np.arccos(u @ v / np.linalg.norm(u) / np.linalg.norm(v)))

    for at, x, y in ((a, b, c1), (b, a, c2), (c1, a, c2), (c2, b, c1)):
        assert abs(angle(at, x, y) - 90.0) < 0.05
    assert np.linalg.norm(b - a) == pytest.approx(f.plate.meta["notch_width_mm"], abs=0.1)
    for side in (c1 - a, c2 - b):
        assert np.linalg.norm(side) == pytest.approx(f.plate.meta["notch_depth_mm"], abs=0.1)


def test_an_outline_that_zig_zags_between_its_corners_is_redrawn():
    """A true outline turns sharply only at its corners: a seam whose cut jumped between
    branches (a 250 mm saw-tooth along a flat bottom's seam, fresh held-out split seed 27182818
    hull-flat-bottom-008 before this rule) makes the plate be drawn again."""

    from plate_recon.lab.fieldplates.kinds import _sharp_turns_off_corners

    t = np.linspace(0.0, 1.0, 50, endpoint=False)
    side = [np.c_[4000 * t, 0 * t], np.c_[4000 + 0 * t, 2000 * t],
            np.c_[4000 - 4000 * t, 2000 + 0 * t], np.c_[0 * t, 2000 - 2000 * t]]
    outline = np.c_[np.vstack(side), np.zeros(200)]
    square = SimpleNamespace(outline=outline, corner_index=np.array([0, 50, 100, 150]))
    assert _sharp_turns_off_corners(square) == 0
    outline[20:23, 1] -= [0.0, 250.0, 0.0]  # one tooth in the first edge
    assert _sharp_turns_off_corners(square) == 3


def _bicubic_face(name: str, poles: np.ndarray, knots_u: np.ndarray, knots_v: np.ndarray
                  ) -> HullFace:
    """A full-scale (mm) bicubic B-spline face over the unit parameter square."""
    from plate_recon.fitting.occ import occ_surface

    net = SimpleNamespace(poles=poles, degree=3, knots_u=knots_u, knots_v=knots_v)
    return HullFace(hull=name, index=0, surface=occ_surface(net), bounds=(0.0, 1.0, 0.0, 1.0),
                    scale=1.0)


def _kinked_plane() -> HullFace:
    """A flat 6 x 3 m face whose u lines turn by 15 deg in its plane at the C0 knot u = 0.5
    (a triple knot): smooth as a surface, kinked as a parametrisation (as Series 60 at
    u = 0.6406)."""
    xs = np.linspace(0.0, 6000.0, 7)
    drift = np.maximum(0.0, xs - 3000.0) * np.tan(np.radians(15.0))
    ys = np.linspace(0.0, 3000.0, 4)
    poles = np.stack([np.c_[np.full(4, x), ys + d, np.zeros(4)] for x, d in zip(xs, drift)])
    return _bicubic_face("kinked", poles, np.r_[[0.0] * 4, [0.5] * 3, [1.0] * 4],
                         np.r_[[0.0] * 4, [1.0] * 4])


def test_a_chart_across_a_c0_knot_line_says_so():
    """A straight layout edge across a C0 knot line turns within the surface, so outline plates
    are redrawn where they would cross one (kinds._outline_kind)."""
    face = _kinked_plane()
    u_knots, v_knots = face.c0_knots()
    assert u_knots == pytest.approx([0.5]) and v_knots.size == 0
    assert [k.size for k in _tiny_hulls().faces["tiny"][0].c0_knots()] == [0, 0]
    sheet = face.sheet(np.array([0.35, 0.5]), np.array([0.3, 0.45]), along_u=True, flip=False)
    # the layout line b = 600 mm, off the chart's centre line, runs straight on the plane
    # until the knot line and turns there
    a = np.linspace(-1200.0, 1200.0, 241)
    line = sheet.exact(np.c_[a, np.full_like(a, 600.0)])
    step = np.diff(line[:, :2], axis=0)
    heading = np.degrees(np.arctan2(step[:, 1], step[:, 0]))
    assert np.ptp(heading[:60]) < 0.01 and np.ptp(heading) > 5.0
    square = np.array([[-400.0, -400.0], [400.0, -400.0], [400.0, 400.0], [-400.0, 400.0]])
    assert not sheet.kinked(square)              # around the centre (u = 0.35)
    assert sheet.kinked(square + [1100.0, 0.0])  # across u = 0.5
    assert analytic_sheet(np.random.default_rng(0)).kinked is None


@pytest.mark.parametrize("kind", ["l-shape", "holes"])
def test_outline_kinds_on_a_real_hull(kind):
    """Odd outline plates are drawn on a hull chart: still the promised corners and holes."""
    f = plate_of("outline", kind, 1)
    assert f.plate.meta["surface"] == "hull" and f.plate.meta["hull"] == "tiny"
    _check_common(f)
    assert len(f.plate.corners) == CORNER_COUNTS[kind]
    assert (len(f.plate.holes) > 0) == (kind == "holes")


def test_truth_area_matches_a_triangulated_estimate():
    for set_name, kind in [("analytic", "bilge-turn"), ("outline", "holes"), ("outline", "l-shape"),
                           ("analytic", "twisted")]:
        t = plate_of(set_name, kind).truth
        c, e = _frame(t)
        pts = np.vstack([t.surface_points, t.outline, *t.holes])
        xy = (pts - c) @ e.T
        tri = Delaunay(xy)
        cen = xy[tri.simplices].mean(axis=1)
        from matplotlib.path import Path as MPath

        keep = MPath((t.outline - c) @ e.T).contains_points(cen)
        for h in t.holes:
            keep &= ~MPath((h - c) @ e.T).contains_points(cen)
        v = pts[tri.simplices[keep]]
        area = 0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1).sum()
        assert area == pytest.approx(t.area_mm2, rel=3e-3)
        assert 1000 <= len(t.surface_points) <= 2000
        assert np.allclose(np.linalg.norm(t.normals, axis=1), 1.0)


# --------------------------------------------------------------------------------------------
# plates cut from a real hull surface


@pytest.mark.parametrize("kind", ["side", "bilge"])
def test_hull_cuts_follow_frames_and_lie_on_the_hull(kind):
    from OCP.GeomAPI import GeomAPI_ProjectPointOnSurf
    from OCP.gp import gp_Pnt

    f = plate_of("hull", kind)
    p, t = f.plate, f.truth
    _check_common(f)
    assert p.meta["hull"] == "tiny" and p.meta["butts"] == "frame"
    # butts are frames: the points of edges 1 and 3 share one x each (to a micrometre)
    edges = _loop_edges(p)
    for e in (1, 3):
        x = p.points[edges[e], 0]
        assert np.ptp(x) < 1e-3
    # seams are not frames, and the plate is a full-size shell plate
    assert np.ptp(p.points[edges[0], 0]) > 3000
    # every point lies on the hull itself (model scale in the file: 1/40)
    face = _tiny_hulls().faces["tiny"][int(p.meta["face"])]
    for q in p.points[::5]:
        proj = GeomAPI_ProjectPointOnSurf(gp_Pnt(*(q / 40.0).tolist()), face.surface)
        assert proj.NbPoints() > 0 and proj.LowerDistance() * 40.0 < 1e-3
    assert t.area_mm2 > 5e6


def _sheared_side() -> HullFace:
    """A flat ship side (y = 8 m, 40 m long, 12 m deep) whose v lines lean by 15 deg in its
    plane above the C0 knot v = 0.75 (z = 0): a parametrisation the chart's 40 x 40 sample
    misses by some 25 mm along the surface there, as Series 60's near its waterline."""
    xs = np.linspace(-20_000.0, 20_000.0, 4)
    zs = np.r_[np.linspace(-6000.0, 0.0, 4), np.linspace(0.0, 6000.0, 4)[1:]]
    lean = np.maximum(0.0, zs) * np.tan(np.radians(15.0))
    poles = np.stack([np.c_[x + lean, np.full(7, 8000.0), zs] for x in xs])
    face = _bicubic_face("sheared", poles, np.r_[[0.0] * 4, [1.0] * 4],
                         np.r_[[0.0] * 4, [0.75] * 3, [1.0] * 4])
    face.grid = face.sample_grid(24)
    return face


def test_frame_butts_stay_on_their_planes_where_the_chart_interpolant_is_off():
    """The cuts meet the hull itself, not the chart's fast interpolant: across a parameter
    line where the face's parametrisation turns, butts cut on the interpolant came out 23-26
    mm off their frame planes (Series 60 plates up to 10 mm, stop 37)."""
    from plate_recon.lab.fieldplates.hullcuts import cut_plate

    lib = HullLibrary(files={})
    lib.faces["sheared"] = [_sheared_side()]
    rng = np.random.default_rng(3)
    across = 0
    t = np.linspace(0.0, 1.0, 201)
    for _ in range(40):
        try:
            sheet, outline, _ = cut_plate(rng, lib, "side")
        except ValueError:
            continue
        corners = np.array([edge.start for edge in outline.edges])
        across += bool(sheet.kinked(corners))
        for butt in (outline.edges[1], outline.edges[3]):
            assert butt.label == "butt"
            assert np.ptp(sheet.exact(butt.at(t))[:, 0]) < 1e-3
        if across == 2:
            break
    assert across == 2


def test_a_cut_through_a_scan_point_is_found_there():
    """A cut that is zero exactly on a point of the coarse scan across the chord (a frame
    butt on a flat side, straight in the layout: -0.0 there) is found there, not one scan
    step off (the bracket beside it, taken on a rounding of the two brackets' distances,
    was bisected to its far end: 172.8 mm off on a flat test side)."""
    from plate_recon.lab.fieldplates.layout import cut_edge

    t = np.linspace(0.0, 1.0, 11)
    for chord in (1141.0, 1500.0, 2303.0):  # 1141: the near bracket is the one beyond
        edge = cut_edge(lambda ab: -(ab[:, 0] - 500.0), np.array([500.0, 0.0]),
                        np.array([500.0, chord]))
        assert np.abs(edge.offset(t)).max() < 1e-6
        assert np.allclose(edge.at(t)[:, 0], 500.0)


# --------------------------------------------------------------------------------------------
# seeds, files, command line


@pytest.mark.parametrize("kind", ["rows", "sparse-uneven"])
def test_reproducible_and_seeded(kind):
    a = plate_of("hard", kind, 1)
    rng = np.random.default_rng(_seed(SEED, "hard", kind, 1))
    b = make_plate(rng, kind, set_name="hard", name=f"hard-{kind}-001")
    np.testing.assert_array_equal(a.plate.points, b.plate.points)
    np.testing.assert_array_equal(a.plate.labels, b.plate.labels)
    np.testing.assert_array_equal(a.plate.loop, b.plate.loop)
    np.testing.assert_array_equal(a.truth.outline, b.truth.outline)
    assert a.plate.meta == b.plate.meta
    other = plate_of("hard", kind, 1, seed=fp.HELDOUT_SEED)
    assert other.plate.n != a.plate.n or not np.allclose(other.plate.points, a.plate.points)
    assert fp.DEV_SEED != fp.HELDOUT_SEED


def test_files_round_trip(tmp_path):
    f = plate_of("outline", "holes")
    csv = fp.write_field_plate(f, tmp_path)
    back = read_plate(csv)
    assert back.set_name == "outline" and back.kind == "holes" and back.name == f.plate.name
    np.testing.assert_allclose(back.points, f.plate.points, atol=1e-4)
    np.testing.assert_array_equal(back.labels, f.plate.labels)
    np.testing.assert_array_equal(back.corners, f.plate.corners)
    np.testing.assert_array_equal(back.loop, f.plate.loop)
    assert [h.tolist() for h in back.holes] == [h.tolist() for h in f.plate.holes]
    assert back.meta["pattern"] == f.plate.meta["pattern"]
    truth = fp.read_truth(csv)
    np.testing.assert_array_equal(truth.surface_points, f.truth.surface_points)
    assert len(truth.holes) == len(f.truth.holes) and truth.area_mm2 == f.truth.area_mm2


def test_cli_writes_sets_and_evaluate_reads_them(tmp_path, capsys):
    out = tmp_path / "indep"
    assert main(["make-dataset", str(out), "--generator", "independent", "--split", "dev",
                 "--sets", "hard,hull", "--per-kind", "1", "--hulls", str(tmp_path / "none")]) == 0
    err = capsys.readouterr().err
    assert "skipped" in err
    csvs = sorted((out / "hard").glob("*.csv"))
    analytic_hard = [k for k, _ in fp.SETS["hard"] if k not in fp.sets.HULL_KINDS]
    assert [c.stem for c in csvs] == sorted(f"hard-{k}-000" for k in analytic_hard)
    assert all(fp.truth_path(c).is_file() for c in csvs) and not (out / "hull").exists()
    md = tmp_path / "t.md"
    assert main(["evaluate", str(out), "--methods", "topo", "--markdown", str(md)]) == 0
    table = md.read_text()
    assert "| hard | sparse | 1 |" in table and f"| hard | **all** | {len(analytic_hard)} |" in table
    assert main(["make-dataset", str(out), "--generator", "independent", "--sets", "nope"]) == 1


def test_cli_writes_only_the_kinds_asked_for(tmp_path):
    out = tmp_path / "indep"
    other = out / "hard" / "hard-sparse-000.csv"
    other.parent.mkdir(parents=True)
    other.write_text("left alone")
    assert main(["make-dataset", str(out), "--generator", "independent", "--split", "dev",
                 "--sets", "hard", "--kinds", "sparse-uneven", "--per-kind", "2",
                 "--hulls", str(tmp_path / "none")]) == 0
    assert sorted(c.name for c in (out / "hard").iterdir()) == [
        "hard-sparse-000.csv", "hard-sparse-uneven-000.csv", "hard-sparse-uneven-000.truth.npz",
        "hard-sparse-uneven-001.csv", "hard-sparse-uneven-001.truth.npz"]
    assert other.read_text() == "left alone"
    back = read_plate(out / "hard" / "hard-sparse-uneven-001.csv")
    np.testing.assert_allclose(back.points, plate_of("hard", "sparse-uneven", 1).plate.points, atol=1e-4)
    assert main(["make-dataset", str(out), "--generator", "independent", "--sets", "hard",
                 "--kinds", "ordinary"]) == 1


def test_cli_seed_makes_a_fresh_split(tmp_path):
    # --seed replaces the split's seed: the plates of another seed's generator, not the split's.
    out = tmp_path / "fresh"
    assert main(["make-dataset", str(out), "--generator", "independent", "--split", "heldout",
                 "--sets", "hard", "--kinds", "sparse", "--per-kind", "1", "--seed", "61803398",
                 "--hulls", str(tmp_path / "none")]) == 0
    back = read_plate(out / "hard" / "hard-sparse-000.csv")
    np.testing.assert_allclose(back.points, plate_of("hard", "sparse", 0, seed=61803398).plate.points,
                               atol=1e-4)
    held = plate_of("hard", "sparse", 0, seed=fp.HELDOUT_SEED).plate
    assert held.n != back.n or not np.allclose(held.points, back.points, atol=1.0)
