"""Tests of plate_recon.lab.hulls on a B-spline surface built here and a tiny bundled IGES hull."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from plate_recon.errors import InputError, PlateReconError
from plate_recon.lab import hulls
from plate_recon.lab import synthetic as syn
from plate_recon.labels import CORNER, INTERIOR

DATA = Path(__file__).parent / "data"
TINY = DATA / "tiny_hull.iges"


@pytest.fixture(scope="module")
def bilge_face():
    """A 20 m x ~8 m full-scale bilge-like B-spline face (radius 5 m turn, slight taper)."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace

    nx, ng = 6, 5
    poles = np.zeros((nx, ng, 3))
    for i in range(nx):
        x = 30_000.0 + 20_000.0 * i / (nx - 1)
        taper = 1.0 - 0.1 * ((i - 2.5) / 2.5) ** 2
        for j in range(ng):
            th = 0.5 * np.pi * j / (ng - 1)
            poles[i, j] = (x, taper * (8_000 + 5_000 * np.cos(th)), 1_000 + 5_000 * np.sin(th))
    mk = BRepBuilderAPI_MakeFace(hulls.bspline_surface(poles), 1e-6)
    assert mk.IsDone()
    return mk.Face()


def _on_surface_distance(face, pts):
    from OCP.BRep import BRep_Tool
    from OCP.GeomAPI import GeomAPI_ProjectPointOnSurf
    from OCP.gp import gp_Pnt

    surf = BRep_Tool.Surface_s(face)
    out = []
    for p in pts:
        proj = GeomAPI_ProjectPointOnSurf(gp_Pnt(*p.tolist()), surf)
        assert proj.NbPoints() > 0
        out.append(proj.LowerDistance())
    return np.array(out)


def test_hull_plate_size_labels_and_true_surface(bilge_face):
    p = hulls.hull_plate(bilge_face, 3, size_mm=(2500.0, 8000.0), spacing_mm=600.0)
    assert p.kind == "hull" and (p.labels == CORNER).sum() == 4
    assert sorted(p.loop.tolist()) == np.flatnonzero(p.labels != INTERIOR).tolist()
    t = np.linspace(0, 1, 100)
    lengths = [syn._polyline_lengths(p.surface(syn.edge_uv(e, t)))[-1] for e in range(4)]
    # the curvilinear quad keeps its size: edges within the corner jitter of the target
    assert lengths[0] == pytest.approx(8000, rel=0.2) and lengths[2] == pytest.approx(8000, rel=0.2)
    assert lengths[1] == pytest.approx(2500, rel=0.2) and lengths[3] == pytest.approx(2500, rel=0.2)
    # the length runs along the ship (x)
    d0 = p.points[p.corners[1]] - p.points[p.corners[0]]
    assert abs(d0[0]) > 0.8 * np.linalg.norm(d0)
    # every point is on the OCCT surface, and surface(uv) reproduces it
    assert _on_surface_distance(bilge_face, p.points).max() < 1e-6
    np.testing.assert_allclose(p.surface(p.uv), p.points, atol=1e-9)
    dense = hulls.true_patch_samples(p, 12)
    assert dense.shape == (144, 3)
    assert _on_surface_distance(bilge_face, dense[::7]).max() < 1e-6
    np.testing.assert_allclose(dense[0], p.points[p.corners[0]], atol=1e-9)
    np.testing.assert_allclose(dense[-1], p.points[p.corners[2]], atol=1e-9)


def test_hull_plate_reproducible_layouts_and_noise(bilge_face):
    a = hulls.hull_plate(bilge_face, 8, size_mm=(2200.0, 6000.0), layout="lines")
    b = hulls.hull_plate(bilge_face, 8, size_mm=(2200.0, 6000.0), layout="lines")
    np.testing.assert_array_equal(a.points, b.points)
    assert syn.N_POINTS[0] <= a.n <= syn.N_POINTS[1]
    assert len(np.unique(a.uv[:, 0])) <= a.n / 4  # frame lines
    n = hulls.hull_plate(bilge_face, 8, size_mm=(2200.0, 6000.0), noise_mm=1.5)
    assert (n.points - n.surface(n.uv)).std() == pytest.approx(1.5, rel=0.25)


def test_hull_plate_too_big_raises(bilge_face):
    with pytest.raises(PlateReconError, match="fits"):
        hulls.hull_plate(bilge_face, 0, size_mm=(9000.0, 30000.0), max_tries=5)
    with pytest.raises(ValueError):
        hulls.hull_plate(bilge_face, 0, size_mm=(2000.0, 5000.0), layout="spiral")


def test_load_hull_units_scale_and_skipping():
    from OCP.Interface import Interface_Static

    model = hulls.load_hull(TINY, scale=1.0)
    Interface_Static.SetCVal_s("xstep.cascade.unit", "M")  # a caller's setting ...
    try:
        full = hulls.load_hull(TINY, scale=40.0)
        assert Interface_Static.CVal_s("xstep.cascade.unit") == "M"  # ... is restored
    finally:
        Interface_Static.SetCVal_s("xstep.cascade.unit", "MM")
    assert [f.surface_type for f in full] == ["bspline", "bspline", "revolution"]
    # the file is in metres; faces come back in mm: the model strake is 600 mm long
    ev = hulls._evaluator(model[0].surface)
    u0, u1, v0, v1 = model[0].uv_bounds
    ends = ev(np.array([[u0, v0], [u1, v0]]))
    assert ends[1, 0] - ends[0, 0] == pytest.approx(600.0, rel=1e-6)
    np.testing.assert_allclose(
        hulls._evaluator(full[0].surface)(np.array([[u0, v0]])), 40.0 * ends[:1], rtol=1e-9
    )
    for m, f in zip(model, full):
        assert f.area_mm2 == pytest.approx(1600.0 * m.area_mm2, rel=1e-6)
    usable = hulls.usable_faces(full)
    assert [f.index for f in usable] == [0]  # tiny and revolution faces skipped


def test_load_hull_errors(tmp_path):
    with pytest.raises(InputError, match="no such"):
        hulls.load_hull(tmp_path / "none.iges", scale=1.0)
    with pytest.raises(InputError, match="unknown hull"):
        hulls.load_hull(TINY)
    with pytest.raises(InputError, match="scale"):
        hulls.load_hull(TINY, scale=0.0)


def test_hull_dataset_reproducible(tmp_path):
    shutil.copy(TINY, tmp_path / "wigley.iges")  # scale x 40 from HULL_SCALES
    a = hulls.hull_dataset(tmp_path, n_plates=3, seed=2)
    b = hulls.hull_dataset(tmp_path, n_plates=3, seed=2)
    assert [p.name for p in a] == ["wigley-f0-00000", "wigley-f0-00001", "wigley-f0-00002"]
    for pa, pb in zip(a, b):
        np.testing.assert_array_equal(pa.points, pb.points)
        assert syn.N_POINTS[0] <= pa.n <= syn.N_POINTS[1]
        assert pa.meta["hull"] == "wigley"
    with pytest.raises(InputError):
        hulls.hull_dataset(tmp_path / "empty", n_plates=1, seed=0)


def test_bundled_kcs_plate():
    p = syn.read_plate(DATA / "kcs_bilge_plate.csv")
    assert p.kind == "hull" and 70 <= p.n <= 400
    assert (p.labels == CORNER).sum() == 4
    assert sorted(p.loop.tolist()) == np.flatnonzero(p.labels != INTERIOR).tolist()
    # full scale, ship coordinates: a bilge plate some 80 m forward of midships
    assert np.ptp(p.points, axis=0).max() > 5_000.0
    assert p.points[:, 0].mean() > 50_000.0


def test_bspline_surface_rejects_bad_poles():
    with pytest.raises(InputError):
        hulls.bspline_surface(np.zeros((1, 3, 3)))
