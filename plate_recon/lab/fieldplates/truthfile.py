"""The true plate beside each labelled CSV: ``<name>.truth.npz``.

Keys (all mm, ship coordinates):

* ``surface_points`` (m, 3), m about 1000-2000: the true surface inside the outline (outside
  the holes), on a regular grid of the layout plane; ``normals`` (m, 3) unit outward normals
  there;
* ``outline`` (q, 3): the true outer outline, densely sampled by arc length in loop order
  (counter-clockwise seen from outside), starting at corner 0, not closed (last != first);
  ``corner_index`` (c,) int: where each corner is in ``outline``; ``corners`` (c, 3);
* ``hole_0``, ``hole_1``, ...: each hole's rim (h, 3), every 4 mm at most, clockwise;
* ``area_mm2``: the true area of the plate (holes excluded), from Green's theorem in the
  layout plane with the surface's area element;
* ``spacing_mm``: the grid step of ``surface_points`` in the layout plane.
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import InputError
from ...io import atomic_write
from .layout import signed_area
from .sampling import Tables

TRUTH_SUFFIX = ".truth.npz"


@dataclass(frozen=True)
class PlateTruth:
    """The true plate (see the module docstring for the meaning of every array)."""

    surface_points: np.ndarray
    normals: np.ndarray
    outline: np.ndarray
    corners: np.ndarray
    corner_index: np.ndarray
    holes: tuple[np.ndarray, ...]
    area_mm2: float
    spacing_mm: float


def truth_path(csv_path: str | os.PathLike) -> Path:
    """``dir/name.csv`` -> ``dir/name.truth.npz``."""
    p = Path(csv_path)
    return p.with_name(p.stem + TRUTH_SUFFIX)


def read_truth(path: str | os.PathLike) -> PlateTruth:
    """Read a ``.truth.npz`` (or the truth beside a plate ``.csv``)."""
    path = Path(path)
    if path.suffix.lower() == ".csv":
        path = truth_path(path)
    if not path.is_file():
        raise InputError("no truth file", path=path)
    try:
        with np.load(path) as data:
            holes = []
            while f"hole_{len(holes)}" in data:
                holes.append(np.asarray(data[f"hole_{len(holes)}"], float))
            return PlateTruth(
                surface_points=np.asarray(data["surface_points"], float),
                normals=np.asarray(data["normals"], float),
                outline=np.asarray(data["outline"], float),
                corners=np.asarray(data["corners"], float),
                corner_index=np.asarray(data["corner_index"], int),
                holes=tuple(holes),
                area_mm2=float(data["area_mm2"]),
                spacing_mm=float(data["spacing_mm"]),
            )
    except (KeyError, ValueError, OSError) as exc:
        raise InputError(f"not a truth file ({exc})", path=path) from None


def write_truth(truth: PlateTruth, path: str | os.PathLike) -> Path:
    """Write ``truth`` as a compressed npz, atomically."""
    arrays = {"surface_points": truth.surface_points, "normals": truth.normals,
              "outline": truth.outline, "corners": truth.corners,
              "corner_index": truth.corner_index, "area_mm2": np.float64(truth.area_mm2),
              "spacing_mm": np.float64(truth.spacing_mm)}
    for i, hole in enumerate(truth.holes):
        arrays[f"hole_{i}"] = hole
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    with atomic_write(path) as tmp:
        tmp.write_bytes(buf.getvalue())
    return Path(path)


def area_mm2(tables: Tables, *, nodes: int = 12) -> float:
    """Area of the plate on its sheet (mm^2), holes excluded.

    Green's theorem in the layout plane: area = loop integral of F db with
    F(a, b) = integral of |S_a x S_b| da from left of the plate to a (Gauss-Legendre with
    ``nodes`` nodes), over the outer loop (CCW) and the holes (CW, so they subtract), on the
    dense polygons of ``tables``.
    """
    loops = [tables.polygon, *tables.hole_polygons]
    a_lo = float(tables.polygon[:, 0].min()) - 1.0
    x, w = np.polynomial.legendre.leggauss(nodes)
    total = 0.0
    for poly in loops:
        p0, p1 = poly, np.roll(poly, -1, axis=0)
        mid = 0.5 * (p0 + p1)
        half = 0.5 * (mid[:, 0] - a_lo)
        a_nodes = a_lo + half[:, None] * (x[None, :] + 1.0)
        b_nodes = np.repeat(mid[:, 1:2], nodes, axis=1)
        ab = np.column_stack([a_nodes.ravel(), b_nodes.ravel()])
        sa, sb, _ = tables.sheet.frame(ab)
        jac = np.linalg.norm(np.cross(sa, sb), axis=1).reshape(len(mid), nodes)
        f = half * (jac * w[None, :]).sum(axis=1)
        total += float(np.sum(f * (p1[:, 1] - p0[:, 1])))
    return total


def make_truth(tables: Tables, *, target: int = 1500, outline_step_mm: float = 20.0) -> PlateTruth:
    """The true plate of an outline on its sheet (exact surface for points and rims)."""
    sheet, outline = tables.sheet, tables.outline
    lo, hi = tables.bbox()
    area_layout = abs(signed_area(tables.polygon)) - sum(abs(signed_area(h)) for h in tables.hole_polygons)
    step = float(np.sqrt(area_layout / target))
    a = np.arange(lo[0] + 0.5 * step, hi[0], step)
    b = np.arange(lo[1] + 0.5 * step, hi[1], step)
    aa, bb = np.meshgrid(a, b, indexing="ij")
    ab = np.column_stack([aa.ravel(), bb.ravel()])
    ab = ab[tables.contains(ab)]
    points = sheet.exact(ab)
    normals = sheet.normals(ab)
    rim, corner_index = [], []
    for i, edge in enumerate(outline.edges):
        k = max(20, int(np.ceil(tables.length[i] / outline_step_mm)))
        t = tables.t_at(i, np.arange(k) / k)
        corner_index.append(sum(len(r) for r in rim))
        rim.append(edge.at(t))
    rim_ab = np.vstack(rim)
    holes = []
    for hole, perimeter in zip(outline.holes, tables.hole_perimeters):
        # holes have tight rounded corners (radius >= 75 mm): sample every 4 mm at least
        k = max(720, int(np.ceil(perimeter / min(outline_step_mm, 4.0))))
        holes.append(sheet.exact(hole.at(np.arange(k) / k)))
    rim_xyz = sheet.exact(rim_ab)
    return PlateTruth(surface_points=points, normals=normals, outline=rim_xyz,
                      corners=rim_xyz[np.asarray(corner_index)],
                      corner_index=np.asarray(corner_index, dtype=int), holes=tuple(holes),
                      area_mm2=area_mm2(tables), spacing_mm=step)
