"""Speed and memory of plate_recon (issue 4): one command, prints tables, writes Markdown.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_speed.py          # writes docs/benchmarks.md

1. per-step time (read, dedup, index, classify, order, fit, export) of one plate of 50 to
   2,000 points, in process, best of ``--repeat`` runs, and the growth exponent of each step
   (slope of log time over log n);
2. index + classify of clouds of 5,000 and 20,000 points, each in a fresh subprocess that
   reports its wall time and peak resident memory (``ru_maxrss``, whole process);
3. whole-process ``plate-recon --help`` and ``plate-recon reconstruct`` cold (subprocesses);
4. ``plate-recon batch`` on a folder of 60 plates: plates per second including start-up.

BLAS threads are limited (OPENBLAS_NUM_THREADS=1, set before numpy is imported, and passed
to every subprocess): tiny least-squares calls are erratic with threaded OpenBLAS.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SIZES = (50, 100, 200, 500, 1000, 2000)
BIG = (5000, 20000)
STEPS = ("read", "dedup", "index", "classify", "order", "fit", "export")


def plate_points(n: int, *, seed: int = 0, width: float = 2500.0, length: float = 8000.0,
                 offset=(52000.0, 7000.0, 3000.0)) -> np.ndarray:
    """A hull-like doubly curved plate with about ``n`` points: a near-square grid over the
    plate (boundary rows included) plus 15 % random interior points, shuffled, ship
    coordinates (mm). Returns (n', 3) float with n' close to n."""
    rng = np.random.default_rng(seed)
    n_grid = int(round(0.85 * n))
    ny = max(3, int(round(np.sqrt(n_grid * length / width))))
    nx = max(3, int(round(n_grid / ny)))
    u, v = np.meshgrid(np.linspace(0, 1, nx), np.linspace(0, 1, ny), indexing="ij")
    ru, rv = rng.uniform(0.04, 0.96, (2, max(n - nx * ny, 0)))
    uu, vv = np.concatenate([u.ravel(), ru]), np.concatenate([v.ravel(), rv])
    z = 400.0 * (uu - 0.5) ** 2 + 150.0 * (vv - 0.5) ** 2 + 60.0 * uu * vv
    pts = np.stack([uu * width, vv * length, z], 1) + offset
    return pts[rng.permutation(len(pts))]


def write_xyz(path: Path, pts: np.ndarray) -> Path:
    path.write_text("\n".join(f"{x:.4f} {y:.4f} {z:.4f}" for x, y, z in pts) + "\n")
    return path


def per_step(tmp: Path, repeat: int) -> list[dict]:
    from cad_export import write_step
    from plate_recon.pipeline import reconstruct

    write_step  # noqa: B018 - imported before timing (OCP import is not a per-plate cost)
    warm = write_xyz(tmp / "warm.xyz", plate_points(100, seed=99))
    write_step(reconstruct(warm), tmp / "warm.step")
    rows = []
    for n in SIZES:
        path = write_xyz(tmp / f"p{n}.xyz", plate_points(n))
        best: dict[str, float] = {}
        for _ in range(repeat):
            res = reconstruct(path)
            t0 = time.perf_counter()
            write_step(res, tmp / f"p{n}.step")
            times = dict(res.timings_s, export=time.perf_counter() - t0)
            for k, v in times.items():
                best[k] = min(best.get(k, np.inf), v)
        total = sum(best.get(s, 0.0) for s in STEPS)
        rows.append({"n": len(res.points), "ctrl": res.surface.n_ctrl[0], "rmse": res.rmse,
                     **{s: best.get(s, float("nan")) for s in STEPS}, "total": total})
    return rows


def growth(rows: list[dict]) -> dict[str, float]:
    n = np.log([r["n"] for r in rows])
    out = {}
    for s in (*STEPS, "total"):
        t = np.array([r[s] for r in rows])
        ok = np.isfinite(t) & (t > 0)
        out[s] = float(np.polyfit(n[ok], np.log(t[ok]), 1)[0]) if ok.sum() >= 2 else float("nan")
    return out


BIG_SCRIPT = r"""
import os, sys, time, json, resource
sys.path.insert(0, sys.argv[2])
import numpy as np
from benchmarks.bench_speed import plate_points
from plate_recon.config import DEFAULT_CONFIG, DEFAULT_METHOD
from plate_recon.index import topological_index
from plate_recon.classifiers import classify_boundary
n = int(sys.argv[1])
pts = plate_points(n, width=20000.0, length=60000.0)
pts = pts - np.round(pts.mean(axis=0))
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t0 = time.perf_counter(); idx = topological_index(pts, config=DEFAULT_CONFIG); t1 = time.perf_counter()
lab = classify_boundary(pts, idx, method=DEFAULT_METHOD, config=DEFAULT_CONFIG); t2 = time.perf_counter()
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"n": len(pts), "index": t1 - t0, "classify": t2 - t1, "boundary": int(lab.sum()),
                  "rss_before_mb": base / 1024, "peak_rss_mb": peak / 1024}))
"""


def env() -> dict[str, str]:
    e = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    e["PYTHONPATH"] = str(ROOT) + os.pathsep + e.get("PYTHONPATH", "")
    return e


def big_clouds() -> list[dict]:
    rows = []
    for n in BIG:
        out = subprocess.run([sys.executable, "-c", BIG_SCRIPT, str(n), str(ROOT)],
                             capture_output=True, text=True, env=env(), timeout=600)
        if out.returncode != 0:
            rows.append({"n": n, "error": out.stderr.strip().splitlines()[-1:]})
            continue
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
    return rows


def cli() -> list[str]:
    exe = shutil.which("plate-recon", path=str(Path(sys.executable).parent))
    return [exe] if exe else [sys.executable, "-m", "plate_recon.cli"]


def timed(cmd: list[str], **kw) -> tuple[float, subprocess.CompletedProcess]:
    t0 = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True, env=env(), **kw)
    return time.perf_counter() - t0, out


def whole_process(tmp: Path) -> dict:
    path = write_xyz(tmp / "cold.xyz", plate_points(300, seed=3))
    t_help = min(timed([*cli(), "--help"])[0] for _ in range(3))
    runs = []
    for i in range(3):
        dt, out = timed([*cli(), "reconstruct", str(path), "-o", str(tmp / f"cold{i}.step")])
        if out.returncode != 0:
            raise RuntimeError(f"plate-recon reconstruct failed: {out.stderr[-500:]}")
        runs.append(dt)
    t_imp = min(timed([sys.executable, "-c", "import plate_recon"])[0] for _ in range(3))
    return {"help_s": t_help, "reconstruct_cold_s": min(runs), "import_s": t_imp}


def batch(tmp: Path, n_plates: int, *, source: Path | None = None) -> dict:
    """``plate-recon batch`` on ``n_plates`` generated plates, or on the point files of the
    folder ``source`` (points only: the labels are dropped, as a user's files have none)."""
    from plate_recon.lab.synthetic import REALISTIC_KINDS, realistic_plate

    name = "batch" if source is None else source.name
    folder = tmp / f"{name}_in"
    folder.mkdir()
    if source is None:
        for i in range(n_plates):
            plate = realistic_plate(i, kind=REALISTIC_KINDS[i % len(REALISTIC_KINDS)])
            write_xyz(folder / f"plate_{i:03d}.xyz", plate.points)
    else:
        from plate_recon.io import read_points

        files = sorted(source.rglob("*.csv"))
        for p in files:
            write_xyz(folder / f"{p.stem}.xyz", read_points(p).points)
        n_plates = len(files)
    out_dir = tmp / f"{name}_out"
    load = os.getloadavg()[0]
    dt, out = timed([*cli(), "batch", str(folder), "-o", str(out_dir), "--no-progress"],
                    timeout=1800)
    reports = sorted(out_dir.glob("*.json"))
    per_plate = []
    for r in reports:
        try:
            per_plate.append(json.loads(r.read_text()).get("timings_s", {}).get("total", np.nan))
        except (json.JSONDecodeError, AttributeError):
            pass
    return {"name": name, "load": load,
            "plates": n_plates, "converted": len(reports), "wall_s": dt, "rc": out.returncode,
            "s_per_plate": dt / n_plates, "plates_per_s": n_plates / dt,
            "in_process_median_s": float(np.nanmedian(per_plate)) if per_plate else float("nan")}


def fmt_ms(x: float) -> str:
    return f"{1e3 * x:.1f}" if np.isfinite(x) else "-"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--batch-plates", type=int, default=60)
    ap.add_argument("--skip-big", action="store_true")
    ap.add_argument("--skip-batch", action="store_true")
    ap.add_argument("--batch-dir", type=Path, action="append", default=[],
                    help="also time batch on the point files of this folder (may repeat)")
    ap.add_argument("--only-batch", action="store_true", help="the batch tables only")
    ap.add_argument("--markdown", type=Path, default=ROOT / "docs" / "benchmarks.md")
    args = ap.parse_args(argv)

    md = ["# Speed and memory", "",
          f"Generated by `OPENBLAS_NUM_THREADS=1 python benchmarks/bench_speed.py` on "
          f"{platform.machine()} with {os.cpu_count()} cores, Python {platform.python_version()} "
          f"({time.strftime('%Y-%m-%d')}). Times in ms unless marked s; best of "
          f"{args.repeat} runs in process.", ""]
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        rows = [] if args.only_batch else per_step(tmp, args.repeat)
        g = growth(rows) if rows else {}
        if rows:
            head = ["n", "ctrl", *STEPS, "total"]
            print("per-step time (ms):")
            print(" ".join(f"{h:>9s}" for h in head))
            md += ["## Per step, one plate", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
            for r in rows:
                cells = [str(r["n"]), str(r["ctrl"]), *(fmt_ms(r[s]) for s in (*STEPS, "total"))]
                print(" ".join(f"{c:>9s}" for c in cells))
                md.append("| " + " | ".join(cells) + " |")
            gcells = ["growth n^k", "", *(f"{g[s]:.2f}" for s in (*STEPS, "total"))]
            print(" ".join(f"{c:>9s}" for c in gcells))
            md += ["| " + " | ".join(gcells) + " |", "",
                   "*growth*: exponent k of time ~ n^k fitted over the sizes above.", ""]
        if not args.skip_big and not args.only_batch:
            big = big_clouds()
            print("index + classify, large clouds:")
            md += ["## Index + classify, large clouds (fresh process each)", "",
                   "| points | index s | classify s | peak RSS MB (whole process) | RSS before MB |",
                   "|---|---|---|---|---|"]
            for b in big:
                if "error" in b:
                    print(f"  {b['n']}: FAILED {b['error']}")
                    md.append(f"| {b['n']} | failed: {b['error']} | | | |")
                    continue
                line = (f"| {b['n']} | {b['index']:.2f} | {b['classify']:.2f} | "
                        f"{b['peak_rss_mb']:.0f} | {b['rss_before_mb']:.0f} |")
                print("  " + line)
                md.append(line)
            md.append("")
        if not args.only_batch:
            wp = whole_process(tmp)
            print(f"whole process: --help {wp['help_s']:.2f} s, import plate_recon {wp['import_s']:.2f} s, "
                  f"reconstruct cold {wp['reconstruct_cold_s']:.2f} s")
            md += ["## Whole process (subprocess, best of 3)", "",
                   "| command | s |", "|---|---|",
                   f"| `plate-recon --help` | {wp['help_s']:.2f} |",
                   f"| `python -c 'import plate_recon'` | {wp['import_s']:.2f} |",
                   f"| `plate-recon reconstruct` (300 points, STEP) cold | {wp['reconstruct_cold_s']:.2f} |",
                   ""]
        if not args.skip_batch:
            runs = [batch(tmp, args.batch_plates)] + [batch(tmp, 0, source=d) for d in args.batch_dir]
            md += ["## Batch (`plate-recon batch`, default workers)", "",
                   "| plates | converted | exit | wall s | s / plate incl. start-up | plates / s | "
                   "in-process median ms / plate | load before |",
                   "|---|---|---|---|---|---|---|---|"]
            for b in runs:
                print(f"batch {b['name']}: {b['converted']}/{b['plates']} plates in "
                      f"{b['wall_s']:.1f} s = {b['s_per_plate']:.3f} s/plate "
                      f"({b['plates_per_s']:.1f} plates/s), in-process median "
                      f"{b['in_process_median_s'] * 1e3:.0f} ms/plate, rc {b['rc']}, "
                      f"load {b['load']:.1f}")
                md.append(f"| {b['name']}: {b['plates']} | {b['converted']} | {b['rc']} | "
                          f"{b['wall_s']:.1f} | {b['s_per_plate']:.3f} | {b['plates_per_s']:.1f} | "
                          f"{1e3 * b['in_process_median_s']:.0f} | {b['load']:.1f} |")
            md.append("")
    args.markdown.parent.mkdir(parents=True, exist_ok=True)
    args.markdown.write_text("\n".join(md) + "\n")
    print(f"wrote {args.markdown}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
