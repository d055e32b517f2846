"""Node ``trajectory`` in-process: publishes goal_pose along the path, parameters, sim time."""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.time import Time
from rosgraph_msgs.msg import Clock

from lwr_hybrid_control import resources
from lwr_hybrid_control.trajectory import TABLE_I_WAYPOINTS
from lwr_hybrid_control.trajectory_node import TrajectoryNode

FAST = [Parameter('segment_duration', value=0.2), Parameter('rate', value=200.0)]


class Listener:
    def __init__(self, context):
        self.node = rclpy.create_node('goal_listener', context=context)
        self.messages = []
        self.node.create_subscription(PoseStamped, 'goal_pose', self.messages.append, 100)


def spin_until(executor, predicate, timeout):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not predicate():
        executor.spin_once(timeout_sec=0.01)
    return predicate()


def stamp(msg):
    return Time.from_msg(msg.header.stamp)


def position(msg):
    p = msg.pose.position
    return np.array([p.x, p.y, p.z])


def quaternion(msg):
    o = msg.pose.orientation
    return np.array([o.x, o.y, o.z, o.w])


def assert_on_path(node, trajectory, messages):
    """Every message is the core's sample at its own path time (float64 in the message: the
    same numbers, bit for bit)."""
    for msg in messages:
        t = node.path_time(stamp(msg))
        expected = trajectory.sample(t)
        np.testing.assert_array_equal(position(msg), expected.position)
        np.testing.assert_array_equal(quaternion(msg), expected.quaternion)


@pytest.fixture
def system(ros_context):
    nodes = []
    executor = SingleThreadedExecutor(context=ros_context)

    def make(overrides=()):
        node = TrajectoryNode(context=ros_context, parameter_overrides=list(overrides))
        listener = Listener(ros_context)
        for n in (node, listener.node):
            executor.add_node(n)
            nodes.append(n)
        return node, listener

    yield make, executor
    for n in nodes:
        executor.remove_node(n)
        n.destroy_node()
    executor.shutdown()


def test_defaults_come_from_config_and_cite_table_i(ros_context):
    node = TrajectoryNode(context=ros_context)
    try:
        defaults = resources.load_node_parameters('trajectory.yaml', 'trajectory')
        np.testing.assert_array_equal(list(node.get_parameter('waypoints').value),
                                      TABLE_I_WAYPOINTS.ravel())
        np.testing.assert_array_equal(defaults['waypoints'], TABLE_I_WAYPOINTS.ravel())
        assert node.get_parameter('segment_duration').value == 2.0
        assert node.get_parameter('cycles').value == 0
        assert node.get_parameter('rate').value == 100.0
        assert list(node.get_parameter('orientation').value) == [1.0, 0.0, 0.0, 0.0]
        assert node.get_parameter('frame_id').value == 'lwr_base_link'
        assert node.get_parameter('start_delay').value == 0.0
        assert node.get_name() == 'trajectory'
        for name in defaults:
            assert node.describe_parameter(name).description, name
        assert node.describe_parameter('rate').floating_point_range[0].from_value > 0.0
        with open(resources.config_path('trajectory.yaml'), encoding='utf-8') as stream:
            assert 'Table I' in stream.read()
    finally:
        node.destroy_node()


def test_publishes_goal_pose_along_the_path(system):
    make, executor = system
    node, listener = make(FAST + [Parameter('frame_id', value='lwr_base_link')])
    # 0.2 s segments: S -> 1 -> 2 -> 3 -> 1 -> 2 within ~1 s
    assert spin_until(executor, lambda: node.start_time is not None and listener.messages
                      and node.path_time(stamp(listener.messages[-1])) > 1.0, timeout=4.0)
    messages = listener.messages
    assert len(messages) > 50
    assert all(msg.header.frame_id == 'lwr_base_link' for msg in messages)
    assert_on_path(node, node.trajectory, messages)
    # it moved through the waypoints: each of 1, 2, 3 was passed closely
    positions = np.array([position(msg) for msg in messages])
    for point in TABLE_I_WAYPOINTS[1:]:
        assert np.linalg.norm(positions - point, axis=1).min() < 0.01
    stamps = [stamp(msg).nanoseconds for msg in messages]
    assert stamps == sorted(stamps)


def test_bad_parameters_are_refused_and_the_old_path_goes_on(system):
    make, executor = system
    node, listener = make(FAST)
    assert spin_until(executor, lambda: len(listener.messages) > 5, timeout=4.0)
    old_trajectory, old_start = node.trajectory, node.start_time
    cases = [
        ('waypoints', [0.0, 0.0, 0.0, 1.0, 1.0], 'length 5 is not a multiple of 3'),
        ('waypoints', [0.0, 0.0, 0.5], 'at least 2 points'),
        ('waypoints', [0.0, 0.0, 0.5, float('nan'), 0.0, 0.0], 'NaN'),
        ('waypoints', [1e308, 0.0, 0.0, -1e308, 0.0, 0.0], 'too far apart'),   # was published as Inf
        ('segment_duration', -1.0, 'segment_duration'),
        ('orientation', [0.0, 0.0, 0.0, 0.0], 'is zero'),
        ('orientation', [0.0, 0.0, 1.0], 'one quaternion x y z w'),
        ('cycles', -2, 'cycles'),
        ('rate', 0.0, 'rate'),
        ('frame_id', '', 'frame_id'),
        ('segment_duration', 3, 'type'),  # an integer for a double
    ]
    for name, value, reason in cases:
        before = node.get_parameter(name).value
        result = node.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful, name
        assert reason in result.reason, (name, result.reason)
        assert node.get_parameter(name).value == before, name  # nothing changed
    assert node.trajectory is old_trajectory and node.start_time == old_start
    count = len(listener.messages)
    assert spin_until(executor, lambda: len(listener.messages) > count + 20, timeout=4.0)
    assert_on_path(node, old_trajectory, listener.messages[count:])


def test_valid_change_rebuilds_and_restarts_from_the_first_waypoint(system):
    make, executor = system
    node, listener = make(FAST)
    assert spin_until(executor, lambda: node.start_time is not None and listener.messages
                      and node.path_time(stamp(listener.messages[-1])) > 0.3, timeout=4.0)
    points = [0.0, 0.0, 0.5, 0.1, 0.0, 0.5, 0.1, 0.1, 0.5]
    result = node.set_parameters_atomically([Parameter('waypoints', value=points),
                                             Parameter('segment_duration', value=0.3)])
    assert result.successful, result.reason
    assert node.start_time is None  # restarts at the next tick
    assert node.trajectory.segment_duration == 0.3
    np.testing.assert_array_equal(node.trajectory.waypoints[0], [0.0, 0.0, 0.5])
    count = len(listener.messages)
    assert spin_until(executor, lambda: len(listener.messages) > count + 20, timeout=4.0)
    new = listener.messages[count:]
    assert_on_path(node, node.trajectory, new)
    assert node.path_time(stamp(new[0])) < 0.05  # started again near the new S
    np.testing.assert_allclose(position(new[0]), [0.0, 0.0, 0.5], atol=2e-3)
    # rate and frame_id apply without a restart
    start = node.start_time
    assert node.set_parameters([Parameter('frame_id', value='compliant_frame'),
                                Parameter('rate', value=50.0)])[1].successful
    assert node.start_time == start
    count = len(listener.messages)
    assert spin_until(executor, lambda: len(listener.messages) > count + 3, timeout=4.0)
    assert listener.messages[-1].header.frame_id == 'compliant_frame'


def test_sim_time_waits_for_the_clock(system, ros_context):
    make, executor = system
    node, listener = make(FAST + [Parameter('use_sim_time', value=True),
                                  Parameter('start_delay', value=0.1)])
    clock_node = rclpy.create_node('fake_clock', context=ros_context)
    clock_pub = clock_node.create_publisher(Clock, '/clock', 10)
    executor.add_node(clock_node)
    try:
        spin_until(executor, lambda: False, timeout=0.5)  # no /clock: ROS time is zero
        assert listener.messages == [] and node.start_time is None
        sim = {'ns': 5_000_000_000}

        def tick():
            msg = Clock()
            msg.clock = Time(nanoseconds=sim['ns']).to_msg()
            clock_pub.publish(msg)
            sim['ns'] += 5_000_000  # 5 ms of simulated time per wall step

        def advanced():
            tick()
            return len(listener.messages) > 30
        assert spin_until(executor, advanced, timeout=4.0)
        assert node.start_time.nanoseconds >= 5_000_000_000
        assert all(stamp(msg).nanoseconds >= 5_000_000_000 for msg in listener.messages)
        assert_on_path(node, node.trajectory, listener.messages)
        first = listener.messages[0]
        if node.path_time(stamp(first)) <= 0.0:  # within the start delay: holding S
            np.testing.assert_array_equal(position(first), TABLE_I_WAYPOINTS[0])   # S held: a copy
    finally:
        executor.remove_node(clock_node)
        clock_node.destroy_node()


def test_invalid_initial_parameters_raise(ros_context):
    with pytest.raises(ValueError, match='not a multiple of 3'):
        TrajectoryNode(context=ros_context,
                       parameter_overrides=[Parameter('waypoints', value=[0.0, 1.0])])


def test_main_spins_and_exits_cleanly_on_ctrl_c():
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(
        [os.path.dirname(os.path.dirname(os.path.abspath(__file__)))]
        + ([env['PYTHONPATH']] if env.get('PYTHONPATH') else []))
    env['PYTHONUNBUFFERED'] = '1'
    process = subprocess.Popen(
        [sys.executable, '-m', 'lwr_hybrid_control.trajectory_node',
         '--ros-args', '-p', 'segment_duration:=0.5'],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []
    try:
        # Ctrl-C once it runs (it logs its path), not after a fixed wall time: on a loaded machine
        # the signal then landed in the imports, before any handler of the node's main
        deadline = time.monotonic() + 120.0
        for line in process.stdout:
            lines.append(line)
            if '0.5 s per segment' in line or time.monotonic() > deadline:
                break
        process.send_signal(signal.SIGINT)
        out, _ = process.communicate(timeout=60.0)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    output = ''.join(lines) + out
    assert process.returncode == 0, output
    assert 'Traceback' not in output, output
    assert '0.5 s per segment' in output


def test_one_goal_per_clock_time_when_the_rate_is_the_clock_rate(ros_context):
    """Goals at 1 kHz on a 1 kHz simulated clock (lock-step, clock_period 0): the timer catching
    up on a clock step fired twice at one time and sent the same sample twice, and the stream of
    goals the controller interpolates lost its velocity at every copy (the setpoint then moved in
    bursts at max_linear_speed, setpoint speed median 0.4 mm/s beside 22 % of the periods at
    0.5-0.6 m/s along Table I's path, against 0.13 m/s median without the copies). Every goal has
    its own, later stamp, and the path moves."""
    from lwr_hybrid_control.harness import System
    system = System(ros_context, sim={'clock_period': 0.0}, trajectory={'rate': 1000.0, 'start_delay': 0.0},
                    record={'/goal_pose': PoseStamped}, record_from='publishers')
    try:
        system.run_until(0.4, wall_timeout=120.0)
        goals = [msg for _, msg in system.messages('/goal_pose')]
    finally:
        system.close()
    stamps = [Time.from_msg(msg.header.stamp).nanoseconds for msg in goals]
    # rclpy's timer on a clock stepped at the timer's own period: 2 distinct times of 3 here
    assert len(stamps) >= 0.6 * 400
    assert all(b > a for a, b in zip(stamps, stamps[1:]))          # no time twice, none back
    x = [msg.pose.position.x for msg in goals]
    assert x[-1] != x[0]
