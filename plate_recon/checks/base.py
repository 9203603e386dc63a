"""The result of one self-check (:class:`Check`) and the plate status the checks give."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

#: The face is written and no check doubts it.
OK = "ok"
#: The face is written, but a check says it may be wrong (which check and its figure are in
#: the report and in summary.csv): look at it before cutting steel.
REVIEW = "review"
#: Nothing is written: the points are not one plate, or (``strict``) a check doubts the face.
FAILED = "failed"
STATUSES = (OK, REVIEW, FAILED)


@dataclass(frozen=True)
class Check:
    """One self-check of a plate.

    Attributes:
        name: short identifier (``"interior_inside"``, ``"between_points"``, ...).
        value: the measured figure (unit in ``unit``).
        limit: the limit it is compared with.
        passed: True when the figure is within the limit.
        message: one line saying what was measured and, when it failed, what it may mean.
        unit: unit of ``value`` and ``limit`` (``"mm"``, ``"deg"``, ``""`` for a ratio).
        on_fail: the status a failure gives: ``"review"`` (the face is written) or
            ``"failed"`` (the points are not one plate: nothing is written).
        where: ``(x, y, z)`` mm at ship coordinates: where one point more, measured on the
            plate there, would settle a failed check (on the face's edge for an edge check,
            in the widest gap between points for ``sampling``); None where the check passed
            or names no one place.
    """

    name: str
    value: float
    limit: float
    passed: bool
    message: str
    unit: str = "mm"
    on_fail: str = REVIEW
    where: tuple[float, float, float] | None = None

    def report(self) -> dict[str, Any]:
        """JSON-ready: ``name, value, limit, unit, passed, message`` (figures rounded), and
        ``measure_at`` (``[x, y, z]`` mm, to 0.1 mm) where :attr:`where` is set."""
        out = {
            "name": self.name,
            "value": _round(self.value),
            "limit": _round(self.limit),
            "unit": self.unit,
            "passed": bool(self.passed),
            "message": self.message,
        }
        if self.where is not None:
            out["measure_at"] = [round(float(x), 1) for x in self.where]
        return out

    @property
    def reason(self) -> str:
        """``name value unit > limit``-style short reason, for summary.csv."""
        return f"{self.name}: {self.message}"


def _round(x: float) -> float | None:
    x = float(x)
    if not math.isfinite(x):
        return None
    return round(x, 4) if abs(x) >= 1e-3 else float(f"{x:.3g}")


def status_of(checks: Iterable[Check]) -> str:
    """``"failed"`` if a check that fails as ``failed`` failed, else ``"review"`` if any check
    failed, else ``"ok"``."""
    failures = [c for c in checks if not c.passed]
    if any(c.on_fail == FAILED for c in failures):
        return FAILED
    return REVIEW if failures else OK


def reasons(checks: Iterable[Check]) -> str:
    """The failed checks' messages joined by ``"; "`` (empty when all passed)."""
    return "; ".join(c.reason for c in checks if not c.passed)


def check(name: str, value: float, limit: float, *, ok: bool, message: str, unit: str = "mm",
          on_fail: str = REVIEW, where: tuple[float, float, float] | None = None) -> Check:
    """A :class:`Check`; ``ok`` False (or a NaN ``value``) makes it fail."""
    value = float(value)
    passed = bool(ok) and not math.isnan(value)
    return Check(name=name, value=value, limit=float(limit), passed=passed, message=message,
                 unit=unit, on_fail=on_fail, where=where)
