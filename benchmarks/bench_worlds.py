"""Random world placement and world checks at scale.

Prints the wall time of ``load_world(world_path("random"), n_landmarks=N, density=D)``
(KD-tree placement,
:func:`testbed.sim.worlds.random_landmarks`) and of :func:`testbed.sim.world_checks.check_world`
for N up to 100 000, and how fast an impossible request fails::

    python benchmarks/bench_worlds.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hybridslam.errors import ConfigError  # noqa: E402
from testbed.app.paths import world_path
from testbed.sim.world_checks import check_world  # noqa: E402
from testbed.sim.worlds import load_world  # noqa: E402


def main() -> int:
    print(f"{'n_landmarks':>11} {'density':>8} {'place [s]':>10} {'check [s]':>10}")
    for n, density in ((1000, None), (10_000, 0.01), (100_000, 0.01), (100_000, 0.05)):
        t0 = time.perf_counter()
        world = load_world(world_path("random"), n_landmarks=n, density=density)
        t1 = time.perf_counter()
        check_world(world)
        t2 = time.perf_counter()
        print(f"{n:>11} {density or '-':>8} {t1 - t0:>10.2f} {t2 - t1:>10.2f}")
    t0 = time.perf_counter()
    try:
        load_world(world_path("random"), n_landmarks=100_000)
    except ConfigError as err:
        print(f"n_landmarks=100000 in the default area fails after {time.perf_counter() - t0:.3f}"
              f" s: {err}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
