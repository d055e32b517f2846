"""harness.System, the Python scripting API: run_until's events (each once, in time order, those
due by the end time all called, a time a rounding error above the end time included) and the
recorded topics."""
import numpy as np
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


def test_recording_from_the_publishers_holds_what_the_wire_delivers(ros_context):
    """record_from='publishers' (harness.PublisherTap, the experiments' recordings): every message
    a subscriber on the wire receives, the same values in the same order, and the inspection
    topics nobody else listens to are published (the tap counts as their subscriber). The
    simulator's topics carry the same times; the controller's are logged at the period of their
    publication (the wire took them 1 ms later, after the simulator's next step)."""
    from geometry_msgs.msg import PoseStamped, WrenchStamped
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    topics = {'/joint_states': JointState, '/motor_torques': Float64MultiArray,
              '/controller/filtered_pose': PoseStamped, '/controller/measured_wrench': WrenchStamped,
              '/lwr_sim/tcp_pose': PoseStamped}
    system = System(ros_context, record=topics, record_from='publishers')
    try:
        assert set(system.taps) == set(topics)
        wire = {topic: [] for topic in topics}
        for topic, kind in topics.items():
            system.driver.create_subscription(
                kind, topic, lambda data, store=wire[topic]: store.append((system.sim_time_ns, data)),
                1000, raw=True)
        system.run_until(0.3, wall_timeout=WALL_TIMEOUT)
        for topic, kind in topics.items():
            tapped, received = system.records[topic], wire[topic]
            # one per 1 ms period; the simulator's tcp_pose from its first listener check after
            # 0.1 s (throttle.Listened: asked every 100 periods, first before the recording existed)
            assert len(received) >= 190, topic
            # the wire's first message: published once its subscription matched; its last: taken
            # on the next spin (the loop stopped before), the tap has it already
            first = next(i for i, (_, data) in enumerate(tapped) if data == bytes(received[0][1])
                         or deserialize_message(data, kind) == deserialize_message(bytes(received[0][1]), kind))
            tapped = tapped[first:first + len(received)]
            assert len(tapped) == len(received), topic
            assert [deserialize_message(d, kind) for _, d in tapped] == \
                [deserialize_message(bytes(d), kind) for _, d in received], topic
            lag = {t_wire - t_tap for (t_tap, _), (t_wire, _) in zip(tapped, received)}
            if topic.startswith(('/controller', '/motor')):
                assert lag <= {0, 1_000_000}, (topic, lag)
            else:
                assert lag == {0}, (topic, lag)
    finally:
        system.close()


def test_record_from_refuses_an_unknown_source(ros_context):
    with pytest.raises(ValueError, match='record_from'):
        System(ros_context, record_from='bag')


def test_a_period_callback_sees_every_period_in_the_state_a_joint_states_subscriber_gets(ros_context):
    """add_period_callback: called once after every simulated period, the simulator in the state
    it published in that period's joint_states (a subscriber on the wire, same executor)."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    system = System(ros_context)
    try:
        physics = system.sim.physics
        seen, wire = [], []
        theta, theta_dot, tau = np.zeros(7), np.zeros(7), np.zeros(7)

        def probe():        # what the robot measures in this period (what joint_states carries)
            physics.sensors.fill_motor_state(theta, theta_dot, tau)
            seen.append((physics.steps, physics.time, theta.tolist()))
        system.add_period_callback(probe)
        system.driver.create_subscription(JointState, 'joint_states', wire.append, 100, raw=True)
        with pytest.raises(TypeError, match='callable'):
            system.add_period_callback('not a function')
        system.run_until(0.05, wall_timeout=WALL_TIMEOUT)
        system.run_until(0.08, wall_timeout=WALL_TIMEOUT)          # and on in the next run
        assert [steps for steps, _, _ in seen] == list(range(1, 81))    # each period once, none missed
        assert seen[-1][1] == physics.time
        # the wire's messages after the first step carry the same times and motor positions
        states = {}
        for data in wire:
            msg = deserialize_message(data, JointState)
            states[msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec] = list(msg.position)
        matched = [(states[round(t * 1e9)], q) for _, t, q in seen if round(t * 1e9) in states]
        assert len(matched) >= 75                   # the last few may still be on their way
        for published, truth in matched:
            assert published == truth                 # the same float64s
    finally:
        system.close()
