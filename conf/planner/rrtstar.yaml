# OMPL planner of task=navigate (testbed/nav/planner.py). Deterministic for a seed: the budget is
# `iterations` (planner samples), not time; time_limit_s is an optional wall-clock cap that
# makes runs irreproducible when it binds.
# RRT* (the default planner). Every key, its unit and its default: testbed.nav.planner.PlannerConfig
# and the generated defaults table of docs/app.md.
