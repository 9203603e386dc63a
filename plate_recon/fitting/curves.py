"""Step 5a: cubic B-spline boundary curves fitted to the ordered boundary chains."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from plate_recon.errors import FitError
from plate_recon.geometry.bspline import (
    DEGREE,
    basis_matrices,
    clamped_uniform_knots,
    curve_points,
    greville_abscissae,
)

from .fairing import (
    FAIRING_FLOOR_REL,
    GCV_GRID,
    _check_criterion,
    _check_relative,
    _gcv_relative,
    _loo_relative,
    _noise_variance,
    _PenalisedLstsq,
    curve_fairing_matrix,
)

#: The curves' leave-one-out weight (``criterion="loo"`` / ``"hybrid"``) is scored on the
#: chains with at least this many points between their ends (the weight is used for all).
LOO_MIN_INNER = 4


@dataclass(frozen=True)
class CurveFit:
    """A fitted cubic B-spline boundary curve.

    Attributes:
        control_points: ``(m, 3)`` float mm; the first and last are the chain's end points.
        knots: ``(m + 4,)`` clamped uniform knot vector on [0, 1].
        params: ``(k,)`` parameters of the fitted chain points, in [0, 1]: chord length,
            or after the joint boundary round their projections onto the curve.
        degree: 3.
    """

    control_points: np.ndarray
    knots: np.ndarray
    params: np.ndarray
    degree: int = DEGREE

    def evaluate(self, t: np.ndarray) -> np.ndarray:
        """Curve points at parameters ``t`` ``(n,)`` -> ``(n, 3)`` float mm."""
        return curve_points(self.control_points, self.knots, t, degree=self.degree)


def chord_length_params(points: np.ndarray) -> np.ndarray:
    """Chord-length parameters of ordered points ``(k, 3)`` -> ``(k,)`` in [0, 1].

    Raises:
        FitError: when the polyline has zero length.
    """
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    total = float(seg.sum())
    if not np.isfinite(total) or total <= 0.0:
        raise FitError("boundary chain has zero length (all its points coincide)")
    t = np.concatenate([[0.0], np.cumsum(seg) / total])
    t[-1] = 1.0
    return t


def _curve_problem(points: np.ndarray, n_ctrl: int, params: np.ndarray | None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, _PenalisedLstsq | None]:
    """Validated chain, its parameters, knots and penalised problem (None: 2 points)."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 2:
        raise FitError(f"a boundary chain needs at least 2 points of shape (k, 3), "
                       f"got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise FitError("boundary chain has non-finite coordinates")
    if n_ctrl < DEGREE + 1:
        raise FitError(f"a cubic curve needs at least 4 control points, got {n_ctrl}")
    if params is None:
        t = chord_length_params(pts)
    else:
        t = np.asarray(params, dtype=float).reshape(-1)
        if t.shape != (pts.shape[0],) or t[0] != 0.0 or t[-1] != 1.0 or np.any(np.diff(t) < 0):
            raise FitError("params must be (k,) non-decreasing from 0 to 1")
    knots = clamped_uniform_knots(n_ctrl)
    if pts.shape[0] == 2:
        return pts, t, knots, None
    basis = basis_matrices(t, knots)[0]
    ends = np.stack([pts[0], pts[-1]])
    # Inner rows only: at t = 0 and 1 only the end control points are non-zero.
    a = basis[1:-1, 1:-1]
    rhs = pts[1:-1] - basis[1:-1, [0, -1]] @ ends
    g = curve_fairing_matrix(n_ctrl)
    h = g[1:-1][:, [0, -1]] @ ends
    return pts, t, knots, _PenalisedLstsq(a, rhs, np.array(g[1:-1, 1:-1]), h)


def _curve_from(pts: np.ndarray, t: np.ndarray, knots: np.ndarray,
                problem: _PenalisedLstsq | None, relative: float) -> CurveFit:
    m = knots.size - DEGREE - 1
    if problem is None:
        # Two points: the jerk-free curve between them is the uniformly parametrised line.
        inner = pts[0] + greville_abscissae(knots)[1:-1, None] * (pts[1] - pts[0])
    elif relative == 0.0:
        inner, *_ = np.linalg.lstsq(problem.a, problem.r, rcond=None)
    else:
        inner = problem.solve(relative)
    ctrl = np.vstack([pts[:1], inner.reshape(m - 2, 3), pts[-1:]])
    return CurveFit(control_points=ctrl, knots=knots, params=t)


def fit_boundary_curve(points: np.ndarray, *, n_ctrl: int,
                       params: np.ndarray | None = None,
                       fairing: float | None = None, criterion: str = "loo") -> CurveFit:
    """Least-squares cubic B-spline through ordered boundary points, minimum-jerk faired.

    Chord-length parameters, clamped uniform knots, the first and last point interpolated
    exactly (they become the first and last control points) so that the four curves of a
    plate share their corners. The inner control points minimise
    ``sum |C(t_k) - p_k|^2 + lam integral |C'''|^2`` (:func:`curve_fairing_matrix`): the
    fairing makes chains with fewer points than control points well posed (2 points give a
    straight line, 3 a parabola) and, when ``fairing`` is None, its weight is chosen by
    leave-one-out cross-validation (:func:`_loo_relative`; ``criterion="gcv"``: generalised
    cross-validation, :func:`_gcv_relative`), so noisy chains are smoothed and noise-free
    ones interpolated.

    Args:
        points: ``(k, 3)`` float mm, ordered along the chain, ``k >= 2``.
        n_ctrl: control points ``m >= 4``.
        params: ``(k,)`` increasing parameters from 0 to 1; default chord length.
        fairing: relative fairing weight ``>= 0`` (:class:`_PenalisedLstsq`; 0 = plain
            least squares), None = chosen by ``criterion``.
        criterion: ``"loo"`` (``"hybrid"`` is the same for curves) or ``"gcv"``.

    Returns:
        CurveFit with ``(m, 3)`` control points.

    Raises:
        FitError: fewer than 2 points, non-finite values, or zero chain length.
    """
    return fit_boundary_curves([points], n_ctrl=[n_ctrl], params=[params], fairing=fairing,
                               criterion=criterion)[0]


def fit_boundary_curves(chains: Sequence[np.ndarray], *, n_ctrl: Sequence[int],
                        params: Sequence[np.ndarray | None] | None = None,
                        fairing: float | None = None, criterion: str = "loo") -> list[CurveFit]:
    """:func:`fit_boundary_curve` for several chains sharing one fairing weight.

    With ``fairing=None`` the weight minimises the pooled LOO (or GCV) score of all the
    chains (the boundary of one plate is measured with one instrument: the long edges tell
    the noise level to the short ones, whose few points cannot).

    Args:
        chains: ``(k_i, 3)`` float mm point chains.
        n_ctrl: control points of each curve.
        params: per chain parameters or None (chord length).
        fairing: relative fairing weight ``>= 0``, None = pooled ``criterion``.
        criterion: ``"loo"`` or ``"gcv"``.
    """
    return _fit_curves(chains, n_ctrl=n_ctrl, params=params, fairing=fairing,
                       criterion=criterion)[0]


def _fit_curves(chains: Sequence[np.ndarray], *, n_ctrl: Sequence[int],
                params: Sequence[np.ndarray | None] | None = None,
                fairing: float | None = None, criterion: str = "loo"
                ) -> tuple[list[CurveFit], float | None, list[float]]:
    """:func:`fit_boundary_curves`, the boundary's noise variance (mm^2 per coordinate,
    :func:`_noise_variance`; None where it cannot be told) and each curve's absolute
    fairing weight (0 for a two-point chain, whose line needs none)."""
    _check_relative(fairing)
    _check_criterion(criterion)
    params = [None] * len(chains) if params is None else list(params)
    prepared = [_curve_problem(c, m, p) for c, m, p in zip(chains, n_ctrl, params, strict=True)]
    problems = [pb for *_, pb in prepared if pb is not None]
    auto = fairing is None
    if fairing is None and criterion in ("loo", "hybrid"):
        # Leave-one-out for the curves under "hybrid" too: a chain of 3-12 points cannot
        # tell noise from the misfit of too few control points, and GCV then flattens the
        # edge (measured: GCV's curves cost 2-10 mm on girth-curved plates, LOO's cost
        # 2-4 % on noisy ones). LOO needs no slack either: with as many control points
        # as points it still tells how well each point is predicted by the others.
        # Scored are the chains of at least LOO_MIN_INNER inner points (all where none is):
        # a strongly curved short edge of 3 inner points is predicted 34-47 mm off when one
        # is left out, and pooled with the long edges that error chose a weight that missed
        # the noise-free boundary points by up to 9 mm (dev analytic-concave-011;
        # docs/sizing.md).
        scored = [pb for pb in problems if pb.n >= LOO_MIN_INNER] or problems
        fairing = _loo_relative(scored) if problems else FAIRING_FLOOR_REL
        auto = False
    elif fairing is None:
        fairing = _gcv_relative(problems) if problems else FAIRING_FLOOR_REL
    sigma2 = _noise_variance(problems, fairing) if problems and fairing > 0 else None
    if auto and problems and _noise_variance(problems, GCV_GRID[0]) is None:
        # As many control points as points (eq. 4 sizes the net by the interior points):
        # measure the noise with curves of about half as many control points as points,
        # then weigh the real curves by their unbiased risk at that noise.
        small = [_curve_problem(c, max(DEGREE + 1, min(m, (len(c) + 1) // 2)), p)[3]
                 for c, m, p in zip(chains, n_ctrl, params, strict=True)]
        small = [pb for pb in small if pb is not None]
        sigma2 = _noise_variance(small, FAIRING_FLOOR_REL) if small else None
        if sigma2 is not None:
            scores = np.sum([pb.rss_grid(GCV_GRID) + 6.0 * sigma2 * pb.dof_grid(GCV_GRID)
                             for pb in problems], axis=0)
            fairing = float(GCV_GRID[int(np.argmin(scores))])
    curves = [_curve_from(pts, t, knots, pb, fairing) for pts, t, knots, pb in prepared]
    lams = [0.0 if pb is None else float(fairing) * pb.scale for *_, pb in prepared]
    return curves, sigma2, lams


def _rim_noise_variance(chains: Sequence[np.ndarray]) -> float | None:
    """Noise variance (mm^2 per coordinate; None where it cannot be told) of ordered rim
    chains ``(k_i, 3)``, from curves of about half as many control points as each chain has
    points at the floor weight: slack enough to leave the noise in the residuals, where a
    net-sized curve may interpolate its points (as :func:`_fit_curves` measures it where the
    net leaves no slack)."""
    small = [max(DEGREE + 1, (len(c) + 1) // 2) for c in chains]
    return _fit_curves(chains, n_ctrl=small, fairing=FAIRING_FLOOR_REL)[1]

