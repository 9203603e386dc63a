"""Closed-form leave-one-out errors of a fitted face's interior points (lengths in mm).

The face is, about its converged state, a linear smoother of its points (penalised least
squares at its own fairing weight): its hat matrix gives each point's leave-one-out error
without a refit. The self-check ``between_points`` (:mod:`plate_recon.checks`) judges a face by
these errors, and the net-size refinement of :func:`plate_recon.fitting.coons.fit_coons_surface`
compares nets by them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .fairing import FAIRING_FLOOR_REL, PARAMETER_SQUARE, hat_diagonal, surface_fairing_matrix
from .surface import _interior_design

#: Leverage is capped here only to keep ``1 / (1 - h)`` finite: with any fairing the
#: leverage of a point is below 1, and ``r / (1 - h)`` of a point the fit nearly
#: interpolates is still its exact leave-one-out error (both factors are accurate).
LOO_MAX_LEVERAGE = 1.0 - 1e-9


@dataclass(frozen=True)
class LeaveOneOut:
    """Closed-form leave-one-out errors of a face's points (mm).

    Attributes:
        errors: ``(n,)`` how far the face, fitted without point ``k``, would pass from it.
        leverage: ``(n,)`` the points' hat-matrix diagonal.
        noise: the noise (standard deviation, mm, per coordinate) the same smoother sees in
            its residuals, ``sqrt(RSS / (n - trace H))``; None when the smoother has fewer
            than 3 residual degrees of freedom (it cannot tell noise from shape).
    """

    errors: np.ndarray
    leverage: np.ndarray
    noise: float | None

    def rms(self) -> float:
        return float(np.sqrt(np.mean(self.errors ** 2))) if self.errors.size else 0.0

    def max(self) -> float:
        return float(np.max(np.abs(self.errors))) if self.errors.size else 0.0


def _loo(residuals: np.ndarray, leverage: np.ndarray, dims: int) -> LeaveOneOut:
    h = np.minimum(leverage, LOO_MAX_LEVERAGE)
    norm = np.linalg.norm(residuals.reshape(len(h), -1), axis=1)
    slack = len(h) - float(np.sum(leverage))
    noise = float(np.sqrt(np.sum(norm ** 2) / (dims * slack))) if slack >= 3 else None
    return LeaveOneOut(errors=norm / (1.0 - h), leverage=h, noise=noise)


def interior_loo(fit) -> LeaveOneOut:
    """Leave-one-out errors of the interior points along the face normal.

    The face is, about its converged state, the penalised least squares of its interior
    points with the boundary rows held (the paper's eq. 10-15 and this fit's own jerk
    fairing at its relative weight ``fit.fairing_weight``): with the points' parameters
    ``fit.uv`` the hat matrix ``H`` of that smoother gives the exact leave-one-out error
    ``d_k / (1 - H_kk)`` of each interior point from its distance ``d_k``.
    """
    from .trimmed import TrimmedSurfaceFit  # trimmed builds on coons, which uses this module

    if isinstance(fit, TrimmedSurfaceFit):
        return _trimmed_interior_loo(fit)
    nb = fit.n_boundary
    uv, d = fit.uv[nb:], fit.distances[nb:]
    if len(d) == 0:
        return LeaveOneOut(np.zeros(0), np.zeros(0), None)
    nu, nv = fit.poles.shape[:2]
    full, inner, _ = _interior_design(uv, fit.knots_u, fit.knots_v, nu, nv)
    g = surface_fairing_matrix(nu, nv, lengths=PARAMETER_SQUARE, dense=True)   # as the fit
    g_in = g[np.ix_(inner, inner)]
    rel = fit.fairing_weight if fit.fairing_weight > 0 else FAIRING_FLOOR_REL
    return _loo(d, hat_diagonal(full[:, inner], g_in, rel), 1)


def _trimmed_interior_loo(fit) -> LeaveOneOut:
    """:func:`interior_loo` of a trimmed face: its net is the penalised least squares of ALL
    its points (rims and interior, nothing held), so the hat matrix is that of the whole
    fit; the errors are those of the interior points."""
    start = fit.n_rim
    if len(fit.distances) <= start:
        return LeaveOneOut(np.zeros(0), np.zeros(0), None)
    nu, nv = fit.poles.shape[:2]
    full = _interior_design(np.asarray(fit.uv, dtype=float), fit.knots_u, fit.knots_v, nu, nv)[0]
    g = surface_fairing_matrix(nu, nv, lengths=tuple(fit.lengths), dense=True)
    rel = fit.fairing_weight if fit.fairing_weight > 0 else FAIRING_FLOOR_REL
    h = hat_diagonal(full, g, rel)
    loo = _loo(np.asarray(fit.distances, dtype=float), h, 1)
    return LeaveOneOut(errors=loo.errors[start:], leverage=loo.leverage[start:], noise=loo.noise)
