# PSO-FastSLAM (after Lee, Park, Choi and Lee, IEEE SMC 2009): FastSLAM 1.0 whose motion-model
# samples are moved by a particle swarm towards high measurement likelihood before the
# landmark update and weighting. Faithful: swarm-best topology, no correction.
# Defaults: testbed.app.config.VARIANT_SCHEMAS (FilterConfig, the stages' Options); only
# what differs is written here.
defaults:
  - particle_filter_schema
  - _self_

name: pso_fastslam
stages:
- kind: pso
