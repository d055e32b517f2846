"""The scene of :mod:`lwr_hybrid_control.scene` as serialized ROS 2 messages (CDR, little endian,
ROS 2's encapsulation), for the recordings and the live view alike: ``/robot_description``
(std_msgs/String, the URDF), ``/tf_static`` and ``/tf`` (tf2_msgs/TFMessage) and ``/scene/markers``
(visualization_msgs/MarkerArray).

Written here with ``struct``, without the message packages: tf2_msgs is not on PyPI, and rclpy's
serialization of a MarkerArray costs ~0.5 ms (the Python message objects), which the live view
must not spend inside the simulator's 1 kHz thread. The tests compare the bytes with rclpy's
serialization and a reference example.
"""
import struct

from lwr_hybrid_control import resources, scene

_HEADER = b'\x00\x01\x00\x00'          # CDR little endian, plain (XCDR1), options 0


class CdrWriter:
    """Appends CDR primitives, aligned relative to the end of the encapsulation header.

    Messages of one layout (same strings, same sequence lengths) differ only in their numbers:
    given the :meth:`template` of a first one, a writer only collects the numbers (strings are
    then part of the layout and skipped) and :meth:`bytes` writes the whole message with one
    precompiled ``struct.Struct`` (the template's other bytes, strings and padding, are constant
    items of it): the live view's update, ~0.4 µs per field instead of ~1.5."""

    def __init__(self, template=None, start=0):
        if template is None:        # ``start``: the offset (mod 8) at which this part of a message begins
            self.buffer, self.slots, self._layout = bytearray(_HEADER) + bytes(start), [], None
        else:
            self._layout, self._gaps, self._tail = template
            self._values, self._next = [], 0
            self.pack, self.string = self._collect, _skip

    def align(self, size):
        self.buffer += b'\x00' * (-(len(self.buffer) - len(_HEADER)) % size)

    def pack(self, size, fmt, *values):
        """Values of one primitive size (an aligned run of them)."""
        self.align(size)
        code = '<' + fmt
        self.slots.append((len(self.buffer), code))
        self.buffer += struct.pack(code, *values)

    def _collect(self, size, fmt, *values):
        gap = self._gaps[self._next]            # the constant bytes before this field, or None
        self._next += 1
        if gap is not None:
            self._values.append(gap)
        self._values += values

    def uint32(self, value):
        self.pack(4, 'I', value)

    def string(self, text):
        data = text.encode('utf-8') + b'\x00'
        self.align(4)
        self.buffer += struct.pack('<I', len(data)) + data

    def time(self, time_ns):
        sec, nanosec = divmod(int(time_ns), 1_000_000_000)
        self.pack(4, 'iI', sec, nanosec)

    def header(self, time_ns, frame_id):
        self.time(time_ns)
        self.string(frame_id)

    def bytes(self):
        if self._layout is not None:
            if self._tail is not None:
                self._values.append(self._tail)
            return self._layout.pack(*self._values)
        return bytes(self.buffer)

    def template(self):
        """(Struct of the whole message, the constant bytes before each field or None, after the
        last one or None): a run of constant bytes is an ``Ns`` item, zeros (padding) ``Nx``."""
        data, fmt, gaps, end = bytes(self.buffer), ['<'], [], 0

        def constant(chunk):
            if not chunk:
                return None
            if not any(chunk):
                fmt.append(f'{len(chunk)}x')
                return None
            fmt.append(f'{len(chunk)}s')
            return chunk
        for offset, code in self.slots:
            gaps.append(constant(data[end:offset]))
            fmt.append(code[1:])
            end = offset + struct.calcsize(code)
        tail = constant(data[end:])
        layout = struct.Struct(''.join(fmt))
        assert layout.size == len(data)
        return layout, gaps, tail


def _skip(text):
    """A string of a template's layout: already one of its constant items."""


_TEMPLATES = {}             # layout key -> template; a handful of layouts per scene
_TEMPLATES_MAX = 256


def _writer(key):
    return CdrWriter(_TEMPLATES.get(key))


def _done(key, writer):
    if key not in _TEMPLATES and len(_TEMPLATES) < _TEMPLATES_MAX:
        _TEMPLATES[key] = writer.template()
    return writer.bytes()


def string_cdr(text):
    """std_msgs/String."""
    writer = CdrWriter()
    writer.string(text)
    return writer.bytes()


_STAMPED = {}               # (kind, frame_id) -> message_layouts layout; a handful per view


def _stamped(kind, frame_id):
    layout = _STAMPED.get((kind, frame_id))
    if layout is None:
        from lwr_hybrid_control import message_layouts      # (geometry_msgs: on PyPI)
        layout = getattr(message_layouts, kind)(frame_id)
        if len(_STAMPED) < _TEMPLATES_MAX:
            _STAMPED[(kind, frame_id)] = layout
    return layout


def pose_stamped_cdr(time_ns, frame_id, position, quaternion):
    """geometry_msgs/PoseStamped (the nodes' own layout, message_layouts.pose_stamped)."""
    return _stamped('pose_stamped', frame_id).encode(
        divmod(int(time_ns), 1_000_000_000), [float(v) for v in (*position, *quaternion)])


def wrench_stamped_cdr(time_ns, frame_id, wrench):
    """geometry_msgs/WrenchStamped of ``[fx, fy, fz, mx, my, mz]`` (message_layouts.wrench_stamped)."""
    return _stamped('wrench_stamped', frame_id).encode(
        divmod(int(time_ns), 1_000_000_000), [float(v) for v in wrench])


def tf_message_cdr(time_ns, transforms):
    """tf2_msgs/TFMessage: ``transforms`` = [(parent, child, position, quaternion xyzw)], all
    stamped ``time_ns``."""
    key = ('tf',) + tuple((parent, child) for parent, child, _, _ in transforms)
    writer = _writer(key)
    writer.uint32(len(transforms))
    for parent, child, position, quaternion in transforms:
        writer.header(time_ns, parent)
        writer.string(child)
        writer.pack(8, '7d', *position, *quaternion)
    return _done(key, writer)


_STAMP = struct.Struct('<iI')
_BODIES = {}                # (frame, namespace, marker id, start mod 8) -> (its numbers packed, its bytes)
_BODIES_MAX = 256
_NUMBERS = {}               # (points, colours) -> Struct of a marker's numbers (the cache's exact key)


def _marker_body(spec, frame_id, namespace, start):
    """One visualization_msgs/Marker after its stamp, beginning at offset ``start`` (mod 8) of the
    message. A marker whose numbers are those of the last one of its id (the plate, the boxes, a
    DELETE) is the same bytes: kept, keyed by its numbers packed (exact: -0.0 is not 0.0); another
    one of a known layout is its template's Struct with the numbers put in at their places."""
    shape = (len(spec.points), len(spec.colours))
    numbers = _NUMBERS.get(shape)
    if numbers is None:
        numbers = _NUMBERS[shape] = struct.Struct(f'<3i10d4f{3 * shape[0]}d{4 * shape[1]}f')
    values = (spec.id, spec.type, spec.action, *spec.position, *spec.quaternion, *spec.scale, *spec.colour,
              *(v for point in spec.points for v in point), *(v for colour in spec.colours for v in colour))
    exact = numbers.pack(*values)
    slot = (frame_id, namespace, spec.id, start)
    kept = _BODIES.get(slot)
    if kept is not None and kept[0] == exact:
        return kept[1]
    key = ('marker', frame_id, namespace, start) + shape
    compiled = _COMPILED.get(key)
    if compiled is not None:
        layout, arguments, places = compiled
        arguments = list(arguments)
        for place, value in zip(places, values):
            arguments[place] = value
        body = layout.pack(*arguments)[len(_HEADER) + start:]
    else:
        writer = CdrWriter(_TEMPLATES.get(key), start)
        _write_marker(writer, spec, frame_id, namespace)
        body = _done(key, writer)[len(_HEADER) + start:]
        if key in _TEMPLATES:
            _COMPILED[key] = _compiled(_TEMPLATES[key], spec, frame_id, namespace, len(values))
    if len(_BODIES) >= _BODIES_MAX:
        _BODIES.clear()
    _BODIES[slot] = (exact, body)
    return body


_COMPILED = {}              # marker layout key -> (Struct, its arguments, the places of a marker's numbers)


def _compiled(template, spec, frame_id, namespace, count):
    """The arguments of ``template``'s Struct for a marker of ``spec``'s shape with placeholders
    where its numbers go (found by writing a marker of placeholders: the one layout description)."""
    marks = [object() for _ in range(count)]
    k = iter(marks)
    take = lambda n: tuple(next(k) for _ in range(n))  # noqa: E731
    stand_in = scene.MarkerSpec(next(k), next(k), next(k), take(3), take(4), take(3), take(4),
                                tuple(take(3) for _ in spec.points), tuple(take(4) for _ in spec.colours))
    writer = CdrWriter(template)
    _write_marker(writer, stand_in, frame_id, namespace)
    arguments = writer._values + ([writer._tail] if writer._tail is not None else [])
    where = {id(value): place for place, value in enumerate(arguments)}
    return template[0], tuple(arguments), tuple(where[id(mark)] for mark in marks)


def _write_marker(writer, spec, frame_id, namespace):
    """Jazzy's Marker after its stamp (with texture, uv coordinates and mesh_file, all empty here)."""
    writer.string(frame_id)                             # the header's, after the stamp
    writer.string(namespace)
    writer.pack(4, 'iii', spec.id, spec.type, spec.action)
    writer.pack(8, '10d', *spec.position, *spec.quaternion, *spec.scale)      # pose, scale
    writer.pack(4, '4f', *spec.colour)
    writer.pack(4, 'iI', 0, 0)                          # lifetime 0: forever
    writer.pack(1, 'B', 0)                              # frame_locked
    writer.uint32(len(spec.points))
    for point in spec.points:
        writer.pack(8, '3d', *point)
    writer.uint32(len(spec.colours))
    for colour in spec.colours:
        writer.pack(4, '4f', *colour)
    writer.string('')                                   # texture_resource
    writer.header(0, '')                                # texture: sensor_msgs/CompressedImage
    writer.string('')                                   # ... format
    writer.uint32(0)                                    # ... data
    writer.uint32(0)                                    # uv_coordinates
    writer.string('')                                   # text
    writer.string('')                                   # mesh_resource
    writer.string('')                                   # mesh_file.filename
    writer.uint32(0)                                    # mesh_file.data
    writer.pack(1, 'B', 0)                              # mesh_use_embedded_materials


def marker_array_cdr(specs, time_ns, frame_id=scene.BASE_FRAME, namespace=scene.MARKER_NAMESPACE):
    """visualization_msgs/MarkerArray of [scene.MarkerSpec]: the markers' bytes (each aligned as
    CDR aligns it in the message: its start mod 8) after their count, each stamped ``time_ns``."""
    stamp = _STAMP.pack(*divmod(int(time_ns), 1_000_000_000))
    parts, length = [_HEADER, struct.pack('<I', len(specs))], 4       # length: after the header
    for spec in specs:
        pad = -length % 4                               # the stamp's int32
        if pad:
            parts.append(bytes(pad))
        length += pad + _STAMP.size
        body = _marker_body(spec, frame_id, namespace, length % 8)
        parts += (stamp, body)
        length += len(body)
    return b''.join(parts)


class SceneEncoder:
    """Turns :class:`scene.SceneState` samples into ``(topic, time_ns, bytes)``: the description and
    the fixed joints once (with the first sample, and again after :meth:`resend_latched`), then
    ``/tf`` and the markers per sample."""

    def __init__(self, urdf_path=None):
        path = urdf_path or resources.urdf_path()
        with open(path, encoding='utf-8') as stream:
            self.urdf = stream.read()
        self.tree = scene.KinematicTree(self.urdf)
        self._description = string_cdr(self.urdf)
        self._static = self.tree.static_transforms()
        self._latched_due = True

    def latched(self, time_ns):
        """The messages a viewer needs once: the robot description and the static transforms."""
        return [('/robot_description', time_ns, self._description),
                ('/tf_static', time_ns, tf_message_cdr(time_ns, self._static))]

    def resend_latched(self):
        """The next :meth:`encode` includes the latched messages again (a viewer connected)."""
        self._latched_due = True

    def encode(self, state):
        return [message for messages in self.stages(state) for message in messages]

    def stages(self, state):
        """:meth:`encode` in parts, a list of messages per part (the view's update in slices of
        ~0.05 ms, scene_views.py): latched and /tf, then the markers' descriptions (none), then
        the markers. ``state`` is the sample's: it must not change meanwhile (state_of copies)."""
        out = self.latched(state.time_ns) if self._latched_due else []
        self._latched_due = False
        out.append(('/tf', state.time_ns, tf_message_cdr(state.time_ns, self.tree.transforms(state.q))))
        yield out
        specs = scene.markers(state, self.tree)
        yield []
        yield [(scene.MARKER_TOPIC, state.time_ns, marker_array_cdr(specs, state.time_ns))]
