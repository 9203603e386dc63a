"""The plate-recon command line: outputs, report, exit codes, messages."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from plate_recon.cli import main


def test_reconstruct_writes_step_iges_report(plate_file, tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["reconstruct", str(plate_file), "-o", str(out / "p.step"), "--iges",
                 str(out / "p.igs"), "--report", str(out / "p.json")])
    assert code == 0
    assert (out / "p.step").stat().st_size > 1000 and (out / "p.igs").stat().st_size > 1000
    report = json.loads((out / "p.json").read_text())
    assert report["outputs"] == [str(out / "p.step"), str(out / "p.igs")]
    assert "RMS" in capsys.readouterr().out
    from cad_export import read_faces

    assert len(read_faces(out / "p.step")) == 1 and len(read_faces(out / "p.igs")) == 1


def test_classify_prints_report(plate_file, capsys):
    assert main(["classify", str(plate_file)]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["method"] == "topo" and len(report["corners"]) == 4


def test_bad_file_error_names_file_and_line_and_writes_nothing(tmp_path, capsys):
    bad = tmp_path / "bad.xyz"
    bad.write_text("0 0 0\n1 x 1\n")
    out = tmp_path / "o.step"
    assert main(["reconstruct", str(bad), "-o", str(out), "--report", str(tmp_path / "r.json")]) == 1
    err = capsys.readouterr().err
    assert f"{bad}, line 2: 'x' is not a number" in err
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == [bad]


def test_batch_converts_a_folder(plate_file, tmp_path):
    out = tmp_path / "batch"
    assert main(["batch", str(plate_file.parent), "-o", str(out)]) == 0
    assert (out / "plate.step").exists() and (out / "plate.json").exists()


def test_unknown_method_is_a_clear_error(plate_file, tmp_path, capsys):
    assert main(["classify", str(plate_file), "--method", "nope"]) == 1
    assert "nope" in capsys.readouterr().err


def test_help_is_fast_and_imports_no_torch_or_ocp():
    code = ("import sys; from plate_recon.cli import build_parser; build_parser(); "
            "import plate_recon; print('torch' in sys.modules, 'OCP' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


@pytest.mark.parametrize("argv", [["--help"], ["reconstruct", "--help"]])
def test_help_exits_zero(argv):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 0


def test_fixed_boundary_switch_gives_the_papers_fit(tmp_path):
    from pathlib import Path

    sample = Path(__file__).resolve().parent.parent / "samples" / "noisy_plate.csv"
    reports = []
    for extra in ([], ["--fixed-boundary"]):
        rep = tmp_path / f"r{len(reports)}.json"
        assert main(["reconstruct", str(sample), "-o", str(tmp_path / "p.step"), "--report", str(rep),
                     *extra]) == 0
        reports.append(json.loads(rep.read_text())["surface"])
    joint, fixed = reports
    assert joint["rmse"] < fixed["rmse"]  # the joint round also moves the noisy edges


def test_max_rmse_gate_fails_the_plate_and_writes_nothing(tmp_path, capsys):
    from pathlib import Path

    sample = Path(__file__).resolve().parent.parent / "samples" / "noisy_plate.csv"  # RMS ~3 mm
    out = tmp_path / "p.step"
    assert main(["reconstruct", str(sample), "-o", str(out), "--max-rmse", "1.0"]) == 1
    err = capsys.readouterr().err
    assert f"{sample}: the fitted face is" in err and "above the accepted 1 mm" in err
    assert not out.exists()
    assert main(["reconstruct", str(sample), "-o", str(out), "--max-rmse", "5"]) == 0
    assert out.exists()


def test_sizing_and_fairing_criterion_options_reach_the_config():
    from plate_recon.cli import _config, build_parser
    from plate_recon.config import ReconConfig

    args = build_parser().parse_args(["reconstruct", "p.csv", "-o", "p.step", "--sizing", "eq4",
                                      "--fairing-criterion", "gcv"])
    config = _config(args)
    assert (config.sizing, config.fairing_criterion) == ("eq4", "gcv")
    default = _config(build_parser().parse_args(["reconstruct", "p.csv", "-o", "p.step"]))
    assert (default.sizing, default.fairing_criterion) == (ReconConfig().sizing, "hybrid")
    with pytest.raises(SystemExit):
        build_parser().parse_args(["reconstruct", "p.csv", "-o", "p.step", "--sizing", "eq5"])


@pytest.mark.parametrize(("option", "value"), [("--corners", "2"), ("--holes", "-1"),
                                               ("--holes", "two")])
def test_a_bad_count_is_a_usage_error(option, value, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["reconstruct", "p.csv", "-o", "p.step", option, value])
    assert exc.value.code == 2
    assert f"argument {option}: expected a whole number" in capsys.readouterr().err


def test_holes_option_reaches_the_config():
    from plate_recon.cli import _config, build_parser

    args = build_parser().parse_args(["batch", "plates", "-o", "out", "--holes", "1"])
    assert _config(args).n_holes == 1


def test_batch_plate_options_table_tells_one_plate_its_holes(tmp_path, capsys):
    # The held-out plate whose hawse pipe the hole rules miss (seed 29154759, outline-holes-001):
    # the batch alone puts it to review (one hole, a hole-like ring); the plate options table
    # says it has two, and only that plate is done again, both holes cut and ok.
    import shutil
    from pathlib import Path

    from plate_recon.batch import read_summary

    folder = tmp_path / "block"
    folder.mkdir()
    shutil.copy(Path(__file__).parent / "data" / "heldout_hawse_uneven.csv", folder / "P-0412.csv")
    out = tmp_path / "out"
    assert main(["batch", str(folder), "-o", str(out), "--workers", "1", "--no-progress"]) == 3
    (row,) = read_summary(out / "summary.csv")
    assert (row["status"], row["holes"], row["face"]) == ("review", "1", "trimmed")
    assert "hole_like_rings" in row["reason"]
    table = tmp_path / "plates.csv"
    table.write_text("plate,holes\nP-0412.csv,2\n")
    capsys.readouterr()
    assert main(["batch", str(folder), "-o", str(out), "--workers", "1", "--no-progress",
                 "--plate-options", str(table)]) == 0
    (row,) = read_summary(out / "summary.csv")
    assert (row["status"], row["holes"], row["reason"]) == ("ok", "2", "")
    # a table naming a plate the batch does not have converts nothing and names the table
    table.write_text("plate,holes\nP-0413,2\n")
    assert main(["batch", str(folder), "-o", str(tmp_path / "out2"), "--workers", "1",
                 "--plate-options", str(table)]) == 1
    assert f"{table}: 1 plate(s) named in the plate options are not among the inputs: 'P-0413'" in (
        capsys.readouterr().err)
    assert not (tmp_path / "out2").exists()
