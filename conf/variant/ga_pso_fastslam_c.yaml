# The hybrid GA-PSO-FastSLAM with corrected (consistent) moves: same six steps as
# ga_pso_fastslam; the GA's children become centres of importance proposals (weighted by
# likelihood x motion prior / proposal), the PSO's results centres of Metropolis-Hastings moves
# after resampling (the only exact correction there). Chosen on tuning seeds 0-29 of the webmap
# (docs/results.md): GA importance vs metropolis and proposal_scale 1.0 vs 1.5 gave robot RMSEs
# within noise of each other; importance with scale 1.0 had the lowest median NEES.
# Defaults: testbed.app.config.VARIANT_SCHEMAS (FilterConfig, the stages' Options); only
# what differs is written here.
defaults:
  - particle_filter_schema
  - _self_

name: ga_pso_fastslam_c
stages:
- kind: ga
  generations: 2
  correction: importance
- kind: pso
  placement: after_resampling
  topology: particle
  agents: 4
  iterations: 3
  correction: metropolis
