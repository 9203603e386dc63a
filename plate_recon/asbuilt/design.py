"""The design: a STEP / IGES file of one plate face or a shell of many, read once, and each face
turned into a fast distance structure.

A :class:`DesignFace` holds

* its surface as a non-rational B-spline of equal degrees on [0, 1]^2 (``surface``): OCCT
  converts, segments to the face's parameter box and elevates the degrees; evaluation is then
  the vectorised numpy one of :mod:`plate_recon.geometry.bspline`, and foot points a
  Gauss-Newton search (:meth:`DesignFace.project`);
* a dense sample of the face (the parameter grid, trimmed to the face) in a KD-tree, which
  gives every Newton search its start;
* its outer wire (``outline``): dense samples of its edges, with the curve tangent and the face
  normal at each, in a KD-tree, and its corners (the wire vertices where the outline turns);
* its area (OCCT) and the sign of its normal (a reversed face points the other way).

Everything is in mm, at the design's coordinates.
"""

from __future__ import annotations

import os
import re
from collections import OrderedDict
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from ..errors import DesignError, ExportError
from ..fitting.surface import patch_area
from ..geometry.bspline import basis_matrices, surface_grid
from ..geometry.frames import principal_frame

__all__ = ["DESIGN_SUFFIXES", "Design", "DesignFace", "Outline", "Projection", "check_units",
           "read_design"]

DESIGN_SUFFIXES = (".step", ".stp", ".igs", ".iges")
#: IGES global section, parameter 14 (units flag) -> unit; flag 3 names the unit in
#: parameter 15 (IGES 5.3, section 2.2.4.3).
IGES_UNIT_FLAGS = {1: "in", 2: "mm", 4: "ft", 5: "mi", 6: "m", 7: "km", 8: "mil", 9: "um",
                   10: "cm", 11: "uin"}
IGES_UNIT_NAMES = {"IN": "in", "INCH": "in", "MM": "mm", "FT": "ft", "MI": "mi", "M": "m",
                   "KM": "km", "MIL": "mil", "UM": "um", "CM": "cm", "UIN": "uin"}
#: Relative tolerance of the approximation of a rational or non-B-spline surface (x its size).
APPROX_REL_TOL = 1e-7
#: Samples of each edge's curve on the face, before the dense uv interpolation (a straight
#: curve in uv needs few: they only measure its length in space).
EDGE_PCURVE_SAMPLES = 257
EDGE_LINE_SAMPLES = 33
#: A wire vertex is a corner of the outline when the outline turns there by more than this.
CORNER_TURN_DEG = 20.0
#: Foot points are searched until they move less than this (mm), in at most FOOT_ROUNDS.
FOOT_TOL_MM = 1e-6
FOOT_ROUNDS = 12
#: Designs kept read in one process (a batch compares many plates with few designs).
DESIGN_CACHE_SIZE = 8


# ----------------------------------------------------------------------------------- units


def _iges_global_params(text: str) -> list[str]:
    """Parameters of an IGES global section (Hollerith strings decoded)."""
    lines = text.splitlines()
    glob = "".join(line[:72] for line in lines if len(line) >= 73 and line[72] == "G")
    if not glob:
        raise DesignError("no IGES global section")
    delim, end = ",", ";"
    if glob.startswith("1H"):
        delim = glob[2]
    params: list[str] = []
    i, n = 0, len(glob)
    while i < n:
        m = re.match(r"\s*(\d+)H", glob[i:])
        if m:  # Hollerith: count H characters
            count = int(m.group(1))
            start = i + m.end()
            params.append(glob[start:start + count])
            i = start + count
        else:
            j = i
            while j < n and glob[j] not in (delim, end):
                j += 1
            params.append(glob[i:j].strip())
            i = j
        if i < n and glob[i] == end:
            break
        if i < n and glob[i] == delim:
            i += 1
            if len(params) == 2 and params[0] == delim:
                end = params[1] or end
    return params


def check_units(path: Path) -> str:
    """The length unit a design file declares; DesignError when it declares none OCCT knows.

    STEP: a ``LENGTH_UNIT`` entity (OCCT converts what it declares). IGES: the units flag of
    the global section (parameter 14, and the name in parameter 15 when the flag is 3).

    Raises:
        DesignError: unreadable file, or no / an unknown length unit (the file and the problem
            named): a design in unknown units would give deviations scaled by an unknown factor.
    """
    try:
        head = path.read_bytes()
    except OSError as exc:
        raise DesignError(f"{path}: cannot read the design: {exc.strerror or exc}") from None
    text = head.decode("latin-1")
    kind = _kind(path, text)
    if kind == "step":
        match = re.search(r"SI_UNIT\s*\(\s*([.A-Z$]*)\s*,\s*\.METRE\.\s*\)", text)
        if "LENGTH_UNIT" not in text:
            raise DesignError(f"{path}: the STEP file declares no length unit (no LENGTH_UNIT): "
                              "its coordinates could be in any unit")
        if match:
            prefix = match.group(1).strip(".").lower()
            return {"milli": "mm", "centi": "cm", "": "m", "$": "m", "kilo": "km",
                    "micro": "um"}.get(prefix, "m")
        named = re.search(r"CONVERSION_BASED_UNIT\s*\(\s*'([^']*)'", text)
        # a conversion-based unit (inch, foot, ...): OCCT converts it
        return named.group(1).strip().lower() if named else "declared"
    try:
        params = _iges_global_params(text)
        flag = int(float(params[13]))
    except (DesignError, IndexError, ValueError):
        raise DesignError(f"{path}: the IGES global section has no readable units flag "
                          "(parameter 14): its coordinates could be in any unit") from None
    if flag == 3:
        name = params[14].strip().upper() if len(params) > 14 else ""
        if name not in IGES_UNIT_NAMES:
            raise DesignError(f"{path}: unknown IGES unit {name!r} (units flag 3): "
                              f"use one of {', '.join(sorted(IGES_UNIT_NAMES))}")
        return IGES_UNIT_NAMES[name]
    if flag not in IGES_UNIT_FLAGS:
        raise DesignError(f"{path}: unknown IGES units flag {flag} (1-11 are defined)")
    return IGES_UNIT_FLAGS[flag]


def _kind(path: Path, text: str) -> str:
    ext = path.suffix.lower()
    if ext in (".stp", ".step", ".p21") or text.startswith("ISO-10303-21"):
        return "step"
    if ext in (".igs", ".iges") or (len(text) >= 73 and text[72:73] == "S"):
        return "iges"
    raise DesignError(f"{path}: not a STEP or IGES file (use {', '.join(DESIGN_SUFFIXES)})")


# --------------------------------------------------------------------------------- surface


@dataclass(frozen=True)
class DesignSurface:
    """A face's surface as a numpy B-spline on [0, 1]^2 (the shape of a ``SurfaceFit``).

    Attributes:
        poles: ``(nu, nv, 3) float`` mm.
        knots_u, knots_v: full clamped knot vectors on [0, 1].
        degree: the same in u and v.
        sign: +1 when the face's normal is ``Su x Sv``, -1 for a reversed face.
    """

    poles: np.ndarray
    knots_u: np.ndarray
    knots_v: np.ndarray
    degree: int
    sign: float


def _bspline_of(face, uv_box: tuple[float, float, float, float], where: str):
    """The face's surface as a Geom_BSplineSurface restricted to ``uv_box``, non-rational and of
    equal degrees (an exact conversion where possible, else a 1e-7-relative approximation)."""
    from OCP.BRep import BRep_Tool
    from OCP.Geom import Geom_BSplineSurface, Geom_RectangularTrimmedSurface
    from OCP.GeomAbs import GeomAbs_Shape
    from OCP.GeomConvert import GeomConvert, GeomConvert_ApproxSurface

    u0, u1, v0, v1 = uv_box
    surface = BRep_Tool.Surface_s(face)
    try:
        if isinstance(surface, Geom_BSplineSurface):
            bs = surface.Copy()
            if bs.IsUPeriodic():
                bs.SetUNotPeriodic()
            if bs.IsVPeriodic():
                bs.SetVNotPeriodic()
            bu0, bu1, bv0, bv1 = bs.Bounds()
            if u0 > bu0 + 1e-12 or u1 < bu1 - 1e-12 or v0 > bv0 + 1e-12 or v1 < bv1 - 1e-12:
                bs.Segment(max(u0, bu0), min(u1, bu1), max(v0, bv0), min(v1, bv1))
        else:
            trimmed = Geom_RectangularTrimmedSurface(surface, u0, u1, v0, v1)
            bs = GeomConvert.SurfaceToBSplineSurface_s(trimmed)
        if bs.IsURational() or bs.IsVRational():
            p0, p1 = bs.Value(*bs.Bounds()[::2]), bs.Value(bs.Bounds()[1], bs.Bounds()[3])
            size = max(p0.Distance(p1), 1.0)
            approx = GeomConvert_ApproxSurface(bs, APPROX_REL_TOL * size, GeomAbs_Shape.GeomAbs_C2,
                                               GeomAbs_Shape.GeomAbs_C2, 9, 9, 200, 0)
            if not (approx.IsDone() and approx.HasResult()):
                raise DesignError(f"{where}: the rational surface could not be approximated "
                                  "by a B-spline")
            bs = approx.Surface()
        degree = max(bs.UDegree(), bs.VDegree())
        if bs.UDegree() != degree or bs.VDegree() != degree:
            bs.IncreaseDegree(degree, degree)
    except DesignError:
        raise
    except Exception as exc:  # OCCT raises Standard_Failure subclasses
        raise DesignError(f"{where}: its {type(surface).__name__} cannot be converted to a "
                          f"B-spline ({exc})") from None
    return bs


def _numpy_surface(bs, sign: float) -> DesignSurface:
    nu, nv = bs.NbUPoles(), bs.NbVPoles()
    poles = np.empty((nu, nv, 3))
    for i in range(1, nu + 1):
        for j in range(1, nv + 1):
            p = bs.Pole(i, j)
            poles[i - 1, j - 1] = (p.X(), p.Y(), p.Z())

    def unit(seq) -> np.ndarray:
        k = np.array([seq.Value(i) for i in range(seq.Lower(), seq.Upper() + 1)])
        return (k - k[0]) / (k[-1] - k[0])

    return DesignSurface(poles=poles, knots_u=unit(bs.UKnotSequence()),
                         knots_v=unit(bs.VKnotSequence()), degree=int(bs.UDegree()), sign=sign)


@dataclass(frozen=True)
class Projection:
    """Foot points of points on a design face.

    Attributes:
        uv: ``(n, 2)`` parameters on [0, 1]^2 (the face's box).
        foot: ``(n, 3)`` the closest surface points, mm.
        normal: ``(n, 3)`` unit face normals there (the face's orientation).
        height: ``(n,)`` signed distance along that normal, mm (positive on its side).
    """

    uv: np.ndarray
    foot: np.ndarray
    normal: np.ndarray
    height: np.ndarray


@dataclass(frozen=True)
class Outline:
    """The outer wire of a design face, densely sampled, in wire order (a closed loop).

    Attributes:
        points: ``(m, 3)`` samples, mm (the first is not repeated at the end).
        tangents: ``(m, 3)`` unit tangents along the loop.
        normals: ``(m, 3)`` unit face normals at the samples.
        corners: ``(c, 3)`` the corners in loop order (the wire vertices where the outline
            turns by more than CORNER_TURN_DEG; four on an ordinary plate), or None (fewer
            than three).
        corner_index: ``(c,)`` their sample indices, or None.
        length_mm: the loop's length.
        tree: KD-tree of ``points``.
    """

    points: np.ndarray
    tangents: np.ndarray
    normals: np.ndarray
    corners: np.ndarray | None
    corner_index: np.ndarray | None
    length_mm: float
    tree: cKDTree

    def nearest(self, q: np.ndarray) -> np.ndarray:
        """Index ``(k,)`` of the nearest sample of every point ``q`` ``(k, 3)``."""
        return self.tree.query(np.asarray(q, dtype=float).reshape(-1, 3))[1]

    def foot(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Closest points of the outline polyline to ``q`` ``(k, 3)``: ``(foot (k, 3), unit
        tangent (k, 3), unit face normal (k, 3))``, exact on the two segments beside the
        nearest sample, so the foot moves continuously with the point. Where the foot is a
        polyline vertex (a corner), ``q - foot`` has a part along the tangent too."""
        q = np.asarray(q, dtype=float).reshape(-1, 3)
        m = len(self.points)
        j = self.nearest(q)
        best_foot = best_tan = best_nrm = None
        best_d = None
        for a_idx, b_idx in (((j - 1) % m, j), (j, (j + 1) % m)):
            a, b = self.points[a_idx], self.points[b_idx]
            ab = b - a
            ab2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
            s = np.clip(np.einsum("ij,ij->i", q - a, ab) / ab2, 0.0, 1.0)
            foot = a + s[:, None] * ab
            nrm = (1 - s)[:, None] * self.normals[a_idx] + s[:, None] * self.normals[b_idx]
            d = np.einsum("ij,ij->i", q - foot, q - foot)
            tan = ab / np.sqrt(ab2)[:, None]
            if best_d is None:
                best_foot, best_tan, best_nrm, best_d = foot, tan, nrm, d
            else:
                take = d < best_d
                best_foot = np.where(take[:, None], foot, best_foot)
                best_tan = np.where(take[:, None], tan, best_tan)
                best_nrm = np.where(take[:, None], nrm, best_nrm)
                best_d = np.where(take, d, best_d)
        best_nrm /= np.maximum(np.linalg.norm(best_nrm, axis=1, keepdims=True), 1e-300)
        return best_foot, best_tan, best_nrm


class DesignFace:
    """One face of a design file and its distance structures (built on first use).

    Args:
        face: the ``TopoDS_Face`` (mm).
        index: its position in the file (0-based).
        path: the file (for messages).
        samples: samples per direction of the face's parameter grid.
        outline_spacing_mm: spacing of the outline samples.
    """

    def __init__(self, face, index: int, path: Path, *, samples: int = 61,
                 outline_spacing_mm: float = 10.0) -> None:
        self.face = face
        self.index = int(index)
        self.path = Path(path)
        self.samples = int(samples)
        self.outline_spacing_mm = float(outline_spacing_mm)

    @property
    def where(self) -> str:
        return f"{self.path}, face {self.index}"

    @cached_property
    def uv_box(self) -> tuple[float, float, float, float]:
        from OCP.BRepTools import BRepTools

        u0, u1, v0, v1 = BRepTools.UVBounds_s(self.face)
        if not (np.isfinite([u0, u1, v0, v1]).all() and u1 > u0 and v1 > v0):
            raise DesignError(f"{self.where}: the face has no bounded parameter range")
        return float(u0), float(u1), float(v0), float(v1)

    @cached_property
    def surface(self) -> DesignSurface:
        from OCP.TopAbs import TopAbs_REVERSED

        sign = -1.0 if self.face.Orientation() == TopAbs_REVERSED else 1.0
        return _numpy_surface(_bspline_of(self.face, self.uv_box, self.where), sign)

    def to_unit_uv(self, uv: np.ndarray) -> np.ndarray:
        """The face's own parameters ``(k, 2)`` -> [0, 1]^2 of :attr:`surface`."""
        u0, u1, v0, v1 = self.uv_box
        return (np.asarray(uv, dtype=float) - [u0, v0]) / [u1 - u0, v1 - v0]

    def evaluate(self, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points ``(k, 3)`` and unit normals ``(k, 3)`` (the face's orientation) at unit uv."""
        point, su, sv = self._first_derivatives(np.asarray(uv, dtype=float).reshape(-1, 2))
        n = np.cross(su, sv)
        length = np.linalg.norm(n, axis=1, keepdims=True)
        n = self.surface.sign * np.divide(n, length, out=np.zeros_like(n), where=length > 0)
        return point, n

    @cached_property
    def _sample(self) -> tuple[np.ndarray, np.ndarray, cKDTree]:
        s = self.surface
        g = np.linspace(0.0, 1.0, self.samples)
        xyz = surface_grid(s.poles, s.knots_u, s.knots_v, g, g, degree=s.degree).reshape(-1, 3)
        uv = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
        inside = np.ones(len(uv), bool) if self.natural else self._inside(uv)
        if inside.sum() < 4:
            raise DesignError(f"{self.where}: the face is empty (no sample inside its outline)")
        return xyz[inside], uv[inside], cKDTree(xyz[inside])

    def _inside(self, uv: np.ndarray) -> np.ndarray:
        """``(k,) bool``: unit-uv samples inside (or on) the trimmed face."""
        from OCP.gp import gp_Pnt2d
        from OCP.IntTools import IntTools_FClass2d
        from OCP.TopAbs import TopAbs_OUT

        u0, u1, v0, v1 = self.uv_box
        cls = IntTools_FClass2d(self.face, 1e-9 * max(u1 - u0, v1 - v0))
        own = uv * [u1 - u0, v1 - v0] + [u0, v0]
        return np.array([cls.Perform(gp_Pnt2d(float(u), float(v))) != TopAbs_OUT
                         for u, v in own.tolist()])

    @property
    def sample_points(self) -> np.ndarray:
        """``(k, 3)`` the face's sample points (parameter grid inside the face), mm."""
        return self._sample[0]

    @cached_property
    def principal_axes(self) -> tuple[np.ndarray, np.ndarray]:
        """Centroid ``(3,)`` and principal axes ``(3, 3)`` (rows, right-handed) of the samples."""
        centroid, axes, _ = principal_frame(self.sample_points)
        return centroid, np.vstack([axes[0], axes[1], np.cross(axes[0], axes[1])])

    def nearest_sample(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance ``(k,)`` mm and unit uv ``(k, 2)`` of the nearest sample to each point."""
        xyz, uv, tree = self._sample
        dist, idx = tree.query(np.asarray(q, dtype=float).reshape(-1, 3))
        return dist, uv[idx]

    def project(self, q: np.ndarray, uv0: np.ndarray | None = None) -> Projection:
        """Foot points of ``q`` ``(k, 3)`` on the face, from ``uv0`` or the nearest sample.

        Gauss-Newton on ``|S(u, v) - q|^2`` (first derivatives only), the parameters clamped to
        the face's box. On a plate (curvature radius metres, points millimetres off the face,
        a start within one sample cell) each round shrinks the error by about distance x
        curvature, so two or three rounds reach ``FOOT_TOL_MM``; the general bounded Newton
        of :mod:`plate_recon.fitting.projection` (for any fit, from a coarse grid) needs
        five times the work here.
        """
        q = np.asarray(q, dtype=float).reshape(-1, 3)
        uv = (self.nearest_sample(q)[1] if uv0 is None
              else np.clip(np.asarray(uv0, dtype=float), 0.0, 1.0)).copy()
        todo = np.arange(len(q))
        for _ in range(FOOT_ROUNDS):
            s, su, sv = self._first_derivatives(uv[todo])
            r = q[todo] - s
            a, b, c = (np.einsum("ij,ij->i", x, y) for x, y in ((su, su), (su, sv), (sv, sv)))
            gu, gv = np.einsum("ij,ij->i", su, r), np.einsum("ij,ij->i", sv, r)
            det = a * c - b * b
            ok = det > 0
            det = np.where(ok, det, 1.0)
            step = np.where(ok[:, None], np.column_stack([(c * gu - b * gv) / det,
                                                          (a * gv - b * gu) / det]), 0.0)
            new = np.clip(uv[todo] + step, 0.0, 1.0)
            moved = np.abs(new - uv[todo]) * np.sqrt(np.column_stack([a, c]))  # ~ mm
            uv[todo] = new
            todo = todo[moved.max(axis=1) > FOOT_TOL_MM]
            if todo.size == 0:
                break
        foot, normal = self.evaluate(uv)
        height = np.einsum("ij,ij->i", q - foot, normal)
        return Projection(uv=uv, foot=foot, normal=normal, height=height)

    def _first_derivatives(self, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``S, Su, Sv`` ``(k, 3)`` at unit uv ``(k, 2)``."""
        s = self.surface
        bu = basis_matrices(uv[:, 0], s.knots_u, degree=s.degree, derivatives=1)
        bv = basis_matrices(uv[:, 1], s.knots_v, degree=s.degree, derivatives=1)
        nu, nv, _ = s.poles.shape
        flat = s.poles.reshape(nu, nv * 3)
        c0 = (bu[0] @ flat).reshape(-1, nv, 3)
        c1 = (bu[1] @ flat).reshape(-1, nv, 3)
        return (np.einsum("njk,nj->nk", c0, bv[0]), np.einsum("njk,nj->nk", c1, bv[0]),
                np.einsum("njk,nj->nk", c0, bv[1]))

    @cached_property
    def natural(self) -> bool:
        """True when the outer wire runs along the edges of the parameter box (the face is
        its whole surface, untrimmed): then no sample needs an inside test."""
        uv, _ = self._wire_uv
        on_edge = np.min(np.abs(np.column_stack([uv, 1.0 - uv])), axis=1) < 1e-9
        return bool(on_edge.all())

    @cached_property
    def area_mm2(self) -> float:
        if self.natural:
            return patch_area(self.surface)
        from OCP.BRepGProp import BRepGProp
        from OCP.GProp import GProp_GProps

        props = GProp_GProps()
        BRepGProp.SurfaceProperties_s(self.face, props)
        return float(props.Mass())

    @cached_property
    def outline(self) -> Outline:
        uv, vertex_at = self._wire_uv
        xyz, normals = self.evaluate(uv)
        seg = np.linalg.norm(np.diff(np.vstack([xyz, xyz[:1]]), axis=0), axis=1)
        length = float(seg.sum())
        if not length > 0:
            raise DesignError(f"{self.where}: the face's outline has no length")
        # Resample to the wanted spacing by arc length (uv interpolated, then evaluated).
        m = max(64, int(np.ceil(length / self.outline_spacing_mm)))
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        s = np.linspace(0.0, length, m, endpoint=False)
        closed = np.vstack([uv, uv[:1]])
        uv_d = np.column_stack([np.interp(s, cum, closed[:, 0]), np.interp(s, cum, closed[:, 1])])
        vertex_s = cum[vertex_at]
        vertex_idx = np.clip(np.searchsorted(s, vertex_s - 1e-9), 0, m - 1)
        uv_d[vertex_idx] = uv[vertex_at]  # the vertices themselves are samples
        pts, normals = self.evaluate(uv_d)
        length = float(np.linalg.norm(pts - np.roll(pts, 1, axis=0), axis=1).sum())
        tangents = np.roll(pts, -1, axis=0) - np.roll(pts, 1, axis=0)
        tangents /= np.maximum(np.linalg.norm(tangents, axis=1, keepdims=True), 1e-300)
        corner_index = _corner_samples(pts, vertex_idx, self.outline_spacing_mm)
        return Outline(points=pts, tangents=tangents, normals=normals,
                       corners=None if corner_index is None else pts[corner_index],
                       corner_index=corner_index, length_mm=length, tree=cKDTree(pts))

    @cached_property
    def _wire_uv(self) -> tuple[np.ndarray, np.ndarray]:
        """The outer wire in unit uv, edge after edge in wire order ``(k, 2)``, and the sample
        index where each (non-degenerate) edge starts."""
        from OCP.BRep import BRep_Tool
        from OCP.BRepAdaptor import BRepAdaptor_Curve2d
        from OCP.BRepTools import BRepTools, BRepTools_WireExplorer
        from OCP.GeomAbs import GeomAbs_CurveType
        from OCP.TopAbs import TopAbs_REVERSED

        wire = BRepTools.OuterWire_s(self.face)
        if wire.IsNull():
            raise DesignError(f"{self.where}: the face has no outer wire")
        parts: list[np.ndarray] = []
        explorer = BRepTools_WireExplorer(wire, self.face)
        while explorer.More():
            edge = explorer.Current()
            if not BRep_Tool.Degenerated_s(edge):
                try:
                    curve = BRepAdaptor_Curve2d(edge, self.face)
                except Exception as exc:  # noqa: BLE001 - OCCT: no curve on the face
                    raise DesignError(f"{self.where}: an edge has no curve on the face "
                                      f"({exc})") from None
                count = (EDGE_LINE_SAMPLES if curve.GetType() == GeomAbs_CurveType.GeomAbs_Line
                         else EDGE_PCURVE_SAMPLES)
                t = np.linspace(curve.FirstParameter(), curve.LastParameter(), count)
                if edge.Orientation() == TopAbs_REVERSED:
                    t = t[::-1]
                pts = np.array([(p.X(), p.Y()) for p in (curve.Value(float(x)) for x in t)])
                parts.append(self.to_unit_uv(pts[:-1]))  # the next edge starts at the end
            explorer.Next()
        if not parts:
            raise DesignError(f"{self.where}: the face's outer wire has no edge")
        starts = np.cumsum([0] + [len(p) for p in parts[:-1]])
        return np.clip(np.vstack(parts), 0.0, 1.0), starts


def _corner_samples(pts: np.ndarray, vertex_idx: np.ndarray, spacing: float) -> np.ndarray | None:
    """The wire vertices where the outline turns by more than CORNER_TURN_DEG, in loop order
    (None: fewer than three). A vertex where two edges meet smoothly is no corner."""
    vertex_idx = np.unique(vertex_idx)
    m = len(pts)
    step = max(1, int(round(50.0 / spacing)))  # compare directions 50 mm either side
    before = pts[vertex_idx] - pts[(vertex_idx - step) % m]
    after = pts[(vertex_idx + step) % m] - pts[vertex_idx]
    cos = np.einsum("ij,ij->i", before, after) / np.maximum(
        np.linalg.norm(before, axis=1) * np.linalg.norm(after, axis=1), 1e-300)
    turning = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    corners = vertex_idx[turning > CORNER_TURN_DEG]
    return corners if len(corners) >= 3 else None


class Design:
    """A design file: its faces, in file order.

    Args:
        path: STEP or IGES file.
        faces: its ``TopoDS_Face`` list (``cad_export.read_faces``).
        units: the length unit it declares.
    """

    def __init__(self, path: Path, faces: list, *, units: str, samples: int = 61,
                 outline_spacing_mm: float = 10.0) -> None:
        self.path = Path(path)
        self.units = units
        self.faces = [DesignFace(f, i, self.path, samples=samples,
                                 outline_spacing_mm=outline_spacing_mm)
                      for i, f in enumerate(faces)]

    def __len__(self) -> int:
        return len(self.faces)

    def face(self, index: int) -> DesignFace:
        if not 0 <= index < len(self.faces):
            raise DesignError(f"{self.path}: no face {index}; the file has {len(self.faces)} "
                              f"face{'s' if len(self.faces) != 1 else ''} (0-{len(self.faces) - 1})")
        return self.faces[index]

    def median_distances(self, q: np.ndarray) -> np.ndarray:
        """``(faces,)`` median distance (mm) of the points ``q`` to each face's samples."""
        return np.array([float(np.median(f.nearest_sample(q)[0])) for f in self.faces])


_CACHE: OrderedDict[tuple, Design] = OrderedDict()


def read_design(path: str | os.PathLike, *, samples: int = 61,
                outline_spacing_mm: float = 10.0) -> Design:
    """Read a design file (STEP or IGES, coordinates in mm), cached per process by path,
    modification time and size.

    Raises:
        DesignError: no such file, not STEP/IGES, unknown units, unreadable, or no face;
            the message names the file.
    """
    src = Path(path)
    if not src.is_file():
        raise DesignError(f"{src}: no such design file")
    stat = src.stat()
    key = (str(src.resolve()), stat.st_mtime_ns, stat.st_size, samples, outline_spacing_mm)
    if key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    units = check_units(src)
    from cad_export import read_faces

    try:
        faces = read_faces(src)
    except ExportError as exc:
        message = str(exc)
        if str(src) not in message:
            message = f"{src}: {message}"
        raise DesignError(message) from None
    design = Design(src, faces, units=units, samples=samples, outline_spacing_mm=outline_spacing_mm)
    _CACHE[key] = design
    while len(_CACHE) > DESIGN_CACHE_SIZE:
        _CACHE.popitem(last=False)
    return design
