"""The run's two figures, drawn with matplotlib's Agg backend (no display needed).

- ``map.png``: true and estimated trajectories, true landmarks, estimated landmarks with their
  95 % covariance ellipses, and the waypoints when known.
- ``errors.png``: position error over time; the pose NEES (3 DoF) on a log scale with its
  single-run 95 % chi-square band; the effective sample size at each observation epoch with the
  particle count M (and the resampling threshold, when given).

Files are written through :func:`testbed.app.outputs.write_atomic`.
"""

from __future__ import annotations

import numpy as np

from hybridslam.metrics import nees_band, pose_nees

from .outputs import write_atomic

__all__ = ["ellipse_points", "plot_map", "plot_errors", "CONFIDENCE"]

CONFIDENCE = 0.95


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def ellipse_points(mean, cov, confidence: float = CONFIDENCE, n: int = 48) -> np.ndarray:
    """Boundary of the ``confidence`` region of 2-D Gaussians.

    The region is ``(x - mean)^T cov^-1 (x - mean) <= chi2.ppf(confidence, 2)``; its boundary is
    ``mean + L u * sqrt(chi2.ppf(confidence, 2))`` over unit vectors ``u``, with ``L`` the
    Cholesky factor of ``cov`` (eigenvalues floored at zero).

    Parameters
    ----------
    mean : (L, 2) [m]; cov : (L, 2, 2) [m^2]

    Returns
    -------
    (L, n, 2) [m]
    """
    from scipy.stats import chi2  # imported where used: scipy.stats costs ~1 s at start-up

    mean = np.asarray(mean, dtype=float).reshape(-1, 2)
    cov = np.asarray(cov, dtype=float).reshape(-1, 2, 2)
    vals, vecs = np.linalg.eigh(0.5 * (cov + np.swapaxes(cov, 1, 2)))
    scale = np.sqrt(np.clip(vals, 0.0, None) * chi2.ppf(confidence, 2))  # (L, 2)
    angle = np.linspace(0.0, 2.0 * np.pi, n)
    circle = np.stack([np.cos(angle), np.sin(angle)], axis=1)  # (n, 2)
    # x = mean + V diag(scale) u
    return mean[:, None, :] + np.einsum("lij,lj,nj->lni", vecs, scale, circle)


def _save(fig, path, dpi):
    write_atomic(path, lambda fh: fig.savefig(fh, format="png", dpi=dpi), mode="wb")


def plot_map(path, result, episode, waypoints=None, title: str = "", dpi: int = 120):
    """Write ``map.png`` for a :class:`~hybridslam.result.RunResult` over its episode."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 7))
    try:
        if episode.truth_pose is not None:
            ax.plot(episode.truth_pose[:, 0], episode.truth_pose[:, 1], "k-", lw=1.0,
                    label="true path")
        ax.plot(result.pose_mean[:, 0], result.pose_mean[:, 1], "-", color="tab:blue", lw=1.0,
                label="estimated path")
        if waypoints is not None and len(waypoints):
            wp = np.asarray(waypoints)
            ax.plot(wp[:, 0], wp[:, 1], "s", mfc="none", color="tab:green", ms=6,
                    label="waypoints")
        if episode.landmarks is not None:
            ax.plot(episode.landmarks[:, 0], episode.landmarks[:, 1], "k^", ms=6,
                    label="true landmarks")
        if len(result.landmark_mean):
            ring = ellipse_points(result.landmark_mean, result.landmark_cov)
            for i, pts in enumerate(ring):
                ax.plot(pts[:, 0], pts[:, 1], "-", color="tab:red", lw=0.7,
                        label=f"{CONFIDENCE:.0%} ellipses" if i == 0 else None)
            ax.plot(result.landmark_mean[:, 0], result.landmark_mean[:, 1], "+",
                    color="tab:red", ms=8, label="estimated landmarks")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(title)
        ax.grid(True, lw=0.3)
        ax.legend(loc="best", fontsize=8)
        fig.tight_layout()
        _save(fig, path, dpi)
    finally:
        plt.close(fig)


def plot_errors(path, result, episode, resample_threshold=None, title: str = "", dpi: int = 120):
    """Write ``errors.png``: position error, pose NEES with its band, ESS over time."""
    plt = _pyplot()
    t = episode.control_t
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    try:
        ax_err, ax_nees, ax_ess = axes
        if episode.truth_pose is not None:
            err = np.hypot(*(result.pose_mean[:, :2] - episode.truth_pose[:, :2]).T)
            ax_err.plot(t, err, color="tab:blue", lw=0.8)
            nees = pose_nees(result.pose_mean, result.pose_cov, episode.truth_pose)
            lo, hi = nees_band(3, 1, 1.0 - CONFIDENCE)
            ax_nees.semilogy(t, nees, color="tab:purple", lw=0.6, label="pose NEES")
            ax_nees.axhspan(lo, hi, color="tab:green", alpha=0.15,
                            label=f"{CONFIDENCE:.0%} band, chi2(3)")
            ax_nees.axhline(3.0, color="tab:green", lw=0.8)
            ax_nees.legend(loc="upper left", fontsize=8)
        else:
            for ax in (ax_err, ax_nees):
                ax.text(0.5, 0.5, "no ground truth", ha="center", transform=ax.transAxes)
        ax_err.set_ylabel("position error [m]")
        ax_nees.set_ylabel("NEES [-]")
        if len(result.epoch_step):
            te = t[result.epoch_step]
            ax_ess.plot(te, result.neff, ".", color="tab:orange", ms=2, label="ESS")
            res = result.resampled
            ax_ess.plot(te[res], result.neff[res], "|", color="tab:red", ms=6,
                        label="resampled")
        ax_ess.axhline(result.particles, color="k", lw=0.8, label=f"M = {result.particles}")
        if resample_threshold is not None:
            ax_ess.axhline(resample_threshold * result.particles, color="k", ls="--", lw=0.8,
                           label=f"{resample_threshold:g} M")
        ax_ess.set_ylim(0, 1.05 * result.particles)
        ax_ess.set_ylabel("effective sample size")
        ax_ess.set_xlabel("time [s]")
        ax_ess.legend(loc="lower left", fontsize=8)
        for ax in axes:
            ax.grid(True, lw=0.3)
        axes[0].set_title(title)
        fig.tight_layout()
        _save(fig, path, dpi)
    finally:
        plt.close(fig)
