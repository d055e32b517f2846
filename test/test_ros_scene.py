"""The scene as ROS topics for RViz (issue 15, the simulator's ``ros_scene``): robot_description
transient-local, the markers as scene.py computes them, /tf and /tf_static where tf2_msgs is
importable, the parameter live and its bad values refused."""
import time

import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.serialization import deserialize_message

from lwr_hybrid_control import resources, ros_scene, scene, scene_messages
from lwr_sim.sim_node import SimNode

LATE_JOINER = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _sim(context, **values):
    values.setdefault('lockstep', True)
    return SimNode(context=context, parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])


def _spin(executor, condition, timeout=10.0):
    deadline = time.monotonic() + timeout
    while not condition() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.02)
    return condition()


class _Listener:
    """Raw subscriptions of a node of its own: the bytes as they arrive."""

    def __init__(self, context, topics):
        import rclpy
        self.node = rclpy.create_node('rviz_stand_in', context=context)
        self.received = {topic: [] for topic in topics}
        for topic, (msg_type, qos) in topics.items():
            self.node.create_subscription(msg_type, topic, self.received[topic].append, qos, raw=True)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)

    def wait(self, topics, timeout=10.0):
        return _spin(self.executor, lambda: all(self.received[t] for t in topics), timeout)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()


def test_robot_description_reaches_a_late_subscriber(ros_context):
    """Transient-local, depth 1, sent once: a subscriber made after the publication gets the URDF
    (on the old code there was no ros_scene parameter: the node refused the override)."""
    from std_msgs.msg import String
    sim = _sim(ros_context, ros_scene=True)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(sim)
    listener = None
    try:
        assert _spin(executor, lambda: sim.views.ros_scene.published >= 3)      # sent, long before
        info, = sim.get_publishers_info_by_topic('/robot_description')
        assert info.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
        assert ros_scene.LATCHED.depth == 1                 # (discovery does not carry the depth)
        listener = _Listener(ros_context, {'/robot_description': (String, LATE_JOINER)})
        assert listener.wait(['/robot_description'])
        executor.spin_once(timeout_sec=0.2)                 # more view updates: no second description
        listener.executor.spin_once(timeout_sec=0.2)
        with open(resources.urdf_path(), encoding='utf-8') as stream:
            urdf = stream.read()
        descriptions = listener.received['/robot_description']
        assert len(descriptions) == 1
        assert deserialize_message(descriptions[0], String).data == urdf
    finally:
        if listener is not None:
            listener.close()
        executor.shutdown()
        sim.destroy_node()


def test_markers_over_ros_are_the_scenes(ros_context):
    """Pressing with 10 N under the controller in the same process: the MarkerArray received, read
    by rclpy's typesupport (not our writer), says what scene.markers says of the same state, the
    goal arrow 10 N long; and its bytes are the recording's."""
    from visualization_msgs.msg import MarkerArray
    from lwr_hybrid_control import experiment, spatial
    from lwr_hybrid_control.harness import System
    rpy = spatial.matrix_to_rpy(spatial.quaternion_to_matrix(experiment.ORIENTATION_PRESS))
    system = System(ros_context, sim={'ros_scene': True, 'initial_tcp_pose': list(experiment.START) + list(rpy),
                                      'surface_enabled': True, 'surface_pose': [-0.31, 0.0, 0.66, 0.0, 0.0, 0.0]},
                    controller={'selection_vector': [0, 0, 1, 0, 0, 0]})
    listener = None
    try:
        core = system.controller._core
        system.sim.views.controller = core
        system.publish_goal_wrench([0.0, 0.0, 10.0, 0.0, 0.0, 0.0])
        system.run_until(2.5)                           # in contact, pressing
        listener = _Listener(ros_context, {'/scene/markers': (MarkerArray, 10)})
        received = listener.received['/scene/markers']
        # the simulator stands still now: every update is of this state
        assert _spin(listener.executor, lambda: (system.sim.views.publish(), bool(received))[1])
        state = scene.state_of(system.sim.physics, core)
        specs = scene.markers(state, scene.KinematicTree.from_urdf_file())
        assert received[-1] == scene_messages.marker_array_cdr(specs, state.time_ns)
        message = deserialize_message(received[-1], MarkerArray)
        assert [m.id for m in message.markers] == [s.id for s in specs]
        for marker, spec in zip(message.markers, specs):
            assert (marker.header.frame_id, marker.ns) == (scene.BASE_FRAME, scene.MARKER_NAMESPACE)
            assert (marker.header.stamp.sec * 10**9 + marker.header.stamp.nanosec) == state.time_ns
            assert (marker.type, marker.action) == (spec.type, spec.action)
            p, o = marker.pose.position, marker.pose.orientation
            assert [p.x, p.y, p.z, o.x, o.y, o.z, o.w] == [*spec.position, *spec.quaternion]
            assert [marker.scale.x, marker.scale.y, marker.scale.z] == list(spec.scale)
            assert [tuple([q.x, q.y, q.z]) for q in marker.points] == list(spec.points)
        markers = {m.id: m for m in message.markers}
        assert markers[scene.PLATE].action == scene.ADD
        goal = markers[scene.GOAL_FORCE]
        assert goal.action == scene.ADD
        start, end = (np.array([q.x, q.y, q.z]) for q in goal.points)
        assert np.allclose((end - start) / scene.FORCE_SCALE, [0.0, 0.0, 10.0], atol=1e-9)
        measured = markers[scene.MEASURED_FORCE]                  # pressing: the reading near the goal
        start, end = (np.array([q.x, q.y, q.z]) for q in measured.points)
        assert abs((end - start)[2] / scene.FORCE_SCALE - 10.0) < 1.5
    finally:
        if listener is not None:
            listener.close()
        system.close()


def _tf_topics(ros_context, msg_type, monkeypatch=None):
    """/tf_static (late joiner) and /tf as received; the expected bytes of the tree at q."""
    sim = _sim(ros_context, ros_scene=True)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(sim)
    listener = _Listener(ros_context, {'/tf_static': (msg_type, LATE_JOINER), '/tf': (msg_type, 100)})
    try:
        assert _spin(executor, lambda: sim.views.ros_scene.published >= 1)
        assert _spin(listener.executor, lambda: (sim.views.publish(), listener.wait(['/tf_static', '/tf'], 0.05))[1])
        tree = scene.KinematicTree.from_urdf_file()
        time_ns = sim.sim_time_ns
        expected = {'/tf_static': scene_messages.tf_message_cdr(time_ns, tree.static_transforms()),
                    '/tf': scene_messages.tf_message_cdr(time_ns, tree.transforms(sim.physics.q))}
        infos = {topic: sim.get_publishers_info_by_topic(topic)[0].qos_profile for topic in expected}
        return {t: listener.received[t][-1] for t in expected}, expected, infos
    finally:
        listener.close()
        executor.shutdown()
        sim.destroy_node()


def test_tf_is_the_recordings(ros_context, monkeypatch):
    """The /tf and /tf_static wiring without tf2_msgs: its type replaced by std_msgs/String (raw
    bytes pass through any type), the bytes are scene_messages' TFMessages of the tree at q;
    /tf_static transient-local, so RViz started later gets the fixed joints."""
    from std_msgs.msg import String
    monkeypatch.setattr(ros_scene, 'tf_message_type', lambda: (String, None))
    received, expected, qos = _tf_topics(ros_context, String)
    assert received == expected
    assert qos['/tf_static'].durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert qos['/tf'].durability == DurabilityPolicy.VOLATILE


def test_tf_with_tf2_msgs(ros_context):
    """Where tf2_msgs is importable (a full ROS 2 install): the TFMessages read by its typesupport."""
    tf2_msgs = pytest.importorskip('tf2_msgs.msg', reason='tf2_msgs is not importable here (not in the PyPI '
                                                          'wheels): ros_scene skips /tf and /tf_static')
    received, expected, _ = _tf_topics(ros_context, tf2_msgs.TFMessage)
    assert received == expected
    tf = deserialize_message(received['/tf'], tf2_msgs.TFMessage)
    assert [t.child_frame_id for t in tf.transforms] == [f'lwr_link_{i}' for i in range(1, 8)]


def test_tf_is_skipped_with_its_reason_where_tf2_msgs_is_missing(ros_context):
    try:
        import tf2_msgs.msg  # noqa: F401
        pytest.skip('tf2_msgs is importable here: /tf is published (test_tf_with_tf2_msgs)')
    except ImportError:
        pass
    sim = _sim(ros_context, ros_scene=True)
    try:
        assert 'tf2_msgs' in sim.views.ros_scene.skipped
        assert sim.views.ros_scene.topics == ['/robot_description', '/scene/markers']
        assert sim.count_publishers('/tf') == 0 and sim.count_publishers('/scene/markers') == 1
    finally:
        sim.destroy_node()


def test_ros_scene_toggles_live_and_bad_values_are_refused(ros_context, monkeypatch):
    """Off by default: no publisher, no view timer; on and off while it runs; a value of another
    type, a missing message package and a view_rate out of range refused with the reason. The
    control path never publishes the view: periods stepped outside the executor send nothing."""
    from rclpy.exceptions import ParameterException
    sim = _sim(ros_context)
    try:
        assert sim.get_parameter('ros_scene').value is False
        assert sim.views.ros_scene is None and sim.views._timer is None
        assert sim.count_publishers('/scene/markers') == 0
        assert sim.set_parameters([Parameter('ros_scene', value=True)])[0].successful
        assert sim.count_publishers('/scene/markers') == 1 and sim.count_publishers('/robot_description') == 1
        assert sim.views._timer is not None
        for _ in range(50):                                   # 50 control periods, no spinning
            sim._advance()
            sim.publish_state()
        assert sim.views.ros_scene.published == 0
        assert sim.set_parameters([Parameter('ros_scene', value=False)])[0].successful
        assert sim.views.ros_scene is None and sim.views._timer is None
        assert sim.count_publishers('/scene/markers') == 0
        for value in ('yes', 1):
            result, = sim.set_parameters([Parameter('ros_scene', value=value)])
            assert not result.successful and 'type' in result.reason
        monkeypatch.setattr(ros_scene, 'missing_requirement',
                            lambda: 'ros_scene needs the visualization_msgs and std_msgs message packages (x)')
        result, = sim.set_parameters([Parameter('ros_scene', value=True)])
        assert not result.successful and 'visualization_msgs' in result.reason
        assert sim.views.ros_scene is None and sim.get_parameter('ros_scene').value is False
    finally:
        sim.destroy_node()
    with pytest.raises((ParameterException, ValueError)):
        _sim(ros_context, ros_scene=True, view_rate=0.5)


def test_an_update_in_slices_sends_the_sample_of_its_tick(ros_context, monkeypatch):
    """The views' timer samples the scene and the slice timer encodes and sends it one part per
    callback (scene_views.py): the simulator stepping between the slices changes nothing of what is
    sent: /tf and the markers are those of the state at the tick, stamped with its time. (On the old
    code an update was one callback: no _tick and _slice.)"""
    from std_msgs.msg import String
    from visualization_msgs.msg import MarkerArray
    monkeypatch.setattr(ros_scene, 'tf_message_type', lambda: (String, None))
    sim = _sim(ros_context, ros_scene=True)
    listener = _Listener(ros_context, {'/scene/markers': (MarkerArray, 10), '/tf': (String, 100)})
    try:
        assert _spin(listener.executor, lambda: sim.count_subscribers('/scene/markers') >= 1
                     and sim.count_subscribers('/tf') >= 1)
        views, tree = sim.views, scene.KinematicTree.from_urdf_file()
        views._tick()
        state = scene.state_of(sim.physics)                 # the tick's sample: nothing moved since
        slices = 1
        while views._pending is not None:
            for _ in range(3):                              # control periods between the slices
                sim._advance()
            views._slice()
            slices += 1
        assert slices >= 5 and sim.sim_time_ns > state.time_ns
        assert listener.wait(['/scene/markers', '/tf'])
        assert listener.received['/tf'][-1] == scene_messages.tf_message_cdr(state.time_ns, tree.transforms(state.q))
        assert listener.received['/scene/markers'][-1] == scene_messages.marker_array_cdr(
            scene.markers(state, tree), state.time_ns)
        assert views.ros_scene.published == 1
    finally:
        listener.close()
        sim.destroy_node()
