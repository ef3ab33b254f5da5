"""Hydra launchers run the app's sweeps: joblib (all cores of one machine), submitit_local (the
SLURM launcher's code path without SLURM), Ray where hydra-ray-launcher is installed; every
preset in conf/experiment composes and lists its jobs."""

from __future__ import annotations

import importlib.util
import json

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf
from test_sweep import sweep

from testbed.app.config import conf_dir
from testbed.app.report.runs import job_status

PRESETS = {"comparison": 8 * 30 * 3, "tuning": 14 * 3 * 30, "particles": 3 * 6 * 10,
           "ga_generations": 6 * 10, "pso_iterations": 6 * 10, "runs": 2 * 30,
           "equal_compute": 14 * 30, "comparison_kinematic": 8 * 30,
           "resample_move": 9 * 30 * 3, "resample_move_dense": 11 * 20 * 2,
           "resample_move_mrclam": 9 * 3 * 4, "resample_move_tuning": 2 * 3 * 30}
REAL_DATA = {"resample_move_mrclam"}  # recorded episodes: no simulation to cache, no reference
REPLICATES = ("seed", "filter_seed", "dataset.robot")


def _check(folder, n):
    runs = [json.loads((folder / str(i) / "metrics.json").read_text()) for i in range(n)]
    assert sorted(m["seed"] for m in runs) == list(range(n))
    status = job_status([folder])
    assert status.expected == n and status.complete
    return runs


@pytest.mark.sim
def test_joblib_launcher_runs_jobs_in_parallel_processes(tmp_path):
    proc = sweep(tmp_path / "sweep", tmp_path / "cache", "variant=fastslam1", "seed=0,1",
                 "hydra/launcher=joblib", "hydra.launcher.n_jobs=2")
    assert "Joblib.Parallel" in proc.stdout + proc.stderr
    runs = _check(tmp_path / "sweep", 2)
    assert all(m["cache"] == "miss" for m in runs)


@pytest.mark.sim
def test_submitit_local_launcher(tmp_path):
    proc = sweep(tmp_path / "sweep", tmp_path / "cache", "variant=fastslam1", "seed=0,1",
                 "hydra/launcher=submitit_local")
    assert "Submitit 'local' sweep" in proc.stdout + proc.stderr
    _check(tmp_path / "sweep", 2)


@pytest.mark.sim
@pytest.mark.skipif(importlib.util.find_spec("hydra_plugins.hydra_ray_launcher") is None,
                    reason="hydra-ray-launcher not installed (pip install '.[ray]')")
def test_ray_launcher(tmp_path):
    sweep(tmp_path / "sweep", tmp_path / "cache", "variant=fastslam1", "seed=0,1",
          "hydra/launcher=ray")
    _check(tmp_path / "sweep", 2)


def test_the_slurm_example_config_composes():
    with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir())):
        cfg = compose("config", overrides=["hydra/launcher=slurm"], return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_.endswith("SlurmLauncher")
    assert launcher.cpus_per_task == 1 and launcher.array_parallelism == 128


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_every_preset_composes_and_defines_its_sweep(name):
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir())):
        cfg = compose("config", overrides=[f"+experiment={name}"], return_hydra_config=True)
    if name in REAL_DATA:
        assert cfg.reference is False and cfg.dataset.name == "mrclam"
    else:
        assert cfg.cache is True and cfg.reference is True and cfg.world.loops == 1
    params = OmegaConf.to_container(cfg.hydra.sweeper.params)
    parsed = OverridesParser.create().parse_overrides([f"{k}={v}" for k, v in params.items()])
    jobs = BasicSweeper.split_arguments(parsed, None)[0]
    if PRESETS[name] is not None:
        assert len(jobs) == PRESETS[name]
    seeds = {o for job in jobs for o in job if o.startswith("seed=")}
    held_out = not name.endswith("tuning")
    assert all((int(s[5:]) >= 100) == held_out for s in seeds)
    assert seeds or name in REAL_DATA
    # every variant a preset names exists
    variants = {o.split("=", 1)[1] for job in jobs for o in job if o.startswith("variant=")}
    assert variants and all((conf_dir() / "variant" / f"{v}.yaml").is_file() for v in variants)
    # the first and the last job compose, with the values they sweep in the config
    for job in (jobs[0], jobs[-1]):
        with initialize_config_dir(version_base="1.3", config_dir=str(conf_dir())):
            job_cfg = compose("config", overrides=[f"+experiment={name}", *job])
        for o in job:
            key, value = o.lstrip("+").split("=", 1)
            if (conf_dir() / key).is_dir():  # a config group, checked above
                continue
            assert str(OmegaConf.select(job_cfg, key)) == value, o
    # the settings a preset compares vary fastest, the replicates (seeds, robots) slowest: the
    # jobs of one episode then run within minutes of each other, so a machine whose speed moves
    # by the hour gives every compared setting the same conditions (docs/benchmarks.md)
    compared = [k for k, v in params.items() if k not in REPLICATES and "," in str(v)]
    first = next((i for i, k in enumerate(params) if k in compared), len(params))
    late = [k for k in list(params)[first:] if k in REPLICATES]
    assert not late, f"{name}: replicate keys {late} vary faster than the compared {compared}"
    if compared:  # consecutive jobs differ in a compared setting first
        assert [o for o in jobs[0] if o.split("=")[0] in REPLICATES] == \
               [o for o in jobs[1] if o.split("=")[0] in REPLICATES]
