"""The command-line client against running nodes, over ROS 2 (topics and parameter services)."""
import threading

import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from lwr_hybrid_control import cli
from lwr_hybrid_control.controller_node import ControllerNode
from lwr_sim.sim_node import SimNode


@pytest.fixture
def running_nodes(ros_context):
    """A controller and a (lock-stepped, hence idle) simulator spinning in a background thread."""
    controller = ControllerNode(context=ros_context)
    sim = SimNode(context=ros_context, parameter_overrides=[Parameter('lockstep', value=True)])
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(controller)
    executor.add_node(sim)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    yield controller, sim
    executor.shutdown(timeout_sec=2.0)
    thread.join(timeout=5.0)
    controller.destroy_node()
    sim.destroy_node()


def test_selection_vector_is_set_through_the_parameter_service(running_nodes, capsys):
    controller, _ = running_nodes
    assert cli.main(['selection', '0', '0', '1', '0', '0', '0']) == 0
    assert list(controller.get_parameter('selection_vector').value) == [0, 0, 1, 0, 0, 0]
    assert list(controller._core.config.selection_vector) == [0, 0, 1, 0, 0, 0]
    assert 'set' in capsys.readouterr().out


def test_refused_parameter_prints_the_nodes_reason_and_changes_nothing(running_nodes, capsys):
    controller, _ = running_nodes
    before = list(controller.get_parameter('stiffness').value)
    assert cli.main(['set', 'controller', 'stiffness', '[1500.0, 1500.0]']) == 1
    err = capsys.readouterr().err
    assert 'refused' in err and 'stiffness' in err and '6 values' in err
    assert list(controller.get_parameter('stiffness').value) == before
    assert cli.main(['set', 'controller', 'selection_vector', '[0, 0, 2, 0, 0, 0]']) == 1
    assert 'index 2 (z) is 2' in capsys.readouterr().err


def test_get_prints_the_current_value(running_nodes, capsys):
    assert cli.main(['get', 'controller', 'damping_ratio']) == 0
    assert capsys.readouterr().out.strip() == '0.7'


def test_goal_wrench_reaches_the_controller(running_nodes):
    controller, _ = running_nodes
    assert cli.main(['goal-wrench', '0', '0', '10']) == 0
    np.testing.assert_array_equal(controller._core._goal_wrench_base, [0, 0, 10, 0, 0, 0])   # base frame: as given


def test_plate_is_moved_through_the_simulators_parameters(running_nodes):
    _, sim = running_nodes
    assert cli.main(['plate', '-0.25', '0', '0.66', '0', '0', '0']) == 0
    np.testing.assert_array_equal(list(sim.get_parameter('surface_pose').value), [-0.25, 0, 0.66, 0, 0, 0])
    assert sim.get_parameter('surface_enabled').value is True
    np.testing.assert_array_equal(sim.physics._surface_pose, [-0.25, 0, 0.66, 0, 0, 0])
    assert cli.main(['plate', '--off']) == 0
    assert sim.get_parameter('surface_enabled').value is False


def test_no_node_is_a_clear_error(ros_context, capsys):
    assert cli.main(['--timeout', '0.5', 'get', 'nobody_here', 'x']) == 2
    assert 'is \'nobody_here\' running?' in capsys.readouterr().err
