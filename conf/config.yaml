# hybridslam-run: simulate a world with the pybullet robot (or replay an episode) and run one
# SLAM variant over it. Types come from the `app_schema` structured config
# (testbed/app/config.py); ranges are checked when the run starts. See docs/app.md.
defaults:
  - app_schema
  - world: webmap
  - robot: default
  - sensor: default
  - noise: default
  - sim: default
  - controller: default
  - variant: ga_pso_fastslam
  - dataset: none
  - faults: none
  - task: waypoints
  - planner: rrtstar
  - _self_

# The top-level keys (defaults in testbed.app.config.AppConfig, listed in docs/app.md):
#   seed      root of the simulation's noise streams; also the filter's seed
#   episode   path of an episode (.npz) to replay instead of simulating (world, robot, sensor
#             and sim are then unused); the estimator assumes the episode's recorded noise
#             unless `noise` is overridden on the command line
#   progress  progress bar on stderr: null = only when stderr is a terminal
#   compile_ahead  on a fresh install, compile the filter's kernels in a second process while
#             the physics runs (hybridslam/warmup.py); nothing starts once they are cached
#   plots     write map.png and errors.png
#   record.weights  save every epoch's log weights before and after each GA/PSO stage
#             (weights.npz) and plot how the stages changed them (weights.png)
#   filter_seed  the filter's seed; null = seed (several filter seeds on one episode measure
#             the filter's own Monte Carlo spread; the report averages them within an episode)
#   cache, cache_dir  record once, replay many (testbed/app/cache.py): each simulated episode
#             is stored by its episode_key and loaded by every later run of that key (never
#             for a closed loop); cache_dir null = $HYBRIDSLAM_CACHE_DIR or the user cache dir
#   reference, reference_particles, reference_seed, reference_runs  the posterior reference
#             (docs/metrics.md): FastSLAM 1.0 with many particles, per episode; adds
#             rmse_pose_ref_m and rmse_landmarks_ref_m. reference_runs R >= 2 pools R runs
#             (seeds reference_seed ...) and adds the reference's own Monte Carlo error
#             (reference_mc_pose_m) and the distances with it removed (rmse_pose_post_m)

hydra:
  callbacks:
    # refuse a sweep into a finished sweep's folder before Hydra rewrites its record
    sweep_guard:
      _target_: testbed.app.sweep_guard.SweepGuard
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
