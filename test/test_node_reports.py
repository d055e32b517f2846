"""What the nodes log: what a user must act on, once, with its end said too; the rest at debug.

* simulator, real time: a lasting rate shortfall (two 1 Hz rate reports in a row below
  RATE_SHORTFALL of the requested rate) is one warning, its end one info; single skipped periods
  are debug only;
* controller: no warning for the start before the first F/T sample (the frozen loop during a
  drop-out is covered by test_faults);
* trajectory: progress at debug, once per segment; the clock not coming: one warning after 2 s,
  one info when it comes;
* a joint_stiffness change in the simulator says that the controller needs the same values;
  both nodes refuse one outside the LWR4 range with the same reason (joint_elasticity).
"""
import pytest
from rclpy.parameter import Parameter

from lwr_hybrid_control import experiment as ex
from lwr_hybrid_control import spatial
from lwr_hybrid_control import trajectory_node as trajectory_module
from lwr_hybrid_control.controller_node import ControllerNode
from lwr_hybrid_control.harness import System
from lwr_hybrid_control.joint_elasticity import JOINT_STIFFNESS_RANGE, joint_stiffness_problem
from lwr_hybrid_control.trajectory_node import TrajectoryNode
from lwr_sim.sim_node import RATE_SHORTFALL, SimNode
from support import PRESS_SIM, FORCE, LogSpy, press_controller

WALL_TIMEOUT = 120.0


def _warnings(spy):
    return spy.texts('warning') + spy.texts('warn')


def test_simulator_reports_a_lasting_rate_shortfall_once_and_its_end(ros_context):
    sim = SimNode(context=ros_context)                   # real time (lockstep false)
    spy = LogSpy(sim)
    try:
        low = RATE_SHORTFALL - 0.05
        sim._report_shortfall(0.99, 0.0)
        sim._report_shortfall(low, 1.0)                  # one report below: a bad second, no word
        assert _warnings(spy) == []
        sim._report_shortfall(0.99, 2.0)
        for t in (3.0, 4.0, 5.0, 6.0):                   # four in a row: one warning
            sim._report_shortfall(low, t)
        warnings = _warnings(spy)
        assert len(warnings) == 1 and f'{low:.2f} of the requested rate' in warnings[0]
        sim._report_shortfall(0.99, 7.0)
        back = [text for text in spy.texts('info') if 'back at' in text]
        assert back == ['real time: back at 0.99 of the requested rate after 4 s']
        assert len(_warnings(spy)) == 1
    finally:
        sim.destroy_node()


def test_simulator_skipped_periods_are_debug_only(ros_context):
    sim = SimNode(context=ros_context)
    spy = LogSpy(sim)
    try:
        sim._schedule.tick = lambda now, steps: (1, 5)   # 6 periods due: one run, five skipped
        sim._pace()
        assert any(level == 'debug' and 'skipping 5' in text for level, text in spy.records)
        assert _warnings(spy) == []
    finally:
        sim.destroy_node()


def test_trajectory_progress_is_debug_once_per_segment(ros_context):
    node = TrajectoryNode(context=ros_context, parameter_overrides=[Parameter('segment_duration', value=0.05)])
    spy = LogSpy(node)
    try:
        for _ in range(40):                              # wall clock, ~1 ms apart: segment 0 (maybe 1)
            node._on_timer()
        progress = [(level, text) for level, text in spy.records if 'segment' in text]
        assert progress and all(level == 'debug' for level, _ in progress)
        assert len(progress) == len({text.split(':')[0].split(',')[1] for _, text in progress})
        assert spy.texts('info') == [] and _warnings(spy) == []
    finally:
        node.destroy_node()


def test_trajectory_waiting_for_the_clock_is_one_warning_and_one_info(ros_context, monkeypatch):
    wall = [100.0]
    monkeypatch.setattr(trajectory_module.time, 'monotonic', lambda: wall[0])
    node = TrajectoryNode(context=ros_context, parameter_overrides=[Parameter('use_sim_time', value=True)])
    spy = LogSpy(node)
    try:
        for step in range(40):                           # 4 s without /clock
            wall[0] = 100.0 + 0.1 * step
            node._on_timer()
        warnings = _warnings(spy)
        assert len(warnings) == 1 and 'waiting for the clock' in warnings[0] and 'simulator' in warnings[0]
        node.set_parameters([Parameter('use_sim_time', value=False)])    # the clock has a time now
        wall[0] = 104.0
        node._on_timer()
        assert [text for text in spy.texts('info') if 'clock received' in text] == [
            'clock received after 4.0 s: playing the path']
        assert len(_warnings(spy)) == 1
    finally:
        node.destroy_node()


@pytest.mark.parametrize('stiffness', [[500.0] * 7, [10.0] * 7, [2e5] * 7,
                                       [15000.0, 15000.0, 10000.0, 10000.0, 10000.0, 5000.0, 999.0]])
def test_both_nodes_refuse_a_joint_stiffness_outside_the_lwr4_range_alike(ros_context, stiffness):
    reason = joint_stiffness_problem(stiffness)
    assert reason and f'[{JOINT_STIFFNESS_RANGE[0]:g}, {JOINT_STIFFNESS_RANGE[1]:g}] Nm/rad' in reason
    sim, controller = SimNode(context=ros_context), ControllerNode(context=ros_context)
    try:
        for node in (sim, controller):
            before = list(node.get_parameter('joint_stiffness').value)
            result, = node.set_parameters([Parameter('joint_stiffness', value=stiffness)])
            assert not result.successful and result.reason == reason, (node.get_name(), result.reason)
            assert list(node.get_parameter('joint_stiffness').value) == before
    finally:
        sim.destroy_node()
        controller.destroy_node()


def test_joint_stiffness_changed_in_contact_and_set_back_on_both_nodes(ros_context):
    """In range, while pressing 10 N: both nodes take a softer K and the default again (the
    default could not be set back in contact before); the simulator says that the controller
    needs the same values; the press is back at 10 N after each change."""
    rpy = spatial.matrix_to_rpy(spatial.quaternion_to_matrix(ex.ORIENTATION_PRESS))
    sim = {**PRESS_SIM, 'initial_tcp_pose': [float(v) for v in ex.START] + [float(v) for v in rpy]}
    system = System(ros_context, sim=sim, controller=press_controller())
    sim_spy = LogSpy(system.sim)
    try:
        system.run_until(0.05, wall_timeout=WALL_TIMEOUT)
        system.publish_goal_wrench([0.0, 0.0, FORCE, 0.0, 0.0, 0.0])
        system.run_until(3.0, wall_timeout=WALL_TIMEOUT)
        default = list(system.sim.get_parameter('joint_stiffness').value)
        soft = [JOINT_STIFFNESS_RANGE[0] * 3] * 7
        for stiffness, t_end in ((soft, 4.0), (default, 5.0)):
            for node in (system.sim, system.controller):
                result, = system.set_parameters(node, joint_stiffness=stiffness)
                assert result.successful, (node.get_name(), result.reason)
            forces = []
            while system.sim_time < t_end - 1e-9:
                system.run_until(system.sim_time + 0.01, wall_timeout=WALL_TIMEOUT)
                forces.append(float(system.sim.physics.contact_force_world()[2]))
            assert list(system.sim.physics.joint_stiffness) == stiffness
            # the plant's joints change stiffness at once: the links settle by g/K within a few
            # periods (~1 cm at the TCP for 15000 -> 3000 Nm/rad) and the tool bounces; what counts
            # is that both nodes take it and the press is back within the second
            assert abs(forces[-1] - FORCE) < 1.0, forces[-10:]
        notes = [text for text in _warnings(sim_spy) if 'same joint_stiffness' in text]
        assert len(notes) == 2
    finally:
        system.close()
