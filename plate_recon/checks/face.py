"""Checks of a fitted face against its points: each a small function of the
:class:`FaceEvidence` returning a :class:`~plate_recon.checks.base.Check`; a failure makes
the plate ``review`` (the face is written, the check and its figure say why to look)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plate_recon.config import ReconConfig
from plate_recon.fitting import TrimmedSurfaceFit, surface_distances
from plate_recon.geometry.bspline import surface_points
from plate_recon.geometry.triangulation import HOLE_LIKE_RING_SPACING, hole_like_spacing
from plate_recon.labels import unlabelled_notch_cells, unlabelled_rings

from .base import Check, check
from .limits import (
    BARE_EDGE_RADIUS_MM,
    BEND_FRACTION,
    CORNER_MAX_DEG,
    CORNER_MIN_DEG,
    CURVATURE_CHANGE_FRACTION,
    EDGE_BOW_FRACTION,
    EDGE_CHANGE_FRACTION,
    EDGE_END_FRACTION,
    EDGE_NOISE_FACTOR,
    FACE_MAX_TURN_DEG,
    FACE_MIN_JACOBIAN,
    INSIDE_MIN_SPACING,
    INSIDE_NOISE_FACTOR,
    NOTCH_BARE_MAX_WIDTH,
    NOTCH_BARE_MIN_DEPTH,
    ONE_ROW_BAND,
    ONE_ROW_BEND_FRACTION,
    POINTS_MAX_NOISE_FACTOR,
    RIM_MAX_STEP_SPACINGS,
)
from .measures import (
    EdgeCourses,
    LeaveOneOut,
    bare_edge,
    bare_notch,
    bend_between_points,
    edge_courses,
    edge_deviation,
    edge_turn_radius,
    face_turning,
    inside_margins,
    interior_loo,
    loop_geometry,
    one_row_across,
    row_spacing,
    shallow_notch,
    widest_gap_centre,
    worst_edge,
)


@dataclass(frozen=True)
class FaceEvidence:
    """What the face checks look at (distinct points, local coordinates, mm).

    Attributes:
        points: ``(u, 3)`` the distinct points, in the face's (local) coordinates.
        labels: ``(u,)`` int8 label codes of the distinct points.
        loop: ``(k,)`` int the rim loop (indices into ``points``).
        corners: ``(c,)`` int the corners, in loop order (any number).
        chains: ``c`` int arrays, corner to corner, both ends included.
        fit: the fitted face (``poles``, ``knots_u``, ``knots_v``, ``uv``, ``distances``,
            ``n_boundary``, ``points``, ``evaluate``).
        distances: ``(u,)`` signed distance of every distinct point to the face.
        input_index: ``(u,)`` int the input index of each distinct point (for messages).
        spacing: median nearest-neighbour distance of the points.
        hole_like_rings: rings round an empty region that look like a small hole's rim and
            that the triangulation did not take for one
            (:class:`plate_recon.geometry.triangulation.EmptyRing`, indices into
            ``points``).
        notch_like: ``[a, c1, c2, b]`` cells next to the outline that are a notch's but for
            their width (:attr:`plate_recon.geometry.triangulation.PlateMesh.notch_like`,
            indices into ``points``).
        origin: ``(3,)`` mm, the local origin: ship coordinates are ``points + origin`` (for
            where a check asks for a point; None: the points are at ship coordinates).
    """

    points: np.ndarray
    labels: np.ndarray
    loop: np.ndarray
    corners: np.ndarray
    chains: tuple[np.ndarray, ...]
    fit: object
    distances: np.ndarray
    input_index: np.ndarray
    spacing: float
    hole_like_rings: tuple = ()
    notch_like: tuple = ()
    origin: np.ndarray | None = None

    @property
    def interior(self) -> np.ndarray:
        """``(m,)`` int indices of the interior points (label 0: on no outline or hole rim)."""
        return np.flatnonzero(self.labels == 0)

    def chains_xyz(self) -> list[np.ndarray]:
        return [self.points[c] for c in self.chains]

    def spot(self, near: np.ndarray) -> tuple[float, float, float]:
        """The face's point nearest ``near`` ``(3,)`` (local mm), at ship coordinates: where
        a check asks for one point more."""
        uv = surface_distances(self.fit, np.asarray(near, dtype=float).reshape(1, 3))[1]
        at = surface_points(self.fit.poles, self.fit.knots_u, self.fit.knots_v, uv).reshape(3)
        if self.origin is not None:
            at = at + self.origin
        return float(at[0]), float(at[1]), float(at[2])


def _spot_text(where: tuple[float, float, float]) -> str:
    return f"({where[0]:.1f}, {where[1]:.1f}, {where[2]:.1f}) mm"


def noise_of(loo: LeaveOneOut, ev: FaceEvidence, config: ReconConfig) -> float:
    """The noise sigma (mm) the checks allow for: what the face's own smoother sees in its
    residuals, or where it cannot tell (fewer residual degrees of freedom than 3), the
    points' RMS distance to the face (an upper bound), but no more than ``check_rms_mm``.

    Taken whole, that bound would excuse any face: ``points_rms``'s limit
    ``hypot(check_rms_mm, noise)`` would exceed its figure whatever it was, and
    ``between_points`` would take it all out as noise (held-out 51961524
    hard-sparse-uneven-003, read at stop 38: 20 noise-free points 5.45 mm RMS from their face,
    the face 11.7 mm off the true plate, every check passed). Noise the points cannot show is
    credited up to the job's tolerance: a face further from its points than that is no face
    the checks can vouch for."""
    if loo.noise is not None:
        return float(loo.noise)
    rms = float(np.sqrt(np.mean(ev.distances ** 2))) if ev.distances.size else 0.0
    return min(rms, config.check_rms_mm)


def _interior_margins(ev: FaceEvidence) -> tuple[np.ndarray, np.ndarray]:
    """Interior point indices and their margins inside the face (mm)."""
    inner = ev.interior
    fit = ev.fit
    uv = None
    nb = fit.n_rim                             # the rim points come first, the interior after
    if len(fit.uv) - nb == len(inner) and \
            np.array_equal(fit.points[nb:], ev.points[inner]):
        uv = fit.uv[nb:]                       # the fit's own foot points
    return inner, inside_margins(fit, ev.points[inner], uv)


def interior_inside(ev: FaceEvidence, noise: float) -> tuple[Check, np.ndarray]:
    """Every interior point projects inside the face, clear of its edge by at least
    ``max(INSIDE_MIN_SPACING x spacing, INSIDE_NOISE_FACTOR x noise)``: one on the edge or
    beyond it is a boundary point labelled interior (the face then misses part of the
    plate).

    Returns:
        ``(check, offenders)``: the offending interior points (indices into ``ev.points``),
        the candidates for relabelling.
    """
    need = max(INSIDE_MIN_SPACING * ev.spacing, INSIDE_NOISE_FACTOR * noise)
    inner, margin = _interior_margins(ev)
    if not inner.size:
        return check("interior_inside", np.inf, need, ok=True,
                     message="no interior points"), inner
    worst = int(np.argmin(margin))
    bad = inner[margin < need]
    where = "beyond" if margin[worst] < 0 else "inside"
    message = (f"interior point {int(ev.input_index[inner[worst]]) + 1} lies "
               f"{abs(margin[worst]):.1f} mm {where} the face's edge")
    if bad.size:
        message += (f" (at least {need:.1f} mm inside needed; {bad.size} point"
                    f"{'s' if bad.size > 1 else ''} so): a boundary point labelled interior?")
    return check("interior_inside", float(margin[worst]), need, ok=not bad.size,
                 message=message), bad


def points_rms(ev: FaceEvidence, noise: float, config: ReconConfig) -> Check:
    """The face within tolerance of its points: RMS distance at most
    ``sqrt(check_rms_mm^2 + noise^2)`` (the noise is no fault of the face)."""
    rms = float(np.sqrt(np.mean(ev.distances ** 2)))
    limit = float(np.hypot(config.check_rms_mm, noise))
    ok = rms <= limit
    message = f"the points are {rms:.2f} mm RMS from the face"
    if not ok:
        message += f" (noise allowed {noise:.2f} mm): the face does not follow its points"
    return check("points_rms", rms, limit, ok=ok, message=message)


def points_max(ev: FaceEvidence, noise: float, config: ReconConfig) -> Check:
    """No point further from the face than ``check_max_mm + POINTS_MAX_NOISE_FACTOR x noise``."""
    dist = np.abs(ev.distances)
    worst = int(np.argmax(dist))
    limit = config.check_max_mm + POINTS_MAX_NOISE_FACTOR * noise
    ok = dist[worst] <= limit
    message = f"point {int(ev.input_index[worst]) + 1} is {dist[worst]:.2f} mm from the face"
    if not ok:
        message += ": the face misses it (an outlier, or a face that does not fit)"
    return check("points_max", float(dist[worst]), limit, ok=ok, message=message)


def between_points(loo: LeaveOneOut, noise: float, config: ReconConfig) -> Check:
    """The face's leave-one-out error at its interior points, noise taken out, within
    ``check_rms_mm``: how far the face would miss a point had it not been measured, i.e. an
    honest estimate of its error between points."""
    if not loo.errors.size:
        return check("between_points", 0.0, config.check_rms_mm, ok=True,
                     message="no interior points to leave out")
    value = float(np.sqrt(max(loo.rms() ** 2 - noise ** 2, 0.0)))
    ok = value <= config.check_rms_mm
    message = (f"leaving each interior point out, the face misses it by {loo.rms():.2f} mm RMS "
               f"({value:.2f} mm beyond the noise)")
    if not ok:
        message += ": the points do not pin the face between them"
    return check("between_points", value, config.check_rms_mm, ok=ok, message=message)


def sampling(ev: FaceEvidence, config: ReconConfig) -> Check:
    """The points dense enough for the plate's curvature: the face's error between points is
    estimated from how it bends between neighbouring points
    (:func:`~plate_recon.checks.measures.bend_between_points`) as ``CURVATURE_CHANGE_FRACTION``
    of how far the change of its bend takes it over a gap, or ``BEND_FRACTION`` of the bend
    itself (``ONE_ROW_BEND_FRACTION`` where the interior points lie on one row across the
    face, :func:`~plate_recon.checks.measures.one_row_across`), whichever is larger, within
    ``check_rms_mm``."""
    bend = bend_between_points(ev.fit, ev.points, ev.loop)
    one_row = one_row_across(ev.fit, ONE_ROW_BAND)
    value = max(CURVATURE_CHANGE_FRACTION * bend.change_over_gap, BEND_FRACTION * bend.sagitta,
                ONE_ROW_BEND_FRACTION * bend.sagitta if one_row else 0.0)
    ok = value <= config.check_rms_mm
    radius = f"{1e-3 / bend.kappa:.2g} m" if bend.kappa > 0 else "flat"
    message = (f"the face bends {bend.sagitta:.1f} mm between neighbouring points, and the "
               f"change of its bend {bend.change_over_gap:.0f} mm (gaps up to "
               f"{bend.gap / 1000:.2g} m, bend radius {radius})")
    if one_row:
        message += (", its interior points on one row across it (with its edges three rows: "
                    "they show the bend across, not how it changes)")
    message += f": estimated {value:.2f} mm between points"
    where = None
    if not ok:
        message += "; too few points for this curvature"
        centre = widest_gap_centre(ev.points, ev.loop)
        if centre is not None:
            where = ev.spot(centre)
            message += f" (the widest gap between them is round {_spot_text(where)})"
    return check("sampling", value, config.check_rms_mm, ok=ok, message=message, where=where)


def edges_between_points(ev: FaceEvidence, noise: float, config: ReconConfig, *,
                         deviation: np.ndarray | None = None) -> Check:
    """Each edge of the face within ``check_max_mm + EDGE_NOISE_FACTOR x noise`` of the
    smoothest curve through its boundary points
    (:func:`~plate_recon.checks.measures.edge_deviation`; that curve interpolates, and so
    follows, the points' noise): an edge that bulges or cuts in between its points, or that
    cannot follow a corner it missed. ``deviation``: the figures already measured
    (:func:`~plate_recon.checks.measures.edge_deviation`, one per chain)."""
    dev = edge_deviation(ev.fit, ev.chains_xyz()) if deviation is None else deviation
    worst = int(np.argmax(dev)) if dev.size else 0
    value = float(dev[worst]) if dev.size else 0.0
    limit = config.check_max_mm + EDGE_NOISE_FACTOR * noise
    ok = value <= limit
    message = (f"edge {worst + 1} of the face strays {value:.1f} mm from the smoothest curve "
               "through its points")
    if not ok:
        message += " (a wiggle between points, or a corner the outline missed)"
    return check("edges_between_points", value, limit, ok=ok, message=message)


def _unsure_weights() -> np.ndarray:
    """``(3,)``: the weights of :func:`edge_unsure`'s three figures (read when used, so that
    the limits module's fractions are the ones in force)."""
    return np.array([EDGE_BOW_FRACTION, EDGE_CHANGE_FRACTION, EDGE_END_FRACTION])


def edge_unsure(courses: EdgeCourses) -> np.ndarray:
    """``(k,)`` mm: how far each edge's smoothest curve may be from the true edge between its
    points, the largest of ``EDGE_BOW_FRACTION`` x its bow, ``EDGE_CHANGE_FRACTION`` x the
    change of its bend over a segment, and ``EDGE_END_FRACTION`` x how far its two smoothest
    runs into its corners part (:func:`~plate_recon.checks.measures.edge_courses`)."""
    return (np.stack([courses.bow, courses.change, courses.ends], axis=1) * _unsure_weights()
            ).max(axis=1, initial=0.0)


def _unsure_middle(courses: EdgeCourses, chain: int) -> np.ndarray:
    """``(3,)`` local mm: the middle of the segment of ``chain`` whose course is least sure
    (its figures weighed as :func:`edge_unsure` weighs the chain's)."""
    per_segment = (courses.segments[chain] * _unsure_weights()).max(axis=1)
    return courses.middles[chain][int(np.argmax(per_segment))]


def edge_sampling(ev: FaceEvidence, config: ReconConfig, *,
                  courses: EdgeCourses | None = None) -> Check:
    """The boundary points dense enough to pin each edge: between two neighbouring points an
    edge may run straight or curved, and its bend may change
    (:func:`~plate_recon.checks.measures.edge_courses`: how far the smoothest curve through
    the points bows from the chord, how far the change of its bend carries it over a
    segment, and how far it and the natural spline part, the two smoothest runs into the
    corners); the edge's error there is estimated by :func:`edge_unsure`, within
    ``check_max_mm``. A blunt corner missed on a sparse edge, a curved edge measured with too
    few points, an S-shaped butt, or an edge that runs off between its last point and a
    corner. ``courses``: the figures already measured."""
    courses = edge_courses(ev.chains_xyz()) if courses is None else courses
    value, chain = worst_edge(edge_unsure(courses))
    ok = value <= config.check_max_mm
    bow, change, ends = (float(figure[chain]) if chain >= 0 else 0.0
                         for figure in (courses.bow, courses.change, courses.ends))
    message = (f"edge {chain + 1} bows {bow:.1f} mm between two neighbouring points, the "
               f"change of its bend {change:.1f} mm over one, and its two smoothest runs into "
               f"its corners part by {ends:.1f} mm: estimated {value:.1f} mm along the edge")
    where = None
    if not ok:
        message += " (too few points on it: a corner missed, or a curve unpinned?)"
        if courses.middles:
            where = ev.spot(_unsure_middle(courses, chain))
            message += f"; a point on it near {_spot_text(where)} would pin it"
    return check("edge_sampling", value, config.check_max_mm, ok=ok, message=message,
                 where=where)


def edge_error(ev: FaceEvidence, noise: float, config: ReconConfig, *,
               deviation: np.ndarray | None = None, courses: EdgeCourses | None = None) -> Check:
    """Each edge's estimated error between its points within ``check_max_mm +
    EDGE_NOISE_FACTOR x noise``: how far the face's edge strays from the smoothest curve
    through its boundary points (:func:`edges_between_points`) and how far that curve may be
    from the true edge there (:func:`edge_unsure`, as :func:`edge_sampling`), added in
    quadrature edge by edge. The face is off the true edge by about the one plus the other:
    an edge with both parts just below their own limits (a face that passes through its
    points and bows between them, where the points leave the course of an S-shaped butt
    open) is further off than either says. ``deviation``, ``courses``: as the two checks'."""
    chains = ev.chains_xyz()
    dev = edge_deviation(ev.fit, chains) if deviation is None else deviation
    courses = edge_courses(chains) if courses is None else courses
    unsure = edge_unsure(courses)
    both = np.hypot(dev, unsure) if dev.size else np.zeros(1)
    worst = int(np.argmax(both))
    value = float(both[worst])
    limit = config.check_max_mm + EDGE_NOISE_FACTOR * noise
    ok = value <= limit
    message = (f"edge {worst + 1} of the face may be {value:.1f} mm off the true edge ("
               f"{dev[worst] if dev.size else 0.0:.1f} mm from the smoothest curve through its "
               f"points, which may be {unsure[worst] if unsure.size else 0.0:.1f} mm off between "
               "them)")
    where = None
    if not ok:
        message += ": too few points on it for the course it takes"
        if courses.middles and unsure.size:
            where = ev.spot(_unsure_middle(courses, worst))
            message += f" (measure one near {_spot_text(where)})"
    return check("edge_error", value, limit, ok=ok, message=message, where=where)


def bare_edges(ev: FaceEvidence, config: ReconConfig) -> Check:
    """Every edge pinned between its corners: an edge measured only at its two corners, of
    length L (:func:`~plate_recon.checks.measures.bare_edge`), may bow up to
    ``L^2 / (8 R)`` from the edge the face gives it, within ``check_max_mm``. ``R`` is
    ``BARE_EDGE_RADIUS_MM``, or the tighter radius at which the plate's measured edges turn
    within its surface (:func:`~plate_recon.checks.measures.edge_turn_radius`): a plate whose
    edges were cut along curves, or bent by the forming, may have its bare edge turn as
    much. A longer bare edge needs a point between its corners."""
    chains = ev.chains_xyz()
    length, chain = bare_edge(chains)
    turn = edge_turn_radius(ev.fit, chains) if chain >= 0 else np.inf
    radius = min(BARE_EDGE_RADIUS_MM, turn)
    value = length * length / (8.0 * radius)
    ok = value <= config.check_max_mm
    where = None
    if chain < 0:
        message = "every edge has a point between its corners"
    else:
        why = ("as the plate's measured edges turn in its surface" if turn < BARE_EDGE_RADIUS_MM
               else "the tightest the check assumes")
        message = (f"edge {chain + 1} is measured only at its corners, {length / 1000:.2g} m "
                   f"apart: cut along a curve of {radius / 1000:.2g} m radius ({why}) it may "
                   f"bow {value:.1f} mm from the edge of the face")
        if not ok:
            where = ev.spot(0.5 * (chains[chain][0] + chains[chain][-1]))
            message += f" (measure a point on it, near {_spot_text(where)})"
    return check("bare_edges", value, config.check_max_mm, ok=ok, message=message, where=where)


def bare_notches(ev: FaceEvidence, angles_deg: np.ndarray) -> Check:
    """No notch measured only at its four corners that is at most ``NOTCH_BARE_MAX_WIDTH``
    spacings wide, opened or left closed: such a notch and a plate whose edge runs straight
    past it, two points of its next row taken for the notch's inner corners, fit the same
    points. Opened: one of the outline's (:func:`~plate_recon.checks.measures.bare_notch`;
    ``angles_deg``: the corners' interior angles,
    :func:`~plate_recon.checks.measures.loop_geometry`); closed: a notch-like cell the
    classification left in the plate (``ev.notch_like``, its inner corners labelled interior
    and its mouth an edge of the rim loop). The figure is the narrowest one's width in
    spacings (0: none)."""
    width, where = bare_notch(ev.points, ev.chains, angles_deg)
    value = width / ev.spacing if where >= 0 and ev.spacing > 0 else 0.0
    cell = _notch_like_cell(ev)
    if cell is not None:
        closed = float(np.linalg.norm(ev.points[cell[3]] - ev.points[cell[0]])) / ev.spacing
        if where < 0 or closed < value:
            a, b = (int(ev.input_index[i]) for i in cell[1:3])
            message = (f"points {a} and {b} could be the inner corners of a notch "
                       f"{closed:.2f} spacings wide, measured only at its corners, that the "
                       "face runs straight past (the same points fit the plate with it or "
                       "without it); if the plate has a notch there, measure a point on each "
                       "of its sides")
            return check("bare_notches", closed, NOTCH_BARE_MAX_WIDTH, ok=False,
                         message=message, unit="")
    ok = where < 0 or value > NOTCH_BARE_MAX_WIDTH
    message = _notch_message(ev, where, f"{value:.2f} spacings wide",
                             None if ok else "two interior points taken for its corners?")
    return check("bare_notches", value, NOTCH_BARE_MAX_WIDTH, ok=ok, message=message, unit="")


def _notch_message(ev: FaceEvidence, where: int, size: str, doubt: str | None) -> str:
    """A notch check's message: the notch whose first inner corner is corner ``where`` of
    ``ev.corners`` (-1: none), how big it is (``size``), and why it is in doubt (None: not)."""
    if where < 0:
        return "no notch measured only at its corners"
    a, b = (int(ev.input_index[ev.corners[i % len(ev.corners)]]) for i in (where, where + 1))
    message = (f"the notch with inner corners at points {a} and {b} is measured only at its "
               f"corners and is {size}")
    if doubt is not None:
        message += (f": the same points fit a plate without it ({doubt}); measure a point on "
                    "each of its sides")
    return message


def shallow_notches(ev: FaceEvidence, angles_deg: np.ndarray) -> Check:
    """No notch measured only at its four corners shallower than ``NOTCH_BARE_MIN_DEPTH`` of
    its width (:func:`~plate_recon.checks.measures.shallow_notch`; ``angles_deg`` as
    :func:`bare_notches`'): its inner corners sit where the first points of two measuring lines
    across the edge would, and the same points fit a plate whose edge runs straight past it.
    The figure is the shallowest one's depth over its width (0: none)."""
    value, where = shallow_notch(ev.points, ev.chains, angles_deg)
    ok = where < 0 or value >= NOTCH_BARE_MIN_DEPTH
    message = _notch_message(ev, where, f"{value:.2f} of its width deep", None if ok else
                             "the first points of two measuring lines taken for its corners?")
    return check("shallow_notches", value, NOTCH_BARE_MIN_DEPTH, ok=ok, message=message,
                 unit="")


def _notch_like_cell(ev: FaceEvidence) -> np.ndarray | None:
    """The narrowest notch-like cell still in the plate as labelled (``[a, c1, c2, b]``: its
    inner corners interior, its mouth ``a -> b`` one step of the rim loop), or None."""
    if ev.spacing <= 0:
        return None
    cells = [np.asarray(c) for c in unlabelled_notch_cells(ev.notch_like, ev.labels, ev.loop)]
    if not cells:
        return None
    return min(cells, key=lambda c: float(np.linalg.norm(ev.points[c[3]] - ev.points[c[0]])))


def hole_like_rings(ev: FaceEvidence) -> Check:
    """No ring of interior points round an empty region that looks like a small hole's rim
    (:func:`plate_recon.geometry.triangulation.hole_like_spacing`): where a hole is
    measured so, its rim points look like ordinary points around a gap and the face spans the
    hole. The figure is the densest such ring's median gap over the spacing of the points
    beside it (0: none); a ring the classifier labelled as a hole or an outline does not
    count."""
    rings = unlabelled_rings(ev.hole_like_rings, ev.labels)
    if not rings:
        return check("hole_like_rings", 0.0, HOLE_LIKE_RING_SPACING, ok=True, unit="",
                     message="no ring of interior points round an empty region")
    ring = min(rings, key=lambda r: r.density)
    first = ", ".join(str(int(i)) for i in ev.input_index[np.sort(ring.loop)][:4])
    message = (f"{len(rings)} ring(s) of interior points round an empty region, the densest "
               f"{len(ring.loop)} points (input {first}, ...) {ring.density:.2f} spacings "
               "apart: a hole's rim? If the plate has a hole there, the face spans it "
               "(say how many holes the plate has: --holes N, ReconConfig.n_holes)")
    return check("hole_like_rings", ring.density, hole_like_spacing(len(ring.loop), ring.breadth),
                 ok=False, message=message, unit="")


def rim_loop(ev: FaceEvidence, geometry: tuple | None = None) -> tuple[Check, Check]:
    """One closed rim loop that does not cross itself and takes no step longer than
    ``RIM_MAX_STEP_SPACINGS`` spacings (the spacing of the points' coarser direction where
    larger, :func:`~plate_recon.checks.measures.row_spacing`: a plate measured line by line
    steps from line to line along its butts); corners with plausible interior angles
    (``CORNER_MIN_DEG`` to ``CORNER_MAX_DEG``; on a trimmed face a concave corner's exterior
    angle likewise). ``geometry``: :func:`~plate_recon.checks.measures.loop_geometry` of the
    loop, where already measured."""
    trimmed = isinstance(ev.fit, TrimmedSurfaceFit)
    step, angles, simple = (loop_geometry(ev.points, ev.loop, ev.corners) if geometry is None
                            else geometry)
    spacing = max(ev.spacing, row_spacing(ev.points, ev.loop))
    ratio = step / spacing if spacing > 0 else np.inf
    ok = simple and ratio <= RIM_MAX_STEP_SPACINGS
    if not simple:
        message = "the rim loop crosses itself: the boundary points are out of order"
    else:
        message = f"one closed rim loop; its longest step is {ratio:.1f} x the spacing"
        if not ok:
            message += ": it jumps over part of the outline (missed boundary points?)"
    loop_check = check("rim_loop", ratio, RIM_MAX_STEP_SPACINGS, ok=ok, message=message,
                       unit="")
    if trimmed:
        # A trimmed face keeps concave corners (interior angle above 180 deg): judge them by
        # their exterior angle, as a convex corner by its interior one.
        angles = np.where(angles > 180.0, 360.0 - angles, angles)
    flat, sharp = float(angles.max()), float(angles.min())
    message = f"corner angles {sharp:.0f} to {flat:.0f} deg"
    if flat > CORNER_MAX_DEG:
        value, limit = flat, CORNER_MAX_DEG
        message += f": a corner of {flat:.0f} deg lies on a straight edge (a wrong corner?)"
    elif sharp < CORNER_MIN_DEG:
        value, limit = sharp, CORNER_MIN_DEG
        message += f": a corner of {sharp:.0f} deg is a spike (a wrong corner?)"
    else:
        value, limit = flat, CORNER_MAX_DEG
    angle_check = check("corner_angles", value, limit, ok=CORNER_MIN_DEG <= sharp and
                        flat <= CORNER_MAX_DEG, message=message, unit="deg")
    return loop_check, angle_check


def hole_rims(ev: FaceEvidence, noise: float, config: ReconConfig) -> Check:
    """A trimmed face's rim points on their trim curves: each hole-rim and outline point's foot
    point within ``check_max_mm + EDGE_NOISE_FACTOR x noise`` of its curve
    (``TrimmedSurfaceFit.rim_offsets``). Far more means the loop is not the one the points
    draw (a corner missed, so a smooth edge cuts a concave corner; a hole's rim misread)."""
    fit = ev.fit
    limit = config.check_max_mm + EDGE_NOISE_FACTOR * noise
    if not isinstance(fit, TrimmedSurfaceFit) or not fit.rim_offsets.size:
        return check("rim_curves", 0.0, limit, ok=True, message="no trim curves")
    value = fit.rim_max_error
    ok = value <= limit
    holes = len(fit.holes)
    message = (f"the rim points lie up to {value:.1f} mm from their trim curves "
               f"({len(fit.outer)} edges, {holes} hole{'s' if holes != 1 else ''})")
    if not ok:
        message += ": the loop is not the one the points draw (a corner missed?)"
    return check("rim_curves", value, limit, ok=ok, message=message)


def face_shape(ev: FaceEvidence) -> tuple[Check, Check]:
    """The face neither folds nor pinches (its smallest area element at least
    ``FACE_MIN_JACOBIAN`` of the median) and turns at most ``FACE_MAX_TURN_DEG`` from its
    mean normal."""
    turn, fold = face_turning(ev.fit)
    ok = fold >= FACE_MIN_JACOBIAN
    message = f"smallest area element {fold:.2f} x the median"
    if not ok:
        message += (": the face folds over itself" if fold < 0 else
                    ": the face is pinched (a corner of about 180 deg?)")
    fold_check = check("face_folds", fold, FACE_MIN_JACOBIAN, ok=ok, message=message, unit="")
    ok = turn <= FACE_MAX_TURN_DEG
    message = f"the face turns {turn:.0f} deg from its mean normal"
    if not ok:
        message += ": it bends back on itself"
    return fold_check, check("face_turn", turn, FACE_MAX_TURN_DEG, ok=ok, message=message,
                             unit="deg")


def face_checks(ev: FaceEvidence, config: ReconConfig) -> tuple[tuple[Check, ...], np.ndarray]:
    """Every check of the face, and the interior points that lie on or beyond its edge
    (candidates to relabel as boundary)."""
    loo = interior_loo(ev.fit, refit_pinned=True)
    noise = noise_of(loo, ev, config)
    inside, offenders = interior_inside(ev, noise)
    chains = ev.chains_xyz()
    deviation, courses = edge_deviation(ev.fit, chains), edge_courses(chains)  # once for three
    geometry = loop_geometry(ev.points, ev.loop, ev.corners)              # once for two
    checks = (inside, points_rms(ev, noise, config), points_max(ev, noise, config),
              between_points(loo, noise, config), sampling(ev, config),
              edges_between_points(ev, noise, config, deviation=deviation),
              edge_sampling(ev, config, courses=courses),
              edge_error(ev, noise, config, deviation=deviation, courses=courses),
              bare_edges(ev, config), *rim_loop(ev, geometry), bare_notches(ev, geometry[1]),
              shallow_notches(ev, geometry[1]), hole_like_rings(ev), *face_shape(ev))
    if isinstance(ev.fit, TrimmedSurfaceFit):
        checks = (*checks, hole_rims(ev, noise, config))
    return checks, offenders
