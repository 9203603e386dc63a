"""``plate-recon view``: an interactive 3D view of a plate, as one self-contained HTML file.

The page holds the data (points, labels, distances, iso-parameter lines of the surface) as
inline JSON and about fifty lines of inline JavaScript that draw them on a ``<canvas>``
(orthographic projection; drag to rotate, wheel to zoom, ``d`` to switch between label and
deviation colours). No WebGL library, no network, no server: it opens from disk in any
browser. With ocp-vscode installed, :func:`show_in_ocp_vscode` sends the face there instead.
"""

from __future__ import annotations

import html
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import PlateReconError
from .io import write_text_atomic
from .plotting import (
    CORNER_COLOR,
    FACE_SUFFIXES,
    HOLE_COLOR,
    INTERIOR_COLOR,
    bspline_of_face,
    face_edges,
    surface_outline,
)

__all__ = ["Scene", "scene_from_face_file", "scene_from_result", "show_in_ocp_vscode", "view",
           "write_view_html"]

#: Iso-parameter lines per direction, and samples along each.
ISO_LINES = 11
ISO_SAMPLES = 64
LABEL_COLORS = (INTERIOR_COLOR, "#222222", CORNER_COLOR, HOLE_COLOR)


@dataclass(frozen=True)
class Scene:
    """What the 3D view shows, mm, relative to ``centre``.

    Attributes:
        name: title.
        centre: ``(3,) float`` ship coordinates of the scene origin, mm.
        points: ``(n, 3) float`` points, or ``(0, 3)``.
        labels: ``(n,) int`` 0/1/2/3 (interior, boundary, corner, hole rim), or None.
        distances: ``(n,) float`` signed distances to the face, mm, or None.
        lines: ``(m, k, 3) float`` iso-parameter lines of the surfaces (``m`` lines of ``k``
            points), or ``(0, k, 3)``.
        loops: the faces' edges, one closed ``(k_i, 3) float`` polyline per wire (outline,
            holes).
    """

    name: str
    centre: np.ndarray
    points: np.ndarray
    labels: np.ndarray | None
    distances: np.ndarray | None
    lines: np.ndarray
    loops: tuple[np.ndarray, ...] = ()


def _split_loops(polyline: np.ndarray) -> tuple[np.ndarray, ...]:
    """Closed polylines separated by NaN rows (``plotting.surface_outline``) -> a tuple."""
    gaps = np.flatnonzero(np.isnan(polyline[:, 0]))
    parts = (part[~np.isnan(part[:, 0])] for part in np.split(polyline, gaps))
    return tuple(part for part in parts if len(part) > 1)


def _iso_lines(surface: Any) -> np.ndarray:
    """``(2 * ISO_LINES, ISO_SAMPLES, 3)`` u- and v-iso-lines of a B-spline surface, mm."""
    from .geometry.bspline import surface_grid

    ku, kv = np.asarray(surface.knots_u, float), np.asarray(surface.knots_v, float)
    p = int(getattr(surface, "degree", 3))
    poles = np.asarray(surface.poles, float)
    u_iso = np.linspace(ku[p], ku[-p - 1], ISO_LINES)
    v_iso = np.linspace(kv[p], kv[-p - 1], ISO_LINES)
    u_fine = np.linspace(ku[p], ku[-p - 1], ISO_SAMPLES)
    v_fine = np.linspace(kv[p], kv[-p - 1], ISO_SAMPLES)
    along_v = surface_grid(poles, ku, kv, u_iso, v_fine, degree=p)  # (ISO_LINES, SAMPLES, 3)
    along_u = surface_grid(poles, ku, kv, u_fine, v_iso, degree=p).transpose(1, 0, 2)
    return np.concatenate([along_v, along_u])


def scene_from_result(result: Any, *, name: str | None = None) -> Scene:
    """A :class:`Scene` of a ``Classification`` or ``ReconstructionResult``."""
    points = np.asarray(result.points, dtype=float)
    centre = points.mean(axis=0)
    lines = np.zeros((0, ISO_SAMPLES, 3))
    loops: tuple[np.ndarray, ...] = ()
    surface = getattr(result, "surface", None)
    if surface is not None:
        shift = np.asarray(result.origin, float) - centre
        lines = _iso_lines(surface) + shift
        loops = _split_loops(surface_outline(surface) + shift)
    distances = getattr(result, "distances", None)
    source = getattr(result, "source", None)
    return Scene(name=name or (Path(source).stem if source else "plate"), centre=centre,
                 points=points - centre, labels=np.asarray(result.labels),
                 distances=None if distances is None else np.asarray(distances, float),
                 lines=lines, loops=loops)


def scene_from_face_file(path: str | os.PathLike) -> Scene:
    """A :class:`Scene` of every face of a STEP / IGES file (read with ``cad_export``)."""
    from cad_export import read_faces

    path = Path(path)
    faces = read_faces(path)
    if not faces:
        raise PlateReconError(f"{path}: no face to show")
    lines = np.concatenate([_iso_lines(bspline_of_face(f)) for f in faces])
    loops = [loop for f in faces for loop in _split_loops(face_edges(f))]
    centre = np.concatenate([lines.reshape(-1, 3), *loops]).mean(axis=0)
    return Scene(name=path.stem, centre=centre, points=np.zeros((0, 3)), labels=None,
                 distances=None, lines=lines - centre, loops=tuple(loop - centre for loop in loops))


_SCRIPT = """
var S = JSON.parse(document.getElementById("scene").textContent);
var cv = document.getElementById("view"), g = cv.getContext("2d");
var yaw = -0.6, pitch = 0.9, zoom = 1, byDev = false, drag = null;
var all = S.points.concat([].concat.apply([], S.lines)), R = 1;
all.forEach(function (p) { R = Math.max(R, Math.hypot(p[0], p[1], p[2])); });
var lim = S.dlim || 1;
function devColor(d) {  // blue - white - red, symmetric about 0
  var t = Math.max(-1, Math.min(1, d / lim)), a = Math.round(255 * (1 - Math.abs(t)));
  return t > 0 ? "rgb(255," + a + "," + a + ")" : "rgb(" + a + "," + a + ",255)";
}
function draw() {
  var w = cv.width = cv.clientWidth, h = cv.height = cv.clientHeight, s = zoom * 0.45 * Math.min(w, h) / R;
  var cy = Math.cos(yaw), sy = Math.sin(yaw), cp = Math.cos(pitch), sp = Math.sin(pitch);
  function P(p) {  // rotate about z (yaw), then about x (pitch); orthographic
    var x = cy * p[0] - sy * p[1], y = sy * p[0] + cy * p[1];
    return [w / 2 + s * x, h / 2 - s * (cp * p[2] + sp * y), sp * p[2] - cp * y];
  }
  g.clearRect(0, 0, w, h); g.strokeStyle = "#4a6fa5"; g.lineWidth = 1;
  S.lines.forEach(function (l) {
    g.beginPath();
    l.forEach(function (p, i) { var q = P(p); i ? g.lineTo(q[0], q[1]) : g.moveTo(q[0], q[1]); });
    g.stroke();
  });
  g.strokeStyle = "#111"; g.lineWidth = 2.2;  // the faces' edges: outline and holes
  S.loops.forEach(function (l) {
    g.beginPath();
    l.forEach(function (p, i) { var q = P(p); i ? g.lineTo(q[0], q[1]) : g.moveTo(q[0], q[1]); });
    g.closePath(); g.stroke();
  });
  var order = S.points.map(function (p, i) { return [P(p), i]; });
  order.sort(function (a, b) { return a[0][2] - b[0][2]; });  // far first: near points on top
  order.forEach(function (e) {
    var q = e[0], i = e[1], corner = S.labels && S.labels[i] === 2;
    g.fillStyle = byDev && S.dist ? devColor(S.dist[i]) : (S.labels ? S.colors[S.labels[i]] : "#222");
    g.beginPath(); g.arc(q[0], q[1], corner ? 6 : 3.5, 0, 2 * Math.PI); g.fill();
    g.strokeStyle = "#333"; g.lineWidth = 0.5; g.stroke();
  });
  document.getElementById("mode").textContent = byDev && S.dist ?
    "colour: signed distance, blue -" + lim.toPrecision(3) + " mm ... red +" + lim.toPrecision(3) + " mm" :
    "colour: grey interior, black boundary, red corner, cyan hole rim; thick lines: the face's edges";
}
cv.onmousedown = function (e) { drag = [e.clientX, e.clientY]; };
window.onmouseup = function () { drag = null; };
window.onmousemove = function (e) {
  if (!drag) return;
  yaw += (e.clientX - drag[0]) * 0.01; pitch += (e.clientY - drag[1]) * 0.01;
  drag = [e.clientX, e.clientY]; draw();
};
cv.onwheel = function (e) { e.preventDefault(); zoom *= e.deltaY < 0 ? 1.1 : 1 / 1.1; draw(); };
window.onkeydown = function (e) { if (e.key === "d") { byDev = !byDev; draw(); } };
window.onresize = draw; draw();
"""


def write_view_html(scene: Scene, path: str | os.PathLike) -> Path:
    """Write the interactive view of ``scene`` to ``path`` (HTML, atomically)."""
    data = {
        "points": np.round(scene.points, 3).tolist(),
        "labels": None if scene.labels is None else [int(v) for v in scene.labels],
        "dist": None if scene.distances is None else np.round(scene.distances, 5).tolist(),
        "dlim": None if scene.distances is None or not len(scene.distances)
        else float(np.abs(scene.distances).max()) or 1e-3,
        "lines": np.round(scene.lines, 3).tolist(),
        "loops": [np.round(loop, 3).tolist() for loop in scene.loops],
        "colors": list(LABEL_COLORS),
        "centre": [float(v) for v in scene.centre],
    }
    # "</" would end the script element early; JSON allows the escaped form.
    payload = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    name = html.escape(scene.name)
    centre = ", ".join(f"{v:.1f}" for v in scene.centre)
    page = (
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
        f"<title>{name}</title><style>body{{margin:0;font:13px system-ui,sans-serif}}"
        "#view{width:100vw;height:calc(100vh - 2.4em);display:block;cursor:grab}"
        "p{margin:0.4em 0.8em}</style></head><body>\n"
        f"<p><b>{name}</b>: {len(scene.points)} points, {len(scene.lines)} iso-lines; "
        f"centre ({centre}) mm. Drag to rotate, wheel to zoom, d: deviation colours. "
        "<span id=\"mode\"></span></p>\n<canvas id=\"view\"></canvas>\n"
        f"<script id=\"scene\" type=\"application/json\">{payload}</script>\n"
        f"<script>{_SCRIPT}</script>\n</body></html>\n"
    )
    return write_text_atomic(path, page)


def show_in_ocp_vscode(result_or_path: Any) -> None:
    """Send the face to a running ocp-vscode viewer (``pip install ocp-vscode``).

    Raises:
        PlateReconError: ocp-vscode is not installed.
    """
    try:
        from ocp_vscode import show
    except ImportError as exc:
        raise PlateReconError("the ocp-vscode view needs: pip install ocp-vscode") from exc
    if isinstance(result_or_path, (str, os.PathLike)):
        from cad_export import read_faces

        show(*read_faces(result_or_path))
    else:
        show(result_or_path.occ_face())


def view(path: str | os.PathLike, *, output: str | os.PathLike | None = None,
         ocp_vscode: bool = False, **reconstruct_options: Any) -> Path:
    """Write the interactive view of a point file (reconstructed first) or a STEP / IGES file.

    Args:
        path: point file, or ``.step`` / ``.stp`` / ``.igs`` / ``.iges``.
        output: HTML file (default ``<stem>_view.html`` beside ``path``).
        ocp_vscode: also send the face to a running ocp-vscode viewer.
        reconstruct_options: passed to :func:`plate_recon.pipeline.reconstruct`.

    Returns:
        the HTML path.
    """
    path = Path(path)
    target = Path(output) if output is not None else path.with_name(f"{path.stem}_view.html")
    if path.suffix.lower() in FACE_SUFFIXES:
        scene = scene_from_face_file(path)
        shown: Any = path
    else:
        from .pipeline import reconstruct

        shown = reconstruct(path, **reconstruct_options)
        scene = scene_from_result(shown)
    if ocp_vscode:
        show_in_ocp_vscode(shown)
    return write_view_html(scene, target)
