"""Motion and observation models as pure functions over arrays."""

from .motion import motion_jacobians, propagate, propagate_block, unicycle_step
from .observation import (
    innovation,
    inverse_observation,
    inverse_observation_jacobian,
    observation_jacobians,
    predict_observation,
)

__all__ = [
    "innovation",
    "inverse_observation",
    "inverse_observation_jacobian",
    "motion_jacobians",
    "observation_jacobians",
    "predict_observation",
    "propagate",
    "propagate_block",
    "unicycle_step",
]
