"""Filtering of what the controller measures: the wrist wrench and the joint velocity.

A real F/T sensor is noisy and the velocities of the paper's robot are "computed numerically"
from encoder positions (Sec. II-B): differentiated at 1 kHz one encoder count is a velocity spike
of count / period. The force law (Eq. 7-9) and the damper (Eq. 5) would turn this noise straight
into motor torque. Each is passed through a first-order low-pass

    y_k = y_{k-1} + a (x_k - y_{k-1}),     a = 1 - exp(-2 pi f_c dt)

(the exact discretisation for an input held over dt; f_c = 0 passes the input through). Its cost
is phase: -atan(f / f_c) at frequency f, a delay of about 1 / (2 pi f_c) at f << f_c
(docs/sensing.md tabulates it at the force loop's and the impedance's bandwidths). A change of
f_c changes only a: the output stays continuous.
"""
import math

import numpy as np


def phase_lag_deg(frequency, cutoff):
    """Phase lag [deg] of the first-order low-pass with corner ``cutoff`` at ``frequency`` [Hz]
    (0 for cutoff 0: no filter)."""
    if cutoff <= 0.0:
        return 0.0
    return math.degrees(math.atan(frequency / cutoff))


class LowPass:
    """First-order low-pass of a vector signal sampled at a variable dt (module docstring)."""

    def __init__(self, size, cutoff):
        self.output = np.zeros(size)          # one array for the filter's life (ForceController
                                              # writes its P path's state through a view of it)
        self._change = np.zeros(size)
        self._started = False
        self._dt = None
        self.set_cutoff(cutoff)

    @property
    def cutoff(self):
        return self._cutoff

    def set_cutoff(self, cutoff):
        """Corner frequency [Hz], >= 0 (0 = pass-through). The state stays: no jump."""
        cutoff = float(cutoff)
        if not (math.isfinite(cutoff) and cutoff >= 0.0):
            raise ValueError(f'low-pass cutoff must be a finite number >= 0 Hz, got {cutoff!r}')
        self._cutoff = cutoff
        self._dt = None                       # a is recomputed on the next update

    def reset(self):
        """Forget the state: the next input is taken as it is."""
        self._started = False

    def coefficient(self, dt):
        """The coefficient a of this sample's recursion y += a (x - y), or None where the sample
        is taken as it is (the first after a reset, or cutoff 0). It counts as the sample's
        update: the caller runs the recursion itself and writes the new state into ``output``
        (ForceController.step, in its per-axis loop on floats)."""
        if not self._started or self._cutoff <= 0.0:
            self._started = True
            return None
        if dt != self._dt:
            self._set_gain(dt)
        return self._gain_float

    def _set_gain(self, dt):
        self._dt = dt
        gain = 1.0 - math.exp(-2.0 * math.pi * self._cutoff * dt) if dt > 0.0 else 0.0
        self._gain_float = gain
        self._gain = np.array(gain)           # a 0-d array: the same float64, no scalar conversion per call

    def update(self, x, dt):
        """Filter one sample ``x`` taken ``dt`` s after the previous one; returns the output
        (an array owned by the filter, overwritten by the next update)."""
        y = self.output
        if not self._started or self._cutoff <= 0.0:
            y[:] = x
            self._started = True
            return y
        if dt != self._dt:                    # one exp per change of dt (constant at 1 kHz)
            self._set_gain(dt)
        change = self._change
        np.subtract(x, y, change)             # (a positional out: ~0.1 us less than out=)
        change *= self._gain
        y += change
        return y
