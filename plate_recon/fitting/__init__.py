"""Step 5: NURBS surface reconstruction from classified points (Song et al. 2020, section 2.4).

The surface is a clamped uniform bicubic B-spline (non-rational: all weights 1) on [0, 1]^2:

1. four boundary curves are fitted to the ordered boundary chains by least squares with
   chord-length parameters and a minimum-jerk fairing, their end points interpolated so
   that they share the corners;
2. a bilinearly blended Coons control net built from the four curves' control points
   (eq. 6-8) gives the base surface;
3. the interior points are parametrised on the current surface by orthogonal projection
   (base-surface method) and the interior control points are solved by least squares with
   the boundary rows fixed (eq. 10-15), plus a minimum-jerk fairing term (exact
   ``integral |D^3 S|^2`` on the parameter square, ``fairing.PARAMETER_SQUARE``: no bias on
   quadratic, i.e. ordinary curved, plates);
4. the points are re-projected onto the new surface and the interior control points
   re-solved, now minimising the linearised orthogonal distance (tangent-distance least
   squares with adaptive Levenberg-Marquardt damping; see ``_solve_interior``), until the
   RMS orthogonal distance is below ``config.tau_mm``, improves by less than
   ``config.fit_min_gain``, or ``config.max_iterations`` rounds are done. The best round is
   kept;
5. unless ``config.joint_boundary`` is False (the paper's fit, steps 1-4 only), or the fit
   is already within ``tau_mm`` at every point: one joint round (``_joint_rounds``) with
   the boundary rows and corners unknown too, boundary points at their parameters on their
   own edge, interior points at their foot points (normal distance), the same fairing over
   the whole net plus each boundary curve's own. The interior points near an edge then set
   its height and slope, and a corner is weighted instead of interpolated; the edge's
   position within the plate's plane is still set by the boundary points alone (nothing
   else sees it), which is what limits the edge accuracy on noisy plates.

Fairing weights (curves and surface) are relative (``_PenalisedLstsq``) and, unless
``config.fairing_weight`` sets one, chosen per plate: by generalised cross-validation
(``_gcv_relative``; the four curves pooled; the surface in round 2, on re-projected
parameters), or, where a net has about as many control points as points and GCV cannot
decide, by the unbiased risk at the noise level the boundary measures (``_ubre_relative``).
See docs/accuracy.md for the measured effect.

Lengths are in mm. Orientation of the surface (see docs/architecture.md): ``v = 0`` is
chain 0 (``u`` 0 -> 1), ``u = 1`` is chain 1 (``v`` 0 -> 1), ``v = 1`` is chain 2 reversed,
``u = 0`` is chain 3 reversed; so corner ``i`` of the loop is ``S(0,0), S(1,0), S(1,1),
S(0,1)`` for ``i = 0, 1, 2, 3``.

Modules: :mod:`.curves` (step 1), :mod:`.coons` (steps 2-4 and :func:`fit_coons_surface`),
:mod:`.joint` (step 5), :mod:`.fairing` (fairing energies, GCV), :mod:`.projection`
(foot points and distances), :mod:`.surface` (:class:`SurfaceFit`, eq. 4), :mod:`.occ`
(OCCT surface and face).

Plates of any outline (issue 12, docs/trimmed.md): :mod:`.trimmed`
(:func:`fit_trimmed_surface`: one surface over the plate trimmed by its outline and holes),
:mod:`.start_params` (start parameters), :mod:`.pcurves` (trim curves in the parameter space),
:mod:`.occ_trimmed` (the checked trimmed OCCT face); :mod:`.orientation` turns either kind of
fit so that its normal points to the side wanted.
"""

from .coons import coons_control_net, fit_coons_surface
from .curves import CurveFit, chord_length_params, fit_boundary_curve, fit_boundary_curves
from .fairing import curve_fairing_matrix, surface_fairing_matrix
from .occ import occ_face, occ_surface
from .occ_trimmed import occ_trimmed_face
from .orientation import orient_fit, reverse_fit
from .pcurves import PCurve
from .projection import surface_distances
from .surface import SurfaceFit, control_point_count
from .trimmed import TrimmedSurfaceFit, fit_trimmed_surface, trimmed_outline

__all__ = [
    "CurveFit",
    "PCurve",
    "SurfaceFit",
    "TrimmedSurfaceFit",
    "chord_length_params",
    "control_point_count",
    "coons_control_net",
    "curve_fairing_matrix",
    "fit_boundary_curve",
    "fit_boundary_curves",
    "fit_coons_surface",
    "fit_trimmed_surface",
    "occ_face",
    "occ_surface",
    "occ_trimmed_face",
    "orient_fit",
    "reverse_fit",
    "surface_distances",
    "surface_fairing_matrix",
    "trimmed_outline",
]
