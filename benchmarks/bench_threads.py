"""Threaded kernels: FastSLAM 1.0 filter wall time per control step with numba's threads at
1 and at the machine's count, interleaved in one process (issue 13, target 2: M = 10 000 on
the webmap under 1 ms per step).

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_threads.py \\
        --particles 10000 --rounds 3
    # one thread count only, several rounds (interleaving thread counts disturbs each)
    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_threads.py \\
        --particles 10000 --threads 2 --rounds 4
    # a recorded episode (e.g. a default run's episode.npz) through named variants at their
    # own particle count: physics episodes have long blocks, which reach the threshold at M = 100
    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_threads.py \\
        --episode outputs/DATE/TIME/episode.npz --variants fastslam1 ga_pso_fastslam --rounds 2

    # where the time goes at M = 10 000 with two threads (cProfile, per control step)
    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_threads.py \\
        --particles 10000 --profile 2

Each round runs every thread count once in turn; the table gives every round and the best.
The runs of one seed must agree bit for bit whatever the thread count: the script checks the
pose track and the map and fails loudly if not. BLAS stays on one thread (the environment
above): its products are outside the threaded kernels.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numba
import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench_filters import episodes  # noqa: E402

from hybridslam.config import FilterConfig  # noqa: E402
from hybridslam.episode import load_episode  # noqa: E402
from hybridslam.estimators import run_variant  # noqa: E402
from hybridslam.runner import run_filter  # noqa: E402
from testbed.app.config import variant_spec  # noqa: E402

FIELDS = ("pose_mean", "pose_cov", "neff", "ancestors", "landmark_mean", "landmark_cov")


def interleaved(run, counts, rounds: int, what: str) -> dict[int, list[float]]:
    """``run()`` (a filter result) at every thread count in turn, ``rounds`` times: the filter
    wall times [s] by thread count. Stops if any result differs from the first."""
    times, first = {t: [] for t in counts}, None
    for _ in range(rounds):
        for t in counts:
            numba.set_num_threads(t)
            res = run()
            times[t].append(res.filter_wall_s)
            first = first or res
            for f in FIELDS:
                if not np.array_equal(getattr(first, f), getattr(res, f)):
                    raise SystemExit(f"bench_threads: {f} differs between thread counts for "
                                     f"{what}: the threaded kernels are not exact")
    return times


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--particles", type=int, nargs="+", default=[10000])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", type=int, nargs="+", default=None,
                    help="numba thread counts to time (default: 1 and the machine's)")
    ap.add_argument("--proposal", default="fastslam1")
    ap.add_argument("--episode", help="an episode file: time --variants on it instead")
    ap.add_argument("--variants", nargs="+", default=["fastslam1", "ga_pso_fastslam"])
    ap.add_argument("--profile", type=int, metavar="THREADS",
                    help="profile one run at this thread count instead of timing rounds")
    args = ap.parse_args(argv)
    if args.profile:
        return profile(episodes(quick=True)[35], args.proposal, args.particles[0], args.profile)
    if args.episode:
        return recorded(load_episode(args.episode), args.variants, args.rounds)
    ep = episodes(quick=True)[35]
    top = numba.config.NUMBA_NUM_THREADS
    counts = sorted(set(args.threads)) if args.threads else sorted({1, top})
    if counts[-1] > top:
        raise SystemExit(f"bench_threads: --threads {counts[-1]} exceeds NUMBA_NUM_THREADS={top}")
    print(f"webmap, {ep.n_steps} steps, {args.proposal}, threads {counts} "
          f"(numba layer after the first threaded call)")
    # compile (or load) both forms before timing
    for t in counts:
        numba.set_num_threads(t)
        run_filter(ep.window(0, 300), FilterConfig(proposal=args.proposal, particles=1000))
    print(f"threading layer: {numba.threading_layer() if top > 1 else 'none (one thread)'}")
    print("| M | threads | us / step, every round | best |")
    print("|---|---|---|---|")
    for m in args.particles:
        cfg = FilterConfig(proposal=args.proposal, particles=m)
        times = interleaved(lambda cfg=cfg: run_filter(ep, cfg, seed=0), counts, args.rounds,
                            f"M = {m}")
        for t in counts:
            per_step = [1e6 * x / ep.n_steps for x in times[t]]
            row = ", ".join(f"{x:.0f}" for x in per_step)
            print(f"| {m} | {t} | {row} | **{min(per_step):.0f}** |")
    print("results identical across thread counts: yes")
    return 0


def profile(ep, proposal: str, m: int, threads: int, top: int = 16) -> int:
    """cProfile of one run: the functions with the most time of their own, per control step.
    Compiled kernels show as single entries; what is not a ThreadedKernel runs serially."""
    import cProfile
    import pstats

    cfg = FilterConfig(proposal=proposal, particles=m)
    numba.set_num_threads(threads)
    run_filter(ep.window(0, 300), cfg)  # compile (or load) first
    prof = cProfile.Profile()
    prof.enable()
    res = run_filter(ep, cfg, seed=0)
    prof.disable()
    per_step = 1e6 * res.filter_wall_s / ep.n_steps
    print(f"webmap, {ep.n_steps} steps, {proposal}, M = {m}, {threads} thread(s): "
          f"{per_step:.0f} us per step under the profiler")
    print("| function | calls | own time [us / step] |")
    print("|---|---|---|")
    stats = pstats.Stats(prof).stats
    rows = sorted(stats.items(), key=lambda kv: -kv[1][2])[:top]
    for (path, line, name), (_, calls, own, _, _) in rows:
        where = f"{Path(path).name}:{line}({name})" if line else name
        print(f"| `{where}` | {calls} | {1e6 * own / ep.n_steps:.0f} |")
    return 0


def recorded(ep, variants, rounds) -> int:
    top = numba.config.NUMBA_NUM_THREADS
    counts = sorted({1, top})
    print(f"{ep.n_steps} steps, {ep.n_observations} observations, threads {counts}")
    print("| variant | M | threads | filter wall [s], every round | best |")
    print("|---|---|---|---|---|")
    for name in variants:
        spec = variant_spec(name)
        for t in counts:  # compile (or load) both forms before timing
            numba.set_num_threads(t)
            run_variant(ep.window(0, min(ep.n_steps, 2000)), spec, 0)
        times = interleaved(lambda spec=spec: run_variant(ep, spec, 0), counts, rounds, name)
        for t in counts:
            row = ", ".join(f"{x:.2f}" for x in times[t])
            print(f"| {name} | {spec.get('particles')} | {t} | {row} | **{min(times[t]):.2f}** |")
    print("results identical across thread counts: yes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
