"""Fairing energies and the penalised least squares that weighs them (GCV, unbiased risk).

Relative fairing weights (``_PenalisedLstsq``) are independent of units, point count and net
size; the weight is chosen per fit by leave-one-out cross-validation (:func:`_loo_relative`,
the default) or by generalised cross-validation (:func:`_gcv_relative`) and, where the
residual cannot show the noise, the unbiased risk at a measured noise level
(:func:`_ubre_relative`). Lengths in mm.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg

from plate_recon.errors import FitError
from plate_recon.geometry.bspline import clamped_uniform_knots, derivative_gram

GCV_GRID = np.logspace(-10.0, 2.0, 37)
#: Relative fairing weight used when GCV cannot choose (too few residual degrees of freedom,
#: e.g. a net with about as many control points as points, or round 1 of a surface fit):
#: keeps control points that no point constrains on the smoothest (minimum-jerk)
#: continuation, and costs nothing measurable on noise-free hull plates.
FAIRING_FLOOR_REL = 1e-4
#: Inflation of the effective parameters in the GCV score (Wood's mgcv uses 1.4): plain GCV
#: (1.0) chose 2e-5 on one noisy 83-point plate and let 97 mm wiggles through.
GCV_GAMMA = 1.4
#: GCV needs this many more data rows than effective parameters to mean anything; with fewer
#: the floor weight is used.
GCV_MIN_SLACK = 3
#: Relative weights tried by leave-one-out cross-validation (:func:`_loo_relative`). Below
#: 1e-8 a noise-free plate's LOO score is flat (the fit already interpolates) and the
#: hat-matrix formula loses precision (1 - h_ii ~ 1e-12).
LOO_GRID = GCV_GRID[GCV_GRID >= 1e-8]
#: Ways of choosing a fairing weight (``ReconConfig.fairing_criterion``): ``"hybrid"`` (the
#: default: curves by LOO, the surface by :func:`_hybrid_relative`), ``"loo"`` leave-one-out
#: prediction error, ``"gcv"`` generalised cross-validation with the unbiased risk where it
#: cannot decide (the release before issue 10).
FAIRING_CRITERIA = ("hybrid", "loo", "gcv")
#: Weight of the tangential part of the residual in the tangent-distance rounds (1 = plain


class _PenalisedLstsq:
    """``min |A x - r|^2 + lam (x^T G x + 2 x^T h)`` for every fairing weight at once.

    ``lam = relative * trace(A^T A) / trace(G)``: the relative weight is independent of the
    units, the number of points and the net size. One generalised eigen-decomposition of
    the pencil ``(A^T A, K)``, ``K = A^T A + mu G`` (well conditioned where ``G`` alone,
    a jerk energy with condition ~1e17, is not) gives, with K-orthonormal ``V``,
    ``(A^T A + lam G)^-1 = V diag(1 / (th + lam (1 - th) / mu)) V^T``: the solution, the
    residual and the effective number of parameters ``trace H`` (hat matrix
    ``H = A (A^T A + lam G)^-1 A^T``) of every weight cost one small matrix product.

    Args:
        a: ``(n, p)`` design matrix.
        r: ``(n, 3)`` right-hand side, mm.
        g: ``(p, p)`` symmetric positive semi-definite fairing matrix.
        h: ``(p, 3)`` linear fairing term from the fixed control points.
    """

    def __init__(self, a: np.ndarray, r: np.ndarray, g: np.ndarray, h: np.ndarray) -> None:
        self.a, self.r = a, r
        self.n = a.shape[0]
        ata = a.T @ a
        self.scale = _weight_scale(ata, g)
        mu = 1e-2 * self.scale
        k_mat = _ridged_normal_matrix(ata, g, mu)
        try:
            # Divide and conquer (LAPACK sygvd): about twice as fast as the default sygv on
            # nets of 100-250 control points.
            th, self.t = scipy.linalg.eigh(ata, k_mat, driver="gvd")
        except np.linalg.LinAlgError as exc:
            raise FitError(f"the penalised least-squares system is singular: {exc}") from exc
        self.th = np.clip(th, 0.0, 1.0)
        self.gs = (1.0 - self.th) / mu
        self.cr = self.t.T @ (a.T @ r)
        self.ch = self.t.T @ h
        self._at: np.ndarray | None = None
        self._at2: np.ndarray | None = None

    def _denominator(self, relative: float) -> np.ndarray:
        return self.th + relative * self.scale * self.gs

    def _a_t(self) -> np.ndarray:
        """``(n, p)`` the design matrix in the eigenbasis, ``A T`` (computed once)."""
        if self._at is None:
            self._at = self.a @ self.t
        return self._at

    def _den_grid(self, relatives: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(rels (R,), den (R, p))``: :meth:`_denominator` at each of ``R`` weights."""
        rels = np.asarray(relatives, dtype=float).reshape(-1)
        return rels, self.th[None, :] + rels[:, None] * self.scale * self.gs[None, :]

    def _grid(self, relatives: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(den (R, p), residuals (R, n, 3))`` at each of ``R`` relative weights."""
        rels, den = self._den_grid(relatives)
        coef = (self.cr[None] - rels[:, None, None] * self.scale * self.ch[None]) / den[..., None]
        return den, np.matmul(self._a_t()[None], coef) - self.r[None]

    def dof(self, relative: float) -> float:
        """Effective number of parameters ``trace H`` (per coordinate)."""
        return float(np.sum(self.th / self._denominator(relative)))

    def coefficients(self, relative: float) -> np.ndarray:
        return (self.cr - relative * self.scale * self.ch) / self._denominator(relative)[:, None]

    def solve(self, relative: float) -> np.ndarray:
        """``(p, 3)`` solution for a relative weight ``> 0``."""
        return self.t @ self.coefficients(relative)

    def rss(self, relative: float) -> float:
        """Residual sum of squares (all coordinates), mm^2."""
        return float(np.sum(self._residuals(relative) ** 2))

    def dof_grid(self, relatives: np.ndarray) -> np.ndarray:
        """``(R,)``: :meth:`dof` at each of ``R`` relative weights, in one product (the weight
        searches score whole grids)."""
        return np.sum(self.th[None, :] / self._den_grid(relatives)[1], axis=1)

    def rss_grid(self, relatives: np.ndarray) -> np.ndarray:
        """``(R,)``: :meth:`rss` at each of ``R`` relative weights, in one product."""
        res = self._grid(relatives)[1]
        return np.sum(res.reshape(res.shape[0], -1) ** 2, axis=1)

    def _residuals(self, relative: float) -> np.ndarray:
        """``(n, 3)`` residuals ``A x - r`` of the solution at a relative weight, mm."""
        return self._a_t() @ self.coefficients(relative) - self.r

    def loo(self, relative: float) -> np.ndarray:
        """``(n,)`` squared leave-one-out residuals (3 coordinates summed), mm^2: the error
        at each row of the fit made without it, ``|r_i| / (1 - h_ii)`` from the hat matrix
        ``h_ii = sum_k (A T)_ik^2 / (th_k + lam' gs_k)`` (exact for a linear smoother,
        no refit)."""
        res = self._residuals(relative)
        hat = (self._a_t() ** 2) @ (1.0 / self._denominator(relative))
        return np.sum(res ** 2, axis=1) / np.maximum(1.0 - hat, 1e-12) ** 2

    def loo_grid(self, relatives: np.ndarray) -> np.ndarray:
        """``(R, n)``: :meth:`loo` at each of ``R`` relative weights, in a few products for
        all of them (the net-size search and :func:`_loo_relative` score whole grids)."""
        den, res = self._grid(relatives)                                  # (R, p), (R, n, 3)
        if self._at2 is None:
            self._at2 = self._a_t() ** 2
        hat = (1.0 / den) @ self._at2.T                                                  # (R, n)
        return np.sum(res ** 2, axis=2) / np.maximum(1.0 - hat, 1e-12) ** 2


def _weight_scale(ata: np.ndarray, g: np.ndarray) -> float:
    """``trace(A^T A) / trace(G)``, the absolute weight of relative weight 1 (1 where either
    trace is 0: then ``A`` or ``G`` is zero and the weight changes nothing)."""
    tr_a, tr_g = float(np.trace(ata)), float(np.trace(g))
    return tr_a / tr_g if tr_a > 0 and tr_g > 0 else 1.0


def _ridged_normal_matrix(ata: np.ndarray, g: np.ndarray, lam: float) -> np.ndarray:
    """``A^T A + lam G`` plus a ridge of 1e-12 of the mean diagonal of ``A^T A`` (1e-12 when
    it is 0): positive definite where the points and the fairing leave a direction free."""
    k_mat = ata + lam * g
    tr_a = float(np.trace(ata))
    k_mat[np.diag_indices_from(k_mat)] += 1e-12 * (tr_a / max(ata.shape[0], 1) if tr_a > 0 else 1.0)
    return k_mat


def hat_diagonal(a: np.ndarray, g: np.ndarray, relative: float) -> np.ndarray:
    """``(n,)`` leverages ``diag(A (A^T A + lam G)^-1 A^T)`` of one penalised least squares
    at a relative weight (``lam = relative * trace(A^T A) / trace(G)``, as
    :class:`_PenalisedLstsq`), by one Cholesky factorisation: the cheap route when the
    weight is known.

    Args:
        a: ``(n, p)`` design matrix.
        g: ``(p, p)`` symmetric positive semi-definite fairing matrix.
        relative: relative weight ``>= 0``.
    """
    ata = a.T @ a
    k_mat = _ridged_normal_matrix(ata, g, relative * _weight_scale(ata, g))
    try:
        low = scipy.linalg.cholesky(k_mat, lower=True, check_finite=False)
    except np.linalg.LinAlgError:
        return np.einsum("ij,ji->i", a, np.linalg.pinv(k_mat) @ a.T)
    z = scipy.linalg.solve_triangular(low, a.T, lower=True, check_finite=False)
    return np.einsum("ij,ij->j", z, z)


def leave_out_solutions(a: np.ndarray, r: np.ndarray, g: np.ndarray, relative: float,
                        rows: np.ndarray, *, h: np.ndarray | None = None) -> np.ndarray:
    """``(m, p, 3)``: for each of ``rows`` ``(m,) int``, the minimiser of ``|A x - r|^2 +
    lam (x^T G x + 2 x^T h)`` (as :class:`_PenalisedLstsq`, at the weight ``lam`` of the whole
    problem: a fixed smoother) with that row left out, by one factorisation each. For a row
    whose leverage is near 1 the closed form ``r_k / (1 - h_kk)`` divides a residual that the
    projection's tolerance dominates by a number near 0; this solves instead.

    Args:
        a: ``(n, p)`` design matrix; r: ``(n, 3)`` right-hand side, mm;
        g: ``(p, p)`` symmetric positive semi-definite fairing matrix; relative: ``>= 0``;
        h: ``(p, 3)`` the fairing's coupling to control points held fixed (``G_ph x_held``;
            None: none held).
    """
    ata = a.T @ a
    lam = relative * _weight_scale(ata, g)
    k_mat = _ridged_normal_matrix(ata, g, lam)
    rhs = a.T @ r if h is None else a.T @ r - lam * h
    out = np.empty((len(rows), a.shape[1], r.shape[1]))
    for i, row in enumerate(np.asarray(rows, dtype=int)):
        ak = a[row]
        out[i] = scipy.linalg.solve(k_mat - np.outer(ak, ak), rhs - np.outer(ak, r[row]),
                                    assume_a="sym", check_finite=False)
    return out


def penalised_solve(a: np.ndarray, r: np.ndarray, g: np.ndarray, relative: float
                    ) -> tuple[np.ndarray, float] | None:
    """``(x (p, 3), lam)`` minimising ``|A x - r|^2 + lam x^T G x`` at a known relative
    weight (``lam = relative * trace(A^T A) / trace(G)``, as :class:`_PenalisedLstsq`) by
    one Cholesky factorisation, the cheap route when no weight is searched for; None when
    the system is not positive definite (then :class:`_PenalisedLstsq` decides).

    Args:
        a: ``(n, p)`` design matrix; r: ``(n, 3)`` right-hand side, mm;
        g: ``(p, p)`` symmetric positive semi-definite fairing matrix; relative: ``> 0``.
    """
    ata = a.T @ a
    lam = relative * _weight_scale(ata, g)
    try:
        factor = scipy.linalg.cho_factor(_ridged_normal_matrix(ata, g, lam), lower=True,
                                         check_finite=False)
    except np.linalg.LinAlgError:
        return None
    x = scipy.linalg.cho_solve(factor, a.T @ r, check_finite=False)
    return (x, lam) if np.all(np.isfinite(x)) else None


def _gcv_relative(problems: Sequence[_PenalisedLstsq]) -> float:
    """The relative fairing weight that minimises the pooled generalised cross-validation
    score ``GCV = N sum RSS / (N - gamma sum trace H)^2`` of one or more penalised fits
    (Craven & Wahba 1979; ``gamma = GCV_GAMMA`` > 1 as in mgcv, because plain GCV now and
    then picks a far too small weight on small samples) over ``GCV_GRID``.

    GCV needs no noise estimate: on noise-free data the residual falls with the weight and
    the floor is taken, on noisy data the trade between residual and effective parameters
    picks a weight that grows with the noise. Pooling shares one weight between fits that
    see the same noise (the four boundary curves): a 5-point edge cannot tell noise from
    shape, a 20-point one can. When even the least faired fit leaves fewer than
    ``GCV_MIN_SLACK`` residual degrees of freedom the data cannot tell noise from shape
    either, and ``FAIRING_FLOOR_REL`` is used.
    """
    rels = GCV_GRID
    n = sum(pb.n for pb in problems)
    dofs = np.sum([pb.dof_grid(rels) for pb in problems], axis=0)
    if n - dofs[0] < GCV_MIN_SLACK:
        return FAIRING_FLOOR_REL
    # Weights leaving (gamma-inflated) no residual degrees of freedom are not candidates.
    rss = np.sum([pb.rss_grid(rels) for pb in problems], axis=0)
    slack = n - GCV_GAMMA * dofs
    scores = np.where(slack >= 1.0, n * rss / np.maximum(slack, 1.0) ** 2, np.inf)
    if not np.isfinite(scores).any():
        return FAIRING_FLOOR_REL
    # Ties (noise-free data: RSS ~ 0 for every weight) go to the smallest weight.
    tie = 1e-9 * float(np.abs(scores[np.isfinite(scores)]).max())
    return float(rels[int(np.argmin(scores + tie * np.arange(rels.size)))])


def _loo_relative(problems: Sequence[_PenalisedLstsq]) -> float:
    """The relative fairing weight that minimises the pooled leave-one-out prediction error
    ``sum_i |r_i / (1 - h_ii)|^2`` of one or more penalised fits over ``LOO_GRID``.

    Unlike GCV (one mean leverage for all rows), LOO sees each row's own leverage: a point
    that alone holds up a part of the net (``h_ii`` near 1: the one point of a 1.4 m gap,
    or of a plate's short edge) is predicted badly when left out unless the fairing
    carries that part, so LOO picks a weight at which the net between sparse points is the
    fairing's and not a wiggle through one point. On noise-free data, where GCV ties and
    takes the smallest weight, the prediction error still decides; where the residual is
    model error (a net too small for the plate) it is not read as noise either. Ties go to
    the smallest weight.
    """
    scores = np.sum([pb.loo_grid(LOO_GRID).sum(axis=1) for pb in problems], axis=0)
    tie = 1e-9 * float(np.abs(scores).max())
    best = int(np.argmin(scores + tie * np.arange(LOO_GRID.size)))
    return float(LOO_GRID[best])


def _hybrid_relative(problems: Sequence[_PenalisedLstsq]) -> float:
    """The leave-one-out weight (:func:`_loo_relative`) where it sees no noise (a weight
    at most ``FAIRING_FLOOR_REL``), else GCV's (:func:`_gcv_relative`) where GCV can decide.

    Both see noise on noisy points, and there GCV (with its ``GCV_GAMMA`` inflation) smooths
    more than LOO and is closer to the truth (measured on the hull plates at sigma 1-3 mm).
    On noise-free points GCV either ties and takes the smallest weight (a net through every
    point, free to wiggle where one point alone holds it), cannot decide (as many control
    points as points), or reads the misfit of a net too small for the plate as noise and
    flattens it; the prediction error of the left-out points is not fooled by any of these.
    """
    rel = _loo_relative(problems)
    if rel <= FAIRING_FLOOR_REL:
        return rel
    n = sum(pb.n for pb in problems)
    if n - sum(pb.dof(GCV_GRID[0]) for pb in problems) >= GCV_MIN_SLACK:
        return max(_gcv_relative(problems), rel)
    return rel


def _criterion_relative(problem: _PenalisedLstsq, criterion: str,
                        sigma2: float | None = None) -> float:
    """The relative weight ``criterion`` (:data:`FAIRING_CRITERIA`) chooses for one surface
    problem: ``"loo"`` :func:`_loo_relative`, ``"hybrid"`` :func:`_hybrid_relative`, ``"gcv"``
    :func:`_gcv_relative`, or where GCV cannot decide (too few residual degrees of freedom)
    and the noise variance ``sigma2`` (mm^2, per coordinate) is known, the unbiased risk
    (:func:`_ubre_relative`)."""
    if criterion == "loo":
        return _loo_relative([problem])
    if criterion == "hybrid":
        return _hybrid_relative([problem])
    if _noise_variance([problem], GCV_GRID[0]) is None and sigma2 is not None:
        return _ubre_relative(problem, sigma2)
    return _gcv_relative([problem])


def _check_criterion(criterion: str) -> None:
    if criterion not in FAIRING_CRITERIA:
        raise FitError(f"fairing criterion must be one of {FAIRING_CRITERIA}, got {criterion!r}")


def _noise_variance(problems: Sequence[_PenalisedLstsq], relative: float) -> float | None:
    """Per-coordinate noise variance ``sum RSS / (3 (N - sum trace H))`` (mm^2) of fits at a
    relative weight, or None when they leave fewer than ``GCV_MIN_SLACK`` residual degrees
    of freedom."""
    n = sum(pb.n for pb in problems)
    dof = sum(pb.dof(relative) for pb in problems)
    if n - dof < GCV_MIN_SLACK:
        return None
    return sum(pb.rss(relative) for pb in problems) / (3.0 * (n - dof))


def _ubre_relative(problem: _PenalisedLstsq, sigma2: float) -> float:
    """The relative weight minimising the unbiased risk estimate ``RSS + 6 sigma^2 trace H``
    (Mallows' C_p, 3 coordinates) for a known per-coordinate noise variance ``sigma2``.

    Used where GCV cannot decide: with the paper's eq. 4 a net has about as many unknown
    control points as there are interior points, so the residual alone cannot show the noise;
    the boundary curves (more points than control points) measure it instead.
    """
    scores = problem.rss_grid(GCV_GRID) + 6.0 * sigma2 * problem.dof_grid(GCV_GRID)
    return float(GCV_GRID[int(np.argmin(scores))])


def _check_relative(relative: float | None) -> None:
    if relative is not None and not (np.isfinite(relative) and relative >= 0):
        raise FitError(f"the fairing weight must be a finite number >= 0, got {relative}")


def curve_fairing_matrix(n_ctrl: int) -> np.ndarray:
    """``(m, m)`` exact jerk energy ``integral |C'''(t)|^2 dt`` of a clamped uniform cubic
    with ``m`` control points, as a quadratic form of the control points.

    Minimum-jerk fairing reproduces every quadratic (parabolic arcs, circular arcs to high
    order) exactly, so it bends sparse boundary points the way a plate edge bends, where the
    second-difference (thin-beam) fairing pulls the curve straight near its ends (measured
    on 20 hull plates: edge RMS 0.02-0.7 mm instead of 0.2-1.7 mm).
    """
    return derivative_gram(clamped_uniform_knots(n_ctrl), 3)


#: Lengths given to :func:`surface_fairing_matrix` by the four-sided fit
#: (:mod:`.coons`), its size search (:func:`.sizing.loo_score`) and its leave-one-out errors
#: (:func:`.loo.interior_loo`):
#: the jerk energy isotropic on the parameter square, each knot span of either direction
#: weighed alike, instead of isotropic on the plate (``(L_u, L_v)``, which on a plate 3:1 long
#: weighs a derivative across it 3^6 times one along it at the same parameter step; the
#: trimmed path keeps that, its parameters being isotropic in mm). Measured on the six dev
#: seeds of the independent generator, four-cornered plates, true boundary (stop 36,
#: docs/evaluation.md): noise-free real-hull plates median true RMS 0.042 -> 0.036 mm
#: (make_surface 0.035), within 1.25 x make_surface + 0.1 mm 94.2 -> 97.2 %, faces more than
#: 2 mm off 21 -> 17 of 360; analytic and hard plates (1,008, noisy ones too) 56 -> 45 faces
#: more than 2 mm off, 203 truer by more than 10 % against 122 less true (line-by-line rows
#: median 0.009 -> 0.017 mm, noisy plates 0.56 -> 0.49 mm, sparse hull 1.10 -> 0.74 mm). It costs
#: the own generator's long plates, where the size search takes other nets (docs/sizing.md).
PARAMETER_SQUARE = (1.0, 1.0)


def _surface_fairing_terms(nu: int, nv: int, lengths: tuple[float, float]) -> list:
    """``(G_u, G_v, weight)`` of the jerk energy's four terms (:func:`surface_fairing_matrix`)."""
    ku, kv = clamped_uniform_knots(nu), clamped_uniform_knots(nv)
    gu = [derivative_gram(ku, k) for k in range(4)]
    gv = [derivative_gram(kv, k) for k in range(4)]
    r = float(lengths[0]) / float(lengths[1])
    return [(gu[3], gv[0], 1.0), (gu[2], gv[1], 3.0 * r**2), (gu[1], gv[2], 3.0 * r**4),
            (gu[0], gv[3], r**6)]


def surface_fairing_matrix(nu: int, nv: int, *, lengths: tuple[float, float] = PARAMETER_SQUARE,
                           dense: bool = False) -> scipy.sparse.csr_matrix | np.ndarray:
    """Exact jerk energy of a clamped uniform bicubic as a sparse ``(nu*nv, nu*nv)`` matrix
    (``dense=True``: a dense array, faster to build for small nets).

    ``E = integral (f_xxx^2 + 3 f_xxy^2 + 3 f_xyy^2 + f_yyy^2) dx dy`` for each coordinate,
    with ``x = L_u u``, ``y = L_v v`` (``lengths`` = the plate's size along u and v, mm) so
    that the energy is isotropic on the plate, not on the parameter square (the trimmed fit);
    :data:`PARAMETER_SQUARE` makes it isotropic on the parameter square (the four-sided fit);
    flattened row-major (``i * nv + j``), scaled by ``L_u^5 / L_v`` (only relative weights
    matter).

    Its null space is every quadratic: the fairing does not flatten a curved plate (a
    thin-plate energy, ``f_xx^2 + 2 f_xy^2 + f_yy^2``, biases every bilge and hull plate
    toward a plane), while between sparse points it gives the smoothest continuation.
    """
    terms = _surface_fairing_terms(nu, nv, lengths)
    if dense:
        return sum(c * np.kron(a, b) for a, b, c in terms)
    sp = scipy.sparse
    return sum(c * sp.kron(sp.csr_matrix(a), sp.csr_matrix(b)) for a, b, c in terms).tocsr()


def _solve_spd_banded(lhs, b: np.ndarray) -> np.ndarray:
    """Solve a sparse, banded, symmetric positive definite system ``(n, n)`` by LAPACK's
    banded Cholesky (several times faster here than a general sparse LU); falls back to
    sparse LU when it is not positive definite (only possible without fairing and
    damping)."""
    a = scipy.sparse.csr_matrix(lhs).tocoo()      # canonical: no duplicate entries
    upper = a.row <= a.col
    rows, cols = a.row[upper], a.col[upper]
    kd = int((cols - rows).max()) if cols.size else 0
    ab = np.zeros((kd + 1, a.shape[0]))
    ab[kd + rows - cols, cols] = a.data[upper]
    try:
        return scipy.linalg.solveh_banded(ab, b, check_finite=False)
    except np.linalg.LinAlgError:
        return np.asarray(scipy.sparse.linalg.spsolve(a.tocsc(), b))
