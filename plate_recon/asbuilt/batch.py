"""``plate-recon batch --design DIR_OR_FILE``: every plate of a batch compared with its design.

A folder of designs is matched by file name (plate ``B12.csv`` -> ``B12.step`` / ``.stp`` /
``.igs`` / ``.iges`` in the folder); a single design file (a shell of many faces, or one face)
serves every plate, each compared with the face it belongs to by position (the points are in
the shell's coordinates, :func:`plate_recon.compare` finds the face). The comparison reuses the
batch's reconstruction of the plate; its report goes into the plate's JSON report under
``"compare"``, its figures into ``summary.csv`` (:data:`COMPARE_COLUMNS`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from ..errors import DesignError
from .config import CompareConfig
from .design import DESIGN_SUFFIXES

__all__ = ["COMPARE_COLUMNS", "compare_in_batch", "compared_alike", "design_for", "summary_fields"]

#: Extra ``summary.csv`` columns of a batch with ``--design``: the design file and face, the
#: align mode and tolerance, the deviation figures (mm) and the verdict ("within" / "outside")
#: with the number of points outside.
COMPARE_COLUMNS = ("design", "face", "align", "tolerance_mm", "dev_rms_mm", "dev_max_mm",
                   "dev_p95_mm", "verdict", "outside")


def design_for(name: str, spec: str | os.PathLike) -> Path:
    """The design file of plate ``name``: ``spec/<name>.<step|stp|igs|iges>`` when ``spec`` is
    a folder, else ``spec`` itself.

    Raises:
        DesignError: no such folder or file, or no design of that name in the folder.
    """
    spec = Path(spec)
    if spec.is_dir():
        for suffix in DESIGN_SUFFIXES:
            for candidate in (spec / f"{name}{suffix}", spec / f"{name}{suffix.upper()}"):
                if candidate.is_file():
                    return candidate
        raise DesignError(f"{spec}: no design file for plate {name!r} (looked for "
                          f"{', '.join(name + s for s in DESIGN_SUFFIXES)})")
    if spec.is_file():
        return spec
    raise DesignError(f"{spec}: no such design file or folder")


def compare_in_batch(name: str, points: Path, reconstruction: Any, *, design: str | os.PathLike,
                     config: CompareConfig) -> dict:
    """Compare one batch plate with its design; the comparison report (JSON-ready).

    Raises:
        PlateReconError: no design, or the comparison failed (the batch records it).
    """
    from .comparison import compare

    result = compare(points, design_for(name, design), config=config,
                     reconstruction=reconstruction)
    return result.report()


def compared_alike(report: dict | None, name: str, design: str | os.PathLike,
                   config: CompareConfig) -> bool:
    """True when a plate's earlier comparison report used the design it would use now, the
    same align mode and tolerance (so a rerun may skip it)."""
    if not report:
        return False
    try:
        wanted = design_for(name, design)
    except DesignError:
        return False
    return (report.get("design") == str(wanted) and report.get("align") == config.align
            and report.get("tolerance_mm") == config.tolerance_mm)


def summary_fields(report: dict | None) -> dict[str, str]:
    """The :data:`COMPARE_COLUMNS` of one plate from its comparison report (empty without)."""
    if not report:
        return {}
    outside = report.get("outside_tolerance") or []
    return {
        "design": str(report.get("design", "")),
        "face": str(report.get("face", "")),
        "align": str(report.get("align", "")),
        "tolerance_mm": str(report.get("tolerance_mm", "")),
        "dev_rms_mm": str(report.get("rms_mm", "")),
        "dev_max_mm": str(report.get("max_mm", "")),
        "dev_p95_mm": str(report.get("p95_mm", "")),
        "verdict": "within" if report.get("within_tolerance") else "outside",
        "outside": str(len(outside)),
    }
