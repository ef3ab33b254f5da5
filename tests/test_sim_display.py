"""sim.gui=true where no window can open: refused with one line before pybullet tries (pybullet's
GUI ends the process from C without a display, leaving its run marked 'running'); a pybullet
connection that fails marks the run failed."""

from __future__ import annotations

import ctypes.util
import os
import subprocess
import sys
from pathlib import Path

import pybullet
import pytest
from test_app import compose_cfg

from hybridslam.errors import ConfigError
from testbed.app.run import run
from testbed.app.rundir import read_status
from testbed.sim.display import require_display
from testbed.sim.world import World

ROOT = Path(__file__).resolve().parents[1]
linux_only = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="the display check is Linux's (X11)")


def _no_connect(*args, **kwargs):
    raise AssertionError("pybullet.connect was called")


@linux_only
def test_no_display_is_refused_naming_sim_gui(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(ConfigError, match=r"sim\.gui=true opens a window, but there is no "
                                          r"display: DISPLAY is not set"):
        require_display()
    monkeypatch.setenv("WAYLAND_DISPLAY", "wayland-0")
    with pytest.raises(ConfigError, match=r"WAYLAND_DISPLAY is set, but .* X11"):
        require_display()


@linux_only
@pytest.mark.skipif(ctypes.util.find_library("X11") is None, reason="no libX11 to probe with")
def test_an_unreachable_x_server_is_refused(monkeypatch):
    monkeypatch.setenv("DISPLAY", ":987")  # no server listens there
    with pytest.raises(ConfigError, match=r"X server of DISPLAY=':987' cannot be reached"):
        require_display()


@linux_only
def test_world_refuses_the_gui_before_connecting(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.setattr(pybullet, "connect", _no_connect)
    with pytest.raises(ConfigError, match="sim.gui=true"):
        World(gui=True)


def test_a_failed_connect_is_a_config_error(monkeypatch):
    monkeypatch.setattr(pybullet, "connect", lambda *a, **k: -1)
    with pytest.raises(ConfigError, match="could not connect a DIRECT physics client"):
        World()


@pytest.mark.sim
def test_a_failed_connect_marks_the_run_failed(monkeypatch, tmp_path):
    """The folder is marked running before the simulation connects; a connect that fails must
    leave it failed, with the error, not running."""
    monkeypatch.setattr(pybullet, "connect", lambda *a, **k: -1)
    cfg = compose_cfg("world=simple", "variant=fastslam1", "variant.particles=5", "plots=false",
                      "progress=false", "compile_ahead=false")
    out = tmp_path / "run"
    with pytest.raises(ConfigError, match="pybullet could not connect"):
        run(cfg, out)
    marker = read_status(out)
    assert marker["status"] == "failed" and "pybullet could not connect" in marker["error"]


@linux_only
def test_the_app_refuses_sim_gui_without_a_display_and_leaves_no_folder(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    out = tmp_path / "gui"
    proc = subprocess.run([sys.executable, "-m", "testbed.app.run", "sim.gui=true",
                           "world=simple", "plots=false", "progress=false",
                           f"hydra.run.dir={out}"], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=300)
    errors = [ln for ln in proc.stderr.splitlines() if ln.startswith("hybridslam-run: error:")]
    assert proc.returncode == 2, proc.stderr
    assert len(errors) == 1 and "sim.gui=true" in errors[0] and "DISPLAY" in errors[0]
    assert not out.exists()
