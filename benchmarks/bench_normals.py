"""Standard normals: numpy's ``Generator.standard_normal`` against ``hybridslam.normals``
(the same numbers from the same stream), ns per normal, interleaved best of N.

    OMP_NUM_THREADS=1 python benchmarks/bench_normals.py --sizes 200 2000 20000 200000
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hybridslam.normals import fast_path_available, standard_normal


def best_ns(fn, n: int, reps: int) -> float:
    best = float("inf")
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return 1e9 * best / n


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[200, 2000, 20000, 200000])
    ap.add_argument("--repeats", type=int, default=200)
    args = ap.parse_args(argv)
    print(f"fast path available: {fast_path_available()}")
    print("| normals per call | numpy [ns / normal] | hybridslam.normals [ns / normal] | ratio |")
    print("|---|---|---|---|")
    rng = np.random.default_rng(0)
    for n in args.sizes:
        reps = max(5, args.repeats * 20000 // max(n, 20000))
        ref = best_ns(lambda n=n: rng.standard_normal(n), n, reps)
        ours = best_ns(lambda n=n: standard_normal(rng, n), n, reps)
        print(f"| {n} | {ref:.1f} | {ours:.1f} | {ref / ours:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
