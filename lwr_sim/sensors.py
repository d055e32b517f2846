"""What the simulated LWR4 measures: its sensors as real ones read (docs/sensing.md).

No ROS, no MuJoCo in here: :class:`SensorModel` takes the plant's truth once per control period
(the wrist wrench after the driver's tool compensation, the motor positions theta and velocities,
the joint torques tau_J of Eq. 3) and gives what the robot's sensors report:

* **wrist F/T sensor** (strain gauges, defaults of an ATI Mini45 SI-290-10, config/sim.yaml):
  its internal first-order low-pass (``ft_filter_cutoff``) on the physical wrench, a bias that
  starts at ``ft_bias`` and drifts as a random walk (``ft_bias_drift`` per sqrt(s)), white noise
  (``ft_noise_std``), the resolution of its counts (``ft_resolution``), and the driver's tare
  offset (the averaged reading, below a count), taken at start-up (``ft_tare_at_start``) and by
  :meth:`SensorModel.tare`::

      w_meas = Q(LPF(w) + bias + noise) - tare,          Q(x) = q round(x / q)

* **motor encoders**: theta quantized to ``encoder_resolution`` (link units);
* **joint velocities** numerically differentiated from the quantized positions, as on the
  paper's robot (Sec. II-B): theta_dot_k = (theta_k - theta_{k-1}) / T;
* **joint torque sensors**: tau_J plus white noise (``joint_torque_noise_std``);
* **delay**: everything reaches the controller ``measurement_delay`` control periods late.

Every random number comes from one ``numpy.random.Generator`` seeded with ``sensor_seed`` and
re-seeded by :meth:`SensorModel.reset`: the same seed gives bit-identical runs. With
``ideal_sensors`` the outputs are the truth, undelayed (theta_dot from the integrator).

Hot path (1 kHz): preallocated arrays, one draw of 19 normals per period, no allocation.
"""
import math

import numpy as np

N_JOINTS = 7
_WRENCH, _THETA, _THETA_DOT, _TAU = slice(0, 6), slice(6, 13), slice(13, 20), slice(20, 27)
_COUNTED = slice(0, 13)                     # the F/T reading and theta: rounded to their counts
_SAMPLE_SIZE = 27
MAX_DELAY = 100                    # control periods (0.1 s at 1 kHz: far beyond any bus)
MAX_SEED = 2 ** 31 - 1
_NORMAL_BLOCK = 64                 # periods of normals drawn at once
# Field name -> length (0 = scalar) of the sensor parameters of SimConfig / config/sim.yaml
VECTOR_FIELDS = {'ft_noise_std': 6, 'ft_resolution': 6, 'ft_bias': 6, 'ft_bias_drift': 6,
                 'encoder_resolution': N_JOINTS, 'joint_torque_noise_std': N_JOINTS}
FLAG_FIELDS = ('ideal_sensors', 'ft_tare_at_start')


def _finite_vector(value, length, name):
    try:
        vector = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be {length} numbers, got {value!r}') from None
    if vector.size != length or not np.all(np.isfinite(vector)):
        raise ValueError(f'{name} must be {length} finite numbers, got {vector.tolist()}')
    return vector


def _whole(value, name, low, high):
    try:
        whole = not isinstance(value, (bool, np.bool_)) and int(value) == value
    except (TypeError, ValueError, OverflowError):
        whole = False
    if not whole or not low <= int(value) <= high:
        raise ValueError(f'{name} must be an integer in [{low}, {high}], got {value!r}')
    return int(value)


def normalized_sensor_fields(values):
    """The sensor fields of a mapping, validated and normalised (tuples, int, float, bool);
    ValueError naming the field otherwise."""
    out = {}
    for name, length in VECTOR_FIELDS.items():
        vector = _finite_vector(values[name], length, name)
        if name != 'ft_bias' and np.any(vector < 0.0):
            raise ValueError(f'{name} must be >= 0 everywhere, got {vector.tolist()}')
        out[name] = tuple(float(v) for v in vector)
    for name in FLAG_FIELDS:
        if not isinstance(values[name], (bool, np.bool_)):
            raise ValueError(f'{name} must be a bool, got {values[name]!r}')
        out[name] = bool(values[name])
    cutoff = values['ft_filter_cutoff']
    if isinstance(cutoff, (bool, np.bool_)) or not isinstance(cutoff, (int, float, np.integer, np.floating)) \
            or not math.isfinite(cutoff) or not 0.0 <= cutoff <= 1e5:
        raise ValueError(f'ft_filter_cutoff must be a number in [0, 1e5] Hz (0 = no filter), got {cutoff!r}')
    out['ft_filter_cutoff'] = float(cutoff)
    out['measurement_delay'] = _whole(values['measurement_delay'], 'measurement_delay', 0, MAX_DELAY)
    out['sensor_seed'] = _whole(values['sensor_seed'], 'sensor_seed', 0, MAX_SEED)
    return out


def low_pass_coefficient(cutoff, period):
    """a of y += a (x - y): the exact discretisation of a first-order low-pass with corner
    ``cutoff`` [Hz] for an input held over ``period`` [s]; 1 (pass-through) for cutoff 0."""
    if cutoff <= 0.0:
        return 1.0
    return 1.0 - math.exp(-2.0 * math.pi * cutoff * period)


class SensorModel:
    """The robot's sensors (module docstring); ``sample`` once per control period."""

    def __init__(self, values, period):
        """``values``: a mapping (e.g. a SimConfig's fields) with the sensor fields; ``period``:
        the control period [s] (the sensors sample once per period)."""
        cfg = normalized_sensor_fields(values)
        self.ideal = cfg['ideal_sensors']
        self.period = float(period)
        self.delay = 0 if self.ideal else cfg['measurement_delay']
        self.seed = cfg['sensor_seed']
        self.tare_at_start = cfg['ft_tare_at_start']
        self.noise_std = np.array(cfg['ft_noise_std'])
        self.resolution = np.array(cfg['ft_resolution'])
        self.initial_bias = np.array(cfg['ft_bias'])
        self.bias_drift = np.array(cfg['ft_bias_drift'])
        self.filter_cutoff = cfg['ft_filter_cutoff']
        self.encoder_resolution = np.array(cfg['encoder_resolution'])
        self.torque_noise_std = np.array(cfg['joint_torque_noise_std'])
        self._alpha = low_pass_coefficient(self.filter_cutoff, self.period)
        self._drift_step = self.bias_drift * math.sqrt(self.period)
        # quantizers: step q where q > 0, identity elsewhere (q_safe = 1 there, masked)
        self._ft_q = np.where(self.resolution > 0.0, self.resolution, 1.0)
        self._ft_quantized = self.resolution > 0.0
        self._enc_q = np.where(self.encoder_resolution > 0.0, self.encoder_resolution, 1.0)
        self._enc_quantized = self.encoder_resolution > 0.0
        # the F/T reading and theta are rounded together: they are new[0:13] (_COUNTED)
        self._quantum = np.concatenate([self._ft_q, self._enc_q])
        self._quantized = np.concatenate([self._ft_quantized, self._enc_quantized])
        self._all_quantized = bool(self._quantized.all())
        # the 19 normals of a period times their scales in one product: F/T noise, bias drift
        # step, joint torque noise
        self._noise_scale = np.concatenate([self.noise_std, self._drift_step, self.torque_noise_std])
        # state, preallocated, with the views the hot path uses made once (it allocates nothing);
        # the normals are drawn _NORMAL_BLOCK periods at a time (one generator call; the generator
        # fills its output in order, so row k is the k-th period's 19 normals as drawn one by one)
        self._normal_block = np.zeros((_NORMAL_BLOCK, 19))
        self._normal_rows = list(self._normal_block)
        self._normal_next = _NORMAL_BLOCK       # none left: the first period draws a block
        self._scaled = np.zeros(19)
        self._scaled_noise, self._scaled_drift, self._scaled_torque = (
            self._scaled[0:6], self._scaled[6:12], self._scaled[12:19])
        self._rng = np.random.default_rng(self.seed)
        self.bias = self.initial_bias.copy()
        self.tare_offset = np.zeros(6)
        self._filtered = np.zeros(6)            # LPF(w), the sensor's internal filter state
        self._uncounted = np.zeros(13)          # F/T reading before the tare and theta, unrounded
        self._uncounted_wrench, self._uncounted_theta = self._uncounted[_WRENCH], self._uncounted[_THETA]
        self._drift = np.zeros(6)               # scratch
        # the delay line: a period's sample is measured into its slot (the oldest one), the output
        # is the slot written `delay` periods ago; at least two slots, so that the last sample's
        # theta (the difference quotient's previous count) is still there while the new one is made
        self._ring = np.zeros((max(self.delay + 1, 2), _SAMPLE_SIZE))
        self._ring_rows = list(self._ring)      # a view per slot
        self._slot_views = [(row[_COUNTED], row[_WRENCH], row[_THETA], row[_THETA_DOT], row[_TAU])
                            for row in self._ring_rows]
        self._head = 0                          # the slot the next sample goes to
        self.output = self._ring[0]             # the sample that reaches the controller now
        self.samples = 0

    # ------------------------------------------------------------------ outputs
    @property
    def wrench(self):
        """The F/T reading the controller receives now (view, do not modify)."""
        return self.output[_WRENCH]

    def fill_motor_state(self, theta, theta_dot, tau_J):
        """Write the measured θ, θ̇ and τ_J into three preallocated 7-arrays."""
        out = self.output
        theta[:] = out[_THETA]
        theta_dot[:] = out[_THETA_DOT]
        tau_J[:] = out[_TAU]

    # ------------------------------------------------------------------ sampling
    def reset(self, wrench, theta, theta_dot, tau_J):
        """Start again (same seed: the same noise again) from the plant at rest: the filter
        settled on ``wrench``, the bias at ``ft_bias`` (tared away if ``ft_tare_at_start``),
        zero differentiated velocity, the delay line filled with this first sample."""
        self._rng = np.random.default_rng(self.seed)
        self._normal_next = _NORMAL_BLOCK
        self.bias[:] = self.initial_bias
        self._filtered[:] = wrench
        self.tare_offset[:] = 0.0
        if self.tare_at_start:
            self.tare()
        self.samples = 0
        self._measure(wrench, theta, theta_dot, tau_J, 0, first=True)
        self._ring[1:] = self._ring[0]
        self._head = 0
        self.output = self._ring[0]

    def sample(self, wrench, theta, theta_dot, tau_J):
        """One control period: measure the truth given, push it into the delay line; ``output``
        is then the sample of ``measurement_delay`` periods ago."""
        head = self._head
        self._measure(wrench, theta, theta_dot, tau_J, head)
        rows = self._ring_rows
        self._head = (head + 1) % len(rows)
        self.output = rows[head - self.delay]   # written `delay` periods ago (negative: from the end)
        self.samples += 1

    def tare(self):
        """The driver's bias/tare command: the present reading (load included, noise-free as
        if averaged) becomes the zero. Not rounded to counts: the noise (std >= a count) dithers
        the quantizer, so the mean of the readings a driver averages resolves the offset below a
        count (a tare in whole counts left up to half a count, 0.06 N, which the force law's
        integral then wound into a drift along a free zero-force axis: filter-z 2.8 mm over 15 s)."""
        np.add(self._filtered, self.bias, out=self.tare_offset)

    @staticmethod
    def _quantize(values, q, mask, out):
        """``out`` = values rounded to whole steps q where mask (q > 0), values elsewhere."""
        if mask.all():                            # the usual case: in place, no temporaries
            np.divide(values, q, out=out)
            np.rint(out, out=out)
            out *= q
        else:
            out[:] = np.where(mask, np.rint(values / q) * q, values)
        return out

    def _measure(self, wrench, theta, theta_dot, tau_J, slot, first=False):
        """The sample of this period's truth into ring slot ``slot``: w_meas = Q(LPF(w) + bias +
        noise) - tare, theta counted, theta_dot differentiated (from the slot before), tau_J +
        noise (module docstring)."""
        counted, new_wrench, theta_meas, velocity, new_tau = self._slot_views[slot]
        if self.ideal:
            new_wrench[:] = wrench
            theta_meas[:] = theta
            velocity[:] = theta_dot
            new_tau[:] = tau_J
            return
        index = self._normal_next
        if index == _NORMAL_BLOCK:
            self._rng.standard_normal(out=self._normal_block)
            index = 0
        self._normal_next = index + 1
        np.multiply(self._noise_scale, self._normal_rows[index], out=self._scaled)
        if not first:
            self.bias += self._scaled_drift
            drift = self._drift
            np.subtract(wrench, self._filtered, out=drift)
            drift *= self._alpha
            self._filtered += drift
        np.add(self._scaled_noise, self._filtered, out=self._uncounted_wrench)
        self._uncounted_wrench += self.bias
        self._uncounted_theta[:] = theta
        if self._all_quantized:                   # the usual case: in place, no temporaries
            np.divide(self._uncounted, self._quantum, out=counted)
            np.rint(counted, out=counted)
            counted *= self._quantum
        else:
            self._quantize(self._uncounted, self._quantum, self._quantized, counted)
        new_wrench -= self.tare_offset
        if first:
            velocity[:] = 0.0
        else:
            np.subtract(theta_meas, self._slot_views[slot - 1][2], out=velocity)
            velocity *= 1.0 / self.period
        np.add(self._scaled_torque, tau_J, out=new_tau)
