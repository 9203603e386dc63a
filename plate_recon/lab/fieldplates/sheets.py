"""Sheets: the true surfaces plates are cut from, as maps of layout coordinates ab (mm).

A :class:`Sheet` maps layout points ``ab`` (m, 2) mm to ship coordinates (m, 3) mm. ``a`` runs
along the plate, ``b`` across it, and ``S_a x S_b`` is the plate's OUTWARD normal (away from the
ship's inside), so a loop that is counter-clockwise in ab is counter-clockwise seen from
outside. ``ab`` is (close to) arc length: exactly along the girth of the analytic sheets, along
the two centre lines of the hull sheets (which cross at right angles).

* :func:`analytic_sheet`: one closed-form family covering hull-like shapes: a girth circle
  (bilge, radius ``girth_radius_mm``, optionally conical), a longitudinal bend (``length_radius_mm``,
  either sign: elliptic or saddle), and a twist about the plate's length; placed in ship
  coordinates by a rotation and a translation.
* :class:`HullFace` / :meth:`HullFace.sheet`: a chart of a real hull B-spline face (IGES, read
  by :func:`cad_export.read_faces`), scaled to full scale. ``xyz`` is a bicubic interpolant of
  a local grid of the face (fast, vectorised, for searching cuts); ``exact`` evaluates the OCCT
  surface itself, so measured points and truth samples lie on the real hull.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.interpolate import RectBivariateSpline

MapFn = Callable[[np.ndarray], np.ndarray]
"""Layout points ab (m, 2) mm -> ship coordinates (m, 3) mm."""


@dataclass(frozen=True)
class Sheet:
    """A true surface in layout coordinates.

    Attributes:
        name: what it is (e.g. ``"analytic:bilge"``, ``"hull:kcs/face12"``).
        xyz: fast map ab (m, 2) -> (m, 3) mm, for searches and quadrature.
        exact: the true map (the same as ``xyz`` for analytic sheets).
        box: (amin, amax, bmin, bmax) layout extent where the sheet is defined, mm.
        params: what it was made from (JSON-able).
        valid: optional ab (m, 2) -> (m,) bool, a further limit within the box (a chart's
            parameter range).
        kinked: optional polygon ab (q, 2) -> bool: True where it straddles a line on which
            the chart is only C0 (a hull face's knot of full multiplicity), where a straight
            layout edge turns by up to some 17 deg within the surface (Series 60).
    """

    name: str
    xyz: MapFn
    exact: MapFn
    box: tuple[float, float, float, float]
    params: dict = field(default_factory=dict)
    valid: Callable[[np.ndarray], np.ndarray] | None = None
    kinked: Callable[[np.ndarray], bool] | None = None

    def frame(self, ab: np.ndarray, *, h: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Central differences of ``xyz`` at ab (m, 2): (S_a (m, 3), S_b (m, 3), unit outward
        normal (m, 3))."""
        ab = np.asarray(ab, dtype=float).reshape(-1, 2)
        ea, eb = np.array([h, 0.0]), np.array([0.0, h])
        sa = (self.xyz(ab + ea) - self.xyz(ab - ea)) / (2 * h)
        sb = (self.xyz(ab + eb) - self.xyz(ab - eb)) / (2 * h)
        n = np.cross(sa, sb)
        return sa, sb, n / np.linalg.norm(n, axis=1, keepdims=True)

    def normals(self, ab: np.ndarray) -> np.ndarray:
        """Unit outward normals at ab (m, 2) -> (m, 3)."""
        return self.frame(ab)[2]

    def inside_box(self, ab: np.ndarray, *, margin: float = 0.0) -> np.ndarray:
        """(m, 2) -> (m,) bool: within the sheet's layout box shrunk by ``margin`` mm."""
        ab = np.asarray(ab, dtype=float).reshape(-1, 2)
        a0, a1, b0, b1 = self.box
        inside = ((ab[:, 0] >= a0 + margin) & (ab[:, 0] <= a1 - margin)
                  & (ab[:, 1] >= b0 + margin) & (ab[:, 1] <= b1 - margin))
        if self.valid is not None:
            inside &= self.valid(ab)
        return inside


# --------------------------------------------------------------------------------------------
# analytic sheets


def local_shape(ab: np.ndarray, *, girth_radius_mm: float | None, length_radius_mm: float | None,
                twist_per_mm: float, cone_per_mm: float) -> np.ndarray:
    """The analytic family in its local frame: ab (m, 2) -> (m, 3), normal +z at ab = 0.

    girth circle of radius R(a) = girth_radius (1 + cone a) (None = flat across), twisted by
    twist a (rad) about the local x axis, then bent along x with ``length_radius_mm``
    (None = straight; negative = bent the other way, a saddle with a positive girth radius).
    """
    ab = np.asarray(ab, dtype=float).reshape(-1, 2)
    a, b = ab[:, 0], ab[:, 1]
    if girth_radius_mm:
        rho = girth_radius_mm * (1.0 + cone_per_mm * a)
        th = b / girth_radius_mm
        y, q = rho * np.sin(th), rho * (np.cos(th) - 1.0)
    else:
        y, q = b, np.zeros_like(b)
    if twist_per_mm:
        c, s = np.cos(twist_per_mm * a), np.sin(twist_per_mm * a)
        y, q = y * c - q * s, y * s + q * c
    if length_radius_mm:
        r = length_radius_mm
        x, z = (r + q) * np.sin(a / r), (r + q) * np.cos(a / r) - r
    else:
        x, z = a, q
    return np.column_stack([x, y, z])


def ship_placement(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A plausible place on a hull: rotation (3, 3) (columns = local x, y, z in ship axes) and
    translation (3,) mm. The plate runs roughly along the ship (yaw within 20 deg) and its
    outward normal lies between a slightly upward-facing side (+y) and the bottom (-z)."""
    phi = np.radians(rng.uniform(-20.0, 110.0))
    psi = np.radians(rng.uniform(-20.0, 20.0))
    x0 = np.array([1.0, 0.0, 0.0])
    z0 = np.array([0.0, np.cos(phi), -np.sin(phi)])
    y0 = np.cross(z0, x0)
    x1 = np.cos(psi) * x0 + np.sin(psi) * y0
    y1 = np.cross(z0, x1)
    rot = np.column_stack([x1, y1, z0])
    shift = np.array([rng.uniform(-90e3, 90e3), rng.uniform(3e3, 20e3), rng.uniform(-14e3, 4e3)])
    return rot, shift


def analytic_sheet(rng: np.random.Generator, *, girth_radius_mm: float | None = None,
                   length_radius_mm: float | None = None, twist_per_mm: float = 0.0,
                   cone_per_mm: float = 0.0, extent_mm: float = 20_000.0,
                   family: str = "analytic") -> Sheet:
    """An analytic hull-like sheet placed at a random ship position (:func:`ship_placement`)."""
    rot, shift = ship_placement(rng)
    options = dict(girth_radius_mm=girth_radius_mm, length_radius_mm=length_radius_mm,
                   twist_per_mm=twist_per_mm, cone_per_mm=cone_per_mm)

    def xyz(ab: np.ndarray) -> np.ndarray:
        return local_shape(ab, **options) @ rot.T + shift

    params = {k: (None if v is None else float(v)) for k, v in options.items()}
    half = 0.5 * extent_mm
    return Sheet(name=f"analytic:{family}", xyz=xyz, exact=xyz, box=(-half, half, -half, half),
                 params={"family": family, **params})


# --------------------------------------------------------------------------------------------
# real hull faces


#: Model-to-full-scale factors of the public hull files (their README), by file stem.
FULL_SCALE: dict[str, float] = {
    "kcs": 31.6,
    "kvlcc2m": 58.0,
    "dtmb5415": 24.83,
    "series_60": 1.0,
    "wigley": 40.0,
}

#: Which end of each hull file is the bow (+1: +x, -1: -x); DTMB 5415's sonar dome is at -x.
BOW_SIGN: dict[str, int] = {"kcs": 1, "kvlcc2m": 1, "dtmb5415": -1, "series_60": 1, "wigley": 1}


@dataclass
class HullFace:
    """One B-spline face of a hull file at full scale (mm).

    Attributes:
        hull: file stem (``"kcs"`` ...); index: face number in the file.
        surface: the OCCT ``Geom_Surface``; bounds: (u0, u1, v0, v1) of the face.
        scale: model-to-full-scale factor; grid: (g, g, 3) coarse sample (mm) over the bounds.
    """

    hull: str
    index: int
    surface: object
    bounds: tuple[float, float, float, float]
    scale: float
    grid: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 0, 3)))

    def exact_uv(self, uv: np.ndarray) -> np.ndarray:
        """OCCT evaluation at uv (m, 2) -> (m, 3) mm, full scale."""
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        value = self.surface.Value
        out = np.empty((len(uv), 3))
        for i, (u, v) in enumerate(uv):
            p = value(float(u), float(v))
            out[i] = (p.X(), p.Y(), p.Z())
        return out * self.scale

    def c0_knots(self) -> tuple[np.ndarray, np.ndarray]:
        """Interior u and v knots (each (k,) float) where the face is only C0: multiplicity
        at least the degree, knots closer than 1e-6 of the span counted as one. Empty for a
        surface that is not a B-spline."""
        s = self.surface
        if not hasattr(s, "NbUKnots"):
            return np.zeros(0), np.zeros(0)
        out = []
        for count, knot, mult, degree in ((s.NbUKnots(), s.UKnot, s.UMultiplicity, s.UDegree()),
                                          (s.NbVKnots(), s.VKnot, s.VMultiplicity, s.VDegree())):
            knots = np.array([knot(i) for i in range(1, count + 1)])
            mults = np.array([mult(i) for i in range(1, count + 1)])
            tol = 1e-6 * (knots[-1] - knots[0])
            group = np.concatenate([[0], np.cumsum(np.diff(knots) > tol)])
            full = [knots[group == g].mean() for g in range(group[-1] + 1)
                    if mults[group == g].sum() >= degree]
            out.append(np.array([k for k in full if knots[0] + tol < k < knots[-1] - tol]))
        return out[0], out[1]

    def uv_grid(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """(n,) u and (n,) v values spanning the bounds."""
        u0, u1, v0, v1 = self.bounds
        return np.linspace(u0, u1, n), np.linspace(v0, v1, n)

    def sample_grid(self, n: int) -> np.ndarray:
        """(n, n, 3) mm: the face at the ``n x n`` parameters of :meth:`uv_grid` (OCCT); the
        coarse ``grid`` that :class:`~.hullcuts.HullLibrary` finds its spots on."""
        us, vs = self.uv_grid(n)
        uu, vv = np.meshgrid(us, vs, indexing="ij")
        return self.exact_uv(np.column_stack([uu.ravel(), vv.ravel()])).reshape(n, n, 3)

    def sheet(self, centre_uv: np.ndarray, half_uv: np.ndarray, *, along_u: bool, flip: bool,
              grid: int = 40) -> Sheet:
        """A chart of the face around ``centre_uv`` (a along u when ``along_u``, else along v;
        b negated when ``flip`` so that S_a x S_b points outward), over the uv box
        centre +- half_uv (clipped to the face). ``xyz``: bicubic interpolant of a ``grid`` x
        ``grid`` OCCT sample; ``exact``: OCCT. Raises ValueError where the face is too skewed
        for the chart."""
        u0, u1, v0, v1 = self.bounds
        cu, cv = centre_uv
        lo = np.array([max(u0, cu - half_uv[0]), max(v0, cv - half_uv[1])])
        hi = np.array([min(u1, cu + half_uv[0]), min(v1, cv + half_uv[1])])
        us, vs = np.linspace(lo[0], hi[0], grid), np.linspace(lo[1], hi[1], grid)
        uu, vv = np.meshgrid(us, vs, indexing="ij")
        pts = self.exact_uv(np.column_stack([uu.ravel(), vv.ravel()])).reshape(grid, grid, 3)
        splines = [RectBivariateSpline(us, vs, pts[..., k], kx=3, ky=3, s=0) for k in range(3)]

        # Chart: a = arc length along the a-parameter line through the centre; b = arc length
        # along the line through the centre that is orthogonal to it there (a sheared line in
        # the parameters), so the chart is orthogonal and isometric at the centre and exact in
        # arc length along both centre lines.
        ia, ib = (0, 1) if along_u else (1, 0)
        lo_p, hi_p = lo.copy(), hi.copy()
        c = np.array([cu, cv], dtype=float)
        d_dir = [np.column_stack([sp.ev(cu, cv, dx=1, dy=0) for sp in splines])[0],
                 np.column_stack([sp.ev(cu, cv, dx=0, dy=1) for sp in splines])[0]]
        sa_p, sb_p = d_dir[ia], d_dir[ib]
        shear = -float(sa_p @ sb_p) / float(sa_p @ sa_p)  # d p_a / d p_b along the b line

        def params(pa: np.ndarray, pb: np.ndarray) -> np.ndarray:
            out = np.empty((len(pa), 2))
            out[:, ia], out[:, ib] = pa, pb
            return out

        def ev(uv: np.ndarray) -> np.ndarray:
            return np.column_stack([sp.ev(uv[:, 0], uv[:, 1]) for sp in splines])

        fine_a = np.linspace(lo_p[ia], hi_p[ia], 801)
        line_a = ev(params(fine_a, np.full_like(fine_a, c[ib])))
        fine_b = np.linspace(lo_p[ib], hi_p[ib], 801)
        pa_on_b = c[ia] + shear * (fine_b - c[ib])
        keep = (pa_on_b >= lo_p[ia]) & (pa_on_b <= hi_p[ia])
        fine_b, pa_on_b = fine_b[keep], pa_on_b[keep]
        if len(fine_b) < 20 or not fine_b[0] < c[ib] < fine_b[-1]:
            raise ValueError("the face is too skewed here for a chart")
        line_b = ev(params(pa_on_b, fine_b))
        table_a = _arc_table(fine_a, line_a, c[ia])
        table_b = _arc_table(fine_b, line_b, c[ib])
        sign_b = -1.0 if flip else 1.0

        def to_uv(ab: np.ndarray) -> np.ndarray:
            ab = np.asarray(ab, dtype=float).reshape(-1, 2)
            pb = np.interp(sign_b * ab[:, 1], table_b, fine_b)
            pa = np.interp(ab[:, 0], table_a, fine_a) + shear * (pb - c[ib])
            return params(pa, pb)

        def xyz(ab: np.ndarray) -> np.ndarray:
            return ev(to_uv(ab))

        def exact(ab: np.ndarray) -> np.ndarray:
            return self.exact_uv(to_uv(ab))

        def valid(ab: np.ndarray) -> np.ndarray:
            uv = to_uv(ab)
            pa = uv[:, ia]
            return (pa > lo_p[ia]) & (pa < hi_p[ia])

        c0_u, c0_v = self.c0_knots()

        def kinked(ab: np.ndarray) -> bool:
            uv = to_uv(ab)
            return any(bool(np.any((uv[:, j].min() < knots) & (knots < uv[:, j].max())))
                       for j, knots in ((0, c0_u), (1, c0_v)))

        box_b = (table_a[0], table_a[-1], *sorted((sign_b * table_b[0], sign_b * table_b[-1])))
        return Sheet(name=f"hull:{self.hull}/face{self.index}", xyz=xyz, exact=exact,
                     box=tuple(float(x) for x in box_b), valid=valid, kinked=kinked,
                     params={"hull": self.hull, "face": self.index, "scale": self.scale,
                             "centre_uv": [float(cu), float(cv)], "along_u": bool(along_u),
                             "flip": bool(flip), "shear": shear})


def _arc_table(param: np.ndarray, xyz: np.ndarray, centre: float) -> np.ndarray:
    """Signed arc length (mm) from the point at ``centre`` along a sampled line: (k,)."""
    seg = np.linalg.norm(np.diff(xyz, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    return cum - np.interp(centre, param, cum)


def read_hull_faces(path: str | Path, *, grid: int = 24, scale: float | None = None
                    ) -> list[HullFace]:
    """The B-spline faces of one hull IGES file at full scale, each with a coarse grid sample.

    ``scale`` (model to full scale) defaults to :data:`FULL_SCALE` by file stem (1 for an
    unknown stem).
    """
    from OCP.BRep import BRep_Tool
    from OCP.BRepTools import BRepTools

    from cad_export import read_faces

    path = Path(path)
    scale = FULL_SCALE.get(path.stem, 1.0) if scale is None else float(scale)
    out = []
    for i, face in enumerate(read_faces(path)):
        surface = BRep_Tool.Surface_s(face)
        bounds = tuple(float(x) for x in BRepTools.UVBounds_s(face))
        hf = HullFace(hull=path.stem, index=i, surface=surface, bounds=bounds, scale=scale)
        hf.grid = hf.sample_grid(grid)
        out.append(hf)
    return out
