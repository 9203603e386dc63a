"""Labelled plates in memory and on disk: shared by every generator and by the evaluation.

A labelled plate file is a CSV with header ``x,y,z,label`` (label 0 interior, 1 boundary,
2 corner, 3 hole rim: :mod:`plate_recon.labels`), preceded by comment lines ``# key=value``:

* ``name``, ``kind``, ``units=mm``, optionally ``set`` (which evaluation set it belongs to);
* ``corners=i,j,...``: 0-based data-row indices of the corners (any count), in loop order;
* ``loop=i,j,...``: every outer-outline point (boundary and corner) in loop order, starting at
  ``corners[0]``, counter-clockwise seen from the side the plate's normal points to;
* ``holes=i,j,k;l,m,n``: one ordered loop of hole-rim points per hole, ``;`` between holes;
* any other ``key=value`` (e.g. ``points``, ``spacing_mm``, ``pattern``) is kept in ``meta``.

Readers skip lines starting with ``#``, so any point reader can read these files.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io import read_points, write_text_atomic
from ..labels import BOUNDARY, CORNER, HOLE, INTERIOR

SurfaceFn = Callable[[np.ndarray], np.ndarray]
"""True surface: uv (m, 2) float in [0, 1]^2 -> (m, 3) float (mm for full-scale plates)."""

#: Comment keys that :func:`write_plate` writes itself (everything else comes from ``meta``).
_OWN_KEYS = ("name", "kind", "set", "units", "corners", "loop", "holes")


@dataclass
class LabelledPlate:
    """One labelled plate.

    Attributes:
        name: unique, file-name safe.
        kind: the generator's kind (e.g. ``"hull"``, ``"sparse"``, ``"l-shape"``).
        points: (n, 3) float, mm (unit scale for the paper kinds).
        labels: (n,) int8, 0 interior / 1 boundary / 2 corner / 3 hole rim.
        surface: true surface, uv (m, 2) in [0, 1]^2 -> (m, 3); None when unknown
            (e.g. read from a file).
        corners: (c,) int indices of the corners in loop order (four for the training kinds:
            uv (0,0), (1,0), (1,1), (0,1)); any count for other generators.
        loop: (k,) int indices of all outer boundary and corner points in loop order, starting
            at ``corners[0]``.
        uv: (n, 2) float true parameters: ``surface(uv)`` is the noise-free point.
        meta: generator parameters (seed-free, JSON-able values).
        holes: one (h_i,) int array per hole: its rim points (label 3) in loop order.
        set_name: the evaluation set the plate belongs to (``# set=``), "" when none.
    """

    name: str
    kind: str
    points: np.ndarray
    labels: np.ndarray
    surface: SurfaceFn | None = None
    corners: np.ndarray | None = None
    loop: np.ndarray | None = None
    uv: np.ndarray | None = None
    meta: dict = field(default_factory=dict)
    holes: list[np.ndarray] = field(default_factory=list)
    set_name: str = ""

    def __post_init__(self) -> None:
        self.points = np.asarray(self.points, dtype=np.float64)
        self.labels = np.asarray(self.labels, dtype=np.int8)
        n = len(self.points)
        if self.points.shape != (n, 3) or self.labels.shape != (n,):
            raise InputError(
                f"plate {self.name!r}: points {self.points.shape} and labels "
                f"{self.labels.shape} must be (n, 3) and (n,)"
            )
        if not np.isin(self.labels, (INTERIOR, BOUNDARY, CORNER, HOLE)).all():
            raise InputError(f"plate {self.name!r}: labels must be 0, 1, 2 or 3")
        self.holes = [np.asarray(h, dtype=int) for h in (self.holes or [])]

    @property
    def n(self) -> int:
        """Number of points."""
        return len(self.points)

    @property
    def is_boundary(self) -> np.ndarray:
        """(n,) bool, True for boundary, corner and hole-rim points."""
        return self.labels != INTERIOR


def _int_list(values) -> str:
    return ",".join(str(int(i)) for i in values)


def write_plate(plate: LabelledPlate, path: str | os.PathLike, *, decimals: int = 4) -> Path:
    """Write a labelled plate CSV: ``# key=value`` comment lines (name, kind, set, units=mm,
    corners, loop, holes, then ``plate.meta`` items whose values are plain scalars or strings),
    the header ``x,y,z,label`` and one row per point. Atomic (tmp, rename)."""
    lines = [f"# name={plate.name}", f"# kind={plate.kind}"]
    if plate.set_name:
        lines.append(f"# set={plate.set_name}")
    lines.append("# units=mm")
    if plate.corners is not None:
        lines.append("# corners=" + _int_list(plate.corners))
    if plate.loop is not None:
        lines.append("# loop=" + _int_list(plate.loop))
    if plate.holes:
        lines.append("# holes=" + ";".join(_int_list(h) for h in plate.holes))
    for key, value in plate.meta.items():
        if key in _OWN_KEYS or not isinstance(value, (str, int, float, np.integer, np.floating)):
            continue
        text = str(value)
        if "\n" not in text:
            lines.append(f"# {key}={text}")
    lines.append("x,y,z,label")
    fmt = f"{{:.{decimals}f}}"
    for p, lab in zip(plate.points, plate.labels):
        lines.append(",".join(fmt.format(c) for c in p) + f",{int(lab)}")
    return write_text_atomic(path, "\n".join(lines) + "\n")


def read_plate(path: str | os.PathLike) -> LabelledPlate:
    """Read a labelled plate file (:func:`write_plate`, or any point file with a ``label``
    column; :func:`plate_recon.io.read_points` does the parsing). ``surface`` and ``uv`` are
    None; corners, loop and holes come from the ``# corners=`` / ``# loop=`` / ``# holes=``
    lines when present; the other comment lines are kept in ``meta`` (as strings)."""
    cloud = read_points(path)
    if cloud.labels is None:
        raise InputError("no label column (expected x,y,z,label)", path=path)
    n = len(cloud.points)

    def ints(key: str, value: str | None) -> np.ndarray | None:
        if not value:
            return None
        try:
            out = np.array([int(v) for v in value.split(",")])
        except ValueError:
            raise InputError(f"'# {key}=' is not a list of integers", path=path) from None
        if out.size and (out.min() < 0 or out.max() >= n):
            raise InputError(f"'# {key}=' has an index outside 0..{n - 1}", path=path)
        return out

    holes_text = cloud.meta.get("holes", "")
    holes = [ints("holes", part) for part in holes_text.split(";") if part.strip()]
    return LabelledPlate(
        name=cloud.meta.get("name", Path(path).stem),
        kind=cloud.kind or "unknown",
        points=cloud.points,
        labels=cloud.labels.astype(np.int8),
        corners=ints("corners", cloud.meta.get("corners")),
        loop=ints("loop", cloud.meta.get("loop")),
        meta={k: v for k, v in cloud.meta.items() if k not in _OWN_KEYS},
        holes=holes,
        set_name=cloud.meta.get("set", ""),
    )
