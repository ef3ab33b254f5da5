# The hybrid GA-PSO-FastSLAM, faithful: per epoch 1. motion-model sample, 2. landmark EKFs,
# 3. importance weights, 4. GA on the weights, 5. resampling, 6. PSO on the pose estimates.
# No correction: each observation is counted more than once (docs/algorithms.md).
name: ga_pso_fastslam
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
  - kind: ga
    generations: 3
    population_share: 0.5
    elite_share: 0.1
    tournament_size: 2
    crossover_rate: 0.9
    blend_min: 0.0
    blend_max: 1.0
    mutation_rate: 0.5
    mutation_scale: 0.5
    correction: none
  - kind: pso
    placement: after_resampling
    topology: swarm
    iterations: 5
    inertia: 0.7298
    c1: 1.49618
    c2: 1.49618
    velocity_clamp: 1.0
    correction: none
