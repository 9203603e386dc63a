"""The held-out labelled set written by `plate-recon make-dataset`."""

from __future__ import annotations

import numpy as np

from plate_recon.cli import main
from plate_recon.lab.datasets import heldout_plates, write_dataset
from plate_recon.lab.synthetic import REALISTIC_KINDS, read_plate


def test_heldout_set_is_seeded_and_has_every_kind(tmp_path):
    paths = write_dataset(tmp_path / "a", per_kind=1, hull_plates=0, hull_dir=tmp_path)
    assert len(paths) == len(REALISTIC_KINDS)
    plates = [read_plate(p) for p in paths]
    assert sorted(p.kind for p in plates) == sorted(REALISTIC_KINDS)
    again = heldout_plates(per_kind=1, hull_plates=0, hull_dir=tmp_path)
    for written, fresh in zip(plates, again):
        np.testing.assert_allclose(written.points, fresh.points, atol=1e-4)  # 4 decimals in mm
        np.testing.assert_array_equal(written.labels, fresh.labels)
        np.testing.assert_array_equal(written.loop, fresh.loop)
    other = heldout_plates(seed=1, per_kind=1, hull_plates=0, hull_dir=tmp_path)
    assert not np.array_equal(other[0].points, again[0].points)


def test_make_dataset_then_evaluate(tmp_path, capsys):
    out = tmp_path / "set"
    assert main(["make-dataset", str(out), "--per-kind", "1", "--hull-plates", "0"]) == 0
    assert len(list(out.glob("*.csv"))) == len(REALISTIC_KINDS)
    md = tmp_path / "t.md"
    assert main(["evaluate", str(out), "--methods", "topo,index", "--markdown", str(md)]) == 0
    table = md.read_text()
    assert "topo" in table and "index" in table and "near-edge" in table
