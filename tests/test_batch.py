"""Batch orchestration: inputs, outputs, summary, resume, workers, crashes, interrupts, Dask.

Most tests inject a fast stand-in for ``reconstruct`` (``fake_reconstruct``, module level so
that worker processes can unpickle it) so that they test the orchestration itself; the
end-to-end runs with the real pipeline are in tests/test_bad_input.py.
"""

from __future__ import annotations

import csv
import io
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from plate_recon import batch
from plate_recon.batch import (
    MEASURE_COLUMNS,
    SUMMARY_COLUMNS,
    BatchError,
    BatchOptions,
    PlateTask,
    collect_inputs,
    convert_plate,
    read_summary,
    run_batch,
)
from plate_recon.config import ReconConfig
from plate_recon.errors import FitError, InputError
from plate_recon.io import atomic_write, read_points, write_text_atomic

TESTS_DIR = Path(__file__).resolve().parent


class FakeResult:
    """Quacks like ReconstructionResult as far as the batch needs (write_*, report)."""

    def __init__(self, points: np.ndarray, source: str, config=None) -> None:
        self.points = points
        self.source = source
        self.config = config
        lo, hi = points.min(axis=0), points.max(axis=0)
        on_edge = np.isclose(points[:, :2], lo[:2]).any(axis=1) | np.isclose(points[:, :2], hi[:2]).any(
            axis=1
        )
        self.labels = np.where(on_edge, "boundary", "interior")
        self.rmse = round(float(np.std(points[:, 2])), 6)
        self.max_error = round(float(np.ptp(points[:, 2])), 6)

    def _text(self, kind: str) -> str:
        return f"{kind} {self.points.round(6).tolist()}\n"

    def write_step(self, path, *, schema="AP214"):
        return write_text_atomic(path, self._text(f"STEP-{schema}"))

    def write_iges(self, path):
        gate = os.environ.get("FAKE_HOLD_FROM")
        if gate is None or Path(self.source).stem < gate:
            return write_text_atomic(path, self._text("IGES"))
        # Plates from FAKE_HOLD_FROM on stop half-written (STEP done, IGES in its temporary
        # file) until the process is interrupted: the interrupt lands mid-plate every time.
        with atomic_write(path) as tmp:
            tmp.write_text(self._text("IGES"))
            while True:
                time.sleep(0.01)
        return Path(path)

    def report(self, *, outputs=None):
        return {
            "input": self.source,
            "points": len(self.points),
            "labels": self.labels.tolist(),
            "corners": [0, 1, 2, 3],
            "holes": [],
            "surface": {"rmse": self.rmse, "max_error": self.max_error, "kind": "coons"},
            "outputs": list(outputs or []),
            "given": None if self.config is None else {
                "n_holes": self.config.n_holes, "n_corners": self.config.n_corners,
                "outline": self.config.outline},
        }


def fake_reconstruct(path, *, method, config, units, corner_rule):
    """Reads the file for real; a name containing 'crash' kills the process, 'bug' raises a
    non-project exception, 'fitfail' a FitError; $FAKE_DELAY seconds per plate; plates named
    from $FAKE_HOLD_FROM on hang in their IGES write (FakeResult.write_iges)."""
    cloud = read_points(path, units=units)
    name = Path(path).stem
    if "crash" in name:
        os.kill(os.getpid(), signal.SIGKILL)
    if "bug" in name:
        raise ZeroDivisionError("division by zero in a step")
    if "fitfail" in name:
        raise FitError("the surface could not be fitted")
    time.sleep(float(os.environ.get("FAKE_DELAY", "0")))
    return FakeResult(cloud.points, str(path), config)


def write_plate(path: Path, seed: int, n: int = 5) -> Path:
    rng = np.random.default_rng(seed)
    u, v = np.meshgrid(np.linspace(0, 1000, n), np.linspace(0, 600, n))
    z = 1e-4 * (u - 500) ** 2 + rng.normal(0, 0.1, u.shape)
    pts = np.column_stack([u.ravel(), v.ravel(), z.ravel()])
    path.write_text("\n".join(f"{x:.6f} {y:.6f} {zz:.6f}" for x, y, zz in pts) + "\n")
    return path


def make_folder(folder: Path, n: int, *, extra: dict[str, str] | None = None) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for i in range(n):
        write_plate(folder / f"plate_{i:02d}.xyz", seed=i)
    for name, text in (extra or {}).items():
        (folder / name).write_text(text)
    return folder


def run(inp, out, **kw):
    kw.setdefault("reconstruct_fn", fake_reconstruct)
    kw.setdefault("workers", 1)
    kw.setdefault("stream", io.StringIO())
    return run_batch(inp, out, **kw)


def comparable(rows):
    """Summary rows without what legitimately differs between runs (status ok/skipped, time)."""
    return [{k: v for k, v in r.items() if k not in ("status", "seconds")} for r in rows]


def output_files(out: Path) -> dict[str, str]:
    return {p.name: p.read_text() for p in sorted(out.iterdir()) if p.name != "summary.csv"}


# ---------------------------------------------------------------------------- inputs


def test_collect_folder_glob_list_and_single_file(tmp_path):
    folder = make_folder(tmp_path / "in", 3, extra={"notes.md": "not a plate"})
    expected = [folder / f"plate_{i:02d}.xyz" for i in range(3)]
    assert collect_inputs(folder) == expected
    assert collect_inputs(str(folder / "plate_0[02].xyz")) == [expected[0], expected[2]]
    assert collect_inputs(str(tmp_path / "**" / "*.xyz")) == expected
    listing = tmp_path / "plates.txt"
    listing.write_text("# block 7\nin/plate_02.xyz\n\n" + str(expected[0]) + "\n")
    assert collect_inputs(listing) == [tmp_path / "in" / "plate_02.xyz", expected[0]]
    # A .txt holding numbers is a point file, not a list.
    single = write_plate(tmp_path / "single.txt", seed=9)
    assert collect_inputs(single) == [single]
    assert collect_inputs([expected[1]]) == [expected[1]]


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("empty_dir", "no point files"),
        ("nothing*.xyz", "matches no files"),
        ("missing", "no such folder, file or pattern"),
        ("empty.lst", "list of point files is empty"),
    ],
)
def test_collect_errors(tmp_path, spec, message):
    (tmp_path / "empty_dir").mkdir()
    (tmp_path / "empty.lst").write_text("# nothing\n")
    with pytest.raises(BatchError, match=message):
        collect_inputs(str(tmp_path / spec))


def test_bad_options():
    with pytest.raises(BatchError, match="unknown output format 'stl'"):
        BatchOptions(formats=("step", "stl"))
    assert BatchOptions(formats=("STEP", " iges", "step")).formats == ("step", "iges")
    with pytest.raises(BatchError, match="workers must be at least 1"):
        run_batch(".", ".", workers=0)


# ------------------------------------------------------------------ outputs and summary


def test_outputs_summary_and_failures(tmp_path):
    folder = make_folder(tmp_path / "in", 3, extra={"bad_words.xyz": "0 0 0\n1 x 2\n"})
    write_plate(folder / "plate_fitfail.xyz", seed=5)
    write_plate(folder / "plate_bug.xyz", seed=6)
    out = tmp_path / "out"
    summary = run(folder, out, formats=("step", "iges"))
    assert not summary.all_ok
    names = [o.name for o in summary.outcomes]
    assert names == ["bad_words", "plate_00", "plate_01", "plate_02", "plate_bug", "plate_fitfail"]
    status = {o.name: o.status for o in summary.outcomes}
    assert status == {"bad_words": "failed", "plate_00": "ok", "plate_01": "ok", "plate_02": "ok",
                      "plate_bug": "failed", "plate_fitfail": "failed"}
    files = sorted(p.name for p in out.iterdir())
    good = [f"plate_{i:02d}{s}" for i in range(3) for s in (".igs", ".json", ".step")]
    assert files == sorted([*good, "summary.csv", "measure_here.csv"])
    # no plate put to review: where to measure is the header alone
    assert (out / "measure_here.csv").read_text() == ",".join(MEASURE_COLUMNS) + "\n"
    rows = read_summary(out / "summary.csv")
    assert tuple(rows[0]) == SUMMARY_COLUMNS
    by_name = {r["name"]: r for r in rows}
    assert "line 2: 'x' is not a number" in by_name["bad_words"]["error"]
    assert by_name["plate_bug"]["error"].endswith(
        "internal error: ZeroDivisionError: division by zero in a step")
    fitfail = folder / "plate_fitfail.xyz"
    assert by_name["plate_fitfail"]["error"] == f"{fitfail}: the surface could not be fitted"
    ok = by_name["plate_00"]
    report = json.loads((out / "plate_00.json").read_text())
    assert report["outputs"] == ["plate_00.step", "plate_00.igs"]
    assert ok["points"] == "25" and ok["boundary_points"] == "16" and ok["error"] == ""
    assert (ok["corners"], ok["holes"], ok["face"]) == ("4", "0", "coons")
    assert float(ok["rmse"]) == report["surface"]["rmse"] and ok["input"] == str(folder / "plate_00.xyz")
    assert all("\n" not in r["error"] for r in rows)
    assert (out / "plate_00.step").read_text().startswith("STEP-AP214 ")


def test_measure_here_lists_where_the_review_plates_ask_for_a_point(tmp_path):
    # Two bundled held-out / dev plates put to review (the real pipeline, in this process): an
    # L-shape's bare inner edge and a twisted bow plate's S-shaped butt.
    data = Path(__file__).resolve().parent / "data"
    inputs = [data / "heldout_l_shape_turning_bare_edge.csv", data / "dev_bow_twisted_002.csv"]
    out = tmp_path / "out"
    summary = run_batch(inputs, out, workers=1, stream=io.StringIO())
    assert [o.status for o in summary.outcomes] == ["review", "review"]
    with open(out / "measure_here.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == MEASURE_COLUMNS
    # every place a failed check names is a row, once, with the checks that name it
    for path in inputs:
        report = json.loads((out / f"{path.stem}.json").read_text())
        named = {}
        for c in report["checks"]:
            if not c["passed"] and "measure_at" in c:
                named.setdefault(tuple(c["measure_at"]), []).append(c["name"])
        mine = [r for r in rows if r["name"] == path.stem]
        assert named and len(mine) == len(named)
        for r in mine:
            at = (float(r["x"]), float(r["y"]), float(r["z"]))
            assert r["checks"].split(";") == named[at] and r["input"] == str(path)
    assert [r["checks"] for r in rows if r["name"] == inputs[0].stem] == ["bare_edges"]
    # a rerun skips the plates and lists the same places, from their reports
    before = (out / "measure_here.csv").read_text()
    again = run_batch(inputs, out, workers=1, stream=io.StringIO())
    assert [o.status for o in again.outcomes] == ["skipped", "skipped"]
    assert (out / "measure_here.csv").read_text() == before


def test_rerun_skips_done_force_redoes_and_new_format_redoes(tmp_path):
    folder = make_folder(tmp_path / "in", 3)
    out = tmp_path / "out"
    first = run(folder, out)
    assert [o.status for o in first.outcomes] == ["ok"] * 3
    stamp = (out / "plate_01.step").stat().st_mtime_ns
    second = run(folder, out)
    assert [o.status for o in second.outcomes] == ["skipped"] * 3 and second.all_ok
    assert (out / "plate_01.step").stat().st_mtime_ns == stamp
    assert comparable(read_summary(out / "summary.csv")) == comparable(
        [o.row() for o in first.outcomes])
    # A deleted geometry file or a newly asked format makes the plate not done.
    (out / "plate_01.step").unlink()
    third = run(folder, out, formats=("step", "iges"))
    assert [o.status for o in third.outcomes] == ["ok"] * 3
    assert (out / "plate_01.step").exists() and (out / "plate_02.igs").exists()
    assert [o.status for o in run(folder, out, force=True).outcomes] == ["ok"] * 3


def test_failed_plate_leaves_no_output_even_from_an_earlier_run(tmp_path):
    folder = make_folder(tmp_path / "in", 2)
    out = tmp_path / "out"
    run(folder, out, formats=("step", "iges"))
    (folder / "plate_01.xyz").write_text("1 2 3\n4 5\n")  # now truncated
    (out / ".plate_01.step.abc123.part").write_text("left by a killed run")
    summary = run(folder, out, force=True)
    assert [o.status for o in summary.outcomes] == ["ok", "failed"]
    assert "truncated line" in summary.outcomes[1].error
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(("plate_01", ".plate_01"))) == []


def given(out: Path, name: str) -> dict:
    return json.loads((out / f"{name}.json").read_text())["given"]


DEFAULT_GIVEN = {"n_holes": None, "n_corners": None, "outline": "auto"}


def test_plate_options_reach_their_plates_and_a_changed_table_redoes_only_those(tmp_path):
    folder = make_folder(tmp_path / "in", 3)
    out = tmp_path / "out"
    table = tmp_path / "plates.csv"
    # as a spreadsheet exports it: semicolons, a comment, the file's name with its suffix,
    # an empty cell (the batch's own option), a column the table leaves out (corners)
    table.write_text("# plates that differ\nPlate;Holes;Outline\nplate_01.xyz;2;\n"
                     "plate_02;0;trimmed\n")
    first = run(folder, out, plate_options=table)
    assert [o.status for o in first.outcomes] == ["ok"] * 3
    assert given(out, "plate_00") == DEFAULT_GIVEN
    assert given(out, "plate_01") == {**DEFAULT_GIVEN, "n_holes": 2}
    assert given(out, "plate_02") == {**DEFAULT_GIVEN, "n_holes": 0, "outline": "trimmed"}
    report = json.loads((out / "plate_01.json").read_text())
    assert report[batch.PLATE_OPTIONS_KEY] == {"holes": 2}
    assert batch.PLATE_OPTIONS_KEY not in json.loads((out / "plate_00.json").read_text())
    assert [r["options"] for r in read_summary(out / "summary.csv")] == [
        "", "holes=2", "holes=0;outline=trimmed"]
    # the same table again: nothing to do; plate_01 told otherwise: plate_01 alone is redone
    skipped = run(folder, out, plate_options=table)
    assert [o.status for o in skipped.outcomes] == ["skipped"] * 3
    assert [o.options for o in skipped.outcomes] == ["", "holes=2", "holes=0;outline=trimmed"]
    table.write_text("plate,holes\nplate_01,1\nplate_02,0\n")
    again = run(folder, out, plate_options=table)
    assert [o.status for o in again.outcomes] == ["skipped", "ok", "ok"]
    assert given(out, "plate_01")["n_holes"] == 1 and given(out, "plate_02")["outline"] == "auto"
    # no table: the plates that had options of their own are done again with the batch's
    third = run(folder, out, plate_options={"plate_01": {"holes": 1}})
    assert [o.status for o in third.outcomes] == ["skipped", "skipped", "ok"]
    assert given(out, "plate_02") == DEFAULT_GIVEN
    # the batch's own options hold for the cells left empty
    table.write_text("plate,corners,holes\nplate_00,5.0,\n")   # a spreadsheet's 5.0 is 5
    run(folder, tmp_path / "out2", plate_options=table, config=ReconConfig(n_holes=1))
    assert given(tmp_path / "out2", "plate_00") == {**DEFAULT_GIVEN, "n_holes": 1, "n_corners": 5}
    assert given(tmp_path / "out2", "plate_01")["n_holes"] == 1


@pytest.mark.parametrize(("text", "message"), [
    ("name,holes\nplate_00,1\n", "line 1: no 'plate' column in the header"),
    ("plate,hole\nplate_00,1\n", "line 1: unknown column 'hole'"),
    ("plate,holes,holes\nplate_00,1,1\n", "line 1: a column is named twice"),
    ("plate,holes\n\nplate_00,-1\n", "line 3: plate 'plate_00': holes must be a whole number of "
                                       "at least 0, got '-1'"),
    ("plate,holes\nplate_00,two\n", "line 2: plate 'plate_00': holes must be a whole number"),
    ("plate,holes\nplate_00,1.5\n", "line 2: plate 'plate_00': holes must be a whole number"),
    ("plate,corners\nplate_00,2\n", "line 2: plate 'plate_00': corners must be a whole number of "
                                      "at least 3"),
    ("plate,outline\nplate_00,round\n", "line 2: plate 'plate_00': outline must be one of auto, "
                                          "coons, trimmed, got 'round'"),
    ("plate,holes\nplate_00,1\nplate_00.xyz,2\n", "line 3: plate 'plate_00' is named twice "
                                                    "(first on line 2)"),
    ("plate,holes\nplate_00,1,3\n", "line 2: 3 cells for 2 columns"),
    ("plate,holes\nplate_07,1\nplate_00,1\n", "1 plate(s) named in the plate options are not "
                                               "among the inputs: 'plate_07'"),
    ("# only a comment\n", "the plate options table is empty"),
])
def test_a_bad_plate_options_table_names_itself_and_converts_nothing(tmp_path, text, message):
    folder = make_folder(tmp_path / "in", 2)
    table = tmp_path / "plates.csv"
    table.write_text(text)
    with pytest.raises(InputError) as info:
        run(folder, tmp_path / "out", plate_options=table)
    assert str(info.value).startswith(f"{table}") and message in str(info.value)
    assert not (tmp_path / "out").exists()


def test_bad_plate_options_given_as_a_mapping(tmp_path):
    folder = make_folder(tmp_path / "in", 1)
    with pytest.raises(BatchError, match="holes must be a whole number of at least 0, got -1"):
        run(folder, tmp_path / "out", plate_options={"plate_00": {"holes": -1}})
    with pytest.raises(BatchError, match="unknown option 'normal'"):
        run(folder, tmp_path / "out", plate_options={"plate_00": {"normal": 1}})
    with pytest.raises(BatchError, match="not among the inputs: 'plate_09'"):
        run(folder, tmp_path / "out", plate_options={"plate_09": {"holes": 1}})
    assert not (tmp_path / "out").exists()


def test_duplicate_names_fail_without_touching_the_first(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    a = write_plate(tmp_path / "a" / "p.xyz", seed=1)
    b = write_plate(tmp_path / "b" / "p.xyz", seed=2)
    summary = run([a, b], tmp_path / "out")
    assert [o.status for o in summary.outcomes] == ["ok", "failed"]
    assert "has the same name 'p'" in summary.outcomes[1].error
    assert (tmp_path / "out" / "p.json").exists()


def test_convert_plate_returns_outcome_never_raises(tmp_path):
    plate = write_plate(tmp_path / "q.xyz", seed=3)
    ok = convert_plate(PlateTask("q", plate), tmp_path / "o", BatchOptions(), fake_reconstruct)
    assert ok.status == "ok" and ok.outputs == ("q.step", "q.json") and ok.points == 25
    missing = convert_plate(PlateTask("m", tmp_path / "m.xyz"), tmp_path / "o", BatchOptions(),
                            fake_reconstruct)
    assert missing.status == "failed" and "no such file" in missing.error


def test_progress_plain_lines_and_bar(tmp_path):
    folder = make_folder(tmp_path / "in", 2, extra={"z_bad.xyz": ""})
    log = io.StringIO()
    run(folder, tmp_path / "o1", stream=log, progress=False)
    lines = log.getvalue().splitlines()
    assert lines[0].startswith("[1/3] plate_00: ok ") and lines[2].startswith("[3/3] z_bad: failed ")
    assert "holds no points" in lines[2]
    tty = io.StringIO()
    run(folder, tmp_path / "o2", stream=tty, progress=True)
    text = tty.getvalue()
    assert "3/3" in text and "ETA 0:00:00" in text and "plates/s" in text and "\r" in text
    assert "z_bad: failed" in text


# ------------------------------------------------------------------ workers and crashes


def test_two_workers_give_the_same_result_and_a_crash_costs_one_plate(tmp_path):
    folder = make_folder(tmp_path / "in", 5)
    write_plate(folder / "plate_crash.xyz", seed=7)
    # Serial reference without the crasher (it would kill this process).
    ref = run([p for p in sorted(folder.iterdir()) if "crash" not in p.name], tmp_path / "ref",
              formats=("step", "iges"))
    par = run(folder, tmp_path / "par", workers=2, formats=("step", "iges"))
    assert par.workers == 2
    crash = [o for o in par.outcomes if o.name == "plate_crash"]
    assert crash[0].status == "failed" and "worker process died" in crash[0].error
    good = [o.row() for o in par.outcomes if o.name != "plate_crash"]
    assert comparable(good) == comparable([o.row() for o in ref.outcomes])
    par_files = output_files(tmp_path / "par")
    assert par_files == output_files(tmp_path / "ref")


# ------------------------------------------------------------------------ interrupts

_SCRIPT = """
import sys
sys.path.insert(0, {tests!r})
from test_batch import fake_reconstruct
from plate_recon.batch import run_batch

if __name__ == "__main__":  # spawned workers import this file again
    try:
        s = run_batch({inp!r}, {out!r}, workers={workers}, reconstruct_fn=fake_reconstruct,
                      formats=("step", "iges"), progress=False)
    except KeyboardInterrupt:
        sys.exit(130)
    sys.exit(0 if s.all_ok else 1)
"""


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_while_the_pool_runs_sets_its_stop_event(sig):
    """While the pool runs, Ctrl-C and SIGTERM only set the loop's stop event (a
    KeyboardInterrupt raised inside concurrent.futures.wait could leave a lock held); the
    handlers before it are back afterwards."""
    before = signal.getsignal(sig)
    with batch._signals_as_event() as stop:
        assert stop is not None and not stop.is_set()
        os.kill(os.getpid(), sig)   # no KeyboardInterrupt here
        deadline = time.monotonic() + 30
        while not stop.is_set() and time.monotonic() < deadline:
            time.sleep(0.01)        # the handler runs in the main thread between bytecodes
        assert stop.is_set()
    assert signal.getsignal(sig) is before


@pytest.mark.parametrize(("sig", "workers"), [(signal.SIGINT, 2), (signal.SIGTERM, 1)])
def test_interrupted_run_resumes_to_the_clean_result(tmp_path, sig, workers):
    """Interrupted while plates are half-written, the run stops cleanly; the next run resumes
    to exactly the files of a clean run.

    Deterministic: plate_00-02 convert, every later plate hangs inside its IGES write
    (``FAKE_HOLD_FROM``) until the signal, and the signal is sent once the three reports
    exist AND every worker holds a half-written plate (its temporary IGES file exists), so
    the same plates are done, and the same are cut off, however busy the machine is.
    """
    folder = make_folder(tmp_path / "in", 10, extra={"plate_zz_bad.xyz": "nan 0 0\n"})
    out = tmp_path / "out"
    script = tmp_path / "job.py"
    script.write_text(textwrap.dedent(_SCRIPT.format(tests=str(TESTS_DIR), inp=str(folder),
                                                     out=str(out), workers=workers)))
    env = {**os.environ, "FAKE_HOLD_FROM": "plate_03", "OPENBLAS_NUM_THREADS": "1",
           "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, str(script)], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    done = {"plate_00", "plate_01", "plate_02"}
    held = {f"plate_{i:02d}" for i in range(3, 3 + workers)}   # the plates in flight

    def holding() -> bool:
        reports = {p.stem for p in out.glob("*.json")}
        parts = {p.name.split(".")[1] for p in out.glob(".*.igs.*.part")}
        return reports == done and parts == held

    deadline = time.monotonic() + 300  # only a hang guard: the wait ends on files, not time
    while not holding():
        assert proc.poll() is None, proc.communicate()[1]
        assert time.monotonic() < deadline, "the batch never reached the held plates"
        time.sleep(0.02)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    # Exactly the plates converted before the signal are done; the held ones were cut off
    # mid-write: their STEP file exists, their report and IGES do not, no temporary is left.
    assert {p.stem for p in out.glob("*.json")} == done
    assert not list(out.glob(".*.part"))
    for name in held:
        assert (out / f"{name}.step").exists()
        assert not (out / f"{name}.igs").exists() and not (out / f"{name}.json").exists()
    partial = read_summary(out / "summary.csv")
    assert {r["name"] for r in partial if r["status"] == "ok"} == done
    # Every plate with a report has all its outputs (the report is written last).
    for name in done:
        assert (out / f"{name}.step").exists() and (out / f"{name}.igs").exists()

    resumed = run(folder, out, formats=("step", "iges"))
    assert {o.name for o in resumed.outcomes if o.status == "skipped"} == done
    assert {o.name for o in resumed.outcomes if o.status == "ok"} >= held
    assert not resumed.all_ok  # the NaN plate
    clean = run(folder, tmp_path / "clean", formats=("step", "iges"))
    assert comparable(read_summary(out / "summary.csv")) == comparable(
        read_summary(tmp_path / "clean" / "summary.csv"))
    assert output_files(out) == output_files(tmp_path / "clean")
    assert [o.status for o in clean.outcomes].count("failed") == 1


# ------------------------------------------------------------------------------ Dask


def test_dask_local_cluster_on_loopback(tmp_path):
    distributed = pytest.importorskip("distributed")
    folder = make_folder(tmp_path / "in", 4, extra={"z_bad.xyz": "1 2\n"})
    run(folder, tmp_path / "ref")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        summary = run(folder, tmp_path / "dask", scheduler=cluster.scheduler_address, workers=2)
    assert [o.status for o in summary.outcomes] == ["ok"] * 4 + ["failed"]
    assert "expected three numbers" in summary.outcomes[-1].error
    assert comparable(read_summary(tmp_path / "dask" / "summary.csv")) == comparable(
        read_summary(tmp_path / "ref" / "summary.csv"))
    assert output_files(tmp_path / "dask") == output_files(tmp_path / "ref")


def test_dask_missing_scheduler_is_a_clear_error(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(batch, "DASK_CONNECT_TIMEOUT_S", 1.0)
    folder = make_folder(tmp_path / "in", 1)
    with pytest.raises(BatchError, match="cannot reach the Dask scheduler at tcp://127.0.0.1:9"):
        run(folder, tmp_path / "o", scheduler="tcp://127.0.0.1:9")


def test_dask_flag_starts_a_local_process_cluster(tmp_path):
    pytest.importorskip("distributed")
    folder = make_folder(tmp_path / "in", 3)
    summary = run(folder, tmp_path / "o", dask=True, workers=2)
    assert [o.status for o in summary.outcomes] == ["ok"] * 3 and summary.workers == 2
    assert sorted(p.name for p in (tmp_path / "o").glob("*.json")) == [
        "plate_00.json", "plate_01.json", "plate_02.json"]
