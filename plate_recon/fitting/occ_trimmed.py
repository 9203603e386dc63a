"""Step 6a for trimmed plates: the trimmed fit as a checked OCCT face.

The surface is the fit's ``Geom_BSplineSurface`` (:func:`plate_recon.fitting.occ.occ_surface`);
every trim curve is a ``Geom2d_BSplineCurve`` in its parameter space (open and clamped for an
outline edge, periodic for a hole); the edges are built on the surface from those pcurves with
shared corner vertices, their 3-D curves ``S(c(t))`` approximated by OCCT within
``tolerance`` (``BRepLib.BuildCurves3d``) and made same-parameter. The outline is the outer wire
(counter-clockwise in uv), each hole an inner wire (clockwise), so the face lies on the left
of its wires with the surface's own normal. Only OCP calls found in both OCP 7.9 (cadquery) and
8.0 (build123d) are used.
"""

from __future__ import annotations

import numpy as np

from plate_recon.errors import FitError

from .occ import _knots_mults, _occ_arrays, occ_surface
from .pcurves import PCurve
from .trimmed import TrimmedSurfaceFit

#: Tolerance (mm) of the 3-D edge curves approximating ``S(c(t))`` and of the same-parameter
#: fit: far below a plate's measurement error, well above OCCT's 1e-7 mm confusion.
EDGE_TOLERANCE_MM = 1e-4


def _pnt2d_array(uv: np.ndarray):
    try:
        from OCP.TColgp import TColgp_Array1OfPnt2d as Array1OfPnt2d
    except ImportError:
        from OCP.collections import Array1_gp_Pnt2d as Array1OfPnt2d
    from OCP.gp import gp_Pnt2d

    arr = Array1OfPnt2d(1, len(uv))
    for i, (u, v) in enumerate(np.asarray(uv, dtype=float), start=1):
        arr.SetValue(i, gp_Pnt2d(float(u), float(v)))
    return arr


def occ_pcurve(curve: PCurve):
    """A :class:`~.pcurves.PCurve` as an OCCT ``Geom2d_BSplineCurve`` on [0, 1] with the same
    parametrisation (a closed curve as a periodic one).

    Raises:
        FitError: when OCCT rejects the data.
    """
    from OCP.Geom2d import Geom2d_BSplineCurve

    _, real_array, int_array = _occ_arrays()
    if curve.closed:
        # OCCT's periodic cubic with uniform simple knots uses poles i .. i+3 (mod m) on span
        # i, as periodic_basis does (checked in tests/test_trimmed.py).
        m = curve.n_ctrl
        poles = curve.control_points
        knots, mults = np.linspace(0.0, 1.0, m + 1), np.ones(m + 1, dtype=int)
    else:
        poles = curve.control_points
        knots, mults = _knots_mults(curve.knots)
    ka, ma = real_array(1, knots.size), int_array(1, knots.size)
    for i, (k, mult) in enumerate(zip(knots, mults, strict=True), start=1):
        ka.SetValue(i, float(k))
        ma.SetValue(i, int(mult))
    try:
        return Geom2d_BSplineCurve(_pnt2d_array(poles), ka, ma, curve.degree, bool(curve.closed))
    except Exception as exc:  # Standard_ConstructionError
        raise FitError(f"OCCT rejected a trim curve: {exc}") from exc


def _edge(maker, what: str):
    if not maker.IsDone():
        raise FitError(f"BRepBuilderAPI_MakeEdge failed for {what} (error {maker.Error()})")
    return maker.Edge()


def _wire(edges, what: str):
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeWire

    maker = BRepBuilderAPI_MakeWire()
    for e in edges:
        maker.Add(e)
        if not maker.IsDone():
            raise FitError(f"BRepBuilderAPI_MakeWire failed for {what} (error {maker.Error()})")
    return maker.Wire()


def wire_counts(face) -> tuple[int, int]:
    """``(outer wires, inner wires)`` of a face (the outer one by ``BRepTools.OuterWire``)."""
    from OCP.BRepTools import BRepTools
    from OCP.TopAbs import TopAbs_WIRE
    from OCP.TopExp import TopExp_Explorer

    n = 0
    explorer = TopExp_Explorer(face, TopAbs_WIRE)
    while explorer.More():
        n += 1
        explorer.Next()
    outer_fn = getattr(BRepTools, "OuterWire_s", None) or BRepTools.OuterWire
    has_outer = not outer_fn(face).IsNull()
    return int(has_outer), n - int(has_outer)


def check_face(face, *, holes: int | None = None) -> None:
    """Raise :class:`FitError` unless ``BRepCheck_Analyzer`` finds ``face`` valid (and, with
    ``holes``, it has one outer wire and ``holes`` inner wires)."""
    from OCP.BRepCheck import BRepCheck_Analyzer

    if not BRepCheck_Analyzer(face).IsValid():
        raise FitError("the trimmed face is not valid (BRepCheck_Analyzer)")
    if holes is not None:
        outer, inner = wire_counts(face)
        if (outer, inner) != (1, holes):
            raise FitError(f"the trimmed face has {outer} outer and {inner} inner wires, "
                           f"expected 1 and {holes}")


def occ_trimmed_face(fit: TrimmedSurfaceFit, *, tolerance: float = EDGE_TOLERANCE_MM):
    """The trimmed fit as a valid OCCT ``TopoDS_Face``: one outer wire, one inner wire a hole.

    Args:
        fit: the fitted surface with its trim curves.
        tolerance: of the 3-D edge curves and the same-parameter fit, mm.

    Raises:
        FitError: when OCCT rejects a curve, an edge, a wire or the face, a 3-D curve cannot be
            built, or ``BRepCheck_Analyzer`` finds the face invalid; never returns None.
    """
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakeVertex
    from OCP.BRepLib import BRepLib
    from OCP.gp import gp_Pnt

    surface = occ_surface(fit)
    corner_uv = np.array([c.evaluate(np.zeros(1))[0] for c in fit.outer])
    corner_xyz = fit.evaluate(corner_uv)
    vertices = []
    for p in corner_xyz:
        vm = BRepBuilderAPI_MakeVertex(gp_Pnt(*(float(c) for c in p)))
        if not vm.IsDone():
            raise FitError("BRepBuilderAPI_MakeVertex failed for a corner")
        vertices.append(vm.Vertex())
    n = len(fit.outer)
    outer_edges = []
    for i, curve in enumerate(fit.outer):
        try:
            maker = BRepBuilderAPI_MakeEdge(occ_pcurve(curve), surface, vertices[i],
                                            vertices[(i + 1) % n], 0.0, 1.0)
        except Exception as exc:
            raise FitError(f"OCCT could not build outline edge {i}: {exc}") from exc
        outer_edges.append(_edge(maker, f"outline edge {i}"))
    outer = _wire(outer_edges, "the outline")
    inner = []
    for j, curve in enumerate(fit.holes):
        try:
            maker = BRepBuilderAPI_MakeEdge(occ_pcurve(curve), surface, 0.0, 1.0)
        except Exception as exc:
            raise FitError(f"OCCT could not build the edge of hole {j}: {exc}") from exc
        inner.append(_wire([_edge(maker, f"hole {j}")], f"hole {j}"))
    try:
        face_maker = BRepBuilderAPI_MakeFace(surface, outer, True)
        if not face_maker.IsDone():
            raise FitError(f"BRepBuilderAPI_MakeFace failed (error {face_maker.Error()})")
        for wire in inner:
            face_maker.Add(wire)
            if not face_maker.IsDone():
                raise FitError(f"BRepBuilderAPI_MakeFace could not add a hole (error "
                               f"{face_maker.Error()})")
        face = face_maker.Face()
    except FitError:
        raise
    except Exception as exc:
        raise FitError(f"OCCT could not build the trimmed face: {exc}") from exc
    if not BRepLib.BuildCurves3d_s(face, tolerance):
        raise FitError("OCCT could not build the 3-D curves of the trim edges")
    BRepLib.SameParameter_s(face, tolerance)
    check_face(face, holes=len(fit.holes))
    return face
