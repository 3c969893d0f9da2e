"""jaw_inverse: the paper's per-step tracking QP over muscle activations (no ROS)."""
from jaw_inverse.controller import ControlResult, TrackingController
from jaw_inverse.settings import ControllerConfig
from jaw_inverse.targets import FrameTarget, PointTarget, StepTarget

__all__ = ['ControlResult', 'ControllerConfig', 'FrameTarget', 'PointTarget', 'StepTarget', 'TrackingController']
