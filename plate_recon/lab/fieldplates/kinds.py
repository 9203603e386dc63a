"""The kinds of plate: a sheet, an outline, a measuring pattern and its limits, per kind.

:func:`make_plate` draws one plate of a kind (drawing again, from the same generator, when a
draw breaks a promise: point count, aspect, turn angle, room for holes ...) and returns the
labelled plate with its truth.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..plates import LabelledPlate
from .hullcuts import HullLibrary, chart, cut_plate, edges_inside
from .layout import Outline, signed_area
from .sampling import (
    Measured,
    Tables,
    coons_layout,
    even_edges,
    grid_interior,
    hole_rims,
    keep_clear,
    near_edge,
    place,
    row_lines,
    uneven_edges,
    uneven_interior,
)
from .shapes import five_cornered, four_sided, l_shaped, notched, three_cornered, with_holes
from .sheets import Sheet, analytic_sheet
from .survey import survey_measure
from .truthfile import PlateTruth, make_truth

#: Point-count range of the ordinary kinds, of the sparse kinds, of the outline kinds.
ORDINARY_POINTS = (70, 200)
SPARSE_POINTS = (20, 50)
OUTLINE_POINTS = (20, 150)
MAX_SPARSE_SPACING_MM = 1400.0


@dataclass
class FieldPlate:
    """One generated plate: the labelled plate (file contents) and its truth."""

    plate: LabelledPlate
    truth: PlateTruth


@dataclass
class Draw:
    """What a kind recipe draws before measuring."""

    sheet: Sheet
    outline: Outline
    pattern: str
    points: tuple[int, int]
    noise_mm: float = 0.0
    meta: dict | None = None
    spacing_mm: float | None = None  # fixed spacing (outline kinds that sized features on it)


class Redraw(ValueError):
    """This draw broke a promise of its kind; draw again."""


# --------------------------------------------------------------------------------------------
# analytic sheets of each family


def _sheet_ordinary(rng: np.random.Generator, length: float) -> Sheet:
    flat = rng.uniform() < 0.2
    girth = None if flat else float(rng.choice([-1, 1], p=[0.15, 0.85]) * rng.uniform(6e3, 60e3))
    lr = None if rng.uniform() < 0.4 else float(rng.choice([-1, 1]) * rng.uniform(30e3, 200e3))
    twist = np.radians(rng.uniform(-5, 5)) / length
    return analytic_sheet(rng, girth_radius_mm=girth, length_radius_mm=lr, twist_per_mm=twist,
                          family="gently-curved")


def _sheet_bilge(rng: np.random.Generator, length: float, width: float,
                 turn_deg: tuple[float, float]) -> tuple[Sheet, float]:
    turn = np.radians(rng.uniform(*turn_deg))
    cone = rng.uniform(-0.15, 0.15) / (0.5 * length) if rng.uniform() < 0.5 else 0.0
    lr = None if rng.uniform() < 0.6 else float(rng.choice([-1, 1]) * rng.uniform(40e3, 150e3))
    sheet = analytic_sheet(rng, girth_radius_mm=width / turn, length_radius_mm=lr,
                           cone_per_mm=cone, family="bilge")
    return sheet, float(np.degrees(turn))


def _sheet_twisted(rng: np.random.Generator, length: float) -> tuple[Sheet, float]:
    twist = rng.uniform(10, 35) * rng.choice([-1, 1])
    girth = float(rng.uniform(4e3, 30e3))
    sheet = analytic_sheet(rng, girth_radius_mm=girth, twist_per_mm=np.radians(twist) / length,
                           family="twisted")
    return sheet, float(abs(twist))


def _sheet_doubly(rng: np.random.Generator) -> Sheet:
    girth = float(rng.uniform(3e3, 15e3))
    lr = float(rng.choice([-1, 1]) * rng.uniform(8e3, 40e3))
    return analytic_sheet(rng, girth_radius_mm=girth, length_radius_mm=lr, family="doubly-curved")


def _sheet_any(rng: np.random.Generator, length: float, width: float) -> Sheet:
    pick = rng.integers(4)
    if pick == 0:
        return _sheet_ordinary(rng, length)
    if pick == 1:
        return _sheet_bilge(rng, length, width, (20, 70))[0]
    if pick == 2:
        return _sheet_twisted(rng, length)[0]
    return _sheet_doubly(rng)


def _size(rng: np.random.Generator) -> tuple[float, float]:
    return rng.uniform(6000, 12000), rng.uniform(2000, 3500)


# --------------------------------------------------------------------------------------------
# recipes: (rng, hulls) -> Draw


def _ordinary(pattern: str, *, noisy: bool = False) -> Callable:
    def recipe(rng, hulls):
        length, width = _size(rng)
        outline, info = four_sided(rng, length, width)
        noise = float(rng.uniform(0.5, 3.0)) if noisy else 0.0
        pat = pattern if pattern != "either" else str(rng.choice(["grid", "uneven"]))
        return Draw(_sheet_ordinary(rng, length), outline, pat, ORDINARY_POINTS, noise, info)

    return recipe


def _bilge_turn(rng, hulls):
    length, width = _size(rng)
    sheet, turn = _sheet_bilge(rng, length, width, (45, 85))
    outline, info = four_sided(rng, length, width, skew=0.06)
    return Draw(sheet, outline, str(rng.choice(["grid", "uneven"])), ORDINARY_POINTS, 0.0,
                {**info, "design_turn_deg": round(turn, 2)})


def _twisted(rng, hulls):
    length, width = _size(rng)
    sheet, twist = _sheet_twisted(rng, length)
    outline, info = four_sided(rng, length, width)
    return Draw(sheet, outline, str(rng.choice(["grid", "uneven", "rows-across"])), ORDINARY_POINTS,
                0.0, {**info, "twist_deg": round(twist, 2)})


def _doubly(rng, hulls):
    length, width = _size(rng)
    outline, info = four_sided(rng, length, width)
    return Draw(_sheet_doubly(rng), outline, str(rng.choice(["grid", "uneven"])), ORDINARY_POINTS,
                0.0, info)


def _long(rng, hulls):
    aspect = rng.uniform(4.0, 8.0)
    width = rng.uniform(1200, 2500)
    length = aspect * width
    if length > 14000:
        width = 14000 / aspect
        length = 14000
    outline, info = four_sided(rng, length, width, skew=0.05)
    pattern = str(rng.choice(["grid", "uneven", "rows-along", "rows-across"]))
    return Draw(_sheet_any(rng, length, width), outline, pattern, (40, 200), 0.0,
                {**info, "design_aspect": round(aspect, 3)})


def _concave(rng, hulls):
    length, width = _size(rng)
    outline, info = four_sided(rng, length, width, skew=0.06, concave_edges=int(rng.integers(1, 5)))
    return Draw(_sheet_ordinary(rng, length), outline, str(rng.choice(["grid", "uneven"])),
                ORDINARY_POINTS, 0.0, info)


def _sparse(curved: bool) -> Callable:
    def recipe(rng, hulls):
        length, width = rng.uniform(5000, 12000), rng.uniform(1800, 3500)
        outline, info = four_sided(rng, length, width, skew=0.08)
        if curved:
            sheet, turn = _sheet_bilge(rng, length, width, (50, 85))
            info = {**info, "design_turn_deg": round(turn, 2)}
        else:
            sheet = _sheet_any(rng, length, width)
        return Draw(sheet, outline, "sparse", SPARSE_POINTS, 0.0, info)

    return recipe


#: Sheets of the ``sparse-uneven`` kind: even plate numbers gently curved, odd ones strongly.
SURVEY_STRONG_SHEETS = ("bilge", "twisted", "doubly-curved")
#: Regions of the ``sparse-hull`` kind, by plate number modulo 4.
SURVEY_HULL_REGIONS = ("side", "bilge", "bow-twisted", "flat-bottom")
#: Largest aspect of the survey kinds.
SURVEY_MAX_ASPECT = 6.0


def _sparse_uneven(strong: bool) -> Callable:
    """A large four-sided plate (6-13 m long, 1.2-3.5 m wide, aspect 1.5-6) measured by the
    survey rules (:mod:`.survey`), on a gently curved sheet or (``strong``) a bilge turning
    45-85 deg, a 10-35 deg twist or a doubly curved sheet."""

    def recipe(rng, hulls):
        length = rng.uniform(6000, 13000)
        aspect = rng.uniform(1.5, SURVEY_MAX_ASPECT)
        width = float(np.clip(length / aspect, 1200, 3500))
        outline, info = four_sided(rng, length, width, skew=0.08)
        info = {**info, "design_aspect": round(length / width, 3)}
        if not strong:
            return Draw(_sheet_ordinary(rng, length), outline, "sparse-uneven", SPARSE_POINTS, 0.0,
                        {**info, "curvature": "gentle"})
        family = str(rng.choice(SURVEY_STRONG_SHEETS, p=[0.5, 0.25, 0.25]))
        if family == "bilge":
            sheet, turn = _sheet_bilge(rng, length, width, (45, 85))
            info["design_turn_deg"] = round(turn, 2)
        elif family == "twisted":
            sheet, twist = _sheet_twisted(rng, length)
            info["twist_deg"] = round(twist, 2)
        else:
            sheet = _sheet_doubly(rng)
        return Draw(sheet, outline, "sparse-uneven", SPARSE_POINTS, 0.0,
                    {**info, "curvature": "strong", "strong_sheet": family})

    return recipe


def _sparse_hull(region: str) -> Callable:
    """A plate cut from a real hull (:func:`.hullcuts.cut_plate`, ``region`` one of the hull
    kinds), measured by the survey rules."""

    def recipe(rng, hulls):
        if hulls is None:
            raise LookupError("hull plates need the hull folder")
        sheet, outline, info = cut_plate(rng, hulls, region)
        return Draw(sheet, outline, "sparse-uneven", SPARSE_POINTS, 0.0,
                    {**info, "cut": region})

    return recipe


def _rows(rng, hulls):
    length, width = _size(rng)
    outline, info = four_sided(rng, length, width)
    pattern = str(rng.choice(["rows-across", "rows-along", "rows-oblique"]))
    return Draw(_sheet_any(rng, length, width), outline, pattern, (70, 260), 0.0, info)


def _near_edge(rng, hulls):
    length, width = _size(rng)
    outline, info = four_sided(rng, length, width)
    return Draw(_sheet_any(rng, length, width), outline, "near-edge", ORDINARY_POINTS, 0.0, info)


def _hull_cut(kind: str) -> Callable:
    def recipe(rng, hulls):
        if hulls is None:
            raise LookupError("hull plates need the hull folder")
        sheet, outline, info = cut_plate(rng, hulls, kind)
        pattern = str(rng.choice(["grid", "uneven", "rows-across", "rows-along", "sparse"],
                                 p=[0.35, 0.25, 0.1, 0.1, 0.2]))
        points = SPARSE_POINTS if pattern == "sparse" else ORDINARY_POINTS
        return Draw(sheet, outline, pattern, points, 0.0, info)

    return recipe


def _outline_sheet(rng, hulls, use_hull: bool, length: float, width: float) -> tuple[Sheet, dict]:
    if use_hull:
        if hulls is None:
            raise LookupError("hull plates need the hull folder")
        region = str(rng.choice(["side", "bilge", "flat-bottom"]))
        return chart(rng, hulls, region, length, width)
    if rng.uniform() < 0.5:
        return _sheet_ordinary(rng, length), {}
    return _sheet_bilge(rng, length, width, (15, 50))[0], {}


def _outline_kind(shape: str, use_hull: bool) -> Callable:
    def recipe(rng, hulls):
        if shape == "three-corner":
            length, width = rng.uniform(3000, 8000), rng.uniform(2000, 3500)
        else:
            length, width = rng.uniform(5000, 11000), rng.uniform(2200, 3500)
        sheet, info = _outline_sheet(rng, hulls, use_hull, length, width)
        spacing = None
        if shape == "three-corner":
            outline, more = three_cornered(rng, length, width)
        elif shape == "five-corner":
            outline, more = five_cornered(rng, length, width)
        elif shape == "l-shape":
            outline, more = l_shaped(rng, length, width)
        elif shape == "notched":
            spacing = float(rng.uniform(450, 800))
            outline, more = notched(rng, length, width, spacing, xyz=sheet.xyz)
        else:
            spacing = float(rng.uniform(400, 750))
            outline, more = with_holes(rng, length, width, spacing, count=int(rng.integers(1, 3)))
        if sheet.kinked is not None and sheet.kinked(outline.polygon(100)):
            # A plate's edges are cut smooth on the flat plate; one drawn straight across a
            # C0 knot line of the chart would turn within the surface there (a hook no
            # measurement between the points can show).
            raise Redraw("the outline crosses a line where the hull chart is only C0")
        pattern = str(rng.choice(["grid", "uneven"]))
        info = {**info, **more, "surface": "hull" if use_hull else "analytic"}
        return Draw(sheet, outline, pattern, OUTLINE_POINTS, 0.0, info, spacing)

    return recipe


#: kind -> recipe. Outline kinds come in two flavours (analytic / hull sheet) chosen per plate.
RECIPES: dict[str, Callable] = {
    "ordinary": _ordinary("grid"),
    "uneven": _ordinary("uneven"),
    "noisy": _ordinary("either", noisy=True),
    "bilge-turn": _bilge_turn,
    "twisted": _twisted,
    "doubly-curved": _doubly,
    "long": _long,
    "concave": _concave,
    "side": _hull_cut("side"),
    "bilge": _hull_cut("bilge"),
    "flat-bottom": _hull_cut("flat-bottom"),
    "bow-twisted": _hull_cut("bow-twisted"),
    "sparse": _sparse(curved=False),
    "sparse-curved": _sparse(curved=True),
    "rows": _rows,
    "near-edge": _near_edge,
}

OUTLINE_KINDS = ("three-corner", "five-corner", "l-shape", "notched", "holes")

#: Kinds whose recipe depends on the plate number (see :func:`_recipe`).
NUMBERED_KINDS = ("sparse-uneven", "sparse-hull")


# --------------------------------------------------------------------------------------------
# measuring


def _spacing_for(tables: Tables, pattern: str, target: int) -> float:
    """The spacing (mm) that gives about ``target`` points with ``pattern`` on this outline."""
    area = abs(signed_area(tables.polygon))
    perim = float(sum(tables.length))
    density = 3.0 if pattern.startswith("rows") else 1.0
    a, b = density * area, (0.58 if density == 1.0 else 1.2) * perim
    if pattern == "sparse-uneven":  # a Poisson disk is less dense than a lattice, edges are not
        a, b = 0.55 * area, perim
    return float((b + np.sqrt(b * b + 4 * target * a)) / (2 * target))


def measure(tables: Tables, pattern: str, spacing: float, rng: np.random.Generator) -> Measured:
    """Measure the outline with ``pattern`` at ``spacing`` mm."""
    meta: dict = {"pattern": pattern, "spacing_mm": round(spacing, 1)}
    holes = hole_rims(tables, spacing, rng) if tables.outline.holes else []
    if pattern == "grid":
        edge_t = even_edges(tables, spacing, rng)
        interior = grid_interior(tables, spacing, rng)
    elif pattern == "uneven":
        edge_t = uneven_edges(tables, spacing, rng)
        boundary = np.vstack([e.at(np.concatenate([[0.0], t]))
                              for e, t in zip(tables.outline.edges, edge_t)])
        interior = uneven_interior(tables, spacing, rng, boundary)
    elif pattern.startswith("rows-"):
        edge_t, interior, more = row_lines(tables, spacing, rng, direction=pattern[5:])
        meta.update(more)
    elif pattern == "near-edge":
        edge_t = even_edges(tables, spacing, rng)
        interior = grid_interior(tables, spacing, rng, clearance=0.5)
        interior, moved = near_edge(tables, edge_t, spacing, rng, interior,
                                    count=int(rng.integers(4, 11)))
        meta["near_edge_points"] = len(moved)
    elif pattern == "sparse":
        return _sparse_measure(tables, spacing, rng, meta)
    elif pattern == "sparse-uneven":
        return survey_measure(tables, spacing, rng, meta)
    else:
        raise ValueError(f"unknown pattern {pattern!r}")
    return Measured(edge_t=edge_t, interior=interior, holes=holes, meta=meta)


def _sparse_measure(tables: Tables, spacing: float, rng: np.random.Generator, meta: dict) -> Measured:
    """1-3 points on each short edge (butts 1, 3), the long edges and the interior on the same
    coarse lattice (Coons blend of the edges in the layout plane), all gaps <= 1.4 m."""
    butt = 0.5 * (tables.length[1] + tables.length[3])
    seam = 0.5 * (tables.length[0] + tables.length[2])
    k_short = int(np.clip(round(butt / spacing) - 1, 1, 3))
    while butt / (k_short + 1) > MAX_SPARSE_SPACING_MM and k_short < 3:
        k_short += 1
    k_long = max(2, int(round(seam / spacing)))
    while seam / k_long > MAX_SPARSE_SPACING_MM:
        k_long += 1
    fs = np.arange(1, k_long) / k_long
    gs = np.arange(1, k_short + 1) / (k_short + 1)
    jitter = 0.04
    edge_t = [
        tables.t_at(0, fs + rng.uniform(-jitter, jitter, fs.shape) / k_long),
        tables.t_at(1, gs + rng.uniform(-jitter, jitter, gs.shape) / (k_short + 1)),
        tables.t_at(2, fs + rng.uniform(-jitter, jitter, fs.shape) / k_long),
        tables.t_at(3, gs + rng.uniform(-jitter, jitter, gs.shape) / (k_short + 1)),
    ]
    ff, gg = np.meshgrid(fs, gs, indexing="ij")
    interior = coons_layout(tables, ff.ravel(), gg.ravel())
    interior += rng.normal(0.0, 0.04 * spacing, interior.shape)
    interior = keep_clear(tables, interior, 0.3 * min(butt / (k_short + 1), seam / k_long))
    meta.update({"short_edge_points": k_short, "long_edge_intervals": k_long,
                 "spacing_mm": round(max(butt / (k_short + 1), seam / k_long), 1)})
    return Measured(edge_t=edge_t, interior=interior, holes=[], meta=meta)


# --------------------------------------------------------------------------------------------
# one plate


#: Between its corners a true outline turns at most this much (deg) from one sample to the next
#: (an S-shaped butt's knee ~45 deg); sharper turns there are a hull cut whose root finding
#: jumped between branches (a seam plane nearly tangent to a flat bottom), not a plate.
OUTLINE_SHARPEST_DEG = 60.0


def _sharp_turns_off_corners(truth: PlateTruth) -> int:
    """How many samples of the true outline ``truth.outline`` ``(k, 3)`` turn by more than
    :data:`OUTLINE_SHARPEST_DEG`, corners (and their neighbours) left out."""
    step = np.diff(np.vstack([truth.outline, truth.outline[:1]]), axis=0)
    unit = step / np.maximum(np.linalg.norm(step, axis=1, keepdims=True), 1e-12)
    cos = np.sum(np.roll(unit, 1, axis=0) * unit, axis=1)  # the turn at each sample
    sharp = cos < np.cos(np.radians(OUTLINE_SHARPEST_DEG))
    k = len(truth.outline)
    for c in truth.corner_index:
        sharp[[(c - 1) % k, c, (c + 1) % k]] = False
    return int(sharp.sum())


def _turn_deg(normals: np.ndarray) -> float:
    """Largest angle (deg) between the plate's normal and the mean normal, doubled: about the
    total turn of a cylinder-like plate."""
    mean = normals.mean(axis=0)
    mean /= np.linalg.norm(mean)
    return float(2 * np.degrees(np.arccos(np.clip(normals @ mean, -1, 1)).max()))


def _girth_turn_deg(tables: Tables) -> float:
    """Angle (deg) between the normals at the middles of edges 0 and 2 (across the girth)."""
    if len(tables.outline.edges) != 4:
        return float("nan")
    mid = np.array([tables.outline.edges[0].at(np.array([tables.t_at(0, [0.5])[0]]))[0],
                    tables.outline.edges[2].at(np.array([tables.t_at(2, [0.5])[0]]))[0]])
    n = tables.sheet.normals(mid)
    return float(np.degrees(np.arccos(np.clip(n[0] @ n[1], -1, 1))))


def make_plate(rng: np.random.Generator, kind: str, *, set_name: str, name: str,
               hulls: HullLibrary | None = None, attempts: int = 60) -> FieldPlate:
    """One plate of ``kind``, drawn from ``rng`` (drawn again while a draw breaks a promise).

    Raises LookupError for a hull kind without ``hulls``, RuntimeError when no draw in
    ``attempts`` keeps the promises.
    """
    recipe = _recipe(kind, name)
    last = None
    for _ in range(attempts):
        try:
            draw = recipe(rng, hulls)
            return _finish(draw, rng, kind=kind, set_name=set_name, name=name)
        except (Redraw, ValueError, FloatingPointError) as exc:
            last = exc
    raise RuntimeError(f"{name}: no {kind!r} plate after {attempts} draws (last: {last})")


def _recipe(kind: str, name: str) -> Callable:
    if kind in RECIPES:
        return RECIPES[kind]
    number = int(name.rsplit("-", 1)[-1]) if name.rsplit("-", 1)[-1].isdigit() else 0
    if kind in OUTLINE_KINDS:
        # even plate numbers on analytic sheets, odd ones on real hulls
        return _outline_kind(kind, use_hull=bool(number % 2))
    if kind == "sparse-uneven":
        # even plate numbers gently curved, odd ones strongly
        return _sparse_uneven(strong=bool(number % 2))
    if kind == "sparse-hull":
        # the hull regions in turn
        return _sparse_hull(SURVEY_HULL_REGIONS[number % len(SURVEY_HULL_REGIONS)])
    raise ValueError(f"unknown kind {kind!r}")


def _count(measured: Measured) -> int:
    return (sum(len(t) + 1 for t in measured.edge_t) + sum(len(h) for h in measured.holes)
            + len(measured.interior))


def _measure_within(tables: Tables, draw: Draw, rng: np.random.Generator, lo_n: int, hi_n: int
                    ) -> Measured:
    """Measure with the draw's pattern at a spacing that gives lo_n..hi_n points: aimed at a
    random target count, corrected up to three times by sqrt(count / target) (so patterns and
    plate sizes are not thinned out by redraws); a fixed spacing (features sized on it) gets
    one try. Raises Redraw when the count stays out of range."""
    fixed = draw.spacing_mm is not None
    target = int(rng.integers(lo_n, hi_n + 1))
    spacing = draw.spacing_mm if fixed else _spacing_for(tables, draw.pattern, target)
    n = 0
    for _ in range(1 if fixed else 4):
        if draw.pattern == "sparse":
            spacing = min(spacing, MAX_SPARSE_SPACING_MM)
        spacing = float(np.clip(spacing, 300.0, 1400.0))
        measured = measure(tables, draw.pattern, spacing, rng)
        n = _count(measured)
        if lo_n <= n <= hi_n:
            return measured
        spacing *= float(np.sqrt(n / target))
    raise Redraw(f"{n} points, not {lo_n}-{hi_n}")


def _finish(draw: Draw, rng: np.random.Generator, *, kind: str, set_name: str, name: str
            ) -> FieldPlate:
    tables = Tables(draw.outline, draw.sheet)
    if not edges_inside(draw.sheet, tables.ab) or not all(
            draw.sheet.inside_box(h, margin=50.0).all() for h in tables.hole_polygons):
        raise Redraw("outline leaves the sheet")
    lo_n, hi_n = draw.points
    measured = _measure_within(tables, draw, rng, lo_n, hi_n)
    if len(measured.interior) < 1:
        raise Redraw("no interior point")
    placed = place(tables, measured, rng, noise_mm=draw.noise_mm)
    truth = make_truth(tables)
    if _sharp_turns_off_corners(truth) > 0:  # after the draws: no other plate changes
        raise Redraw("the outline zig-zags between its corners (a cut that lost its way)")
    meta = {**(draw.meta or {}), **placed.meta}
    meta.update({
        "points": len(placed.points),
        "noise_mm": round(draw.noise_mm, 3),
        "corners_count": len(placed.corners),
        "holes_count": len(placed.holes),
        "sheet": draw.sheet.name,
        "turn_deg": round(_turn_deg(truth.normals), 2),
        "area_m2": round(truth.area_mm2 / 1e6, 4),
        "edge_lengths_mm": ",".join(f"{x:.0f}" for x in tables.length),
    })
    if len(draw.outline.edges) == 4:
        meta["girth_turn_deg"] = round(_girth_turn_deg(tables), 2)
        meta["aspect"] = round((tables.length[0] + tables.length[2])
                               / (tables.length[1] + tables.length[3]), 3)
    _check_kind(kind, meta, tables, placed)
    plate = LabelledPlate(name=name, kind=kind, points=placed.points, labels=placed.labels,
                          corners=placed.corners, loop=placed.loop, holes=placed.holes,
                          meta=meta, set_name=set_name)
    return FieldPlate(plate=plate, truth=truth)


def _check_kind(kind: str, meta: dict, tables: Tables, placed) -> None:
    """The promises each kind makes (the tests check them again on the files)."""
    if kind == "long" and not 4.0 <= meta["aspect"] <= 8.0:
        raise Redraw(f"aspect {meta['aspect']}")
    if kind == "bilge-turn" and not 45.0 <= meta["girth_turn_deg"] <= 85.0:
        raise Redraw(f"girth turn {meta['girth_turn_deg']}")
    if kind == "sparse-curved" and not 50.0 <= meta["girth_turn_deg"] <= 85.0:
        raise Redraw(f"girth turn {meta['girth_turn_deg']}")
    if kind == "flat-bottom" and meta["turn_deg"] > 4.0:
        raise Redraw("not flat")
    if kind in ("side", "bilge", "bow-twisted") and meta["turn_deg"] > 70.0:
        raise Redraw("turns too much for one plate")
    if kind == "bow-twisted" and meta["turn_deg"] < 8.0:
        raise Redraw("not twisted")
    if kind in ("side", "bilge", "flat-bottom", "bow-twisted"):
        butts = (tables.length[1] + tables.length[3]) / 2
        seams = (tables.length[0] + tables.length[2]) / 2
        if not (1500 <= butts <= 4200 and 3500 <= seams <= 13500):
            raise Redraw("cut plate of the wrong size")
    if meta.get("pattern") == "sparse" and meta.get("spacing_mm", 0) > MAX_SPARSE_SPACING_MM + 1:
        raise Redraw("sparse spacing too large")
    if kind in NUMBERED_KINDS:
        _check_survey(kind, meta, tables)
    if kind == "near-edge" and meta.get("near_edge_points", 0) < 4:
        raise Redraw("too few near-edge points")


def _check_survey(kind: str, meta: dict, tables: Tables) -> None:
    """The promises of the survey kinds (:mod:`.survey`)."""
    if meta["aspect"] > SURVEY_MAX_ASPECT:
        raise Redraw(f"aspect {meta['aspect']}")
    if meta["spacing_ratio"] < 1.3:
        raise Redraw("the spacing hardly varies over the plate")
    if meta.get("strong_sheet") == "bilge" and not 45.0 <= meta["girth_turn_deg"] <= 85.0:
        raise Redraw(f"girth turn {meta['girth_turn_deg']}")
    if kind == "sparse-hull":
        _check_kind(meta["cut"], meta, tables, None)
