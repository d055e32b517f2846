"""Cyclic Cartesian goal path of the paper, Sec. V-A, Table I (no ROS).

The first waypoint is the start ``S``; the others form the cycle. With waypoints
``S, 1, 2, 3`` the path is ``S -> 1 -> 2 -> 3 -> 1 -> 2 -> 3 -> 1 -> ...``: one approach segment
``S -> 1``, then each cycle ``1 -> 2 -> 3 -> 1`` (Fig. 4a). After ``cycles`` cycles (0 = forever)
the path holds waypoint 1, where every cycle ends. With only two waypoints ``S, 1`` the "cycle"
is the single point 1, i.e. after ``S -> 1`` each cycle holds 1 for one segment duration.

Every segment lasts ``segment_duration`` and follows the straight line between its waypoints with
the quintic minimum-jerk time scaling ``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5``: velocity and
acceleration are zero at every waypoint, so the goal never has a velocity step. Orientations are
quaternions ``[x, y, z, w]`` (ROS order): one for the whole path (the paper keeps the rotation
constant, Sec. V-A) or one per waypoint, interpolated by slerp with the same time scaling.
Before ``t = 0`` the path holds ``S``.
"""
import math
from typing import NamedTuple

import numpy as np

from lwr_hybrid_control import spatial

# Table I, base frame (m): S, 1, 2, 3.
TABLE_I_WAYPOINTS = np.array([
    [-0.4, 0.0, 0.7],
    [-0.1, 0.2, 0.6],
    [-0.2, 0.0, 0.3],
    [-0.2, -0.2, 0.5],
])
# Tool pointing down: 180 deg about the base x axis, [x, y, z, w].
DEFAULT_ORIENTATION = (1.0, 0.0, 0.0, 0.0)


class TrajectorySample(NamedTuple):
    position: np.ndarray    # (3,) m, base frame
    quaternion: np.ndarray  # (4,) [x, y, z, w]
    velocity: np.ndarray    # (3,) m/s, base frame


_MIN_JERK_PEAK_RATE = 1.875        # max of ds/dtau of min_jerk, at tau = 0.5


def min_jerk(tau):
    """Quintic time scaling ``(s, ds/dtau)`` on ``tau`` in [0, 1]: s(0)=0, s(1)=1, with zero
    first and second derivatives at both ends."""
    tau2 = tau * tau
    s = tau2 * tau * (10.0 - 15.0 * tau + 6.0 * tau2)
    ds = 30.0 * tau2 * (1.0 - 2.0 * tau + tau2)
    return s, ds


def validate_waypoints(waypoints):
    """``(N, 3)`` float array of N >= 2 finite waypoints, from an (N, 3) array or a flat
    ``x y z x y z ...`` list; ValueError naming the problem."""
    try:
        array = np.asarray(waypoints, dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f'waypoints must be numbers x y z x y z ...: {error}') from None
    if array.ndim == 2:
        if array.shape[1] != 3:
            raise ValueError(f'waypoints must have 3 coordinates (x, y, z) each, got shape '
                             f'{array.shape}')
    elif array.ndim <= 1:
        flat = array.reshape(-1)
        if flat.size % 3 != 0:
            raise ValueError(f'waypoints must be a flat list x y z x y z ...; its length '
                             f'{flat.size} is not a multiple of 3')
        array = flat.reshape(-1, 3)
    else:
        raise ValueError(f'waypoints must be an N x 3 array or a flat list, got shape {array.shape}')
    if array.shape[0] < 2:
        raise ValueError(f'waypoints must contain at least 2 points (start and one more), got '
                         f'{array.shape[0]}')
    bad = np.flatnonzero(~np.all(np.isfinite(array), axis=1))
    if bad.size:
        raise ValueError(f'waypoints contain NaN or Inf (waypoint {int(bad[0])}: '
                         f'{array[bad[0]].tolist()})')
    return array.copy()


def validate_orientations(orientation, count):
    """``(count, 4)`` unit quaternions from one quaternion ``[x, y, z, w]`` or one per waypoint
    (``count x 4`` or flat ``4 * count``); ValueError naming the problem."""
    try:
        array = np.asarray(orientation, dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f'orientation must be a quaternion x y z w (or one per waypoint): '
                         f'{error}') from None
    flat = array.reshape(-1)
    if flat.size == 4 and array.ndim <= 1:
        return np.tile(spatial.normalize_quaternion(flat, 'orientation quaternion [x, y, z, w]'),
                       (count, 1))
    if flat.size != 4 * count or (array.ndim == 2 and array.shape[1] != 4) or array.ndim > 2:
        raise ValueError(f'orientation must be one quaternion x y z w (4 values) or one per '
                         f'waypoint ({4 * count} values for {count} waypoints), got {flat.size}')
    quaternions = flat.reshape(count, 4)
    return np.array([spatial.normalize_quaternion(q, f'orientation of waypoint {i}')
                     for i, q in enumerate(quaternions)])


def validate_segment_duration(value):
    try:
        duration = float(value)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f'segment_duration must be a positive number of seconds, got '
                         f'{spatial.short_repr(value)}') from None
    if not math.isfinite(duration) or duration <= 0.0:
        raise ValueError(f'segment_duration must be positive and finite (s), got {duration}')
    return duration


def validate_cycles(value):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer, float, np.floating)):
        raise ValueError(f'cycles must be a non-negative integer (0 = forever), got {value!r}')
    try:
        whole = math.isfinite(value) and value == int(value)
    except OverflowError:                       # an int beyond the float range
        whole = False
    if not whole:
        raise ValueError(f'cycles must be a non-negative integer (0 = forever), got {spatial.short_repr(value)}')
    if value < 0:
        raise ValueError(f'cycles must be non-negative (0 = forever), got {int(value)}')
    return int(value)


class CyclicTrajectory:
    """Goal path ``S -> 1 -> ... -> (N-1) -> 1 -> ...`` (Sec. V-A), see the module docstring.

    ``waypoints``: N x 3 (or flat) positions in the base frame, N >= 2, the first is the start.
    ``segment_duration``: seconds per segment. ``cycles``: number of cycles, 0 = forever.
    ``orientation``: one quaternion ``[x, y, z, w]`` or one per waypoint.
    """

    def __init__(self, waypoints, segment_duration, cycles=0, orientation=DEFAULT_ORIENTATION):
        self.waypoints = validate_waypoints(waypoints)
        self.segment_duration = validate_segment_duration(segment_duration)
        self.cycles = validate_cycles(cycles)
        self.orientations = validate_orientations(orientation, len(self.waypoints))
        self.cycle_length = len(self.waypoints) - 1  # segments per cycle
        self._check_segments_representable()
        self.segment_count = (1 + self.cycles * self.cycle_length) if self.cycles else None
        try:
            self.duration = (float(self.segment_count) * self.segment_duration if self.cycles
                             else math.inf)
        except OverflowError:                   # more segments than a float counts
            self.duration = math.inf
        if self.cycles and not math.isfinite(self.duration):
            raise ValueError(f'cycles = {spatial.short_repr(self.cycles)} of {self.cycle_length} segments of '
                             f'{self.segment_duration:g} s: the duration overflows (0 = forever)')
        self._zero = np.zeros(3)

    def __repr__(self):
        return (f'CyclicTrajectory({len(self.waypoints)} waypoints, segment_duration='
                f'{self.segment_duration}, cycles={self.cycles})')

    def _check_segments_representable(self):
        """Finite waypoints far apart (1e308 and -1e308) make a segment's displacement or its
        peak speed (min-jerk: 1.875 x displacement / duration) overflow to inf: the path would
        sample Inf and NaN goals. ValueError naming the segment instead."""
        for segment in range(1 + self.cycle_length):      # S -> 1, then one whole cycle
            start, end = self.segment_waypoints(segment)
            with np.errstate(over='ignore', invalid='ignore'):
                step = self.waypoints[end] - self.waypoints[start]
                peak = step * (_MIN_JERK_PEAK_RATE / self.segment_duration)
            if not (np.isfinite(step).all() and np.isfinite(peak).all()):
                raise ValueError(
                    f'waypoints {start} -> {end} ({self.waypoints[start].tolist()} -> '
                    f'{self.waypoints[end].tolist()}) are too far apart for a segment of '
                    f'{self.segment_duration:g} s: the displacement or the speed overflows')

    def segment_waypoints(self, segment):
        """Indices ``(start, end)`` of the waypoints of segment ``segment`` (0 = S -> 1)."""
        if segment <= 0:
            return 0, 1
        return 1 + (segment - 1) % self.cycle_length, 1 + segment % self.cycle_length

    def is_done(self, t):
        """True once the last cycle is complete (never for cycles = 0)."""
        return t >= self.duration

    def _hold(self, index):
        return TrajectorySample(self.waypoints[index].copy(), self.orientations[index].copy(),
                                self._zero.copy())

    def sample(self, t):
        """``(position, quaternion, velocity)`` of the goal at time ``t`` (s) since the start."""
        t = float(t)
        if not math.isfinite(t):
            raise ValueError(f'trajectory time must be finite, got {t}')
        if t <= 0.0:
            return self._hold(0)
        if t >= self.duration:
            return self._hold(self.segment_waypoints(self.segment_count - 1)[1])
        periods = t / self.segment_duration
        if not math.isfinite(periods):
            raise ValueError(f'trajectory time {t:g} s is beyond what segments of '
                             f'{self.segment_duration:g} s can count')
        segment = int(t // self.segment_duration)
        tau = periods - segment
        if tau >= 1.0:  # rounding at a boundary
            segment, tau = segment + 1, 0.0
        start, end = self.segment_waypoints(segment)
        s, ds = min_jerk(tau)
        step = self.waypoints[end] - self.waypoints[start]
        position = self.waypoints[start] + s * step
        velocity = step * (ds / self.segment_duration)
        q0, q1 = self.orientations[start], self.orientations[end]
        quaternion = q0.copy() if np.array_equal(q0, q1) else spatial.slerp(q0, q1, s)
        return TrajectorySample(position, quaternion, velocity)
