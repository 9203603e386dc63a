"""Tests of plate_recon.fitting and plate_recon.geometry.bspline (paper section 2.4)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import BSpline

from plate_recon.config import DEFAULT_CONFIG
from plate_recon.errors import FitError
from plate_recon.fitting import (
    control_point_count,
    coons_control_net,
    fit_boundary_curve,
    fit_coons_surface,
    occ_face,
    occ_surface,
    surface_distances,
)
from plate_recon.geometry.bspline import (
    basis_matrices,
    clamped_uniform_knots,
    greville_abscissae,
    surface_derivatives,
    surface_points,
)

CORNERS = np.array([[0.0, 0.0, 0.0], [2400.0, 80.0, 150.0], [2500.0, 1800.0, -60.0],
                    [-100.0, 1700.0, 40.0]])   # non-coplanar: a twisted plate, mm


def bilinear(uv: np.ndarray, corners: np.ndarray = CORNERS) -> np.ndarray:
    u, v = uv[:, :1], uv[:, 1:]
    c0, c1, c2, c3 = corners
    return (1 - u) * (1 - v) * c0 + u * (1 - v) * c1 + u * v * c2 + (1 - u) * v * c3


def known_bicubic(n: int = 7, *, seed: int = 1, bump_mm: float = 60.0):
    """A bicubic with straight, uniformly parametrised edges and a bumpy interior.

    Edge points sampled at equal parameter steps are equally spaced, so chord-length
    parameters equal the true ones and the whole surface can be recovered exactly.
    """
    rng = np.random.default_rng(seed)
    knots = clamped_uniform_knots(n)
    g = greville_abscissae(knots)
    guv = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
    poles = bilinear(guv).reshape(n, n, 3)
    normal = np.cross(CORNERS[1] - CORNERS[0], CORNERS[3] - CORNERS[0])
    normal /= np.linalg.norm(normal)
    poles[1:-1, 1:-1] += rng.uniform(-bump_mm, bump_mm, (n - 2, n - 2, 1)) * normal
    return poles, knots


def chains_of(surface, n_edge: int) -> list[np.ndarray]:
    """Four chains in loop order corner0 -> 1 -> 2 -> 3 -> 0 sampled at equal steps."""
    t = np.linspace(0.0, 1.0, n_edge)
    z, o = np.zeros_like(t), np.ones_like(t)
    uvs = [np.stack([t, z], 1), np.stack([o, t], 1), np.stack([1 - t, o], 1),
           np.stack([z, 1 - t], 1)]
    return [surface(uv) for uv in uvs]


def dome(uv: np.ndarray) -> np.ndarray:
    """A smooth doubly curved plate (elliptic paraboloid over a twisted quad), mm."""
    base = bilinear(uv)
    u, v = uv[:, 0], uv[:, 1]
    return base + np.array([0.0, 0.0, 1.0]) * (120.0 * u * (1 - u) * 4 * v * (1 - v))[:, None]


# --------------------------------------------------------------------------- basis


def test_basis_matches_scipy_with_derivatives():
    rng = np.random.default_rng(0)
    knots = clamped_uniform_knots(9)
    t = np.concatenate([[0.0, 1.0], rng.uniform(0, 1, 300), knots[4:-4]])
    b = basis_matrices(t, knots, derivatives=2)
    coef = rng.normal(size=9)
    spline = BSpline(knots, coef, 3)
    for k in range(3):
        np.testing.assert_allclose(b[k] @ coef, spline(t, nu=k), atol=1e-10 * 10 ** (2 * k))
    np.testing.assert_allclose(b[0].sum(axis=1), 1.0, atol=1e-14)
    assert b[0][0, 0] == 1.0 and b[0][1, -1] == 1.0     # clamped ends


def test_surface_derivatives_match_finite_differences():
    poles, knots = known_bicubic()
    uv = np.array([[0.3, 0.6], [0.71, 0.2]])
    d = surface_derivatives(poles, knots, knots, uv)
    h = 1e-6
    du = (surface_points(poles, knots, knots, uv + [h, 0])
          - surface_points(poles, knots, knots, uv - [h, 0])) / (2 * h)
    dv = (surface_points(poles, knots, knots, uv + [0, h])
          - surface_points(poles, knots, knots, uv - [0, h])) / (2 * h)
    np.testing.assert_allclose(d["Su"], du, atol=1e-4)
    np.testing.assert_allclose(d["Sv"], dv, atol=1e-4)
    np.testing.assert_allclose(d["S"], surface_points(poles, knots, knots, uv), atol=1e-12)


# --------------------------------------------------------------------------- eq. 4


@pytest.mark.parametrize(("n", "k", "m"), [(116, 100, 6), (117, 100, 5), (400, 60, 19),
                                           (100, 100, 4), (60, 50, 4), (200, 56, 14)])
def test_control_point_count_eq4(n, k, m):
    assert control_point_count(n, k) == m


# -------------------------------------------------------------------------- curves


def test_curve_fit_recovers_known_cubic():
    rng = np.random.default_rng(3)
    knots = clamped_uniform_knots(6)
    ctrl = np.cumsum(rng.uniform(100, 400, (6, 3)), axis=0)
    t = np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0, 1, 40)]))
    pts = BSpline(knots, ctrl, 3)(t)
    fit = fit_boundary_curve(pts, n_ctrl=6, params=t)
    np.testing.assert_allclose(fit.control_points, ctrl, atol=1e-6)
    # With its own chord-length parameters the geometry is still reproduced closely.
    dense = BSpline(knots, ctrl, 3)(np.linspace(0, 1, 400))
    chord = fit_boundary_curve(BSpline(knots, ctrl, 3)(np.linspace(0, 1, 60)), n_ctrl=12)
    near = chord.evaluate(np.linspace(0, 1, 4000))
    gap = np.min(np.linalg.norm(dense[:, None] - near[None], axis=2), axis=1)
    assert gap.max() < 0.5        # mm on a ~1500 mm curve (sampling of `near` dominates)


def test_curve_end_points_interpolated_exactly():
    rng = np.random.default_rng(4)
    pts = np.cumsum(rng.uniform(10, 50, (25, 3)), axis=0)
    fit = fit_boundary_curve(pts, n_ctrl=7)
    ends = fit.evaluate(np.array([0.0, 1.0]))
    assert np.array_equal(fit.control_points[0], pts[0])
    assert np.array_equal(fit.control_points[-1], pts[-1])
    np.testing.assert_allclose(ends, pts[[0, -1]], atol=1e-12)


def test_curve_with_two_or_three_points():
    a, b, c = np.array([0.0, 0, 0]), np.array([1000.0, 0, 0]), np.array([500.0, 300.0, 0])
    line = fit_boundary_curve(np.stack([a, b]), n_ctrl=8)
    # Two points: a straight line (every control point on the segment).
    assert np.abs(line.control_points[:, 1:]).max() < 1e-9
    assert np.all(np.diff(line.control_points[:, 0]) > 0)
    arc = fit_boundary_curve(np.stack([a, c, b]), n_ctrl=8)
    # Three points: the smoothest curve through them (the regularised fit interpolates).
    np.testing.assert_allclose(arc.evaluate(arc.params), np.stack([a, c, b]), atol=1e-3)
    assert np.isfinite(arc.control_points).all()


def test_curve_errors():
    with pytest.raises(FitError):
        fit_boundary_curve(np.zeros((1, 3)), n_ctrl=4)
    with pytest.raises(FitError):
        fit_boundary_curve(np.zeros((5, 3)), n_ctrl=4)           # zero length
    with pytest.raises(FitError):
        fit_boundary_curve(np.ones((5, 3)) * np.nan, n_ctrl=4)


# --------------------------------------------------------------------------- Coons


def test_coons_net_exact_on_bilinear_patch():
    nu, nv = 7, 5
    ku, kv = clamped_uniform_knots(nu), clamped_uniform_knots(nv)
    gu, gv = greville_abscissae(ku), greville_abscissae(kv)

    def edge(u, v):
        return bilinear(np.stack(np.broadcast_arrays(u, v), axis=1).astype(float))

    net = coons_control_net(edge(gu, 0.0), edge(1.0, gv), edge(gu, 1.0), edge(0.0, gv),
                            knots_u=ku, knots_v=kv)
    guv = np.stack(np.meshgrid(gu, gv, indexing="ij"), axis=-1).reshape(-1, 2)
    np.testing.assert_allclose(net, bilinear(guv).reshape(nu, nv, 3), atol=1e-9)
    uv = np.random.default_rng(0).uniform(0, 1, (200, 2))
    np.testing.assert_allclose(surface_points(net, ku, kv, uv), bilinear(uv), atol=1e-9)
    # The paper's uniform abscissae (eq. 8) are exact only without twist.
    uniform = coons_control_net(edge(gu, 0.0), edge(1.0, gv), edge(gu, 1.0), edge(0.0, gv),
                                abscissae="uniform")
    assert np.abs(surface_points(uniform, ku, kv, uv) - bilinear(uv)).max() > 0.5


def test_coons_net_rejects_mismatched_corners():
    p = np.zeros((4, 3))
    p[:, 0] = [0, 1, 2, 3]
    with pytest.raises(FitError):
        coons_control_net(p, p + [3, 0, 0], p[::-1] + [0, 5, 0], p * 0 + [0, 0, 9])


# ----------------------------------------------------------------- surface fitting


def scattered(surface, n: int, seed: int = 2) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return surface(rng.uniform(0.03, 0.97, (n, 2)))


def test_fit_recovers_known_bicubic():
    poles, knots = known_bicubic(7)

    def surf(uv):
        return surface_points(poles, knots, knots, uv)

    chains, interior = chains_of(surf, 12), scattered(surf, 150)
    cfg = DEFAULT_CONFIG.with_(n_ctrl=7, tau_mm=1e-9, max_iterations=15)
    exact = fit_coons_surface(chains, interior, config=cfg.with_(fairing_weight=0.0))
    # Round 1 (base-surface parameters) is off by ~0.02 mm; the re-projection rounds
    # converge to the exact surface.
    assert exact.rms_history[0] > 1e-3
    assert exact.rmse < 1e-8 and exact.max_error < 1e-7
    np.testing.assert_allclose(exact.poles, poles, atol=1e-5)
    auto = fit_coons_surface(chains, interior, config=cfg)
    assert auto.fairing_weight > 0
    assert auto.rmse < 0.05            # mm, on +-60 mm bumps: the automatic fairing's bias


def test_orientation_and_corners():
    chains, interior = chains_of(dome, 9), scattered(dome, 60)
    fit = fit_coons_surface(chains, interior)
    corners = fit.evaluate(np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float))
    np.testing.assert_allclose(corners, [c[0] for c in chains], atol=1e-9)
    # v = 0 follows chain 0 and u = 1 follows chain 1.
    assert np.linalg.norm(fit.evaluate(np.array([[0.5, 0.0]])) - dome(np.array([[0.5, 0]]))) < 1
    assert np.linalg.norm(fit.evaluate(np.array([[1.0, 0.5]])) - dome(np.array([[1, 0.5]]))) < 1
    n_b = sum(len(c) - 1 for c in chains)
    assert fit.n_boundary == n_b and fit.points.shape == (n_b + 60, 3)
    assert fit.uv.shape == (n_b + 60, 2) and fit.distances.shape == (n_b + 60,)
    np.testing.assert_allclose(fit.points[n_b:], interior)
    # The default size is eq. 4: 60 interior points -> 8 x 8.
    assert fit.n_ctrl == (control_point_count(n_b + 60, n_b),) * 2 == (8, 8)


def test_errors_are_orthogonal_signed_distances():
    chains, interior = chains_of(dome, 11), scattered(dome, 120)
    fit = fit_coons_surface(chains, interior)
    rng = np.random.default_rng(5)
    uv = rng.uniform(0.1, 0.9, (50, 2))
    d = surface_derivatives(fit.poles, fit.knots_u, fit.knots_v, uv)
    normal = np.cross(d["Su"], d["Sv"])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    offset = rng.uniform(-20, 20, 50)
    dist, found = surface_distances(fit, d["S"] + offset[:, None] * normal)
    np.testing.assert_allclose(dist, offset, atol=1e-8)
    np.testing.assert_allclose(found, uv, atol=1e-9)
    # The stored errors are the same measure for every input point.
    again, _ = surface_distances(fit, fit.points)
    np.testing.assert_allclose(again, fit.distances, atol=1e-7)
    assert fit.rmse == pytest.approx(np.sqrt(np.mean(fit.distances ** 2)))
    assert fit.p95_error <= fit.max_error


def test_noisy_fit_iterates_and_keeps_best():
    rng = np.random.default_rng(6)
    chains = [c + rng.normal(0, 0.3, c.shape) for c in chains_of(dome, 15)]
    interior = scattered(dome, 300) + rng.normal(0, 0.3, (300, 3))
    # The paper's loop alone (the joint boundary round minimises another objective).
    cfg = DEFAULT_CONFIG.with_(tau_mm=0.01, joint_boundary=False)
    fit = fit_coons_surface(chains, interior, config=cfg)
    assert 2 <= fit.iterations <= len(fit.rms_history) <= DEFAULT_CONFIG.max_iterations
    # Round 1 uses the floor weight, round 2 the GCV weight on re-projected parameters
    # (a larger RMS: noise is no longer fitted); the best round from there on is kept.
    assert fit.rms_history[1] > fit.rms_history[0]
    assert fit.rmse == pytest.approx(min(fit.rms_history[1:]))
    assert 0.1 < fit.rmse < 0.3                        # 0.3 mm noise, partly absorbed
    grid = np.stack(np.meshgrid(*[np.linspace(0, 1, 41)] * 2, indexing="ij"), -1).reshape(-1, 2)
    true_dev, _ = surface_distances(fit, dome(grid))
    assert np.sqrt(np.mean(true_dev ** 2)) < 1.0       # mm from the true plate


def test_a_fit_within_tau_at_round_one_is_redone_smoother_where_it_stays_within_tau():
    from plate_recon.fitting.coons import SMOOTH_WITHIN_TAU_REL
    from plate_recon.fitting.fairing import FAIRING_FLOOR_REL

    chains, interior = chains_of(dome, 8), scattered(dome, 40, seed=2)
    cfg = DEFAULT_CONFIG.with_(n_ctrl=7)
    fit = fit_coons_surface(chains, interior, config=cfg)
    floor = fit_coons_surface(chains, interior, config=cfg.with_(fairing_weight=FAIRING_FLOOR_REL))
    # noise-free points: round 1 at the floor weight is already within tau_mm, so the fit is
    # redone at the larger weight, which follows the points less closely but within tau_mm
    assert floor.iterations == 1 and floor.rmse < fit.rmse < cfg.tau_mm
    assert fit.iterations == 1 and fit.fairing_weight == SMOOTH_WITHIN_TAU_REL
    # where the smoother fit would leave tau_mm, the floor-weight fit is kept
    tight = cfg.with_(tau_mm=0.5 * (floor.rmse + fit.rmse))
    kept = fit_coons_surface(chains, interior, config=tight)
    assert kept.fairing_weight == FAIRING_FLOOR_REL and kept.rmse == pytest.approx(floor.rmse)
    # noisy points never come within tau_mm at round 1: the criterion chooses the weight
    rng = np.random.default_rng(6)
    noisy = fit_coons_surface([c + rng.normal(0, 0.3, c.shape) for c in chains],
                              interior + rng.normal(0, 0.3, interior.shape), config=cfg)
    assert noisy.iterations > 1 and noisy.fairing_weight != SMOOTH_WITHIN_TAU_REL


def test_sparse_fit_is_kept_smooth_by_fairing():
    chains, interior = chains_of(dome, 5), scattered(dome, 12, seed=8)
    cfg = DEFAULT_CONFIG.with_(n_ctrl=10)            # 64 unknown control points, 12 points
    faired = fit_coons_surface(chains, interior, config=cfg)
    grid = np.stack(np.meshgrid(*[np.linspace(0, 1, 41)] * 2, indexing="ij"), -1).reshape(-1, 2)
    dev, _ = surface_distances(faired, dome(grid))
    assert faired.rmse < 0.5
    assert np.abs(dev).max() < 12.0                   # mm, on a 120 mm high dome
    # Without fairing the minimum-norm solution is far worse away from the points.
    raw = fit_coons_surface(chains, interior, config=cfg.with_(fairing_weight=0.0))
    dev_raw, _ = surface_distances(raw, dome(grid))
    assert np.abs(dev_raw).max() > 3 * np.abs(dev).max()


def test_few_point_chains():
    chains = chains_of(dome, 3)
    chains[1] = chains[1][[0, -1]]                   # a chain of just its two corners
    fit = fit_coons_surface(chains, scattered(dome, 40))
    corners = fit.evaluate(np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float))
    np.testing.assert_allclose(corners, [c[0] for c in chains], atol=1e-9)
    assert fit.rmse < 2.0 and np.isfinite(fit.poles).all()
    no_interior = fit_coons_surface(chains, np.zeros((0, 3)))
    assert no_interior.points.shape[0] == sum(len(c) - 1 for c in chains)


def test_tolerance_driven_control_points():
    def wavy(uv):
        return bilinear(uv) + np.array([0, 0, 1.0]) * (25 * np.sin(9 * uv[:, 0])
                                                       * np.cos(7 * uv[:, 1]))[:, None]

    chains, interior = chains_of(wavy, 25), scattered(wavy, 100)
    plain = fit_coons_surface(chains, interior)
    tol = plain.rmse / 10
    tight = fit_coons_surface(chains, interior, config=DEFAULT_CONFIG.with_(fit_tolerance_mm=tol))
    assert tight.rmse < tol
    assert tight.n_ctrl[0] > plain.n_ctrl[0]


def test_degenerate_input_raises():
    collapsed = [np.ones((4, 3)) * 7.0 for _ in range(4)]
    with pytest.raises(FitError, match="coincide"):
        fit_coons_surface(collapsed, np.ones((10, 3)))
    chains = chains_of(dome, 5)
    with pytest.raises(FitError, match="4 boundary chains"):
        fit_coons_surface(chains[:3], np.zeros((0, 3)))
    bad = [c.copy() for c in chains]
    bad[2][1, 0] = np.nan
    with pytest.raises(FitError, match="non-finite"):
        fit_coons_surface(bad, np.zeros((0, 3)))
    with pytest.raises(FitError, match="corner"):
        two_same = [c.copy() for c in chains]
        two_same[1] = np.stack([chains[1][0], chains[1][0]])   # corner 1 == corner 2
        two_same[2][0] = chains[1][0]
        fit_coons_surface(two_same, np.zeros((0, 3)))


# ---------------------------------------------------------------------------- OCCT


def test_occ_surface_matches_numpy_and_face_edges_match_curves():
    from OCP.BRepAdaptor import BRepAdaptor_Curve, BRepAdaptor_Surface
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.GeomAbs import GeomAbs_SurfaceType
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp_Explorer

    from cad_export.writers import topods_cast

    chains, interior = chains_of(dome, 9), scattered(dome, 80)
    fit = fit_coons_surface(chains, interior)
    surface = occ_surface(fit)
    assert (surface.UDegree(), surface.VDegree()) == (3, 3)
    assert (surface.NbUPoles(), surface.NbVPoles()) == fit.n_ctrl
    uv = np.random.default_rng(9).uniform(0, 1, (100, 2))
    occ = np.array([[p.X(), p.Y(), p.Z()] for p in (surface.Value(u, v) for u, v in uv)])
    np.testing.assert_allclose(occ, fit.evaluate(uv), rtol=0, atol=1e-9)

    face = occ_face(fit)
    assert BRepCheck_Analyzer(face).IsValid()
    assert BRepAdaptor_Surface(face).GetType() == GeomAbs_SurfaceType.GeomAbs_BSplineSurface
    t = np.linspace(0, 1, 25)
    curves = [c.evaluate(t) for c in fit.curves]
    matched = []
    explorer = TopExp_Explorer(face, TopAbs_EDGE)
    while explorer.More():
        edge = BRepAdaptor_Curve(topods_cast(explorer.Current(), "Edge"))
        f, last = edge.FirstParameter(), edge.LastParameter()
        pts = np.array([[p.X(), p.Y(), p.Z()]
                        for p in (edge.Value(f + s * (last - f)) for s in t)])
        err = [min(np.abs(pts - c).max(), np.abs(pts[::-1] - c).max()) for c in curves]
        matched.append(int(np.argmin(err)))
        assert min(err) < 1e-9
        explorer.Next()
    assert sorted(matched) == [0, 1, 2, 3]


# ------------------------------------------------------- fairing, GCV, labelled plates


def test_derivative_gram_is_exact_integral():
    from scipy.integrate import quad

    from plate_recon.geometry.bspline import derivative_gram

    knots = clamped_uniform_knots(8)
    coef = np.random.default_rng(11).normal(size=8)
    spline = BSpline(knots, coef, 3)
    for order in (0, 2, 3):
        exact = sum(quad(lambda t, o=order: spline(t, nu=o) ** 2, a, b)[0]
                    for a, b in zip(knots[3:-4], knots[4:-3], strict=True))
        assert coef @ derivative_gram(knots, order) @ coef == pytest.approx(exact, rel=1e-9)


def test_jerk_fairing_leaves_quadratics_alone():
    from plate_recon.fitting import curve_fairing_matrix, surface_fairing_matrix

    # Control points of a quadratic (exactly representable): interpolate it.
    n = 7
    knots = clamped_uniform_knots(n)
    t = np.linspace(0, 1, 40)
    b = basis_matrices(t, knots)[0]
    quad_curve = np.stack([t, 3 * t ** 2 - t, 1 - 2 * t ** 2], 1) * 1000.0
    ctrl = np.linalg.lstsq(b, quad_curve, rcond=None)[0]
    g = curve_fairing_matrix(n)
    scale = np.abs(g).max() * np.sum(ctrl ** 2)
    assert np.abs(np.einsum("ik,ij,jk->k", ctrl, g, ctrl)).max() < 1e-12 * scale
    uv = np.stack(np.meshgrid(t, t, indexing="ij"), -1).reshape(-1, 2)
    full = np.einsum("ni,nj->nij", basis_matrices(uv[:, 0], knots)[0],
                     basis_matrices(uv[:, 1], knots)[0]).reshape(len(uv), n * n)
    z = 400 * uv[:, 0] ** 2 - 300 * uv[:, 0] * uv[:, 1] + 150 * uv[:, 1] ** 2
    q = np.linalg.lstsq(full, z, rcond=None)[0]
    e = surface_fairing_matrix(n, n, lengths=(8000.0, 2500.0))
    assert abs(q @ (e @ q)) < 1e-10 * (q @ q) * abs(e).max()
    # ... while a cubic bump costs energy.
    q3 = np.linalg.lstsq(full, z + 50 * uv[:, 0] ** 3, rcond=None)[0]
    assert q3 @ (e @ q3) > 1e6 * abs(q @ (e @ q))


def test_gcv_interpolates_exact_points_and_smooths_noisy_ones():
    from plate_recon.fitting import fit_boundary_curves

    t = np.linspace(0, 1, 30)
    arc = np.stack([5000 * np.sin(t), 5000 * (1 - np.cos(t)), 300 * t], 1)   # R = 5 m
    exact = fit_boundary_curves([arc], n_ctrl=[12])[0]
    np.testing.assert_allclose(exact.evaluate(exact.params), arc, atol=0.01)
    noisy = arc + np.random.default_rng(12).normal(0, 2.0, arc.shape)
    noisy[[0, -1]] = arc[[0, -1]]
    from scipy.spatial import cKDTree

    dense = np.linspace(0, 1, 3000)
    truth = np.stack([5000 * np.sin(dense), 5000 * (1 - np.cos(dense)), 300 * dense], 1)

    def gap(curve):   # RMS distance of the true arc to the fitted curve, mm
        return float(np.sqrt(np.mean(cKDTree(curve.evaluate(dense)).query(truth)[0] ** 2)))

    smooth = fit_boundary_curves([noisy], n_ctrl=[12])[0]
    raw = fit_boundary_curves([noisy], n_ctrl=[12], fairing=1e-9)[0]
    assert gap(smooth) < 2.0 and gap(smooth) < 0.8 * gap(raw)


def _true_rms(fit, plate, n=31):
    from plate_recon.lab.hulls import true_patch_samples

    dev, _ = surface_distances(fit, true_patch_samples(plate, n))
    return float(np.sqrt(np.mean(dev ** 2))), float(np.abs(dev).max())


def test_fit_labelled_is_true_to_a_realistic_plate():
    from plate_recon.lab.labelled import fit_labelled
    from plate_recon.lab.synthetic import realistic_plate

    plate = realistic_plate(3, kind="curved-edge", noise_mm=0.0)
    fit = fit_labelled(plate)
    rms, worst = _true_rms(fit, plate)
    # Points 400-1400 mm apart on a 5-12 m plate: the dense true-surface error, between the
    # points too (the wiggle test), stays well below a millimetre.
    assert fit.rmse < 0.05 and rms < 0.2 and worst < 1.0
    assert np.abs(fit.poles).max() > 1e3          # ship coordinates kept (local origin)


@pytest.mark.parametrize("sigma", [1.0, 3.0])
def test_noisy_labelled_fit_is_no_worse_than_the_noise(sigma):
    from plate_recon.lab.labelled import fit_labelled
    from plate_recon.lab.synthetic import realistic_plate

    plate = realistic_plate(5, kind="noisy", noise_mm=sigma)
    fit = fit_labelled(plate)
    rms, _ = _true_rms(fit, plate)
    assert rms < sigma                             # the fit removes part of the noise
    assert fit.fairing_weight > 1e-3               # chosen for the noise, not the floor


def test_labelled_chains_split_and_errors():
    from plate_recon.lab.labelled import labelled_chains

    loop = np.array([5, 2, 9, 7, 1, 3, 8, 0])
    chains = labelled_chains(loop, np.array([9, 1, 8, 5]))
    assert [c.tolist() for c in chains] == [[9, 7, 1], [1, 3, 8], [8, 0, 5], [5, 2, 9]]
    with pytest.raises(FitError, match="loop order"):
        labelled_chains(loop, np.array([9, 8, 1, 5]))
    with pytest.raises(FitError, match="not on"):
        labelled_chains(loop, np.array([9, 1, 8, 4]))


def _edge_rms(fit, plate, n=31):
    """RMS distance (mm) of the true patch's edge samples to the fit's boundary curves."""
    from scipy.spatial import cKDTree

    from plate_recon.lab.hulls import true_patch_samples

    tg = true_patch_samples(plate, n).reshape(n, n, 3)
    edge = np.concatenate([tg[0], tg[-1], tg[1:-1, 0], tg[1:-1, -1]])
    dense = np.vstack([c.evaluate(np.linspace(0, 1, 4001)) for c in fit.curves])
    return float(np.sqrt(np.mean(cKDTree(dense).query(edge)[0] ** 2)))


LEGACY_WEIGHTS = DEFAULT_CONFIG.with_(sizing="eq4", fairing_criterion="gcv")


@pytest.mark.parametrize("config", [LEGACY_WEIGHTS, DEFAULT_CONFIG], ids=["gcv-eq4", "default"])
def test_joint_boundary_round_brings_the_edge_closer_to_the_truth(config):
    from dataclasses import replace

    from plate_recon.lab.labelled import fit_labelled
    from plate_recon.lab.synthetic import realistic_plate

    sigma = 2.0
    fixed_cfg = config.with_(joint_boundary=False)
    assert config.joint_boundary
    rows = []
    for seed, kind in [(3, "hull-like"), (5, "hull-like"), (5, "curved-edge"), (7, "uneven"),
                       (9, "concave-edge"), (11, "hull-like")]:
        base = realistic_plate(seed, kind=kind, noise_mm=0.0)
        noise = np.random.default_rng(seed).normal(0.0, sigma, base.points.shape)
        plate = replace(base, points=base.points + noise)
        fixed, joint = fit_labelled(plate, config=fixed_cfg), fit_labelled(plate, config=config)
        # The paper's fit interpolates the measured corners; the joint round weighs them.
        corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
        np.testing.assert_allclose(fixed.evaluate(corners), plate.points[plate.corners],
                                   atol=1e-6)
        assert np.abs(joint.evaluate(corners) - plate.points[plate.corners]).max() < 4 * sigma
        # The face is still bounded by its boundary curves: they are the net's edge rows.
        rows_of = (joint.poles[:, 0], joint.poles[-1, :], joint.poles[:, -1], joint.poles[0])
        for curve, row in zip(joint.curves, rows_of, strict=True):
            np.testing.assert_array_equal(curve.control_points, row)
        assert joint.iterations == fixed.iterations + 1
        rows.append((_edge_rms(fixed, plate), _edge_rms(joint, plate),
                     _true_rms(fixed, plate)[0], _true_rms(joint, plate)[0]))
    rows = np.array(rows)
    edge_fixed, edge_joint, true_fixed, true_joint = np.median(rows, axis=0)
    if config is LEGACY_WEIGHTS:
        # Measured (GCV weights, eq. 4 nets): every plate closer at its edge and over its
        # whole surface; medians edge 1.46 -> 1.40 mm, true surface 0.97 -> 0.91 mm.
        assert np.all(rows[:, 1] <= rows[:, 0]) and np.all(rows[:, 3] < rows[:, 2])
        assert edge_joint < 0.97 * edge_fixed and true_joint < 0.97 * true_fixed
    else:
        # Measured (LOO curves, the jerk energy on the parameter square since stop 36): every
        # edge closer, medians edge 1.42 -> 1.26 mm. The surface: median 0.83 -> 0.86 mm (with
        # the energy isotropic on the plate it was 0.96 -> 0.91); the joint round now costs
        # the seed-3 hull-like plate 0.58 -> 0.85 mm and gains on four of the six (on the
        # independent dev seeds' noisy plates it gains: median 0.59 -> 0.49 mm).
        assert np.all(rows[:, 1] <= rows[:, 0]) and np.all(rows[:, 3] < 1.5 * rows[:, 2])
        assert edge_joint < 0.92 * edge_fixed and true_joint < 0.9
    assert edge_joint < sigma
    if config is LEGACY_WEIGHTS:
        assert true_joint <= true_fixed


def test_joint_boundary_leaves_exact_fits_alone():
    poles, knots = known_bicubic(7)

    def surf(uv):
        return surface_points(poles, knots, knots, uv)

    chains, interior = chains_of(surf, 12), scattered(surf, 150)
    cfg = DEFAULT_CONFIG.with_(n_ctrl=7, tau_mm=1e-9, max_iterations=15, fairing_weight=0.0)
    joint = fit_coons_surface(chains, interior, config=cfg)
    fixed = fit_coons_surface(chains, interior, config=cfg.with_(joint_boundary=False))
    np.testing.assert_allclose(joint.poles, poles, atol=1e-5)
    assert joint.rmse < 1e-7 and fixed.rmse < 1e-8


# ------------------------------------------------------------ net size from the data (issue 10)

def bilge_like(uv: np.ndarray) -> np.ndarray:
    """A 10 m bilge plate turning 70 deg round a radius that shrinks from 2.5 m to 1.3 m
    toward the ends and rising 0.6 m toward the bow (mm)."""
    u, v = uv[:, 0], uv[:, 1]
    radius = 2500.0 - 1200.0 * (2 * u - 1) ** 2
    a = np.radians(70.0) * v
    return np.stack([10000.0 * u, radius * np.sin(a),
                     radius * (1 - np.cos(a)) + 600.0 * u ** 3], axis=1)


def sparse_bilge(seed: int = 0, n_along: int = 10, n_across: int = 3):
    """30 points about 1.1 m apart: 10 along each seam, 1 on each butt between its
    corners, 8 interior points jittered off their lattice."""
    rng = np.random.default_rng(seed)
    u, v = np.linspace(0, 1, n_along), np.linspace(0, 1, n_across)
    sides = (np.stack([u, 0 * u], 1), np.stack([1 + 0 * v, v], 1),
             np.stack([u[::-1], 1 + 0 * u], 1), np.stack([0 * v, v[::-1]], 1))
    gu, gv = np.meshgrid(u[1:-1], v[1:-1], indexing="ij")
    inner = np.stack([gu.ravel(), gv.ravel()], 1)
    inner += rng.uniform(-0.15, 0.15, inner.shape) / [n_along - 1, n_across - 1]
    return [bilge_like(s) for s in sides], bilge_like(inner)


def _true_dev(fit, surface=bilge_like, n: int = 41) -> np.ndarray:
    g = np.linspace(0.0, 1.0, n)
    uv = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    return np.abs(surface_distances(fit, surface(uv))[0])


@pytest.mark.parametrize("seed", [0, 1])
def test_sparse_bilge_plate_gets_a_net_that_does_not_underfit(seed):
    chains, inner = sparse_bilge(seed)
    assert sum(len(c) - 1 for c in chains) + len(inner) == 30
    eq4 = fit_coons_surface(chains, inner, config=LEGACY_WEIGHTS)
    fit = fit_coons_surface(chains, inner)
    # Eq. 4 gives 8 interior points a 4 x 4 net: 4.4 mm from its own noise-free points and
    # 4.4-6.2 mm RMS (11-15 mm max) from the true plate (measured).
    assert eq4.n_ctrl == (4, 4) and eq4.rmse > 3.0
    assert np.sqrt(np.mean(_true_dev(eq4) ** 2)) > 4.0
    # Chosen from the data: more control points along the 10 m seams than across.
    nu, nv = fit.n_ctrl
    assert nu > nv >= 4 and nu > 4
    dev = _true_dev(fit)
    # Measured 1.7 mm RMS, 5.4-5.5 mm max: three points across a 70 deg turn are all the
    # plate tells; the rest is the minimum-jerk continuation, which does not wiggle.
    assert fit.rmse < 1.0
    assert np.sqrt(np.mean(dev ** 2)) < 2.5 and dev.max() < 7.0


def test_net_size_is_deterministic_and_fixed_sizes_are_kept():
    chains, inner = sparse_bilge(0)
    first, second = fit_coons_surface(chains, inner), fit_coons_surface(chains, inner)
    assert first.n_ctrl == second.n_ctrl
    np.testing.assert_array_equal(first.poles, second.poles)
    for m in (4, 7, 12):
        assert fit_coons_surface(chains, inner, config=DEFAULT_CONFIG.with_(n_ctrl=m)).n_ctrl == (m, m)
    paper = fit_coons_surface(chains, inner, config=DEFAULT_CONFIG.with_(sizing="eq4"))
    assert paper.n_ctrl == (control_point_count(30, 22),) * 2 == (4, 4)
    with pytest.raises(FitError, match="sizing"):
        fit_coons_surface(chains, inner, config=DEFAULT_CONFIG.with_(sizing="eq5"))
    with pytest.raises(FitError, match="criterion"):
        fit_coons_surface(chains, inner, config=DEFAULT_CONFIG.with_(fairing_criterion="aic"))


def quadric_sheet(uv: np.ndarray) -> np.ndarray:
    """A 10 x 2.5 m sheet skewed 0.3 m, its height a quadric of x, y 770 mm deep (mm): the
    minimum-jerk fairing's null space, so between points it is the fairing's to carry."""
    x, y = 10000.0 * uv[:, 0], 2500.0 * uv[:, 1] + 300.0 * uv[:, 0]
    z = 1.2e-4 * (y - 1200) ** 2 + 8e-6 * (x - 4000) ** 2 + 2e-5 * (x - 5000) * (y - 1000)
    return np.stack([x, y, z], axis=1)


@pytest.mark.parametrize("seed", [0, 1])
def test_fairing_carries_a_net_larger_than_the_points_without_wiggles(seed, monkeypatch):
    import sys

    monkeypatch.setattr(sys.modules[__name__], "bilge_like", quadric_sheet)
    chains, inner = sparse_bilge(seed)                # the 30-point layout, on the sheet
    chosen = fit_coons_surface(chains, inner)
    # 16 x 16 = 256 control points for 30 points 1.1 m apart: the fairing carries the shape.
    big = fit_coons_surface(chains, inner, config=DEFAULT_CONFIG.with_(n_ctrl=16))
    dev, dev_chosen = _true_dev(big, quadric_sheet), _true_dev(chosen, quadric_sheet)
    assert big.rmse < 0.01
    # Measured: 1.33-1.36 mm RMS, 3.70 mm max (chosen nets 4x4 / 5x4: 0.76-0.82 RMS, 3.63-3.68
    # max; the max is the 3-point butts' chord parameters, the same for every net): no bump
    # between the points.
    assert np.sqrt(np.mean(dev ** 2)) < 1.6
    assert dev.max() < 1.1 * dev_chosen.max() + 0.3


def test_leave_one_out_residuals_are_exact_refits():
    from plate_recon.fitting.fairing import _PenalisedLstsq

    rng = np.random.default_rng(3)
    a = rng.normal(size=(25, 10))
    r = rng.normal(size=(25, 3))
    g = np.diag(np.arange(1.0, 11.0) ** 2)
    h = rng.normal(size=(10, 3))
    problem = _PenalisedLstsq(a, r, g, h)
    rel = 3e-2
    lam = rel * problem.scale
    brute = []
    for i in range(25):
        keep = np.arange(25) != i
        x = np.linalg.solve(a[keep].T @ a[keep] + lam * g, a[keep].T @ r[keep] - lam * h)
        brute.append(np.sum((a[i] @ x - r[i]) ** 2))
    np.testing.assert_allclose(problem.loo(rel), brute, rtol=1e-7)
    # The whole grid at once (net-size search, _loo_relative) is the same, weight by weight.
    rels = np.array([1e-6, rel, 1.0])
    np.testing.assert_allclose(problem.loo_grid(rels), [problem.loo(x) for x in rels], rtol=1e-10)



def test_leave_out_solutions_are_refits_without_the_row():
    from plate_recon.fitting.fairing import _PenalisedLstsq, leave_out_solutions

    rng = np.random.default_rng(4)
    a = rng.normal(size=(20, 8))
    r = rng.normal(size=(20, 3))
    g = np.diag(np.arange(1.0, 9.0) ** 2)
    rel = 1e-3
    lam = rel * _PenalisedLstsq(a, r, g, np.zeros((8, 3))).scale   # the whole problem's weight
    rows = np.array([0, 7, 19])
    solved = leave_out_solutions(a, r, g, rel, rows)
    for row, x in zip(rows, solved):
        keep = np.arange(20) != row
        brute = np.linalg.solve(a[keep].T @ a[keep] + lam * g, a[keep].T @ r[keep])
        np.testing.assert_allclose(x, brute, rtol=1e-8, atol=1e-12)


def test_leave_one_out_of_a_point_that_pins_a_control_point_is_its_refit():
    """A 4 x 4 face with one interior point and almost no fairing: the point alone pins the
    four inner control points (leverage 1 less ~1e-8), so the closed form divides a residual
    that the projection's tolerance dominates by ~1e-8. The self-check's figure is the
    distance of the point from the face solved without it: with no interior point left, the
    minimum-jerk continuation of the held boundary rows."""
    from plate_recon.fitting.fairing import PARAMETER_SQUARE, surface_fairing_matrix
    from plate_recon.fitting.loo import LOO_REFIT_LEVERAGE, interior_loo
    from plate_recon.fitting.surface import _interior_design
    from plate_recon.geometry.bspline import surface_normals

    def height(x, y):
        return 2e-4 * x * x + 1e-4 * x * y

    s = np.linspace(0.0, 1.0, 7)
    square = [np.stack([1000.0 * s, 0 * s], 1), np.stack([1000.0 + 0 * s, 1000.0 * s], 1),
              np.stack([1000.0 * (1 - s), 1000.0 + 0 * s], 1), np.stack([0 * s, 1000.0 * (1 - s)], 1)]
    chains = [np.column_stack([c, height(c[:, 0], c[:, 1])]) for c in square]
    point = np.array([[400.0, 600.0, height(400.0, 600.0) + 5.0]])   # 5 mm above the bowl
    fit = fit_coons_surface(chains, point, config=DEFAULT_CONFIG.with_(
        n_ctrl=4, fairing_weight=1e-8, joint_boundary=False))
    closed, exact = interior_loo(fit), interior_loo(fit, refit_pinned=True)
    assert closed.leverage[0] > LOO_REFIT_LEVERAGE
    # without the point: the inner poles minimise the jerk energy given the boundary rows
    nu, nv = fit.n_ctrl
    full, inner, held = _interior_design(fit.uv[fit.n_boundary:], fit.knots_u, fit.knots_v, nu, nv)
    g = surface_fairing_matrix(nu, nv, lengths=PARAMETER_SQUARE, dense=True)
    poles = fit.poles.reshape(-1, 3).copy()
    poles[inner] = np.linalg.solve(g[np.ix_(inner, inner)], -g[np.ix_(inner, held)] @ poles[held])
    normal = surface_normals(fit.poles, fit.knots_u, fit.knots_v, fit.uv[fit.n_boundary:])[0]
    expect = abs(float((point[0] - full[0] @ poles) @ normal))
    # to 1 %: the smoother's ridge (1e-12 of the normal matrix's diagonal, kept definite)
    # counts at a fairing weight of 1e-8 (measured 0.15 %)
    assert exact.errors[0] == pytest.approx(expect, rel=1e-2)
    assert 3.0 < exact.errors[0] < 10.0            # about the 5 mm the point stands off
    assert closed.noise == exact.noise and np.array_equal(closed.leverage, exact.leverage)


def test_weight_grids_and_the_direct_solve_match_the_one_weight_forms():
    from plate_recon.fitting.fairing import _PenalisedLstsq, penalised_solve

    rng = np.random.default_rng(5)
    a = rng.normal(size=(30, 12))
    r = rng.normal(size=(30, 3))
    g = np.diag(np.arange(1.0, 13.0) ** 2)
    problem = _PenalisedLstsq(a, r, g, np.zeros((12, 3)))
    rels = np.logspace(-8, 1, 7)
    # The searches (GCV, unbiased risk) score whole grids: the same figures, weight by weight.
    np.testing.assert_allclose(problem.dof_grid(rels), [problem.dof(x) for x in rels], rtol=1e-12)
    np.testing.assert_allclose(problem.rss_grid(rels), [problem.rss(x) for x in rels], rtol=1e-10)
    # At a known weight one Cholesky solve gives the eigen-decomposition's solution and weight,
    # which is the plain normal-equation solution.
    x, lam = penalised_solve(a, r, g, 3e-2)
    assert lam == pytest.approx(3e-2 * problem.scale, rel=1e-12)
    np.testing.assert_allclose(x, problem.solve(3e-2), rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(x, np.linalg.solve(a.T @ a + lam * g, a.T @ r), rtol=1e-8)
    # Not positive definite (a negative "fairing"): no answer, the caller decides.
    assert penalised_solve(a, r, -1e3 * np.eye(12), 1.0) is None

def test_size_candidates_follow_the_plate_and_score_rows():
    from plate_recon.fitting.sizing import MAX_UNKNOWNS, scored_rows, size_candidates

    cands = size_candidates((12000.0, 1500.0), 500.0, 6, max_ctrl=40)
    assert (6, 6) in cands
    assert all(nu * nv <= MAX_UNKNOWNS for nu, nv in cands)
    assert [nu * nv for nu, nv in cands] == sorted(nu * nv for nu, nv in cands)
    # An 8:1 plate: the scaled nets have several times more control points along it.
    assert all(nu >= 2 * nv for nu, nv in cands if (nu, nv) != (6, 6))
    # Chains of 12, 3, 12, 3 points (corners included), then 5 interior points: scored are
    # the interior and the inner points of the long chains, never a corner.
    rows = scored_rows([12, 3, 12, 3], 4 * 0 + 11 + 2 + 11 + 2 + 5)
    expect = np.zeros(31, dtype=bool)
    expect[1:11] = True
    expect[14:24] = True
    expect[26:] = True
    np.testing.assert_array_equal(rows, expect)


def test_curves_loo_weight_is_not_chosen_by_sparse_curved_short_edges():
    """Two 5-point edges bent 0.9 m over 2.9 m (dev analytic-concave-011's) beside 15-point
    long edges, noise-free: leaving one of a short edge's 3 inner points out misses it by
    tens of mm at every weight, and scored with the long edges that chose a weight that
    missed the points by 17 mm. Scored on the long edges only, every curve passes through its
    points (curves.LOO_MIN_INNER)."""
    from plate_recon.fitting import fit_boundary_curves

    short = np.array([[0.0, 0.0, 0.0], [-40.2, 63.7, -683.5], [71.4, 124.7, -1465.0],
                      [435.7, 166.2, -2160.4], [892.0, 188.1, -2713.5]])
    t = np.linspace(0.0, 1.0, 15)[:, None]
    long = short[-1] + t * np.array([0.0, 6000.0, 0.0]) + np.sin(np.pi * t) * [0.0, 0.0, 80.0]
    top = long[-1] + short[::-1] - short[-1]
    back = top[-1] + t * np.array([0.0, -6000.0, 0.0])
    chains = [short, long, top, back]
    fits = fit_boundary_curves(chains, n_ctrl=[6, 6, 6, 6], criterion="loo")
    for fit, chain in zip(fits, chains, strict=True):
        assert np.abs(fit.evaluate(fit.params) - chain).max() < 0.5          # mm (was 17)


def _bundled_dev_plate(name: str):
    """A bundled independent-generator dev plate (``tests/data/<name>.csv``, its true loop
    and corners in the header) and its 300 bundled true-surface samples ``(300, 3)`` mm."""
    from dataclasses import dataclass
    from pathlib import Path

    from plate_recon.io import read_points

    @dataclass
    class Plate:
        points: np.ndarray
        loop: np.ndarray
        corners: np.ndarray

    data = Path(__file__).parent / "data"
    cloud = read_points(data / f"{name}.csv")
    plate = Plate(cloud.points, np.array([int(v) for v in cloud.meta["loop"].split(",")]),
                  np.array([int(v) for v in cloud.meta["corners"].split(",")]))
    return plate, np.load(data / f"{name}_truth.npz")["surface_points"]


def _rms_to(fit, samples: np.ndarray) -> float:
    return float(np.sqrt(np.mean(surface_distances(fit, samples)[0] ** 2)))


def test_the_fairing_on_the_parameter_square_is_truer_between_the_points():
    """The four-sided fit weighs its jerk energy on the parameter square
    (``fairing.PARAMETER_SQUARE``, stop 36), not on the plate (a derivative across a 3:1 plate
    weighed 729 times one along it). Two independent-generator dev plates, true boundary, 300
    true samples each bundled; the nets are the same either way:

    * dev 6464 hull-bilge-010: 24 points along two seams and one line between them, 5 x 4 net:
      8.41 -> 2.71 mm RMS from the true plate (make_surface 8.54), 0.28 -> 0.07 mm from its
      own points;
    * dev 6464 hull-bow-twisted-010: 83 points, 12 x 12 net, through its points either way:
      0.030 -> 0.012 mm (make_surface 0.014).
    """
    from plate_recon.lab.labelled import fit_labelled

    plate, truth = _bundled_dev_plate("dev_sparse_bilge_three_rows")
    fit = fit_labelled(plate)
    assert fit.n_ctrl == (5, 4)
    assert _rms_to(fit, truth) < 3.5 and fit.rmse < 0.1
    plate, truth = _bundled_dev_plate("dev_bow_twisted_010")
    fit = fit_labelled(plate)
    assert fit.n_ctrl == (12, 12)
    assert _rms_to(fit, truth) < 0.02


def test_net_refinement_grows_the_net_of_a_twisted_bow_plate():
    """A bow plate with S-shaped butts (independent generator, dev split; 84 points, true
    boundary): the size search keeps eq. 4's 7 x 7 net, whose own leave-one-out error says it
    is too coarse; the refined 11 x 11 face predicts its points better and is about 4 times
    truer to the true surface (300 of its true samples bundled)."""
    from plate_recon.fitting.coons import REFINE_STEPS
    from plate_recon.fitting.loo import interior_loo
    from plate_recon.lab.labelled import fit_labelled

    plate, truth = _bundled_dev_plate("dev_bow_twisted_005")
    coarse = fit_labelled(plate, config=DEFAULT_CONFIG.with_(n_ctrl=7))
    refined = fit_labelled(plate)
    assert coarse.n_ctrl == (7, 7)
    assert refined.n_ctrl == (7 + REFINE_STEPS[-1],) * 2
    assert interior_loo(refined).rms() < interior_loo(coarse).rms() / 1.1
    assert _rms_to(coarse, truth) > 1.0
    assert _rms_to(refined, truth) < 0.5


def test_a_face_far_from_noise_free_points_gets_a_larger_net(monkeypatch):
    """A sparse plate turning 75 deg (independent generator, dev seed 4040,
    hard-sparse-curved-004; 36 noise-free points, true boundary): the size search keeps a
    4 x 4 net, which misses its own points by about 0.7 mm while its boundary curves show no
    noise; the criterion then stiffens it further. The underfit refinement refits it with 6 x 6
    control points, chosen by their interior leave-one-out error: through the points and
    about 7 times truer (measured: 7.75 -> 1.07 mm RMS).

    Since the jerk energy is isotropic on the parameter square (stop 36) the size search itself
    takes a 7 x 5 net for this plate (1.6 mm RMS); the search is held at the eq. 4 net here so
    that the refinement is what is tested (measured: 7.62 -> 0.89 mm RMS)."""
    import plate_recon.fitting.coons as coons
    from plate_recon.fitting.loo import interior_loo
    from plate_recon.fitting.sizing import NetSize
    from plate_recon.lab.labelled import fit_labelled

    plate, truth = _bundled_dev_plate("dev_sparse_curved_004")
    searched = fit_labelled(plate)
    assert searched.n_ctrl == (7, 5) and _rms_to(searched, truth) < 2.0
    monkeypatch.setattr(coons, "choose_net_size", lambda pilot, *args, **kwargs: NetSize(
        *pilot.n_ctrl, ()))
    refined = fit_labelled(plate)
    monkeypatch.setattr(coons, "UNDERFIT_NOISE_FACTOR", float("inf"))
    kept = fit_labelled(plate)
    assert kept.n_ctrl == (4, 4) and kept.rmse > 0.3
    assert refined.n_ctrl == (4 + coons.UNDERFIT_STEPS[0],) * 2
    assert refined.rmse < 0.1
    assert interior_loo(refined).rms() * coons.REFINE_GAIN < interior_loo(kept).rms()
    assert _rms_to(kept, truth) > 5.0
    assert _rms_to(refined, truth) < 1.5
