"""Plates cut out of real hulls the way a shipyard cuts them: along frames, seams and butts.

A shell plate's outline is where the hull meets the cutting surfaces, not a parameter line of
the hull's B-spline face:

* ``side`` / ``bilge``: butts on two frames (planes x = const), seams on planes along the ship
  tilted by up to 2.5 deg and bent by up to 150 mm over the plate (a sheer-like seam);
* ``flat-bottom``: butts on frames, seams on buttock planes (y = const), on the flat of bottom;
* ``bow-twisted``: in the forward part of the ship where the hull twists, butts that are
  S-shaped (one full wave of 80-250 mm across the girth), seams tilted by up to 6 deg.

Corners are where two cuts cross (Newton on the hull chart), edges are the zero sets of the
cuts (bisection across each chord): every measured outline point lies on the hull AND on its
cut. :class:`HullLibrary` finds the places on each hull where a plate of a region fits
(outward normal, position along the ship).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .layout import Outline, cut_edge, intersect_cuts
from .sheets import BOW_SIGN, HullFace, Sheet, read_hull_faces

REGIONS = ("side", "bilge", "flat-bottom", "bow")

#: Hull files used, by stem (the five public hulls).
HULL_STEMS = ("kcs", "kvlcc2m", "dtmb5415", "series_60", "wigley")


@dataclass
class _Spot:
    face: HullFace
    uv: np.ndarray  # (2,) centre
    cell: np.ndarray  # (2,) uv cell size
    room: np.ndarray  # (2,) mm of face on the shorter side of the spot, along u and along v


class HullLibrary:
    """The hull faces of a folder, with the spots where plates of each region can be cut."""

    def __init__(self, hull_dir: str | Path | None = None, *,
                 files: Mapping[str, str | Path] | None = None,
                 scales: Mapping[str, float] | None = None):
        """The five public hulls of ``hull_dir`` (by :data:`HULL_STEMS`), or ``files``
        (name -> IGES path) with ``scales`` (name -> model-to-full-scale factor)."""
        if files is None:
            folder = Path(hull_dir) if hull_dir is not None else Path(".")
            files = {stem: folder / f"{stem}.iges" for stem in HULL_STEMS
                     if (folder / f"{stem}.iges").is_file()}
        self.faces: dict[str, list[HullFace]] = {}
        for name, path in files.items():
            scale = None if scales is None else scales.get(name)
            self.faces[name] = read_hull_faces(path, scale=scale)
        self._spots: dict[tuple[str, str], list[_Spot]] = {}

    @property
    def hulls(self) -> list[str]:
        """Stems of the hulls found."""
        return list(self.faces)

    def _hull_extent(self, stem: str) -> tuple[np.ndarray, np.ndarray]:
        allp = np.vstack([f.grid.reshape(-1, 3) for f in self.faces[stem]])
        return allp.min(axis=0), allp.max(axis=0)

    def spots(self, stem: str, region: str) -> list[_Spot]:
        """Grid cells of hull ``stem`` whose centre suits ``region`` (see the module doc)."""
        key = (stem, region)
        if key in self._spots:
            return self._spots[key]
        lo, hi = self._hull_extent(stem)
        x_mid, half_len = 0.5 * (lo[0] + hi[0]), 0.5 * (hi[0] - lo[0])
        z_centre = 0.5 * (lo[2] + hi[2])
        out = []
        for face in self.faces[stem]:
            g = face.grid
            n = len(g)
            if n < 6:
                continue
            du, dv = np.gradient(g, axis=0), np.gradient(g, axis=1)
            nrm = np.cross(du, dv)
            size = np.linalg.norm(nrm, axis=2, keepdims=True)
            if not np.all(size > 0):
                nrm = np.where(size > 0, nrm, np.array([0, 0, 1.0]))
                size = np.maximum(size, 1e-30)
            nrm = nrm / size
            inward = np.stack([np.zeros_like(g[..., 0]), g[..., 1], g[..., 2] - z_centre], axis=-1)
            nrm = nrm * np.sign((nrm * inward).sum(axis=2, keepdims=True) + 1e-30)
            us, vs = face.uv_grid(n)
            cell = np.array([us[1] - us[0], vs[1] - vs[0]])
            # arc length from each grid point to the nearer face edge, along u and along v
            cum_u = np.concatenate([np.zeros((1, n)), np.cumsum(
                np.linalg.norm(np.diff(g, axis=0), axis=2), axis=0)], axis=0)
            cum_v = np.concatenate([np.zeros((n, 1)), np.cumsum(
                np.linalg.norm(np.diff(g, axis=1), axis=2), axis=1)], axis=1)
            room_u = np.minimum(cum_u, cum_u[-1:, :] - cum_u)
            room_v = np.minimum(cum_v, cum_v[:, -1:] - cum_v)
            xs = (g[..., 0] - x_mid) / half_len
            for i in range(2, n - 2):
                for j in range(2, n - 2):
                    nx, ny, nz = nrm[i, j]
                    p = g[i, j]
                    if p[2] > hi[2] - 1500 or abs(xs[i, j]) > 0.97:
                        continue
                    fore = BOW_SIGN.get(stem, 1) * xs[i, j]
                    ok = {
                        "side": ny > 0.8 and abs(nx) < 0.3 and abs(xs[i, j]) < 0.75,
                        "bilge": -0.85 < nz < -0.35 and abs(nx) < 0.3 and abs(xs[i, j]) < 0.75,
                        "flat-bottom": nz < -0.998 and abs(xs[i, j]) < 0.8,
                        "bow": 0.5 < fore < 0.93 and abs(nx) < 0.75 and ny > 0.2,
                    }[region]
                    if ok:
                        out.append(_Spot(face, np.array([us[i], vs[j]]), cell,
                                         np.array([room_u[i, j], room_v[i, j]])))
        self._spots[key] = out
        return out

    def pick(self, rng: np.random.Generator, region: str, *, room_mm: float = 0.0
             ) -> tuple[str, _Spot]:
        """A random hull with spots for ``region`` that have at least ``room_mm`` of face on
        every side, and a random such spot on it."""
        def roomy(stem: str) -> list[_Spot]:
            return [sp for sp in self.spots(stem, region) if sp.room.min() >= room_mm]

        stems = [s for s in self.hulls if roomy(s)]
        if not stems:
            raise ValueError(f"no hull has a {region!r} spot with {room_mm:.0f} mm of room")
        stem = stems[int(rng.integers(len(stems)))]
        spots = roomy(stem)
        return stem, spots[int(rng.integers(len(spots)))]


def chart(rng: np.random.Generator, lib: HullLibrary, region: str, length: float, width: float
          ) -> tuple[Sheet, dict]:
    """A hull chart (sheet) centred on a random spot of ``region``, big enough for a plate of
    ``length`` x ``width`` mm (a along the ship). Raises ValueError when the face is too small
    there."""
    stem, spot = lib.pick(rng, region, room_mm=0.8 * width)
    face = spot.face
    uv = spot.uv + rng.uniform(-0.5, 0.5, 2) * spot.cell
    u0, u1, v0, v1 = face.bounds
    uv = np.clip(uv, [u0, v0], [u1, v1])
    h = 1e-4 * np.array([u1 - u0, v1 - v0])
    probe = face.exact_uv(np.array([uv, uv + [h[0], 0], uv - [h[0], 0], uv + [0, h[1]],
                                    uv - [0, h[1]]]))
    p0 = probe[0]
    su = (probe[1] - probe[2]) / (2 * h[0])
    sv = (probe[3] - probe[4]) / (2 * h[1])
    nrm = np.cross(su, sv)
    nrm /= np.linalg.norm(nrm)
    lo, hi = lib._hull_extent(stem)
    inward = np.array([0.0, p0[1], p0[2] - 0.5 * (lo[2] + hi[2])])
    outward_uv = float(nrm @ inward) > 0  # is Su x Sv the outward normal?
    ex = np.array([1.0, 0.0, 0.0])
    ex_t = ex - (ex @ nrm) * nrm
    along_u = abs(su @ ex_t) / np.linalg.norm(su) >= abs(sv @ ex_t) / np.linalg.norm(sv)
    flip = (not outward_uv) if along_u else outward_uv
    room_a, room_b = (spot.room if along_u else spot.room[::-1])
    if room_a < 0.65 * length or room_b < 0.8 * width:
        raise ValueError("the face is too small here")
    speed_a, speed_b = (np.linalg.norm(su), np.linalg.norm(sv)) if along_u else (
        np.linalg.norm(sv), np.linalg.norm(su))
    half_a = (0.5 * length * 1.4 + 0.5 * width) / speed_a
    half_b = (0.5 * width * 1.5 + 0.4 * width) / speed_b
    half_uv = np.array([half_a, half_b]) if along_u else np.array([half_b, half_a])
    sheet = face.sheet(uv, half_uv, along_u=along_u, flip=flip)
    a0, a1, b0, b1 = sheet.box
    if a0 > -0.6 * length or a1 < 0.6 * length or b0 > -0.75 * width or b1 < 0.75 * width:
        raise ValueError("the face is too small here")
    return sheet, {"hull": stem, "face": face.index, "region": region}


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def cut_plate(rng: np.random.Generator, lib: HullLibrary, kind: str) -> tuple[Sheet, Outline, dict]:
    """A four-sided plate cut from a real hull: ``kind`` in ``side``, ``bilge``,
    ``flat-bottom``, ``bow-twisted`` (module docstring). Raises ValueError when this draw does
    not give a proper plate (the caller draws again)."""
    region = "bow" if kind == "bow-twisted" else kind
    if kind == "bow-twisted":
        length, width = rng.uniform(4500, 9000), rng.uniform(1800, 3000)
    else:
        length, width = rng.uniform(6000, 12000), rng.uniform(2000, 3500)
    sheet, info = chart(rng, lib, region, length, width)
    # The cuts meet the hull itself: on the chart's fast interpolant (Series 60's face has a
    # parametrisation that a 40 x 40 sample misses by up to 31 mm along the surface) a frame
    # butt came out up to 10 mm off its plane.
    on_hull = sheet.exact
    ex = np.array([1.0, 0.0, 0.0])
    b_plus, b_minus = on_hull(np.array([[0.5 * length, 0.0], [-0.5 * length, 0.0]]))
    dx = b_plus[0] - b_minus[0]
    if abs(dx) < (0.5 if kind == "bow-twisted" else 0.7) * length:
        raise ValueError("the chart does not run along the ship here")
    sgn = float(np.sign(dx))
    s_amp = [0.0, 0.0]
    if kind == "bow-twisted":
        s_amp = [rng.choice([-1, 1]) * rng.uniform(80, 250) for _ in range(2)]

    def butt(base: np.ndarray, side: float, amp: float):
        _, sb, _ = sheet.frame(np.array([[side * 0.5 * length, 0.0]]))
        e_b = _unit(sb[0] - (sb[0] @ ex) * ex)

        def g(ab: np.ndarray) -> np.ndarray:
            p = on_hull(ab) - base
            wave = amp * np.sin(2 * np.pi * (p @ e_b) / width) if amp else 0.0
            return side * sgn * (p[:, 0] - wave)

        return g

    tilt_max = np.tan(np.radians(6.0 if kind == "bow-twisted" else 2.5))

    def seam(side: float):
        q = on_hull(np.array([[0.0, side * 0.5 * width]]))[0]
        _, sb, _ = sheet.frame(np.array([[0.0, side * 0.5 * width]]))
        if kind == "flat-bottom":
            m = np.array([0.0, np.sign(side * sb[0][1]), 0.0])
            tilt = curve = 0.0
        else:
            m = side * _unit(sb[0] - (sb[0] @ ex) * ex)
            tilt = rng.uniform(-tilt_max, tilt_max)
            curve = rng.uniform(-150, 150) / (0.5 * length) ** 2

        def g(ab: np.ndarray) -> np.ndarray:
            p = on_hull(ab) - q
            t = p[:, 0]
            return p @ m - (tilt * t + curve * t * t)

        return g, float(np.degrees(np.arctan(tilt))), float(curve * (0.5 * length) ** 2)

    butt_hi = butt(b_plus, 1.0, s_amp[0])
    butt_lo = butt(b_minus, -1.0, s_amp[1])
    seam_lo, tilt_lo, bend_lo = seam(-1.0)
    seam_hi, tilt_hi, bend_hi = seam(1.0)
    hl, hw = 0.5 * length, 0.5 * width
    scale = max(length, width)
    c0 = intersect_cuts(seam_lo, butt_lo, np.array([-hl, -hw]), scale=scale)
    c1 = intersect_cuts(seam_lo, butt_hi, np.array([hl, -hw]), scale=scale)
    c2 = intersect_cuts(seam_hi, butt_hi, np.array([hl, hw]), scale=scale)
    c3 = intersect_cuts(seam_hi, butt_lo, np.array([-hl, hw]), scale=scale)
    corners = np.array([c0, c1, c2, c3])
    if np.max(np.abs(corners - np.array([[-hl, -hw], [hl, -hw], [hl, hw], [-hl, hw]]))) > 0.4 * width:
        raise ValueError("the cuts cross far from where they were meant to")
    if kind == "flat-bottom":
        probe = np.vstack([corners, 0.5 * (corners + np.roll(corners, -1, axis=0))])
        if (sheet.normals(probe)[:, 2] > -np.cos(np.radians(1.5))).any():
            raise ValueError("not on the flat of bottom")
    reach_seam = min(0.45, 0.6 * width / length)
    edges = (
        cut_edge(seam_lo, c0, c1, reach=reach_seam, label="seam"),
        cut_edge(butt_hi, c1, c2, label="butt"),
        cut_edge(seam_hi, c2, c3, reach=reach_seam, label="seam"),
        cut_edge(butt_lo, c3, c0, label="butt"),
    )
    outline = Outline(edges=edges)
    info.update({
        "butts": "s-curve" if kind == "bow-twisted" else "frame",
        "seams": "buttock" if kind == "flat-bottom" else "tilted",
        "seam_tilt_deg": f"{tilt_lo:.2f},{tilt_hi:.2f}", "seam_bend_mm": f"{bend_lo:.0f},{bend_hi:.0f}",
        "s_amplitude_mm": f"{s_amp[0]:.0f},{s_amp[1]:.0f}",
    })
    return sheet, outline, info


def edges_inside(sheet: Sheet, edges_ab: list[np.ndarray], *, margin: float = 50.0) -> bool:
    """True when every sampled edge point lies inside the sheet's chart with ``margin`` mm."""
    return all(sheet.inside_box(ab, margin=margin).all() for ab in edges_ab)

