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


def read_points(path: str | os.PathLike, *, units: str = "mm",
                columns: str | tuple[int, int, int] | None = None) -> PointCloud:
    """Read a point file into a :class:`PointCloud` in mm.

    Text files (``.xyz .txt .csv .pts .asc``), as instruments and spreadsheets write them:
    whitespace-, tab-, comma- or semicolon-separated columns, decimal points or (with ``;``,
    tabs or whitespace between the columns) decimal commas (``81168,436;2945,328;...``);
    lines starting with ``#`` are comments (``# kind=NAME`` sets the plate kind); an
    optional header line of names; a point count alone on the first line is skipped. With a
    header naming the coordinates (``x y z``, ``E N H``, ``Easting Northing Elevation``, units
    in brackets allowed; :data:`HEADER_NAMES`) those columns are used (and a ``label``
    column, if present, gives labels). Without one, a leading column of point numbers
    (distinct integers, increasing, where the coordinates have decimals) is skipped and the
    next three numeric columns are x, y, z; trailing code or description columns are
    ignored. ``columns`` says which columns hold x, y, z when this is not what the file
    means. ``.ply``: ASCII or binary, vertex properties ``x y z``. ``.npy``: an ``(n, >=3)``
    numeric array (``columns`` picks its columns).

    The columns used and the dialect read are in ``meta["columns"]`` (1-based) and
    ``meta["dialect"]``.

    Args:
        path: the file.
        units: unit of the coordinates in the file; they are scaled to mm.
        columns: which columns (1-based) are x, y, z: ``"2,3,4"``, ``"x=2,y=3,z=4"`` or
            ``(2, 3, 4)`` (:func:`parse_columns`); None = from the header or as above.

    Raises:
        InputError: missing or unreadable file, unknown format, non-numeric or non-finite
            values, truncated file, no points, bad ``columns``.
    """
    path = Path(path)
    scale = unit_scale(units)
    cols = None if columns is None else parse_columns(columns)
    if not path.exists():
        raise InputError("no such file", path=path)
    if path.is_dir():
        raise InputError("is a folder, not a point file", path=path)
    suffix = path.suffix.lower()
    if suffix in TEXT_SUFFIXES:
        points, labels, meta = _read_text(path, cols)
    elif suffix == ".ply":
        if cols is not None:
            raise InputError("columns apply to text and .npy files; a PLY file names its x, y, z",
                             path=path)
        points, labels, meta = _read_ply(path), None, {}
    elif suffix == ".npy":
        points, labels, meta = _read_npy(path, cols), None, {}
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


# ------------------------------------------------------------------------ text dialects

#: Header names (lower case, without units in brackets) that say which column holds what.
#: Survey exports write Easting / Northing / Height for x / y / z.
HEADER_NAMES = {
    "x": ("x", "e", "east", "easting", "xcoord", "x_coord", "coordx", "x-coord", "x_mm"),
    "y": ("y", "n", "north", "northing", "ycoord", "y_coord", "coordy", "y-coord", "y_mm"),
    "z": ("z", "h", "height", "elev", "elevation", "el", "rl", "zcoord", "z_coord", "coordz",
          "z-coord", "z_mm"),
    "id": ("id", "pt", "pt#", "pt_id", "ptid", "point", "point_id", "pointid", "point#", "pnt",
           "name", "no", "no.", "nr", "nr.", "num", "number", "station", "stn", "#"),
    "label": ("label",),
}
_ROLE = {name: role for role, names in HEADER_NAMES.items() for name in names}
_DECIMAL_COMMA = re.compile(r"^[+-]?\d*,\d+(?:[eE][+-]?\d+)?$")
_MIXED_SEPARATORS = re.compile(r"^[+-]?\d[\d.,]*$")


@dataclass(frozen=True)
class _Dialect:
    """How the data lines of a text file are split: ``delimiter`` (None = whitespace) and
    whether numbers are written with a decimal comma."""

    delimiter: str | None
    decimal_comma: bool

    @property
    def name(self) -> str:
        sep = {None: "whitespace", ";": "semicolon", "\t": "tab", ",": "comma"}[self.delimiter]
        return f"{sep}-separated" + (", decimal comma" if self.decimal_comma else "")

    def split(self, line: str) -> list[str]:
        if self.delimiter is None:
            tokens = line.split()
        else:
            tokens = [t.strip() for t in line.split(self.delimiter)]
            while tokens and tokens[-1] == "":
                tokens.pop()              # a trailing delimiter
        return [t.strip().strip('"').strip("'") for t in tokens]

    def number(self, token: str) -> float | None:
        if self.decimal_comma and _DECIMAL_COMMA.match(token):
            token = token.replace(",", ".")
        return _to_float(token)


def _dialect(lines: list[str]) -> _Dialect:
    """The delimiter and decimal mark of a file's first data lines.

    ``;`` or a tab separates the columns wherever it appears (spreadsheets export ``;`` when
    the comma is the decimal mark); otherwise a comma between digits on a line whose
    whitespace-separated tokens each hold one such comma is a decimal comma
    (``81168,436 2945,328 -10298,309``), any other comma separates columns, and without
    commas whitespace does.
    """
    sample = lines[:20]
    for delim in (";", "\t"):
        if any(delim in ln for ln in sample):
            fields = [t.strip() for ln in sample for t in ln.split(delim)]
            return _Dialect(delim, any(_DECIMAL_COMMA.match(t) for t in fields))
    with_comma = [ln for ln in sample if "," in ln]
    if not with_comma:
        return _Dialect(None, False)
    decimal = all(
        len(tokens := ln.split()) >= 3
        and all(t.count(",") <= 1 for t in tokens)
        and all(_DECIMAL_COMMA.match(t) for t in tokens if "," in t)
        for ln in with_comma
    )
    return _Dialect(None, True) if decimal else _Dialect(",", False)


def _is_grouped(token: str) -> bool:
    """A number written with both a decimal mark and digit grouping (``81,168.436``)."""
    return "," in token and "." in token and bool(_MIXED_SEPARATORS.match(token))


def _grouped_message(token: str) -> str:
    return (f"{token[:40]!r} mixes decimal points and commas (digit grouping?): write the "
            "numbers without thousands separators")


def _header_name(token: str) -> str:
    """A header token normalised: lower case, units in brackets dropped (``X [m]`` -> x)."""
    return re.sub(r"\s*[\[(].*?[\])]\s*", "", token.strip().strip('"').lower()).strip()


def parse_columns(spec: str | tuple[int, int, int] | list[int]) -> tuple[int, int, int]:
    """``--columns``: which columns (1-based) hold x, y, z -> 0-based ``(x, y, z)``.

    Accepts ``"2,3,4"`` (x, y, z in that order), ``"x=2,y=3,z=4"`` (any order) or a
    sequence of three 1-based integers.

    Raises:
        InputError: not three distinct positive column numbers naming x, y and z.
    """
    if not isinstance(spec, str):
        values = list(spec)
        if len(values) != 3:
            raise InputError(f"columns: expected three column numbers for x, y, z, got {spec!r}")
        spec = ",".join(str(v) for v in values)
    parts = [p.strip() for p in spec.split(",") if p.strip()]
    roles: dict[str, int] = {}
    try:
        if all("=" in p for p in parts):
            for p in parts:
                key, value = (t.strip().lower() for t in p.split("=", 1))
                if key not in ("x", "y", "z") or key in roles:
                    raise ValueError
                roles[key] = int(value)
        elif not any("=" in p for p in parts) and len(parts) == 3:
            roles = dict(zip("xyz", (int(p) for p in parts), strict=True))
        else:
            raise ValueError
    except ValueError:
        raise InputError(f"columns {spec!r}: expected three column numbers such as 2,3,4 or "
                         "x=2,y=3,z=4 (the first column is 1)") from None
    if set(roles) != {"x", "y", "z"} or min(roles.values()) < 1 or len(set(roles.values())) < 3:
        raise InputError(f"columns {spec!r}: need three different column numbers (from 1) for "
                         "x, y and z")
    return roles["x"] - 1, roles["y"] - 1, roles["z"] - 1


def _is_integer_column(values: np.ndarray) -> bool:
    return bool(np.all(np.isfinite(values)) and np.all(values == np.round(values)))


def _numeric_columns(rows: list[list[str]], dialect: _Dialect) -> tuple[list[int], np.ndarray]:
    """Columns that are numbers on the first data row, and their values on every row where
    they all are (``(m, c) float``)."""
    first = [dialect.number(t) for t in rows[0]]
    cols = [i for i, v in enumerate(first) if v is not None]
    table = []
    for tokens in rows:
        if len(tokens) > max(cols, default=-1):
            values = [dialect.number(tokens[c]) for c in cols]
            if all(v is not None for v in values):
                table.append(values)
    return cols, np.asarray(table, dtype=float).reshape(-1, len(cols))


def _guess_columns(rows: list[list[str]], dialect: _Dialect) -> tuple[tuple[int, int, int], str]:
    """x, y, z columns of a file without a header naming them, and what was skipped.

    A total station or spreadsheet writes a point number before the coordinates and codes
    after them: a leading column of distinct integers that is strictly increasing (or
    decreasing), or that is integer where the coordinates are not, is a point number;
    trailing integer columns after the three coordinates are codes. Otherwise the first
    three numeric columns are x, y, z.
    """
    cols, table = _numeric_columns(rows, dialect)
    if len(cols) <= 3:
        return tuple(cols) if len(cols) == 3 else (0, 1, 2), ""  # type: ignore[return-value]
    skipped = []
    ints = [_is_integer_column(table[:, j]) for j in range(len(cols))]
    lead = table[:, 0]
    if ints[0] and len(np.unique(lead)) == len(lead) and len(lead) > 1:
        step = np.diff(lead)
        monotone = bool(np.all(step > 0) or np.all(step < 0))
        # Measured coordinates have decimals; coordinates rounded to whole mm need the
        # column to look like a numbering as well (strictly monotone, mostly in steps of 1).
        if not all(ints[1:4]) or (monotone and np.median(np.abs(step)) == 1):
            skipped.append(f"column {cols[0] + 1} (point numbers)")
            cols, ints = cols[1:], ints[1:]
    if len(cols) > 3 and all(ints[3:]) and not all(ints[:3]):
        skipped.append("trailing code column" + ("s" if len(cols) > 4 else ""))
    return (cols[0], cols[1], cols[2]), ", ".join(skipped)


def _read_text(path: Path, columns: tuple[int, int, int] | None = None
               ) -> tuple[np.ndarray, np.ndarray | None, dict[str, str]]:
    text = _read_bytes_text(path)
    meta: dict[str, str] = {}
    data: list[tuple[int, str]] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#") or line.startswith("//"):
            key, sep, value = line.lstrip("#/").strip().partition("=")
            if sep and re.fullmatch(r"[\w\-]+", key.strip()):
                meta.setdefault(key.strip(), value.strip())
            continue
        data.append((lineno, line))
    if not data:
        return np.zeros((0, 3)), None, meta
    dialect = _dialect([ln for _, ln in data[1:21]] or [data[0][1]])
    tokens = [dialect.split(ln) for _, ln in data]
    # A header line: names, not numbers (at most two numbers on it).
    first_values = [dialect.number(t) for t in tokens[0]]
    grouped = [t for t in tokens[0] if _is_grouped(t)]
    if len(grouped) >= 3 or (grouped and sum(v is not None for v in first_values) + len(grouped) >= 3):
        raise InputError(_grouped_message(grouped[0]), path=path, line=data[0][0])
    header: list[str] | None = None
    if any(v is None for v in first_values) and sum(v is not None for v in first_values) < 3:
        header = [_header_name(t) for t in tokens[0]]
        data, tokens = data[1:], tokens[1:]
    if header is not None and not data:
        raise InputError("only a header line, no points", path=path)
    # A point count alone on the first line (as .pts files write it).
    if header is None and len(tokens) > 1 and len(tokens[0]) == 1 and first_values[0] is not None \
            and first_values[0] == len(tokens) - 1:
        data, tokens = data[1:], tokens[1:]
    label_col: int | None = None
    skipped = ""
    if header is not None:
        roles: dict[str | None, int] = {}
        for i, name in enumerate(header):
            roles.setdefault(_ROLE.get(name), i)
        label_col = roles.get("label")
        if columns is None and {"x", "y", "z"} <= set(roles):
            columns = (roles["x"], roles["y"], roles["z"])
    if columns is None:
        first_numeric = [i for i, t in enumerate(tokens[0]) if dialect.number(t) is not None]
        if len(first_numeric) < 3:
            raise InputError(
                f"expected three numbers (x y z), found {len(first_numeric)} in {data[0][1][:60]!r}",
                path=path, line=data[0][0],
            )
        columns, skipped = _guess_columns(tokens, dialect)
    meta.setdefault("columns", ",".join(str(c + 1) for c in columns))
    if skipped:
        meta.setdefault("skipped", skipped)
    meta.setdefault("dialect", dialect.name)
    need = max(columns) if label_col is None else max(*columns, label_col)
    rows: list[tuple[float, float, float]] = []
    labels: list[int] = []
    for (lineno, _line), toks in zip(data, tokens, strict=True):
        if len(toks) <= need:
            raise InputError(
                f"expected at least {need + 1} columns, found {len(toks)} (truncated line?)",
                path=path, line=lineno,
            )
        xyz = [dialect.number(toks[c]) for c in columns]
        if any(v is None for v in xyz):
            bad = next(toks[c] for c, v in zip(columns, xyz) if v is None)
            if _is_grouped(bad):
                raise InputError(_grouped_message(bad), path=path, line=lineno)
            raise InputError(f"{bad[:40]!r} is not a number", path=path, line=lineno)
        if not all(np.isfinite(xyz)):
            bad = next(toks[c] for c, v in zip(columns, xyz) if not np.isfinite(v))
            raise InputError(f"coordinate {bad[:40]!r} is NaN or infinite", path=path, line=lineno)
        rows.append(tuple(xyz))  # type: ignore[arg-type]
        if label_col is not None:
            value = dialect.number(toks[label_col])
            if value is None or value not in (0.0, 1.0, 2.0, 3.0):
                raise InputError(
                    f"label {toks[label_col][:20]!r} is not 0, 1, 2 or 3", path=path, line=lineno
                )
            labels.append(int(value))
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


def _read_npy(path: Path, columns: tuple[int, int, int] | None = None) -> np.ndarray:
    try:
        array = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise InputError(f"not a readable .npy array ({exc})", path=path) from None
    if array.ndim != 2 or array.shape[1] < 3:
        raise InputError(f"expected an (n, 3) array, found shape {array.shape}", path=path)
    if not np.issubdtype(array.dtype, np.number):
        raise InputError(f"expected numbers, found dtype {array.dtype}", path=path)
    cols = [0, 1, 2] if columns is None else list(columns)
    if max(cols) >= array.shape[1]:
        raise InputError(f"columns {', '.join(str(c + 1) for c in cols)}: the array has only "
                         f"{array.shape[1]} columns", path=path)
    return np.asarray(array[:, cols], dtype=float)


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
