"""Planning time per replan and the total navigation overhead of a run.

    python benchmarks/bench_planning.py [--seeds 3] [--planner rrtstar] [--steer truth]

For each forest seed: one task=navigate run through the app (truth steering by default, the
filter replayed after it), printing the run's wall time, the planning wall time (the
navigator's, every replan plus the reference plans on the true map are timed separately),
the number of replans, the mean and max time per replan, and planning's share of the run.
Target (issue 10): planning adds less than 25 % to a navigation run's wall time at the
default budget. Then the per-plan time of each planner on one fixed forest map.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np
from hydra import compose, initialize_config_dir

from testbed.app.config import conf_dir
from testbed.app.paths import world_path
from testbed.app.run import run
from testbed.nav.obstacles import inflate, robot_radius
from testbed.nav.planner import PLANNERS, OmplPlanner, PlannerConfig, plan_seed
from testbed.sim.robot import RobotConfig
from testbed.sim.worlds import load_world


def one_run(seed: int, planner: str, steer: str) -> dict:
    overrides = ["world=forest", f"world.seed={seed}", f"seed={seed}", "task=navigate",
                 f"planner={planner}", f"sim.steer_by={steer}", "variant=fastslam1",
                 "variant.particles=50", "plots=false", "progress=false"]
    with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir()), job_name="b"):
        cfg = compose(config_name="config", overrides=overrides)
    with tempfile.TemporaryDirectory() as tmp:
        return run(cfg, tmp, overrides)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--planner", default="rrtstar", choices=PLANNERS)
    ap.add_argument("--steer", default="truth", choices=("truth", "estimate"))
    args = ap.parse_args()
    print(f"task=navigate on forest, planner {args.planner}, steer by {args.steer}")
    print(f"{'seed':>4} {'run s':>7} {'plan s':>7} {'replans':>7} {'mean ms':>8} "
          f"{'share':>6} {'goals':>5}")
    shares = []
    for seed in range(args.seeds):
        m = one_run(seed, args.planner, args.steer)
        plan_s, run_s = m["planning_wall_s"], m["total_wall_s"]
        share = plan_s / (run_s - plan_s)  # what planning adds to the run without it
        shares.append(share)
        print(f"{seed:>4} {run_s:7.2f} {plan_s:7.2f} {m['replans']:7d} "
              f"{1e3 * m['planning_wall_per_plan_s']:8.1f} {share:6.1%} "
              f"{m['goals_reached']:>2}/{m['goals_total']}")
    print(f"planning adds {np.mean(shares):.1%} (mean over seeds) to a run's wall time; "
          f"target < 25 %")

    w = load_world(world_path("forest"), seed=0)
    obs = inflate(w.landmark_ids, w.landmarks, None, w.landmark_radius,
                  robot_radius(RobotConfig()), 0.0)
    lo, hi = w.landmarks.min(axis=0) - 5, w.landmarks.max(axis=0) + 5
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
