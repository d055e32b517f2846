"""launch/lwr_hybrid_control.launch.py: three nodes (sim, controller, trajectory) with their
parameter files, and the launch arguments a user expects (namespace, use_sim_time, lockstep,
trajectory, params_file, <node>_params_file, log_level), each with a default and a description.

``launch``/``launch_ros`` come with a ROS 2 install, not from PyPI: the test against the real
classes is skipped where ``launch_ros`` is not importable. A second test runs the file against
stand-in ``launch``/``launch_ros`` modules that record what it builds, so its structure is
checked everywhere.
"""
import importlib.util
import os
import sys
import types
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LAUNCH_FILE = ROOT / 'launch' / 'lwr_hybrid_control.launch.py'
ARGUMENTS = {'namespace', 'use_sim_time', 'lockstep', 'trajectory', 'params_file', 'sim_params_file',
             'controller_params_file', 'trajectory_params_file', 'log_level'}
EXPECTED = {  # executable -> (node name, parameter file, use_sim_time)
    'sim': ('lwr_sim', 'sim.yaml', False),
    'controller': ('controller', 'controller.yaml', True),
    'trajectory': ('trajectory', 'trajectory.yaml', True),
}


def _load(name='lwr_launch_under_test'):
    spec = importlib.util.spec_from_file_location(name, LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _entry_points():
    """console_scripts of setup.py / the installed package: executable -> module:function."""
    try:
        from importlib.metadata import entry_points
        scripts = {ep.name: ep.value for ep in entry_points(group='console_scripts')}
    except Exception:  # noqa: BLE001
        scripts = {}
    return scripts


def _strings(value, seen=None):
    """Every text inside a (nested) launch value: str, Path, TextSubstitution.text, ..."""
    seen = set() if seen is None else seen
    if id(value) in seen:
        return []
    seen.add(id(value))
    if isinstance(value, (str, os.PathLike)):
        return [os.fspath(value)]
    if isinstance(value, dict):
        return [s for k, v in value.items() for s in _strings(k, seen) + _strings(v, seen)]
    if isinstance(value, (list, tuple, set)):
        return [s for item in value for s in _strings(item, seen)]
    if hasattr(value, 'text') and isinstance(getattr(value, 'text'), str):
        return [value.text]
    if hasattr(value, '__dict__'):
        return [s for item in vars(value).values() for s in _strings(item, seen)]
    return []


def _share_directory(package):
    """The package's share directory if installed (ament index), else the source tree."""
    try:
        from ament_index_python.packages import get_package_share_directory
        return get_package_share_directory(package)
    except Exception:  # noqa: BLE001 - not in an ament workspace / index
        return str(ROOT)


def test_launch_arguments_with_launch_ros(monkeypatch):
    """What ``ros2 launch ... --show-args`` lists: every argument, with a description."""
    pytest.importorskip('launch')
    pytest.importorskip('launch_ros')
    from launch import LaunchDescription

    module = _load()
    monkeypatch.setattr(module, 'get_package_share_directory', _share_directory)
    description = module.generate_launch_description()
    assert isinstance(description, LaunchDescription)
    arguments = {argument.name: argument for argument in description.get_launch_arguments()}
    assert set(arguments) == ARGUMENTS
    for name, argument in arguments.items():
        assert argument.description and 'no description' not in argument.description.lower(), name
        assert argument.default_value is not None, name


class _Recorder:
    """A stand-in action: keeps its arguments."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _LaunchConfiguration:
    def __init__(self, name):
        self.name = name

    def perform(self, context):
        return context.launch_configurations[self.name]


class _Context:
    def __init__(self, values):
        self.launch_configurations = dict(values)


def _stubbed(monkeypatch):
    """The launch file loaded against stand-ins for launch / launch_ros / ament_index_python."""
    fakes = {name: types.ModuleType(name) for name in (
        'launch', 'launch.actions', 'launch.substitutions', 'launch_ros', 'launch_ros.actions',
        'ament_index_python', 'ament_index_python.packages')}
    fakes['launch'].LaunchDescription = type('LaunchDescription', (_Recorder,), {})
    fakes['launch.actions'].DeclareLaunchArgument = type('DeclareLaunchArgument', (_Recorder,), {})
    fakes['launch.actions'].OpaqueFunction = type('OpaqueFunction', (_Recorder,), {})
    fakes['launch.substitutions'].LaunchConfiguration = _LaunchConfiguration
    fakes['launch_ros.actions'].Node = type('Node', (_Recorder,), {})
    fakes['ament_index_python.packages'].get_package_share_directory = (
        lambda package: str(ROOT) if package == 'lwr_hybrid_control' else pytest.fail(package))
    for name, module in fakes.items():
        monkeypatch.setitem(sys.modules, name, module)
    module = _load('lwr_launch_stubbed')
    description = module.generate_launch_description()
    entities = description.args[0]
    declared = {e.args[0]: e.kwargs for e in entities if type(e).__name__ == 'DeclareLaunchArgument'}
    functions = [e.kwargs['function'] for e in entities if type(e).__name__ == 'OpaqueFunction']
    assert len(functions) == 1 and len(declared) + 1 == len(entities)
    return declared, functions[0]


def _launch(declared, function, **arguments):
    """The Node stand-ins for ``ros2 launch ... name:=value`` (defaults for the rest)."""
    unknown = set(arguments) - set(declared)
    assert not unknown, unknown
    values = {name: spec['default_value'] for name, spec in declared.items()}
    for name, value in arguments.items():
        choices = declared[name].get('choices')
        assert choices is None or value in choices, (name, value, choices)
        values[name] = value
    return {node.kwargs['executable']: node.kwargs for node in function(_Context(values))}


def test_launch_arguments_have_defaults_descriptions_and_choices(monkeypatch):
    declared, _ = _stubbed(monkeypatch)
    assert set(declared) == ARGUMENTS
    for name, spec in declared.items():
        assert isinstance(spec.get('default_value'), str), name
        assert len(spec.get('description', '')) > 20, name
    for name in ('use_sim_time', 'lockstep', 'trajectory'):
        assert declared[name]['choices'] == ['true', 'false']
    assert 'info' in declared['log_level']['choices']


def test_launch_defaults_start_three_nodes_with_their_files(monkeypatch):
    declared, function = _stubbed(monkeypatch)
    nodes = _launch(declared, function)
    assert set(nodes) == set(EXPECTED)
    scripts = _entry_points()
    for executable, (name, parameter_file, sim_time) in EXPECTED.items():
        kwargs = nodes[executable]
        assert kwargs['package'] == 'lwr_hybrid_control' and kwargs['name'] == name
        assert kwargs['namespace'] == ''
        files = [p for p in kwargs['parameters'] if isinstance(p, (str, os.PathLike))]
        assert files == [str(ROOT / 'config' / parameter_file)] and Path(files[0]).is_file()
        overrides = {k: v for p in kwargs['parameters'] if isinstance(p, dict) for k, v in p.items()}
        expected = {'use_sim_time': True} if sim_time else {}
        if executable == 'sim':
            expected['lockstep'] = False
        assert overrides == expected
        assert kwargs['ros_arguments'] == ['--log-level', 'info']
        if scripts:                       # the executable exists (pip/colcon installed package)
            assert executable in scripts, f'no console script {executable!r}'


def test_launch_arguments_reach_the_nodes(monkeypatch, tmp_path):
    """use_sim_time:=false lockstep:=true (silently ignored before), a namespace, no trajectory,
    one parameter file for all after each node's own, another file for one node, a log level."""
    declared, function = _stubbed(monkeypatch)
    common, own = tmp_path / 'all.yaml', tmp_path / 'controller.yaml'
    nodes = _launch(declared, function, use_sim_time='false', lockstep='true', namespace='/arm1',
                    trajectory='false', params_file=str(common), controller_params_file=str(own),
                    log_level='warn')
    assert set(nodes) == {'sim', 'controller'}
    sim, controller = nodes['sim'], nodes['controller']
    assert sim['namespace'] == controller['namespace'] == 'arm1'
    assert sim['parameters'] == [str(ROOT / 'config' / 'sim.yaml'), str(common), {'lockstep': True}]
    assert controller['parameters'] == [str(own), str(common), {'use_sim_time': False}]
    assert sim['ros_arguments'] == controller['ros_arguments'] == ['--log-level', 'warn']
