"""geometry.bspline.basis_matrices against scipy's B-splines, on both of its code paths."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import BSpline

from plate_recon.geometry.bspline import LOCAL_BASIS_MIN, basis_matrices, clamped_uniform_knots


def _scipy_basis(t: np.ndarray, knots: np.ndarray, degree: int, order: int) -> np.ndarray:
    n_ctrl = knots.size - degree - 1
    out = np.empty((t.size, n_ctrl))
    for i in range(n_ctrl):
        coef = np.zeros(n_ctrl)
        coef[i] = 1.0
        spline = BSpline(knots, coef, degree, extrapolate=False)
        out[:, i] = spline.derivative(order)(t) if order else spline(t)
    return out


@pytest.mark.parametrize("n", [7, LOCAL_BASIS_MIN + 50])           # dense and span-local paths
@pytest.mark.parametrize("degree", [1, 2, 3])
@pytest.mark.parametrize("uniform", [True, False])
def test_basis_and_derivatives_match_scipy(n, degree, uniform):
    rng = np.random.default_rng(n + 10 * degree + uniform)
    if uniform:
        knots = clamped_uniform_knots(9, degree=degree)
    else:
        inner = np.sort(rng.uniform(0.05, 0.95, 9 - degree - 1))
        knots = np.r_[np.zeros(degree + 1), inner, np.ones(degree + 1)]
    t = rng.uniform(0.0, 1.0, n)
    t[:2] = (0.0, 0.5)                                # an end and (for uniform) a knot
    got = basis_matrices(t, knots, degree=degree, derivatives=degree)
    assert got.shape == (degree + 1, n, knots.size - degree - 1)
    np.testing.assert_allclose(got[0].sum(axis=1), 1.0, atol=1e-12)   # partition of unity
    for order in range(degree + 1):
        np.testing.assert_allclose(got[order], _scipy_basis(t, knots, degree, order),
                                   atol=1e-9 * max(1.0, np.abs(got[order]).max()))


def test_the_end_of_the_domain_is_evaluated_on_both_paths():
    knots = clamped_uniform_knots(6)
    for n in (3, LOCAL_BASIS_MIN + 1):
        t = np.linspace(0.0, 1.0, n)
        b = basis_matrices(t, knots)[0]
        np.testing.assert_allclose(b[-1], np.eye(6)[-1], atol=1e-15)   # t = 1: the last pole
        np.testing.assert_allclose(b[0], np.eye(6)[0], atol=1e-15)


@pytest.mark.parametrize("n", [2, 3, 4, 5, 9, 30])
def test_interpolating_curve_is_scipys_not_a_knot_spline(n):
    from scipy.interpolate import make_interp_spline

    from plate_recon.geometry.bspline import curve_points, interpolating_curve

    rng = np.random.default_rng(n)
    t = np.cumsum(rng.uniform(50.0, 900.0, n))          # chord lengths, mm, uneven
    pts = np.column_stack([t, 300.0 * np.sin(t / 700.0), rng.normal(0.0, 20.0, n)])
    ctrl, knots, degree = interpolating_curve(t, pts)
    assert degree == min(3, n - 1)
    s = np.linspace(t[0], t[-1], 401)
    ours = curve_points(ctrl, knots, s, degree=degree)
    np.testing.assert_allclose(ours, make_interp_spline(t, pts, k=degree)(s), atol=1e-7, rtol=0)
    np.testing.assert_allclose(curve_points(ctrl, knots, t, degree=degree), pts, atol=1e-8)


def test_interpolating_curve_refuses_repeated_parameters():
    from plate_recon.geometry.bspline import interpolating_curve

    with pytest.raises(ValueError, match="strictly increasing"):
        interpolating_curve(np.array([0.0, 1.0, 1.0]), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="2 or more"):
        interpolating_curve(np.array([0.0]), np.zeros((1, 3)))


def test_natural_spline_points_match_scipy_on_uneven_parameters():
    from scipy.interpolate import make_interp_spline

    from plate_recon.geometry.bspline import natural_spline_points

    rng = np.random.default_rng(0)
    for n in (3, 4, 9):
        t = np.cumsum(rng.uniform(100.0, 900.0, n)) - 100.0
        y = rng.normal(size=(n, 3)) * 100.0
        s = np.linspace(t[0], t[-1], 301)
        assert np.allclose(natural_spline_points(t, y, s),
                           make_interp_spline(t, y, k=3, bc_type="natural")(s), atol=1e-8)
        # through its points, with no bend at either end
        assert np.allclose(natural_spline_points(t, y, t), y, atol=1e-8)
