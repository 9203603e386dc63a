"""Which side a face's normal points to (issue 12): one rule for every plate, so that adjacent
plates agree, or a point the user names.

A fitted face's normal is its surface's ``Su x Sv`` (the faces are built FORWARD). The
*plate centre* is the foot point of the fitted point nearest to the points' centroid (on the
plate even where the centroid is not, e.g. an L-shaped plate), and its normal ``n`` there,
with ship coordinates ``c`` (mm; ``origin`` added to a fit made about a local origin):

* ``normal_towards = (x, y, z)`` given: ``n . ((x, y, z) - c) > 0``, the normal points
  towards that point (e.g. a point inside the hull for normals pointing inboard);
* default (None), in this order:

  1. a plate whose normal is within ``VERTICAL_DEG`` (10 deg) of vertical (a flat bottom, a
     deck): the normal points down, ``n_z < 0`` (the outside of a bottom);
  2. a plate off the centre plane (``|c_y| > CENTRE_PLANE_MM``) whose normal has a
     transverse part (``|n_y| >= sin 1 deg``): away from the ship's centre plane ``y = 0``,
     ``sign(n_y) = sign(c_y)`` (the outside of the side shell on either side of the ship);
  3. otherwise (a plate on the centre plane, such as a stem or keel plate, or one facing
     straight fore or aft, like a transom): down if ``|n_z| >= sin 1 deg``, else forward
     (``n_x > 0``). Pass ``normal_towards`` for such plates where that is not the side wanted.

Reversing keeps every invariant of the fit: for the four-sided
:class:`~.surface.SurfaceFit` the ``u`` direction of the net is reversed, the points' ``uv``
mapped (``u -> 1 - u``), the distances change sign and the four boundary curves are again
``(v = 0, u = 1, v = 1, u = 0)`` in the new orientation (corner ``i`` of the loop now lies at
``(1 - u, v)`` of its former place; ``points`` keep their order); for a
:class:`~.trimmed.TrimmedSurfaceFit` the same, the pcurves mapped, and the outline is still
counter-clockwise in uv (its curves then run the chains in reverse order, each reversed; holes
stay clockwise).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from plate_recon.geometry.bspline import surface_normals

from .curves import CurveFit
from .surface import SurfaceFit
from .trimmed import TrimmedSurfaceFit

#: A normal within this angle of vertical belongs to a bottom (or deck) plate.
VERTICAL_DEG = 10.0
#: A plate centre closer than this to the centre plane ``y = 0`` is on it (mm).
CENTRE_PLANE_MM = 1.0
#: A normal component below ``sin`` of this angle is treated as none.
TINY_DEG = 1.0


def plate_centre(fit: SurfaceFit | TrimmedSurfaceFit) -> tuple[np.ndarray, np.ndarray]:
    """``(centre (3,), unit normal (3,))`` of a fit in its own coordinates: the foot point of
    the fitted point nearest to the points' centroid and the surface normal ``Su x Sv`` there."""
    pts = np.asarray(fit.points, dtype=float)
    k = int(np.argmin(np.linalg.norm(pts - pts.mean(axis=0), axis=1)))
    uv = np.asarray(fit.uv, dtype=float)[k:k + 1]
    centre = fit.evaluate(uv)[0]
    normal = surface_normals(fit.poles, fit.knots_u, fit.knots_v, uv)[0]
    return centre, normal


def normal_is_wanted(centre: np.ndarray, normal: np.ndarray, *,
                     towards: Sequence[float] | None = None) -> bool:
    """Whether a plate's normal at its centre (ship coordinates, mm) already points to the side
    the rule of the module docstring wants."""
    n, c = np.asarray(normal, float), np.asarray(centre, float)
    if towards is not None:
        return bool(n @ (np.asarray(towards, float) - c) > 0)
    tiny = np.sin(np.radians(TINY_DEG))
    if abs(n[2]) >= np.cos(np.radians(VERTICAL_DEG)):
        return bool(n[2] < 0)
    if abs(c[1]) > CENTRE_PLANE_MM and abs(n[1]) >= tiny:
        return bool(np.sign(n[1]) == np.sign(c[1]))
    if abs(n[2]) >= tiny:
        return bool(n[2] < 0)
    return bool(n[0] > 0)


def _reversed_curve(c: CurveFit) -> CurveFit:
    return replace(c, control_points=c.control_points[::-1].copy(), knots=1.0 - c.knots[::-1],
                   params=1.0 - c.params[::-1])


def reverse_fit(fit: SurfaceFit | TrimmedSurfaceFit) -> SurfaceFit | TrimmedSurfaceFit:
    """The same face with its normal reversed (``u`` reversed; see the module docstring)."""
    uv = np.array(fit.uv, dtype=float)
    uv[:, 0] = 1.0 - uv[:, 0]
    common = dict(poles=fit.poles[::-1].copy(), knots_u=1.0 - fit.knots_u[::-1], uv=uv,
                  distances=-np.asarray(fit.distances))
    if isinstance(fit, TrimmedSurfaceFit):
        outer = tuple(c.mapped_u().reversed() for c in fit.outer[::-1])
        holes = tuple(h.mapped_u().reversed() for h in fit.holes)
        return replace(fit, **common, outer=outer, holes=holes, reversed_u=not fit.reversed_u)
    bottom, right, top, left = fit.curves
    curves = (_reversed_curve(bottom), left, _reversed_curve(top), right)
    return replace(fit, **common, curves=curves)


def orient_fit(fit: SurfaceFit | TrimmedSurfaceFit, *,
               towards: Sequence[float] | None = None,
               origin: Sequence[float] = (0.0, 0.0, 0.0)) -> SurfaceFit | TrimmedSurfaceFit:
    """The fit with its normal on the side the rule of the module docstring wants.

    Args:
        fit: a four-sided or a trimmed fit.
        towards: ``ReconConfig.normal_towards``: a point (x, y, z) in ship coordinates (mm) the
            normal at the plate's centre must point towards; None = the default rule.
        origin: ``(3,)`` mm added to the fit's coordinates to give ship coordinates (the local
            origin of :func:`plate_recon.reconstruct`).

    Returns:
        ``fit`` itself when its normal already points that way, else :func:`reverse_fit`.
    """
    centre, normal = plate_centre(fit)
    ship = centre + np.asarray(origin, dtype=float)
    return fit if normal_is_wanted(ship, normal, towards=towards) else reverse_fit(fit)
