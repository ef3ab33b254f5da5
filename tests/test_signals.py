"""A signal whose exception Python drops (it landed in a finaliser or a weakref callback, as
numba's type cache has) still ends the run: the job is marked ``interrupted`` and no later job
starts (testbed.app.rundir). The end-to-end SIGINT / SIGTERM tests are in test_app_robust."""

from __future__ import annotations

import gc
import json
import signal

import pytest

from testbed.app import rundir
from testbed.app.rundir import Interrupted, RunFolder


@pytest.fixture
def handlers():
    """The app's handlers for the test, then the previous ones and no pending signal."""
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    rundir.install_signal_handlers()
    yield
    rundir._PENDING.clear()
    for s, h in old.items():
        signal.signal(s, h)


class _Finaliser:
    """Delivers ``signum`` to the app's handler from ``__del__``, where Python prints the
    exception as "Exception ignored" and drops it."""

    def __init__(self, signum):
        self.signum = signum

    def __del__(self):
        rundir._on_signal(self.signum, None)


def _drop(signum):
    f = _Finaliser(signum)
    del f
    gc.collect()


# pytest reports the dropped exception through sys.unraisablehook as this warning
pytestmark = pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_dropped_signal_marks_the_job_interrupted_at_its_end(sig, handlers, tmp_path):
    folder = RunFolder(tmp_path / "job")
    with pytest.raises(KeyboardInterrupt if sig == signal.SIGINT else Interrupted):
        with folder.guard():
            folder.start()
            _drop(sig)
            (tmp_path / "job" / "metrics.json").write_text("{}")
    assert (tmp_path / "job" / "metrics.json").exists()  # the job went on past the signal
    status = json.loads((tmp_path / "job" / "run_status.json").read_text())
    assert status == {"status": "interrupted", "signal": signal.Signals(sig).name}


def test_no_job_starts_after_a_dropped_signal(handlers, tmp_path):
    _drop(signal.SIGTERM)
    folder = RunFolder(tmp_path / "next")
    with pytest.raises(Interrupted) as err:
        with folder.guard():
            folder.start()
    assert err.value.signum == signal.SIGTERM
    assert not folder.started and not (tmp_path / "next").exists()


def test_without_a_signal_nothing_is_raised(handlers, tmp_path):
    folder = RunFolder(tmp_path / "job")
    with folder.guard():
        folder.start()
    rundir.raise_pending()
    assert json.loads((tmp_path / "job" / "run_status.json").read_text())["status"] == "running"
