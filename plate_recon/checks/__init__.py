"""Self-checks: every plate gets a status, ``ok``, ``review`` or ``failed`` (issue 11).

* :func:`cloud_checks` (before classification): the cloud is one plate at all (not two
  plates in one file, not a sphere or a random cloud); a failure is ``failed``.
* :func:`check_face` (after the fit, called by :func:`plate_recon.reconstruct`): interior
  points inside the face (a boundary point labelled interior is relabelled and the plate
  refitted, then checked again), the face within tolerance of its points, honest estimates
  of its error between points (leave-one-out, and how far it bends between them), edges
  that follow their points, one closed rim loop with plausible corners, a face that does
  not fold; a failure is ``review``.

Each check is a small function returning a :class:`Check` (``name, value, limit, passed,
message``); limits are in :mod:`.limits` and the user-facing ones in
:class:`plate_recon.ReconConfig` (``check_rms_mm``, ``check_max_mm``, ``strict``,
``self_checks``). docs/statuses.md has the list, the limits and what they give.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from plate_recon.config import ReconConfig
from plate_recon.errors import CheckError

from .base import FAILED, OK, REVIEW, STATUSES, Check, reasons, status_of
from .cloud import cloud_checks
from .face import FaceEvidence, face_checks
from .limits import MAX_REPAIRS

__all__ = [
    "FAILED",
    "OK",
    "REVIEW",
    "STATUSES",
    "Check",
    "FaceEvidence",
    "FaceVerdict",
    "check_face",
    "cloud_checks",
    "raise_if_failed",
    "reasons",
    "status_of",
]


@dataclass(frozen=True)
class FaceVerdict:
    """What :func:`check_face` found.

    Attributes:
        checks: every face check, in order.
        status: ``"ok"`` or ``"review"`` (:func:`status_of`).
        state: the (possibly repaired) state the checks judged, as given by ``refit``.
        repairs: one line per repair made (e.g. ``"3 interior points on the face's edge
            relabelled boundary, refitted"``).
    """

    checks: tuple[Check, ...]
    status: str
    state: object
    repairs: tuple[str, ...] = ()


Refit = Callable[[np.ndarray], tuple[object, FaceEvidence]]


def check_face(state: object, evidence: FaceEvidence, *, config: ReconConfig,
               refit: Refit | None = None) -> FaceVerdict:
    """Run the face checks; where interior points lie on or beyond the face's edge (boundary
    points labelled interior), relabel them boundary, re-order and refit through ``refit``
    and check again, keeping the repair only when it passes more checks.

    Args:
        state: the caller's state for this evidence (handed back in the verdict).
        evidence: points, labels, rim, chains and the fitted face.
        config: the limits (``check_rms_mm``, ``check_max_mm``).
        refit: ``refit(is_boundary (u,) bool) -> (state, evidence)``: the plate re-ordered
            and refitted with that boundary; None: no repair.
    """
    checks, offenders = face_checks(evidence, config)
    repairs: list[str] = []
    for _ in range(MAX_REPAIRS if refit is not None else 0):
        if not offenders.size:
            break
        boundary = evidence.labels != 0
        boundary[offenders] = True
        try:
            new_state, new_evidence = refit(boundary)
            new_checks, new_offenders = face_checks(new_evidence, config)
        except Exception:  # noqa: BLE001 - a repair that cannot be fitted is no repair
            break
        if sum(not c.passed for c in new_checks) >= sum(not c.passed for c in checks):
            break
        repairs.append(f"{offenders.size} interior point{'s' if offenders.size > 1 else ''} "
                       "on or beyond the face's edge relabelled boundary, plate refitted")
        state, evidence, checks, offenders = new_state, new_evidence, new_checks, new_offenders
    return FaceVerdict(checks=checks, status=status_of(checks), state=state,
                       repairs=tuple(repairs))


def raise_if_failed(checks: tuple[Check, ...], *, source: str | None, strict: bool = False) -> None:
    """Raise :class:`~plate_recon.errors.CheckError` when the checks make the plate
    ``failed`` (or, ``strict``, ``review``), naming the file and the failed checks."""
    status = status_of(checks)
    if status == FAILED or (strict and status == REVIEW):
        lead = "not one plate" if status == FAILED else "review (strict: nothing written)"
        raise CheckError(f"{lead}: {reasons(checks)}", path=source, checks=checks)
