# PSO-FastSLAM (after Lee, Park, Choi and Lee, IEEE SMC 2009): FastSLAM 1.0 whose motion-model
# samples are moved by a particle swarm towards high measurement likelihood before the
# landmark update and weighting. Faithful: swarm-best topology, no correction.
name: pso_fastslam
proposal: fastslam1
particles: 100
resampler: systematic
resample_policy: ess
resample_threshold: 0.75
map_estimate: weighted
association: known
odometry_cov_scale: 1.0
observation_cov_scale: 1.0
stages:
  - kind: pso
    placement: proposal
    topology: swarm
    iterations: 5
    inertia: 0.7298
    c1: 1.49618
    c2: 1.49618
    velocity_clamp: 1.0
    correction: none
