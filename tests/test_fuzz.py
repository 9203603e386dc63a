"""Fuzz the readers, the pipeline and the CLI: any input gives a result or a PlateReconError.

Bounded (small max_examples, no deadline surprises) so that the file runs in well under 60 s.
"""

from __future__ import annotations

import os
import struct
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from plate_recon.cli import main
from plate_recon.errors import PlateReconError
from plate_recon.io import PointCloud, read_points
from plate_recon.pipeline import reconstruct

# FUZZ_SCALE=20 pytest tests/test_fuzz.py runs 20 times as many examples (a deeper, slower run).
_SCALE = max(1, int(os.environ.get("FUZZ_SCALE", "1")))
FAST = settings(max_examples=60 * _SCALE, deadline=None, suppress_health_check=[HealthCheck.too_slow])
SLOW = settings(max_examples=25 * _SCALE, deadline=None, suppress_health_check=[HealthCheck.too_slow])

_TOKENS = st.sampled_from(
    ["0", "1", "-2.5", "1e9", "1e308", "1e309", "-0", "nan", "inf", "-inf", "x", "y", "z", "label",
     "2", "#", "# kind=side", ",", ";", "\t", " ", "  ", "1,5", "0x10", "+", "e", ".", "\u00e9", "\x00"]
)
_LINES = st.lists(_TOKENS, max_size=6).map(" ".join)
TEXT = st.lists(_LINES, max_size=12).map("\n".join)


def _read(path: Path) -> PointCloud | None:
    try:
        cloud = read_points(path)
    except PlateReconError as exc:
        assert str(exc), "an error must say what is wrong"
        return None
    assert cloud.points.ndim == 2 and cloud.points.shape[1] == 3 and len(cloud.points) > 0
    assert np.isfinite(cloud.points).all()
    return cloud


@FAST
@given(text=TEXT, suffix=st.sampled_from([".xyz", ".csv", ".txt", ".pts"]))
def test_text_reader_never_crashes(text, suffix):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"f{suffix}"
        path.write_text(text, encoding="utf-8")
        _read(path)


@FAST
@given(data=st.binary(max_size=300), suffix=st.sampled_from([".xyz", ".ply", ".npy", ".csv"]))
def test_any_bytes_never_crash_a_reader(data, suffix):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"f{suffix}"
        path.write_bytes(data)
        _read(path)


_PLY_TYPE = st.sampled_from(["float", "double", "int", "uchar", "short", "float32", "bogus"])


@FAST
@given(
    fmt=st.sampled_from(["ascii", "binary_little_endian", "binary_big_endian", "binary"]),
    count=st.one_of(st.integers(-2, 6), st.just(10**12), st.sampled_from(["x", "3.5"])),
    props=st.lists(st.tuples(_PLY_TYPE, st.sampled_from(["x", "y", "z", "w"])), max_size=5),
    body=st.binary(max_size=120),
    ascii_body=st.lists(st.lists(_TOKENS, max_size=4).map(" ".join), max_size=5).map("\n".join),
)
def test_ply_reader_never_crashes(fmt, count, props, body, ascii_body):
    header = [f"ply\nformat {fmt} 1.0\nelement vertex {count}"]
    header += [f"property {t} {n}" for t, n in props]
    data = ("\n".join(header) + "\nend_header\n").encode()
    data += ascii_body.encode("utf-8", "replace") if fmt == "ascii" else body
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "f.ply"
        path.write_bytes(data)
        _read(path)


@FAST
@given(
    array=st.one_of(
        arrays(np.float64, st.tuples(st.integers(0, 5), st.integers(0, 5))),
        arrays(np.int16, st.tuples(st.integers(0, 5), st.integers(3, 4))),
        arrays(np.float32, st.integers(0, 4)),
        st.just(np.array([["a", "b", "c"]])),
        st.just(np.zeros((2, 2, 3))),
    )
)
def test_npy_reader_never_crashes(array):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "f.npy"
        np.save(path, array)
        _read(path)


def _plate_like(draw) -> np.ndarray:
    """A grid plate (sometimes broken: offsets, duplicates, NaN, collinear, scaled)."""
    nu, nv = draw(st.integers(2, 7)), draw(st.integers(1, 7))
    u, v = np.meshgrid(np.linspace(0, 1, nu), np.linspace(0, 1, nv))
    size = draw(st.sampled_from([1e-9, 1e-3, 1.0, 2000.0, 1e7]))
    bend = draw(st.floats(-0.3, 0.3))
    pts = np.column_stack([u.ravel(), v.ravel() * draw(st.sampled_from([1.0, 1e-4, 0.0])),
                           bend * (u.ravel() - 0.5) ** 2]) * size
    offset = draw(st.sampled_from([0.0, 1e9, -3e12, 1e15]))
    pts = pts + offset
    dup = draw(st.integers(0, 3))
    pts = np.vstack([pts] + [pts[:1]] * dup)
    if draw(st.booleans()) and len(pts):
        pts[draw(st.integers(0, len(pts) - 1)), draw(st.integers(0, 2))] = draw(
            st.sampled_from([np.nan, np.inf, -np.inf, 1e300]))
    return pts


def _warped_plate(draw) -> np.ndarray:
    """A plausible plate: jittered warped grid plus random interior points, often fittable."""
    seed = draw(st.integers(0, 2**16))
    rng = np.random.default_rng(seed)
    nu, nv = draw(st.integers(3, 9)), draw(st.integers(3, 9))
    u, v = np.meshgrid(np.linspace(0, 1, nu), np.linspace(0, 1, nv))
    uv = np.column_stack([u.ravel(), v.ravel()])
    uv = uv + rng.normal(0, draw(st.sampled_from([0.0, 0.01, 0.05])), uv.shape)
    uv = np.vstack([uv, rng.uniform(0, 1, (draw(st.integers(0, 30)), 2))])
    a, b = draw(st.floats(100, 5000)), draw(st.floats(100, 5000))
    warp = draw(st.floats(-500, 500))
    z = warp * ((uv[:, 0] - 0.5) ** 2 - 0.5 * (uv[:, 1] - 0.3) ** 2)
    pts = np.column_stack([a * uv[:, 0], b * uv[:, 1], z])
    pts = pts + rng.normal(0, draw(st.sampled_from([0.0, 0.5, 20.0])), pts.shape)
    return pts + draw(st.sampled_from([0.0, 1e9]))


@st.composite
def clouds(draw) -> np.ndarray:
    kind = draw(st.sampled_from(["plate", "warped", "warped", "random"]))
    if kind == "plate":
        return _plate_like(draw)
    if kind == "warped":
        return _warped_plate(draw)
    return draw(arrays(np.float64, st.tuples(st.integers(0, 40), st.just(3)),
                       elements=st.one_of(st.floats(-1e6, 1e6), st.sampled_from([np.nan, np.inf]))))


@SLOW
@given(points=clouds())
def test_pipeline_raises_only_project_errors(points):
    try:
        result = reconstruct(points)
    except PlateReconError as exc:
        assert str(exc)
        return
    assert np.isfinite(result.rmse) and np.isfinite(result.max_error)
    assert len(result.distances) == len(points)


@pytest.fixture(scope="module")
def cli_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("cli")


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=TEXT)
def test_cli_exits_with_a_message_not_a_traceback(cli_dir, capsys, text):
    path = cli_dir / "in.xyz"
    path.write_text(text, encoding="utf-8")
    code = main(["reconstruct", str(path), "-o", str(cli_dir / "out.step")])
    err = capsys.readouterr().err
    if code == 3:  # written, but a self-check puts the plate to review
        assert err.startswith("plate-recon: review: ") and (cli_dir / "out.step").exists()
    elif code != 0:
        assert code == 1
        assert err.startswith("plate-recon: error: ") and "Traceback" not in err
        assert "internal error" not in err
        assert not (cli_dir / "out.step").exists()
    (cli_dir / "out.step").unlink(missing_ok=True)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(points=st.composite(lambda draw: _warped_plate(draw))(), cut=st.integers(0, 400))
def test_cli_on_plates_and_truncated_plates(cli_dir, capsys, points, cut):
    path = cli_dir / "plate.xyz"
    text = "\n".join(f"{x:.6f} {y:.6f} {z:.6f}" for x, y, z in points)
    path.write_text(text[: len(text) - cut])
    out = cli_dir / "plate.step"
    code = main(["reconstruct", str(path), "-o", str(out)])
    err = capsys.readouterr().err
    assert code in (0, 1, 3)  # 3: written, but a self-check puts the plate to review
    if code == 0:
        assert out.stat().st_size > 0
    elif code == 3:
        assert out.stat().st_size > 0 and err.startswith("plate-recon: review: ")
    else:
        assert err.startswith("plate-recon: error: ") and "internal error" not in err
        assert not out.exists()
    out.unlink(missing_ok=True)


def test_binary_ply_of_nan_is_rejected(tmp_path):
    path = tmp_path / "n.ply"
    path.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty double x\n"
                     b"property double y\nproperty double z\nend_header\n"
                     + struct.pack("<ddd", 0.0, float("nan"), 1.0))
    with pytest.raises(PlateReconError, match="not finite"):
        read_points(path)
