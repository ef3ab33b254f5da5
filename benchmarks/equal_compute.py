"""Particle counts of equal compute: FastSLAM 1.0 / 2.0 given each hybrid's filter time.

    python benchmarks/equal_compute.py                     # tuning seeds 0 1, webmap one loop
    python benchmarks/equal_compute.py --seeds 0 1 2 --counts 50 100 200 500 1000 2000
    python benchmarks/equal_compute.py --hybrids fastslam1_rm fastslam1_rm_is ga_pso_fastslam_rm
    python benchmarks/equal_compute.py --rounds 3          # least CPU time of 3 interleaved rounds
    python benchmarks/equal_compute.py --hybrids fastslam1_rm ga_pso_fastslam_rm \
        --world world=random world.n_landmarks=300 world.density=0.01   # another world

Gets the webmap one-loop physics episodes of the tuning seeds through the app's episode cache,
then times each variant's filter over them in this process with ``time.process_time`` (CPU
time of this process, one BLAS and one numba thread: robust to other jobs sharing the machine,
unlike wall time): each hybrid at its preset particle count, FastSLAM 1.0 / 2.0 at a few counts,
in ``--rounds`` interleaved rounds. Takes each run's least time over the rounds and the median
over seeds, interpolates each FastSLAM's time between its counts (piecewise linear in
log M and log time, made monotone: the report's ``count_at_time``) and prints the M whose
time equals each hybrid's, for ``conf/variant/*_eq_*.yaml``. Once a sweep has run, its own CPU
times calibrate the counts more tightly: ``python -m testbed.app.report.equal_compute
SWEEP_DIR --calibrate``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

# One thread everywhere, numba's included: CPU time is the budget, and numba's threaded kernels
# (compiled.ThreadedKernel, used from 4096 particle-steps a block) spend about 1.5x the serial
# CPU time on two threads, which would charge large FastSLAM filters for idle spinning. Sweep
# jobs on this machine run serial kernels too (joblib gives each cpu_count // n_jobs threads).
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from testbed.app.report.equal_compute import SHORT, count_at_time  # noqa: E402

HYBRIDS = ("ga_fastslam", "pso_fastslam", "ga_pso_fastslam", "ga_pso_fastslam_c")


def _compose(overrides):
    from hydra import compose, initialize_config_dir

    from testbed.app.config import conf_dir

    with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir()), job_name="eq"):
        return compose(config_name="config", overrides=overrides)


def episode_and_noise(seed: int, tmp: Path, world=()):
    """The seed's one-loop episode (webmap unless ``world`` overrides; through the cache) and
    the nominal assumed noise."""
    from hybridslam.episode import load_episode
    from testbed.app.config import build_settings
    from testbed.app.run import assumed_noise, run

    over = [f"seed={seed}", "world.loops=1", "cache=true", "plots=false", "progress=false",
            "variant=dead_reckoning", *world]
    run(_compose(over), tmp / f"ep{seed}", over)
    nominal, _, _ = assumed_noise(build_settings(_compose(over), over))
    return load_episode(tmp / f"ep{seed}" / "episode.npz"), nominal


def cpu_us_per_step(variant: str, particles, episode, nominal, seed: int) -> float:
    from omegaconf import OmegaConf

    from hybridslam.variants import run_variant

    spec = OmegaConf.to_container(_compose([f"variant={variant}"]).variant, resolve=True)
    if particles is not None:
        spec["particles"] = int(particles)
    spec["odometry_cov"], spec["observation_cov"] = (c.tolist() for c in nominal)
    t0 = time.process_time()
    run_variant(episode, spec, seed)
    return 1e6 * (time.process_time() - t0) / episode.n_steps


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    p.add_argument("--counts", type=int, nargs="+", default=[50, 100, 200, 400, 800, 1600])
    p.add_argument("--hybrids", nargs="+", default=list(HYBRIDS), choices=sorted(SHORT),
                   help="the variants whose filter time FastSLAM 1.0 / 2.0 are matched to")
    p.add_argument("--fastslams", nargs="+", default=["fastslam1", "fastslam2"],
                   choices=["fastslam1", "fastslam2"], help="the filters given more particles")
    p.add_argument("--world", nargs="*", default=[],
                   help="app overrides of the episode (default: webmap, one loop)")
    p.add_argument("--rounds", type=int, default=1,
                   help="interleaved rounds; each run's least CPU time is kept (default 1)")
    args = p.parse_args(argv)
    if args.rounds < 1:
        p.error(f"--rounds must be at least 1, got {args.rounds}")
    hybrids = tuple(args.hybrids)
    with tempfile.TemporaryDirectory() as tmp:
        data = [(s, *episode_and_noise(s, Path(tmp), args.world)) for s in args.seeds]
    # one untimed run of every variant first: numba compiles its kernels on first use (a few
    # seconds, docs/libraries.md), which would otherwise count as that variant's filter time
    s0, e0, n0 = data[0]
    for v in (*hybrids, *args.fastslams):
        cpu_us_per_step(v, 50, e0, n0, s0)
    # rounds interleave every (variant, count): a slow spell of the machine then hits all of
    # them alike; the least CPU time of the rounds is the one least inflated by other work
    cases = [(v, None) for v in hybrids] + [(v, m) for v in args.fastslams for m in args.counts]
    best = {}
    for _ in range(args.rounds):
        for v, m in cases:
            for s, e, n in data:
                t = cpu_us_per_step(v, m, e, n, s)
                best[v, m, s] = min(t, best.get((v, m, s), np.inf))

    def median_over_seeds(v, m):
        return float(np.median([best[v, m, s] for s, _, _ in data]))

    times = {v: median_over_seeds(v, None) for v in hybrids}
    fits = {v: [median_over_seeds(v, m) for m in args.counts] for v in args.fastslams}
    where = " ".join(args.world) or "webmap"
    print(f"filter CPU time per control step [us], median over seeds {args.seeds} of the "
          f"least of {args.rounds} round(s), {where}, one loop")
    for v, t in times.items():
        print(f"  {v:<20} M = 100: {t:.0f}")
    counts = {}
    for v, us in fits.items():
        print(f"  {v:<20} " + "  ".join(f"M = {m}: {u:.0f}" for m, u in zip(args.counts, us,
                                                                           strict=True)))
        for h, t in times.items():
            m, inside = count_at_time(args.counts, us, t)
            counts[f"{v}_eq_{SHORT[h]}"] = max(1, int(round(m)))
            if not inside:
                print(f"  warning: {h}'s {t:.0f} us lies outside {v}'s times at --counts "
                      f"{args.counts[0]}..{args.counts[-1]}: {v}_eq_{SHORT[h]} is extrapolated "
                      "along the end segment; widen --counts")
    print("equal-compute particle counts (conf/variant/*_eq_*.yaml):")
    print(json.dumps(counts, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
