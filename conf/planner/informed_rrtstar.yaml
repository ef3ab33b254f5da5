# OMPL planner informed_rrtstar; every other key as in rrtstar.yaml.
planner: informed_rrtstar
