"""Realistic labelled plates cut from real hull surfaces (IGES B-spline faces), full scale.

The public hull files (``../shared/hulls``, see its README) are model scale, in metres.
OCCT's IGES reader converts to millimetres by default (``xstep.cascade.unit`` = "MM"); this
module sets that unit explicitly while reading (and restores the previous value), then scales
every face to full scale with ``BRepBuilderAPI_Transform``, so all lengths here are mm at
full scale.

A plate is a curvilinear quadrilateral in a face's uv domain (a random sub-rectangle of the
right physical size, corners moved and edges bowed in uv), re-parametrised by arc length and
then measured like a plate (:mod:`plate_recon.lab.synthetic` layouts). Its ``surface`` evaluates
the OCCT surface, so accuracy can be checked against the true hull.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError, PlateReconError
from .synthetic import (
    LAYOUTS,
    N_POINTS,
    PLATE_LENGTH_MM,
    PLATE_WIDTH_MM,
    LabelledPlate,
    SurfaceFn,
    _as_rng,
    _is_regular,
    _mid_lengths,
    _pick_spacing,
    coons_map,
    measure,
    reparametrise_by_arc_length,
    surface_normals,
)

#: Model-to-full-scale factors of the public hull files (README table), by file stem.
HULL_SCALES: dict[str, float] = {
    "kcs": 31.6,
    "kvlcc2m": 58.0,
    "dtmb5415": 24.83,
    "series_60": 1.0,
    "wigley": 40.0,
}

#: Largest angle (degrees) between surface normals inside one plate; bulb and stem regions
#: that turn more than this are not plates one rolls from a single sheet.
MAX_NORMAL_TURN_DEG = 50.0


@dataclass(frozen=True)
class HullFace:
    """One face of a hull model at full scale.

    Attributes:
        hull: file stem ("kcs", ...).
        index: position of the face in the file.
        face: the full-scale ``TopoDS_Face`` (mm).
        surface: its ``Geom_Surface`` (full scale, mm).
        surface_type: "bspline", "revolution", "plane", ... (lower-case GeomAbs name).
        uv_bounds: (u0, u1, v0, v1) of the face's (trimmed) parameter range.
        area_mm2: face area, mm^2.
    """

    hull: str
    index: int
    face: object
    surface: object
    surface_type: str
    uv_bounds: tuple[float, float, float, float]
    area_mm2: float

    @property
    def name(self) -> str:
        return f"{self.hull}-f{self.index}"


def _evaluator(surface) -> SurfaceFn:
    """Vectorised evaluation of an OCCT ``Geom_Surface``: absolute uv (m, 2) -> (m, 3)."""

    def evaluate(uv: np.ndarray) -> np.ndarray:
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        out = np.empty((len(uv), 3))
        for i, (u, v) in enumerate(uv.tolist()):
            p = surface.Value(u, v)
            out[i] = (p.X(), p.Y(), p.Z())
        return out

    return evaluate


def bspline_surface(poles: np.ndarray, *, degree: int = 3):
    """A clamped, uniform-knot ``Geom_BSplineSurface`` from poles (nu, nv, 3) mm (for tests,
    samples and experiments). Degree per direction: min(degree, n - 1)."""
    from OCP.Geom import Geom_BSplineSurface
    from OCP.gp import gp_Pnt

    try:  # OCP >= 7.8 moved the NCollection arrays
        from OCP.collections import Array1_double, Array1_int, Array2_gp_Pnt
    except ImportError:  # pragma: no cover - older OCP
        from OCP.TColgp import TColgp_Array2OfPnt as Array2_gp_Pnt
        from OCP.TColStd import TColStd_Array1OfInteger as Array1_int
        from OCP.TColStd import TColStd_Array1OfReal as Array1_double

    poles = np.asarray(poles, dtype=np.float64)
    if poles.ndim != 3 or poles.shape[2] != 3 or min(poles.shape[:2]) < 2:
        raise InputError(f"poles must be (nu >= 2, nv >= 2, 3), got {poles.shape}")
    nu, nv = poles.shape[:2]
    arr = Array2_gp_Pnt(1, nu, 1, nv)
    for i in range(nu):
        for j in range(nv):
            arr.SetValue(i + 1, j + 1, gp_Pnt(*poles[i, j].tolist()))

    def knots(n: int, p: int):
        inner = n - p - 1
        k = Array1_double(1, inner + 2)
        m = Array1_int(1, inner + 2)
        for i in range(inner + 2):
            k.SetValue(i + 1, i / (inner + 1))
            m.SetValue(i + 1, p + 1 if i in (0, inner + 1) else 1)
        return k, m

    du, dv = min(degree, nu - 1), min(degree, nv - 1)
    ku, mu = knots(nu, du)
    kv, mv = knots(nv, dv)
    try:
        return Geom_BSplineSurface(arr, ku, kv, mu, mv, du, dv)
    except Exception as exc:  # OCCT raises Standard_ConstructionError
        raise PlateReconError(f"B-spline surface construction failed: {exc}") from exc


def read_iges_shape(path: str | os.PathLike):
    """Read an IGES file as one ``TopoDS_Shape`` (a compound of its faces) in millimetres.

    :func:`cad_export.read_faces` does the reading, with OCCT's unit set to mm for the call.
    """
    from cad_export import read_faces
    from cad_export.writers import as_shape

    from ..errors import ExportError

    path = Path(path)
    if not path.is_file():
        raise InputError("no such IGES file", path=path)
    try:
        return as_shape(read_faces(path))
    except ExportError as exc:
        raise InputError(f"cannot read the hull: {exc}", path=path) from None


def load_hull(path: str | os.PathLike, *, scale: float | None = None) -> list[HullFace]:
    """All faces of a hull IGES file, scaled to full scale (mm).

    ``scale``: model-to-full-scale factor; None takes it from ``HULL_SCALES`` by file stem.
    """
    from OCP.BRep import BRep_Tool
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.BRepBuilderAPI import BRepBuilderAPI_Transform
    from OCP.BRepGProp import BRepGProp
    from OCP.BRepTools import BRepTools
    from OCP.gp import gp_Pnt, gp_Trsf
    from OCP.GProp import GProp_GProps
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    path = Path(path)
    if scale is None:
        if path.stem not in HULL_SCALES:
            raise InputError(f"unknown hull {path.stem!r}: pass scale=", path=path)
        scale = HULL_SCALES[path.stem]
    if not scale > 0:
        raise InputError(f"scale must be > 0, got {scale}", path=path)
    shape = read_iges_shape(path)
    if scale != 1.0:
        trsf = gp_Trsf()
        trsf.SetScale(gp_Pnt(0.0, 0.0, 0.0), float(scale))
        op = BRepBuilderAPI_Transform(shape, trsf, True)
        if not op.IsDone():
            raise PlateReconError(f"{path}: scaling the hull by {scale} failed")
        shape = op.Shape()
    faces = []
    ex = TopExp_Explorer(shape, TopAbs_FACE)
    i = 0
    while ex.More():
        face = TopoDS.Face(ex.Current())
        kind = BRepAdaptor_Surface(face).GetType().name.removeprefix("GeomAbs_")
        kind = kind.removesuffix("Surface").lower()
        kind = {"surfaceofrevolution": "revolution", "bspline": "bspline"}.get(kind, kind)
        props = GProp_GProps()
        BRepGProp.SurfaceProperties_s(face, props)
        faces.append(
            HullFace(
                hull=path.stem,
                index=i,
                face=face,
                surface=BRep_Tool.Surface_s(face),
                surface_type=kind,
                uv_bounds=tuple(BRepTools.UVBounds_s(face)),
                area_mm2=float(props.Mass()),
            )
        )
        i += 1
        ex.Next()
    if not faces:
        raise InputError("IGES file has no faces", path=path)
    return faces


def usable_faces(faces: Sequence[HullFace], *, min_area_mm2: float = 1.5e7) -> list[HullFace]:
    """B-spline faces of at least ``min_area_mm2`` (revolution and tiny faces are skipped)."""
    return [f for f in faces if f.surface_type == "bspline" and f.area_mm2 >= min_area_mm2]


def _as_hull_face(surface) -> HullFace:
    """A HullFace from a HullFace, a TopoDS_Face or a Geom_Surface (natural bounds)."""
    if isinstance(surface, HullFace):
        return surface
    from OCP.BRep import BRep_Tool
    from OCP.BRepGProp import BRepGProp
    from OCP.BRepTools import BRepTools
    from OCP.GProp import GProp_GProps
    from OCP.TopoDS import TopoDS_Face

    if isinstance(surface, TopoDS_Face):
        props = GProp_GProps()
        BRepGProp.SurfaceProperties_s(surface, props)
        return HullFace(
            "face",
            0,
            surface,
            BRep_Tool.Surface_s(surface),
            "bspline",
            tuple(BRepTools.UVBounds_s(surface)),
            float(props.Mass()),
        )
    if hasattr(surface, "Bounds"):
        u0, u1, v0, v1 = surface.Bounds()
        return HullFace("surface", 0, None, surface, "bspline", (u0, u1, v0, v1), float("nan"))
    raise InputError(f"hull_plate needs a HullFace, TopoDS_Face or Geom_Surface, got {surface!r}")


def _line_length(evaluate: SurfaceFn, a: np.ndarray, b: np.ndarray, m: int = 33) -> float:
    """Length of the image of the uv segment a -> b."""
    s = np.linspace(0.0, 1.0, m)[:, None]
    xyz = evaluate(a + s * (b - a))
    return float(np.linalg.norm(np.diff(xyz, axis=0), axis=1).sum())


def _uv_directions(
    evaluate: SurfaceFn, centre: np.ndarray, step: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """uv directions (2,), (2,) of a unit (1 mm) step along the ship (the ship's x axis
    projected on the tangent plane; z where the plane is transverse) and across it, at
    ``centre``. None where the surface is degenerate (Su x Sv ~ 0)."""
    su = (evaluate(centre + [step[0], 0]) - evaluate(centre - [step[0], 0]))[0] / (2 * step[0])
    sv = (evaluate(centre + [0, step[1]]) - evaluate(centre - [0, step[1]]))[0] / (2 * step[1])
    normal = np.cross(su, sv)
    nn = np.linalg.norm(normal)
    if nn <= 1e-9 * np.linalg.norm(su) * np.linalg.norm(sv) or nn == 0:
        return None
    normal /= nn
    along = np.array([1.0, 0.0, 0.0])
    along = along - (along @ normal) * normal
    if np.linalg.norm(along) < 0.3:
        along = np.array([0.0, 0.0, 1.0]) - normal[2] * normal
    along /= np.linalg.norm(along)
    across = np.cross(normal, along)
    jac = np.column_stack([su, sv])  # (3, 2): uv step -> mm
    d = np.linalg.lstsq(jac, np.column_stack([along, across]), rcond=None)[0]  # (2, 2)
    return d[:, 0], d[:, 1]


def _fit_extent(
    evaluate: SurfaceFn,
    centre: np.ndarray,
    direction: np.ndarray,
    target: float,
    lo: np.ndarray,
    hi: np.ndarray,
) -> float | None:
    """Half extent h so that the uv segment centre +- h direction has length ``target`` (mm);
    ``direction`` is a uv step of about 1 mm. None if the segment leaves [lo, hi]."""
    h = target / 2
    for _ in range(5):
        a, b = centre - h * direction, centre + h * direction
        if (np.minimum(a, b) < lo).any() or (np.maximum(a, b) > hi).any():
            return None
        length = _line_length(evaluate, a, b)
        if length <= 1e-9:
            return None
        h *= target / length
    return float(h)


def _inside_face(face, uv: np.ndarray) -> bool:
    """True when every uv (m, 2) is inside or on the trimmed face (no face: True)."""
    if face is None:
        return True
    from OCP.gp import gp_Pnt2d
    from OCP.IntTools import IntTools_FClass2d
    from OCP.TopAbs import TopAbs_OUT

    cls = IntTools_FClass2d(face, 1e-7)
    return all(cls.Perform(gp_Pnt2d(float(u), float(v))) != TopAbs_OUT for u, v in uv)


def _normals_turn_deg(evaluate: SurfaceFn, uv: np.ndarray, step: np.ndarray) -> float:
    """Largest angle (deg) between finite-difference normals at uv (m, 2) and their mean."""
    n = surface_normals(evaluate, uv, step)
    norm = np.linalg.norm(n, axis=1)
    if norm.min() <= 1e-12 * max(norm.max(), 1e-300):
        return 180.0
    n /= norm[:, None]
    mean = n.mean(axis=0)
    mean /= np.linalg.norm(mean)
    return float(np.degrees(np.arccos(np.clip(n @ mean, -1, 1))).max())


def _corner_angles_ok(surface: SurfaceFn, lo_deg: float = 50.0, hi_deg: float = 130.0) -> bool:
    """True when all four corner angles of the patch (between its edges, in 3D) lie in
    [lo_deg, hi_deg]: real plates are roughly rectangular."""
    e = 1e-3
    corner = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.float64)
    nxt = np.roll(corner, -1, axis=0)
    prv = np.roll(corner, 1, axis=0)
    p = surface(corner)
    a = surface(corner + e * (nxt - corner)) - p
    b = surface(corner + e * (prv - corner)) - p
    cos = np.sum(a * b, axis=1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
    ang = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    return bool(np.all((ang >= lo_deg) & (ang <= hi_deg)))


def _bezier_uv(p0: np.ndarray, p3: np.ndarray, bow: float):
    """Cubic Bezier in uv from p0 to p3 bowed by ``bow`` (uv units, normal to the chord)."""
    d = p3 - p0
    nrm = np.array([d[1], -d[0]]) / np.linalg.norm(d)
    ctrl = np.array([p0, p0 + d / 3 + bow * nrm / 0.75, p0 + 2 * d / 3 + bow * nrm / 0.75, p3])

    def edge(t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=np.float64)[:, None]
        s = 1 - t
        return s**3 * ctrl[0] + 3 * s * s * t * ctrl[1] + 3 * s * t * t * ctrl[2] + t**3 * ctrl[3]

    return edge


def hull_plate(
    surface,
    rng: np.random.Generator | int | None,
    *,
    size_mm: tuple[float, float],
    spacing_mm: float | None = None,
    noise_mm: float = 0.0,
    layout: str = "grid",
    curved_edges: bool = True,
    max_tries: int = 40,
    shuffle: bool = True,
    name: str | None = None,
    max_turn_deg: float = MAX_NORMAL_TURN_DEG,
) -> LabelledPlate:
    """Cut one plate of ``size_mm`` = (width, length) mm from a hull face and measure it.

    The length runs along the uv direction whose tangent is closer to the ship's x axis.
    ``surface``: a :class:`HullFace`, a ``TopoDS_Face`` or a ``Geom_Surface`` (all mm).
    ``spacing_mm``: point spacing; None picks one in 400-1400 mm giving 70-500 points.
    ``layout``: one of ``synthetic.LAYOUTS`` ("grid", "uneven", "lines", "near-edge").
    ``curved_edges``: move the corners (up to 6 %) and bow the edges (up to 4 %) in uv, so
    the plate is a curvilinear quadrilateral, not an iso-parametric rectangle.
    ``max_turn_deg``: the largest angle between normals inside the plate (bilge plates
    turning up to 85 deg need more than the default).
    Raises PlateReconError when no patch of that size fits in ``max_tries`` random places
    (patch outside the face or its trimming, pinched parametrisation, too much turning).
    """
    if layout not in LAYOUTS:
        raise ValueError(f"unknown layout {layout!r}; expected one of {tuple(LAYOUTS)}")
    rng = _as_rng(rng)
    hf = _as_hull_face(surface)
    evaluate = _evaluator(hf.surface)
    u0, u1, v0, v1 = hf.uv_bounds
    lo, hi = np.array([u0, v0]), np.array([u1, v1])
    width, length = float(size_mm[0]), float(size_mm[1])
    reasons: dict[str, int] = {}

    def fail(why: str) -> None:
        reasons[why] = reasons.get(why, 0) + 1

    signs = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=np.float64)
    for _ in range(max_tries):
        centre = lo + rng.uniform(0.05, 0.95, 2) * (hi - lo)
        dirs = _uv_directions(evaluate, centre, 1e-4 * (hi - lo))
        if dirs is None:
            fail("degenerate point")
            continue
        hl = _fit_extent(evaluate, centre, dirs[0], length, lo, hi)
        hc = None if hl is None else _fit_extent(evaluate, centre, dirs[1], width, lo, hi)
        if hl is None or hc is None:
            fail("does not fit in the face")
            continue
        # corners in loop order: u (corner 0 -> 1) along the length, v across
        quad = centre + (signs[:, :1] * hl) * dirs[0] + (signs[:, 1:] * hc) * dirs[1]
        if curved_edges:
            quad = (
                quad
                + rng.uniform(-0.06, 0.06, (4, 1)) * 2 * hl * dirs[0]
                + rng.uniform(-0.06, 0.06, (4, 1)) * 2 * hc * dirs[1]
            )
            side = np.linalg.norm(np.roll(quad, -1, axis=0) - quad, axis=1)
            cross_side = np.roll(side, 1)
            bows = rng.uniform(-0.04, 0.04, 4) * cross_side
        else:
            bows = np.zeros(4)
        if (quad < lo).any() or (quad > hi).any():
            fail("does not fit in the face")
            continue
        uv_map = coons_map([_bezier_uv(quad[e], quad[(e + 1) % 4], bows[e]) for e in range(4)])
        if not _is_regular(uv_map):
            fail("folded uv quadrilateral")
            continue
        ring = uv_map(
            np.concatenate(
                [np.stack([np.linspace(0, 1, 17), np.full(17, c)], 1) for c in (0.0, 1.0)]
                + [np.stack([np.full(17, c), np.linspace(0, 1, 17)], 1) for c in (0.0, 1.0)]
            )
        )
        if (ring < lo - 1e-12).any() or (ring > hi + 1e-12).any() or not _inside_face(hf.face, ring):
            fail("outside the trimmed face")
            continue

        def raw(st: np.ndarray, uv_map=uv_map) -> np.ndarray:
            return evaluate(uv_map(st))

        surf = reparametrise_by_arc_length(raw)
        lu, lv = _mid_lengths(surf)
        edge_len = [
            _line_length(surf, np.array(a, float), np.array(b, float))
            for a, b in (((0, 0), (1, 0)), ((1, 0), (1, 1)), ((1, 1), (0, 1)), ((0, 1), (0, 0)))
        ]
        want = np.array([length, width, length, width])
        if not np.all((np.array(edge_len) > 0.6 * want) & (np.array(edge_len) < 1.6 * want)):
            fail("pinched parametrisation (edge lengths)")
            continue
        if not _corner_angles_ok(surf):
            fail("corner angle outside 50-130 deg")
            continue
        probe = np.stack(np.meshgrid(*(np.linspace(0.05, 0.95, 5),) * 2), -1).reshape(-1, 2)
        if _normals_turn_deg(raw, probe, np.array([1e-3, 1e-3])) > max_turn_deg:
            fail("turns too much")
            continue
        try:
            spacing = _pick_spacing(rng, lu, lv) if spacing_mm is None else float(spacing_mm)
        except PlateReconError:
            fail("no spacing gives 70-500 points")
            continue
        lay = LAYOUTS[layout](surf, rng, spacing_mm=spacing)
        n = 4 + sum(len(t) for t in lay.edge_t) + len(lay.interior)
        if spacing_mm is None and not N_POINTS[0] <= n <= N_POINTS[1]:
            fail("point count outside 70-500")
            continue
        meta = {
            "hull": hf.hull,
            "face": hf.index,
            "uv_corners": quad.tolist(),
            "layout": layout,
            "width_mm": width,
            "length_mm": length,
            "spacing_mm": spacing,
        }
        return measure(
            surf,
            lay,
            rng,
            name=name or f"{hf.name}",
            kind="hull",
            noise_mm=noise_mm,
            shuffle=shuffle,
            meta=meta,
        )
    raise PlateReconError(
        f"{hf.name}: no {width:.0f} x {length:.0f} mm plate fits in {max_tries} tries ({reasons})"
    )


def true_patch_samples(plate: LabelledPlate, n: int) -> np.ndarray:
    """Dense samples of a plate's true surface: (n*n, 3) float on the uv grid
    linspace(0, 1, n)^2 (u the slow index)."""
    if plate.surface is None:
        raise InputError(f"plate {plate.name!r} has no true surface")
    if n < 2:
        raise ValueError(f"n must be >= 2, got {n}")
    g = np.linspace(0.0, 1.0, n)
    uu, vv = np.meshgrid(g, g, indexing="ij")
    return np.asarray(plate.surface(np.stack([uu.ravel(), vv.ravel()], 1)), dtype=np.float64)


def hull_dataset(
    hull_dir: str | os.PathLike,
    *,
    n_plates: int,
    seed: int,
    hulls: Sequence[str] | None = None,
    layouts: Sequence[str] = ("grid", "grid", "lines", "uneven", "near-edge"),
    noisy_fraction: float = 0.3,
) -> list[LabelledPlate]:
    """``n_plates`` plates cut from the hulls in ``hull_dir`` (in turn), reproducible.

    ``hulls``: file stems to use (default every ``*.iges`` whose stem is in HULL_SCALES).
    Each plate: 2-3.5 m x 5-12 m (shrunk when a hull's faces are smaller), a layout drawn
    from ``layouts``, normal noise of 0.5-2 mm on ``noisy_fraction`` of the plates, a face
    drawn with probability proportional to its area among usable faces large enough.
    Names: ``"{hull}-f{face}-{i:05d}"``.
    """
    hull_dir = Path(hull_dir)
    if hulls is None:
        files = sorted(p for p in hull_dir.glob("*.iges") if p.stem in HULL_SCALES)
    else:
        files = [hull_dir / f"{h}.iges" for h in hulls]
    if not files:
        raise InputError("no hull IGES files", path=hull_dir)
    faces = {p.stem: usable_faces(load_hull(p)) for p in files}
    seeds = np.random.SeedSequence(int(seed)).spawn(n_plates)
    plates = []
    for i, ss in enumerate(seeds):
        rng = np.random.default_rng(ss)
        hull = files[i % len(files)].stem
        cands = faces[hull]
        if not cands:
            raise PlateReconError(f"{hull}: no usable B-spline faces")
        layout = str(rng.choice(list(layouts)))
        noise = float(rng.uniform(0.5, 2.0)) if rng.uniform() < noisy_fraction else 0.0
        last_error: Exception | None = None
        for attempt in range(12):
            shrink = 0.85**attempt
            width = rng.uniform(*PLATE_WIDTH_MM) * max(shrink, 0.6)
            length = rng.uniform(*PLATE_LENGTH_MM) * shrink
            length = max(length, 2.0 * width)
            big = [f for f in cands if f.area_mm2 >= 1.5 * width * length]
            if not big:
                continue
            area = np.array([f.area_mm2 for f in big])
            face = big[int(rng.choice(len(big), p=area / area.sum()))]
            try:
                plate = hull_plate(
                    face, rng, size_mm=(width, length), layout=layout, noise_mm=noise, max_tries=15
                )
            except PlateReconError as exc:
                last_error = exc
                continue
            plate.name = f"{face.name}-{i:05d}"
            plates.append(plate)
            break
        else:
            raise PlateReconError(f"{hull}: could not cut plate {i}: {last_error}")
    return plates


#: Plate regimes of :func:`hull_regime_dataset` (issue 10): (width range mm, length / width
#: range or length range mm, spacing range mm, largest normal turn deg, point-count range).
HULL_REGIMES: dict[str, dict] = {
    # 20-50 points 0.9-1.4 m apart: 1-3 points on a short edge.
    "sparse": {"width": (1800.0, 3200.0), "length": (4500.0, 10000.0),
               "spacing": (900.0, 1400.0), "turn": MAX_NORMAL_TURN_DEG, "points": (20, 50)},
    # 4:1 to 8:1.
    "long": {"width": (1200.0, 2200.0), "aspect": (4.0, 8.0), "spacing": (400.0, 1000.0),
             "turn": MAX_NORMAL_TURN_DEG, "points": (20, 500)},
    # Across the bilge: the normal turns at least 35 deg across the girth (up to 85).
    "girth": {"width": (2500.0, 5000.0), "length": (4000.0, 9000.0),
              "spacing": (400.0, 1200.0), "turn": 85.0, "points": (20, 500), "min_girth_deg": 35.0},
}


def girth_turn_deg(plate: LabelledPlate) -> float:
    """Angle (deg) between the true normals at the two long edges' midpoints (v = 0 and
    v = 1 at u = 0.5): how far the plate turns across its girth."""
    uv = np.array([[0.5, 0.0], [0.5, 1.0]])
    n = surface_normals(plate.surface, uv)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return float(np.degrees(np.arccos(np.clip(n[0] @ n[1], -1.0, 1.0))))


def hull_regime_dataset(
    hull_dir: str | os.PathLike,
    *,
    regime: str,
    n_plates: int,
    seed: int,
    layouts: Sequence[str] = ("grid", "grid", "lines", "uneven", "near-edge"),
    max_attempts: int = 40,
) -> list[LabelledPlate]:
    """``n_plates`` noise-free plates of one ``HULL_REGIMES`` regime cut from the hulls in
    ``hull_dir`` (in turn), reproducible: sparse (20-50 points at 0.9-1.4 m), long (4:1 to
    8:1) or strongly girth-curved (35-85 deg across the girth) plates, the regimes of issue
    10 that :func:`hull_dataset` (70-500 points) does not give.

    Names: ``"{regime}-{hull}-f{face}-{i:03d}"``; ``meta["regime"]`` is the regime.

    Raises:
        ValueError: unknown regime.
        InputError: no hull files.
        PlateReconError: fewer than ``n_plates`` plates in ``max_attempts * n_plates`` tries.
    """
    if regime not in HULL_REGIMES:
        raise ValueError(f"unknown regime {regime!r}; expected one of {tuple(HULL_REGIMES)}")
    spec = HULL_REGIMES[regime]
    files = sorted(p for p in Path(hull_dir).glob("*.iges") if p.stem in HULL_SCALES)
    if not files:
        raise InputError("no hull IGES files", path=Path(hull_dir))
    faces = {p.stem: usable_faces(load_hull(p)) for p in files}
    stems = sorted(faces)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), sorted(HULL_REGIMES).index(regime)]))
    plates: list[LabelledPlate] = []
    for _ in range(max_attempts * n_plates):
        if len(plates) == n_plates:
            break
        hull = stems[len(plates) % len(stems)]
        layout = str(rng.choice(list(layouts)))
        width = rng.uniform(*spec["width"])
        length = width * rng.uniform(*spec["aspect"]) if "aspect" in spec else rng.uniform(*spec["length"])
        spacing = rng.uniform(*spec["spacing"])
        big = [f for f in faces[hull] if f.area_mm2 >= 1.5 * width * length]
        if not big:
            continue
        area = np.array([f.area_mm2 for f in big])
        face = big[int(rng.choice(len(big), p=area / area.sum()))]
        try:
            plate = hull_plate(face, rng, size_mm=(width, length), spacing_mm=spacing,
                               layout=layout, max_tries=10, max_turn_deg=spec["turn"])
        except PlateReconError:
            continue
        lo, hi = spec["points"]
        if not lo <= plate.n <= hi:
            continue
        if girth_turn_deg(plate) < spec.get("min_girth_deg", -1.0):
            continue
        plate.name = f"{regime}-{face.name}-{len(plates):03d}"
        plate.meta["regime"] = regime
        plates.append(plate)
    if len(plates) < n_plates:
        raise PlateReconError(f"only {len(plates)} of {n_plates} {regime} plates could be cut")
    return plates
