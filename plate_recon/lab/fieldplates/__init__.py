"""Field plates: an independent plate generator for evaluation (issues 10 and 12).

This package is a SECOND generator of labelled plates, written apart from the training
generator (:mod:`plate_recon.lab.synthetic` and :mod:`plate_recon.lab.hulls`) and sharing none
of its plate-making or sampling code; it reads hulls with :func:`cad_export.read_faces`,
evaluates them with OCCT directly, and writes files with :mod:`plate_recon.lab.plates`. Its
held-out split (:data:`HELDOUT_SEED`) is for reporting only: never train, tune or choose a
default on it (use :data:`DEV_SEED`).

How it differs from the training generator:

* surfaces (:mod:`.sheets`): one closed-form family (girth circle, optionally conical, bent
  along the plate either way, twisted) placed at ship positions, in layout coordinates that
  are arc length across the girth (bilges turning up to 85 deg); real hull faces are charted
  by arc length along the centre lines of the plate, not by their B-spline parameters;
* outlines (:mod:`.layout`, :mod:`.shapes`, :mod:`.hullcuts`): drawn in the developed plane,
  any number of corners, holes; on real hulls the outline is where the hull meets frames,
  tilted and bent seam planes, buttock planes or S-shaped butts, never a parameter line;
* measuring (:mod:`.sampling`): edge points by 3-D arc length, a chalk-line lattice turned off
  the plate's axis, dart throwing with a varying radius, line-by-line rows (across, along,
  oblique), a coarse sparse lattice, interior points pushed to within 0.15 spacing of an edge;
  sparse surveys (:mod:`.survey`): 20-50 irregular points, 1-3 on a short edge, a spacing that
  varies over the plate, some interior points 0.2-0.4 spacing from an edge;
* truth (:mod:`.truthfile`): every plate ships a dense sample of its true surface, outline,
  holes and area in ``<name>.truth.npz``.

Sets, kinds and seeds: :mod:`.sets`; ``plate-recon make-dataset OUT --generator independent``.
"""

from .kinds import OUTLINE_KINDS, RECIPES, FieldPlate, make_plate
from .sets import DEV_SEED, HELDOUT_SEED, SETS, SPLITS, generate_set, write_field_plate, write_sets
from .truthfile import TRUTH_SUFFIX, PlateTruth, read_truth, truth_path

__all__ = [
    "DEV_SEED", "HELDOUT_SEED", "OUTLINE_KINDS", "RECIPES", "SETS", "SPLITS", "TRUTH_SUFFIX",
    "FieldPlate", "PlateTruth", "generate_set", "make_plate", "read_truth", "truth_path",
    "write_field_plate", "write_sets",
]
