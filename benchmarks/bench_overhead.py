"""Where the time of a small filter goes: fixed per-call cost against arithmetic that grows with M.

Each variant runs on the webmap (``bench_variants.webmap_episode``) at M = 2, 100 and 1000,
best of ``--repeats``. Time per control step is modelled as ``t(M) = a + b M``: ``a`` (the time
at M -> 0: Python, numpy dispatch and allocation of a fixed number of small array operations)
from the M = 2 run, ``b`` from M = 1000. The share of ``a`` in t(100) is the part of today's
M = 100 cost that no vectorisation over particles can remove, only fewer operations (fusion,
a compiled kernel)::

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_overhead.py [--repeats 2]
        [--steps 3000]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_variants import VARIANTS, webmap_episode  # noqa: E402

from hybridslam.variants import run_variant  # noqa: E402
from testbed.app.config import variant_spec

SIZES = (2, 100, 1000)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--steps", type=int, default=3000, help="first steps of the episode")
    ap.add_argument("--variants", nargs="+", default=VARIANTS)
    args = ap.parse_args(argv)
    ep = webmap_episode(0).window(0, args.steps)
    print(f"webmap, first {ep.n_steps} steps, best of {args.repeats}, load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores\n")
    print("| variant | t(2) us | t(100) us | t(1000) us | fixed a us | per particle b ns | "
          "a / t(100) |")
    print("|---|---|---|---|---|---|---|")
    for name in args.variants:
        spec = variant_spec(name)
        t = {}
        for m in SIZES:
            t[m] = min(run_variant(ep, {**spec, "particles": m}, 0).filter_wall_s
                       for _ in range(args.repeats)) * 1e6 / ep.n_steps
        b = (t[1000] - t[2]) / 998
        a = t[2] - 2 * b
        print(f"| {name} | {t[2]:.1f} | {t[100]:.1f} | {t[1000]:.1f} | {a:.1f} | "
              f"{1e3 * b:.1f} | {a / t[100]:.0%} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
