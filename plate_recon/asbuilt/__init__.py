"""As-built against design (issue 13): a formed plate's measured points against its design face.

    >>> import plate_recon
    >>> result = plate_recon.compare("B12.csv", "B12_design.step")       # doctest: +SKIP
    >>> result.rms_mm, result.max_mm, result.within_tolerance             # doctest: +SKIP

Modules: :mod:`.config` (:class:`CompareConfig`), :mod:`.design` (reading the design, a face's
distance structures), :mod:`.registration` (coarse start + lexicographic ICP),
:mod:`.deviation` (the reconstructed face against the design), :mod:`.comparison`
(:func:`compare`, :class:`ComparisonResult`), :mod:`.plotting` (the deviation map) and
:mod:`.batch` (``plate-recon batch --design``).

The package is called ``asbuilt``, not ``compare``: a subpackage ``plate_recon.compare`` would
replace the function ``plate_recon.compare`` as soon as anything imported the subpackage
(Python binds a subpackage as an attribute of its parent). See docs/compare.md.
"""

from .comparison import ComparisonResult, compare
from .config import ALIGN_MODES, DEFAULT_COMPARE_CONFIG, CompareConfig

__all__ = ["ALIGN_MODES", "DEFAULT_COMPARE_CONFIG", "CompareConfig", "ComparisonResult", "compare"]
