"""The golden runs: a fixed list of app runs whose ``metrics.json`` must not change by a bit.

The restructuring of the code (and every speed-up after it) is guarded by this list: each case
runs the real app (``testbed`` ``run``) in-process and its metrics, timings and paths aside, are
compared with ``tests/golden/metrics.json`` for exact equality. Where a change is *meant* to
alter a number, re-record that case alone and say which and why in the commit::

    python tests/golden/cases.py --record            # every case
    python tests/golden/cases.py --record CASE ...   # some

The cases run in a child process whose numerical libraries are pinned to one code path
(:func:`pinned_env`): numpy's SIMD kernels (``sin``, ``cos``, ``exp``, ...) and OpenBLAS pick
their code at run time by the CPU's features, so the same code and seed give results that differ
in the last bits between, say, an AVX-512 machine and an AVX2 one. With the dispatch pinned to
the baseline every x86-64 machine computes the same bits, and the golden set can be compared
exactly on any of them.

Cases: every variant replayed on a short pybullet ``webmap`` episode and on a kinematic one,
the physics simulation itself (its episode digest), a closed loop, unknown association, and
MRCLAM dataset 6 robot 1 for 60 s (when the dataset is on the machine).
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
GOLDEN = HERE / "metrics.json"
ROOT = HERE.parents[1]
sys.path.insert(0, str(ROOT / "tests"))

VARIANTS = ("fastslam1", "fastslam2", "ga_fastslam", "pso_fastslam", "ga_pso_fastslam",
            "ga_pso_fastslam_c", "dead_reckoning", "ekf_slam", "smoothing")
PARTICLES = 20
#: metrics that measure the machine, not the method, or name a temporary path
VOLATILE = ("wall_s", "_us_per_step", "episode")


#: provenance of a run (testbed/app/evidence.py), not a result of the method; episode_sha256 is
#: checked against the episode file's digest instead
PROVENANCE = ("episode_sha256", "episode_key", "condition_key", "filter_seed", "cache",
              "filter_code_version", "git_commit", "git_dirty")


def _volatile(key: str) -> bool:
    return key in ("episode", *PROVENANCE) or any(key.endswith(v) for v in VOLATILE[:2])


def _particles(variant: str) -> list[str]:
    baseline = variant in ("dead_reckoning", "ekf_slam", "smoothing")
    return [] if baseline else [f"variant.particles={PARTICLES}"]


def episode_digest(path: Path) -> str:
    """sha256 over the episode's arrays (names, dtypes, shapes, bytes), meta aside."""
    h = hashlib.sha256()
    with np.load(path, allow_pickle=False) as data:
        for name in sorted(data.files):
            if name == "meta_json":
                continue
            a = np.ascontiguousarray(data[name])
            h.update(f"{name}:{a.dtype.str}:{a.shape}".encode())
            h.update(a.tobytes())
    return h.hexdigest()


def _kinematic_episode(path: Path) -> Path:
    from hybridslam.episode import save_episode
    from hybridslam.synthetic import simulate_episode, square_world

    rng = np.random.default_rng(5)
    landmarks, waypoints = square_world(25, 60.0, rng)
    save_episode(simulate_episode(landmarks, waypoints, rng, loops=1), path)
    return path


def cases(workdir: Path) -> dict[str, list[str]]:
    """Case name -> app overrides. Episodes the replays need are made in ``workdir`` by the
    ``sim/*`` cases, which therefore run first (dict order)."""
    physics = workdir / "physics" / "episode.npz"
    out: dict[str, list[str]] = {
        "sim/webmap": ["world=webmap", "sim.max_duration_s=40", "seed=1", "variant=fastslam1",
                       f"variant.particles={PARTICLES}"],
        "sim/closed_loop": ["world=simple", "sim.steer_by=estimate", "seed=2",
                            "variant=ga_pso_fastslam_c", f"variant.particles={PARTICLES}"],
        "sim/closed_loop_fastslam2": ["world=simple", "sim.steer_by=estimate", "seed=3",
                                      "variant=fastslam2", f"variant.particles={PARTICLES}"],
        "sim/unknown_association": ["world=webmap", "sim.max_duration_s=40", "seed=4",
                                    "sensor=unknown_association", "variant=fastslam1",
                                    "variant.association=unknown",
                                    f"variant.particles={PARTICLES}"],
    }
    kin = workdir / "kinematic.npz"
    for v in VARIANTS:
        out[f"physics/{v}"] = [f"episode={physics}", f"variant={v}", "seed=7", *_particles(v)]
        out[f"kinematic/{v}"] = [f"episode={kin}", f"variant={v}", "seed=8", *_particles(v)]
    for v in ("fastslam2", "ga_pso_fastslam"):
        out[f"unknown/{v}"] = [f"episode={workdir / 'sim_unknown_association' / 'episode.npz'}",
                               f"variant={v}", "variant.association=unknown", "seed=9",
                               f"variant.particles={PARTICLES}"]
    from conftest import find_mrclam

    mrclam = find_mrclam(6)
    if mrclam is not None:
        for v in ("fastslam1", "fastslam2", "ga_pso_fastslam", "ekf_slam", "dead_reckoning"):
            out[f"mrclam/{v}"] = ["dataset=mrclam", f"dataset.path={mrclam}", "dataset.robot=1",
                                  "dataset.duration_s=60", f"variant={v}", "seed=10",
                                  *_particles(v)]
    return out


def _folder(workdir: Path, name: str) -> Path:
    if name == "sim/webmap":
        return workdir / "physics"
    return workdir / name.replace("/", "_")


def run_case(name: str, overrides: list[str], workdir: Path) -> dict:
    """Run one case in-process; its metrics without the volatile keys, plus the episode digest."""
    from hydra import compose, initialize_config_dir

    try:
        from testbed.app.config import conf_dir
        from testbed.app.run import run
    except ImportError:  # before the testbed split
        from testbed.app.config import conf_dir
        from testbed.app.run import run

    if any(o == f"episode={workdir / 'kinematic.npz'}" for o in overrides):
        if not (workdir / "kinematic.npz").exists():
            _kinematic_episode(workdir / "kinematic.npz")
    overrides = [*overrides, "plots=false", "progress=false"]
    with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir()), job_name="golden"):
        cfg = compose(config_name="config", overrides=overrides)
    out = _folder(workdir, name)
    metrics = run(cfg, out, overrides)
    kept = {k: v for k, v in metrics.items() if not _volatile(k)}
    kept["episode_digest"] = episode_digest(out / "episode.npz")
    if metrics.get("episode_sha256", kept["episode_digest"]) != kept["episode_digest"]:
        raise AssertionError(f"{name}: metrics.json's episode_sha256 is not the digest of the "
                             "episode file")
    return json.loads(json.dumps(kept))


PINNED = "HYBRIDSLAM_GOLDEN_PINNED"


def pinned_env() -> dict:
    """The environment of a child process that computes the same bits on any machine of this
    architecture: numpy's run-time dispatched SIMD features off (its compiled baseline only),
    OpenBLAS on one thread and, on x86-64, one fixed kernel set."""
    from numpy._core._multiarray_umath import __cpu_dispatch__

    env = dict(os.environ)
    env.update({PINNED: "1", "NPY_DISABLE_CPU_FEATURES": " ".join(__cpu_dispatch__),
                "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"})
    if platform.machine().lower() in ("x86_64", "amd64"):
        env["OPENBLAS_CORETYPE"] = "Haswell"
    return env


def run_pinned(args: list[str], timeout: float | None = None) -> subprocess.CompletedProcess:
    """``python cases.py ARGS`` in the pinned environment (output captured)."""
    return subprocess.run([sys.executable, str(Path(__file__).resolve()), *args],
                          env=pinned_env(), capture_output=True, text=True, timeout=timeout)


def run_all(workdir: Path) -> dict:
    """Every case, in order, in this process: name -> kept metrics."""
    return {name: run_case(name, overrides, workdir)
            for name, overrides in cases(workdir).items()}


def load_golden() -> dict:
    return json.loads(GOLDEN.read_text())


def record(names: list[str]) -> None:
    import tempfile

    golden = load_golden() if GOLDEN.exists() else {}
    with tempfile.TemporaryDirectory() as tmp:
        workdir = Path(tmp)
        all_cases = cases(workdir)
        for name, overrides in all_cases.items():
            fresh = run_case(name, overrides, workdir)
            if not names or name in names:
                golden[name] = fresh
                print(f"recorded {name}")
    GOLDEN.write_text(json.dumps(dict(sorted(golden.items())), indent=1, sort_keys=True) + "\n")


USAGE = ("usage: python tests/golden/cases.py --record [CASE ...]\n"
         "       python tests/golden/cases.py --dump OUT.json WORKDIR")

if __name__ == "__main__":
    args = sys.argv[1:]
    if not args or args[0] not in ("--record", "--dump"):
        sys.exit(USAGE)
    if os.environ.get(PINNED) != "1":  # start again with the dispatch pinned
        child = subprocess.run([sys.executable, str(Path(__file__).resolve()), *args],
                               env=pinned_env())
        sys.exit(child.returncode)
    if args[0] == "--record":
        record(args[1:])
    else:
        if len(args) != 3:
            sys.exit(USAGE)
        Path(args[1]).write_text(json.dumps(run_all(Path(args[2]))) + "\n")
