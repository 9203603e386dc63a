"""Step 5e: the joint round that re-solves the boundary rows with the interior
(``config.joint_boundary``)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np
import scipy.sparse

from plate_recon.config import ReconConfig
from plate_recon.errors import FitError
from plate_recon.geometry.bspline import surface_normals, surface_points

from .curves import CurveFit
from .fairing import _solve_spd_banded, curve_fairing_matrix
from .projection import _edge_uv, _project, _project_on_edges, _signed_distances
from .surface import DAMPING_START, SurfaceFit, _interior_design

JOINT_ROUNDS = 1
#: Upper limit of control points per direction in the tolerance-driven mode.


def _joint_fairing(g, lam: float, curve_lams: Sequence[float], nu: int, nv: int):
    """Fairing of the whole net, ``(nu*nv, nu*nv)`` sparse: the surface jerk energy at the
    surface's absolute weight plus, on each boundary row, its curve's jerk energy at the
    weight the curve fit chose (so that the joint rounds smooth an edge at least as much as
    the curve fit did: in the plane of the plate only the boundary points see the edge)."""
    sp = scipy.sparse
    fair = lam * sp.csr_matrix(g)
    index = np.arange(nu * nv).reshape(nu, nv)
    rows = (index[:, 0], index[-1, :], index[:, -1], index[0, :])   # bottom, right, top, left
    for idx, lam_c in zip(rows, curve_lams, strict=True):
        if lam_c > 0:
            gc = sp.coo_matrix(curve_fairing_matrix(idx.size))
            fair = fair + lam_c * sp.csr_matrix((gc.data, (idx[gc.row], idx[gc.col])),
                                                shape=(nu * nv, nu * nv))
    return fair.tocsr()


def _joint_objective(poles: np.ndarray, fair, dist_in: np.ndarray,
                     dist_b: np.ndarray) -> float:
    """``sum d_interior^2 + sum d_edge^2 + q^T F q`` (mm^2) of the joint rounds."""
    q = poles.reshape(-1, 3)
    return float(np.sum(dist_in ** 2) + np.sum(dist_b ** 2) + np.sum(q * (fair @ q)))


def _solve_joint(poles: np.ndarray, ku: np.ndarray, kv: np.ndarray, interior: np.ndarray,
                 uv_in: np.ndarray, normals: np.ndarray, bpts: np.ndarray, uv_b: np.ndarray,
                 fair, damping: float) -> np.ndarray:
    """One joint round: every control point, boundary rows and corners included, unknown.

    Minimises ``sum_interior (n_k . (S(u_k, v_k) - p_k))^2 + sum_boundary |S(e_k) - p_k|^2
    + q^T F q + mu |q - q_current|^2``: the interior points' linearised orthogonal distance
    (foot-point ``normals``), the boundary points' (corners included) full distance at their
    parameters ``uv_b`` ON their edge, the fairing ``fair`` (:func:`_joint_fairing`) and a
    Levenberg-Marquardt damping (keeps the linearisation valid, vanishes at the fixed
    point). The normal rows let the interior points near an edge set its height and slope,
    which a curve fitted to a dozen boundary points alone cannot average; they do not move
    the edge within the plate's plane, where the boundary points pin it. A corner is one
    measured point like the others, so it is weighted, not interpolated: interpolating it
    put its full noise into both edges that meet there.

    Returns:
        ``(nu, nv, 3)`` poles.
    """
    nu, nv, _ = poles.shape
    p = nu * nv
    q = poles.reshape(-1, 3)
    sp = scipy.sparse
    # Unknowns interleaved (3 * control point + coordinate), as in ``_solve_interior``: a
    # point touches 16 control points, so the normal matrix is banded (half-width
    # ~ 3 (3 nv + 3)) however large the net, and a banded Cholesky solves it (a dense
    # 3 p x 3 p Cholesky cost 50 ms a round on an 18 x 18 net).
    m_in = sp.csr_matrix(_interior_design(uv_in, ku, kv, nu, nv)[0])
    m_b = sp.csr_matrix(_interior_design(uv_b, ku, kv, nu, nv)[0])
    # Normal rows n_k^T (M_k x I_3), built from M's non-zeros (16 a row).
    rows = np.repeat(np.arange(m_in.shape[0]), np.diff(m_in.indptr))
    gn = sp.csr_matrix(((m_in.data[:, None] * normals[rows]).reshape(-1),
                        (3 * m_in.indices[:, None] + np.arange(3)).reshape(-1),
                        3 * m_in.indptr), shape=(m_in.shape[0], 3 * p))
    btb = (m_b.T @ m_b).tocsr()
    gtg = (gn.T @ gn).tocsr()
    mu = damping * (float(gtg.diagonal().sum()) + 3.0 * float(btb.diagonal().sum())) / (3 * p)
    lhs = gtg + sp.kron(btb + fair + mu * sp.identity(p), sp.identity(3))
    b = gn.T @ np.einsum("ij,ij->i", normals, interior) + (m_b.T @ bpts + mu * q).reshape(-1)
    x = _solve_spd_banded(lhs, b).reshape(p, 3)
    if not np.all(np.isfinite(x)):
        raise FitError("the joint least-squares system of the boundary rounds is singular")
    return x.reshape(nu, nv, 3)


def _boundary_edges(chains: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Edge of each boundary point of ``SurfaceFit.points`` (chain ``i`` without its last
    point lies on edge ``i``) ``(K,)`` int, and the mask ``(K,)`` of the non-corners."""
    edge = np.concatenate([np.full(len(c) - 1, i) for i, c in enumerate(chains)])
    keep = np.ones(edge.size, dtype=bool)
    keep[np.cumsum([0] + [len(c) - 1 for c in chains[:-1]])] = False
    return edge, keep


def _curves_of(poles: np.ndarray, ku: np.ndarray, kv: np.ndarray, edge: np.ndarray,
               s: np.ndarray) -> tuple[CurveFit, CurveFit, CurveFit, CurveFit]:
    """The four boundary iso-curves of a net (bottom, right, top, left) with the edge
    parameters ``s`` of their chains' points (corners 0 and 1 added, ascending along the
    curve)."""
    out = []
    for i, (ctrl, knots) in enumerate(((poles[:, 0], ku), (poles[-1, :], kv),
                                       (poles[:, -1], ku), (poles[0, :], kv))):
        t = s[edge == i]
        t = t if i < 2 else t[::-1]                    # chains 2, 3 run against the curve
        out.append(CurveFit(control_points=np.array(ctrl), knots=knots,
                            params=np.concatenate([[0.0], t, [1.0]])))
    return tuple(out)  # type: ignore[return-value]


def _joint_rounds(best: SurfaceFit, chains: Sequence[np.ndarray], interior: np.ndarray,
                  g, lam: float, curve_lams: Sequence[float], config: ReconConfig,
                  history: list[float]) -> SurfaceFit:
    """Joint rounds after the paper's fixed-boundary ones (``config.joint_boundary``).

    The boundary rows become unknowns too (:func:`_solve_joint`); boundary points keep
    their parameters on their own edge (projected onto it before and after every round;
    corners at the patch corners), interior points theirs on the surface (re-projected).
    A round that does not lower the joint objective (:func:`_joint_objective`) is
    rejected (damping x 10; two in a row stop); ``JOINT_ROUNDS`` accepted rounds, or one
    gaining less than ``config.fit_min_gain``, end the loop (measured: a second round
    changes the true-surface errors by < 1 %). The face stays bounded by its four
    boundary iso-curves (the new boundary rows).
    """
    ku, kv = best.knots_u, best.knots_v
    n_b = best.n_boundary
    pts = best.points
    edge_all, keep = _boundary_edges(chains)
    edge, bpts = edge_all[keep], np.vstack([pts[:n_b][keep], pts[:n_b][~keep]])
    corner_uv = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    uv_all_b = best.uv[:n_b]
    nu, nv, _ = best.poles.shape
    fair = _joint_fairing(g, lam, curve_lams, nu, nv)

    def edge_state(poles, s):
        s = _project_on_edges(poles, ku, kv, bpts[:edge.size], edge, s)
        uv_b = np.vstack([_edge_uv(edge, s), corner_uv])
        d_b = np.linalg.norm(surface_points(poles, ku, kv, uv_b) - bpts, axis=1)
        return s, uv_b, d_b

    poles = best.poles
    uv_in, d_in = best.uv[n_b:], best.distances[n_b:]     # already projected on best
    s, uv_b, d_b = edge_state(poles, np.where(edge % 2 == 0, uv_all_b[keep, 0],
                                              uv_all_b[keep, 1]))
    objective = _joint_objective(poles, fair, d_in, d_b)
    damping, rejected, accepted = DAMPING_START, 0, 0
    while accepted < JOINT_ROUNDS and rejected < 2:
        normals = surface_normals(poles, ku, kv, uv_in)
        new = _solve_joint(poles, ku, kv, interior, uv_in, normals, bpts, uv_b, fair,
                           damping)
        new_uv_in = _project(new, ku, kv, interior, uv_in, iterations=10)
        new_d_in = _signed_distances(new, ku, kv, interior, new_uv_in)
        new_s, new_uv_b, new_d_b = edge_state(new, s)
        new_obj = _joint_objective(new, fair, new_d_in, new_d_b)
        if new_obj >= objective:
            damping *= 10.0
            rejected += 1
            continue
        gain = (objective - new_obj) / max(objective, 1e-300)
        poles, uv_in, s, uv_b, objective = new, new_uv_in, new_s, new_uv_b, new_obj
        rejected, accepted = 0, accepted + 1
        damping = max(damping / 10.0, 1e-9)
        if gain < config.fit_min_gain:
            break
    if not accepted:
        return best
    # Reported errors as for the fixed-boundary fit: every point's orthogonal distance.
    s_all = np.where(edge_all % 2 == 0, uv_all_b[:, 0], uv_all_b[:, 1])
    s_all[keep] = s
    uv_b = _project(poles, ku, kv, pts[:n_b], _edge_uv(edge_all, s_all))
    uv = np.vstack([uv_b, uv_in])
    dist = _signed_distances(poles, ku, kv, pts, uv)
    history.append(float(np.sqrt(np.mean(dist ** 2))))
    return replace(best, poles=poles, uv=uv, distances=dist,
                   iterations=best.iterations + accepted,
                   curves=_curves_of(poles, ku, kv, edge, s))
