# @package _global_
# hybridslam-run +experiment=showcase: the default two-loop webmap run with everything that
# shows it: the animation (GIF, or MP4 with ffmpeg) and the Rerun recording (needs the [viz]
# extra: pip install ".[viz]"). Combine with variant=NAME (the default, the faithful
# GA-PSO-FastSLAM, shows the GA/PSO moves).
plots:
  figures: true
  animation: true
  fps: 10.0
  duration_s: 30.0
record:
  rerun: true
