"""Issue 10's fit criteria, the fit before issue 10 against the new default, with the peer.

One command::

    OPENBLAS_NUM_THREADS=1 python benchmarks/sizing_compare.py DIR [DIR ...] [--json OUT]

Each DIR is an independent set folder (``lab.fieldplates`` files with ``.truth.npz``, e.g.
/work/data/independent/dev/hull); its noise-free four-corner plates are fitted with their
TRUE boundary (``lab.labelled.fit_labelled``) under each configuration of ``CONFIGS`` and
built by ``make_surface`` (``lab.peer``) once; every face is measured against the truth
file's samples the same way (``benchmarks/accuracy.py``). Printed per folder and
configuration: median true RMS (ours, peer), the share of plates within 1.25 x peer + 0.1 mm,
the worst true RMS, and the median / 90th percentile fit time. ``--reconstruct K`` also times
the whole ``reconstruct`` (classification, ordering, fit) on the first K plates of each folder.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from accuracy import PEER_FACTOR, PEER_SLACK_MM, independent_plates  # noqa: E402

from plate_recon import reconstruct  # noqa: E402
from plate_recon.config import DEFAULT_CONFIG  # noqa: E402
from plate_recon.errors import PlateReconError  # noqa: E402
from plate_recon.fitting import surface_distances  # noqa: E402
from plate_recon.lab.labelled import fit_labelled  # noqa: E402
from plate_recon.lab.peer import face_sample_distances, labelled_peer_face  # noqa: E402

#: The fit before issue 10 and the new default.
CONFIGS = {"old (eq4/gcv)": replace(DEFAULT_CONFIG, sizing="eq4", fairing_criterion="gcv"),
           "new (cv/hybrid)": DEFAULT_CONFIG}


def rms(d: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.asarray(d, dtype=float) ** 2)))


def measure(folder: Path, n_reconstruct: int) -> dict:
    plates = [p for p in independent_plates(folder) if p.noise_mm == 0]
    out: dict = {"folder": str(folder), "plates": len(plates), "peer": {}, "ours": {},
                 "reconstruct_s": {}}
    for p in plates:
        try:
            out["peer"][p.name] = rms(face_sample_distances(labelled_peer_face(p), p.truth))
        except PlateReconError as exc:
            print(f"  {p.name}: make_surface FAILED {exc}", file=sys.stderr)
    for label, config in CONFIGS.items():
        res = {}
        for p in plates:
            t0 = time.perf_counter()
            try:
                fit = fit_labelled(p, config=config)
            except PlateReconError as exc:
                print(f"  {p.name} {label}: FAILED {exc}", file=sys.stderr)
                continue
            dt = time.perf_counter() - t0
            res[p.name] = {"rms": rms(surface_distances(fit, p.truth)[0]), "fit_s": dt,
                           "n": p.n, "n_ctrl": list(fit.n_ctrl)}
        out["ours"][label] = res
        times = []
        for p in plates[:n_reconstruct]:
            t0 = time.perf_counter()
            try:
                reconstruct(p.points, config=config)
            except PlateReconError:
                continue
            times.append(time.perf_counter() - t0)
        out["reconstruct_s"][label] = times
    return out


def report(m: dict) -> list[str]:
    lines = [f"{m['folder']}: {m['plates']} noise-free four-corner plates, "
             f"peer built on {len(m['peer'])}"]
    peer_all = np.array(list(m["peer"].values()))
    lines.append(f"  peer: median {np.median(peer_all):.3f} mm, worst {peer_all.max():.3f} mm")
    for label, res in m["ours"].items():
        names = [k for k in res if k in m["peer"]]
        ours = np.array([res[k]["rms"] for k in names])
        peer = np.array([m["peer"][k] for k in names])
        within = float(np.mean(ours <= PEER_FACTOR * peer + PEER_SLACK_MM))
        worst = max(res, key=lambda k: res[k]["rms"])
        fit_s = np.array([r["fit_s"] for r in res.values()])
        rec = np.array(m["reconstruct_s"].get(label, []))
        rec_txt = (f", reconstruct median {np.median(rec):.3f} s p90 {np.percentile(rec, 90):.3f}"
                   f" s on {rec.size}" if rec.size else "")
        lines.append(
            f"  {label:16s} fitted {len(res)}: median {np.median(ours):.3f} mm (peer "
            f"{np.median(peer):.3f}), within {100 * within:.0f} %, worst {res[worst]['rms']:.3f}"
            f" mm ({worst}, peer {m['peer'].get(worst, float('nan')):.3f}); fit median "
            f"{np.median(fit_s):.3f} s p90 {np.percentile(fit_s, 90):.3f} s{rec_txt}")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("folders", type=Path, nargs="+")
    ap.add_argument("--reconstruct", type=int, default=0, metavar="K")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    results = []
    for folder in args.folders:
        m = measure(folder, args.reconstruct)
        results.append(m)
        print("\n".join(report(m)), flush=True)
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
