"""Per-epoch records of what a stage did to the weights (the GA's purpose is the weights).

Recording is on when a stage has ``record_weights: true`` or the run sets
``filt.extras["record_weights"] = True``. Each stage call then appends to
``filt.extras["weights"]`` a dict ``{epoch, stage, before (M,), after (M,)}`` of log weights
(shifted so that their maximum is 0). :func:`weights_record_arrays` turns the list into arrays
for ``numpy.savez``.
"""

from __future__ import annotations

import numpy as np

from ..resampling import effective_sample_size


def _shifted(log_weights):
    lw = np.array(log_weights, dtype=float)
    return lw - np.max(lw)


class WeightRecorder:
    """Bracket one stage call: ``rec = WeightRecorder(filt, label, on)``, ... , ``rec.done()``."""

    def __init__(self, filt, label: str, on: bool):
        self.filt = filt
        self.label = label
        # the stage's own call count is the epoch index (every stage runs once per epoch)
        key = f"{label}_epochs"
        self.epoch = filt.extras.get(key, 0)
        filt.extras[key] = self.epoch + 1
        self.on = bool(on or filt.extras.get("record_weights", False))
        self.before = _shifted(filt.particles.log_weights) if self.on else None

    def done(self):
        if not self.on:
            return
        self.filt.extras.setdefault("weights", []).append(
            {
                "epoch": self.epoch,
                "stage": self.label,
                "before": self.before,
                "after": _shifted(self.filt.particles.log_weights),
            }
        )


def weights_record_arrays(extras: dict) -> dict:
    """npz-ready arrays of ``extras["weights"]`` (R records of M particles).

    Returns
    -------
    dict with ``epoch`` (R,) int, ``stage`` (R,) str, ``log_weights_before`` and
    ``log_weights_after`` (R, M), ``ess_before`` and ``ess_after`` (R,) [particles],
    ``spread_before`` and ``spread_after`` (R,): the standard deviation of the log weights.
    Empty (R = 0) arrays when nothing was recorded.
    """
    records = extras.get("weights", [])
    m = len(records[0]["before"]) if records else 0
    before = np.array([r["before"] for r in records], dtype=float).reshape(len(records), m)
    after = np.array([r["after"] for r in records], dtype=float).reshape(len(records), m)

    def ess(rows):
        return np.array([effective_sample_size(r) for r in rows], dtype=float)

    return {
        "epoch": np.array([r["epoch"] for r in records], dtype=np.int64),
        "stage": np.array([r["stage"] for r in records], dtype=str),
        "log_weights_before": before,
        "log_weights_after": after,
        "ess_before": ess(before),
        "ess_after": ess(after),
        "spread_before": before.std(axis=1) if m else np.zeros(0),
        "spread_after": after.std(axis=1) if m else np.zeros(0),
    }
