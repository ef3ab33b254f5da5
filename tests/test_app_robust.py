"""The app's robustness (issue 9): checks before any work with no folder left behind,
``world=PATH``, ``invalid_readings``, incomplete runs, overwrite / resume, signals, and a report
that says first what a sweep is missing. Every run is the real app in a subprocess (pybullet
for the simulations)."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from test_app import app
from test_episode import _fields

import testbed.app.config as app_config

ROOT = Path(app_config.__file__).resolve().parents[2]
FAST = ["plots=false", "progress=false"]
SHORT = ["world=simple", "variant=fastslam1", "variant.particles=5", *FAST]


def _env(extra_path=()):
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([*map(str, extra_path), str(ROOT),
                                         env.get("PYTHONPATH", "")])
    return env


def _one_error_line(proc, word):
    lines = proc.stderr.strip().splitlines()
    errors = [ln for ln in lines if ln.startswith("hybridslam-run: error:")]
    assert proc.returncode == 2, proc.stderr
    assert len(errors) == 1 and word in errors[0], proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.parametrize("args, word", [
    (["variant.particles=1000000000"], "variant.particles=1000000000"),
    (["noise.v_std=1e300"], "noise.v_std"),
    (["noise.bearing_std=1e9"], "noise.bearing_std"),
    (["dataset=mrclam"], "dataset.path"),
    (["dataset=mrclam", "dataset.path=/nonexistent", "dataset.hide_ids=true"],
     "dataset.hide_ids"),
    (["invalid_readings=keep"], "invalid_readings"),
    (["world=/nonexistent/w.yaml"], "/nonexistent/w.yaml"),
])
def test_bad_input_is_one_line_exit_2_and_no_folder(args, word, tmp_path):
    out = tmp_path / "run"
    proc = app(*args, f"hydra.run.dir={out}", *FAST, cwd=tmp_path, check=False)
    _one_error_line(proc, word)
    assert not out.exists(), sorted(p.name for p in out.iterdir())


def test_smoothing_without_gtsam_is_refused_before_any_work(tmp_path):
    fake = tmp_path / "nogtsam" / "gtsam"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("raise ImportError('gtsam hidden by the test')\n")
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "testbed.app.run", "variant=smoothing",
                           f"hydra.run.dir={out}", *FAST], cwd=tmp_path,
                          env=_env([fake.parent]), capture_output=True, text=True, timeout=120)
    _one_error_line(proc, "gtsam")
    assert "pip install" in proc.stderr and not out.exists()


def test_world_path_on_the_command_line_is_a_data_file(tmp_path):
    world = (ROOT / "conf" / "world" / "simple.yaml").read_text().replace("name: simple",
                                                                         "name: my_square")
    (tmp_path / "mine.yaml").write_text(world)
    out = tmp_path / "run"
    app(f"world={tmp_path / 'mine.yaml'}", "sim.max_duration_s=3", "variant=fastslam1",
        "variant.particles=5", f"hydra.run.dir={out}", *FAST, cwd=tmp_path, check=False)
    m = json.loads((out / "metrics.json").read_text())
    assert m["world"] == "my_square" and m["status"] == "incomplete"
    # Hydra directives make a world file refused, and the world checks run on it
    (tmp_path / "evil.yaml").write_text("# @package _global_\n" + world)
    proc = app(f"world={tmp_path / 'evil.yaml'}", f"hydra.run.dir={tmp_path / 'e'}", *FAST,
               cwd=tmp_path, check=False)
    _one_error_line(proc, "Hydra directives")
    (tmp_path / "inside.yaml").write_text(world.replace("[8.0, 4.0]", "[0.2, 0.0]"))
    proc = app(f"world={tmp_path / 'inside.yaml'}", f"hydra.run.dir={tmp_path / 'i'}", *FAST,
               cwd=tmp_path, check=False)
    _one_error_line(proc, "inside.yaml")
    assert not (tmp_path / "i").exists()


def test_incomplete_run_exit_3_then_refuse_then_overwrite(tmp_path):
    out = tmp_path / "run"
    proc = app(*SHORT, "sim.max_duration_s=3", f"hydra.run.dir={out}", cwd=tmp_path,
               check=False)
    assert proc.returncode == 3, proc.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["status"] == "incomplete" and "timed out" in m["incomplete_reasons"][0]
    assert json.loads((out / "run_status.json").read_text())["status"] == "incomplete"
    before = (out / "metrics.json").read_bytes()
    (out / "map.png").write_bytes(b"stale")  # a file of the old run
    proc = app(*SHORT, "seed=5", f"hydra.run.dir={out}", cwd=tmp_path, check=False)
    _one_error_line(proc, str(out))
    assert (out / "metrics.json").read_bytes() == before and (out / "map.png").exists()
    app(*SHORT, "seed=5", "overwrite=true", f"hydra.run.dir={out}", cwd=tmp_path)
    m = json.loads((out / "metrics.json").read_text())
    assert m["seed"] == 5 and m["status"] == "complete" and not (out / "map.png").exists()


def test_overwrite_refused_for_bad_input_keeps_the_run_it_would_replace(tmp_path):
    """overwrite=true clears the old run when the new one starts: a replay of a missing file
    or of a corrupt recording is refused and the finished run stays, byte for byte."""
    np.savez(tmp_path / "ep.npz", **_fields())
    out = tmp_path / "run"
    replay = ["variant=fastslam1", "variant.particles=5", f"hydra.run.dir={out}", *FAST]
    app(f"episode={tmp_path / 'ep.npz'}", *replay, cwd=tmp_path)
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    kw = _fields()
    kw["obs_range"] = kw["obs_range"][:-1]  # one reading short: refused when loaded
    np.savez(tmp_path / "corrupt.npz", **kw)
    for bad in ("missing.npz", "corrupt.npz"):
        proc = app(f"episode={tmp_path / bad}", "overwrite=true", *replay, cwd=tmp_path,
                   check=False)
        _one_error_line(proc, bad)
        assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    app(f"episode={tmp_path / 'ep.npz'}", "overwrite=true", "variant.particles=6", *replay[2:],
        "variant=fastslam1", cwd=tmp_path)
    assert json.loads((out / "metrics.json").read_text())["particles"] == 6


def test_replay_drops_invalid_readings_and_counts_them(tmp_path):
    kw = _fields()
    kw["odometry"][[3, 4], 0] = np.nan
    kw["obs_range"][2] = np.inf
    np.savez(tmp_path / "dirty.npz", **kw)
    out = tmp_path / "run"
    app(f"episode={tmp_path / 'dirty.npz'}", "variant=fastslam2", "variant.particles=5",
        f"hydra.run.dir={out}", *FAST, cwd=tmp_path)
    text = (out / "metrics.json").read_text()
    m = json.loads(text)
    assert m["invalid_readings"]["odometry_bridged"] == 2
    assert m["invalid_readings"]["observations_dropped"] == 1
    for f in out.glob("*.csv"):
        assert "nan" not in f.read_text().lower()
    assert "NaN" not in text and "Infinity" not in text
    proc = app(f"episode={tmp_path / 'dirty.npz'}", "invalid_readings=error",
               f"hydra.run.dir={tmp_path / 'e'}", *FAST, cwd=tmp_path, check=False)
    _one_error_line(proc, "odometry")
    assert not (tmp_path / "e").exists()


def test_a_baseline_prints_no_particle_count(tmp_path):
    """EKF-SLAM (one hypothesis; metrics.json keeps particles 1) printed '1 particles'."""
    np.savez(tmp_path / "ep.npz", **_fields())
    proc = app(f"episode={tmp_path / 'ep.npz'}", "variant=ekf_slam",
               f"hydra.run.dir={tmp_path / 'ekf'}", *FAST, cwd=tmp_path)
    head = proc.stdout.splitlines()[0]
    assert head.startswith("ekf_slam on ") and "particles" not in head, head
    assert head.endswith(", seed 0 (replay)"), head
    from testbed.app.run import _summary

    m = {"variant": "fastslam1", "world": "w", "seed": 0, "particles": 5, "mode": "replay"}
    assert _summary(m, tmp_path).splitlines()[0] == "fastslam1 on w, seed 0, 5 particles (replay)"


# --- sweeps: kill, resume, report ---------------------------------------------------------------
SWEEP = ["-m", "seed=0,1,2", *SHORT]


def _metrics_of(sweep: Path) -> dict:
    out = {}
    for n in range(3):
        m = json.loads((sweep / str(n) / "metrics.json").read_text())
        out[n] = {k: v for k, v in m.items() if not k.endswith(("wall_s", "_us_per_step"))}
    return out


@pytest.fixture(scope="module")
def reference_sweep(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ref")
    app(*SWEEP, f"hydra.sweep.dir={tmp / 'sweep'}", cwd=tmp)
    return _metrics_of(tmp / "sweep")


def _wait_running(path: Path, proc, timeout=120.0) -> bool:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout and proc.poll() is None:
        try:
            if json.loads(path.read_text()).get("status") == "running":
                return True
        except (OSError, ValueError):
            pass
        time.sleep(0.01)
    return False


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_killed_sweep_resumes_to_the_same_numbers(sig, reference_sweep, tmp_path):
    sweep = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "testbed.app.run", *SWEEP, f"hydra.sweep.dir={sweep}"]
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert _wait_running(sweep / "1" / "run_status.json", proc), "job 1 never started"
    os.kill(proc.pid, sig)  # this test's own child, by its process id
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + sig, err
    assert "Traceback" not in err
    assert err.strip().splitlines()[-1] == f"hybridslam-run: interrupted ({sig.name})"
    assert json.loads((sweep / "1" / "run_status.json").read_text())["status"] == "interrupted"
    assert not list(sweep.rglob("*.tmp*")), list(sweep.rglob("*.tmp*"))
    # the report says first what is missing, and --strict fails
    rep = subprocess.run([sys.executable, "-m", "testbed.app.report", str(sweep), "--strict"],
                         cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=60)
    assert rep.returncode == 1, rep.stderr
    first = rep.stdout.splitlines()[0]
    assert first.startswith("jobs: INCOMPLETE: 2 of 3 jobs failed or missing"), first
    assert "#1 interrupted (" in first and "seed=1" in first.split("#1 interrupted")[1]
    assert "#2 missing (" in first and "seed=2" in first.split("#2 missing")[1]
    job0 = (sweep / "0" / "metrics.json").stat().st_mtime_ns
    proc = subprocess.run([*cmd, "resume=true"], cwd=tmp_path, env=_env(),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "skipped (finished already)" in proc.stdout
    assert (sweep / "0" / "metrics.json").stat().st_mtime_ns == job0  # not run again
    assert _metrics_of(sweep) == reference_sweep
    rep = subprocess.run([sys.executable, "-m", "testbed.app.report", str(sweep), "--strict"],
                         cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=60)
    assert rep.returncode == 0 and rep.stdout.startswith("jobs: all 3 jobs"), rep.stdout


def test_a_sweep_job_refused_before_its_work_is_marked_failed_with_its_error(tmp_path):
    """The job's folder used to be removed like a single run's, so the report called the job
    'missing' and its error was in no file; a folder that holds a run is never marked."""
    from testbed.app.report.runs import job_status

    sweep = tmp_path / "sb"
    args = ["-m", "variant.particles=0,5", "world=simple", "variant=fastslam1", *FAST]
    proc = app(*args, f"hydra.sweep.dir={sweep}", cwd=tmp_path, check=False)
    _one_error_line(proc, "variant.particles")
    marker = json.loads((sweep / "0" / "run_status.json").read_text())
    assert marker["status"] == "failed" and marker["started"] is False
    assert "variant.particles" in marker["error"] and "variant.particles=0" in marker["overrides"]
    assert not (sweep / "1").exists()  # the basic launcher stops the sweep at the error
    status = job_status([sweep])
    assert [n for _, n, _ in status.failed] == [0] and [n for _, n, _ in status.missing] == [1]
    # the refusal's marker is no run: the corrected sweep runs into the same folder
    fixed = ["-m", "variant.particles=4,5", "world=simple", "variant=fastslam1",
             "sim.engine=kinematic", "sim.max_duration_s=10", *FAST]
    proc = app(*fixed, f"hydra.sweep.dir={sweep}", cwd=tmp_path, check=False)
    assert proc.returncode in (0, 3), proc.stderr  # 3: incomplete (the 10 s cap)
    rerun = json.loads((sweep / "0" / "run_status.json").read_text())
    assert rerun["status"] in ("complete", "incomplete") and "started" not in rerun
    assert (sweep / "1" / "metrics.json").is_file()
    # a folder that holds a finished run keeps its marker when a refused job lands in it
    held = tmp_path / "held"
    _fake_run(held / "0")
    finished = json.dumps({"status": "complete", "overrides": ["seed=0"]})
    (held / "0" / "run_status.json").write_text(finished)
    proc = app(*args, "resume=true", f"hydra.sweep.dir={held}", cwd=tmp_path, check=False)
    _one_error_line(proc, "variant.particles")
    assert (held / "0" / "run_status.json").read_text() == finished
    # without resume the sweep guard refuses the whole sweep before Hydra writes
    proc = app(*args, f"hydra.sweep.dir={held}", cwd=tmp_path, check=False)
    _one_error_line(proc, "holds a sweep's runs already")
    assert (held / "0" / "run_status.json").read_text() == finished


def _fake_run(folder: Path, **m):
    folder.mkdir(parents=True)
    base = {"variant": "fastslam1", "seed": 0, "particles": 5, "world": "w",
            "episode_sha256": f"episode-{m.get('seed', 0)}", "condition_key": "c",
            "rmse_pose_m": 1.0, "rmse_landmarks_m": 1.0, "rmse_pose_aligned_m": 1.0,
            "rmse_landmarks_aligned_m": 1.0, "status": "complete"}
    (folder / "metrics.json").write_text(json.dumps({**base, **m}))


def _report(*args):
    from testbed.app.report import main

    return main([str(a) for a in args] + ["--no-figures"])


def test_report_names_bad_metrics_and_leaves_incomplete_runs_out(tmp_path, capsys):
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "metrics.json").write_text("[1, 2]")
    assert _report(tmp_path / "a") == 2
    assert "holds a JSON list, not an object of metrics" in capsys.readouterr().err
    _fake_run(tmp_path / "b" / "0", rmse_pose_m="big")
    assert _report(tmp_path / "b") == 2
    assert "metric rmse_pose_m = 'big' is not a number" in capsys.readouterr().err
    for i, rmse in enumerate([1.0, 2.0, 30.0]):
        _fake_run(tmp_path / "c" / str(i), seed=i, rmse_pose_m=rmse,
                  status="incomplete" if i == 2 else "complete",
                  incomplete_reasons=["timed out"] if i == 2 else [])
    assert _report(tmp_path / "c") == 0
    out = capsys.readouterr().out
    first = out.splitlines()[0]
    assert "1 run(s) left out of the means as not complete" in first and "timed out" in first
    assert "| fastslam1 | 2 (2) | 1.500" in out  # the mean of seeds 0 and 1, seed 2 left out
    assert _report(tmp_path / "c", "--strict") == 1


def test_nees_of_one_particle_is_null(tmp_path):
    from hybridslam.config import FilterConfig
    from hybridslam.episode import Episode
    from hybridslam.evaluation import evaluate
    from hybridslam.runner import run_filter

    ep = Episode(**_fields())
    res = run_filter(ep, FilterConfig(particles=1), seed=0)
    m = evaluate(res, ep)
    assert m["nees_pose_mean"] is None and m["nees_pose_median"] is None
    res = run_filter(ep, FilterConfig(particles=30), seed=0)
    assert math.isfinite(evaluate(res, ep)["nees_pose_mean"])
