"""Simulation speed: the default webmap world (two loops, default robot, sensor and noise).

Prints simulated seconds per wall second, overall and split into physics (stepSimulation),
sensing (ray casting and observation building) and control (state reads, odometry,
controller, motor commands)::

    /work/venv/bin/python benchmarks/bench_sim.py [--world webmap] [--seed 0] [--repeat 1]
"""

from __future__ import annotations

import argparse
import time

from testbed.app.paths import world_path
from testbed.sim.simulate import NoiseConfig, RobotConfig, SensorConfig, SimConfig, simulate
from testbed.sim.worlds import load_world


def run(world: str = "webmap", seed: int = 0) -> dict:
    """One episode; returns simulated and wall times [s] and the episode's size."""
    spec = load_world(world_path(world))
    start = time.perf_counter()
    res = simulate(spec, RobotConfig(), SensorConfig(), NoiseConfig(), SimConfig(), seed=seed)
    wall = time.perf_counter() - start
    return {
        "world": spec.name, "sim_s": res.sim_time_s, "wall_s": wall,
        "physics_s": res.physics_wall_s, "sensing_s": res.sensing_wall_s,
        "control_s": res.control_wall_s, "steps": res.episode.n_steps,
        "observations": res.episode.n_observations, "reached": res.waypoints_reached,
        "contacts": res.landmark_contacts,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--world", default="webmap")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--repeat", type=int, default=1)
    args = p.parse_args()
    print(f"{'world':8} {'sim s':>7} {'wall s':>7} {'sim/wall':>8} | {'physics':>9} "
          f"{'sensing':>9} {'control':>9}  (sim s per wall s; wall s in brackets)")
    for i in range(args.repeat):
        r = run(args.world, args.seed + i)
        parts = "".join(
            f" {r['sim_s'] / r[k]:>5.0f}({r[k]:4.1f})" for k in ("physics_s", "sensing_s",
                                                              "control_s")
        )
        print(f"{r['world']:8} {r['sim_s']:7.1f} {r['wall_s']:7.2f} "
              f"{r['sim_s'] / r['wall_s']:8.1f} |{parts}")
        print(f"{'':8} K={r['steps']} control steps, J={r['observations']} observations, "
              f"waypoints reached: {r['reached']}, landmark contacts: {r['contacts']}")


if __name__ == "__main__":
    main()
