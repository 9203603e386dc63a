""":func:`compare`: a formed plate's measured points against its design face, and the result.

Steps: read the points and the design; find the measured boundary and corners (and the
reconstructed face) with :func:`plate_recon.reconstruct`; choose the design face; register
(:mod:`.registration`); every point's deviation along the design normal; the reconstructed
face against the design (:mod:`.deviation`). Lengths in mm.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import (
    ClassificationError,
    DesignError,
    FitError,
    InputError,
    OrderingError,
    RegistrationError,
)
from ..geometry.frames import planar_hull_area
from ..io import PointCloud, as_point_array, read_points, unit_scale
from ..labels import BOUNDARY, CORNER
from .config import DEFAULT_COMPARE_CONFIG, CompareConfig
from .design import Design, DesignFace, read_design
from .deviation import FaceDifference, face_difference
from .registration import Registration, register

if TYPE_CHECKING:
    from ..pipeline import Classification

__all__ = ["MIN_POINTS_FOR", "ComparisonResult", "compare"]

#: Fewest points each align mode can work with: ``boundary`` needs a classified plate (the
#: pipeline's minimum), ``best-fit`` six independent point-to-plane terms for six unknowns.
MIN_POINTS_FOR = {"boundary": 9, "best-fit": 6, "none": 1}
#: With several design faces, the points are "at" the nearest face when their median distance
#: to it is below this fraction of their RMS radius (else the faces are tried by registration).
NEAR_FRACTION = 0.25


@dataclass(frozen=True, eq=False)
class ComparisonResult:
    """A formed plate compared with its design face.

    Attributes:
        points: ``(n, 3)`` the input points, mm, in input order.
        registered: ``(n, 3)`` the points in the design's coordinates (``transform`` applied).
        deviations: ``(n,)`` signed distance of every registered point to the design face along
            the face's normal, mm (positive on the side the normal points to).
        registration: the placement (:class:`~plate_recon.asbuilt.registration.Registration`).
        align: the mode used.
        tolerance_mm: the tolerance of the verdict.
        face: the design face compared with.
        face_choice: how it was chosen: "only face", "given", "nearest" or "registration".
        design: the design file.
        design_units: the unit the design file declares.
        source: the point file, or None for an array.
        labels: ``(n,) int8`` boundary labels of the points (0 interior, 1 boundary,
            2 corner), or None when the points were not classified.
        corners: ``(c,)`` input indices of the measured corners (loop order), or None.
        reconstruction: the reconstructed face (a ``ReconstructionResult``), or None.
        difference: the reconstructed face against the design, or None.
        reconstruction_error: why there is no reconstruction, or None.
        timings_s: seconds per step.
    """

    points: np.ndarray
    registered: np.ndarray
    deviations: np.ndarray
    registration: Registration
    align: str
    tolerance_mm: float
    face: DesignFace
    face_choice: str
    design: Path
    design_units: str
    source: str | None = None
    units: str = "mm"
    labels: np.ndarray | None = None
    corners: np.ndarray | None = None
    reconstruction: Any = None
    difference: FaceDifference | None = None
    reconstruction_error: str | None = None
    timings_s: dict[str, float] = field(default_factory=dict)

    @property
    def transform(self) -> np.ndarray:
        """``(4, 4)`` homogeneous transform applied to the points (measured -> design)."""
        return self.registration.matrix

    @property
    def rms_mm(self) -> float:
        return float(np.sqrt(np.mean(self.deviations**2)))

    @property
    def max_mm(self) -> float:
        """Largest |deviation|, mm."""
        return float(np.max(np.abs(self.deviations)))

    @property
    def p95_mm(self) -> float:
        """95th percentile of |deviation|, mm."""
        return float(np.percentile(np.abs(self.deviations), 95))

    @property
    def outside(self) -> np.ndarray:
        """``(k,) int`` input indices of the points with |deviation| > the tolerance."""
        return np.flatnonzero(np.abs(self.deviations) > self.tolerance_mm)

    @property
    def within_tolerance(self) -> bool:
        """True when every |deviation| <= the tolerance."""
        return bool(self.outside.size == 0)

    def report(self, *, outputs: list[str] | None = None) -> dict[str, Any]:
        """The JSON-ready report (docs/compare.md, "Report")."""
        reg = self.registration

        def r(x: float | None) -> float | None:
            return None if x is None else round(float(x), 6)

        return {
            "input": self.source,
            "points": int(len(self.points)),
            "units": self.units,
            "design": str(self.design),
            "design_units": self.design_units,
            "face": int(self.face.index),
            "face_choice": self.face_choice,
            "align": self.align,
            "tolerance_mm": float(self.tolerance_mm),
            "deviations_mm": [round(float(d), 4) for d in self.deviations],
            "transform": [[round(float(v), 12) for v in row] for row in self.transform],
            "rms_mm": r(self.rms_mm),
            "max_mm": r(self.max_mm),
            "p95_mm": r(self.p95_mm),
            "extremes_mm": [r(self.deviations.min()), r(self.deviations.max())],
            "within_tolerance": self.within_tolerance,
            "outside_tolerance": [int(i) for i in self.outside],
            "registration": {
                "residual_mm": r(reg.residual_mm),
                "boundary_rms_mm": r(reg.boundary_rms_mm),
                "surface_rms_mm": r(reg.surface_rms_mm),
                "iterations": int(reg.iterations),
                "start": reg.start,
                "rotation_deg": r(reg.angle_deg),
                "translation_mm": [r(v) for v in reg.translation],
                "free_directions": int(reg.free_directions),
            },
            "reconstructed": None if self.difference is None else self.difference.report(),
            "reconstructed_error": self.reconstruction_error,
            "outputs": list(outputs or []),
            "timings_s": {k: round(v, 6) for k, v in self.timings_s.items()},
        }


def _load_points(points, units: str, reconstruction=None) -> PointCloud:
    if isinstance(points, PointCloud):
        return points
    if (reconstruction is not None and isinstance(points, (str, os.PathLike))
            and reconstruction.source == str(points) and reconstruction.units == units):
        # the batch's reconstruction of this very file: no need to read it again
        return PointCloud(points=np.asarray(reconstruction.points), path=Path(points),
                          units=units)
    if isinstance(points, (str, os.PathLike)):
        return read_points(points, units=units)
    return PointCloud(points=as_point_array(points) * unit_scale(units), units=units)


def _classify(cloud: PointCloud, config: CompareConfig, reconstruction, where: str):
    """(classification or reconstruction, reconstruction or None, why there is none)."""
    from ..pipeline import classify, reconstruct

    if reconstruction is not None:
        return reconstruction, reconstruction, None
    if config.reconstruct:
        try:
            rec = reconstruct(cloud, method=config.method, config=config.recon)
            return rec, rec, None
        except FitError as exc:
            why = str(exc)
            return classify(cloud, method=config.method, config=config.recon), None, why
    return classify(cloud, method=config.method, config=config.recon), None, "not asked for"


def _choose_face(design: Design, points: np.ndarray, *, boundary, corners,
                 config: CompareConfig, where: str) -> tuple[DesignFace, str, Registration | None]:
    """The design face the points belong to, how it was chosen, and its registration when the
    choice needed one."""
    if config.face is not None:
        return design.face(config.face), "given", None
    if len(design) == 1:
        return design.faces[0], "only face", None
    medians = design.median_distances(points)
    order = np.argsort(medians, kind="stable")
    size = float(np.sqrt(np.mean(np.sum((points - points.mean(0)) ** 2, axis=1))))
    if config.align == "none" or medians[order[0]] <= NEAR_FRACTION * size:
        return design.faces[int(order[0])], "nearest", None
    # Not at any face: try the faces of about the plate's size by registration.
    area = planar_hull_area(points)
    ratio = np.array([abs(np.log(max(f.area_mm2, 1e-9) / area)) for f in design.faces])
    tried = [int(i) for i in np.argsort(ratio, kind="stable")[:config.face_candidates]
             if ratio[i] < np.log(2.0)]
    best: tuple[DesignFace, Registration] | None = None
    errors = []
    for i in tried:
        face = design.faces[i]
        try:
            reg = register(points, face, align=config.align, boundary=boundary, corners=corners,
                           config=config, where=where)
        except (RegistrationError, DesignError) as exc:
            errors.append(f"face {i}: {exc}")
            continue
        if best is None or reg.residual_mm < best[1].residual_mm:
            best = (face, reg)
    if best is None:
        detail = "; ".join(errors) if errors else (
            f"no face has about the plate's area ({area / 1e6:.2g} m^2)")
        raise DesignError(f"{where}the points are at none of the {len(design)} faces of "
                          f"{design.path} (nearest {medians[order[0]]:.0f} mm away) and fit none "
                          f"by registration ({detail}); name the face with --face")
    return best[0], "registration", best[1]


def compare(
    points: np.ndarray | PointCloud | str | os.PathLike,
    design: Design | str | os.PathLike,
    *,
    config: CompareConfig = DEFAULT_COMPARE_CONFIG,
    reconstruction: Any = None,
) -> ComparisonResult:
    """Compare a formed plate's measured points with its design face.

    Args:
        points: ``(n, 3)`` array (``config.units``), a ``PointCloud``, or a point file.
        design: a STEP / IGES file (one face, or a shell of many: the face the points belong to
            is chosen, unless ``config.face`` names it), or a :class:`Design` already read.
        config: options (:class:`CompareConfig`: align mode, tolerance, face, ...).
        reconstruction: the points' ``ReconstructionResult`` when already computed (a batch
            reuses it); it must be of these very points.

    Returns:
        :class:`ComparisonResult` (deviations, transform, verdict, report).

    Raises:
        InputError: unreadable points, or fewer than the align mode needs.
        DesignError: unreadable design, no face, unknown units, points far from every face.
        RegistrationError: the registration did not converge or does not fit.
        ClassificationError, OrderingError: the boundary could not be found (``boundary``).
    """
    timer: dict[str, float] = {}
    start = t0 = time.perf_counter()
    cloud = _load_points(points, config.units, reconstruction)
    source = None if cloud.path is None else str(cloud.path)
    where = f"{source}: " if source else ""
    pts = cloud.points
    need = MIN_POINTS_FOR[config.align]
    if len(pts) < need:
        raise InputError(f"{config.align} registration needs at least {need} points, got "
                         f"{len(pts)}", path=source)
    timer["read"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    if not isinstance(design, Design):
        design = read_design(design, samples=config.surface_samples,
                             outline_spacing_mm=config.outline_spacing_mm)
    timer["design"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    cls: Classification | None = None
    rec = None
    rec_error: str | None = None
    if config.align != "none" or config.reconstruct or reconstruction is not None:
        try:
            cls, rec, rec_error = _classify(cloud, config, reconstruction, where)
        except (ClassificationError, OrderingError, InputError) as exc:
            if config.align == "boundary":
                message = str(exc)
                raise type(exc)(message if source and source in message else
                                f"{where}boundary registration needs the plate's boundary: "
                                f"{message}") from None
            rec_error = str(exc)
    labels = None if cls is None else np.asarray(cls.labels)
    corners = None if cls is None else np.asarray(cls.corners, dtype=int)
    boundary = None if labels is None else np.isin(labels, (BOUNDARY, CORNER))
    timer["classify"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    face, choice, reg = _choose_face(design, pts, boundary=boundary, corners=corners,
                                     config=config, where=where)
    if reg is None:
        reg = register(pts, face, align=config.align, boundary=boundary, corners=corners,
                       config=config, where=where)
    registered = reg.apply(pts)
    proj = reg.projection if reg.projection is not None else face.project(registered)
    timer["register"] = time.perf_counter() - t0
    if config.align == "none":
        distance = np.linalg.norm(registered - proj.foot, axis=1)
        if float(np.median(distance)) > config.max_distance_mm:
            raise DesignError(
                f"{where}the points are far from every face of {design.path}: median distance "
                f"{np.median(distance):.0f} mm from face {face.index} (more than "
                f"{config.max_distance_mm:g} mm); are they in the design's coordinates? "
                "(use --align boundary or best-fit to place them)")

    t0 = time.perf_counter()
    difference = None
    if rec is not None:
        difference = face_difference(rec, reg.rotation, reg.translation, face,
                                     grid=config.reconstructed_grid)
    timer["reconstructed"] = time.perf_counter() - t0
    timer["total"] = time.perf_counter() - start
    return ComparisonResult(
        points=pts, registered=registered, deviations=proj.height, registration=reg,
        align=config.align, tolerance_mm=float(config.tolerance_mm), face=face,
        face_choice=choice, design=design.path, design_units=design.units, source=source,
        units=cloud.units, labels=labels, corners=corners, reconstruction=rec,
        difference=difference, reconstruction_error=None if rec is not None else rec_error,
        timings_s=timer,
    )
