"""Plates of any outline with known loops: 3-8 corners (convex and concave) and holes, on
analytic surfaces or cut from real hulls, measured sparsely (issue 12; for the trimmed-face
tests and ``benchmarks/trimmed.py``).

A plate's shape is drawn in its own plane coordinates ``(x, y)`` (mm, ``x`` along the length
``L``, ``y`` across the width ``W``) and laid onto a true surface ``S(u, v)`` on the unit
square by ``u = x / L``, ``v = y / W``; the analytic surfaces are isometric in those
coordinates (a plate rolled across its girth by up to 85 deg, optionally bent along its length),
hull patches are arc-length parametrised (:func:`plate_recon.lab.hulls.hull_plate`).

Shapes (``SHAPES``; corners in loop order, counter-clockwise in ``(x, y)``):

* ``triangle`` 3 corners, ``pentagon`` 5 (a corner cut off), ``L`` 6 (one concave corner),
  ``notch`` 8 (a notch in one long edge: two concave corners), ``quad`` 4;
* ``hole1`` / ``hole2``: four-sided plates with one or two holes (circles and ellipses, like
  pipe penetrations and sea chests).

Points: every corner, rim points along each edge and around each hole at about the plate's
spacing (jittered), interior points on a jittered grid kept off the loops; isotropic normal
noise optional; stored in random order like a measured file. Lengths in mm.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import Delaunay, cKDTree

from ..errors import PlateReconError
from ..geometry.polygons import points_in_region, signed_area
from ..labels import BOUNDARY, CORNER, HOLE, INTERIOR

SurfaceFn = Callable[[np.ndarray], np.ndarray]

#: Corner fractions ``(x / L, y / W)`` of each straight-edged shape, counter-clockwise.
SHAPE_CORNERS: dict[str, np.ndarray] = {
    "triangle": np.array([[0.0, 0.0], [1.0, 0.12], [0.35, 1.0]]),
    "pentagon": np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.62], [0.72, 1.0], [0.0, 1.0]]),
    "L": np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.48], [0.52, 0.48], [0.52, 1.0], [0.0, 1.0]]),
    "notch": np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.62, 1.0], [0.62, 0.68],
                       [0.40, 0.68], [0.40, 1.0], [0.0, 1.0]]),
    "quad": np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]),
}
SHAPE_CORNERS["hole1"] = SHAPE_CORNERS["quad"]
SHAPE_CORNERS["hole2"] = SHAPE_CORNERS["quad"]
SHAPES: tuple[str, ...] = ("triangle", "pentagon", "L", "notch", "quad", "hole1", "hole2")
SURFACES: tuple[str, ...] = ("rolled", "rolled-bent", "saddle")
#: Samples of each true edge and hole in the truth polylines (chord error of a 3 m edge bowed
#: by 3 %: ~4e-3 mm).
TRUTH_SAMPLES = 200


@dataclass
class OutlinePlate:
    """A measured plate with its true outline, holes and surface.

    Attributes:
        name, kind: the name and the shape (one of ``SHAPES``); ``surface_kind`` the surface.
        points: ``(n, 3)`` mm (random order); labels ``(n,)`` int8: 0 interior, 1 boundary,
            2 corner, 3 hole rim (:mod:`plate_recon.labels`).
        corners: ``(c,)`` int indices of the corners in loop order; ``loop``: ``(k,)`` int
            the outline's points in loop order from ``corners[0]``, counter-clockwise seen from
            the side of the true normal ``S_u x S_v``; ``holes``: per hole ``(h,)`` int its rim
            points in loop order.
        concave: ``(c,)`` bool, which corners are concave.
        surface: the true surface, uv ``(m, 2)`` in [0, 1]^2 -> ``(m, 3)`` mm.
        outline_uv: ``(M, 2)`` the true outline in the surface's uv, closed (no repeated
            point), counter-clockwise; ``holes_uv``: each true hole likewise.
        true_area: area of the true plate on the true surface, mm^2 (fine triangulation).
        size: ``(L, W)`` mm.
        uv: ``(n, 2)`` true parameters of the points (before noise).
        meta: generator parameters.
    """

    name: str
    kind: str
    surface_kind: str
    points: np.ndarray
    labels: np.ndarray
    corners: np.ndarray
    loop: np.ndarray
    holes: tuple[np.ndarray, ...]
    concave: np.ndarray
    surface: SurfaceFn
    outline_uv: np.ndarray
    holes_uv: tuple[np.ndarray, ...]
    true_area: float
    size: tuple[float, float]
    uv: np.ndarray
    meta: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return len(self.points)

    @property
    def interior_index(self) -> np.ndarray:
        """Indices of the interior points."""
        return np.flatnonzero(self.labels == INTERIOR)

    def truth(self, *, grid: int = 61):
        """The true plate as :class:`plate_recon.lab.truth.FaceTruth`: the surface sampled on a
        ``grid x grid`` uv grid inside the outline and off the holes, the true loops in 3-D."""
        from .truth import FaceTruth

        g = np.linspace(0.0, 1.0, grid)
        uv = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
        uv = uv[points_in_region(uv, self.outline_uv, list(self.holes_uv))]
        return FaceTruth(surface_points=self.surface(uv), outline=self.surface(self.outline_uv),
                         holes=tuple(self.surface(h) for h in self.holes_uv),
                         area_mm2=self.true_area)


# ------------------------------------------------------------------------ surfaces


def analytic_surface(kind: str, size: tuple[float, float], *, turn_deg: float = 60.0,
                     bend_radius_mm: float = 60_000.0, saddle_mm: float = 150.0,
                     rotation: np.ndarray | None = None, offset: np.ndarray | None = None
                     ) -> SurfaceFn:
    """A true plate surface on the unit square, mm.

    ``rolled``: rolled across its width ``W`` by ``turn_deg`` (a cylinder of radius
    ``W / turn``: isometric, so plane lengths are true lengths); ``rolled-bent``: that plate
    also bent along its length at ``bend_radius_mm`` (doubly curved); ``saddle``: a flat plate
    with a saddle of ``saddle_mm`` at its corners. Then rotated and moved to ship coordinates.
    """
    length, width = (float(s) for s in size)
    rot = np.eye(3) if rotation is None else np.asarray(rotation, float)
    off = np.zeros(3) if offset is None else np.asarray(offset, float)
    turn = np.radians(turn_deg)

    def surf(uv: np.ndarray) -> np.ndarray:
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        x, y = (uv[:, 0] - 0.5) * length, (uv[:, 1] - 0.5) * width
        if kind == "saddle":
            loc = np.stack([x, y, saddle_mm * (x / (length / 2)) * (y / (width / 2))], axis=1)
        elif kind in ("rolled", "rolled-bent"):
            if turn > 0:
                r = width / turn
                loc = np.stack([x, r * np.sin(y / r), r * (1 - np.cos(y / r))], axis=1)
            else:
                loc = np.stack([x, y, np.zeros_like(x)], axis=1)
            if kind == "rolled-bent":
                # Bent along the length about an axis parallel to y at height rb.
                rb = float(bend_radius_mm)
                arm = rb - loc[:, 2]
                loc = np.stack([arm * np.sin(x / rb), loc[:, 1], rb - arm * np.cos(x / rb)], axis=1)
        else:
            raise ValueError(f"unknown surface kind {kind!r}; expected one of {SURFACES}")
        return loc @ rot.T + off

    return surf


def ship_placement(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A rotation ``(3, 3)`` and offset ``(3,)`` mm putting a plate on a ship's side or bottom:
    its length along x, rolled about x by 0-90 deg, at x in +-60 m, y 2-15 m, z 0-15 m."""
    phi = rng.uniform(0.0, 0.5 * np.pi)
    c, s = np.cos(phi), np.sin(phi)
    rot = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    offset = np.array([rng.uniform(-60e3, 60e3), rng.uniform(2e3, 15e3), rng.uniform(0.0, 15e3)])
    return rot, offset


# ------------------------------------------------------------------------ shapes


def _bowed_edge(p0: np.ndarray, p1: np.ndarray, bow: float) -> Callable[[np.ndarray], np.ndarray]:
    """Plane edge from ``p0`` to ``p1`` (mm) bowed outward by ``bow`` (mm; a quadratic Bezier
    whose apex is ``bow`` off the chord, to the right of the direction of travel)."""
    d = p1 - p0
    nrm = np.array([d[1], -d[0]]) / np.linalg.norm(d)
    mid = 0.5 * (p0 + p1) + 2.0 * bow * nrm

    def edge(t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)[:, None]
        return (1 - t) ** 2 * p0 + 2 * t * (1 - t) * mid + t**2 * p1

    return edge


def _by_arc_length(edge: Callable, m: int = 513) -> tuple[Callable[[np.ndarray], np.ndarray], float]:
    t = np.linspace(0.0, 1.0, m)
    pts = edge(t)
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    return (lambda s: edge(np.interp(np.asarray(s, float) * cum[-1], cum, t))), float(cum[-1])


def _ellipse(centre: np.ndarray, radii: np.ndarray, angle: float):
    c, s = np.cos(angle), np.sin(angle)

    def loop(t: np.ndarray) -> np.ndarray:
        a = 2 * np.pi * np.asarray(t, float)
        e = np.stack([radii[0] * np.cos(a), radii[1] * np.sin(a)], axis=1)
        return centre + e @ np.array([[c, s], [-s, c]])

    return loop


def _holes_for(kind: str, size: tuple[float, float], rng: np.random.Generator) -> list:
    """Hole loops (plane mm, counter-clockwise maps ``t in [0, 1) -> (m, 2)``)."""
    length, width = size
    if kind == "hole1":
        centres = [np.array([rng.uniform(0.35, 0.65) * length, rng.uniform(0.4, 0.6) * width])]
    elif kind == "hole2":
        centres = [np.array([rng.uniform(0.22, 0.32) * length, rng.uniform(0.35, 0.65) * width]),
                   np.array([rng.uniform(0.62, 0.78) * length, rng.uniform(0.35, 0.65) * width])]
    else:
        return []
    out = []
    for i, c in enumerate(centres):
        r = rng.uniform(0.12, 0.2) * width
        radii = np.array([r, r]) if i == 0 else np.array([r * rng.uniform(1.2, 1.6), r])
        out.append(_ellipse(c, radii, rng.uniform(0, np.pi)))
    return out


# ------------------------------------------------------------------------ sampling


def _rim_fractions(length: float, spacing: float, rng: np.random.Generator) -> np.ndarray:
    """Fractions in (0, 1) of the rim points strictly inside an edge of ``length``."""
    k = int(round(length / spacing)) - 1
    if k <= 0:
        return np.zeros(0)
    f = (np.arange(1, k + 1) + rng.uniform(-0.25, 0.25, k)) / (k + 1)
    return np.sort(np.clip(f, 0.02, 0.98))


def _true_area(surface: SurfaceFn, size: tuple[float, float], outline: np.ndarray,
               holes: list[np.ndarray], *, grid: int = 100) -> float:
    """Area (mm^2) of the plate on its surface by a fine triangulation: a grid in plane
    coordinates plus the dense loops, Delaunay, the triangles inside kept, summed in 3-D
    (relative error ~1e-5 on these plates: the triangles' chord error at ~1/100 of the plate)."""
    scale = np.asarray(size, float)
    lo, hi = outline.min(axis=0), outline.max(axis=0)
    step = float(np.max(hi - lo)) / grid
    gx = np.arange(lo[0] + 0.5 * step, hi[0], step)
    gy = np.arange(lo[1] + 0.5 * step, hi[1], step)
    g = np.stack(np.meshgrid(gx, gy, indexing="ij"), axis=-1).reshape(-1, 2)
    loops = [outline, *holes]
    # Grid points closer than half a step to a loop would make slivers: leave them out.
    near = cKDTree(np.vstack(loops)).query(g)[0] < 0.5 * step
    inside = points_in_region(g[~near], outline, holes)
    verts = np.vstack([g[~near][inside], *loops])
    tris = Delaunay(verts).simplices
    tris = tris[points_in_region(verts[tris].mean(axis=1), outline, holes)]
    xyz = surface(verts / scale)
    a, b, c = xyz[tris[:, 0]], xyz[tris[:, 1]], xyz[tris[:, 2]]
    return float(0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1).sum())


def outline_plate(rng: np.random.Generator | int | None, *, kind: str, surface: SurfaceFn,
                  size: tuple[float, float], n_points: int = 80, noise_mm: float = 0.0,
                  bow_rel: float = 0.0, surface_kind: str = "custom", name: str | None = None,
                  shuffle: bool = True) -> OutlinePlate:
    """Measure one plate of shape ``kind`` on ``surface`` (unit square -> mm, plane size
    ``size = (L, W)`` mm) with about ``n_points`` points.

    ``bow_rel``: edges bowed outward or inward by up to this fraction of their length (random
    sign); ``noise_mm``: sigma of isotropic normal noise.
    """
    if kind not in SHAPES:
        raise ValueError(f"unknown shape {kind!r}; expected one of {SHAPES}")
    rng = np.random.default_rng(rng)
    scale = np.asarray(size, dtype=float)
    corners_xy = SHAPE_CORNERS[kind] * scale
    nc = len(corners_xy)
    bows = rng.uniform(-bow_rel, bow_rel, nc) * np.linalg.norm(
        np.roll(corners_xy, -1, axis=0) - corners_xy, axis=1)
    edges = [_by_arc_length(_bowed_edge(corners_xy[i], corners_xy[(i + 1) % nc], bows[i]))
             for i in range(nc)]
    hole_loops = _holes_for(kind, size, rng)
    t_dense = np.linspace(0.0, 1.0, TRUTH_SAMPLES, endpoint=False)
    outline = np.vstack([e(t_dense) for e, _ in edges])
    holes_dense = [h(t_dense) for h in hole_loops]
    area_plane = signed_area(outline) - sum(abs(signed_area(h)) for h in holes_dense)
    perim = sum(length for _, length in edges) + sum(
        float(np.linalg.norm(np.diff(np.vstack([h, h[:1]]), axis=0), axis=1).sum())
        for h in holes_dense)
    # Spacing d with area / d^2 + perimeter / d ~ n_points.
    d = (perim + np.sqrt(perim**2 + 4 * area_plane * n_points)) / (2 * n_points)
    # Corners and outline rim points, in loop order.
    loop_xy, loop_lab = [], []
    for e, length in edges:
        f = _rim_fractions(length, d, rng)
        loop_xy += [e(np.zeros(1)), e(f)]
        loop_lab += [[CORNER], [BOUNDARY] * len(f)]
    loop_xy = np.vstack(loop_xy)
    hole_xy = []
    for h, dense in zip(hole_loops, holes_dense, strict=True):
        hp = float(np.linalg.norm(np.diff(np.vstack([dense, dense[:1]]), axis=0), axis=1).sum())
        k = max(6, int(round(hp / (0.7 * d))))
        t = (np.arange(k) + rng.uniform(-0.2, 0.2, k)) / k + rng.uniform()
        hole_xy.append(h(np.mod(t, 1.0)[np.argsort(np.mod(t, 1.0))]))
    # Interior: a jittered grid off the loops.
    lo, hi = outline.min(axis=0), outline.max(axis=0)
    gx = np.arange(lo[0] + 0.5 * d, hi[0], d)
    gy = np.arange(lo[1] + 0.5 * d, hi[1], d)
    g = np.stack(np.meshgrid(gx, gy, indexing="ij"), axis=-1).reshape(-1, 2)
    g = g + rng.uniform(-0.2, 0.2, g.shape) * d
    g = g[points_in_region(g, outline, holes_dense)]
    if len(g):
        g = g[cKDTree(np.vstack([outline, *holes_dense])).query(g)[0] > 0.45 * d]
    xy = np.vstack([loop_xy, *hole_xy, g])
    labels = np.concatenate([np.concatenate(loop_lab),
                             *[np.full(len(h), HOLE) for h in hole_xy],
                             np.full(len(g), INTERIOR)]).astype(np.int8)
    uv = xy / scale
    points = np.asarray(surface(uv), dtype=float)
    if noise_mm > 0:
        points = points + rng.normal(0.0, noise_mm, points.shape)
    k = len(loop_xy)
    loop = np.arange(k)
    corners = loop[labels[:k] == CORNER]
    starts = np.cumsum([k] + [len(h) for h in hole_xy])
    holes = tuple(np.arange(s - len(h), s) for s, h in zip(starts[1:], hole_xy, strict=True))
    e_in = corners_xy - np.roll(corners_xy, 1, axis=0)
    e_out = np.roll(corners_xy, -1, axis=0) - corners_xy
    turn = e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0]
    if shuffle:
        perm = rng.permutation(len(points))
        inv = np.argsort(perm)
        points, labels, uv = points[perm], labels[perm], uv[perm]
        loop, corners = inv[loop], inv[corners]
        holes = tuple(inv[h] for h in holes)
    if len(points) < 9:
        raise PlateReconError(f"plate {kind}: only {len(points)} points")
    return OutlinePlate(
        name=name or f"{surface_kind}-{kind}", kind=kind, surface_kind=surface_kind,
        points=points, labels=labels, corners=corners, loop=loop, holes=holes,
        concave=turn < 0, surface=surface, outline_uv=outline / scale,
        holes_uv=tuple(h / scale for h in holes_dense),
        true_area=_true_area(surface, size, outline, holes_dense), size=(float(size[0]), float(size[1])),
        uv=uv, meta={"spacing_mm": float(d), "noise_mm": float(noise_mm), "bow_rel": float(bow_rel)})


def analytic_outline_plate(rng: np.random.Generator | int | None, *, kind: str,
                           surface_kind: str = "rolled", n_points: int = 80,
                           noise_mm: float = 0.0, turn_deg: float | None = None,
                           size: tuple[float, float] | None = None, bow_rel: float = 0.03,
                           placed: bool = True) -> OutlinePlate:
    """An :func:`outline_plate` on an :func:`analytic_surface`, at ship coordinates.

    Defaults drawn from ``rng``: size 5-9 m x 2.5-3.5 m, girth turn 0-85 deg, bend radius
    30-120 m, saddle 50-200 mm, placement :func:`ship_placement` (``placed=False``: at the
    origin, unrotated).
    """
    rng = np.random.default_rng(rng)
    if size is None:
        size = (float(rng.uniform(5e3, 9e3)), float(rng.uniform(2.5e3, 3.5e3)))
    turn = float(rng.uniform(0.0, 85.0)) if turn_deg is None else float(turn_deg)
    rot, off = ship_placement(rng) if placed else (None, None)
    surf = analytic_surface(surface_kind, size, turn_deg=turn,
                            bend_radius_mm=float(rng.uniform(30e3, 120e3)),
                            saddle_mm=float(rng.uniform(50.0, 200.0)), rotation=rot, offset=off)
    plate = outline_plate(rng, kind=kind, surface=surf, size=size, n_points=n_points,
                          noise_mm=noise_mm, bow_rel=bow_rel, surface_kind=surface_kind,
                          name=f"{surface_kind}-{kind}")
    plate.meta["turn_deg"] = turn
    return plate


def hull_outline_plate(face, rng: np.random.Generator | int | None, *, kind: str,
                       size: tuple[float, float], n_points: int = 80, noise_mm: float = 0.0,
                       bow_rel: float = 0.03) -> OutlinePlate:
    """An :func:`outline_plate` cut from a real hull face (:class:`plate_recon.lab.hulls.HullFace`,
    mm): the hull patch of :func:`plate_recon.lab.hulls.hull_plate` (``size = (L, W)``, length
    along the ship, arc-length parametrised) with the shape ``kind`` laid onto it."""
    from .hulls import hull_plate

    rng = np.random.default_rng(rng)
    patch = hull_plate(face, rng, size_mm=(size[1], size[0]), curved_edges=False, max_tries=15)
    plate = outline_plate(rng, kind=kind, surface=patch.surface, size=size, n_points=n_points,
                          noise_mm=noise_mm, bow_rel=bow_rel, surface_kind="hull",
                          name=f"{getattr(face, 'name', 'hull')}-{kind}")
    plate.meta["hull"] = patch.meta.get("hull")
    return plate
