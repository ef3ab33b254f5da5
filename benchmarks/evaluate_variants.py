"""Held-out evaluation of the FastSLAM variants on the webmap, paired over the same episodes.

Episodes come from the *kinematic* synthetic generator (:func:`hybridslam.synthetic.
simulate_episode`) on the landmarks and waypoints of ``conf/world/webmap.yaml`` (Bailey and
Nieto's example_webmap), with the reference simulator's settings (3 m/s, 20 deg/s turns,
at-waypoint 1 m, 30 m range, 180 deg field of view, observations every 8 steps of 25 ms, noise
0.3 m/s, 3 deg/s, 0.1 m, 1 deg). Episode ``s`` is drawn from ``SeedSequence(s)``'s first child,
its filters from the second, so every variant sees the same episodes and the same filter seed.

Protocol (docs/results.md): constants were chosen on tuning seeds 0-29 (``--tune``), and the
table is reported on held-out seeds 100-129. FastSLAM 1.0 at equal compute gets as many
particles as give it the filter wall time of each ``--equal-compute-to`` variant (a line fitted
through FastSLAM 1.0's times at 100-1600 particles on tuning seed 0, measured one run at a time).

    python benchmarks/evaluate_variants.py --seeds 100-129 --loops 1 --jobs 2 \\
        --json results.json --markdown table.md
    python benchmarks/evaluate_variants.py --tune --seeds 0-29 --loops 1 --jobs 2
"""

from __future__ import annotations

import argparse
import copy
import json
import multiprocessing as mp
import sys
import time
from functools import lru_cache
from pathlib import Path

import numpy as np
import yaml

from hybridslam.errors import HybridSlamError
from hybridslam.evaluation import evaluate
from hybridslam.stats import mean_margin, paired_wilcoxon, percentage_error
from hybridslam.synthetic import simulate_episode
from hybridslam.variants import run_variant

ROOT = Path(__file__).resolve().parents[1]
VARIANTS = ROOT / "conf" / "variant"
WEBMAP = ROOT / "conf" / "world" / "webmap.yaml"
BASELINE = "fastslam1"
DEFAULT_VARIANTS = [
    "dead_reckoning", "fastslam1", "fastslam2", "ga_fastslam", "pso_fastslam",
    "pso_fastslam_after_resampling", "ga_pso_fastslam", "ga_pso_fastslam_c",
]


# --- variants -------------------------------------------------------------------------------
def _load(name):
    from testbed.app.sources import variant_spec as composed

    return composed(name)


def _derived(name):
    """Variants that are a named file with one change, for comparisons the table needs."""
    if name == "dead_reckoning":
        return {"name": name, "kind": "dead_reckoning"}
    if name == "pso_fastslam_after_resampling":
        spec = _load("pso_fastslam")
        spec["stages"][0]["placement"] = "after_resampling"
        spec["name"] = name
        return spec
    return None


def variant_spec(name, particles):
    """The mapping of a variant (a conf/variant name, a derived name or a yaml path)."""
    spec = _derived(name)
    if spec is None:
        path = Path(name)
        spec = yaml.safe_load(path.read_text()) if path.suffix == ".yaml" else _load(name)
    if spec.get("kind", "particle_filter") == "particle_filter" and particles is not None:
        spec["particles"] = int(particles)
    return spec


def tuning_candidates():
    """The corrected hybrid's candidates tried on the tuning seeds (docs/results.md)."""
    base = _load("ga_pso_fastslam_c")
    out = []
    for ga_corr in ("importance", "metropolis"):
        for scale in (1.0, 1.5):
            spec = copy.deepcopy(base)
            spec["stages"][0]["correction"] = ga_corr
            for stage in spec["stages"]:
                stage["proposal_scale"] = scale
            spec["name"] = f"c_ga-{ga_corr}_scale-{scale}"
            out.append(spec)
    return out


# --- runs -----------------------------------------------------------------------------------
@lru_cache(maxsize=4)
def episode_for(seed, loops):
    with open(WEBMAP) as fh:
        world = yaml.safe_load(fh)
    ep_seq, _ = np.random.SeedSequence(seed).spawn(2)
    return simulate_episode(
        world["landmarks"], world["waypoints"], np.random.default_rng(ep_seq),
        loops=loops, at_waypoint=1.0,
    )


def filter_seed(seed):
    _, f_seq = np.random.SeedSequence(seed).spawn(2)
    return int(f_seq.generate_state(1)[0])


def run_one(task):
    """One (variant spec, episode seed, loops) -> a flat metrics dict."""
    spec, seed, loops = task
    ep = episode_for(seed, loops)
    res = run_variant(ep, spec, filter_seed(seed))
    row = evaluate(res, ep)
    row["episode_seed"] = seed
    row["ancestors_mean"] = float(np.mean(res.ancestors)) if len(res.ancestors) else None
    return row


def run_all(specs, seeds, loops, jobs):
    tasks = [(spec, s, loops) for s in seeds for spec in specs]
    if jobs > 1:
        with mp.get_context("fork").Pool(jobs) as pool:
            rows = pool.map(run_one, tasks, chunksize=1)
    else:
        rows = [run_one(t) for t in tasks]
    by = {}
    for spec, row in zip([t[0] for t in tasks], rows, strict=True):
        by.setdefault(spec["name"], []).append(row)
    return by


def equal_compute_particles(target_spec, loops, seed=0, grid=(100, 400, 800, 1600)):
    """Particles for FastSLAM 1.0 to spend the filter time of ``target_spec`` (one episode,
    sequential, a least-squares line ``t = a + b M`` through the grid)."""
    t_target = run_one((target_spec, seed, loops))["filter_wall_s"]
    times = [run_one((variant_spec(BASELINE, m), seed, loops))["filter_wall_s"] for m in grid]
    b, a = np.polyfit(grid, times, 1)
    m = int(round(max((t_target - a) / b, 1.0) / 10.0) * 10)
    return max(m, 10), t_target, dict(zip(grid, times, strict=True))


# --- summary --------------------------------------------------------------------------------
def _col(rows, key):
    return np.array([np.nan if r.get(key) is None else r[key] for r in rows], dtype=float)


def summarize(by, baseline=BASELINE):
    base = by[baseline]
    out = []
    for name, rows in by.items():
        row = {"variant": name, "particles": rows[0]["particles"], "runs": len(rows)}
        for key, short in (("rmse_pose_m", "robot"), ("rmse_landmarks_m", "landmarks")):
            x, b = _col(rows, key), _col(base, key)
            mean, margin = mean_margin(x)
            row[f"{short}_mean"], row[f"{short}_margin"] = mean, margin
            row[f"{short}_percent"] = percentage_error(np.mean(b), mean)
            row[f"{short}_p"] = float("nan") if name == baseline else paired_wilcoxon(b, x)
        row["nees_pose_median"] = float(np.nanmedian(_col(rows, "nees_pose_median")))
        row["nees_position_median"] = float(np.nanmedian(_col(rows, "nees_position_median")))
        row["ancestors_mean"] = float(np.nanmean(_col(rows, "ancestors_mean")))
        row["us_per_step"] = float(np.mean(_col(rows, "filter_us_per_step")))
        for key in rows[0]:
            if key.endswith("_acceptance"):
                row[key] = float(np.mean(_col(rows, key)))
        out.append(row)
    return out


def markdown(summary):
    head = ("| variant | M | robot RMSE [m] | vs FS1 | p | landmark RMSE [m] | vs FS1 | p "
            "| median NEES pose | median NEES pos. | ancestors | us/step |")
    lines = [head, "|" + "---|" * 12]

    def f(v, d=2):
        return "n/a" if v is None or not np.isfinite(v) else f"{v:.{d}f}"

    for r in summary:
        lines.append(
            f"| {r['variant']} | {r['particles']} "
            f"| {f(r['robot_mean'])} ± {f(r['robot_margin'])} | {f(r['robot_percent'], 1)} % "
            f"| {f(r['robot_p'], 3)} "
            f"| {f(r['landmarks_mean'])} ± {f(r['landmarks_margin'])} "
            f"| {f(r['landmarks_percent'], 1)} % | {f(r['landmarks_p'], 3)} "
            f"| {f(r['nees_pose_median'], 1)} | {f(r['nees_position_median'], 1)} "
            f"| {f(r['ancestors_mean'], 1)} | {f(r['us_per_step'], 0)} |"
        )
    return "\n".join(lines)


def parse_seeds(text):
    seeds = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        seeds.extend(range(int(lo), int(hi) + 1) if hi else [int(lo)])
    return seeds


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="100-129", help="episode seeds, e.g. 100-129 or 0,3,5")
    ap.add_argument("--particles", type=int, default=100)
    ap.add_argument("--variants", nargs="+", default=DEFAULT_VARIANTS)
    ap.add_argument("--loops", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--equal-compute-to", nargs="*", default=["ga_pso_fastslam",
                                                                "ga_pso_fastslam_c"],
                    help="add FastSLAM 1.0 with each of these variants' filter time")
    ap.add_argument("--tune", action="store_true", help="run the corrected hybrid's candidates")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--markdown", type=Path)
    args = ap.parse_args(argv)
    seeds = parse_seeds(args.seeds)
    t0 = time.perf_counter()
    specs = [variant_spec(v, args.particles) for v in args.variants]
    extra = {}
    if args.tune:
        specs = [variant_spec(BASELINE, args.particles)] + [
            {**c, "particles": args.particles} for c in tuning_candidates()
        ]
    else:
        for target in args.equal_compute_to:
            m_eq, t_target, times = equal_compute_particles(
                variant_spec(target, args.particles), args.loops
            )
            extra[f"equal_compute_{target}"] = {
                "particles": m_eq, "target_filter_s": t_target, "fastslam1_calibration_s": times}
            eq = variant_spec(BASELINE, m_eq)
            eq["name"] = f"fastslam1_equal_to_{target}"
            specs.append(eq)
    by = run_all(specs, seeds, args.loops, args.jobs)
    summary = summarize(by)
    table = markdown(summary)
    wall = time.perf_counter() - t0
    print(table)
    print(f"\n{len(seeds)} episodes, {args.loops} loop(s), {wall:.0f} s wall", extra or "")
    if args.json:
        args.json.write_text(json.dumps(
            {"argv": sys.argv, "seeds": seeds, "loops": args.loops, "wall_s": wall,
             **extra, "summary": summary, "runs": by}, indent=1, default=float))
    if args.markdown:
        args.markdown.write_text(table + "\n")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except HybridSlamError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
