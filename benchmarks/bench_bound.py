"""A lower bound for one FastSLAM step at M = 100 on the webmap, from this core's throughput.

Measures (one thread, best of ``--repeats``): dense FP64 matmul (peak arithmetic), elementwise
add on 1e6 doubles (streaming arithmetic), ``sin``/``arctan2``/``log``/``exp`` and
``standard_normal`` per element (numpy's SIMD loops), and copy bandwidth for an L2-sized and a
DRAM-sized block. It then prices the work a FastSLAM 1.0 control step needs, counted per particle
in ``WORK`` below, amortised with the webmap's rates (``--epoch-every`` control steps per epoch,
``--obs`` observations per epoch, ``--resample-every`` epochs per resample), with the arrays at
their full size and no per-call overhead at all: the time an ideal fused kernel would need.
``WORK2`` prices a FastSLAM 2.0 step the same way (no normals per step, the pose covariance
grown every step, a pose EKF per observation and one Gaussian draw per epoch). Rates are in CPU
time of the process (``time.process_time``), the unit of ``bench_cpu_ab.py``, so that a loaded
machine inflates neither more than the other::

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_bound.py
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

# per particle: (flops, transcendental calls by kind, normals drawn, bytes moved)
WORK = {
    # [v, w] + L e (6), midpoint unicycle (2 + 2 x 3), heading wrap (4); cos, sin; 2 normals
    "prediction (per step)": dict(flops=18, sin=2, normal=2, bytes=0),
    # weighted mean x, y (4), circular mean: w sin, w cos (4) then one atan2 per step (shared)
    "estimate (per step)": dict(flops=8, sin=2, bytes=0),
    # per observation: h, H (9), H S, S_z (20), S_z^-1, K (14), mu', S' (16), log N (10);
    # sqrt, atan2, log, 4 divisions counted as flops; gather + scatter of mu, S (2 x 48 bytes)
    "EKF update (per observation)": dict(flops=69, atan2=1, log=1, sin=0.5, bytes=96),
    # exp of the log weight, ESS (2), normalise (2), max (1)
    "weights (per epoch)": dict(flops=5, exp=1, bytes=0),
    # cumsum, systematic positions, search (log2 M ~ 7 compares); the copies: pose 24, log
    # weight and ancestor 16, the map's page table (4 pages x 8) read and written, and after
    # it the first write of each observed landmark copies its slot (1.4 x 49 bytes; pages
    # copy 16 slots, the bound counts the one that must move)
    "resampling (per resample)": dict(flops=10, bytes=2 * (24 + 16 + 32 + 1.4 * 49)),
}

# FastSLAM 2.0, per particle: the mean path (no noise: 14 flops, cos, sin) and the covariance
# P = G P G^T + V Q V^T (G is the identity plus one column: 2 x 12 flops; V Q V^T 30); the
# estimate adds the carried covariance (18 flops); per observation a pose EKF (Jacobians 12,
# H_m S H_m^T and H_x P H_x^T 40, the gain 30, mean 10, Joseph form 110) before the landmark EKF;
# per epoch two 3 x 3 Cholesky factors and log densities (40 flops, 3 sqrt, 6 log), 3 normals
WORK2 = {
    "prediction (per step)": dict(flops=14 + 24 + 30, sin=2, bytes=0),
    "estimate (per step)": dict(flops=8 + 18, sin=2, bytes=0),
    "EKF update (per observation)": dict(flops=69 + 200, atan2=2, log=1, sin=0.5, bytes=96),
    "weights (per epoch)": dict(flops=5 + 40, exp=1, log=6, normal=3, bytes=0),
    "resampling (per resample)": dict(flops=10, bytes=2 * (24 + 16 + 32 + 72 + 1.4 * 49)),
}


def best(f, repeats):
    t = np.inf
    for _ in range(repeats):
        t0 = time.process_time()
        f()
        t = min(t, time.process_time() - t0)
    return t


def machine(repeats: int = 5) -> dict:
    rng = np.random.default_rng(0)
    # elementwise rates on L1/L2-resident blocks (the filter's arrays are a few KB), each call
    # long enough (8192 elements) that the per-call overhead is a few percent
    n, calls = 8192, 100
    x = rng.uniform(-3, 3, n)
    y = rng.uniform(-3, 3, n)
    out = np.empty(n)
    A = rng.standard_normal((1000, 1000))
    rate = {"matmul_gflops": 2e9 / best(lambda: A @ A, repeats) / 1e9}
    def many(f):
        return lambda: [f() for _ in range(calls)]

    rate["add_gflops"] = n * calls / best(many(lambda: np.add(x, y, out=out)), repeats) / 1e9
    for name, f in {"sin": lambda: np.sin(x, out=out), "atan2": lambda: np.arctan2(y, x, out=out),
                    "log": lambda: np.log(np.abs(x), out=out), "exp": lambda: np.exp(x, out=out),
                    "normal": lambda: rng.standard_normal(n, out=out)}.items():
        rate[name + "_ns"] = 1e9 * best(many(f), repeats) / (n * calls)
    # 256 KB: L2. Source and destination 2 KB apart modulo 4 KB: two separate allocations can
    # land a multiple of 4 KB apart, where every load waits on the store before it (4K
    # aliasing) and the copy runs ten times slower
    buf = np.ones(2 * 32_768 + 256)
    small, small_out = buf[:32_768], buf[32_768 + 256:]
    rate["copy_l2_gbs"] = 2 * small.nbytes / best(lambda: [np.copyto(small_out, small)
                                                          for _ in range(100)], repeats) * 100 / 1e9
    big = np.ones(25_000_000)  # 200 MB: DRAM
    big_out = np.empty_like(big)
    rate["copy_dram_gbs"] = 2 * big.nbytes / best(lambda: np.copyto(big_out, big), 3) / 1e9
    return rate


def bound(rate, m, epoch_every, obs, resample_every, work=WORK):
    """Seconds per control step of each part, amortised (dict), from ``work``."""
    per = {"prediction (per step)": 1.0, "estimate (per step)": 1.0,
           "EKF update (per observation)": obs / epoch_every,
           "weights (per epoch)": 1.0 / epoch_every,
           "resampling (per resample)": 1.0 / (epoch_every * resample_every)}
    gflops = rate["add_gflops"] * 1e9
    out = {}
    for part, w in work.items():
        t = w.get("flops", 0) / gflops
        for fn in ("sin", "atan2", "log", "exp", "normal"):
            t += w.get(fn, 0) * rate[fn + "_ns"] * 1e-9
        t += w.get("bytes", 0) / (rate["copy_l2_gbs"] * 1e9)
        out[part] = m * t * per[part]
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--particles", type=int, default=100)
    ap.add_argument("--epoch-every", type=float, default=8894 / 847)
    ap.add_argument("--obs", type=float, default=1.4)
    ap.add_argument("--resample-every", type=float, default=847 / 365)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    rate = machine(args.repeats)
    print(f"this core (load average {os.getloadavg()[0]:.1f}):")
    for k, v in rate.items():
        print(f"  {k:16s} {v:8.2f}")
    for label, work in (("FastSLAM 1.0", WORK), ("FastSLAM 2.0", WORK2)):
        parts = bound(rate, args.particles, args.epoch_every, args.obs, args.resample_every,
                      work)
        print(f"\nlower bound, {label}, M = {args.particles}, an epoch every "
              f"{args.epoch_every:.1f} steps, {args.obs} observations per epoch, a resample "
              f"every {args.resample_every:.1f} epochs (CPU time):")
        for k, v in parts.items():
            print(f"  {k:32s} {1e6 * v:6.2f} us per control step")
        print(f"  {'total':32s} {1e6 * sum(parts.values()):6.2f} us per control step")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
