"""message_layouts: the loop's messages written and read by their fixed CDR layouts.

The bytes written must be rclpy's serialization of the same message, bit for bit, for any numbers
(signed zeros, subnormals, NaN payloads, infinities, extreme stamps); a message read must give
exactly the numbers rclpy's deserialization gives; and anything not of the layout (other names,
order, frame, lengths, a layout dimension, another encapsulation, a truncated buffer) must be
recognised as such, so that rclpy reads it instead. Through the nodes: a controller fed the
simulator's layout and one fed the same state in a layout rclpy must read compute the same torques.
"""
import math
import random
import struct
import time as wall

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from lwr_hybrid_control import message_layouts
from lwr_hybrid_control.controller_node import ControllerNode

JOINTS = [f'lwr_joint_{i}' for i in range(1, 8)]
_SPECIAL = [0.0, -0.0, 5e-324, -2.2e-308, 1.7976931348623157e308, math.inf, -math.inf, 1.0, -1e-300]


def _numbers(rng, count):
    """Random doubles from every class: normal, special values, NaNs with payloads."""
    out = []
    for _ in range(count):
        kind = rng.random()
        if kind < 0.2:
            out.append(rng.choice(_SPECIAL))
        elif kind < 0.3:                  # a NaN with a random payload and sign
            bits = 0x7FF0000000000000 | rng.getrandbits(51) | 1 | (rng.getrandbits(1) << 63)
            out.append(struct.unpack('<d', struct.pack('<Q', bits))[0])
        else:
            out.append(struct.unpack('<d', struct.pack('<Q', rng.getrandbits(64)))[0])
    return out


def _bits(values):
    return struct.pack(f'<{len(values)}d', *values)


def _stamp(rng):
    return rng.choice([(0, 0), (-2**31, 0), (2**31 - 1, 999_999_999), (rng.randrange(-2**31, 2**31),
                                                                       rng.randrange(2**32))])


def _cases(rng):
    """(layout, the slots' numbers, the equivalent message) for one random draw of each type."""
    names = rng.choice([JOINTS, ['a'], ['', 'bb', 'ccc', 'dddd', 'eeeee']])
    fields = rng.choice([('position', 'velocity', 'effort'), ('position', 'velocity'), ('effort',)])
    frame = rng.choice(['', 'x', 'lwr_base_link', 'lwr_ft_sensor', 'compliant_frame'])
    stamp = _stamp(rng)
    js = JointState()
    js.header.frame_id, js.name = frame, list(names)
    js.header.stamp.sec, js.header.stamp.nanosec = stamp
    groups = [stamp]
    for field in fields:
        values = _numbers(rng, len(names))
        setattr(js, field, values)
        groups.append(values)
    yield message_layouts.joint_state(names, frame, fields), groups, js
    w = WrenchStamped()
    w.header.frame_id = frame
    w.header.stamp.sec, w.header.stamp.nanosec = stamp
    values = _numbers(rng, 6)
    (w.wrench.force.x, w.wrench.force.y, w.wrench.force.z,
     w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z) = values
    yield message_layouts.wrench_stamped(frame), [stamp, values], w
    p = PoseStamped()
    p.header.frame_id = frame
    p.header.stamp.sec, p.header.stamp.nanosec = stamp
    values = _numbers(rng, 7)
    (p.pose.position.x, p.pose.position.y, p.pose.position.z,
     p.pose.orientation.x, p.pose.orientation.y, p.pose.orientation.z, p.pose.orientation.w) = values
    yield message_layouts.pose_stamped(frame), [stamp, values], p
    n = rng.choice([1, 7, 12])
    values = _numbers(rng, n)
    yield message_layouts.float64_array(n), [values], Float64MultiArray(data=values)
    c = Clock()
    c.clock.sec, c.clock.nanosec = stamp
    yield message_layouts.clock(), [stamp], c


def _slot_values(layout, values):
    return [values[layout.slices[name]] for name in layout.slices]


def _without_padding(layout, data):
    """``data`` as DDS delivers it: its padding bytes zeroed (serialize_message leaves them
    undefined, a layout and the wire have 0) and cut at the message's end (serialize_message's
    buffer may run past it: its size estimate aligns empty float64 sequences, up to 4 bytes each)."""
    assert 0 <= len(data) - layout.size <= 4 * 3 + 7
    data = bytearray(data[:layout.size])
    for offset, size in layout.padding:
        data[offset:offset + size] = bytes(size)
    return bytes(data)


def test_written_bytes_are_rclpys_and_read_numbers_are_rclpys():
    rng = random.Random(7)
    count = 0
    for _ in range(60):
        for layout, groups, msg in _cases(rng):
            data = serialize_message(msg)
            assert layout.encode(*groups) == _without_padding(layout, data), type(msg).__name__
            decoded = layout.decode(_without_padding(layout, data))
            assert decoded is not None
            # the numbers bit for bit (NaN payloads too): rclpy's deserialization of the same bytes
            reference = serialize_message(deserialize_message(data, type(msg)))
            for group, got in zip(groups, _slot_values(layout, decoded)):
                if len(got) == 2 and isinstance(got[0], int):
                    assert tuple(got) == tuple(group)
                else:
                    assert _bits(got) == _bits(group)
            assert _without_padding(layout, reference) == _without_padding(layout, data)
            count += 1
    assert count == 300


def _variants():
    """Messages that are not the simulator's joint_states layout (each must be left to rclpy)."""
    def joint_state(**changes):
        msg = JointState()
        msg.name = list(JOINTS)
        msg.position, msg.velocity, msg.effort = [0.1] * 7, [0.2] * 7, [0.3] * 7
        for key, value in changes.items():
            if key == 'frame_id':
                msg.header.frame_id = value
            else:
                setattr(msg, key, value)
        return serialize_message(msg)
    yield 'names swapped', joint_state(name=[JOINTS[1], JOINTS[0]] + JOINTS[2:])
    yield 'one name one letter off', joint_state(name=JOINTS[:6] + ['lwr_joint_8'])
    yield 'a frame_id', joint_state(frame_id='x')
    yield 'no effort', joint_state(effort=[])
    yield 'six positions', joint_state(position=[0.1] * 6)
    yield 'eight velocities', joint_state(velocity=[0.2] * 8)
    data = joint_state()
    yield 'truncated', data[:-1]
    yield 'one byte more', data + b'\x00'
    yield 'big-endian encapsulation', b'\x00\x00' + data[2:]
    yield 'empty', b''


def test_anything_else_is_left_to_rclpy():
    layout = message_layouts.joint_state(JOINTS)
    for what, data in _variants():
        assert layout.decode(data) is None, what
    torques = message_layouts.float64_array(7)
    offset = Float64MultiArray(data=[1.0] * 7)
    offset.layout.data_offset = 1
    dimension = Float64MultiArray(data=[1.0] * 7)
    dimension.layout.dim = [MultiArrayDimension(label='', size=7, stride=7)]
    for msg in (offset, dimension, Float64MultiArray(data=[1.0] * 6)):
        assert torques.decode(serialize_message(msg)) is None
    ft = message_layouts.wrench_stamped('lwr_ft_sensor')
    other = WrenchStamped()
    other.header.frame_id = 'lwr_ft_sensoR'           # same length, another frame
    assert ft.decode(serialize_message(other)) is None
    other.header.frame_id = 'lwr_ft_sensor'
    assert ft.decode(serialize_message(other)) is not None


def test_numbers_that_do_not_fit_the_slots_are_refused_not_shifted():
    """A group shorter than its slot beside one longer by as much has the right total count:
    packed as it came, its numbers would land in the next slot (a velocity read as a position)."""
    layout = message_layouts.joint_state(JOINTS)
    stamp, seven = (1, 2), [0.5] * 7
    good = layout.encode(stamp, seven, seven, seven)
    assert layout.decode(good) is not None
    for groups in ((stamp, [0.5] * 6, [0.5] * 8, seven),     # the same total, shifted
                   (stamp, seven, seven, [0.5] * 6),         # one short
                   (stamp, seven, seven),                    # a slot missing
                   (stamp, seven, seven, seven, seven)):     # one too many
        with pytest.raises(ValueError, match='JointState'):
            layout.encode(*groups)
    with pytest.raises(ValueError, match='2 numbers for a slot of 6'):
        message_layouts.wrench_stamped('f').encode(stamp, [1.0, 2.0])


def test_a_layout_that_is_not_rclpys_is_refused_when_built():
    """Built against rclpy's serialization: a slot the message does not carry there (a stamp not
    written into the message), a wrong alignment or a missing field is refused."""
    def stamp_not_filled(cdr):
        cdr.header('x')
        cdr.slot('pose', 8, '7d')
    with pytest.raises(ValueError, match="not rclpy's serialization"):
        message_layouts.MessageLayout(PoseStamped, stamp_not_filled, lambda msg, stamp, pose: None)

    def unaligned(cdr):
        cdr.header('x')
        cdr.slot('wrench', 4, '6d')           # float64s are aligned to 8
    with pytest.raises(ValueError, match="not rclpy's serialization"):
        message_layouts.MessageLayout(WrenchStamped, unaligned, lambda msg, stamp, wrench: None)

    def no_data_offset(cdr):
        cdr.uint32(0)
        cdr.float64s('data', 7)
    with pytest.raises(ValueError, match="not rclpy's serialization"):
        message_layouts.MessageLayout(Float64MultiArray, no_data_offset, lambda msg, data: setattr(msg, 'data', list(data)))


def test_what_dds_delivers_is_the_layouts_bytes(ros_context):
    """Messages published by rclpy arrive (raw subscriptions) as exactly the layout's bytes, zero
    padding and length included, for every layout: the loop's messages from any rclpy publisher
    take the direct path."""
    node = rclpy.create_node('layout_wire', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    rng = random.Random(5)
    cases = [case for _ in range(4) for case in _cases(rng)]
    got, publishers = {}, {}
    for i, (layout, groups, msg) in enumerate(cases):
        got[i] = []
        node.create_subscription(type(msg), f'wire_{i}', got[i].append, 10, raw=True)
        publishers[i] = node.create_publisher(type(msg), f'wire_{i}', 10)
    try:
        deadline = wall.monotonic() + 10.0
        while any(p.get_subscription_count() == 0 for p in publishers.values()) and wall.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        for i, (_, _, msg) in enumerate(cases):
            publishers[i].publish(msg)
        deadline = wall.monotonic() + 5.0
        while any(not g for g in got.values()) and wall.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        for i, (layout, groups, msg) in enumerate(cases):
            assert got[i] == [layout.encode(*groups)], type(msg).__name__
            assert layout.decode(got[i][0]) is not None
    finally:
        executor.shutdown()
        node.destroy_node()


def test_the_controller_gives_the_same_torques_for_the_layout_and_for_what_rclpy_reads(ros_context):
    """The same joint state (7 efforts: the simulator's layout, read directly; no efforts: read by
    rclpy), sent to two fresh controllers period by period: the same commands, bit for bit."""
    rng = np.random.default_rng(3)
    driver = rclpy.create_node('layout_driver', context=ros_context)
    controllers = [ControllerNode(context=ros_context, namespace=ns) for ns in ('direct', 'rclpy')]
    executor = SingleThreadedExecutor(context=ros_context)
    for node in (driver, *controllers):
        executor.add_node(node)
    received = {ns: [] for ns in ('direct', 'rclpy')}
    publishers = {}
    for ns in received:
        driver.create_subscription(Float64MultiArray, f'/{ns}/motor_torques',
                                   lambda m, ns=ns: received[ns].append(list(m.data)), 10)
        publishers[ns] = driver.create_publisher(JointState, f'/{ns}/joint_states', 10)
    try:
        deadline = wall.monotonic() + 10.0
        while any(p.get_subscription_count() == 0 for p in publishers.values()) and wall.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        theta0 = np.array([0.1, 0.6, -0.2, -1.1, 0.3, 0.9, 0.2])
        for k in range(1, 21):
            theta = theta0 + 1e-3 * rng.standard_normal(7)
            theta_dot = 1e-2 * rng.standard_normal(7)
            for ns, effort in (('direct', [0.5] * 7), ('rclpy', [])):
                msg = JointState(name=list(JOINTS), position=theta.tolist(), velocity=theta_dot.tolist(),
                                 effort=effort)
                msg.header.stamp.sec, msg.header.stamp.nanosec = 0, k * 1_000_000
                publishers[ns].publish(msg)
            deadline = wall.monotonic() + 5.0
            while min(len(r) for r in received.values()) < k and wall.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
        assert len(received['direct']) == len(received['rclpy']) == 20
        np.testing.assert_array_equal(received['direct'], received['rclpy'])
        assert np.abs(np.array(received['direct'])).max() > 1.0       # gravity: real torques
        assert controllers[0]._joint_index is None                    # the direct path was taken
        assert controllers[1]._joint_index is not None                # ... and rclpy's here
    finally:
        executor.shutdown()
        for node in (driver, *controllers):
            node.destroy_node()


_MALFORMED = [b'', b'\x00\x01\x00\x00', b'\x00\x01\x00\x00\xff\xff\xff\x7f', b'\x00\x01\x00\x00' + bytes(3)]


def test_malformed_cdr_on_the_raw_inputs_is_refused_with_a_reason_and_changes_nothing(ros_context):
    """Bytes that are no message of the topic's type (truncated, a huge sequence length), as only a
    raw publisher can send them: rclpy cannot read them, the node refuses them with a reason
    (the simulator counts a rejected command), and the state in force stays."""
    from lwr_sim.sim_node import SimNode
    sim = SimNode(context=ros_context, parameter_overrides=[rclpy.parameter.Parameter('lockstep', value=True)])
    controller = ControllerNode(context=ros_context)
    try:
        for data in _MALFORMED:
            assert message_layouts.deserialized(data, Float64MultiArray) is None
        command, steps = sim.command, sim.physics.steps
        for data in _MALFORMED:
            sim._on_torques(data)
        assert sim.rejected_commands == len(_MALFORMED) and sim.accepted_commands == 0
        np.testing.assert_array_equal(sim.command, command)
        assert sim.physics.steps == steps
        good = message_layouts.float64_array(7).encode((command + 0.5).tolist())
        sim._on_torques(good)
        assert sim.accepted_commands == 1 and sim.physics.steps == steps + 1      # lock-step: one period
        np.testing.assert_array_equal(sim.command, np.minimum(command + 0.5, sim.physics.torque_limits))
        for data in _MALFORMED:
            controller._on_joint_state(data)
            controller._on_wrench(data)
        assert controller._published_torques is None and controller._state_time is None
        assert not controller._ft_seen
    finally:
        controller.destroy_node()
        sim.destroy_node()
