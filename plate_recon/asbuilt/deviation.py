"""Where a reconstructed (as-built) face and its design face differ: normal distances over the
face, area, and the offsets of its edges from the design outline. Lengths in mm."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..fitting.surface import patch_area
from .design import DesignFace

__all__ = ["FaceDifference", "face_difference"]

#: Samples of each reconstructed boundary curve for the edge offsets.
EDGE_SAMPLES = 200


@dataclass(frozen=True)
class FaceDifference:
    """The reconstructed face (placed by the registration) against the design face.

    Attributes:
        max_normal_mm, rms_normal_mm: largest |distance| and RMS distance of a ``grid x grid``
            sample of the reconstructed face to the design face, along the design normal.
        area_mm2, design_area_mm2: the two areas; ``area_difference_mm2`` = reconstructed -
            design.
        edge_rms_mm, edge_max_mm: distance of the reconstructed face's boundary curves (its
            four edges, or a trimmed face's outline curves) to the design outline (samples of
            the curves, each to its closest outline point).
        edge_normal_rms_mm, edge_inplane_rms_mm: that offset along the design face's normal
            and within its tangent plane (the face is larger or smaller than the design).
        edge_max_per_edge_mm: largest offset of each reconstructed edge, in chain order
            (chain 0 .. n-1 of the reconstruction).
    """

    max_normal_mm: float
    rms_normal_mm: float
    area_mm2: float
    design_area_mm2: float
    edge_rms_mm: float
    edge_max_mm: float
    edge_normal_rms_mm: float
    edge_inplane_rms_mm: float
    edge_max_per_edge_mm: tuple[float, ...]

    @property
    def area_difference_mm2(self) -> float:
        return self.area_mm2 - self.design_area_mm2

    def report(self) -> dict:
        def r(x: float) -> float:
            return round(float(x), 6)

        return {
            "max_normal_mm": r(self.max_normal_mm),
            "rms_normal_mm": r(self.rms_normal_mm),
            "area_mm2": round(self.area_mm2, 1),
            "design_area_mm2": round(self.design_area_mm2, 1),
            "area_difference_mm2": round(self.area_difference_mm2, 1),
            "edge_offsets_mm": {
                "rms": r(self.edge_rms_mm),
                "max": r(self.edge_max_mm),
                "normal_rms": r(self.edge_normal_rms_mm),
                "inplane_rms": r(self.edge_inplane_rms_mm),
                "max_per_edge": [r(v) for v in self.edge_max_per_edge_mm],
            },
        }


def face_difference(reconstruction, rotation: np.ndarray, translation: np.ndarray,
                    face: DesignFace, *, grid: int = 41) -> FaceDifference:
    """The reconstructed face of ``reconstruction`` (a ``ReconstructionResult``), moved by the
    registration ``x -> R x + t``, against the design face."""
    from ..fitting.trimmed import TrimmedSurfaceFit, face_edge_curves, face_uv_sample

    world = reconstruction.world_surface()
    placed = replace(world, poles=world.poles @ rotation.T + translation)
    samples = placed.evaluate(face_uv_sample(placed, grid))
    height = face.project(samples).height
    edges = face_edge_curves(placed, EDGE_SAMPLES)
    loop = np.vstack(edges)
    foot, _, normal = face.outline.foot(loop)
    offset = loop - foot
    dist = np.linalg.norm(offset, axis=1)
    along = np.einsum("ij,ij->i", offset, normal)
    inplane = np.sqrt(np.maximum(dist**2 - along**2, 0.0))
    per_edge = dist.reshape(len(edges), EDGE_SAMPLES).max(axis=1)
    area = placed.area if isinstance(placed, TrimmedSurfaceFit) else patch_area(placed)

    def rms(a: np.ndarray) -> float:
        return float(np.sqrt(np.mean(a**2)))

    return FaceDifference(
        max_normal_mm=float(np.max(np.abs(height))),
        rms_normal_mm=rms(height),
        area_mm2=float(area),
        design_area_mm2=face.area_mm2,
        edge_rms_mm=rms(dist),
        edge_max_mm=float(dist.max()),
        edge_normal_rms_mm=rms(along),
        edge_inplane_rms_mm=rms(inplane),
        edge_max_per_edge_mm=tuple(float(v) for v in per_edge),
    )
