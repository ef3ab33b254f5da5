"""Soak test: the same app job run again and again in one process, memory printed per loop.

A reused launcher worker (a Hydra multirun in one process, a notebook, a test session) runs
many jobs in one interpreter; nothing may pile up across them: pybullet clients (each
:class:`testbed.sim.world.World` disconnects in ``close()``, called from ``__exit__`` and so
also when the job fails), figures, filter arrays. For each of two jobs, ``--loops`` times:

- ``webmap``: ``world=webmap`` (35 landmarks), the default variant (GA-PSO-FastSLAM, 100
  particles), plots on;
- ``random1000``: ``world=random world.n_landmarks=1000 world.area=[600,500]``, FastSLAM 1.0
  with 100 particles, plots on;

this prints per loop the wall time, the resident set after the loop (``/proc/self/statm``,
after a ``gc.collect()``), the peak resident set so far (``ru_maxrss``), the growth of the
resident set since loop 1, and the pybullet clients still connected (must be 0)::

    python benchmarks/bench_soak.py [--loops 10] [--sim-seconds 60] [--jobs webmap random1000]

``--sim-seconds`` caps each simulation (``sim.max_duration_s``; 0 = the whole route: the
webmap's two laps take about 450 s of simulated time, several minutes of wall time a loop).
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import io
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

JOBS = {
    "webmap": ["world=webmap"],
    "random1000": ["world=random", "world.n_landmarks=1000", "world.area=[600.0,500.0]",
                   "variant=fastslam1"],
}


def rss_mb() -> float:
    """Current resident set [MB]."""
    with open("/proc/self/statm") as fh:
        pages = int(fh.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def peak_mb() -> float:
    """Peak resident set of this process so far [MB] (Linux reports kB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def connected_clients(upto: int = 64) -> int:
    import pybullet as pb

    return sum(pb.isConnected(physicsClientId=i) for i in range(upto))


def soak(name: str, overrides: list[str], loops: int, sim_seconds: float) -> list[dict]:
    from hydra import compose, initialize_config_dir

    from testbed.app.config import conf_dir
    from testbed.app.run import run

    extra = ["progress=false"] + ([f"sim.max_duration_s={sim_seconds}"] if sim_seconds else [])
    rows, first = [], None
    with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir()), job_name="soak"):
        cfg = compose(config_name="config", overrides=overrides + extra)
    for i in range(loops):
        t0 = time.perf_counter()
        # the app prints a summary per run; keep the soak table readable
        with tempfile.TemporaryDirectory(prefix="soak-") as out, \
                contextlib.redirect_stdout(io.StringIO()):
            metrics = run(cfg, out, overrides + extra)
        gc.collect()
        now = rss_mb()
        first = now if first is None else first
        row = dict(job=name, loop=i + 1, wall_s=time.perf_counter() - t0, rss_mb=now,
                   peak_mb=peak_mb(), growth_mb=now - first, clients=connected_clients(),
                   steps=metrics["steps"], rmse=metrics["rmse_pose_m"])
        rows.append(row)
        print(f"{name:<11} loop {row['loop']:>2}  {row['wall_s']:6.1f} s  rss {now:7.1f} MB  "
              f"peak {row['peak_mb']:7.1f} MB  growth {row['growth_mb']:+6.1f} MB  "
              f"pybullet clients {row['clients']}  ({row['steps']} steps)", flush=True)
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--loops", type=int, default=10)
    p.add_argument("--sim-seconds", type=float, default=60.0)
    p.add_argument("--jobs", nargs="+", default=list(JOBS), choices=list(JOBS))
    args = p.parse_args(argv)
    summary = []
    for name in args.jobs:
        rows = soak(name, JOBS[name], args.loops, args.sim_seconds)
        summary.append((name, rows[-1]["growth_mb"], max(r["clients"] for r in rows)))
    for name, growth, clients in summary:
        print(f"{name}: resident set growth loop 1 -> {args.loops}: {growth:+.1f} MB; "
              f"most pybullet clients left connected after a loop: {clients}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
