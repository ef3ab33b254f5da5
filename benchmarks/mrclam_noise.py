"""Measure the MRCLAM odometry and measurement noise against the Vicon ground truth.

Reproduces the figures of docs/datasets.md that chose the loader's defaults
(``hybridslam.datasets.mrclam.ODOMETRY_STD`` and ``OBSERVATION_STD``)::

    python benchmarks/mrclam_noise.py [DATASET_DIR] [--robots 1 2 3]

``DATASET_DIR`` defaults to ``$HYBRIDSLAM_MRCLAM`` or ``../shared/data/mrclam`` (a folder holding
``dataset6/``, or a dataset folder itself). Takes a few seconds per robot.

What it measures, per robot:

1. time lead of the commanded ``[v, omega]`` over the true velocities (the lag minimising the
   squared residual), true velocities being central differences of the truth over +-0.1 s;
2. gains ``true ~ g * command``: instantaneous (least squares at 50 Hz, lead removed) and
   integrated (distance and heading change over 5 s windows);
3. residual std of the raw command at 50 Hz;
4. dead reckoning (``hybridslam.models.motion``) from the true pose over horizons H: the RMS
   along-track and heading errors, and the per-step white-noise std that would give the same
   spread, ``rms / sqrt(sum dt^2)``
   (white noise of std s on v held for dt moves the pose by s*dt per step);
5. range and bearing residuals of the landmark measurements against the truth.
"""

from __future__ import annotations

import argparse
import math
import os
import sys

import numpy as np

from hybridslam.angles import wrap_angle
from hybridslam.datasets.mrclam import (
    interpolate_pose,
    load_mrclam,
    locate_dataset,
    read_raw,
)
from hybridslam.errors import HybridSlamError
from hybridslam.models.motion import unicycle_step

HORIZONS_S = (1.0, 2.0, 5.0, 10.0, 60.0)
RULE_HORIZONS_S = (1.0, 2.0, 5.0)  # the defaults cover the drift between landmark sightings
GRID_DT_S = 0.02


def truth_velocity(groundtruth, t, half_window_s=0.1):
    """True ``(v, omega)`` at times ``t`` (n,) from central differences [m/s, rad/s]."""
    a = interpolate_pose(groundtruth, t - half_window_s)
    b = interpolate_pose(groundtruth, t + half_window_s)
    mid = interpolate_pose(groundtruth, t)
    d = b[:, :2] - a[:, :2]
    v = (d[:, 0] * np.cos(mid[:, 2]) + d[:, 1] * np.sin(mid[:, 2])) / (2 * half_window_s)
    omega = wrap_angle(b[:, 2] - a[:, 2]) / (2 * half_window_s)
    return v, omega


def command_at(odometry, t):
    """The command in force at ``t`` (zero-order hold of the odometry rows) [m/s, rad/s]."""
    i = np.clip(np.searchsorted(odometry[:, 0], t, side="right") - 1, 0, None)
    return odometry[i, 1], odometry[i, 2]


def velocity_facts(raw):
    gt, odo = raw.groundtruth, raw.odometry
    t0, t1 = max(gt[0, 0], odo[0, 0]) + 1.0, min(gt[-1, 0], odo[-1, 0]) - 1.0
    grid = np.arange(t0, t1, GRID_DT_S)
    v, w = truth_velocity(gt, grid)
    lags = np.arange(0.0, 0.401, 0.01)
    mse = np.array(
        [
            [np.mean((v - cv) ** 2), np.mean((w - cw) ** 2)]
            for cv, cw in (command_at(odo, grid - lag) for lag in lags)
        ]
    )
    lead_v, lead_w = lags[np.argmin(mse[:, 0])], lags[np.argmin(mse[:, 1])]
    cv, cw = command_at(odo, grid - 0.18)
    gain_v, gain_w = np.sum(v * cv) / np.sum(cv * cv), np.sum(w * cw) / np.sum(cw * cw)
    rv, rw = command_at(odo, grid)
    return {
        "lead_v_s": lead_v,
        "lead_w_s": lead_w,
        "inst_gain_v": gain_v,
        "inst_gain_w": gain_w,
        "resid_std_v": np.std(v - rv),
        "resid_std_w": np.std(w - rw),
        "resid_mean_v": np.mean(v - rv),
        "resid_mean_w": np.mean(w - rw),
    }


def integrated_gains(ep, window_s=5.0):
    """Least-squares ``true ~ g * command`` of distance and heading change over windows."""
    t, tp = ep.control_t, ep.truth_pose
    k0 = np.searchsorted(t, np.arange(t[0], t[-1] - window_s, window_s))
    k1 = np.searchsorted(t, t[k0] + window_s)
    cmd = np.cumsum(ep.odometry * ep.control_dt[:, None], axis=0)
    cmd_v, cmd_w = (cmd[k1] - cmd[k0]).T
    step = np.diff(tp[:, :2], axis=0)
    mid = tp[:-1, 2] + wrap_angle(np.diff(tp[:, 2])) / 2
    along = np.concatenate([[0.0], np.cumsum(step[:, 0] * np.cos(mid) + step[:, 1] * np.sin(mid))])
    heading = np.unwrap(tp[:, 2])
    true_v, true_w = along[k1] - along[k0], heading[k1] - heading[k0]
    return np.sum(true_v * cmd_v) / np.sum(cmd_v**2), np.sum(true_w * cmd_w) / np.sum(cmd_w**2)


def drift(ep, horizon_s):
    """Dead reckoning (the project's unicycle model) from the truth over windows of
    ``horizon_s``, spaced ``horizon_s / 2`` (at least 1 s).

    Returns RMS position, along-track and heading errors [m, m, rad] and the equivalent per-step
    white std of v and omega [m/s, rad/s].
    """
    t, tp, K = ep.control_t, ep.truth_pose, ep.n_steps
    k0 = np.searchsorted(t, np.arange(t[0], t[-1] - horizon_s, max(horizon_s / 2, 1.0)))
    k1 = np.searchsorted(t, t[k0] + horizon_s)
    poses, sum_dt2 = tp[k0].copy(), np.zeros(len(k0))
    for j in range(1, int((k1 - k0).max()) + 1):
        k = np.minimum(k0 + j, K - 1)
        dt = np.where(k0 + j <= k1, ep.control_dt[k], 0.0)
        poses = unicycle_step(poses, ep.odometry[k, 0], ep.odometry[k, 1], dt)
        sum_dt2 += dt**2
    err = tp[k1, :2] - poses[:, :2]
    th = tp[k1, 2]
    along = err[:, 0] * np.cos(th) + err[:, 1] * np.sin(th)
    heading = wrap_angle(tp[k1, 2] - poses[:, 2])

    def rms(x):
        return float(np.sqrt(np.mean(x**2)))

    scale = math.sqrt(float(np.mean(sum_dt2)))
    return rms(np.hypot(*err.T)), rms(along), rms(heading), rms(along) / scale, rms(heading) / scale


def measurement_residuals(raw, clock_shift_s=0.0):
    """Range and bearing residuals [m, rad] and the expected range [m] of landmark sightings,
    the truth taken at the measurement time plus ``clock_shift_s`` [s]."""
    gt, m = raw.groundtruth, raw.measurement.copy()
    m[:, 0] += clock_shift_s
    subject = np.array([raw.barcode_to_subject.get(int(b), -1) for b in m[:, 1]], np.int64)
    # a margin of 0.2 s keeps the same rows for every clock shift tried
    inside = (m[:, 0] >= gt[0, 0] + 0.2) & (m[:, 0] <= gt[-1, 0] - 0.2)
    keep = np.isin(subject, raw.landmark_ids) & inside
    m, subject = m[keep], subject[keep]
    pose = interpolate_pose(gt, m[:, 0])
    d = raw.landmarks[np.searchsorted(raw.landmark_ids, subject)] - pose[:, :2]
    expected_range = np.hypot(d[:, 0], d[:, 1])
    dr = m[:, 2] - expected_range
    db = wrap_angle(m[:, 3] - wrap_angle(np.arctan2(d[:, 1], d[:, 0]) - pose[:, 2]))
    return dr, db, expected_range


def central_std(x):
    """Std-dev of a normal with the same central 95 % interval (robust to a few outliers)."""
    lo, hi = np.percentile(x, [2.5, 97.5])
    return (hi - lo) / (2 * 1.96)


def mad_std(x):
    return 1.4826 * np.median(np.abs(x - np.median(x)))


def round_up(x, step):
    return math.ceil(x / step - 1e-9) * step


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = os.environ.get("HYBRIDSLAM_MRCLAM") or os.path.normpath(
        os.path.join(
            os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "data", "mrclam"
        )
    )
    parser.add_argument("dataset_dir", nargs="?", default=default)
    parser.add_argument("--dataset", type=int, default=6, help="N of datasetN under the folder")
    parser.add_argument("--robots", type=int, nargs="+", default=[1, 2, 3])
    args = parser.parse_args(argv)
    folder = locate_dataset(args.dataset_dir, args.dataset)
    print(f"MRCLAM noise against ground truth, {folder}\n")

    eq_v, eq_w, res_r, res_b = [], [], [], []
    for robot in args.robots:
        raw = read_raw(folder, robot)
        ep, report = load_mrclam(folder, robot)
        f = velocity_facts(raw)
        gv5, gw5 = integrated_gains(ep)
        ep_fix, _ = load_mrclam(folder, robot, time_shift_s=0.18, gain_correction=(gv5, gw5))
        ep_inst, _ = load_mrclam(
            folder, robot, time_shift_s=0.18, gain_correction=(f["inst_gain_v"], f["inst_gain_w"])
        )
        dt = np.diff(raw.odometry[:, 0])
        print(
            f"robot {robot}: {report.n_steps} steps over {report.span_s:.1f} s, mean dt "
            f"{dt.mean() * 1e3:.1f} ms, max {dt.max():.3f} s, {int(np.sum(dt == 0))} "
            f"zero-length; truth cut {report.truth_cut_end_s:.1f} s at the end"
        )
        print(f"  command lead over truth: v {f['lead_v_s']:.2f} s, omega {f['lead_w_s']:.2f} s")
        print(
            f"  gains true/command: instantaneous v {f['inst_gain_v']:.3f} omega "
            f"{f['inst_gain_w']:.3f}; over 5 s v {gv5:.3f} omega {gw5:.3f}"
        )
        print(
            f"  raw residual at 50 Hz: v std {f['resid_std_v']:.4f} m/s (mean "
            f"{f['resid_mean_v']:+.4f}), omega std {f['resid_std_w']:.4f} rad/s (mean "
            f"{f['resid_mean_w']:+.4f})"
        )
        print(
            "  horizon | rms pos [m] | rms along [m] | rms heading [rad] | white std v [m/s]"
            " omega [rad/s] | same, lead+gains corrected"
        )
        for h in HORIZONS_S:
            pos, along, head, sv, sw = drift(ep, h)
            *_, sv_fix, sw_fix = drift(ep_fix, h)
            if h in RULE_HORIZONS_S:
                eq_v.append(sv)
                eq_w.append(sw)
            print(
                f"  {h:5.0f} s | {pos:11.3f} | {along:13.3f} | {head:17.3f} | {sv:17.3f} "
                f"{sw:13.3f} | {sv_fix:.3f} {sw_fix:.3f}"
            )
        raw5, inst5, raw10, inst10 = (drift(e, h)[2] for h in (5.0, 10.0) for e in (ep, ep_inst))
        print(
            f"  rms heading at 5 s / 10 s: raw {raw5:.3f} / {raw10:.3f} rad, with the 50 Hz gains "
            f"{inst5:.3f} / {inst10:.3f} rad"
        )
        dr, db, rng = measurement_residuals(raw)
        res_r.append(dr)
        res_b.append(db)
        print(
            f"  measurements: {len(dr)} of landmarks; range residual mean {dr.mean():+.3f} std "
            f"{dr.std():.3f} MAD-std {mad_std(dr):.3f} m; bearing mean {db.mean():+.4f} std "
            f"{db.std():.4f} MAD-std {mad_std(db):.4f} rad"
        )
        for lo, hi in ((0, 2), (2, 4), (4, 10)):
            s = (rng >= lo) & (rng < hi)
            print(
                f"    range {lo}-{hi} m: n {int(s.sum())}, residual mean {dr[s].mean():+.3f} "
                f"std {dr[s].std():.3f} m"
            )
        shifts = (-0.1, -0.05, 0.0, 0.05, 0.1)
        by_shift = [mad_std(measurement_residuals(raw, c)[1]) for c in shifts]
        print(
            "    bearing MAD-std with the truth clock shifted by "
            + ", ".join(f"{c:+.2f} s: {b:.4f}" for c, b in zip(shifts, by_shift, strict=True))
        )
        sighted = np.unique(ep.control_t[ep.obs_step])
        gaps = np.diff(sighted)
        print(
            f"    gaps between landmark sightings: median {np.median(gaps):.2f} s, 99 % "
            f"{np.percentile(gaps, 99):.2f} s, max {gaps.max():.1f} s"
        )
        print()

    dr, db = np.concatenate(res_r), np.concatenate(res_b)
    print(
        f"rule, odometry: largest white std over robots {args.robots} and horizons "
        f"{RULE_HORIZONS_S} s: v {max(eq_v):.3f} m/s, omega {max(eq_w):.3f} rad/s -> "
        f"odometry_std ({round_up(max(eq_v), 0.05):.2f}, {round_up(max(eq_w), 0.05):.2f})"
    )
    print(
        f"rule, measurements: pooled central-95% std: range {central_std(dr):.3f} m, bearing "
        f"{central_std(db):.4f} rad (plain std {dr.std():.3f}, {db.std():.4f}) -> "
        f"observation_std ({round_up(central_std(dr), 0.05):.2f}, "
        f"{round_up(central_std(db), 0.01):.2f}); {100 * np.mean(np.abs(db) > 0.1):.2f} % of "
        f"bearing residuals beyond 0.1 rad"
    )
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except HybridSlamError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
