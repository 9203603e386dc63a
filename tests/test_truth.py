"""Deviation from the true surface and edge (plate_recon.lab.truth)."""

from dataclasses import replace

import numpy as np
import pytest

from plate_recon.errors import InputError
from plate_recon.lab.labelled import fit_labelled
from plate_recon.lab.synthetic import LabelledPlate
from plate_recon.lab.truth import edge_inplane_floor, polyline_offsets, true_deviation

LENGTH, WIDTH = 4000.0, 2000.0


def _flat_plate(k: int = 9) -> LabelledPlate:
    """A flat LENGTH x WIDTH mm rectangle z = 0 measured on a k x k grid (exact points)."""
    def surface(uv):
        uv = np.asarray(uv, dtype=float)
        return np.stack([LENGTH * uv[:, 0], WIDTH * uv[:, 1], np.zeros(len(uv))], 1)

    g = np.linspace(0.0, 1.0, k)
    uu, vv = np.meshgrid(g, g, indexing="ij")
    uv = np.stack([uu.ravel(), vv.ravel()], 1)
    ids = np.arange(k * k).reshape(k, k)                      # ids[i, j]: u = g[i], v = g[j]
    loop = np.concatenate([ids[:-1, 0], ids[-1, :-1], ids[:0:-1, -1], ids[0, :0:-1]])
    corners = np.array([ids[0, 0], ids[-1, 0], ids[-1, -1], ids[0, -1]])
    labels = np.zeros(k * k, dtype=np.int8)
    labels[loop] = 1
    labels[corners] = 2
    return LabelledPlate(name="flat", kind="plane", points=surface(uv), labels=labels,
                         surface=surface, corners=corners, loop=loop, uv=uv)


@pytest.fixture(scope="module")
def flat():
    plate = _flat_plate()
    return plate, fit_labelled(plate)


def test_exact_fit_has_no_deviation(flat):
    plate, fit = flat
    dev = true_deviation(fit, plate)
    for value in (dev.true_rms, dev.true_max, dev.interior_rms, dev.edge_rms, dev.edge_max,
                  dev.edge_normal_rms, dev.edge_inplane_rms):
        assert value < 1e-6


def test_lifted_face_is_a_normal_error_everywhere(flat):
    plate, fit = flat
    dev = true_deviation(replace(fit, poles=fit.poles + [0.0, 0.0, 0.7]), plate)
    assert dev.interior_rms == pytest.approx(0.7, abs=1e-6)
    assert dev.edge_normal_rms == pytest.approx(0.7, abs=1e-6)
    assert dev.edge_rms == pytest.approx(0.7, abs=1e-6)
    assert dev.edge_inplane_rms < 1e-5


def test_longer_face_is_an_inplane_edge_error_only(flat):
    plate, fit = flat
    eps = 1e-3                                   # 4 mm longer: each short edge 2 mm out
    poles = fit.poles.copy()
    poles[..., 0] = LENGTH / 2 + (1 + eps) * (poles[..., 0] - LENGTH / 2)
    dev = true_deviation(replace(fit, poles=poles), plate, grid=41)
    # The 2 x 39 inner samples of the two short edges are 2 mm off; the 4 corners lie on the
    # (longer) long edges, as do the 2 x 39 samples of the long edges.
    assert dev.edge_inplane_rms == pytest.approx(2.0 * np.sqrt(78 / 160), rel=1e-6)
    assert dev.edge_normal_rms < 1e-6
    assert dev.interior_rms < 1e-6
    assert dev.true_rms < 1e-6


def test_polyline_offsets_are_exact_per_segment():
    line = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [10.0, 10.0, 0.0]])
    pts = np.array([[5.0, 3.0, 0.0], [12.0, 5.0, 1.0], [-2.0, 0.0, 0.0]])
    off = polyline_offsets(pts, line)
    np.testing.assert_allclose(off, [[0.0, -3.0, 0.0], [-2.0, 0.0, -1.0], [2.0, 0.0, 0.0]])


@pytest.mark.parametrize("k", [5, 9, 17])
def test_inplane_floor_of_evenly_spaced_edges(k):
    # Least-squares line through k evenly spaced points: leverage 1/k + (s - 1/2)^2 / Sxx,
    # Sxx = k (k + 1) / (12 (k - 1)); averaged over 41 even s, mean (s - 1/2)^2 = 42 / 480.
    expected = np.sqrt(1 / k + (42 / 480) * 12 * (k - 1) / (k * (k + 1)))
    assert edge_inplane_floor(_flat_plate(k)) == pytest.approx(expected, rel=1e-12)


def test_inplane_floor_falls_with_more_edge_points():
    floors = [edge_inplane_floor(_flat_plate(k)) for k in (5, 9, 17, 33)]
    assert all(a > b for a, b in zip(floors, floors[1:]))


def test_plates_without_truth_are_refused(flat):
    plate, fit = flat
    with pytest.raises(InputError, match="no true surface"):
        true_deviation(fit, replace(plate, surface=None))
    with pytest.raises(InputError, match="no boundary loop"):
        edge_inplane_floor(replace(plate, loop=None))
    with pytest.raises(ValueError, match="grid"):
        true_deviation(fit, plate, grid=2)


def test_polyline_offsets_match_brute_force_on_a_dense_curve():
    rng = np.random.default_rng(4)
    t = np.linspace(0.0, 3.0, 801)
    line = np.stack([1000 * np.cos(t), 1000 * np.sin(t), 50 * t], 1)
    pts = rng.normal(0.0, 800.0, (300, 3))
    a, ab = line[:-1], np.diff(line, axis=0)
    tt = np.clip(np.einsum("pkj,kj->pk", pts[:, None] - a, ab) / np.sum(ab * ab, 1), 0, 1)
    off = a + tt[..., None] * ab - pts[:, None]
    brute = off[np.arange(len(pts)), np.argmin(np.sum(off ** 2, -1), axis=1)]
    np.testing.assert_allclose(polyline_offsets(pts, line), brute, atol=1e-9)


def _curved_plate():
    """The flat plate bent into a 1.5 m radius cylinder across its width (true samples)."""
    plate = _flat_plate(7)

    def surface(uv):
        uv = np.asarray(uv, dtype=float)
        a = WIDTH / 1500.0 * uv[:, 1]
        return np.stack([LENGTH * uv[:, 0], 1500.0 * np.sin(a), 1500.0 * (1 - np.cos(a))], 1)

    return replace(plate, surface=surface, points=surface(plate.uv))


def test_face_deviation_of_our_face_is_true_deviation():
    from plate_recon.fitting import occ_face
    from plate_recon.lab.peer import face_true_deviation

    plate = _curved_plate()
    fit = fit_labelled(plate)
    ours, occ = true_deviation(fit, plate, grid=21), face_true_deviation(occ_face(fit), plate, grid=21)
    assert ours.true_rms > 1e-3                      # a real (small) error, not an exact fit
    for name in ("true_rms", "true_max", "interior_rms", "edge_rms", "edge_max",
                 "edge_normal_rms", "edge_inplane_rms"):
        assert getattr(occ, name) == pytest.approx(getattr(ours, name), rel=1e-4, abs=1e-6)


def test_make_surface_peer_on_the_same_chains():
    from plate_recon.errors import FitError
    from plate_recon.lab.peer import face_sample_distances, face_true_deviation, labelled_peer_face, peer_face

    plate = _curved_plate()
    face = labelled_peer_face(plate)
    dev = face_true_deviation(face, plate, grid=21)
    # OCCT plate filling through 4 splines and 25 interior points of a 1.5 m radius bend:
    # within a millimetre of it (measured 0.02 mm RMS), its corners on the measured ones.
    assert dev.true_rms < 1.0 and dev.edge_rms < 1.0
    corners = plate.points[plate.corners]
    np.testing.assert_allclose(face_sample_distances(face, corners), 0.0, atol=1e-4)
    with pytest.raises(FitError, match="4 boundary chains"):
        peer_face([corners[:2]] * 3, np.zeros((0, 3)))
