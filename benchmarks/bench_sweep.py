"""Wall time of a sweep with and without the episode cache (hydra/launcher=joblib).

    python benchmarks/bench_sweep.py                      # 6 variants x 2 seeds, webmap, 1 loop
    python benchmarks/bench_sweep.py --seeds 100-103 --jobs 2
    python benchmarks/bench_sweep.py --preset comparison  # the whole preset: cold, then warm
    python benchmarks/bench_sweep.py --preset comparison --keep runs/comparison  # keep the sweeps

Runs the same sweep three times through ``hybridslam-run -m ... hydra/launcher=joblib``:
re-simulating every run (``cache=false``), from a cold cache (an empty ``cache_dir``: each
episode simulated once), and from the warm cache (every episode loaded), and prints the wall
times, how many runs hit the cache, and what the cache saved. With ``--preset`` it times the
preset cold and warm only (re-simulating 720 runs is what the cache is for). The reference is
off in the default sweep (it is cached like the episode; ``--reference`` turns it on).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
VARIANTS = "fastslam1,fastslam2,ga_fastslam,pso_fastslam,ga_pso_fastslam,ga_pso_fastslam_c"


def _seeds(text: str) -> str:
    if "-" in text:
        lo, hi = map(int, text.split("-"))
        return f"range({lo},{hi + 1})"
    return text


def sweep(folder: Path, overrides: list[str]) -> tuple[float, list[dict]]:
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "testbed.app.run", "-m", *overrides,
                           f"hydra.sweep.dir={folder}"], cwd=ROOT, capture_output=True,
                          text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"sweep failed:\n{proc.stderr[-3000:]}")
    runs = [json.loads(p.read_text()) for p in folder.rglob("metrics.json")]
    return wall, runs


def _line(name, wall, runs):
    hits = sum(m.get("cache") == "hit" for m in runs)
    sim = sum(m.get("physics_wall_s", 0.0) + m.get("sensing_wall_s", 0.0) for m in runs)
    return (f"  {name:<22} {wall:8.1f} s   {len(runs):4d} runs   {hits:4d} cache hits   "
            f"physics + sensing {sim:8.1f} s")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--variants", default=VARIANTS)
    p.add_argument("--seeds", default="100-101", help="e.g. 100-129 or 100,101")
    p.add_argument("--jobs", type=int, default=2, help="joblib workers")
    p.add_argument("--reference", action="store_true")
    p.add_argument("--preset", help="time +experiment=NAME instead (cold and warm cache)")
    p.add_argument("--keep", type=Path, help="write the sweeps and the cache under this folder "
                   "(kept, for the report) instead of a temporary one; it must not exist")
    args = p.parse_args(argv)
    if args.keep is not None and args.keep.exists():
        raise SystemExit(f"--keep {args.keep}: already exists (the cold run needs an empty cache)")
    common = ["hydra/launcher=joblib", f"hydra.launcher.n_jobs={args.jobs}", "plots=false",
              "progress=false"]
    with tempfile.TemporaryDirectory() as scratch:
        tmp = Path(scratch) if args.keep is None else args.keep.resolve()
        tmp.mkdir(parents=True, exist_ok=True)
        if args.preset:
            over = [f"+experiment={args.preset}", *common, f"cache_dir={tmp / 'cache'}"]
            cold = sweep(tmp / "cold", over)
            warm = sweep(tmp / "warm", over)
            print(f"+experiment={args.preset}, joblib n_jobs={args.jobs}")
            print(_line("cold cache", *cold))
            print(_line("warm cache", *warm))
            return 0
        over = [f"variant={args.variants}", f"seed={_seeds(args.seeds)}", "world.loops=1",
                f"reference={str(args.reference).lower()}", *common]
        resim = sweep(tmp / "resim", [*over, "cache=false"])
        cached = [*over, "cache=true", f"cache_dir={tmp / 'cache'}"]
        cold = sweep(tmp / "cold", cached)
        warm = sweep(tmp / "warm", cached)
    n_var = len(args.variants.split(","))
    print(f"{n_var} variants x seeds {args.seeds}, webmap one loop, joblib n_jobs={args.jobs}")
    print(_line("re-simulating", *resim))
    print(_line("cold cache", *cold))
    print(_line("warm cache", *warm))
    print(f"  speed-up: cold cache {resim[0] / cold[0]:.2f}x, warm cache "
          f"{resim[0] / warm[0]:.2f}x against re-simulating")
    return 0


if __name__ == "__main__":
    sys.exit(main())
