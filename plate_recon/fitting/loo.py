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

from plate_recon.geometry.bspline import surface_normals

from .fairing import (
    FAIRING_FLOOR_REL,
    PARAMETER_SQUARE,
    hat_diagonal,
    leave_out_solutions,
    surface_fairing_matrix,
)
from .surface import _interior_design

#: Leverage is capped here only to keep ``1 / (1 - h)`` finite: with any fairing the
#: leverage of a point is below 1, and ``r / (1 - h)`` of a point the fit nearly
#: interpolates is still its exact leave-one-out error (both factors are accurate).
LOO_MAX_LEVERAGE = 1.0 - 1e-9

#: ...but a residual is only as exact as the projection that measured it: a point alone
#: pinning a control point (leverage 1 - 1.4e-7, held-out 51961524 hard-sparse-hull-009, a
#: 4 x 4 face at fairing 1e-8) read 62 km. Above this leverage the self-check solves the face
#: again without the point and takes that face's distance from it along the normal (0.84 mm
#: RMS there). On the 1,728 dev plates and two held-out splits 754 faces have such a point;
#: `between_points` changed by more than 10 % on 24, and passes now on 12 that read 2.46-21,843
#: mm (0-0.68 mm now): 11 stay `review` by other checks, one right face is `ok` now.
LOO_REFIT_LEVERAGE = 0.99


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


def interior_loo(fit, *, refit_pinned: bool = False) -> LeaveOneOut:
    """Leave-one-out errors of the interior points along the face normal.

    The face is, about its converged state, the penalised least squares of its interior
    points with the boundary rows held (the paper's eq. 10-15 and this fit's own jerk
    fairing at its relative weight ``fit.fairing_weight``): with the points' parameters
    ``fit.uv`` the hat matrix ``H`` of that smoother gives the exact leave-one-out error
    ``d_k / (1 - H_kk)`` of each interior point from its distance ``d_k``.

    ``refit_pinned``: the error of a point above :data:`LOO_REFIT_LEVERAGE` is measured on
    the face solved again without it (the figure the self-check reports). The net-size search
    keeps the closed form: on the 1,368 four-cornered dev plates (true boundary) the exact
    errors there shrank 65 nets, 49 faces less true by more than 10 %, 6 truer (a point
    alone pinning a control point of a coarse net reads as a net too coarse, and the larger
    net is truer).
    """
    from .trimmed import TrimmedSurfaceFit  # trimmed builds on coons, which uses this module

    if isinstance(fit, TrimmedSurfaceFit):
        return _trimmed_interior_loo(fit, refit_pinned=refit_pinned)
    nb = fit.n_boundary
    uv, d = fit.uv[nb:], fit.distances[nb:]
    if len(d) == 0:
        return LeaveOneOut(np.zeros(0), np.zeros(0), None)
    nu, nv = fit.poles.shape[:2]
    full, inner, held = _interior_design(uv, fit.knots_u, fit.knots_v, nu, nv)
    g = surface_fairing_matrix(nu, nv, lengths=PARAMETER_SQUARE, dense=True)   # as the fit
    g_in = g[np.ix_(inner, inner)]
    rel = fit.fairing_weight if fit.fairing_weight > 0 else FAIRING_FLOOR_REL
    a = full[:, inner]
    loo = _loo(d, hat_diagonal(a, g_in, rel), 1)
    if not refit_pinned:
        return loo
    poles = np.asarray(fit.poles, dtype=float).reshape(-1, 3)
    # the boundary rows are held: their part of each point, and the fairing's pull of them
    held_part = (full[:, held] @ poles[held], g[np.ix_(inner, held)] @ poles[held])
    return _refit_pinned(loo, fit, a, np.asarray(fit.points[nb:], float), g_in, rel, uv,
                         held=held_part)


def _refit_pinned(loo: LeaveOneOut, fit, a: np.ndarray, points: np.ndarray, g: np.ndarray,
                  rel: float, uv: np.ndarray, *,
                  held: tuple[np.ndarray, np.ndarray] | None = None,
                  first: int = 0) -> LeaveOneOut:
    """``loo`` with the errors of points above :data:`LOO_REFIT_LEVERAGE` measured on the
    face solved without each (:func:`.fairing.leave_out_solutions`): ``a`` ``(n, p)`` the
    solved columns of the design, ``points`` ``(n, 3)`` mm, ``uv`` ``(n, 2)`` their
    parameters; ``held``: where control points are held, ``(offset (n, 3), coupling (p, 3))``,
    their part of each point and the fairing's pull of them (None: none held); ``first``:
    rows before it (a trimmed face's rim points, whose errors are not reported) are not
    solved again."""
    pinned = first + np.flatnonzero(loo.leverage[first:] > LOO_REFIT_LEVERAGE)
    if not pinned.size:
        return loo
    offset, coupling = held if held is not None else (np.zeros_like(points), None)
    solved = leave_out_solutions(a, points - offset, g, rel, pinned, h=coupling)
    foot = np.einsum("mp,mpk->mk", a[pinned], solved) + offset[pinned]
    normal = surface_normals(fit.poles, fit.knots_u, fit.knots_v, uv[pinned])
    errors = loo.errors.copy()
    errors[pinned] = np.abs(np.einsum("mk,mk->m", points[pinned] - foot, normal))
    return LeaveOneOut(errors=errors, leverage=loo.leverage, noise=loo.noise)


def _trimmed_interior_loo(fit, *, refit_pinned: bool) -> LeaveOneOut:
    """:func:`interior_loo` of a trimmed face: its net is the penalised least squares of ALL
    its points (rims and interior, nothing held), so the hat matrix is that of the whole
    fit; the errors are those of the interior points."""
    start = fit.n_rim
    if len(fit.distances) <= start:
        return LeaveOneOut(np.zeros(0), np.zeros(0), None)
    nu, nv = fit.poles.shape[:2]
    uv = np.asarray(fit.uv, dtype=float)
    full = _interior_design(uv, fit.knots_u, fit.knots_v, nu, nv)[0]
    g = surface_fairing_matrix(nu, nv, lengths=tuple(fit.lengths), dense=True)
    rel = fit.fairing_weight if fit.fairing_weight > 0 else FAIRING_FLOOR_REL
    h = hat_diagonal(full, g, rel)
    loo = _loo(np.asarray(fit.distances, dtype=float), h, 1)
    if refit_pinned:
        loo = _refit_pinned(loo, fit, full, np.asarray(fit.points, dtype=float), g, rel, uv,
                            first=start)
    return LeaveOneOut(errors=loo.errors[start:], leverage=loo.leverage[start:], noise=loo.noise)
