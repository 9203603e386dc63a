"""The wing that makes and judges data, apart from the pipeline: labelled plate generators
(:mod:`synthetic`, the training generator; :mod:`hulls`, plates cut from real hull surfaces),
the held-out sets (:mod:`datasets`), the fit with a known boundary (:mod:`labelled`), the
error against the true plate (:mod:`truth`), training (:mod:`training`) and evaluation
(:mod:`evaluate`). The pipeline never imports this package; it imports the pipeline.
"""
