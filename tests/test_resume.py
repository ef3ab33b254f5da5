"""A resume never skips a job on the strength of another job's finished run: the run's marker
records its job (:func:`testbed.app.rundir.job_identity`), and a sweep resumed after its
parameters, their order or its config changed is refused, its finished runs left as they were."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from test_app_robust import _env, _one_error_line

from hybridslam.errors import ConfigError
from testbed.app.report.runs import job_status
from testbed.app.rundir import RunFolder, job_identity, read_status

CONFIG = {"seed": 0, "variant": {"name": "fastslam1", "particles": 100}, "resume": False,
          "progress": None, "plots": True}


def _finished(folder, job):
    run = RunFolder(folder, job=job)
    run.start()
    (folder / "metrics.json").write_text("{}")
    run.mark("complete", reasons=[])


def test_the_job_key_ignores_how_a_run_is_carried_out_only():
    a = job_identity(CONFIG, ["seed=0"])
    resumed = dict(CONFIG, resume=True, progress=False, plots=False, overwrite=True)
    assert job_identity(resumed, ["seed=0", "resume=true"])["job_key"] == a["job_key"]
    for changed in (dict(CONFIG, seed=1), dict(CONFIG, variant={"name": "fastslam1",
                                                                 "particles": 101})):
        assert job_identity(changed, ["seed=0"])["job_key"] != a["job_key"]


def test_resume_skips_the_same_job_and_refuses_another(tmp_path):
    folder = tmp_path / "0"
    job = job_identity(CONFIG, ["seed=0", "variant=fastslam1"])
    _finished(folder, job)
    marker = read_status(folder)
    assert marker["job_key"] == job["job_key"] and marker["overrides"] == job["overrides"]
    again = job_identity(dict(CONFIG, resume=True), ["seed=0", "variant=fastslam1",
                                                     "resume=true"])
    assert RunFolder(folder, resume=True, job=again).skip
    other = job_identity(dict(CONFIG, seed=1), ["seed=1", "variant=fastslam1", "resume=true"])
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    with pytest.raises(ConfigError) as err:
        RunFolder(folder, resume=True, job=other)
    msg = str(err.value)
    assert str(folder) in msg and "seed=0 variant=fastslam1" in msg and "seed=1" in msg
    assert "resume=true" not in msg  # run-control overrides are not what tells jobs apart
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before


def test_a_marker_without_a_job_is_resumed_as_before(tmp_path):
    folder = tmp_path / "0"
    _finished(folder, None)
    assert "job_key" not in read_status(folder)
    assert RunFolder(folder, resume=True, job=job_identity(CONFIG, ["seed=5"])).skip


def test_the_report_reads_a_jobs_overrides_from_its_marker(tmp_path):
    # Hydra rewrote job 0's .hydra/overrides.yaml for a job the resume then refused to run
    sweep = tmp_path / "sweep"
    (sweep / "0" / ".hydra").mkdir(parents=True)
    _finished(sweep / "0", job_identity(CONFIG, ["seed=0"]))
    (sweep / "0" / ".hydra" / "overrides.yaml").write_text("- seed=1\n")
    (sweep / "multirun.yaml").write_text(
        "hydra:\n  overrides:\n    task: []\n  sweeper:\n    params:\n      seed: '0'\n")
    status = job_status([sweep])
    assert status.expected == 1 and status.complete, (status.missing, status.failed)


@pytest.mark.sim
def test_a_sweep_resumed_in_another_order_is_refused_and_its_runs_kept(tmp_path):
    sweep = tmp_path / "sweep"
    base = [sys.executable, "-m", "testbed.app.run", "-m", "world=simple",
            "variant=dead_reckoning", "plots=false", "progress=false",
            f"hydra.sweep.dir={sweep}"]
    first = subprocess.run([*base, "seed=0,1"], cwd=tmp_path, env=_env(), capture_output=True,
                           text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    runs = {n: (sweep / n / "metrics.json").read_bytes() for n in ("0", "1")}
    assert json.loads(runs["0"])["seed"] == 0
    proc = subprocess.run([*base, "seed=1,0", "resume=true"], cwd=tmp_path, env=_env(),
                          capture_output=True, text=True, timeout=300)
    _one_error_line(proc, "holds a finished run of another job")
    assert {n: (sweep / n / "metrics.json").read_bytes() for n in ("0", "1")} == runs
    # the same order resumes: both jobs finished, nothing rerun
    proc = subprocess.run([*base, "seed=0,1", "resume=true"], cwd=tmp_path, env=_env(),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.count("skipped (finished already)") == 2
    assert {n: (sweep / n / "metrics.json").read_bytes() for n in ("0", "1")} == runs
    status = job_status([sweep])
    assert status.expected == 2 and status.complete


def test_a_sweep_into_a_finished_sweeps_folder_is_refused_before_hydra_writes(tmp_path):
    sweep = tmp_path / "sweep"
    base = [sys.executable, "-m", "testbed.app.run", "-m", "world=simple", "plots=false",
            "progress=false", f"hydra.sweep.dir={sweep}"]
    first = subprocess.run([*base, "variant=dead_reckoning", "seed=0"], cwd=tmp_path,
                           env=_env(), capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    record = {p: p.read_bytes() for p in sweep.rglob("*") if p.is_file()}
    proc = subprocess.run([*base, "variant=fastslam2", "seed=5,6"], cwd=tmp_path, env=_env(),
                          capture_output=True, text=True, timeout=300)
    _one_error_line(proc, "holds a sweep's runs already")
    # Hydra's multirun.yaml and job 0's .hydra files used to be rewritten before the refusal
    assert {p: p.read_bytes() for p in sweep.rglob("*") if p.is_file()} == record
    status = job_status([sweep])
    assert status.expected == 1 and status.complete
