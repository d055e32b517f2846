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
        self._p_state = memoryview(self._p_filter.output)      # its state as plain floats (step)
        self._no_bypass = (False,) * 6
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
        self._axes = None                       # per axis mask, K_p mask, K_i, val_max (step)
        self.anti_windup = bool(anti_windup)
        self.fade_time = fade_time

    def reset(self):
        """Forget the integral and the switching history (the next step starts from zero)."""
        self.integral = np.zeros(6)
        self.output = np.zeros(6)
        self.p_term = np.zeros(6)
        self.wrench_error = np.zeros(6)
        self._mask_key = None
        self._mask_array = None
        self._axes = None
        self._decay_key = None
        self._integral_values = memoryview(self.integral)       # its elements as plain floats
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
        if mask is not self._mask_array:                            # (the last one: a bool array)
            mask = self._mask_array = np.asarray(mask, dtype=bool)
        dt = dt if dt > 0.0 else 0.0
        integral = self.integral
        delta_f = np.subtract(measured, desired)                     # Eq. 7
        self.wrench_error = delta_f
        key = mask.tobytes()
        new_mask = key != self._mask_key
        if new_mask:
            self._axes = None
            self._decay_key = None
            self._some_axis_free = not mask.all()
        if self._axes is None:                                      # a new mask or new gains
            # (K_p mask) LP(Δf) = (K_p LP(Δf)) mask bit for bit: mask is 1.0 or 0.0 and K_p >= 0
            # (a zero keeps LP(Δf)'s sign either way)
            mask_float = mask.astype(float)                         # what ``* mask`` multiplies by
            self._kp_masked = self.kp * mask_float
            self._axes = list(zip(mask_float.tolist(), self._kp_masked.tolist(),
                                  self.ki.tolist(), self.integral_limit.tolist()))

        # bumpless re-initialisation of the integral where the structure changed: per axis the
        # output to keep (None: the axis is not re-initialised), the integral = that − P term
        keep = None
        if self._rebase_target is not None:                         # frame or K_p change
            keep = self._rebase_target.tolist()
            self._rebase_target = None
        else:
            changed = None
            if new_mask and self._mask_key is not None:             # axes entering/leaving
                changed = mask != np.frombuffer(self._mask_key, dtype=bool)
            if self._frozen and not freeze:                         # fresh data after a freeze
                changed = mask if changed is None else changed | mask
            if changed is not None:
                keep = [out if c else None for out, c in zip(self.output.tolist(), changed.tolist())]
        self._mask_key = key
        self._frozen = bool(freeze)

        fade = 1.0                                                  # leaving axes fade out
        if self._some_axis_free:
            decay_key = (dt, self.fade_time)
            if decay_key != self._decay_key:                        # constant at a steady rate
                self._fade = math.exp(-dt / self.fade_time) if self.fade_time > 0.0 else 0.0
                self._decay_key = decay_key
            fade = self._fade

        if freeze:
            self._p_filter.reset()                                  # P term zero, restarts at once
            p_term = np.zeros(6)
        else:
            a = self._p_filter.coefficient(dt)                      # None: LP takes Δf as it is
            filtered = self._p_state.tolist()
            bypass = p_unfiltered.tolist() if p_unfiltered is not None else self._no_bypass
        anti_windup = self.anti_windup and not freeze
        if self._integral_values.obj is not integral:
            self._integral_values = memoryview(integral)
        state, values = self._p_state, self._integral_values
        errors, integrals = delta_f.tolist(), values.tolist()
        # Eq. 7-9 per axis on plain floats: the IEEE operations numpy's elementwise calls did, in
        # their order, without a ~1 µs call overhead for each (docs/step_cost.md)
        for i, (m, kp_m, ki, limit) in enumerate(self._axes):
            value = integrals[i]                                    # Δf^Int before this step
            if freeze:
                d = y = 0.0                                         # (K_p mask 0.0 = +0.0: no P term)
            else:
                e = errors[i]
                d = e * m                                           # masked Δf
                # Sec. IV-B, as printed: Δf^Int > val_max ∧ Δf > 0, or Δf^Int < −val_max ∧ Δf < 0
                # <=> |Δf^Int| > val_max and Δf^Int Δf > 0 (val_max >= 0): Δf ← 0 there
                if anti_windup and abs(value) > limit and value * e > 0.0:
                    d = 0.0
                if a is None or bypass[i]:                          # LP(Δf): y += a (Δf − y), or
                    y = d                                           # the input as it is
                else:
                    y = filtered[i]
                    y = y + a * (d - y)
                state[i] = y
            if keep is not None and keep[i] is not None:            # bumpless re-initialisation:
                value = keep[i] - kp_m * y                          # minus the P term (as below)
            value = value + ki * (d * dt)                           # Δf^Int = K_i ∫ Δf dt
            if m == 0.0:
                value = value * fade                                # exp(−dt / fade_time)
            values[i] = value
        if not freeze:
            p_term = self._kp_masked * self._p_filter.output        # K_p LP(Δf), masked

        self.p_term = p_term
        self.output = p_term + integral                             # bracket of Eq. 9
        return self.output
