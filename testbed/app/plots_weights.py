"""``weights.png``: what each soft-computing stage did to the particle weights, epoch by epoch.

Reads the arrays of :func:`hybridslam.soft.weights_record_arrays` (or the ``weights.npz`` the
app saves from them). One row of panels per recorded stage:

- effective sample size before and after the stage at each epoch, with M;
- spread of the log weights (their standard deviation) before and after.

A GA that does its job lifts the ESS and narrows the spread at most epochs.
"""

from __future__ import annotations

import numpy as np

from .outputs import write_atomic

__all__ = ["plot_weights"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def plot_weights(path, arrays: dict, title: str = "", dpi: int = 120):
    """Draw ``weights.png`` from the record arrays; returns the path, or None if empty."""
    stages = list(dict.fromkeys(np.asarray(arrays["stage"]).tolist()))
    if not stages:
        return None
    plt = _pyplot()
    m = np.asarray(arrays["log_weights_before"]).shape[1]
    fig, axes = plt.subplots(len(stages), 2, figsize=(11, 3.2 * len(stages)), squeeze=False)
    for row, stage in enumerate(stages):
        sel = np.asarray(arrays["stage"]) == stage
        epoch = np.asarray(arrays["epoch"])[sel]
        ax = axes[row, 0]
        ax.plot(epoch, np.asarray(arrays["ess_before"])[sel], lw=0.8, label="before")
        ax.plot(epoch, np.asarray(arrays["ess_after"])[sel], lw=0.8, label="after")
        ax.axhline(m, color="k", lw=0.6, ls=":", label=f"M = {m}")
        ax.set_ylabel(f"{stage}: ESS [particles]")
        ax.legend(loc="lower right", fontsize=8)
        ax = axes[row, 1]
        ax.plot(epoch, np.asarray(arrays["spread_before"])[sel], lw=0.8, label="before")
        ax.plot(epoch, np.asarray(arrays["spread_after"])[sel], lw=0.8, label="after")
        ax.set_ylabel("std of log weights")
        ax.legend(loc="upper right", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("observation epoch")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    write_atomic(path, lambda fh: fig.savefig(fh, format="png", dpi=dpi), mode="wb")
    plt.close(fig)
    return path
