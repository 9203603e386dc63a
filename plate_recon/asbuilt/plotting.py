"""The deviation map: a compared plate seen along its design face's normal.

``plot_deviation_map(result, "dev.png")`` draws, in the plane of the design outline (the
frame of :func:`plate_recon.geometry.frames.plate_frame`, mm from its centroid):

* the design outline (black) and every measured point, registered, coloured by its deviation
  along the design normal on a diverging map symmetric about 0 (blue below the face, red
  above it), with the deviation interpolated between the points (filled contours on their
  triangulation, clipped to the outline);
* the tolerance band: the contour lines at -tol and +tol (dashed), and the two tolerance
  values marked on the colour bar;
* every point outside the tolerance circled in black.

The title gives the verdict, RMS / max / p95 and the tolerance. matplotlib is used as in
:mod:`plate_recon.plotting` (object API, Agg canvas, atomic write).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..geometry.frames import plate_frame
from ..plotting import _pad_limits, require_matplotlib

__all__ = ["DEVIATION_SUFFIX", "DeviationDrawing", "DeviationPlotInfo", "deviation_drawing",
           "draw_deviation_map", "drawing_from_compare_report", "plot_compare_report",
           "plot_deviation_map"]

#: Filled contour levels of the interpolated map.
MAP_LEVELS = 21
#: A batch plate's deviation map: OUT_DIR/<name> + this (beside its <name>.png).
DEVIATION_SUFFIX = ".dev.png"


@dataclass(frozen=True)
class DeviationDrawing:
    """What a deviation map shows, already in the design outline's plane (mm).

    Attributes:
        name: plate name (title).
        outline: ``(m, 2)`` the design outline, closed by the drawing.
        points: ``(n, 2)`` the registered points.
        deviations: ``(n,)`` mm along the design normal.
        tolerance_mm: the verdict's tolerance.
        caption: one line under the title (align mode, face, ...).
    """

    name: str
    outline: np.ndarray
    points: np.ndarray
    deviations: np.ndarray
    tolerance_mm: float
    caption: str = ""

    @property
    def outside(self) -> np.ndarray:
        return np.flatnonzero(np.abs(self.deviations) > self.tolerance_mm)


@dataclass(frozen=True)
class DeviationPlotInfo:
    """What landed in the PNG (for checks).

    Attributes:
        path: the PNG written.
        size_px: ``(width, height)``.
        outside: ``(k,)`` indices of the circled points.
        limit_mm: the colour scale runs from -limit to +limit.
        tolerance_mm: the band marked.
        contoured: whether the interpolated map was drawn (needs 3 points not on a line).
    """

    path: Path
    size_px: tuple[int, int]
    outside: np.ndarray
    limit_mm: float
    tolerance_mm: float
    contoured: bool


def _to_plane(outline_xyz: np.ndarray, points_xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    centroid, frame = plate_frame(outline_xyz)
    to_plane = frame[:2].T
    return (outline_xyz - centroid) @ to_plane, (points_xyz - centroid) @ to_plane


def deviation_drawing(result: Any, *, name: str | None = None) -> DeviationDrawing:
    """A :class:`DeviationDrawing` of a :class:`~plate_recon.asbuilt.ComparisonResult`."""
    outline, points = _to_plane(result.face.outline.points, result.registered)
    if name is None:
        name = Path(result.source).stem if result.source else "plate"
    caption = (f"align {result.align}, {result.design.name} face {result.face.index}, "
               f"{len(points)} points")
    return DeviationDrawing(name=name, outline=outline, points=points,
                            deviations=np.asarray(result.deviations, dtype=float),
                            tolerance_mm=float(result.tolerance_mm), caption=caption)


def drawing_from_compare_report(report: dict, *, name: str, base: Path | None = None
                                ) -> DeviationDrawing:
    """A :class:`DeviationDrawing` rebuilt from a comparison report (``compare`` JSON, or the
    ``"compare"`` part of a batch report): the input points moved by its transform, the
    outline of the design face it names (read again, so the picture checks the files).

    Raises:
        PlateReconError: the report, its point file or its design cannot be read.
    """
    from ..errors import PlateReconError
    from ..io import read_points
    from .design import read_design

    try:
        transform = np.asarray(report["transform"], dtype=float)
        deviations = np.asarray(report["deviations_mm"], dtype=float)
        source, design_path = report["input"], Path(report["design"])
        face_index, tolerance = int(report["face"]), float(report["tolerance_mm"])
    except (KeyError, TypeError, ValueError) as exc:
        raise PlateReconError(f"{name}: not a comparison report ({exc})") from exc
    if not source:
        raise PlateReconError(f"{name}: the comparison report names no input file")
    if not design_path.is_absolute() and base is not None and not design_path.exists():
        design_path = base / design_path
    points = read_points(source, units=report.get("units", "mm")).points
    if len(points) != len(deviations) or transform.shape != (4, 4):
        raise PlateReconError(f"{source}: {len(points)} points but the report has "
                              f"{len(deviations)} deviations; the file changed since")
    face = read_design(design_path).face(face_index)
    registered = points @ transform[:3, :3].T + transform[:3, 3]
    outline, plane = _to_plane(face.outline.points, registered)
    caption = (f"align {report.get('align', '?')}, {design_path.name} face {face_index}, "
               f"{len(plane)} points")
    return DeviationDrawing(name=name, outline=outline, points=plane, deviations=deviations,
                            tolerance_mm=tolerance, caption=caption)


def plot_deviation_map(result: Any, path: str | os.PathLike, *, title: str | None = None,
                       dpi: int = 100) -> DeviationPlotInfo:
    """Write the deviation map of a comparison to ``path`` (PNG, atomically).

    Raises:
        PlateReconError: matplotlib missing.
    """
    return draw_deviation_map(deviation_drawing(result), path, title=title, dpi=dpi)


def _contour(ax, drawing: DeviationDrawing, norm, cmap) -> bool:
    """Filled contours of the deviation between the points, inside the outline; the
    tolerance lines. False when the points cannot be triangulated."""
    from matplotlib.path import Path as MplPath
    from matplotlib.tri import Triangulation

    pts, d, tol = drawing.points, drawing.deviations, drawing.tolerance_mm
    if len(pts) < 3:
        return False
    try:
        tri = Triangulation(pts[:, 0], pts[:, 1])
    except (ValueError, RuntimeError):  # collinear points: no triangle
        return False
    centres = pts[tri.triangles].mean(axis=1)
    tri.set_mask(~MplPath(drawing.outline).contains_points(centres))
    if tri.mask.all():
        return False
    levels = np.linspace(norm.vmin, norm.vmax, MAP_LEVELS)
    ax.tricontourf(tri, d, levels=levels, cmap=cmap, norm=norm, alpha=0.8, zorder=1,
                   extend="both")
    if np.any(np.abs(d) > tol) or np.ptp(d) > 0:
        lines = ax.tricontour(tri, d, levels=[-tol, tol], colors="black", linewidths=1.1,
                              linestyles="dashed", zorder=2)
        if lines.allsegs and any(len(s) for s in lines.allsegs):
            ax.clabel(lines, fmt={-tol: f"-{tol:.3g}", tol: f"+{tol:.3g}"}, fontsize=8)
    return True


def draw_deviation_map(drawing: DeviationDrawing, path: str | os.PathLike, *,
                       title: str | None = None, dpi: int = 100) -> DeviationPlotInfo:
    """Render a :class:`DeviationDrawing` to a PNG (see :func:`plot_deviation_map`)."""
    from matplotlib.colors import Normalize

    from ..io import atomic_write

    Figure, FigureCanvasAgg = require_matplotlib()
    d, tol = drawing.deviations, drawing.tolerance_mm
    worst = float(np.max(np.abs(d))) if d.size else 0.0
    limit = 1.05 * max(worst, 1.25 * tol)
    norm = Normalize(vmin=-limit, vmax=limit)
    cmap = "RdBu_r"
    span = np.ptp(drawing.outline, axis=0)
    aspect = float(span[0] / span[1]) if span[1] > 0 else 1.0
    width = float(np.clip(3.0 + 5.0 * aspect, 7.0, 15.0))
    fig = Figure(figsize=(width, 6.5), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    contoured = _contour(ax, drawing, norm, cmap)
    loop = np.vstack([drawing.outline, drawing.outline[:1]])
    ax.plot(loop[:, 0], loop[:, 1], "-", color="black", lw=1.6, zorder=3, label="design outline")
    sc = ax.scatter(drawing.points[:, 0], drawing.points[:, 1], c=d, cmap=cmap, norm=norm, s=40,
                    edgecolors="#444444", linewidths=0.6, zorder=4)
    outside = drawing.outside
    if outside.size:
        ax.scatter(drawing.points[outside, 0], drawing.points[outside, 1], s=230,
                   facecolors="none", edgecolors="black", linewidths=1.6, zorder=5,
                   label=f"outside +-{tol:.3g} mm ({outside.size})")
    if d.size:
        i = int(np.argmax(np.abs(d)))
        ax.annotate(f"{d[i]:+.2f} mm", xy=drawing.points[i], xytext=(10, 10),
                    textcoords="offset points", fontsize=9, zorder=6,
                    bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.85})
    bar = fig.colorbar(sc, ax=ax, shrink=0.9, pad=0.02)
    bar.set_label("deviation along the design normal (mm); dashed: tolerance")
    for v in (-tol, tol):
        bar.ax.axhline(v, color="black", lw=2.0, ls="--")
    ticks = [t for t in bar.get_ticks() if -limit <= t <= limit and abs(abs(t) - tol) > 0.08 * tol]
    bar.set_ticks(sorted([*ticks, -tol, tol]))
    for label in bar.ax.get_yticklabels():
        if abs(abs(label.get_position()[1]) - tol) < 1e-9 * max(tol, 1.0):
            label.set_fontweight("bold")
    _pad_limits(ax, np.vstack([drawing.outline, drawing.points]))
    ax.set_xlabel("e1 (mm, in the design plate's plane)")
    if outside.size:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, fontsize=8.5,
                  frameon=False)
    rms = float(np.sqrt(np.mean(d**2))) if d.size else 0.0
    p95 = float(np.percentile(np.abs(d), 95)) if d.size else 0.0
    verdict = "within tolerance" if not outside.size else f"OUT OF TOLERANCE ({outside.size} points)"
    ax.set_title(f"{drawing.caption}\nRMS {rms:.2f} mm, max {worst:.2f} mm, p95 {p95:.2f} mm, "
                 f"tolerance +-{tol:.3g} mm", fontsize=10)
    fig.suptitle(f"{title if title is not None else drawing.name}: {verdict}", fontsize=13,
                 fontweight="bold")
    path = Path(path)
    with atomic_write(path, binary=True) as tmp, open(tmp, "wb") as fh:
        fig.savefig(fh, format="png", dpi=dpi)
    size = tuple(int(round(v)) for v in fig.bbox.size)
    return DeviationPlotInfo(path=path, size_px=size, outside=outside, limit_mm=limit,
                             tolerance_mm=tol, contoured=contoured)


def plot_compare_report(report_path: Path, compare_report: dict, *, force: bool = False,
                        dpi: int = 72) -> str | None:
    """Draw ``OUT_DIR/<name>.dev.png`` of a batch plate from the comparison in its report
    (kept when newer than the report, unless ``force``); the error message, or None."""
    from ..errors import PlateReconError

    png = report_path.with_name(report_path.stem + DEVIATION_SUFFIX)
    if not force and png.exists() and png.stat().st_mtime >= report_path.stat().st_mtime:
        return None
    try:
        drawing = drawing_from_compare_report(compare_report, name=report_path.stem,
                                              base=report_path.parent)
        draw_deviation_map(drawing, png, dpi=dpi)
    except PlateReconError as exc:
        return str(exc)
    return None
