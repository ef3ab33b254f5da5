# Clutter: on average 2 false detections per scan, uniform over range and field of view.
defaults: [none]
clutter_per_scan: 2.0
