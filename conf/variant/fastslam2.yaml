# FastSLAM 2.0 (Montemerlo et al. 2003): the proposal is refined by the observed landmarks, so
# far fewer particles are needed than for 1.0.
# Defaults: testbed.app.config.VARIANT_SCHEMAS (FilterConfig, the stages' Options); only
# what differs is written here.
defaults:
  - particle_filter_schema
  - _self_

name: fastslam2
proposal: fastslam2
