# @package _global_
# The comparison study on kinematic episodes (sim.engine=kinematic, testbed/app/kinematic.py):
# the variants of `comparison` on the held-out webmap seeds 100-129, one loop, one filter seed,
# with the episode cache and the posterior reference. The noise is exactly the filters' model.
#   hybridslam-run -m +experiment=comparison_kinematic hydra/launcher=joblib
#   hybridslam-report multirun/comparison_kinematic/DATE/TIME
# 8 variants x 30 seeds = 240 jobs; the first 30 (FastSLAM 1.0) generate the episodes and
# their references, every later job replays them from the cache.
# controller.max_turn_rate is the 20 deg/s of the earlier kinematic tables (docs/results.md,
# Protocol); with it the episodes are those of the retired benchmarks/evaluate_variants.py
# (path and readings bit for bit, odometry noise to 1e-15: tests/test_kinematic_source.py).
cache: true
reference: true
plots: false
progress: false
filter_seed: 0
world:
  loops: 1
sim:
  engine: kinematic
controller:
  max_turn_rate: 0.3490658503988659
hydra:
  sweep:
    dir: multirun/comparison_kinematic/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweeper:
    params:
      seed: range(100,130)
      variant: fastslam1,fastslam2,ga_fastslam,pso_fastslam,ga_pso_fastslam,ga_pso_fastslam_c,dead_reckoning,ekf_slam
