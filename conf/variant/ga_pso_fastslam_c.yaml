# The hybrid GA-PSO-FastSLAM with corrected (consistent) moves: same six steps as
# ga_pso_fastslam; the GA's children become centres of importance proposals (weighted by
# likelihood x motion prior / proposal), the PSO's results centres of Metropolis-Hastings moves
# after resampling (the only exact correction there). Chosen on tuning seeds 0-29 of the webmap
# (docs/results.md): GA importance vs metropolis and proposal_scale 1.0 vs 1.5 gave robot RMSEs
# within noise of each other; importance with scale 1.0 had the lowest median NEES.
name: ga_pso_fastslam_c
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
    generations: 2
    population_share: 0.5
    elite_share: 0.0
    tournament_size: 2
    crossover_rate: 0.9
    blend_min: 0.0
    blend_max: 1.0
    mutation_rate: 0.5
    mutation_scale: 0.5
    correction: importance
    fitness: posterior
    proposal_scale: 1.0
  - kind: pso
    placement: after_resampling
    topology: particle
    agents: 4
    iterations: 3
    inertia: 0.7298
    c1: 1.49618
    c2: 1.49618
    velocity_clamp: 1.0
    correction: metropolis
    fitness: posterior
    proposal_scale: 1.0
