"""Design / as-built pairs with a known forming error, for judging :func:`plate_recon.compare`
(issue 13). Separate code from the comparison: OCCT evaluates the design here, the truth is
computed by plain least squares, and nothing of :mod:`plate_recon.asbuilt` is used.

A pair is

* a design face: a bicubic B-spline face (natural bounds, 4 edges) fitted to a plate-sized
  patch, either analytic (:func:`plate_recon.lab.synthetic.realistic_plate`'s surfaces: bowed,
  concave and sheared outlines, hull-like double curvature, the Wigley hull) or cut from a
  real hull (:func:`plate_recon.lab.hulls.hull_dataset`'s patches, full scale);
* the formed plate: every measured point is the design point at its parameters moved along
  the design normal by the forming error ``e(s, t) = A f(s, t) / max |f|``, ``f`` a random
  sum of ``sin(a pi s) sin(b pi t)`` (a, b in 1..3, a bulge always among them), so the error
  vanishes at the plate's edges and its largest size is ``A`` (1-8 mm);
* measured: isotropic normal noise (sigma 0.2 mm), then, for about half the plates, a rigid
  misplacement: "near" (1-4 deg about a random axis through the plate, up to 300 mm) or
  "far" (20-180 deg, 1-10 m);
* the truth: the forming error at every point (what ``boundary`` registration should give),
  the error left by an ideal best fit of the noise-free formed points (what ``best-fit``
  should give), and the misplacement (its inverse is the transform ``compare`` should find).

Lengths in mm.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import PlateReconError
from ..geometry.bspline import basis_matrices, clamped_uniform_knots
from .synthetic import (
    LAYOUTS,
    N_POINTS,
    LabelledPlate,
    SurfaceFn,
    _mid_lengths,
    _pick_spacing,
    measure,
    write_plate,
)

__all__ = [
    "FORMED_DEV_SEED",
    "FORMED_HELDOUT_SEED",
    "FormedPair",
    "design_poles",
    "formed_dataset",
    "formed_pair",
    "read_truth",
]

#: Seed to tune on; the held-out seed is for the benchmark's table only.
FORMED_DEV_SEED = 1313
FORMED_HELDOUT_SEED = 13_2025_0613
NOISE_MM = 0.2
AMPLITUDE_MM = (1.0, 8.0)
NEAR_ROTATION_DEG = (1.0, 4.0)
NEAR_SHIFT_MM = 300.0
FAR_ROTATION_DEG = (20.0, 180.0)
FAR_SHIFT_MM = (1000.0, 10000.0)
#: Shares of the placements: in place, near, far.
PLACEMENT_SHARES = (0.5, 0.35, 0.15)
#: The analytic kinds (surfaces of realistic_plate) and the layout their points get.
ANALYTIC_KINDS = ("curved-edge", "concave-edge", "uneven", "line-by-line", "near-edge", "long-thin",
                  "hull-like")
LAYOUT_OF = {"uneven": "uneven", "line-by-line": "lines", "near-edge": "near-edge"}
HULL_LAYOUTS = ("grid", "grid", "lines", "uneven", "near-edge")
#: Target point counts of the densely measured pairs (a grid of about this many points).
LARGE_POINTS = (280.0, 430.0)
#: Relative singular value below which a best fit does not move the plate (the square root of
#: the eigenvalue ratio 1e-3 that ``CompareConfig.free_ratio`` uses; docs/compare.md).
BESTFIT_RCOND = 1e-3 ** 0.5
#: Control points per direction of a design face, and the samples it is fitted to.
DESIGN_POLES = 12
DESIGN_SAMPLES = 41


@dataclass
class FormedPair:
    """One design face and the formed plate measured from it.

    Attributes:
        name: file-name safe.
        source: "analytic:<kind>" or "hull:<hull>-f<face>".
        design_face: the design ``TopoDS_Face`` (B-spline, mm, normal ``Su x Sv``).
        poles: ``(12, 12, 3)`` its control net (clamped uniform cubic knots), mm.
        points: ``(n, 3)`` the measured points (formed, noisy, misplaced), mm.
        labels: ``(n,) int8`` true labels (0 interior, 1 boundary, 2 corner).
        uv: ``(n, 2)`` design parameters of every point.
        forming_error: ``(n,)`` the true forming error at every point along the design
            normal, mm (edge-referenced: the truth for ``align="boundary"``).
        bestfit_error: ``(n,)`` what is left of it after an ideal point-to-plane best fit of
            the noise-free formed points (the truth for ``align="best-fit"``).
        placement: ``(4, 4)`` the misplacement applied to the formed points; the transform a
            registration should find is its inverse.
        placement_kind: "in place", "near" or "far".
        amplitude_mm: largest |forming error| over the plate (A).
        noise_mm: sigma of the measuring noise.
    """

    name: str
    source: str
    design_face: object
    poles: np.ndarray
    points: np.ndarray
    labels: np.ndarray
    uv: np.ndarray
    forming_error: np.ndarray
    bestfit_error: np.ndarray
    placement: np.ndarray
    placement_kind: str
    amplitude_mm: float
    noise_mm: float
    meta: dict = field(default_factory=dict)

    @property
    def true_transform(self) -> np.ndarray:
        """``(4, 4)`` the registration that undoes the misplacement."""
        return np.linalg.inv(self.placement)

    def write(self, folder: str | os.PathLike) -> tuple[Path, Path, Path]:
        """``folder/<name>.csv`` (points, x,y,z,label), ``<name>.step`` (the design) and
        ``<name>.truth.json``; returns the three paths."""
        from cad_export import write_step

        from ..io import write_text_atomic

        out = Path(folder)
        points = write_plate(LabelledPlate(self.name, "formed", self.points, self.labels),
                             out / f"{self.name}.csv", decimals=5)
        design = write_step(self.design_face, out / f"{self.name}.step")
        truth = {"name": self.name, "source": self.source, "placement_kind": self.placement_kind,
                 "amplitude_mm": self.amplitude_mm, "noise_mm": self.noise_mm,
                 "placement": self.placement.tolist(),
                 "forming_error_mm": self.forming_error.round(6).tolist(),
                 "bestfit_error_mm": self.bestfit_error.round(6).tolist()}
        return points, design, write_text_atomic(out / f"{self.name}.truth.json", json.dumps(truth))


def read_truth(path: str | os.PathLike) -> dict:
    """A ``<name>.truth.json`` written by :meth:`FormedPair.write` (arrays as numpy)."""
    truth = json.loads(Path(path).read_text(encoding="utf-8"))
    for key in ("placement", "forming_error_mm", "bestfit_error_mm"):
        truth[key] = np.asarray(truth[key], dtype=float)
    return truth


# ------------------------------------------------------------------------------ design face


def design_poles(surface: SurfaceFn, *, n_poles: int = DESIGN_POLES,
                 samples: int = DESIGN_SAMPLES) -> np.ndarray:
    """Control net ``(n_poles, n_poles, 3)`` of the clamped uniform bicubic B-spline that fits
    ``surface`` (uv on [0, 1]^2 -> mm) at a ``samples x samples`` grid by least squares."""
    g = np.linspace(0.0, 1.0, samples)
    uu, vv = np.meshgrid(g, g, indexing="ij")
    xyz = np.asarray(surface(np.stack([uu.ravel(), vv.ravel()], 1)), dtype=float)
    knots = clamped_uniform_knots(n_poles)
    b = basis_matrices(g, knots)[0]                              # (samples, n_poles)
    pinv = np.linalg.pinv(b)
    grid = xyz.reshape(samples, samples, 3)
    return np.einsum("ia,abk,jb->ijk", pinv, grid, pinv)


def _occ_face(poles: np.ndarray):
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
    from OCP.BRepCheck import BRepCheck_Analyzer

    from .hulls import bspline_surface

    surface = bspline_surface(poles)
    maker = BRepBuilderAPI_MakeFace(surface, 1e-6)
    if not maker.IsDone():
        raise PlateReconError("the design face could not be built")
    face = maker.Face()
    if not BRepCheck_Analyzer(face).IsValid():
        raise PlateReconError("the design face is not valid")
    return surface, face


def _occ_evaluate(surface, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """OCCT points ``(m, 3)`` and unit normals ``Su x Sv`` ``(m, 3)`` at uv ``(m, 2)``."""
    from OCP.gp import gp_Pnt, gp_Vec

    uv = np.asarray(uv, dtype=float).reshape(-1, 2)
    pts, nrm = np.empty((len(uv), 3)), np.empty((len(uv), 3))
    p, du, dv = gp_Pnt(), gp_Vec(), gp_Vec()
    for i, (u, v) in enumerate(uv.tolist()):
        surface.D1(u, v, p, du, dv)
        pts[i] = (p.X(), p.Y(), p.Z())
        n = du.Crossed(dv)
        nrm[i] = (n.X(), n.Y(), n.Z())
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    return pts, nrm


# ------------------------------------------------------------------------------ forming error


def _forming_field(rng: np.random.Generator, amplitude: float):
    """e(uv (m, 2)) -> (m,) mm: zero on the edges of [0, 1]^2, largest |e| = ``amplitude``."""
    modes = [(1, 1)] + [tuple(int(k) for k in rng.integers(1, 4, 2)) for _ in range(2)]
    coef = np.concatenate([[rng.uniform(0.6, 1.0) * rng.choice([-1.0, 1.0])],
                           rng.normal(0.0, 0.5, 2)])

    def raw(uv: np.ndarray) -> np.ndarray:
        s, t = uv[:, 0], uv[:, 1]
        return sum(c * np.sin(a * np.pi * s) * np.sin(b * np.pi * t) for c, (a, b) in zip(coef, modes))

    g = np.linspace(0.0, 1.0, 201)
    peak = float(np.max(np.abs(raw(np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)))))

    def field_(uv: np.ndarray) -> np.ndarray:
        return amplitude * raw(np.asarray(uv, dtype=float).reshape(-1, 2)) / peak

    return field_, {"modes": modes, "coefficients": coef.tolist()}


def _bestfit_residual(points: np.ndarray, normals: np.ndarray, error: np.ndarray) -> np.ndarray:
    """Forming error left after the least-squares rigid motion of the noise-free formed points
    onto the design (point to plane, linearised: the error is mm, the plate metres).

    The best fit moves the plate only in the directions the surface determines: rotations are
    scaled by the plate's RMS radius (so all six directions are in mm) and singular values
    below ``BESTFIT_RCOND`` x the largest are dropped (truncated SVD). A flat plate cannot
    see a slide or a turn within its plane, a cylinder a slide along its girth; a fit that
    used their faint traces would slide the plate by metres to absorb millimetres of error.
    """
    c = points.mean(axis=0)
    lever = float(np.sqrt(np.mean(np.sum((points - c) ** 2, axis=1))))
    jac = np.hstack([np.cross(points - c, normals) / lever, normals])
    theta = np.linalg.lstsq(jac, error, rcond=BESTFIT_RCOND)[0]
    return error - jac @ theta


def _misplacement(rng: np.random.Generator, kind: str, centre: np.ndarray) -> np.ndarray:
    if kind == "in place":
        return np.eye(4)
    lo, hi = NEAR_ROTATION_DEG if kind == "near" else FAR_ROTATION_DEG
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = np.radians(rng.uniform(lo, hi))
    kx = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    rot = np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    shift = (rng.uniform(0.0, NEAR_SHIFT_MM) if kind == "near" else rng.uniform(*FAR_SHIFT_MM))
    m = np.eye(4)
    m[:3, :3] = rot
    m[:3, 3] = centre - rot @ centre + shift * direction
    return m


# ------------------------------------------------------------------------------------ pairs


def formed_pair(surface: SurfaceFn, rng: np.random.Generator, *, name: str, source: str,
                layout: str = "grid", amplitude_mm: float | None = None,
                noise_mm: float = NOISE_MM, placement_kind: str | None = None,
                spacing_mm: float | None = None) -> FormedPair:
    """One pair from a plate-sized patch ``surface`` (uv on [0, 1]^2 -> mm, its edges the
    plate's outline).

    Args:
        surface: the patch the design face is fitted to.
        rng: random generator (same state -> same pair).
        name, source: labels of the pair.
        layout: one of :data:`plate_recon.lab.synthetic.LAYOUTS`.
        amplitude_mm: largest forming error; None draws it in 1-8 mm.
        noise_mm: measuring noise sigma.
        placement_kind: "in place", "near", "far"; None draws it (shares 50/35/15 %).
        spacing_mm: point spacing; None picks one giving 70-500 points.
    """
    if layout not in LAYOUTS:
        raise ValueError(f"unknown layout {layout!r}; expected one of {tuple(LAYOUTS)}")
    poles = design_poles(surface)
    occ_surface, face = _occ_face(poles)

    def design(uv: np.ndarray) -> np.ndarray:
        return _occ_evaluate(occ_surface, uv)[0]

    amplitude = float(rng.uniform(*AMPLITUDE_MM)) if amplitude_mm is None else float(amplitude_mm)
    error_field, field_meta = _forming_field(rng, amplitude)
    if spacing_mm is None:
        lu, lv = _mid_lengths(design)
        density = {"uneven": 0.8, "lines": 1.5}.get(layout, 1.05)
        spacing_mm = _pick_spacing(rng, lu, lv, density=density)
    lay = LAYOUTS[layout](design, rng, spacing_mm=spacing_mm)
    # Measure the design itself (no noise) to get labels and parameters in a shuffled order,
    # then form and disturb the points from those parameters.
    plate = measure(design, lay, rng, name=name, kind="formed", noise_mm=0.0, shuffle=True)
    foot, normal = _occ_evaluate(occ_surface, plate.uv)
    error = error_field(plate.uv)
    formed = foot + error[:, None] * normal
    noisy = formed + rng.normal(0.0, noise_mm, formed.shape) if noise_mm > 0 else formed
    if placement_kind is None:
        placement_kind = str(rng.choice(["in place", "near", "far"], p=PLACEMENT_SHARES))
    placement = _misplacement(rng, placement_kind, formed.mean(axis=0))
    measured = noisy @ placement[:3, :3].T + placement[:3, 3]
    return FormedPair(
        name=name, source=source, design_face=face, poles=poles, points=measured,
        labels=plate.labels, uv=plate.uv, forming_error=error,
        bestfit_error=_bestfit_residual(formed, normal, error), placement=placement,
        placement_kind=placement_kind, amplitude_mm=amplitude, noise_mm=float(noise_mm),
        meta=dict(field_meta, layout=layout, spacing_mm=float(spacing_mm)),
    )


def formed_dataset(seed: int, *, n_analytic: int, n_hull: int = 0,
                   hull_dir: str | os.PathLike | None = None, n_large: int = 0) -> list[FormedPair]:
    """``n_analytic`` pairs on analytic patches (the kinds of :data:`ANALYTIC_KINDS` in turn),
    ``n_hull`` on patches cut from the hulls in ``hull_dir`` (full scale) and ``n_large``
    analytic pairs measured densely (about 300-500 points: the large end of a plate's measurement),
    reproducible.

    Pair i draws from its own child of ``SeedSequence(seed)``; names are
    ``"{kind}-{i:03d}"`` / ``"hull-{i:03d}"`` / ``"large-{i:03d}"``. Analytic plates outside
    70-500 points are drawn again.
    """
    from .synthetic import realistic_plate

    seeds = np.random.SeedSequence(int(seed)).spawn(4)
    pairs: list[FormedPair] = []
    for i, child in enumerate(seeds[0].spawn(n_analytic)):
        rng = np.random.default_rng(child)
        kind = ANALYTIC_KINDS[i % len(ANALYTIC_KINDS)]
        for _ in range(20):
            patch = realistic_plate(rng, kind=kind)
            pair = formed_pair(patch.surface, rng, name=f"{kind}-{i:03d}", source=f"analytic:{kind}",
                               layout=LAYOUT_OF.get(kind, "grid"))
            if N_POINTS[0] <= len(pair.points) <= N_POINTS[1]:
                break
        pairs.append(pair)
    if n_hull:
        if hull_dir is None:
            raise PlateReconError("hull pairs need hull_dir (../shared/hulls)")
        from .hulls import hull_dataset

        hull_seed = int(seeds[1].generate_state(1)[0])
        patches = hull_dataset(hull_dir, n_plates=n_hull, seed=hull_seed)
        for i, (patch, child) in enumerate(zip(patches, seeds[2].spawn(n_hull))):
            rng = np.random.default_rng(child)
            layout = HULL_LAYOUTS[i % len(HULL_LAYOUTS)]
            pair = formed_pair(patch.surface, rng, name=f"hull-{i:03d}",
                               source=f"hull:{patch.name.rsplit('-', 1)[0]}", layout=layout)
            pairs.append(pair)
    for i, child in enumerate(seeds[3].spawn(n_large)):
        rng = np.random.default_rng(child)
        kind = ANALYTIC_KINDS[i % len(ANALYTIC_KINDS)]
        patch = realistic_plate(rng, kind=kind)
        lu, lv = _mid_lengths(patch.surface)
        spacing = float(np.sqrt(lu * lv / rng.uniform(*LARGE_POINTS)))
        pairs.append(formed_pair(patch.surface, rng, name=f"large-{i:03d}",
                                 source=f"analytic:{kind}", layout="grid", spacing_mm=spacing))
    return pairs

