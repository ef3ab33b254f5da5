"""Refuse a sweep into a folder whose first job holds a run, before Hydra writes anything.

Hydra saves ``multirun.yaml`` in the sweep folder, and each job's ``.hydra/`` files, before
the app's task function runs; the app's refusal of a folder that holds a run
(:class:`~testbed.app.rundir.RunFolder`) came after them, so a sweep started by mistake into a
finished sweep's folder rewrote that sweep's record (its report then called the finished jobs
missing) although no job ran. This Hydra callback (``hydra.callbacks.sweep_guard`` in
``conf/config.yaml``) makes the same refusal at ``on_multirun_start``, which Hydra calls
before any of those writes: without ``overwrite=true`` or ``resume=true``, a sweep whose job
folders are numbered (``hydra.sweep.subdir: ${hydra.job.num}``, the default) and whose job 0
folder holds a run stops with one line and exit 2.
"""

from __future__ import annotations

import sys
from pathlib import Path

from hydra.experimental.callback import Callback
from omegaconf import OmegaConf

from .rundir import _holds_run

NUMBERED = "${hydra.job.num}"


def refusal(config) -> str | None:
    """The message refusing this multirun, or None."""
    if config.get("overwrite") or config.get("resume"):
        return None
    sweep = OmegaConf.to_container(config.hydra.sweep, resolve=False)
    if str(sweep.get("subdir")) != NUMBERED:  # job folders named otherwise may all be new
        return None
    folder = Path(str(config.hydra.sweep.dir))
    first = folder / "0"
    if not (first.is_dir() and _holds_run(first)):
        return None
    return (f"sweep folder '{folder}' holds a sweep's runs already (job 0: '{first}'); pass "
            "resume=true to skip its finished jobs, overwrite=true to replace them, or choose "
            "another hydra.sweep.dir (nothing was written)")


class SweepGuard(Callback):
    """The Hydra callback of the module docstring."""

    def on_multirun_start(self, config, **kwargs) -> None:
        message = refusal(config)
        if message is not None:
            print(f"hybridslam-run: error: {message}", file=sys.stderr)
            raise SystemExit(2)  # not an Exception: Hydra lets it through
