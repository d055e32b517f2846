"""The paper's experiments (Sec. V) through the nodes, shortened, against the runner's own bands.

Each runs the simulator, controller and trajectory in one process in lock-step (see
lwr_hybrid_control/experiment.py for the timeline and the bands): free motion follows the
Table I path, a filtered axis stays within 2 mm of S, the force reaches 10 N with a steady-state
error below 0.2 N, a push raises it to 13-17 N, and after the plate is gone the tool travels
0.15-0.25 m with anti-windup and further without.
"""
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from lwr_hybrid_control import experiment as runner

NAMES = ['free-motion', 'filter-x', 'filter-y', 'filter-z', 'force-x', 'force-x-no-antiwindup',
         'force-z', 'force-z-no-antiwindup']


@pytest.mark.parametrize('name', NAMES)
def test_experiment_within_its_bands(name, ros_context, tmp_path):
    experiment = runner.shortened(runner.EXPERIMENTS[name])
    metrics, problems = runner.run(experiment, ros_context, output_dir=tmp_path, progress=False)
    assert problems == [], f'{name}: {problems}; metrics {metrics}'
    assert metrics['torques_finite']
    written = json.loads((tmp_path / name / 'metrics.json').read_text())
    assert written['metrics']['sim_time_s'] == pytest.approx(experiment.duration, abs=0.002)
    assert (tmp_path / name / 'plot.png').stat().st_size > 10_000
    assert (tmp_path / name / 'recording.mcap').stat().st_size > 10_000


def test_recording_is_readable_mcap_with_ros2_schemas(ros_context, tmp_path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    experiment = runner.dataclasses.replace(runner.EXPERIMENTS['free-motion'], duration=0.8)
    runner.run(experiment, ros_context, output_dir=tmp_path, progress=False)
    with open(tmp_path / 'free-motion' / 'recording.mcap', 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        schemas = {schema.name for schema in summary.schemas.values()}
        assert {'geometry_msgs/msg/PoseStamped', 'sensor_msgs/msg/JointState',
                'std_msgs/msg/Float64MultiArray', 'geometry_msgs/msg/WrenchStamped'} <= schemas
        count = 0
        for _, channel, _, decoded in reader.iter_decoded_messages(topics=['/joint_states']):
            assert list(decoded.name) == [f'lwr_joint_{i}' for i in range(1, 8)]
            count += 1
        assert count >= 750  # one state per 1 ms control period


def _run_runner(*args, tmp_path):
    """The runner as a user starts it (stdout and stderr piped: not a terminal, so no bar)."""
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parents[1])
    env['PYTHONPATH'] = os.pathsep.join([root] + ([env['PYTHONPATH']] if env.get('PYTHONPATH') else []))
    result = subprocess.run(
        [sys.executable, '-m', 'lwr_hybrid_control.experiment', '--short', *args,
         '--output', str(tmp_path)], env=env, capture_output=True, text=True, timeout=300)
    return result.returncode, result.stdout, result.stderr


def test_runner_prints_one_verdict_line_per_experiment_and_no_node_info(tmp_path):
    code, out, err = _run_runner('free-motion', 'filter-z', tmp_path=tmp_path)
    assert code == 0, out + err
    verdicts = [line for line in out.splitlines() if re.match(r'^\S+\s+(pass|FAIL)\s', line)]
    assert [line.split()[:2] for line in verdicts] == [['free-motion', 'pass'], ['filter-z', 'pass']], out
    assert re.search(r'tracking RMSE \d+\.\d mm', verdicts[0]), verdicts[0]
    assert re.search(r'z off S by \d+\.\d\d mm', verdicts[1]), verdicts[1]
    assert re.search(r'\(\d+\.\d s\)$', verdicts[0]), verdicts[0]       # its wall time
    # the nodes stay at warning level: none of their INFO lines (e.g. 'controller ready'), and
    # stderr (not a terminal here) holds no progress bar either
    assert '[INFO]' not in out + err, out + err
    assert '\r' not in err and 'simulated [' not in err, err
    assert len(out.splitlines()) < 20, out


def test_runner_verbose_brings_the_node_info_lines_back(tmp_path):
    code, out, err = _run_runner('free-motion', '--verbose', tmp_path=tmp_path)
    assert code == 0, out + err
    assert re.search(r'\[INFO\] \[[0-9.]+\] \[controller\]: controller ready', out + err), out + err
    assert re.search(r'^free-motion\s+pass\s', out, re.MULTILINE), out


def test_verdict_line_of_a_failed_run_says_fail_and_why():
    line = runner.verdict_line(runner.EXPERIMENTS['force-x'],
                               {'steady_state_force_error_N': 0.3, 'peak_force_during_push_N': 14.2,
                                'travel_after_contact_loss_m': 0.21, 'wall_time_s': 12.3},
                               ['steady_state_force_error_N 0.3000 outside [0.0, 0.2]'])
    assert line.split()[:2] == ['force-x', 'FAIL']
    assert 'force error 0.30 N, push peak 14.2 N, travel after contact loss 21.0 cm  (12.3 s)' in line
    assert line.endswith('-- steady_state_force_error_N 0.3000 outside [0.0, 0.2]')
    assert '\n' not in line
