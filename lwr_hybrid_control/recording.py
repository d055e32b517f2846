"""MCAP recordings that standard ROS 2 tools read (rosbag2's MCAP layout: ros2msg schemas, CDR data).

Messages are recorded as the serialized bytes that arrived on the wire (``raw=True``
subscriptions), so recording costs no deserialisation in the loop. The file is written by the
Foxglove SDK's MCAP writer (Rust, ``foxglove-sdk``, the live view's library: ~1 µs a message where
the pure-Python ``mcap`` writer took ~15-20, most of an experiment's writing phase), in its own
``foxglove.Context`` (nothing of it reaches a live view's server), zstd chunks compressed on the
calling thread. Schemas are the ``.msg``
definitions installed with the message packages, with their dependencies appended in the
``ros2msg`` concatenated form (a line of 80 '=' then ``MSG: pkg/Type``). A definition that no
installed package ships (tf2_msgs/TFMessage: tf2_msgs is not on PyPI) is read from the standard
text kept in ``lwr_hybrid_control/interfaces/`` (its source: the README there).
"""
import os
import re
import sys
from pathlib import Path

import foxglove
from foxglove.mcap import MCAPWriteOptions

_PRIMITIVES = {
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
    'uint32', 'int64', 'uint64', 'string', 'wstring',
}
_SEPARATOR = '=' * 80
_BUNDLED = Path(__file__).resolve().parent / 'interfaces'   # <package>/msg/<Type>.msg, standard texts


def _share_directories(package):
    try:
        from ament_index_python.packages import get_package_share_directory
        yield Path(get_package_share_directory(package))
    except Exception:  # no ament index entry (pip install): look in the usual prefixes
        pass
    prefixes = [sys.prefix] + os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)
    for prefix in prefixes:
        if prefix:
            yield Path(prefix) / 'share' / package
    yield _BUNDLED / package        # last: an installed definition is preferred


def message_definition_text(package, name):
    """Text of ``<package>/msg/<name>.msg``; raises FileNotFoundError if not installed."""
    for share in _share_directories(package):
        path = share / 'msg' / f'{name}.msg'
        if path.is_file():
            return path.read_text(encoding='utf-8')
    raise FileNotFoundError(f'{package}/msg/{name}.msg not found in any share directory')


def _dependencies(package, text):
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        tokens = line.split()
        field_type = tokens[0]
        if len(tokens) > 1 and '=' in tokens[1]:
            continue  # a constant ("int8 NAME=1"): primitives only
        base = re.sub(r'\[.*\]$', '', field_type)  # arrays: T[], T[N], T[<=N]
        base = re.sub(r'<=\d+$', '', base)  # bounded strings: string<=N
        if base in _PRIMITIVES:
            continue
        if base == 'Header':
            yield 'std_msgs', 'Header'
        elif '/' in base:
            parts = base.split('/')
            yield parts[0], parts[-1]
        else:
            yield package, base


def ros2msg_schema(type_name):
    """The ``ros2msg`` schema text of ``pkg/msg/Type`` including all nested definitions."""
    package, _, name = type_name.split('/')
    main = message_definition_text(package, name)
    seen, order, stack = set(), [], list(_dependencies(package, main))
    while stack:
        dependency = stack.pop(0)
        if dependency in seen:
            continue
        seen.add(dependency)
        text = message_definition_text(*dependency)
        order.append((dependency, text))
        stack.extend(_dependencies(dependency[0], text))
    parts = [main.rstrip('\n')]
    for (pkg, msg), text in order:
        parts.append(f'{_SEPARATOR}\nMSG: {pkg}/{msg}\n{text.rstrip()}')
    return '\n'.join(parts) + '\n'


class McapRecording:
    """Writes serialized ROS 2 messages to an MCAP file, one channel per topic."""

    def __init__(self, path):
        self._context = foxglove.Context()          # its own: no live view's sink sees these channels
        self._writer = foxglove.open_mcap(str(path), allow_overwrite=True, context=self._context,
                                          writer_options=MCAPWriteOptions(profile='ros2', compression_threads=0))
        self._schemas = {}
        self._channels = {}

    def add_topic(self, topic, type_name):
        """Register ``topic`` with message type ``pkg/msg/Type``."""
        if type_name not in self._schemas:
            self._schemas[type_name] = foxglove.Schema(name=type_name, encoding='ros2msg',
                                                       data=ros2msg_schema(type_name).encode())
        self._channels[topic] = foxglove.Channel(topic, message_encoding='cdr', schema=self._schemas[type_name],
                                                 context=self._context, metadata={'offered_qos_profiles': ''})

    def write(self, topic, time_ns, data):
        """One message (its CDR bytes) at ``time_ns`` (log and publish time, ns)."""
        self._channels[topic].log(bytes(data), log_time=time_ns)

    def close(self):
        self._writer.close()
        for channel in self._channels.values():
            channel.close()
