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


def unlabelled_rings(rings: tuple, labels: np.ndarray) -> tuple:
    """The rings (anything with a ``loop``, ``(h,) int`` indices into ``labels``) whose every
    point is labelled interior: the hole-like rings the classification left unexplained (the
    face check ``hole_like_rings`` and the report's ``hole_like``)."""
    return tuple(r for r in rings if np.all(np.asarray(labels)[r.loop] == INTERIOR))


def unlabelled_notch_cells(cells: tuple, labels: np.ndarray, loop: np.ndarray) -> tuple:
    """The notch-like cells ``[a, c1, c2, b]`` (``(4,) int`` indices into ``labels``) that the
    classification left closed: inner corners ``c1``, ``c2`` labelled interior and the mouth
    ``a -> b`` one step of the rim loop ``loop`` (either way round): the cells the face check
    ``bare_notches`` doubts and the report's ``notch_like``."""
    loop = np.asarray(loop)
    steps = {(int(p), int(q)) for p, q in zip(loop, np.roll(loop, -1))}
    labels = np.asarray(labels)
    return tuple(c for c in cells if np.all(labels[c[1:3]] == INTERIOR)
                 and ((int(c[0]), int(c[3])) in steps or (int(c[3]), int(c[0])) in steps))
