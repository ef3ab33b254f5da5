# OMPL planner informed_rrtstar; every other key as in rrtstar.yaml.
defaults:
  - rrtstar
  - _self_

planner: informed_rrtstar
