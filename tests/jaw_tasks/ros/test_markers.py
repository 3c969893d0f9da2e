"""jaw_tasks.ros.markers: the fragment, muscles, bite arrow and skull markers, their sizes and CDR bytes."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_sim.rotations import exp_so3, matrix_from_quaternion_xyzw
from tests.support.markers_cases import LOWER_INCISOR_M

N_MUSCLES = 14


@pytest.fixture(scope='module')
def builder():
    from jaw_tasks.ros.markers import MarkerBuilder
    return MarkerBuilder([f'm{i}' for i in range(N_MUSCLES)], target_axes_origin_m=LOWER_INCISOR_M)


@pytest.fixture(scope='module')
def pose() -> tuple[np.ndarray, np.ndarray]:
    return exp_so3(np.array([0.2, -0.05, 0.1])), np.array([0.002, 0.004, -0.003])


def _dynamic(builder, pose, activations=None, **kwargs):
    from builtin_interfaces.msg import Time
    rng = np.random.default_rng(0)
    ends = rng.uniform(-0.1, 0.1, (N_MUSCLES, 2, 3))
    act = np.linspace(0.0, 1.0, N_MUSCLES) if activations is None else activations
    msg = builder.dynamic_markers(Time(sec=3, nanosec=5), *pose, ends, act, **kwargs)
    return msg, ends, act


def _by_ns(msg, ns, marker_id=0):
    return next(m for m in msg.markers if m.ns == ns and m.id == marker_id)


def test_fragment_marker_carries_jaw_pose(builder, pose) -> None:
    msg, _, _ = _dynamic(builder, pose)
    frag = _by_ns(msg, 'fragment')
    assert frag.type == frag.TRIANGLE_LIST and frag.header.frame_id == 'skull'
    assert all(m.header.frame_id == 'skull' for m in msg.markers)
    q = frag.pose.orientation
    R = matrix_from_quaternion_xyzw(np.array([q.x, q.y, q.z, q.w]))
    np.testing.assert_allclose(R, pose[0], atol=1e-12)
    position = frag.pose.position
    np.testing.assert_allclose([position.x, position.y, position.z], pose[1])
    mesh = builder.fragment_mesh
    assert mesh.n_triangles <= 3000 and len(frag.points) == 3 * mesh.n_triangles
    first = mesh.vertices_m[mesh.triangles[0, 0]]
    np.testing.assert_allclose([frag.points[0].x, frag.points[0].y, frag.points[0].z], first)


def test_muscle_lines_and_activation_colours(builder, pose) -> None:
    msg, ends, act = _dynamic(builder, pose)
    lines = _by_ns(msg, 'muscles')
    assert lines.type == lines.LINE_LIST
    assert len(lines.points) == 2 * N_MUSCLES == len(lines.colors)
    got = np.array([[pt.x, pt.y, pt.z] for pt in lines.points]).reshape(N_MUSCLES, 2, 3)
    np.testing.assert_allclose(got, ends)
    rgb = np.array([[c.r, c.g, c.b] for c in lines.colors[::2]])
    redness = rgb[:, 0] - rgb[:, 1]
    assert np.all(np.diff(redness) > 0) and np.all(np.diff(rgb[:, 0]) >= 0)
    assert rgb[0, 0] == pytest.approx(rgb[0, 1]) and rgb[0, 1] > 0.5  # activation 0: grey
    np.testing.assert_allclose(rgb[-1], [1.0, 0.0, 0.0])  # activation 1: red
    with pytest.raises(ValueError):
        _dynamic(builder, pose, activations=np.zeros(N_MUSCLES - 1))


def test_bite_arrow_length_and_deletes(builder, pose) -> None:
    bite_point = np.array([-0.0248, -0.0204, 0.047])
    direction = np.array([0.0, 0.17365, -0.98481])
    msg, _, _ = _dynamic(builder, pose, bite_point_m=bite_point, bite_direction=2 * direction,
                         bite_force_N=120.0, target_point_m=LOWER_INCISOR_M, target_pose=pose)
    arrow = _by_ns(msg, 'bite_force')
    assert arrow.type == arrow.ARROW and arrow.action == arrow.ADD
    tail, head = (np.array([pt.x, pt.y, pt.z]) for pt in arrow.points)
    np.testing.assert_allclose(tail, bite_point)
    unit = direction / np.linalg.norm(direction)
    np.testing.assert_allclose(head - tail, 120.0 * builder.bite_scale_m_per_N * unit)
    assert builder.bite_scale_m_per_N == 1e-3
    sphere = _by_ns(msg, 'target', 0)
    assert sphere.type == sphere.SPHERE and sphere.pose.position.y == LOWER_INCISOR_M[1]
    assert _by_ns(msg, 'target', 1).action == sphere.ADD
    bare, _, _ = _dynamic(builder, pose)
    for ns, marker_id in (('bite_force', 0), ('target', 0), ('target', 1)):
        assert _by_ns(bare, ns, marker_id).action == arrow.DELETE


def test_static_markers_are_skull_meshes(builder) -> None:
    from builtin_interfaces.msg import Time
    msg = builder.static_markers(Time(sec=1))
    assert len(msg.markers) == 3
    for marker, mesh in zip(msg.markers, builder.skull_meshes.values()):
        assert marker.type == marker.TRIANGLE_LIST and marker.header.frame_id == 'skull'
        assert marker.pose.orientation.w == 1.0 and marker.pose.position.x == 0.0
        assert len(marker.points) == 3 * mesh.n_triangles


def test_default_marker_messages_fit_a_fast_dds_shared_memory_segment() -> None:
    """Fast DDS's shared-memory segment is 512 kB; a larger message can make others in its burst be lost."""
    from builtin_interfaces.msg import Time
    from rclpy.serialization import serialize_message

    from jaw_tasks.ros.markers import MarkerBuilder
    default = MarkerBuilder([f'm{i}' for i in range(N_MUSCLES)])
    assert len(serialize_message(default.static_markers(Time(sec=1)))) < 512 * 1024
    frame, _, _ = _dynamic(default, (np.eye(3), np.zeros(3)))
    assert len(serialize_message(frame)) < 512 * 1024


def test_marker_array_serialization_round_trip(builder, pose) -> None:
    from builtin_interfaces.msg import Time
    from rclpy.serialization import deserialize_message, serialize_message
    from visualization_msgs.msg import MarkerArray
    msg, _, _ = _dynamic(builder, pose, bite_point_m=np.zeros(3), bite_direction=np.array([0, 0, -1.0]),
                         bite_force_N=50.0, target_pose=pose)
    for message in (msg, builder.static_markers(Time(sec=1))):
        assert deserialize_message(serialize_message(message), MarkerArray) == message


@pytest.mark.parametrize('extras', [{}, {'target_point_m': LOWER_INCISOR_M, 'bite_point_m': np.zeros(3),
                                          'bite_direction': np.array([0, 0, -1.0]), 'bite_force_N': 80.0}])
def test_dynamic_markers_cdr_is_the_serialized_message(builder, pose, extras) -> None:
    """The hand-written encoding is what rclpy serializes for the same MarkerArray (and decodes back to it)."""
    from builtin_interfaces.msg import Time
    from rclpy.serialization import deserialize_message, serialize_message
    from visualization_msgs.msg import MarkerArray
    msg, ends, act = _dynamic(builder, pose, target_pose=pose, **extras)
    ours = builder.dynamic_markers_cdr(Time(sec=3, nanosec=5), *pose, ends, act, target_pose=pose, **extras)
    assert deserialize_message(ours, MarkerArray) == msg
    assert len(serialize_message(msg)) == len(ours)  # equal bytes but padding, which rclpy leaves uninitialised
