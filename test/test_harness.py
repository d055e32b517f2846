"""harness.System, the Python scripting API: run_until's events (each once, in time order, those
due by the end time all called, a time a rounding error above the end time included) and the
recorded topics."""
import pytest
from std_msgs.msg import Float64MultiArray

from lwr_hybrid_control.harness import TIME_TOLERANCE, System

WALL_TIMEOUT = 120.0


@pytest.fixture
def system(ros_context):
    system = System(ros_context, record={'/motor_torques': Float64MultiArray})
    try:
        yield system
    finally:
        system.close()


def test_run_until_calls_each_due_event_once_in_order_including_rounding(system):
    calls = []
    due_at_end = 0.1 + 0.2                      # 0.30000000000000004: a rounding error above 0.3
    assert due_at_end > 0.3 and due_at_end - 0.3 < TIME_TOLERANCE
    events = [(0.2, lambda: calls.append(('b', system.sim_time))),
              (0.05, lambda: calls.append(('a', system.sim_time))),
              (due_at_end, lambda: calls.append(('c', system.sim_time))),
              (0.3 + 1e-3, lambda: calls.append(('late', system.sim_time)))]
    system.run_until(0.3, events=events, wall_timeout=WALL_TIMEOUT)
    assert [name for name, _ in calls] == ['a', 'b', 'c']          # 'late' is after the end
    for (name, t), due in zip(calls, (0.05, 0.2)):
        assert due - TIME_TOLERANCE <= t < due + 2e-3, (name, t)    # called once the time came
    assert system.sim_time == pytest.approx(0.3, abs=TIME_TOLERANCE)


def test_run_until_records_the_requested_topics_with_their_sim_times(system):
    system.run_until(0.05, wall_timeout=WALL_TIMEOUT)
    messages = system.messages('/motor_torques')
    assert len(messages) >= 45                                      # one per 1 ms period
    times = [t for t, _ in messages]
    assert times == sorted(times) and times[-1] <= system.sim_time + TIME_TOLERANCE
    assert all(len(msg.data) == 7 for _, msg in messages)
