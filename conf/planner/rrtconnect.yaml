# OMPL planner rrtconnect; every other key as in rrtstar.yaml.
planner: rrtconnect
