"""Measuring patterns: where a crew puts its points on a plate, in the layout plane.

Every pattern returns a :class:`Measured` in layout coordinates: the outer-outline points per
edge as exact chord fractions ``t`` of that edge (the corner, t = 0, is always measured), the
interior points, and the hole-rim points. :func:`place` maps it onto the sheet, adds the noise
and shuffles the points into a random file order, keeping the labels, corners, loop and holes.

Rules (this generator's own; none is shared with the training generator):

* edge points are spaced by 3-D arc length along each edge, at the pattern's spacing;
* interior points keep a clearance (a fraction of the spacing) from every rim, except the
  points that :func:`near_edge` moves to within 0.15 spacing of an edge on purpose;
* ``grid``: a straight lattice in the developed plane, turned a few degrees off the plate's
  axis and shifted at random (a crew's chalk grid, not the plate's own parameter lines);
* ``uneven``: gaps along the edges of 0.5-1.6 spacings and an interior of variable density
  (dart throwing with a radius that varies smoothly over the plate);
* ``rows``: line-by-line measuring, points three times closer along a line than the lines are
  apart: lines across the plate (the butts are lines), along it (the seams are lines), or
  oblique (only the line ends land on the edges);
* ``sparse``: a coarse lattice of 20-50 points, 1-3 points on each short edge between its
  corners, spacing up to 1.4 m;
* ``sparse-uneven``: a sparse survey, irregular (:mod:`.survey`, built on these pieces);
* holes: 6-16 rim points per hole, closer than the plate's spacing.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ...labels import BOUNDARY, CORNER, HOLE, INTERIOR
from .layout import Edge, Outline, point_in_polygon, polyline_distance, signed_area
from .sheets import Sheet

#: Clearance of ordinary interior points from every rim, in spacings.
CLEARANCE = 0.42
#: Near-edge interior points: distance to the edge, in spacings (issue: within 0.15).
NEAR_EDGE = (0.05, 0.14)
#: Hole rim points per hole.
HOLE_POINTS = (6, 16)


@dataclass
class Measured:
    """A measurement in the layout plane, before it is mapped onto the sheet.

    Attributes:
        edge_t: per outer edge, the chord fractions (sorted, in (0, 1)) of its points after
            its start corner.
        interior: (m, 2) interior points, layout mm.
        holes: per hole, the rim fractions (0..1, in rim order) of its points.
        meta: pattern parameters (spacing_mm, pattern, ...).
    """

    edge_t: list[np.ndarray]
    interior: np.ndarray
    holes: list[np.ndarray] = field(default_factory=list)
    meta: dict = field(default_factory=dict)


class Tables:
    """Dense samples of an outline on its sheet, computed once: per edge the chord fractions
    ``t`` (k,), layout points ``ab`` (k, 2), 3-D points ``xyz`` (k, 3) and arc-length fractions
    ``frac`` (k,); the outer polygon and the hole polygons in the layout plane."""

    def __init__(self, outline: Outline, sheet: Sheet, *, per_edge: int = 400):
        self.outline = outline
        self.sheet = sheet
        self.t = np.linspace(0.0, 1.0, per_edge + 1)
        self.ab = [e.at(self.t) for e in outline.edges]
        self.xyz = [sheet.xyz(ab) for ab in self.ab]
        self.length = []
        self.frac = []
        for xyz in self.xyz:
            seg = np.linalg.norm(np.diff(xyz, axis=0), axis=1)
            cum = np.concatenate([[0.0], np.cumsum(seg)])
            self.length.append(float(cum[-1]))
            self.frac.append(cum / cum[-1])
        self.polygon = np.vstack([ab[:-1] for ab in self.ab])  # same as outline.polygon()
        # a coarser copy for inside tests (chord error well below a millimetre)
        step = max(1, per_edge // 100)
        self.coarse = np.vstack([ab[:-1:step] for ab in self.ab])
        self.hole_polygons = outline.hole_polygons()
        self.coarse_holes = outline.hole_polygons(200)
        self.hole_perimeters = []
        for hole in outline.holes:
            xyz = sheet.xyz(hole.at(np.linspace(0, 1, 721)))
            self.hole_perimeters.append(float(np.linalg.norm(np.diff(xyz, axis=0), axis=1).sum()))

    def t_at(self, edge: int, fractions: np.ndarray) -> np.ndarray:
        """Arc-length fractions along edge ``edge`` -> its chord fractions t."""
        return np.interp(np.asarray(fractions, float), self.frac[edge], self.t)

    def contains(self, ab: np.ndarray) -> np.ndarray:
        """(m, 2) -> (m,) bool: inside the outer loop, outside every hole."""
        inside = point_in_polygon(ab, self.coarse)
        for hole in self.coarse_holes:
            inside &= ~point_in_polygon(ab, hole)
        return inside

    def rim_distance(self, ab: np.ndarray) -> np.ndarray:
        """(m, 2) -> (m,) layout distance (mm) to the nearest rim (outer loop or hole)."""
        d = polyline_distance(ab, self.polygon, closed=True)
        for hole in self.hole_polygons:
            d = np.minimum(d, polyline_distance(ab, hole, closed=True))
        return d

    def bbox(self) -> tuple[np.ndarray, np.ndarray]:
        """(2,) lower and upper corner of the outer loop's bounding box, layout mm."""
        return self.polygon.min(axis=0), self.polygon.max(axis=0)


# --------------------------------------------------------------------------------------------
# edges and holes


def even_edges(tables: Tables, spacing: float, rng: np.random.Generator, *,
               jitter: float = 0.08, min_points: int = 0) -> list[np.ndarray]:
    """Points along every edge at about ``spacing`` mm of arc length (round(length/spacing)
    intervals, each point moved by up to ``jitter`` of an interval)."""
    out = []
    for i, length in enumerate(tables.length):
        k = max(1, int(round(length / spacing)), min_points + 1)
        f = np.arange(1, k) / k
        f = f + rng.uniform(-jitter, jitter, f.shape) / k
        out.append(tables.t_at(i, np.sort(f)))
    return out


def uneven_edges(tables: Tables, spacing: float, rng: np.random.Generator) -> list[np.ndarray]:
    """Points along every edge with gaps of 0.5-1.6 ``spacing`` (rescaled to end at the next
    corner)."""
    out = []
    for i, length in enumerate(tables.length):
        gaps = []
        while sum(gaps) < length:
            gaps.append(rng.uniform(0.5, 1.6) * spacing)
        if len(gaps) > 1 and sum(gaps) - length > 0.5 * gaps[-1]:
            gaps.pop()
        cum = np.cumsum(gaps) / sum(gaps)
        out.append(tables.t_at(i, cum[:-1]))
    return out


def hole_rims(tables: Tables, spacing: float, rng: np.random.Generator) -> list[np.ndarray]:
    """Rim fractions of every hole: 6-16 points, at most 0.6 spacing apart where the rim is
    long enough, evenly spread with a random start and a small jitter."""
    out = []
    lo, hi = HOLE_POINTS
    for perimeter in tables.hole_perimeters:
        n = int(np.clip(np.ceil(perimeter / (0.6 * spacing)), lo, hi))
        s = (rng.uniform() + np.arange(n) + rng.uniform(-0.1, 0.1, n)) / n
        out.append(np.mod(s, 1.0))
    return out


# --------------------------------------------------------------------------------------------
# interior patterns


def keep_clear(tables: Tables, ab: np.ndarray, clearance_mm: float) -> np.ndarray:
    """The points of ab (m, 2) inside the plate and at least ``clearance_mm`` from every rim."""
    ab = np.asarray(ab, dtype=float).reshape(-1, 2)
    if not len(ab):
        return ab
    ok = tables.contains(ab)
    ok[ok] = tables.rim_distance(ab[ok]) >= clearance_mm
    return ab[ok]


def lattice(tables: Tables, spacing: tuple[float, float], rng: np.random.Generator, *,
            max_turn_deg: float = 8.0, jitter: float = 0.04) -> np.ndarray:
    """A straight lattice over the plate's box: steps ``spacing`` (along, across) mm, turned by
    up to ``max_turn_deg`` off the first edge's chord, shifted at random, each point moved by
    a Gaussian of ``jitter`` spacings. Not yet clipped to the plate."""
    e0 = tables.outline.edges[0]
    d = (np.asarray(e0.end) - np.asarray(e0.start)) / e0.chord
    ang = np.arctan2(d[1], d[0]) + np.radians(rng.uniform(-max_turn_deg, max_turn_deg))
    d1 = np.array([np.cos(ang), np.sin(ang)])
    d2 = np.array([-d1[1], d1[0]])
    lo, hi = tables.bbox()
    centre = 0.5 * (lo + hi)
    r = 0.5 * np.linalg.norm(hi - lo) + max(spacing)
    ii = np.arange(-np.ceil(r / spacing[0]), np.ceil(r / spacing[0]) + 1)
    jj = np.arange(-np.ceil(r / spacing[1]), np.ceil(r / spacing[1]) + 1)
    gi, gj = np.meshgrid(ii + rng.uniform(), jj + rng.uniform(), indexing="ij")
    pts = centre + (gi.ravel() * spacing[0])[:, None] * d1 + (gj.ravel() * spacing[1])[:, None] * d2
    pts = pts + rng.normal(0.0, jitter * min(spacing), pts.shape)
    return pts


def grid_interior(tables: Tables, spacing: float, rng: np.random.Generator, *,
                  clearance: float = CLEARANCE) -> np.ndarray:
    """Interior of the ``grid`` pattern: a lattice of ``spacing`` clipped with the clearance."""
    aspect = rng.uniform(0.85, 1.15)
    pts = lattice(tables, (spacing * aspect, spacing / aspect), rng)
    return keep_clear(tables, pts, clearance * spacing)


def uneven_interior(tables: Tables, spacing: float, rng: np.random.Generator,
                    boundary_ab: np.ndarray) -> np.ndarray:
    """Interior of the ``uneven`` pattern: dart throwing with a radius of 0.55-1.5 spacings
    that varies smoothly over the plate; also kept that far from the boundary points."""
    lo, hi = tables.bbox()
    waves = rng.normal(0.0, 1.0, (3, 2)) / (0.4 * np.linalg.norm(hi - lo))
    phases = rng.uniform(0, 2 * np.pi, 3)

    def radius(p: np.ndarray) -> np.ndarray:
        field_ = np.cos(p @ waves.T * 2 * np.pi + phases).sum(axis=1) / 3.0
        return spacing * np.clip(np.exp(0.45 * field_) * 0.9, 0.55, 1.5)

    n_try = int(15 * abs(signed_area(tables.polygon)) / spacing**2) + 200
    cand = lo + rng.uniform(size=(n_try, 2)) * (hi - lo)
    cand = keep_clear(tables, cand, CLEARANCE * spacing)
    return throw_darts(cand, radius(cand), boundary_ab)


def throw_darts(candidates: np.ndarray, radius_mm: np.ndarray, fixed_ab: np.ndarray) -> np.ndarray:
    """Dart throwing: the candidates (m, 2), in their order, that are at least their own
    ``radius_mm`` (m,) from every point placed before them (the ``fixed_ab`` (f, 2) points
    first, then the candidates accepted). Returns the accepted candidates (k, 2)."""
    r2 = np.asarray(radius_mm, dtype=float) ** 2
    fixed_ab = np.asarray(fixed_ab, dtype=float).reshape(-1, 2)
    placed = np.empty((len(fixed_ab) + len(candidates), 2))
    placed[:len(fixed_ab)] = fixed_ab
    count = len(fixed_ab)
    accepted = []
    for p, rp2 in zip(candidates, r2):
        if count and (((placed[:count] - p) ** 2).sum(axis=1)).min() < rp2:
            continue
        placed[count] = p
        count += 1
        accepted.append(p)
    return np.asarray(accepted).reshape(-1, 2)


def near_edge(tables: Tables, edge_t: list[np.ndarray], spacing: float, rng: np.random.Generator,
              interior: np.ndarray, *, count: int, depth: tuple[float, float] = NEAR_EDGE,
              local_spacing: Callable[[np.ndarray], np.ndarray] | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
    """Interior points moved to within 0.15 spacing of an edge.

    ``count`` gaps between neighbouring outline points (of at least 0.6 spacing, not touching
    a corner) get an interior point at the gap's middle, moved inward by ``depth`` (default
    0.05-0.14) spacing of 3-D distance along the edge's normal; with ``local_spacing`` (layout
    points (m, 2) -> spacing (m,) mm) the depth is in the spacing at the gap's middle instead.
    Lattice points within 0.6 spacing of them are dropped. Returns (interior with the new
    points (m, 2), the new points (c, 2)).
    """
    gaps = []
    for i, t in enumerate(edge_t):
        if len(t) < 2:
            continue
        # gaps between consecutive edge points, corners excluded
        f = np.interp(t, tables.t, tables.frac[i]) * tables.length[i]
        for j in range(len(t) - 1):
            if f[j + 1] - f[j] >= 0.6 * spacing:
                gaps.append((i, 0.5 * (t[j] + t[j + 1])))
    if not gaps:
        return interior, np.zeros((0, 2))
    pick = rng.choice(len(gaps), size=min(count, len(gaps)), replace=False)
    new = []
    for k in pick:
        i, tm = gaps[k]
        edge: Edge = tables.outline.edges[i]
        p = edge.at(np.array([tm]))[0]
        tangent = edge.at(np.array([tm + 1e-4]))[0] - edge.at(np.array([tm - 1e-4]))[0]
        tangent /= np.linalg.norm(tangent)
        inward = np.array([-tangent[1], tangent[0]])  # left of a CCW loop
        here = spacing if local_spacing is None else float(local_spacing(p[None])[0])
        target = rng.uniform(*depth) * here
        q = p + target * inward
        for _ in range(3):  # correct the layout step to the 3-D distance
            d3 = _distance_to_outline_3d(tables, q)
            q = p + (q - p) * target / max(d3, 1e-9)
        new.append(q)
    new = np.asarray(new)
    if len(interior):
        far = np.min(np.linalg.norm(interior[:, None, :] - new[None], axis=2), axis=1) >= 0.6 * spacing
        interior = interior[far]
    return np.vstack([interior, new]), new


def _distance_to_outline_3d(tables: Tables, ab: np.ndarray) -> float:
    """3-D distance (mm) from the sheet point at ab (2,) to the densely sampled outer outline."""
    p = tables.sheet.xyz(np.asarray(ab).reshape(1, 2))[0]
    return float(np.min([polyline_distance_3d(p, xyz) for xyz in tables.xyz]))


def polyline_distance_3d(p: np.ndarray, line: np.ndarray) -> float:
    """Distance (mm) from a point (3,) to an open 3-D polyline (k, 3)."""
    a, b = line[:-1], line[1:]
    ab = b - a
    s = np.clip(((p - a) * ab).sum(axis=1) / np.maximum((ab**2).sum(axis=1), 1e-300), 0, 1)
    return float(np.min(np.linalg.norm(p - (a + s[:, None] * ab), axis=1)))


def coons_layout(tables: Tables, f: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Transfinite (Coons) blend of a four-edge outline in the layout plane at arc-length
    fractions f (along edges 0 and 2) and g (along edges 1 and 3), (m,) each -> (m, 2)."""
    e = tables.outline.edges
    if len(e) != 4:
        raise ValueError("coons_layout needs a four-edge outline")
    f = np.asarray(f, float)
    g = np.asarray(g, float)
    bottom = e[0].at(tables.t_at(0, f))
    right = e[1].at(tables.t_at(1, g))
    top = e[2].at(tables.t_at(2, 1 - f))
    left = e[3].at(tables.t_at(3, 1 - g))
    c = tables.outline.corners
    ff, gg = f[:, None], g[:, None]
    bilinear = ((1 - ff) * (1 - gg) * c[0] + ff * (1 - gg) * c[1] + ff * gg * c[2]
                + (1 - ff) * gg * c[3])
    return (1 - gg) * bottom + gg * top + (1 - ff) * left + ff * right - bilinear


def row_lines(tables: Tables, spacing: float, rng: np.random.Generator, *, direction: str
              ) -> tuple[list[np.ndarray], np.ndarray, dict]:
    """Line-by-line measuring of a four-edge plate, lines ``spacing`` apart, points
    ``spacing / 3`` apart along each line.

    ``direction``: "across" (lines run between edges 0 and 2; edges 1 and 3 are the first and
    last lines), "along" (lines between edges 1 and 3; edges 0 and 2 are lines) or "oblique"
    (straight lines at 20-45 deg to edge 0; edges get the line ends only, plus the corners).
    Returns (edge_t, interior (m, 2), meta).
    """
    along_line = spacing / 3.0
    if direction == "oblique":
        return _oblique_rows(tables, spacing, rng)
    # lines = blends between two opposite edges; line ends on the other two edges
    if direction == "across":
        ends, lines_on = (0, 2), (1, 3)
    else:
        ends, lines_on = (1, 3), (0, 2)
    span = 0.5 * (tables.length[ends[0]] + tables.length[ends[1]])
    m = max(2, int(round(span / spacing)))
    fr = np.arange(m + 1) / m
    fr[1:-1] += rng.uniform(-0.05, 0.05, m - 1) / m
    edge_t: list[np.ndarray] = [np.zeros(0)] * 4
    # the line ends on edges ``ends`` (excluding the corners, which are fr = 0 and 1)
    edge_t[ends[0]] = tables.t_at(ends[0], fr[1:-1])
    edge_t[ends[1]] = tables.t_at(ends[1], fr[1:-1])
    # the two edges that are lines: points every spacing / 3
    for e in lines_on:
        k = max(2, int(round(tables.length[e] / along_line)))
        edge_t[e] = tables.t_at(e, np.arange(1, k) / k)
    interior = []
    for f in fr[1:-1]:
        width = _blend_length(tables, f, direction)
        k = max(2, int(round(width / along_line)))
        g = np.arange(1, k) / k
        if direction == "across":
            pts = coons_layout(tables, np.full_like(g, f), g)
        else:
            pts = coons_layout(tables, g, np.full_like(g, 1 - f))
        interior.append(pts)
    interior = np.vstack(interior) if interior else np.zeros((0, 2))
    interior = keep_clear(tables, interior, 0.2 * along_line)
    meta = {"line_spacing_mm": round(spacing, 1), "along_line_mm": round(along_line, 1),
            "rows": direction, "lines": m + 1}
    return edge_t, interior, meta


def _blend_length(tables: Tables, f: float, direction: str) -> float:
    g = np.linspace(0, 1, 41)
    if direction == "across":
        pts = coons_layout(tables, np.full_like(g, f), g)
    else:
        pts = coons_layout(tables, g, np.full_like(g, 1 - f))
    xyz = tables.sheet.xyz(pts)
    return float(np.linalg.norm(np.diff(xyz, axis=0), axis=1).sum())


def _oblique_rows(tables: Tables, spacing: float, rng: np.random.Generator
                  ) -> tuple[list[np.ndarray], np.ndarray, dict]:
    along_line = spacing / 3.0
    e0 = tables.outline.edges[0]
    d = (np.asarray(e0.end) - np.asarray(e0.start)) / e0.chord
    ang = np.arctan2(d[1], d[0]) + np.radians(90.0 + rng.choice([-1, 1]) * rng.uniform(20, 45))
    u = np.array([np.cos(ang), np.sin(ang)])  # line direction
    nrm = np.array([-u[1], u[0]])
    lo, hi = tables.bbox()
    centre = 0.5 * (lo + hi)
    proj = (tables.polygon - centre) @ nrm
    offsets = np.arange(proj.min() + rng.uniform(0.2, 0.8) * spacing, proj.max(), spacing)
    edge_t: list[list[float]] = [[] for _ in tables.outline.edges]
    interior = []
    corners = tables.outline.corners
    for off in offsets:
        crossings = []
        for i, edge in enumerate(tables.outline.edges):
            side = (tables.ab[i] - centre) @ nrm - off
            hits = np.flatnonzero(np.signbit(side[:-1]) != np.signbit(side[1:]))
            for h in hits:
                t = _refine_crossing(edge, tables.t[h], tables.t[h + 1], centre, nrm, off)
                p = edge.at(np.array([t]))[0]
                if np.min(np.linalg.norm(corners - p, axis=1)) < spacing / 6:
                    continue
                crossings.append((float((p - centre) @ u), i, t, p))
        crossings.sort()
        for (_, i0, t0, p0), (_, _, _, p1) in zip(crossings[0::2], crossings[1::2]):
            edge_t[i0].append(t0)
            length = float(np.linalg.norm(p1 - p0))
            k = max(1, int(round(length / along_line)))
            w = np.arange(1, k)[:, None] / k
            interior.append(p0 + w * (p1 - p0))
        for _, i1, t1, _ in crossings[1::2]:
            edge_t[i1].append(t1)
    interior = np.vstack(interior) if interior else np.zeros((0, 2))
    interior = keep_clear(tables, interior, 0.2 * along_line)
    meta = {"line_spacing_mm": round(spacing, 1), "along_line_mm": round(along_line, 1),
            "rows": "oblique", "lines": len(offsets)}
    return [np.sort(np.asarray(t, float)) for t in edge_t], interior, meta


def _refine_crossing(edge: Edge, t0: float, t1: float, centre: np.ndarray, nrm: np.ndarray,
                     off: float) -> float:
    """Bisection for the chord fraction where an edge crosses a straight line."""
    def f(t: float) -> float:
        return float((edge.at(np.array([t]))[0] - centre) @ nrm - off)

    f0 = f(t0)
    for _ in range(50):
        tm = 0.5 * (t0 + t1)
        fm = f(tm)
        if np.signbit(fm) == np.signbit(f0):
            t0, f0 = tm, fm
        else:
            t1 = tm
    return 0.5 * (t0 + t1)


# --------------------------------------------------------------------------------------------
# onto the sheet


@dataclass
class Placed:
    """A measured plate in ship coordinates, shuffled into file order.

    points (n, 3) mm, labels (n,) int8, corners (c,) int, loop (k,) int, holes list of (h,) int,
    ab (n, 2) the noise-free layout positions, meta.
    """

    points: np.ndarray
    labels: np.ndarray
    corners: np.ndarray
    loop: np.ndarray
    holes: list[np.ndarray]
    ab: np.ndarray
    meta: dict


def place(tables: Tables, measured: Measured, rng: np.random.Generator, *,
          noise_mm: float = 0.0) -> Placed:
    """Map a measurement onto the sheet (exact surface), add isotropic Gaussian noise of
    ``noise_mm`` (standard deviation per axis) and shuffle into a random file order."""
    outline = tables.outline
    ab, labels, loop_pos, corner_pos = [], [], [], []
    for edge, t in zip(outline.edges, measured.edge_t):
        t = np.asarray(t, dtype=float)
        pts = edge.at(np.concatenate([[0.0], t]))
        corner_pos.append(len(ab))
        for j, p in enumerate(pts):
            loop_pos.append(len(ab))
            ab.append(p)
            labels.append(CORNER if j == 0 else BOUNDARY)
    hole_pos = []
    for hole, s in zip(outline.holes, measured.holes):
        pos = []
        for p in hole.at(np.asarray(s, float)):
            pos.append(len(ab))
            ab.append(p)
            labels.append(HOLE)
        hole_pos.append(pos)
    for p in np.asarray(measured.interior).reshape(-1, 2):
        ab.append(p)
        labels.append(INTERIOR)
    ab = np.asarray(ab, dtype=float)
    labels = np.asarray(labels, dtype=np.int8)
    xyz = tables.sheet.exact(ab)
    if noise_mm > 0:
        xyz = xyz + rng.normal(0.0, noise_mm, xyz.shape)
    perm = rng.permutation(len(ab))
    where = np.empty_like(perm)
    where[perm] = np.arange(len(perm))  # old index -> new index
    return Placed(points=xyz[perm], labels=labels[perm], corners=where[np.asarray(corner_pos)],
                  loop=where[np.asarray(loop_pos)], holes=[where[np.asarray(h)] for h in hole_pos],
                  ab=ab[perm], meta=dict(measured.meta))
