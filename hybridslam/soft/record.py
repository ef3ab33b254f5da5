"""The per-epoch weight records of the stages as arrays (the GA's purpose is the weights).

Recording is on for a stage with ``record_weights: true``, or for every stage when the
filter config has ``record_weights``. The ``stage_weights`` collector
(:class:`hybridslam.collect.StageWeights`) then keeps, per stage call, a dict
``{epoch, stage, before (M,), after (M,)}`` of log weights (shifted so that their maximum is
0); :func:`weights_record_arrays` turns them into arrays for ``numpy.savez``.
"""

from __future__ import annotations

import numpy as np

from ..resampling import effective_sample_size


def weights_record_arrays(source) -> dict:
    """npz-ready arrays of the stage weight records (R records of M particles).

    Parameters
    ----------
    source : a :class:`~hybridslam.result.RunResult` (its ``records["stage_weights"]``) or the
        list of records itself

    Returns
    -------
    dict with ``epoch`` (R,) int, ``stage`` (R,) str, ``log_weights_before`` and
    ``log_weights_after`` (R, M), ``ess_before`` and ``ess_after`` (R,) [particles],
    ``spread_before`` and ``spread_after`` (R,): the standard deviation of the log weights.
    Empty (R = 0) arrays when nothing was recorded.
    """
    records = getattr(source, "records", None)
    records = list(source) if records is None else records.get("stage_weights", [])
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
