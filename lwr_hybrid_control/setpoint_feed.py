"""Inertia feed-forward of the setpoint's acceleration (not in the paper: an addition to Eq. 5).

Eq. 5 is written for a setpoint at rest. With a moving setpoint x_d the controller already feeds
its twist ẋ_d to the damper (``track_setpoint_velocity``, hybrid_controller). To move with a setpoint that accelerates, the arm needs the force
Λ ẍ_d; without it the spring and the damper must first lag behind to produce it, and what they
produce is the wrench Λ ẍ_d of the *motion* axes only. The arm's inertia couples the axes (Λ is
not diagonal), so a commanded angular acceleration of the tool also pushes along the axes it does
not move on — along a pressed axis that is a change of the contact force (turning the tool
0.1 rad at the default 4 rad/s², 0.5 rad/s while pressing 10 N: 4.3-15.3 N). With the feed-forward

    τ_ff = (M + B) J̄ ẍ_d,      J̄ = M⁻¹ Jᵀ Λ  (dynamically consistent inverse),

the rigid-body dynamics (M + B) q̈ = τ give J q̈ = ẍ_d: the TCP accelerates with the setpoint and
a constrained axis takes no inertial force. B is the motors' (reflected rotor) inertia: with
elastic joints the motor moves with the link below the joint resonance (46 Hz and above here),
so the inertia the motor torques must accelerate is M + B; at the press posture B raises the z-ry
coupling of the Cartesian inertia from 0.88 to 2.75 kg m, and only the feed-forward with B keeps
that turn within 8.0-11.3 N (without B: 5.3-13.5 N). ẍ_d is the rate of change of the velocity
feed the damper subtracts (the low-passed ẋ_d), so the two are consistent (a TCP that follows the
feed sees no damper force and gets its inertia force from the feed-forward); it is bounded by
``max_linear_acceleration`` / ``max_angular_acceleration`` (a faster change is a step of ẋ_d —
the start of a stream, a task change — which the low-pass spreads and the feed-forward must not
amplify).

The feed-forward's input is low-passed (``inertia_feedforward_time_constant``): the setpoint's
acceleration steps at the corners of its trapezoidal profile, and Λ ẍ_d would step with it (up
to 4 Nm per period for a 2 m/s² step at the press posture). The release after a force -> motion
hand-over (task_transition.ReleaseRamp) is not fed forward along the released directions: it blends the two tasks' actuation
quasi-statically and its motion (into the plate, or off it) is not one the TCP is meant to follow
(fed forward, the lift-off of the transitions experiment rose again by 0.28 N, band 0.2 N).
"""
import math

import numpy as np


#: inertia_feedforward: 'off' (Eq. 5 alone), 'rotation' (the angular part of ẍ_d), 'full' (all of it)
MODES = ('off', 'rotation', 'full')


class SetpointFeed:
    """The setpoint's acceleration (the rate of the damper's velocity feed) and the inertia
    feed-forward it calls for (module docstring). State: the last velocity feed."""

    def __init__(self, mode, motor_inertia, time_constant, max_linear_acceleration, max_angular_acceleration):
        self._last_feed = None
        self._rate = np.zeros(6)
        self.acceleration = np.zeros(6)
        self._accelerating = False
        self.set_limits(mode, motor_inertia, time_constant, max_linear_acceleration, max_angular_acceleration)

    @property
    def translation(self):
        """Whether the linear part of ẍ_d is fed forward too (mode 'full')."""
        return self._first == 0

    def set_limits(self, mode, motor_inertia, time_constant, max_linear_acceleration, max_angular_acceleration):
        """Validated by the caller: ``mode`` one of MODES, ``motor_inertia`` (n,) kg m² >= 0,
        ``time_constant`` s >= 0, accelerations > 0."""
        self.enabled = mode != 'off'
        self._first = 0 if mode == 'full' else 3          # 'rotation': ẍ_d's angular part only
        self.time_constant = float(time_constant)
        self.motor_inertia = np.array(motor_inertia, dtype=float)
        self._a_max, self._alpha_max = float(max_linear_acceleration), float(max_angular_acceleration)
        if not self.enabled:
            self.reset()

    def reset(self):
        """No feed-forward (switched off)."""
        self._last_feed = None
        self._rate[:] = 0.0
        self.acceleration[:] = 0.0
        self._accelerating = False

    def torque(self, feed, dt, J, M_inv, Lambda, released=None):
        """τ_ff (n,) for this period's velocity feed ``feed`` (6, the low-passed ẋ_d, base axes;
        None: no feed), or None while there is nothing to feed forward; ``J``, ``M_inv``, ``Lambda``
        at q̄ (link inertia, as the law uses them). ``released``: the projectors (3x3, 3x3) onto
        the directions a hand-over is releasing (task_transition.ReleaseRamp), not fed forward."""
        if not self.enabled or dt <= 0.0:
            return None
        rate = self._rate
        last = self._last_feed
        if feed is None and last is None and not self._accelerating:
            return None                         # at rest: what the branches below would conclude
        if feed is None:
            self._last_feed = None
            rate[:] = 0.0
        elif last is None:                      # the feed starts from zero
            np.multiply(feed, 1.0 / dt, out=rate)
            self._last_feed = feed.copy()
        else:
            np.subtract(feed, last, out=rate)
            rate *= 1.0 / dt
            last[:] = feed
        rate[:self._first] = 0.0
        if released is not None:                # the release's own motion: not fed forward
            P_t, P_r = released
            rate[:3] -= P_t.dot(rate[:3])
            rate[3:] -= P_r.dot(rate[3:])
        if not (self._accelerating or np.count_nonzero(rate)):      # (ndarray.any: 4x the cost)
            return None
        r0, r1, r2, r3, r4, r5 = rate.tolist()          # the norms on plain floats (hot path)
        size = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
        if size > self._a_max:
            rate[:3] *= self._a_max / size
        size = math.sqrt(r3 * r3 + r4 * r4 + r5 * r5)
        if size > self._alpha_max:
            rate[3:] *= self._alpha_max / size
        a = self.acceleration                    # ẍ_d low-passed: the feed-forward's jerk is bounded
        a += (dt / (self.time_constant + dt)) * (rate - a)
        self._accelerating = a.dot(a) > 1e-24
        if not self._accelerating:
            a[:] = 0.0
            return None
        tau = J.T.dot(Lambda.dot(a))             # M q̈_d, q̈_d = J̄ ẍ_d = M⁻¹ Jᵀ Λ ẍ_d
        tau += self.motor_inertia * M_inv.dot(tau)  # + B q̈_d
        return tau
