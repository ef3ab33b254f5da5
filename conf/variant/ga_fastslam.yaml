# GA-FastSLAM (after Xia and Yang 2011): FastSLAM 1.0 whose weakest particles are evolved by a
# genetic algorithm after the importance weights, fitness the log importance weight.
# Faithful: no correction (observations are counted twice, see docs/algorithms.md).
# Defaults: testbed.app.config.VARIANT_SCHEMAS (FilterConfig, the stages' Options); only
# what differs is written here.
defaults:
  - particle_filter_schema
  - _self_

name: ga_fastslam
stages:
- kind: ga
