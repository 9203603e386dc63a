"""Hand faces to build123d or cadquery.

Both libraries are imported lazily: the default environment has build123d (OCP 8.0), a
separate one may have cadquery (OCP 7.9, see docs/cadquery.md); they cannot share one.
"""

from __future__ import annotations

from plate_recon.errors import PlateReconError

from .writers import as_shape, topods_cast

__all__ = ["to_build123d", "to_cadquery"]


def _face(face):
    """The ``TopoDS_Face`` of a face-like object (see :func:`cad_export.as_shape`)."""
    from OCP.TopAbs import TopAbs_FACE

    shape = as_shape(face)
    if shape.ShapeType() != TopAbs_FACE:
        raise PlateReconError(f"expected a single face, got a shape of type {shape.ShapeType()}")
    return topods_cast(shape, "Face")


def to_build123d(face):
    """A ``build123d.Face`` wrapping the face (shares the OCCT face, no copy).

    Args:
        face: a ``TopoDS_Face``, an object with ``.occ_face()`` or a face with ``.wrapped``.

    Raises:
        PlateReconError: build123d is not installed, or ``face`` is not a single face.
    """
    try:
        import build123d
    except ImportError as exc:
        raise PlateReconError(
            "build123d is not installed: pip install 'build123d==0.13.*' "
            "(it cannot share an environment with cadquery, see docs/cadquery.md)") from exc
    return build123d.Face(_face(face))


def to_cadquery(face):
    """A ``cadquery.Face`` wrapping the face (shares the OCCT face, no copy).

    Args:
        face: a ``TopoDS_Face``, an object with ``.occ_face()`` or a face with ``.wrapped``.

    Raises:
        PlateReconError: cadquery is not installed, or ``face`` is not a single face.
    """
    try:
        import cadquery
    except ImportError as exc:
        raise PlateReconError(
            "cadquery is not installed. It needs cadquery-ocp 7.9 while build123d 0.13 needs "
            "cadquery-ocp-novtk 8.0, so install it in a separate environment: "
            "pip install torch==2.13.0 'cadquery==2.8.*' numpy scipy && "
            "pip install --no-deps plate-recon (see docs/cadquery.md and .ci/check-cadquery)"
        ) from exc
    return cadquery.Face(_face(face))
