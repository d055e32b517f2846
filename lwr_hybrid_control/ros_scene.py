"""The scene of :mod:`lwr_hybrid_control.scene` as ROS 2 topics, for RViz (issue 15, docs/view.md):
the simulator's ``ros_scene`` parameter.

  robot_description  std_msgs/String                 the URDF, once, transient-local, depth 1
                                                     (a late subscriber, RViz's RobotModel, gets it)
  /tf_static         tf2_msgs/TFMessage              the fixed joints, once, transient-local
  /tf                tf2_msgs/TFMessage              the revolute joints at the link-side truth q
  scene/markers      visualization_msgs/MarkerArray  the plate, the forces, the goal pose, the boxes

The same messages as a recording's and the Foxglove server's: the same
:class:`~lwr_hybrid_control.scene_messages.SceneEncoder` writes them (CDR), published as serialized
bytes (``Publisher.publish(bytes)``), so an update costs what the Foxglove view's does, not the
~0.5 ms of rclpy's message objects for a MarkerArray. ``robot_description`` and ``scene/markers``
are relative (a namespace moves them; in the root namespace they are the recording's
``/robot_description`` and ``/scene/markers``); ``/tf`` and ``/tf_static`` are absolute, where tf2
listens. Stamps are simulated time (RViz with ``use_sim_time``: the simulator publishes /clock).

tf2_msgs is not in the PyPI wheels: where it is not importable, /tf and /tf_static are skipped and
:attr:`RosScene.skipped` says why (the node warns once); the description and the markers are
published all the same.
"""
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from lwr_hybrid_control import scene
from lwr_hybrid_control.scene_messages import SceneEncoder

DESCRIPTION_TOPIC = 'robot_description'
MARKER_TOPIC = 'scene/markers'
TF_TOPIC, TF_STATIC_TOPIC = '/tf', '/tf_static'
# the encoder's (recording's) topic -> the ROS topic published here
TOPIC_OF = {'/robot_description': DESCRIPTION_TOPIC, '/tf_static': TF_STATIC_TOPIC, '/tf': TF_TOPIC,
            scene.MARKER_TOPIC: MARKER_TOPIC}
# as robot_state_publisher and tf2's StaticTransformBroadcaster: the last message kept for late joiners
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
TF_DEPTH = 100              # tf2's TransformBroadcaster
MARKER_DEPTH = 10


def missing_requirement():
    """Why the ROS scene cannot be published at all (None: it can): visualization_msgs is needed."""
    try:
        import visualization_msgs.msg  # noqa: F401
        import std_msgs.msg  # noqa: F401
    except ImportError as error:
        return f'ros_scene needs the visualization_msgs and std_msgs message packages ({error})'
    return None


def tf_message_type():
    """(tf2_msgs' TFMessage, None) or (None, why /tf and /tf_static are skipped)."""
    try:
        from tf2_msgs.msg import TFMessage
    except ImportError as error:
        return None, (f'ros_scene: /tf and /tf_static are not published: the tf2_msgs package is not '
                      f'importable ({error}; it is not in the PyPI wheels, a full ROS 2 install has it); '
                      'robot_description and scene/markers are published')
    return TFMessage, None


class RosScene:
    """Publishers of the scene on ``node`` (made here, destroyed by :meth:`close`).
    :meth:`publish` sends one :class:`scene.SceneState`: the description and the static transforms
    with the first one, /tf and the markers with each."""

    def __init__(self, node, urdf_path=None):
        from std_msgs.msg import String
        from visualization_msgs.msg import MarkerArray
        self._node = node
        self._encoder = SceneEncoder(urdf_path)
        TFMessage, self.skipped = tf_message_type()
        self._publishers = {DESCRIPTION_TOPIC: node.create_publisher(String, DESCRIPTION_TOPIC, LATCHED),
                            MARKER_TOPIC: node.create_publisher(MarkerArray, MARKER_TOPIC, MARKER_DEPTH)}
        if TFMessage is not None:
            self._publishers[TF_STATIC_TOPIC] = node.create_publisher(TFMessage, TF_STATIC_TOPIC, LATCHED)
            self._publishers[TF_TOPIC] = node.create_publisher(TFMessage, TF_TOPIC, TF_DEPTH)
        self.published = 0

    @property
    def topics(self):
        """The ROS topics published (resolved names)."""
        return sorted(p.topic_name for p in self._publishers.values())

    def publish(self, state):
        for _ in self.stages(state):
            pass

    def stages(self, state):
        """:meth:`publish` in slices (a generator: one part of the work per ``next``: the first
        samples nothing, ``state`` is all it reads; then each part of the encoding, each send)."""
        yield
        for messages in self._encoder.stages(state):       # a part encoded: a slice
            yield
            for topic, _, data in messages:                 # each send a slice (rclpy holds the GIL
                publisher = self._publishers.get(TOPIC_OF[topic])   # in it: 20-450 us, the load's)
                if publisher is not None:
                    publisher.publish(data)
                    yield
        self.published += 1

    def resend_latched(self):
        """The robot description and /tf_static again with the next update."""
        self._encoder.resend_latched()

    def close(self):
        for publisher in self._publishers.values():
            self._node.destroy_publisher(publisher)
        self._publishers = {}
