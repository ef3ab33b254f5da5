# The default sensor reporting no landmark ids (obs_id = -1; the truth stays in obs_true_id).
# Pair it with a variant that has `association: unknown`, e.g. variant.association=unknown.
defaults:
  - default
  - _self_

association: unknown
