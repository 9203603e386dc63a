"""Labelled plate sets on disk, for `plate-recon evaluate` and the classifier tables.

The held-out set of the README's tables: :data:`~plate_recon.lab.synthetic.REALISTIC_KINDS` plates
(``per_kind`` of each, full scale, seeded) plus plates cut from the real hulls in
``hull_dir`` (kind ``"hull"``) when that folder exists. The same seed gives the same plates.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import InputError
from .synthetic import REALISTIC_KINDS, LabelledPlate, realistic_plate, write_plate

#: Seed of the held-out evaluation set in the README (never used for training).
HELDOUT_SEED = 20240611

#: Where the real hull IGES files are looked for by default (a checkout beside ../shared).
DEFAULT_HULL_DIR = Path(os.environ.get("PLATE_RECON_HULLS", "../shared/hulls"))


def heldout_plates(
    *, seed: int = HELDOUT_SEED, per_kind: int = 30, hull_plates: int = 60,
    hull_dir: str | os.PathLike | None = None,
) -> list[LabelledPlate]:
    """The held-out labelled plates: ``per_kind`` of every realistic kind + ``hull_plates``.

    Each kind draws from its own child of ``SeedSequence(seed)``, so adding kinds or plates
    does not change the others. Hull plates are skipped when ``hull_dir`` has no hull files.
    """
    hull_dir = DEFAULT_HULL_DIR if hull_dir is None else Path(hull_dir)
    plates: list[LabelledPlate] = []
    seeds = np.random.SeedSequence(seed).spawn(len(REALISTIC_KINDS) + 1)
    for ss, kind in zip(seeds, REALISTIC_KINDS):
        for i, child in enumerate(ss.spawn(per_kind)):
            plate = realistic_plate(np.random.default_rng(child), kind=kind)
            plate.name = f"{kind}-{i:03d}"
            plates.append(plate)
    if hull_plates and hull_dir.is_dir() and any(hull_dir.glob("*.iges")):
        from .hulls import hull_dataset

        hull_seed = int(seeds[-1].generate_state(1)[0])
        for plate in hull_dataset(hull_dir, n_plates=hull_plates, seed=hull_seed):
            plate.kind = "hull"
            plates.append(plate)
    return plates


def write_dataset(
    out_dir: str | os.PathLike, *, seed: int = HELDOUT_SEED, per_kind: int = 30,
    hull_plates: int = 60, hull_dir: str | os.PathLike | None = None,
) -> list[Path]:
    """Write :func:`heldout_plates` as labelled CSV files (``x,y,z,label``) into ``out_dir``.

    Returns the files written, one per plate, named after the plate.
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError("is a file, not a folder", path=out)
    plates = heldout_plates(seed=seed, per_kind=per_kind, hull_plates=hull_plates, hull_dir=hull_dir)
    return [write_plate(p, out / f"{p.name}.csv") for p in plates]
