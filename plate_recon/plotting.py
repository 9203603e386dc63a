"""Pictures of one plate: the classification and the deviation map (issue 6).

``plot_plate(result, "plate.png")`` draws

* panel 1, the plate seen along its normal (the plane of :func:`plate_frame`, axes e1/e2 in
  mm from the centroid): interior / boundary / corner points with different markers, the
  boundary loop in order with its four chains in four colours (arrows give the loop
  direction), the corners numbered 0-3, and the fitted surface's four edges (dashed) when
  there is a surface;
* panel 2 (reconstructions only), every point coloured by its signed distance to the fitted
  face (mm, a diverging map symmetric about 0, colour bar in mm) with RMS / max in the title.

matplotlib is an optional extra (``pip install plate-recon[plot]``); it is imported only
when a picture is drawn, and only through its object API on an Agg canvas, so drawing is
headless and never touches pyplot's global state.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import PlateReconError
from .geometry.frames import plate_frame
from .labels import BOUNDARY, CORNER, HOLE, INTERIOR

__all__ = [
    "CHAIN_COLORS",
    "CORNER_COLOR",
    "PlateDrawing",
    "PlotInfo",
    "draw_plate",
    "plate_drawing",
    "plot_plate",
    "require_matplotlib",
    "face_edges",
    "surface_outline",
]

#: Colours of chains 0-3 (blue, orange, green, purple: tab10, told apart by colour-blind
#: readers too); red is kept for the corners, grey for the interior.
CHAIN_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd")
CORNER_COLOR = "#d62728"
INTERIOR_COLOR = "#8c8c8c"
#: Colour of hole rims (loops and points).
HOLE_COLOR = "#17becf"
#: Colour of the rings the self-checks call hole-like (a small hole's rim labelled interior?).
HOLE_LIKE_COLOR = "#e377c2"
#: Surface orientation of each chain (architecture.md, fit_coons_surface).
CHAIN_EDGES = ("v=0", "u=1", "v=1", "u=0")
#: Samples per boundary curve of the fitted surface's outline.
OUTLINE_SAMPLES = 200


def require_matplotlib():
    """Import matplotlib (Agg canvas, no display needed) or explain how to install it.

    Returns:
        ``(Figure, FigureCanvasAgg)`` classes.

    Raises:
        PlateReconError: matplotlib is not installed.
    """
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as exc:
        raise PlateReconError(
            "pictures need matplotlib, an optional extra: pip install plate-recon[plot]"
        ) from exc
    return Figure, FigureCanvasAgg


@dataclass(frozen=True)
class PlateDrawing:
    """What a picture shows, already in the plate's plane (mm).

    Attributes:
        name: plate name (title).
        plane: ``(n, 2) float`` every input point in the plate plane, mm from the centroid.
        labels: ``(n,) int`` 0 interior, 1 boundary, 2 corner.
        corners: ``(c,) int`` point indices of the corners, in loop order (any number).
        chains: ``c`` arrays ``(k_i,) int`` of point indices, corner i -> corner i+1.
        outline: ``(m, 2) float`` the fitted face's edges in the plane (closed loops: the
            outline, then each hole, separated by NaN rows), or None.
        distances: ``(n,) float`` signed distances to the face, mm, or None.
        method: classifier name.
        holes: one ``(h,) int`` rim loop per hole (point indices).
        hole_like: one ``(h,) int`` loop per ring of interior points the self-checks call
            hole-like (``hole_like_rings``: a small hole's rim the classifier missed?).
        notch_like: one ``(4,) int`` polyline ``[a, c1, c2, b]`` per notch-like cell left
            closed (``bare_notches``: a notch no wider than 1.12 spacings, or the row next to
            the edge?).
    """

    name: str
    plane: np.ndarray
    labels: np.ndarray
    corners: np.ndarray
    chains: tuple[np.ndarray, ...]
    outline: np.ndarray | None = None
    distances: np.ndarray | None = None
    method: str = ""
    holes: tuple[np.ndarray, ...] = ()
    hole_like: tuple[np.ndarray, ...] = ()
    notch_like: tuple[np.ndarray, ...] = ()


@dataclass(frozen=True)
class PlotInfo:
    """Where things landed in the written PNG, for checks.

    Pixel coordinates are image pixels: x to the right from the left edge, y DOWN from the top
    edge (the row in the PNG array).

    Attributes:
        path: the PNG written.
        size_px: ``(width, height)`` of the image.
        panels: 1 (classification) or 2 (with the deviation map).
        corner_plane: ``(4, 2) float`` corners in the plate plane, mm.
        corner_pixels: ``(4, 2) float`` pixel position of each corner marker.
        axes_px: ``(left, top, right, bottom)`` pixel box of panel 1's data area.
        xlim, ylim: panel 1's data limits, mm.
        chain_colors: the four chain colours (hex).
        corner_color: colour of the corner markers (hex).
        rmse, max_error: of the distances shown (mm), None without a surface.
    """

    path: Path
    size_px: tuple[int, int]
    panels: int
    corner_plane: np.ndarray
    corner_pixels: np.ndarray
    axes_px: tuple[float, float, float, float]
    xlim: tuple[float, float]
    ylim: tuple[float, float]
    chain_colors: tuple[str, ...] = CHAIN_COLORS
    corner_color: str = CORNER_COLOR
    rmse: float | None = None
    max_error: float | None = None


def surface_outline(surface: Any, *, samples: int = OUTLINE_SAMPLES) -> np.ndarray:
    """The four boundary curves of a B-spline surface, densely sampled, as one closed loop.

    Runs v=0 (u 0->1), u=1 (v 0->1), v=1 (u 1->0), u=0 (v 1->0): the order of the chains.

    Args:
        surface: anything with ``poles`` ``(nu, nv, 3)``, ``knots_u``, ``knots_v`` (and
            optionally ``degree``, default 3), e.g. a ``SurfaceFit``; mm.
        samples: points per edge.

    Returns:
        ``(4 * samples + 1, 3) float`` mm, first point repeated at the end.
    """
    from .fitting import TrimmedSurfaceFit, trimmed_outline
    from .geometry.bspline import surface_points

    if isinstance(surface, TrimmedSurfaceFit):
        # The trimmed face's loops, each closed, NaN rows between them (one line each).
        gap = np.full((1, 3), np.nan)
        loops = [np.vstack([loop, loop[:1]]) for loop in trimmed_outline(surface)]
        return np.vstack([part for loop in loops for part in (loop, gap)][:-1])
    ku = np.asarray(surface.knots_u, dtype=float)
    kv = np.asarray(surface.knots_v, dtype=float)
    p = int(getattr(surface, "degree", 3))
    u0, u1 = ku[p], ku[-p - 1]
    v0, v1 = kv[p], kv[-p - 1]
    t = np.linspace(0.0, 1.0, samples, endpoint=False)
    u_fwd, v_fwd = u0 + t * (u1 - u0), v0 + t * (v1 - v0)
    uv = np.concatenate([
        np.column_stack([u_fwd, np.full(samples, v0)]),
        np.column_stack([np.full(samples, u1), v_fwd]),
        np.column_stack([u_fwd[::-1] + (u1 - u0) / samples, np.full(samples, v1)]),
        np.column_stack([np.full(samples, u0), v_fwd[::-1] + (v1 - v0) / samples]),
        [[u0, v0]],
    ])
    return surface_points(np.asarray(surface.poles, dtype=float), ku, kv, uv, degree=p)


def _frame_points(result: Any) -> np.ndarray:
    # The ordering step oriented the loop in the frame of the deduplicated points: use the
    # same points so the picture shows the loop counter-clockwise from corner 0 at lower left.
    dedup = getattr(result, "dedup", None)
    return np.asarray(dedup.points if dedup is not None else result.points, dtype=float)


def plate_drawing(result: Any, *, name: str | None = None) -> PlateDrawing:
    """A :class:`PlateDrawing` of a ``Classification`` or ``ReconstructionResult``.

    Uses ``points``, ``labels``, ``corners``, ``chains`` (input indices) and, when present,
    ``surface`` (local coordinates, shifted by ``origin``) and ``distances``.
    """
    points = np.asarray(result.points, dtype=float)
    centroid, frame = plate_frame(_frame_points(result))
    to_plane = frame[:2].T
    outline = None
    surface = getattr(result, "surface", None)
    if surface is not None:
        origin = np.asarray(getattr(result, "origin", np.zeros(3)), dtype=float)
        outline = (surface_outline(surface) + origin - centroid) @ to_plane
    distances = getattr(result, "distances", None)
    if name is None:
        source = getattr(result, "source", None)
        name = Path(source).stem if source else "plate"
    return PlateDrawing(
        name=name,
        plane=(points - centroid) @ to_plane,
        labels=np.asarray(result.labels),
        corners=np.asarray(result.corners, dtype=int),
        chains=tuple(np.asarray(c, dtype=int) for c in result.chains),
        outline=outline,
        distances=None if distances is None else np.asarray(distances, dtype=float),
        method=str(getattr(result, "method", "")),
        holes=tuple(np.asarray(h, dtype=int) for h in getattr(result, "holes", ())),
        hole_like=tuple(getattr(result, "hole_like_loops", ())),
        notch_like=tuple(getattr(result, "notch_like_cells", ())),
    )


def plot_plate(result: Any, path: str | os.PathLike, *, title: str | None = None,
               dpi: int = 100) -> PlotInfo:
    """Write the picture of one plate to ``path`` (PNG).

    Args:
        result: a ``Classification`` (panel 1 only) or ``ReconstructionResult`` (both panels).
        path: PNG file to write (atomically).
        title: figure title (default: the input file's name).
        dpi: pixels per inch; the image is 15 x 6.5 in (2 panels) or 8 x 6.5 in.

    Returns:
        :class:`PlotInfo` with the image size and the corners' pixel positions.

    Raises:
        PlateReconError: matplotlib missing.
    """
    return draw_plate(plate_drawing(result), path, title=title, dpi=dpi)


def _plot_loop(ax, plane: np.ndarray, drawing: PlateDrawing) -> None:
    """Chains as thick coloured lines with an arrow at their middle (loop direction)."""
    for i, chain in enumerate(drawing.chains):
        xy = plane[chain]
        color = CHAIN_COLORS[i % 4]
        edge = f" ({CHAIN_EDGES[i]})" if len(drawing.chains) == 4 else ""
        ax.plot(xy[:, 0], xy[:, 1], "-", color=color, lw=3.5, alpha=0.9, zorder=2,
                solid_capstyle="round", label=f"chain {i}{edge}")
        if len(xy) >= 2:
            mid = (len(xy) - 1) // 2
            a, b = xy[mid], xy[mid + 1]
            ax.annotate("", xy=a + 0.6 * (b - a), xytext=a + 0.4 * (b - a), zorder=3,
                        arrowprops={"arrowstyle": "-|>,head_length=0.8,head_width=0.45",
                                    "color": color, "lw": 0, "shrinkA": 0, "shrinkB": 0})


def _plot_rings(ax, plane: np.ndarray, rings: tuple[np.ndarray, ...], *, color: str,
                lw: float, label: str, names, closed: bool = True, style: str = "-") -> None:
    """Loops of points (``rings``, point indices; ``closed=False``: open polylines), the
    first one labelled in the legend, each named at its centre (``names(j)``)."""
    for j, ring in enumerate(rings):
        xy = plane[np.append(ring, ring[:1]) if closed else ring]
        ax.plot(xy[:, 0], xy[:, 1], style, color=color, lw=lw, alpha=0.9, zorder=2,
                label=label if j == 0 else None)
        ax.annotate(names(j), xy=plane[ring].mean(axis=0), ha="center", va="center",
                    fontsize=12, fontweight="bold", color=color, zorder=8)


def _plot_holes(ax, plane: np.ndarray, drawing: PlateDrawing) -> None:
    """Each hole's rim as a closed loop, numbered H1, H2, ... at its centre."""
    _plot_rings(ax, plane, drawing.holes, color=HOLE_COLOR, lw=3.0, label="hole rim",
                names=lambda j: f"H{j + 1}")


def _plot_hole_like(ax, plane: np.ndarray, drawing: PlateDrawing) -> None:
    """Each hole-like ring as a closed loop with a question mark at its centre: a hole the
    user may count (``--holes N``)."""
    _plot_rings(ax, plane, drawing.hole_like, color=HOLE_LIKE_COLOR, lw=2.5,
                label="hole-like ring (a hole? --holes N)", names=lambda j: "?")


def _plot_notch_like(ax, plane: np.ndarray, drawing: PlateDrawing) -> None:
    """Each notch-like cell as a dashed line round the notch it could be (mouth corner, inner
    corners, mouth corner) with a question mark inside: a notch, or the row next to the edge?"""
    _plot_rings(ax, plane, drawing.notch_like, color=HOLE_LIKE_COLOR, lw=2.5,
                label="notch-like cell (a notch? measure its sides)", names=lambda j: "?",
                closed=False, style="--")


def _plot_classes(ax, plane: np.ndarray, labels: np.ndarray) -> None:
    inner = labels == INTERIOR
    edge = labels == BOUNDARY
    ax.scatter(plane[inner, 0], plane[inner, 1], s=16, c=INTERIOR_COLOR, marker="o",
               linewidths=0, zorder=4, label=f"interior ({int(inner.sum())})")
    ax.scatter(plane[edge, 0], plane[edge, 1], s=30, facecolors="white", edgecolors="black",
               marker="s", linewidths=1.0, zorder=5, label=f"boundary ({int(edge.sum())})")
    rim = labels == HOLE
    if rim.any():
        ax.scatter(plane[rim, 0], plane[rim, 1], s=36, facecolors="white", edgecolors=HOLE_COLOR,
                   marker="D", linewidths=1.2, zorder=5, label=f"hole ({int(rim.sum())})")


def _plot_corners(ax, plane: np.ndarray, corners: np.ndarray, labels: np.ndarray) -> None:
    xy = plane[corners]
    ax.scatter(xy[:, 0], xy[:, 1], s=320, c=CORNER_COLOR, marker="*", edgecolors="black",
               linewidths=0.8, zorder=7, label=f"corner ({int((labels == CORNER).sum())})")
    centre = plane.mean(axis=0)
    for i, p in enumerate(xy):
        # Push the number outwards, away from the plate, so it covers no point.
        out = p - centre
        out = out / (np.linalg.norm(out) or 1.0)
        ax.annotate(str(i), xy=p, xytext=tuple(16 * out), textcoords="offset points",
                    ha="center", va="center", fontsize=13, fontweight="bold", zorder=8,
                    bbox={"boxstyle": "circle,pad=0.2", "fc": "white", "ec": CORNER_COLOR})


def _pad_limits(ax, plane: np.ndarray) -> None:
    lo, hi = plane.min(axis=0), plane.max(axis=0)
    pad = 0.08 * float(max(hi - lo)) or 1.0
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("e1 (mm, in the plate plane)")
    ax.set_ylabel("e2 (mm)")
    ax.grid(True, color="#e6e6e6", lw=0.6, zorder=0)


def _deviation_panel(fig, ax, plane: np.ndarray, drawing: PlateDrawing) -> tuple[float, float]:
    from matplotlib.colors import Normalize

    d = drawing.distances
    rmse = float(np.sqrt(np.mean(d**2)))
    worst = int(np.argmax(np.abs(d)))
    max_error = float(abs(d[worst]))
    limit = max_error if max_error > 0 else 1e-3
    loop = np.concatenate([c[:-1] for c in drawing.chains] + [drawing.chains[0][:1]])
    ax.plot(plane[loop, 0], plane[loop, 1], "-", color="#bdbdbd", lw=1.2, zorder=1)
    for hole in drawing.holes:
        ring = np.append(hole, hole[:1])
        ax.plot(plane[ring, 0], plane[ring, 1], "-", color="#bdbdbd", lw=1.2, zorder=1)
    if drawing.outline is not None:
        ax.plot(drawing.outline[:, 0], drawing.outline[:, 1], "--", color="black", lw=0.8,
                zorder=2)
    # The grey edge keeps points with ~0 distance (white in the map) visible.
    sc = ax.scatter(plane[:, 0], plane[:, 1], c=d, cmap="RdBu_r",
                    norm=Normalize(vmin=-limit, vmax=limit), s=46, edgecolors="#555555",
                    linewidths=0.5, zorder=3)
    ax.scatter(plane[worst, 0], plane[worst, 1], s=260, facecolors="none", edgecolors="black",
               linewidths=1.5, zorder=4)
    ax.annotate(f"max {d[worst]:+.3g} mm", xy=plane[worst], xytext=(12, -14),
                textcoords="offset points", fontsize=9, zorder=5,
                bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.8})
    bar = fig.colorbar(sc, ax=ax, shrink=0.85, pad=0.02)
    bar.set_label("signed distance to the fitted face (mm)")
    ax.set_title(f"deviation: RMS {rmse:.3g} mm, max {max_error:.3g} mm  "
                 f"({len(d)} points)")
    _pad_limits(ax, plane)
    return rmse, max_error


def draw_plate(drawing: PlateDrawing, path: str | os.PathLike, *, title: str | None = None,
               dpi: int = 100) -> PlotInfo:
    """Render a :class:`PlateDrawing` to a PNG (see :func:`plot_plate`)."""
    from .io import atomic_write

    Figure, FigureCanvasAgg = require_matplotlib()
    with_map = drawing.distances is not None and len(drawing.distances) > 0
    panels = 2 if with_map else 1
    fig = Figure(figsize=(15.0 if with_map else 8.0, 6.5), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)  # attaches itself to fig: headless Agg rendering
    axes = fig.subplots(1, panels, squeeze=False)[0]
    ax = axes[0]
    plane, labels = drawing.plane, drawing.labels
    _plot_loop(ax, plane, drawing)
    _plot_holes(ax, plane, drawing)
    _plot_hole_like(ax, plane, drawing)
    _plot_notch_like(ax, plane, drawing)
    if drawing.outline is not None:
        ax.plot(drawing.outline[:, 0], drawing.outline[:, 1], "--", color="black", lw=1.0,
                zorder=6, label="fitted surface edge")
    _plot_classes(ax, plane, labels)
    _plot_corners(ax, plane, drawing.corners, labels)
    _pad_limits(ax, plane)
    method = f" ({drawing.method})" if drawing.method else ""
    ax.set_title(f"classification{method}: {len(plane)} points, "
                 f"{int((labels != INTERIOR).sum())} on the boundary")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=4, fontsize=8.5,
              frameon=False, markerscale=0.8)
    rmse = max_error = None
    if with_map:
        rmse, max_error = _deviation_panel(fig, axes[1], plane, drawing)
    fig.suptitle(title if title is not None else drawing.name, fontsize=14, fontweight="bold")
    path = Path(path)
    with atomic_write(path, binary=True) as tmp, open(tmp, "wb") as fh:
        fig.savefig(fh, format="png", dpi=dpi)
    # Read pixel positions after saving: the save ran the final layout (constrained layout
    # and the equal aspect move the axes box at draw time), at the same dpi as the file.
    width, height = (int(round(v)) for v in fig.bbox.size)
    display = ax.transData.transform(plane[drawing.corners])
    corner_px = np.column_stack([display[:, 0], height - display[:, 1]])
    box = ax.get_window_extent()
    axes_px = (float(box.x0), float(height - box.y1), float(box.x1), float(height - box.y0))
    return PlotInfo(
        path=path,
        size_px=(width, height),
        panels=panels,
        corner_plane=plane[drawing.corners].copy(),
        corner_pixels=corner_px,
        axes_px=axes_px,
        xlim=tuple(float(v) for v in ax.get_xlim()),
        ylim=tuple(float(v) for v in ax.get_ylim()),
        rmse=rmse,
        max_error=max_error,
    )


# ------------------------------------------------------------ pictures from batch outputs

FACE_SUFFIXES = (".step", ".stp", ".igs", ".iges")


def bspline_of_face(face: Any) -> Any:
    """The B-spline surface under an OCCT face as numpy arrays (ship coordinates, mm).

    Returns:
        an object with ``poles`` ``(nu, nv, 3)``, ``knots_u`` ``(nu + p + 1,)``,
        ``knots_v``, ``degree`` (what :func:`surface_outline` and
        ``fitting.surface_distances`` take).

    Raises:
        PlateReconError: the face is not on a non-rational B-spline surface of equal degrees.
    """
    from types import SimpleNamespace

    from OCP.BRep import BRep_Tool
    from OCP.Geom import Geom_BSplineSurface, Geom_RectangularTrimmedSurface

    surface = BRep_Tool.Surface_s(face)
    while isinstance(surface, Geom_RectangularTrimmedSurface):
        surface = surface.BasisSurface()
    if not isinstance(surface, Geom_BSplineSurface):
        raise PlateReconError(f"the face is on a {type(surface).__name__}, not a B-spline surface")
    if surface.IsURational() or surface.IsVRational() or surface.UDegree() != surface.VDegree():
        raise PlateReconError("the face's B-spline surface is rational or of unequal degrees")
    nu, nv = surface.NbUPoles(), surface.NbVPoles()
    poles = np.array([[[surface.Pole(i, j).X(), surface.Pole(i, j).Y(), surface.Pole(i, j).Z()]
                       for j in range(1, nv + 1)] for i in range(1, nu + 1)])

    def sequence(arr) -> np.ndarray:
        return np.array([arr.Value(i) for i in range(arr.Lower(), arr.Upper() + 1)])

    return SimpleNamespace(poles=poles, knots_u=sequence(surface.UKnotSequence()),
                           knots_v=sequence(surface.VKnotSequence()), degree=surface.UDegree())


def drawing_from_report(report_path: str | os.PathLike, *,
                        points_path: str | os.PathLike | None = None) -> PlateDrawing:
    """A :class:`PlateDrawing` rebuilt from what a batch run wrote for one plate.

    Reads the JSON report (labels, corners, chains), the input point file it names (or
    ``points_path``) and the first STEP / IGES file among its outputs; the outline and the
    distances are those of the face in that file, so the picture checks the file itself.

    Raises:
        PlateReconError: unreadable report, missing input file, or no readable face.
    """
    import json

    from .io import read_points
    from .labels import LABEL_NAMES

    report_path = Path(report_path)
    try:
        report = json.loads(report_path.read_text(encoding="utf-8"))
        labels = np.array([LABEL_NAMES.index(n) for n in report["labels"]], dtype=np.int8)
        corners = np.asarray(report["corners"], dtype=int)
        chains = tuple(np.asarray(c, dtype=int) for c in report["boundary"])
        holes = tuple(np.asarray(h, dtype=int) for h in report.get("holes", []))
        hole_like = tuple(np.asarray(h, dtype=int) for h in report.get("hole_like", []))
        notch_like = tuple(np.asarray(c, dtype=int) for c in report.get("notch_like", []))
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise PlateReconError(f"{report_path}: not a plate report ({exc})") from exc
    source = points_path if points_path is not None else report.get("input")
    if not source:
        raise PlateReconError(f"{report_path}: the report names no input file")
    points = read_points(source, units=report.get("units", "mm")).points
    if len(points) != len(labels):
        raise PlateReconError(f"{source}: {len(points)} points but the report labels "
                              f"{len(labels)}; the file changed since the batch ran")
    centroid, frame = plate_frame(points)
    to_plane = frame[:2].T
    outline = distances = None
    faces = [Path(p) for p in report.get("outputs", []) if Path(p).suffix.lower() in FACE_SUFFIXES]
    if faces:
        from cad_export import read_faces

        from .fitting import surface_distances

        face_path = faces[0] if faces[0].is_absolute() else report_path.parent / faces[0].name
        if not face_path.exists():
            face_path = faces[0]
        found = read_faces(face_path)
        if len(found) != 1:
            raise PlateReconError(f"{face_path}: expected one face, found {len(found)}")
        surface = bspline_of_face(found[0])
        trimmed = (report.get("surface") or {}).get("kind") == "trimmed"
        edges = face_edges(found[0]) if trimmed else surface_outline(surface)
        outline = (edges - centroid) @ to_plane
        distances, _ = surface_distances(surface, points)
    return PlateDrawing(name=report_path.stem, plane=(points - centroid) @ to_plane,
                        labels=labels, corners=corners, chains=chains, outline=outline,
                        distances=distances, method=str(report.get("method", "")),
                        holes=holes, hole_like=hole_like, notch_like=notch_like)


def face_edges(face: Any, *, samples: int = OUTLINE_SAMPLES) -> np.ndarray:
    """The edges of an OCCT face, wire by wire, as closed polylines ``(m, 3)`` mm with NaN rows
    between the wires (as :func:`surface_outline` gives them): a trimmed face's outline and
    holes, a four-sided face's four edges."""
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.BRepTools import BRepTools_WireExplorer
    from OCP.TopAbs import TopAbs_REVERSED, TopAbs_WIRE
    from OCP.TopExp import TopExp_Explorer

    from cad_export import topods_cast

    parts = []
    explorer = TopExp_Explorer(face, TopAbs_WIRE)
    while explorer.More():
        wire = topods_cast(explorer.Current(), "Wire")
        ring = []
        edges = BRepTools_WireExplorer(wire)
        while edges.More():
            curve = BRepAdaptor_Curve(edges.Current())
            t = np.linspace(curve.FirstParameter(), curve.LastParameter(), samples)
            xyz = np.array([[p.X(), p.Y(), p.Z()] for p in map(curve.Value, t)])
            ring.append(xyz[::-1] if edges.Current().Orientation() == TopAbs_REVERSED else xyz)
            edges.Next()
        if ring:
            parts.append(np.vstack(ring))
            parts.append(np.full((1, 3), np.nan))
        explorer.Next()
    if not parts:
        raise PlateReconError("the face has no edges")
    return np.vstack(parts[:-1])


def plot_batch(out_dir: str | os.PathLike, *, force: bool = False,
               dpi: int = 72) -> dict[str, str]:
    """Write ``OUT_DIR/<name>.png`` for every plate report ``OUT_DIR/<name>.json``.

    A picture newer than its report is kept unless ``force``. One plate's failure costs only
    its picture.

    Returns:
        ``{name: error message}`` for the plates that got no picture.
    """
    import json

    failures: dict[str, str] = {}
    for report in sorted(Path(out_dir).glob("*.json")):
        png = report.with_suffix(".png")
        try:
            content = json.loads(report.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            failures[report.stem] = f"{report}: unreadable report ({exc})"
            continue
        if not isinstance(content, dict) or "labels" not in content:
            continue  # a failed plate's report, or not a plate report: nothing to draw
        if isinstance(content.get("compare"), dict):  # batch --design: the deviation map too
            from .asbuilt.plotting import plot_compare_report

            error = plot_compare_report(report, content["compare"], force=force, dpi=dpi)
            if error:
                failures[report.stem] = error
        if not force and png.exists() and png.stat().st_mtime >= report.stat().st_mtime:
            continue
        try:
            draw_plate(drawing_from_report(report), png, dpi=dpi)
        except PlateReconError as exc:
            failures[report.stem] = str(exc)
    return failures
