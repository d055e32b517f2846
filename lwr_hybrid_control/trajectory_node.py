"""Node ``trajectory``: plays the cyclic goal path of the paper, Sec. V-A, Table I.

Thin by design: parameters in, :class:`lwr_hybrid_control.trajectory.CyclicTrajectory` samples
out.

Interface (relative names, so a namespace moves everything):
  publishes  goal_pose  geometry_msgs/PoseStamped  the goal on the path, in ``frame_id``

Timing: a timer at ``rate`` Hz on the node's clock. Path time is measured from the first tick at
which the clock is valid: with ``use_sim_time`` nothing is published while ROS time is still zero
(no /clock yet). If the clock jumps back before the start (a simulator reset), the path restarts.
One goal per clock time: a tick at the time of the last goal (the timer catching up on a clock
that steps at the timer's period) sends nothing.

Parameters (defaults: config/trajectory.yaml): ``waypoints``, ``segment_duration``, ``cycles``,
``rate``, ``orientation``, ``frame_id``, ``start_delay``. Every change is validated by the core;
a refused change returns the core's reason and leaves everything as it was. An accepted change of
a path parameter (``waypoints``, ``segment_duration``, ``cycles``, ``orientation``,
``start_delay``) rebuilds the path and restarts it from its first waypoint S (after
``start_delay``) -- note the goal then jumps back to S. ``rate`` and ``frame_id`` take effect at
once without a restart. A per-waypoint orientation and a new waypoint count must be changed
together, with ``set_parameters_atomically``.
"""
import math
import sys
import time

from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.exceptions import ParameterException
from rclpy.node import Node

from lwr_hybrid_control import message_layouts, resources, spinning
from lwr_hybrid_control.trajectory import CyclicTrajectory
from lwr_hybrid_control.throttle import Episode

_DOUBLE = ParameterType.PARAMETER_DOUBLE
# name -> (type, description, range)
_PARAMETERS = {
    'waypoints': (ParameterType.PARAMETER_DOUBLE_ARRAY,
                  'waypoints x y z [m] in frame_id, flat list, at least 2; the first is the start S, '
                  'the others form the cycle (paper Table I)', None),
    'segment_duration': (_DOUBLE, 'duration of every segment, s (minimum-jerk timing)',
                         FloatingPointRange(from_value=0.01, to_value=3600.0)),
    'cycles': (ParameterType.PARAMETER_INTEGER,
               'number of cycles 1 -> ... -> 1 after S -> 1; 0 = forever, then hold waypoint 1',
               IntegerRange(from_value=0, to_value=1000000, step=1)),
    'rate': (_DOUBLE, 'publishing rate of goal_pose, Hz',
             FloatingPointRange(from_value=1.0, to_value=1000.0)),
    'orientation': (ParameterType.PARAMETER_DOUBLE_ARRAY,
                    'orientation quaternion x y z w (ROS order), constant along the path; or 4 values '
                    'per waypoint, slerped', None),
    'frame_id': (ParameterType.PARAMETER_STRING, 'frame of the published goal poses', None),
    'start_delay': (_DOUBLE, 'time to hold S before moving, s',
                    FloatingPointRange(from_value=0.0, to_value=3600.0)),
}
_PATH_PARAMETERS = ('waypoints', 'segment_duration', 'cycles', 'orientation', 'start_delay')


def _descriptor(name):
    kind, description, bounds = _PARAMETERS[name]
    descriptor = ParameterDescriptor(name=name, type=kind, description=description)
    if isinstance(bounds, FloatingPointRange):
        descriptor.floating_point_range = [bounds]
    elif isinstance(bounds, IntegerRange):
        descriptor.integer_range = [bounds]
    return descriptor


def _check_settings(values):
    """(CyclicTrajectory, rate, frame_id, start_delay) of a parameter set, or ValueError."""
    trajectory = CyclicTrajectory(list(values['waypoints']), values['segment_duration'],
                                  values['cycles'], list(values['orientation']))
    rate = float(values['rate'])
    if not math.isfinite(rate) or rate <= 0.0:
        raise ValueError(f'rate must be positive and finite (Hz), got {rate}')
    frame_id = values['frame_id']
    if not isinstance(frame_id, str) or not frame_id.strip():
        raise ValueError(f'frame_id must be a non-empty frame name, got {frame_id!r}')
    start_delay = float(values['start_delay'])
    if not math.isfinite(start_delay) or start_delay < 0.0:
        raise ValueError(f'start_delay must be non-negative and finite (s), got {start_delay}')
    return trajectory, rate, frame_id, start_delay


class TrajectoryNode(Node):
    """Publishes ``goal_pose`` along the cyclic path. ``kwargs`` go to :class:`rclpy.node.Node`
    (``context``, ``parameter_overrides``, ``namespace``, ...). Raises ValueError if the initial
    parameters are invalid."""

    def __init__(self, **kwargs):
        super().__init__('trajectory', **kwargs)
        defaults = resources.load_node_parameters('trajectory.yaml', 'trajectory')
        for name in _PARAMETERS:
            self.declare_parameter(name, defaults[name], _descriptor(name))
        self._trajectory, self._rate, self._frame_id, self._start_delay = \
            _check_settings(self._values())
        self._start = None  # rclpy Time of path time zero, set on the first valid tick
        self._last_sample_ns = None     # the clock time of the last goal sent
        self._done_logged = False
        self._segment = None    # the segment last reported (debug)
        # the clock not coming (use_sim_time without a simulator): once after 2 s, and when it comes
        self._clock_wait = Episode(self, after=2.0)
        self._publisher = self.create_publisher(PoseStamped, 'goal_pose', 10)
        # the goal's CDR written by layout (message_layouts: no PoseStamped object per goal)
        self._layout = message_layouts.pose_stamped(self._frame_id)
        self._timer = self.create_timer(1.0 / self._rate, self._on_timer)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        self.get_logger().info(
            f'{len(self._trajectory.waypoints)} waypoints, {self._trajectory.segment_duration} s '
            f'per segment, cycles={self._trajectory.cycles or "forever"}, {self._rate} Hz, '
            f'frame {self._frame_id!r}')

    # ---------------------------------------------------------------- state for users and tests

    @property
    def trajectory(self):
        """The :class:`CyclicTrajectory` being played."""
        return self._trajectory

    @property
    def start_time(self):
        """rclpy Time of path time zero (the first valid tick), None before it."""
        return self._start

    def path_time(self, now):
        """Path time (s, after ``start_delay``) of a node-clock time, None before the start."""
        if self._start is None:
            return None
        return (now - self._start).nanoseconds * 1e-9 - self._start_delay

    # ---------------------------------------------------------------- parameters

    def _values(self, changes=()):
        values = {name: self.get_parameter(name).value for name in _PARAMETERS}
        for parameter in changes:
            if parameter.name in values:
                values[parameter.name] = parameter.value
        return values

    def _on_set_parameters(self, parameters):
        if not any(parameter.name in _PARAMETERS for parameter in parameters):
            return SetParametersResult(successful=True)
        try:
            _check_settings(self._values(parameters))
        except ValueError as error:
            self.get_logger().warning(f'parameter change refused: {error}')
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _after_set_parameters(self, parameters):
        names = {parameter.name for parameter in parameters} & set(_PARAMETERS)
        if not names:
            return
        trajectory, rate, frame_id, start_delay = _check_settings(self._values())
        if frame_id != self._frame_id:
            self._layout = message_layouts.pose_stamped(frame_id)
        self._frame_id = frame_id
        if 'rate' in names and rate != self._rate:
            self._rate = rate
            self.destroy_timer(self._timer)
            self._timer = self.create_timer(1.0 / rate, self._on_timer)
        if names & set(_PATH_PARAMETERS):
            self._trajectory, self._start_delay = trajectory, start_delay
            self._start = None
            self._done_logged = False
            self._segment = None
            self.get_logger().info(f'{", ".join(sorted(names))} changed: path rebuilt, restarting '
                                   f'from the first waypoint')

    # ---------------------------------------------------------------- timer

    def _on_timer(self):
        now = self.get_clock().now()
        waiting = now.nanoseconds == 0
        if waiting or self._clock_wait.active:
            self._clock_wait.update(
                waiting, time.monotonic(),
                lambda: ('waiting for the clock: ROS time is zero (use_sim_time is true and nothing '
                         'publishes /clock yet: start the simulator); no goal_pose until it comes'),
                lambda duration: f'clock received after {duration:.1f} s: playing the path')
        if waiting:
            return
        if self._start is None:
            self._start = now
        elif now < self._start:
            self.get_logger().warning('clock jumped back before the start: restarting the path')
            self._start = now
            self._done_logged = False
            self._segment = None
        if now.nanoseconds == self._last_sample_ns:
            # the timer caught up on a clock step (sim time in steps of clock_period): a second
            # tick at the same time would send the same sample again, a goal that carries nothing
            return
        self._last_sample_ns = now.nanoseconds
        t = self.path_time(now)
        position, quaternion, _ = self._trajectory.sample(t)
        stamp = divmod(now.nanoseconds, 1_000_000_000)          # (sec, nanosec), as Time.to_msg
        self._publisher.publish(self._layout.encode(stamp, position.tolist() + quaternion.tolist()))
        if self._trajectory.is_done(t):
            if not self._done_logged:
                self._done_logged = True
                self.get_logger().info(f'{self._trajectory.cycles} cycles done: holding '
                                       f'{position.tolist()}')
        elif t >= 0.0:
            segment = int(t // self._trajectory.segment_duration)
            if segment != self._segment:        # progress: debug level, once per segment
                self._segment = segment
                start, end = self._trajectory.segment_waypoints(segment)
                self.get_logger().debug(f't = {t:.1f} s, segment {segment}: waypoint {start} -> {end}')


def main(args=None):
    """Entry point ``ros2 run lwr_hybrid_control trajectory``; returns the exit code (0 after
    Ctrl-C / SIGTERM, 1 when a parameter is refused at start-up)."""
    return spinning.run(TrajectoryNode, args=args if args is not None else sys.argv, name='trajectory',
                        startup_errors=(ValueError, KeyError, FileNotFoundError, ParameterException))


if __name__ == '__main__':
    sys.exit(main())
