"""The golden runs: a fixed list of app runs whose ``metrics.json`` must not change by a bit.

The restructuring of the code (and every speed-up after it) is guarded by this list: each case
runs the real app (``testbed`` ``run``) in-process and its metrics, timings and paths aside, are
compared with ``tests/golden/metrics.json`` for exact equality. Where a change is *meant* to
alter a number, re-record that case alone and say which and why in the commit::

    python tests/golden/cases.py --record            # every case
    python tests/golden/cases.py --record CASE ...   # some

Cases: every variant replayed on a short pybullet ``webmap`` episode and on a kinematic one,
the physics simulation itself (its episode digest), a closed loop, unknown association, and
MRCLAM dataset 6 robot 1 for 60 s (when the dataset is on the machine).
"""

from __future__ import annotations

import hashlib
import json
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
PROVENANCE = ("episode_sha256", "episode_key", "condition_key", "filter_seed", "cache")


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


if __name__ == "__main__":
    args = sys.argv[1:]
    if not args or args[0] != "--record":
        sys.exit("usage: python tests/golden/cases.py --record [CASE ...]")
    record(args[1:])
