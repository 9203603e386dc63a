"""How far a fitted face is from a plate's TRUE surface and TRUE edge (benchmarks, issue 4).

The measured points are all a user has; a synthetic or hull-cut plate
(:class:`plate_recon.lab.synthetic.LabelledPlate` with ``surface``) also has the surface and the
edge they were measured from. :func:`true_deviation` compares a fit with both:

* the surface: a dense ``grid x grid`` sample of the true patch, each sample's orthogonal
  distance to the fitted face (a sample beyond the face's edge counts its distance to the
  edge), split into the samples off the edge (*interior*) and all of them;
* the edge: each true edge sample's offset to the nearest point of the face's four boundary
  curves, split along the true surface normal (*normal*: the face's edge is above or below
  the steel) and within the true tangent plane (*in-plane*: the face is larger or smaller
  than the plate). An interior sample has only the first kind of error: sliding within the
  surface is no error there, at the edge it is.

:func:`edge_inplane_floor` gives the smallest in-plane edge error any unbiased estimate can
reach from a plate's boundary points at a given noise, to judge the second against.

:func:`face_deviation` measures a face of any outline (trimmed, with holes, or four-sided)
against a :class:`FaceTruth` (dense samples of the true surface, outline and holes), for
``benchmarks/trimmed.py``.

Lengths in mm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plate_recon.errors import InputError
from plate_recon.fitting import chord_length_params, surface_distances
from plate_recon.geometry.polyline import polyline_offsets
from plate_recon.lab.hulls import true_patch_samples
from plate_recon.lab.labelled import labelled_chains
from plate_recon.lab.synthetic import edge_uv, surface_normals

__all__ = ["FaceDeviation", "FaceTruth", "TrueDeviation", "deviation_summary", "edge_inplane_floor",
           "face_deviation", "face_loops", "polyline_offsets", "true_deviation"]

#: Samples of each fitted boundary curve for the edge distances (the polyline's chord error
#: on a 12 m edge bent at 2 m radius is 6e-4 mm).
CURVE_SAMPLES = 4001


@dataclass(frozen=True)
class TrueDeviation:
    """Deviation of one fitted face from the true plate, mm (RMS over the samples).

    Attributes:
        true_rms, true_max: every surface sample to the face.
        interior_rms: the surface samples off the patch edge.
        edge_rms, edge_max: true edge samples to the face's boundary curves (3-D distance).
        edge_normal_rms: the part of that offset along the true surface normal.
        edge_inplane_rms: the part within the true tangent plane.
    """

    true_rms: float
    true_max: float
    interior_rms: float
    edge_rms: float
    edge_max: float
    edge_normal_rms: float
    edge_inplane_rms: float


def true_deviation(fit, plate, *, grid: int = 41) -> TrueDeviation:
    """Deviation of a fitted face from the true surface and edge of ``plate``.

    Args:
        fit: a :class:`plate_recon.fitting.SurfaceFit` in the plate's coordinates (e.g.
            ``fit_labelled(plate)`` or ``reconstruct(plate.points).world_surface()``).
        plate: a :class:`plate_recon.lab.synthetic.LabelledPlate` with its true ``surface``
            (uv in [0, 1]^2 -> mm).
        grid: samples per direction of the true patch (``grid >= 3``).

    Raises:
        InputError: the plate has no true surface.
        ValueError: ``grid < 3``.
    """
    if grid < 3:
        raise ValueError(f"grid must be >= 3, got {grid}")
    samples = true_patch_samples(plate, grid)
    dev = np.abs(surface_distances(fit, samples)[0]).reshape(grid, grid)

    # The patch outline, each grid sample once (every edge from its first corner).
    t_edge = np.linspace(0.0, 1.0, grid)[:-1]
    uv_edge = np.vstack([edge_uv(e, t_edge) for e in range(4)])
    edge_pts = np.asarray(plate.surface(uv_edge), dtype=float)
    t = np.linspace(0.0, 1.0, CURVE_SAMPLES)
    z, o = np.zeros_like(t), np.ones_like(t)
    curves = [fit.evaluate(np.stack(c, 1)) for c in ((t, z), (o, t), (t, o), (z, t))]
    offsets = np.stack([polyline_offsets(edge_pts, c) for c in curves])       # (4, m, 3)
    nearest = np.argmin(np.sum(offsets ** 2, -1), axis=0)
    off = offsets[nearest, np.arange(edge_pts.shape[0])]
    n_true = surface_normals(plate.surface, uv_edge)
    n_true /= np.linalg.norm(n_true, axis=1, keepdims=True)
    return deviation_summary(dev, off, n_true)


def deviation_summary(dev: np.ndarray, off: np.ndarray, n_true: np.ndarray) -> TrueDeviation:
    """:class:`TrueDeviation` from the ``(grid, grid)`` surface-sample distances ``dev``, the
    ``(m, 3)`` offsets ``off`` of the true edge samples to the face's edge and the true unit
    normals ``(m, 3)`` there (mm): the one summary of :func:`true_deviation` and of
    :func:`plate_recon.lab.peer.face_true_deviation`."""
    normal = np.einsum("ij,ij->i", off, n_true)
    dist = np.linalg.norm(off, axis=1)
    inplane = np.sqrt(np.maximum(dist ** 2 - normal ** 2, 0.0))

    def rms(a: np.ndarray) -> float:
        return float(np.sqrt(np.mean(np.square(a))))

    return TrueDeviation(true_rms=rms(dev), true_max=float(dev.max()),
                         interior_rms=rms(dev[1:-1, 1:-1]), edge_rms=rms(dist),
                         edge_max=float(dist.max()), edge_normal_rms=rms(normal),
                         edge_inplane_rms=rms(inplane))


def edge_inplane_floor(plate, *, samples: int = 41) -> float:
    """Smallest RMS in-plane edge error, per mm of noise, of any unbiased edge estimate.

    Suppose each true edge were known exactly but for an in-plane offset and a rotation
    (two unknowns an edge, far fewer than a real edge has) and each boundary point carried
    independent noise of 1 mm across the edge. The best linear unbiased estimate is then
    the least-squares line through the points' offsets (Gauss-Markov; with Gaussian noise
    no unbiased estimate does better, Cramer-Rao), whose variance at chord parameter ``s``
    is the leverage ``1/k + (s - mean t)^2 / sum (t_i - mean t)^2`` of the edge's ``k``
    points at chord parameters ``t_i``. The floor is the RMS over ``samples`` uniform
    parameters of every edge; multiply by the noise sigma (mm). A real estimate, which
    must also find the edge's shape, has more unknowns and cannot reach it.

    Args:
        plate: anything with ``points`` ``(n, 3)``, ``loop`` and ``corners``
            (:class:`plate_recon.lab.synthetic.LabelledPlate`).
        samples: parameters per edge at which the variance is averaged.

    Raises:
        InputError: the plate has no boundary loop or corners.
    """
    if getattr(plate, "loop", None) is None or getattr(plate, "corners", None) is None:
        raise InputError(f"plate {getattr(plate, 'name', '?')!r} has no boundary loop")
    s = np.linspace(0.0, 1.0, samples)
    pts = np.asarray(plate.points, dtype=float)
    lev = []
    for chain in labelled_chains(plate.loop, plate.corners):
        t = chord_length_params(pts[chain])
        lev.append(1.0 / t.size + (s - t.mean()) ** 2 / np.sum((t - t.mean()) ** 2))
    return float(np.sqrt(np.mean(np.concatenate(lev))))


# ---------------------------------------------------------------- faces of any outline (issue 12)


@dataclass(frozen=True)
class FaceTruth:
    """What a plate of any outline truly is, as dense samples (mm).

    Attributes:
        surface_points: ``(m, 3)`` samples of the true surface inside the plate (off its holes).
        outline: ``(k, 3)`` the true outline, a closed polyline (first point not repeated).
        holes: each true hole's rim, a closed polyline.
        area_mm2: the true plate's area.
    """

    surface_points: np.ndarray
    outline: np.ndarray
    holes: tuple[np.ndarray, ...]
    area_mm2: float


@dataclass(frozen=True)
class FaceDeviation:
    """Deviation of one fitted face (trimmed or four-sided) from the true plate (mm, RMS).

    Attributes:
        true_rms, true_max: the true surface samples to the fitted surface.
        edge_rms, edge_max: true outline samples to the face's outline (3-D).
        hole_edge_rms: true hole rim samples to the face's hole loops (nan without holes).
        area_error: (face area - true area) / true area.
        holes_open: every sample deep inside a true hole (its rim shrunk to 60 % about its
            centre on the surface) lies outside the face (True without holes).
        valid: BRepCheck valid, one outer wire and one inner wire per true hole.
    """

    true_rms: float
    true_max: float
    edge_rms: float
    edge_max: float
    hole_edge_rms: float
    area_error: float
    holes_open: bool
    valid: bool


def _closed(line: np.ndarray) -> np.ndarray:
    return np.vstack([line, line[:1]])


def face_loops(fit) -> list[np.ndarray]:
    """The loops of a fitted face as closed 3-D polylines (first point not repeated): a
    trimmed fit's outline and holes, or a four-sided fit's four boundary iso-curves."""
    from plate_recon.fitting import TrimmedSurfaceFit, trimmed_outline
    from plate_recon.fitting.trimmed import face_edge_curves

    if isinstance(fit, TrimmedSurfaceFit):
        return trimmed_outline(fit)
    return [np.vstack([edge[:-1] for edge in face_edge_curves(fit, CURVE_SAMPLES)])]


def face_deviation(fit, face, truth: FaceTruth) -> FaceDeviation:
    """Compare a fitted face (``fit`` and its OCCT ``face``, same coordinates) with the truth."""
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.BRepClass import BRepClass_FaceClassifier
    from OCP.BRepGProp import BRepGProp
    from OCP.gp import gp_Pnt2d
    from OCP.GProp import GProp_GProps
    from OCP.TopAbs import TopAbs_OUT

    from plate_recon.fitting.occ_trimmed import wire_counts

    dev = np.abs(surface_distances(fit, truth.surface_points)[0])
    loops = face_loops(fit)
    edge = np.linalg.norm(polyline_offsets(truth.outline, _closed(loops[0])), axis=1)
    hole_err = []
    open_ = True
    for h in truth.holes:
        near = [np.linalg.norm(polyline_offsets(h, _closed(lp)), axis=1) for lp in loops[1:]]
        hole_err.append(np.min(near, axis=0) if near else
                        np.linalg.norm(polyline_offsets(h, _closed(loops[0])), axis=1))
        _, uv = surface_distances(fit, h)
        centre = uv.mean(axis=0)
        inner = centre + 0.6 * (uv - centre)
        g = np.linspace(0.0, 1.0, 5)[1:-1]
        deep = np.vstack([inner, centre[None]] + [centre + f * (inner - centre) for f in g])
        states = [BRepClass_FaceClassifier(face, gp_Pnt2d(float(u), float(v)), 1e-7).State()
                  for u, v in deep]
        open_ &= all(s == TopAbs_OUT for s in states)
    props = GProp_GProps()
    BRepGProp.SurfaceProperties_s(face, props)
    valid = BRepCheck_Analyzer(face).IsValid() and wire_counts(face) == (1, len(truth.holes))

    def rms(a: np.ndarray) -> float:
        return float(np.sqrt(np.mean(np.square(a))))

    return FaceDeviation(true_rms=rms(dev), true_max=float(dev.max()), edge_rms=rms(edge),
                         edge_max=float(edge.max()),
                         hole_edge_rms=rms(np.concatenate(hole_err)) if hole_err else float("nan"),
                         area_error=float(props.Mass() / truth.area_mm2 - 1.0),
                         holes_open=bool(open_), valid=bool(valid))
