"""STEP and IGES writing and reading of B-spline faces, in millimetres.

Only OCP is imported (never build123d or cadquery), so the package works in an environment
that has cadquery's OCP 7.9 as well as in the default one with build123d's OCP 8.0; the few
OCP names that differ between the two are looked up by :func:`topods_cast`.

Unit handling: OCCT converts lengths between the file unit and its session unit
("xstep.cascade.unit"). Writers here set the file unit to MM ("write.step.unit",
``IGESControl_Writer("MM", ...)`` / "write.iges.unit") and the session unit to MM, and readers
set the session unit (``SetSystemLengthUnit(1.0)`` on STEP, "xstep.cascade.unit" for both) to
MM before reading, so coordinates come back as written whatever the file's own unit. Every
static changed is restored afterwards, because Interface_Static is process-wide state.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterable, Iterator
from pathlib import Path

from plate_recon.errors import ExportError
from plate_recon.io import atomic_write

__all__ = ["SCHEMAS", "as_shape", "read_faces", "write_iges", "write_step"]

#: STEP schema names accepted by :func:`write_step` -> OCCT's "write.step.schema" value.
SCHEMAS = {"AP203": "AP203", "AP214": "AP214IS", "AP242": "AP242DIS"}


# ------------------------------------------------------------------------ OCP helpers


def topods_cast(shape, kind: str):
    """``TopoDS.Face(shape)`` on OCP 8.0, ``TopoDS.Face_s(shape)`` on OCP 7.9."""
    from OCP.TopoDS import TopoDS

    fn = getattr(TopoDS, f"{kind}_s", None) or getattr(TopoDS, kind)
    return fn(shape)


@contextlib.contextmanager
def _statics(values: dict[str, str | int]) -> Iterator[None]:
    """Set Interface_Static values for the duration of a block, then restore them."""
    from OCP.Interface import Interface_Static

    old: dict[str, str] = {}
    try:
        for key, value in values.items():
            old[key] = Interface_Static.CVal_s(key)
            ok = (Interface_Static.SetIVal_s(key, value) if isinstance(value, int)
                  else Interface_Static.SetCVal_s(key, value))
            if not ok:
                raise ExportError(f"OCCT rejected the setting {key} = {value!r}")
        yield
    finally:
        for key, value in old.items():
            if value:
                Interface_Static.SetCVal_s(key, value)


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Silence OCCT's transfer statistics on stdout (only failures are still printed)."""
    from OCP.Message import Message, Message_Gravity

    printers = list(Message.DefaultMessenger_s().Printers())
    levels = [p.GetTraceLevel() for p in printers]
    try:
        for p in printers:
            p.SetTraceLevel(Message_Gravity.Message_Fail)
        yield
    finally:
        for p, level in zip(printers, levels, strict=True):
            p.SetTraceLevel(level)


def _init_controllers() -> None:
    """Register the STEP and IGES controllers (defines their Interface_Static keys)."""
    from OCP.IGESControl import IGESControl_Controller
    from OCP.STEPControl import STEPControl_Controller

    STEPControl_Controller.Init_s()
    IGESControl_Controller.Init_s()


# ------------------------------------------------------------------------- shapes


def _one_shape(obj):
    from OCP.TopoDS import TopoDS_Shape

    if isinstance(obj, TopoDS_Shape):
        shape = obj
    elif hasattr(obj, "occ_face") and callable(obj.occ_face):
        shape = obj.occ_face()          # plate_recon.pipeline.ReconstructionResult
    elif hasattr(obj, "wrapped"):
        shape = obj.wrapped             # build123d / cadquery Face
    else:
        raise ExportError(f"cannot export {type(obj).__name__}: expected an object with "
                          ".occ_face(), a TopoDS_Shape, or a build123d/cadquery shape")
    if not isinstance(shape, TopoDS_Shape) or shape.IsNull():
        raise ExportError(f"cannot export {type(obj).__name__}: it holds no OCCT shape")
    return shape


def as_shape(shapes):
    """One ``TopoDS_Shape`` from what the writers accept.

    Args:
        shapes: an object with ``.occ_face()``, a ``TopoDS_Shape``, a build123d/cadquery shape
            (``.wrapped``), or a non-empty sequence of those (-> a ``TopoDS_Compound``).

    Raises:
        ExportError: for anything else, an empty sequence or a null shape.
    """
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Compound, TopoDS_Shape

    if isinstance(shapes, TopoDS_Shape) or hasattr(shapes, "occ_face") \
            or hasattr(shapes, "wrapped"):
        return _one_shape(shapes)
    if isinstance(shapes, (str, bytes)) or not isinstance(shapes, Iterable):
        raise ExportError(f"cannot export {type(shapes).__name__}")
    items = [_one_shape(s) for s in shapes]
    if not items:
        raise ExportError("nothing to export: empty sequence of shapes")
    if len(items) == 1:
        return items[0]
    compound = TopoDS_Compound()
    builder = BRep_Builder()
    builder.MakeCompound(compound)
    for s in items:
        builder.Add(compound, s)
    return compound


# ------------------------------------------------------------------------ writing


def _atomic_write(path: str | os.PathLike, write) -> Path:
    """Call ``write(tmp_path)`` on a temporary file beside ``path``, then rename it.

    Missing folders are created. On any failure the temporary file is removed and the target
    is left as it was (:func:`plate_recon.io.atomic_write`).
    """
    target = Path(path)
    if target.is_dir():
        raise ExportError(f"cannot write {target}: it is a directory")
    try:
        with atomic_write(target) as tmp:
            write(str(tmp))
            if tmp.stat().st_size == 0:
                raise ExportError(f"OCCT wrote an empty file for {target}")
    except OSError as exc:
        raise ExportError(f"cannot write {target}: {exc.strerror or exc}") from exc
    return target


def write_step(shapes, path: str | os.PathLike, *, schema: str = "AP214") -> Path:
    """Write faces to a STEP file in millimetres, atomically.

    Args:
        shapes: see :func:`as_shape` (several faces go into one file as a compound).
        path: target file; its folder must exist.
        schema: "AP214" (default), "AP242" or "AP203".

    Returns:
        the path written.

    Raises:
        ExportError: unknown schema, unusable shapes, a failed transfer/write, or an
            unwritable path; no file (nor temporary file) is left behind then.
    """
    from OCP.IFSelect import IFSelect_ReturnStatus
    from OCP.STEPControl import STEPControl_StepModelType, STEPControl_Writer

    key = schema.upper()
    if key not in SCHEMAS:
        raise ExportError(f"unknown STEP schema {schema!r}; use one of {sorted(SCHEMAS)}")
    shape = as_shape(shapes)
    _init_controllers()

    def write(tmp: str) -> None:
        settings = {"write.step.schema": SCHEMAS[key], "write.step.unit": "MM",
                    "xstep.cascade.unit": "MM"}
        with _statics(settings), _quiet():
            writer = STEPControl_Writer()
            status = writer.Transfer(shape, STEPControl_StepModelType.STEPControl_AsIs)
            if status != IFSelect_ReturnStatus.IFSelect_RetDone:
                raise ExportError(f"STEP transfer failed ({status})")
            status = writer.Write(tmp)
            if status != IFSelect_ReturnStatus.IFSelect_RetDone:
                raise ExportError(f"STEP write to {path} failed ({status})")

    return _atomic_write(path, write)


def write_iges(shapes, path: str | os.PathLike) -> Path:
    """Write faces to an IGES 5.3 file in millimetres, atomically.

    Faces are written in OCCT's "Faces" mode: each face is a trimmed surface (entity 144)
    on a rational B-spline surface (entity 128), the form most CAD systems read.

    Args:
        shapes: see :func:`as_shape`.
        path: target file; its folder must exist.

    Returns:
        the path written.

    Raises:
        ExportError: unusable shapes, a failed transfer/write or an unwritable path.
    """
    from OCP.IGESControl import IGESControl_Writer

    shape = as_shape(shapes)
    _init_controllers()

    def write(tmp: str) -> None:
        settings = {"write.iges.unit": "MM", "write.iges.brep.mode": 0,
                    "xstep.cascade.unit": "MM"}
        with _statics(settings), _quiet():
            writer = IGESControl_Writer("MM", 0)
            if not writer.AddShape(shape):
                raise ExportError("IGES transfer failed (AddShape returned False)")
            writer.ComputeModel()
            if not writer.Write(tmp):
                raise ExportError(f"IGES write to {path} failed")

    return _atomic_write(path, write)


# ------------------------------------------------------------------------ reading


def read_faces(path: str | os.PathLike) -> list:
    """Faces of a STEP or IGES file, coordinates in millimetres.

    The format is chosen by the extension (.stp/.step, .igs/.iges) or, failing that, by
    the file's first line.

    Returns:
        list of ``TopoDS_Face`` in file order.

    Raises:
        ExportError: missing/unreadable file, unknown format, failed transfer, or no face.
    """
    from OCP.IFSelect import IFSelect_ReturnStatus
    from OCP.IGESControl import IGESControl_Reader
    from OCP.STEPControl import STEPControl_Reader
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer

    src = Path(path)
    if not src.is_file():
        raise ExportError(f"cannot read {src}: no such file")
    kind = _file_kind(src)
    _init_controllers()
    with _statics({"xstep.cascade.unit": "MM"}), _quiet():
        if kind == "step":
            reader = STEPControl_Reader()
            if hasattr(reader, "SetSystemLengthUnit"):
                reader.SetSystemLengthUnit(1.0)       # session unit = mm
        else:
            reader = IGESControl_Reader()
        status = reader.ReadFile(str(src))
        if status != IFSelect_ReturnStatus.IFSelect_RetDone:
            raise ExportError(f"cannot read {src} as {kind.upper()} ({status})")
        if reader.TransferRoots() < 1:
            raise ExportError(f"{src}: nothing could be transferred from the file")
        shape = reader.OneShape()
    if shape.IsNull():
        raise ExportError(f"{src}: the file holds no shape")
    faces = []
    explorer = TopExp_Explorer(shape, TopAbs_FACE)
    while explorer.More():
        faces.append(topods_cast(explorer.Current(), "Face"))
        explorer.Next()
    if not faces:
        raise ExportError(f"{src}: the file holds no face")
    return faces


def _file_kind(path: Path) -> str:
    ext = path.suffix.lower()
    if ext in (".stp", ".step", ".p21"):
        return "step"
    if ext in (".igs", ".iges"):
        return "iges"
    try:
        with open(path, "rb") as fh:
            head = fh.read(80)
    except OSError as exc:
        raise ExportError(f"cannot read {path}: {exc.strerror or exc}") from exc
    if head.startswith(b"ISO-10303-21"):
        return "step"
    if len(head) >= 73 and head[72:73] == b"S":
        return "iges"
    raise ExportError(f"cannot tell whether {path} is STEP or IGES")
