"""Steps 5b-5d: Coons control net, interior control points by least squares with the boundary
fixed (eq. 10-15), re-projection rounds, and :func:`fit_coons_surface` composing them."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from itertools import takewhile

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg

from plate_recon.config import DEFAULT_CONFIG, ReconConfig
from plate_recon.errors import FitError
from plate_recon.geometry.bspline import (
    DEGREE,
    clamped_uniform_knots,
    greville_abscissae,
    surface_normals,
)

from .curves import _fit_curves, _rim_noise_variance, chord_length_params
from .fairing import (
    FAIRING_FLOOR_REL,
    PARAMETER_SQUARE,
    _check_criterion,
    _check_relative,
    _criterion_relative,
    _PenalisedLstsq,
    surface_fairing_matrix,
)
from .joint import _joint_rounds
from .loo import interior_loo
from .projection import _project, _signed_distances
from .sizing import choose_net_size
from .surface import (
    DAMPING_START,
    DENSE_MAX,
    TANGENT_WEIGHT,
    SurfaceFit,
    _interior_design,
    control_point_count,
)

MAX_CTRL = 40
#: Relative fairing weight of a fit whose first round (at ``FAIRING_FLOOR_REL``) already
#: comes within ``tau_mm`` of its points, the automatic weight having no noise to judge by
#: (noise-free points): the fit is redone at this weight and kept where it stays within
#: ``tau_mm``, the smoothest of the two that the points allow. Measured on the six dev seeds
#: of the independent generator (1,368 four-cornered plates, true boundary): median true
#: RMS 0.007 -> 0.005 mm on the analytic plates and 0.071 -> 0.059 mm on the hard ones, hull
#: plates within 1.25 x make_surface + 0.1 mm 93.1 -> 94.2 % (their median stays 0.042 mm,
#: make_surface's 0.035), plates off by more than 2 mm 94 -> 95. (1e-3 as round 1's weight
#: for every automatic fit did about as well there but made a sparse bilge plate whose
#: round 1 misses its points 1.7 -> 2.2-2.4 mm off the true plate; the criterion choosing
#: on noise-free plates too was worse: hull median 0.048 mm, 88.6 % within.)
SMOOTH_WITHIN_TAU_REL = 1e-3
#: Ways of choosing the net size when ``ReconConfig.n_ctrl`` is None (``ReconConfig.sizing``).
SIZINGS = ("cv", "eq4")


def coons_control_net(bottom: np.ndarray, right: np.ndarray, top: np.ndarray,
                      left: np.ndarray, *, knots_u: np.ndarray | None = None,
                      knots_v: np.ndarray | None = None,
                      abscissae: str = "greville") -> np.ndarray:
    """Bilinearly blended Coons control net from four boundary control polygons (eq. 7).

    ``Q_ij = (1-u_i) Q_0j + u_i Q_{nu-1,j} + (1-v_j) Q_i0 + v_j Q_{i,nv-1} - bilinear corners``.

    Args:
        bottom: ``(nu, 3)`` control points of the ``v = 0`` curve, ``u`` 0 -> 1.
        right: ``(nv, 3)`` of the ``u = 1`` curve, ``v`` 0 -> 1.
        top: ``(nu, 3)`` of the ``v = 1`` curve, ``u`` 0 -> 1.
        left: ``(nv, 3)`` of the ``u = 0`` curve, ``v`` 0 -> 1.
        knots_u, knots_v: knot vectors (default clamped uniform) for the abscissae.
        abscissae: ``"greville"`` (default) uses the Greville abscissae of the knots as
            ``u_i, v_j``; then the net reproduces any bilinear patch exactly (the B-spline
            of a bilinear function has its control points at the Greville abscissae).
            ``"uniform"`` is the paper's eq. 8, ``u_i = i / (nu - 1)``, exact only on
            parallelograms.

    Returns:
        ``(nu, nv, 3)`` float mm; its boundary rows are the given polygons.

    Raises:
        FitError: when the polygons do not share their corner points or shapes mismatch.
    """
    bottom, right, top, left = (np.asarray(c, dtype=float) for c in (bottom, right, top, left))
    nu, nv = bottom.shape[0], left.shape[0]
    if top.shape != (nu, 3) or bottom.shape != (nu, 3) or right.shape != (nv, 3) \
            or left.shape != (nv, 3):
        raise FitError("opposite boundary curves need the same number of control points: "
                       f"bottom {bottom.shape}, right {right.shape}, top {top.shape}, "
                       f"left {left.shape}")
    c00, c10, c11, c01 = bottom[0], bottom[-1], top[-1], top[0]
    scale = max(float(np.ptp(np.vstack([bottom, right, top, left]), axis=0).max()), 1.0)
    for a, b, name in ((left[0], c00, "0"), (right[0], c10, "1"), (right[-1], c11, "2"),
                       (left[-1], c01, "3")):
        if np.linalg.norm(a - b) > 1e-9 * scale:
            raise FitError(f"boundary curves do not share corner {name}: {a} vs {b}")
    if abscissae == "greville":
        ku = clamped_uniform_knots(nu) if knots_u is None else np.asarray(knots_u, float)
        kv = clamped_uniform_knots(nv) if knots_v is None else np.asarray(knots_v, float)
        u, v = greville_abscissae(ku), greville_abscissae(kv)
    elif abscissae == "uniform":
        u, v = np.linspace(0.0, 1.0, nu), np.linspace(0.0, 1.0, nv)
    else:
        raise ValueError(f"abscissae must be 'greville' or 'uniform', got {abscissae!r}")
    uu, vv = u[:, None, None], v[None, :, None]
    ruled_u = (1 - uu) * left[None, :, :] + uu * right[None, :, :]
    ruled_v = (1 - vv) * bottom[:, None, :] + vv * top[:, None, :]
    bilinear = ((1 - uu) * (1 - vv) * c00 + uu * (1 - vv) * c10 + uu * vv * c11
                + (1 - uu) * vv * c01)
    net = ruled_u + ruled_v - bilinear
    # Boundary rows exactly equal to the curves (the formula reproduces them up to rounding).
    net[:, 0], net[:, -1], net[0, :], net[-1, :] = bottom, top, left, right
    return net


def _solve_interior(poles: np.ndarray, ku: np.ndarray, kv: np.ndarray, pts: np.ndarray,
                    uv: np.ndarray, g, relative: float | None, normals: np.ndarray | None,
                    damping: float = 0.0, weight: float | None = None,
                    sigma2: float | None = None,
                    criterion: str = "hybrid") -> tuple[np.ndarray, float, float]:
    """Least-squares interior control points with the boundary rows fixed (eq. 10-15).

    Minimises ``sum_k (S_k - p_k)^T W_k (S_k - p_k) + lam * E_jerk`` over the interior
    control points, ``S_k = M_k Q_in + H_k``. Without ``normals``, ``W_k = I`` (the paper's
    point-distance least squares, eq. 15), and ``lam`` is ``relative`` times the trace ratio
    or, with ``relative=None``, chosen by leave-one-out cross-validation (``criterion="loo"``;
    ``"hybrid"``: GCV where it sees noise, else LOO, :func:`_hybrid_relative`;
    :func:`_loo_relative`) or by GCV (``"gcv"``, :func:`_gcv_relative`; where GCV cannot
    decide, by the unbiased risk with the boundary curves' noise variance ``sigma2``,
    :func:`_ubre_relative`). With the foot-point
    ``normals`` of the previous surface, ``W_k = n n^T + w_t (I - n n^T)`` (tangent-distance
    minimisation, ``w_t = TANGENT_WEIGHT``) with the absolute ``weight`` of round 1: the
    error that is measured, the orthogonal distance, is then what is minimised, and the
    re-parametrisation loop converges in a few rounds where the point-distance version only
    creeps (points sliding along the surface cost nothing).

    Returns:
        ``(poles (nu, nv, 3), absolute weight, relative weight)``.
    """
    nu, nv, _ = poles.shape
    full, inner, outer = _interior_design(uv, ku, kv, nu, nv)
    q = poles.reshape(-1, 3)
    m_in = full[:, inner]
    n_in = m_in.shape[1]
    rhs = pts - full[:, outer] @ q[outer]          # P_in - H  (eq. 15)
    g_ii = g[inner][:, inner]
    fair_rhs = g[inner][:, outer] @ q[outer]       # (n_in, 3)
    if normals is None:
        _check_relative(relative)
        if relative == 0.0:
            x, *_ = np.linalg.lstsq(m_in, rhs, rcond=None)
            lam = rel = 0.0
        else:
            problem = _PenalisedLstsq(m_in, rhs, g_ii.toarray(), fair_rhs)
            # where GCV cannot decide, the edges' noise variance sigma2 can
            rel = (float(relative) if relative is not None
                   else _criterion_relative(problem, criterion, sigma2))
            x, lam = problem.solve(rel), rel * problem.scale
    else:
        lam = float(weight or 0.0)
        rel = float(relative or 0.0)
        w_t = TANGENT_WEIGHT
        # Normal component of S_k as a function of the 3 * n_in unknowns (index = 3 * control
        # point + coordinate): dense, the nets are small.
        gn = (m_in[:, :, None] * normals[:, None, :]).reshape(len(pts), 3 * n_in)
        data = gn.T @ gn
        if w_t:
            data = (1 - w_t) * data + w_t * np.kron(m_in.T @ m_in, np.eye(3))
        # Levenberg-Marquardt damping of the change of the control points: keeps the
        # linearisation valid (tangential sliding is otherwise nearly free) and vanishes at
        # the fixed point, so it does not bias the result.
        mu = damping * float(np.trace(data)) / (3 * n_in)
        current = q[inner].reshape(-1)
        b = ((1 - w_t) * (gn.T @ np.einsum("ij,ij->i", normals, rhs))
             - lam * fair_rhs.reshape(-1) + mu * current)
        if w_t:
            b = b + w_t * (m_in.T @ rhs).reshape(-1)
        if 3 * n_in <= DENSE_MAX:
            lhs = data + lam * np.kron(g_ii.toarray(), np.eye(3)) + mu * np.eye(3 * n_in)
            try:
                x = scipy.linalg.cho_solve(scipy.linalg.cho_factor(lhs), b)
            except np.linalg.LinAlgError:
                x = np.linalg.lstsq(lhs, b, rcond=None)[0]
        else:
            # Large nets (tolerance-driven sizes): the normal matrix is sparse.
            sp = scipy.sparse
            lhs = (sp.csr_matrix(data) + lam * sp.kron(g_ii, sp.identity(3))
                   + mu * sp.identity(3 * n_in)).tocsc()
            x = scipy.sparse.linalg.spsolve(lhs, b)
        x = np.asarray(x).reshape(n_in, 3)
    if not np.all(np.isfinite(x)):
        raise FitError("the least-squares system for the interior control points is singular")
    new = q.copy()
    new[inner] = x
    return new.reshape(nu, nv, 3), lam, rel


def _prepare_chains(chains_xyz: Sequence[np.ndarray], *, count: int | None = 4) -> list[np.ndarray]:
    """Validate the chains (exactly ``count`` of them, any number >= 3 when None) and make
    consecutive chains share their corners exactly."""
    if count is not None and len(chains_xyz) != count:
        raise FitError(f"need exactly {count} boundary chains, got {len(chains_xyz)}")
    chains = []
    for i, c in enumerate(chains_xyz):
        a = np.array(c, dtype=float)
        if a.ndim != 2 or a.shape[1] != 3 or a.shape[0] < 2:
            raise FitError(f"boundary chain {i} needs shape (k >= 2, 3), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise FitError(f"boundary chain {i} has non-finite coordinates")
        chains.append(a)
    n = len(chains)
    for i in range(n):
        nxt = chains[(i + 1) % n]
        corner = 0.5 * (chains[i][-1] + nxt[0])
        chains[i][-1] = corner
        nxt[0] = corner
    corners = np.stack([c[0] for c in chains])
    scale = float(np.ptp(np.vstack(chains), axis=0).max())
    if not scale > 0:
        raise FitError("degenerate boundary: all boundary points coincide")
    gaps = np.linalg.norm(corners[:, None] - corners[None], axis=2)[np.triu_indices(n, 1)]
    if gaps.min() <= 1e-9 * scale:
        raise FitError("degenerate boundary: two corner points coincide")
    return chains


def _polyline_length(points: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def _plate_lengths(chains: Sequence[np.ndarray]) -> tuple[float, float]:
    """The plate's size along u (chains 0 and 2) and v (chains 1 and 3), mm."""
    return (0.5 * (_polyline_length(chains[0]) + _polyline_length(chains[2])),
            0.5 * (_polyline_length(chains[1]) + _polyline_length(chains[3])))


def _reprojected(poles: np.ndarray, ku: np.ndarray, kv: np.ndarray, pts: np.ndarray,
                 n_boundary: int, uv_in: np.ndarray, uv_b: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The points ``pts`` (boundary rows first) re-projected on a net from their parameters
    ``uv_b`` / ``uv_in``: ``(uv_in, uv_b, signed distances (n,) mm, RMS mm)``."""
    new_uv_in = _project(poles, ku, kv, pts[n_boundary:], uv_in)
    new_uv_b = _project(poles, ku, kv, pts[:n_boundary], uv_b)
    dist = _signed_distances(poles, ku, kv, pts, np.vstack([new_uv_b, new_uv_in]))
    return new_uv_in, new_uv_b, dist, float(np.sqrt(np.mean(dist ** 2)))


def _fit_fixed_size(chains: list[np.ndarray], interior: np.ndarray, pts: np.ndarray,
                    n_boundary: int, uv_boundary: np.ndarray, nu: int, nv: int,
                    config: ReconConfig) -> SurfaceFit:
    """One fit with ``nu x nv`` control points (steps 1-4 of the module docstring)."""
    (bottom, right, top, left), sigma2, curve_lams = _fit_curves(
        [chains[0], chains[1], chains[2][::-1], chains[3][::-1]], n_ctrl=[nu, nv, nu, nv],
        fairing=config.fairing_weight, criterion=config.fairing_criterion)
    ku, kv = bottom.knots, left.knots
    poles = coons_control_net(bottom.control_points, right.control_points,
                              top.control_points, left.control_points, knots_u=ku, knots_v=kv)
    g = surface_fairing_matrix(nu, nv, lengths=PARAMETER_SQUARE)
    uv_in = _project(poles, ku, kv, interior)            # base-surface parametrisation
    uv_b = _project(poles, ku, kv, pts[:n_boundary], uv_boundary)
    history: list[float] = []
    relative = config.fairing_weight
    weight: float | None = None
    damping = DAMPING_START
    rejected = 0
    best: SurfaceFit | None = None
    auto = relative is None
    for it in range(1, max(config.max_iterations, 1) + 1):
        choose = auto and it == 2 and best is not None
        if interior.shape[0] and best is not None and not choose:
            # Later rounds: tangent-distance least squares on the current foot points.
            normals = surface_normals(best.poles, ku, kv, uv_in)
            new_poles, _, _ = _solve_interior(best.poles, ku, kv, interior, uv_in, g, relative,
                                              normals, damping, weight)
        elif interior.shape[0]:
            # Round 1: the paper's eq. 15 on the base-surface parameters. With an automatic
            # weight, round 1 uses the floor weight and round 2 chooses the weight by GCV on
            # the re-projected parameters: on the base-surface parameters the tangential
            # parameter error would look like noise to GCV and make it over-smooth.
            start = poles if best is None else best.poles
            rel_in = (FAIRING_FLOOR_REL if best is None else None) if auto else relative
            new_poles, weight, relative = _solve_interior(
                start, ku, kv, interior, uv_in, g, rel_in, None, sigma2=sigma2,
                criterion=config.fairing_criterion)
        else:
            new_poles = poles
        new_uv_in, new_uv_b, dist, rms = _reprojected(new_poles, ku, kv, pts, n_boundary, uv_in, uv_b)
        if auto and best is None and interior.shape[0] and rms < config.tau_mm:
            # Round 1 already within tau_mm (noise-free points): the smoother fit at
            # SMOOTH_WITHIN_TAU_REL, where it stays within tau_mm too.
            smooth = _solve_interior(poles, ku, kv, interior, uv_in, g, SMOOTH_WITHIN_TAU_REL,
                                     None)
            moved = _reprojected(smooth[0], ku, kv, pts, n_boundary, uv_in, uv_b)
            if moved[3] < config.tau_mm:
                (new_poles, weight, relative), (new_uv_in, new_uv_b, dist, rms) = smooth, moved
        uv = np.vstack([new_uv_b, new_uv_in])
        history.append(rms)
        if best is not None and rms >= best.rmse and not choose:
            damping *= 10.0                                # reject the round, damp more
            rejected += 1
            if rejected >= 2:
                break
            continue
        rejected = 0
        gain = np.inf if best is None else (best.rmse - rms) / max(best.rmse, 1e-300)
        best = SurfaceFit(poles=new_poles, knots_u=ku, knots_v=kv, degree=DEGREE, uv=uv,
                          distances=dist, iterations=it, fairing_weight=float(relative or 0.0),
                          points=pts, n_boundary=n_boundary, curves=(bottom, right, top, left))
        uv_in, uv_b = new_uv_in, new_uv_b
        damping = max(damping / 10.0, 1e-9)
        if rms < config.tau_mm or gain < config.fit_min_gain or not interior.shape[0]:
            break
    assert best is not None
    # A fit already within tau_mm at every point is converged by the loop's own rule; the
    # joint round could only trade fairing energy for nothing the points can show.
    if config.joint_boundary and interior.shape[0] and best.rmse >= config.tau_mm:
        best = _joint_rounds(best, chains, interior, g, float(weight or 0.0), curve_lams,
                             config, history)
    return replace(best, rms_history=tuple(history))


#: Net-size refinement (:func:`_refine_size`): a face whose interior leave-one-out error is
#: above ``tau_mm`` and this many times the noise its own smoother measures is refitted with
#: square nets of REFINE_STEPS more control points per direction (than its larger count;
#: trying +2 as well gained one dev plate, lost another and cost a second fit)...
REFINE_NOISE_FACTOR = 1.5
REFINE_STEPS = (4,)
#: ...and a refit is taken when its leave-one-out error is this factor below the best so far.
REFINE_GAIN = 1.1


def _refine_size(fit: SurfaceFit, chains: list[np.ndarray], interior: np.ndarray,
                 pts: np.ndarray, n_boundary: int, uv_boundary: np.ndarray,
                 config: ReconConfig) -> SurfaceFit:
    """A larger net where the real fit's own leave-one-out error says the chosen one is too
    coarse.

    The size search (:func:`.sizing.choose_net_size`) scores nets by a surrogate on the pilot
    fit's parameters; on a strongly twisted plate (a bow plate with S-shaped butts) those
    parameters are poor, and the surrogate prefers the eq. 4 net although a finer one, fitted
    for real, is 2-4 times truer (dev hull-bow-twisted-005: 1.54 -> 0.39 mm true RMS). Here the
    fitted face's closed-form interior leave-one-out error (:func:`.loo.interior_loo`) decides.
    Only faces whose error is above ``tau_mm`` and ``REFINE_NOISE_FACTOR`` times the noise
    (known: at least 3 residual degrees of freedom; a sparse plate's leave-one-out error is
    too unstable to compare nets by) are refitted, so the rest cost one hat-matrix diagonal.
    Measured on the independent dev plates (four corners, true boundary, noise-free): the net
    grew on 3 of 60 hull, 1 of 72 hard and 2 of 96 analytic plates; 5 of those 6 came out
    truer by more than 10 % (hull-bow-twisted-006: 0.21 -> 0.05 mm), one less true
    (hard-rows-009 0.080 -> 0.099 mm); hull plates within 1.25 x make_surface + 0.1 mm went
    from 55 to 57 of 60.
    """
    if not interior.shape[0]:
        return fit
    loo = interior_loo(fit)
    best_error = loo.rms()
    if loo.noise is None or best_error <= max(config.tau_mm, REFINE_NOISE_FACTOR * loo.noise):
        return fit
    top = max(fit.n_ctrl)
    grown = takewhile(lambda m: m > top, (min(top + step, config.max_ctrl) for step in REFINE_STEPS))
    return _best_by_loo(fit, best_error, [(m, m) for m in grown], chains, interior, pts,
                        n_boundary, uv_boundary, config)


def _best_by_loo(fit: SurfaceFit, error: float, sizes: Sequence[tuple[int, int]],
                 chains: list[np.ndarray], interior: np.ndarray, pts: np.ndarray,
                 n_boundary: int, uv_boundary: np.ndarray, config: ReconConfig) -> SurfaceFit:
    """``fit`` (interior leave-one-out error ``error`` mm) or a refit at one of ``sizes``
    (``(nu, nv)``, tried in order), whichever predicts its interior points best; a refit is
    taken only where its error is ``REFINE_GAIN`` times below the best so far. A size already
    fitted (``fit``'s own, or one given twice where the steps reach ``max_ctrl``) is not
    refitted: the fit is deterministic, and the same error never gains."""
    best = fit
    for nu, nv in dict.fromkeys(s for s in sizes if s != tuple(fit.n_ctrl)):
        trial = _fit_fixed_size(chains, interior, pts, n_boundary, uv_boundary, nu, nv, config)
        trial_error = interior_loo(trial).rms()
        if trial_error * REFINE_GAIN < error:
            best, error = trial, trial_error
    return best


#: Underfit refinement (:func:`_refine_underfit`): a face further from its points (RMS) than
#: tau_mm and UNDERFIT_NOISE_FACTOR times the noise of its boundary points...
UNDERFIT_NOISE_FACTOR = 4.0
#: ...is refitted with UNDERFIT_STEPS more control points per direction, and a refit is taken
#: when its interior leave-one-out error is REFINE_GAIN below the best so far.
UNDERFIT_STEPS = (2, 4)


def _refine_underfit(fit: SurfaceFit, chains: list[np.ndarray], interior: np.ndarray,
                     pts: np.ndarray, n_boundary: int, uv_boundary: np.ndarray,
                     config: ReconConfig) -> SurfaceFit:
    """A larger net where the face misses its points by far more than the noise.

    On a sparse, strongly curved plate the size search may keep a net too small for the
    plate's shape (its surrogate's leave-one-out scores are unstable with 20-40 points); the
    fairing criterion then reads the misfit as noise and stiffens the face further, and
    :func:`_refine_size` cannot tell, since it compares the error with the noise the same face
    measures. Here the noise is told by curves of about half as many control points as each
    boundary chain has points (:func:`.curves._rim_noise_variance`, as the trimmed path
    measures its rim), which a net too small for the plate does not touch; the larger nets
    compete by their interior leave-one-out error.

    Measured on the six independent dev seeds (1,368 four-cornered plates, true boundary):
    noise-free, 12 nets changed, 7 faces truer by more than 10 % (hard-sparse-curved 5.8-7.7
    -> 1.1-1.3 mm RMS, hard-sparse-uneven 4.5 -> 0.6 mm), 4 less true (0.26 -> 0.46 up to
    0.74 -> 1.57 mm), faces more than 2 mm off 95 -> 91; with 1 mm noise added 4 nets changed
    (174 -> 173 faces more than 2 mm off). Taking the refit closest to its points instead
    changed 39 nets: 19 faces truer, 13 less true (hard-sparse-hull 0.28 -> 1.56 mm,
    2.1 -> 7.4 mm), the hard-sparse-hull median 1.10 -> 1.22 mm.
    """
    if not interior.shape[0] or fit.rmse <= config.tau_mm:
        return fit
    sigma2 = _rim_noise_variance(chains)
    if sigma2 is None or fit.rmse <= UNDERFIT_NOISE_FACTOR * float(np.sqrt(sigma2)):
        return fit
    nu, nv = fit.n_ctrl
    sizes = [(min(nu + step, config.max_ctrl), min(nv + step, config.max_ctrl))
             for step in UNDERFIT_STEPS]
    return _best_by_loo(fit, interior_loo(fit).rms(), sizes, chains, interior, pts, n_boundary,
                        uv_boundary, config)


def fit_coons_surface(chains_xyz: Sequence[np.ndarray], interior: np.ndarray, *,
                      config: ReconConfig = DEFAULT_CONFIG) -> SurfaceFit:
    """Fit a bicubic B-spline surface to classified plate points (paper section 2.4).

    Args:
        chains_xyz: four ``(k_i, 3)`` float mm boundary chains in loop order corner 0 ->
            1 -> 2 -> 3 -> 0, each including both end corners (as ``BoundaryChains.chains``);
            consecutive chains share a corner (if they differ slightly, the mean is used).
        interior: ``(n, 3)`` float mm interior points (may be empty).
        config: ``n_ctrl`` (control points per direction; default ``sizing``: ``"cv"``
            fits the eq. 4 net first, then the net size with the smallest leave-one-out
            error, :func:`.sizing.choose_net_size`, grown where the face's own
            leave-one-out error or its distance from its points says it is too coarse,
            :func:`_refine_size`, :func:`_refine_underfit`; ``"eq4"`` the paper's eq. 4),
            ``fairing_weight`` (default chosen by ``fairing_criterion``; 0 = the paper's
            plain least squares), ``tau_mm`` / ``max_iterations`` (re-parametrisation loop) and
            ``fit_tolerance_mm`` (if set: add control points, from the eq. 4 / ``n_ctrl``
            count up to 40, until the RMS is below it; the best fit is returned if never)
            and ``joint_boundary`` (default True: the final joint round of step 5 of the
            module docstring; False: the paper's fixed-boundary fit, corners interpolated).

    Returns:
        SurfaceFit: errors are signed orthogonal distances of all points (boundary and
        interior) to the surface.

    Raises:
        FitError: fewer than 4 chains, chains with fewer than 2 points, non-finite values,
            or a degenerate boundary (coinciding corners).
    """
    chains = _prepare_chains(chains_xyz)
    inner = np.asarray(interior, dtype=float).reshape(-1, 3)
    if not np.all(np.isfinite(inner)):
        raise FitError("interior points have non-finite coordinates")
    boundary = np.vstack([c[:-1] for c in chains])
    pts = np.vstack([boundary, inner])
    n_boundary = boundary.shape[0]
    # Start parameters of the boundary points: their chord parameters along the edges.
    t = [chord_length_params(c)[:-1] for c in chains]
    uv_boundary = np.vstack([
        np.stack([t[0], np.zeros_like(t[0])], axis=1),
        np.stack([np.ones_like(t[1]), t[1]], axis=1),
        np.stack([1 - t[2], np.ones_like(t[2])], axis=1),
        np.stack([np.zeros_like(t[3]), 1 - t[3]], axis=1),
    ])
    if config.sizing not in SIZINGS:
        raise FitError(f"sizing must be one of {SIZINGS}, got {config.sizing!r}")
    _check_criterion(config.fairing_criterion)
    m = config.n_ctrl or min(control_point_count(pts.shape[0], n_boundary), config.max_ctrl)
    if m < DEGREE + 1:
        raise FitError(f"n_ctrl must be at least 4, got {m}")
    fit = _fit_fixed_size(chains, inner, pts, n_boundary, uv_boundary, m, m, config)
    tol = config.fit_tolerance_mm
    if config.n_ctrl is None and config.sizing == "cv" and tol is None:
        # The eq. 4 fit is the pilot: its parameters are the data of the size search.
        size = choose_net_size(fit, [len(c) for c in chains], _plate_lengths(chains),
                               max_ctrl=config.max_ctrl)
        if (size.nu, size.nv) != fit.n_ctrl:
            fit = _fit_fixed_size(chains, inner, pts, n_boundary, uv_boundary, size.nu,
                                  size.nv, config)
        fit = _refine_size(fit, chains, inner, pts, n_boundary, uv_boundary, config)
        fit = _refine_underfit(fit, chains, inner, pts, n_boundary, uv_boundary, config)
    if tol is not None:
        best = fit
        # Larger nets keep the fairing weight chosen at the starting size (the noise is the
        # same); two sizes in a row that gain less than 2 % mean the RMS is at the noise
        # level and more control points would only fit noise.
        sized = config if config.fairing_weight is not None else \
            config.with_(fairing_weight=fit.fairing_weight)
        stalled = 0
        while best.rmse >= tol and m < MAX_CTRL and stalled < 2:
            m += 1
            fit = _fit_fixed_size(chains, inner, pts, n_boundary, uv_boundary, m, m, sized)
            stalled = stalled + 1 if fit.rmse > 0.98 * best.rmse else 0
            if fit.rmse < best.rmse:
                best = fit
        fit = best
    return fit
