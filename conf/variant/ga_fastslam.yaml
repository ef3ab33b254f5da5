# GA-FastSLAM (after Xia and Yang 2011): FastSLAM 1.0 whose weakest particles are evolved by a
# genetic algorithm after the importance weights, fitness the log importance weight.
# Faithful: no correction (observations are counted twice, see docs/algorithms.md).
name: ga_fastslam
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
