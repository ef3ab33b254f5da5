# Ray-cast range-bearing sensor (testbed/sensor.py): 720 rays over the forward 180 deg, 30 m,
# 5 Hz (every 8 control steps at 40 Hz, as in Bailey and Nieto's simulator), known association.
fov_deg: 180.0      # [deg], centred on the heading
n_rays: 720
max_range: 30.0     # [m]
rate_hz: 5.0        # [Hz], must divide sim.control_hz
mount_height: 0.8   # [m]
min_hits: 1         # rays that must hit a landmark for it to count as seen
association: known  # known | unknown (ids hidden: needs a variant with association: unknown)
