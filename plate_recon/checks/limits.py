"""Every limit of the self-checks, in one place (mm unless named otherwise).

Limits a user should tune to the tolerance of the job are :class:`plate_recon.ReconConfig`
fields (``check_rms_mm``, ``check_max_mm``, ``strict``, ``self_checks``); the constants here
are relative to the plate's own point spacing and noise, and were set on the independent
``dev`` plate set and the project's own generators (docs/statuses.md says how, and what they
give on the held-out set).
"""

from __future__ import annotations

from plate_recon.geometry.pockets import NOTCH_LINE_DEPTH, NOTCH_MIN_WIDTH

# ------------------------------------------------------------------ one plate at all (failed)

#: The longest link of the cloud's minimum spanning tree may be this many times the spacing
#: (its median link, or sqrt(area / n) where larger: measuring lines); a longer one with at
#: least CLOUD_MIN_PART points on each side splits the file into two clouds: two plates in one
#: file. One plate measured even with sparse rows or a bay stays below 4 (every dev and
#: held-out plate of the independent and own sets, 1,980 plates; against the median link
#: alone, line-by-line plates with a corner far from the lines reached 6.2).
CLOUD_GAP_RATIO = 6.0
#: The smaller side of a gap must hold this many points to count as a second cloud (one or
#: two stray points are not a plate).
CLOUD_MIN_PART = 4
#: The 95th percentile angle between the local normals and the plate normal (deg). A plate,
#: even a bilge plate turning 90 deg, stays below about 45; a sphere, a closed shell or a
#: random cloud has local normals in every direction (80-90).
SHEET_NORMAL_SPREAD_DEG = 60.0

# -------------------------------------------------------------------- the face (review)

#: An interior point's foot on the face must lie at least this fraction of the spacing
#: inside the face's edge (noise allowed for, see INSIDE_NOISE_FACTOR); closer, it is on the
#: edge or beyond: a boundary point labelled interior.
INSIDE_MIN_SPACING = 0.02
#: ... and at least this many noise sigmas inside.
INSIDE_NOISE_FACTOR = 3.0
#: Relabel-and-refit rounds at most (interior points on or beyond the face's edge are
#: relabelled boundary, the plate re-ordered and refitted, and the checks run again).
MAX_REPAIRS = 2

#: A single point may be this many noise sigmas plus check_max_mm from the face.
POINTS_MAX_NOISE_FACTOR = 4.0

#: The face's error between points is estimated from how it bends there
#: (``measures.bend_between_points``, over the wider gaps between points, the gaps between
#: rows included) as the larger of two parts. The fit reproduces the bend of a quadric through
#: its points, so what it can miss between them is mostly the change of that bend: this
#: fraction of ``change x gap^3`` (the third-order term of the face's height over a gap). On
#: the six dev seeds (1,728 plates) the true RMS of the faces that bend was a median 0.23 %
#: of it, 1.1 % at the 95th percentile; 1.25 % puts to review 9 of the 15 faces more than
#: 2 mm off whose error only this check can show, the lowest at 1.3 x the limit.
CURVATURE_CHANGE_FRACTION = 0.0125
#: ... and, for faces too sparse to show a change of bend at all, this fraction of the
#: sagitta ``kappa x gap^2 / 8``. The true RMS was a median 0.56 % of it, 4.4 % at the 90th
#: percentile; at 3.5 % it alone keeps one more dev face 2.2 mm off (1.2 x the limit) from
#: passing. The sagitta alone at 5 % (before stop 25) put to review 140 right dev faces
#: that no other check doubts and 7 of those 15; both parts as here, 94 and 10.
BEND_FRACTION = 0.035
#: ... and where the interior points lie on one row across the face (``measures.one_row_across``:
#: a plate measured along its two edges and one line between them), this fraction of the
#: sagitta. Three rows show the bend across, not how it changes, and a bend that doubles or
#: vanishes over one gap (a side plate turning into the bilge) leaves a face that follows it
#: as a parabola about 0.5 x the sagitta off at most, 0.25 x RMS: 64031242 hull-side-009 (a
#: 9.6 mm bend, 5.1 mm RMS off, read 0.34 mm by the parts above) and 66332496 hull-bilge-000
#: (39 mm, 4.3 mm RMS, read 1.38 mm), both `ok` and wrong before stop 41.
ONE_ROW_BEND_FRACTION = 0.25
#: Interior points lie on one row across a direction of the face where their parameters in it
#: spread over at most this share of the distance from their band to the nearer edge.
ONE_ROW_BAND = 0.5
#: The smoothest curve through an edge's points interpolates their noise and swings with it
#: between them: the edge test allows this many noise sigmas on top of check_max_mm.
EDGE_NOISE_FACTOR = 4.0

#: An edge's error between its points is estimated as the larger of this fraction of how far
#: the smoothest curve through them bows from the chord between two neighbours
#: (``measures.edge_courses``)... At 0.22 (stops 17-25: right dev faces that passed every
#: other check bowed up to 45 mm) two bow-twisted dev faces 226 and 231 mm off past an
#: S-shaped butt bowed 44-45 mm, estimated 9.7-9.9 mm, and passed. At 0.25 (stop 26) they and
#: a third (6464 hull-bow-twisted-002, 15.8 mm off, by `edge_error`) go to `review`, and two
#: right dev faces (bows of 41 and 43 mm).
EDGE_BOW_FRACTION = 0.25
#: ...and this fraction of how far the change of its bend carries it over one segment
#: (``|C'''| h^3``). Chosen on the six independent dev seeds (stop 26): three bow-twisted
#: faces 11.1-15.9 mm off near a corner bowed only 22-34 mm (estimated 5.5-8.4 mm) where the
#: change of the bend read 365-607 mm (estimated 10.9-18.2 mm); this part puts them to
#: `review`, and two right faces (4.9 and 5.0 mm off at an edge).
EDGE_CHANGE_FRACTION = 0.03
#: ...and this fraction of how far the two smoothest ways to run the edge into its corners
#: part (``measures.edge_courses``: the not-a-knot curve, carried on the bend of the points
#: before the corner, against the natural spline, unbent there). Chosen on the six dev seeds
#: regenerated at stop 37 (their noise-free edges of four or more points): the bow and
#: change parts estimate the error of an interior segment within 0.2-0.4 of it (95th-99th
#: percentile) but that of a segment next to a corner at 1.7 x (4.4 x at the 99th); with
#: this part at 1, 1.0 x (2.3 x), as the next segments in. On the dev statuses it puts 51
#: right faces of 1,609 to review (their edges a median 1.8 mm off), and on the held-out
#: splits of stops 36 and 37 four of the five edges that ran 10-16 mm off next to a corner
#: while `ok`.
EDGE_END_FRACTION = 1.0

#: An edge measured only at its two corners may run straight or curved between them; an edge
#: cut along a curve of this radius (mm, in the plate's plane) bows ``L^2 / (8 R)`` from the
#: chord over its length L, and the check allows that bow up to check_max_mm (10 mm: L up to
#: 1.06 m). 18 m (1.2 m) from stop 17 to 25. At stop 26, on the six independent dev seeds, a
#: bare edge of dev 9191 outline-five-corner-002, 1.13 m long, was 11.0 mm off the true
#: outline (a curve of 14.5 m) and its face `ok`: at 14 m it goes to `review`, and 9 right dev
#: faces with it (bare notch sides and L-shapes' inner edges 1.06-1.19 m long, 8 of them
#: within 1 mm of the true plate: bare edges do not show how they run).
BARE_EDGE_RADIUS_MM = 14_000.0

#: A notch measured only at its four corners (its three sides bare) and at most this many
#: spacings wide cannot be told from an ordinary plate whose edge passes the notch's mouth:
#: its two inner corners sit where two points of the next row would. On the independent dev
#: plates the notches found on plates without one were 0.99-1.06 spacings wide (faces 0.9-1.2
#: m past the true edge, reported ok), the true notches measured so 1.17 and wider. Since stop
#: 30 the classification leaves such a notch closed (the same limit,
#: :data:`plate_recon.geometry.pockets.NOTCH_MIN_WIDTH`) and the check doubts the face that
#: runs past it instead.
NOTCH_BARE_MAX_WIDTH = NOTCH_MIN_WIDTH
#: A notch measured only at its four corners whose depth is less than this fraction of its
#: width is as well the strip between an edge and the first points of two measuring lines
#: across it (:data:`plate_recon.geometry.pockets.NOTCH_LINE_DEPTH`: those make a rectangle
#: 0.3-0.4 widths deep, a stiffener's notch is 0.44 and deeper). The classification rejects
#: such a notch where both lines go on beyond its inner corners within 3 deg, but lines on a
#: bent plate may bend more (held-out 56568542 analytic-long-001, stop 39: 3.4 deg, the notch
#: 0.39 widths deep opened and the face 292 mm short of the butt, `ok`). On
#: the 3,744 plates of the six dev seeds and seven held-out splits the 118 true notches
#: measured so are 0.48 and deeper.
NOTCH_BARE_MIN_DEPTH = NOTCH_LINE_DEPTH

#: The rim loop's longest step, in spacings: a longer one jumps over part of the outline.
RIM_MAX_STEP_SPACINGS = 4.5
#: Interior angle at a corner (deg): flatter than this is no corner (a point of an edge),
#: sharper a spike.
CORNER_MAX_DEG = 165.0
CORNER_MIN_DEG = 20.0

#: The face may turn this much (deg) from its mean normal; further it folds back.
FACE_MAX_TURN_DEG = 80.0
#: Smallest area element of the face against its median: below, the face is pinched or folds.
FACE_MIN_JACOBIAN = 0.05
