"""The whole chain, composed of one function per step: :func:`classify` and :func:`reconstruct`."""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .config import DEFAULT_CONFIG, DEFAULT_CORNER_RULE, DEFAULT_METHOD, ReconConfig
from .dedup import Dedup, remove_duplicates
from .errors import ClassificationError, FitError, InputError
from .geometry.frames import plate_frame, point_spacing
from .io import PointCloud, as_point_array, read_points
from .labels import (
    BOUNDARY,
    CORNER,
    HOLE,
    INTERIOR,
    label_names,
    unlabelled_notch_cells,
    unlabelled_rings,
)
from .ordering import BoundaryChains, boundary_chains
from .threads import single_blas_thread

if TYPE_CHECKING:
    from .checks import Check
    from .fitting import SurfaceFit
    from .geometry.triangulation import EmptyRing, PlateMesh

#: Fewest distinct points a plate can be fitted with: four corners, at least one more point on
#: each edge and one inside (a 3 x 3 sampling).
MIN_POINTS = 9

__all__ = ["MIN_POINTS", "Classification", "ReconstructionResult", "classify", "reconstruct"]


class _Timer:
    """Collects wall-clock seconds per step."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}

    @contextmanager
    def step(self, name: str) -> Iterator[None]:
        start = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - start


@dataclass(frozen=True)
class Classification:
    """Steps 1-5: labels, index, corners and chains of one plate.

    Index arrays (``corners``, ``chains``) refer to the INPUT points, in input order. Work is
    done on the deduplicated points shifted to a local origin (``origin``) so that ship
    coordinates far from zero lose no precision.

    Attributes:
        points: ``(n, 3) float`` input points, mm.
        labels: ``(n,) int8`` 0 interior, 1 boundary, 2 corner, 3 hole (on a hole's rim), for
            every input point (a removed duplicate has the label of the point it duplicates).
        index: ``(n,) float`` topological index of every input point.
        corners: ``(c,) int`` input indices of the corners in loop order (four on a four-sided
            plate).
        chains: ``c`` arrays ``(k_i,) int`` of input indices, corner to corner, each starting
            where the previous ended.
        holes: one ``(h,) int`` array of input indices per hole, its rim in order.
        dedup: the duplicate removal (``dedup.kept`` maps unique -> input indices).
        ordering: the boundary in unique-point indices.
        origin: ``(3,) float`` local origin subtracted before computing (mm).
        method: classifier used.
        units: unit of the input file.
        source: input file path, or None.
        timings_s: seconds per step.
        checks: the self-checks passed so far (the cloud is one plate; docs/statuses.md).
        hole_like_rings: rings of points round an empty region that look like a small hole's
            rim but that the triangulation's hole rules do not take, in unique-point indices
            as ``ordering`` (:class:`plate_recon.geometry.triangulation.EmptyRing`; the
            face check ``hole_like_rings``).
        notch_like: cells of the triangulation next to the outline that are a notch's but
            for their width, left closed (``[a, c1, c2, b]`` in unique-point indices as
            ``ordering``, :attr:`plate_recon.geometry.triangulation.PlateMesh.notch_like`;
            the face check ``bare_notches``).
        mesh: the plate's triangulation the steps shared
            (:class:`plate_recon.geometry.triangulation.PlateMesh`), kept so that a re-ordering
            with another boundary (the self-checks' repair) need not make it again; None where
            the classification was built without one.
    """

    points: np.ndarray
    labels: np.ndarray
    index: np.ndarray
    corners: np.ndarray
    chains: tuple[np.ndarray, ...]
    dedup: Dedup
    ordering: BoundaryChains
    origin: np.ndarray
    method: str
    holes: tuple[np.ndarray, ...] = ()
    units: str = "mm"
    source: str | None = None
    config: ReconConfig = DEFAULT_CONFIG
    timings_s: dict[str, float] = field(default_factory=dict)
    checks: tuple[Check, ...] = ()
    hole_like_rings: tuple[EmptyRing, ...] = ()
    notch_like: tuple[np.ndarray, ...] = ()
    mesh: PlateMesh | None = field(default=None, repr=False, compare=False)

    @property
    def is_boundary(self) -> np.ndarray:
        """``(n,) bool``: boundary, corner or hole rim."""
        return self.labels != INTERIOR

    @property
    def duplicates_removed(self) -> int:
        return self.dedup.removed

    @property
    def unique_labels(self) -> np.ndarray:
        """``(u,) int8`` the labels of the distinct points (``dedup.kept`` order), as the
        ordering and the meshes index them."""
        return self.labels[self.dedup.kept]

    @property
    def hole_like_loops(self) -> tuple[np.ndarray, ...]:
        """The hole-like rings the check ``hole_like_rings`` counts (every point labelled
        interior), as ``(h,) int`` loops of input indices."""
        return tuple(self.dedup.kept[ring.loop]
                     for ring in unlabelled_rings(self.hole_like_rings, self.unique_labels))

    @property
    def notch_like_cells(self) -> tuple[np.ndarray, ...]:
        """The notch-like cells left closed (inner corners labelled interior, mouth a step of
        the rim loop), as ``(4,) int`` polylines ``[a, c1, c2, b]`` of input indices (the
        check ``bare_notches``, :func:`plate_recon.labels.unlabelled_notch_cells`)."""
        return tuple(self.dedup.kept[np.asarray(cell)] for cell in unlabelled_notch_cells(
            self.notch_like, self.unique_labels, self.ordering.loop))

    def report(self) -> dict[str, Any]:
        """The JSON-ready report of the classification (see README, "Report format")."""
        return {
            "input": self.source,
            "points": int(len(self.points)),
            "duplicates_removed": int(self.duplicates_removed),
            "delta_mm": float(self.dedup.delta_mm),
            "units": self.units,
            "method": self.method,
            "labels": label_names(self.labels),
            "index": [round(float(v), 6) for v in self.index],
            "corners": [int(c) for c in self.corners],
            "boundary": [[int(i) for i in chain] for chain in self.chains],
            "holes": [[int(i) for i in hole] for hole in self.holes],
            "hole_like": [[int(i) for i in loop] for loop in self.hole_like_loops],
            "notch_like": [[int(i) for i in cell] for cell in self.notch_like_cells],
            "checks": [c.report() for c in self.checks],
            "timings_s": {k: round(v, 6) for k, v in self.timings_s.items()},
        }


@dataclass(frozen=True)
class ReconstructionResult(Classification):
    """Steps 1-6: a :class:`Classification` plus the fitted surface.

    Attributes:
        surface: the fitted surface in LOCAL coordinates (add ``origin``); use
            :meth:`occ_face` / :meth:`to_build123d` for the face at ship coordinates.
        distances: ``(n,) float`` signed orthogonal distance of every input point to the
            surface, mm.
        status: ``"ok"`` or ``"review"`` (the face is written, but a check says it may be
            wrong: see ``checks`` and :attr:`reason`); a ``"failed"`` plate raises
            :class:`~plate_recon.errors.CheckError` instead (docs/statuses.md).
        repairs: what the self-checks fixed before judging (e.g. boundary points that
            were labelled interior, relabelled and refitted).
    """

    surface: SurfaceFit | None = None
    distances: np.ndarray | None = None
    status: str = "ok"
    repairs: tuple[str, ...] = ()

    @property
    def reason(self) -> str:
        """The failed checks with their figures, ``""`` when the status is ``ok``."""
        from .checks import reasons

        return reasons(self.checks)

    @property
    def trimmed(self) -> bool:
        """Whether the face is a trimmed face (any outline, holes) rather than a Coons patch."""
        from .fitting import TrimmedSurfaceFit

        return isinstance(self.surface, TrimmedSurfaceFit)

    @property
    def area(self) -> float:
        """Area of the face, mm^2 (a trimmed face: inside its outline, holes left out)."""
        if self.trimmed:
            return float(self.surface.area)
        from .fitting.surface import patch_area

        return patch_area(self.surface, gauss=6)

    @property
    def rmse(self) -> float:
        """Root mean square orthogonal distance of the input points (mm)."""
        return float(np.sqrt(np.mean(self.distances**2)))

    @property
    def max_error(self) -> float:
        return float(np.max(np.abs(self.distances)))

    @property
    def p95_error(self) -> float:
        return float(np.percentile(np.abs(self.distances), 95))

    def world_surface(self) -> SurfaceFit:
        """The fitted surface moved back to ship coordinates."""
        from dataclasses import replace

        return replace(self.surface, poles=self.surface.poles + self.origin)

    def occ_face(self):
        """The face as an OCCT ``TopoDS_Face`` at ship coordinates (mm).

        The face is built and checked at the local origin, then placed at ship coordinates by
        a location (a pure translation): OCCT's 1e-7 mm tolerances cannot be checked on
        geometry 1e9 mm from the origin, where float64 resolves only about 1e-7 mm.
        """
        from OCP.gp import gp_Trsf, gp_Vec
        from OCP.TopLoc import TopLoc_Location

        from cad_export import topods_cast

        from .fitting import occ_face

        face = occ_face(self.surface)
        if not np.any(self.origin):
            return face
        trsf = gp_Trsf()
        trsf.SetTranslation(gp_Vec(*(float(c) for c in self.origin)))
        return topods_cast(face.Moved(TopLoc_Location(trsf)), "Face")

    def to_build123d(self):
        """The face as a ``build123d.Face``."""
        from cad_export import to_build123d

        return to_build123d(self.occ_face())

    def to_cadquery(self):
        """The face as a ``cadquery.Face`` (needs the cadquery setup, see docs/cadquery.md)."""
        from cad_export import to_cadquery

        return to_cadquery(self.occ_face())

    def write_step(self, path: str | os.PathLike, *, schema: str = "AP214") -> Path:
        from cad_export import write_step

        return write_step(self, path, schema=schema)

    def write_iges(self, path: str | os.PathLike) -> Path:
        from cad_export import write_iges

        return write_iges(self, path)

    def report(self, *, outputs: list[str] | None = None) -> dict[str, Any]:
        """The JSON-ready report (README, "Report format")."""
        out = super().report()
        s = self.surface
        out["surface"] = {
            "degree": int(s.degree),
            "control_points": [int(s.poles.shape[0]), int(s.poles.shape[1])],
            "rmse": round(self.rmse, 6),
            "max_error": round(self.max_error, 6),
            "p95_error": round(self.p95_error, 6),
            "iterations": int(s.iterations),
            "fairing_weight": float(s.fairing_weight),
            "kind": "trimmed" if self.trimmed else "coons",
            "area_mm2": round(float(self.area), 3),
        }
        out["status"] = self.status
        out["reason"] = self.reason
        out["repairs"] = list(self.repairs)
        out["outputs"] = list(outputs or [])
        timings = out.pop("timings_s")
        out["timings_s"] = timings
        return out


def _load(points: np.ndarray | PointCloud | str | os.PathLike, units: str,
          columns: tuple[int, int, int] | None = None) -> PointCloud:
    if isinstance(points, PointCloud):
        return points
    if isinstance(points, (str, os.PathLike)):
        return read_points(points, units=units,
                           columns=None if columns is None else tuple(c + 1 for c in columns))
    from .io import unit_scale

    return PointCloud(points=as_point_array(points) * unit_scale(units), units=units)


#: Largest plate extent accepted (mm): no hull plate is 100 m across; a larger cloud has the
#: wrong units or a stray point far away.
MAX_SPAN_MM = 1e5
#: Smallest plate extent accepted (mm): 1e4 x OCCT's confusion tolerance (1e-7 mm), so that the
#: face is well above the modeller's resolution.
MIN_SPAN_MM = 1e-3
#: A cloud whose second principal spread is below this fraction of the first is a line, or
#: nearly: the index and the boundary loop need the points spread in two directions. Real plates
#: are at most about 1:10 (e.g. 12 m x 3 m gives 0.2).
LINE_RATIO = 1e-2
#: Float64 spacing at the largest coordinate must stay below this fraction of the plate extent.
PRECISION_RATIO = 1e-6


def _check_plate(points: np.ndarray, source: str | None, *, n_input: int | None = None) -> None:
    """Reject clouds that cannot be a plate, with a message naming the problem.

    Args:
        points: ``(u, 3) float`` the distinct (deduplicated) points, mm.
        source: file name for the message, or None.
        n_input: number of points before duplicate removal (for the message).

    Raises:
        InputError: too few distinct points, all duplicates, an extent too large or too small
            for a plate, coordinates too far from the origin for float64 to resolve the plate,
            or points on a line (or nearly).
    """
    n = len(points)
    if n_input is not None and n_input > 1 and n == 1:
        raise InputError(
            f"all {n_input} points are duplicates of one point: "
            f"a plate needs at least {MIN_POINTS} distinct points",
            path=source,
        )
    if n < MIN_POINTS:
        dups = "" if n_input is None or n_input <= n else f" ({n_input - n} duplicates removed)"
        raise InputError(
            f"a plate needs at least {MIN_POINTS} distinct points, got {n}{dups}", path=source
        )
    span = float(np.max(np.ptp(points, axis=0)))
    if span > MAX_SPAN_MM:
        raise InputError(
            f"the points span {span:.3g} mm, more than any hull plate ({MAX_SPAN_MM:.0e} mm): "
            "wrong units, or a stray point far from the others?",
            path=source,
        )
    if span < MIN_SPAN_MM:
        raise InputError(
            f"the points span only {span:.3g} mm, too small to model (at least {MIN_SPAN_MM} mm): "
            "wrong units?",
            path=source,
        )
    far = float(np.max(np.abs(points)))
    resolution = far * np.finfo(float).eps
    if resolution > PRECISION_RATIO * span:
        raise InputError(
            f"coordinates {far:.3g} mm from the origin keep only {resolution:.2g} mm of precision, "
            f"too coarse for a plate {span:.3g} mm across: write the points relative to a "
            "nearer origin",
            path=source,
        )
    centred = points - points.mean(axis=0)
    sv = np.linalg.svd(centred, compute_uv=False)
    if sv[0] == 0:
        raise InputError("all points coincide", path=source)
    if sv[1] < LINE_RATIO * sv[0]:
        # Singular values of the centred cloud are sqrt(n) x the RMS spread along each axis.
        along, across = (float(v / np.sqrt(n)) for v in sv[:2])
        raise InputError(
            "the points lie on a line (or nearly): a plate needs points spread in two directions "
            f"(RMS spread {across:.3g} mm across against {along:.3g} mm along the line)",
            path=source,
        )


@single_blas_thread
def classify(
    points: np.ndarray | PointCloud | str | os.PathLike,
    *,
    method: str = DEFAULT_METHOD,
    config: ReconConfig = DEFAULT_CONFIG,
    units: str = "mm",
    corner_rule: str = DEFAULT_CORNER_RULE,
) -> Classification:
    """Steps 1-5: duplicates, index, boundary classification, corners and chains.

    Args:
        points: ``(n, 3) float`` array, a :class:`PointCloud`, or a point file path.
        method: boundary classifier (``plate_recon.classifiers.available_methods()``).
        config: tolerances and options.
        units: unit of ``points`` (scaled to mm).
        corner_rule: ``"shape"`` (default: where the outline turns, any number of
            corners), ``"lowest-index"`` (the paper's four) or ``"turning"``
            (:data:`plate_recon.config.CORNER_RULES`).

    Raises:
        InputError, ClassificationError, OrderingError.
    """
    from .classifiers import classify_boundary
    from .index import topological_index

    timer = _Timer()
    with timer.step("read"):
        cloud = _load(points, units, config.columns)
    source = None if cloud.path is None else str(cloud.path)
    with timer.step("dedup"):
        dedup = remove_duplicates(cloud.points, delta_mm=config.delta_mm, delta_rel=config.delta_rel)
        _check_plate(dedup.points, source, n_input=len(cloud.points))
    with timer.step("checks"):
        cloud_checks = _cloud_checks(dedup.points, source, config)
    with timer.step("dedup"):
        centroid, _ = plate_frame(dedup.points)
        origin = np.round(centroid, 0)  # local frame: far-from-zero ship coordinates keep their precision
        local = dedup.points - origin
    with timer.step("index"):
        # one triangulation of the plate for the index, the classifier and the ordering
        mesh = _plate_mesh(local, source, config)
        index_u = topological_index(local, config=config, mesh=mesh)
    with timer.step("classify"):
        boundary_u = np.array(
            classify_boundary(local, index_u, method=method, config=config, mesh=mesh)
        )
        if config.n_holes is not None:
            # the holes the user counts are the mesh's, whichever classifier labelled the rest
            for hole in mesh.holes:
                boundary_u[hole] = True
    with timer.step("order"):
        chains_u = boundary_chains(
            local, index_u, boundary_u, seed=config.seed, corner_rule=corner_rule, mesh=mesh,
            n_corners=config.n_corners,
        )
    labels_u = _labels_u(len(local), chains_u)
    kept = dedup.kept
    return Classification(
        points=cloud.points,
        labels=labels_u[dedup.inverse],
        index=index_u[dedup.inverse],
        corners=kept[chains_u.corners],
        chains=tuple(kept[c] for c in chains_u.chains),
        holes=tuple(kept[h] for h in chains_u.holes),
        dedup=dedup,
        ordering=chains_u,
        origin=origin,
        method=method,
        units=cloud.units,
        source=source,
        config=config,
        timings_s=timer.seconds,
        checks=cloud_checks,
        hole_like_rings=mesh.hole_like_rings,
        notch_like=mesh.notch_like,
        mesh=mesh,
    )


def _plate_mesh(local: np.ndarray, source: str | None, config: ReconConfig):
    """The plate's triangulation (:func:`plate_recon.geometry.triangulation.plate_mesh`) with
    the holes the user counts (``config.n_holes``); its ClassificationError names the file."""
    from .geometry.triangulation import plate_mesh

    try:
        return plate_mesh(local, n_holes=config.n_holes)
    except ClassificationError as exc:
        if source is None:
            raise
        raise ClassificationError(f"{source}: {exc}") from exc


def _labels_u(n: int, chains_u: BoundaryChains) -> np.ndarray:
    """``(n,) int8`` labels of the distinct points from their ordered boundary."""
    labels_u = np.full(n, INTERIOR, dtype=np.int8)
    labels_u[chains_u.loop] = BOUNDARY
    for hole in chains_u.holes:
        labels_u[hole] = HOLE
    labels_u[chains_u.corners] = CORNER
    return labels_u


def _cloud_checks(points: np.ndarray, source: str | None, config: ReconConfig) -> tuple:
    """The self-checks of the cloud (one plate at all?); raises CheckError when it is not."""
    if not config.self_checks:
        return ()
    from .checks import cloud_checks, raise_if_failed

    checks = cloud_checks(points)
    raise_if_failed(checks, source=source)
    return checks


def _with_boundary(cls: Classification, boundary_u: np.ndarray, corner_rule: str) -> Classification:
    """``cls`` re-ordered with another boundary (distinct-point mask ``boundary_u``)."""
    from dataclasses import replace

    local = cls.dedup.points - cls.origin
    index_u = cls.index[cls.dedup.kept]
    # the same points, the same triangulation: the one classify made, where it is kept
    mesh = cls.mesh if cls.mesh is not None else _plate_mesh(local, cls.source, cls.config)
    chains_u = boundary_chains(local, index_u, boundary_u, seed=cls.config.seed,
                               corner_rule=corner_rule, mesh=mesh,
                               n_corners=cls.config.n_corners)
    kept = cls.dedup.kept
    return replace(cls, labels=_labels_u(len(local), chains_u)[cls.dedup.inverse],
                   corners=kept[chains_u.corners], chains=tuple(kept[c] for c in chains_u.chains),
                   holes=tuple(kept[h] for h in chains_u.holes), ordering=chains_u)


def _use_trimmed(cls: Classification, config: ReconConfig) -> bool:
    """Whether the plate gets a trimmed face (``config.outline``; ``"auto"``: every plate but
    a four-sided one without holes). Raises FitError for ``"coons"`` on such a plate."""
    four_sided = len(cls.corners) == 4 and not cls.holes
    if config.outline == "coons" and not four_sided:
        where = f"{cls.source}: " if cls.source else ""
        raise FitError(
            f"{where}the plate has {len(cls.corners)} corners and {len(cls.holes)} hole(s): "
            "the Coons path (--outline coons) needs four corners and no hole; use "
            "--outline auto or trimmed"
        )
    return config.outline == "trimmed" or not four_sided


def _fit_face(cls: Classification, config: ReconConfig) -> tuple[SurfaceFit, np.ndarray]:
    """Step 6 on a classification: the face (Coons or trimmed, its normal on the side
    ``config.normal_towards`` asks for) and every distinct point's distance to it."""
    from .fitting import fit_coons_surface, fit_trimmed_surface, orient_fit

    local = cls.dedup.points - cls.origin
    trimmed = _use_trimmed(cls, config)
    chains = list(cls.ordering.chains)
    holes = list(cls.ordering.holes) if trimmed else []
    rim = np.concatenate(chains + holes)
    interior_u = np.flatnonzero(~np.isin(np.arange(len(local)), rim))
    chains_xyz = [local[c] for c in chains]
    if trimmed:
        try:
            fit = fit_trimmed_surface(chains_xyz, [local[h] for h in holes], local[interior_u],
                                      config=config)
        except FitError as exc:
            if not holes or config.n_holes is not None:
                raise
            # holes the classification found, not the user: say which way out there is
            where = f"{cls.source}: " if cls.source else ""
            raise FitError(f"{where}{exc}; the points were read as a plate with {len(holes)} "
                           "hole(s): if it has fewer, say how many with --holes N "
                           "(ReconConfig.n_holes)") from exc
    else:
        fit = fit_coons_surface(chains_xyz, local[interior_u], config=config)
    oriented = orient_fit(fit, towards=config.normal_towards, origin=cls.origin)
    # The fit has every point's orthogonal distance, in its own order: the chains without
    # their last (shared) point, the hole rims, then the interior points.
    fitted_order = np.concatenate([c[:-1] for c in chains] + holes + [interior_u])
    distances_u = np.empty(len(local))
    distances_u[fitted_order] = oriented.distances
    return oriented, distances_u


def _evidence(cls: Classification, fit: SurfaceFit, distances_u: np.ndarray):
    from .checks import FaceEvidence
    from .fitting import TrimmedSurfaceFit

    local = cls.dedup.points - cls.origin
    # the spacing of these points, which the triangulation measured where classify kept it
    spacing = cls.mesh.spacing if cls.mesh is not None else point_spacing(local)
    chains = tuple(cls.ordering.chains)
    if not isinstance(fit, TrimmedSurfaceFit):
        start = local[chains[0][0]]
        corners = fit.evaluate(np.array([[0.0, 0.0], [1.0, 0.0]]))
        if np.linalg.norm(corners[1] - start) < np.linalg.norm(corners[0] - start):
            # A four-sided face reversed by the orientation has its edges (v=0, u=1, v=1,
            # u=0) on chains 0, 3, 2, 1, each run backwards (fitting.orientation).
            chains = tuple(chains[i][::-1] for i in (0, 3, 2, 1))
    return FaceEvidence(points=local, labels=cls.unique_labels,
                        loop=cls.ordering.loop, corners=cls.ordering.corners,
                        chains=chains, fit=fit, distances=distances_u,
                        input_index=cls.dedup.kept, spacing=spacing,
                        hole_like_rings=cls.hole_like_rings, notch_like=cls.notch_like,
                        origin=cls.origin)


@single_blas_thread
def reconstruct(
    points: np.ndarray | PointCloud | str | os.PathLike,
    *,
    method: str = DEFAULT_METHOD,
    config: ReconConfig = DEFAULT_CONFIG,
    units: str = "mm",
    corner_rule: str = DEFAULT_CORNER_RULE,
) -> ReconstructionResult:
    """The whole method: points -> classified boundary -> B-spline face: the paper's
    Coons-based surface for a four-sided plate without holes, else (or with
    ``config.outline == "trimmed"``) one surface trimmed by the outline and the holes
    (docs/trimmed.md); its normal on the side ``config.normal_towards`` asks for.

    Args:
        points: ``(n, 3) float`` array (mm, or ``units``), a :class:`PointCloud`, or a file path.
        method: boundary classifier (``"index"``, ``"gap"``, ``"bpd"``, ``"pointnet"``, ...).
        config: tolerances and options (:class:`ReconConfig`).
        units: unit of ``points``.
        corner_rule: see :func:`classify`.

    Returns:
        :class:`ReconstructionResult` (labels, index, corners, chains, surface, errors,
        timings); ``.to_build123d()`` gives a ``build123d.Face``.

    Raises:
        InputError, ClassificationError, OrderingError, FitError.
    """
    start = time.perf_counter()
    cls = classify(points, method=method, config=config, units=units, corner_rule=corner_rule)
    timings = dict(cls.timings_s)
    t0 = time.perf_counter()
    fit, distances_u = _fit_face(cls, config)
    rmse = float(np.sqrt(np.mean(distances_u**2)))
    if config.max_rmse_mm is not None and not rmse <= config.max_rmse_mm:
        where = f"{cls.source}: " if cls.source else ""
        raise FitError(
            f"{where}the fitted face is {rmse:.3f} mm RMS from the points, above the accepted "
            f"{config.max_rmse_mm:g} mm (wrong boundary, or not one plate?)"
        )
    timings["fit"] = time.perf_counter() - t0
    status, checks, repairs = "ok", cls.checks, ()
    if config.self_checks:
        t0 = time.perf_counter()
        cls, fit, distances_u, status, checks, repairs = _self_check(cls, fit, distances_u,
                                                                     config, corner_rule)
        timings["checks"] = timings.get("checks", 0.0) + time.perf_counter() - t0
    timings["total"] = time.perf_counter() - start
    fields = {f: getattr(cls, f) for f in cls.__dataclass_fields__
              if f not in ("timings_s", "checks")}
    return ReconstructionResult(
        **fields,
        timings_s=timings,
        checks=checks,
        surface=fit,
        distances=distances_u[cls.dedup.inverse],
        status=status,
        repairs=repairs,
    )


def _self_check(cls: Classification, fit: SurfaceFit, distances_u: np.ndarray,
                config: ReconConfig, corner_rule: str):
    """The face checks (plate_recon.checks), with relabel-and-refit repairs; raises
    CheckError for a failed plate (or a review one when ``config.strict``)."""
    from .checks import check_face, raise_if_failed

    def refit(boundary_u: np.ndarray):
        new_cls = _with_boundary(cls, boundary_u, corner_rule)
        new_fit, new_dist = _fit_face(new_cls, config)
        return (new_cls, new_fit, new_dist), _evidence(new_cls, new_fit, new_dist)

    verdict = check_face((cls, fit, distances_u), _evidence(cls, fit, distances_u),
                         config=config, refit=refit)
    cls, fit, distances_u = verdict.state
    checks = (*cls.checks, *verdict.checks)
    raise_if_failed(checks, source=cls.source, strict=config.strict)
    return cls, fit, distances_u, verdict.status, checks, verdict.repairs
