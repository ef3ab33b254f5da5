"""Before/after of every variant in CPU time, for a machine too loaded for wall times.

On a shared 2-core machine a run's wall time swings 2-3x with the other jobs; the CPU time the
process itself spends (``time.process_time``) swings far less (it still feels cache and memory
bandwidth contention). Each child process builds the webmap episode, then runs each variant
(M particles) and the plain numpy reference (``reference_fastslam.py``) ``--repeats`` times in
turn, and reports the least CPU time per control step of each; the parent alternates children
of this checkout and of ``--before DIR`` (another ``hybridslam`` first on ``PYTHONPATH``)
``--rounds`` times and keeps the least of all. The variants' specs are composed once, by this
checkout's ``testbed`` in the parent, and handed to the children as JSON, so a "before" library
needs no matching ``testbed``::

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_cpu_ab.py --before DIR
        [--particles 100] [--repeats 2] [--rounds 2] [--variants ...]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
VARIANTS = ["fastslam1", "fastslam2", "ga_fastslam", "pso_fastslam", "ga_pso_fastslam",
            "ga_pso_fastslam_c"]


def child(specs: dict, m, repeats) -> dict:
    import numpy as np

    sys.path.insert(0, str(HERE))
    from bench_variants import webmap_episode
    from reference_fastslam import reference_fastslam1

    from hybridslam.variants import run_variant

    ep = webmap_episode()
    variants = list(specs)
    best = {}
    for _ in range(repeats):
        for v in [*variants, "reference"]:
            t0 = time.process_time()
            if v == "reference":
                reference_fastslam1(ep, m, np.random.default_rng(0))
            else:
                run_variant(ep, {**specs[v], "particles": m}, 0)
            best[v] = min(best.get(v, np.inf), time.process_time() - t0)
    return {v: 1e6 * t / ep.n_steps for v, t in best.items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=False, default=None)
    ap.add_argument("--variants", nargs="+", default=VARIANTS)
    ap.add_argument("--particles", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)  # JSON specs
    args = ap.parse_args(argv)
    if args.child:
        specs = json.loads(Path(args.child).read_text())
        print(json.dumps(child(specs, args.particles, args.repeats)))
        return 0
    import tempfile

    from testbed.app.config import variant_spec

    # the variant files composed over the schema, once, by this checkout
    spec_file = Path(tempfile.mkdtemp()) / "specs.json"
    spec_file.write_text(json.dumps({v: variant_spec(v) for v in args.variants}))
    libs = [("after", None)] + ([("before", args.before)] if args.before else [])
    best: dict = {}
    for _ in range(args.rounds):
        for label, lib in libs:
            env = dict(os.environ)
            if lib:
                env["PYTHONPATH"] = str(Path(lib).resolve()) + os.pathsep + env.get(
                    "PYTHONPATH", "")
            cmd = [sys.executable, str(Path(__file__).resolve()), "--child", str(spec_file),
                   "--particles", str(args.particles), "--repeats", str(args.repeats)]
            out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
            for v, us in json.loads(out.stdout.strip().splitlines()[-1]).items():
                best[label, v] = min(best.get((label, v), float("inf")), us)
    print(f"webmap, M = {args.particles}, CPU us per control step (least of {args.rounds} x "
          f"{args.repeats}); load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores\n")
    print("| variant | before | after | before / after | after / reference (same process) |")
    print("|---|---|---|---|---|")
    for v in [*args.variants, "reference"]:
        a = best["after", v]
        b = best.get(("before", v))
        ref = best["after", "reference"]
        print(f"| {v} | {'-' if b is None else f'{b:.1f}'} | {a:.1f} | "
              f"{'-' if b is None else f'{b / a:.2f}'} | {a / ref:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
