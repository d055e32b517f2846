"""PI force control with anti-windup, Sec. II-C (Eq. 7-9) and Sec. IV-B of the paper.

Per axis of the compliant frame Σ_c (order [fx, fy, fz, mx, my, mz]):

    Δf = F_ext − F_d                                  (Eq. 7)
    Δf^Int = K_i ∫ Δf dt                              (Sec. IV-B, stored as ``integral``)
    w_fc = K_p LP(Δf) + Δf^Int                        (the bracket of Eq. 9; τ_fc = Jᵀ w_fc)

LP is a first-order low-pass of the P path only, corner ``p_cutoff`` [Hz] (0 = none, Eq. 9 as
printed; not in the paper). Against a stiff contact the P path closes a loop through the arm's
lightly damped contact mode (40-55 Hz on the force-x wall): its gain there, K_p times the mode's
resonance, with the measurement's lags (one period of fieldbus delay, the sensor's and the
controller's low-passes) is what turned that contact into a limit cycle. LP takes the P path's
gain out at the contact mode and leaves it where the force loop works (0.6 Hz: K_i / (1 + K_p))
and where a push is rejected (docs/sensing.md, "Delay"). The integral sees Δf unfiltered.

Sign convention (DESIGN.md): F_ext is the wrench the environment exerts on the tool, F_d the one
it should exert. With F_d = +10 N along z (a plate below pushes up) and no contact, Δf = −10 N and
w_fc points down: Jᵀ w_fc pushes the tool towards the plate until the plate pushes back with F_d.

Anti-windup (Sec. IV-B, exactly as printed, per axis, evaluated with the integral before this
step's update):  if Δf^Int > val_max and Δf > 0: Δf ← 0;  elif Δf^Int < −val_max and Δf < 0:
Δf ← 0. The zeroed Δf is used for both the P and the I term, so after a contact loss the output
stays at ≈ ±val_max and the tool travels ≈ val_max / K_axis through the impedance spring. The
integral can overshoot val_max by one step's increment. Without anti-windup the integral is
unbounded: only the controller's final torque clipping bounds the result.

Axes outside the force-controlled subspace (``mask`` False) have no P term and their integral
decays exponentially with time constant ``fade_time``. Every discontinuity of the structure is
made bumpless by re-initialising the integral of the affected axes so that the output is
unchanged at that instant (classical bumpless transfer): an axis entering or leaving the mask,
the return of fresh F/T data after a freeze, a change of K_p, and a change of compliant frame
(:meth:`rebase`). ``freeze=True`` (stale F/T data): integral held, P term zero.
"""
import math

import numpy as np

from . import spatial
from .measurement_filter import LowPass


class ForceController:
    """PI force law of Eq. 9 with the anti-windup rule of Sec. IV-B (state: ``integral``)."""

    def __init__(self, kp, ki, integral_limit, anti_windup=True, fade_time=0.2, p_cutoff=0.0):
        self._p_filter = LowPass(6, 0.0)
        self.set_gains(kp, ki, integral_limit, anti_windup, fade_time, bumpless=False,
                       p_cutoff=p_cutoff)
        self.reset()

    # ----------------------------------------------------------------------------------------
    def set_gains(self, kp, ki, integral_limit, anti_windup, fade_time, bumpless=True, p_cutoff=None):
        """Change gains; with ``bumpless`` a K_p change does not step the output. ``p_cutoff``
        (Hz, None = unchanged): the P path's low-pass; a change moves nothing at once."""
        kp = spatial.as_finite_vector(kp, 6, 'force_kp')
        ki = spatial.as_finite_vector(ki, 6, 'force_ki')
        limit = spatial.as_finite_vector(integral_limit, 6, 'integral_limit')
        for name, value in (('force_kp', kp), ('force_ki', ki), ('integral_limit', limit)):
            if np.any(value < 0.0):
                raise ValueError(f'{name} must be >= 0 on every axis, got {value.tolist()}')
        fade_time = spatial.as_finite_scalar(fade_time, 'force fade_time')
        if fade_time < 0.0:
            raise ValueError(f'force fade_time must be >= 0 s, got {fade_time}')
        if p_cutoff is not None:
            p_cutoff = spatial.as_finite_scalar(p_cutoff, 'force_p_filter_cutoff')
            if p_cutoff < 0.0:
                raise ValueError(f'force_p_filter_cutoff must be >= 0 Hz, got {p_cutoff}')
            self._p_filter.set_cutoff(p_cutoff)
        if bumpless and hasattr(self, 'kp') and np.any(kp != self.kp):
            self._rebase_target = self.output.copy()
        self.kp, self.ki, self.integral_limit = kp, ki, limit
        self._kp_masked = None                  # K_p * mask, cached per mask (step)
        self.anti_windup = bool(anti_windup)
        self.fade_time = fade_time

    def reset(self):
        """Forget the integral and the switching history (the next step starts from zero)."""
        self.integral = np.zeros(6)
        self.output = np.zeros(6)
        self.p_term = np.zeros(6)
        self.wrench_error = np.zeros(6)
        self._mask_key = None
        self._mask_float = None
        self._kp_masked = None
        self._decay_key = None
        self._some_axis_free = True
        self._frozen = False
        self._rebase_target = None
        self._p_filter.reset()

    @property
    def p_cutoff(self):
        return self._p_filter.cutoff

    def rebase(self, wrench_transform, offset=None):
        """The compliant frame changed: ``wrench_transform`` (6x6) maps wrenches in the old Σ_c
        coordinates (about the old origin) to the new ones. The next step re-initialises the
        integral so that the output is the same physical wrench as the last one, plus ``offset``
        (6, new coordinates: a wrench the output takes over at a task hand-over, e.g. the spring
        preload the setpoint released)."""
        G = np.asarray(wrench_transform, dtype=float)
        base = self.output if self._rebase_target is None else self._rebase_target
        self._rebase_target = G @ base if offset is None else G @ base + offset

    def add_to_output(self, delta):
        """Shift the output by ``delta`` (6, Σ_c) from the next step on (through the integral): a
        feed-forward the caller knows, e.g. the press ramp after a task hand-over."""
        if self._rebase_target is not None:
            self._rebase_target = self._rebase_target + delta
        self.integral += delta
        self.output = self.output + delta

    # ----------------------------------------------------------------------------------------
    def step(self, measured, desired, mask, dt, freeze=False, p_unfiltered=None):
        """One period: w_fc (6) from F_ext (``measured``) and F_d (``desired``), both in Σ_c.

        ``mask``: 6 booleans, True = force-controlled axis. ``dt`` in s (negative taken as 0).
        ``freeze``: the F/T data is stale: integral held, P term zero. ``p_unfiltered``: None or 6
        booleans, axes whose P path bypasses its low-pass this period (its state follows the
        input, so the filter takes over from there without a jump): the bounded approach, whose
        speed bound is a velocity loop through the P path with no contact yet to guard against.
        """
        mask = np.asarray(mask, dtype=bool)
        dt = dt if dt > 0.0 else 0.0
        integral = self.integral
        delta_f = np.subtract(measured, desired)                     # Eq. 7
        self.wrench_error = delta_f
        key = mask.tobytes()
        if key != self._mask_key:
            self._mask_float = mask.astype(float)                   # what ``* mask`` multiplies by
            self._kp_masked = None
            self._decay_key = None

        if freeze:
            delta_used = np.zeros(6)
            self._p_filter.reset()                                  # P term zero, restarts at once
            p_term = np.zeros(6)
        else:
            delta_used = delta_f * self._mask_float
            if self.anti_windup:                                    # Sec. IV-B, as printed:
                # Δf^Int > val_max ∧ Δf > 0, or Δf^Int < −val_max ∧ Δf < 0  <=>  |Δf^Int| > val_max
                # and Δf^Int Δf > 0 (val_max >= 0); Δf ← 0 there
                # (on plain floats: the same comparisons and products; numpy's any() alone cost more)
                integrals, limits = integral.tolist(), self.integral_limit.tolist()
                for i in range(len(integrals)):
                    value = integrals[i]
                    if abs(value) > limits[i] and value * delta_f[i] > 0.0:
                        delta_used[i] = 0.0
            filtered = self._p_filter.update(delta_used, dt)        # K_p LP(Δf), masked
            if p_unfiltered is not None:                            # (np.copyto's dispatch: 2x this)
                for i, bypass in enumerate(p_unfiltered.tolist()):
                    if bypass:
                        filtered[i] = delta_used[i]
            # (K_p mask) LP(Δf) = (K_p LP(Δf)) mask bit for bit: mask is 1.0 or 0.0 and K_p >= 0
            # (a zero keeps LP(Δf)'s sign either way)
            if self._kp_masked is None:
                self._kp_masked = self.kp * self._mask_float
            p_term = self._kp_masked * filtered

        # bumpless re-initialisation of the integral where the structure changed
        if self._rebase_target is not None:                         # frame or K_p change
            np.subtract(self._rebase_target, p_term, out=integral)
            self._rebase_target = None
        else:
            changed = None
            if key != self._mask_key and self._mask_key is not None:   # axes entering/leaving
                changed = mask != np.frombuffer(self._mask_key, dtype=bool)
            if self._frozen and not freeze:                         # fresh data after a freeze
                changed = mask if changed is None else changed | mask
            if changed is not None:
                integral[changed] = self.output[changed] - p_term[changed]
        if key != self._mask_key:
            self._some_axis_free = not mask.all()
        self._mask_key = key
        self._frozen = bool(freeze)

        integral += self.ki * (delta_used * dt)                     # Δf^Int = K_i ∫ Δf dt
        if self._some_axis_free:                                    # leaving axes fade out
            decay_key = (dt, self.fade_time)
            if decay_key != self._decay_key:                        # constant at a steady rate
                decay = math.exp(-dt / self.fade_time) if self.fade_time > 0.0 else 0.0
                if self._decay_key is None:                         # a new mask (or a reset)
                    self._decay = np.where(mask, 1.0, decay)
                    self._free_axes = np.flatnonzero(~mask).tolist()
                else:                                               # dt changed (a clock's jitter)
                    for i in self._free_axes:
                        self._decay[i] = decay
                self._decay_key = decay_key
            integral *= self._decay

        self.p_term = p_term
        self.output = p_term + integral                             # bracket of Eq. 9
        return self.output
