"""Bounded approach along force-controlled axes: a gentle first touch (not in the paper).

Along a force-controlled axis in free space the force law of Eq. 7-9 sees Δf = −F_d: its P term
pushes with K_p F_d at once and its integral winds up at K_i F_d per second, so the tool reaches
the surface with whatever speed and push it has gathered (Sec. V-C set-up: 0.12 m/s, the F/T
reading 78 N raw, 31 N on a 10 ms average, for a 10 N goal). UR's force mode bounds the TCP speed
along compliant axes instead ("limits"); this is that bound for our force law.

While an axis is *approaching* (force-controlled, a force goal along it, and no contact force
measured yet) the force error the PI law sees along it is scaled by the speed margin

    Δf' = Δf · clip(1 − v_p / v_max, −1, 1)

with v_p the TCP speed along the axis in the direction the law pushes (sign of Δf) and v_max =
``max_approach_speed``. At rest the law is unchanged (Δf' = Δf: the approach is driven); as the
speed nears v_max the P term fades and the integral stops growing, so the integral only holds
what it takes to move at v_max against the impedance spring and damper; beyond v_max the error
reverses and brakes. At the touch the law therefore starts from no wound-up push, and the
momentum the contact absorbs is that of the bounded speed. The scaling is continuous (no step of
the law's output when it starts or ends), and it ends for good on an axis when the measured force
along it reaches ``approach_contact_force`` in the goal's direction (or half the goal, if that is
smaller). A new goal wrench or a new selection of axes starts a new approach; a contact loss does
not (Sec. V-C: after a loss the tool travels val_max / K_x, the anti-windup's bound).
"""
import numpy as np


class ApproachBound:
    """The speed bound of the approach along the translational force axes of Σ_c (state: which
    axes still approach)."""

    def __init__(self, max_speed, contact_force):
        self.approaching = np.zeros(3, dtype=bool)
        self.active = False                              # approaching.any(), kept with it
        self.set_limits(max_speed, contact_force)
        self.first_contact_time = [None, None, None]     # s, per axis of Σ_c, of the last approach

    def set_limits(self, max_speed, contact_force):
        """``max_speed`` m/s (>= 0; 0 = no bound: the force law as printed), ``contact_force`` N
        (> 0); validated by the caller."""
        self.enabled = max_speed > 0.0
        self._inverse_speed = 1.0 / float(max_speed) if self.enabled else 0.0
        self.contact_force = float(contact_force)
        if not self.enabled:
            self.approaching = np.zeros(3, dtype=bool)
            self.active = False

    def start(self, mask):
        """A new approach on the translational force axes of ``mask`` (6 booleans)."""
        self.approaching = np.array(mask[:3], dtype=bool) & self.enabled
        self.active = bool(self.approaching.any())
        self.first_contact_time = [None, None, None]

    def bounded_desired(self, measured, desired, goal, velocity, time):
        """F_d to give the force law so that it sees Δf' (module docstring) along the approaching
        axes: ``measured`` F_ext and ``desired`` F_d (6, Σ_c), ``goal`` the filtered goal wrench
        w_a (6, Σ_c), ``velocity`` the TCP's linear velocity in Σ_c axes (3). Ends the approach of
        an axis at its contact; returns ``desired`` itself when nothing is bounded."""
        bounded = None
        approaching = self.approaching
        goal, measured_f, desired_f = goal.tolist(), measured.tolist(), desired.tolist()   # [:3] used
        velocity = velocity.tolist()              # plain floats: numpy scalars cost ~5x (1 kHz path)
        for i in range(3):
            if not approaching[i]:
                continue
            target = goal[i]
            threshold = min(self.contact_force, 0.5 * abs(target))
            if threshold <= 0.0:
                continue                          # no press asked for: nothing to approach yet
            f = measured_f[i]
            if (f if target > 0.0 else -f) >= threshold:
                approaching[i] = False            # touched: the force law as printed from here
                self.active = bool(approaching.any())
                self.first_contact_time[i] = time
                continue
            error = f - desired_f[i]              # Δf, Eq. 7
            speed = velocity[i] if error > 0.0 else -velocity[i]   # along the push
            scale = 1.0 - speed * self._inverse_speed
            scale = 1.0 if scale > 1.0 else (-1.0 if scale < -1.0 else scale)
            if bounded is None:
                bounded = desired.copy()
            bounded[i] = f - error * scale
        return desired if bounded is None else bounded
