"""jaw_tasks.wire.cdr: our CDR bytes are those rmw_fastrtps publishes; fixed layouts; round trips."""
from __future__ import annotations

import math
import time

import numpy as np
import pytest

from jaw_sim.rotations import quaternion_xyzw
from jaw_tasks.wire import diagnostics as diag
from jaw_tasks.wire import messages as m


def _sample_messages():
    """(type, our CDR bytes, the same content as an rclpy message object) for every hot type."""
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from jaw_sim.rotations import exp_so3
    from jaw_sim.state import JawState

    R, t_ns = exp_so3(np.array([0.1, -0.2, 0.3])), 1_234_567_891
    p, com_b = np.array([1e-3, -2e-3, 3e-3]), np.array([0.01, 0.02, -0.03])
    state = JawState(R, p + R @ com_b, np.array([0.1, 0.2, 0.3]), np.array([-1.0, 2.0, -3.0]), t_ns * 1e-9)
    q = quaternion_xyzw(R).tolist()
    stamp = {'sec': 1, 'nanosec': 234_567_891}
    odom = Odometry()
    odom.header.stamp.sec, odom.header.stamp.nanosec = stamp['sec'], stamp['nanosec']
    odom.header.frame_id, odom.child_frame_id = 'skull', 'jaw'
    pp, oo = odom.pose.pose.position, odom.pose.pose.orientation
    pp.x, pp.y, pp.z = (state.com_m - R @ com_b).tolist()  # what the encoder sends as the body origin
    oo.x, oo.y, oo.z, oo.w = q
    lin, ang = odom.twist.twist.linear, odom.twist.twist.angular
    lin.x, lin.y, lin.z = 0.1, 0.2, 0.3
    ang.x, ang.y, ang.z = -1.0, 2.0, -3.0
    pose = PoseStamped()
    pose.header = odom.header
    pose.pose.orientation = odom.pose.pose.orientation
    pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = p.tolist()
    names = ['RAT', 'LDI', 'RMY']
    joints = JointState(name=names, position=[0.1, 0.2, 0.3], velocity=[math.nan] * 3, effort=[1.0, 2.0, 3.5])
    joints.header = odom.header
    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = stamp['sec'], stamp['nanosec']
    empty = JointState()
    empty.header = odom.header
    activations = JointState(name=names, position=[0.1, 0.2, 0.3], velocity=[math.nan] * 3, effort=[math.nan] * 3)
    activations.header = odom.header
    bite = JointState(name=['RBITE'], position=[math.nan], velocity=[math.nan], effort=[12.5])
    bite.header = odom.header
    return [
        (JointState, m.forces_cdr({}, t_ns), empty),
        (JointState, m.activations_cdr(names, np.array([0.1, 0.2, 0.3]), t_ns), activations),
        (JointState, m.forces_cdr({'RBITE': 12.5}, t_ns), bite),
        (Clock, m.clock_cdr(t_ns), clock),
        (Odometry, m.odometry_cdr(state, com_b, t_ns), odom),
        (PoseStamped, m.pose_cdr(R, p, t_ns), pose),
        (JointState, m.joint_state_cdr(names, t_ns, [0.1, 0.2, 0.3], [math.nan] * 3, [1.0, 2.0, 3.5]), joints),
    ]


@pytest.mark.ros
def test_cdr_bytes_are_those_rmw_fastrtps_publishes() -> None:
    """Our encoding == the bytes a raw subscription receives when rclpy publishes the same message."""
    import rclpy
    from builtin_interfaces.msg import Time
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.context import Context
    from rclpy.node import Node
    from visualization_msgs.msg import MarkerArray

    from jaw_sim.rotations import exp_so3
    from jaw_tasks.ros.env import make_executor
    from jaw_tasks.ros.markers import MarkerBuilder

    diagnostics = diag.diagnostics_cdr('simulator', diag.WARN, 'late', 5, {'steps': 3, 'x': 'y'})
    builder = MarkerBuilder(['RAT', 'LDI'], target_axes_origin_m=[0.01, 0.0, -0.02])
    pose = exp_so3(np.array([0.1, 0.0, -0.05])), np.array([1e-3, 2e-3, -3e-3])
    marker_args = (Time(sec=2, nanosec=7), *pose, np.arange(12.0).reshape(2, 2, 3) * 1e-3, np.array([0.2, 0.9]))
    marker_kwargs = {'target_pose': pose, 'bite_point_m': np.zeros(3), 'bite_direction': np.array([0, 0, -1.0]),
                     'bite_force_N': 30.0}
    markers = (MarkerArray, builder.dynamic_markers_cdr(*marker_args, **marker_kwargs),
               builder.dynamic_markers(*marker_args, **marker_kwargs))
    context = Context()
    rclpy.init(context=context)
    try:
        node = Node('cdr_check', context=context)
        executor = make_executor(context=context)
        executor.add_node(node)
        from rclpy.serialization import deserialize_message
        for i, (cls, ours, sample) in enumerate([*_sample_messages(), (DiagnosticArray, diagnostics, None), markers]):
            obj = sample
            if obj is None:
                obj = deserialize_message(ours, cls)
                assert obj.status[0].level == bytes([diag.WARN]) and obj.status[0].values[1].value == 'y'
            topic = f'/cdr_check/t{i}'
            got: list[bytes] = []
            pub = node.create_publisher(cls, topic, 10)
            node.create_subscription(cls, topic, got.append, 10, raw=True)
            deadline = time.monotonic() + 10
            while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.01)
            pub.publish(obj)
            while not got and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.01)
            assert got and got[0] == ours, cls.__name__
        executor.shutdown()
    finally:
        rclpy.try_shutdown(context=context)


def test_fixed_layout_unpacks_only_its_own_shape() -> None:
    from jaw_tasks.wire.cdr import CdrWriter
    w = CdrWriter()
    t = w.time_slot()
    w.string('skull')
    layout = w.layout(t, [(w.doubles_slot(3), 3)])
    data = layout.pack(1_500_000_007, [1.0, -2.0, 3.5])
    assert layout.unpack(data) == layout.unpack(memoryview(data)) == (1_500_000_007, [(1.0, -2.0, 3.5)])
    assert layout.unpack(data.replace(b'skull', b'jaw\0\0')) is None  # another constant part
    assert layout.unpack(data[:-8]) is None  # another length


def test_cdr_round_trips() -> None:
    for cls, ours, _ in _sample_messages()[1:]:
        assert m.cdr_stamp_ns(f'{cls.__module__.split(".")[0]}/msg/{cls.__name__}', ours) == 1_234_567_891
    _, odom, _ = _sample_messages()[4]
    t_ns, state = m.state_from_cdr(odom, np.array([0.01, 0.02, -0.03]))
    assert t_ns == 1_234_567_891
    np.testing.assert_allclose(state.v_m_s, [0.1, 0.2, 0.3])
    joints = m.joint_state_from_cdr(_sample_messages()[6][1])
    assert joints.names == ['RAT', 'LDI', 'RMY'] and joints.effort.tolist() == [1.0, 2.0, 3.5]
    bite, none = m.forces_cdr({'RBITE': 12.5}, 7), m.forces_cdr({}, 9)
    for likely in ((), ('RBITE',), ('RTMJ', 'RBITE')):  # the fast path, or the general decoder
        assert m.forces_from_cdr(bite, likely) == (7, {'RBITE': 12.5})
        assert m.forces_from_cdr(none, likely) == (9, {})
    d = diag.diagnostics_from_cdr(diag.diagnostics_cdr('n', diag.ERROR, 'bad', 7, {'a': 1}))
    assert (d.t_ns, d.level, d.name, d.message, d.values) == (7, diag.ERROR, 'n', 'bad', {'a': '1'})
    from jaw_tasks.wire.cdr import CdrError
    with pytest.raises(CdrError, match='more bytes expected'):
        m.joint_state_from_cdr(_sample_messages()[6][1][:-3])


def test_preallocated_encoders_equal_the_general_encoder_and_keep_what_they_returned() -> None:
    """Each per-step encoder fills its own buffer: the bytes equal a fresh general encoding, message after message."""
    from jaw_sim.fused import FusedSimulator
    from jaw_sim.model import build_model

    model = build_model()
    sim = FusedSimulator(model, 1e-3)
    rng = np.random.default_rng(3)
    nan_a, nan_c = [math.nan] * model.n_activations, [math.nan] * len(model.constraint_names)
    sent: list[tuple[bytes, bytes]] = []
    for k in range(3):
        a = rng.uniform(0.0, 1.0, model.n_activations)
        record = sim.step(a)
        state = sim.state
        t_ns = 1_000_000 * k + 7
        pairs = [
            (m.activations_cdr(model.activation_names, a, t_ns),
             m.joint_state_cdr(model.activation_names, t_ns, a, nan_a, nan_a)),
            (m.muscles_cdr(record, model.line_names, t_ns),
             m.joint_state_cdr(model.line_names, t_ns, record.muscle_length_m, record.muscle_rate_m_s,
                               record.muscle_tension_N)),
            (m.constraints_cdr(record, model.constraint_names, t_ns),
             m.joint_state_cdr(model.constraint_names, t_ns, record.constraint_violation_m, nan_c,
                               record.constraint_force_N)),
            (m.forces_cdr({'RBITE': float(a[0])}, t_ns), m.joint_state_cdr(['RBITE'], t_ns, [math.nan], [math.nan],
                                                                           [float(a[0])])),
            (m.clock_cdr(t_ns), m._clock_layout().pack(t_ns)),
            (m.odometry_cdr(state, model.com_body_m, t_ns),
             m._odometry_layout().pack(t_ns, m._pose_values(state.R, state.com_m - state.R @ model.com_body_m),
                                       [*state.v_m_s.tolist(), *state.omega_rad_s.tolist()])),
        ]
        for ours, general in pairs:
            assert ours == general
        sent.append((pairs[0][0], bytes(pairs[0][1])))
    assert len({ours for ours, _ in sent}) == 3  # three different messages, each as it was returned
    for ours, general in sent:
        assert ours == general
        t_ns, decoded = m.activations_from_cdr(ours, model.activation_names)
        assert np.array_equal(decoded, m.joint_state_from_cdr(general).position) and t_ns % 1_000_000 == 7
