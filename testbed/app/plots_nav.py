"""``navigation.png``: the true path, every planned path, the estimated obstacles at the end of
the run (inflated discs) against the true cylinders, and the goals."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.collections import PatchCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

__all__ = ["plot_navigation"]


def plot_navigation(path, nav, reference, episode, world, title: str = "") -> None:
    fig, ax = plt.subplots(figsize=(9, 7))
    obs = nav.obstacles()
    ax.add_collection(PatchCollection(
        [Circle(c, r) for c, r in zip(obs.centres, obs.radii, strict=True)],
        facecolor=(0.2, 0.4, 0.9, 0.15), edgecolor=(0.2, 0.4, 0.9, 0.6), linewidth=0.6,
        label="estimated obstacles (inflated)"))
    ax.add_collection(PatchCollection(
        [Circle(c, world.landmark_radius) for c in world.landmarks],
        facecolor=(0.8, 0.25, 0.15, 0.9), edgecolor="none"))
    for i, p in enumerate(nav.plans):
        if p.path.shape[0]:
            ax.plot(*p.path.T, color="0.55", lw=0.7, alpha=0.7,
                    label="planned paths" if i == 0 else None)
    for i, r in enumerate(reference):
        if r.path.shape[0]:
            ax.plot(*r.path.T, color="tab:green", lw=1.0, ls="--",
                    label="plan on the true map" if i == 0 else None)
    truth = episode.truth_pose
    ax.plot(truth[:, 0], truth[:, 1], color="k", lw=1.6, label="true path")
    ax.plot(*episode.initial_pose[:2], "ks", ms=7, label="start")
    ax.plot(*nav.goals.T, "*", color="gold", mec="k", ms=14, label="goals")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
