"""Trimmed faces: one B-spline surface over a plate of any outline, trimmed by its outline and
its holes (issue 12).

:func:`fit_trimmed_surface` takes the outline as ``n >= 3`` chains of rim points from corner to
corner (convex or concave corners), each hole as one closed loop of rim points, and the interior
points:

1. the points are flattened into a plane (:func:`plate_recon.fitting.start_params.start_parameters`: a
   conformal map of their triangulation, so the parameters are close to arc length even on a
   plate that turns by 85 deg), rotated to their smallest bounding rectangle, which is widened
   by ``MARGIN_REL`` on every side and mapped onto the surface domain ``[0, 1]^2``: the surface
   reaches past the outline, so that the trim curves lie inside its domain;
2. one clamped uniform bicubic B-spline over that rectangle is fitted to ALL points (rim and
   interior) with the minimum-jerk fairing of the four-sided path
   (:func:`plate_recon.fitting.fairing.surface_fairing_matrix`, isotropic on the plate): round 1
   by point-distance least squares on the flattened parameters at the floor weight, round 2 on
   the re-projected foot points with the weight chosen as ``config.fairing_criterion`` says
   (by default ``"hybrid"``, as on the four-sided path: leave-one-out where it sees no noise,
   else GCV; ``"gcv"``: GCV, or the unbiased risk where it cannot decide), then tangent-distance rounds
   (each point's linearised orthogonal distance, Levenberg-Marquardt damped,
   :func:`plate_recon.fitting.joint._solve_joint`) on re-projected foot points until the RMS
   settles (``config.tau_mm``, ``config.fit_min_gain``, ``config.max_iterations``). Where no
   point is, beyond the outline and across holes and notches, the fairing alone sets the
   surface: the smoothest (minimum-jerk, i.e. quadratic) continuation, which does not fold;
3. the trim curves are fitted in the surface's parameter space to the foot points of the rim
   points (:func:`plate_recon.fitting.pcurves.fit_pcurves`): one open cubic per outline chain
   from corner to corner (so corners stay sharp, C0), one closed (periodic) cubic per hole, one
   GCV fairing weight for all; the 3-D edges are ``S(c(t))`` (built by OCCT from the pcurves,
   :func:`plate_recon.fitting.occ_trimmed.occ_trimmed_face`);
4. the loops are checked (:func:`check_loops`): the outline and every hole simple, no two loops
   crossing or closer than ``LOOP_GAP_MM``, every hole inside the outline and none inside
   another, the trim curves inside the domain and the surface not folded inside the face.
   Anything else raises :class:`FitError` with the reason: never a silently wrong face.

The outline is counter-clockwise in ``(u, v)``, holes clockwise: the face lies on the left of its
loops, and its normal is ``Su x Sv``, the side from which the outline runs counter-clockwise
(:mod:`plate_recon.fitting.orientation` turns it to the side a user wants). Lengths in mm.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse

from plate_recon.config import DEFAULT_CONFIG, ReconConfig
from plate_recon.errors import FitError
from plate_recon.geometry.bspline import (
    DEGREE,
    _contract,
    basis_matrices,
    clamped_uniform_knots,
    surface_derivatives,
    surface_normals,
)
from plate_recon.geometry.polygons import (
    crossing_pairs,
    points_in_polygon,
    points_in_region,
    polygon_gap,
    signed_area,
)

from .coons import _prepare_chains
from .curves import _rim_noise_variance
from .fairing import (
    FAIRING_FLOOR_REL,
    _check_relative,
    _criterion_relative,
    _PenalisedLstsq,
    penalised_solve,
    surface_fairing_matrix,
)
from .joint import _solve_joint
from .pcurves import PCurve, fit_pcurves
from .projection import _project, _signed_distances
from .start_params import start_parameters
from .surface import DAMPING_START, FittedSurface, _interior_design

#: Margin of the surface domain beyond the points' bounding rectangle, as a fraction of its
#: larger side: room for the trim curves between and beyond the rim points.
MARGIN_REL = 0.06
#: Smallest gap between two loops (outline and holes), mm: a hole closer to the outline, or to
#: another hole, than this touches it.
LOOP_GAP_MM = 1.0
#: Fewest rim points a hole needs.
MIN_HOLE_POINTS = 3
#: Samples of each trim curve's knot span in the outlines drawn (:func:`trimmed_outline`).
SAMPLES_PER_SPAN = 16
#: ... and in the loop checks (a cubic span's chord error at 4 samples is ~3e-3 of its size).
CHECK_SAMPLES_PER_SPAN = 4
#: Gauss-Legendre nodes per knot span in the area integral (integrands smooth on each span).
AREA_GAUSS = 5
#: Grid of the fold check (samples per direction of the domain).
FOLD_GRID = 25
#: Newton steps of a re-projection from the previous round's foot points (as the joint round;
#: they start within a fraction of a spacing of the new foot point).
REPROJECT_ITERATIONS = 10


@dataclass(frozen=True)
class TrimmedSurfaceFit(FittedSurface):
    """A bicubic B-spline surface trimmed by a plate's outline and holes, with its fit errors.

    Attributes:
        poles: ``(nu, nv, 3)`` float mm control net (as :class:`~.surface.SurfaceFit`, so
            :func:`plate_recon.fitting.surface_distances` works on it).
        knots_u: ``(nu + 4,)`` full clamped knot vector in [0, 1].
        knots_v: ``(nv + 4,)``.
        degree: 3 (both directions).
        outer: the outline's pcurves, one per chain, in loop order, counter-clockwise in uv;
            each runs from its chain's first corner to the next (C0 at the corners).
        holes: one closed pcurve per hole, clockwise in uv, in the order given.
        uv: ``(N, 2)`` foot-point parameters of ``points``.
        distances: ``(N,)`` signed orthogonal distances point -> surface, mm (positive on the
            side of ``Su x Sv``).
        points: ``(N, 3)`` the fitted points: the chains without their last point (loop order
            from corner 0), then every hole's rim points, then the interior points.
        n_outline: number of outline points at the start of ``points``.
        hole_sizes: rim points of each hole, in ``points`` after the outline.
        lengths: ``(L_u, L_v)`` size of the surface domain in mm (the flattened rectangle).
        iterations: least-squares solves of the accepted surface.
        fairing_weight: relative fairing weight of the surface.
        curve_fairing_weight: relative fairing weight of the trim curves.
        conformal: whether the start parameters came from the conformal flattening (False: the
            plane projection).
        reversed_u: whether the surface's ``u`` was reversed after the fit
            (:func:`plate_recon.fitting.orientation.orient_fit`); the outline is then still
            counter-clockwise in uv but runs the chains in reverse order.
        rms_history: RMS (mm) after each least-squares solve.
        rim_offsets: ``(n_outline + sum(hole_sizes),)`` mm, how far each rim point's foot
            point lies from its trim curve within the surface (at its curve parameter): the
            noise across the edge on a right outline; far more than the noise where the loop
            is not what the points say (e.g. a corner missed, so a smooth edge cuts a concave
            corner) — a reason to review the plate (:attr:`rim_max_error`).
    """

    poles: np.ndarray
    knots_u: np.ndarray
    knots_v: np.ndarray
    degree: int
    outer: tuple[PCurve, ...]
    holes: tuple[PCurve, ...]
    uv: np.ndarray
    distances: np.ndarray
    points: np.ndarray
    n_outline: int
    hole_sizes: tuple[int, ...]
    lengths: tuple[float, float]
    iterations: int
    fairing_weight: float
    curve_fairing_weight: float
    conformal: bool = True
    reversed_u: bool = False
    rms_history: tuple[float, ...] = ()
    rim_offsets: np.ndarray = field(default_factory=lambda: np.zeros(0))
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def rim_rmse(self) -> float:
        """RMS of :attr:`rim_offsets`, mm."""
        return float(np.sqrt(np.mean(self.rim_offsets ** 2))) if self.rim_offsets.size else 0.0

    @property
    def rim_max_error(self) -> float:
        """Largest of :attr:`rim_offsets`, mm."""
        return float(np.max(self.rim_offsets)) if self.rim_offsets.size else 0.0

    @property
    def n_corners(self) -> int:
        return len(self.outer)

    @property
    def n_rim(self) -> int:
        """Rim points (outline and holes) at the start of ``points``; the interior follows."""
        return self.n_outline + sum(self.hole_sizes)

    @property
    def area(self) -> float:
        """Area of the trimmed face, mm^2 (:func:`trimmed_area`; computed once)."""
        if "area" not in self._cache:
            self._cache["area"] = trimmed_area(self)
        return self._cache["area"]

    def loops_uv(self, per_span: int = SAMPLES_PER_SPAN) -> list[np.ndarray]:
        """The trim loops as closed uv polylines (no repeated first point): the outline
        (counter-clockwise) first, then each hole (clockwise). Computed once per ``per_span``
        (the checks and the report ask several times); the arrays are read-only."""
        key = ("loops_uv", per_span)
        if key not in self._cache:
            outline = np.vstack([c.sample(per_span)[:-1] for c in self.outer])
            loops = [outline] + [h.sample(per_span) for h in self.holes]
            for loop in loops:
                loop.setflags(write=False)
            self._cache[key] = loops
        return list(self._cache[key])

    def contains_uv(self, uv: np.ndarray) -> np.ndarray:
        """``(n,) bool``: which parameters ``(n, 2)`` lie inside the outline and outside every
        hole (the trimmed face's region in its parameter square)."""
        outline, *holes = self.loops_uv()
        return points_in_region(uv, outline, holes)

    def occ_face(self):
        """The trimmed face as an OCCT ``TopoDS_Face`` (:func:`~.occ_trimmed.occ_trimmed_face`);
        the writers of :mod:`cad_export` accept the fit itself for it."""
        from .occ_trimmed import occ_trimmed_face

        return occ_trimmed_face(self)


def face_uv_sample(fit: FittedSurface, grid: int) -> np.ndarray:
    """Parameters ``(m, 2)`` spread over a face: a ``grid x grid`` sample of the parameter
    square; for a trimmed face its part inside the trim loops (sampled twice as finely; the
    whole square if fewer than 9 samples fall inside)."""
    if isinstance(fit, TrimmedSurfaceFit):
        g = np.linspace(0.0, 1.0, 2 * grid)
        uv = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
        inside = uv[fit.contains_uv(uv)]
        if len(inside) >= 9:
            return inside
    g = np.linspace(0.0, 1.0, grid)
    return np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)


def face_edge_curves(fit: FittedSurface, samples: int) -> list[np.ndarray]:
    """The outer edges of a face, each sampled ``(samples, 3)`` mm from corner to corner: a
    four-sided fit's boundary iso-curves (v=0, u=1, v=1, u=0, in the order of its chains), a
    trimmed fit's outline curves (in loop order)."""
    t = np.linspace(0.0, 1.0, samples)
    if isinstance(fit, TrimmedSurfaceFit):
        return [fit.evaluate(c.evaluate(t)) for c in fit.outer]
    z, o = np.zeros_like(t), np.ones_like(t)
    return [fit.evaluate(np.column_stack(c)) for c in ((t, z), (o, t), (1 - t, o), (z, 1 - t))]


def trimmed_outline(fit: TrimmedSurfaceFit, *, per_span: int = SAMPLES_PER_SPAN) -> list[np.ndarray]:
    """The face's loops as closed 3-D polylines ``(m, 3)`` mm (first point not repeated): the
    outline first, then each hole; for plots and viewers."""
    return [fit.evaluate(loop) for loop in fit.loops_uv(per_span)]


def trimmed_area(fit: TrimmedSurfaceFit) -> float:
    """Area of the trimmed face, mm^2: ``integral |Su x Sv| du dv`` over the region inside
    the outline and outside the holes.

    By Green's theorem ``integral_D J du dv = sum_loops integral F(c(t)) c_v'(t) dt`` with
    ``F(u, v) = integral_0^u J(s, v) ds``; both integrals by Gauss-Legendre quadrature on
    every knot span (of the trim curve, and of the surface along u), where the integrands
    are smooth.
    """
    x, w = np.polynomial.legendre.leggauss(AREA_GAUSS)
    ku = np.unique(fit.knots_u)
    total = 0.0
    for curve in (*fit.outer, *fit.holes):
        b = curve.breakpoints()
        lo, hi = b[:-1, None], b[1:, None]
        t = (0.5 * (hi - lo) * x + 0.5 * (hi + lo)).ravel()
        wt = (0.5 * (hi - lo) * w).ravel()
        pts, der = curve.evaluate(t, derivatives=1)
        u, v = np.clip(pts[:, 0], 0.0, 1.0), np.clip(pts[:, 1], 0.0, 1.0)
        # F(u, v): Gauss on every surface span [k_i, k_i+1] cut at u; the spans beyond u
        # (empty after the cut, about half of them) are left out.
        a = np.minimum(ku[:-1][None, :], u[:, None])
        c = np.minimum(ku[1:][None, :], u[:, None])
        keep = c > a
        sample = np.nonzero(keep)[0]
        a, c = a[keep], c[keep]
        s = 0.5 * (c - a)[:, None] * x + 0.5 * (c + a)[:, None]               # (m, g)
        ws = 0.5 * (c - a)[:, None] * w
        bu = basis_matrices(s.ravel(), fit.knots_u, derivatives=1)
        bv = basis_matrices(np.repeat(v[sample], len(x)), fit.knots_v, derivatives=1)
        su = _contract(bu[1], fit.poles, bv[0])
        sv = _contract(bu[0], fit.poles, bv[1])
        jac = np.linalg.norm(np.cross(su, sv), axis=1).reshape(s.shape)
        f = np.bincount(sample, weights=np.sum(jac * ws, axis=1), minlength=len(u))
        total += float(np.sum(f * der[:, 1] * wt))
    return total


# ---------------------------------------------------------------------------- checks


def check_loops(outer: np.ndarray, holes: Sequence[np.ndarray], *, what: str = "loops",
                gap_mm: float = LOOP_GAP_MM, outer_3d: np.ndarray | None = None,
                holes_3d: Sequence[np.ndarray] | None = None) -> None:
    """Reject loops that cannot bound one face: raise :class:`FitError` naming the problem.

    Args:
        outer: ``(k, 2)`` the outline as a closed polygon, mm (any orientation).
        holes: ``(h_j, 2)`` each hole as a closed polygon, mm.
        what: what the polygons are, for the message (e.g. "rim points", "trim curves").
        gap_mm: loops closer than this touch.
        outer_3d, holes_3d: the same loops as 3-D polylines, mm; if given, the gaps are
            measured on them (the plane polygons are a flattening, a little off in length).

    Raises:
        FitError: the outline or a hole crosses itself; a hole crosses or touches the outline
            or another hole; a hole lies outside the outline or inside another hole; a loop
            encloses no area.
    """
    if abs(signed_area(outer)) <= 0.0:
        raise FitError(f"the outline ({what}) encloses no area")
    if len(crossing_pairs(outer)):
        raise FitError(f"the outline crosses itself ({what})")
    for j, h in enumerate(holes):
        if abs(signed_area(h)) <= 0.0:
            raise FitError(f"hole {j} ({what}) encloses no area")
        if len(crossing_pairs(h)):
            raise FitError(f"hole {j} crosses itself ({what})")
        if len(crossing_pairs(h, outer)):
            raise FitError(f"hole {j} crosses the outline ({what})")
        inside = points_in_polygon(h, outer)
        if not inside.all():
            raise FitError(f"hole {j} lies {'partly ' if inside.any() else ''}outside the "
                           f"outline ({what})")
        gap = polygon_gap(h, outer) if holes_3d is None else polygon_gap(holes_3d[j], outer_3d)
        if gap < gap_mm:
            raise FitError(f"hole {j} touches the outline ({what}: {gap:.3g} mm apart)")
        for i in range(j):
            g = holes[i]
            if len(crossing_pairs(h, g)):
                raise FitError(f"holes {i} and {j} cross ({what})")
            if points_in_polygon(h[:1], g).any() or points_in_polygon(g[:1], h).any():
                raise FitError(f"hole {j} and hole {i} lie one inside the other ({what})")
            gap = polygon_gap(h, g) if holes_3d is None else polygon_gap(holes_3d[j],
                                                                         holes_3d[i])
            if gap < gap_mm:
                raise FitError(f"holes {i} and {j} touch ({what}: {gap:.3g} mm apart)")


def _check_fold(poles: np.ndarray, ku: np.ndarray, kv: np.ndarray, outline_uv: np.ndarray,
                holes_uv: Sequence[np.ndarray]) -> None:
    """Raise FitError where the surface folds (its normal turns over, or vanishes) inside the
    trimmed region."""
    g = (np.arange(FOLD_GRID) + 0.5) / FOLD_GRID
    uv = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
    inside = points_in_region(uv, outline_uv, holes_uv)
    uv = np.vstack([uv[inside], outline_uv])
    d = surface_derivatives(poles, ku, kv, uv)
    n = np.cross(d["Su"], d["Sv"])
    length = np.linalg.norm(n, axis=1)
    mean = n.sum(axis=0)
    mean /= max(float(np.linalg.norm(mean)), 1e-300)
    cos = (n @ mean) / np.maximum(length, 1e-300)
    if np.any(length <= 1e-9 * float(np.median(length))) or np.any(cos <= 0.0):
        raise FitError("the fitted surface folds inside the plate's outline (its normal turns "
                       "over): the points do not describe one smooth plate")


# ---------------------------------------------------------------------------- fit


def _prepare_holes(holes_xyz: Sequence[np.ndarray]) -> list[np.ndarray]:
    holes = []
    for j, h in enumerate(holes_xyz):
        a = np.asarray(h, dtype=float)
        if a.ndim != 2 or a.shape[1] != 3 or a.shape[0] < MIN_HOLE_POINTS:
            raise FitError(f"hole {j} needs shape (h >= {MIN_HOLE_POINTS}, 3), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise FitError(f"hole {j} has non-finite coordinates")
        if np.linalg.norm(a[0] - a[-1]) == 0.0:
            a = a[:-1]                          # a repeated first point closes nothing
        holes.append(a)
    return holes


def net_size(n_points: int, n_interior: int, area_mm2: float, lengths: tuple[float, float],
             config: ReconConfig) -> tuple[int, int]:
    """Control points ``(nu, nv)`` of the surface over a domain of ``lengths`` (mm).

    ``config.n_ctrl`` if set (both directions). Otherwise the knot spacing ``h`` that gives the
    plate (``area_mm2``) about one knot cell per interior point, as the paper's eq. 4 does on a
    four-sided plate (``sqrt(n_interior)`` cells a side), so the four-sided and the trimmed
    path resolve a plate alike; at least 4, at most ``config.max_ctrl`` a direction.
    """
    if config.n_ctrl is not None:
        if config.n_ctrl < DEGREE + 1:
            raise FitError(f"n_ctrl must be at least 4, got {config.n_ctrl}")
        return int(config.n_ctrl), int(config.n_ctrl)
    cells = max(n_interior, max(n_points // 4, 4))
    h = np.sqrt(area_mm2 / cells)
    return tuple(int(np.clip(np.ceil(length / h) + DEGREE, DEGREE + 1, config.max_ctrl))
                 for length in lengths)  # type: ignore[return-value]


def _point_fit(pts: np.ndarray, uv: np.ndarray, ku: np.ndarray, kv: np.ndarray, g: np.ndarray,
               relative: float | None, sigma2: float | None = None, criterion: str = "gcv"
               ) -> tuple[np.ndarray, float, float]:
    """Point-distance least squares of the whole net at parameters ``uv``, faired; where
    ``relative`` is None the weight by ``criterion`` (:data:`~.fairing.FAIRING_CRITERIA`):
    ``"hybrid"`` (:func:`~.fairing._hybrid_relative`), ``"loo"``, or ``"gcv"``: GCV, or
    where GCV cannot decide (a net with about as many control points as points) the
    unbiased risk at the rim's noise variance ``sigma2``. Returns ``(poles, absolute weight,
    relative weight)``."""
    nu, nv = ku.size - DEGREE - 1, kv.size - DEGREE - 1
    a = _interior_design(uv, ku, kv, nu, nv)[0]
    if relative is not None and relative > 0:
        solved = penalised_solve(a, pts, g, float(relative))
        if solved is not None:
            return solved[0].reshape(nu, nv, 3), solved[1], float(relative)
    problem = _PenalisedLstsq(a, pts, g, np.zeros((nu * nv, 3)))
    rel = (float(relative) if relative is not None
           else _criterion_relative(problem, criterion, sigma2))
    rel = max(rel, 1e-12)          # the extension beyond the points needs some fairing
    x = problem.solve(rel)
    if not np.all(np.isfinite(x)):
        raise FitError("the least-squares system of the trimmed surface is singular")
    return x.reshape(nu, nv, 3), rel * problem.scale, rel


def _fit_surface(pts: np.ndarray, uv0: np.ndarray, nu: int, nv: int,
                 lengths: tuple[float, float], config: ReconConfig, sigma2: float | None):
    """Steps 2 of the module docstring: ``(poles, ku, kv, uv, distances, iterations, relative
    weight, rms history)``."""
    ku, kv = clamped_uniform_knots(nu), clamped_uniform_knots(nv)
    g_dense = surface_fairing_matrix(nu, nv, lengths=lengths, dense=True)
    auto = config.fairing_weight is None
    history: list[float] = []
    # Round 1: start parameters, floor weight (GCV would read the parameter error as noise).
    poles, lam, rel = _point_fit(pts, uv0, ku, kv, g_dense,
                                 FAIRING_FLOOR_REL if auto else config.fairing_weight)
    uv = _project(poles, ku, kv, pts, uv0)
    dist = _signed_distances(poles, ku, kv, pts, uv)
    history.append(float(np.sqrt(np.mean(dist ** 2))))
    # Round 2: foot points, the weight chosen by config.fairing_criterion.
    poles, lam, rel = _point_fit(pts, uv, ku, kv, g_dense, None if auto else config.fairing_weight,
                                 sigma2, config.fairing_criterion)
    uv = _project(poles, ku, kv, pts, uv, iterations=REPROJECT_ITERATIONS)
    dist = _signed_distances(poles, ku, kv, pts, uv)
    rms = float(np.sqrt(np.mean(dist ** 2)))
    history.append(rms)
    best = (poles, uv, dist, 2, rms)
    fair = lam * scipy.sparse.csr_matrix(g_dense)      # the joint rounds solve it banded
    empty3, empty2 = np.zeros((0, 3)), np.zeros((0, 2))
    damping, rejected = DAMPING_START, 0
    for it in range(3, max(config.max_iterations, 2) + 1):
        if best[4] < config.tau_mm:
            break
        poles, uv = best[0], best[1]
        normals = surface_normals(poles, ku, kv, uv)
        new = _solve_joint(poles, ku, kv, pts, uv, normals, empty3, empty2, fair, damping)
        new_uv = _project(new, ku, kv, pts, uv, iterations=REPROJECT_ITERATIONS)
        new_dist = _signed_distances(new, ku, kv, pts, new_uv)
        rms = float(np.sqrt(np.mean(new_dist ** 2)))
        history.append(rms)
        if rms >= best[4]:
            damping *= 10.0
            rejected += 1
            if rejected >= 2:
                break
            continue
        gain = (best[4] - rms) / max(best[4], 1e-300)
        best = (new, new_uv, new_dist, it, rms)
        rejected = 0
        damping = max(damping / 10.0, 1e-9)
        if gain < config.fit_min_gain:
            break
    return best[0], ku, kv, best[1], best[2], best[3], rel, history


def fit_trimmed_surface(chains_xyz: Sequence[np.ndarray], holes_xyz: Sequence[np.ndarray],
                        interior: np.ndarray, *, config: ReconConfig = DEFAULT_CONFIG
                        ) -> TrimmedSurfaceFit:
    """Fit one B-spline surface over a plate of any outline, trimmed by its outline and holes.

    Args:
        chains_xyz: the outline as ``n >= 3`` ``(k_i, 3)`` float mm chains of rim points from
            corner to corner, in loop order (either sense), each including both its corners;
            consecutive chains share a corner (if they differ slightly, the mean is used).
            Corners may be convex or concave.
        holes_xyz: each hole's rim as one ordered closed loop ``(h_j, 3)`` float mm
            (``h_j >= 3``, no repeated first point), either sense; may be empty.
        interior: ``(m, 3)`` float mm interior points (may be empty).
        config: ``n_ctrl`` (control points per direction; default: about one knot cell per
            interior point, :func:`net_size`), ``max_ctrl``, ``fairing_weight`` (relative, of
            surface and trim curves; None = GCV), ``tau_mm`` / ``fit_min_gain`` /
            ``max_iterations`` (foot-point rounds), ``fit_tolerance_mm`` (if set: finer nets,
            up to ``max_ctrl``, until the RMS is below it).

    Returns:
        :class:`TrimmedSurfaceFit`; ``points`` / ``distances`` / ``uv`` in the order: the
        chains without their last point, the hole rims, the interior points.

    Raises:
        FitError: fewer than 3 chains, too few points, non-finite values, coinciding corners,
            loops that cross or touch, a hole outside the outline (:func:`check_loops`), trim
            curves outside the surface's domain, or a surface that folds inside the face.
    """
    _check_relative(config.fairing_weight)
    plate = _prepare_plate(chains_xyz, holes_xyz, interior)
    nu, nv = net_size(len(plate.points), plate.n_interior, plate.area_flat, plate.lengths, config)
    fit = _fit_once(plate, nu, nv, config)
    tol = config.fit_tolerance_mm
    if tol is not None and config.n_ctrl is None:
        # Finer nets keep the weight chosen at the first size (the noise is the same).
        sized = config if config.fairing_weight is not None else \
            config.with_(fairing_weight=fit.fairing_weight)
        stalled, best = 0, fit
        while best.rmse >= tol and max(nu, nv) < config.max_ctrl and stalled < 2:
            nu, nv = min(nu + 1, config.max_ctrl), min(nv + 1, config.max_ctrl)
            fit = _fit_once(plate, nu, nv, sized)
            stalled = stalled + 1 if fit.rmse > 0.98 * best.rmse else 0
            if fit.rmse < best.rmse:
                best = fit
        fit = best
    return fit


@dataclass(frozen=True)
class _Plate:
    """A plate's points prepared for the fit (step 1 of the module docstring)."""

    chains: list[np.ndarray]
    points: np.ndarray          # (N, 3): chains without their last point, hole rims, interior
    n_outline: int
    hole_index: list[np.ndarray]
    n_interior: int
    uv0: np.ndarray             # (N, 2) start parameters in [0, 1]^2
    lengths: tuple[float, float]
    area_flat: float            # mm^2, of the flattened outline less the holes
    conformal: bool
    sigma2: float | None        # rim noise variance per coordinate, mm^2 (None: unknown)


def _prepare_plate(chains_xyz, holes_xyz, interior) -> _Plate:
    if len(chains_xyz) < 3:
        raise FitError(f"an outline needs at least 3 chains (corners), got {len(chains_xyz)}")
    chains = _prepare_chains(chains_xyz, count=None)
    holes = _prepare_holes(holes_xyz)
    inner = np.asarray(interior, dtype=float).reshape(-1, 3)
    if not np.all(np.isfinite(inner)):
        raise FitError("interior points have non-finite coordinates")
    outline = np.vstack([c[:-1] for c in chains])
    n_out = outline.shape[0]
    hole_sizes = [len(h) for h in holes]
    pts = np.vstack([outline, *holes, inner])
    starts = np.cumsum([n_out, *hole_sizes])
    outer_idx = np.arange(n_out)
    hole_idx = [np.arange(s - k, s) for s, k in zip(starts[1:], hole_sizes, strict=True)]
    flat, conformal = start_parameters(pts, outer_idx, hole_idx)
    check_loops(flat[outer_idx], [flat[h] for h in hole_idx], what="rim points",
                outer_3d=pts[outer_idx], holes_3d=[pts[h] for h in hole_idx])
    lo, hi = flat.min(axis=0), flat.max(axis=0)
    margin = MARGIN_REL * float(np.max(hi - lo))
    lo, hi = lo - margin, hi + margin
    area = abs(signed_area(flat[outer_idx])) - sum(abs(signed_area(flat[h])) for h in hole_idx)
    # The rim's noise as the four-sided path measures it where GCV cannot decide
    # (curves._fit_curves): 3-D curves of about half as many control points as points.
    sigma2 = _rim_noise_variance(chains)
    return _Plate(chains=chains, points=pts, n_outline=n_out, hole_index=hole_idx,
                  n_interior=len(inner), uv0=(flat - lo) / (hi - lo),
                  lengths=(float(hi[0] - lo[0]), float(hi[1] - lo[1])),
                  area_flat=max(float(area), 1e-12), conformal=conformal, sigma2=sigma2)


def _fit_once(plate: _Plate, nu: int, nv: int, config: ReconConfig) -> TrimmedSurfaceFit:
    """Surface, trim curves and checks at one net size (steps 2-4 of the module docstring)."""
    pts, lengths, n_out = plate.points, plate.lengths, plate.n_outline
    poles, ku, kv, uv, dist, iterations, rel, history = _fit_surface(
        pts, plate.uv0, nu, nv, lengths, config, plate.sigma2)
    if np.any(uv <= 0.0) or np.any(uv >= 1.0):
        raise FitError("a rim point's foot point lies on the edge of the surface's domain: the "
                       "surface does not reach past the outline there")
    bounds = np.cumsum([0] + [len(c) - 1 for c in plate.chains])
    chain_uv = [np.vstack([uv[bounds[i]:bounds[i + 1]], uv[bounds[(i + 1)] % n_out][None]])
                for i in range(len(plate.chains))]
    holes_uv = [uv[h] for h in plate.hole_index]
    outer, hole_curves, curve_rel = fit_pcurves(chain_uv, holes_uv, lengths,
                                                fairing=config.fairing_weight)
    scale = np.asarray(lengths)
    rim = [np.linalg.norm((c.evaluate(c.params[:-1]) - cuv[:-1]) * scale, axis=1)
           for c, cuv in zip(outer, chain_uv, strict=True)]
    rim += [np.linalg.norm((h.evaluate(h.params) - huv) * scale, axis=1)
            for h, huv in zip(hole_curves, holes_uv, strict=True)]
    fit = TrimmedSurfaceFit(poles=poles, knots_u=ku, knots_v=kv, degree=DEGREE, outer=outer,
                            holes=hole_curves, uv=uv, distances=dist, points=pts,
                            n_outline=n_out, hole_sizes=tuple(len(h) for h in plate.hole_index),
                            lengths=lengths, iterations=iterations, fairing_weight=float(rel),
                            curve_fairing_weight=float(curve_rel), conformal=plate.conformal,
                            rms_history=tuple(history), rim_offsets=np.concatenate(rim))
    loops = fit.loops_uv(CHECK_SAMPLES_PER_SPAN)
    if np.any(np.vstack(loops) <= 0.0) or np.any(np.vstack(loops) >= 1.0):
        raise FitError("a trim curve leaves the surface's domain")
    loops_3d = [fit.evaluate(loop) for loop in loops]
    check_loops(loops[0] * scale, [h * scale for h in loops[1:]], what="trim curves",
                outer_3d=loops_3d[0], holes_3d=loops_3d[1:])
    # Orientation: the outline counter-clockwise in uv (the flattening made the rim points so),
    # the holes clockwise.
    if signed_area(loops[0]) <= 0:
        raise FitError("the trim curves run clockwise around the plate: the outline folds")
    oriented = tuple(h.reversed() if signed_area(loop) > 0 else h
                     for h, loop in zip(hole_curves, loops[1:], strict=True))
    _check_fold(poles, ku, kv, loops[0], loops[1:])
    return replace(fit, holes=oriented)
