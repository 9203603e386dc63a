"""The independent evaluation sets, their seeds, and writing them to disk.

Sets (plates per kind):

* ``analytic`` (96): ordinary, uneven, noisy, bilge-turn, twisted, doubly-curved, long,
  concave (12 each) on closed-form hull-like sheets;
* ``hull`` (60): side, bilge, flat-bottom, bow-twisted (15 each) cut from the five real hulls
  at full scale (needs the hull folder);
* ``hard`` (72): sparse, rows, near-edge, sparse-curved, sparse-uneven, sparse-hull (12 each;
  sparse-hull is cut from the real hulls and needs the hull folder);
* ``outline`` (60): three-corner, five-corner, l-shape, notched, holes (12 each), the even
  numbers on analytic sheets and the odd ones on real hulls (those need the hull folder). An
  outline is drawn in a chart of the hull face and is redrawn where it would cross a knot
  line on which the face is only C0 (Series 60 has one, at u = 0.6406): the chart turns
  there, and an edge drawn straight across it would hook by up to 17 deg within the surface,
  as no cut plate does (sets made before stop 33 still have such plates).

Two seeds: :data:`DEV_SEED` for development (tune on it freely) and :data:`HELDOUT_SEED`
(report on it, never tune on it). Plate ``i`` of a kind draws from
``SeedSequence([seed, crc32(set), crc32(kind), i])``, so a plate does not depend on which
other sets, kinds or plates are made.
"""

from __future__ import annotations

import os
import zlib
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from ...errors import InputError
from ..plates import write_plate
from .hullcuts import HullLibrary
from .kinds import OUTLINE_KINDS, FieldPlate, make_plate
from .truthfile import TRUTH_SUFFIX, write_truth

#: Seed of the development split (tune on it).
DEV_SEED = 52_170_031
#: Seed of the held-out split (report on it; never tune, train or choose defaults on it).
HELDOUT_SEED = 80_919_457

SPLITS = {"dev": DEV_SEED, "heldout": HELDOUT_SEED}

SETS: dict[str, tuple[tuple[str, int], ...]] = {
    "analytic": (("ordinary", 12), ("uneven", 12), ("noisy", 12), ("bilge-turn", 12),
                 ("twisted", 12), ("doubly-curved", 12), ("long", 12), ("concave", 12)),
    "hull": (("side", 15), ("bilge", 15), ("flat-bottom", 15), ("bow-twisted", 15)),
    "hard": (("sparse", 12), ("rows", 12), ("near-edge", 12), ("sparse-curved", 12),
             ("sparse-uneven", 12), ("sparse-hull", 12)),
    "outline": tuple((k, 12) for k in OUTLINE_KINDS),
}

#: Kinds that cut every plate from a real hull.
HULL_KINDS = frozenset(k for k, _ in SETS["hull"]) | {"sparse-hull"}


def _seed(seed: int, set_name: str, kind: str, i: int) -> np.random.SeedSequence:
    return np.random.SeedSequence([int(seed), zlib.crc32(set_name.encode()),
                                   zlib.crc32(kind.encode()), int(i)])


def needs_hulls(set_name: str, kind: str, i: int) -> bool:
    """True when plate ``i`` of ``kind`` is cut from a real hull."""
    return kind in HULL_KINDS or (set_name == "outline" and i % 2 == 1)


def generate_set(set_name: str, *, seed: int, hulls: HullLibrary | None = None,
                 per_kind: int | None = None, kinds: Sequence[str] | None = None
                 ) -> Iterator[FieldPlate]:
    """The plates of one set, kind by kind (``per_kind`` overrides the counts; ``kinds``
    picks some). Plates that need a hull are left out when ``hulls`` is None."""
    if set_name not in SETS:
        raise InputError(f"unknown set {set_name!r}; expected one of {', '.join(SETS)}")
    for kind, count in SETS[set_name]:
        if kinds is not None and kind not in kinds:
            continue
        for i in range(count if per_kind is None else per_kind):
            if needs_hulls(set_name, kind, i) and hulls is None:
                continue
            rng = np.random.default_rng(_seed(seed, set_name, kind, i))
            yield make_plate(rng, kind, set_name=set_name, name=f"{set_name}-{kind}-{i:03d}",
                             hulls=hulls)


def write_field_plate(fp: FieldPlate, folder: str | os.PathLike) -> Path:
    """Write ``<folder>/<name>.csv`` and ``<name>.truth.npz``; returns the CSV path."""
    folder = Path(folder)
    csv = write_plate(fp.plate, folder / f"{fp.plate.name}.csv")
    write_truth(fp.truth, folder / f"{fp.plate.name}{TRUTH_SUFFIX}")
    return csv


def write_sets(out_dir: str | os.PathLike, *, split: str = "heldout",
               sets: Sequence[str] | None = None, hull_dir: str | os.PathLike | None = None,
               per_kind: int | None = None, kinds: Sequence[str] | None = None,
               seed: int | None = None, log=print) -> list[Path]:
    """Write the independent sets of ``split`` into ``out_dir/<set>/``.

    ``seed`` replaces the split's seed (``SPLITS``): a fresh held-out split, for when the
    first one has been looked at too often to be held out (docs/evaluation.md).

    Hull plates need ``hull_dir`` (the five hull IGES files); without it they are skipped and
    ``log`` says so. ``kinds`` writes only those kinds (of the sets chosen): the files of the
    other kinds are left as they are. Returns the CSV files written.
    """
    if split not in SPLITS:
        raise InputError(f"unknown split {split!r}; expected dev or heldout")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError("is a file, not a folder", path=out)
    names = list(SETS) if sets is None else list(sets)
    for s in names:
        if s not in SETS:
            raise InputError(f"unknown set {s!r}; expected some of {', '.join(SETS)}")
    known = {k for s in names for k, _ in SETS[s]}
    unknown = [k for k in (kinds or []) if k not in known]
    if unknown:
        raise InputError(f"unknown kind {unknown[0]!r} in sets {', '.join(names)}; expected some of "
                         f"{', '.join(sorted(known))}")
    hulls = None
    if hull_dir is not None and Path(hull_dir).is_dir() and any(Path(hull_dir).glob("*.iges")):
        hulls = HullLibrary(hull_dir)
    elif any(needs_hulls(s, k, i) for s in names for k, c in SETS[s] for i in range(c)
             if kinds is None or k in kinds):
        log(f"no hull files in {hull_dir}: plates cut from real hulls are skipped")
    written = []
    for s in names:
        for fp in generate_set(s, seed=SPLITS[split] if seed is None else int(seed), hulls=hulls,
                               per_kind=per_kind, kinds=kinds):
            written.append(write_field_plate(fp, out / s))
    return written
