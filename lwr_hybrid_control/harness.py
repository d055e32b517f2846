"""All three nodes in one process, the simulator in lock-step, on simulated time.

Used by the experiment runner, the closed-loop tests and the benchmarks. It drives the system
the way a user would — goals and disturbances on topics, the plate through the simulator's
parameters — and records chosen topics as serialized bytes (CDR, what a subscriber receives):
from the wire (a raw subscription per topic), or straight from the publishers of its own nodes
(``record_from='publishers'``, :class:`PublisherTap`: the experiments' recordings).
"""
import time as wall

import rclpy
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message

from lwr_hybrid_control import scene, spinning
from lwr_hybrid_control.controller_node import ControllerNode
from lwr_hybrid_control.messages import pose_stamped, wrench_stamped
from lwr_hybrid_control.throttle import Listened
from lwr_hybrid_control.trajectory_node import TrajectoryNode
from lwr_sim.sim_node import SimNode

BASE_FRAME = 'lwr_base_link'
# Simulated times are sums of control periods (1e-3 s is not a binary fraction): two times meant to
# be equal differ by rounding, ~1e-16 s per period summed (1e-10 s after 1e6 periods). Times
# closer than this count as equal: far above the rounding, far below a control period.
TIME_TOLERANCE = 1e-9       # s


RECORD_FROM = ('wire', 'publishers')


def _overrides(values):
    return [Parameter(name, value=value) for name, value in values.items()]


class PublisherTap:
    """Records every message a publisher of this process publishes, as the bytes a subscriber
    would receive (``serialize_message``: the same CDR), with the simulated time of its publication,
    and counts as one of the publisher's subscribers (so the nodes' optional topics, published
    only while somebody listens, are published: throttle.Listened asks get_subscription_count).

    The message goes on to DDS only if a real subscriber exists (:class:`throttle.Listened`:
    asked every 100 publications, ~2 us a question; a subscriber that appears gets the messages
    from at most 0.1 s later at 1 kHz, sooner than DDS discovery matches it). Against a raw
    subscription on the wire it saves, per message, the delivery, the executor's wake-up and take
    and a Python callback; for a topic nobody else listens to (the
    inspection topics), the publication too: ~30 % of an experiment's lock-step period
    (benchmarks/bench_experiments.py, docs/performance.md). Messages published by nodes outside
    the System are not seen: the wire records those."""

    def __init__(self, publisher, store, clock_ns):
        self._store, self._clock_ns = store, clock_ns
        self._publish, self._count = publisher.publish, publisher.get_subscription_count
        self._listened = Listened(publisher, count=self._count)   # DDS's subscribers, without the tap
        publisher.publish = self.publish                      # instance attributes: this publisher only
        publisher.get_subscription_count = self.subscription_count

    def subscription_count(self):
        return self._count() + 1

    def publish(self, msg):
        data = bytes(msg) if isinstance(msg, (bytes, bytearray, memoryview)) else serialize_message(msg)
        self._store.append((self._clock_ns(), data))
        if self._listened():
            self._publish(msg)


class System:
    """Simulator + controller (+ optional trajectory) in one executor, lock-stepped.

    ``record`` maps topic names (as seen from the root namespace) to message classes;
    ``record_from``: 'wire' (a raw subscription per topic: everything that arrives, whoever sent
    it) or 'publishers' (:class:`PublisherTap` on the publishers of the System's own nodes, the
    cheap way; a topic none of them publishes is recorded from the wire).
    ``scene_rate`` (Hz): if given, :attr:`scene` collects a :class:`scene.SceneState` (the
    simulator's truth and the controller's consistent goal) every 1/scene_rate of simulated time,
    for the recording's 3D scene and the animation.
    """

    def __init__(self, context, sim=None, controller=None, trajectory=None, record=None, scene_rate=None,
                 record_from='wire'):
        if record_from not in RECORD_FROM:
            raise ValueError(f'record_from {record_from!r}: one of {RECORD_FROM}')
        sim_values = {'lockstep': True}
        sim_values.update(sim or {})
        self.sim = SimNode(context=context, parameter_overrides=_overrides(sim_values))
        controller_values = {'use_sim_time': True}
        controller_values.update(controller or {})
        self.controller = ControllerNode(context=context, parameter_overrides=_overrides(controller_values))
        self.trajectory = None
        if trajectory is not None:
            trajectory_values = {'use_sim_time': True}
            trajectory_values.update(trajectory)
            self.trajectory = TrajectoryNode(context=context,
                                             parameter_overrides=_overrides(trajectory_values))
        self.driver = rclpy.create_node('experiment_driver', context=context)
        self.goal_wrench_pub = self.driver.create_publisher(WrenchStamped, 'goal_wrench', 10)
        self.goal_pose_pub = self.driver.create_publisher(PoseStamped, 'goal_pose', 10)
        self.disturbance_pub = self.driver.create_publisher(WrenchStamped, 'disturbance', 10)
        self.records = {}
        self._types = {}
        self.taps = {}
        for topic, msg_type in (record or {}).items():
            self.records[topic] = []
            self._types[topic] = msg_type
            if record_from == 'publishers':
                publishers = [publisher for node in self.nodes for publisher in node.publishers
                              if publisher.topic_name == topic]
                if publishers:
                    self.taps[topic] = [PublisherTap(publisher, self.records[topic], self._now_ns)
                                        for publisher in publishers]
                    continue
            self.driver.create_subscription(
                msg_type, topic, self._recorder(topic), 1000, raw=True)
        # rclpy's EventsExecutor: no wait-set rebuild per callback, 2-3x the lock-step rate of
        # the SingleThreadedExecutor here, with bit-identical results (benchmarks/bench_sim.py)
        self.executor = spinning.make_executor('events', context)
        for node in self.nodes:
            self.executor.add_node(node)
        self._period_callbacks = []
        self.scene = []
        self._scene_every = None
        if scene_rate is not None:
            period = self.sim.physics.config.control_period
            self._scene_every = max(1, int(round(1.0 / (float(scene_rate) * period))))
            self._scene_next = 0
            self._sample_scene()

    @property
    def nodes(self):
        nodes = [self.sim, self.controller, self.driver]
        if self.trajectory is not None:
            nodes.append(self.trajectory)
        return nodes

    def add_period_callback(self, callback):
        """Call ``callback()`` after every simulated control period while :meth:`run_until`
        spins (in lock-step a spin advances at most one period): a probe of the simulator's truth
        (``system.sim.physics``) in that period's state, as a ``joint_states`` subscriber in the
        executor would see it, without a DDS delivery and an executor event per period."""
        if not callable(callback):
            raise TypeError(f'period callback must be callable, got {callback!r}')
        self._period_callbacks.append(callback)

    def _now_ns(self):
        return int(round(self.sim.physics.time * 1e9))

    def _recorder(self, topic):
        store = self.records[topic]

        def callback(data):
            store.append((self.sim_time_ns, data))
        return callback

    @property
    def sim_time(self):
        return self.sim.physics.time

    @property
    def sim_time_ns(self):
        return int(round(self.sim.physics.time * 1e9))

    def run_until(self, sim_time, events=(), wall_timeout=None, progress=None):
        """Spin until the simulator reaches ``sim_time`` (s).

        ``events``: (time, callable) pairs, each called once, in time order, as soon as the
        simulated time has reached its time (within TIME_TOLERANCE); those due by ``sim_time``
        are all called before this returns, later ones are not. ``wall_timeout`` (s): raise
        TimeoutError if the simulation has not got there by then. ``progress(t)`` is called
        every 0.1 s of simulated time."""
        pending = sorted(events, key=lambda event: event[0])
        physics, spin_once = self.sim.physics, self.executor.spin_once
        start = wall.monotonic()
        last_report = -1.0
        steps = physics.steps
        # the loop is the per-period path of every experiment (in lock-step ~3 spins per period
        # with the recording tapped): work only when a period was simulated
        while physics.time < sim_time - TIME_TOLERANCE:
            while pending and pending[0][0] <= physics.time + TIME_TOLERANCE:
                pending.pop(0)[1]()
            spin_once(timeout_sec=0.05)
            if physics.steps != steps:
                steps = physics.steps
                for callback in self._period_callbacks:
                    callback()
                if self._scene_every is not None and steps >= self._scene_next:
                    self._sample_scene()
                if progress is not None and physics.time - last_report >= 0.1:
                    last_report = physics.time
                    progress(physics.time)
            if wall_timeout is not None and wall.monotonic() - start > wall_timeout:
                raise TimeoutError(f'simulation stuck at t={physics.time:.3f} s (wanted {sim_time} s)')
        for event_time, action in pending:
            if event_time <= sim_time + TIME_TOLERANCE:
                action()

    def _sample_scene(self):
        """One scene sample; in lock-step a spin advances at most one period, so none is missed."""
        self.scene.append(scene.state_of(self.sim.physics, self.controller._core))
        steps = self.sim.physics.steps
        self._scene_next = steps - steps % self._scene_every + self._scene_every

    # --- the user's actions ---------------------------------------------------------------
    def publish_goal_wrench(self, wrench, frame_id=BASE_FRAME):
        self.goal_wrench_pub.publish(wrench_stamped(wrench, frame_id))

    def publish_goal_pose(self, position, quaternion, frame_id=BASE_FRAME):
        self.goal_pose_pub.publish(pose_stamped(position, quaternion, frame_id))

    def push(self, force, frame_id=BASE_FRAME):
        """A disturbance force (N, world axes at the TCP); zero clears it."""
        self.publish_disturbance(force, frame_id)

    def publish_disturbance(self, wrench, frame_id=BASE_FRAME):
        self.disturbance_pub.publish(wrench_stamped(wrench, frame_id))

    def set_parameters(self, node, **values):
        """Set parameters on a node like `ros2 param set` would; returns the results."""
        return node.set_parameters(_overrides(values))

    # --- results ---------------------------------------------------------------------------
    def messages(self, topic):
        """[(sim time s, message)] recorded on ``topic``."""
        msg_type = self._types[topic]
        return [(t * 1e-9, deserialize_message(data, msg_type)) for t, data in self.records[topic]]

    def close(self):
        for node in self.nodes:
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()
