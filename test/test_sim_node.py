"""The simulator node in-process: lock-step protocol, command checks, parameters, brakes."""
import time

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from numerics import EPS

from lwr_sim.sim_node import SimNode, make_node

PERIOD_NS = 1_000_000


def _sim(ctx, **values):
    return SimNode(context=ctx, parameter_overrides=[Parameter(k, value=v)
                                                     for k, v in values.items()])


class _Peer:
    """A test node on the other side of the simulator's topics."""

    def __init__(self, ctx, reply=None):
        import rclpy
        self.node = rclpy.create_node('sim_test_peer', context=ctx)
        self.pub = self.node.create_publisher(Float64MultiArray, 'motor_torques', 10)
        self.dist = self.node.create_publisher(WrenchStamped, 'disturbance', 10)
        self.clock, self.states, self.links = [], [], []
        self.sent = 0
        self.reply = reply
        self.node.create_subscription(Clock, '/clock', self._on_clock, 100)
        self.node.create_subscription(JointState, 'joint_states', self._on_state, 100)
        self.node.create_subscription(JointState, 'lwr_sim/link_state',
                                      lambda m: self.links.append(m), 100)

    def _on_clock(self, msg):
        self.clock.append(msg.clock.sec * 1_000_000_000 + msg.clock.nanosec)

    def _on_state(self, msg):
        self.states.append(msg)
        if self.reply is not None:
            self.send(self.reply(msg))

    def send(self, values):
        msg = Float64MultiArray()
        msg.data = [float(v) for v in values]
        self.pub.publish(msg)
        self.sent += 1


def _spin_until(executor, condition, timeout=10.0):
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError('condition not reached')
        executor.spin_once(timeout_sec=0.01)


@pytest.fixture
def lockstep(ros_context):
    sim = _sim(ros_context, lockstep=True, ideal_sensors=True)   # exact identities (Eq. 3)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(sim)
    yield sim, executor
    executor.shutdown()
    sim.destroy_node()


def test_lockstep_echo_controller_holds_still_one_period_per_command(ros_context, lockstep):
    sim, executor = lockstep
    g = sim.physics.gravity_torques(sim.physics.q0)
    peer = _Peer(ros_context, reply=lambda state: g)
    executor.add_node(peer.node)
    _spin_until(executor, lambda: sim.physics.steps >= 400)
    executor.remove_node(peer.node)
    steps = sim.physics.steps
    # every command advanced exactly one period, and only commands did
    assert steps == sim.accepted_commands and 0 <= peer.sent - steps <= 2
    # /clock every clock_period (config default 10 ms = 10 periods), on the period grid
    every = 10
    assert sim.get_parameter('clock_period').value == pytest.approx(every * PERIOD_NS * 1e-9, rel=2 * EPS)
    clock = np.array(peer.clock)
    diffs = np.diff(clock)
    assert set(diffs.tolist()) <= {0, every * PERIOD_NS}  # 0 only for a kick-off re-publish
    assert np.all(clock % (every * PERIOD_NS) == 0)
    assert np.count_nonzero(diffs == every * PERIOD_NS) >= steps // every - 2
    assert clock[-1] <= steps * PERIOD_NS and clock[-1] >= (steps - every - 5) * PERIOD_NS
    assert sim.physics.time == pytest.approx(steps * 1e-3, rel=EPS)       # steps × period: one rounding
    # gravity torques through the elastic joints: the arm holds still (link truth topic)
    q = np.array(peer.links[-1].position)
    assert np.abs(q - sim.physics.q0).max() < 1e-4
    last = peer.states[-1]
    assert list(last.name) == [f'lwr_joint_{i}' for i in range(1, 8)]
    assert np.allclose(last.effort, g, atol=1e-2)          # tau_J = g at rest (Eq. 3)
    assert np.allclose(last.position, sim.physics.q0 + g / sim.physics.joint_stiffness, atol=1e-4)
    peer.node.destroy_node()


def test_bad_torque_messages_are_rejected_previous_command_stays(ros_context, lockstep):
    sim, executor = lockstep
    peer = _Peer(ros_context)
    executor.add_node(peer.node)
    good = sim.physics.gravity_torques(sim.physics.q0) + 0.5
    _spin_until(executor, lambda: peer.pub.get_subscription_count() > 0)
    peer.send(good)
    _spin_until(executor, lambda: sim.physics.steps == 1)
    for bad in ([1.0] * 6, [0.0, 0.0, float('nan'), 0.0, 0.0, 0.0, 0.0],
                [0.0] * 6 + [float('inf')], []):
        peer.send(bad)
    _spin_until(executor, lambda: sim.rejected_commands == 4)
    assert sim.physics.steps == 1                          # rejected: no step
    assert np.allclose(sim.command, good)                  # previous command in force
    peer.send(np.full(7, 1e3))                             # still alive; clipped to the limits
    _spin_until(executor, lambda: sim.physics.steps == 2)
    assert np.allclose(sim.command, sim.physics.torque_limits)
    executor.remove_node(peer.node)
    peer.node.destroy_node()


def test_disturbance_topic_frames(ros_context, lockstep):
    sim, executor = lockstep
    peer = _Peer(ros_context)
    executor.add_node(peer.node)

    def publish(frame, wrench):
        msg = WrenchStamped()
        msg.header.frame_id = frame
        f, m = msg.wrench.force, msg.wrench.torque
        f.x, f.y, f.z, m.x, m.y, m.z = (float(v) for v in wrench)
        peer.dist.publish(msg)

    _spin_until(executor, lambda: peer.dist.get_subscription_count() > 0)
    publish('lwr_base_link', [0, 0, 5, 0, 0, 0])
    _spin_until(executor, lambda: sim.physics.disturbance is not None)
    assert np.allclose(sim.physics.disturbance, [0, 0, 5, 0, 0, 0])
    R = sim.physics.sensor_rotation()
    publish('lwr_tcp', [1, 2, 3, 0, 0, 0])                 # TCP axes -> world
    _spin_until(executor, lambda: not np.allclose(sim.physics.disturbance[:3], [0, 0, 5]))
    assert np.allclose(sim.physics.disturbance[:3], R @ [1, 2, 3])
    assert np.allclose(sim.physics.disturbance[3:], 0)
    publish('lwr_ft_sensor', [0, 0, 0, 0, 0, 0.0])         # zeros clear
    _spin_until(executor, lambda: sim.physics.disturbance is None)
    publish('tool0', [1, 0, 0, 0, 0, 0])                   # unknown frame: rejected
    publish('lwr_base_link', [float('nan'), 0, 0, 0, 0, 0])
    _spin_until(executor, lambda: sim.rejected_disturbances == 2)
    assert sim.physics.disturbance is None
    executor.remove_node(peer.node)
    peer.node.destroy_node()


def test_parameters_validated_and_refused(ros_context):
    sim = make_node(context=ros_context, lockstep=True, tool_mass=1)   # int -> 1.0 accepted
    assert sim.physics.tool_mass == 1.0
    before = sim.physics.surface
    result, = sim.set_parameters([Parameter('surface_pose', value=[0.0, 0.0, 0.3, 0.0, 0.0])])
    assert not result.successful and 'surface_pose' in result.reason and '6' in result.reason
    result, = sim.set_parameters([Parameter('tool_mass', value=-1.0)])
    assert not result.successful and result.reason
    assert sim.physics.tool_mass == 1.0
    result, = sim.set_parameters([Parameter('joint_stiffness', value=[1e4] * 6)])
    assert not result.successful and 'joint_stiffness' in result.reason
    result, = sim.set_parameters([Parameter('lockstep', value=False)])
    assert not result.successful and 'start-up' in result.reason
    result, = sim.set_parameters([Parameter('initial_tcp_pose', value=[0.0] * 6)])
    assert not result.successful and 'start-up' in result.reason
    # atomic: one bad value refuses the whole set, nothing changes
    result = sim.set_parameters_atomically([Parameter('surface_enabled', value=True),
                                            Parameter('surface_pose', value=[1.0, 2.0])])
    assert not result.successful
    assert sim.physics.surface[0] == before[0] and np.allclose(sim.physics.surface[1], before[1])
    assert sim.get_parameter('surface_enabled').value is False
    # accepted live changes reach the physics
    result = sim.set_parameters_atomically([Parameter('surface_enabled', value=True),
                                            Parameter('surface_pose',
                                                      value=[-0.5, 0.1, 0.2, 0.0, 0.0, 0.3])])
    assert result.successful
    enabled, pose = sim.physics.surface
    assert enabled and np.allclose(pose, [-0.5, 0.1, 0.2, 0.0, 0.0, 0.3])
    result = sim.set_parameters_atomically([Parameter('hole_enabled', value=True),
                                            Parameter('hole_pose', value=[-0.5, 0.1, 0.2, 0.0, 0.0, 0.3])])
    assert result.successful
    enabled, pose = sim.physics.hole
    assert enabled and np.allclose(pose, [-0.5, 0.1, 0.2, 0.0, 0.0, 0.3])
    np.testing.assert_allclose(sim.physics.data.mocap_pos[sim.physics._hole_mocap], [-0.5, 0.1, 0.2])
    result, = sim.set_parameters([Parameter('tool', value='peg')])
    assert not result.successful and 'start-up' in result.reason
    result, = sim.set_parameters([Parameter('joint_stiffness', value=[1e4] * 7)])
    assert result.successful and np.allclose(sim.physics.joint_stiffness, 1e4)
    # joint 7 at 2e4 (its mode ~1.6 kHz, omega h 2.5 at 0.25 ms) is beyond the integration's reach
    # (docs/integration.md): refused, naming the remedy
    result, = sim.set_parameters([Parameter('joint_stiffness', value=[2e4] * 7)])
    assert not result.successful and 'unstable' in result.reason and 'physics_substeps' in result.reason
    assert np.allclose(sim.physics.joint_stiffness, 1e4)
    result, = sim.set_parameters([Parameter('tool_compensation', value=False)])
    assert result.successful and not sim.physics.config.tool_compensation
    sim.destroy_node()


def test_realtime_command_timeout_engages_brakes(ros_context):
    sim = _sim(ros_context, lockstep=False, command_timeout=0.05)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(sim)
    peer = _Peer(ros_context)
    executor.add_node(peer.node)
    g = sim.physics.gravity_torques(sim.physics.q0)
    assert sim.physics.brakes_engaged                      # until the first command
    _spin_until(executor, lambda: peer.pub.get_subscription_count() > 0)
    start_steps, start = sim.physics.steps, time.monotonic()
    while time.monotonic() - start < 0.3:                  # a controller at ~200 Hz
        peer.send(g)
        executor.spin_once(timeout_sec=0.005)
    assert not sim.physics.brakes_engaged
    elapsed_steps = sim.physics.steps - start_steps
    # stepping in real time (its pacing is measured by benchmarks/bench_all.py, not asserted here:
    # timing depends on the machine's load)
    assert 0 < elapsed_steps
    q_stop = sim.physics.q
    _spin_until(executor, lambda: sim.physics.brakes_engaged, timeout=1.0)   # commands stop
    engaged_at = sim.physics.steps
    _spin_until(executor, lambda: sim.physics.steps > engaged_at + 150, timeout=2.0)
    assert np.abs(sim.physics.q - q_stop).max() < 1e-3     # held by the brakes, not falling
    peer.send(np.zeros(7))
    _spin_until(executor, lambda: not sim.physics.brakes_engaged, timeout=1.0)
    executor.shutdown()
    peer.node.destroy_node()
    sim.destroy_node()


def test_disturbance_point_parameter_routes_base_frame_pushes(ros_context):
    """'flange' puts a lwr_base_link push on the wrist (above the sensor), 'tcp' on the tool."""
    from rclpy.parameter import Parameter as P
    from lwr_hybrid_control.messages import wrench_stamped
    sim = SimNode(context=ros_context, parameter_overrides=[P('lockstep', value=True)])
    try:
        sim._on_disturbance(wrench_stamped([0.0, 0.0, -8.0], 'lwr_base_link'))
        assert sim.physics.disturbance_point == 'tcp'
        result = sim.set_parameters([P('disturbance_point', value='flange')])[0]
        assert result.successful
        sim._on_disturbance(wrench_stamped([0.0, 0.0, -8.0], 'lwr_base_link'))
        assert sim.physics.disturbance_point == 'flange'
        np.testing.assert_allclose(sim.physics.disturbance, [0, 0, -8, 0, 0, 0])
        refused = sim.set_parameters([P('disturbance_point', value='elbow')])[0]
        assert not refused.successful and 'disturbance_point must be one of tcp, flange' in refused.reason
        assert sim.get_parameter('disturbance_point').value == 'flange'
    finally:
        sim.destroy_node()


def test_clock_every_period_or_decimated_live(ros_context):
    """clock_period 0: a /clock message per control period; set live to 5 ms: every 5th period;
    a negative period is refused and the decimation stays."""
    sim = _sim(ros_context, lockstep=True, clock_period=0.0)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(sim)
    g = sim.physics.gravity_torques(sim.physics.q0)
    peer = _Peer(ros_context, reply=lambda state: g)
    executor.add_node(peer.node)
    try:
        _spin_until(executor, lambda: sim.physics.steps >= 100)
        steps = sim.physics.steps
        diffs = np.diff(np.array(peer.clock))
        assert set(diffs.tolist()) <= {0, PERIOD_NS}
        assert np.count_nonzero(diffs == PERIOD_NS) >= steps - 5
        result, = sim.set_parameters([Parameter('clock_period', value=0.005)])
        assert result.successful, result.reason
        result, = sim.set_parameters([Parameter('clock_period', value=-1.0)])
        assert not result.successful
        n = len(peer.clock)
        _spin_until(executor, lambda: sim.physics.steps >= steps + 200)
        later = np.array(peer.clock[n + 2:])
        assert len(later) >= 200 // 5 - 3
        assert set(np.diff(later).tolist()) <= {0, 5 * PERIOD_NS}
        assert np.all(later % (5 * PERIOD_NS) == 0)
    finally:
        executor.shutdown()
        peer.node.destroy_node()
        sim.destroy_node()


def test_realtime_factor_change_moves_the_timer_and_the_schedule_together(ros_context):
    """real_time_factor 2 live: the pacing timer fires every 0.5 ms and the schedule counts 0.5 ms
    periods from a new anchor; a refused value leaves both as they were."""
    sim = _sim(ros_context, lockstep=False)
    try:                            # a simulator left alive makes later tests see another one
        assert sim._pace_timer.timer_period_ns == 1_000_000 and sim._schedule.period == 1e-3
        result, = sim.set_parameters([Parameter('real_time_factor', value=2.0)])
        assert result.successful, result.reason
        assert sim._pace_timer.timer_period_ns == 500_000
        assert sim._schedule.period == pytest.approx(5e-4, rel=EPS)        # 1e-3 / 2: one rounding
        assert sim._schedule.anchor_wall is None
        result, = sim.set_parameters([Parameter('real_time_factor', value=0.0)])
        assert not result.successful and 'real_time_factor' in result.reason
        assert sim._pace_timer.timer_period_ns == 500_000
        assert sim._schedule.period == pytest.approx(5e-4, rel=EPS)
    finally:
        sim.destroy_node()
