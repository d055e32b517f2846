"""The setpoint's leash: how far the impedance setpoint may lead the TCP (not in the paper).

The rate limits bound how fast the setpoint x_d moves, not how far it runs ahead of a TCP that
cannot follow. A goal inside the node's reach check but outside the arm's workspace (e.g.
(−1.0, 0.5, 0.5) from S) left x_d at the goal, half a metre from the stretched arm: the spring
K_x x̃ pulled with ~750 N through the straight-elbow singularity, the TCP peaked at 4.2 m/s
(max_linear_speed 0.6) and the elbow still swung ±2.25 rad/s after 5 s.

:class:`SetpointLeash` keeps the lead of x_d over the TCP along the motion-controlled axes of Σ_c
(the force-controlled ones are the force law's: there x_d sits off the TCP by the spring's
preload, and after a contact loss the tool travels val_max / K_x from it, Sec. V-C) within
``setpoint_leash`` metres and ``setpoint_leash_angle`` radians: the rate limiter may not move x_d
beyond the sphere around the TCP (a lead that is already longer, e.g. after a force -> motion
switch following a contact loss, is not pulled in: no torque step). The spring's force therefore saturates at K_x times the leash; a TCP that
is stopped by the end of the workspace holds x_d at the leash and comes to rest there, at the
reachable pose nearest the goal along the pull, instead of being flung through the singularity.
While a TCP follows a reachable goal the leash is slack (the setpoint leads the TCP by millimetres
along the Table I path).

The goal is reported out of reach (``out_of_reach``) once x_d has been restrained by the leash,
or has led a stalled TCP (< ``STALLED_SPEED``) along the motion axes by more than
``OUT_OF_REACH_LEAD`` of the leash (2 cm at 0.05 m: 30 N through a 1500 N/m spring), for
``OUT_OF_REACH_TIME`` without a break: the TCP stopped short of a goal it is pulled
to, at the end of the workspace (the leash holding) or at a joint limit ((−0.4, 0.4, 0.5) from S:
J6 at its limit 4 cm from the goal, the leash slack). Then the leash shortens to
``RESTING_LEAD`` of its length over ``RELAX_TIME``: stretched along the workspace boundary with
the full pull the arm crept on at ~1 mm/s for seconds (its Cartesian inertia, and so the damping,
is large near the singularity); with a fifth of it, it comes to rest. The report holds until a
goal arrives that lies farther than the leash from the one reported (a new goal; the leash
lengthens back over ``RELAX_TIME``).

The leash bounds the spring's pull, not the TCP's speed. While the setpoint accelerates, the arm
lags it by the inertia's share of the spring, λ a / k along the way (without the translational
feed-forward, setpoint_feed.py); when the acceleration ends the impedance closes that lag and the
TCP moves faster than the setpoint while it does: from a lag e at rest relative to the setpoint
at up to ω e exp(−ζ arccos ζ / √(1 − ζ²)) (0.46 ω e at ζ = 0.7; ω = √(k/λ), ζ = d / (2√(kλ))), never
faster than either ω e or (k / d) e. A goal behind the base, (0.8, 0, 0.5) from S, folds the elbow
while the setpoint accelerates at 2 m/s²: the TCP lagged 22 mm and then ran at 0.73 m/s, 1.22 x
``max_linear_speed``.

:class:`TrackingLag` predicts that lag from the setpoint's own motion — the impedance along the
setpoint's way driven by its acceleration and by the damper's delayed velocity feed — and
:func:`catch_up_speed_limit` lowers the setpoint's speed limit by the bound on its closing speed,
so that the setpoint's speed plus the TCP's catch-up stay within ``max_linear_speed``
(``limit_tcp_speed``). Nothing of it is measured: a TCP held off the setpoint by what the model
does not know (a contact it presses on, a joint limit, the gravity model's error, friction in a
hole) is no lag that closes by itself, and the leash is its bound. The Table I path (streamed, up
to 0.35 m/s and 0.55 m/s²) stays below the lowered limit: the Sec. V experiments are unchanged
(docs/transitions.md).
"""
import math

import numpy as np
import pinocchio as pin

#: x_d leading the TCP by more than this fraction of the leash ...
OUT_OF_REACH_LEAD = 0.4
#: ... this long without a break: the goal is out of reach, s.
OUT_OF_REACH_TIME = 0.5
#: A TCP slower than this [m/s] has stalled (far from x_d: stopped short of the goal).
STALLED_SPEED = 0.01
#: Out of reach, the leash shortens to this fraction of its length (the pull to K_x times it) ...
RESTING_LEAD = 0.2
#: ... over this time (and lengthens back over the same when a new goal is given), s.
RELAX_TIME = 0.5


def catch_up_speed_limit(speed_max, lag, stiffness, damping, inertia):
    """The setpoint's speed limit with the TCP ``lag`` m behind it along its way (module
    docstring): ``speed_max`` less the bound on the speed at which the impedance along the way
    (``stiffness`` N/m, ``damping`` N s/m, ``inertia`` kg) closes the lag, min(√(k/λ), k/d) x lag;
    at least 0. ``speed_max`` itself for no lag (or the TCP ahead) or no stiffness."""
    if not (lag > 0.0 and stiffness > 0.0):
        return speed_max
    rate = math.sqrt(stiffness / inertia) if inertia > 0.0 else math.inf
    if damping > 0.0 and stiffness < rate * damping:
        rate = stiffness / damping
    return max(0.0, speed_max - rate * lag) if math.isfinite(rate) else 0.0


class TrackingLag:
    """The TCP's lag behind the setpoint that the setpoint's motion alone makes (module docstring):

        λ ë + d ė + k e = λ ẍ_d + d (ẋ_d − ẋ_d,fed),

    e the lag (3, base axes), ẍ_d the setpoint's acceleration (the change of its twist per period),
    ẋ_d,fed the velocity feed the damper subtracts (low-passed), with the stiffness, damping and
    inertia along the setpoint's way (the same for every axis); backward Euler (stable for any
    gains and period), on plain floats (a period's hot path). ``lag`` and ``rate`` (ė, lists of 3
    floats) are the state; :attr:`idle` when both and the setpoint's twist are zero (then
    :meth:`step` needs not be called)."""

    def __init__(self):
        self.reset()

    def reset(self):
        """No lag (at the start, when the setpoint is put on the TCP)."""
        self.lag = [0.0, 0.0, 0.0]
        self.rate = [0.0, 0.0, 0.0]
        self._twist = (0.0, 0.0, 0.0)
        self.idle = True

    def step(self, twist, fed, stiffness, damping, inertia, dt, accelerated=False):
        """One period ``dt`` s: ``twist`` the setpoint's linear velocity this period, ``fed`` the
        damper's (the first 3 floats of each, m/s, base axes). ``accelerated``: the setpoint's linear
        acceleration is fed forward (``inertia_feedforward: full``), the arm accelerates with it:
        no λ ẍ_d term."""
        if not (dt > 0.0 and inertia > 0.0):
            return
        a, b = damping / inertia, stiffness / inertia
        scale = 1.0 / (1.0 + dt * a + dt * dt * b)
        # [1, -dt; dt b, 1 + dt a] [e; ė]' = [e; ė + dt drive], per axis (unrolled: the hot path)
        t0, t1, t2 = twist[0], twist[1], twist[2]
        e0, e1, e2 = self.lag
        r0, r1, r2 = self.rate
        drive0, drive1, drive2 = a * (t0 - fed[0]), a * (t1 - fed[1]), a * (t2 - fed[2])
        if not accelerated:
            l0, l1, l2 = self._twist
            drive0 += (t0 - l0) / dt
            drive1 += (t1 - l1) / dt
            drive2 += (t2 - l2) / dt
        r0 = (r0 + dt * (drive0 - b * e0)) * scale
        r1 = (r1 + dt * (drive1 - b * e1)) * scale
        r2 = (r2 + dt * (drive2 - b * e2)) * scale
        e0, e1, e2 = e0 + dt * r0, e1 + dt * r1, e2 + dt * r2
        self.lag, self.rate, self._twist = [e0, e1, e2], [r0, r1, r2], (t0, t1, t2)
        self.idle = (t0 == 0.0 and t1 == 0.0 and t2 == 0.0
                     and max(abs(e0), abs(e1), abs(e2), abs(r0), abs(r1), abs(r2)) <= 1e-9)

    def along(self, direction):
        """The lag along ``direction`` (a unit 3-vector: 3 floats), m."""
        lag = self.lag
        return lag[0] * direction[0] + lag[1] * direction[1] + lag[2] * direction[2]


class SetpointLeash:
    """Bounds the lead of the setpoint over the TCP along the motion axes (module docstring)."""

    def __init__(self, length, angle):
        self.holding = False              # x_d was pulled back this period
        self.held_for = 0.0               # s that x_d has led by more than OUT_OF_REACH_LEAD
        self.out_of_reach = False
        self._scale = 1.0                 # the leash's length now / its length
        self._goal = None                 # the goal the report is about
        self._last_tcp = None
        self.contact_force = 1.0          # N: a push back this large along the lead is a contact
        self.set_limits(length, angle)
        self.set_motion_axes(np.ones(6, dtype=bool))

    def set_motion_axes(self, motion):
        """The motion-controlled axes of Σ_c (6 booleans, True = motion): the leash acts on these."""
        motion = np.asarray(motion, dtype=bool)
        self._translation_mask = None if motion[:3].all() else motion[:3].astype(float)
        self._translation_list = None if motion[:3].all() else motion[:3].astype(float).tolist()
        self._rotation_mask = None if motion[3:].all() else motion[3:].astype(float)
        self._any_translation, self._any_rotation = bool(motion[:3].any()), bool(motion[3:].any())

    def new_goal(self, position):
        """A goal (position, base frame) arrived: one farther than the leash from the goal that
        was reported out of reach ends the report."""
        if self.out_of_reach and self._goal is not None:
            step = position - self._goal
            if math.sqrt(float(step @ step)) <= self.length:
                return
            self.out_of_reach = False
            self.held_for = 0.0
        self._goal = np.array(position, dtype=float)

    def set_limits(self, length, angle):
        """``length`` m, ``angle`` rad (> 0; math.inf = no leash); validated by the caller."""
        self.length, self.angle = float(length), float(angle)

    @staticmethod
    def _rotation_lead_bound(rotation, tcp_rotation):
        """The angle between the two rotations (trace formula: cheap), an upper bound of their
        lead along any subset of axes."""
        c = 0.5 * (rotation.ravel().dot(tcp_rotation.ravel()) - 1.0)   # np.vdot's BLAS ddot, less dispatch
        return math.acos(1.0 if c > 1.0 else (-1.0 if c < -1.0 else c))

    def _lead(self, position, tcp_position, R_c):
        """The lead of ``position`` over the TCP along the motion axes (Σ_c axes) and its length;
        plain floats for Σ_c = base (the hot path: ~1 µs instead of ~10 with numpy)."""
        if R_c is None:
            x, y, z = position.tolist()
            a, b, c = tcp_position.tolist()
            lead = [x - a, y - b, z - c]
            mask = self._translation_list
            if mask is not None:
                lead = [lead[0] * mask[0], lead[1] * mask[1], lead[2] * mask[2]]
            return lead, math.sqrt(lead[0] * lead[0] + lead[1] * lead[1] + lead[2] * lead[2])
        lead = R_c.T.dot(position - tcp_position)
        if self._translation_mask is not None:
            lead *= self._translation_mask
        return lead, math.sqrt(lead.dot(lead))

    def _turn(self, rotation, tcp_rotation, R_c):
        turn = pin.log3(rotation.dot(tcp_rotation.T))
        if R_c is not None:
            turn = R_c.T.dot(turn)
        if self._rotation_mask is not None:
            turn *= self._rotation_mask
        return turn

    def apply(self, position, rotation, previous_position, previous_rotation, tcp_position, tcp_rotation,
              R_c, dt, max_step=math.inf, max_turn=math.inf, measured_force=None):
        """x_d's new (position, rotation), moved from (``previous_position``,
        ``previous_rotation``) by the rate limiter, restrained so that its lead over the TCP along
        the motion axes of Σ_c (:meth:`set_motion_axes`; ``R_c`` Σ_c's rotation in base axes, None
        for the base axes) does not grow beyond the leash. A lead that is already longer (an axis
        turned from force to motion control 0.2 m from x_d after a contact loss) is not pulled in:
        the rate limiter takes it in towards the goal, as without the leash. Out of reach, the
        leash shortens and draws x_d in, at most ``max_step`` m and ``max_turn`` rad per period.
        ``measured_force`` (3, Σ_c axes; None = no data): the environment's force on the tool. A
        TCP stalled by a surface that pushes back against the lead with at least
        ``contact_force`` is pressing, not short of a goal out of reach: a motion goal behind
        a surface is how an impedance controller presses (up to K_x times the leash).
        Returns the inputs themselves when the leash is slack."""
        holding = far = False
        if self.out_of_reach:                      # shorten to RESTING_LEAD, or lengthen back
            self._scale = max(RESTING_LEAD, self._scale - dt / RELAX_TIME)
        elif self._scale < 1.0:
            self._scale = min(1.0, self._scale + dt / RELAX_TIME)
        last_tcp, self._last_tcp = self._last_tcp, tcp_position      # (a new array every period)
        if self._any_translation:
            lead, size = self._lead(position, tcp_position, R_c)
            length = self.length * self._scale
            if size > length:
                size_before = (self._lead(previous_position, tcp_position, R_c)[1]
                               if previous_position is not position else size)
                allowed = max(length, size_before - max_step if self.out_of_reach else size_before)
                if size > allowed:
                    correction = np.array(lead) * ((size - allowed) / size)
                    position = position - (correction if R_c is None else R_c.dot(correction))
                    holding = True
            far = size > OUT_OF_REACH_LEAD * self.length
        if self._any_rotation and self._rotation_lead_bound(rotation, tcp_rotation) > min(
                self.angle * self._scale, OUT_OF_REACH_LEAD * self.angle):
            turn = self._turn(rotation, tcp_rotation, R_c)
            angle = math.sqrt(turn.dot(turn))
            max_angle = self.angle * self._scale
            if angle > max_angle:
                before = self._turn(previous_rotation, tcp_rotation, R_c) if previous_rotation is not rotation \
                    else turn
                angle_before = math.sqrt(before.dot(before))
                allowed = max(max_angle, angle_before - max_turn if self.out_of_reach else angle_before)
                if angle > allowed:
                    correction = turn * ((angle - allowed) / angle)
                    rotation = pin.exp3(-(correction if R_c is None else R_c.dot(correction))).dot(rotation)
                    holding = True
            far = far or angle > OUT_OF_REACH_LEAD * self.angle
        if far and not holding:                  # short of x_d: counts only while the TCP stalls
            moved = None if last_tcp is None or dt <= 0.0 else tcp_position - last_tcp
            far = moved is not None and moved.dot(moved) < (STALLED_SPEED * dt) ** 2
            if far and measured_force is not None and self._any_translation and size > 0.0:
                # ... and not held by a surface it presses on (the push back along the lead)
                push_back = -float(lead[0] * measured_force[0] + lead[1] * measured_force[1]
                                   + lead[2] * measured_force[2]) / size
                far = push_back < self.contact_force
        far = holding or far
        self.holding = holding
        self.held_for = self.held_for + dt if far else 0.0
        if self.held_for >= OUT_OF_REACH_TIME - 1e-9:                 # a sum of periods
            self.out_of_reach = True
        return position, rotation
