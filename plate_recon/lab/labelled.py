"""The fit of a plate whose boundary is known (a labelled plate): the fit apart from
classification and ordering, for the accuracy benchmark and the truth measures."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from plate_recon.config import DEFAULT_CONFIG, ReconConfig
from plate_recon.errors import FitError
from plate_recon.fitting import SurfaceFit, fit_coons_surface
from plate_recon.fitting.trimmed import TrimmedSurfaceFit, fit_trimmed_surface


def labelled_chains(loop: np.ndarray, corners: np.ndarray) -> list[np.ndarray]:
    """Split a closed boundary loop at its corners (four, or any number >= 3).

    Args:
        loop: ``(k,)`` int point indices in loop order.
        corners: ``(n,)`` int point indices (members of ``loop``) in loop order, ``n >= 3``.

    Returns:
        ``n`` ``(k_i,)`` int arrays, chain ``i`` from ``corners[i]`` to ``corners[i+1]``
        inclusive (as ``BoundaryChains.chains``).

    Raises:
        FitError: fewer than 3 corners, a corner not on the loop, or corners out of loop order.
    """
    loop = np.asarray(loop, dtype=int).reshape(-1)
    corners = np.asarray(corners, dtype=int).reshape(-1)
    if corners.size < 3:
        raise FitError(f"need at least 3 corners, got {corners.size}")
    where = {int(p): i for i, p in enumerate(loop)}
    if any(int(c) not in where for c in corners):
        raise FitError("a corner is not on the boundary loop")
    pos = np.array([where[int(c)] for c in corners])
    steps = np.diff(np.append(pos, pos[0])) % loop.size
    if np.any(steps == 0) or steps.sum() != loop.size:
        raise FitError("the corners are not in loop order")
    twice = np.concatenate([loop, loop])
    return [twice[pos[i]:pos[i] + steps[i] + 1] for i in range(corners.size)]


def fit_labelled(plate, *, config: ReconConfig = DEFAULT_CONFIG) -> SurfaceFit:
    """Fit a plate whose boundary is known: the fit apart from classification and ordering.

    Args:
        plate: anything with ``points`` ``(n, 3)`` float mm, ``loop`` ``(k,)`` int (the
            boundary in loop order) and ``corners`` ``(4,)`` int, e.g. a
            :class:`plate_recon.lab.synthetic.LabelledPlate`; every point not on the loop is
            interior.
        config: fit options, as :func:`fit_coons_surface`.

    Returns:
        SurfaceFit in the plate's coordinates (the fit runs about a whole-mm local origin,
        as :func:`plate_recon.reconstruct` does, and the poles are moved back).

    Raises:
        FitError: no loop or corners, or any error of :func:`fit_coons_surface`.
    """
    if getattr(plate, "loop", None) is None or getattr(plate, "corners", None) is None:
        raise FitError("fit_labelled needs a plate with a boundary loop and corners")
    pts = np.asarray(plate.points, dtype=float).reshape(-1, 3)
    chains = labelled_chains(plate.loop, plate.corners)
    on_loop = np.zeros(len(pts), dtype=bool)
    on_loop[np.concatenate(chains)] = True
    origin = np.round(pts.mean(axis=0), 0)
    local = pts - origin
    fit = fit_coons_surface([local[c] for c in chains], local[~on_loop], config=config)
    curves = tuple(replace(c, control_points=c.control_points + origin) for c in fit.curves)
    return replace(fit, poles=fit.poles + origin, points=fit.points + origin, curves=curves)


def fit_labelled_trimmed(plate, *, config: ReconConfig = DEFAULT_CONFIG) -> TrimmedSurfaceFit:
    """Fit a trimmed face to a plate whose loops are known (any number of corners, holes).

    Args:
        plate: anything with ``points`` ``(n, 3)`` float mm, ``loop`` ``(k,)`` int (the
            outline in loop order), ``corners`` ``(c,)`` int (``c >= 3``, in loop order) and
            ``holes`` (a sequence of ``(h,)`` int rim loops; may be missing or empty), e.g. a
            :class:`plate_recon.lab.outlines.OutlinePlate`; every other point is interior.
        config: fit options, as :func:`plate_recon.fitting.trimmed.fit_trimmed_surface`.

    Returns:
        TrimmedSurfaceFit in the plate's coordinates (fitted about a whole-mm local origin,
        as the pipeline does, then moved back).

    Raises:
        FitError: no loop or corners, or any error of ``fit_trimmed_surface``.
    """
    if getattr(plate, "loop", None) is None or getattr(plate, "corners", None) is None:
        raise FitError("fit_labelled_trimmed needs a plate with an outline loop and corners")
    pts = np.asarray(plate.points, dtype=float).reshape(-1, 3)
    chains = labelled_chains(plate.loop, plate.corners)
    holes = [np.asarray(h, dtype=int) for h in (getattr(plate, "holes", None) or ())]
    on_loop = np.zeros(len(pts), dtype=bool)
    on_loop[np.concatenate(chains + holes)] = True
    origin = np.round(pts.mean(axis=0), 0)
    local = pts - origin
    fit = fit_trimmed_surface([local[c] for c in chains], [local[h] for h in holes],
                              local[~on_loop], config=config)
    return replace(fit, poles=fit.poles + origin, points=fit.points + origin)
