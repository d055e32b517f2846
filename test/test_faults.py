"""Faults in the closed loop (issue 6): sensor drop-outs, lost messages, node restarts, contact loss
and a disturbance spike, with the simulator and the controller in lock-step in one process.

Each test checks the physical result in the simulator (true contact force, true TCP pose) and the
torque commands the simulator received. "No jump" is measured against the loop itself: the largest
change of the command between two control periods in a window just before the fault (the steps the
controller makes anyway, e.g. from contact chatter), with a bound ``2 x that + 0.1 Nm``; where a
fault could plausibly cause a jump (a non-bumpless force law, a new controller that does not anchor
at the current pose) the test also shows that jump would exceed the bound, so the check has teeth.

How a sensor or a cable is cut: nothing in the nodes switches a topic off, so the controller is
created with two ROS remappings (``joint_states`` -> ``gate/joint_states``, ``ft_sensor/wrench`` ->
``gate/ft_sensor/wrench``) and a relay in the test (:class:`_Gate`) forwards the simulator's messages,
serialized as they are, unless it is told to drop them: a switch in the cable between the two
nodes. Neither node is modified or reaches into the other; the remapping is the standard ROS one
(``--ros-args -r``), passed through the harness's ``ControllerNode`` constructor. In lock-step the
relay forwards each message before the simulator can publish the next state, so the loop behaves
as without it (checked: contact settles at the same 10 N).
"""
import functools
import re
import time as wall

import numpy as np
import pytest
import rclpy.impl.rcutils_logger as rcutils_logger
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from geometry_msgs.msg import WrenchStamped

from numerics import EPS
from support import FORCE, PRESS_SIM, START, LogSpy, press_controller, sample

from lwr_hybrid_control import experiment as ex
from lwr_hybrid_control import harness, spatial
from lwr_hybrid_control.controller_node import ControllerNode
from lwr_hybrid_control.hybrid_controller import ControllerConfig
from lwr_sim.sim_node import SimNode

SETTLED = 1.5                                   # s: the press has settled by then
FT_TIMEOUT = 0.05                               # s, config/controller.yaml ft_timeout
KP = ex.FORCE_GAINS['force_kp'][2]              # 0.5, the force law's P gain along z
P_CUTOFF = ControllerConfig().force_p_filter_cutoff   # Hz, the P path's low-pass (20 Hz)
WALL_TIMEOUT = 60.0                             # s of wall time per run_until: a stuck loop fails
GATE_REMAPS = ('--ros-args', '-r', 'joint_states:=gate/joint_states',
               '-r', 'ft_sensor/wrench:=gate/ft_sensor/wrench')

# the log spy below adds a frame between the node and rclpy's logger: rclpy skips the frames of
# files in this list when it identifies the caller of a throttled message (its documented hook)
rcutils_logger._internal_callers.append(__file__)


# --------------------------------------------------------------------------- helpers





class _Gate:
    """A switch in a cable: relays ``topic`` to ``gate/<topic>`` unless ``closed``."""

    def __init__(self, node, msg_type, topic):
        self.closed = False
        self.relayed = self.dropped = 0
        self.on_drop = None
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._pub = node.create_publisher(msg_type, f'gate/{topic}', qos)
        node.create_subscription(msg_type, topic, self._relay, qos, raw=True)

    def _relay(self, data):
        if self.closed:
            self.dropped += 1
            if self.on_drop is not None:
                self.on_drop()
        else:
            self.relayed += 1
            self._pub.publish(data)


def _rpy(quaternion):
    return [float(v) for v in spatial.matrix_to_rpy(spatial.quaternion_to_matrix(quaternion))]


def _sim_values(orientation, **extra):
    values = {'lockstep': True, 'initial_tcp_pose': [float(v) for v in START] + _rpy(orientation)}
    values.update(extra)
    return values


def _system(context, orientation, sim=None, controller=None):
    """Lock-stepped system starting at S with the given tool orientation; records the torques."""
    return harness.System(context, sim=_sim_values(orientation, **(sim or {})),
                          controller=controller or {},
                          record={'/motor_torques': Float64MultiArray})


def _press_system(context, **controller):
    """The force-z set-up of Sec. V-C: frictionless plate below S, s = z, Table II stiffness."""
    return _system(context, ex.ORIENTATION_PRESS, sim=PRESS_SIM, controller=press_controller(**controller))


def _gated_press_system(context, monkeypatch):
    """The press set-up with the controller's sensor inputs behind :class:`_Gate` relays."""
    monkeypatch.setattr(harness, 'ControllerNode',
                        functools.partial(ControllerNode, cli_args=list(GATE_REMAPS)))
    system = _press_system(context)
    gates = {'ft': _Gate(system.driver, WrenchStamped, 'ft_sensor/wrench'),
             'joints': _Gate(system.driver, JointState, 'joint_states')}
    return system, gates


def _run(system, t_end):
    system.run_until(t_end, wall_timeout=WALL_TIMEOUT)


def _spin_wall(system, seconds):
    """Spin for ``seconds`` of wall time (the simulated time need not move)."""
    deadline = wall.monotonic() + seconds
    while wall.monotonic() < deadline:
        system.executor.spin_once(timeout_sec=0.02)


def _sample(system, t_end, dt, probe):
    """Run to ``t_end`` in steps of ``dt``; returns (times, [probe() after each step])."""
    return sample(system, t_end, dt, probe, _run)


def _contact_z(system):
    return float(system.sim.physics.contact_force_world()[2])


def _tcp(system):
    return np.array(system.sim.physics.tcp_pose()[0])


def _torques(system):
    """7-column torque commands as received by the simulator's subscription (recording order)."""
    data = [list(m.data) for _, m in system.messages('/motor_torques')]
    return np.array([d for d in data if len(d) == 7]).reshape(-1, 7)


def _max_step(tau):
    return float(np.abs(np.diff(tau, axis=0)).max()) if len(tau) > 1 else 0.0


def _bound(before):
    """Largest torque step allowed at a fault, from the largest one in a window before it."""
    return 2.0 * before + 0.1


def _settle_press(system):
    _run(system, 0.05)
    system.publish_goal_wrench([0.0, 0.0, FORCE, 0.0, 0.0, 0.0])
    _run(system, SETTLED)
    assert _contact_z(system) == pytest.approx(FORCE, abs=1.0)


def _within_limits(system, tau):
    limits = system.sim.physics.torque_limits
    return bool(np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= limits + 1e-9))


def _z_force_torque(system, force):
    """|J^T f| along z at the current pose: the torque change a z force change ``force`` makes."""
    J = system.controller._core.robot.J
    return float(np.abs(J[2] * force).max())


# --------------------------------------------------------------------------- 1. F/T drop-out


def test_ft_dropout_in_contact_freezes_the_force_loop_and_resumes_without_a_jump(ros_context,
                                                                               monkeypatch):
    """The F/T data stops for 0.3 s while pressing with 10 N, and the goal is raised to 20 N
    meanwhile. Blind, the force loop must not act (integral held, ft_stale flagged, warning):
    the plate still feels 10 N. When data returns the force error is -10 N at once; the force
    law re-initialises its integral (bumpless), so the command does not step by K_p x 10 N, and
    the contact then reaches the new goal."""
    system, gates = _gated_press_system(ros_context, monkeypatch)
    spy = LogSpy(system.controller)
    core = system.controller._core
    try:
        _settle_press(system)
        assert gates['ft'].relayed > 1000                       # the relay carried the press
        n_before = len(_torques(system))
        _run(system, SETTLED + 0.3)
        step_before = _max_step(_torques(system)[n_before:])

        gates['ft'].closed = True                               # the sensor goes quiet
        t_drop = system.sim_time
        _run(system, t_drop + FT_TIMEOUT + 0.005)
        assert core.ft_stale
        frozen_integral = core.force_integral
        system.publish_goal_wrench([0.0, 0.0, 2 * FORCE, 0.0, 0.0, 0.0])
        t_resume = t_drop + 0.3
        t, probes = _sample(system, t_resume, 0.002,
                            lambda: (core.ft_stale, core.force_integral, _contact_z(system)))
        assert all(stale for stale, _, _ in probes)
        assert any('force loop frozen' in text for text in spy.texts())    # reported after 0.1 s
        assert all(np.array_equal(integral, frozen_integral) for _, integral, _ in probes)   # held, untouched
        forces = np.array([force for _, _, force in probes])
        assert np.abs(forces - FORCE).max() < 1.0          # still 10 N: the goal is not acted on
        assert core.desired_wrench[2] == pytest.approx(2 * FORCE)   # though it has been taken
        assert gates['ft'].dropped > 250

        n_resume = len(_torques(system))
        gates['ft'].closed = False                              # data returns
        _run(system, t_resume + 0.05)
        assert not core.ft_stale
        # reported once when it began and once when it ended, nothing at the start
        frozen = [text for text in spy.texts() if 'force loop frozen' in text]
        resumed = [text for text in spy.texts('info') if 'force loop resumed' in text]
        assert len(frozen) == 1 and len(resumed) == 1, (frozen, resumed)
        frozen_for = float(re.search(r'after ([0-9.]+) s', resumed[0]).group(1))
        assert frozen_for == pytest.approx(0.3 - FT_TIMEOUT, abs=0.01)   # stale from t_drop + timeout
        tau = _torques(system)
        step_at_resume = _max_step(tau[n_resume - 1:])
        # a force law that simply resumed would step by K_p x (-10 N) along z at once
        naive = _z_force_torque(system, KP * FORCE)
        assert _bound(step_before) < 0.5 * naive, (step_before, naive)
        assert step_at_resume <= _bound(step_before), (step_at_resume, step_before, naive)
        t, forces = _sample(system, t_resume + 1.2, 0.001, lambda: _contact_z(system))
        settled = np.array(forces)[t > t_resume + 1.0]
        assert settled.mean() == pytest.approx(2 * FORCE, abs=0.5)
        assert _within_limits(system, _torques(system))
    finally:
        system.close()


# --------------------------------------------------------------------------- 2. joint states


def test_joint_states_stop_and_resume(ros_context, monkeypatch):
    """(a) The joint states stop reaching the controller for 0.5 s of wall time: it publishes
    nothing (it has nothing to compute from) and the lock-stepped simulator waits; the loop
    picks up by itself from the simulator's re-published state, without a step.
    (b) A 40 ms black-out as in real time: the plant runs on under the last command (the
    real-time simulator brakes only after command_timeout = 50 ms) while the controller is blind;
    it then sees a state 40 ms newer than its last (its integration step is clamped to 20 ms) and
    must not jump either: its command may change by what 40 periods of undisturbed control change
    it, not more, and the press holds throughout."""
    system, gates = _gated_press_system(ros_context, monkeypatch)
    try:
        _settle_press(system)
        n0 = len(_torques(system))
        _run(system, SETTLED + 0.3)
        tau = _torques(system)
        step_before = _max_step(tau[n0:])
        change_40 = float(np.abs(tau[n0 + 40:] - tau[n0:-40]).max())   # over 40 periods

        # (a) a black-out: nothing arrives, nothing is sent, nothing moves
        gates['joints'].closed = True
        _spin_wall(system, 0.05)                                # the answer in flight lands
        steps, p0, n_sent = system.sim.physics.steps, _tcp(system), len(_torques(system))
        _spin_wall(system, 0.5)
        assert gates['joints'].dropped >= 3                     # re-published states, dropped
        assert len(_torques(system)) == n_sent                  # the controller sent nothing
        assert system.sim.physics.steps == steps                # lock-step: the plant waited
        np.testing.assert_array_equal(_tcp(system), p0)        # no step: the same state
        gates['joints'].closed = False
        t_resume = system.sim_time
        _run(system, t_resume + 0.2)                            # it picked up by itself
        tau = _torques(system)
        assert _max_step(tau[n_sent - 1:]) <= _bound(step_before)
        assert _contact_z(system) == pytest.approx(FORCE, abs=1.0)

        # (b) the plant runs on for 40 periods under the held command, the controller blind
        held_pub = system.driver.create_publisher(Float64MultiArray, 'motor_torques', 10)
        held = {'count': 0}

        def hold():
            if held['count'] < 40:
                held['count'] += 1
                held_pub.publish(Float64MultiArray(data=system.sim.command.tolist()))

        gates['joints'].closed = True
        _spin_wall(system, 0.05)                                # the answer in flight lands
        n_blind = len(_torques(system))
        t_blind, steps_blind = system.sim_time, system.sim.physics.steps
        gates['joints'].on_drop = hold                          # the next re-publish starts it
        deadline = wall.monotonic() + 10.0
        while system.sim.physics.steps < steps_blind + 40 and wall.monotonic() < deadline:
            system.executor.spin_once(timeout_sec=0.02)
        _spin_wall(system, 0.05)                                # nothing more comes
        # steps × period vs t + 0.04: one rounding of |t| each
        assert system.sim_time == pytest.approx(t_blind + 0.040, abs=2 * EPS * (t_blind + 0.040))
        assert len(_torques(system)) - n_blind == 40            # only the held commands
        forces_blind = _contact_z(system)
        gates['joints'].closed = False
        _run(system, t_blind + 0.040 + 0.3)
        tau = _torques(system)
        step_at_resume = float(np.abs(tau[n_blind + 40] - tau[n_blind + 39]).max())
        assert step_at_resume <= 2.0 * change_40 + 0.1, (step_at_resume, change_40)
        assert _max_step(tau[n_blind + 40:]) <= _bound(step_before)
        assert forces_blind == pytest.approx(FORCE, abs=1.0)
        assert _contact_z(system) == pytest.approx(FORCE, abs=1.0)
        assert _within_limits(system, tau)
    finally:
        system.close()


# --------------------------------------------------------------------------- 3. controller restart


def test_controller_restarted_while_the_simulator_runs_takes_over_at_the_current_pose(ros_context):
    """The arm has moved 5 cm to a goal and holds there; the controller is destroyed and, after
    0.3 s of wall time, a new one (default parameters, it has not seen the goal) is created. The
    lock-stepped simulator waits meanwhile; the new controller anchors its task at the pose it
    finds (not at S, not at a goal it never saw): the tool stays within 2 mm, and its first
    command is the old controller's last to within 0.5 Nm."""
    system = _system(ros_context, ex.ORIENTATION_MOTION)
    try:
        _run(system, 0.05)
        goal = START + [0.0, 0.05, -0.03]
        system.publish_goal_pose(goal, ex.ORIENTATION_MOTION)
        _run(system, 1.5)
        p_restart = _tcp(system)
        assert np.linalg.norm(p_restart - goal) < 0.003        # it got there
        old = system.controller
        tau_old = old._core.tau.copy()
        system.executor.remove_node(old)
        old.destroy_node()
        _spin_wall(system, 0.05)                               # its last answer lands
        n_old = len(_torques(system))
        steps = system.sim.physics.steps
        _spin_wall(system, 0.3)
        assert system.sim.physics.steps == steps               # the simulator waited
        assert len(_torques(system)) == n_old
        new = ControllerNode(context=system.driver.context,
                             parameter_overrides=[Parameter('use_sim_time', value=True)])
        system.controller = new
        system.executor.add_node(new)
        t_restart = system.sim_time
        t, p = _sample(system, t_restart + 1.0, 0.005, lambda: _tcp(system))
        p = np.array(p)
        assert np.linalg.norm(p - p_restart, axis=1).max() < 0.002
        assert np.linalg.norm(new._core.setpoint_position - p_restart) < 0.001
        tau = _torques(system)
        assert len(tau) - n_old >= 990
        # the first command of the new controller is the old one's to within 0.5 Nm (what differs
        # is history: the old one's posture spring, its damping state); one anchored at S
        # instead of here would pull with K x 5.8 cm, i.e. tens of Nm
        first_step = float(np.abs(tau[n_old] - tau_old).max())
        J = new._core.robot.J
        at_start = float(np.abs(J[:3].T @ (1500.0 * (START - p_restart))).max())
        assert first_step <= 0.5 < 0.05 * at_start, (first_step, at_start)
        assert _within_limits(system, tau)
        assert new._core.fault_count == 0
    finally:
        system.close()


# --------------------------------------------------------------------------- 4. plate removed


def test_plate_removed_in_contact_then_the_robot_is_brought_back(ros_context):
    """Pressing with 10 N, the plate is switched off (surface_enabled: false, the plate vanishes;
    test_closed_loop moves it away instead and checks the anti-windup travel). The sensor reads
    the loss at once, the command changes by no more than the P term's reaction to a 10 N error,
    the tool sinks along z (bounded by the anti-windup), and the user can recover: z back to motion
    control (bumpless) and a goal at S bring the tool back to S."""
    # exact sensors: the count of steps below presumes the loss read in one period (measured by the
    # sensor model, the P term's answer is spread over ~3 periods of the low-passes, none > 1/4)
    system = _system(ros_context, ex.ORIENTATION_PRESS, sim={**PRESS_SIM, 'ideal_sensors': True},
                     controller=press_controller())
    core = system.controller._core
    try:
        _settle_press(system)
        n0 = len(_torques(system))
        _run(system, SETTLED + 0.3)
        step_before = _max_step(_torques(system)[n0:])
        p_loss = _tcp(system)
        n_loss = len(_torques(system))
        results = system.set_parameters(system.sim, surface_enabled=False)
        assert results[0].successful, results[0].reason
        t_loss = system.sim_time
        _run(system, t_loss + 0.01)
        assert _contact_z(system) == 0.0
        # the sensor shows the loss at once: 10 N -> what the falling 0.3 kg tool's inertia reads
        assert abs(core.measured_wrench_compliant[2]) < 2.0
        assert not core.ft_stale
        t, p = _sample(system, t_loss + 1.5, 0.01, lambda: _tcp(system))
        p = np.array(p)
        tau = _torques(system)
        # the force law's own answers: the P term's to the 10 N error at the loss, and its removal
        # when the integral passes val_max (Sec. IV-B as printed zeroes the error for the P and
        # the I term alike); each is K_p x 10 N along z, spread by the P path's low-pass
        # (force_p_filter_cutoff) over ~1/(2 pi f_c): its first period takes the fraction
        # a = 1 - exp(-2 pi f_c dt) of it (0.118 at 20 Hz), the largest step there is. Without the
        # low-pass the two answers came as two steps of the whole K_p x 10 N each.
        reaction = _z_force_torque(system, KP * 1.1 * FORCE)
        a = 1.0 - np.exp(-2.0 * np.pi * P_CUTOFF * 0.001)
        steps = np.abs(np.diff(tau[n_loss - 1:], axis=0)).max(axis=1)
        assert steps.max() <= a * reaction + _bound(step_before), (steps.max(), a * reaction)
        assert steps.max() >= 0.5 * a * reaction, (steps.max(), a * reaction)   # the answer came
        # sinking along z: x and y move only by the arm's inertial coupling (< 5 % of the travel)
        assert np.abs(p[:, :2] - p_loss[:2]).max() < 0.01
        travel = p_loss[2] - p[:, 2]
        assert 0.1 < travel[-1] and travel.max() < 0.25           # towards val_max / K_z = 0.2 m
        assert _within_limits(system, tau)

        results = system.set_parameters(system.controller, selection_vector=[0] * 6)
        assert results[0].successful, results[0].reason
        system.publish_goal_pose(START, ex.ORIENTATION_PRESS)
        t_back = system.sim_time
        # the hand-over (task_transition) puts the setpoint on the sunk TCP and hands its 100 N
        # spring to the force law, which held -100 N: the two cancel, the tool stays, and the goal
        # brings it back like any goal 0.2 m away (0.33 s at max_linear_speed, then the overshoot
        # of stopping from 0.6 m/s at K_z 500, 2.5 cm, settles) into the dead band of the motors'
        # Coulomb friction (0.1-0.5 Nm, config/sim.yaml, over levers of ~0.5 m: 1-2 N, up to 4 mm at
        # K_z 500 and 1.3 mm at K_x, K_y 1500, per axis; it stops 3.5-3.8 mm above S coming from above,
        # 2 mm below coming from below, 1 mm off in x and y)
        _run(system, t_back + 1.6)
        off = np.abs(_tcp(system) - START)
        assert off[2] < 2.0 / 500.0 and off[:2].max() < 2.0 / 1500.0, off
        # bumpless: the force law's output and the spring move together, the setpoint rate-limited
        assert _max_step(_torques(system)[len(tau) - 1:]) < 0.5 * reaction
    finally:
        system.close()


# --------------------------------------------------------------------------- 5. disturbance spike


def test_disturbance_spike_in_contact_the_robot_recovers(ros_context):
    """A 200 N push for 10 ms (up and sideways, at the TCP) while pressing with 10 N: the ball is
    knocked off the plate and lands again. The commands stay finite and well within the limits, the
    simulation stays sound, and within a second the tool is back where it was (2 mm), pressing with
    10 N again."""
    system = _press_system(ros_context)
    try:
        _settle_press(system)
        p0 = _tcp(system)
        t_push = system.sim_time
        system.push([120.0, 0.0, 160.0])
        _run(system, t_push + 0.010)
        system.push([0.0, 0.0, 0.0])
        t, probes = _sample(system, t_push + 1.2, 0.002,
                            lambda: (_tcp(system), _contact_z(system)))
        p = np.array([probe[0] for probe in probes])
        f = np.array([probe[1] for probe in probes])
        assert np.linalg.norm(p - p0, axis=1).max() > 0.002       # it was knocked away
        assert np.any(f[t < t_push + 0.1] == 0.0)                 # off the plate
        late = t > t_push + 1.0
        assert np.linalg.norm(p[late] - p0, axis=1).max() < 0.002
        assert f[late].mean() == pytest.approx(FORCE, abs=0.5)
        tau = _torques(system)
        assert _within_limits(system, tau)
        # absorbed without driving a motor into its limit (it peaks at about half of it)
        assert (np.abs(tau) / system.sim.physics.torque_limits).max() < 0.9
        assert not system.sim._failed and not system.controller._core.ft_stale
    finally:
        system.close()


# --------------------------------------------------------------------------- 6. simulator restart


def test_simulator_restarted_under_a_running_controller(ros_context):
    """The simulator is destroyed while the controller holds the arm at S, and a new one starts
    at the same pose (its clock restarts at 0). The controller, which keeps running, publishes
    nothing while there is no plant, then serves the new one: no exception in its control step,
    finite commands within the limits, the arm still at S, and no step in the command (same
    state, same command)."""
    sim_values = _sim_values(ex.ORIENTATION_MOTION)
    system = _system(ros_context, ex.ORIENTATION_MOTION)
    core = system.controller._core
    try:
        _run(system, 0.3)
        n0 = len(_torques(system))
        _run(system, 0.5)
        step_before = _max_step(_torques(system)[n0:])
        old = system.sim
        system.executor.remove_node(old)
        old.destroy_node()
        _spin_wall(system, 0.05)                                  # answers in flight land
        n_old = len(_torques(system))
        _spin_wall(system, 0.3)
        assert len(_torques(system)) == n_old                     # no plant, no commands
        new = SimNode(context=system.driver.context,
                      parameter_overrides=[Parameter(k, value=v) for k, v in sim_values.items()])
        system.sim = new
        system.executor.add_node(new)
        assert new.sim_time_ns == 0
        t, p = _sample(system, 1.0, 0.01, lambda: _tcp(system))
        assert new.accepted_commands == new.physics.steps == 1000
        tau = _torques(system)
        assert len(tau) - n_old >= 1000
        assert np.linalg.norm(np.array(p) - START, axis=1).max() < 0.002
        assert _max_step(tau[n_old - 1:]) <= _bound(step_before)
        assert _within_limits(system, tau)
        assert core.fault_count == 0, core.last_fault
    finally:
        system.close()
