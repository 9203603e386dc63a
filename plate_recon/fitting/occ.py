"""Step 6a: the fitted surface as OCCT geometry (``Geom_BSplineSurface``) and a checked face."""

from __future__ import annotations

import numpy as np

from plate_recon.errors import FitError

from .surface import SurfaceFit


def _knots_mults(knots: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distinct knots and their multiplicities from a full knot vector."""
    distinct, counts = np.unique(np.asarray(knots, dtype=float), return_counts=True)
    return distinct, counts


def _occ_arrays():
    """OCCT array classes on both OCP 7.9 (``TColgp``/``TColStd`` names) and OCP 8.0
    (``OCP.collections``, where the TCol typedefs are gone)."""
    try:
        from OCP.TColgp import TColgp_Array2OfPnt
        from OCP.TColStd import TColStd_Array1OfInteger, TColStd_Array1OfReal
    except ImportError:
        from OCP.collections import Array1_double as TColStd_Array1OfReal
        from OCP.collections import Array1_int as TColStd_Array1OfInteger
        from OCP.collections import Array2_gp_Pnt as TColgp_Array2OfPnt
    return TColgp_Array2OfPnt, TColStd_Array1OfReal, TColStd_Array1OfInteger


def occ_surface(fit: SurfaceFit):
    """The fit as an OCCT ``Geom_BSplineSurface`` (degree 3 x 3, poles in mm, knots with
    multiplicities, non-rational).

    Raises:
        FitError: when OCCT rejects the data.
    """
    from OCP.Geom import Geom_BSplineSurface
    from OCP.gp import gp_Pnt

    TColgp_Array2OfPnt, TColStd_Array1OfReal, TColStd_Array1OfInteger = _occ_arrays()
    poles = np.asarray(fit.poles, dtype=float)
    nu, nv, _ = poles.shape
    arr = TColgp_Array2OfPnt(1, nu, 1, nv)
    for i in range(nu):
        for j in range(nv):
            x, y, z = poles[i, j]
            arr.SetValue(i + 1, j + 1, gp_Pnt(float(x), float(y), float(z)))

    def occ_knots(knots: np.ndarray):
        k, mult = _knots_mults(knots)
        ka = TColStd_Array1OfReal(1, k.size)
        ma = TColStd_Array1OfInteger(1, k.size)
        for idx, (kk, mm) in enumerate(zip(k, mult, strict=True), start=1):
            ka.SetValue(idx, float(kk))
            ma.SetValue(idx, int(mm))
        return ka, ma

    ku, mu = occ_knots(fit.knots_u)
    kv, mv = occ_knots(fit.knots_v)
    try:
        return Geom_BSplineSurface(arr, ku, kv, mu, mv, fit.degree, fit.degree)
    except Exception as exc:  # OCCT raises Standard_ConstructionError subclasses
        raise FitError(f"OCCT rejected the B-spline surface: {exc}") from exc


def occ_face(fit: SurfaceFit, *, tolerance: float = 1e-6):
    """A ``TopoDS_Face`` on the fitted surface bounded by its natural [0,1]^2 limits (a
    :class:`~.trimmed.TrimmedSurfaceFit` gets its trimmed face,
    :func:`~.occ_trimmed.occ_trimmed_face`).

    Args:
        fit: the fitted surface.
        tolerance: degenerate-edge tolerance passed to ``BRepBuilderAPI_MakeFace``, mm.

    Raises:
        FitError: when the face cannot be built or ``BRepCheck_Analyzer`` finds it invalid.
    """
    from .trimmed import TrimmedSurfaceFit

    if isinstance(fit, TrimmedSurfaceFit):
        from .occ_trimmed import occ_trimmed_face

        return occ_trimmed_face(fit)
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
    from OCP.BRepCheck import BRepCheck_Analyzer

    surface = occ_surface(fit)
    try:
        maker = BRepBuilderAPI_MakeFace(surface, tolerance)
    except Exception as exc:
        raise FitError(f"OCCT could not build a face on the fitted surface: {exc}") from exc
    if not maker.IsDone():
        raise FitError(f"BRepBuilderAPI_MakeFace failed (error {maker.Error()})")
    face = maker.Face()
    if not BRepCheck_Analyzer(face).IsValid():
        raise FitError("the face built on the fitted surface is not valid (BRepCheck_Analyzer)")
    return face
