"""Geometry shared by the pipeline steps (below them: the steps import it, it imports none of
them): cloud frames and neighbourhoods (:mod:`.frames`), B-spline evaluation (:mod:`.bspline`),
the plate's surface triangulation and rim loops (:mod:`.triangulation`)."""
