"""The fitted surface (:class:`SurfaceFit`), the paper's control-point count (eq. 4) and the
tensor-product design matrix shared by the surface solves."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from plate_recon.geometry.bspline import DEGREE, basis_matrices, surface_points

from .curves import CurveFit

TANGENT_WEIGHT = 0.0
#: Start value of the relative Levenberg-Marquardt damping of those rounds (adapted: / 10
#: after a round that lowers the RMS, x 10 after one that does not).
DAMPING_START = 1e-2
#: Largest number of unknowns solved with dense matrices in the tangent-distance rounds.
DENSE_MAX = 1200
#: Most joint rounds (boundary rows unknown too, ``config.joint_boundary``) after the


class FittedSurface:
    """What every fitted surface offers (a mixin of the fit dataclasses): ``poles``,
    ``knots_u``, ``knots_v``, ``degree`` and ``distances`` give the errors and the points."""

    poles: np.ndarray
    knots_u: np.ndarray
    knots_v: np.ndarray
    degree: int
    distances: np.ndarray

    @property
    def rmse(self) -> float:
        """Root mean square orthogonal distance, mm (eq. 16 with the square)."""
        return float(np.sqrt(np.mean(self.distances ** 2))) if self.distances.size else 0.0

    @property
    def max_error(self) -> float:
        """Largest absolute orthogonal distance, mm."""
        return float(np.max(np.abs(self.distances))) if self.distances.size else 0.0

    @property
    def p95_error(self) -> float:
        """95th percentile of the absolute orthogonal distances, mm."""
        return float(np.percentile(np.abs(self.distances), 95)) if self.distances.size else 0.0

    @property
    def n_ctrl(self) -> tuple[int, int]:
        """Control points per direction ``(nu, nv)``."""
        return int(self.poles.shape[0]), int(self.poles.shape[1])

    def evaluate(self, uv: np.ndarray) -> np.ndarray:
        """Surface points at ``(n, 2)`` parameters -> ``(n, 3)`` float mm."""
        return surface_points(self.poles, self.knots_u, self.knots_v, uv, degree=self.degree)


@dataclass(frozen=True)
class SurfaceFit(FittedSurface):
    """A fitted bicubic B-spline surface and its fit errors.

    Attributes:
        poles: ``(nu, nv, 3)`` float mm control net.
        knots_u: ``(nu + 4,)`` full clamped knot vector in [0, 1].
        knots_v: ``(nv + 4,)``.
        degree: 3 (both directions).
        uv: ``(n, 2)`` parameters of the orthogonal projections of ``points``.
        distances: ``(n,)`` signed orthogonal distances point -> surface, mm (positive on
            the side of ``Su x Sv``).
        iterations: number of least-squares solves of the accepted fit.
        fairing_weight: weight of the thin-plate term used (0 = none).
        points: ``(n, 3)`` the fitted points, boundary first in loop order from corner 0
            (each chain without its last point), then the interior points as given.
        n_boundary: number of boundary points (corners included) at the start of ``points``.
        curves: the four boundary curves in surface orientation: ``(v=0, u=1, v=1, u=0)``,
            i.e. chain 0, chain 1, reversed chain 2, reversed chain 3.
        rms_history: RMS (mm) after each least-squares solve.
    """

    poles: np.ndarray
    knots_u: np.ndarray
    knots_v: np.ndarray
    degree: int
    uv: np.ndarray
    distances: np.ndarray
    iterations: int
    fairing_weight: float
    points: np.ndarray
    n_boundary: int
    curves: tuple[CurveFit, CurveFit, CurveFit, CurveFit]
    rms_history: tuple[float, ...] = ()

    @property
    def n_rim(self) -> int:
        """Rim points (the four chains) at the start of ``points``; the interior follows (as
        :attr:`plate_recon.fitting.trimmed.TrimmedSurfaceFit.n_rim`)."""
        return self.n_boundary



def control_point_count(n_points: int, n_boundary: int) -> int:
    """Control points per direction, eq. 4 of the paper (at least 4).

    ``m = floor(sqrt(N - K)) + 2`` when ``sqrt(N - K)`` is an integer, else
    ``floor(sqrt(N - K)) + 1``, with ``N`` all points and ``K`` the boundary points
    (corners included), so ``N - K`` is the number of interior points.
    """
    if n_points < 0 or n_boundary < 0:
        raise ValueError("point counts must be non-negative")
    n_in = max(int(n_points) - int(n_boundary), 0)
    root = math.isqrt(n_in)
    m = root + 2 if root * root == n_in else root + 1
    return max(m, DEGREE + 1)


def _interior_design(uv: np.ndarray, ku: np.ndarray, kv: np.ndarray, nu: int,
                     nv: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Full tensor basis rows ``(n, nu*nv)`` and the interior / boundary column masks."""
    bu = basis_matrices(uv[:, 0], ku)[0]
    bv = basis_matrices(uv[:, 1], kv)[0]
    full = np.einsum("ni,nj->nij", bu, bv).reshape(uv.shape[0], nu * nv)
    inner = np.zeros((nu, nv), dtype=bool)
    inner[1:-1, 1:-1] = True
    inner = inner.reshape(-1)
    return full, inner, ~inner


def patch_area(surface, *, gauss: int | None = None) -> float:
    """Area (mm^2) of the whole parameter square of a B-spline surface (``poles``,
    ``knots_u``, ``knots_v``, ``degree``): ``|Su x Sv|`` by ``gauss``-point Gauss-Legendre
    quadrature per knot span and direction (default ``degree + 1``; on a plate the integrand is
    nearly polynomial: relative error below 1e-9)."""
    degree = int(getattr(surface, "degree", DEGREE))
    x, w = np.polynomial.legendre.leggauss(degree + 1 if gauss is None else gauss)

    def nodes(knots: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        b = np.unique(knots)
        lo, hi = b[:-1, None], b[1:, None]
        return ((0.5 * (hi - lo) * x + 0.5 * (hi + lo)).ravel(), (0.5 * (hi - lo) * w).ravel())

    tu, wu = nodes(np.asarray(surface.knots_u, dtype=float))
    tv, wv = nodes(np.asarray(surface.knots_v, dtype=float))
    bu = basis_matrices(tu, surface.knots_u, degree=degree, derivatives=1)
    bv = basis_matrices(tv, surface.knots_v, degree=degree, derivatives=1)
    poles = np.asarray(surface.poles, dtype=float)
    su = np.einsum("ai,ijk,bj->abk", bu[1], poles, bv[0], optimize=True)
    sv = np.einsum("ai,ijk,bj->abk", bu[0], poles, bv[1], optimize=True)
    jac = np.linalg.norm(np.cross(su, sv), axis=2)
    return float(np.sum(jac * np.outer(wu, wv)))
