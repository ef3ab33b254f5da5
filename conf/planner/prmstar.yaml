# OMPL planner prmstar; every other key as in rrtstar.yaml.
planner: prmstar
