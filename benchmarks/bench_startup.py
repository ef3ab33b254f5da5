"""Start-up: what every ``hybridslam-run`` process pays before any work (each job of a sweep on
the joblib, submitit or Ray launcher, each bad command line, each test that runs the app).

    python benchmarks/bench_startup.py --rounds 5
    # against another tree (e.g. `git worktree add /tmp/before 06146f2`), interleaved:
    python benchmarks/bench_startup.py --rounds 5 --before /tmp/before

Two commands, each in a fresh process, wall time:

- **import**: ``python -c "import testbed.app.run"`` (the entry point's imports);
- **refused**: ``python -m testbed.app.run variant.particles=-3``: the imports, Hydra's two
  compositions of the config (one to learn the run mode, one for the run) and the checks that
  refuse it (exit 2, no folder made).

Rounds interleave the trees so that a change of the machine's load falls on both.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
COMMANDS = {
    "import": ["-c", "import testbed.app.run"],
    "refused": ["-m", "testbed.app.run", "variant.particles=-3", "progress=false"],
}


def timed(tree: Path, args: list[str], cwd: str) -> float:
    env = dict(os.environ, PYTHONPATH=str(tree))
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)
    wall = time.perf_counter() - t0
    refused = args[0] == "-m"
    if proc.returncode != (2 if refused else 0):
        raise SystemExit(f"bench_startup: {' '.join(args)} in {tree} exited {proc.returncode}:\n"
                         f"{proc.stderr}")
    return wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--before", type=Path, help="another source tree to time beside this one")
    args = ap.parse_args(argv)
    trees = {"this tree": HERE.parent}
    if args.before is not None:
        if not (args.before / "testbed" / "app" / "run.py").is_file():
            raise SystemExit(f"bench_startup: --before {args.before} holds no testbed/app/run.py")
        trees = {"before": args.before.resolve(), **trees}
    times = {(t, c): [] for t in trees for c in COMMANDS}
    with tempfile.TemporaryDirectory() as cwd:
        for name in trees:  # one untimed round: the file system's caches
            for cmd in COMMANDS.values():
                timed(trees[name], cmd, cwd)
        for _ in range(args.rounds):
            for name, tree in trees.items():
                for c, cmd in COMMANDS.items():
                    times[(name, c)].append(timed(tree, cmd, cwd))
    print(f"load average {os.getloadavg()[0]:.1f}; wall time [s] per process")
    print("| tree | command | every round | best |")
    print("|---|---|---|---|")
    for (name, c), xs in times.items():
        print(f"| {name} | {c} | {', '.join(f'{x:.2f}' for x in xs)} | **{min(xs):.2f}** |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
