"""Registration of measured points on a design face: a coarse start, then a lexicographic ICP.

Modes (docs/compare.md, "Registration"):

* ``boundary``: PRIMARY terms are the measured boundary points' distances to the design outline
  (both directions across the edge: along the face normal and within the face) and the
  measured corners' distances to the design corners; SECONDARY terms are the interior points'
  distances to the face along its normal. A plate is cut to its outline before it is formed,
  so its edges are the reference, and the forming error (along the normal, largest inside the
  plate) must not move the plate: the interior points may only fix what the outline leaves
  free.
* ``best-fit``: PRIMARY terms are every point's distance to the face along its normal (point to
  plane, as metrology tools do); SECONDARY terms are the outline terms, for the motions the
  surface leaves free (a flat face cannot see a slide or a turn within its plane, a cylinder
  a slide along its axis).
* ``none``: the identity.

"Lexicographic": every Gauss-Newton round solves the primary terms alone in the directions of
motion they determine (eigenvectors of their normal matrix whose eigenvalue is at least
``free_ratio`` x the largest, rotations scaled by the plate's RMS radius, so the six directions
compare in mm), and the secondary terms only in the remaining directions. So the secondary
terms cannot bias what the primary ones determine, however large the forming error.

Starts: the identity (the points may already be in place), the measured corners onto the
design corners when both outlines have as many (every cyclic shift, both directions, Kabsch),
and the principal axes of the points onto those of the face (4 proper rotations). The few
best by a quick KD-tree score are refined; the lowest final residual wins; among residuals
alike (a nearly symmetric plate) the lowest residual of the other terms (the outline in
``best-fit``, the surface in ``boundary``), and among those still alike (symmetric in both)
the smallest motion.

Lengths in mm, transforms act on the points: ``x_design = R @ x_measured + t``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import RegistrationError
from ..geometry.frames import principal_frame
from .config import CompareConfig
from .design import DesignFace, Projection

__all__ = ["Registration", "kabsch", "register", "rotation_vector_matrix"]

#: Starts refined by ICP: the best by the quick score and, up to N_STARTS, the distinct ones
#: whose score is within SCORE_FACTOR of it (a symmetric plate has several).
N_STARTS = 3
SCORE_FACTOR = 3.0
#: Points of each kind (all, boundary) the quick score of a start looks at.
SCORE_POINTS = 100
#: Final residuals within this factor (plus ``TIE_MM``) of the best count as alike.
TIE_FACTOR = 1.1
TIE_MM = 0.05
#: A round that moves the points more than this restarts the foot-point searches from the
#: face's samples instead of the last feet.
WARM_START_MM = 20.0


@dataclass(frozen=True)
class Registration:
    """A rigid placement of the measured points on the design face.

    Attributes:
        rotation: ``(3, 3)``; translation: ``(3,)`` mm; ``x_design = R x + t``.
        residual_mm: RMS of the primary terms at the end: the boundary points' distance to the
            outline (``boundary``), or every point's distance to the face (``best-fit``,
            ``none``).
        boundary_rms_mm: RMS distance of the boundary points to the design outline (None
            without boundary points).
        surface_rms_mm: RMS distance of all points to the face along its normal.
        iterations: ICP rounds of the accepted start.
        start: which start it came from ("identity", "corners 2+", "principal axes 1", ...).
        converged: the last round moved no point by more than ``step_tol_mm``.
        free_directions: directions of motion left to the secondary terms in the last round.
        projection: the registered points' foot points on the face (their deviations are its
            ``height``).
    """

    rotation: np.ndarray
    translation: np.ndarray
    residual_mm: float
    boundary_rms_mm: float | None
    surface_rms_mm: float
    iterations: int
    start: str
    converged: bool
    free_directions: int
    projection: Projection | None = None

    @property
    def matrix(self) -> np.ndarray:
        """``(4, 4)`` homogeneous transform applied to the points."""
        m = np.eye(4)
        m[:3, :3] = self.rotation
        m[:3, 3] = self.translation
        return m

    def apply(self, points: np.ndarray) -> np.ndarray:
        """``(n, 3)`` points -> design coordinates."""
        return np.asarray(points, dtype=float) @ self.rotation.T + self.translation

    @property
    def angle_deg(self) -> float:
        """Rotation angle of the transform (degrees)."""
        return float(np.degrees(np.arccos(np.clip((np.trace(self.rotation) - 1) / 2, -1, 1))))


def rotation_vector_matrix(w: np.ndarray) -> np.ndarray:
    """Rotation ``(3, 3)`` by the angle ``|w|`` (rad) about ``w`` (Rodrigues)."""
    theta = float(np.linalg.norm(w))
    if theta < 1e-300:
        return np.eye(3)
    k = np.asarray(w, dtype=float) / theta
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(theta) * kx + (1 - np.cos(theta)) * kx @ kx


def kabsch(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The proper rigid motion ``(R, t)`` that best maps points ``a`` ``(k, 3)`` onto ``b``."""
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    u, _, vt = np.linalg.svd((a - ca).T @ (b - cb))
    d = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    r = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return r, cb - r @ ca


def _right_handed(axes: np.ndarray) -> np.ndarray:
    return np.vstack([axes[0], axes[1], np.cross(axes[0], axes[1])])


def _starts(points: np.ndarray, corners: np.ndarray | None,
            face: DesignFace) -> list[tuple[str, np.ndarray, np.ndarray]]:
    starts = [("identity", np.eye(3), np.zeros(3))]
    design_corners = face.outline.corners
    if (corners is not None and design_corners is not None and len(corners) >= 3
            and len(corners) == len(design_corners)):
        measured = points[corners]
        c = len(corners)
        for direction, sign in ((1, "+"), (-1, "-")):
            for shift in range(c):
                order = [(shift + direction * k) % c for k in range(c)]
                r, t = kabsch(measured, design_corners[order])
                starts.append((f"corners {shift}{sign}", r, t))
    cm, fm, _ = principal_frame(points)
    fm = _right_handed(fm)
    cd, fd = face.principal_axes
    for k, signs in enumerate(((1, 1, 1), (1, -1, -1), (-1, 1, -1), (-1, -1, 1))):
        r = fd.T @ np.diag(signs) @ fm
        starts.append((f"principal axes {k}", r, cd - r @ cm))
    return starts


class _Problem:
    """The measured points, their roles, and the design face of one registration."""

    def __init__(self, points: np.ndarray, face: DesignFace, *, align: str,
                 boundary: np.ndarray | None, corners: np.ndarray | None,
                 config: CompareConfig) -> None:
        self.points = points
        self.face = face
        self.align = align
        self.boundary = np.zeros(len(points), bool) if boundary is None else boundary
        self.corners = corners
        self.interior = ~self.boundary
        self.config = config
        self._uv = np.full((len(points), 2), np.nan)   # warm starts of the foot-point searches

    # ---------------------------------------------------------------- terms

    def surface_terms(self, q: np.ndarray, which: np.ndarray, c: np.ndarray, lever: float):
        """Point-to-plane rows ``(k, 6)``, residuals ``(k,)`` of the points ``which``."""
        uv0 = self._uv[which]
        missing = np.isnan(uv0[:, 0])
        if missing.any():
            uv0[missing] = self.face.nearest_sample(q[which][missing])[1]
        proj = self.face.project(q[which], uv0=uv0)
        self._uv[which] = proj.uv
        n = proj.normal
        rows = np.hstack([np.cross(q[which] - c, n) / lever, n])
        return rows, proj.height

    def outline_terms(self, q: np.ndarray, c: np.ndarray, lever: float):
        """Rows ``(k, 6)``, residuals ``(k,)`` and groups ``(k,)`` (the point of each row) of
        the boundary points to the outline (2 rows across the edge, a third along it that is
        zero unless the foot is a vertex) and of the corners onto the design corners (3 each)."""
        rows, res, group = [], [], []
        outline = self.face.outline
        ids = np.flatnonzero(self.boundary)
        if ids.size:
            foot, tan, nrm = outline.foot(q[ids])
            a1 = nrm - np.einsum("ij,ij->i", nrm, tan)[:, None] * tan
            a1 /= np.maximum(np.linalg.norm(a1, axis=1, keepdims=True), 1e-300)
            a2 = np.cross(tan, a1)
            r = q[ids] - foot
            for a in (a1, a2):
                rows.append(np.hstack([np.cross(q[ids] - c, a) / lever, a]))
                res.append(np.einsum("ij,ij->i", r, a))
                group.append(np.arange(ids.size))
            # Along the curve a point is free, except where its foot is a vertex (a corner):
            # there the part of the offset along the tangent counts too, so the residual does
            # not jump when the foot changes from one side of the vertex to the other.
            along = np.einsum("ij,ij->i", r, tan)
            at_vertex = np.abs(along) > 1e-9 * (1.0 + np.linalg.norm(r, axis=1))
            rows.append(np.hstack([np.cross(q[ids] - c, tan) / lever, tan]) * at_vertex[:, None])
            res.append(np.where(at_vertex, along, 0.0))
            group.append(np.arange(ids.size))
        pairs = self._corner_pairs(q)
        if pairs is not None:
            measured, design = pairs
            base = ids.size
            for axis in np.eye(3):
                a = np.broadcast_to(axis, measured.shape)
                rows.append(np.hstack([np.cross(measured - c, a) / lever, a]))
                res.append((measured - design) @ axis)
                group.append(base + np.arange(len(measured)))
        if not rows:
            return np.zeros((0, 6)), np.zeros(0), np.zeros(0, int)
        return np.vstack(rows), np.concatenate(res), np.concatenate(group)

    def _corner_pairs(self, q: np.ndarray):
        """Measured corners ``(k, 3)`` and design corners ``(k, 3)`` that are each other's
        nearest (a corner the other side lacks stays unpaired); None when none pair."""
        design = self.face.outline.corners
        if self.corners is None or design is None or len(self.corners) == 0:
            return None
        measured = q[self.corners]
        d = np.linalg.norm(measured[:, None] - design[None], axis=2)
        to_design, to_measured = d.argmin(axis=1), d.argmin(axis=0)
        mutual = to_measured[to_design] == np.arange(len(measured))
        if not mutual.any():
            return None
        return measured[mutual], design[to_design[mutual]]

    # ---------------------------------------------------------------- rounds

    def robust_weights(self, res: np.ndarray, group: np.ndarray) -> np.ndarray:
        """Huber weights per row from the residual norm of each row's point."""
        norm = np.sqrt(np.bincount(group, weights=res**2))
        scale = 1.4826 * float(np.median(norm)) if norm.size else 0.0
        k = max(self.config.huber_k * scale, self.config.huber_floor_mm)
        w = np.where(norm <= k, 1.0, k / np.maximum(norm, 1e-300))
        return w[group]

    def step(self, q: np.ndarray) -> tuple[np.ndarray, int]:
        """One lexicographic Gauss-Newton step about the centroid of ``q``: ``(6,)`` rotation
        vector (rad) and translation (mm), and the number of free directions."""
        c = q.mean(axis=0)
        lever = float(np.sqrt(np.mean(np.sum((q - c) ** 2, axis=1)))) or 1.0
        if self.align == "boundary":
            j1, r1, group = self.outline_terms(q, c, lever)
            w1 = self.robust_weights(r1, group)
        else:
            j1, r1 = self.surface_terms(q, np.ones(len(q), bool), c, lever)
            w1 = np.ones(len(r1))
        h1 = j1.T @ (w1[:, None] * j1)
        g1 = j1.T @ (w1 * r1)
        evals, vecs = np.linalg.eigh(h1)
        top = float(evals.max()) if evals.size else 0.0
        det = evals > self.config.free_ratio * top if top > 0 else np.zeros(6, bool)
        delta = -vecs[:, det] @ ((vecs[:, det].T @ g1) / evals[det])
        free = int((~det).sum())
        if free:
            if self.align == "boundary":
                if self.interior.any():
                    j2, r2 = self.surface_terms(q, self.interior, c, lever)
                else:
                    j2, r2 = np.zeros((0, 6)), np.zeros(0)
            else:
                j2, r2, _ = self.outline_terms(q, c, lever)
            vf = vecs[:, ~det]
            h2 = vf.T @ (j2.T @ j2) @ vf
            b = vf.T @ (j2.T @ r2 + (j2.T @ j2) @ delta)
            damp = 1e-9 * (np.trace(h2) + 1e-12) + 1e-12
            delta = delta - vf @ np.linalg.solve(h2 + damp * np.eye(free), b)
        return np.concatenate([delta[:3] / lever, delta[3:]]), free

    def refine(self, r: np.ndarray, t: np.ndarray, start: str) -> Registration:
        cfg = self.config
        self._uv[:] = np.nan
        converged, free, rounds = False, 0, 0
        for it in range(1, cfg.max_iterations + 1):
            rounds = it
            q = self.points @ r.T + t
            c = q.mean(axis=0)
            delta, free = self.step(q)
            if not np.all(np.isfinite(delta)):
                break
            dr = rotation_vector_matrix(delta[:3])
            r = dr @ r
            t = dr @ (t - c) + c + delta[3:]
            reach = float(np.max(np.linalg.norm(q - c, axis=1)))
            moved = float(np.linalg.norm(delta[3:]) + np.linalg.norm(delta[:3]) * reach)
            if moved < cfg.step_tol_mm:
                converged = True
                break
            if moved > WARM_START_MM:
                self._uv[:] = np.nan  # far moves: start the foot-point searches afresh
        outline_rms, surface_rms = self.residuals(r, t)
        primary, secondary = ((outline_rms, surface_rms) if self.align == "boundary"
                              else (surface_rms, outline_rms))
        return _Trial(r, t, primary, secondary, rounds, start, converged, free)

    def residuals(self, r: np.ndarray, t: np.ndarray) -> tuple[float, float]:
        """RMS distance of the boundary points to the outline (0 without any) and of all points
        to the face."""
        q = self.points @ r.T + t
        outline_rms = 0.0
        if self.boundary.any():
            foot, _, _ = self.face.outline.foot(q[self.boundary])
            outline_rms = float(np.sqrt(np.mean(np.sum((q[self.boundary] - foot) ** 2, axis=1))))
        uv0 = None if np.isnan(self._uv).any() else self._uv
        surface_rms = float(np.sqrt(np.mean(self.face.project(q, uv0=uv0).height ** 2)))
        return outline_rms, surface_rms

    def summary(self, trial: _Trial) -> Registration:
        q = self.points @ trial.rotation.T + trial.translation
        proj = self.face.project(q)
        surface_rms = float(np.sqrt(np.mean(proj.height**2)))
        boundary_rms = None
        if self.boundary.any():
            foot, _, _ = self.face.outline.foot(q[self.boundary])
            boundary_rms = float(np.sqrt(np.mean(np.sum((q[self.boundary] - foot) ** 2, axis=1))))
        residual = boundary_rms if self.align == "boundary" else surface_rms
        return Registration(rotation=trial.rotation, translation=trial.translation,
                            residual_mm=float(residual), boundary_rms_mm=boundary_rms,
                            surface_rms_mm=surface_rms, iterations=trial.iterations,
                            start=trial.start, converged=trial.converged,
                            free_directions=trial.free, projection=proj)

    def quick_score(self, r: np.ndarray, t: np.ndarray) -> float:
        """KD-tree distances only, of at most SCORE_POINTS points of each kind: RMS to the face
        samples, plus the boundary points' to the outline (it only ranks the starts)."""
        def some(ids: np.ndarray) -> np.ndarray:
            return ids[:: max(1, -(-ids.size // SCORE_POINTS))]

        every = some(np.arange(len(self.points)))
        d_surface, _ = self.face.nearest_sample(self.points[every] @ r.T + t)
        score = float(np.sqrt(np.mean(d_surface**2)))
        edge = some(np.flatnonzero(self.boundary))
        if edge.size:
            d_out, _ = self.face.outline.tree.query(self.points[edge] @ r.T + t)
            score += float(np.sqrt(np.mean(d_out**2)))
        return score


@dataclass(frozen=True)
class _Trial:
    """One refined start: the placement, its primary residual (mm) and how it ended."""

    rotation: np.ndarray
    translation: np.ndarray
    residual_mm: float
    secondary_mm: float
    iterations: int
    start: str
    converged: bool
    free: int

    def motion(self, points: np.ndarray) -> float:
        """How far the placement moves the points (mm, RMS)."""
        moved = points @ self.rotation.T + self.translation - points
        return float(np.sqrt(np.mean(np.sum(moved**2, axis=1))))


def _alike(trials: list[_Trial], key) -> list[_Trial]:
    best = min(key(trial) for trial in trials)
    return [trial for trial in trials if key(trial) <= TIE_FACTOR * best + TIE_MM]


def register(points: np.ndarray, face: DesignFace, *, align: str,
             boundary: np.ndarray | None = None, corners: np.ndarray | None = None,
             config: CompareConfig, where: str = "") -> Registration:
    """Place measured points on a design face.

    Args:
        points: ``(n, 3)`` measured points, mm.
        face: the design face.
        align: ``"boundary"``, ``"best-fit"`` or ``"none"``.
        boundary: ``(n,) bool`` the measured boundary points (corners included); needed by
            ``boundary``, used by ``best-fit`` for the motions the surface leaves free.
        corners: ``(c,)`` indices of the measured corners in loop order, or None.
        config: tolerances.
        where: the point file, for messages.

    Raises:
        RegistrationError: no start converged, or the best residual is above
            ``config.max_residual_mm``.
    """
    points = np.asarray(points, dtype=float)
    problem = _Problem(points, face, align=align, boundary=boundary, corners=corners,
                       config=config)
    if align == "none":
        return problem.summary(_Trial(np.eye(3), np.zeros(3), 0.0, 0.0, 0, "identity", True, 0))
    if align == "boundary" and (boundary is None or boundary.sum() < 3):
        raise RegistrationError(f"{where}boundary registration needs the plate's boundary "
                                "points; fewer than 3 were found")
    # The quick score is taken with the points at their centroid's scale: starts far apart
    # in score are far apart in placement.
    starts = _starts(points, corners, face)
    scores = [problem.quick_score(r, t) for _, r, t in starts]
    chosen: list[tuple[str, np.ndarray, np.ndarray]] = []
    size = float(np.sqrt(np.mean(np.sum((points - points.mean(0)) ** 2, axis=1))))
    order = np.argsort(scores, kind="stable")
    for i in order:
        name, r, t = starts[i]
        if chosen and scores[i] > SCORE_FACTOR * scores[order[0]]:
            break  # clearly worse than the best start
        q = points @ r.T + t
        if any(np.sqrt(np.mean(np.sum((q - (points @ r2.T + t2)) ** 2, axis=1))) < 0.05 * size
               for _, r2, t2 in chosen):
            continue  # the same placement as a start already chosen
        chosen.append((name, r, t))
        if len(chosen) == N_STARTS:
            break
    trials = [problem.refine(r, t, name) for name, r, t in chosen]
    done = [trial for trial in trials if trial.converged]
    if not done:
        best = min(trials, key=lambda trial: trial.residual_mm)
        raise RegistrationError(
            f"{where}the {align} registration did not converge in {config.max_iterations} "
            f"rounds from any start (best residual {best.residual_mm:.3g} mm, start "
            f"{best.start}): the points may not be this plate, or too few to place it")
    # The lowest primary residual; among alike ones (a plate that is nearly symmetric) the
    # lowest secondary residual (the outline, or the surface, tells them apart); among those
    # still alike (symmetric in both), the smallest motion.
    alike = _alike(done, lambda trial: trial.residual_mm)
    alike = _alike(alike, lambda trial: trial.secondary_mm)
    best = min(alike, key=lambda trial: trial.motion(points))
    if not best.residual_mm <= config.max_residual_mm:
        raise RegistrationError(
            f"{where}the {align} registration left a residual of {best.residual_mm:.3g} mm "
            f"(more than {config.max_residual_mm:g} mm): the points do not fit {face.where}")
    return problem.summary(best)
