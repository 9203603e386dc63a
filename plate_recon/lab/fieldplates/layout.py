"""The plate's outline in its layout plane: edges, holes, inside tests and distances.

The layout plane holds the coordinates ``ab`` (mm) of a :class:`~.sheets.Sheet`: ``a`` runs
along the plate (ship length), ``b`` across it (girth). An outline is a closed chain of
:class:`Edge` (any count, counter-clockwise in ab, which is counter-clockwise seen from the
plate's outward normal) plus zero or more :class:`HoleCurve` (clockwise). Every edge is a chord
between two corners plus an exact perpendicular offset, so a point ON the edge can be computed
exactly for any chord fraction ``t``: a bow (convex or concave), an S-shape, or the zero set of
a cut function found by bisection (:func:`cut_edge`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

OffsetFn = Callable[[np.ndarray], np.ndarray]
"""Chord fraction t (m,) in [0, 1] -> outward offset (m,) mm, zero at both ends."""

CutFn = Callable[[np.ndarray], np.ndarray]
"""Layout points ab (m, 2) mm -> (m,) float: the cut's signed value, zero on the cut."""


def straight(t: np.ndarray) -> np.ndarray:
    """No offset: a straight edge in the layout plane."""
    return np.zeros_like(np.asarray(t, dtype=float))


def bow(sagitta_mm: float, *, s_shape_mm: float = 0.0) -> OffsetFn:
    """A bowed edge: sagitta (mm, >0 outward = convex, <0 inward = concave) at mid-chord as a
    circular-ish sine bow, plus an optional S-shaped part (amplitude mm, one full wave)."""

    def offset(t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return sagitta_mm * np.sin(np.pi * t) + s_shape_mm * np.sin(2 * np.pi * t)

    return offset


@dataclass(frozen=True)
class Edge:
    """One edge: corner ``start`` -> corner ``end`` (layout mm) and its outward offset."""

    start: np.ndarray
    end: np.ndarray
    offset: OffsetFn = straight
    label: str = "edge"

    @property
    def chord(self) -> float:
        """Chord length in the layout plane, mm."""
        return float(np.linalg.norm(np.asarray(self.end) - np.asarray(self.start)))

    @property
    def outward(self) -> np.ndarray:
        """(2,) unit normal of the chord to the right of travel: outward for a CCW outline."""
        d = (np.asarray(self.end, float) - np.asarray(self.start, float)) / self.chord
        return np.array([d[1], -d[0]])

    def at(self, t: np.ndarray) -> np.ndarray:
        """Chord fractions (m,) -> exact points on the edge, (m, 2) layout mm."""
        t = np.asarray(t, dtype=float).reshape(-1)
        s, e = np.asarray(self.start, float), np.asarray(self.end, float)
        return s + t[:, None] * (e - s) + np.asarray(self.offset(t))[:, None] * self.outward


def cut_edge(cut: CutFn, start: np.ndarray, end: np.ndarray, *, reach: float = 0.45,
             label: str = "cut", iterations: int = 34) -> Edge:
    """The edge along the zero set of ``cut`` between two corners (both on the cut).

    A point of the edge at chord fraction t is the root of ``cut`` on the line through the
    chord point, perpendicular to the chord, within ``reach`` x chord on either side: the root
    closest to the chord, bracketed on a coarse scan and refined by bisection (``iterations``
    halvings of a bracket of reach / 6: far below a micrometre). Offsets already computed for
    the same fractions are reused. Raises ValueError where the line meets no root (the cut is
    not a graph over the chord).
    """
    start = np.asarray(start, float)
    end = np.asarray(end, float)
    chord = float(np.linalg.norm(end - start))
    d = (end - start) / chord
    nrm = np.array([d[1], -d[0]])
    scan = np.linspace(-reach * chord, reach * chord, 13)
    cache: dict[bytes, np.ndarray] = {}

    def solve(t: np.ndarray) -> np.ndarray:
        base = start + t[:, None] * (end - start)
        pts = base[:, None, :] + scan[None, :, None] * nrm
        g = cut(pts.reshape(-1, 2)).reshape(len(t), len(scan))
        sign_change = np.signbit(g[:, :-1]) != np.signbit(g[:, 1:])
        sign_change |= g[:, :-1] == 0
        # closest bracket to the chord (|offset| smallest)
        mid = 0.5 * (scan[:-1] + scan[1:])
        score = np.where(sign_change, np.abs(mid)[None, :], np.inf)
        j = np.argmin(score, axis=1)
        if not np.isfinite(score[np.arange(len(t)), j]).all():
            raise ValueError("the cut does not cross the line across the chord")
        lo, hi = scan[j].copy(), scan[j + 1].copy()
        glo = g[np.arange(len(t)), j]
        on_scan = glo == 0  # the root is the scan point: the bisection would leave it
        for _ in range(iterations):
            m = 0.5 * (lo + hi)
            gm = cut(base + m[:, None] * nrm)
            left = np.signbit(gm) == np.signbit(glo)
            lo = np.where(left, m, lo)
            glo = np.where(left, gm, glo)
            hi = np.where(left, hi, m)
        out = np.where(on_scan, scan[j], 0.5 * (lo + hi))
        out[(t <= 0) | (t >= 1)] = 0.0
        return out

    def offset(t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float).reshape(-1)
        key = t.tobytes()
        if key not in cache:
            if len(cache) > 16:
                cache.clear()
            cache[key] = solve(t)
        return cache[key].copy()

    return Edge(start=start, end=end, offset=offset, label=label)


def intersect_cuts(cut_a: CutFn, cut_b: CutFn, guess: np.ndarray, *, scale: float = 1000.0,
                   iterations: int = 40) -> np.ndarray:
    """The layout point where both cuts are zero, by Newton from ``guess`` (2,) mm -> (2,) mm.

    Raises ValueError when Newton does not converge (the cuts do not cross near the guess).
    """
    x = np.asarray(guess, dtype=float).copy()
    h = 1e-3 * scale
    for _ in range(iterations):
        probe = x + np.array([[0, 0], [h, 0], [0, h]])
        fa, fb = cut_a(probe), cut_b(probe)
        f = np.array([fa[0], fb[0]])
        jac = np.array([[fa[1] - fa[0], fa[2] - fa[0]], [fb[1] - fb[0], fb[2] - fb[0]]]) / h
        try:
            step = np.linalg.solve(jac, f)
        except np.linalg.LinAlgError:
            raise ValueError("the cuts are parallel near the guess") from None
        x = x - step
        if np.linalg.norm(step) < 1e-7 * scale:
            return x
        if np.linalg.norm(x - guess) > 10 * scale:
            break
    raise ValueError("the cuts do not cross near the guess")


@dataclass(frozen=True)
class HoleCurve:
    """A closed hole rim in the layout plane, clockwise (inner loop).

    ``shape``: "ellipse" (``half_axes`` = radii) or "rounded-rectangle" (``half_axes`` = half
    sides, ``radius`` = corner radius); ``angle`` rotates it (rad) about ``centre``.
    """

    shape: str
    centre: np.ndarray
    half_axes: tuple[float, float]
    angle: float = 0.0
    radius: float = 0.0
    label: str = "hole"

    def at(self, s: np.ndarray) -> np.ndarray:
        """Fractions s (m,) of the rim (0..1, clockwise) -> exact rim points (m, 2) mm."""
        s = np.mod(np.asarray(s, dtype=float).reshape(-1), 1.0)
        ha, hb = self.half_axes
        if self.shape == "ellipse":
            phi = -2 * np.pi * s  # clockwise
            local = np.column_stack([ha * np.cos(phi), hb * np.sin(phi)])
        elif self.shape == "rounded-rectangle":
            local = _rounded_rectangle(s, ha, hb, self.radius)
        else:
            raise ValueError(f"unknown hole shape {self.shape!r}")
        c, si = np.cos(self.angle), np.sin(self.angle)
        rot = np.array([[c, -si], [si, c]])
        return np.asarray(self.centre, float) + local @ rot.T

    @property
    def perimeter(self) -> float:
        """Rim length in the layout plane, mm."""
        p = self.at(np.linspace(0, 1, 2001))
        return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def _rounded_rectangle(s: np.ndarray, ha: float, hb: float, r: float) -> np.ndarray:
    """Arc-length fractions s (clockwise, from the middle of the +a side) -> (m, 2)."""
    sa, sb = ha - r, hb - r  # straight half lengths
    pieces = [2 * sb, 0.5 * np.pi * r, 2 * sa, 0.5 * np.pi * r,
              2 * sb, 0.5 * np.pi * r, 2 * sa, 0.5 * np.pi * r]
    total = float(np.sum(pieces))
    ends = np.cumsum(pieces)
    starts = ends - pieces
    # start at (ha, sb) going clockwise: down the +a side first
    arc = np.mod(s * total, total)
    out = np.empty((len(arc), 2))
    k = np.searchsorted(ends, arc, side="right").clip(0, 7)
    w = arc - starts[k]
    centres = np.array([[sa, -sb], [-sa, -sb], [-sa, sb], [sa, sb]])
    for piece in range(8):
        sel = k == piece
        if not sel.any():
            continue
        q = w[sel]
        side = piece // 2
        if piece % 2 == 0:  # straight
            if side == 0:
                out[sel] = np.column_stack([np.full_like(q, ha), sb - q])
            elif side == 1:
                out[sel] = np.column_stack([sa - q, np.full_like(q, -hb)])
            elif side == 2:
                out[sel] = np.column_stack([np.full_like(q, -ha), -sb + q])
            else:
                out[sel] = np.column_stack([-sa + q, np.full_like(q, hb)])
        else:  # quarter circle, clockwise
            start_angle = (0.0, -0.5 * np.pi, np.pi, 0.5 * np.pi)[side]
            phi = start_angle - q / max(r, 1e-12)
            out[sel] = centres[side] + r * np.column_stack([np.cos(phi), np.sin(phi)])
    return out


@dataclass(frozen=True)
class Outline:
    """A plate outline in the layout plane: outer edges (CCW, corner i = ``edges[i].start``)
    and holes (CW)."""

    edges: tuple[Edge, ...]
    holes: tuple[HoleCurve, ...] = field(default_factory=tuple)

    @property
    def corners(self) -> np.ndarray:
        """(c, 2) corner positions, layout mm, in loop order."""
        return np.array([e.start for e in self.edges], dtype=float)

    def polygon(self, per_edge: int = 400) -> np.ndarray:
        """The outer loop as a closed polygon (q, 2) (last vertex not repeated)."""
        t = np.linspace(0.0, 1.0, per_edge + 1)[:-1]
        return np.vstack([e.at(t) for e in self.edges])

    def hole_polygons(self, per_hole: int = 600) -> list[np.ndarray]:
        """Each hole rim as a polygon (per_hole, 2), clockwise."""
        s = np.linspace(0.0, 1.0, per_hole, endpoint=False)
        return [h.at(s) for h in self.holes]


def point_in_polygon(ab: np.ndarray, polygon: np.ndarray, *, chunk: int = 2000) -> np.ndarray:
    """Even-odd test: (m, 2) points, (q, 2) closed polygon -> (m,) bool."""
    ab = np.asarray(ab, dtype=float).reshape(-1, 2)
    p0 = np.asarray(polygon, dtype=float)
    p1 = np.roll(p0, -1, axis=0)
    out = np.zeros(len(ab), dtype=bool)
    for lo in range(0, len(ab), chunk):
        x = ab[lo:lo + chunk, 0][:, None]
        y = ab[lo:lo + chunk, 1][:, None]
        crosses = (p0[None, :, 1] > y) != (p1[None, :, 1] > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xi = p0[None, :, 0] + (y - p0[None, :, 1]) * (p1[None, :, 0] - p0[None, :, 0]) / (
                p1[None, :, 1] - p0[None, :, 1])
        out[lo:lo + chunk] = (crosses & (x < xi)).sum(axis=1) % 2 == 1
    return out


def polyline_distance(ab: np.ndarray, line: np.ndarray, *, closed: bool) -> np.ndarray:
    """(m, 2) points -> (m,) distance to a dense polyline (q, 2): nearest vertex by k-d tree,
    then exact distance to the segments either side of it."""
    ab = np.asarray(ab, dtype=float).reshape(-1, 2)
    line = np.asarray(line, dtype=float)
    q = len(line)
    _, j = cKDTree(line).query(ab)
    best = np.linalg.norm(ab - line[j], axis=1)
    for step in (-1, 1):
        k = j + step
        if closed:
            k = np.mod(k, q)
        valid = (k >= 0) & (k < q)
        k = np.clip(k, 0, q - 1)
        a, b = line[j], line[k]
        ab_vec = b - a
        denom = np.maximum((ab_vec**2).sum(axis=1), 1e-300)
        s = np.clip(((ab - a) * ab_vec).sum(axis=1) / denom, 0.0, 1.0)
        d = np.linalg.norm(ab - (a + s[:, None] * ab_vec), axis=1)
        best = np.where(valid, np.minimum(best, d), best)
    return best


def signed_area(polygon: np.ndarray) -> float:
    """Shoelace area of a closed polygon (q, 2), positive when counter-clockwise."""
    x, y = np.asarray(polygon, float).T
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def arc_length_fractions(xyz: np.ndarray) -> np.ndarray:
    """(k, 3) polyline -> (k,) cumulative length / total, 0 .. 1."""
    seg = np.linalg.norm(np.diff(xyz, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    return cum / cum[-1]


def at_arc_lengths(param: np.ndarray, xyz: np.ndarray, fractions: Sequence[float] | np.ndarray
                   ) -> np.ndarray:
    """Parameters at given arc-length fractions of a densely sampled curve: ``param`` (k,)
    increasing, ``xyz`` (k, 3) the curve at them -> (m,) parameters (linear inversion)."""
    return np.interp(np.asarray(fractions, float), arc_length_fractions(xyz), param)
