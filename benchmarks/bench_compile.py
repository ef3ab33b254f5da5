"""First-run compilation: what a fresh install pays before numba's cache holds the kernels.

    python benchmarks/bench_compile.py                 # each variant cold, in its own process
    python benchmarks/bench_compile.py --default-run   # and hybridslam-run cold / ahead / warm

Every measurement runs in a new Python process with ``NUMBA_CACHE_DIR`` pointing at an empty
folder (numba reads it at import), so nothing from an earlier run is loaded.

- **variants**: one process per variant runs it cold on a 300-step webmap episode, then again
  warm in the same process; the difference is the compilation (seconds of wall time).
- **--default-run**: the README's main job (``hybridslam-run``, webmap, two loops,
  ``ga_pso_fastslam``) three times: cold with ``compile_ahead=false`` (the filter compiles its
  kernels itself), cold with the default ``compile_ahead=true`` (a second process compiles them
  while the physics runs, :mod:`hybridslam.warmup`) and warm (the cache from the run before).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

VARIANTS = ("fastslam1", "fastslam2", "fastslam1_unknown", "ga_pso_fastslam", "ga_pso_fastslam_c")

ONE = """
import json, sys, time
sys.path.insert(0, {here!r})
from bench_filters import episodes
from hybridslam.estimators import run_variant
from testbed.app.config import variant_spec
name = {name!r}
spec = variant_spec(name.replace("_unknown", ""))
if name.endswith("_unknown"):
    spec["association"] = "unknown"
ep = episodes(quick=True)[35].window(0, 300)
times = []
for _ in range(2):
    t = time.perf_counter()
    run_variant(ep, spec, 0)
    times.append(time.perf_counter() - t)
print(json.dumps(times))
"""


def variant_cold(name: str) -> tuple[float, float]:
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        code = ONE.format(here=str(HERE), name=name)
        out = subprocess.run([sys.executable, "-c", code], env=env, check=True,
                             capture_output=True, text=True).stdout
    cold, warm = json.loads(out.strip().splitlines()[-1])
    return cold, warm


def default_run(cache: str, workdir: str, ahead: bool) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    t = time.perf_counter()
    proc = subprocess.run(["hybridslam-run", "cache=false", "plots=false",
                           f"compile_ahead={str(ahead).lower()}"], env=env, cwd=workdir,
                          check=True, capture_output=True, text=True)
    wall = time.perf_counter() - t
    fields = dict(line.split(None, 1) for line in proc.stdout.splitlines()
                  if line.startswith("  ") and len(line.split()) == 2)
    return {"wall": wall, "physics": float(fields["physics_wall_s"]),
            "filter": float(fields["filter_wall_s"])}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--default-run", action="store_true")
    ap.add_argument("--variants", nargs="*", default=list(VARIANTS))
    args = ap.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.1f}")
    if args.variants:
        print("| variant | cold run [s] | warm run [s] | compilation [s] |")
        print("|---|---|---|---|")
        for name in args.variants:
            cold, warm = variant_cold(name)
            print(f"| {name} | {cold:.2f} | {warm:.2f} | **{cold - warm:.1f}** |", flush=True)
    if args.default_run:
        print("\n| hybridslam-run | cache | wall [s] | physics [s] | filter [s] |")
        print("|---|---|---|---|---|")
        with tempfile.TemporaryDirectory() as work:
            for label, ahead, fresh in (("compile_ahead=false", False, True),
                                        ("compile_ahead=true", True, True),
                                        ("(the cache of the run before)", True, False)):
                if fresh:
                    cache = tempfile.mkdtemp(dir=work)
                r = default_run(cache, work, ahead)
                print(f"| {label} | {'empty' if fresh else 'warm'} | {r['wall']:.1f} | "
                      f"{r['physics']:.1f} | {r['filter']:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
