"""One configuration object holding every tolerance and option of the pipeline."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

#: The fewest corners (``n_corners``) and holes (``n_holes``) a user may give a plate; the
#: command line's ``--corners`` / ``--holes`` and the batch's plate options check the same.
MIN_GIVEN_CORNERS = 3
MIN_GIVEN_HOLES = 0


@dataclass(frozen=True)
class ReconConfig:
    """Options of :func:`plate_recon.reconstruct`. Lengths in mm.

    Attributes:
        delta_mm: points closer than this are duplicates; None = ``delta_rel`` x median
            nearest-neighbour spacing.
        delta_rel: relative duplicate distance used when ``delta_mm`` is None.
        full_neighbourhood_max: plates with at most this many points use the whole plate
            as the index neighbourhood; larger clouds use the ``index_k`` nearest points.
        index_k: neighbourhood size for large clouds.
        seed: seed of every random choice (boundary tour, training).
        tau_mm: stop the fit iterations when the RMS distance is below this.
        max_iterations: at most this many re-parametrise / re-solve rounds.
        fairing_weight: relative weight of the minimum-jerk fairing of the surface and its
            boundary curves, ``lam * trace(G) / trace(A^T A)`` (fairing energy over data
            term, so independent of units and point count); None = chosen per fit by
            ``fairing_criterion``; 0 = the plain least squares. See docs/accuracy.md.
        fairing_criterion: how an automatic fairing weight is chosen: ``"hybrid"``
            (default) the boundary curves' by the leave-one-out prediction error of their
            points, the surface's by generalised cross-validation where that sees noise
            and else by leave-one-out; ``"loo"`` leave-one-out for both; ``"gcv"``
            generalised cross-validation (1e-4 where it cannot decide, the unbiased risk at
            the edges' noise where a net has as many control points as points): the release
            before issue 10. See docs/accuracy.md.
        n_ctrl: control points per direction; None = chosen by ``sizing``, capped at
            ``max_ctrl``.
        sizing: how the control-point counts are chosen when ``n_ctrl`` is None: ``"cv"``
            (default) the net size, possibly different along u and v, with the smallest
            leave-one-out prediction error among the paper's eq. 4 and sizes scaled to the
            point spacing (``plate_recon.fitting.sizing``); ``"eq4"`` the paper's eq. 4
            (``control_point_count``). ``sizing="eq4", fairing_criterion="gcv"`` is the
            fit of the release before issue 10.
        max_ctrl: the most control points per direction eq. 4 may give (plates of 70-500
            points get 5-23; a dense scan of 20,000 points would get 140, a 19,600-unknown
            system that needs gigabytes and describes no more of a smooth plate).
        fit_tolerance_mm: if set, control points are added until the RMS is below it
            (a tolerance-driven alternative to eq. 4).
        fit_min_gain: stop the fit iterations when a round lowers the RMS distance by less
            than this fraction (or two rounds in a row do not lower it).
        max_rmse_mm: if set, a plate whose fitted face is further than this (RMS, mm) from
            its points fails with a FitError instead of being written: a quality gate for
            batch jobs.
        n_corners: corners of the outline; None = as many as the outline turns at (three or
            more; four on an ordinary plate), see :func:`plate_recon.geometry.loops.pick_corners`.
        n_holes: holes of the plate, as the user counts them (a sea chest the self-checks
            call a hole-like ring, or a ring taken for a hole that is none); None = those the
            hole rules find. With N the N rings round an empty region that look most like a
            hole's rim are holes, the rules' own first
            (:func:`plate_recon.geometry.triangulation.counted_holes`).
        outline: the face's shape: ``"coons"`` (the paper's four-sided Coons-based face; needs
            four corners and no hole), ``"trimmed"`` (one surface over the plate trimmed by its
            outline and holes), or ``"auto"`` (Coons for four corners and no hole, else
            trimmed).
        joint_boundary: after the paper's rounds with the boundary control rows fixed
            (eq. 10-15), re-solve the whole net, boundary rows included, against boundary
            and interior points together, so that the interior points near an edge inform
            its height and slope (the boundary points keep their parameters on their edge).
            False = the paper's fixed-boundary fit. See docs/accuracy.md.
        normal_towards: a point (x, y, z) in ship coordinates (mm) the face normal at the
            plate's centre must point towards; None = away from the ship's centre plane
            y = 0 (down for plates within 10 deg of horizontal). The rule in full:
            :mod:`plate_recon.fitting.orientation`.
        columns: which columns of a text (or .npy) point file are x, y, z, 0-based
            ``(x, y, z)`` (``plate_recon.io.parse_columns`` reads ``"2,3,4"``); None = from
            the header or the file's layout (``plate_recon.io.read_points``).
        self_checks: run the self-checks and give every plate a status (``ok``,
            ``review``, ``failed``; docs/statuses.md). False: no checks, status ``ok``.
        strict: a plate whose status is ``review`` fails instead (nothing is written).
        check_rms_mm: the RMS error (mm) the self-checks allow the face, between points
            and against its points (noise apart): above it the plate is ``review``.
        check_max_mm: the largest single error (mm) they allow (an edge straying from its
            points, a point the face misses).
    """

    delta_mm: float | None = None
    delta_rel: float = 1e-3
    full_neighbourhood_max: int = 500
    index_k: int = 30
    seed: int = 0
    tau_mm: float = 0.05
    max_iterations: int = 10
    fairing_weight: float | None = None
    fairing_criterion: str = "hybrid"
    n_ctrl: int | None = None
    sizing: str = "cv"
    max_ctrl: int = 40
    fit_tolerance_mm: float | None = None
    fit_min_gain: float = 0.01
    joint_boundary: bool = True
    max_rmse_mm: float | None = None
    n_corners: int | None = None
    n_holes: int | None = None
    outline: str = "auto"
    normal_towards: tuple[float, float, float] | None = None

    columns: tuple[int, int, int] | None = None
    self_checks: bool = True
    strict: bool = False
    check_rms_mm: float = 2.0
    check_max_mm: float = 10.0

    def __post_init__(self) -> None:
        if self.outline not in OUTLINES:
            raise ValueError(f"outline must be one of {', '.join(OUTLINES)}, got {self.outline!r}")
        if self.n_corners is not None and self.n_corners < MIN_GIVEN_CORNERS:
            raise ValueError(f"n_corners must be at least {MIN_GIVEN_CORNERS}, got {self.n_corners}")
        if self.n_holes is not None and self.n_holes < MIN_GIVEN_HOLES:
            raise ValueError(f"n_holes must be {MIN_GIVEN_HOLES} or more, got {self.n_holes}")
        if self.normal_towards is not None and (
                len(self.normal_towards) != 3
                or not all(math.isfinite(float(c)) for c in self.normal_towards)):
            raise ValueError(f"normal_towards must be three finite numbers (x, y, z) mm, got "
                             f"{self.normal_towards!r}")

    def with_(self, **changes) -> ReconConfig:
        """A copy with some fields changed."""
        return replace(self, **changes)


#: ``lowest-index``: the paper's four corners of lowest index; ``turning``: four corners of
#: largest ``|I - 0.5|`` (concave corners too); ``shape``: the points where the outline turns
#: in the plate's plane (``plate_recon.geometry.loops.pick_corners``), as many as it turns
#: at (or ``n_corners``).
CORNER_RULES = ("lowest-index", "turning", "shape")

#: Values of ``ReconConfig.outline``.
OUTLINES = ("auto", "coons", "trimmed")

DEFAULT_CONFIG = ReconConfig()

#: Boundary classifier used when none is named: the one that measures best on the held-out
#: realistic plates (README, "Classifiers"). "index" is the paper's PO_I.
DEFAULT_METHOD = "topo"

#: How corners are chosen when none is named (:data:`CORNER_RULES`): where the
#: outline turns, as many corners as it has.
DEFAULT_CORNER_RULE = "shape"
