"""Reading measured point files: text (.xyz, .txt, .csv), PLY (ASCII and binary) and .npy.

Every reader returns a :class:`PointCloud` in millimetres and raises
:class:`~plate_recon.errors.InputError` naming the file, the line (where there is one) and the
problem. Nothing here writes files except :func:`atomic_write`, which every writer of the
project uses so that a crash never leaves a half-written output.
"""

from __future__ import annotations

import contextlib
import os
import re
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import InputError

#: Length of one unit in millimetres.
UNITS_MM = {"mm": 1.0, "cm": 10.0, "m": 1000.0, "in": 25.4, "ft": 304.8}

TEXT_SUFFIXES = (".xyz", ".txt", ".csv", ".pts", ".asc")
POINT_SUFFIXES = (*TEXT_SUFFIXES, ".ply", ".npy")

_SPLIT = re.compile(r"[\s,;]+")


def _read_umask() -> int:
    # os.umask can only be read by setting it; done once, at import, before any threads.
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_UMASK = _read_umask()

#: Largest coordinate magnitude accepted (mm). Ship coordinates with a 1e9 mm offset pass; larger
#: values are corrupt or in the wrong units, and their squares would overflow the distance
#: computations (1e300 squared is infinite).
MAX_ABS_COORD_MM = 1e12


@dataclass(frozen=True)
class PointCloud:
    """Points read from a file or given as an array.

    Attributes:
        points: ``(n, 3) float`` coordinates in mm (already scaled from ``units``).
        path: the file read, or None for an array.
        units: the unit the file was written in (``"mm"``, ``"m"``, ...).
        labels: ``(n,) int`` label codes (0 interior, 1 boundary, 2 corner, 3 hole) when the file has a
            ``label`` column, else None.
        kind: plate kind from a ``# kind=...`` comment line, else None.
        meta: every ``# key=value`` comment line of a text file (e.g. name, kind, corners,
            loop, holes of a labelled plate written by :func:`plate_recon.lab.plates.write_plate`).
    """

    points: np.ndarray
    path: Path | None = None
    units: str = "mm"
    labels: np.ndarray | None = None
    kind: str | None = None
    meta: dict[str, str] = field(default_factory=dict)

    @property
    def name(self) -> str:
        """File stem, or ``"points"`` for an array."""
        return self.path.stem if self.path is not None else "points"


def unit_scale(units: str) -> float:
    """Millimetres per ``units``; raises InputError for an unknown unit."""
    try:
        return UNITS_MM[units]
    except KeyError:
        raise InputError(
            f"unknown unit {units!r}; use one of {', '.join(UNITS_MM)}"
        ) from None


def read_points(path: str | os.PathLike, *, units: str = "mm") -> PointCloud:
    """Read a point file into a :class:`PointCloud` in mm.

    Text files (``.xyz .txt .csv .pts .asc``): whitespace-, comma- or semicolon-separated
    columns; lines starting with ``#`` are comments (``# kind=NAME`` sets the plate kind); an
    optional header line of names. With a header naming ``x``, ``y``, ``z`` those columns are
    used (and a ``label`` column, if present, gives labels); otherwise the first three numeric
    columns of the first data line are x, y, z. ``.ply``: ASCII or binary, vertex properties
    ``x y z``. ``.npy``: an ``(n, >=3)`` numeric array.

    Args:
        path: the file.
        units: unit of the coordinates in the file; they are scaled to mm.

    Raises:
        InputError: missing or unreadable file, unknown format, non-numeric or non-finite
            values, truncated file, no points.
    """
    path = Path(path)
    scale = unit_scale(units)
    if not path.exists():
        raise InputError("no such file", path=path)
    if path.is_dir():
        raise InputError("is a folder, not a point file", path=path)
    suffix = path.suffix.lower()
    if suffix in TEXT_SUFFIXES:
        points, labels, meta = _read_text(path)
    elif suffix == ".ply":
        points, labels, meta = _read_ply(path), None, {}
    elif suffix == ".npy":
        points, labels, meta = _read_npy(path), None, {}
    else:
        raise InputError(
            f"unknown point file type {suffix or '(none)'!r}; use one of {', '.join(POINT_SUFFIXES)}",
            path=path,
        )
    if len(points) == 0:
        raise InputError("the file holds no points", path=path)
    bad = ~np.isfinite(points).all(axis=1)
    if bad.any():
        raise InputError(f"point {int(np.argmax(bad)) + 1} is not finite (NaN or infinity)", path=path)
    _check_magnitude(points * scale, path=path)
    return PointCloud(points=points * scale, path=path, units=units, labels=labels,
                      kind=meta.get("kind"), meta=meta)


def _check_magnitude(points: np.ndarray, *, path: Path | None = None, name: str | None = None) -> None:
    """Reject coordinates beyond :data:`MAX_ABS_COORD_MM` (``points`` ``(n, 3) float`` mm)."""
    far = np.abs(points).max(axis=1) > MAX_ABS_COORD_MM
    if far.any():
        i = int(np.argmax(far))
        where = f"{name}: " if name else ""
        raise InputError(
            f"{where}point {i + 1} has a coordinate of {np.abs(points[i]).max():.3g} mm, beyond "
            f"{MAX_ABS_COORD_MM:.0e} mm: a corrupt value or the wrong units",
            path=path,
        )


def _read_bytes_text(path: Path) -> str:
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", path=path) from None
    if b"\x00" in data[:4096]:
        raise InputError("binary data in a text point file", path=path)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def _to_float(token: str) -> float | None:
    try:
        return float(token)
    except ValueError:
        return None


def _read_text(path: Path) -> tuple[np.ndarray, np.ndarray | None, dict[str, str]]:
    text = _read_bytes_text(path)
    meta: dict[str, str] = {}
    header: list[str] | None = None
    columns: tuple[int, int, int] | None = None
    label_col: int | None = None
    rows: list[tuple[float, float, float]] = []
    labels: list[int] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#") or line.startswith("//"):
            key, sep, value = line.lstrip("#/").strip().partition("=")
            if sep and re.fullmatch(r"[\w\-]+", key.strip()):
                meta.setdefault(key.strip(), value.strip())
            continue
        tokens = [t for t in _SPLIT.split(line) if t]
        if columns is None:
            values = [_to_float(t) for t in tokens]
            is_header = any(v is None for v in values) and sum(v is not None for v in values) < 3
            if header is None and not rows and is_header:
                # A header line: names, not numbers.
                header = [t.strip().strip('"').lower() for t in tokens]
                if {"x", "y", "z"} <= set(header):
                    columns = (header.index("x"), header.index("y"), header.index("z"))
                    label_col = header.index("label") if "label" in header else None
                continue
            numeric = [i for i, v in enumerate(values) if v is not None]
            if len(numeric) < 3:
                raise InputError(
                    f"expected three numbers (x y z), found {len(numeric)} in {line[:60]!r}",
                    path=path,
                    line=lineno,
                )
            columns = (numeric[0], numeric[1], numeric[2])
        need = max(columns) if label_col is None else max(*columns, label_col)
        if len(tokens) <= need:
            raise InputError(
                f"expected at least {need + 1} columns, found {len(tokens)} (truncated line?)",
                path=path,
                line=lineno,
            )
        xyz = [_to_float(tokens[c]) for c in columns]
        if any(v is None for v in xyz):
            bad = next(tokens[c] for c, v in zip(columns, xyz) if v is None)
            raise InputError(f"{bad[:40]!r} is not a number", path=path, line=lineno)
        if not all(np.isfinite(xyz)):
            bad = next(tokens[c] for c, v in zip(columns, xyz) if not np.isfinite(v))
            raise InputError(f"coordinate {bad[:40]!r} is NaN or infinite", path=path, line=lineno)
        rows.append(tuple(xyz))  # type: ignore[arg-type]
        if label_col is not None:
            value = _to_float(tokens[label_col])
            if value is None or value not in (0.0, 1.0, 2.0, 3.0):
                raise InputError(
                    f"label {tokens[label_col][:20]!r} is not 0, 1, 2 or 3", path=path, line=lineno
                )
            labels.append(int(value))
    if header is not None and not rows:
        raise InputError("only a header line, no points", path=path)
    points = np.asarray(rows, dtype=float).reshape(-1, 3)
    label_array = np.asarray(labels, dtype=np.int8) if label_col is not None else None
    return points, label_array, meta


_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}  # fmt: skip


def _read_ply(path: Path) -> np.ndarray:
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", path=path) from None
    if not data.startswith(b"ply"):
        raise InputError("not a PLY file (no 'ply' magic line)", path=path, line=1)
    end = data.find(b"end_header")
    if end < 0:
        raise InputError("PLY header has no end_header line", path=path)
    header_end = data.find(b"\n", end)
    header_end = len(data) if header_end < 0 else header_end + 1
    header_lines = data[:header_end].decode("ascii", "replace").splitlines()
    fmt = None
    elements: list[tuple[str, int, list[tuple[str, str]]]] = []
    for lineno, line in enumerate(header_lines, start=1):
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "format" and len(parts) >= 2:
            fmt = parts[1]
        elif parts[0] == "element" and len(parts) == 3:
            try:
                count = int(parts[2])
            except ValueError:
                raise InputError(f"bad element count {parts[2]!r}", path=path, line=lineno) from None
            if count < 0:
                raise InputError(f"negative element count {count}", path=path, line=lineno)
            elements.append((parts[1], count, []))
        elif parts[0] == "property":
            if not elements:
                raise InputError("property before any element", path=path, line=lineno)
            if parts[1] == "list":
                elements[-1][2].append((parts[-1], "list"))
            elif len(parts) == 3 and parts[1] in _PLY_TYPES:
                if any(parts[2] == name for name, _ in elements[-1][2]):
                    raise InputError(
                        f"property {parts[2]!r} appears twice in element {elements[-1][0]!r}",
                        path=path, line=lineno,
                    )
                elements[-1][2].append((parts[2], _PLY_TYPES[parts[1]]))
            else:
                raise InputError(f"unknown PLY property {line.strip()!r}", path=path, line=lineno)
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise InputError(f"unknown PLY format {fmt!r}", path=path)
    if not elements or elements[0][0] != "vertex":
        raise InputError("PLY vertex element must come first", path=path)
    _, count, props = elements[0]
    names = [n for n, _ in props]
    if not {"x", "y", "z"} <= set(names):
        raise InputError("PLY vertices have no x, y, z properties", path=path)
    if any(t == "list" for _, t in props):
        raise InputError("PLY vertex list properties are not supported", path=path)
    body = data[header_end:]
    if fmt == "ascii":
        lines = body.decode("ascii", "replace").splitlines()
        lines = [ln for ln in lines if ln.strip()]
        if len(lines) < count:
            raise InputError(
                f"truncated PLY: header says {count} vertices, found {len(lines)}", path=path
            )
        out = np.empty((count, 3))
        cols = [names.index(c) for c in "xyz"]
        for i in range(count):
            tokens = lines[i].split()
            lineno = len(header_lines) + i + 1
            if len(tokens) < len(names):
                raise InputError(
                    f"expected {len(names)} values, found {len(tokens)}", path=path, line=lineno
                )
            for j, c in enumerate(cols):
                value = _to_float(tokens[c])
                if value is None:
                    raise InputError(f"{tokens[c][:40]!r} is not a number", path=path, line=lineno)
                out[i, j] = value
        return out
    order = "<" if fmt == "binary_little_endian" else ">"
    dtype = np.dtype([(n, order + t) for n, t in props])
    need = dtype.itemsize * count
    if len(body) < need:
        raise InputError(
            f"truncated PLY: header says {count} vertices ({need} bytes), found {len(body)} bytes",
            path=path,
        )
    vertices = np.frombuffer(body[:need], dtype=dtype, count=count)
    return np.column_stack([vertices[c].astype(float) for c in "xyz"])


def _read_npy(path: Path) -> np.ndarray:
    try:
        array = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise InputError(f"not a readable .npy array ({exc})", path=path) from None
    if array.ndim != 2 or array.shape[1] < 3:
        raise InputError(f"expected an (n, 3) array, found shape {array.shape}", path=path)
    if not np.issubdtype(array.dtype, np.number):
        raise InputError(f"expected numbers, found dtype {array.dtype}", path=path)
    return np.asarray(array[:, :3], dtype=float)


def as_point_array(points: np.ndarray, *, name: str = "points") -> np.ndarray:
    """Check an array given in Python: ``(n, 3)`` finite numbers -> ``(n, 3) float`` copy."""
    try:
        array = np.array(points, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name}: not an array of numbers") from None
    if array.ndim != 2 or array.shape[1] != 3:
        raise InputError(f"{name}: expected shape (n, 3), found {array.shape}")
    if not np.isfinite(array).all():
        raise InputError(f"{name}: contains NaN or infinite values")
    _check_magnitude(array, name=name)
    return array


def find_point_files(folder: str | os.PathLike) -> list[Path]:
    """Point files (by suffix) directly in ``folder``, sorted by name."""
    folder = Path(folder)
    return sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in POINT_SUFFIXES)


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, *, binary: bool = False) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path`` atomically.

    On any exception the temporary file is removed and ``path`` is left as it was, so a
    crash or Ctrl-C never leaves a half-written output.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        # mkstemp makes the file private (0600); give it the mode a plain open() would.
        os.chmod(tmp_path, 0o666 & ~_UMASK)
        os.replace(tmp_path, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp_path.unlink()
        raise


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_write`)."""
    with atomic_write(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)
