"""The simulator's ``/jaw/markers``: the latched skull once, then jaw frames at a sim-time rate.

The latest target pose (drawn as a triad) is taken from a polled subscription when a frame is drawn,
so the target stream costs nothing between frames; in lock-step the subscription is transient local
and the simulator starts only once it holds one (:meth:`SimulatorMarkers.has_target`), so the first
frame has a target too.
"""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import PoseStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from visualization_msgs.msg import MarkerArray

from jaw_sim.meshes import load_model_mesh
from jaw_sim.model import JawModel
from jaw_sim.simulator import StepRecord
from jaw_tasks.ros.markers import FRAGMENT_MESH_NAME, MarkerBuilder, jaw_markers_cdr
from jaw_tasks.ros.nodes.base import GraphNodeBase
from jaw_tasks.ros.qos import MARKER_QOS, subscriber_qos, time_msg
from jaw_tasks.wire import messages as m
from jaw_tasks.wire.validation import TargetPoseGuard

__all__ = ['SimulatorMarkers']

#: The skull: published once, kept for late subscribers.
STATIC_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class SimulatorMarkers:
    """Markers of ``node``'s model at ``rate_hz`` of sim time (see the module doc).

    Parameters
    ----------
    node : GraphNodeBase
        The simulator node (publishes and counts the markers, owns the polled target subscription).
    model : JawModel
        The simulated model.
    rate_hz : float
        Frames per second of sim time (> 0).
    fragment_triangles : int
        Triangles of the fragment mesh.
    lock_step : bool
        Transient-local target subscription (lock-step graph).
    """

    def __init__(self, node: GraphNodeBase, model: JawModel, rate_hz: float, fragment_triangles: int,
                 lock_step: bool) -> None:
        self._node, self._model = node, model
        self._period_ns = round(1e9 / rate_hz)
        self._next_ns = 0
        incisor = model.body_points_m[model.point_index('lower_incisor')]
        self._builder = MarkerBuilder(model.line_names, target_axes_origin_m=incisor,
                                      fragment_mesh=load_model_mesh(FRAGMENT_MESH_NAME, fragment_triangles))
        node.add_publisher(m.MARKERS, MarkerArray, MARKER_QOS)
        self._static_pub = node.create_publisher(MarkerArray, m.MARKERS, STATIC_QOS)
        self._target_pose: tuple[np.ndarray, np.ndarray] | None = None
        self._guard = TargetPoseGuard()
        node.readers.subscribe(m.TARGET_POSE, PoseStamped, subscriber_qos(lock_step, depth=1))

    def publish_static(self) -> None:
        """Publish the skull (latched)."""
        self._node.publish(m.MARKERS, self._builder.static_markers(time_msg(0)), self._static_pub)

    def on_step(self, record: StepRecord, t_ns: int) -> None:
        """Publish a frame of the step that ended at ``t_ns`` if one is due."""
        if t_ns >= self._next_ns:
            self._next_ns += self._period_ns
            self._node.publish(m.MARKERS, jaw_markers_cdr(self._builder, self._model, record, t_ns,
                                                          self._latest_target_pose()))

    def has_target(self) -> bool:
        """Whether a target pose has arrived."""
        return self._latest_target_pose() is not None

    def _latest_target_pose(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The latest target pose for the marker triad (None before the first)."""
        for _, data in self._node.readers.take(m.TARGET_POSE):
            pose = self._guard.check(data).pose  # a bad frame: the previous target (the controller warns)
            if pose is not None:
                self._target_pose = pose.R, pose.p_m
        return self._target_pose
