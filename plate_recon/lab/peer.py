"""The make_surface peer: the face a build123d user gets in two lines from the same chains and
points, and its deviation from a plate's true surface measured like ours (issue 10).

``Face.make_surface(Wire(four splines through the boundary chains), interior points)`` is
OCCT plate filling (``BRepOffsetAPI_MakeFilling``: a thin-plate surface through the edges and
points, approximated by a B-spline, trimmed by the edges). :func:`peer_face` builds it;
:func:`face_true_deviation` measures any OCCT face against a plate's true surface with the
sample grid, split and edge offsets of :func:`plate_recon.lab.truth.true_deviation`, so the
peer's numbers and ours are the same metric (checked against each other in the tests).

Lengths in mm.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial import cKDTree

from plate_recon.errors import FitError, InputError
from plate_recon.lab.hulls import true_patch_samples
from plate_recon.lab.labelled import labelled_chains
from plate_recon.lab.synthetic import edge_uv, surface_normals
from plate_recon.lab.truth import CURVE_SAMPLES, TrueDeviation, deviation_summary, polyline_offsets

__all__ = ["face_sample_distances", "face_true_deviation", "labelled_peer_face", "peer_face"]


def peer_face(chains_xyz: Sequence[np.ndarray], interior: np.ndarray):
    """build123d's ``Face.make_surface`` through four interpolating splines and the points.

    Args:
        chains_xyz: four ``(k_i, 3)`` float mm boundary chains in loop order, each from its
            corner to the next one inclusive (as ``BoundaryChains.chains``).
        interior: ``(n, 3)`` float mm interior points (may be empty).

    Returns:
        the ``TopoDS_Face`` (mm).

    Raises:
        FitError: OCCT could not build a valid face (the message says why).
    """
    from build123d import Edge, Face, Wire

    chains = [np.asarray(c, dtype=float) for c in chains_xyz]
    if len(chains) != 4:
        raise FitError(f"the peer needs 4 boundary chains, got {len(chains)}")
    for i in range(4):       # consecutive chains share their corner exactly (as our fit)
        corner = 0.5 * (chains[i][-1] + chains[(i + 1) % 4][0])
        chains[i][-1] = chains[(i + 1) % 4][0] = corner
    try:
        edges = [Edge.make_spline([tuple(map(float, p)) for p in c]) for c in chains]
        points = [tuple(map(float, p)) for p in np.asarray(interior, float).reshape(-1, 3)]
        face = Face.make_surface(Wire(edges), points or None)
    except (RuntimeError, ValueError) as exc:
        raise FitError(f"make_surface failed: {exc}") from exc
    return face.wrapped


def labelled_peer_face(plate):
    """:func:`peer_face` of a labelled plate's true boundary chains and interior points."""
    if getattr(plate, "loop", None) is None or getattr(plate, "corners", None) is None:
        raise FitError("the peer needs a plate with a boundary loop and corners")
    pts = np.asarray(plate.points, dtype=float)
    chains = labelled_chains(plate.loop, plate.corners)
    on_loop = np.zeros(len(pts), dtype=bool)
    on_loop[np.concatenate(chains)] = True
    return peer_face([pts[c] for c in chains], pts[~on_loop])


def _face_distances(face, points: np.ndarray, boundary: list[np.ndarray]) -> np.ndarray:
    """``(m,)`` distances of points to a trimmed face: to the nearest point of its surface
    where that foot point lies inside the face, else to the nearest point of its boundary
    polylines (as :func:`plate_recon.fitting.surface_distances` counts a sample beyond the
    edge)."""
    from OCP.BRep import BRep_Tool
    from OCP.GeomAPI import GeomAPI_ProjectPointOnSurf
    from OCP.gp import gp_Pnt, gp_Pnt2d
    from OCP.IntTools import IntTools_FClass2d
    from OCP.TopAbs import TopAbs_OUT

    surface = BRep_Tool.Surface_s(face)
    u0, u1, v0, v1 = surface.Bounds()
    classifier = IntTools_FClass2d(face, 1e-7)
    projector = GeomAPI_ProjectPointOnSurf()
    projector.Init(surface, u0, u1, v0, v1)
    out = np.full(len(points), np.inf)
    for k, p in enumerate(points):
        projector.Perform(gp_Pnt(*map(float, p)))
        if projector.NbPoints() > 0:
            u, v = projector.LowerDistanceParameters()
            if classifier.Perform(gp_Pnt2d(u, v)) != TopAbs_OUT:
                out[k] = float(projector.LowerDistance())
    # The face's nearest point may be on its edge even where the surface has a foot point
    # inside (a farther extremum): the edge distance wherever it can be smaller. A polyline
    # is within half its longest segment of its nearest vertex.
    verts = np.vstack(boundary)
    half = 0.5 * max(float(np.linalg.norm(np.diff(b, axis=0), axis=1).max()) for b in boundary)
    near = cKDTree(verts).query(points)[0] - half < out
    if near.any():
        edge = np.min([np.linalg.norm(polyline_offsets(points[near], b), axis=1)
                       for b in boundary], axis=0)
        out[near] = np.minimum(out[near], edge)
    return out


def _boundary_polylines(face) -> list[np.ndarray]:
    """Each edge of the face's outer wire sampled at ``CURVE_SAMPLES`` parameters (mm)."""
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    lines = []
    explorer = TopExp_Explorer(face, TopAbs_EDGE)
    while explorer.More():
        curve = BRepAdaptor_Curve(TopoDS.Edge(explorer.Current()))
        t = np.linspace(curve.FirstParameter(), curve.LastParameter(), CURVE_SAMPLES)
        lines.append(np.array([[c.X(), c.Y(), c.Z()] for c in map(curve.Value, t)]))
        explorer.Next()
    if not lines:
        raise FitError("the face has no edges")
    return lines


def face_sample_distances(face, samples: np.ndarray) -> np.ndarray:
    """``(m,)`` distances (mm) of points ``(m, 3)`` (e.g. true-surface samples) to an OCCT
    face, as :func:`face_true_deviation` measures them."""
    pts = np.asarray(samples, dtype=float).reshape(-1, 3)
    return _face_distances(face, pts, _boundary_polylines(face))


def face_true_deviation(face, plate, *, grid: int = 41) -> TrueDeviation:
    """Deviation of an OCCT face from the true surface and edge of ``plate``, as
    :func:`plate_recon.lab.truth.true_deviation` measures a SurfaceFit: the same
    ``grid x grid`` true samples, each one's distance to the face (beyond the face's edge:
    to the edge), and each true edge sample's offset to the face's boundary edges, split
    along the true normal and within the tangent plane.

    Raises:
        InputError: the plate has no true surface.
        ValueError: ``grid < 3``.
    """
    if grid < 3:
        raise ValueError(f"grid must be >= 3, got {grid}")
    if plate.surface is None:
        raise InputError(f"plate {plate.name!r} has no true surface")
    boundary = _boundary_polylines(face)
    samples = true_patch_samples(plate, grid)
    dev = _face_distances(face, samples, boundary).reshape(grid, grid)
    t_edge = np.linspace(0.0, 1.0, grid)[:-1]
    uv_edge = np.vstack([edge_uv(e, t_edge) for e in range(4)])
    edge_pts = np.asarray(plate.surface(uv_edge), dtype=float)
    offsets = np.stack([polyline_offsets(edge_pts, b) for b in boundary])
    nearest = np.argmin(np.sum(offsets ** 2, -1), axis=0)
    off = offsets[nearest, np.arange(edge_pts.shape[0])]
    n_true = surface_normals(plate.surface, uv_edge)
    n_true /= np.linalg.norm(n_true, axis=1, keepdims=True)
    return deviation_summary(dev, off, n_true)
