# A 360 deg scanner with the default angular resolution (0.25 deg).
defaults:
  - default
  - _self_

fov_deg: 360.0
n_rays: 1440
