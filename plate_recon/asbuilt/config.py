"""The one options object of :func:`plate_recon.compare` (as-built against design)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from ..config import DEFAULT_CONFIG, DEFAULT_METHOD, ReconConfig

#: Registration modes (``CompareConfig.align``).
ALIGN_MODES = ("boundary", "best-fit", "none")


@dataclass(frozen=True, kw_only=True)
class CompareConfig:
    """Options of :func:`plate_recon.compare`. Lengths in mm, angles in degrees.

    Attributes:
        align: ``"boundary"`` (default): the measured boundary points go onto the design
            face's edges and corners, the interior points fix only what the outline leaves
            free; ``"best-fit"``: least squares of every point's distance to the design face
            (point to plane), the outline fixing only what the surface leaves free;
            ``"none"``: the points are already in the design's coordinates.
        tolerance_mm: a plate is within tolerance when every |deviation| <= this.
        face: index (0-based, file order) of the design face to compare with; None = the face
            the points belong to, chosen automatically.
        units: unit of the input points (scaled to mm).
        method: boundary classifier that finds the measured boundary and corners.
        recon: options of :func:`plate_recon.reconstruct`, which gives the boundary and the
            reconstructed face compared with the design.
        reconstruct: also reconstruct the measured face and compare it with the design (the
            boundary is found either way).
        max_iterations: most ICP rounds per start.
        step_tol_mm: ICP has converged when a round moves no point by more than this.
        max_residual_mm: a registration whose residual (RMS, see ``Registration.residual_mm``)
            is above this fails: the points are not this plate, or the start was wrong.
        max_distance_mm: with ``align="none"``, points whose median distance to the nearest
            face is above this are "far from every face" (an error).
        free_ratio: a direction of motion is left to the secondary terms when the primary
            terms determine it less than this fraction of the best-determined direction
            (eigenvalues of the primary normal matrix, rotations scaled by the plate's RMS
            radius). See docs/compare.md, "Registration".
        huber_k: robust (Huber) weight of the boundary terms: residuals above this many
            robust standard deviations (floored by ``huber_floor_mm``) count linearly.
        huber_floor_mm: smallest residual scale of the Huber weights.
        face_candidates: how many design faces of a shell are tried by registration when the
            points are not already near one of them.
        outline_spacing_mm: spacing of the design outline's samples (its distance structure).
        surface_samples: samples per direction of the design face's distance structure.
        reconstructed_grid: samples per direction of the reconstructed face measured against
            the design.
    """

    align: str = "boundary"
    tolerance_mm: float = 3.0
    face: int | None = None
    units: str = "mm"
    method: str = DEFAULT_METHOD
    recon: ReconConfig = field(default=DEFAULT_CONFIG)
    reconstruct: bool = True
    max_iterations: int = 60
    step_tol_mm: float = 1e-4
    max_residual_mm: float = 25.0
    max_distance_mm: float = 100.0
    free_ratio: float = 1e-3
    huber_k: float = 2.5
    huber_floor_mm: float = 0.3
    face_candidates: int = 4
    outline_spacing_mm: float = 10.0
    surface_samples: int = 61
    reconstructed_grid: int = 25

    def __post_init__(self) -> None:
        from ..errors import PlateReconError

        if self.align not in ALIGN_MODES:
            raise PlateReconError(f"unknown align mode {self.align!r}; use one of "
                                  f"{', '.join(ALIGN_MODES)}")
        if not self.tolerance_mm > 0:
            raise PlateReconError(f"the tolerance must be > 0 mm, got {self.tolerance_mm}")
        if self.face is not None and self.face < 0:
            raise PlateReconError(f"the face index must be >= 0, got {self.face}")

    def with_(self, **changes) -> CompareConfig:
        """A copy with some fields changed."""
        return replace(self, **changes)


DEFAULT_COMPARE_CONFIG = CompareConfig()
