"""Orthogonal projection of points onto a B-spline surface (or onto one of its edges) and
signed point-to-surface distances. Lengths in mm."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from plate_recon.geometry.bspline import surface_derivatives, surface_grid, surface_points

from .surface import SurfaceFit

#: A Newton step that moves the foot point less than this (mm) is the last one.
PROJECT_TOL_MM = 1e-7


def _project(poles: np.ndarray, ku: np.ndarray, kv: np.ndarray, points: np.ndarray,
             uv0: np.ndarray | None = None, *, iterations: int = 30) -> np.ndarray:
    """Parameters of the orthogonal projections of ``points`` ``(n, 3)`` -> ``(n, 2)``.

    Start: ``uv0`` or the nearest point of a grid of surface points (cKDTree). Then a
    vectorised, bound-constrained Newton iteration on ``|S(u,v) - p|^2 / 2`` with the full
    Hessian where it is positive definite, Gauss-Newton elsewhere, a coordinate fixed while
    it sits on a domain edge and the gradient pushes outward, and step halving when the
    distance does not decrease. The derivatives evaluated at an accepted step serve the next
    Newton step (one surface evaluation a round, not two).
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
    d = surface_derivatives(poles, ku, kv, uv)          # kept for every point's current uv
    active = np.ones(n, dtype=bool)
    tiny = 1e-300
    for _ in range(iterations):
        ids = np.nonzero(active)[0]
        if ids.size == 0:
            break
        p = points[ids]
        r = d["S"][ids] - p
        su, sv = d["Su"][ids], d["Sv"][ids]
        grad = np.stack([np.einsum("ij,ij->i", su, r), np.einsum("ij,ij->i", sv, r)], axis=1)
        a = np.einsum("ij,ij->i", su, su)
        b = np.einsum("ij,ij->i", su, sv)
        c = np.einsum("ij,ij->i", sv, sv)
        ha = a + np.einsum("ij,ij->i", d["Suu"][ids], r)
        hb = b + np.einsum("ij,ij->i", d["Suv"][ids], r)
        hc = c + np.einsum("ij,ij->i", d["Svv"][ids], r)
        full_ok = (ha > 0) & (ha * hc - hb * hb > 0)
        ha, hb, hc = np.where(full_ok, ha, a), np.where(full_ok, hb, b), np.where(full_ok, hc, c)
        # Coordinates held on an edge: at 0 with grad > 0 or at 1 with grad < 0.
        cur = uv[ids]
        hold = ((cur <= 0.0) & (grad > 0)) | ((cur >= 1.0) & (grad < 0))
        det = ha * hc - hb * hb
        step = np.empty_like(grad)
        step[:, 0] = -(hc * grad[:, 0] - hb * grad[:, 1]) / np.where(np.abs(det) > tiny, det, 1)
        step[:, 1] = -(ha * grad[:, 1] - hb * grad[:, 0]) / np.where(np.abs(det) > tiny, det, 1)
        only_v = hold[:, 0] & ~hold[:, 1]
        only_u = hold[:, 1] & ~hold[:, 0]
        step[only_v, 0] = 0.0
        step[only_v, 1] = -grad[only_v, 1] / np.where(hc[only_v] > tiny, hc[only_v], 1)
        step[only_u, 1] = 0.0
        step[only_u, 0] = -grad[only_u, 0] / np.where(ha[only_u] > tiny, ha[only_u], 1)
        step[hold[:, 0] & hold[:, 1]] = 0.0
        step = np.clip(cur + np.clip(step, -0.5, 0.5), 0.0, 1.0) - cur
        # A step that moves the foot point less than PROJECT_TOL_MM is the last one: taken
        # without a look at the distance (it would only compare rounding, and start step
        # halving on it). The foot point stays accurate to about the square of it: the
        # leave-one-out check divides the distances of an interpolating fit (1e-9 mm) by
        # 1 - leverage, so a foot point left 1e-7 mm off along the face would show there.
        shift = su * step[:, :1] + sv * step[:, 1:]
        done = np.einsum("ij,ij->i", shift, shift) < PROJECT_TOL_MM ** 2
        if done.any():
            uv[ids[done]] = cur[done] + step[done]
            active[ids[done]] = False
            keep_on = ~done
            ids, p, r, cur, step = ids[keep_on], p[keep_on], r[keep_on], cur[keep_on], step[keep_on]
            if ids.size == 0:
                break
        limit = np.einsum("ij,ij->i", r, r) * (1 + 1e-12) + 1e-24
        new = cur + step
        dn = surface_derivatives(poles, ku, kv, new)
        rn = dn["S"] - p
        worse = np.flatnonzero(np.einsum("ij,ij->i", rn, rn) > limit)
        failed = worse
        if worse.size:
            # Halve the steps that did not decrease the distance, up to 5 times; what still
            # does not decrease keeps its parameters and stops.
            scale = np.ones(ids.size)
            for _halve in range(5):
                scale[failed] *= 0.5
                new[failed] = np.clip(cur[failed] + scale[failed, None] * step[failed], 0.0, 1.0)
                rf = surface_points(poles, ku, kv, new[failed]) - p[failed]
                failed = failed[np.einsum("ij,ij->i", rf, rf) > limit[failed]]
                if not failed.size:
                    break
            new[failed] = cur[failed]
            again = np.setdiff1d(worse, failed)
            if again.size:
                da = surface_derivatives(poles, ku, kv, new[again])
                for key in dn:
                    dn[key][again] = da[key]
        keep = np.ones(ids.size, dtype=bool)
        keep[failed] = False
        for key in d:
            d[key][ids[keep]] = dn[key][keep]
        moved = np.abs(new - cur).max(axis=1)
        uv[ids] = new
        stop = moved < 1e-13
        stop[failed] = True
        active[ids[stop]] = False
    return uv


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
        cur = s[ids]
        step = np.clip(cur + np.clip(-grad / np.where(hess > tiny, hess, 1.0), -0.5, 0.5),
                       0.0, 1.0) - cur
        done = gauss * step ** 2 < PROJECT_TOL_MM ** 2       # the last step, as in _project
        if done.any():
            s[ids[done]] = cur[done] + step[done]
            active[ids[done]] = False
            keep_on = ~done
            ids, cur, step, r = ids[keep_on], cur[keep_on], step[keep_on], r[keep_on]
            if ids.size == 0:
                break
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
