# The kidnapped robot: moved 3 m, 2 m and turned 0.5 rad, once, 10 s into the run.
defaults: [none]
kidnap_at_s: 10.0
