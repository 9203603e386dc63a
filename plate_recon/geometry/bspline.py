"""Vectorised numpy B-spline basis functions and curve/surface evaluation.

Everything here is dense: the plates need at most a few dozen control points per direction,
so an ``(n, n_ctrl)`` basis matrix is small and lets every evaluation be one matrix product.
Parameters live on [0, 1]; lengths (control points, evaluated points) are in mm.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

DEGREE = 3


def clamped_uniform_knots(n_ctrl: int, *, degree: int = DEGREE) -> np.ndarray:
    """Clamped uniform knot vector on [0, 1].

    Args:
        n_ctrl: number of control points, at least ``degree + 1``.
        degree: polynomial degree.

    Returns:
        ``(n_ctrl + degree + 1,)`` float: ``degree + 1`` zeros, uniform interior knots,
        ``degree + 1`` ones.
    """
    if n_ctrl < degree + 1:
        raise ValueError(f"need at least {degree + 1} control points for degree {degree}, "
                         f"got {n_ctrl}")
    n_inner = n_ctrl - degree - 1
    inner = np.linspace(0.0, 1.0, n_inner + 2)[1:-1]
    return np.concatenate([np.zeros(degree + 1), inner, np.ones(degree + 1)])


def greville_abscissae(knots: np.ndarray, *, degree: int = DEGREE) -> np.ndarray:
    """Greville abscissae (knot averages), ``(n_ctrl,)`` float.

    A B-spline whose control points are ``f(greville)`` for a linear ``f`` reproduces ``f``
    exactly, which is what makes the Coons control net exact on bilinear patches.
    """
    knots = np.asarray(knots, dtype=float)
    n_ctrl = knots.size - degree - 1
    idx = np.arange(n_ctrl)[:, None] + np.arange(1, degree + 1)[None, :]
    return knots[idx].mean(axis=1)


#: From this many parameters on, :func:`basis_matrices` evaluates only the functions non-zero
#: on each span (measured: slower below about 100 parameters, 2.7 x faster at 500).
LOCAL_BASIS_MIN = 100


def basis_matrices(t: np.ndarray, knots: np.ndarray, *, degree: int = DEGREE,
                   derivatives: int = 0) -> np.ndarray:
    """Dense B-spline basis values and derivatives at parameters ``t``.

    Cox-de Boor recursion run on whole arrays (all parameters, all functions at once);
    derivatives use ``N'_{i,p} = p (N_{i,p-1} / (t_{i+p} - t_i) - N_{i+1,p-1} /
    (t_{i+p+1} - t_{i+1}))`` applied recursively, with 0/0 taken as 0.

    Args:
        t: ``(n,)`` float parameters, clipped to ``[knots[0], knots[-1]]``.
        knots: ``(n_ctrl + degree + 1,)`` non-decreasing knot vector.
        degree: polynomial degree.
        derivatives: highest derivative order wanted (0, 1 or 2 ... up to ``degree``).

    Returns:
        ``(derivatives + 1, n, n_ctrl)`` float; ``[k]`` is the k-th derivative.
    """
    t = np.clip(np.asarray(t, dtype=float).reshape(-1), knots[0], knots[-1])
    knots = np.asarray(knots, dtype=float)
    n_spans = knots.size - 1
    # Degree 0: the half-open span [k_i, k_{i+1}) holds t; t == end goes to the last
    # non-empty span so that the curve end is evaluated (and is not 0).
    last = int(np.nonzero(knots[1:] > knots[:-1])[0][-1])
    span = np.searchsorted(knots, t, side="right") - 1
    span = np.minimum(span, last)
    n_ctrl = n_spans - degree
    if t.size >= LOCAL_BASIS_MIN and degree >= 1 and span.min() >= degree and span.max() < n_ctrl:
        # Only degree + 1 functions are non-zero on a span: evaluate those (The NURBS Book,
        # A2.3, on all parameters at once) and place them; the dense recursion below does the
        # same arithmetic on every function, which is cheaper for a few parameters (fewer
        # array operations) and serves knot vectors that are not clamped.
        local = _span_basis(t, span, knots, degree, derivatives)
        out = np.zeros((derivatives + 1, t.size, n_ctrl))
        cols = span[:, None] - degree + np.arange(degree + 1)
        rows = np.arange(t.size)[:, None]
        for k in range(derivatives + 1):
            out[k, rows, cols] = local[k].T
        return out
    levels = [np.zeros((t.size, n_spans))]
    levels[0][np.arange(t.size), span] = 1.0
    inv_left, inv_right = _inverse_differences(knots.tobytes(), degree)
    for p in range(1, degree + 1):
        prev = levels[-1]
        n_fun = n_spans - p
        left = (t[:, None] - knots[None, :n_fun]) * inv_left[p] * prev[:, :n_fun]
        right = ((knots[None, p + 1:p + 1 + n_fun] - t[:, None]) * inv_right[p]
                 * prev[:, 1:n_fun + 1])
        levels.append(left + right)
    out = [levels[degree]]
    ders = levels
    for k in range(1, derivatives + 1):
        # k-th derivative of degree p from the (k-1)-th derivative of degree p-1:
        # ders[p] holds the current derivative order for each degree p >= k.
        new: list = [None] * (degree + 1)
        for p in range(k, degree + 1):
            prev = ders[p - 1]
            n_fun = n_spans - p
            new[p] = p * (prev[:, :n_fun] * inv_left[p] - prev[:, 1:n_fun + 1] * inv_right[p])
        ders = new
        out.append(ders[degree])
    return np.stack(out)


def _span_basis(t: np.ndarray, span: np.ndarray, knots: np.ndarray, p: int, nd: int) -> np.ndarray:
    """``(nd + 1, p + 1, n)``: the ``p + 1`` basis functions non-zero on each parameter's span
    (``N_{span-p..span, p}``) and their derivatives up to order ``nd`` (``nd`` above ``p`` are
    zero), vectorised over the parameters. Every division is by a knot difference that holds
    the span, so positive."""
    n = t.size
    left = np.empty((p + 1, n))
    right = np.empty((p + 1, n))
    ndu = np.empty((p + 1, p + 1, n))
    ndu[0, 0] = 1.0
    for j in range(1, p + 1):
        left[j] = t - knots[span + 1 - j]
        right[j] = knots[span + j] - t
        saved = np.zeros(n)
        for r in range(j):
            ndu[j, r] = right[r + 1] + left[j - r]
            temp = ndu[r, j - 1] / ndu[j, r]
            ndu[r, j] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        ndu[j, j] = saved
    ders = np.zeros((nd + 1, p + 1, n))
    ders[0] = ndu[:, p]
    a = np.zeros((2, p + 1, n))
    for r in range(p + 1):
        s1, s2 = 0, 1
        a[0, 0] = 1.0
        for k in range(1, min(nd, p) + 1):
            d = np.zeros(n)
            rk, pk = r - k, p - k
            if r >= k:
                a[s2, 0] = a[s1, 0] / ndu[pk + 1, rk]
                d = a[s2, 0] * ndu[rk, pk]
            j1 = 1 if rk >= -1 else -rk
            j2 = k - 1 if r - 1 <= pk else p - r
            for j in range(j1, j2 + 1):
                a[s2, j] = (a[s1, j] - a[s1, j - 1]) / ndu[pk + 1, rk + j]
                d = d + a[s2, j] * ndu[rk + j, pk]
            if r <= pk:
                a[s2, k] = -a[s1, k - 1] / ndu[pk + 1, r]
                d = d + a[s2, k] * ndu[r, pk]
            ders[k, r] = d
            s1, s2 = s2, s1
    factor = float(p)
    for k in range(1, min(nd, p) + 1):
        ders[k] *= factor
        factor *= p - k
    return ders


@lru_cache(maxsize=64)
def _inverse_differences(knot_bytes: bytes, degree: int) -> tuple[list, list]:
    """Reciprocal knot differences ``1/(t_{i+p} - t_i)``, ``1/(t_{i+p+1} - t_{i+1})`` for
    each degree ``p``, 0 where the difference is 0 (the B-spline convention 0/0 = 0).

    Cached by knot vector: the fits evaluate the same few knot vectors many times.
    """
    knots = np.frombuffer(knot_bytes, dtype=float)
    n_spans = knots.size - 1
    inv_left: list = [None]
    inv_right: list = [None]
    for p in range(1, degree + 1):
        n_fun = n_spans - p
        for out, den in ((inv_left, knots[p:p + n_fun] - knots[:n_fun]),
                         (inv_right, knots[p + 1:p + 1 + n_fun] - knots[1:1 + n_fun])):
            inv = np.zeros_like(den)
            nz = den != 0.0
            inv[nz] = 1.0 / den[nz]
            inv.setflags(write=False)
            out.append(inv)
    return inv_left, inv_right


def curve_points(control_points: np.ndarray, knots: np.ndarray, t: np.ndarray, *,
                 degree: int = DEGREE, derivatives: int = 0) -> np.ndarray:
    """Points (and derivatives) of a B-spline curve.

    Args:
        control_points: ``(m, 3)`` float mm.
        knots: ``(m + degree + 1,)``.
        t: ``(n,)`` parameters.

    Returns:
        ``(n, 3)`` float mm when ``derivatives == 0``, else ``(derivatives + 1, n, 3)``.
    """
    b = basis_matrices(t, knots, degree=degree, derivatives=derivatives)
    out = b @ np.asarray(control_points, dtype=float)
    return out[0] if derivatives == 0 else out


def interpolating_curve(t: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """The C2 cubic through ``points`` at parameters ``t``, with not-a-knot ends: the
    smoothest curve through the points (SciPy's ``make_interp_spline`` default, without
    loading ``scipy.interpolate``); a parabola through 3 points, the segment through 2.

    Args:
        t: ``(n,)`` strictly increasing parameters, ``n >= 2``.
        points: ``(n, d)`` float.

    Returns:
        ``(control_points (n, d), knots (n + degree + 1,), degree)`` for :func:`curve_points`.

    Raises:
        ValueError: fewer than 2 points, or parameters not strictly increasing.
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    pts = np.asarray(points, dtype=float).reshape(t.size, -1)
    if t.size < 2 or not np.all(np.diff(t) > 0):
        raise ValueError("an interpolating curve needs 2 or more strictly increasing parameters")
    degree = min(DEGREE, t.size - 1)
    # Not-a-knot: the knots are the parameters less the second and the second-to-last (for a
    # parabola through 3 points or the segment through 2: none inside), the ends repeated.
    inner = t[2:-2] if degree == 3 else t[:0]
    knots = np.concatenate([np.full(degree + 1, t[0]), inner, np.full(degree + 1, t[-1])])
    collocation = basis_matrices(t, knots, degree=degree)[0]              # (n, n), banded
    return np.linalg.solve(collocation, pts), knots, degree


def natural_spline_points(t: np.ndarray, points: np.ndarray, s: np.ndarray) -> np.ndarray:
    """The natural cubic spline through ``points`` ``(n, d)`` at parameters ``t`` ``(n,)``
    (strictly increasing, ``n >= 3``; no bend at either end), evaluated at ``s`` ``(m,)``
    within ``[t[0], t[-1]]``: ``(m, d)``."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(points, dtype=float)
    s = np.asarray(s, dtype=float)
    h = np.diff(t)
    n = len(t)
    # the second derivatives at the inner points (zero at both ends): a tridiagonal system
    inner = np.arange(n - 2)
    system = np.zeros((n - 2, n - 2))
    system[inner, inner] = 2.0 * (h[:-1] + h[1:])
    system[inner[1:], inner[:-1]] = h[1:-1]
    system[inner[:-1], inner[1:]] = h[1:-1]
    bend = np.zeros_like(y)
    bend[1:-1] = np.linalg.solve(system, 6.0 * np.diff(np.diff(y, axis=0) / h[:, None], axis=0))
    i = np.clip(np.searchsorted(t, s, side="right") - 1, 0, n - 2)
    hi, left, right = h[i][:, None], (t[i + 1] - s)[:, None], (s - t[i])[:, None]
    return ((bend[i] * left ** 3 + bend[i + 1] * right ** 3) / (6.0 * hi)
            + (y[i] / hi - bend[i] * hi / 6.0) * left
            + (y[i + 1] / hi - bend[i + 1] * hi / 6.0) * right)


def surface_points(poles: np.ndarray, knots_u: np.ndarray, knots_v: np.ndarray,
                   uv: np.ndarray, *, degree: int = DEGREE) -> np.ndarray:
    """Points of a tensor-product B-spline surface.

    Args:
        poles: ``(nu, nv, 3)`` float mm.
        knots_u, knots_v: ``(nu + degree + 1,)``, ``(nv + degree + 1,)``.
        uv: ``(n, 2)`` parameters.

    Returns:
        ``(n, 3)`` float mm.
    """
    uv = np.asarray(uv, dtype=float).reshape(-1, 2)
    bu = basis_matrices(uv[:, 0], knots_u, degree=degree)[0]
    bv = basis_matrices(uv[:, 1], knots_v, degree=degree)[0]
    return _contract(bu, poles, bv)


def _contract(bu: np.ndarray, poles: np.ndarray, bv: np.ndarray) -> np.ndarray:
    """``sum_ij bu[n,i] poles[i,j] bv[n,j]`` -> ``(n, 3)``: one matmul + a weighted sum."""
    nu, nv, dim = poles.shape
    cu = (bu @ poles.reshape(nu, nv * dim)).reshape(-1, nv, dim)
    return np.einsum("njk,nj->nk", cu, bv)


def surface_grid(poles: np.ndarray, knots_u: np.ndarray, knots_v: np.ndarray,
                 u: np.ndarray, v: np.ndarray, *, degree: int = DEGREE) -> np.ndarray:
    """Surface points on the tensor grid ``u x v`` -> ``(len(u), len(v), 3)`` float mm."""
    bu = basis_matrices(u, knots_u, degree=degree)[0]
    bv = basis_matrices(v, knots_v, degree=degree)[0]
    return np.einsum("ai,ijk,bj->abk", bu, poles, bv, optimize=True)


def surface_derivatives(poles: np.ndarray, knots_u: np.ndarray, knots_v: np.ndarray,
                        uv: np.ndarray, *, degree: int = DEGREE) -> dict[str, np.ndarray]:
    """Point and first/second partial derivatives of a B-spline surface.

    Returns:
        dict with keys ``"S", "Su", "Sv", "Suu", "Suv", "Svv"``, each ``(n, 3)`` float
        (mm, mm per unit parameter, ...).
    """
    uv = np.asarray(uv, dtype=float).reshape(-1, 2)
    bu = basis_matrices(uv[:, 0], knots_u, degree=degree, derivatives=2)
    bv = basis_matrices(uv[:, 1], knots_v, degree=degree, derivatives=2)
    nu, nv, dim = poles.shape
    # Contract u first once per derivative order, then v: 3 matmuls + 6 weighted sums.
    cu = [(bu[a] @ poles.reshape(nu, nv * dim)).reshape(-1, nv, dim) for a in range(3)]

    def along_v(a: int, b: int) -> np.ndarray:
        return np.einsum("njk,nj->nk", cu[a], bv[b])

    return {"S": along_v(0, 0), "Su": along_v(1, 0), "Sv": along_v(0, 1),
            "Suu": along_v(2, 0), "Suv": along_v(1, 1), "Svv": along_v(0, 2)}


def surface_normals(poles: np.ndarray, knots_u: np.ndarray, knots_v: np.ndarray,
                    uv: np.ndarray, *, degree: int = DEGREE) -> np.ndarray:
    """Unit normals ``Su x Sv`` ``(n, 3)`` of a B-spline surface at ``uv`` ``(n, 2)`` (zero
    where the surface is degenerate)."""
    d = surface_derivatives(poles, knots_u, knots_v, uv, degree=degree)
    n = np.cross(d["Su"], d["Sv"])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, length, out=np.zeros_like(n), where=length > 0)


def derivative_gram(knots: np.ndarray, order: int, *, degree: int = DEGREE) -> np.ndarray:
    """Exact Gram matrix of the ``order``-th derivatives of the B-spline basis.

    ``G[i, j] = integral over the knot range of N_i^(order)(t) N_j^(order)(t) dt``, by
    ``degree + 1``-point Gauss-Legendre quadrature on every knot span (exact: the integrand
    is a polynomial of degree ``2 (degree - order)`` there). ``c^T G c`` is then the exact
    ``integral |C^(order)|^2`` of the spline with coefficients ``c``; it is the building block
    of the fairing energies of :mod:`plate_recon.fitting`.

    Args:
        knots: ``(n_ctrl + degree + 1,)`` non-decreasing knot vector.
        order: derivative order, ``0 <= order <= degree``.
        degree: polynomial degree.

    Returns:
        ``(n_ctrl, n_ctrl)`` float, symmetric positive semi-definite, banded (width
        ``2 degree + 1``). Read-only (cached by knot vector).
    """
    if not 0 <= order <= degree:
        raise ValueError(f"order must be in 0..{degree}, got {order}")
    return _derivative_gram(np.asarray(knots, dtype=float).tobytes(), int(order), int(degree))


@lru_cache(maxsize=128)
def _derivative_gram(knot_bytes: bytes, order: int, degree: int) -> np.ndarray:
    knots = np.frombuffer(knot_bytes, dtype=float)
    breaks = np.unique(knots)
    x, w = np.polynomial.legendre.leggauss(degree + 1)
    lo, hi = breaks[:-1, None], breaks[1:, None]
    t = (0.5 * (hi - lo) * x[None, :] + 0.5 * (hi + lo)).ravel()
    weights = (0.5 * (hi - lo) * w[None, :]).ravel()
    b = basis_matrices(t, knots, degree=degree, derivatives=order)[order]
    gram = (b * weights[:, None]).T @ b
    gram = 0.5 * (gram + gram.T)
    gram.setflags(write=False)
    return gram


def periodic_basis(t: np.ndarray, n_ctrl: int, *, derivatives: int = 0) -> np.ndarray:
    """Dense basis of a closed (periodic) uniform cubic B-spline with ``n_ctrl`` control points.

    The curve ``C(t) = sum_r B_r(s) P_{(j + r) mod n_ctrl}``, ``t`` in [0, 1) with period 1,
    span ``j = floor(t n_ctrl)``, ``s = t n_ctrl - j`` and the uniform cubic basis
    ``B_0 = (1-s)^3/6, B_1 = (3s^3 - 6s^2 + 4)/6, B_2 = (-3s^3 + 3s^2 + 3s + 1)/6,
    B_3 = s^3/6``: C2 everywhere, the seam included.

    Args:
        t: ``(n,)`` parameters (any real; taken modulo 1).
        n_ctrl: control points, at least 4.
        derivatives: highest derivative order wanted (0-3), per unit ``t``.

    Returns:
        ``(derivatives + 1, n, n_ctrl)`` float.
    """
    if n_ctrl < DEGREE + 1:
        raise ValueError(f"a closed cubic needs at least {DEGREE + 1} control points, got {n_ctrl}")
    x = np.mod(np.asarray(t, dtype=float).reshape(-1), 1.0) * n_ctrl
    j = np.minimum(np.floor(x).astype(int), n_ctrl - 1)
    s = x - j
    one = np.ones_like(s)
    # Rows: derivative order; columns: B_0..B_3 as polynomials in s (d^k/ds^k).
    polys = [
        [(1 - s) ** 3 / 6, (3 * s**3 - 6 * s**2 + 4) / 6, (-3 * s**3 + 3 * s**2 + 3 * s + 1) / 6,
         s**3 / 6],
        [-0.5 * (1 - s) ** 2, 1.5 * s**2 - 2 * s, -1.5 * s**2 + s + 0.5, 0.5 * s**2],
        [1 - s, 3 * s - 2, -3 * s + 1, s],
        [-one, 3 * one, -3 * one, one],
    ]
    out = np.zeros((derivatives + 1, s.size, n_ctrl))
    rows = np.arange(s.size)
    for k in range(derivatives + 1):
        for r in range(4):
            np.add.at(out[k], (rows, (j + r) % n_ctrl), polys[k][r] * float(n_ctrl) ** k)
    return out


def periodic_jerk_gram(n_ctrl: int) -> np.ndarray:
    """``(m, m)`` exact ``integral_0^1 |C'''(t)|^2 dt`` of the closed uniform cubic of
    :func:`periodic_basis` as a quadratic form of its control points: ``C'''`` is the constant
    ``m^3 (-P_j + 3 P_{j+1} - 3 P_{j+2} + P_{j+3})`` on span ``j`` (length ``1/m``), so the
    energy is ``m^5 |D P|^2`` with the circulant third difference ``D``. Its null space is
    the constant curve only (a closed curve cannot be a non-constant quadratic)."""
    m = int(n_ctrl)
    d = np.zeros((m, m))
    for r, c in enumerate((-1.0, 3.0, -3.0, 1.0)):
        d[np.arange(m), (np.arange(m) + r) % m] += c
    return float(m) ** 5 * (d.T @ d)
