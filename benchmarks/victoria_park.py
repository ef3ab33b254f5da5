"""Victoria Park: run the variants, compare their maps with the smoothing solution.

The file (gtsam's ``victoria_park.txt``, loaded by :mod:`hybridslam.datasets.victoria_park`)
has no ground truth, so the reference is the smoothing solution (gtsam ISAM2 + Levenberg-
Marquardt over the whole run, ``variant=smoothing``). Each variant's map is rigidly aligned onto
the reference map on the landmarks both contain (matched by id; by optimal assignment with a
5 m gate for unknown association), and the table gives::

    landmarks  mapped / matched to the reference
    map rmse   landmark RMSE after the alignment [m]
    map max    the largest landmark difference after the alignment [m]
    path rmse  trajectory RMSE against the reference trajectory under the same alignment [m]
    wall s     filter time [s]

    python benchmarks/victoria_park.py [--particles 100] [--seeds 1] [--unknown]
                                       [--odometry-scale 1.0]

Needs gtsam (``pip install hybridslam[smoothing]``). Takes about a minute.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from hybridslam.baselines.common import compare_with_reference
from hybridslam.datasets.victoria_park import load_victoria_park
from hybridslam.episode import Episode
from hybridslam.errors import HybridSlamError
from hybridslam.variants import run_variant


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("path", nargs="?", default=None, help="victoria_park.txt (default: gtsam's)")
    ap.add_argument("--particles", type=int, default=100)
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--unknown", action="store_true", help="also run with the ids hidden")
    ap.add_argument("--odometry-scale", type=float, default=1.0,
                    help="odometry_cov_scale of the variants (not of the reference)")
    args = ap.parse_args(argv)
    try:
        ep = load_victoria_park(args.path)
        print(f"Victoria Park: {ep.n_steps} steps, {ep.n_observations} sightings of "
              f"{len(np.unique(ep.obs_id))} landmarks")
        reference = run_variant(ep, {"kind": "smoothing", "covariances": "none"})
        ex = reference.extras
        print(f"reference: smoothing ({ex['solver']}), {ex['keyframes']} keyframes, "
              f"2 x error / dof = {2 * ex['graph_error_final'] / ex['graph_dof']:.2f}, "
              f"{reference.filter_wall_s:.1f} s\n")
        m = args.particles
        variants = [
            ("dead_reckoning", {"kind": "dead_reckoning"}),
            ("ekf_slam", {"kind": "ekf_slam"}),
            (f"fastslam1 M={m}", {"proposal": "fastslam1", "particles": m}),
            (f"fastslam2 M={m}", {"proposal": "fastslam2", "particles": m}),
        ]
        hidden = None
        if args.unknown:
            kw = ep.arrays()
            kw["obs_true_id"] = ep.obs_id.copy()
            kw["obs_id"] = np.full(ep.n_observations, -1)
            hidden = Episode(**kw, meta=ep.meta)
            variants += [
                ("ekf_slam unknown", {"kind": "ekf_slam", "association": "unknown"}),
                (f"fastslam2 M={m} unknown", {"proposal": "fastslam2", "particles": m,
                                              "association": "unknown"}),
            ]
        print(f"{'variant':26} {'seed':>4} {'mapped':>6} {'matched':>7} {'map rmse':>8} "
              f"{'map max':>8} {'path rmse':>9} {'wall s':>7}")
        for name, spec in variants:
            data = hidden if spec.get("association") == "unknown" else ep
            stochastic = spec.get("kind") is None
            spec = {**spec, "odometry_cov_scale": args.odometry_scale}
            for seed in range(args.seeds if stochastic else 1):
                c = compare_with_reference(run_variant(data, spec, seed), reference)
                print(f"{name:26} {seed:4d} {c['mapped']:6d} {c['matched']:7d} "
                      f"{c['map_rmse']:8.2f} {c['map_max']:8.2f} {c['path_rmse']:9.2f} "
                      f"{c['wall_s']:7.1f}", flush=True)
    except HybridSlamError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
