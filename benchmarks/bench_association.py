"""Unknown association per scan: time and peak memory against M and N (issue 13, target 3).

A scan of J observations of a mapped dense world: N landmarks uniform on a square of the
``square_world`` density (0.025 per m^2), every particle's map holding all N (means jittered by
0.1 m, covariances 0.01-0.04 m^2), the particles around the true pose (0.1 m, 0.02 rad), and
the J landmarks nearest the robot observed with noise. Timed: one
``UnknownAssociation.associate`` (pre-gate, compatibility, greedy assignment, pruning) and one
whole ``FastSLAM.update_unknown`` (that, the EKF update and the resampling the weights ask
for, which copies the (M, N) maps), best of ``--repeats``; peak memory of the whole scan by
``tracemalloc`` (numpy reports its buffers to it) over a separate call. The maps have room for
2N slots, so that no capacity doubling (amortised over a run) falls into the timed scan.

``--full`` also times the compatibility over every mapped landmark, the ``(M, J, N)`` arrays the
association built before the pre-gate (``compatibility`` + ``greedy_assign`` only), for the
smaller cells::

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_association.py
        [--particles 100 300 1000] [--landmarks 1000] [--obs 36] [--full] [--figure PATH]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import tracemalloc

import numpy as np

from hybridslam.association import (
    UnknownAssociation,
    association_options,
    compatibility,
    greedy_assign,
)
from hybridslam.config import FilterConfig
from hybridslam.fastslam import FastSLAM

OBS_COV = np.diag([0.1**2, np.deg2rad(1.0) ** 2])
ODO_COV = np.diag([0.05**2, np.deg2rad(2.0) ** 2])
DENSITY = 0.025  # landmarks per m^2 (square_world(1000, 200 m))


def scene(m: int, n: int, j: int, seed: int = 0):
    """A filter whose particles all map the N landmarks, and a scan (J, 2)."""
    rng = np.random.default_rng(seed)
    side = np.sqrt(n / DENSITY)
    truth = rng.uniform(0, side, (n, 2))
    pose = np.array([side / 2, side / 2, 0.3])
    f = FastSLAM(FilterConfig(particles=m, association="unknown"), pose, ODO_COV, OBS_COV,
                 np.random.default_rng(seed + 1))
    p = f.particles
    p.poses = pose + rng.normal(0, [0.1, 0.1, 0.02], (m, 3))
    p.ensure_capacity(2 * n)  # headroom: a doubling is amortised over many scans
    p.set_maps(truth + rng.normal(0, 0.1, (m, n, 2)),
               np.eye(2) * rng.uniform(0.01, 0.04, (m, n, 1, 1)), True, slots=np.arange(n))
    p.ensure_association_arrays()
    p.hits[:, :n] = 5  # confirmed: never pruned
    near = np.argsort(np.hypot(*(truth - pose[:2]).T))[:j]
    d = truth[near] - pose[:2]
    z = np.column_stack([np.hypot(d[:, 0], d[:, 1]),
                         np.arctan2(d[:, 1], d[:, 0]) - pose[2]])
    z += rng.normal(0, np.sqrt(np.diag(OBS_COV)), (j, 2))
    return f, z


def time_scan(m, n, j, repeats):
    """Best seconds of (the association alone, the whole scan) and the scan's peak bytes."""
    best_a = best = np.inf
    for r in range(repeats):
        f, z = scene(m, n, j, seed=r)
        assoc = UnknownAssociation(association_options(None))
        t0 = time.perf_counter()
        assoc.associate(f.particles, z, OBS_COV)
        best_a = min(best_a, time.perf_counter() - t0)
        f, z = scene(m, n, j, seed=r)
        t0 = time.perf_counter()
        f.update_unknown(z)
        best = min(best, time.perf_counter() - t0)
    f, z = scene(m, n, j)
    tracemalloc.start()
    f.update_unknown(z)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return best_a, best, peak


def time_full(m, n, j):
    """The pre-gate-free compatibility over all N slots and the greedy (seconds, bytes)."""
    f, z = scene(m, n, j)
    p = f.particles
    tracemalloc.start()
    t0 = time.perf_counter()
    d2, ll = compatibility(p.poses, z, p.means, p.covs, p.known, OBS_COV)
    greedy_assign(ll, d2 <= 9.21)
    dt = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return dt, peak


def figure(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    for key, label in (("M", "N = 1000, J = 36: against M"), ("N", "M = 1000, J = 36: against N")):
        pts = sorted((r[key], r["ms"], r["mb"]) for r in rows if r["sweep"] == key)
        if not pts:
            continue
        x, ms, mb = map(np.array, zip(*pts, strict=True))
        ax = axes[0 if key == "M" else 1]
        ax.loglog(x, ms, "o-", label="time [ms]")
        ax.loglog(x, mb, "s--", label="peak memory [MB]")
        ax.axhline(100, color="grey", lw=0.8)
        ax.set_xlabel(key)
        ax.set_title(label, fontsize=9)
        ax.legend(fontsize=8)
    fig.suptitle("unknown association, one scan (pre-gated)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--particles", type=int, nargs="+", default=[100, 300, 1000])
    ap.add_argument("--landmarks", type=int, nargs="+", default=[1000])
    ap.add_argument("--obs", type=int, default=36)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--full", action="store_true", help="also time the all-slots compatibility")
    ap.add_argument("--figure", default=None, help="growth curves (M sweep at N=1000, N sweep "
                    "at M=1000) to this path")
    args = ap.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores\n")
    print("| M | N | J | association [ms] | whole scan [ms] | scan peak [MB] | "
          "all-slots compatibility [ms] | its peak [MB] |")
    print("|---|---|---|---|---|---|---|---|")
    rows = []
    cells = [(m, n, "M") for n in args.landmarks for m in args.particles]
    if args.figure:
        cells = [(m, 1000, "M") for m in (30, 100, 300, 1000, 3000)] + [
            (1000, n, "N") for n in (100, 300, 1000, 3000, 10000)]
    for m, n, sweep in cells:
        ta, t, peak = time_scan(m, n, args.obs, args.repeats)
        full = ""
        if args.full and m * n <= 300_000:
            tf, pf = time_full(m, n, args.obs)
            full = f"{1e3 * tf:.0f} | {pf / 1e6:.0f}"
        else:
            full = "- | -"
        rows.append({"sweep": sweep, "M": m, "N": n, "ms": 1e3 * t, "mb": peak / 1e6})
        print(f"| {m} | {n} | {args.obs} | {1e3 * ta:.1f} | {1e3 * t:.1f} | {peak / 1e6:.0f} "
              f"| {full} |",
              flush=True)
    if args.figure:
        figure(rows, args.figure)
        print(f"\nfigure: {args.figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
