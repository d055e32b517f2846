"""The scene served live over Foxglove's WebSocket protocol (``foxglove-sdk``): no ROS install on
the viewer's side; open the Foxglove app, "Open connection", ``ws://<host>:<port>`` (docs/view.md).

The channels are those of a recording, with the same ros2msg schemas and CDR bytes
(:mod:`lwr_hybrid_control.scene_messages`): ``/robot_description``, ``/tf_static``, ``/tf``,
``/scene/markers``, and the plotted topics: the simulator's ``/lwr_sim/tcp_pose`` and the
controller's of ``FORWARDED``, so that ``docs/foxglove-layout.json`` shows a recording and the live
system alike. The view writes them itself from the simulator and, in ``bringup``, the controller
core in the same process: both nodes publish these inspection topics only while somebody
subscribes (a subscription made the controller publish three more messages every period, +0.3 ms
of CPU per period here). A simulator without a controller in its process takes the controller's
from subscriptions instead (depth 1, newest only, of a node no executor spins: no callback in
any control period; the controller then publishes them).

Cost: an update runs at the view's rate (``view_rate``, 20 Hz by default), not per control period,
in slices (:meth:`LiveView.stages`, driven by :mod:`lwr_hybrid_control.scene_views`): ~0.3 ms of
the simulator's thread per update in all, the longest slice ~0.08 ms (benchmarks/bench_view.py).
"""
import dataclasses

from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.qos import QoSProfile

from lwr_hybrid_control import scene
from lwr_hybrid_control.messages import pose_values
from lwr_hybrid_control.recording import ros2msg_schema
from lwr_hybrid_control.scene_messages import SceneEncoder, pose_stamped_cdr, wrench_stamped_cdr

# topics the layout plots, as the nodes publish them (root namespace)
TCP_POSE_TOPIC = '/lwr_sim/tcp_pose'
FORWARDED = {
    '/controller/filtered_pose': PoseStamped,
    '/controller/measured_wrench': WrenchStamped,
    '/controller/filtered_wrench': WrenchStamped,
}
GOAL_POSE_TOPIC = '/controller/filtered_pose'
SERVER_NAME = 'lwr_hybrid_control'


def _type_name(msg_type):
    return f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"


class LiveView:
    """A Foxglove WebSocket server showing ``physics`` (an LwrPhysics) and, if given, the
    ``controller`` (a HybridController in the same process: the goal force and pose); without
    one the goal pose comes from the controller's ``filtered_pose`` topic and no goal force is
    drawn (its compliant_frame is the controller's to know)."""

    def __init__(self, physics, context, host='127.0.0.1', port=8765, controller=None):
        try:
            import foxglove
        except ImportError as error:
            raise ValueError(f'the live view needs the foxglove-sdk package ({error}); '
                             'pip install foxglove-sdk (requirements.txt)') from None
        import rclpy
        self.physics = physics
        self.controller = controller
        self._host = host
        self._goal_pose = None
        self._encoder = SceneEncoder()
        self._foxglove = foxglove.Context()
        view = self

        class Listener(foxglove.ServerListener):
            def on_subscribe(self, client, channel):       # the server's thread: a flag only
                if channel.topic in ('/robot_description', '/tf_static'):
                    view._encoder.resend_latched()
        try:
            self.server = foxglove.start_server(name=SERVER_NAME, host=host, port=int(port),
                                                context=self._foxglove, server_listener=Listener())
        except Exception as error:  # noqa: BLE001 - the SDK raises its own kinds
            raise ValueError(f'the live view cannot serve on {host}:{port}: {error}') from None
        self._channels = {}
        types = dict(scene.TOPICS, **{topic: _type_name(t) for topic, t in FORWARDED.items()})
        types[TCP_POSE_TOPIC] = _type_name(PoseStamped)
        for topic, type_name in types.items():
            schema = foxglove.Schema(name=type_name, encoding='ros2msg', data=ros2msg_schema(type_name).encode())
            self._channels[topic] = foxglove.Channel(topic, schema=schema, message_encoding='cdr',
                                                     context=self._foxglove)
        self._node = rclpy.create_node('lwr_live_view', context=context)    # never spun
        self._subscriptions = None          # made at the first update without a controller
        self.published = 0

    def _subscribe(self):
        self._subscriptions = {topic: self._node.create_subscription(t, topic, lambda _: None, QoSProfile(depth=1),
                                                                     raw=True)
                               for topic, t in FORWARDED.items()}

    @property
    def port(self):
        return self.server.port

    @property
    def url(self):
        return f'ws://{self._host}:{self.port}'

    def _take(self, topic):
        """The newest message on ``topic`` since the last take (raw CDR), or None."""
        subscription = self._subscriptions[topic]
        with subscription.handle:
            taken = subscription.handle.take_message(subscription.msg_type, True)
        return None if taken is None else taken[0]

    def publish(self, state=None):
        """One view update: ``state`` (a :class:`scene.SceneState`; None: the scene now), and the
        newest message of each forwarded topic."""
        for _ in self.stages(state):
            pass

    def stages(self, state=None):
        """:meth:`publish` in slices (a generator: one part of the work per ``next``): the first
        takes what the state does not hold (copies of the controller's values, the forwarded
        messages), then each part of the encoding and each send is one."""
        if state is None:
            state = scene.state_of(self.physics, self.controller)
        if self.controller is not None:
            forwarded = self._controller_values(state)
        else:
            if self._subscriptions is None:
                self._subscribe()
            forwarded = {topic: self._take(topic) for topic in FORWARDED}
        if state.tcp_quaternion is None:
            tcp = self.physics.tcp_pose()
        else:
            tcp = state.tcp_position, state.tcp_quaternion
        yield
        if self.controller is None and forwarded[GOAL_POSE_TOPIC] is not None:
            from rclpy.serialization import deserialize_message
            position, quaternion = pose_values(deserialize_message(forwarded[GOAL_POSE_TOPIC], PoseStamped))
            self._goal_pose = (position, quaternion)
        if self.controller is None:         # a copy: the state may feed the other views too
            state = dataclasses.replace(state, goal_pose=self._goal_pose)
        out = []
        for messages in self._encoder.stages(state):       # each part encoded: a slice
            out += messages
            yield
        out.append((TCP_POSE_TOPIC, state.time_ns, pose_stamped_cdr(state.time_ns, scene.BASE_FRAME, *tcp)))
        out += [(topic, state.time_ns, data() if callable(data) else bytes(data))
                for topic, data in forwarded.items() if data is not None]
        yield
        # all sent in one slice: the SDK's first log of a burst costs ~30-150 us (it wakes the server's
        # thread; the GIL held), each further one ~1 us
        for topic, time_ns, data in out:
            self._channels[topic].log(data, log_time=time_ns)
        self.published += 1

    def _controller_values(self, state):
        """The controller node's inspection topics from its core (the same values and frames): the
        values copied now, each message written when sent (a callable)."""
        from lwr_hybrid_control.controller_node import COMPLIANT_FRAME
        core, time_ns = self.controller, state.time_ns
        position, quaternion = state.goal_pose if state.goal_pose is not None else core.filtered_goal
        measured, filtered = list(map(float, core.measured_wrench_compliant)), list(map(float, core.filtered_wrench))
        return {'/controller/filtered_pose': lambda: pose_stamped_cdr(time_ns, scene.BASE_FRAME, position, quaternion),
                '/controller/measured_wrench': lambda: wrench_stamped_cdr(time_ns, COMPLIANT_FRAME, measured),
                '/controller/filtered_wrench': lambda: wrench_stamped_cdr(time_ns, COMPLIANT_FRAME, filtered)}

    def resend_latched(self):
        """The robot description and /tf_static again with the next update."""
        self._encoder.resend_latched()

    def close(self):
        self.server.stop()
        for channel in self._channels.values():
            channel.close()
        self._node.destroy_node()
