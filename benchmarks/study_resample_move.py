"""Fixed-lag resample-move against FastSLAM 1.0 at equal filter wall time (issue 11, first pass).

Kinematic webmap episodes (``hybridslam.synthetic`` with the landmarks and waypoints of
``conf/world/webmap.yaml``, at-waypoint 1 m, one loop; the noise is the filters' own model):

1. **tuning** on seeds ``--tuning`` (default 0-9): the plain resample-move (``fastslam1_rm``)
   over lag L, random-walk scale and triggers; then the GA/PSO-centred proposal scale of
   ``ga_pso_fastslam_rm`` with the chosen constants. Chosen: lowest mean truth pose RMSE among
   the settings with median pose NEES <= 10 (truth only; the reference is for held-out seeds);
2. **equal compute**: FastSLAM 1.0's particle count whose filter time matches each chosen
   variant's: the variants and FastSLAM 1.0 at 200-3200 particles run interleaved on three
   tuning seeds (so a shared machine's load hits all alike), then log-log interpolation;
3. **held-out** seeds ``--heldout`` (default 100-129): truth RMSE (pose, landmarks), median pose
   NEES, distinct ancestors L epochs back, acceptance, and the distance to a posterior
   reference, FastSLAM 1.0 with ``--ref-particles`` (10 000) on the same episode
   (``rmse_pose_ref_m``: RMSE of the pose-mean tracks; ``rmse_landmarks_ref_m``: of the
   landmark means, by id). Paired Wilcoxon p-values against FastSLAM 1.0 at equal time.

Progress goes to stderr, the markdown tables to stdout, every run's numbers to ``--out``.
``--phase tune`` stops after tuning (writing ``--tuning-json``), ``--phase heldout`` starts
from such a file; ``all`` does both::

    python benchmarks/study_resample_move.py --phase tune --tuning-json tuning.json
    python benchmarks/study_resample_move.py --phase heldout --tuning-json tuning.json \
        --heldout 100-114 --out study.json > tables.md
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from hybridslam.config import FilterConfig
from hybridslam.evaluation import evaluate
from hybridslam.runner import run_filter
from hybridslam.soft.lag import LagAncestors
from hybridslam.stats import paired_wilcoxon
from hybridslam.synthetic import simulate_episode
from testbed.app.config import variant_spec  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
STAGE = "hybridslam.soft.resample_move:ResampleMoveStage"


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def seeds(text):
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def episode(seed, loops):
    world = yaml.safe_load((ROOT / "conf" / "world" / "webmap.yaml").read_text())
    return simulate_episode(world["landmarks"], world["waypoints"], np.random.default_rng(seed),
                            loops=loops, at_waypoint=1.0)


def variant(name, **over):
    spec = variant_spec(name)
    stage_over = over.pop("stage", {})
    spec.update(over)
    if stage_over:
        spec["stages"] = [{**spec["stages"][0], **stage_over}]
    return spec


def run(ep, spec, seed, lag=4, ref=None):
    cfg = FilterConfig.from_mapping(spec)
    res = run_filter(ep, cfg, seed=seed, collect=[LagAncestors(lag)])
    m = evaluate(res, ep)
    keys = ("rmse_pose_m", "rmse_landmarks_m", "nees_pose_median", "filter_wall_s",
            f"lag{lag}_ancestors", "rm_lag_distinct", "rm_acceptance", "rm_fired_share",
            "rm_acceptance_walk", "rm_acceptance_ga_pso")
    out = {k: float(m[k]) for k in keys if k in m}
    out["particles"] = cfg.particles
    if ref is not None:
        d = res.pose_mean[:, :2] - ref["pose_mean"][:, :2]
        out["rmse_pose_ref_m"] = float(np.sqrt(np.mean(np.sum(d * d, axis=1))))
        common, a, b = np.intersect1d(res.landmark_ids, ref["landmark_ids"], return_indices=True)
        e = res.landmark_mean[a] - ref["landmark_mean"][b]
        out["rmse_landmarks_ref_m"] = float(np.sqrt(np.mean(np.sum(e * e, axis=1))))
    return out, res


def reference(ep, seed, n, cache: Path):
    path = cache / f"ref_webmap1_seed{seed}_M{n}.npz"
    if path.exists():
        with np.load(path) as z:
            return dict(z)
    t = time.perf_counter()
    res = run_filter(ep, FilterConfig(name="reference", particles=n), seed=10_000 + seed)
    ref = {"pose_mean": res.pose_mean, "landmark_ids": res.landmark_ids,
           "landmark_mean": res.landmark_mean}
    np.savez_compressed(path, **ref)
    log(f"  reference seed {seed}: {time.perf_counter() - t:.0f} s")
    return ref


def agg(rows, key, fn=np.mean):
    vals = [r[key] for r in rows if key in r]
    return float(fn(vals)) if vals else float("nan")


def tune(tuning, loops):
    log("== tuning: fastslam1_rm ==")
    grid = [{"lag": L, "walk_scale": s, "trigger": ["resampled"]}
            for L in (2, 4, 8) for s in (0.5, 1.0)]
    table = []

    def score(label, spec):
        rows = []
        for sd in tuning:
            rows.append(run(episode(sd, loops), spec, sd)[0])
        row = {"setting": label, "rmse_pose_m": agg(rows, "rmse_pose_m"),
               "nees_median": agg(rows, "nees_pose_median", np.median),
               "filter_wall_s": agg(rows, "filter_wall_s"),
               "acceptance": agg(rows, "rm_acceptance")}
        log(f"  {label}: {row}")
        table.append(row)
        return row

    def best(rows):
        ok = [r for r in rows if r["nees_median"] <= 10.0] or rows
        return min(ok, key=lambda r: r["rmse_pose_m"])

    def pick(pairs):
        chosen = best([r for _, r in pairs])
        return next(g for g, r in pairs if r is chosen)

    rows = [(g, score(f"rm {g}", variant("fastslam1_rm", stage=g))) for g in grid]
    g_best = pick(rows)
    for trig in (["resampled", "reobserved"], ["always"]):
        g = {**g_best, "trigger": trig}
        rows.append((g, score(f"rm {g}", variant("fastslam1_rm", stage=g))))
    chosen_rm = pick(rows)
    log("== tuning: ga_pso_fastslam_rm proposal_scale ==")
    ga_rows = []
    for s in (0.5, 1.0):
        g = {**chosen_rm, "proposal_scale": s}
        ga_rows.append((g, score(f"ga_pso {g}", variant("ga_pso_fastslam_rm", stage=g))))
    chosen_ga = pick(ga_rows)
    return chosen_rm, chosen_ga, table


def equal_time_particles(specs, tuning, loops):
    """FastSLAM 1.0 particle counts whose filter time matches each variant's (``specs``),
    from runs interleaved seed by seed."""
    log("== equal compute: interleaved timings ==")
    grid = [200, 400, 800, 1600, 3200]
    t_fs1 = {m: [] for m in grid}
    t_var = {k: [] for k in specs}
    for sd in tuning[:3]:
        ep = episode(sd, loops)
        for m in grid:
            t_fs1[m].append(run(ep, variant("fastslam1", particles=m), sd)[0]["filter_wall_s"])
            for k, spec in specs.items():
                if m == grid[len(grid) // 2]:  # the variants once per seed, mid-sequence
                    t_var[k].append(run(ep, spec, sd)[0]["filter_wall_s"])
        log(f"  seed {sd}: " + ", ".join(f"M={m}: {t_fs1[m][-1]:.2f}" for m in grid)
            + "; " + ", ".join(f"{k}: {t_var[k][-1]:.2f}" for k in specs))
    times = [float(np.mean(t_fs1[m])) for m in grid]
    lm, lt = np.log(grid), np.log(times)
    slope = (lm[-1] - lm[0]) / (lt[-1] - lt[0])
    out = {}
    for k, v in t_var.items():
        x = np.log(np.mean(v))
        # inside the grid interpolate, outside extrapolate along the end-to-end slope
        y = np.interp(x, lt, lm) if lt[0] <= x <= lt[-1] else lm[0] + slope * (x - lt[0])
        out[k] = int(round(np.exp(y) / 10) * 10)
    return out, {"fastslam1": dict(zip(grid, times, strict=True)),
                 "variants": {k: float(np.mean(v)) for k, v in t_var.items()}}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tuning", default="0-9")
    ap.add_argument("--heldout", default="100-129")
    ap.add_argument("--loops", type=int, default=1)
    ap.add_argument("--ref-particles", type=int, default=10_000)
    ap.add_argument("--cache", default="/tmp/rm_study_cache")
    ap.add_argument("--out", default="/tmp/rm_study.json")
    ap.add_argument("--phase", choices=("all", "tune", "heldout"), default="all")
    ap.add_argument("--tuning-json", default="/tmp/rm_tuning.json")
    args = ap.parse_args()
    cache = Path(args.cache)
    cache.mkdir(parents=True, exist_ok=True)
    tuning, heldout = seeds(args.tuning), seeds(args.heldout)
    t0 = time.perf_counter()
    if args.phase in ("all", "tune"):
        chosen_rm, chosen_ga, tuning_table = tune(tuning, args.loops)
        json.dump({"args": vars(args), "chosen_rm": chosen_rm, "chosen_ga_pso": chosen_ga,
                   "tuning": tuning_table}, open(args.tuning_json, "w"), indent=1)
        if args.phase == "tune":
            return
    else:
        tuned = json.load(open(args.tuning_json))
        chosen_rm, chosen_ga = tuned["chosen_rm"], tuned["chosen_ga_pso"]
        tuning_table = tuned["tuning"]
    log(f"chosen rm: {chosen_rm}; chosen ga_pso: {chosen_ga}")
    specs = {
        "fastslam1_rm": variant("fastslam1_rm", stage=chosen_rm),
        "fastslam1_rm_is": variant("fastslam1_rm_is", stage=chosen_rm),
        "ga_pso_fastslam_rm": variant("ga_pso_fastslam_rm", stage=chosen_ga),
    }
    m_eq, timings = equal_time_particles(specs, tuning, args.loops)
    log(f"equal-time FastSLAM 1.0 particles: {m_eq}")
    specs["fastslam1"] = variant("fastslam1")
    for k in list(m_eq):
        specs[f"fastslam1_eq_{k}"] = variant("fastslam1", particles=m_eq[k])
    lag = chosen_rm["lag"]
    rows = {k: [] for k in specs}
    for sd in heldout:
        log(f"== held-out seed {sd} ({time.perf_counter() - t0:.0f} s) ==")
        ep = episode(sd, args.loops)
        ref = reference(ep, sd, args.ref_particles, cache)
        for name, spec in specs.items():
            rows[name].append(run(ep, spec, sd, lag=lag, ref=ref)[0])
        log("  " + ", ".join(f"{k}: {rows[k][-1]['rmse_pose_ref_m']:.2f}" for k in specs))
    json.dump({"args": vars(args), "chosen_rm": chosen_rm, "chosen_ga_pso": chosen_ga,
               "tuning": tuning_table, "timings": timings, "equal_time": m_eq,
               "heldout": rows}, open(args.out, "w"), indent=1)
    report(tuning_table, chosen_rm, chosen_ga, m_eq, rows, lag)


def report(tuning_table, chosen_rm, chosen_ga, m_eq, rows, lag):
    print("### Tuning (seeds 0-9, means; NEES: median)\n")
    print("| setting | pose RMSE [m] | median NEES | acceptance | filter time [s] |")
    print("|---|---|---|---|---|")
    for r in tuning_table:
        print(f"| {r['setting']} | {r['rmse_pose_m']:.2f} | {r['nees_median']:.1f} | "
              f"{r['acceptance']:.2f} | {r['filter_wall_s']:.2f} |")
    print(f"\nChosen: fastslam1_rm {chosen_rm}; ga_pso_fastslam_rm {chosen_ga}; "
          f"FastSLAM 1.0 at equal time: {m_eq}\n")
    anc = f"lag{lag}_ancestors"
    print("### Held-out seeds (mean; NEES: median of the per-run medians)\n")
    print("| variant | M | filter time [s] | pose RMSE [m] | landmark RMSE [m] | median NEES "
          f"| pose to ref [m] | landmarks to ref [m] | ancestors {lag} back | distinct poses "
          f"{lag} back | acceptance |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, rs in rows.items():
        dist = agg(rs, "rm_lag_distinct")
        print(f"| {name} | {rs[0]['particles']} | {agg(rs, 'filter_wall_s'):.2f} | "
              f"{agg(rs, 'rmse_pose_m'):.2f} | {agg(rs, 'rmse_landmarks_m'):.2f} | "
              f"{agg(rs, 'nees_pose_median', np.median):.1f} | "
              f"{agg(rs, 'rmse_pose_ref_m'):.2f} | {agg(rs, 'rmse_landmarks_ref_m'):.2f} | "
              f"{agg(rs, anc):.2f} | {agg(rs, anc) if np.isnan(dist) else dist:.2f} | "
              f"{agg(rs, 'rm_acceptance'):.2f} |")
    print("\n### Paired Wilcoxon p (held-out), variant vs FastSLAM 1.0 at its equal time\n")
    print("| variant | baseline | metric | variant better on | p |")
    print("|---|---|---|---|---|")
    for name in ("fastslam1_rm", "fastslam1_rm_is", "ga_pso_fastslam_rm"):
        base = f"fastslam1_eq_{name}"
        for key in ("rmse_pose_ref_m", "rmse_landmarks_ref_m", "rmse_pose_m"):
            a = np.array([r[key] for r in rows[name]])
            b = np.array([r[key] for r in rows[base]])
            print(f"| {name} | {base} | {key} | {int(np.sum(a < b))}/{len(a)} | "
                  f"{paired_wilcoxon(b, a):.3g} |")


if __name__ == "__main__":
    main()
