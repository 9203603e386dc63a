"""Tests of cad_export: STEP/IGES round trips in mm, atomic writes, bridges."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from OCP.BRep import BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Surface
from OCP.BRepCheck import BRepCheck_Analyzer
from OCP.GeomAbs import GeomAbs_SurfaceType
from OCP.GeomAPI import GeomAPI_ProjectPointOnSurf
from OCP.gp import gp_Pnt
from OCP.Interface import Interface_Static

import cad_export
from cad_export import read_faces, to_build123d, to_cadquery, write_iges, write_step
from plate_recon.errors import ExportError, PlateReconError
from plate_recon.fitting import fit_coons_surface, occ_face

HAS_CADQUERY = importlib.util.find_spec("cadquery") is not None
HAS_BUILD123D = importlib.util.find_spec("build123d") is not None


def plate_fit(offset=(0.0, 0.0, 0.0), seed: int = 0):
    """A fitted doubly curved plate at ship coordinates (x ~ 85 m), mm."""
    rng = np.random.default_rng(seed)
    origin = np.array([85_000.0, -3_200.0, 4_100.0]) + offset

    def surf(uv):
        u, v = uv[:, 0], uv[:, 1]
        return origin + np.stack([2600 * u + 150 * v, 1900 * v + 60 * u * u,
                                  140 * u * (1 - u) + 90 * v * v], axis=1)

    t = np.linspace(0, 1, 8)
    z, o = np.zeros_like(t), np.ones_like(t)
    chains = [surf(np.stack(c, 1)) for c in ((t, z), (o, t), (1 - t, o), (z, 1 - t))]
    return fit_coons_surface(chains, surf(rng.uniform(0.05, 0.95, (60, 2))))


class Result:
    """Stands in for plate_recon.pipeline.ReconstructionResult (anything with .occ_face())."""

    def __init__(self, fit):
        self.fit = fit

    def occ_face(self):
        return occ_face(self.fit)


@pytest.fixture(scope="module")
def fit():
    return plate_fit()


def sample_points(fit, n: int = 30) -> np.ndarray:
    return fit.evaluate(np.random.default_rng(1).uniform(0, 1, (n, 2)))


def max_distance(face, points: np.ndarray) -> float:
    surface = BRep_Tool.Surface_s(face)
    worst = 0.0
    for p in points:
        proj = GeomAPI_ProjectPointOnSurf(gp_Pnt(*map(float, p)), surface)
        assert proj.IsDone() and proj.NbPoints() > 0
        worst = max(worst, proj.LowerDistance())
    return worst


def check_face(face, fit) -> None:
    assert BRepCheck_Analyzer(face).IsValid()
    assert BRepAdaptor_Surface(face).GetType() == GeomAbs_SurfaceType.GeomAbs_BSplineSurface
    assert max_distance(face, sample_points(fit)) < 1e-6      # mm: no unit or precision loss


@pytest.mark.parametrize(("schema", "mim"), [("AP214", "AUTOMOTIVE_DESIGN"),
                                             ("AP242", "AP242_MANAGED_MODEL")])
def test_step_round_trip_in_mm(tmp_path, fit, schema, mim):
    path = write_step(Result(fit), tmp_path / "plate.step", schema=schema)
    text = path.read_text()
    assert mim in text and "SI_UNIT(.MILLI.,.METRE.)" in text
    faces = read_faces(path)
    assert len(faces) == 1
    check_face(faces[0], fit)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]   # no temp left


def test_iges_round_trip_in_mm_with_entity_128(tmp_path, fit):
    path = write_iges(occ_face(fit), tmp_path / "plate.igs")
    lines = path.read_text().splitlines()
    directory = [ln for ln in lines if len(ln) >= 73 and ln[72] == "D"]
    types = {int(ln[:8]) for ln in directory[::2]}
    assert 128 in types and 144 in types                     # B-spline surface, trimmed
    glob = "".join(ln[:72] for ln in lines if len(ln) >= 73 and ln[72] == "G")
    assert ",2HMM," in glob                                   # unit flag: millimetres
    faces = read_faces(path)
    assert len(faces) == 1
    check_face(faces[0], fit)


def test_session_unit_trap_is_neutralised(tmp_path, fit):
    """A process whose OCCT session unit is metres still writes and reads mm."""
    from cad_export.writers import _init_controllers

    _init_controllers()
    old = Interface_Static.CVal_s("xstep.cascade.unit")
    assert Interface_Static.SetCVal_s("xstep.cascade.unit", "M")
    try:
        for name, writer in (("p.stp", write_step), ("p.iges", write_iges)):
            faces = read_faces(writer(fit_face := occ_face(fit), tmp_path / name))
            check_face(faces[0], fit)
            assert fit_face is not None
        assert Interface_Static.CVal_s("xstep.cascade.unit") == "M"   # restored
    finally:
        Interface_Static.SetCVal_s("xstep.cascade.unit", old)


@pytest.mark.parametrize("writer", [write_step, write_iges])
def test_two_plates_in_one_file(tmp_path, writer):
    a, b = plate_fit(), plate_fit(offset=(4000.0, 0.0, 0.0), seed=3)
    path = writer([Result(a), occ_face(b)], tmp_path / f"two{writer.__name__[-5:]}.out")
    faces = read_faces(path)
    assert len(faces) == 2
    # Each original plate matches one of the faces read back.
    for fit in (a, b):
        assert min(max_distance(f, sample_points(fit, 8)) for f in faces) < 1e-6


def test_failing_write_leaves_nothing(tmp_path, fit, monkeypatch):
    import OCP.STEPControl
    from OCP.IFSelect import IFSelect_ReturnStatus

    class BrokenWriter:
        def Transfer(self, *args):
            return IFSelect_ReturnStatus.IFSelect_RetDone

        def Write(self, name):
            Path(name).write_text("ISO-10303-21; half a file")
            return IFSelect_ReturnStatus.IFSelect_RetFail

    target = tmp_path / "plate.step"
    target.write_text("previous version")
    monkeypatch.setattr(OCP.STEPControl, "STEPControl_Writer", BrokenWriter)
    with pytest.raises(ExportError, match="write"):
        write_step(occ_face(fit), target)
    assert target.read_text() == "previous version"           # old file untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plate.step"]   # no temp file
    monkeypatch.undo()
    with pytest.raises(ExportError):
        write_iges(object(), tmp_path / "bad.igs")
    assert not (tmp_path / "bad.igs").exists()


def test_unwritable_paths_raise_export_error(tmp_path, fit):
    face = occ_face(fit)
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    with pytest.raises(ExportError, match="cannot write"):
        write_step(face, blocker / "sub" / "p.step")  # a folder cannot be made under a file
    assert write_step(face, tmp_path / "new" / "dir" / "p.step").exists()  # missing folders are made
    with pytest.raises(ExportError, match="directory"):
        write_iges(face, tmp_path)
    with pytest.raises(ExportError, match="schema"):
        write_step(face, tmp_path / "p.step", schema="AP999")
    with pytest.raises(ExportError, match="empty"):
        write_step([], tmp_path / "p.step")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file", "new"]
    assert [p.name for p in (tmp_path / "new" / "dir").iterdir()] == ["p.step"]


def test_read_errors(tmp_path):
    with pytest.raises(ExportError, match="no such file"):
        read_faces(tmp_path / "missing.step")
    junk = tmp_path / "junk.txt"
    junk.write_text("hello")
    with pytest.raises(ExportError, match="STEP or IGES"):
        read_faces(junk)
    bad = tmp_path / "bad.step"
    bad.write_text("not a step file at all")
    with pytest.raises(ExportError):
        read_faces(bad)


@pytest.mark.skipif(not HAS_BUILD123D, reason="build123d not installed")
def test_to_build123d(tmp_path, fit):
    import build123d

    face = occ_face(fit)
    b3d = to_build123d(Result(fit))
    assert isinstance(b3d, build123d.Face)
    assert b3d.area == pytest.approx(build123d.Face(face).area, rel=1e-12)
    # build123d faces are accepted by the writers (.wrapped).
    check_face(read_faces(write_step(b3d, tmp_path / "b.step"))[0], fit)


@pytest.mark.skipif(not HAS_CADQUERY, reason="cadquery not installed (see docs/cadquery.md)")
def test_to_cadquery(tmp_path, fit):
    import cadquery

    cq_face = to_cadquery(occ_face(fit))
    assert isinstance(cq_face, cadquery.Face)
    assert cq_face.isValid()
    assert cq_face.Area() > 2600 * 1900 * 0.99
    check_face(read_faces(write_iges(cq_face, tmp_path / "c.igs"))[0], fit)


@pytest.mark.skipif(HAS_CADQUERY, reason="cadquery is installed")
def test_to_cadquery_without_cadquery_explains_install(fit):
    with pytest.raises(PlateReconError, match="separate environment"):
        to_cadquery(occ_face(fit))


def test_cad_export_imports_without_build123d():
    code = ("import sys; sys.modules['build123d'] = None\n"
            "import cad_export\n"
            "from plate_recon.errors import PlateReconError\n"
            "try:\n"
            "    cad_export.to_build123d(None)\n"
            "except PlateReconError as e:\n"
            "    print('OK', 'build123d is not installed' in str(e))\n")
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, timeout=120, check=True)
    assert out.stdout.strip() == "OK True"
    assert "build123d" not in cad_export.writers.__dict__


# ------------------------------------------------------------------ trimmed faces (issue 12)


@pytest.fixture(scope="module")
def holed():
    """A trimmed fit of a four-sided plate with two holes and its OCCT face."""
    from plate_recon.lab.labelled import fit_labelled_trimmed
    from plate_recon.lab.outlines import analytic_outline_plate

    plate = analytic_outline_plate(5, kind="hole2", surface_kind="rolled-bent", n_points=80,
                                   turn_deg=40.0)
    fit = fit_labelled_trimmed(plate)
    return fit, fit.occ_face()


def _face_area(face) -> float:
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    props = GProp_GProps()
    BRepGProp.SurfaceProperties_s(face, props)
    return props.Mass()


def _hole_centres_out(face, fit) -> bool:
    """The centre of each hole (its loop's uv centroid, put on the surface) lies outside
    ``face`` (classified on the face's own surface after projecting onto it)."""
    from OCP.BRepClass import BRepClass_FaceClassifier
    from OCP.gp import gp_Pnt2d
    from OCP.TopAbs import TopAbs_OUT

    surface = BRep_Tool.Surface_s(face)
    for loop in fit.loops_uv()[1:]:
        centre = fit.evaluate(loop.mean(axis=0)[None])[0]
        proj = GeomAPI_ProjectPointOnSurf(gp_Pnt(*map(float, centre)), surface)
        assert proj.IsDone() and proj.NbPoints() > 0
        u, v = proj.LowerDistanceParameters()
        if BRepClass_FaceClassifier(face, gp_Pnt2d(u, v), 1e-7).State() != TopAbs_OUT:
            return False
    return True


def _check_trimmed_read_back(face, fit) -> None:
    from plate_recon.fitting.occ_trimmed import wire_counts

    assert BRepCheck_Analyzer(face).IsValid()
    assert wire_counts(face) == (1, len(fit.holes))
    assert _face_area(face) == pytest.approx(fit.area, rel=1e-5)
    assert max_distance(face, fit.evaluate(fit.uv[::5])) < 1e-6        # same surface, mm
    assert _hole_centres_out(face, fit)                                 # holes still open


@pytest.mark.parametrize("schema", ["AP214", "AP242"])
def test_trimmed_step_round_trip_keeps_wires(tmp_path, holed, schema):
    fit, face = holed
    path = write_step(fit, tmp_path / "holed.step", schema=schema)      # the fit itself
    text = path.read_text()
    assert text.count("ADVANCED_FACE") == 1
    assert text.count("FACE_BOUND") + text.count("FACE_OUTER_BOUND") >= 3   # outline + 2 holes
    assert "PCURVE" in text
    faces = read_faces(path)
    assert len(faces) == 1
    _check_trimmed_read_back(faces[0], fit)


def test_trimmed_iges_round_trip_with_entities_144_and_142(tmp_path, holed):
    fit, face = holed
    path = write_iges(face, tmp_path / "holed.igs")
    lines = path.read_text().splitlines()
    directory = [ln for ln in lines if len(ln) >= 73 and ln[72] == "D"]
    types = [int(ln[:8]) for ln in directory[::2]]
    assert types.count(144) == 1 and types.count(128) == 1   # trimmed surface on a B-spline
    assert types.count(142) == 3                              # curve on surface: outline + holes
    faces = read_faces(path)
    assert len(faces) == 1
    _check_trimmed_read_back(faces[0], fit)


@pytest.mark.skipif(not HAS_BUILD123D, reason="build123d not installed")
def test_trimmed_to_build123d_has_inner_wires(tmp_path, holed):
    import build123d

    fit, face = holed
    b3d = to_build123d(face)
    assert isinstance(b3d, build123d.Face) and b3d.is_valid
    assert len(b3d.inner_wires()) == 2
    assert b3d.area == pytest.approx(fit.area, rel=1e-5)
    back = read_faces(write_step(b3d, tmp_path / "b.step"))[0]
    assert len(build123d.Face(back).inner_wires()) == 2


@pytest.mark.skipif(not HAS_CADQUERY, reason="cadquery not installed (see docs/cadquery.md)")
def test_trimmed_to_cadquery_has_inner_wires(tmp_path, holed):
    import cadquery

    fit, face = holed
    cq_face = to_cadquery(face)
    assert isinstance(cq_face, cadquery.Face) and cq_face.isValid()
    assert len(cq_face.innerWires()) == 2
    assert cq_face.Area() == pytest.approx(fit.area, rel=1e-5)
    _check_trimmed_read_back(read_faces(write_iges(cq_face, tmp_path / "c.igs"))[0], fit)
