# OMPL planner rrtconnect; every other key as in rrtstar.yaml.
defaults:
  - rrtstar
  - _self_

planner: rrtconnect
