"""Per-plate options of a batch: a table saying, for the plates that need it, how many holes
and corners a plate has and which face it gets.

A block of plates is converted with one set of options, but a few of its plates differ: a
plate with a sea chest and a pipe penetration has 2 holes, a bow plate 5 corners. The table
(``plate-recon batch ... --plate-options plates.csv``) names those plates and what differs::

    plate,holes,corners,outline
    B7-S-0412,2,,
    B7-S-0415,,5,trimmed

``plate`` is the plate's name (its point file's name, with or without the suffix: the name its
outputs get); ``holes`` (0 or more), ``corners`` (3 or more) and ``outline`` (``auto``,
``coons``, ``trimmed``) are those of ``reconstruct`` (``--holes``, ``--corners``,
``--outline``; :class:`plate_recon.config.ReconConfig` ``n_holes``, ``n_corners``,
``outline``). An empty cell keeps the batch's own option; any of the three columns may be left
out. Commas, semicolons or tabs separate the columns (as spreadsheets export them); lines
starting with ``#`` are comments.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Mapping
from pathlib import Path

from .config import MIN_GIVEN_CORNERS, MIN_GIVEN_HOLES, OUTLINES, ReconConfig
from .errors import InputError
from .io import POINT_SUFFIXES

__all__ = [
    "NAME_COLUMN", "PLATE_OPTIONS", "options_text", "parse_option", "plate_config",
    "plate_name", "read_plate_options",
]

#: The column naming the plate.
NAME_COLUMN = "plate"
#: Option column -> the :class:`~plate_recon.config.ReconConfig` field it sets.
PLATE_OPTIONS = {"holes": "n_holes", "corners": "n_corners", "outline": "outline"}
_MIN_COUNT = {"holes": MIN_GIVEN_HOLES, "corners": MIN_GIVEN_CORNERS}

PlateOptions = Mapping[str, int | str]
"""One plate's options: column of :data:`PLATE_OPTIONS` -> value (a count or an outline)."""


def plate_name(text: str) -> str:
    """The plate name a table cell means: a point file's name loses its suffix
    (``"P7.csv"`` -> ``"P7"``, as the batch names the plate's outputs)."""
    name = Path(text.strip()).name
    stem, suffix = os.path.splitext(name)
    return stem if suffix.lower() in POINT_SUFFIXES else name


def parse_option(column: str, value: object) -> int | str:
    """The value of option ``column`` (:data:`PLATE_OPTIONS`), checked.

    Raises:
        ValueError: not an option, or a value it cannot take (the message says which).
    """
    if column not in PLATE_OPTIONS:
        raise ValueError(f"unknown option {column!r} (options: {', '.join(PLATE_OPTIONS)})")
    if column == "outline":
        text = str(value).strip().lower()
        if text not in OUTLINES:
            raise ValueError(f"outline must be one of {', '.join(OUTLINES)}, got {value!r}")
        return text
    minimum = _MIN_COUNT[column]
    count = None if isinstance(value, bool) else _whole_number(str(value).strip())
    if count is None or count < minimum:
        raise ValueError(f"{column} must be a whole number of at least {minimum}, got {value!r}")
    return count


def _whole_number(text: str) -> int | None:
    """``"2"`` or ``"2.0"`` (as a spreadsheet may write a count) -> 2; None for anything else."""
    try:
        return int(text)
    except ValueError:
        pass
    try:
        number = float(text)
    except ValueError:
        return None
    return int(number) if number.is_integer() else None


def options_text(options: PlateOptions) -> str:
    """One plate's options as ``summary.csv`` and report.html give them:
    ``"holes=2;outline=trimmed"`` (in option order), ``""`` for none."""
    return ";".join(f"{column}={value}" for column, value in sorted(options.items()))


def plate_config(config: ReconConfig, options: PlateOptions) -> ReconConfig:
    """``config`` with one plate's options (:data:`PLATE_OPTIONS`) set.

    Raises:
        ValueError: an unknown option or a bad value.
    """
    changes = {PLATE_OPTIONS[c]: parse_option(c, v) for c, v in options.items()}
    return config.with_(**changes) if changes else config


def _delimiter(header: str) -> str:
    counts = {d: header.count(d) for d in (",", ";", "\t")}
    best = max(counts, key=counts.get)
    return best if counts[best] else ","


def read_plate_options(path: str | os.PathLike) -> dict[str, dict[str, int | str]]:
    """The per-plate options of a table (module docstring): plate name -> {option: value},
    options in :data:`PLATE_OPTIONS`, only the cells that are filled in.

    Raises:
        InputError: the file cannot be read, has no ``plate`` column, an unknown column, a bad
            value, or a plate named twice (the message names the file and the line).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise InputError(f"cannot read the plate options: {exc.strerror or exc}", path=path) from None
    except UnicodeDecodeError:
        raise InputError("the plate options are not a text file (UTF-8)", path=path) from None
    lines = [(i, line) for i, line in enumerate(text.splitlines(), start=1)
             if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise InputError("the plate options table is empty", path=path)
    header_line, header = lines[0]
    delimiter = _delimiter(header)
    columns = [c.strip().lower() for c in next(csv.reader([header], delimiter=delimiter))]
    if NAME_COLUMN not in columns:
        raise InputError(f"no {NAME_COLUMN!r} column in the header (columns: {', '.join(columns)}; "
                         f"expected {NAME_COLUMN} and any of {', '.join(PLATE_OPTIONS)})",
                         path=path, line=header_line)
    unknown = [c for c in columns if c != NAME_COLUMN and c not in PLATE_OPTIONS]
    if unknown or len(set(columns)) != len(columns):
        problem = (f"unknown column {', '.join(map(repr, unknown))}" if unknown
                   else "a column is named twice")
        raise InputError(f"{problem} (expected {NAME_COLUMN} and any of {', '.join(PLATE_OPTIONS)})",
                         path=path, line=header_line)
    table: dict[str, dict[str, int | str]] = {}
    seen: dict[str, int] = {}
    for number, line in lines[1:]:
        cells = [c.strip() for c in next(csv.reader([line], delimiter=delimiter))]
        if len(cells) > len(columns):
            raise InputError(f"{len(cells)} cells for {len(columns)} columns", path=path, line=number)
        row = dict(zip(columns, cells + [""] * (len(columns) - len(cells))))
        name = plate_name(row.pop(NAME_COLUMN))
        if not name:
            raise InputError("no plate name", path=path, line=number)
        if name in seen:
            raise InputError(f"plate {name!r} is named twice (first on line {seen[name]})",
                             path=path, line=number)
        seen[name] = number
        try:
            table[name] = {c: parse_option(c, v) for c, v in row.items() if v}
        except ValueError as exc:
            raise InputError(f"plate {name!r}: {exc}", path=path, line=number) from None
    return table
