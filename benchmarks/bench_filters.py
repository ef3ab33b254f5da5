"""Filter time per control step of FastSLAM 1.0 and 2.0 for M in {100, 1000} x N in {35, 1000}.

Time per control step is ``RunResult.filter_wall_s / K`` from :func:`hybridslam.runner.run_filter`:
prediction, observation epochs (one every 8 steps) and estimates, amortised over all K steps.
Each cell is the best of ``--repeats`` runs on the same episode and seed (the least disturbed).
Run it on one core, with nothing else heavy in parallel::

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_filters.py [--repeats 3]
        [--quick] [--profile]

Episodes (kinematic, :func:`hybridslam.synthetic.simulate_episode`, default noise):

- N = 35: the webmap of Bailey and Nieto (``conf/world/webmap.yaml``, identical to
  ``/work/shared/reference/example_webmap.yaml``), one loop, at-waypoint 1 m, seed 0:
  8894 steps, about 1.4 observations per epoch; 30 of the 35 landmarks come into view.
- N = 1000: a *dense* world, ``square_world(1000, 200 m)``, one loop, seed 1: 6144 steps, about
  36 observations per epoch, ~700 of the 1000 landmarks mapped by the end. A world of the
  webmap's density with 1000 landmarks would need a path of ~250 000 steps before the map held
  them all, so this one measures the cost of a big map *and* of many observations per epoch.

Target: FastSLAM 1.0, M = 100, N = 35 at or under 50 us per control step on one core.
``--profile`` prints the cProfile top 15 (by own time) of that case. ``--quick`` runs each cell
once and the dense episode's first 1500 steps only.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import os
import pstats
import sys
from pathlib import Path

import numpy as np
import yaml

from hybridslam.config import FilterConfig
from hybridslam.runner import run_filter
from hybridslam.synthetic import simulate_episode, square_world

ROOT = Path(__file__).resolve().parents[1]
TARGET_US = 50.0
PROPOSALS = ("fastslam1", "fastslam2")
PARTICLES = (100, 1000)


def episodes(quick: bool = False) -> dict:
    """The two benchmark episodes by their landmark count N."""
    world = yaml.safe_load((ROOT / "conf" / "world" / "webmap.yaml").read_text())
    webmap = simulate_episode(world["landmarks"], world["waypoints"], np.random.default_rng(0),
                              loops=1, at_waypoint=1.0)
    rng = np.random.default_rng(1)
    landmarks, waypoints = square_world(1000, 200.0, rng)
    dense = simulate_episode(landmarks, waypoints, rng, loops=1)
    if quick:
        dense = dense.window(0, 1500)
    return {35: webmap, 1000: dense}


def time_cell(episode, proposal: str, m: int, repeats: int, seed: int = 0):
    """Best filter time per control step [s] over ``repeats`` runs, and the last result."""
    best, result = np.inf, None
    for _ in range(repeats):
        result = run_filter(episode, FilterConfig(proposal=proposal, particles=m), seed=seed)
        best = min(best, result.filter_wall_s / episode.n_steps)
    return best, result


def run(repeats: int = 3, quick: bool = False, out=sys.stdout) -> list[dict]:
    """Time every cell and print the table; returns the rows."""
    eps = episodes(quick)
    for n, ep in eps.items():
        n_epochs = len(np.unique(ep.obs_step))
        print(f"N={n}: {ep.n_steps} control steps, {n_epochs} epochs, "
              f"{ep.n_observations / max(n_epochs, 1):.1f} observations per epoch, "
              f"{len(np.unique(ep.obs_id))} landmarks observed", file=out)
    rows = []
    for proposal in PROPOSALS:
        for n, ep in eps.items():
            for m in PARTICLES:
                per_step, res = time_cell(ep, proposal, m, repeats)
                rows.append({
                    "filter": proposal, "N": n, "M": m, "steps": ep.n_steps,
                    "us_per_step": 1e6 * per_step,
                    "ms_per_epoch": 1e3 * per_step * ep.n_steps / max(len(res.epoch_step), 1),
                    "mapped": len(res.landmark_ids), "resamples": res.resamples,
                })
    print(f"\nbest of {repeats}; OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}, "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}, "
          f"numpy {np.__version__}, load average {os.getloadavg()[0]:.1f} "
          f"on {os.cpu_count()} cores (above ~1 the figures are inflated)\n", file=out)
    print("| filter | N | M | us / control step | ms / epoch | landmarks mapped | resamples |",
          file=out)
    print("|---|---|---|---|---|---|---|", file=out)
    for r in rows:
        print(f"| {r['filter']} | {r['N']} | {r['M']} | {r['us_per_step']:.1f} | "
              f"{r['ms_per_epoch']:.2f} | {r['mapped']} | {r['resamples']} |", file=out)
    print("\ngrowth in M (time at M=1000 / time at M=100):", file=out)
    for proposal in PROPOSALS:
        for n in eps:
            t = {r["M"]: r["us_per_step"] for r in rows if r["filter"] == proposal and r["N"] == n}
            print(f"  {proposal} N={n}: x{t[1000] / t[100]:.2f}", file=out)
    fs1 = next(r for r in rows if (r["filter"], r["N"], r["M"]) == ("fastslam1", 35, 100))
    verdict = "meets" if fs1["us_per_step"] <= TARGET_US else "misses"
    print(f"\ntarget: FastSLAM 1.0, M=100, N=35: {fs1['us_per_step']:.1f} us per control step "
          f"{verdict} the {TARGET_US:.0f} us target", file=out)
    return rows


def profile(out=sys.stdout, top: int = 15) -> None:
    """cProfile of FastSLAM 1.0, M = 100, on the webmap: the top functions by own time."""
    ep = episodes()[35]
    cfg = FilterConfig(proposal="fastslam1", particles=100)
    run_filter(ep, cfg, seed=0)  # warm up imports and caches
    prof = cProfile.Profile()
    prof.enable()
    res = run_filter(ep, cfg, seed=0)
    prof.disable()
    print(f"\nprofile: FastSLAM 1.0, M=100, N=35, {ep.n_steps} steps, "
          f"{1e6 * res.filter_wall_s / ep.n_steps:.1f} us per step under the profiler", file=out)
    buf = io.StringIO()
    pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(top)
    print(buf.getvalue(), file=out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="one repeat, short dense episode")
    ap.add_argument("--profile", action="store_true", help="also profile FS1 M=100 N=35")
    ap.add_argument("--profile-only", action="store_true", help="only the profile")
    args = ap.parse_args(argv)
    if not args.profile_only:
        run(1 if args.quick else args.repeats, args.quick)
    if args.profile or args.profile_only:
        profile()
    return 0


if __name__ == "__main__":
    sys.exit(main())
