"""Readers: every format, units, and every error names the file, line and problem."""

from __future__ import annotations

import json
import os
import struct
from pathlib import Path

import numpy as np
import pytest

from plate_recon.errors import InputError
from plate_recon.io import atomic_write, read_points, write_text_atomic

PTS = np.array([[0.0, 0.0, 0.0], [1000.5, 2.0, -3.25], [5.0, 6e3, 7.0]])


def test_whitespace_xyz(tmp_path):
    f = tmp_path / "p.xyz"
    f.write_text("\n".join(" ".join(f"{v:.17g}" for v in p) for p in PTS) + "\n")
    cloud = read_points(f)
    np.testing.assert_array_equal(cloud.points, PTS)
    assert cloud.labels is None and cloud.units == "mm" and cloud.name == "p"


def test_csv_with_header_and_label_and_comment(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("# kind=bilge\nlabel,x,y,z\n2,0,0,0\n1,1000.5,2,-3.25\n0,5,6000,7\n")
    cloud = read_points(f)
    np.testing.assert_array_equal(cloud.points, PTS)
    np.testing.assert_array_equal(cloud.labels, [2, 1, 0])
    assert cloud.kind == "bilge"


def test_first_three_numeric_columns_after_a_name(tmp_path):
    f = tmp_path / "p.txt"
    f.write_text("P1; 0; 0; 0; 9\nP2; 1000.5; 2; -3.25; 9\nP3; 5; 6000; 7; 9\n")
    np.testing.assert_array_equal(read_points(f).points, PTS)


def test_units_m_scales_to_mm(tmp_path):
    f = tmp_path / "p.xyz"
    f.write_text("1 2 3\n0.5 0 0\n")
    np.testing.assert_allclose(read_points(f, units="m").points, [[1000, 2000, 3000], [500, 0, 0]])


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian", "binary_big_endian"])
def test_ply(tmp_path, fmt):
    f = tmp_path / "p.ply"
    header = (f"ply\nformat {fmt} 1.0\nelement vertex {len(PTS)}\nproperty double x\n"
              "property double y\nproperty double z\nproperty uchar red\nelement face 0\n"
              "property list uchar int vertex_indices\nend_header\n").encode()
    if fmt == "ascii":
        body = "".join(f"{float(x)!r} {float(y)!r} {float(z)!r} 7\n" for x, y, z in PTS).encode()
    else:
        order = "<" if fmt == "binary_little_endian" else ">"
        body = b"".join(struct.pack(order + "dddB", *p, 7) for p in PTS)
    f.write_bytes(header + body)
    np.testing.assert_array_equal(read_points(f).points, PTS)


def test_npy(tmp_path):
    f = tmp_path / "p.npy"
    np.save(f, np.hstack([PTS, np.ones((3, 1))]))
    np.testing.assert_array_equal(read_points(f).points, PTS)


@pytest.mark.parametrize(
    ("name", "content", "message", "line"),
    [
        ("empty.xyz", "", "holds no points", None),
        ("blank.xyz", "\n\n  \n", "holds no points", None),
        ("header_only.csv", "x,y,z\n", "only a header", None),
        ("words.xyz", "0 0 0\n1 1 1\nfoo bar baz\n", "'foo' is not a number", 3),
        ("two_cols.xyz", "0 0\n", "expected three numbers", 1),
        ("truncated.xyz", "0 0 0\n1 1 1\n2 2\n", "truncated line", 3),
        ("nan.xyz", "0 0 0\n1 nan 1\n", "NaN or infinite", 2),
        ("inf.csv", "x,y,z\n0,0,0\n1,1,inf\n", "NaN or infinite", 3),
        ("badlabel.csv", "x,y,z,label\n0,0,0,7\n", "label '7'", 2),
        ("points.dat", "0 0 0\n", "unknown point file type", None),
    ],
)
def test_text_errors_name_file_line_problem(tmp_path, name, content, message, line):
    f = tmp_path / name
    f.write_text(content)
    with pytest.raises(InputError) as err:
        read_points(f)
    assert message in str(err.value)
    assert str(f) in str(err.value)
    assert err.value.line == line
    if line is not None:
        assert f"line {line}" in str(err.value)


def test_binary_garbage_in_text_file(tmp_path):
    f = tmp_path / "g.xyz"
    f.write_bytes(b"\x00\x01\x02garbage")
    with pytest.raises(InputError, match="binary data"):
        read_points(f)


def test_missing_file_and_folder(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_points(tmp_path / "nope.xyz")
    with pytest.raises(InputError, match="is a folder"):
        read_points(tmp_path)


def test_unknown_unit(tmp_path):
    f = tmp_path / "p.xyz"
    f.write_text("0 0 0\n")
    with pytest.raises(InputError, match="unknown unit 'furlong'"):
        read_points(f, units="furlong")


def test_ply_errors(tmp_path):
    f = tmp_path / "t.ply"
    f.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 10\nproperty float x\n"
                  b"property float y\nproperty float z\nend_header\n" + b"\x00" * 20)
    with pytest.raises(InputError, match="truncated PLY: header says 10 vertices"):
        read_points(f)
    f.write_bytes(b"plx\n")
    with pytest.raises(InputError, match="not a PLY file"):
        read_points(f)
    f.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                  b"property float z\nend_header\n0 0 0\n1 q 1\n")
    with pytest.raises(InputError, match="line 9"):
        read_points(f)


def test_npy_errors(tmp_path):
    f = tmp_path / "a.npy"
    np.save(f, np.zeros((4, 2)))
    with pytest.raises(InputError, match=r"expected an \(n, 3\) array"):
        read_points(f)
    f.write_bytes(b"not numpy")
    with pytest.raises(InputError, match="not a readable .npy"):
        read_points(f)


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out" / "r.json"
    with pytest.raises(RuntimeError), atomic_write(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("crash")
    assert not target.exists()
    assert list(target.parent.iterdir()) == []
    write_text_atomic(target, "{}")
    assert target.read_text() == "{}"
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's private 0600
    assert [p.name for p in target.parent.iterdir()] == ["r.json"]


# ------------------------------------------- files as instruments and spreadsheets write them

SAMPLE = Path(__file__).resolve().parent / "data" / "kcs_bilge_plate.csv"


def _kcs() -> np.ndarray:
    return read_points(SAMPLE).points


def _dec(v: float) -> str:
    return f"{v:.4f}".replace(".", ",")


#: The bundled KCS bilge plate written the ways total stations and spreadsheets export it:
#: file name -> (text, the columns the reader must report having used).
EXPORTS = {
    # a leading point number without a header (was read as x, y, z = id, x, y)
    "numbered.txt": (lambda p: "".join(f"{i + 1} {x:.4f} {y:.4f} {z:.4f}\n"
                                       for i, (x, y, z) in enumerate(p)), "2,3,4"),
    "numbered_from_1001.txt": (lambda p: "".join(f"{i + 1001}\t{x:.4f}\t{y:.4f}\t{z:.4f}\n"
                                                 for i, (x, y, z) in enumerate(p)), "2,3,4"),
    "numbered_unsorted.txt": (lambda p: "".join(
        f"{j} {x:.4f} {y:.4f} {z:.4f}\n"
        for j, (x, y, z) in zip(np.random.default_rng(3).permutation(len(p)) + 1, p)), "2,3,4"),
    # X;Y;Z with decimal commas (was misread)
    "semicolon_comma.csv": (lambda p: "X;Y;Z\n" + "".join(f"{_dec(x)};{_dec(y)};{_dec(z)}\n"
                                                         for x, y, z in p), "1,2,3"),
    "semicolon_comma_no_header.csv": (lambda p: "".join(f"{_dec(x)};{_dec(y)};{_dec(z)}\n"
                                                        for x, y, z in p), "1,2,3"),
    "space_comma.txt": (lambda p: "".join(f"{_dec(x)} {_dec(y)} {_dec(z)}\n" for x, y, z in p),
                        "1,2,3"),
    "tab_comma_named.txt": (lambda p: "Pt\tE\tN\tH\n" + "".join(
        f"P{i}\t{_dec(x)}\t{_dec(y)}\t{_dec(z)}\n" for i, (x, y, z) in enumerate(p)), "2,3,4"),
    "pt_e_n_h.csv": (lambda p: "Pt,E,N,H\n" + "".join(f"{i + 1},{x:.4f},{y:.4f},{z:.4f}\n"
                                                     for i, (x, y, z) in enumerate(p)), "2,3,4"),
    "point_x_y_z.csv": (lambda p: "Point,X,Y,Z\n" + "".join(f"{i + 1},{x:.4f},{y:.4f},{z:.4f}\n"
                                                           for i, (x, y, z) in enumerate(p)),
                        "2,3,4"),
    "name_easting.txt": (lambda p: "Name Easting Northing Elevation\n" + "".join(
        f"BS{i + 1} {x:.4f} {y:.4f} {z:.4f}\n" for i, (x, y, z) in enumerate(p)), "2,3,4"),
    "units_in_header.csv": (lambda p: "Z [mm];X [mm];Y [mm]\n" + "".join(
        f"{_dec(z)};{_dec(x)};{_dec(y)}\n" for x, y, z in p), "2,3,1"),
    "code_column.txt": (lambda p: "".join(f"{i + 1} {x:.4f} {y:.4f} {z:.4f} 7\n"
                                          for i, (x, y, z) in enumerate(p)), "2,3,4"),
    "description.txt": (lambda p: "".join(
        f"{i + 1} {x:.4f} {y:.4f} {z:.4f} {'seam 12' if i % 3 else 'bilge keel'}\n"
        for i, (x, y, z) in enumerate(p)), "2,3,4"),
    "count_first.pts": (lambda p: f"{len(p)}\n" + "".join(f"{x:.4f} {y:.4f} {z:.4f} -412 90 90 90\n"
                                                         for x, y, z in p), "1,2,3"),
}


@pytest.mark.parametrize("name", sorted(EXPORTS))
def test_exports_of_the_kcs_sample_read_to_the_same_points(tmp_path, name):
    text, used = EXPORTS[name]
    f = tmp_path / name
    f.write_text(text(_kcs()))
    cloud = read_points(f)
    np.testing.assert_allclose(cloud.points, _kcs(), rtol=0, atol=1e-9)
    assert cloud.meta["columns"] == used


@pytest.mark.parametrize("spec", ["2,3,4", "x=2,y=3,z=4", "z=4, x=2 ,y=3", (2, 3, 4)])
def test_columns_say_which_columns_are_xyz(tmp_path, spec):
    # Integer coordinates and an unsorted point number: nothing tells the columns apart.
    pts = np.round(_kcs())
    ids = np.random.default_rng(1).permutation(len(pts)) + 500
    f = tmp_path / "mm.txt"
    f.write_text("".join(f"{j} {x:.0f} {y:.0f} {z:.0f}\n" for j, (x, y, z) in zip(ids, pts)))
    np.testing.assert_array_equal(read_points(f, columns=spec).points, pts)
    npy = tmp_path / "mm.npy"
    np.save(npy, np.column_stack([ids, pts]))
    np.testing.assert_array_equal(read_points(npy, columns=spec).points, pts)


def test_columns_can_reorder_and_override_a_header(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("a,b,c,d\n9,3,1,2\n9,6,4,5\n9,9,7,8\n")
    np.testing.assert_array_equal(read_points(f, columns="x=3,y=4,z=2").points,
                                  [[1, 2, 3], [4, 5, 6], [7, 8, 9]])


@pytest.mark.parametrize(("spec", "message"), [
    ("2,3", "three column numbers"), ("x=1,y=2,q=3", "three column numbers"),
    ("0,1,2", r"three different column numbers \(from 1\)"), ("1,1,2", "three different"),
    ("a,b,c", "three column numbers"),
])
def test_bad_columns_are_refused(tmp_path, spec, message):
    f = tmp_path / "p.xyz"
    f.write_text("0 0 0\n")
    with pytest.raises(InputError, match=message):
        read_points(f, columns=spec)


def test_columns_beyond_the_file_name_the_file_and_line(tmp_path):
    f = tmp_path / "p.xyz"
    f.write_text("0 0 0\n1 1 1\n")
    with pytest.raises(InputError) as err:
        read_points(f, columns="2,3,4")
    assert str(f) in str(err.value) and "line 1" in str(err.value)
    with pytest.raises(InputError, match="PLY file names its x, y, z"):
        (tmp_path / "p.ply").write_text("ply\n")
        read_points(tmp_path / "p.ply", columns="1,2,3")


def test_digit_grouping_is_refused_by_name(tmp_path):
    f = tmp_path / "grouped.csv"
    f.write_text("".join(f"{x:,.3f};{y:,.3f};{z:,.3f}\n" for x, y, z in _kcs()))
    with pytest.raises(InputError) as err:
        read_points(f)
    assert str(f) in str(err.value) and "line 1" in str(err.value)
    assert "thousands separators" in str(err.value)


def test_plain_files_keep_their_meaning(tmp_path):
    # Four float columns (x y z and a measured value): the first three, as before.
    f = tmp_path / "p.xyz"
    f.write_text("0.5 0 0 1.25\n1000.5 2 -3.25 1.5\n5 6000 7 0.75\n")
    np.testing.assert_array_equal(read_points(f).points, [[0.5, 0, 0], [1000.5, 2, -3.25],
                                                          [5, 6000, 7]])
    # Whole-mm coordinates are not a point number, even when sorted along x.
    g = tmp_path / "q.xyz"
    g.write_text("100 5 7 3\n200 9 1 4\n300 2 8 5\n")
    np.testing.assert_array_equal(read_points(g).points, [[100, 5, 7], [200, 9, 1], [300, 2, 8]])


def test_columns_on_the_command_line(tmp_path, capsys):
    from plate_recon.cli import EXIT_USAGE, main

    # Whole-mm coordinates after an unsorted point number: only --columns can tell.
    pts = np.round(_kcs())
    ids = np.random.default_rng(5).permutation(len(pts)) + 1
    f = tmp_path / "mm.txt"
    f.write_text("".join(f"{j} {x:.0f} {y:.0f} {z:.0f}\n" for j, (x, y, z) in zip(ids, pts)))
    report = tmp_path / "c.json"
    assert main(["classify", str(f), "--columns", "x=2,y=3,z=4", "--report", str(report)]) == 0
    assert json.loads(report.read_text())["points"] == len(pts)
    out = tmp_path / "p.step"
    assert main(["reconstruct", str(f), "--columns", "2,3,4", "-o", str(out),
                 "--report", str(report)]) in (0, 3)
    assert out.exists() and json.loads(report.read_text())["surface"]["rmse"] < 1.0
    with pytest.raises(SystemExit) as exit_:
        main(["classify", str(f), "--columns", "2,3"])
    assert exit_.value.code == EXIT_USAGE
    assert "three column numbers" in capsys.readouterr().err
