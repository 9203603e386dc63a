"""Seeded generators of labelled plates: the paper's training data and realistic test plates.

Every generator returns a :class:`LabelledPlate`: points (n, 3) float mm, labels (n,) int8
(0 interior, 1 boundary, 2 corner, :mod:`plate_recon.labels`), the true surface as a callable
on the unit square, the true parameters of every point, the corner indices and the whole
boundary loop in loop order.

Orientation (the same as :func:`plate_recon.fitting.fit_coons_surface`): corner 0 is at uv
(0, 0), corner 1 at (1, 0), corner 2 at (1, 1), corner 3 at (0, 1); the loop runs
corner 0 -> chain 0 (v = 0, u 0->1) -> corner 1 -> chain 1 (u = 1, v 0->1) -> corner 2 ->
chain 2 (v = 1, u 1->0) -> corner 3 -> chain 3 (u = 0, v 1->0).

Kinds:

* the paper's generator (Song et al. 2020, section 2.2.1), unit scale: ``PAPER_KINDS``;
* realistic plates at full ship scale (2-3.5 m x 5-12 m, points 400-1400 mm apart, 70-500
  points, ship coordinates): ``REALISTIC_KINDS``.

Plate files: :func:`write_plate` / :func:`read_plate` and :class:`LabelledPlate` live in
:mod:`plate_recon.lab.plates` (shared with the other generators) and are re-exported here.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import PlateReconError
from ..labels import BOUNDARY, CORNER, INTERIOR
from .plates import LabelledPlate, SurfaceFn, read_plate, write_plate  # noqa: F401 (re-exported)

PAPER_KINDS: tuple[str, ...] = (
    "plane",
    "elliptic-paraboloid",
    "hyperbolic-paraboloid",
    "parabolic-cylinder",
)
REALISTIC_KINDS: tuple[str, ...] = (
    "curved-edge",
    "concave-edge",
    "uneven",
    "line-by-line",
    "near-edge",
    "noisy",
    "long-thin",
    "hull-like",
)
KINDS: tuple[str, ...] = PAPER_KINDS + REALISTIC_KINDS
PAPER_GRID_SIZES: tuple[int, ...] = (9, 11, 13, 15, 17)

#: Full-scale ranges of the realistic plates (mm, counts).
PLATE_WIDTH_MM = (2000.0, 3500.0)
PLATE_LENGTH_MM = (5000.0, 12000.0)
SPACING_MM = (400.0, 1400.0)
N_POINTS = (70, 500)

# Wigley hull at full scale (the README's x 40 of the 2.5 m model): L = 100 m, B/L = 0.1,
# T/L = 0.0625, y = B/2 (1 - (2x/L)^2) (1 - (z/T)^2), z = 0 at the waterline.
WIGLEY_L_MM = 100_000.0
WIGLEY_B_MM = 10_000.0
WIGLEY_T_MM = 6_250.0


# --------------------------------------------------------------------------------------------
# small helpers


def _as_rng(rng: np.random.Generator | int | None) -> np.random.Generator:
    return np.random.default_rng(rng)


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random rotation, (3, 3) float (unit quaternion from 4 Gaussians)."""
    q = rng.standard_normal(4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def edge_uv(edge: int, t: np.ndarray) -> np.ndarray:
    """uv (m, 2) of the boundary of [0,1]^2: edge 0..3 at loop parameters ``t`` (m,) in [0, 1]."""
    t = np.asarray(t, dtype=np.float64)
    o, z = np.ones_like(t), np.zeros_like(t)
    return np.stack([(t, z), (o, t), (1 - t, o), (z, 1 - t)][edge], axis=-1)


def surface_normals(surface: SurfaceFn, uv: np.ndarray, step=(1e-6, 1e-6)) -> np.ndarray:
    """Normals ``Su x Sv`` ``(m, 3)`` of a surface at uv ``(m, 2)`` by central differences of
    ``step`` (uv units, per direction), one-sided where ``uv +- step`` would leave [0, 1].
    Not normalised: a near-zero row marks a degenerate point."""
    uv = np.asarray(uv, dtype=np.float64)

    def diff(axis: int) -> np.ndarray:
        d = np.zeros(2)
        d[axis] = step[axis]
        lo, hi = np.clip(uv - d, 0.0, 1.0), np.clip(uv + d, 0.0, 1.0)
        return (surface(hi) - surface(lo)) / (hi[:, axis] - lo[:, axis])[:, None]

    return np.cross(diff(0), diff(1))


def _polyline_lengths(xyz: np.ndarray) -> np.ndarray:
    """(m, 3) points -> (m,) cumulative chord length from the first point."""
    seg = np.linalg.norm(np.diff(xyz, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)])


def edge_tables(surface: SurfaceFn, *, m: int = 257) -> tuple[np.ndarray, np.ndarray]:
    """Arc-length tables of the four edges of ``surface``.

    Returns (t (m,), cum (4, m)): ``cum[e, j]`` is the length (surface units) of edge ``e``
    from its start to parameter ``t[j]``.
    """
    t = np.linspace(0.0, 1.0, m)
    cum = np.stack([_polyline_lengths(surface(edge_uv(e, t))) for e in range(4)])
    return t, cum


def reparametrise_by_arc_length(surface: SurfaceFn, *, m: int = 129) -> SurfaceFn:
    """``surface`` re-parametrised so that equal steps in u (v) are equal lengths.

    The length functions are averaged over the lines v = 0, 1/2, 1 (u = 0, 1/2, 1); the map
    stays a smooth monotone reparametrisation of the same patch, so points sampled on a uv
    grid come out evenly spaced as on a measured plate.
    """
    g = np.linspace(0.0, 1.0, m)

    def frac(lines: list[np.ndarray]) -> np.ndarray:
        cums = [_polyline_lengths(surface(uv)) for uv in lines]
        return np.mean([c / c[-1] for c in cums], axis=0)

    fu = frac([np.stack([g, np.full(m, c)], axis=1) for c in (0.0, 0.5, 1.0)])
    fv = frac([np.stack([np.full(m, c), g], axis=1) for c in (0.0, 0.5, 1.0)])

    def reparam(uv: np.ndarray) -> np.ndarray:
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        return surface(np.stack([np.interp(uv[:, 0], fu, g), np.interp(uv[:, 1], fv, g)], 1))

    return reparam


def _mid_lengths(surface: SurfaceFn, m: int = 65) -> tuple[float, float]:
    """Lengths of the mid lines v = 1/2 (along u) and u = 1/2 (along v)."""
    g = np.linspace(0.0, 1.0, m)
    lu = _polyline_lengths(surface(np.stack([g, np.full(m, 0.5)], 1)))[-1]
    lv = _polyline_lengths(surface(np.stack([np.full(m, 0.5), g], 1)))[-1]
    return float(lu), float(lv)


# --------------------------------------------------------------------------------------------
# sampling a true surface as a plate is measured


@dataclass(frozen=True)
class Layout:
    """Where the points of a plate are, in the uv square of its surface.

    Attributes:
        edge_t: four (k_e,) float arrays, loop parameters in (0, 1) of the boundary points
            of each edge (corners excluded), increasing.
        interior: (m, 2) float uv strictly inside the square.
    """

    edge_t: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    interior: np.ndarray


def _edge_positions(
    length: float,
    spacing: float,
    rng: np.random.Generator,
    *,
    jitter: float = 0.25,
    uneven: bool = False,
) -> np.ndarray:
    """Arc-length fractions (k,) in (0, 1) of the points along one edge, corners excluded.

    ``jitter``: each position moves by up to this fraction of one gap. ``uneven``: the gaps
    vary smoothly between about 0.5 and 1.6 times the spacing.
    """
    k = max(1, int(round(length / spacing)))
    if uneven:
        phase, amp = rng.uniform(0, 2 * np.pi), rng.uniform(0.35, 0.55)
        gaps = 1.0 + amp * np.sin(phase + np.linspace(0, rng.uniform(2, 6), k))
        gaps *= rng.uniform(0.8, 1.2, k)
        pos = np.cumsum(gaps)[:-1] / gaps.sum()
    else:
        pos = (np.arange(1, k) + rng.uniform(-jitter, jitter, k - 1)) / k
    return np.sort(pos)


def _fractions_to_t(frac: np.ndarray, t: np.ndarray, cum: np.ndarray) -> np.ndarray:
    """Arc-length fractions along an edge -> its loop parameter (inverse of the length table)."""
    return np.interp(frac * cum[-1], cum, t)


def _min_dist_filter(
    candidates: np.ndarray,
    existing: np.ndarray,
    radius: np.ndarray | float,
    scale: np.ndarray,
    *,
    limit: int | None = None,
) -> np.ndarray:
    """Greedy dart throwing: keep candidates (m, 2) uv farther than ``radius`` (mm) from the
    points kept so far and from ``existing`` (k, 2). ``scale`` (2,) converts uv to mm."""
    kept: list[np.ndarray] = []
    pool = existing * scale
    r = np.broadcast_to(np.asarray(radius, dtype=np.float64), (len(candidates),))
    for c, rc in zip(candidates, r):
        p = c * scale
        if len(pool) and np.min(np.sum((pool - p) ** 2, axis=1)) < rc * rc:
            continue
        kept.append(c)
        pool = np.vstack([pool, p[None]])
        if limit is not None and len(kept) >= limit:
            break
    return np.array(kept).reshape(-1, 2)


def grid_layout(
    surface: SurfaceFn,
    rng: np.random.Generator,
    *,
    spacing_mm: float,
    jitter: float = 0.15,
    n_random: int | None = None,
    edge_spacing_mm: float | None = None,
) -> Layout:
    """Jittered grid of interior points about ``spacing_mm`` apart plus a few random ones;
    boundary points about ``edge_spacing_mm`` (default ``spacing_mm``) apart along each edge."""
    lu, lv = _mid_lengths(surface)
    t, cum = edge_tables(surface)
    es = spacing_mm if edge_spacing_mm is None else edge_spacing_mm
    edge_t = tuple(_fractions_to_t(_edge_positions(cum[e, -1], es, rng), t, cum[e]) for e in range(4))
    nu, nv = max(2, round(lu / spacing_mm)), max(2, round(lv / spacing_mm))
    gu, gv = np.meshgrid(np.arange(1, nu) / nu, np.arange(1, nv) / nv, indexing="ij")
    grid = np.stack([gu.ravel(), gv.ravel()], axis=1)
    grid += rng.uniform(-jitter, jitter, grid.shape) / np.array([nu, nv])
    if n_random is None:
        n_random = int(rng.integers(0, max(1, len(grid) // 10) + 1))
    margin = np.array([0.5 / nu, 0.5 / nv])
    cand = rng.uniform(margin, 1 - margin, (4 * n_random + 4, 2))
    extra = _min_dist_filter(cand, grid, 0.35 * spacing_mm, np.array([lu, lv]), limit=n_random)
    return Layout(edge_t, np.vstack([grid, extra]))  # type: ignore[arg-type]


def uneven_layout(surface: SurfaceFn, rng: np.random.Generator, *, spacing_mm: float) -> Layout:
    """Uneven density: dart throwing with a minimum distance that varies 0.55-1.7 x spacing
    over the plate (a gradient plus a dense and a sparse blob), uneven gaps along the edges."""
    lu, lv = _mid_lengths(surface)
    t, cum = edge_tables(surface)
    edge_t = tuple(
        _fractions_to_t(_edge_positions(cum[e, -1], spacing_mm, rng, uneven=True), t, cum[e])
        for e in range(4)
    )
    area_pts = lu * lv / spacing_mm**2
    cand = rng.uniform(0.0, 1.0, (int(30 * area_pts) + 50, 2))
    g = rng.normal(size=2)
    c1, c2 = rng.uniform(0.2, 0.8, (2, 2))
    field_ = (
        0.25 * ((cand - 0.5) @ (g / np.linalg.norm(g)))
        - 0.45 * np.exp(-np.sum(((cand - c1) * 3.0) ** 2, axis=1))
        + 0.5 * np.exp(-np.sum(((cand - c2) * 3.0) ** 2, axis=1))
    )
    radius = spacing_mm * np.clip(1.0 + field_, 0.55, 1.7)
    scale = np.array([lu, lv])
    # keep a half-radius band free along the edges so the interior stays interior
    d_edge = np.min(np.stack([cand, 1 - cand], axis=2) * scale[None, :, None], axis=(1, 2))
    ok = d_edge > 0.5 * radius
    interior = _min_dist_filter(cand[ok], np.zeros((0, 2)), radius[ok], scale)
    return Layout(edge_t, interior)  # type: ignore[arg-type]


def line_layout(surface: SurfaceFn, rng: np.random.Generator, *, spacing_mm: float) -> Layout:
    """Points measured along frame lines: rows of constant u (across the plate, along v),
    rows 0.75-1.25 x spacing apart, each row with its own spacing (0.5-1.0 x) and jitter.
    The first and last rows are the short edges (u = 0, u = 1); the row ends are the
    boundary points of the long edges (v = 0, v = 1)."""
    lu, lv = _mid_lengths(surface)
    gaps = rng.uniform(0.75, 1.25, max(2, round(lu / spacing_mm)))
    rows = np.concatenate([[0.0], np.cumsum(gaps) / gaps.sum()])
    rows[-1] = 1.0
    row_v = []
    for _ in rows:
        sp = spacing_mm * rng.uniform(0.5, 1.0)
        k = max(2, round(lv / sp))
        row_v.append(np.sort((np.arange(1, k) + rng.uniform(-0.2, 0.2, k - 1)) / k))
    inner = rows[1:-1]
    edge_t = (inner, row_v[-1], 1.0 - inner[::-1], 1.0 - row_v[0][::-1])
    interior = np.concatenate([np.stack([np.full(len(v), u), v], axis=1) for u, v in zip(inner, row_v[1:-1])])
    return Layout(edge_t, interior)  # type: ignore[arg-type]


def near_edge_layout(
    surface: SurfaceFn,
    rng: np.random.Generator,
    *,
    spacing_mm: float,
    n_near: int | None = None,
    distance_mm: tuple[float, float] | None = None,
) -> Layout:
    """A jittered grid plus ``n_near`` (3-10) interior points only 0.04-0.2 x spacing (at
    least 20 mm) inside an edge, away from the corners: the paper's failure case (Fig. 13)."""
    base = grid_layout(surface, rng, spacing_mm=spacing_mm, n_random=0)
    lu, lv = _mid_lengths(surface)
    if n_near is None:
        n_near = int(rng.integers(3, 11))
    lo, hi = distance_mm or (max(20.0, 0.04 * spacing_mm), 0.2 * spacing_mm)
    d = rng.uniform(lo, hi, n_near)
    along = rng.uniform(0.15, 0.85, n_near)
    edges = rng.integers(0, 4, n_near)
    du, dv = d / lu, d / lv
    uv = np.select(
        [edges[:, None] == e for e in range(4)],
        [
            np.stack([along, dv], 1),
            np.stack([1 - du, along], 1),
            np.stack([along, 1 - dv], 1),
            np.stack([du, along], 1),
        ],
    )
    # a near-edge point replaces grid points closer than half a spacing to it
    scale = np.array([lu, lv])
    dist = np.linalg.norm((base.interior[:, None] - uv[None]) * scale, axis=2)
    keep = dist.min(axis=1) > 0.5 * spacing_mm
    return Layout(base.edge_t, np.vstack([base.interior[keep], uv]))


LAYOUTS: dict[str, Callable[..., Layout]] = {
    "grid": grid_layout,
    "uneven": uneven_layout,
    "lines": line_layout,
    "near-edge": near_edge_layout,
}


def measure(
    surface: SurfaceFn,
    layout: Layout,
    rng: np.random.Generator,
    *,
    name: str,
    kind: str,
    noise_mm: float = 0.0,
    shuffle: bool = True,
    meta: dict | None = None,
) -> LabelledPlate:
    """Evaluate ``surface`` at a layout, label, optionally add noise and shuffle.

    ``noise_mm``: sigma of isotropic normal noise added to every point (mm).
    ``shuffle``: store the points in random order (measured files are unorganized).
    """
    corner_uv = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    loop_uv, loop_lab = [], []
    for e in range(4):
        loop_uv += [corner_uv[e][None], edge_uv(e, layout.edge_t[e])]
        loop_lab += [[CORNER], [BOUNDARY] * len(layout.edge_t[e])]
    buv = np.vstack(loop_uv)
    uv = np.vstack([buv, layout.interior])
    labels = np.concatenate([np.concatenate(loop_lab), np.full(len(layout.interior), INTERIOR)]).astype(
        np.int8
    )
    points = np.asarray(surface(uv), dtype=np.float64)
    if noise_mm > 0:
        points = points + rng.normal(0.0, noise_mm, points.shape)
    k = len(buv)
    loop = np.arange(k)
    corners = loop[labels[:k] == CORNER]
    if shuffle:
        perm = rng.permutation(len(uv))
        inv = np.argsort(perm)
        points, labels, uv = points[perm], labels[perm], uv[perm]
        loop, corners = inv[loop], inv[corners]
    return LabelledPlate(
        name=name,
        kind=kind,
        points=points,
        labels=labels,
        surface=surface,
        corners=corners,
        loop=loop,
        uv=uv,
        meta=dict(meta or {}, noise_mm=float(noise_mm)),
    )


# --------------------------------------------------------------------------------------------
# the paper's generator (section 2.2.1)


def paper_depth(kind: str, xy: np.ndarray, *, a: float, b: float, c: float) -> np.ndarray:
    """Depth z (m,) of eq. 3 at plane points ``xy`` (m, 2).

    plane: 0; elliptic paraboloid: c (x^2/a^2 + y^2/b^2); hyperbolic paraboloid:
    c (y^2/b^2 - x^2/a^2); parabolic cylinder: c x^2.
    """
    x, y = xy[:, 0], xy[:, 1]
    if kind == "plane":
        return np.zeros_like(x)
    if kind == "elliptic-paraboloid":
        return c * (x**2 / a**2 + y**2 / b**2)
    if kind == "hyperbolic-paraboloid":
        return c * (y**2 / b**2 - x**2 / a**2)
    if kind == "parabolic-cylinder":
        return c * x**2
    raise ValueError(f"unknown paper kind {kind!r}; expected one of {PAPER_KINDS}")


def _random_convex_quad(rng: np.random.Generator, *, jitter: float = 0.2) -> np.ndarray:
    """Four corners (4, 2), counter-clockwise, strictly convex: a rectangle 2 x 2r
    (r in [0.35, 1]) centred on the origin, each corner moved by up to ``jitter``."""
    while True:
        r = rng.uniform(0.35, 1.0)
        quad = np.array([[-1, -r], [1, -r], [1, r], [-1, r]], dtype=np.float64)
        quad += rng.uniform(-jitter, jitter, quad.shape)
        e = np.roll(quad, -1, axis=0) - quad
        cross = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
        if np.all(cross > 0.05):
            return quad


def paper_plate(
    rng: np.random.Generator | int | None,
    *,
    kind: str,
    n_grid: int | None = None,
    n_random: int | None = None,
    max_depth_ratio: float = 0.5,
    normalize: bool = True,
    edge_jitter: float = 0.3,
    shuffle: bool = True,
    name: str | None = None,
) -> LabelledPlate:
    """A plate from the paper's generator (Song et al. 2020, section 2.2.1), unit scale.

    Four corners of a random convex quadrilateral in the xy plane; ``n_grid - 2`` boundary
    points on each straight line joining adjacent corners (randomly placed: stratified
    with ``edge_jitter``); an (n_grid-2) x (n_grid-2) uniform interior grid plus
    ``n_random`` random interior points (default 0 to 2 n_grid); depth z from eq. 3
    (``paper_depth``, a, b uniform in [-1, 1], c in [0, 1]); a uniformly random rotation.
    The paper reviewed plates by hand and removed distorted ones; here (a, b, c) are drawn
    again while the depth range exceeds ``max_depth_ratio`` x the plate's xy extent.
    ``normalize``: centre and scale into the unit sphere, as the paper does for training.

    Args:
        rng: a numpy Generator or a seed.
        kind: one of ``PAPER_KINDS``.
        n_grid: grid size n (the paper: 9, 11, 13, 15, 17; default one of those at random).
    Returns:
        LabelledPlate with 4 (n_grid - 1) boundary points (4 corners) and
        (n_grid - 2)^2 + n_random interior points.
    """
    if kind not in PAPER_KINDS:
        raise ValueError(f"unknown paper kind {kind!r}; expected one of {PAPER_KINDS}")
    rng = _as_rng(rng)
    n = int(rng.choice(PAPER_GRID_SIZES)) if n_grid is None else int(n_grid)
    if n < 3:
        raise ValueError(f"n_grid must be >= 3, got {n}")
    quad = _random_convex_quad(rng)
    extent = float(np.ptp(quad, axis=0).max())
    probe_uv = np.stack(np.meshgrid(*(np.linspace(0, 1, 9),) * 2), -1).reshape(-1, 2)

    def bilinear(uv: np.ndarray) -> np.ndarray:
        u, v = uv[:, :1], uv[:, 1:]
        return (1 - u) * (1 - v) * quad[0] + u * (1 - v) * quad[1] + u * v * quad[2] + (1 - u) * v * quad[3]

    for _ in range(1000):
        a, b = (rng.uniform(0.0, 1.0, 2) * 2 - 1).tolist()
        c = float(rng.uniform(0.0, 1.0))
        if min(abs(a), abs(b)) < 1e-3:
            continue
        depth = paper_depth(kind, bilinear(probe_uv), a=a, b=b, c=c)
        if np.ptp(depth) <= max_depth_ratio * extent:
            break
    else:  # pragma: no cover - the acceptance rate is far above 1/1000
        raise PlateReconError(f"paper_plate({kind!r}): no undistorted shape in 1000 draws")
    rot = random_rotation(rng)
    centre, radius = np.zeros(3), 1.0

    def raw(uv: np.ndarray) -> np.ndarray:
        xy = bilinear(np.asarray(uv, dtype=np.float64).reshape(-1, 2))
        return np.column_stack([xy, paper_depth(kind, xy, a=a, b=b, c=c)]) @ rot.T

    if normalize:
        dense = raw(np.stack(np.meshgrid(*(np.linspace(0, 1, 33),) * 2), -1).reshape(-1, 2))
        centre = dense.mean(axis=0)
        radius = float(np.linalg.norm(dense - centre, axis=1).max())

    def surface(uv: np.ndarray) -> np.ndarray:
        return (raw(uv) - centre) / radius

    k = n - 1
    edge_t = tuple(
        np.sort((np.arange(1, k) + rng.uniform(-edge_jitter, edge_jitter, k - 1)) / k) for _ in range(4)
    )
    g = np.arange(1, n - 1) / (n - 1)
    gu, gv = np.meshgrid(g, g, indexing="ij")
    grid = np.stack([gu.ravel(), gv.ravel()], axis=1)
    if n_random is None:
        n_random = int(rng.integers(0, 2 * n + 1))
    step = 1.0 / (n - 1)
    cand = rng.uniform(0.5 * step, 1 - 0.5 * step, (4 * n_random + 4, 2))
    extra = _min_dist_filter(cand, grid, 0.25 * step, np.ones(2), limit=n_random)
    if len(extra) < n_random:  # pragma: no cover - 4x candidates always suffice
        raise PlateReconError(f"paper_plate: could not place {n_random} random points")
    layout = Layout(edge_t, np.vstack([grid, extra]))  # type: ignore[arg-type]
    meta = {"n_grid": n, "n_random": n_random, "a": a, "b": b, "c": c, "normalized": normalize}
    return measure(
        surface,
        layout,
        rng,
        name=name or f"{kind}-n{n}",
        kind=kind,
        shuffle=shuffle,
        meta=meta,
    )


#: The architecture document's name for the paper's generator.
synthetic_plate = paper_plate


# --------------------------------------------------------------------------------------------
# realistic full-scale plates


def _bezier(ctrl: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Cubic Bezier (4, d) at t (m,) -> (m, d)."""
    t = t[:, None]
    s = 1 - t
    return s**3 * ctrl[0] + 3 * s * s * t * ctrl[1] + 3 * s * t * t * ctrl[2] + t**3 * ctrl[3]


class _Edge:
    """A planar cubic Bezier edge evaluated by arc-length fraction."""

    def __init__(self, ctrl: np.ndarray, m: int = 257):
        self.ctrl = ctrl
        self.t = np.linspace(0.0, 1.0, m)
        cum = _polyline_lengths(_bezier(ctrl, self.t))
        self.length = float(cum[-1])
        self.frac = cum / cum[-1]

    def __call__(self, s: np.ndarray) -> np.ndarray:
        return _bezier(self.ctrl, np.interp(s, self.frac, self.t))


def _outline(corners: np.ndarray, offsets: np.ndarray) -> tuple[_Edge, _Edge, _Edge, _Edge]:
    """Four planar edges in loop order (corner e -> corner e+1) from corners (4, 2) and
    outward normal offsets (4, 2) of the two inner Bezier control points (mm)."""
    edges = []
    for e in range(4):
        p0, p3 = corners[e], corners[(e + 1) % 4]
        d = p3 - p0
        nrm = np.array([d[1], -d[0]]) / np.linalg.norm(d)  # outward for a CCW loop
        ctrl = np.array([p0, p0 + d / 3 + offsets[e, 0] * nrm, p0 + 2 * d / 3 + offsets[e, 1] * nrm, p3])
        edges.append(_Edge(ctrl))
    return tuple(edges)  # type: ignore[return-value]


def coons_map(edges: Sequence[Callable[[np.ndarray], np.ndarray]]) -> SurfaceFn:
    """Coons patch uv (m, 2) -> (m, d) of four edge maps in loop order (each [0,1] -> (m, d),
    edge e from corner e to corner e+1; corners at uv (0,0), (1,0), (1,1), (0,1))."""
    e0, e1, e2, e3 = edges
    c = [np.asarray(e(np.array([0.0])))[0] for e in edges]

    def patch(uv: np.ndarray) -> np.ndarray:
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        u, v = uv[:, :1], uv[:, 1:]
        bottom, right = e0(uv[:, 0]), e1(uv[:, 1])
        top, left = e2(1 - uv[:, 0]), e3(1 - uv[:, 1])
        bilin = (1 - u) * (1 - v) * c[0] + u * (1 - v) * c[1] + u * v * c[2] + (1 - u) * v * c[3]
        return (1 - v) * bottom + v * top + (1 - u) * left + u * right - bilin

    return patch


def _is_regular(plane_map: SurfaceFn, m: int = 41) -> bool:
    """True when the planar map (uv -> (m, 2)) keeps its orientation (either sign) with a
    Jacobian well away from 0 everywhere (the patch neither folds nor pinches)."""
    g = np.linspace(0.0, 1.0, m)
    uu, vv = np.meshgrid(g, g, indexing="ij")
    p = plane_map(np.stack([uu.ravel(), vv.ravel()], 1)).reshape(m, m, 2)
    pu, pv = np.gradient(p, g, g, axis=(0, 1))
    det = pu[..., 0] * pv[..., 1] - pu[..., 1] * pv[..., 0]
    det = det * np.sign(np.median(det))
    return bool(det.min() > 0.15 * np.median(det))


def _pick_spacing(rng: np.random.Generator, lu: float, lv: float, *, density: float = 1.0) -> float:
    """A spacing in SPACING_MM whose estimated point count density x (lu/s+1)(lv/s+1)
    stays inside N_POINTS with a margin."""
    s = np.linspace(*SPACING_MM, 201)
    est = density * (lu / s + 1) * (lv / s + 1)
    ok = (est >= N_POINTS[0] * 1.1) & (est <= N_POINTS[1] * 0.9)
    if not ok.any():
        raise PlateReconError(
            f"no spacing in {SPACING_MM} mm gives {N_POINTS} points on a {lu:.0f} x {lv:.0f} mm plate"
        )
    return float(rng.choice(s[ok]))


def _placement(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Rotation (3, 3) and offset (3,) mm placing a plate's local frame (x along the
    plate's length, y across it, z its normal) in ship coordinates: length along the ship
    (x), roll from side shell to bottom, a few degrees of yaw and pitch; offsets of tens
    of metres (x in [-100, 100] m, y in [0, 20] m, z in [0, 18] m)."""
    phi = rng.uniform(0.0, np.pi / 2)
    e1 = np.array([1.0, 0.0, 0.0])
    e2 = np.array([0.0, -np.sin(phi), np.cos(phi)])
    frame = np.column_stack([e1, e2, np.cross(e1, e2)])
    yaw, pitch = np.radians(rng.uniform(-8, 8, 2))
    rz = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    ry = np.array([[np.cos(pitch), 0, np.sin(pitch)], [0, 1, 0], [-np.sin(pitch), 0, np.cos(pitch)]])
    offset = np.array([rng.uniform(-100e3, 100e3), rng.uniform(0.0, 20e3), rng.uniform(0.0, 18e3)])
    return rz @ ry @ frame, offset


def _height_function(rng: np.random.Generator, length: float, width: float):
    """Out-of-plane shape h(x, y) (mm) of a hull plate in its local frame: a quadratic with
    girth radius 3-60 m (flat in a quarter of the plates), length radius 20-400 m, some
    twist, and a girth curvature that changes along the length."""

    def radius(lo: float, hi: float) -> float:
        return float(np.exp(rng.uniform(np.log(lo), np.log(hi))) * rng.choice([-1.0, 1.0]))

    kyy = 0.0 if rng.uniform() < 0.25 else 1.0 / radius(3e3, 60e3)
    kxx = 1.0 / radius(20e3, 400e3)
    kxy = rng.uniform(-0.3, 0.3) * np.sqrt(abs(kxx * kyy))
    q = rng.uniform(-0.3, 0.3)

    def h(xy: np.ndarray) -> np.ndarray:
        x, y = xy[:, 0], xy[:, 1]
        return 0.5 * (kxx * x * x + 2 * kxy * x * y + kyy * y * y * (1 + q * x / (length / 2)))

    return h, {"kxx": kxx, "kyy": kyy, "kxy": float(kxy), "q": float(q)}


def _plate_size(rng: np.random.Generator, kind: str) -> tuple[float, float]:
    """(length, width) mm: 5-12 m x 2-3.5 m; long-thin plates have aspect 4-6."""
    if kind == "long-thin":
        aspect = rng.uniform(4.0, 6.0)
        width = rng.uniform(PLATE_WIDTH_MM[0], min(PLATE_WIDTH_MM[1], PLATE_LENGTH_MM[1] / aspect))
        return float(width * aspect), float(width)
    return float(rng.uniform(*PLATE_LENGTH_MM)), float(rng.uniform(*PLATE_WIDTH_MM))


def _edge_offsets(
    rng: np.random.Generator, kind: str, length: float, width: float
) -> tuple[np.ndarray, dict]:
    """Bezier control offsets (4, 2) mm (outward positive) of the four edges by kind."""
    lengths = np.array([length, width, length, width])
    if kind == "curved-edge":
        sag = rng.uniform(0.01, 0.04, 4) * lengths * rng.choice([-1.0, 1.0], 4)
        s_shape = rng.uniform(0, 1, 4) < 0.25  # some edges with an inflection
        off = np.stack([sag, np.where(s_shape, -sag, sag)], 1) / 0.75
        return off, {"edge_sag_mm": sag.tolist()}
    sag = rng.uniform(-0.004, 0.004, 4) * lengths
    if kind == "concave-edge":
        n_conc = 1 if rng.uniform() < 0.6 else 2
        which = rng.choice(4, n_conc, replace=False)
        # an inward bow of 4-12 % of the edge, at most 30 % of the plate's width
        depth = np.minimum(rng.uniform(0.04, 0.12, n_conc) * lengths[which], 0.3 * width)
        sag[which] = -depth
        return np.stack([sag, sag], 1) / 0.75, {"concave_edges": which.tolist(), "edge_sag_mm": sag.tolist()}
    return np.stack([sag, sag], 1) / 0.75, {"edge_sag_mm": sag.tolist()}


def _plane_corners(rng: np.random.Generator, length: float, width: float) -> np.ndarray:
    """Corners (4, 2) mm, CCW, of a length x width plate centred on 0: plate ends sheared
    by up to 0.15 x width (butts are not square to the seams), corners moved 0-2 % of width."""
    shear = rng.uniform(-0.15, 0.15, 2) * width
    c = np.array(
        [
            [-length / 2 - shear[0] / 2, -width / 2],
            [length / 2 - shear[1] / 2, -width / 2],
            [length / 2 + shear[1] / 2, width / 2],
            [-length / 2 + shear[0] / 2, width / 2],
        ]
    )
    return c + rng.uniform(-0.02, 0.02, (4, 2)) * width


def _wigley_surface(
    rng: np.random.Generator, length: float, width: float, edges_xy: tuple[_Edge, ...]
) -> tuple[Callable[[np.ndarray], np.ndarray], dict]:
    """Lift of plane coordinates (x along the ship, g girth from the patch centre) onto the
    full-scale Wigley hull (keel at z = 0, waterline at z = T), ship coordinates."""
    L, B, T = WIGLEY_L_MM, WIGLEY_B_MM, WIGLEY_T_MM
    # girth of a station (z from -T to 0) shrinks towards the ends; stay where it fits
    xc = rng.uniform(-0.42 * L + length / 2, 0.42 * L - length / 2) if length < 0.84 * L else 0.0
    zz = np.linspace(-T, 0.0, 513)

    def station(x: float) -> np.ndarray:
        return (B / 2) * (1 - (2 * x / L) ** 2) * (1 - (zz / T) ** 2)

    girth = _polyline_lengths(np.column_stack([station(xc), zz]))
    x_end = max(abs(xc - length / 2), abs(xc + length / 2))
    girth_end = _polyline_lengths(np.column_stack([station(x_end), zz]))[-1]
    room = min(girth[-1], girth_end) - 1.25 * width
    if room <= 0:
        raise PlateReconError("Wigley hull: plate wider than the station girth")
    gc = rng.uniform(0.6 * width, 0.6 * width + room)

    def lift(xg: np.ndarray) -> np.ndarray:
        x = xc + xg[:, 0]
        z = np.interp(gc + xg[:, 1], girth, zz)
        y = (B / 2) * (1 - (2 * x / L) ** 2) * (1 - (z / T) ** 2)
        return np.column_stack([x, y, z + T])

    return lift, {"wigley_x_centre_mm": float(xc), "wigley_girth_centre_mm": float(gc)}


def realistic_plate(
    rng: np.random.Generator | int | None,
    *,
    kind: str,
    size_mm: tuple[float, float] | None = None,
    spacing_mm: float | None = None,
    noise_mm: float | None = None,
    shuffle: bool = True,
    name: str | None = None,
) -> LabelledPlate:
    """A full-scale plate of one of ``REALISTIC_KINDS``, in ship coordinates (mm).

    Common to all kinds: 2-3.5 m x 5-12 m (``size_mm`` = (width, length) overrides; the
    length runs along u, the width along v),
    slightly curved and sheared edges, a hull-plate double curvature (girth radius 3-60 m or
    flat, length radius 20-400 m, twist), placed along the ship between side shell and
    bottom at offsets of tens of metres; points 400-1400 mm apart (``spacing_mm``), chosen
    so that the plate has 70-500 points. Kinds:

    * curved-edge: edges bowed 1-4 % of their length in the plate plane, some S-shaped;
    * concave-edge: one or two edges bowed inwards by 4-12 % of their length (at most 30 %
      of the width), which sharpens the corners next to them. (A reflex corner cannot be
      the corner of a regular map of the unit square, so it is not generated.)
    * uneven: density varying 0.55-1.7 x spacing, uneven gaps along the edges;
    * line-by-line: rows of points along frame lines with varying spacing;
    * near-edge: 3-10 interior points 0.04-0.2 x spacing inside an edge (paper's Fig. 13);
    * noisy: isotropic normal noise, sigma 0.5-3 mm (``noise_mm`` overrides; any kind
      accepts ``noise_mm``);
    * long-thin: aspect 1:4 to 1:6;
    * hull-like: a patch of the full-scale Wigley hull (L 100 m, B 10 m, T 6.25 m).

    Same ``rng`` seed -> identical arrays.
    """
    if kind not in REALISTIC_KINDS:
        raise ValueError(f"unknown realistic kind {kind!r}; expected one of {REALISTIC_KINDS}")
    rng = _as_rng(rng)
    for _attempt in range(50):
        if size_mm is None:
            length, width = _plate_size(rng, kind)
        else:
            width, length = float(size_mm[0]), float(size_mm[1])
        offsets, meta = _edge_offsets(rng, kind, length, width)
        corners = _plane_corners(rng, length, width)
        edges = _outline(corners, offsets)
        plane = coons_map(edges)
        if not _is_regular(plane):
            continue
        if kind == "hull-like":
            lift, lift_meta = _wigley_surface(rng, length, width, edges)
            meta.update(lift_meta)
        else:
            h, hmeta = _height_function(rng, length, width)
            rot, offset = _placement(rng)
            meta.update(hmeta)

            def lift(xy: np.ndarray, h=h, rot=rot, offset=offset) -> np.ndarray:
                return offset + np.column_stack([xy, h(xy)]) @ rot.T

        def raw(uv: np.ndarray, plane=plane, lift=lift) -> np.ndarray:
            return lift(plane(uv))

        surface = reparametrise_by_arc_length(raw)
        lu, lv = _mid_lengths(surface)
        # measured density relative to a grid of the same spacing (line rows are denser)
        density = {"uneven": 0.8, "line-by-line": 1.5}.get(kind, 1.05)
        if spacing_mm is None:
            try:
                spacing = _pick_spacing(rng, lu, lv, density=density)
            except PlateReconError:  # too small for 70 points at 400 mm: draw again
                continue
        else:
            spacing = float(spacing_mm)
        if kind == "uneven":
            layout = uneven_layout(surface, rng, spacing_mm=spacing)
        elif kind == "line-by-line":
            layout = line_layout(surface, rng, spacing_mm=spacing)
        elif kind == "near-edge":
            layout = near_edge_layout(surface, rng, spacing_mm=spacing)
        else:
            layout = grid_layout(surface, rng, spacing_mm=spacing)
        n = 4 + sum(len(t) for t in layout.edge_t) + len(layout.interior)
        if spacing_mm is None and not N_POINTS[0] <= n <= N_POINTS[1]:
            continue
        noise = (rng.uniform(0.5, 3.0) if kind == "noisy" else 0.0) if noise_mm is None else float(noise_mm)
        meta.update(length_mm=length, width_mm=width, spacing_mm=spacing)
        return measure(
            surface,
            layout,
            rng,
            name=name or f"{kind}",
            kind=kind,
            noise_mm=noise,
            shuffle=shuffle,
            meta=meta,
        )
    raise PlateReconError(f"realistic_plate({kind!r}): no valid plate in 50 attempts")


# --------------------------------------------------------------------------------------------
# data sets and files


def generate_plate(rng: np.random.Generator | int | None, *, kind: str, **options) -> LabelledPlate:
    """One plate of any kind in ``KINDS`` (``paper_plate`` or ``realistic_plate``)."""
    if kind in PAPER_KINDS:
        return paper_plate(rng, kind=kind, **options)
    if kind in REALISTIC_KINDS:
        return realistic_plate(rng, kind=kind, **options)
    raise ValueError(f"unknown kind {kind!r}; expected one of {KINDS}")


def make_dataset(
    rng_or_seed: np.random.Generator | int,
    *,
    n_plates: int,
    kinds: Sequence[str] = KINDS,
    **options,
) -> list[LabelledPlate]:
    """``n_plates`` plates, the kinds taken in turn (balanced as in the paper).

    Plate i gets its own child seed (``SeedSequence.spawn``), so a plate does not depend on
    the plates before it; names are ``"{kind}-{i:05d}"``. ``options`` go to every generator.
    """
    for k in kinds:
        if k not in KINDS:
            raise ValueError(f"unknown kind {k!r}; expected one of {KINDS}")
    if isinstance(rng_or_seed, np.random.Generator):
        base = int(rng_or_seed.integers(2**63))
    else:
        base = int(rng_or_seed)
    seeds = np.random.SeedSequence(base).spawn(n_plates)
    plates = []
    for i, ss in enumerate(seeds):
        kind = kinds[i % len(kinds)]
        plate = generate_plate(np.random.default_rng(ss), kind=kind, **options)
        plate.name = f"{kind}-{i:05d}"
        plates.append(plate)
    return plates
