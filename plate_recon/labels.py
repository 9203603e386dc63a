"""Point label codes shared by every module (files, reports, classifiers)."""

from __future__ import annotations

import numpy as np

INTERIOR = 0
BOUNDARY = 1
CORNER = 2
#: A point on the rim of a hole (a cut-out inside the plate).
HOLE = 3

LABEL_NAMES = ("interior", "boundary", "corner", "hole")


def label_names(labels: np.ndarray) -> list[str]:
    """Label codes ``(n,) int`` -> names ``["interior" | "boundary" | "corner" | "hole", ...]``."""
    return [LABEL_NAMES[int(c)] for c in np.asarray(labels)]


def is_boundary_label(labels: np.ndarray) -> np.ndarray:
    """``(n,) int`` label codes -> ``(n,) bool``, True for boundary, corner and hole-rim points."""
    return np.asarray(labels) != INTERIOR
