"""The accuracy benchmark runs from its one command and writes its tables (small run)."""

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _load(name: str):
    spec = importlib.util.spec_from_file_location(f"bench_{name}", ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module                  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_accuracy_benchmark_writes_edge_split_and_floor(tmp_path, capsys):
    accuracy = _load("accuracy")
    out = tmp_path / "accuracy.md"
    assert accuracy.main(["--hulls", str(tmp_path / "no-hulls"), "--analytic", "1",
                          "--no-pipeline", "--markdown", str(out)]) == 0
    text = out.read_text()
    header = next(line for line in text.splitlines() if line.startswith("| source |"))
    for column in ("edge normal", "edge in-plane", "in-plane floor", "target met"):
        assert f"| {column} |" in header
    edge = text[text.index("## The edge against the interior"):]
    rows = [line.split("|")[1:-1] for line in edge.splitlines()
            if line.startswith("| ") and line[2].isdigit()]
    assert [int(r[0]) for r in rows] == [0, 1, 2, 3]           # one row per noise level
    interior, normal, inplane, floor = (float(rows[1][k]) for k in (1, 2, 3, 4))
    # sigma 1 on 7 analytic plates: the floor is a fraction of sigma, the fit is above it.
    assert 0.2 < floor < 1.0
    assert inplane >= floor
    assert interior < 1.0 and normal < 1.5
    assert "analytic plates only" in capsys.readouterr().err


def test_trimmed_benchmark_writes_its_tables_between_markers(tmp_path):
    trimmed = _load("trimmed")
    out = tmp_path / "trimmed.md"
    out.write_text("# Trimmed\n\nmethod text\n\n<!-- trimmed benchmark: start -->\nold\n"
                   "<!-- trimmed benchmark: end -->\n\ntail text\n")
    assert trimmed.main(["--analytic", "1", "--noise", "0", "--hull-plates", "0",
                         "--markdown", str(out)]) == 0
    text = out.read_text()
    assert text.startswith("# Trimmed\n\nmethod text") and text.endswith("tail text\n")
    assert "old" not in text and text.count("<!-- trimmed benchmark: start -->") == 1
    totals = next(line for line in text.splitlines() if line.startswith("| analytic | 0 |"))
    plates, good, area1 = (int(v) for v in totals.split("|")[3:6])
    assert plates == 7 and good == 7 and area1 == 7     # 7 shapes: valid, holes open, area 1 %
    shapes = [line.split("|")[2].strip() for line in text.splitlines()
              if line.startswith("| analytic | ") and not line.split("|")[2].strip().isdigit()]
    assert shapes == ["triangle", "pentagon", "L", "notch", "quad", "hole1", "hole2"]
    assert "trimmed path against the Coons path" in text


def test_compare_benchmark_writes_its_section(tmp_path, capsys):
    compare = _load("compare")
    doc = tmp_path / "compare.md"
    doc.write_text("# Compare\n\nbefore\n\n<!-- benchmarks/compare.py: begin -->\nold\n"
                   "<!-- benchmarks/compare.py: end -->\n\nafter\n")
    assert compare.main(["--seed", "5", "--analytic", "2", "--hull-plates", "0", "--large", "0", "--no-batch",
                         "--modes", "boundary", "--markdown", str(doc), "--picture", ""]) == 0
    text = doc.read_text()
    assert text.startswith("# Compare\n\nbefore") and text.rstrip().endswith("after")
    assert "old" not in text
    row = next(line for line in text.splitlines() if line.startswith("| boundary |"))
    cells = [c.strip() for c in row.split("|")[1:-1]]
    assert cells[1] == "2" and cells[2] == "0" and cells[3] == "2/2 (100 %)"
    assert float(cells[4]) < 0.35                              # median RMS error, mm


def test_compare_benchmark_reports_the_batch_command_per_plate():
    """The batch command's row: wall time over plates (start-up included) against 0.5 s."""
    compare = _load("compare")
    timing = [(150, "ok", 0.4, 0.4), (300, "ok", 0.6, 0.6)]
    fast = compare.BatchRun(plates=2, workers=2, exit_code=0, wall=0.9, summary="2 converted")
    slow = compare.BatchRun(plates=2, workers=2, exit_code=0, wall=1.2, summary="2 converted")
    for run, per_plate, verdict in ((fast, "0.450", "met"), (slow, "0.600", "not met")):
        text = compare.markdown([], timing, seed=1, n_pairs=2, command="c", load=(0, 0, 0),
                                picture=None, batch_run=run)
        row = next(line for line in text.splitlines() if line.startswith("| 2 | 2 | 0 |"))
        assert [c.strip() for c in row.split("|")[4:7]] == [f"{run.wall:.1f}", per_plate, verdict]
        assert "Its last line: `2 converted`" in text


def test_statuses_benchmark_measures_faces_against_truth_files(tmp_path):
    """A plate whose truth file matches its points is a right face; the same points with a
    truth 30 mm away are a wrong face reported ok, and the table says so."""
    import numpy as np
    from conftest import warped_grid_plate

    statuses = _load("statuses")
    points, _, surface = warped_grid_plate()
    g = np.linspace(0.0, 1.0, 41)
    uu, vv = np.meshgrid(g, g, indexing="ij")
    dense = surface(uu.ravel(), vv.ravel())
    t = np.linspace(0.0, 1.0, 200, endpoint=False)
    ring = np.vstack([surface(t, 0 * t), surface(1 + 0 * t, t), surface(1 - t, 1 + 0 * t),
                      surface(0 * t, 1 - t)])
    folder = tmp_path / "plates" / "analytic"
    folder.mkdir(parents=True)
    for name, shift in (("good-000", 0.0), ("moved-001", 30.0)):
        (folder / f"{name}.csv").write_text(
            "".join(f"{x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in points))
        np.savez(folder / f"{name}.truth.npz", surface_points=dense + [0, 0, shift],
                 outline=ring + [0, 0, shift])
    out = tmp_path / "statuses.md"
    assert statuses.main(["--folders", str(tmp_path / "plates"), "--markdown", str(out)]) == 0
    text = out.read_text()
    assert "| ok | 1 | 1 |" in text                        # one right face, one wrong face ok
    wrong_ok = next(line for line in text.splitlines() if line.startswith("| moved-001 |"))
    assert 29.0 < float(wrong_ok.split("|")[3]) < 30.5  # true RMS of the moved truth (mm)
    row = next(line for line in text.splitlines() if line.startswith("| plates/analytic |"))
    assert row.split("|")[2:8] == [" 2 ", " 2 ", " 0 ", " 0 ", " 1 ", " 1 "]


def test_dents_benchmark_reads_each_dent_against_the_truth(tmp_path, monkeypatch):
    # Two bundled plates: the training generator's near-edge plate, whose interior point by the
    # butt beside a corner topo takes off (right), and a twisted bow plate whose butt point
    # beside its corner is no dent since stop 35; with that rule off it is a wrong dent.
    import shutil

    from plate_recon.classifiers import topological
    from plate_recon.lab.plates import read_plate

    dents = _load("dents")
    for name in ("own_near_edge_beside_corner.csv", "dev_bow_twisted_beside_corner.csv"):
        shutil.copy(ROOT / "tests" / "data" / name, tmp_path / name)
    near = dents.plate_dents(read_plate(tmp_path / "own_near_edge_beside_corner.csv"))
    assert near and all(d.right for d in near)
    assert any(d.beside_corner and 1.0 < d.span < 1.4 for d in near)   # splits a gap
    assert dents.plate_dents(read_plate(tmp_path / "dev_bow_twisted_beside_corner.csv")) == []
    with monkeypatch.context() as m:
        m.setattr(topological, "BESIDE_CORNER_SPAN", float("inf"))
        before = dents.plate_dents(read_plate(tmp_path / "dev_bow_twisted_beside_corner.csv"))
    assert [d.right for d in before] == [False] and before[0].beside_corner
    assert before[0].span > topological.BESIDE_CORNER_SPAN                # two gaps, not one
    out = tmp_path / "dents.md"
    assert dents.main([str(tmp_path), "--workers", "1", "--markdown", str(out)]) == 0
    text = out.read_text()
    assert text.startswith(f"2 plates, {len(near)} dents")
    right_row = next(line for line in text.splitlines() if line.startswith("| **all** |"))
    assert right_row.split("|")[2:5] == [f" {len(near)} ", f" {len(near)} ", " 0 "]
