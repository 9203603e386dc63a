"""Is the cloud one plate at all? Checks run before the boundary is classified; a failure
makes the plate ``failed`` (nothing is written), with the reason."""

from __future__ import annotations

import numpy as np

from .base import FAILED, Check, check
from .limits import CLOUD_GAP_RATIO, CLOUD_MIN_PART, SHEET_NORMAL_SPREAD_DEG
from .measures import cloud_gap, normal_spread_deg


def single_cloud(points: np.ndarray) -> Check:
    """The points form one cloud: no gap much wider than the spacing splits them in two
    (two plates in one file do)."""
    gap, ratio, smaller = cloud_gap(points)
    spacing = gap / ratio if ratio > 0 else 0.0
    split = ratio > CLOUD_GAP_RATIO and smaller >= CLOUD_MIN_PART
    n = len(points)
    if split:
        message = (f"the points fall into two groups ({n - smaller} and {smaller} points) "
                   f"{gap / 1000:.3g} m apart, {ratio:.0f} x their spacing of "
                   f"{spacing / 1000:.3g} m: two plates in one file?")
    else:
        message = f"one cloud: its widest gap is {ratio:.1f} x the spacing"
    return check("single_cloud", ratio, CLOUD_GAP_RATIO, ok=not split, message=message, unit="",
                 on_fail=FAILED)


def one_sided(points: np.ndarray) -> Check:
    """The points lie on one sheet seen from one side: their local normals stay within
    :data:`SHEET_NORMAL_SPREAD_DEG` of the plate normal (a sphere, a closed shell or a random
    cloud has normals in every direction)."""
    spread = normal_spread_deg(points)
    ok = spread <= SHEET_NORMAL_SPREAD_DEG
    if ok:
        message = f"one sheet: local normals within {spread:.0f} deg of the plate normal"
    else:
        message = (f"local normals turn {spread:.0f} deg from the plate's mean normal: the points "
                   "do not lie on one plate seen from one side (a sphere, a closed shape, "
                   "a random cloud?)")
    return check("one_sided", spread, SHEET_NORMAL_SPREAD_DEG, ok=ok, message=message, unit="deg",
                 on_fail=FAILED)


def cloud_checks(points: np.ndarray) -> tuple[Check, ...]:
    """Every check of the cloud: ``points`` ``(n, 3)`` float mm, distinct, n >= 9."""
    return single_cloud(points), one_sided(points)
