"""Orthogonal projection of points onto a B-spline surface (or onto one of its edges) and
signed point-to-surface distances. Lengths in mm."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from plate_recon.geometry.bspline import surface_derivatives, surface_grid, surface_points

from .surface import SurfaceFit


def _project(poles: np.ndarray, ku: np.ndarray, kv: np.ndarray, points: np.ndarray,
             uv0: np.ndarray | None = None, *, iterations: int = 30) -> np.ndarray:
    """Parameters of the orthogonal projections of ``points`` ``(n, 3)`` -> ``(n, 2)``.

    Start: ``uv0`` or the nearest point of a grid of surface points (cKDTree). Then a
    vectorised, bound-constrained Newton iteration on ``|S(u,v) - p|^2 / 2`` with the full
    Hessian where it is positive definite, Gauss-Newton elsewhere, a coordinate fixed while
    it sits on a domain edge and the gradient pushes outward, and step halving when the
    distance does not decrease.
    """
    n = points.shape[0]
    if n == 0:
        return np.zeros((0, 2))
    if uv0 is None:
        g = max(2 * max(poles.shape[0], poles.shape[1]) + 1, 21)
        grid = np.linspace(0.0, 1.0, g)
        guv = np.stack(np.meshgrid(grid, grid, indexing="ij"), axis=-1).reshape(-1, 2)
        gxyz = surface_grid(poles, ku, kv, grid, grid).reshape(-1, 3)
        _, idx = cKDTree(gxyz).query(points)
        uv = guv[idx]
    else:
        uv = np.clip(np.asarray(uv0, dtype=float).copy(), 0.0, 1.0)
    active = np.ones(n, dtype=bool)
    for _ in range(iterations):
        ids = np.nonzero(active)[0]
        if ids.size == 0:
            break
        d = surface_derivatives(poles, ku, kv, uv[ids])
        r = d["S"] - points[ids]
        su, sv = d["Su"], d["Sv"]
        grad = np.stack([np.einsum("ij,ij->i", su, r), np.einsum("ij,ij->i", sv, r)], axis=1)
        a = np.einsum("ij,ij->i", su, su)
        b = np.einsum("ij,ij->i", su, sv)
        c = np.einsum("ij,ij->i", sv, sv)
        ha = a + np.einsum("ij,ij->i", d["Suu"], r)
        hb = b + np.einsum("ij,ij->i", d["Suv"], r)
        hc = c + np.einsum("ij,ij->i", d["Svv"], r)
        full_ok = (ha > 0) & (ha * hc - hb * hb > 0)
        ha, hb, hc = np.where(full_ok, ha, a), np.where(full_ok, hb, b), np.where(full_ok, hc, c)
        # Coordinates held on an edge: at 0 with grad > 0 or at 1 with grad < 0.
        cur = uv[ids]
        hold = ((cur <= 0.0) & (grad > 0)) | ((cur >= 1.0) & (grad < 0))
        det = ha * hc - hb * hb
        tiny = 1e-300
        step = np.empty_like(grad)
        step[:, 0] = -(hc * grad[:, 0] - hb * grad[:, 1]) / np.where(np.abs(det) > tiny, det, 1)
        step[:, 1] = -(ha * grad[:, 1] - hb * grad[:, 0]) / np.where(np.abs(det) > tiny, det, 1)
        only_v = hold[:, 0] & ~hold[:, 1]
        only_u = hold[:, 1] & ~hold[:, 0]
        step[only_v, 0] = 0.0
        step[only_v, 1] = -grad[only_v, 1] / np.where(hc[only_v] > tiny, hc[only_v], 1)
        step[only_u, 1] = 0.0
        step[only_u, 0] = -grad[only_u, 0] / np.where(ha[only_u] > tiny, ha[only_u], 1)
        both = hold[:, 0] & hold[:, 1]
        step[both] = 0.0
        step = np.clip(step, -0.5, 0.5)
        f0 = np.einsum("ij,ij->i", r, r)
        scale = np.ones(ids.size)
        new = np.clip(cur + step, 0.0, 1.0)
        for _halve in range(6):
            rn = surface_points(poles, ku, kv, new) - points[ids]
            worse = np.einsum("ij,ij->i", rn, rn) > f0 * (1 + 1e-12) + 1e-24
            if not worse.any():
                break
            scale[worse] *= 0.5
            new[worse] = np.clip(cur[worse] + scale[worse, None] * step[worse], 0.0, 1.0)
        worse_final = np.einsum("ij,ij->i", rn, rn) > f0 * (1 + 1e-12) + 1e-24
        new[worse_final] = cur[worse_final]
        moved = np.abs(new - cur).max(axis=1)
        uv[ids] = new
        active[ids[(moved < 1e-13) | worse_final]] = False
    return uv


def _unit_normals(poles: np.ndarray, ku: np.ndarray, kv: np.ndarray,
                  uv: np.ndarray) -> np.ndarray:
    """Unit normals ``Su x Sv`` ``(n, 3)`` (zero where the surface is degenerate)."""
    d = surface_derivatives(poles, ku, kv, uv)
    n = np.cross(d["Su"], d["Sv"])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, length, out=np.zeros_like(n), where=length > 0)


def _signed_distances(poles: np.ndarray, ku: np.ndarray, kv: np.ndarray,
                      points: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Signed distances ``(n,)`` mm: ``|p - S(uv)|`` with the sign of ``(p - S) . (Su x Sv)``."""
    if points.shape[0] == 0:
        return np.zeros(0)
    d = surface_derivatives(poles, ku, kv, uv)
    r = points - d["S"]
    normal = np.cross(d["Su"], d["Sv"])
    side = np.einsum("ij,ij->i", r, normal)
    return np.where(side < 0, -1.0, 1.0) * np.linalg.norm(r, axis=1)


def surface_distances(fit: SurfaceFit, points: np.ndarray, *,
                      uv0: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Orthogonal point-to-surface distances.

    Args:
        fit: a SurfaceFit (anything with ``poles``, ``knots_u``, ``knots_v``).
        points: ``(n, 3)`` float mm.
        uv0: optional ``(n, 2)`` start parameters (default: grid search).

    Returns:
        ``(distances (n,) signed mm, uv (n, 2))``; the sign is that of the surface normal
        ``Su x Sv``. Points whose closest surface point is on the patch edge get the
        distance to that edge point.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    uv = _project(fit.poles, fit.knots_u, fit.knots_v, pts, uv0)
    return _signed_distances(fit.poles, fit.knots_u, fit.knots_v, pts, uv), uv


def _edge_uv(edge: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Surface parameters ``(n, 2)`` of parameter ``s`` ``(n,)`` along edge ``edge`` ``(n,)``
    (0: ``v = 0``, 1: ``u = 1``, 2: ``v = 1``, 3: ``u = 0``; ``s`` is ``u`` on edges 0 and 2,
    ``v`` on 1 and 3)."""
    along_u = edge % 2 == 0
    uv = np.empty((s.size, 2))
    uv[:, 0] = np.where(along_u, s, np.where(edge == 1, 1.0, 0.0))
    uv[:, 1] = np.where(along_u, np.where(edge == 0, 0.0, 1.0), s)
    return uv


def _project_on_edges(poles: np.ndarray, ku: np.ndarray, kv: np.ndarray, points: np.ndarray,
                      edge: np.ndarray, s0: np.ndarray, *, iterations: int = 20) -> np.ndarray:
    """Parameters ``(n,)`` in [0, 1] of the closest points of each point's own boundary
    iso-curve (``edge`` as :func:`_edge_uv`): a vectorised 1-D Newton iteration from ``s0``
    with step halving, the parameter clamped to the curve."""
    s = np.clip(np.asarray(s0, dtype=float).copy(), 0.0, 1.0)
    along_u = edge % 2 == 0
    active = np.ones(s.size, dtype=bool)
    tiny = 1e-300
    for _ in range(iterations):
        ids = np.nonzero(active)[0]
        if ids.size == 0:
            break
        d = surface_derivatives(poles, ku, kv, _edge_uv(edge[ids], s[ids]))
        au = along_u[ids, None]
        tan, curv = np.where(au, d["Su"], d["Sv"]), np.where(au, d["Suu"], d["Svv"])
        r = d["S"] - points[ids]
        grad = np.einsum("ij,ij->i", tan, r)
        gauss = np.einsum("ij,ij->i", tan, tan)
        hess = gauss + np.einsum("ij,ij->i", curv, r)
        hess = np.where(hess > 0, hess, gauss)
        step = np.clip(-grad / np.where(hess > tiny, hess, 1.0), -0.5, 0.5)
        cur = s[ids]
        f0 = np.einsum("ij,ij->i", r, r)
        scale = np.ones(ids.size)
        new = np.clip(cur + step, 0.0, 1.0)
        for _halve in range(6):
            rn = surface_points(poles, ku, kv, _edge_uv(edge[ids], new)) - points[ids]
            worse = np.einsum("ij,ij->i", rn, rn) > f0 * (1 + 1e-12) + 1e-24
            if not worse.any():
                break
            scale[worse] *= 0.5
            new[worse] = np.clip(cur[worse] + scale[worse] * step[worse], 0.0, 1.0)
        new[worse] = cur[worse]
        s[ids] = new
        active[ids[(np.abs(new - cur) < 1e-13) | worse]] = False
    return s
