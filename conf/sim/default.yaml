# Rates in Hz: physics_hz must be a multiple of control_hz (40 Hz = the reference's 0.025 s).
physics_hz: 240
control_hz: 40
max_duration_s: 1200.0   # [s] simulated-time cap (webmap's two loops take about 450 s)
settle_s: 0.5            # [s] physics with the wheels held before step 0
gui: false               # true: open the pybullet window
steer_by: truth          # truth | estimate (closed loop: steer by the filter's pose estimate)
