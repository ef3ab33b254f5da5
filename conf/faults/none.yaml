# No injected faults (the default: every rate and share of testbed.sim.faults.FaultConfig is 0).
# The other files in this group switch faults on; every key, its unit and its default are in
# testbed/sim/faults.py and the generated defaults table of docs/app.md. Example:
#   hybridslam-run faults=clutter faults.clutter_per_scan=5
