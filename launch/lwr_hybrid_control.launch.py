"""The three nodes (simulator, controller, trajectory) with their parameter files.

    ros2 launch lwr_hybrid_control lwr_hybrid_control.launch.py --show-args
    ros2 launch lwr_hybrid_control lwr_hybrid_control.launch.py trajectory:=false lockstep:=true
    ros2 launch lwr_hybrid_control lwr_hybrid_control.launch.py namespace:=arm1 params_file:=my.yaml

Each node reads its own file (``config/<node>.yaml`` unless ``<node>_params_file`` names another),
then ``params_file`` if given (one file for all: ``/**:`` or per-node sections; it overrides).
The simulator is the clock (it publishes ``/clock``); ``use_sim_time`` applies to the controller
and the trajectory. Ctrl-C stops all three cleanly.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration

PACKAGE = 'lwr_hybrid_control'
NODES = (  # executable, node name, its parameter file, whether it runs on simulated time
    ('sim', 'lwr_sim', 'sim.yaml', False),
    ('controller', 'controller', 'controller.yaml', True),
    ('trajectory', 'trajectory', 'trajectory.yaml', True),
)
BOOLEAN = ('true', 'false')
LOG_LEVELS = ('debug', 'info', 'warn', 'error', 'fatal')


def _arguments(config):
    """(name, default, description, choices) of every launch argument."""
    return [
        ('namespace', '', 'namespace of all three nodes (their topics are relative); empty: none', None),
        ('use_sim_time', 'true', 'controller and trajectory on the simulator\'s /clock', BOOLEAN),
        ('lockstep', 'false', 'simulator in lock-step (one period per motor_torques message, as fast as the '
                              'controller answers) instead of real time', BOOLEAN),
        ('trajectory', 'true', 'run the trajectory node (the Table I path on goal_pose); false: send '
                               'your own goals', BOOLEAN),
        ('params_file', '', 'one YAML parameter file for all nodes, read after each node\'s own file '
                            '(overrides it); empty: none', None),
    ] + [
        (f'{executable}_params_file', os.path.join(config, file_name),
         f'parameter file of the {node_name} node', None)
        for executable, node_name, file_name, _ in NODES
    ] + [
        ('log_level', 'info', 'log level of the three nodes', LOG_LEVELS),
    ]


def _flag(context, name):
    return LaunchConfiguration(name).perform(context).strip().lower() == 'true'


def _nodes(context):
    """The Node actions for the values the launch arguments have in ``context``."""
    from launch_ros.actions import Node
    namespace = LaunchConfiguration('namespace').perform(context).strip().strip('/')
    common_file = LaunchConfiguration('params_file').perform(context).strip()
    log_level = LaunchConfiguration('log_level').perform(context).strip()
    use_sim_time = _flag(context, 'use_sim_time')
    actions = []
    for executable, node_name, _, sim_time in NODES:
        if executable == 'trajectory' and not _flag(context, 'trajectory'):
            continue
        parameters = [LaunchConfiguration(f'{executable}_params_file').perform(context)]
        if common_file:
            parameters.append(common_file)
        if executable == 'sim':
            parameters.append({'lockstep': _flag(context, 'lockstep')})
        if sim_time:
            parameters.append({'use_sim_time': use_sim_time})
        actions.append(Node(package=PACKAGE, executable=executable, name=node_name, namespace=namespace,
                            output='screen', parameters=parameters,
                            ros_arguments=['--log-level', log_level]))
    return actions


def generate_launch_description():
    config = os.path.join(get_package_share_directory(PACKAGE), 'config')
    declared = []
    for name, default, description, choices in _arguments(config):
        options = {'choices': list(choices)} if choices else {}
        declared.append(DeclareLaunchArgument(name, default_value=default, description=description, **options))
    return LaunchDescription(declared + [OpaqueFunction(function=_nodes)])
