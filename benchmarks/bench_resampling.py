"""Resampling independent of map size (issue 13, target 2): time per step and peak memory of
FastSLAM 1.0 mapping a whole dense world, against the number of landmarks N and particles M.

World: N landmarks uniform at 0.2 per m^2 on a square, driven whole by a lawnmower path (rows
16 m apart, sensor range 10 m, field of view 180 deg: 20-40 observations per epoch, an epoch
every 8 control steps of 0.05 s at 3 m/s), kinematic
(:func:`hybridslam.synthetic.simulate_episode`).
Each cell runs in its own process (``--one N M``) so that its peak RSS is its own; the figure
is ``RunResult.filter_wall_s`` over all control steps. ``--lib DIR`` puts another checkout's
``hybridslam`` first on the path (the "before" of a comparison)::

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_resampling.py
        [--landmarks 1000 3000 10000] [--particles 1000] [--webmap 10000] [--lib DIR]
        [--before DIR] [--figure docs/figures/resampling_growth.png]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
DENSITY = 0.2  # landmarks per m^2
SPACING = 16.0  # m between lawnmower rows
MAX_RANGE = 10.0


def lawnmower_episode(n: int, seed: int = 0):
    import numpy as np

    from hybridslam.synthetic import simulate_episode

    rng = np.random.default_rng(seed)
    side = float(np.sqrt(n / DENSITY))
    landmarks = rng.uniform(0.0, side, (n, 2))
    ys = np.arange(SPACING / 2, side, SPACING)
    xs = np.array([4.0, side - 4.0])
    # each row: from one side to the other, alternating
    waypoints = []
    for i, y in enumerate(ys):
        a, b = (xs[0], xs[1]) if i % 2 == 0 else (xs[1], xs[0])
        waypoints += [[a, y], [b, y]]
    return simulate_episode(landmarks, np.array(waypoints), rng, loops=1, speed=3.0,
                            control_dt=0.05, observe_every=8, max_range=MAX_RANGE, fov=np.pi,
                            at_waypoint=2.0, max_turn_rate=0.8,
                            initial_pose=(xs[0], ys[0], 0.0),
                            max_steps=400_000)


def one(n: int, m: int, webmap: bool) -> dict:
    import numpy as np

    from hybridslam.config import FilterConfig
    from hybridslam.runner import run_filter

    if webmap:
        sys.path.insert(0, str(HERE))
        from bench_filters import episodes

        ep = episodes(quick=True)[35]
    else:
        ep = lawnmower_episode(n)
    t0 = time.perf_counter()
    res = run_filter(ep, FilterConfig(proposal="fastslam1", particles=m), seed=0)
    wall = time.perf_counter() - t0
    epochs = len(np.unique(ep.obs_step))
    return {"N": n, "M": m, "webmap": webmap, "steps": int(ep.n_steps), "epochs": epochs,
            "obs_per_epoch": len(ep.obs_step) / max(epochs, 1),
            "mapped": int(len(res.landmark_ids)), "us_per_step": 1e6 * res.filter_wall_s
            / ep.n_steps, "wall_s": wall, "resamples": int(np.sum(res.resampled)),
            "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}


def run_cell(n, m, webmap, lib):
    env = dict(os.environ)
    if lib:
        env["PYTHONPATH"] = str(Path(lib).resolve()) + os.pathsep + env.get("PYTHONPATH", "")
    cmd = [sys.executable, str(Path(__file__).resolve()), "--one", str(n), str(m)]
    if webmap:
        cmd.append("--webmap-one")
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def figure(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(9, 3.4))
    for label, sel in (("after", [r for r in rows if r["label"] == "after"]),
                       ("before", [r for r in rows if r["label"] == "before"])):
        pts = sorted((r["N"], r["us_per_step"], r["peak_mb"]) for r in sel if not r["webmap"])
        if not pts:
            continue
        n, us, mb = zip(*pts, strict=True)
        ax[0].loglog(n, us, "o-", label=label)
        ax[1].loglog(n, mb, "s-", label=label)
    ax[0].set_xlabel("landmarks N (mapped whole)")
    ax[0].set_ylabel("us / control step")
    ax[1].set_xlabel("landmarks N (mapped whole)")
    ax[1].set_ylabel("peak RSS [MB]")
    for a in ax:
        a.legend(fontsize=8)
    fig.suptitle("FastSLAM 1.0, M = 1000, lawnmower over a 0.2 / m^2 world", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--landmarks", type=int, nargs="+", default=[1000, 3000, 10000])
    ap.add_argument("--particles", type=int, nargs="+", default=[1000])
    ap.add_argument("--webmap", type=int, nargs="*", default=[10000],
                    help="particle counts on the webmap")
    ap.add_argument("--lib", default=None, help="a directory holding another 'hybridslam'")
    ap.add_argument("--before", default=None, help="also run every cell with this --lib")
    ap.add_argument("--before-max-n", type=int, default=3000,
                    help="largest N run with --before (its dense maps copy N slots per "
                    "particle on every resample: N = 10 000 takes long and ~2.5 GB)")
    ap.add_argument("--figure", default=None)
    ap.add_argument("--one", type=int, nargs=2, help=argparse.SUPPRESS)
    ap.add_argument("--webmap-one", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(one(args.one[0], args.one[1], args.webmap_one)))
        return 0
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores\n")
    print("| world | N | M | version | steps | obs / epoch | mapped | resamples | us / step | "
          "peak RSS [MB] |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    cells = [(n, m, False) for m in args.particles for n in args.landmarks]
    cells += [(35, m, True) for m in args.webmap]
    rows = []
    for n, m, web in cells:
        versions = [("after", args.lib)]
        if args.before and (web or n <= args.before_max_n):
            versions.append(("before", args.before))
        for label, lib in versions:
            try:
                r = run_cell(n, m, web, lib)
            except subprocess.CalledProcessError as err:
                print(f"| {'webmap' if web else 'lawnmower'} | {n} | {m} | {label} | failed: "
                      f"{err.stderr.strip().splitlines()[-1]} |", flush=True)
                continue
            r["label"] = label
            rows.append(r)
            print(f"| {'webmap' if web else 'lawnmower'} | {n} | {m} | {label} | {r['steps']} | "
                  f"{r['obs_per_epoch']:.1f} | {r['mapped']} | {r['resamples']} | "
                  f"{r['us_per_step']:.0f} | {r['peak_mb']:.0f} |", flush=True)
    if args.figure:
        figure(rows, args.figure)
        print(f"\nfigure: {args.figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
