"""Step 5 (sizing): the control-point counts ``(nu, nv)`` chosen from the data (issue 10).

The paper's eq. 4 sizes a square net by the number of interior points alone: a plate of
20-50 points gets 4 x 4 or 5 x 5 control points however long, curved or sparse it is. Here
the net size is the one whose surface best PREDICTS points it was not fitted to:

1. candidates: the eq. 4 square and nets scaled to the point spacing ``s`` along each
   direction, ``nu = 3 + c L_u / s``, ``nv = 3 + c L_v / s`` for ``c`` in
   ``SIZE_SCALES`` (so a 8:1 plate gets about 8 times more control points along than
   across), each at most ``max_ctrl`` per direction and ``MAX_UNKNOWNS`` in all;
2. each candidate's score is the leave-one-out prediction error of a linear surrogate
   of the fit: every control point unknown, every point a row at its parameters on the
   eq. 4 fit (the pilot), the surface's minimum-jerk fairing at the weight that minimises
   that same error (``_PenalisedLstsq.loo``: closed form from the hat matrix, one
   generalised eigen-decomposition a size, no refit). Scored are the interior points and
   the boundary points of edges with at least 3 points between their corners: a corner or
   the one point of a short edge left out is an extrapolation that says nothing about the
   net;
3. the candidates are tried from the smallest; after ``PATIENCE`` sizes in a row that do
   not improve the best score the search stops (the score only grows once the net is
   large enough). The best one is taken if it scores ``SIZE_GAIN`` times better than the
   eq. 4 net, else the eq. 4 net is kept.

With more control points than points the fairing carries the shape between the points
(the fit converges to the minimum-jerk interpolant, which does not wiggle); the fairing
weight of the real fit is chosen by ``ReconConfig.fairing_criterion``.

Measured (docs/accuracy.md) and left out: always taking the best-scoring net (on noisy
plates that chose 8 x 4 or 17 x 9 nets where eq. 4's 7 x 7 and 10 x 10 were truer: +5-10 %
true RMS at sigma 2-3 mm); scoring the corners and short-edge points too (their left-out
errors grow with the net and always chose the smallest); a tolerance on the boundary curves
(as many control points as an edge needs to come within ``tau_mm`` of its points: better on
the independent set's S-shaped bow butts and sparse-curved plates, worse on our own sparse,
girth-curved and ordinary hull plates).

Lengths in mm.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from plate_recon.geometry.bspline import DEGREE, clamped_uniform_knots
from plate_recon.geometry.frames import knn

from .fairing import LOO_GRID, PARAMETER_SQUARE, _PenalisedLstsq, surface_fairing_matrix
from .surface import SurfaceFit, _interior_design

#: Multiples of (plate length / point spacing) tried as control-point spans.
SIZE_SCALES = (0.25, 0.5, 0.75, 1.0, 1.5, 2.0)
#: Largest net (nu * nv control points) the search tries (a dense generalised
#: eigen-decomposition of that size costs ~15 ms).
MAX_UNKNOWNS = 200
#: Candidates in a row without a better score after which the search stops.
PATIENCE = 2
#: A net other than the eq. 4 one is taken only when its score is this factor below the
#: eq. 4 net's: on noisy plates the scores of all sizes differ by the noise of the score
#: alone, and there the eq. 4 net measured better; an underfitting eq. 4 net scores 2-100
#: times worse than the best.
SIZE_GAIN = 1.25


@dataclass(frozen=True)
class NetSize:
    """The chosen net size and the scores that chose it.

    Attributes:
        nu, nv: control points along u and v.
        scores: ``((nu, nv, mean squared LOO error mm^2), ...)`` of the candidates tried,
            smallest net first.
    """

    nu: int
    nv: int
    scores: tuple[tuple[int, int, float], ...]


def size_candidates(lengths: tuple[float, float], spacing: float, m_eq4: int, *,
                    max_ctrl: int) -> list[tuple[int, int]]:
    """Candidate nets ``[(nu, nv), ...]``, smallest ``nu * nv`` first (ties by ``nu``).

    Args:
        lengths: the plate's size along u and v, mm.
        spacing: the median distance between neighbouring points, mm.
        m_eq4: the paper's eq. 4 count (always a candidate, as ``(m_eq4, m_eq4)``).
        max_ctrl: most control points per direction.
    """
    lo, hi = DEGREE + 1, max(int(max_ctrl), DEGREE + 1)
    out = {(min(max(m_eq4, lo), hi),) * 2}
    if spacing > 0 and np.isfinite(spacing):
        for c in SIZE_SCALES:
            nu, nv = (int(np.clip(round(3 + c * length / spacing), lo, hi)) for length in lengths)
            out.add((nu, nv))
    cands = [s for s in out if s[0] * s[1] <= MAX_UNKNOWNS] or [min(out, key=lambda s: s[0] * s[1])]
    return sorted(cands, key=lambda s: (s[0] * s[1], s[0]))


def scored_rows(chain_sizes: Sequence[int], n_points: int) -> np.ndarray:
    """``(n_points,)`` bool: the rows of ``SurfaceFit.points`` whose LOO error scores a net:
    the interior points and the inner points of chains with at least 3 of them.

    ``chain_sizes``: the four chains' point counts (both corners included); the fit's
    points are the chains without their last point, in loop order, then the interior.
    """
    rows = np.zeros(n_points, dtype=bool)
    start = 0
    for k in chain_sizes:
        if k - 2 >= 3:
            rows[start + 1:start + k - 1] = True
        start += k - 1
    rows[start:] = True
    return rows


def loo_score(uv: np.ndarray, points: np.ndarray, rows: np.ndarray, nu: int, nv: int) -> float:
    """Mean squared leave-one-out error (mm^2) over ``rows`` of the surrogate fit of
    ``points`` ``(n, 3)`` at parameters ``uv`` ``(n, 2)`` with an ``nu x nv`` net (all
    control points unknown, the four-sided fit's minimum-jerk fairing,
    :data:`.fairing.PARAMETER_SQUARE`, at its best weight on ``LOO_GRID``)."""
    ku, kv = clamped_uniform_knots(nu), clamped_uniform_knots(nv)
    design = _interior_design(uv, ku, kv, nu, nv)[0]
    g = surface_fairing_matrix(nu, nv, lengths=PARAMETER_SQUARE, dense=True)
    problem = _PenalisedLstsq(design, points, g, np.zeros((nu * nv, 3)))
    return float(problem.loo_grid(LOO_GRID)[:, rows].mean(axis=1).min())


def choose_net_size(pilot: SurfaceFit, chain_sizes: Sequence[int],
                    lengths: tuple[float, float], *, max_ctrl: int) -> NetSize:
    """The net size with the smallest leave-one-out error (module docstring).

    Args:
        pilot: a fit at the eq. 4 size (its ``poles`` are ``m x m``); its points and their
            parameters are the surrogate's data.
        chain_sizes: the four boundary chains' point counts (corners included).
        lengths: the plate's size along u and v, mm.
        max_ctrl: most control points per direction.

    Returns:
        NetSize; the pilot's own size when no point can score (e.g. no interior point and
        edges of 1-2 points).
    """
    m = int(pilot.poles.shape[0])
    points = np.asarray(pilot.points, dtype=float)
    rows = scored_rows(chain_sizes, points.shape[0])
    if not rows.any() or points.shape[0] < 2:
        return NetSize(m, int(pilot.poles.shape[1]), ())
    spacing = float(np.median(knn(points, 1)[0][:, 0]))
    # About the mean: the surrogate's solve is translation invariant, its rounding is not.
    centred = points - points.mean(axis=0)
    pilot_size = (m, int(pilot.poles.shape[1]))
    pilot_score = loo_score(pilot.uv, centred, rows, *pilot_size)
    scores: list[tuple[int, int, float]] = []
    best: tuple[int, int, float] | None = None
    worse = 0
    for nu, nv in size_candidates(lengths, spacing, m, max_ctrl=max_ctrl):
        score = pilot_score if (nu, nv) == pilot_size else loo_score(pilot.uv, centred, rows,
                                                                      nu, nv)
        scores.append((nu, nv, score))
        if best is None or score < best[2]:
            best, worse = scores[-1], 0
        else:
            worse += 1
            if worse >= PATIENCE:
                break
    assert best is not None
    if best[2] * SIZE_GAIN >= pilot_score:
        best = (*pilot_size, pilot_score)
    return NetSize(best[0], best[1], tuple(scores))
