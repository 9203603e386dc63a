"""Outlines drawn in the layout plane (mm): four-sided plates with bowed or concave edges,
three- and five-cornered plates, L-shaped plates, notched plates and plates with holes.

Every function returns an :class:`~.layout.Outline` centred near ab = 0, counter-clockwise,
corner 0 first, plus a dict of what was drawn (JSON-able).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .layout import Edge, HoleCurve, Outline, bow, straight


def _poly_edges(corners: np.ndarray, sagittas: list[float] | None = None,
                labels: list[str] | None = None) -> tuple[Edge, ...]:
    n = len(corners)
    sag = sagittas or [0.0] * n
    lab = labels or ["edge"] * n
    return tuple(
        Edge(start=corners[i], end=corners[(i + 1) % n],
             offset=straight if sag[i] == 0 else bow(sag[i]), label=lab[i])
        for i in range(n)
    )


def four_sided(rng: np.random.Generator, length: float, width: float, *,
               skew: float = 0.12, taper: float = 0.05, seam_bow: float = 0.012,
               butt_bow: float = 0.03, concave_edges: int = 0) -> tuple[Outline, dict]:
    """A four-sided plate: seams (edges 0 and 2) along ``length``, butts (1 and 3) across
    ``width``. Butts lean by up to ``skew`` x width, the plate tapers by up to ``taper``, edges
    bow by up to ``seam_bow`` / ``butt_bow`` of their chord either way. ``concave_edges`` of the
    edges (a butt first) get a concave sagitta of 8-15% of their chord (a seam's capped at 22%
    of the width so the plate keeps a waist)."""
    lean = rng.uniform(-skew, skew) * width
    t0, t1 = rng.uniform(-taper, taper, 2) * width
    c = np.array([
        [-0.5 * length - 0.5 * lean, -0.5 * width - 0.5 * t0],
        [0.5 * length - 0.5 * lean, -0.5 * width - 0.5 * t1],
        [0.5 * length + 0.5 * lean, 0.5 * width + 0.5 * t1],
        [-0.5 * length + 0.5 * lean, 0.5 * width + 0.5 * t0],
    ])
    c += rng.uniform(-0.02, 0.02, c.shape) * width
    chords = np.linalg.norm(np.roll(c, -1, axis=0) - c, axis=1)
    sag = [rng.uniform(-seam_bow, seam_bow) * chords[0], rng.uniform(-butt_bow, butt_bow) * chords[1],
           rng.uniform(-seam_bow, seam_bow) * chords[2], rng.uniform(-butt_bow, butt_bow) * chords[3]]
    ratios = [0.0] * 4
    if concave_edges:
        butts = [1, 3]
        first = int(rng.choice(butts))
        others = [e for e in range(4) if e != first]
        chosen = [first, *rng.choice(others, size=concave_edges - 1, replace=False).tolist()]
        for e in chosen:
            r = rng.uniform(0.08, 0.15)
            if e in (0, 2):
                r = min(r, 0.22 * width / chords[e])
            sag[e] = -r * chords[e]
            ratios[e] = round(float(r), 4)
    outline = Outline(edges=_poly_edges(c, sag, ["seam", "butt", "seam", "butt"]))
    info = {"sagitta_ratio": ",".join(f"{s / ch:+.4f}" for s, ch in zip(sag, chords))}
    if concave_edges:
        info["max_concave_sagitta_ratio"] = max(ratios)
    return outline, info


def three_cornered(rng: np.random.Generator, length: float, width: float) -> tuple[Outline, dict]:
    """A triangle-like plate (bow / stern end): base along ``length``, apex ``width`` away,
    edges bowed by up to 4% of their chord."""
    apex = rng.uniform(-0.3, 0.3) * length
    c = np.array([[-0.5 * length, -0.4 * width], [0.5 * length, -0.4 * width], [apex, 0.6 * width]])
    chords = np.linalg.norm(np.roll(c, -1, axis=0) - c, axis=1)
    sag = [rng.uniform(-0.04, 0.04) * ch for ch in chords]
    return Outline(edges=_poly_edges(c, sag)), {"shape": "three-corner"}


def five_cornered(rng: np.random.Generator, length: float, width: float) -> tuple[Outline, dict]:
    """A four-sided plate with one corner cut off (25-50% of the width along both sides)."""
    cut_a = rng.uniform(0.25, 0.5) * width
    cut_b = rng.uniform(0.25, 0.5) * width
    hl, hw = 0.5 * length, 0.5 * width
    c = np.array([[-hl, -hw], [hl, -hw], [hl, hw - cut_b], [hl - cut_a, hw], [-hl, hw]])
    chords = np.linalg.norm(np.roll(c, -1, axis=0) - c, axis=1)
    sag = [rng.uniform(-0.01, 0.01) * ch for ch in chords]
    return Outline(edges=_poly_edges(_turn(rng, c), sag)), {"shape": "five-corner"}


def l_shaped(rng: np.random.Generator, length: float, width: float) -> tuple[Outline, dict]:
    """An L-shaped plate: a rectangle less one corner rectangle of 30-55% of each side.
    Six corners, the one at the inner angle concave."""
    ca = rng.uniform(0.3, 0.55) * length
    cb = rng.uniform(0.3, 0.55) * width
    hl, hw = 0.5 * length, 0.5 * width
    c = np.array([[-hl, -hw], [hl, -hw], [hl, hw - cb], [hl - ca, hw - cb], [hl - ca, hw], [-hl, hw]])
    return Outline(edges=_poly_edges(_turn(rng, c))), {"shape": "l-shape", "concave_corners": 1}


def notched(rng: np.random.Generator, length: float, width: float, spacing: float, *,
            xyz: Callable[[np.ndarray], np.ndarray] | None = None
            ) -> tuple[Outline, dict]:
    """A four-sided plate with a rectangular notch (for a stiffener) cut into one edge: eight
    corners, two of them concave. The notch is 1.0-1.6 spacings wide, 0.7-1.2 deep, at least
    1.5 spacings from the plate's corners.

    ``xyz`` (the sheet's map, ab (m, 2) -> (m, 3) mm) makes the notch square and of its drawn
    size on the sheet itself, as a notch cut in the flat plate stays once the plate is formed:
    the layout plane is a chart of the sheet whose lines need not cross at right angles nor
    keep lengths away from its centre lines (a layout rectangle was up to 30 deg off square on
    twisted and hull sheets). Without it the notch is a rectangle of the layout plane."""
    hl, hw = 0.5 * length, 0.5 * width
    wn = rng.uniform(1.0, 1.6) * spacing
    dn = min(rng.uniform(0.7, 1.2) * spacing, 0.35 * width)
    on_seam = rng.uniform() < 0.7
    side = length if on_seam else width
    lo, hi = -0.5 * side + 1.5 * spacing, 0.5 * side - 1.5 * spacing - wn
    if hi <= lo:
        raise ValueError("edge too short for a notch")
    x0 = rng.uniform(lo, hi)
    if on_seam:  # notch in edge 0 (bottom seam)
        start, along, inward = np.array([x0, -hw]), np.array([1.0, 0.0]), np.array([0.0, 1.0])
    else:  # notch in the right butt
        start, along, inward = np.array([hl, x0]), np.array([0.0, 1.0]), np.array([-1.0, 0.0])
    mouth, inner = _notch_corners(start, along, inward, wn, dn, xyz)
    if on_seam:
        c = np.array([[-hl, -hw], mouth[0], inner[0], inner[1], mouth[1], [hl, -hw], [hl, hw],
                      [-hl, hw]])
    else:
        c = np.array([[-hl, -hw], [hl, -hw], mouth[0], inner[0], inner[1], mouth[1], [hl, hw],
                      [-hl, hw]])
    info = {"shape": "notched", "notch_width_mm": round(wn, 1), "notch_depth_mm": round(dn, 1),
            "concave_corners": 2, "notch_square_on": "layout" if xyz is None else "sheet"}
    return Outline(edges=_poly_edges(c)), info


def _notch_corners(start: np.ndarray, along: np.ndarray, inward: np.ndarray, wn: float,
                   dn: float, xyz) -> tuple[np.ndarray, np.ndarray]:
    """The mouth ``(2, 2)`` (from ``start`` along the edge) and inner corners ``(2, 2)`` (ab,
    mm) of a notch ``wn`` wide and ``dn`` deep: square in the layout plane or, given the
    sheet's map ``xyz`` (ab (m, 2) -> (m, 3) mm), on the sheet: the mouth's chord is ``wn``
    long and each side's chord ``dn`` long, at right angles to it (a few Newton steps from the
    layout's rectangle)."""
    if xyz is None:
        mouth = np.array([start, start + wn * along])
        return mouth, mouth + dn * inward

    def chord(p: np.ndarray, q: np.ndarray) -> np.ndarray:
        return (xyz(q.reshape(1, 2)) - xyz(p.reshape(1, 2)))[0]

    t = wn
    for _ in range(8):  # the mouth's far end along the edge: chord length wn
        f = np.linalg.norm(chord(start, start + t * along)) - wn
        slope = (np.linalg.norm(chord(start, start + (t + 1.0) * along)) - wn - f) / 1.0
        t -= f / slope
    mouth = np.array([start, start + t * along])
    unit = chord(mouth[0], mouth[1])
    unit /= np.linalg.norm(unit)
    inner = []
    for corner in mouth:
        d = dn * inward

        def residual(d: np.ndarray, corner: np.ndarray = corner) -> np.ndarray:
            c = chord(corner, corner + d)
            return np.array([c @ unit, np.linalg.norm(c) - dn])

        for _ in range(8):
            r = residual(d)
            jac = np.column_stack([residual(d + step) - r for step in np.eye(2)])
            d = d - np.linalg.solve(jac, r)
        inner.append(corner + d)
        if np.max(np.abs(residual(d))) > 0.01:  # mm; the plate is drawn again
            raise ValueError("notch corners: Newton did not converge")
    if abs(np.linalg.norm(chord(mouth[0], mouth[1])) - wn) > 0.01:
        raise ValueError("notch mouth: Newton did not converge")
    return mouth, np.array(inner)


def with_holes(rng: np.random.Generator, length: float, width: float, spacing: float, *,
               count: int) -> tuple[Outline, dict]:
    """A four-sided plate with ``count`` (1 or 2) holes: a sea chest (rounded rectangle, corner
    radius 25-45% of its shorter half side: no corners), a bow thruster / hawse pipe opening
    (circle or ellipse) or a pipe penetration (small circle). Holes keep 1.2 spacings from the
    outline and from each other."""
    outline, info = four_sided(rng, length, width, skew=0.06, taper=0.03, seam_bow=0.006,
                               butt_bow=0.015)
    clear = 1.2 * spacing
    holes: list[HoleCurve] = []
    kinds = []
    for _ in range(count):
        for _attempt in range(60):
            kind = str(rng.choice(["sea-chest", "thruster", "hawse", "pipe"]))
            room = width - 2 * clear
            if kind == "sea-chest":
                ha = rng.uniform(0.4, 0.9) * 1000
                hb = min(rng.uniform(0.3, 0.55) * 1000, 0.5 * room)
                shape = HoleCurve("rounded-rectangle", np.zeros(2), (ha, hb),
                                  radius=rng.uniform(0.25, 0.45) * min(ha, hb))
            elif kind == "thruster":
                r = min(rng.uniform(0.5, 1.0) * 1000, 0.5 * room)
                shape = HoleCurve("ellipse", np.zeros(2), (r, r))
            elif kind == "hawse":
                ha = rng.uniform(0.35, 0.7) * 1000
                shape = HoleCurve("ellipse", np.zeros(2), (ha, min(ha * rng.uniform(0.5, 0.8),
                                                                   0.5 * room)))
            else:
                r = rng.uniform(0.2, 0.35) * 1000
                shape = HoleCurve("ellipse", np.zeros(2), (r, r))
            if min(shape.half_axes) < 150:
                continue
            angle = rng.uniform(-0.3, 0.3)
            ext = max(shape.half_axes)
            box = 0.5 * np.array([length, width]) - clear - ext
            if (box <= 0).any():
                continue
            centre = rng.uniform(-box, box)
            cand = HoleCurve(shape.shape, centre, shape.half_axes, angle, shape.radius, label=kind)
            rim = cand.at(np.linspace(0, 1, 200, endpoint=False))
            if not _rim_clear(outline, rim, clear):
                continue
            if any(np.min(np.linalg.norm(rim[:, None] - h.at(np.linspace(0, 1, 200))[None], axis=2))
                   < clear for h in holes):
                continue
            holes.append(cand)
            kinds.append(kind)
            break
        else:
            raise ValueError("no room for the hole")
    info.update({"shape": "holes", "hole_kinds": ",".join(kinds)})
    return Outline(edges=outline.edges, holes=tuple(holes)), info


def _rim_clear(outline: Outline, rim: np.ndarray, clear: float) -> bool:
    from .layout import point_in_polygon, polyline_distance

    poly = outline.polygon(200)
    return bool(point_in_polygon(rim, poly).all()
                and polyline_distance(rim, poly, closed=True).min() >= clear)


def _turn(rng: np.random.Generator, corners: np.ndarray) -> np.ndarray:
    """The same shape turned by 0 or 180 deg (the cut corner / notch on either end), corner
    order kept counter-clockwise."""
    if rng.uniform() < 0.5:
        return corners
    return -corners
