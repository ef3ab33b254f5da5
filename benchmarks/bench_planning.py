"""Planning time per replan and the total navigation overhead of a run.

    python benchmarks/bench_planning.py [--seeds 2] [--planner rrtstar]
        [--closed-seeds 100 101] [--closed-variants fastslam1 ga_pso_fastslam]

1. Truth steering: for forest seeds 0 .. seeds-1, one task=navigate run through the app (the
   filter, FastSLAM 1.0 with 50 particles, replayed after it).
2. Closed loop (the study's runs, conf/experiment/navigation.yaml): each of
   ``--closed-variants`` steering by its own estimate, 50 particles, on the held-out forest
   seeds ``--closed-seeds`` (world.seed = seed).

Each row: the run's wall time, the planning wall time (the navigator's plans; the reference
plans on the true map are not in it), the number of replans and why, the mean time per
replan, and planning's share: ``planning / (run - planning)``, what planning adds to the run
without it (the stricter reading of the target), and ``planning / run``. Target (issue 10):
planning adds less than 25 % to a navigation run's wall time at the default budget, in closed
loop too. Then the per-plan time of each planner on one fixed forest map. Absolute times move
with the machine's load; the shares are ratios within one run.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import tempfile
import time

import numpy as np
from hydra import compose, initialize_config_dir

from testbed.app.config import conf_dir
from testbed.app.paths import world_path
from testbed.app.run import run
from testbed.nav.disc_grid import DiscGrid
from testbed.nav.geometry import segment_free
from testbed.nav.obstacles import inflate, robot_radius
from testbed.nav.planner import PLANNERS, OmplPlanner, PlannerConfig, plan_seed
from testbed.sim.robot import RobotConfig
from testbed.sim.worlds import load_world


def one_run(seed: int, planner: str, steer: str, variant: str = "fastslam1") -> dict:
    overrides = ["world=forest", f"world.seed={seed}", f"seed={seed}", "task=navigate",
                 f"planner={planner}", f"sim.steer_by={steer}", f"variant={variant}",
                 "variant.particles=50", "plots=false", "progress=false"]
    with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir()), job_name="b"):
        cfg = compose(config_name="config", overrides=overrides)
    with tempfile.TemporaryDirectory() as tmp, contextlib.redirect_stdout(io.StringIO()):
        return run(cfg, tmp, overrides)  # the run's own summary is not this table


HEADER = (f"{'variant':<16} {'seed':>4} {'run s':>7} {'plan s':>7} {'replans':>7} "
          f"{'mean ms':>8} {'adds':>6} {'of run':>6} {'goals':>5}  reasons")


def row(variant: str, seed: int, m: dict) -> float:
    """Print one run's row; returns what planning adds to the run."""
    plan_s, run_s = m["planning_wall_s"], m["total_wall_s"]
    adds = plan_s / (run_s - plan_s)  # what planning adds to the run without it
    per = m["planning_wall_per_plan_s"] or 0.0
    reasons = " ".join(f"{k}={v}" for k, v in m["replans_by_reason"].items())
    print(f"{variant:<16} {seed:>4} {run_s:7.2f} {plan_s:7.2f} {m['replans']:7d} "
          f"{1e3 * per:8.1f} {adds:6.1%} {plan_s / run_s:6.1%} "
          f"{m['goals_reached']:>2}/{m['goals_total']}  {reasons}")
    return adds


def checks_per_call(obs, n: int = 4000, rounds: int = 5) -> None:
    """One motion check as OMPL asks for it (one segment per call) on the whole forest:
    the per-plan grid (:class:`testbed.nav.disc_grid.DiscGrid`) against a numpy pass over
    every disc (:func:`testbed.nav.geometry.segment_free`), interleaved in one process."""
    rng = np.random.default_rng(0)
    lo, hi = obs.centres.min(axis=0), obs.centres.max(axis=0)
    a = rng.uniform(lo, hi, (n, 2))
    b = a + rng.uniform(-4, 4, (n, 2))  # planner.range = 4 m
    grid, pairs = DiscGrid(obs.centres, obs.radii), list(zip(a.tolist(), b.tolist(), strict=True))
    t_grid = t_np = 0.0
    for _ in range(rounds):
        t0 = time.perf_counter()
        g = [grid.segment_free(p[0], p[1], q[0], q[1]) for p, q in pairs]
        t1 = time.perf_counter()
        v = [segment_free(p, q, obs.centres, obs.radii) for p, q in pairs]
        t_np += time.perf_counter() - t1
        t_grid += t1 - t0
        assert g == v
    k = 1e6 / (n * rounds)
    print(f"\nmotion check, one segment of <= 4 m against {len(obs)} discs: grid "
          f"{k * t_grid:.1f} us, numpy over every disc {k * t_np:.1f} us "
          f"({t_np / t_grid:.1f}x), same answers")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2, help="truth-steered forest seeds 0..n-1")
    ap.add_argument("--planner", default="rrtstar", choices=PLANNERS)
    ap.add_argument("--closed-seeds", type=int, nargs="*", default=[100, 101])
    ap.add_argument("--closed-variants", nargs="*", default=["fastslam1", "ga_pso_fastslam"])
    args = ap.parse_args()
    print(f"task=navigate on forest, planner {args.planner}, default budget; "
          f"adds = planning / (run - planning), of run = planning / run\n")
    if args.seeds:
        print("truth steering (fastslam1 replayed)")
        print(HEADER)
    truth = [row("fastslam1", seed, one_run(seed, args.planner, "truth"))
             for seed in range(args.seeds)]
    if truth:
        print(f"truth steering: planning adds {np.mean(truth):.1%} (mean over seeds); "
              f"target < 25 %")
    closed = {}
    if args.closed_seeds and args.closed_variants:
        print("\nclosed loop (sim.steer_by=estimate, 50 particles)")
        print(HEADER)
        for variant in args.closed_variants:
            closed[variant] = [row(variant, seed,
                                   one_run(seed, args.planner, "estimate", variant))
                               for seed in args.closed_seeds]
        every = [a for v in closed.values() for a in v]
        per_variant = ", ".join(f"{v} {np.mean(a):.1%}" for v, a in closed.items())
        print(f"closed loop: planning adds {np.mean(every):.1%} (mean), {np.max(every):.1%} "
              f"(worst run) to a run's wall time; per estimator: {per_variant}; "
              f"target < 25 %: {'met' if np.max(every) < 0.25 else 'NOT met'}")

    w = load_world(world_path("forest"), seed=0)
    obs = inflate(w.landmark_ids, w.landmarks, None, w.landmark_radius,
                  robot_radius(RobotConfig()), 0.0)
    lo, hi = w.landmarks.min(axis=0) - 5, w.landmarks.max(axis=0) + 5
    checks_per_call(obs)
    print("\nper plan, start to the last goal across the whole forest (60 trees), 5 seeds:")
    for name in PLANNERS:
        p = OmplPlanner(PlannerConfig(planner=name))
        walls, lens = [], []
        for s in range(5):
            t0 = time.perf_counter()
            r = p.plan(w.start_pose[:2], w.goals[-1], obs, (lo, hi), plan_seed(s, 0))
            walls.append(time.perf_counter() - t0)
            lens.append(r.length if r.exact else np.nan)
        print(f"  {name:<17} {1e3 * np.mean(walls):7.1f} ms  (max {1e3 * np.max(walls):6.1f})"
              f"  length {np.nanmean(lens):6.2f} m")


if __name__ == "__main__":
    main()
