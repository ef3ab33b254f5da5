# OMPL planner prmstar; every other key as in rrtstar.yaml.
defaults:
  - rrtstar
  - _self_

planner: prmstar
