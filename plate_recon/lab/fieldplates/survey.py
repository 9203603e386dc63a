"""Sparse survey measuring (pattern ``sparse-uneven``): 20-50 points taken on a large plate the
way a surveyor takes them, not on a lattice.

Used by the kinds ``sparse-uneven`` (analytic sheets) and ``sparse-hull`` (plates cut from real
hulls). Rules (this generator's own, none shared with the training generator):

* a local spacing r(ab) (mm) varies smoothly over the plate: three random plane waves with
  wavelengths of the order of the plate's diagonal, rescaled so that r changes by a factor of
  1.6-2.3 from one part of the plate to another, clipped to 600-1400 mm;
* each short edge (the shorter pair of opposite edges: the butts) gets 1-3 points between its
  corners, at uneven gaps (weights 0.5-1.5);
* each long edge (a seam) is walked corner to corner with gaps of 0.6-1.4 local spacings,
  rescaled to end on the next corner;
* no gap along the outline is longer than 1.4 m of 3-D arc length (a longer one is split
  unevenly);
* interior points by dart throwing (a Poisson-disk pattern) with the local radius r: at least r
  from every point placed before, and 0.42 r from the rim;
* on about two plates in three, 1-3 interior points at 0.2-0.4 local spacing (3-D distance)
  from an edge, in the middle of a gap between two edge points (:func:`.sampling.near_edge`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .layout import signed_area
from .sampling import CLEARANCE, Measured, Tables, near_edge, polyline_distance_3d, throw_darts

#: Limits of the local spacing, mm.
SPACING_RANGE_MM = (600.0, 1400.0)
#: Largest gap between neighbouring outline points (3-D arc length), mm.
MAX_GAP_MM = 1400.0
#: Ratio of the largest to the smallest local spacing over a plate, before clipping.
FIELD_RATIO = (1.6, 2.3)
#: Points between the corners of each short edge.
SHORT_EDGE_POINTS = (1, 3)
#: Gaps along a long edge, in local spacings (before rescaling to the edge's length).
SEAM_GAPS = (0.6, 1.4)
#: Weights of the gaps along a short edge.
SHORT_GAP_WEIGHTS = (0.5, 1.5)
#: Depth of the near-edge interior points, in local spacings (3-D distance to the edge).
NEAR_EDGE_DEPTH = (0.2, 0.4)
#: Chance that a plate gets near-edge points, and how many (inclusive).
NEAR_EDGE_CHANCE = 2.0 / 3.0
NEAR_EDGE_COUNT = (1, 3)


@dataclass(frozen=True)
class SpacingField:
    """A smooth local spacing over the layout plane: ab (m, 2) mm -> (m,) mm.

    r = clip(scale * ratio ** (w - 0.5), lo, hi), with w in [0, 1] a sum of three plane waves
    rescaled to span [0, 1] over the plate.
    """

    waves: np.ndarray  # (3, 2) wave vectors, 1/mm
    phases: np.ndarray  # (3,)
    raw_lo: float
    raw_hi: float
    scale_mm: float
    ratio: float
    limits_mm: tuple[float, float] = SPACING_RANGE_MM

    def raw(self, ab: np.ndarray) -> np.ndarray:
        ab = np.asarray(ab, dtype=float).reshape(-1, 2)
        return np.cos(2 * np.pi * ab @ self.waves.T + self.phases).sum(axis=1)

    def __call__(self, ab: np.ndarray) -> np.ndarray:
        w = np.clip((self.raw(ab) - self.raw_lo) / (self.raw_hi - self.raw_lo), 0.0, 1.0)
        return np.clip(self.scale_mm * self.ratio ** (w - 0.5), *self.limits_mm)


def plate_samples(tables: Tables, *, per_side: int = 40) -> np.ndarray:
    """Layout points (m, 2) covering the plate: its outline and a grid of its inside."""
    lo, hi = tables.bbox()
    a = np.linspace(lo[0], hi[0], per_side)
    b = np.linspace(lo[1], hi[1], per_side)
    grid = np.column_stack([g.ravel() for g in np.meshgrid(a, b, indexing="ij")])
    return np.vstack([tables.coarse, grid[tables.contains(grid)]])


def spacing_field(tables: Tables, scale_mm: float, rng: np.random.Generator) -> SpacingField:
    """A random :class:`SpacingField` of geometric mid value ``scale_mm`` for this plate."""
    lo, hi = tables.bbox()
    diagonal = float(np.linalg.norm(hi - lo))
    waves = rng.normal(0.0, 1.0, (3, 2)) / (0.8 * diagonal)
    phases = rng.uniform(0.0, 2 * np.pi, 3)
    ratio = float(rng.uniform(*FIELD_RATIO))
    probe = SpacingField(waves, phases, 0.0, 1.0, scale_mm, ratio)
    raw = probe.raw(plate_samples(tables))
    return SpacingField(waves, phases, float(raw.min()), float(raw.max()) + 1e-12, scale_mm, ratio)


def short_pair(tables: Tables) -> tuple[int, int]:
    """The shorter pair of opposite edges of a four-edge outline (the butts)."""
    if len(tables.length) != 4:
        raise ValueError("survey measuring needs a four-edge outline")
    length = tables.length
    return (1, 3) if length[1] + length[3] <= length[0] + length[2] else (0, 2)


def short_edge_gaps(length_mm: float, spacing_mm: float, rng: np.random.Generator) -> np.ndarray:
    """Gaps (k + 1,) mm summing to ``length_mm`` for k = 1-3 points on a short edge: k from the
    local spacing (more where a gap would exceed :data:`MAX_GAP_MM`), uneven weights.
    Raises ValueError when three points cannot keep every gap within the limit."""
    lo, hi = SHORT_EDGE_POINTS
    k = int(np.clip(round(length_mm / spacing_mm) - 1, lo, hi))
    while length_mm / (k + 1) > 0.8 * MAX_GAP_MM and k < hi:
        k += 1
    if length_mm / (k + 1) > MAX_GAP_MM:
        raise ValueError(f"short edge of {length_mm:.0f} mm too long for {hi} points")
    for _ in range(20):
        w = rng.uniform(*SHORT_GAP_WEIGHTS, k + 1)
        gaps = w / w.sum() * length_mm
        if gaps.max() <= MAX_GAP_MM:
            return gaps
    return np.full(k + 1, length_mm / (k + 1))


def walked_gaps(length_mm: float, spacing_along: np.ndarray, rng: np.random.Generator
                ) -> np.ndarray:
    """Gaps (g,) mm summing to ``length_mm`` along a long edge: walked from its start with gaps
    of :data:`SEAM_GAPS` times the local spacing, rescaled to end on the next corner, any gap
    over :data:`MAX_GAP_MM` split unevenly. ``spacing_along`` (k,) is the local spacing at k
    evenly spaced arc-length positions from start to end."""
    where = np.linspace(0.0, length_mm, len(spacing_along))
    gaps: list[float] = []
    u = 0.0
    while u < length_mm:
        gaps.append(float(np.interp(u, where, spacing_along)) * rng.uniform(*SEAM_GAPS))
        u += gaps[-1]
    if len(gaps) > 1 and u - length_mm > 0.5 * gaps[-1]:
        gaps.pop()
    out = np.asarray(gaps) * length_mm / sum(gaps)
    while out.max() > MAX_GAP_MM or len(out) < 2:
        j = int(np.argmax(out))
        x = rng.uniform(0.35, 0.65)
        out = np.concatenate([out[:j], [x * out[j], (1 - x) * out[j]], out[j + 1:]])
    return out


def survey_edges(tables: Tables, field: SpacingField, rng: np.random.Generator
                 ) -> tuple[list[np.ndarray], list[int]]:
    """Edge points of the survey: per edge the chord fractions (sorted, in (0, 1)) of its
    points after its start corner, and which edges are the short ones."""
    short = short_pair(tables)
    edge_t = []
    for i, length in enumerate(tables.length):
        # local spacing at evenly spaced arc-length positions along the edge
        along = field(tables.ab[i][np.searchsorted(tables.frac[i], np.linspace(0, 1, 41)).clip(
            0, len(tables.t) - 1)])
        if i in short:
            gaps = short_edge_gaps(length, float(along.mean()), rng)
        else:
            gaps = walked_gaps(length, along, rng)
        cum = np.cumsum(gaps)[:-1] / length
        edge_t.append(tables.t_at(i, cum))
    return edge_t, list(short)


def poisson_interior(tables: Tables, field: SpacingField, rng: np.random.Generator,
                     boundary_ab: np.ndarray) -> np.ndarray:
    """Interior points by dart throwing with the local radius: uniform candidates inside the
    plate at least :data:`~.sampling.CLEARANCE` x r from the rim, each kept when it is r
    from every point placed before it (the edge points first). (m, 2) layout mm."""
    lo, hi = tables.bbox()
    n_try = int(20 * abs(signed_area(tables.polygon)) / field.limits_mm[0] ** 2) + 300
    cand = lo + rng.uniform(size=(n_try, 2)) * (hi - lo)
    cand = cand[tables.contains(cand)]
    radius = field(cand)
    keep = tables.rim_distance(cand) >= CLEARANCE * radius
    return throw_darts(cand[keep], radius[keep], boundary_ab)


def outline_distance_3d(tables: Tables, ab: np.ndarray) -> np.ndarray:
    """3-D distance (mm) from the sheet points at ab (m, 2) to the densely sampled outline."""
    xyz = tables.sheet.xyz(np.asarray(ab, dtype=float).reshape(-1, 2))
    return np.array([min(polyline_distance_3d(p, line) for line in tables.xyz) for p in xyz])


def survey_measure(tables: Tables, scale_mm: float, rng: np.random.Generator, meta: dict
                   ) -> Measured:
    """Measure a four-edge plate by the survey rules (module docstring) around a local spacing
    of ``scale_mm`` (clipped to :data:`SPACING_RANGE_MM`)."""
    scale_mm = float(np.clip(scale_mm, *SPACING_RANGE_MM))
    field = spacing_field(tables, scale_mm, rng)
    edge_t, short = survey_edges(tables, field, rng)
    boundary = np.vstack([e.at(np.concatenate([[0.0], t]))
                          for e, t in zip(tables.outline.edges, edge_t)])
    interior = poisson_interior(tables, field, rng, boundary)
    over_plate = field(plate_samples(tables))
    typical = float(np.median(over_plate))
    near = np.zeros((0, 2))
    if rng.uniform() < NEAR_EDGE_CHANCE:
        count = int(rng.integers(NEAR_EDGE_COUNT[0], NEAR_EDGE_COUNT[1] + 1))
        interior, near = near_edge(tables, edge_t, typical, rng, interior, count=count,
                                   depth=NEAR_EDGE_DEPTH, local_spacing=field)
    gaps = []
    for i, t in enumerate(edge_t):
        f = np.concatenate([[0.0], np.interp(t, tables.t, tables.frac[i]), [1.0]])
        gaps.append(np.diff(f) * tables.length[i])
    depth = outline_distance_3d(tables, near) if len(near) else np.zeros(0)
    # the local spacing the depth was drawn in: at the edge point the point was moved in from
    local = field(tables.polygon[cKDTree(tables.polygon).query(near)[1]]) if len(near) else np.zeros(0)
    meta.update({
        "spacing_mm": round(typical, 1),
        "spacing_min_mm": round(float(over_plate.min()), 1),
        "spacing_max_mm": round(float(over_plate.max()), 1),
        "spacing_ratio": round(float(over_plate.max() / over_plate.min()), 3),
        "short_edges": ",".join(str(i) for i in short),
        "short_edge_points": ",".join(str(len(edge_t[i])) for i in short),
        "max_gap_mm": round(float(max(g.max() for g in gaps)), 1),
        "near_edge_points": len(near),
        "near_edge_mm": ",".join(f"{d:.1f}" for d in depth),
        "near_edge_ratio": ",".join(f"{d / r:.3f}" for d, r in zip(depth, local)),
    })
    return Measured(edge_t=edge_t, interior=interior, holes=[], meta=meta)
