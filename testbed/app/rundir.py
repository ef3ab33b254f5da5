"""A run's output folder: never overwrite a run by accident, mark how a run ended, survive signals.

Every run writes ``run_status.json`` into its folder (atomically, :mod:`testbed.app.outputs`):

==================  ==========================================================================
``status``          meaning
==================  ==========================================================================
``running``         written before the simulation / filtering starts (``pid``, ``host``); left
                    by a killed process (SIGKILL, power loss)
``complete``        every output written; this marker is written **last**
``incomplete``      every output written, but the run did not do what it was set to (a timeout
                    before the waypoints, time in contact with a landmark; ``reasons``)
``interrupted``     ended by SIGINT / SIGTERM (``signal``); outputs are partial
``failed``          ended by an error after the work started (``error``)
==================  ==========================================================================

:class:`RunFolder` decides what happens to a folder that already holds a run (``metrics.json``,
``episode.npz`` or ``run_status.json``): refuse (the default, one line naming the folder),
``overwrite=true`` (remove the old run's files when the new run's work starts, so that a run
refused for bad input leaves the old one as it was; Hydra's own ``.hydra/`` and log stay), or
``resume=true`` (skip a run whose marker says ``complete`` or ``incomplete``; rerun any other).
The marker also records the job (:func:`job_identity`: its overrides and a digest of its
resolved config without the run-control keys), so that a resume refuses a folder whose finished
run is of another job: Hydra numbers a sweep's jobs by the order of its parameters, and a sweep
resumed after its parameters, their order or a config changed would otherwise skip the jobs
whose numbers held other runs (and Hydra has by then rewritten the folder's ``.hydra/``: the
report reads the job's overrides from the marker first). A single run that fails *before* its
work started leaves no folder behind (the one Hydra made is removed when it holds nothing but
Hydra's files); a sweep's job keeps its folder, marked ``failed`` with the error and
``started: false`` (:func:`mark_unstarted`), so that the report lists it as failed, not missing.

Signals: :func:`install_signal_handlers` turns SIGTERM into :class:`Interrupted` (SIGINT is
Python's ``KeyboardInterrupt``); the app prints one line and exits 128 + the signal number
(130, 143). A signal is also remembered: when it lands while Python runs a finaliser or a
weakref callback (numba's type cache has them), the exception is printed as "Exception
ignored" and dropped, and the run would go on as if nothing had happened.
:func:`raise_pending` raises it again where the app checks: a job's start, a job's end (the
job is then marked ``interrupted``) and the end of the app.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import signal
import socket
from pathlib import Path

from hybridslam.errors import ConfigError

from . import outputs

__all__ = ["FINISHED", "MARKER", "RUN_CONTROL", "Interrupted", "RunFolder",
           "install_signal_handlers", "is_run_control", "job_identity", "raise_pending",
           "mark_unstarted", "read_status", "remove_unstarted", "signal_of"]

MARKER = "run_status.json"
FINISHED = ("complete", "incomplete")
# what marks a folder as holding a run
_RUN_FILES = ("metrics.json", "episode.npz", MARKER)
# Hydra's files in a run folder (its config copies and the job log), kept by overwrite
_HYDRA = (".hydra",)


# settings that change how a run is carried out, not what it computes: a resume may change them
RUN_CONTROL = ("resume", "overwrite", "progress", "compile_ahead", "plots", "cache", "cache_dir")


def job_identity(config: dict, overrides) -> dict:
    """What a run's marker records of its job: ``overrides`` (Hydra's, as in
    ``.hydra/overrides.yaml``) and ``job_key``, the sha256 of the resolved ``config`` (a plain
    dict) without the :data:`RUN_CONTROL` keys."""
    kept = {k: v for k, v in config.items() if k not in RUN_CONTROL}
    text = json.dumps(kept, sort_keys=True, default=str)
    return {"job_key": hashlib.sha256(text.encode()).hexdigest(),
            "overrides": [str(o) for o in overrides]}


def is_run_control(override: str) -> bool:
    """Whether a Hydra override sets a :data:`RUN_CONTROL` key (``resume=true``, ...)."""
    return override.lstrip("+~").partition("=")[0] in RUN_CONTROL


class Interrupted(BaseException):  # noqa: N818 - like KeyboardInterrupt, not an error
    """SIGTERM (or SIGINT) arrived; ``signum`` is the signal."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)


# the signals received, in order: what raise_pending raises again if its exception was dropped
_PENDING: list[int] = []


def _exception(signum: int) -> BaseException:
    return KeyboardInterrupt() if signum == signal.SIGINT else Interrupted(signum)


def _on_signal(signum, frame):
    _PENDING.append(int(signum))
    raise _exception(signum)


def install_signal_handlers() -> None:
    """SIGTERM raises :class:`Interrupted` in the main thread, SIGINT ``KeyboardInterrupt``
    (as Python's own handler does), so that ``finally`` blocks run and markers are written;
    both are remembered for :func:`raise_pending`."""
    signal.signal(signal.SIGINT, _on_signal)
    signal.signal(signal.SIGTERM, _on_signal)


def raise_pending() -> None:
    """Raise the first signal received again (see the module docstring); nothing if none."""
    if _PENDING:
        raise _exception(_PENDING[0])


def signal_of(err: BaseException) -> int:
    """The signal number a KeyboardInterrupt / :class:`Interrupted` stands for."""
    return err.signum if isinstance(err, Interrupted) else int(signal.SIGINT)


def read_status(folder: str | Path) -> dict | None:
    """The folder's ``run_status.json`` as a dict, or None (absent or unreadable)."""
    path = Path(folder) / MARKER
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _holds_run(folder: Path) -> bool:
    """Whether ``folder`` holds a run: its outputs, or a marker of one that started (the
    marker of a job refused before its work, :func:`mark_unstarted`, records a refusal, and
    a corrected rerun may take the folder)."""
    if any((folder / name).exists() for name in _RUN_FILES if name != MARKER):
        return True
    return (folder / MARKER).exists() and (read_status(folder) or {}).get("started") is not False


def _only_hydra(folder: Path) -> bool:
    return all(p.name in _HYDRA or p.suffix == ".log" for p in folder.iterdir())


def remove_unstarted(folder: str | Path) -> None:
    """Remove ``folder`` if it holds nothing but Hydra's files (a run that never started)."""
    folder = Path(folder)
    if folder.is_dir() and _only_hydra(folder):
        shutil.rmtree(folder, ignore_errors=True)


def mark_unstarted(folder: str | Path, error: str, overrides) -> bool:
    """Mark a sweep job's ``folder`` ``failed`` (``error``, ``overrides``, ``started: false``)
    when the job was refused before its work started, so that the report lists it as failed
    with its error instead of missing. Only a folder that holds nothing but Hydra's files (or
    the marker of an earlier such refusal: a resumed sweep's job refused again) is marked: a
    folder holding a run, one a refusal protects, or a run that failed after it started, is
    left as it is. Returns whether the marker was written."""
    folder = Path(folder)
    if not folder.is_dir() or _holds_run(folder) or not all(
            p.name in _HYDRA or p.suffix == ".log" or p.name == MARKER for p in folder.iterdir()):
        return False
    text = json.dumps({"status": "failed", "error": " ".join(str(error).split())[:500],
                       "started": False, "overrides": [str(o) for o in overrides]},
                      indent=2) + "\n"
    outputs.write_atomic(folder / MARKER, lambda fh: fh.write(text))
    return True


class RunFolder:
    """The output folder of one run (see the module docstring).

    Parameters
    ----------
    path : the folder (created if missing)
    overwrite : remove an earlier run's files (at :meth:`start`) instead of refusing
    resume : skip the run if the folder holds a finished one (:attr:`skip`)
    keep : files that must survive ``overwrite`` (the episode a replay reads from this folder)
    job : :func:`job_identity` of this run, written into every marker; a resume refuses a
        finished run whose marker names another job (markers without one are taken as before)
    """

    def __init__(self, path, overwrite: bool = False, resume: bool = False, keep=(),
                 job: dict | None = None):
        self.path = Path(path)
        self.skip = False
        self.started = False
        self._job = dict(job or {})
        self._replaces = None  # the files to keep when an earlier run is cleared at start()
        existed = self.path.is_dir()
        self._made = not existed or _only_hydra(self.path)
        if existed and _holds_run(self.path):
            marker = read_status(self.path) or {}
            status = marker.get("status")
            if resume and status in FINISHED and (self.path / "metrics.json").is_file():
                self._refuse_another_job(marker)
                self.skip = True
                return
            if not (overwrite or resume):
                raise ConfigError(
                    f"output folder '{self.path}' already holds a run (status "
                    f"{status or 'unknown'}); pass overwrite=true to replace it, or "
                    "resume=true to skip finished runs of a sweep")
            # cleared when the work starts: a run refused before (a bad dataset file, an
            # option out of range) leaves the run it would have replaced as it was
            self._replaces = list(keep)
        self.path.mkdir(parents=True, exist_ok=True)

    def _refuse_another_job(self, marker: dict) -> None:
        if not self._job or "job_key" not in marker or marker["job_key"] == self._job["job_key"]:
            return

        def shown(overrides):
            return " ".join(o for o in overrides if not is_run_control(o)) or "(no overrides)"

        raise ConfigError(
            f"resume: output folder '{self.path}' holds a finished run of another job "
            f"({shown(marker.get('overrides', []))}) than this one "
            f"({shown(self._job['overrides'])}): the sweep's parameters, their order or the "
            "config changed since it ran. Resume with the command (and code) that started the "
            "sweep, or give a new hydra.sweep.dir; the finished run is left as it is")

    def _clear(self, keep) -> None:
        kept = {Path(k).resolve() for k in keep}
        for p in self.path.iterdir():
            if p.name in _HYDRA or p.suffix == ".log" or p.resolve() in kept:
                continue
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            else:
                p.unlink()

    def mark(self, status: str, **info) -> None:
        """Write ``run_status.json`` atomically."""
        text = json.dumps({"status": status, **info, **self._job}, indent=2) + "\n"
        outputs.write_atomic(self.path / MARKER, lambda fh: fh.write(text))

    def start(self) -> None:
        """The work begins: from here on a failure leaves the folder, marked."""
        raise_pending()  # no job starts after a signal, even one whose exception was dropped
        if self._replaces is not None:
            self._clear(self._replaces)
            self._replaces = None
        self.started = True
        # who runs it, so that a report can tell a live job from one killed
        self.mark("running", pid=os.getpid(), host=socket.gethostname())

    def abandon(self) -> None:
        """The run never started: remove the folder if this run made it (or only Hydra's
        files were in it)."""
        if self._made and self.path.is_dir() and _only_hydra(self.path):
            shutil.rmtree(self.path, ignore_errors=True)

    @contextlib.contextmanager
    def guard(self):
        """Mark the folder ``interrupted`` / ``failed`` when the body raises, or remove it
        when the work had not started yet."""
        try:
            yield self
            raise_pending()  # a signal during the job whose exception was dropped
        except (KeyboardInterrupt, Interrupted) as err:
            if self.started:
                self.mark("interrupted", signal=signal.Signals(signal_of(err)).name)
            else:
                self.abandon()
            raise
        except BaseException as err:
            if self.started:
                self.mark("failed", error=" ".join(str(err).split())[:500])
            else:
                self.abandon()
            raise
