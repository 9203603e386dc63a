"""Project exceptions: every failed step raises one of these, never returns None."""

from __future__ import annotations

from pathlib import Path


class PlateReconError(Exception):
    """Base class of every error plate_recon raises on purpose."""


class InputError(PlateReconError):
    """A point file or point array that cannot be used.

    The message names the file (when there is one), the line (when known) and the problem.
    """

    def __init__(self, problem: str, *, path: str | Path | None = None, line: int | None = None):
        self.problem = problem
        self.path = None if path is None else str(path)
        self.line = line
        where = ""
        if self.path is not None:
            where = self.path
            if line is not None:
                where += f", line {line}"
            where += ": "
        super().__init__(f"{where}{problem}")


class ClassificationError(PlateReconError):
    """Boundary classification failed or gave an unusable result."""


class OrderingError(PlateReconError):
    """The boundary points could not be ordered into one loop split into four chains."""


class FitError(PlateReconError):
    """The surface could not be fitted or built by OCCT."""


class ExportError(PlateReconError):
    """A STEP or IGES file could not be written or read back."""


class DesignError(PlateReconError):
    """A design file (STEP / IGES) that cannot be used: unreadable, no face, unknown units, or no
    face the measured points belong to. The message names the file and the problem."""


class RegistrationError(PlateReconError):
    """The measured points could not be placed on the design face (no convergence, or a residual
    too large for the points to be this plate)."""
class CheckError(PlateReconError):
    """The self-checks refuse the plate: the points are not one plate, or (``strict``) a
    check says the face may be wrong. Nothing is written.

    Attributes:
        checks: the checks (:class:`plate_recon.checks.Check`), the failed ones among them.
        path: the point file, or None.
    """

    def __init__(self, problem: str, *, path: str | Path | None = None, checks: tuple = ()):
        self.problem = problem
        self.path = None if path is None else str(path)
        self.checks = tuple(checks)
        super().__init__(f"{self.path}: {problem}" if self.path else problem)
