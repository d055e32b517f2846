"""Streamed goals into a setpoint target that is smooth at the control rate (not in the paper).

Planners, teleoperation and the trajectory node send goal poses at 10-100 Hz, with jitter; the
controller runs at 1 kHz. Taken as they come, each goal is a step of the filtered goal (up to
1.9 mm every 10 ms along the Table I path): the rate-limited setpoint then moves in bursts at
``max_linear_speed`` and stands still in between, and the TCP's acceleration and the contact
force ripple at the goal rate.

:class:`GoalStream` turns the consistent goals (Eq. 14, after the kinestatic filter) into a
target that is C¹ (continuous position and velocity) and whose velocity is estimated from the
stream. Goal k arriving at t_k (the control loop's time of receipt) starts a cubic Hermite segment
from the target's current position and velocity to the midpoint of goals k−1 and k, with the
velocity (g_k − g_{k−1}) / (t_k − t_{k−1}) (a sender samples its path when it sends), over T,
the smoothed interval of the stream: for evenly spaced
goals this is the uniform quadratic B-spline of the goals (its acceleration is their second
difference; it lags the goals by 1.5 T, 15 ms at 100 Hz). After the segment the target goes on
at that velocity until goal k is reached; a goal that does not come within ``max_interval`` ends
the stream: the target stops at the last goal (a Hermite segment to rest over T).

A goal that is not part of a stream — the first one, one after a pause longer than
``max_interval``, or one that jumps (implied speed beyond the setpoint's rate limits) — becomes
the target at once, and the setpoint's rate limits move the setpoint towards it (as without
interpolation). Rotations are interpolated the same way on the rotation vector relative to the
segment's start.
"""
import math

import numpy as np
import pinocchio as pin

#: Weight of a new interval in the smoothed interval T of the stream (jitter averages out).
INTERVAL_SMOOTHING = 0.2
#: Shortest interval T taken (s): goals faster than this come from the same period.
MIN_INTERVAL = 1e-4
_ZERO3 = np.zeros(3)           # read only


def _hermite_components(x0, v0, x1, v1):
    """The per-component (x0, v0, x1, v1) float tuples of a segment, for :func:`_hermite`
    (taken once per segment, not once per period)."""
    return tuple(zip(x0.tolist(), v0.tolist(), x1.tolist(), v1.tolist()))


def _hermite(components, T, s):
    """Position and velocity at s ∈ [0, 1] of the cubic Hermite from (x0, v0) to (x1, v1) over
    T seconds (v0, v1 in units per second); ``components``: :func:`_hermite_components`."""
    s2, s3 = s * s, s * s * s
    h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
    d00, d10, d01, d11 = 6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s
    # per component on plain floats: the same operations in the same order as the vector
    # expressions h00 x0 + (h10 T) v0 + h01 x1 + (h11 T) v1 and (d00 x0 + d01 x1) / T + d10 v0 +
    # d11 v1 (bit for bit), at a fifth of numpy's cost for 3-vectors (the 1 kHz path while streaming)
    a, b = h10 * T, h11 * T
    position, velocity = [], []
    for x0_i, v0_i, x1_i, v1_i in components:
        position.append(h00 * x0_i + a * v0_i + h01 * x1_i + b * v1_i)
        velocity.append((d00 * x0_i + d01 * x1_i) / T + d10 * v0_i + d11 * v1_i)
    return np.array(position), np.array(velocity)


class GoalStream:
    """The interpolated target of a stream of consistent goal poses (see the module docstring)."""

    def __init__(self, max_interval, max_speed, max_angular_speed):
        self.set_limits(max_interval, max_speed, max_angular_speed)
        self.reset(np.zeros(3), np.eye(3))

    def set_limits(self, max_interval, max_speed, max_angular_speed):
        """``max_interval`` s (0 = no interpolation: every goal is a target at once), the
        setpoint's rate limits m/s and rad/s (a faster goal is a jump)."""
        self.max_interval = float(max_interval)
        self._v_max, self._w_max = float(max_speed), float(max_angular_speed)

    def reset(self, position, rotation, keep_stream=False):
        """Hold ``position``, ``rotation`` (a single goal, or a task change: the consistent goal
        changed without a new goal). ``keep_stream``: the next goal still continues the stream
        (its timing is kept; its step is taken from this pose)."""
        self.position, self.rotation = np.array(position, dtype=float), np.array(rotation, dtype=float)
        self.velocity, self.angular_velocity = np.zeros(3), np.zeros(3)
        self._goal = (self.position.copy(), self.rotation.copy())
        if not keep_stream:
            self._goal_time = None
            self._interval = None
        self._segment = None
        self.moving = False

    @property
    def last_goal(self):
        """The last goal given (position, rotation): where the target ends."""
        return self._goal

    # ------------------------------------------------------------------ input
    def add(self, position, rotation, time):
        """Goal (consistent, base frame) received at ``time`` (s, the control loop's clock).
        Returns True when it continues a stream (interpolated), False when it is a target at once."""
        position, rotation = np.asarray(position, dtype=float), np.asarray(rotation, dtype=float)
        last_position, last_rotation = self._goal
        interval = None if self._goal_time is None or time is None else time - self._goal_time
        streamed = (self.max_interval > 0.0 and interval is not None and interval <= self.max_interval)
        if streamed:
            interval = max(interval, MIN_INTERVAL)
            T = interval if self._interval is None else (
                self._interval + INTERVAL_SMOOTHING * (interval - self._interval))
            step = position - last_position
            turn = pin.log3(rotation.dot(last_rotation.T))
            v_goal, w_goal = step / interval, turn / interval    # sampled when sent
            if (math.sqrt(float(v_goal @ v_goal)) > self._v_max
                    or math.sqrt(float(w_goal @ w_goal)) > self._w_max):
                streamed = False                  # a jump: through the setpoint's rate limits
        if not streamed:
            self.reset(position, rotation)
            self._goal_time = time
            return False
        self.evaluate(time)                       # the target's state now: the segment's start
        self._interval = T
        mid_position = last_position + 0.5 * step
        mid_rotation = pin.exp3(0.5 * turn).dot(last_rotation)
        self._start_segment(time, max(1.5 * T - 0.5 * interval, 0.25 * T), mid_position, v_goal, mid_rotation, w_goal)
        self._goal = (position.copy(), rotation.copy())
        self._goal_time = time
        return True

    def _start_segment(self, time, T, position, velocity, rotation, angular_velocity, final=False):
        """A Hermite segment from the target's state now to the given one over T; ``final``: to
        rest at the last goal of a stream that ended."""
        turn = pin.log3(rotation.dot(self.rotation.T))     # end rotation relative to the start
        rotating = bool(np.any(turn) or np.any(self.angular_velocity) or np.any(angular_velocity))
        v1, w1 = velocity.copy(), angular_velocity.copy()
        # the start state enters through the curves' components only (floats, taken now)
        self._segment = (time, T, position, v1, self.rotation.copy(), turn, w1, rotating, final,
                         _hermite_components(self.position, self.velocity, position, v1),
                         _hermite_components(_ZERO3, self.angular_velocity, turn, w1))
        self.moving = True

    # ------------------------------------------------------------------ output
    def evaluate(self, time):
        """Update ``position``, ``rotation``, ``velocity``, ``angular_velocity`` for ``time``."""
        segment = self._segment
        if segment is None or time is None:
            return
        t0, T, p1, v1, R0, r1, w1, rotating, final, path, turning = segment
        s = (time - t0) / T
        if s < 0.0:
            s = 0.0
        if s <= 1.0:
            self.position, self.velocity = _hermite(path, T, s)
            if rotating:
                r, self.angular_velocity = _hermite(turning, T, s)
                self.rotation = pin.exp3(r).dot(R0)
            return
        # past the segment (the next goal is late): on at the end velocity for up to one interval
        # (arrival jitter up to ±50 %), which passes the last goal g_k = p1 + v1 T / 2 by at most
        # half a step; then the stream has ended: a segment to rest at g_k over T
        extra = time - t0 - T
        if not final and extra < T:
            self.position = p1 + v1 * extra
            self.velocity = v1
            if rotating:
                self.rotation = pin.exp3(r1 + w1 * extra).dot(R0)
                self.angular_velocity = w1
            return
        goal_position, goal_rotation = self._goal
        if not final and (np.any(v1) or np.any(w1)):
            self.position = p1 + v1 * T
            if rotating:
                self.rotation = pin.exp3(r1 + w1 * T).dot(R0)
            self._start_segment(t0 + 2.0 * T, T, goal_position, np.zeros(3), goal_rotation, np.zeros(3),
                                final=True)
            self.evaluate(time)
            return
        self.position, self.rotation = goal_position.copy(), goal_rotation.copy()
        self.velocity, self.angular_velocity = np.zeros(3), np.zeros(3)
        self._segment = None
        self.moving = False
