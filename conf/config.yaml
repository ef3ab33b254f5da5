# hybridslam-run: simulate a world with the pybullet robot (or replay an episode) and run one
# SLAM variant over it. Types come from the `app_schema` structured config
# (testbed/app_config.py); ranges are checked when the run starts. See docs/app.md.
defaults:
  - app_schema
  - world: webmap
  - robot: default
  - sensor: default
  - noise: default
  - sim: default
  - variant: ga_pso_fastslam
  - dataset: none
  - _self_

# Root of the simulation's noise streams; also the filter's seed.
seed: 0
# Path of an episode (.npz) to replay instead of simulating (world, robot, sensor and sim are
# then unused). The estimator assumes the episode's recorded noise unless `noise` is overridden
# on the command line.
episode: null
# Progress bar on stderr: null = only when stderr is a terminal.
progress: null
# Write map.png and errors.png.
plots: true
# record.weights=true: save every epoch's log weights before and after each GA/PSO stage
# (weights.npz) and plot how the stages changed them (weights.png).
record:
  weights: false
# The filter's seed; null = seed. Several filter seeds on one episode measure the filter's own
# Monte Carlo spread (the report averages them within an episode).
filter_seed: null
# Record once, replay many (testbed/app/cache.py): store each simulated episode under cache_dir
# by its episode_key and load it in every later run of that key. Never for a closed loop.
cache: false
cache_dir: null         # null = $HYBRIDSLAM_CACHE_DIR or the user cache dir (~/.cache/hybridslam)
# The posterior reference (docs/metrics.md): FastSLAM 1.0 with reference_particles particles,
# run once per episode (cached with cache=true); adds rmse_pose_ref_m, rmse_landmarks_ref_m.
reference: false
reference_particles: 10000
reference_seed: 0

# Waypoint follower (testbed/controller.py).
controller:
  speed: 3.0            # [m/s]
  at_waypoint: 1.0      # [m]
  heading_gain: 2.0     # [1/s]
  max_turn_rate: 0.5    # [rad/s]
  max_accel: 1.0        # [m/s^2]
  max_turn_accel: 2.0   # [rad/s^2]

hydra:
  run:
    # microseconds, so that two runs started in the same second never share a directory
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
    subdir: ${hydra.job.num}
  job:
    name: hybridslam-run
    chdir: false
  help:
    app_name: hybridslam-run
    header: |
      hybridslam-run: simulate a world with the pybullet robot (or replay a recorded episode)
      and run one SLAM variant over it; results go to the Hydra output directory.
      Examples: world=simple variant=fastslam2 variant.particles=20 seed=3
                episode=outputs/DATE/TIME/episode.npz     sim.steer_by=estimate
                -m seed=0,1,2                             (docs/app.md has the rest)
