"""Bad input on every topic and every parameter of the simulator and the controller (issue 6),
with both nodes running in lock-step in one process.

What "refused" means here, checked for every case:
  * a clear reason: the node's reply (parameters) or its warning (topics) names the field and
    says what is wrong with it; warnings are read through :class:`support.LogSpy`, which records what
    a node logs before rclpy's throttling (the nodes throttle repeated warnings to one per
    second, so the console shows only the first of a burst);
  * the last good state in force: the parameter keeps its value, the controller its goals and
    its task, the simulator its command and its disturbance; the robot keeps pressing with 10 N
    where it was;
  * nothing escapes a callback: an exception would surface from the executor's spin; the loop
    keeps stepping and the controller keeps answering every state (its control step is counted);
  * the torque commands stay finite and within the limits.

"Wrong types where rclpy allows": a parameter can be given any type (rclpy refuses a type other
than the declared one before the node sees it; both nodes turn integers for doubles into
doubles on purpose, as a user typing ``1`` means ``1.0``); a message's fields cannot hold a wrong
type (the generated setters raise in the publisher), and a message of another type on a topic
name never reaches the subscription (DDS matches publisher and subscription by type), which the
topic test checks too.

The parameter storm (hypothesis, 80 examples of 1-4 sets, derandomized: the same sequence every
run; no shrinking, the system carries its state from one example to the next) sets valid and
invalid values on the controller while the arm follows a goal circling 4 cm around S (published
every period) and checks, after every set: the reply is successful iff the value is valid (the
rules are written out below, independently of the node), the value took effect or nothing
changed, the commands stay finite and within the limits, the arm was not oscillating before the
set (the loop's own steps < 1 Nm per period), and the command steps by no more than twice the
loop's own steps just before + 0.1 Nm + the change of the control law itself at that state
(Eq. 5's spring and damper with the new gains, see :func:`_law_step`).
"""
import math
import time as wall

import numpy as np
import pytest
import rclpy
import rclpy.impl.rcutils_logger as rcutils_logger
from geometry_msgs.msg import PoseStamped, WrenchStamped
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from rcl_interfaces.msg import ParameterType
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from support import FORCE, PRESS_SIM, START, LogSpy, press_controller

from lwr_hybrid_control import experiment as ex
from lwr_hybrid_control import spatial
from lwr_hybrid_control.controller_node import ControllerNode
from lwr_hybrid_control.harness import System
from lwr_hybrid_control.impedance import cartesian_inertia, damping_design, pose_error
from lwr_hybrid_control.messages import pose_stamped, wrench_stamped

WALL_TIMEOUT = 60.0
NAN, INF, HUGE = float('nan'), float('inf'), 1e300
JOINTS = [f'lwr_joint_{i}' for i in range(1, 8)]
# the arm's reach: no point farther than the sum of the URDF's link offsets (base to TCP) from
# lwr_base_link can be reached: 0.3105 + 0.4 + 0.39 + 0.248 m
REACH = 1.3485
# the LBR's own Cartesian impedance accepts at most 5000 N/m and 300 Nm/rad
MAX_STIFFNESS = (5000.0, 300.0)
MAX_KP, MAX_KI = 1.0, 50.0                      # force gains beyond: unstable (controller_node)

STABLE_STEP = 1.0                               # Nm per period: the storm's arm is not oscillating

rcutils_logger._internal_callers.append(__file__)   # see support.LogSpy


# --------------------------------------------------------------------------- helpers





def _rpy(quaternion):
    return [float(v) for v in spatial.matrix_to_rpy(spatial.quaternion_to_matrix(quaternion))]


def _press_system(context):
    """The force-z set-up of Sec. V-C: frictionless plate below S, s = z, Table II stiffness."""
    return System(context,
                  sim={'initial_tcp_pose': [float(v) for v in START] + _rpy(ex.ORIENTATION_PRESS), **PRESS_SIM},
                  controller=press_controller(),
                  record={'/motor_torques': Float64MultiArray})


def _run(system, t_end):
    system.run_until(t_end, wall_timeout=WALL_TIMEOUT)


def _count(system):
    return len(system.records['/motor_torques'])


def _torques(system, start=0):
    """The 7-value torque commands on the wire (recording order), from record ``start`` on."""
    data = [list(deserialize_message(raw, Float64MultiArray).data)
            for _, raw in system.records['/motor_torques'][start:]]
    return np.array([d for d in data if len(d) == 7]).reshape(-1, 7)


def _assert_sane(system, tau):
    limits = system.sim.physics.torque_limits
    assert np.all(np.isfinite(tau))
    assert np.all(np.abs(tau) <= limits + 1e-9)


def _count_steps(core):
    """Wrap the controller core's control step to record (time, command) of every period it ran
    (the topic also carries the test's own refused commands)."""
    calls = []
    step = core.step

    def counted(theta, theta_dot, time, **kwargs):        # (the node passes checked=True)
        tau = step(theta, theta_dot, time, **kwargs)
        calls.append((time, tau.copy()))
        return tau
    core.step = counted
    return calls


def _pressing(system):
    system.run_until(0.05, wall_timeout=WALL_TIMEOUT)
    system.publish_goal_wrench([0.0, 0.0, FORCE, 0.0, 0.0, 0.0])
    _run(system, 1.5)
    assert system.sim.physics.contact_force_world()[2] == pytest.approx(FORCE, abs=1.0)


def _pose(position, quaternion=ex.ORIENTATION_PRESS, frame='lwr_base_link'):
    return pose_stamped(position, quaternion, frame)


def _wrench(values, frame):
    return wrench_stamped(values, frame)


def _joint_state(positions, velocities, names=JOINTS, stamp_sec=1000):
    msg = JointState()
    msg.header.stamp.sec = stamp_sec                     # far from the loop's: its steps are known
    msg.name = list(names)
    msg.position = [float(v) for v in positions]
    msg.velocity = [float(v) for v in velocities]
    return msg


def _torque_msg(values):
    return Float64MultiArray(data=[float(v) for v in values])


# --------------------------------------------------------------------------- topics


def _topic_cases(theta0):
    """(topic, message, node that must refuse it, words its warning must contain)."""
    far = list(START + [0.1, 0.1, -0.1])
    q = ex.ORIENTATION_PRESS
    zero7 = [0.0] * 7
    return [
        # goal_pose -> controller
        ('goal_pose', _pose([NAN, 0.0, 0.7]), 'controller', ['goal_pose', 'NaN']),
        ('goal_pose', _pose([-0.4, INF, 0.7]), 'controller', ['goal_pose', 'Inf']),
        ('goal_pose', _pose([HUGE, 0.0, 0.7]), 'controller', ['goal_pose', 'reach']),
        ('goal_pose', _pose([10.0, 0.0, 0.7]), 'controller', ['goal_pose', 'reach']),
        ('goal_pose', _pose(far, (NAN, 0.0, 0.0, 1.0)), 'controller', ['goal_pose', 'quaternion']),
        ('goal_pose', _pose(far, (0.0, 0.0, 0.0, 0.0)), 'controller', ['goal_pose', 'zero']),
        ('goal_pose', _pose(far, (0.0, INF, 0.0, 1.0)), 'controller', ['goal_pose', 'quaternion']),
        ('goal_pose', _pose(far, q, 'map'), 'controller', ['goal_pose', "'map'"]),
        ('goal_pose', _pose(far, q, 'lwr_tcp'), 'controller', ['goal_pose', "'lwr_tcp'"]),
        ('goal_pose', PoseStamped(), 'controller', ['goal_pose', 'frame_id']),
        # goal_wrench -> controller
        ('goal_wrench', _wrench([0.0, 0.0, NAN], 'lwr_base_link'), 'controller', ['goal_wrench', 'NaN']),
        ('goal_wrench', _wrench([0.0] * 5 + [INF], 'lwr_base_link'), 'controller', ['goal_wrench', 'Inf']),
        ('goal_wrench', _wrench([0.0, 0.0, HUGE], 'lwr_base_link'), 'controller', ['goal_wrench', 'range']),
        ('goal_wrench', _wrench([0.0, 0.0, 1e5], 'compliant_frame'), 'controller', ['goal_wrench', 'range']),
        ('goal_wrench', _wrench([0.0] * 5 + [1e4], 'lwr_base_link'), 'controller', ['goal_wrench', 'range']),
        ('goal_wrench', _wrench([0.0, 0.0, 20.0], 'lwr_ft_sensor'), 'controller',
         ['goal_wrench', "'lwr_ft_sensor'"]),
        ('goal_wrench', WrenchStamped(), 'controller', ['goal_wrench', 'frame_id']),
        # ft_sensor/wrench (a second publisher beside the simulator's) -> controller
        ('ft_sensor/wrench', _wrench([0.0, 0.0, NAN], 'lwr_ft_sensor'), 'controller',
         ['measured wrench', 'NaN']),
        ('ft_sensor/wrench', _wrench([0.0, INF, 0.0], 'lwr_ft_sensor'), 'controller',
         ['measured wrench', 'Inf']),
        ('ft_sensor/wrench', _wrench([0.0, 0.0, HUGE], 'lwr_ft_sensor'), 'controller',
         ['measured wrench', 'range']),
        ('ft_sensor/wrench', _wrench([0.0, 0.0, 1e5], 'lwr_ft_sensor'), 'controller',
         ['measured wrench', 'range']),
        ('ft_sensor/wrench', _wrench([0.0] * 3 + [0.0, 1e4, 0.0], 'lwr_ft_sensor'), 'controller',
         ['measured wrench', 'range']),
        ('ft_sensor/wrench', _wrench([0.0, 0.0, 5.0], 'lwr_tcp'), 'controller',
         ['measured wrench', "'lwr_tcp'"]),
        ('ft_sensor/wrench', WrenchStamped(), 'controller', ['measured wrench', "''"]),
        # joint_states (a second publisher beside the simulator's) -> controller
        ('joint_states', _joint_state(theta0[:6], zero7[:6], JOINTS[:6]), 'controller',
         ['joint_states', '6 positions']),
        ('joint_states', _joint_state(list(theta0) + [0.0], zero7 + [0.0], JOINTS + ['x']),
         'controller', ['joint_states', '8 positions']),
        ('joint_states', _joint_state(theta0, []), 'controller', ['joint_states', '0 velocities']),
        ('joint_states', _joint_state([NAN] + list(theta0[1:]), zero7), 'controller',
         ['joint_states', 'NaN']),
        ('joint_states', _joint_state(theta0, [0.0] * 6 + [INF]), 'controller', ['joint_states', 'Inf']),
        ('joint_states', _joint_state([HUGE] * 7, zero7), 'controller', ['joint_states', 'range']),
        ('joint_states', _joint_state(list(theta0[:3]) + [1e3] + list(theta0[4:]), zero7),
         'controller', ['joint_states', 'lwr_joint_4', 'range']),
        ('joint_states', _joint_state(theta0, [0.0, 1e3, 0, 0, 0, 0, 0]), 'controller',
         ['joint_states', 'lwr_joint_2', 'speed']),
        ('joint_states', _joint_state(theta0, zero7, list('abcdefg')), 'controller',
         ['joint_states', 'do not match']),
        ('joint_states', _joint_state(theta0, zero7, ['lwr_joint_1'] * 7), 'controller',
         ['joint_states', 'do not match']),
        ('joint_states', JointState(), 'controller', ['joint_states', '0 positions']),
        # motor_torques (a second publisher beside the controller's) -> simulator
        ('motor_torques', _torque_msg([1.0] * 6), 'lwr_sim', ['motor_torques', 'got 6']),
        ('motor_torques', _torque_msg([1.0] * 8), 'lwr_sim', ['motor_torques', 'got 8']),
        ('motor_torques', _torque_msg([0.0] * 3 + [NAN] + [0.0] * 3), 'lwr_sim',
         ['motor_torques', 'NaN/Inf at index [3]']),
        ('motor_torques', _torque_msg([-INF] + [0.0] * 6), 'lwr_sim', ['motor_torques', 'index [0]']),
        ('motor_torques', Float64MultiArray(), 'lwr_sim', ['motor_torques', 'empty']),
        # disturbance -> simulator
        ('disturbance', _wrench([NAN, 0.0, 0.0], 'lwr_base_link'), 'lwr_sim', ['disturbance', 'NaN']),
        ('disturbance', _wrench([0.0] * 4 + [INF, 0.0], 'lwr_tcp'), 'lwr_sim', ['disturbance', 'Inf']),
        ('disturbance', _wrench([0.0, 0.0, HUGE], 'lwr_base_link'), 'lwr_sim', ['disturbance', 'beyond']),
        ('disturbance', _wrench([0.0, 0.0, -1e6], 'lwr_base_link'), 'lwr_sim', ['disturbance', 'beyond']),
        ('disturbance', _wrench([0.0] * 5 + [1e5], 'lwr_ft_sensor'), 'lwr_sim', ['disturbance', 'beyond']),
        ('disturbance', _wrench([0.0, 0.0, -5.0], 'world'), 'lwr_sim', ['disturbance', "'world'"]),
        ('disturbance', WrenchStamped(), 'lwr_sim', ['disturbance', "''"]),
    ]


def test_bad_messages_on_every_topic_are_refused_with_a_reason_and_the_loop_presses_on(ros_context):
    system = _press_system(ros_context)
    spies = {'controller': LogSpy(system.controller), 'lwr_sim': LogSpy(system.sim)}
    core = system.controller._core
    sim = system.sim
    calls = _count_steps(core)
    driver = system.driver
    publishers = {'goal_pose': system.goal_pose_pub, 'goal_wrench': system.goal_wrench_pub,
                  'disturbance': system.disturbance_pub,
                  'ft_sensor/wrench': driver.create_publisher(WrenchStamped, 'ft_sensor/wrench', 10),
                  'joint_states': driver.create_publisher(JointState, 'joint_states', 10),
                  'motor_torques': driver.create_publisher(Float64MultiArray, 'motor_torques', 10)}
    # a message of another type on a topic name, from another participant (one participant
    # cannot even create it): DDS matches by type and never delivers it to the subscription
    other = rclpy.Context()
    rclpy.init(context=other, domain_id=ros_context.get_domain_id())
    stranger = rclpy.create_node('wrong_type_publisher', context=other)
    wrong_type = {topic: stranger.create_publisher(String, topic, 10)
                  for topic in ('goal_pose', 'joint_states', 'motor_torques')}
    try:
        _pressing(system)
        p0 = np.array(sim.physics.tcp_pose()[0])
        goal0 = core.filtered_goal_position.copy()
        wrench0 = core.desired_wrench.copy()
        cases = _topic_cases(sim.physics.theta)
        n_calls0 = len(calls)
        steps0, rejected0 = sim.physics.steps, sim.rejected_commands
        deviation, forces = [], []
        for topic, msg, node, words in cases:
            mark = len(spies[node].records)
            publishers[topic].publish(msg)
            t_end = system.sim_time + 0.005
            while system.sim_time < t_end - 1e-9:
                _run(system, system.sim_time + 0.001)
                deviation.append(np.linalg.norm(np.array(sim.physics.tcp_pose()[0]) - p0))
                forces.append(sim.physics.contact_force_world()[2])
            said = spies[node].since(mark)
            assert any(all(word in text for word in words) for text in said), (topic, msg, words, said)
        # discovery done (the stranger sees the subscriptions), yet its publishers match none
        deadline = wall.monotonic() + 10.0
        while wall.monotonic() < deadline and not all(
                stranger.get_subscriptions_info_by_topic(topic) for topic in wrong_type):
            _run(system, system.sim_time + 0.005)
        assert all(stranger.get_subscriptions_info_by_topic(topic) for topic in wrong_type)
        assert all(publisher.get_subscription_count() == 0 for publisher in wrong_type.values())
        for topic, publisher in wrong_type.items():
            publisher.publish(String(data='not a ' + topic))
        _run(system, system.sim_time + 0.2)
        # the last good state is in force: same goals, same press, the robot where it was
        np.testing.assert_array_equal(core.filtered_goal_position, goal0)     # untouched, not recomputed
        np.testing.assert_array_equal(core.desired_wrench, wrench0)
        assert sim.physics.disturbance is None
        assert max(deviation) < 0.001
        assert min(forces) > FORCE - 1.0 and max(forces) < FORCE + 1.0
        assert sim.physics.contact_force_world()[2] == pytest.approx(FORCE, abs=0.5)
        # the loop ran on: every simulator step answered, no refused joint state answered
        assert sim.rejected_commands - rejected0 == 5
        steps = sim.physics.steps - steps0
        assert steps >= 5 * len(cases) + 200
        assert 1000.0 not in [time for time, _ in calls]      # the refused states' stamp
        assert core.fault_count == 0 and not sim._failed
        tau = np.array([command for _, command in calls[n_calls0:]])
        assert len(tau) >= steps
        _assert_sane(system, tau)
        np.testing.assert_array_equal(sim.command, tau[-1])   # float64 through the topic: the same bits
    finally:
        stranger.destroy_node()
        rclpy.shutdown(context=other)
        system.close()


def test_joint_states_in_another_name_order_give_the_same_command(ros_context):
    """JointState may list the joints in any order (names say which is which): the same state
    sent with joints 2 and 3 swapped in the message must give the same command."""
    controller = ControllerNode(context=ros_context)
    node = rclpy.create_node('joint_order_driver', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(controller)
    executor.add_node(node)
    received = []
    node.create_subscription(Float64MultiArray, 'motor_torques', lambda m: received.append(list(m.data)), 10)
    pub = node.create_publisher(JointState, 'joint_states', 10)
    theta = np.array([0.1, 0.6, -0.2, -1.1, 0.3, 0.9, 0.2])
    theta_dot = np.array([0.01, -0.02, 0.03, 0.0, 0.01, -0.01, 0.02])

    def send(order):
        received.clear()
        pub.publish(_joint_state(theta[order], theta_dot[order], [JOINTS[i] for i in order], 1))
        deadline = wall.monotonic() + 5.0
        while not received and wall.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert received, order
        return np.array(received[0])

    try:
        while pub.get_subscription_count() == 0:
            executor.spin_once(timeout_sec=0.05)
        identity = list(range(7))
        tau_a = send(identity)
        tau_b = send([0, 2, 1, 3, 4, 5, 6])               # same first name, 2 and 3 swapped
        tau_c = send([6, 5, 4, 3, 2, 1, 0])
        tau_d = send(identity)
        # a permutation of the same numbers at the same stamp: the same period, bit for bit
        np.testing.assert_array_equal(tau_b, tau_a)
        np.testing.assert_array_equal(tau_c, tau_a)
        np.testing.assert_array_equal(tau_d, tau_a)
    finally:
        executor.shutdown()
        node.destroy_node()
        controller.destroy_node()


# --------------------------------------------------------------------------- parameters


def _p(name, value, kind=None):
    return Parameter(name, kind, value) if kind is not None else Parameter(name, value=value)


_T = Parameter.Type
_WRONG_TYPE = 'Wrong parameter type'


def _controller_cases():
    """(parameter, words of the reason). Every parameter gets a value of a wrong type; each its
    own wrong lengths, NaN/Inf, huge values and out-of-range values."""
    cases = [
        (_p('selection_vector', [0, 0, 2, 0, 0, 0]), ['selection_vector']),
        (_p('selection_vector', [0, -1, 0, 0, 0, 0]), ['selection_vector']),
        (_p('selection_vector', [0, 0, 1]), ['selection_vector']),
        (_p('selection_vector', [0] * 7), ['selection_vector']),
        (_p('selection_vector', [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]), [_WRONG_TYPE]),
        (_p('selection_vector', 'z'), [_WRONG_TYPE]),
        (_p('selection_vector', [], _T.INTEGER_ARRAY), ['selection_vector']),
        # a general task model (task_model.py): malformed twists/wrenches, and wrenches alone
        (_p('task_twists', [0.0, 0.0, 0.05]), ['task_twists', 'multiple of 6']),
        (_p('task_twists', [0.0, 0.0, NAN, 0.0, 0.0, 1.0]), ['task_twists', 'NaN or Inf', 'column 0, z']),
        (_p('task_twists', [0.0, 0.0, 0.05, 0.0, 0.0, 1.0] * 2), ['task_twists', 'linearly dependent']),
        (_p('task_twists', [0.0] * 6), ['task_twists', 'zero']),
        (_p('task_twists', ['screw'] * 6), [_WRONG_TYPE]),
        (_p('task_wrenches', [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]), ['task_wrenches given without task_twists']),
        (_p('compliant_frame', [0.0] * 5), ['compliant_frame', '6 values']),
        (_p('compliant_frame', [0.0, 0.0, INF, 0.0, 0.0, 0.0]), ['compliant_frame', 'NaN or Inf']),
        (_p('compliant_frame', [HUGE, 0.0, 0.0, 0.0, 0.0, 0.0]), ['compliant_frame', 'reach']),
        (_p('compliant_frame', [0.0, 0.0, 2.0, 0.0, 0.0, 0.0]), ['compliant_frame', 'reach']),
        (_p('compliant_frame', [0.0, 0.0, 0.0, HUGE, 0.0, 0.0]), ['compliant_frame', 'angle']),
        (_p('compliant_frame', [0, 0, 5, 0, 0, 0]), ['compliant_frame', 'reach']),   # ints: doubles
        (_p('compliant_frame', [True] * 6), [_WRONG_TYPE]),
        (_p('compliant_frame', [], _T.DOUBLE_ARRAY), ['compliant_frame', '6 values']),
        (_p('compliant_frame_reference', 'world'), ['compliant_frame_reference', 'task_start', 'base']),
        (_p('compliant_frame_reference', ''), ['compliant_frame_reference']),
        (_p('compliant_frame_reference', 1.0), [_WRONG_TYPE]),
        (_p('stiffness', [1500.0] * 7), ['stiffness', '6 values']),
        (_p('stiffness', [1500.0, NAN, 1500.0, 200.0, 200.0, 200.0]), ['stiffness', 'NaN']),
        (_p('stiffness', [1500.0, 1500.0, -1.0, 200.0, 200.0, 200.0]), ['stiffness', '>= 0']),
        (_p('stiffness', [HUGE] * 6), ['stiffness', '5000']),
        (_p('stiffness', [1e4, 1500.0, 1500.0, 200.0, 200.0, 200.0]), ['stiffness', '5000']),
        (_p('stiffness', [1500.0] * 3 + [1000.0] * 3), ['stiffness', '300']),
        (_p('stiffness', [1500, 1500, 500, 200, 200, 2000]), ['stiffness', '300']),   # ints: doubles
        (_p('stiffness', 'stiff'), [_WRONG_TYPE]),
        (_p('damping_ratio', NAN), ['damping_ratio']),
        (_p('damping_ratio', INF), ['damping_ratio']),
        (_p('damping_ratio', HUGE), ['damping_ratio']),
        (_p('damping_ratio', 7.0), ['damping_ratio']),
        (_p('damping_ratio', -0.1), ['damping_ratio']),
        (_p('damping_ratio', 'critical'), [_WRONG_TYPE]),
        (_p('damping_ratio', [0.7] * 6), [_WRONG_TYPE]),
        (_p('anti_windup', 1), [_WRONG_TYPE]),
        (_p('anti_windup', 'yes'), [_WRONG_TYPE]),
        (_p('nullspace_posture', [0.0] * 6), ['nullspace_posture', '7 values']),
        (_p('nullspace_posture', [NAN] * 7), ['nullspace_posture', 'NaN']),
        (_p('nullspace_posture', [HUGE] * 7), ['nullspace_posture', 'joint limits']),
        (_p('nullspace_posture', [0.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0]), ['nullspace_posture', 'joint limits']),
        (_p('nullspace_posture', ['a'] * 7), [_WRONG_TYPE]),
        (_p('torque_limits', [100.0] * 6), ['torque_limits', '7 values']),
        (_p('torque_limits', [0.0] * 7), ['torque_limits', '> 0']),
        (_p('torque_limits', [200.0] * 7), ['torque_limits', 'effort limits']),
        (_p('torque_limits', [HUGE] * 7), ['torque_limits', 'effort limits']),
        (_p('torque_limits', [NAN] * 7), ['torque_limits', 'NaN']),
        (_p('metric', 'euclid'), ['metric']),
        (_p('metric', ''), ['metric']),
        (_p('metric', 1), [_WRONG_TYPE]),
        (_p('task_filter', 'selection'), ['task_filter', 'kinestatic, selection_matrix']),
        (_p('task_filter', 0.0), [_WRONG_TYPE]),
        (_p('force_application_point', 'elbow'), ['force_application_point']),
        (_p('force_application_point', 0.0), [_WRONG_TYPE]),
        (_p('tool_weight_compensation', 'true'), [_WRONG_TYPE]),
        (_p('joint_stiffness', [1e4] * 6), ['joint_stiffness', '7 values']),
        (_p('joint_stiffness', [0.0] * 7), ['joint_stiffness', '> 0']),
        (_p('joint_stiffness', [NAN] * 7), ['joint_stiffness', 'NaN']),
        (_p('joint_stiffness', [1e-300] * 7), ['joint_stiffness', 'outside [1000, 100000] Nm/rad']),
        (_p('joint_stiffness', [10.0] * 7), ['joint_stiffness', 'outside [1000, 100000] Nm/rad']),
        (_p('joint_stiffness', [2e5] * 7), ['joint_stiffness', 'outside [1000, 100000] Nm/rad']),
    ]
    for name in ('force_kp', 'force_ki', 'integral_limit'):
        cases += [(_p(name, [1.0] * 5), [name, '6 values']),
                  (_p(name, [1.0] * 5 + [NAN]), [name, 'NaN']),
                  (_p(name, [-1.0] + [1.0] * 5), [name, '>= 0']),
                  (_p(name, [1, 1, 1, 1, 1]), [name, '6 values']),    # integers: doubles, 5 of them
                  (_p(name, [True] * 6), [_WRONG_TYPE])]
    cases += [(_p('force_kp', [HUGE] * 6), ['force_kp', f'<= {MAX_KP:g}']),
              (_p('force_kp', [2.0] * 6), ['force_kp', f'<= {MAX_KP:g}']),
              (_p('force_ki', [HUGE] * 6), ['force_ki', f'<= {MAX_KI:g}']),
              (_p('force_ki', [100.0] * 6), ['force_ki', f'<= {MAX_KI:g}'])]
    for name, low in (('nullspace_stiffness', -1.0), ('nullspace_damping', -1.0), ('length_scale', 0.0),
                      ('max_linear_speed', 0.0), ('max_angular_speed', 0.0), ('max_wrench_rate', 0.0),
                      ('ft_timeout', 0.0), ('force_fade_time', -1.0)):
        cases += [(_p(name, value), [name]) for value in (low, NAN, INF, HUGE, -HUGE)]
        cases += [(_p(name, 'fast'), [_WRONG_TYPE]), (_p(name, True), [_WRONG_TYPE])]
    return cases


def _sim_cases():
    cases = [
        (_p('joint_stiffness', [1e4] * 6), ['joint_stiffness', '7']),
        (_p('joint_stiffness', [1e4] * 6 + [0.0]), ['joint_stiffness', '> 0']),
        (_p('joint_stiffness', [1e4] * 6 + [NAN]), ['joint_stiffness']),
        (_p('joint_stiffness', [HUGE] * 7), ['joint_stiffness', 'outside [1000, 100000] Nm/rad']),
        (_p('joint_stiffness', [10.0] * 7), ['joint_stiffness', 'outside [1000, 100000] Nm/rad']),
        (_p('joint_stiffness', [15000.0, 15000.0, 10000.0, 10000.0, 10000.0, 5000.0, 1e5]), ['unstable']),
        (_p('joint_stiffness', 'stiff'), [_WRONG_TYPE]),
        (_p('joint_damping', [1.0] * 8), ['joint_damping', '7']),
        (_p('joint_damping', [-1.0] * 7), ['joint_damping', '>= 0']),
        (_p('joint_damping', [INF] * 7), ['joint_damping']),
        (_p('joint_damping', [HUGE] * 7), ['unstable']),
        # inside [1e3, 1e5] but beyond what 0.25 ms integrates (joint 7 up to ~1.1e4, docs/integration.md);
        # damping is implicit: any finite D_7 is stable (RK4 refused D_7 = 5)
        (_p('joint_stiffness', [15000.0, 15000.0, 10000.0, 10000.0, 10000.0, 5000.0, 3e4]), ['unstable']),
        (_p('tool_mass', 21.0), ['tool_mass']),
        (_p('tool_mass', -1.0), ['tool_mass']),
        (_p('tool_mass', NAN), ['tool_mass']),
        (_p('tool_mass', HUGE), ['tool_mass']),
        (_p('tool_mass', 'heavy'), [_WRONG_TYPE]),
        (_p('tool_compensation', 1), [_WRONG_TYPE]),
        (_p('tool_compensation_mass', 25.0), ['tool_compensation_mass']),
        (_p('tool_compensation_mass', NAN), ['tool_compensation_mass']),
        (_p('tool_compensation_com', [0.0, 0.0]), ['tool_compensation_com', '3']),
        (_p('tool_compensation_com', [0.0, 0.0, NAN]), ['tool_compensation_com']),
        (_p('tool_compensation_com', [0.0, 0.0, HUGE]), ['tool_compensation_com', '1 m']),
        (_p('surface_enabled', 'on'), [_WRONG_TYPE]),
        (_p('surface_enabled', 1), [_WRONG_TYPE]),
        (_p('surface_pose', [0.0] * 5), ['surface_pose', '6']),
        (_p('surface_pose', [-0.25, 0.0, NAN, 0.0, 0.0, 0.0]), ['surface_pose']),
        (_p('surface_pose', [-0.25, 0.0, HUGE, 0.0, 0.0, 0.0]), ['surface_pose', '10 m']),
        (_p('surface_pose', [-0.25, 0.0, 0.66, HUGE, 0.0, 0.0]), ['surface_pose', 'angle']),
        (_p('surface_pose', ['up'] * 6), [_WRONG_TYPE]),
        (_p('hole_enabled', 1), [_WRONG_TYPE]),
        (_p('hole_pose', [0.0] * 5), ['hole_pose', '6']),
        (_p('hole_pose', [-0.55, 0.0, NAN, 0.0, 0.0, 0.0]), ['hole_pose']),
        (_p('hole_pose', [-0.55, 0.0, HUGE, 0.0, 0.0, 0.0]), ['hole_pose', '10 m']),
        (_p('hole_pose', [-0.55, 0.0, 0.3, HUGE, 0.0, 0.0]), ['hole_pose', 'angle']),
        (_p('real_time_factor', 0.0), ['real_time_factor']),
        (_p('real_time_factor', HUGE), ['real_time_factor']),
        (_p('real_time_factor', NAN), ['real_time_factor']),
        (_p('command_timeout', -1.0), ['command_timeout']),
        (_p('command_timeout', INF), ['command_timeout']),
        (_p('command_timeout', 'soon'), [_WRONG_TYPE]),
    ]
    # read at start-up: refused live whatever the value
    for name, value in (('lockstep', False), ('control_period', 0.002), ('physics_substeps', 8),
                        ('republish_period', 0.5), ('rotor_inertia', [0.1] * 7),
                        ('motor_viscous_friction', [0.0] * 7), ('motor_coulomb_friction', [0.0] * 7),
                        ('brake_stiffness', [1e5] * 7), ('brake_damping', [100.0] * 7),
                        ('brake_torque_factor', 2.0), ('surface_size', [1.0, 1.0, 0.1]),
                        ('surface_friction', 0.5), ('contact_solref', [0.01, 1.0]),
                        ('tool', 'peg'), ('peg_radius', 0.005), ('peg_length', 0.05),
                        ('hole_clearance', 0.001), ('hole_depth', 0.05), ('hole_chamfer', 0.002),
                        ('hole_friction', 0.1),
                        ('contact_solimp', [0.9, 0.95, 0.001, 0.5, 2.0]),
                        ('initial_joint_positions', [0.0] * 7),
                        ('initial_tcp_pose', [-0.4, 0.0, 0.7, 0.0, 0.0, 0.0])):
        cases.append((_p(name, value), [name, 'read at start-up']))
    return cases


def _value(node, name):
    value = node.get_parameter_or(name, Parameter(name, Parameter.Type.NOT_SET)).value
    if value is None:                                   # declared by type only (empty default)
        return []
    return list(value) if isinstance(value, (list, tuple)) or hasattr(value, 'tolist') else value


def _same(a, b):
    return np.array_equal(np.asarray(a, dtype=object), np.asarray(b, dtype=object)) or a == b


def test_bad_parameters_of_both_nodes_are_refused_with_a_reason_and_nothing_changes(ros_context):
    system = _press_system(ros_context)
    controller, sim = system.controller, system.sim
    core = controller._core
    try:
        _pressing(system)
        p0 = np.array(sim.physics.tcp_pose()[0])
        n_tau = _count(system)
        config0 = core.config
        physics0 = (sim.physics.joint_stiffness.copy(), sim.physics.joint_damping.copy(),
                    sim.physics.tool_mass, sim.physics.surface)
        controller_cases, sim_cases = _controller_cases(), _sim_cases()
        # every parameter of both nodes has at least one case
        from lwr_hybrid_control.controller_node import _PARAMETERS as controller_parameters
        from lwr_sim.sim_node import _PARAMETERS as sim_parameters
        covered = {p.name for p, _ in controller_cases}
        generic = [name for name in controller_parameters if name not in covered]
        for name in generic:                                  # added later: the generic kinds
            kind = controller_parameters[name][0]
            bad = 1.5 if kind == ParameterType.PARAMETER_STRING else 'wrong'
            controller_cases.append((_p(name, bad), [_WRONG_TYPE]))
        if 'disturbance_point' in sim_parameters:
            sim_cases.append((_p('disturbance_point', 'elbow'), ['disturbance_point', 'elbow']))
        sim_cases += [(_p('clock_period', value), ['clock_period', 'out of range'])
                      for value in (NAN, INF, -1.0, 2.0)]
        covered = {p.name for p, _ in sim_cases}
        assert covered >= {'joint_stiffness', 'joint_damping', 'tool_mass', 'surface_pose', 'lockstep'}
        sim_cases += [(_p(name, 1.5 if sim_parameters[name][0] == ParameterType.PARAMETER_STRING else 'wrong'),
                       [_WRONG_TYPE]) for name in sim_parameters if name not in covered]
        for node, cases in ((controller, controller_cases), (sim, sim_cases)):
            for parameter, words in cases:
                before = _value(node, parameter.name)
                result, = node.set_parameters([parameter])
                assert not result.successful, (node.get_name(), parameter.name, parameter.value)
                for word in words:
                    assert word in result.reason, (parameter.name, parameter.value, result.reason)
                assert _same(_value(node, parameter.name), before), parameter.name
                _run(system, system.sim_time + 0.001)
        # a batch with one bad value changes nothing either (atomic)
        result = controller.set_parameters_atomically(
            [_p('damping_ratio', 1.0), _p('stiffness', [HUGE] * 6)])
        assert not result.successful and 'stiffness' in result.reason
        assert core.config == config0
        assert _value(controller, 'damping_ratio') == 0.7          # the value as set, unchanged
        physics1 = (sim.physics.joint_stiffness, sim.physics.joint_damping, sim.physics.tool_mass,
                    sim.physics.surface)
        np.testing.assert_array_equal(physics1[0], physics0[0])
        np.testing.assert_array_equal(physics1[1], physics0[1])
        assert physics1[2] == physics0[2]
        assert physics1[3][0] == physics0[3][0] and np.array_equal(physics1[3][1], physics0[3][1])
        # still pressing with 10 N where it was, every command finite and within the limits
        _run(system, system.sim_time + 0.2)
        assert np.linalg.norm(np.array(sim.physics.tcp_pose()[0]) - p0) < 0.001
        assert sim.physics.contact_force_world()[2] == pytest.approx(FORCE, abs=0.5)
        tau = _torques(system, n_tau)
        assert len(tau) >= 200
        _assert_sane(system, tau)
        assert core.fault_count == 0 and not sim._failed
        # what the controller accepts on purpose: integers for doubles (ros2 param set ... "[1500,
        # ...]"), taken as the doubles they mean; then the values it had
        for name, value, expected in (('damping_ratio', 1, 1.0), ('force_kp', [1, 0, 0, 0, 0, 0], [1.0] + [0.0] * 5),
                                      ('stiffness', [1500, 1500, 1500, 100, 100, 100], [1500.0] * 3 + [100.0] * 3)):
            before = _value(controller, name)
            result, = controller.set_parameters([_p(name, value)])
            assert result.successful, (name, result.reason)
            assert controller.get_parameter(name).type_ in (Parameter.Type.DOUBLE, Parameter.Type.DOUBLE_ARRAY)
            assert _same(_value(controller, name), expected)
            assert _same(getattr(core.config, name), expected)
            result, = controller.set_parameters([_p(name, before)])
            assert result.successful, (name, result.reason)
        assert core.config == config0
        # what the simulator accepts on purpose: integers for doubles, and the edges of its ranges
        for name, value, expected in (('tool_mass', 1, 1.0), ('joint_stiffness', [10000] * 7, [1e4] * 7),
                                      ('tool_mass', 0.3, 0.3),
                                      ('joint_stiffness', list(physics0[0]), list(physics0[0]))):
            result, = sim.set_parameters([_p(name, value)])
            assert result.successful, (name, result.reason)
            assert _same(_value(sim, name), expected)
        _run(system, system.sim_time + 0.05)
        assert not sim._failed
    finally:
        system.close()


# --------------------------------------------------------------------------- parameter storm


_FINITE = dict(allow_nan=False, allow_infinity=False)
_BAD_FLOATS = st.sampled_from([NAN, INF, -INF, HUGE, -HUGE])


def _vectors(length, low, high):
    return st.lists(st.floats(low, high, **_FINITE), min_size=length, max_size=length)


def _corrupt(valid_vectors, length, bad_value_strategy):
    """A valid vector with one entry replaced by a bad one."""
    return st.tuples(valid_vectors, st.integers(0, length - 1), bad_value_strategy).map(
        lambda t: t[0][:t[1]] + [t[2]] + t[0][t[1] + 1:])


def _wrong_length(valid_vectors):
    return valid_vectors.flatmap(lambda v: st.sampled_from([v[:-1], v + [v[0]], []]))


def _stiffness_valid():
    return st.tuples(_vectors(3, 300.0, MAX_STIFFNESS[0]), _vectors(3, 30.0, MAX_STIFFNESS[1])).map(
        lambda t: t[0] + t[1])


def _stiffness_invalid():
    return st.one_of(
        _corrupt(_stiffness_valid(), 6, st.one_of(_BAD_FLOATS, st.floats(-1e4, -1e-3))),
        _stiffness_valid().flatmap(lambda v: st.sampled_from(
            [[1e4] + v[1:], v[:3] + [400.0, 200.0, 200.0], [HUGE] * 6])),
        _wrong_length(_stiffness_valid()))


def _frame_valid():
    return st.tuples(_vectors(3, -0.3, 0.3), _vectors(3, -math.pi, math.pi)).map(
        lambda t: [float(START[i] + t[0][i]) for i in range(3)] + t[1])


def _frame_invalid():
    return st.one_of(_corrupt(_frame_valid(), 6, _BAD_FLOATS),
                     _frame_valid().flatmap(lambda v: st.sampled_from(
                         [[2.0, 0.0, 0.5] + v[3:], v[:3] + [7.0, 0.0, 0.0]])),
                     _wrong_length(_frame_valid()))


def _gains_valid(high):
    return _vectors(6, 0.0, high)


def _gains_invalid(high):
    return st.one_of(_corrupt(_gains_valid(high), 6, st.one_of(_BAD_FLOATS, st.just(-0.5))),
                     _wrong_length(_gains_valid(high)))


# strategies of (name, type, value, valid)
def _storm_strategies():
    """One parameter set: a parameter drawn uniformly, then a valid or an invalid value (even odds)
    as (name, ROS type, value, valid). Valid values stay where the arm moves smoothly (the edges
    of the ranges are the table test's); invalid ones are of every kind."""
    DA, D, IA, S = (Parameter.Type.DOUBLE_ARRAY, Parameter.Type.DOUBLE, Parameter.Type.INTEGER_ARRAY,
                    Parameter.Type.STRING)

    def typed(kind, strategy):
        return strategy.map(lambda value: (kind, value))

    # val_max may be as large as one likes (1e300 = no limit, as anti_windup: false)
    no_limit = st.sampled_from([NAN, INF, -INF, -HUGE, -0.5])
    table = {   # name: (valid, invalid), each a strategy of (type, value)
        'selection_vector': (
            typed(IA, st.lists(st.integers(0, 1), min_size=6, max_size=6)),
            st.one_of(typed(IA, st.one_of(st.lists(st.integers(0, 1), max_size=5),
                                          st.lists(st.integers(0, 1), min_size=7, max_size=8),
                                          st.lists(st.integers(-3, 3), min_size=6, max_size=6).filter(
                                              lambda v: any(x not in (0, 1) for x in v)))),
                      typed(DA, st.lists(st.floats(0, 1, **_FINITE), min_size=6, max_size=6)))),
        'stiffness': (st.one_of(typed(DA, _stiffness_valid()), st.just((IA, [1500, 1500, 1500, 100, 100, 100]))),
                      st.one_of(typed(DA, _stiffness_invalid()), st.just((S, '1500')),
                                st.just((IA, [1500] * 6)))),        # doubles, 1500 Nm/rad too stiff
        'compliant_frame': (typed(DA, _frame_valid()), typed(DA, _frame_invalid())),
        'compliant_frame_reference': (typed(S, st.sampled_from(['task_start', 'base'])),
                                      st.one_of(typed(S, st.sampled_from(['', 'world', 'Task_Start', 'tcp'])),
                                                st.just((D, 0.0)))),
        'damping_ratio': (typed(D, st.floats(0.4, 2.0, **_FINITE)),
                          st.one_of(typed(D, st.one_of(_BAD_FLOATS, st.floats(5.01, 100.0),
                                                       st.floats(-10.0, -0.01))),
                                    st.just((S, 'critical')))),
        'force_kp': (typed(DA, _gains_valid(MAX_KP)),
                     st.one_of(typed(DA, _gains_invalid(MAX_KP)), st.just((DA, [2 * MAX_KP] * 6)))),
        'force_ki': (typed(DA, _gains_valid(MAX_KI)),
                     st.one_of(typed(DA, _gains_invalid(MAX_KI)), st.just((DA, [2 * MAX_KI] * 6)))),
        'integral_limit': (st.one_of(typed(DA, _vectors(6, 0.0, 500.0)), st.just((DA, [HUGE] * 6))),
                           typed(DA, st.one_of(_corrupt(_vectors(6, 0.0, 500.0), 6, no_limit),
                                               _wrong_length(_vectors(6, 0.0, 500.0))))),
        'anti_windup': (typed(Parameter.Type.BOOL, st.booleans()), st.just((S, 'true'))),
        'length_scale': (typed(D, st.floats(0.1, 10.0, **_FINITE)),
                         typed(D, st.one_of(_BAD_FLOATS, st.just(0.0), st.just(-1.0)))),
        # (the 'delta' metric is valid for some selection vectors only, Sec. III-A: left out)
        'metric': (st.just((S, 'identity')), typed(S, st.sampled_from(['', 'euclidean', 'Δ']))),
    }

    def draw(choice):
        name, valid = choice
        return table[name][0 if valid else 1].map(lambda typed_value: (name, *typed_value, valid))

    return st.tuples(st.sampled_from(sorted(table)), st.booleans()).flatmap(draw)


def _goal(t):
    angle = 2 * math.pi * t / 4.0
    return START + 0.04 * np.array([0.0, math.sin(angle), math.cos(angle) - 1.0])


def _goal_velocity(t):
    angle = 2 * math.pi * t / 4.0
    return 0.04 * (2 * math.pi / 4.0) * np.array([0.0, math.cos(angle), -math.sin(angle)])


def _law_step(core, theta_dot, old, new, task_changed, t):
    """Largest change of a joint's command that the change of the control law itself makes at the
    current state (per joint, through J^T): the spring of Eq. 5 with the new stiffness on the
    current pose error, the damper with the new D_x (designed from the new stiffness and damping
    ratio) on the TCP velocity - absolute (Eq. 5 as printed) or relative to the setpoint's, whichever
    is larger - and, for a new task (selection vector, compliant frame, length scale), the damper
    on a setpoint whose velocity along re-filtered axes may vanish at once (at most the goal's)."""
    J = core.robot.J
    Lambda, Lambda_sqrt = cartesian_inertia(J, core.robot.M_inv)

    def damping(config):
        zeta = np.broadcast_to(np.asarray(config.damping_ratio, dtype=float), (6,))
        return damping_design(Lambda, np.array(config.stiffness), zeta, Lambda_sqrt)

    D_old, D_new = damping(old), damping(new)
    x_tilde = pose_error(core.tcp_position, core.tcp_rotation, core.setpoint_position, core.setpoint_rotation)
    v = J @ theta_dot
    v_d = np.concatenate([_goal_velocity(t), np.zeros(3)])
    dD = D_new - D_old
    spring = np.abs(J.T @ ((np.array(new.stiffness) - np.array(old.stiffness)) * x_tilde))
    damper = np.maximum(np.abs(J.T @ (dD @ v)), np.abs(J.T @ (dD @ (v - v_d))))
    task = np.abs(J.T @ (D_new @ v_d)) if task_changed else np.zeros(len(spring))
    return float((spring + damper + task).max())


def test_parameter_storm_during_motion(ros_context):
    """Random sequences of valid and invalid parameter sets while the arm follows a goal (see the
    module docstring for the invariants); afterwards, back at the defaults, it follows again."""
    # exact sensors: STABLE_STEP and the bounds below measure the law's own steps to ~0.01 Nm; with
    # the sensor model, differentiated encoder counts through the storm's stiffest dampers step the
    # torque by up to ~1 Nm per period (docs/sensing.md), noise, not a limit cycle
    system = System(ros_context,
                    sim={'initial_tcp_pose': [float(v) for v in START] + _rpy(ex.ORIENTATION_MOTION),
                         'ideal_sensors': True},
                    controller={}, record={'/motor_torques': Float64MultiArray})
    controller, core = system.controller, system.controller._core
    limits = np.array(core.config.torque_limits)
    log = {'sets': 0, 'accepted': 0, 'worst': 0.0, 'calm': 0.0}

    def follow(duration):
        t_end = system.sim_time + duration
        while system.sim_time < t_end - 1e-9:
            system.publish_goal_pose(_goal(system.sim_time), ex.ORIENTATION_MOTION)
            _run(system, min(system.sim_time + 0.001, t_end))

    task_fields = ('selection_vector', 'compliant_frame', 'compliant_frame_reference', 'metric', 'length_scale')

    @settings(max_examples=80, deadline=None, derandomize=True, database=None,
              phases=[Phase.explicit, Phase.generate],
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
    @given(st.lists(_storm_strategies(), min_size=1, max_size=4))
    def storm(operations):
        for name, kind, value, valid in operations:
            parameter = Parameter(name, kind, value)
            n_before = _count(system)
            recent = _torques(system, n_before - 11)
            step_recent = float(np.abs(np.diff(recent, axis=0)).max())
            log['calm'] = max(log['calm'], step_recent)
            # stable: following a 6 cm/s goal the loop's own steps stay at ~0.01 Nm; an unstable
            # valid setting shows as a limit cycle (tens to hundreds of Nm per period)
            assert step_recent < STABLE_STEP, (step_recent, core.config)
            old = core.config
            before = _value(controller, parameter.name)
            theta_dot = system.sim.physics.theta_dot
            result, = controller.set_parameters([parameter])
            log['sets'] += 1
            assert result.successful == valid, (parameter.name, parameter.value, result.reason)
            if valid:
                log['accepted'] += 1
                assert _same(_value(controller, parameter.name), parameter.value)
            else:
                assert result.reason
                assert parameter.name in result.reason or _WRONG_TYPE in result.reason \
                    or 'out of range' in result.reason, result.reason
                assert _same(_value(controller, parameter.name), before)
                assert core.config == old
            # the loop's own steps, plus the change of the law (25 % for the state moving on during
            # the one or two periods before the new values act)
            bound = 2.0 * step_recent + 0.1
            if valid:
                bound += 1.25 * _law_step(core, theta_dot, old, core.config, name in task_fields,
                                          system.sim_time)
            follow(0.015)
            tau = _torques(system, n_before - 1)
            assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= limits + 1e-9)
            step = float(np.abs(np.diff(tau[:4], axis=0)).max())
            log['worst'] = max(log['worst'], step / bound)
            assert step <= bound, (parameter.name, parameter.value, step, bound)
            assert core.fault_count == 0, core.last_fault

    try:
        follow(0.5)
        storm()
        # every example makes at least one set (min_size=1): 80 is what the run guarantees (the
        # number of operations hypothesis draws per example varies between runs)
        assert log['sets'] >= 80 and 0.2 < log['accepted'] / log['sets'] < 0.8, log
        # back to the defaults: the arm follows the goal again, nothing was left broken
        results = controller.set_parameters_atomically(
            [Parameter('selection_vector', value=[0] * 6),
             Parameter('compliant_frame', value=[0.0] * 6), Parameter('compliant_frame_reference', value='task_start'),
             Parameter('stiffness', value=[1500.0, 1500.0, 1500.0, 200.0, 200.0, 200.0]),
             Parameter('damping_ratio', value=0.7), Parameter('metric', value='identity'),
             Parameter('length_scale', value=1.0)])
        assert results.successful, results.reason
        follow(1.5)
        p = np.array(system.sim.physics.tcp_pose()[0])
        assert np.linalg.norm(p - _goal(system.sim_time)) < 0.01
        print('storm:', log)
    finally:
        system.close()


def test_integers_for_doubles_at_start_up_are_taken_as_doubles():
    """``ros2 run ... --ros-args -p stiffness:="[1000, ...]" -p damping_ratio:=1``: YAML types these
    as integers; both nodes start with the doubles they mean instead of failing to declare."""
    import os
    import rclpy
    from lwr_hybrid_control.controller_node import ControllerNode
    from lwr_sim.sim_node import SimNode
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']),
               args=['test', '--ros-args', '-p', 'stiffness:=[1000, 1000, 1000, 50, 50, 50]',
                     '-p', 'damping_ratio:=1', '-p', 'joint_damping:=[12, 12, 5, 5, 3, 1, 0]',
                     '-p', 'tool_mass:=1'])
    nodes = []
    try:
        controller = ControllerNode(context=context)
        nodes.append(controller)
        assert controller.get_parameter('stiffness').type_ == Parameter.Type.DOUBLE_ARRAY
        assert list(controller.get_parameter('stiffness').value) == [1000.0] * 3 + [50.0] * 3
        assert controller._core.config.damping_ratio == 1.0
        assert tuple(controller._core.config.stiffness) == (1000.0,) * 3 + (50.0,) * 3
        sim = SimNode(context=context)
        nodes.append(sim)
        assert sim.physics.tool_mass == 1.0
        assert list(sim.physics.joint_damping) == [12.0, 12.0, 5.0, 5.0, 3.0, 1.0, 0.0]
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.shutdown(context=context)
