"""Tests of trimmed faces (issue 12): any outline, holes, orientation, bad loops."""

from __future__ import annotations

import numpy as np
import pytest
from OCP.BRep import BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Curve2d, BRepAdaptor_Surface
from OCP.BRepCheck import BRepCheck_Analyzer
from OCP.BRepClass import BRepClass_FaceClassifier
from OCP.BRepGProp import BRepGProp
from OCP.BRepLProp import BRepLProp_SLProps
from OCP.gp import gp_Pnt2d
from OCP.GProp import GProp_GProps
from OCP.TopAbs import TopAbs_EDGE, TopAbs_IN, TopAbs_OUT, TopAbs_REVERSED
from OCP.TopExp import TopExp_Explorer

from cad_export.writers import topods_cast
from plate_recon.config import ReconConfig
from plate_recon.errors import FitError
from plate_recon.fitting import (
    PCurve,
    TrimmedSurfaceFit,
    fit_coons_surface,
    fit_trimmed_surface,
    occ_face,
    occ_trimmed_face,
    orient_fit,
    reverse_fit,
    surface_distances,
    trimmed_outline,
)
from plate_recon.fitting.occ_trimmed import occ_pcurve, wire_counts
from plate_recon.fitting.orientation import normal_is_wanted, plate_centre
from plate_recon.geometry.polygons import points_in_polygon
from plate_recon.lab.labelled import fit_labelled_trimmed
from plate_recon.lab.outlines import analytic_outline_plate

# ------------------------------------------------------------------------ helpers


def occ_area(face) -> float:
    props = GProp_GProps()
    BRepGProp.SurfaceProperties_s(face, props)
    return props.Mass()


def true_samples(plate, m: int = 1500, *, inside: bool = True, seed: int = 1) -> np.ndarray:
    """True surface points inside the plate (off its holes), or inside its holes."""
    g = np.random.default_rng(seed).uniform(0, 1, (m, 2))
    if inside:
        keep = points_in_polygon(g, plate.outline_uv)
        for h in plate.holes_uv:
            keep &= ~points_in_polygon(g, h)
    else:
        keep = np.zeros(len(g), dtype=bool)
        for h in plate.holes_uv:
            keep |= points_in_polygon(g, h)
    return plate.surface(g[keep])


def classify(face, fit, xyz: np.ndarray) -> np.ndarray:
    """TopAbs state of each point's foot point on the face (via the uv of the fit)."""
    _, uv = surface_distances(fit, xyz)
    return np.array([BRepClass_FaceClassifier(face, gp_Pnt2d(float(u), float(v)), 1e-7).State()
                     for u, v in uv])


def face_normal(face, uv) -> np.ndarray:
    """Unit normal of a face (its orientation applied) at surface parameters uv."""
    props = BRepLProp_SLProps(BRepAdaptor_Surface(face), float(uv[0]), float(uv[1]), 1, 1e-9)
    n = props.Normal()
    out = np.array([n.X(), n.Y(), n.Z()])
    return -out if face.Orientation() == TopAbs_REVERSED else out


@pytest.fixture(scope="module")
def l_plate():
    """An L-shaped plate (6 corners, one concave) rolled by 60 deg across its girth."""
    return analytic_outline_plate(3, kind="L", surface_kind="rolled", n_points=70, turn_deg=60.0)


@pytest.fixture(scope="module")
def l_fit(l_plate):
    return fit_labelled_trimmed(l_plate)


@pytest.fixture(scope="module")
def hole_plate():
    """A four-sided doubly curved plate with two holes."""
    return analytic_outline_plate(5, kind="hole2", surface_kind="rolled-bent", n_points=80,
                                  turn_deg=40.0)


@pytest.fixture(scope="module")
def hole_fit(hole_plate):
    return fit_labelled_trimmed(hole_plate)


# ------------------------------------------------------------------------ curves


def test_closed_pcurve_matches_occt_and_reverses():
    rng = np.random.default_rng(0)
    curve = PCurve(control_points=rng.uniform(0, 1, (7, 2)), knots=np.linspace(0, 1, 8),
                   params=np.zeros(1), closed=True)
    geom = occ_pcurve(curve)
    assert geom.IsPeriodic()
    t = np.linspace(0.0, 1.0, 29)
    occ = np.array([[geom.Value(float(x)).X(), geom.Value(float(x)).Y()] for x in t])
    np.testing.assert_allclose(curve.evaluate(t), occ, atol=1e-14)
    np.testing.assert_allclose(curve.reversed().evaluate(t), curve.evaluate(1 - t), atol=1e-14)
    # C2 across the seam: the periodic basis has no end.
    d = curve.evaluate(np.array([1e-9, 1 - 1e-9]), derivatives=2)
    np.testing.assert_allclose(d[2, 0], d[2, 1], rtol=1e-5)


def test_flattening_keeps_lengths_on_a_plate_rolled_by_85_deg():
    """The start parameters of a plate turning 85 deg across its girth: the conformal map keeps
    the lengths (the plane projection shrinks them by up to cos 42.5 deg = 0.74)."""
    from plate_recon.fitting.start_params import start_parameters

    plate = analytic_outline_plate(8, kind="hole1", surface_kind="rolled", n_points=120,
                                   turn_deg=85.0, placed=False)
    holes = [np.asarray(h) for h in plate.holes]
    uv, conformal = start_parameters(plate.points, np.asarray(plate.loop), holes)
    assert conformal
    true_xy = plate.uv * np.asarray(plate.size)            # isometric plane coordinates, mm
    i, j = np.triu_indices(plate.n, 1)
    d_flat = np.linalg.norm(uv[i] - uv[j], axis=1)
    d_true = np.linalg.norm(true_xy[i] - true_xy[j], axis=1)
    assert np.max(np.abs(d_flat / d_true - 1)) < 0.02
    from plate_recon.geometry.frames import plate_frame

    c, frame = plate_frame(plate.points)
    proj = (plate.points - c) @ frame[:2].T
    d_proj = np.linalg.norm(proj[i] - proj[j], axis=1)
    assert np.max(np.abs(d_proj / d_true - 1)) > 0.15        # what the projection would do


# ------------------------------------------------------------------------ L-shaped plate


def test_l_plate_fits_the_true_surface_and_area(l_plate, l_fit):
    assert isinstance(l_fit, TrimmedSurfaceFit)
    assert l_fit.n_corners == 6 and l_fit.holes == ()
    assert l_fit.rmse < 0.1                                    # mm, noise-free points
    true = surface_distances(l_fit, true_samples(l_plate))[0]
    assert np.sqrt(np.mean(true**2)) < 0.5                     # mm, against the TRUE surface
    assert l_fit.area == pytest.approx(l_plate.true_area, rel=0.01)
    # The untrimmed rectangle would be ~1/0.74 larger: the trim really cuts the L.
    assert l_fit.area < 0.8 * np.prod(l_fit.lengths)


def test_l_plate_face_is_valid_with_one_outer_wire(l_plate, l_fit):
    face = occ_trimmed_face(l_fit)
    assert BRepCheck_Analyzer(face).IsValid()
    assert wire_counts(face) == (1, 0)
    edges = TopExp_Explorer(face, TopAbs_EDGE)
    n_edges = 0
    while edges.More():
        edge = topods_cast(edges.Current(), "Edge")
        assert BRep_Tool.Curve_s(edge, 0.0, 1.0) is not None          # a 3-D curve
        assert BRepAdaptor_Curve2d(edge, face).GetType() is not None   # and a pcurve
        n_edges += 1
        edges.Next()
    assert n_edges == 6
    assert occ_area(face) == pytest.approx(l_fit.area, rel=1e-4)
    assert l_fit.occ_face is not None


def test_l_plate_concave_corner_stays_sharp(l_plate, l_fit):
    """The edges meeting at the concave corner keep the true 90 deg turn (no rounding), and
    the corner is where it should be."""
    concave = int(np.flatnonzero(l_plate.concave)[0])
    assert concave == 3                                          # the L's inner corner
    corner_true = l_plate.points[l_plate.corners[concave]]
    into, out_of = l_fit.outer[concave - 1], l_fit.outer[concave]
    eps = 1e-6
    a = l_fit.evaluate(into.evaluate(np.array([1.0 - eps, 1.0])))
    b = l_fit.evaluate(out_of.evaluate(np.array([0.0, eps])))
    np.testing.assert_allclose(a[1], b[0], atol=1e-9)            # C0: the curves meet
    assert np.linalg.norm(a[1] - corner_true) < 0.1              # mm
    t_in, t_out = a[1] - a[0], b[1] - b[0]
    cos = t_in @ t_out / np.linalg.norm(t_in) / np.linalg.norm(t_out)
    assert np.degrees(np.arccos(cos)) == pytest.approx(90.0, abs=3.0)
    # The outline turns right there (concave) and left at the convex corners, in uv.
    turn = []
    for i in range(6):
        t1 = l_fit.outer[i - 1].evaluate(np.array([1.0]), derivatives=1)[1, 0]
        t2 = l_fit.outer[i].evaluate(np.array([0.0]), derivatives=1)[1, 0]
        turn.append(t1[0] * t2[1] - t1[1] * t2[0])
    assert [i for i, z in enumerate(turn) if z < 0] == [concave]


def test_a_missed_corner_shows_in_the_rim_offsets(l_plate, l_fit):
    """Fitted with the concave corner missed (its two chains merged), the smooth edge cuts the
    corner: the rim points lie far from their trim curve, a reason to review the plate."""
    from plate_recon.lab.labelled import labelled_chains

    chains = labelled_chains(l_plate.loop, l_plate.corners)
    merged = chains[:2] + [np.concatenate([chains[2], chains[3][1:]])] + chains[4:]
    interior = l_plate.points[l_plate.interior_index]
    wrong = fit_trimmed_surface([l_plate.points[c] for c in merged], [], interior)
    assert l_fit.rim_offsets.shape == (l_fit.n_outline,)
    assert l_fit.rim_max_error < 1.0                   # mm: the right outline
    assert wrong.rim_max_error > 10.0 * l_fit.rim_max_error
    assert wrong.rim_max_error > 5.0


@pytest.mark.parametrize(("kind", "corners"), [("triangle", 3), ("pentagon", 5), ("notch", 8)])
def test_other_outlines_give_valid_faces(kind, corners):
    plate = analytic_outline_plate(11, kind=kind, surface_kind="saddle", n_points=60)
    fit = fit_labelled_trimmed(plate)
    assert fit.n_corners == corners
    face = occ_trimmed_face(fit)
    assert wire_counts(face) == (1, 0)
    assert fit.area == pytest.approx(plate.true_area, rel=0.01)
    true = surface_distances(fit, true_samples(plate))[0]
    assert np.sqrt(np.mean(true**2)) < 0.5


# ------------------------------------------------------------------------ holes


def test_two_holes_give_two_inner_wires_and_stay_open(hole_plate, hole_fit):
    assert len(hole_fit.holes) == 2 and hole_fit.hole_sizes == tuple(len(h) for h in hole_plate.holes)
    face = occ_trimmed_face(hole_fit)
    assert BRepCheck_Analyzer(face).IsValid()
    assert wire_counts(face) == (1, 2)
    assert hole_fit.area == pytest.approx(hole_plate.true_area, rel=0.01)
    assert occ_area(face) == pytest.approx(hole_fit.area, rel=1e-4)
    assert wire_counts(occ_face(hole_fit)) == (1, 2)            # occ_face dispatches on the kind
    # Points well inside a hole are outside the face: no surface across the holes.
    in_holes = true_samples(hole_plate, 3000, inside=False)
    assert len(in_holes) > 30
    centre_dist = [np.min(np.linalg.norm(hole_plate.surface(h)[:, None] - in_holes[None], axis=2),
                          axis=0) for h in hole_plate.holes_uv]
    deep = in_holes[np.min(centre_dist, axis=0) > 20.0]          # > 20 mm from the true rim
    assert np.all(classify(face, hole_fit, deep) == TopAbs_OUT)
    # ... and points of the plate away from its loops are inside.
    plate_pts = true_samples(hole_plate, 400)
    states = classify(face, hole_fit, plate_pts)
    assert np.mean(states == TopAbs_IN) > 0.9
    # The loops as 3-D polylines, outline first.
    loops = trimmed_outline(hole_fit)
    assert len(loops) == 3 and all(lp.shape[1] == 3 for lp in loops)


def test_hole_rims_get_their_own_distances(hole_plate, hole_fit):
    """distances / uv are in the order chains, hole rims, interior and match the points."""
    n_out = len(hole_plate.loop)
    assert hole_fit.n_outline == n_out
    assert len(hole_fit.points) == hole_plate.n
    d, _ = surface_distances(hole_fit, hole_fit.points, uv0=hole_fit.uv)
    np.testing.assert_allclose(np.abs(d), np.abs(hole_fit.distances), atol=1e-6)
    rim = hole_fit.points[n_out:n_out + hole_fit.hole_sizes[0]]
    np.testing.assert_allclose(rim, hole_plate.points[hole_plate.holes[0]], atol=1e-9)


# ------------------------------------------------------------------------ accuracy, options


def test_noisy_plate_is_smoothed_not_interpolated():
    plate = analytic_outline_plate(21, kind="L", surface_kind="rolled-bent", n_points=120,
                                   noise_mm=1.0, turn_deg=30.0)
    fit = fit_labelled_trimmed(plate)
    true = surface_distances(fit, true_samples(plate))[0]
    assert np.sqrt(np.mean(true**2)) < 1.0                     # below the noise sigma
    assert 0.5 < fit.rmse < 1.5                                # the noise is left in the residual
    assert fit.area == pytest.approx(plate.true_area, rel=0.01)


def test_fixed_net_and_fairing_options():
    plate = analytic_outline_plate(2, kind="pentagon", n_points=50, turn_deg=20.0)
    fit = fit_labelled_trimmed(plate, config=ReconConfig(n_ctrl=9, fairing_weight=1e-3))
    assert fit.n_ctrl == (9, 9)
    assert fit.fairing_weight == 1e-3 and fit.curve_fairing_weight == 1e-3


def test_four_sided_plate_matches_the_coons_path():
    plate = analytic_outline_plate(4, kind="quad", surface_kind="rolled", n_points=80,
                                   turn_deg=50.0)
    trimmed = fit_labelled_trimmed(plate)
    from plate_recon.lab.labelled import fit_labelled

    coons = fit_labelled(plate)
    samples = true_samples(plate)
    rms_t = np.sqrt(np.mean(surface_distances(trimmed, samples)[0] ** 2))
    rms_c = np.sqrt(np.mean(surface_distances(coons, samples)[0] ** 2))
    assert rms_t < max(3.0 * rms_c, 0.15)                       # mm
    assert occ_area(occ_face(coons)) == pytest.approx(trimmed.area, rel=2e-3)


# ------------------------------------------------------------------------ orientation



def test_orientation_default_rule_and_towards_a_point_on_trimmed_fits(l_plate, l_fit):
    """Default: away from the centre plane y = 0; towards a point: that side. Reversing keeps
    the face valid, the outline counter-clockwise, the distances and the area."""
    # The plate is on the ship's side (y > 0 ... ) or bottom; the rule decides per plate.
    oriented = orient_fit(l_fit)
    centre, normal = plate_centre(oriented)
    assert normal_is_wanted(centre, normal)
    flipped = reverse_fit(oriented)
    c2, n2 = plate_centre(flipped)
    np.testing.assert_allclose(c2, centre, atol=1e-6)
    np.testing.assert_allclose(n2, -normal, atol=1e-9)
    assert not normal_is_wanted(c2, n2)
    assert orient_fit(flipped).reversed_u == oriented.reversed_u
    # Invariants of the reversed fit.
    np.testing.assert_allclose(flipped.distances, -oriented.distances)
    np.testing.assert_allclose(flipped.evaluate(flipped.uv), oriented.evaluate(oriented.uv),
                               atol=1e-9)
    assert flipped.area == pytest.approx(oriented.area, rel=1e-5)
    loops = flipped.loops_uv()
    from plate_recon.geometry.polygons import signed_area

    assert signed_area(loops[0]) > 0
    for a, b in zip(trimmed_outline(flipped), trimmed_outline(oriented)[::1], strict=True):
        assert min(np.linalg.norm(a - b[0], axis=1)) < 1e-6    # the same loop, other sense
    for fit in (oriented, flipped):
        face = occ_trimmed_face(fit)
        assert wire_counts(face) == (1, 0)
        uv = fit.uv[np.argmin(np.linalg.norm(fit.points - fit.points.mean(0), axis=1))]
        np.testing.assert_allclose(face_normal(face, uv), plate_centre(fit)[1], atol=1e-6)
    # Towards a point: on either side of the plate.
    for side in (1.0, -1.0):
        target = centre + side * 5000.0 * normal
        towards = orient_fit(l_fit, towards=tuple(target))
        c3, n3 = plate_centre(towards)
        assert n3 @ (target - c3) > 0


def test_orientation_of_trimmed_fit_with_holes(hole_fit):
    flipped = reverse_fit(hole_fit)
    face = occ_trimmed_face(flipped)
    assert wire_counts(face) == (1, 2)
    assert occ_area(face) == pytest.approx(hole_fit.area, rel=1e-4)
    # The trim loops are computed once per fit (read-only) and afresh for the reversed fit,
    # whose parameter square is mirrored: its loops are not the original's.
    loops = hole_fit.loops_uv()
    assert all(a is b for a, b in zip(loops, hole_fit.loops_uv(), strict=True))
    assert not any(loop.flags.writeable for loop in loops)
    assert not np.allclose(flipped.loops_uv()[0], loops[0])


def test_orientation_rule_cases():
    up, down = np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0])
    tilt = np.array([0.0, np.sin(np.radians(5)), -np.cos(np.radians(5))])
    assert normal_is_wanted([0, 3000, 0], down) and not normal_is_wanted([0, 3000, 0], up)
    assert normal_is_wanted([0, 3000, 0], tilt)                  # within 10 deg: down
    side = np.array([0.0, 1.0, 0.0])
    assert normal_is_wanted([0, 8000, 5000], side)               # starboard: +y outward
    assert not normal_is_wanted([0, -8000, 5000], side)          # port: -y outward
    assert normal_is_wanted([0, -8000, 5000], -side)
    bilge = np.array([0.0, np.sin(np.radians(45)), -np.cos(np.radians(45))])
    assert normal_is_wanted([0, 9000, 800], bilge)
    # On the centre plane: down, or forward when horizontal.
    assert normal_is_wanted([0, 0, 500], np.array([0.6, 0.0, -0.8]))
    assert normal_is_wanted([0, 0, 500], np.array([1.0, 0.0, 0.0]))
    assert not normal_is_wanted([0, 0, 500], np.array([-1.0, 0.0, 0.0]))
    # Towards a point overrides the rule.
    assert normal_is_wanted([0, 3000, 0], up, towards=(0, 3000, 100))


def _side_plate_fit(y0: float):
    """A four-sided fit of a vertical side plate at y = y0 (mm), through (x, z)."""
    rng = np.random.default_rng(0)

    def surf(uv):
        u, v = uv[:, 0], uv[:, 1]
        return np.stack([6000 * u, y0 + 80 * u * (1 - u) + 40 * v * v, 2500 * v], axis=1)

    t = np.linspace(0, 1, 7)
    z, o = np.zeros_like(t), np.ones_like(t)
    chains = [surf(np.stack(c, 1)) for c in ((t, z), (o, t), (1 - t, o), (z, 1 - t))]
    return fit_coons_surface(chains, surf(rng.uniform(0.05, 0.95, (40, 2))))


@pytest.mark.parametrize("y0", [7000.0, -7000.0])
def test_orientation_of_coons_fits(y0):
    fit = _side_plate_fit(y0)
    oriented = orient_fit(fit)
    centre, normal = plate_centre(oriented)
    assert np.sign(normal[1]) == np.sign(y0)                     # away from y = 0
    other = reverse_fit(oriented)
    assert np.sign(plate_centre(other)[1][1]) == -np.sign(y0)
    # Invariants: same points on the surface, signs of the distances, curves on the edges.
    np.testing.assert_allclose(other.evaluate(other.uv), oriented.evaluate(oriented.uv),
                               atol=1e-9)
    np.testing.assert_allclose(other.distances, -oriented.distances)
    t = np.linspace(0, 1, 11)
    z, o = np.zeros_like(t), np.ones_like(t)
    for curve, uv in zip(other.curves, ((t, z), (o, t), (t, o), (z, t)), strict=True):
        np.testing.assert_allclose(curve.evaluate(t), other.evaluate(np.stack(uv, 1)), atol=1e-9)
    # The OCCT face's normal follows.
    face = occ_face(other)
    assert BRepCheck_Analyzer(face).IsValid()
    assert np.sign(face_normal(face, (0.5, 0.5))[1]) == -np.sign(y0)
    # Towards a point inside the hull (the centre plane).
    inboard = orient_fit(fit, towards=(3000.0, 0.0, 1200.0))
    assert np.sign(plate_centre(inboard)[1][1]) == -np.sign(y0)
    # A local origin counts: the same plate fitted about its own centre.
    local = orient_fit(replace_poles(fit, -np.array([0.0, y0, 0.0])), origin=(0.0, y0, 0.0))
    assert np.sign(plate_centre(local)[1][1]) == np.sign(y0)


def replace_poles(fit, shift):
    from dataclasses import replace

    return replace(fit, poles=fit.poles + shift, points=fit.points + shift)


# ------------------------------------------------------------------------ bad loops


def _lift(xy: np.ndarray) -> np.ndarray:
    """Points (x, y) mm on the gently curved plate z = 1e-5 (x^2 + y^2)."""
    xy = np.asarray(xy, dtype=float)
    return np.column_stack([xy, 1e-5 * (xy**2).sum(1)])


def _square_loop(n: int, size: float) -> list[np.ndarray]:
    """Chains of a square plate with n points per side, counter-clockwise from (-, -)."""
    t = np.linspace(-0.5, 0.5, n)
    sides = [np.stack([t, np.full(n, -0.5)], 1), np.stack([np.full(n, 0.5), t], 1),
             np.stack([-t, np.full(n, 0.5)], 1), np.stack([np.full(n, -0.5), -t], 1)]
    return [_lift(s * size) for s in sides]


def _circle(centre, r, k=10):
    a = np.linspace(0, 2 * np.pi, k, endpoint=False)
    return _lift(np.column_stack([centre[0] + r * np.cos(a), centre[1] + r * np.sin(a)]))


def _interior(size, holes=(), n=8):
    g = (np.arange(n) + 0.5) / n - 0.5
    xy = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2) * size * 0.9
    keep = np.ones(len(xy), dtype=bool)
    for c, r in holes:
        keep &= np.linalg.norm(xy - np.asarray(c), axis=1) > r * 1.3
    return _lift(xy[keep])


def test_a_square_plate_with_a_hole_fits():
    chains = _square_loop(6, 3000.0)
    fit = fit_trimmed_surface(chains, [_circle((200, 100), 400)],
                              _interior(3000, [((200, 100), 400)]))
    assert fit.area == pytest.approx(3000.0**2 - np.pi * 400**2, rel=0.01)
    assert wire_counts(occ_trimmed_face(fit)) == (1, 1)


@pytest.mark.parametrize(("holes", "message"), [
    ([_circle((1400, 0), 400)], "crosses the outline|outside"),         # hole across the edge
    ([_circle((5000, 0), 300)], "outside the outline"),                  # hole off the plate
    ([_circle((1100, 0), 399.9)], "touches the outline|crosses"),        # 0.1 mm from the edge
    ([_circle((0, 0), 500), _circle((300, 0), 500)], "cross"),           # holes crossing
    ([_circle((0, 0), 600), _circle((0, 0), 200)], "inside the other"),  # nested holes
])
def test_bad_holes_raise_fit_error(holes, message):
    chains = _square_loop(6, 3000.0)
    with pytest.raises(FitError, match=message):
        fit_trimmed_surface(chains, holes, _interior(3000))


def test_crossing_outline_raises_fit_error():
    """A bow tie: corners (-,-), (+,-), (-,+), (+,+) joined in that order."""
    corners = np.array([[-1500, -1500], [1500, -1500], [-1500, 1500], [1500, 1500]], float)
    t = np.linspace(0, 1, 6)[:, None]
    chains = [_lift(corners[i] + t * (corners[(i + 1) % 4] - corners[i])) for i in range(4)]
    with pytest.raises(FitError, match="crosses itself"):
        fit_trimmed_surface(chains, [], _interior(3000))


def test_too_few_chains_and_degenerate_input_raise():
    chains = _square_loop(5, 2000.0)
    with pytest.raises(FitError, match="at least 3"):
        fit_trimmed_surface(chains[:2], [], _interior(2000))
    with pytest.raises(FitError, match="hole 0"):
        fit_trimmed_surface(chains, [np.zeros((2, 3))], _interior(2000))
    nan = [c.copy() for c in chains]
    nan[1][2, 0] = np.nan
    with pytest.raises(FitError, match="non-finite"):
        fit_trimmed_surface(nan, [], _interior(2000))


def test_trim_curves_follow_noise_free_rim_points():
    """A sparse noise-free L-shaped plate (26 points, rolled): the outline's trim curves weigh
    their fairing by leave-one-out, as the four-sided path's boundary curves, and pass within
    0.5 mm of every outline point's foot point (pooled GCV had left them 2.3 mm off, its edges
    flattened between the points)."""
    plate = analytic_outline_plate(1090221, kind="L", surface_kind="rolled", n_points=26)
    fit = fit_labelled_trimmed(plate)
    assert len(fit.outer) == 6 and not fit.holes
    assert fit.rim_max_error < 0.5


def test_a_sparse_trimmed_face_takes_its_fairing_weight_by_leave_one_out():
    # An independent-generator dev plate (lab.fieldplates, dev seed 9191, outline-five-corner-011:
    # 21 points about 1 m apart, noise-free) and 200 samples of its true surface. With as many
    # control points as points GCV cannot decide, and the unbiased risk at the outline's (zero)
    # noise took the floor weight: a face through every point that swings between them. The
    # leave-one-out weight of the default "hybrid" criterion, as on the four-sided path, does not.
    from pathlib import Path

    from plate_recon import reconstruct
    from plate_recon.fitting import surface_distances
    from plate_recon.io import read_points

    data = Path(__file__).resolve().parent / "data"
    truth = np.loadtxt(data / "dev_five_corner_sparse_truth.csv", delimiter=",", skiprows=2)
    cloud = read_points(data / "dev_five_corner_sparse.csv")

    def true_rms(criterion):
        result = reconstruct(cloud, config=ReconConfig(fairing_criterion=criterion))
        assert result.trimmed and len(result.corners) == 5
        return float(np.sqrt(np.mean(surface_distances(result.world_surface(), truth)[0] ** 2)))

    assert true_rms("hybrid") < 3.0 < 8.0 < true_rms("gcv")


def test_a_corner_cut_off_at_a_blunt_angle_is_found_and_the_face_is_ok():
    # An independent-generator dev plate (lab.fieldplates, dev seed 6464, outline-five-corner-010:
    # 72 points on a grid): the cut-off corner at point 65 turns the outline by 28 deg between
    # two straight edges. Missed, the four-cornered outline cut across it and the face went to
    # review 93 mm off the true edge; as a corner (geometry.loops.CORNER_BLUNT_DEG) the
    # five-cornered face is right and ok.
    from pathlib import Path

    from plate_recon import reconstruct
    from plate_recon.io import read_points

    path = Path(__file__).resolve().parent / "data" / "dev_five_corner_blunt.csv"
    cloud = read_points(path)
    result = reconstruct(path)
    assert sorted(result.corners.tolist()) == sorted(int(c) for c in cloud.meta["corners"].split(","))
    assert np.array_equal(result.labels != 0, cloud.labels != 0)
    assert result.trimmed and wire_counts(result.occ_face()) == (1, 0)
    assert result.status == "ok" and result.reason == ""
