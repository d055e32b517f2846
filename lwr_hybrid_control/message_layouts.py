"""The control loop's messages to and from their serialized form (CDR) without Python message
objects. A message type whose strings and sequence lengths are fixed (the simulator's
``joint_states`` names its 7 joints every period) differs from one period to the next only in its
numbers: :class:`MessageLayout` writes one with a single precompiled ``struct`` (``encode``) and
reads one back (``decode``) if it has that layout; anything else (other names or order, other
lengths, another frame, another encapsulation) is left to rclpy (``decode`` answers None).

Why: rclpy's serialization goes through the Python message objects (building a JointState,
converting it to C, and back on the other side): 7 + 16 us for a JointState, 8 + 22 us for a
WrenchStamped, 5 + 9 us for the torques (serialize + deserialize, this machine), some 80 us of
every 1 ms period in the simulator and the controller together; by layout, ~1 us each way.

The layouts are written by ROS 2's CDR rules (little endian, alignment relative to the end of the
4-byte encapsulation header) and checked against rclpy when built: a message with distinct numbers
in every slot must serialize to the same bytes, padding aside (rclpy leaves padding undefined, and
its buffer may run a few bytes past the message; a layout writes zero padding and the message's
own length, as DDS delivers it, and never compares padding). test_message_layouts compares the
bytes with rclpy's serialization and the numbers read with rclpy's deserialization.
"""
import struct

from rclpy.serialization import deserialize_message, serialize_message

_ENCAPSULATION = b'\x00\x01\x00\x00'          # CDR little endian, plain (XCDR1), options 0
_SENTINEL = 1.234567890123e-299                 # slot numbers of the construction's check (k x this)


class _Writer:
    """The CDR of one layout as items in order: ('constant', bytes), ('padding', n) and
    ('slot', name, struct format)."""

    def __init__(self):
        self.items = [('constant', _ENCAPSULATION)]
        self.size = len(_ENCAPSULATION)
        self.empty_sequences = 0        # float64[] without values (serialize_message's estimate pads them)

    def _align(self, size):
        pad = -(self.size - len(_ENCAPSULATION)) % size
        if pad:
            self.items.append(('padding', pad))
            self.size += pad

    def constant(self, alignment, data):
        self._align(alignment)
        self.items.append(('constant', data))
        self.size += len(data)

    def uint32(self, value):
        self.constant(4, struct.pack('<I', value))

    def string(self, text):
        data = text.encode('utf-8') + b'\x00'
        self.uint32(len(data))
        self.constant(1, data)

    def slot(self, name, alignment, fmt):
        self._align(alignment)
        self.items.append(('slot', name, fmt))
        self.size += struct.calcsize('<' + fmt)

    def stamp(self, name='stamp'):
        """builtin_interfaces/Time: int32 sec, uint32 nanosec."""
        self.slot(name, 4, 'iI')

    def header(self, frame_id):
        self.stamp()
        self.string(frame_id)

    def float64s(self, name, count):
        """A float64[] sequence of ``count`` values (its length a constant; no slot if empty)."""
        self.uint32(count)
        if count:
            self.slot(name, 8, f'{count}d')
        else:
            self.empty_sequences += 1


class MessageLayout:
    """One message type with fixed strings and sequence lengths: its numbers in named slots.

    ``build(writer)`` writes the layout (constants and slots in the order of the message's
    definition, :class:`_Writer`); ``fill(msg, *groups)`` puts the slots' numbers (in slot order)
    into a message of ``message_type``. At construction rclpy serializes such a message with
    distinct numbers in every slot: every byte but the padding must be the layout's (else
    ValueError).
    """

    def __init__(self, message_type, build, fill):
        writer = _Writer()
        build(writer)
        self.message_type = message_type
        self.slices = {}                 # slot name -> its numbers' slice of decode's tuple
        self._stamps = set()
        self._constants, self.padding = [], []       # (index in the tuple, bytes); (offset, size)
        self._before = []                # per slot: the constant items written before it
        widths = []                      # per slot: how many numbers it holds
        fmt, before, index, offset = ['<'], [], 0, 0
        joined = False                   # the last item was a constant: the next one joins it
        for item in writer.items:
            if item[0] == 'padding':
                fmt.append(f'{item[1]}x')
                self.padding.append((offset, item[1]))
                offset += item[1]
                joined = False
            elif item[0] == 'constant':
                # consecutive constants are one item (a JointState's 18 before its positions:
                # one bytes object packed and compared per period instead of 18)
                if joined:
                    data = self._constants[-1][1] + item[1]
                    fmt[-1] = f'{len(data)}s'
                    self._constants[-1] = (index - 1, data)
                    before[-1] = data
                else:
                    data = item[1]
                    fmt.append(f'{len(data)}s')
                    self._constants.append((index, data))
                    before.append(data)
                    index += 1
                offset += len(item[1])
                joined = True
            else:
                joined = False
                _, name, code = item
                size = struct.calcsize('<' + code)
                width = len(struct.unpack('<' + code, bytes(size)))
                fmt.append(code)
                self.slices[name] = slice(index, index + width)
                if code == 'iI':
                    self._stamps.add(name)
                self._before.append(tuple(before))
                widths.append(width)
                before = []
                index += width
                offset += size
        self._after = tuple(before)
        self._widths = tuple(widths)
        self._struct = struct.Struct(''.join(fmt))
        self.size = self._struct.size
        self._check(fill, 4 * writer.empty_sequences + 7)

    def _check(self, fill, slack):
        groups, count = [], 0
        for name, part in self.slices.items():
            width = part.stop - part.start
            if name in self._stamps:
                groups.append((0x5E71000 + count, 0x0E170000 + count))
            else:
                groups.append(tuple(_SENTINEL * (count + k + 1) for k in range(width)))
            count += width
        msg = self.message_type()
        fill(msg, *groups)
        reference, ours = bytearray(serialize_message(msg)), bytearray(self.encode(*groups))
        # serialize_message's buffer may run past the message (its size estimate aligns empty
        # float64 sequences as if they had values: ``slack``; DDS delivers the message's own
        # length) and leaves the padding undefined
        extra = len(reference) - len(ours)
        del reference[len(ours):]
        for offset, size in self.padding:
            reference[offset:offset + size] = ours[offset:offset + size]
        if not 0 <= extra <= slack or reference != ours:
            raise ValueError(f"{self.message_type.__name__}: the layout is not rclpy's serialization "
                             f'({len(ours)} bytes against {len(ours) + extra})')

    def encode(self, *groups):
        """The message's CDR bytes, each slot's numbers (``groups``, in slot order) in place.
        ValueError for another number of groups or a group of another length than its slot's (a
        short group beside a long one would otherwise shift numbers into the next slot)."""
        if len(groups) != len(self._widths):
            raise ValueError(f'{self.message_type.__name__}: {len(groups)} groups of numbers for '
                             f'{len(self._widths)} slots')
        args = []
        for before, group, width in zip(self._before, groups, self._widths):
            if len(group) != width:
                raise ValueError(f'{self.message_type.__name__}: {len(group)} numbers for a slot of {width}')
            args += before
            args += group
        args += self._after
        return self._struct.pack(*args)

    def read(self, data):
        """(numbers, None) for ``data`` of this layout (:meth:`decode`); (None, message) for any
        other message of the type, rclpy's reading of it, or for a message object (passed on as
        it is); (None, None) for bytes rclpy cannot read either (truncated or garbled CDR: the
        caller refuses them)."""
        if not isinstance(data, bytes):
            return None, data
        values = self.decode(data)
        if values is not None:
            return values, None
        return None, deserialized(data, self.message_type)

    def decode(self, data):
        """The numbers of ``data`` as one tuple (a slot's are ``values[layout.slices[name]]``), or
        None if ``data`` is not of this layout (its length or a constant byte differs; padding is
        not compared): then rclpy's ``deserialize_message`` must read it."""
        if len(data) != self.size:
            return None
        values = self._struct.unpack(data)
        for index, constant in self._constants:
            if values[index] != constant:
                return None
        return values


def deserialized(data, message_type):
    """rclpy's reading of ``data`` as a ``message_type``, or None when it is none (truncated or
    garbled CDR: rclpy raises), for the caller to refuse with its reason."""
    try:
        return deserialize_message(data, message_type)
    except Exception:  # noqa: BLE001 - rclpy's RMWError and whatever the typesupport raises
        return None


def _stamp(msg, values):
    msg.header.stamp.sec, msg.header.stamp.nanosec = values


def joint_state(names, frame_id='', fields=('position', 'velocity', 'effort')):
    """sensor_msgs/JointState naming ``names``, with ``fields`` of one value per joint (the others
    empty); slots 'stamp' (sec, nanosec), then ``fields``."""
    from sensor_msgs.msg import JointState
    names = list(names)
    fields = [field for field in ('position', 'velocity', 'effort') if field in fields]

    def build(cdr):
        cdr.header(frame_id)
        cdr.uint32(len(names))
        for name in names:
            cdr.string(name)
        for field in ('position', 'velocity', 'effort'):
            cdr.float64s(field, len(names) if field in fields and names else 0)

    def fill(msg, stamp, *arrays):
        _stamp(msg, stamp)
        msg.header.frame_id, msg.name = frame_id, names
        for field, values in zip(fields, arrays):
            setattr(msg, field, list(values))
    return MessageLayout(JointState, build, fill)


def _stamped(message_type, frame_id, slot, count, put):
    """A stamped message in ``frame_id`` whose numbers are ``count`` float64s of one nested
    message after the header; slots 'stamp', ``slot``; ``put(msg, numbers)`` writes them."""
    def build(cdr):
        cdr.header(frame_id)
        cdr.slot(slot, 8, f'{count}d')

    def fill(msg, stamp, numbers):
        _stamp(msg, stamp)
        msg.header.frame_id = frame_id
        put(msg, numbers)
    return MessageLayout(message_type, build, fill)


def _put_wrench(msg, numbers):
    f, m = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, m.x, m.y, m.z = numbers


def _put_pose(msg, numbers):
    p, o = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z, o.x, o.y, o.z, o.w = numbers


def wrench_stamped(frame_id):
    """geometry_msgs/WrenchStamped in ``frame_id``; slots 'stamp', 'wrench' (force, torque)."""
    from geometry_msgs.msg import WrenchStamped
    return _stamped(WrenchStamped, frame_id, 'wrench', 6, _put_wrench)


def pose_stamped(frame_id):
    """geometry_msgs/PoseStamped in ``frame_id``; slots 'stamp', 'pose' (position, quaternion
    x, y, z, w)."""
    from geometry_msgs.msg import PoseStamped
    return _stamped(PoseStamped, frame_id, 'pose', 7, _put_pose)


def float64_array(length):
    """std_msgs/Float64MultiArray of ``length`` values, no layout dimensions, data_offset 0;
    slot 'data'."""
    from std_msgs.msg import Float64MultiArray

    def build(cdr):
        cdr.uint32(0)                 # layout.dim: none
        cdr.uint32(0)                 # layout.data_offset
        cdr.float64s('data', length)

    def fill(msg, data):
        msg.data = list(data)
    return MessageLayout(Float64MultiArray, build, fill)


def clock():
    """rosgraph_msgs/Clock; slot 'clock' (sec, nanosec)."""
    from rosgraph_msgs.msg import Clock

    def build(cdr):
        cdr.stamp('clock')

    def fill(msg, stamp):
        msg.clock.sec, msg.clock.nanosec = stamp
    return MessageLayout(Clock, build, fill)
