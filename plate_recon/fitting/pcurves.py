"""Trim curves in a surface's parameter space (pcurves): open cubic B-splines from corner to
corner for the outline, closed (periodic) cubics for the holes, fitted by least squares with the
minimum-jerk fairing the boundary curves use, weighted by generalised cross-validation or the
unbiased risk (:mod:`plate_recon.fitting.fairing`).

The curves are fitted to the foot-point parameters of a plate's rim points in millimetre-scaled
parameters ``(u L_u, v L_v)`` (``L`` = the surface domain's size in mm), where chord lengths
and the fairing are isotropic on the plate, then scaled back into ``[0, 1]^2`` (a B-spline is
affine invariant, so the scaled curve is exactly the fitted one).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from plate_recon.errors import FitError
from plate_recon.geometry.bspline import (
    DEGREE,
    basis_matrices,
    curve_points,
    periodic_basis,
    periodic_jerk_gram,
)

from .curves import _curve_problem, _fit_curves, chord_length_params
from .fairing import (
    FAIRING_FLOOR_REL,
    GCV_GRID,
    _check_relative,
    _gcv_relative,
    _noise_variance,
    _PenalisedLstsq,
    _ubre_relative,
)


def _span_samples(breaks: np.ndarray, per_span: int) -> np.ndarray:
    """``per_span`` evenly spaced parameters on every span between ``breaks``, each span's
    start included, the last break not."""
    return (breaks[:-1, None] + (breaks[1:] - breaks[:-1])[:, None] * np.arange(per_span)
            / per_span).ravel()


@lru_cache(maxsize=32)
def _sample_basis(knot_bytes: bytes, degree: int, per_span: int) -> np.ndarray:
    """``(s, m)`` read-only basis of :meth:`PCurve.sample` for an open curve's knots."""
    knots = np.frombuffer(knot_bytes, dtype=float)
    t = np.append(_span_samples(np.unique(knots), per_span), 1.0)
    basis = basis_matrices(t, knots, degree=degree)[0]
    basis.setflags(write=False)
    return basis


@dataclass(frozen=True)
class PCurve:
    """A cubic B-spline curve in a surface's ``[0, 1]^2`` parameter space.

    Attributes:
        control_points: ``(m, 2)`` float uv.
        knots: open curve: the ``(m + 4,)`` clamped knot vector on [0, 1] (the curve starts at
            the first and ends at the last control point); closed curve: the ``(m + 1,)``
            uniform breakpoints ``0, 1/m, ..., 1`` of the periodic curve
            (:func:`plate_recon.geometry.bspline.periodic_basis`).
        params: ``(k,)`` parameters of the fitted rim points in the order the curve runs
            through them, in [0, 1].
        closed: True for a periodic curve (a hole), False for a corner-to-corner edge.
        degree: 3.
    """

    control_points: np.ndarray
    knots: np.ndarray
    params: np.ndarray
    closed: bool
    degree: int = DEGREE

    @property
    def n_ctrl(self) -> int:
        return int(self.control_points.shape[0])

    def evaluate(self, t: np.ndarray, *, derivatives: int = 0) -> np.ndarray:
        """uv at parameters ``t`` ``(n,)`` -> ``(n, 2)``; with ``derivatives = d > 0`` an
        ``(d + 1, n, 2)`` array of the point and its derivatives per unit ``t``."""
        if self.closed:
            b = periodic_basis(t, self.n_ctrl, derivatives=derivatives)
            out = b @ self.control_points
            return out[0] if derivatives == 0 else out
        return curve_points(self.control_points, self.knots, t, degree=self.degree,
                            derivatives=derivatives)

    def breakpoints(self) -> np.ndarray:
        """Distinct knots (span ends) in [0, 1], ascending."""
        return np.unique(self.knots)

    def sample(self, per_span: int = 16) -> np.ndarray:
        """``(s, 2)`` uv polyline: ``per_span`` points a knot span, both ends of an open curve
        included, a closed curve without repeating its first point."""
        if self.closed:
            return self.evaluate(_span_samples(self.breakpoints(), per_span))
        # The samples' basis depends on the knots alone, and the edges of a plate share a few
        # knot vectors: computed once for all of them.
        return _sample_basis(self.knots.tobytes(), self.degree, per_span) @ self.control_points

    def reversed(self) -> PCurve:
        """The same curve run the other way (parameter ``1 - t``)."""
        if self.closed:
            # C(1 - t) of a uniform periodic cubic (B_r(1 - s) = B_{3-r}(s)) has control points
            # Q_i = P_{(2 - i) mod m}: the reversed sequence rolled by 3.
            ctrl = np.roll(self.control_points[::-1], DEGREE, axis=0)
            params = np.mod(1.0 - self.params, 1.0)[::-1]
            return replace(self, control_points=ctrl, params=params)
        return replace(self, control_points=self.control_points[::-1].copy(),
                       knots=1.0 - self.knots[::-1], params=1.0 - self.params[::-1])

    def mapped_u(self) -> PCurve:
        """The curve in the parameters of the surface with ``u`` reversed (``u -> 1 - u``)."""
        ctrl = self.control_points.copy()
        ctrl[:, 0] = 1.0 - ctrl[:, 0]
        return replace(self, control_points=ctrl)


def _closed_params(points: np.ndarray) -> np.ndarray:
    """Chord-length parameters ``(k,)`` in [0, 1) of a closed loop of points ``(k, d)`` (the
    closing segment from the last point back to the first included)."""
    seg = np.linalg.norm(np.diff(np.vstack([points, points[:1]]), axis=0), axis=1)
    total = float(seg.sum())
    if not np.isfinite(total) or total <= 0.0:
        raise FitError("a hole's rim has zero length (all its points coincide)")
    return np.concatenate([[0.0], np.cumsum(seg)[:-1] / total])


def open_ctrl_count(k: int) -> int:
    """Control points of an edge's pcurve through ``k`` rim points (corners included): more
    than points, so that between sparse points the fairing (minimum jerk) shapes the edge,
    the weight set by the points' noise (:func:`plate_recon.fitting.curves.fit_boundary_curves`
    measures it where GCV cannot); at least 4 (a 3-point edge is then a parabola)."""
    return max(DEGREE + 1, k + 2)


def closed_ctrl_count(k: int) -> int:
    """Control points of a hole's closed pcurve through ``k`` rim points: twice as many as
    points, at least 12 (measured on 6-12 points of circles and ellipses: fewer control
    points than that interpolate sparse rims worse)."""
    return max(12, 2 * k)


def fit_pcurves(chains_uv: Sequence[np.ndarray], holes_uv: Sequence[np.ndarray],
                lengths: tuple[float, float], *, fairing: float | None = None
                ) -> tuple[tuple[PCurve, ...], tuple[PCurve, ...], float]:
    """Fit the trim curves of one plate in its surface's parameter space.

    The outline's edges are fitted as the four-sided path fits its boundary curves
    (:func:`plate_recon.fitting.curves.fit_boundary_curves`: chord-length parameters, ends
    interpolated, one weight for all edges by pooled leave-one-out cross-validation). Each hole
    gets its own weight: by GCV where its rim has enough points to tell noise from shape, else
    by the unbiased risk at the noise the outline's edges measure (a hole is a different shape
    from an edge, so the two are not pooled: a 7-point circle beside straight edges would read
    as noise to a pooled GCV).

    Args:
        chains_uv: the outline's edges, ``(k_i, 2)`` uv each (foot points of the rim points,
            corner to corner, ``k_i >= 2``); consecutive edges share their corner, which each
            curve interpolates (so the outline is closed and C0 at the corners).
        holes_uv: each hole's rim as one ordered closed loop ``(h_j, 2)`` uv (``h_j >= 3``,
            no repeated first point).
        lengths: the domain's size ``(L_u, L_v)`` in mm (see the module docstring).
        fairing: relative fairing weight of every curve, None = chosen as above.

    Returns:
        ``(outline pcurves, hole pcurves, relative fairing weight of the outline)``.

    Raises:
        FitError: too few points, non-finite or degenerate loops.
    """
    _check_relative(fairing)
    scale = np.asarray(lengths, dtype=float)

    def padded(uv: np.ndarray) -> np.ndarray:      # mm-scaled uv as 3-D points (z = 0)
        mm = np.asarray(uv, dtype=float) * scale
        return np.column_stack([mm, np.zeros(len(mm))])

    chains = [padded(c) for c in chains_uv]
    for i, c in enumerate(chains):
        if c.shape[0] < 2:
            raise FitError(f"outline edge {i} has fewer than 2 points")
    # Leave-one-out, as the four-sided path's boundary curves: GCV flattened noise-free edges
    # (rim points 1-5 mm off their curves; on the independent dev outline plates the median edge
    # RMS went 0.16 -> 0.06 mm, a three-corner plate's worst edge offset 11.8 -> 11.2 mm, and
    # on hull-cut plates 0.37 -> 0.09 mm; on 1 mm noise 2-4 % worse). A missed concave corner
    # still shows: on L plates with it forced away, rim offsets of 91-118 mm (GCV 110-186).
    curves, sigma2, lams = _fit_curves(chains, n_ctrl=[open_ctrl_count(len(c)) for c in chains],
                                       fairing=fairing, criterion="loo")
    rel = _relative_of(curves, chains, lams, fairing)
    outer = tuple(PCurve(control_points=c.control_points[:, :2] / scale, knots=c.knots,
                         params=c.params, closed=False) for c in curves)
    holes = []
    for j, h in enumerate(holes_uv):
        pts = padded(h)
        if pts.shape[0] < 3:
            raise FitError(f"hole {j} has {pts.shape[0]} rim points: a hole needs at least 3")
        t = _closed_params(pts)
        m = closed_ctrl_count(len(pts))
        problem = _PenalisedLstsq(periodic_basis(t, m)[0], pts, periodic_jerk_gram(m),
                                  np.zeros((m, 3)))
        if fairing is not None:
            w = float(fairing)
        elif _noise_variance([problem], GCV_GRID[0]) is None:
            w = _ubre_relative(problem, sigma2) if sigma2 is not None else FAIRING_FLOOR_REL
        else:
            w = _gcv_relative([problem])
        # A closed curve with more control points than rim points needs some fairing.
        ctrl = problem.solve(max(w, 1e-12))[:, :2] / scale
        holes.append(PCurve(control_points=ctrl, knots=np.linspace(0.0, 1.0, m + 1), params=t,
                            closed=True))
    return outer, tuple(holes), rel


def _relative_of(curves, chains, lams, fairing) -> float:
    """The relative weight the outline fit used (0 when every edge is a 2-point line)."""
    if fairing is not None:
        return float(fairing)
    for c, pts, lam in zip(curves, chains, lams, strict=True):
        problem = _curve_problem(pts, c.knots.size - DEGREE - 1, c.params)[3]
        if problem is not None and lam > 0:
            return float(lam / problem.scale)
    return 0.0


__all__ = ["PCurve", "chord_length_params", "closed_ctrl_count", "fit_pcurves", "open_ctrl_count"]
