"""Compile ahead: fill numba's on-disk cache with a filter's kernels in a process of its own,
while the caller does other work.

A fresh install compiles the compiled kernels (:mod:`hybridslam.compiled`) on their first call:
10-15 s of CPU for FastSLAM 1.0 on the project's machine (``docs/benchmarks.md``), spent by
numba's pipeline per function rather than by LLVM (``NUMBA_OPT`` barely changes it). A run
that simulates its episode first spends far longer than that in the physics, on one core, so
``hybridslam-run`` starts :class:`CompileAhead` before simulating and waits for it before
filtering: the compilation runs on another core, and the filter loads every kernel from the
cache. Where the cache holds the kernels already (every run after the first on an install) no
process is started. The warm-up runs the same code as the filter (a few particles over a short
synthetic episode), so it compiles exactly the forms the filter calls, for the same types.

    python -m hybridslam.warmup '{"proposal": "fastslam2", "association": "unknown"}'

Nothing depends on it: a warm-up that fails or is skipped leaves the filter to compile its
kernels itself, with the same results.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping

import numba
import numpy as np

from .compiled import forced_threads

# particles and control steps of the warm-up: enough for new landmarks, re-observations and
# resampling (50 epochs); the kernels' types do not depend on either
WARM_PARTICLES = 16
WARM_STEPS = 400


def is_particle_filter(spec: Mapping) -> bool:
    from .estimators import PARTICLE_FILTER, estimator_kind
    return estimator_kind(spec) == PARTICLE_FILTER


def marking_kernels(spec: Mapping) -> list:
    """The compiled kernels whose cache entries mark the variant ``spec`` as warm: the
    landmark EKFs and the normals' ziggurat (where its tables are the known ones: otherwise
    nothing compiles it); the threaded motion kernel where numba has threads; FastSLAM 2.0's
    refined proposal; unknown association's gate."""
    from .fastslam.refined import _refine
    from .gating import gate_and_assign
    from .landmarks import _landmark_ekfs
    from .models.motion import _block_path
    from .normals import _decode, tables_known
    marks = [_landmark_ekfs.serial]
    if tables_known():
        marks.append(_decode)
    if numba.get_num_threads() > 1:
        marks.append(_block_path.threaded)
    if spec.get("proposal") == "fastslam2":
        marks.append(_refine)
    if spec.get("association") == "unknown":
        marks.append(gate_and_assign)
    return marks


def kernels_cached(spec: Mapping) -> bool:
    """Whether numba's cache holds fresh entries of every :func:`marking_kernels` of ``spec``.
    True as well when the cache cannot be read (numba's cache layout is not public API): then
    nothing is started, the safe side."""
    try:
        return all(bool(k._cache._cache_file._load_index()) for k in marking_kernels(spec))
    except Exception:  # noqa: BLE001 - any change of numba's internals: assume warm
        return True


def warm_up(spec: Mapping) -> None:
    """Run the particle-filter variant ``spec`` (a mapping as for
    :func:`hybridslam.estimators.run_variant`) with :data:`WARM_PARTICLES` particles over
    :data:`WARM_STEPS` steps of a synthetic episode, with the episode's own noise."""
    from .estimators import run_variant
    from .synthetic import simulate_episode, square_world
    rng = np.random.default_rng(0)
    landmarks, waypoints = square_world(30, 60, rng)
    episode = simulate_episode(landmarks, waypoints, rng, loops=1).window(0, WARM_STEPS)
    spec = {k: v for k, v in spec.items() if k not in ("odometry_cov", "observation_cov")}
    spec["particles"] = WARM_PARTICLES
    spec["record_weights"] = False
    run_variant(episode, spec, seed=0)
    # the compiled ziggurat serves draws of 4096 normals or more (long blocks, large filters),
    # which so few particles never make: its self-check compiles it
    from .normals import fast_path_available
    fast_path_available()
    if numba.get_num_threads() > 1:  # the threaded forms too: long blocks call them at any M
        with forced_threads(True):
            run_variant(episode, spec, seed=0)


class CompileAhead:
    """Warm the cache for ``spec`` in a child process, unless it is warm already or ``spec``
    is not a particle filter (``enabled=False``: never). :meth:`wait` before filtering."""

    def __init__(self, spec: Mapping, enabled: bool = True):
        self.process = None
        self._log = None
        spec = dict(spec)
        if not (enabled and is_particle_filter(spec) and not kernels_cached(spec)):
            return
        self._log = tempfile.TemporaryFile()
        self.process = subprocess.Popen(
            [sys.executable, "-m", "hybridslam.warmup", json.dumps(spec, default=list)],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=self._log)

    def stop(self) -> None:
        """End the warm-up unfinished (the caller failed); numba's cache writes are atomic."""
        if self.process is not None:
            self.process.kill()
            self.process.wait()
            self.process = None
            self._log.close()

    @property
    def started(self) -> bool:
        return self.process is not None

    def wait(self) -> float:
        """Wait for the warm-up to end; returns the seconds waited (0 if none ran). A failed
        warm-up prints one line on stderr and changes nothing else."""
        if self.process is None:
            return 0.0
        t = time.perf_counter()
        code = self.process.wait()
        waited = time.perf_counter() - t
        if code != 0:
            self._log.seek(0)
            lines = self._log.read().decode(errors="replace").strip().splitlines()
            print(f"compile ahead: the warm-up failed (exit {code}: "
                  f"{lines[-1] if lines else 'no message'}); the filter compiles its kernels "
                  "itself", file=sys.stderr)
        self._log.close()
        self.process = None
        return waited


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m hybridslam.warmup 'VARIANT_SPEC_AS_JSON'", file=sys.stderr)
        return 2
    warm_up(json.loads(args[0]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
