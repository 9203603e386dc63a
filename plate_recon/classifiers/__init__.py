"""Boundary classifiers: ``(points (n, 3), index (n,), config) -> (n,) bool``, True = boundary.

``METHODS`` maps method names to classifiers. Each entry is resolved lazily (its module is
imported on first call), so importing this package never imports torch; only calling
"pointnet" / "pointnet-xyz" does.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable

import numpy as np

from plate_recon.config import DEFAULT_CONFIG, DEFAULT_METHOD, ReconConfig
from plate_recon.errors import ClassificationError
from plate_recon.geometry.triangulation import PlateMesh

Classifier = Callable[[np.ndarray, np.ndarray, ReconConfig], np.ndarray]

MIN_BOUNDARY_POINTS = 4
"""A plate needs at least its four corners on the boundary."""


class LazyClassifier:
    """A classifier given as ``"module:function"``, imported on first call.

    ``takes_mesh``: the function also takes the plate's triangulation as ``mesh=`` (so that it
    is made once per plate, :func:`plate_recon.geometry.triangulation.plate_mesh`).
    """

    def __init__(self, target: str, *, takes_mesh: bool = False):
        self.target = target
        self.takes_mesh = takes_mesh
        self._func: Classifier | None = None

    def resolve(self) -> Classifier:
        """Import and return the classifier function."""
        if self._func is None:
            module, _, name = self.target.partition(":")
            self._func = getattr(importlib.import_module(module), name)
        return self._func

    def __call__(self, points: np.ndarray, index: np.ndarray, config: ReconConfig, *,
                 mesh: PlateMesh | None = None) -> np.ndarray:
        if self.takes_mesh:
            return self.resolve()(points, index, config, mesh=mesh)
        return self.resolve()(points, index, config)

    def __repr__(self) -> str:
        return f"LazyClassifier({self.target!r})"


METHODS: dict[str, Classifier] = {
    "index": LazyClassifier("plate_recon.classifiers.index_threshold:classify_index"),
    "gap": LazyClassifier("plate_recon.classifiers.gap:classify_gap"),
    "bpd": LazyClassifier("plate_recon.classifiers.bpd:classify_bpd"),
    "topo": LazyClassifier("plate_recon.classifiers.topological:classify_topo", takes_mesh=True),
    "pointnet": LazyClassifier("plate_recon.classifiers.pointnet:classify_pointnet"),
    "pointnet-xyz": LazyClassifier("plate_recon.classifiers.pointnet:classify_pointnet_xyz"),
    "pointnet-topo": LazyClassifier("plate_recon.classifiers.pointnet:classify_pointnet_topo"),
}


def available_methods() -> list[str]:
    """Names accepted by :func:`classify_boundary`, sorted."""
    return sorted(METHODS)


def classify_boundary(
    points: np.ndarray,
    index: np.ndarray,
    *,
    method: str = DEFAULT_METHOD,
    config: ReconConfig = DEFAULT_CONFIG,
    mesh: PlateMesh | None = None,
) -> np.ndarray:
    """Classify the points of one plate into boundary (True: outline or hole rim) and interior
    (False).

    Args:
        points: ``(n, 3)`` float (mm), duplicates removed.
        index: ``(n,)`` float topological index of the points.
        method: one of :func:`available_methods` ("index" = PO_I of the paper).
        config: pipeline options passed to the classifier.
        mesh: the plate's triangulation, for the classifiers that use it (made by them
            otherwise).

    Returns:
        ``(n,)`` bool, True = boundary.

    Raises:
        ClassificationError: unknown method, shapes that do not match, a classifier result
            of the wrong shape, or fewer than 4 boundary points.
    """
    if method not in METHODS:
        raise ClassificationError(
            f"unknown boundary classification method {method!r}; "
            f"known methods: {', '.join(available_methods())}"
        )
    pts = np.asarray(points, dtype=float)
    idx = np.asarray(index, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ClassificationError(f"points must be an (n, 3) array, got shape {pts.shape}")
    if idx.shape != (len(pts),):
        raise ClassificationError(
            f"index must have shape ({len(pts)},) like the points, got {idx.shape}"
        )
    classifier = METHODS[method]
    if isinstance(classifier, LazyClassifier):
        result = np.asarray(classifier(pts, idx, config, mesh=mesh))
    else:  # a plain function registered by a user: the documented three arguments
        result = np.asarray(classifier(pts, idx, config))
    if result.shape != (len(pts),):
        raise ClassificationError(
            f"method {method!r} returned shape {result.shape}, expected ({len(pts)},)"
        )
    is_boundary = result.astype(bool)
    n_b = int(is_boundary.sum())
    if n_b < MIN_BOUNDARY_POINTS:
        raise ClassificationError(
            f"method {method!r} found {n_b} boundary point(s) of {len(pts)}; "
            f"a plate needs at least {MIN_BOUNDARY_POINTS}"
        )
    return is_boundary
