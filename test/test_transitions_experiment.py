"""The transitions experiment through the runner (lwr_hybrid_control/transitions_experiment.py):
one run, the acceptance of issue 17 per phase as its bands. The force -> motion switch with a goal
2 cm into the plate (B) overshot max(before, new equilibrium) + 1.5 N by ~0.3 N until the setpoint
took the release's shaping as it is and the damper stopped feeding it (task_transition.ReleaseRamp
.take_shift). Phase G, the goal out of reach from the press orientation, ended unstable (5.5 m/s)
until the setpoint kept the elbow bent (lwr_hybrid_control/workspace.py)."""
import pytest

from lwr_hybrid_control import experiment as runner
from lwr_hybrid_control import transitions_experiment as tr


@pytest.fixture(scope='module')
def outcome(tmp_path_factory):
    import os

    import rclpy
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    try:
        out = tmp_path_factory.mktemp('transitions')
        metrics, problems = runner.run(runner.EXPERIMENTS['transitions'], context, out, progress=False)
    finally:
        rclpy.shutdown(context=context)
    return metrics, problems, out


def _within(metrics, key):
    low, high = tr.BANDS[key]
    values = metrics[key] if isinstance(metrics[key], list) else [metrics[key]]
    return all(low <= v <= high for v in values), metrics[key]


@pytest.mark.parametrize('key', ['A_first_contact_peak_N', 'A_time_to_goal_band_s', 'C_force_range_N',
                                 'D_force_range_N', 'E_force_range_N', 'C_contact_open_ms',
                                 'B_contact_open_ms', 'D_contact_open_ms', 'E_contact_open_ms',
                                 'F_force_rise_after_switch_N', 'max_torque_step_Nm'])
def test_transition_within_its_band(outcome, key):
    ok, value = _within(outcome[0], key)
    assert ok, (key, value, tr.BANDS[key])


def test_force_to_motion_switch_within_its_band(outcome):
    ok, value = _within(outcome[0], 'B_force_range_N')
    assert ok, value


def test_goal_out_of_reach_bounded_and_at_rest(outcome):
    metrics = outcome[0]
    assert _within(metrics, 'G_tcp_speed_ratio')[0] and metrics['G_at_rest_at_end'], metrics


def test_outputs_written_and_torques_finite(outcome):
    metrics, _, out = outcome
    assert metrics['torques_finite']
    assert (out / 'transitions' / 'plot.png').stat().st_size > 10_000
    assert (out / 'transitions' / 'recording.mcap').stat().st_size > 10_000
    assert any('out of reach' in text for text in metrics['warnings'])
