"""plate_recon: sparse measured points on ship hull shell plates -> NURBS faces (STEP / IGES).

The method of Song et al. 2020 (J. Comput. Des. Eng. 8(1)): duplicate removal, a topological
index per point, boundary classification, a travelling-salesman boundary loop split at four
corners, and a Coons-patch based least-squares B-spline surface built with OpenCASCADE.

    >>> import plate_recon
    >>> result = plate_recon.reconstruct("samples/side_plate.csv")   # doctest: +SKIP
    >>> face = result.to_build123d()                                  # doctest: +SKIP

Importing this package is cheap: torch and OCP load only when a step needs them.
"""

from importlib import import_module
from typing import TYPE_CHECKING

__version__ = "0.1.0"

# Public name -> module. Loaded on first use (PEP 562), so that `import plate_recon` and
# `plate-recon --help` do not pay for scipy, torch or OCP.
_EXPORTS = {
    "DEFAULT_CONFIG": "config",
    "ReconConfig": "config",
    "ClassificationError": "errors",
    "ExportError": "errors",
    "FitError": "errors",
    "InputError": "errors",
    "OrderingError": "errors",
    "PlateReconError": "errors",
    "PointCloud": "io",
    "read_points": "io",
    "MIN_POINTS": "pipeline",
    "Classification": "pipeline",
    "ReconstructionResult": "pipeline",
    "classify": "pipeline",
    "reconstruct": "pipeline",
    "CompareConfig": "asbuilt",
    "ComparisonResult": "asbuilt",
    "DesignError": "errors",
    "RegistrationError": "errors",
    "compare": "asbuilt",
}

__all__ = [
    "DEFAULT_CONFIG",
    "MIN_POINTS",
    "Classification",
    "ClassificationError",
    "CompareConfig",
    "ComparisonResult",
    "DesignError",
    "ExportError",
    "FitError",
    "InputError",
    "OrderingError",
    "PlateReconError",
    "PointCloud",
    "ReconConfig",
    "ReconstructionResult",
    "RegistrationError",
    "classify",
    "compare",
    "read_points",
    "reconstruct",
]
assert sorted(__all__) == sorted(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'plate_recon' has no attribute {name!r}")
    value = getattr(import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))


if TYPE_CHECKING:  # for type checkers and IDEs
    from .asbuilt import CompareConfig, ComparisonResult, compare
    from .config import DEFAULT_CONFIG, ReconConfig
    from .errors import (
        ClassificationError,
        DesignError,
        ExportError,
        FitError,
        InputError,
        OrderingError,
        PlateReconError,
        RegistrationError,
    )
    from .io import PointCloud, read_points
    from .pipeline import MIN_POINTS, Classification, ReconstructionResult, classify, reconstruct
