"""Throughput of the whole ``hybridslam-run`` pipeline, split by phase.

    python benchmarks/bench_pipeline.py                    # the default run: webmap, two loops,
                                                          # ga_pso_fastslam, 100 particles
    python benchmarks/bench_pipeline.py variant=fastslam2 variant.particles=50

Runs the app in-process (:func:`testbed.app.run.run`, the same code as ``hybridslam-run``) into a
temporary directory and prints, per phase, the wall time and the simulated seconds per wall
second. Phases: physics (``stepSimulation``), sensing (ray casts and observations), control
(state reads, odometry, controller), filtering (the estimator), other (world building, settling,
episode file, evaluation), files (CSV, TUM, metrics and the two plots). Target: the default run
under a minute of wall time.
"""

from __future__ import annotations

import sys
import tempfile
import time

from hydra import compose, initialize_config_dir

from testbed.app.config import conf_dir
from testbed.app.run import run

TARGET_WALL_S = 60.0


def main(argv: list[str]) -> int:
    with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir()), job_name="bench"):
        cfg = compose(config_name="config", overrides=["progress=false", *argv])
    with tempfile.TemporaryDirectory(prefix="bench-pipeline-") as out:
        t0 = time.perf_counter()
        m = run(cfg, out)
        outer = time.perf_counter() - t0
    sim_s = m["sim_time_s"]
    phases = {k: m.get(f"{k}_wall_s") or 0.0 for k in ("physics", "sensing", "control", "filter")}
    phases["other"] = m["total_wall_s"] - sum(phases.values())
    phases["files"] = outer - m["total_wall_s"]
    print()
    print(f"pipeline: {m['variant']} on {m['world']}, {m['particles']} particles, "
          f"{m['steps']} control steps, {sim_s:.1f} s simulated")
    print(f"{'phase':<10}{'wall [s]':>10}{'share':>8}{'sim s / wall s':>16}")
    for name, wall in phases.items():
        rate = sim_s / wall if wall > 0 else float("inf")
        print(f"{name:<10}{wall:>10.2f}{wall / outer:>8.0%}{rate:>16.1f}")
    print(f"{'total':<10}{outer:>10.2f}{1:>8.0%}{sim_s / outer:>16.1f}")
    verdict = "within" if outer < TARGET_WALL_S else "OVER"
    print(f"target: under {TARGET_WALL_S:.0f} s of wall time: {verdict}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
