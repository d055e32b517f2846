"""The unified impedance + hybrid force-position controller (paper Fig. 3, Eq. 4-10), ROS-free.

One control period (:meth:`HybridController.step`):

1. q̄ from the motor positions θ by the contraction mapping (Sec. II-B), then at q̄ the TCP pose
   (p, R), its Jacobian J, g, M and M⁻¹ (one Pinocchio pass each, :class:`RobotModel`);
2. kinestatic filtering (Sec. III-IV; the task model from ``selection_vector``, or B given directly,
   ``task_twists``, task_model.py) of the goal pose and the goal wrench: the consistent goal
   pose (cached, recomputed when the goal or the reference changes) and the consistent wrench
   w_a in Σ_c; the impedance setpoint x_d and the desired wrench F_d follow them rate-limited
   (streamed goals interpolated, goal_stream.py; x_d's lead over the TCP leashed along the motion
   axes, setpoint_limits.py);
3. the impedance torque τ_ic of Eq. 5-6 with D_x designed every period from the damping ratio and
   the current Cartesian inertia Λ, K_x and D_x diagonal in Σ_c's axes at the TCP and ramped
   after a change (impedance_ramp), the damper on J θ̇ − ẋ_d, ẋ_d the setpoint's twist, when
   ``track_setpoint_velocity``; on J θ̇ as printed otherwise), plus the dynamically consistent
   nullspace task: posture spring-damper and repulsion from the joint limits; plus (not in the
   paper) the inertia feed-forward (M + B) J̄ ẍ_d of the setpoint's (angular) acceleration,
   setpoint_feed.py;
4. the PI force law of Eq. 7-9 (anti-windup of Sec. IV-B) on the wrench error in Σ_c about o_c
   (in the coordinates of a for a general task model: W⁻¹ in, W out, task_model.py)
   (until the first contact along a force axis, its error scaled by the approach's speed bound,
   approach.py),
   the measured wrench brought from the sensor frame with the current kinematics; its output
   wrench (Σ_c axes) turned into base axes and applied at the TCP, τ_fc = Jᵀ w (Eq. 9 as printed,
   ``force_application_point='tcp'``), or taken about o_c and moved to the TCP
   (``'compliant_origin'``, adds the lever-arm moment (o_c − p) x f);
5. τ_m = τ_ic + τ_fc (Eq. 10), clipped to the torque limits, never NaN (on a non-finite value or
   an internal error the last good torque is held; before any, the gravity torque).

Frames: the goal pose and the TCP pose are TCP poses in the base frame; wrenches follow the
project convention (DESIGN.md: the wrench the environment exerts on the tool, about the origin of
the frame they are expressed in). The Cartesian stiffness is diagonal in the axes of Σ_c at the
TCP (in base axes for the default Σ_c = base).

Changes of the impedance gains (stiffness, damping ratio, Σ_c's rotation as far as the stiffness
is concerned, the nullspace and joint-limit gains, the posture, the torque limits) are
interpolated over ``impedance_ramp_time`` (docs/transitions.md, "Impedance ramp and task-frame
stiffness"); along force-controlled axes a stiffness change keeps the spring's share of the press.
"""
import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from . import resources, spatial
from .approach import ApproachBound
from .force import ForceController
from .goal_stream import GoalStream
from .impedance import (cartesian_inertia, factorized_damping, impedance_wrench, joint_limit_torque,
                        nullspace_parts, pose_error)
from .impedance_ramp import Ramp, TaskImpedance, preload_shift
from .joint_elasticity import joint_stiffness_problem
from .kinestatic import LENGTH_SCALE_RANGE, TASK_FILTERS, task_filter_class, validate_selection_vector
from .task_model import TaskModel, flat_values
from .measurement_filter import LowPass
from .task_transition import (check_compliant_frame_reference, compliant_frame_pose, entering_axes, hand_over,
                              PressRamp, ReleaseRamp, same_task)
from .setpoint_feed import MODES as FEEDFORWARD_MODES, SetpointFeed
from .setpoint_limits import SetpointLeash, TrackingLag, catch_up_speed_limit
from .workspace import ElbowWorkspace

#: The stiffness, damping and inertia along the setpoint's way that the TCP's predicted lag uses
#: (limit_tcp_speed) are taken every this many moving periods: they change with the arm's
#: configuration over tenths of a second, and taking them (~2 µs) costs more than the rest of the limit.
LAG_GAINS_PERIODS = 10
#: dt used for rate limits and integration is clamped to this (a stalled loop must not jump), s.
MAX_STEP_DT = 0.02
# Beyond any arm, and small enough that no product of the filters (Eq. 13-20) can overflow: the core
# refuses goal positions and compliant-frame origins farther from the base, and goal forces and
# moments larger (the node refuses far less: beyond the arm's reach and the F/T range)
POSITION_LIMIT = 1e3                 # m
WRENCH_LIMIT = 1e6                   # N for the force, Nm for the moment
#: Longest impedance ramp, s: a longer one would leave the old gains in force for longer than a
#: user waits for a parameter change to act
IMPEDANCE_RAMP_TIME_MAX = 10.0
#: A goal's stamp may lie this far after the latest step and still date it (s): the measurement's
#: delay (measurement_delay periods) and a period of delivery; later, it is on another clock
GOAL_STAMP_LEAD_MAX = 0.01
#: Largest max_torque_step, Nm per period: the largest torque limit (URDF, 176 Nm), i.e. no bound
MAX_TORQUE_STEP_MAX = 176.0
#: Largest min_elbow_angle, rad: 1.5 keeps the elbow's range (0.59 rad to the LWR4's J4 limit of 2.09 rad)
MIN_ELBOW_ANGLE_MAX = 1.5
#: Largest motor_inertia, kg m² per joint: ten times the LWR4's largest reflected rotor inertia
#: (config/sim.yaml, 0.4 kg m²); beyond, a typo rather than a motor
MOTOR_INERTIA_MAX = 4.0

_YAML_CACHE = {}


def _default(name):
    """Default of a parameter from config/controller.yaml (the one place of the numbers)."""
    if 'parameters' not in _YAML_CACHE:
        _YAML_CACHE['parameters'] = resources.load_node_parameters('controller.yaml', 'controller')
    value = _YAML_CACHE['parameters'][name]
    return list(value) if isinstance(value, list) else value


def _from_yaml(name):
    return field(default_factory=lambda: _default(name))


def _clip_norm(vector, limit):
    """(``vector`` scaled to a norm of at most ``limit``, its norm after that)."""
    size = math.sqrt(float(vector.dot(vector)))
    if size > limit:
        return vector * (limit / size), limit
    return vector, size


def _vector(value, length, name, minimum=None, strict=False):
    try:
        vector = spatial.as_finite_vector(value, length, name)
    except ValueError as error:
        raise ValueError(str(error)) from None
    if minimum is not None:
        bad = vector <= minimum if strict else vector < minimum
        if np.any(bad):
            relation = '>' if strict else '>='
            raise ValueError(f'{name} must be {relation} {minimum:g} on every axis, got {vector.tolist()}')
    return tuple(float(v) for v in vector)


def _scalar(value, name, minimum=None, strict=False, maximum=None):
    if not isinstance(value, (int, float, np.integer, np.floating)):     # bools: as_finite_scalar
        raise ValueError(f'{name} must be a number, got {value!r}')
    value = spatial.as_finite_scalar(value, name)
    if minimum is not None and (value <= minimum if strict else value < minimum):
        raise ValueError(f"{name} must be {'>' if strict else '>='} {minimum:g}, got {value:g}")
    if maximum is not None and value > maximum:
        raise ValueError(f'{name} must be <= {maximum:g}, got {value:g}')
    return value


def _flag(value, name):
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise ValueError(f'{name} must be true or false, got {value!r}')


@dataclass
class ControllerConfig:
    """Every parameter of the controller; defaults from config/controller.yaml (see its comments).

    Vectors are given as sequences; :meth:`validated` returns a normalised copy (tuples of
    floats) or raises ValueError naming the field.
    """
    selection_vector: list = _from_yaml('selection_vector')
    task_twists: list = _from_yaml('task_twists')
    task_wrenches: list = _from_yaml('task_wrenches')
    compliant_frame: list = _from_yaml('compliant_frame')
    compliant_frame_reference: str = _from_yaml('compliant_frame_reference')
    stiffness: list = _from_yaml('stiffness')
    damping_ratio: float = _from_yaml('damping_ratio')
    impedance_ramp_time: float = _from_yaml('impedance_ramp_time')
    force_kp: list = _from_yaml('force_kp')
    force_ki: list = _from_yaml('force_ki')
    integral_limit: list = _from_yaml('integral_limit')
    anti_windup: bool = _from_yaml('anti_windup')
    force_p_filter_cutoff: float = _from_yaml('force_p_filter_cutoff')
    nullspace_stiffness: float = _from_yaml('nullspace_stiffness')
    nullspace_damping: float = _from_yaml('nullspace_damping')
    nullspace_posture: list = _from_yaml('nullspace_posture')
    nullspace_posture_at_start: bool = _from_yaml('nullspace_posture_at_start')
    joint_limit_margin: float = _from_yaml('joint_limit_margin')
    joint_limit_gain: float = _from_yaml('joint_limit_gain')
    track_setpoint_velocity: bool = _from_yaml('track_setpoint_velocity')
    setpoint_velocity_time_constant: float = _from_yaml('setpoint_velocity_time_constant')
    inertia_feedforward: str = _from_yaml('inertia_feedforward')
    inertia_feedforward_time_constant: float = _from_yaml('inertia_feedforward_time_constant')
    motor_inertia: list = _from_yaml('motor_inertia')
    torque_limits: list = _from_yaml('torque_limits')
    max_torque_step: float = _from_yaml('max_torque_step')
    length_scale: float = _from_yaml('length_scale')
    metric: str = _from_yaml('metric')
    task_filter: str = _from_yaml('task_filter')
    max_linear_speed: float = _from_yaml('max_linear_speed')
    max_angular_speed: float = _from_yaml('max_angular_speed')
    max_linear_acceleration: float = _from_yaml('max_linear_acceleration')
    max_angular_acceleration: float = _from_yaml('max_angular_acceleration')
    limit_tcp_speed: bool = _from_yaml('limit_tcp_speed')
    max_wrench_rate: float = _from_yaml('max_wrench_rate')
    ft_timeout: float = _from_yaml('ft_timeout')
    joint_stiffness: list = _from_yaml('joint_stiffness')
    force_fade_time: float = _from_yaml('force_fade_time')
    tool_weight_compensation: bool = _from_yaml('tool_weight_compensation')
    force_application_point: str = _from_yaml('force_application_point')
    max_approach_speed: float = _from_yaml('max_approach_speed')
    approach_contact_force: float = _from_yaml('approach_contact_force')
    goal_stream_max_interval: float = _from_yaml('goal_stream_max_interval')
    setpoint_leash: float = _from_yaml('setpoint_leash')
    setpoint_leash_angle: float = _from_yaml('setpoint_leash_angle')
    min_elbow_angle: float = _from_yaml('min_elbow_angle')
    wrench_filter_cutoff: float = _from_yaml('wrench_filter_cutoff')
    velocity_filter_cutoff: float = _from_yaml('velocity_filter_cutoff')

    def validated(self):
        """A normalised copy, or ValueError whose message starts with the offending field."""
        def check(name, function):
            try:
                return function(getattr(self, name))
            except ValueError as error:
                message = str(error)
                raise ValueError(message if message.startswith(name) else f'{name}: {message}') from None

        def selection(value):
            if isinstance(value, str):
                raise ValueError(f'must be a list of 6 entries 0/1, got {value!r}')
            return tuple(int(v) for v in validate_selection_vector(value))

        def damping_ratio(value):
            if np.ndim(value) == 0:
                return _scalar(value, 'damping_ratio', 0.0, maximum=10.0)
            vector = _vector(value, 6, 'damping_ratio', 0.0)
            if max(vector) > 10.0:
                raise ValueError(f'damping_ratio must be <= 10, got {list(vector)}')
            return vector

        def posture(value):
            if value is None or (np.ndim(value) == 1 and len(value) == 0):
                return ()
            return _vector(value, 7, 'nullspace_posture')

        def metric(value):
            if not isinstance(value, str) or value.strip().lower() not in ('identity', 'delta'):
                raise ValueError(f"metric must be 'identity' or 'delta', got {value!r}")
            return value.strip().lower()

        def task_filter(value):
            if not isinstance(value, str) or value not in TASK_FILTERS:
                raise ValueError(f"task_filter must be one of {', '.join(TASK_FILTERS)}, got {value!r}")
            return value

        def compliant_frame(value):
            frame = _vector(value, 6, 'compliant_frame')
            distance = math.hypot(*frame[:3])
            if not distance <= POSITION_LIMIT:
                raise ValueError(f'compliant_frame origin {list(frame[:3])} is {distance:.4g} m from the base, '
                                 f'beyond {POSITION_LIMIT:g} m')
            return frame

        def joint_stiffness(value):
            vector = _vector(value, 7, 'joint_stiffness', 0.0, strict=True)
            problem = joint_stiffness_problem(vector)
            if problem:
                raise ValueError(problem)
            return vector

        def inertia_feedforward(value):
            if value not in FEEDFORWARD_MODES:
                raise ValueError(f'inertia_feedforward must be one of {list(FEEDFORWARD_MODES)}, got {value!r}')
            return value

        def motor_inertia(value):
            vector = _vector(value, 7, 'motor_inertia', 0.0)
            if max(vector) > MOTOR_INERTIA_MAX:
                raise ValueError(f'motor_inertia must be <= {MOTOR_INERTIA_MAX:g} kg m^2 on every joint, '
                                 f'got {list(vector)}')
            return vector

        def application_point(value):
            if value not in ('tcp', 'compliant_origin'):
                raise ValueError(f"force_application_point must be 'tcp' or 'compliant_origin', got {value!r}")
            return value

        values = {
            'selection_vector': check('selection_vector', selection),
            'task_twists': check('task_twists', lambda v: flat_values(v, 'task_twists')),
            'task_wrenches': check('task_wrenches', lambda v: flat_values(v, 'task_wrenches')),
            'compliant_frame': check('compliant_frame', compliant_frame),
            'compliant_frame_reference': check('compliant_frame_reference', check_compliant_frame_reference),
            'stiffness': check('stiffness', lambda v: _vector(v, 6, 'stiffness', 0.0)),
            'damping_ratio': check('damping_ratio', damping_ratio),
            'impedance_ramp_time': check('impedance_ramp_time',
                                         lambda v: _scalar(v, 'impedance_ramp_time', 0.0,
                                                           maximum=IMPEDANCE_RAMP_TIME_MAX)),
            'force_kp': check('force_kp', lambda v: _vector(v, 6, 'force_kp', 0.0)),
            'force_ki': check('force_ki', lambda v: _vector(v, 6, 'force_ki', 0.0)),
            'integral_limit': check('integral_limit', lambda v: _vector(v, 6, 'integral_limit', 0.0)),
            'anti_windup': check('anti_windup', lambda v: _flag(v, 'anti_windup')),
            'nullspace_stiffness': check('nullspace_stiffness', lambda v: _scalar(v, 'nullspace_stiffness', 0.0)),
            'nullspace_damping': check('nullspace_damping', lambda v: _scalar(v, 'nullspace_damping', 0.0)),
            'nullspace_posture': check('nullspace_posture', posture),
            'nullspace_posture_at_start': check('nullspace_posture_at_start',
                                                lambda v: _flag(v, 'nullspace_posture_at_start')),
            'joint_limit_margin': check('joint_limit_margin',
                                        lambda v: _scalar(v, 'joint_limit_margin', 0.0, maximum=1.0)),
            'joint_limit_gain': check('joint_limit_gain',
                                      lambda v: _scalar(v, 'joint_limit_gain', 0.0, maximum=1000.0)),
            'track_setpoint_velocity': check('track_setpoint_velocity',
                                             lambda v: _flag(v, 'track_setpoint_velocity')),
            'setpoint_velocity_time_constant': check(
                'setpoint_velocity_time_constant',
                lambda v: _scalar(v, 'setpoint_velocity_time_constant', 0.0, maximum=1.0)),
            'inertia_feedforward': check('inertia_feedforward', inertia_feedforward),
            'inertia_feedforward_time_constant': check(
                'inertia_feedforward_time_constant',
                lambda v: _scalar(v, 'inertia_feedforward_time_constant', 0.0, maximum=1.0)),
            'motor_inertia': check('motor_inertia', motor_inertia),
            'torque_limits': check('torque_limits', lambda v: _vector(v, 7, 'torque_limits', 0.0, strict=True)),
            'max_torque_step': check('max_torque_step',
                                     lambda v: _scalar(v, 'max_torque_step', 0.0, maximum=MAX_TORQUE_STEP_MAX)),
            'length_scale': check('length_scale', lambda v: _scalar(v, 'length_scale', LENGTH_SCALE_RANGE[0],
                                                                    maximum=LENGTH_SCALE_RANGE[1])),
            'metric': check('metric', metric),
            'task_filter': check('task_filter', task_filter),
            'max_linear_speed': check('max_linear_speed', lambda v: _scalar(v, 'max_linear_speed', 0.0, True)),
            'max_angular_speed': check('max_angular_speed', lambda v: _scalar(v, 'max_angular_speed', 0.0, True)),
            'max_linear_acceleration': check('max_linear_acceleration',
                                             lambda v: _scalar(v, 'max_linear_acceleration', 0.0, True)),
            'max_angular_acceleration': check('max_angular_acceleration',
                                              lambda v: _scalar(v, 'max_angular_acceleration', 0.0, True)),
            'limit_tcp_speed': check('limit_tcp_speed', lambda v: _flag(v, 'limit_tcp_speed')),
            'max_wrench_rate': check('max_wrench_rate', lambda v: _scalar(v, 'max_wrench_rate', 0.0, True)),
            'ft_timeout': check('ft_timeout', lambda v: _scalar(v, 'ft_timeout', 0.0, True)),
            'joint_stiffness': check('joint_stiffness', joint_stiffness),
            'force_fade_time': check('force_fade_time', lambda v: _scalar(v, 'force_fade_time', 0.0)),
            'tool_weight_compensation': check('tool_weight_compensation',
                                              lambda v: _flag(v, 'tool_weight_compensation')),
            'force_application_point': check('force_application_point', application_point),
            'max_approach_speed': check('max_approach_speed',
                                        lambda v: _scalar(v, 'max_approach_speed', 0.0)),
            'approach_contact_force': check('approach_contact_force',
                                            lambda v: _scalar(v, 'approach_contact_force', 0.0, True)),
            'goal_stream_max_interval': check('goal_stream_max_interval',
                                              lambda v: _scalar(v, 'goal_stream_max_interval', 0.0,
                                                                maximum=1.0)),
            'setpoint_leash': check('setpoint_leash', lambda v: _scalar(v, 'setpoint_leash', 0.0, True)),
            'setpoint_leash_angle': check('setpoint_leash_angle',
                                          lambda v: _scalar(v, 'setpoint_leash_angle', 0.0, True)),
            'min_elbow_angle': check('min_elbow_angle',
                                     lambda v: _scalar(v, 'min_elbow_angle', 0.0, maximum=MIN_ELBOW_ANGLE_MAX)),
            'force_p_filter_cutoff': check('force_p_filter_cutoff',
                                           lambda v: _scalar(v, 'force_p_filter_cutoff', 0.0, maximum=1e4)),
            'wrench_filter_cutoff': check('wrench_filter_cutoff',
                                          lambda v: _scalar(v, 'wrench_filter_cutoff', 0.0, maximum=1e4)),
            'velocity_filter_cutoff': check('velocity_filter_cutoff',
                                            lambda v: _scalar(v, 'velocity_filter_cutoff', 0.0, maximum=1e4)),
        }
        if values['task_wrenches'] and not values['task_twists']:
            raise ValueError('task_wrenches given without task_twists: the consistent wrenches are given together '
                             'with the twists they are reciprocal to (empty task_twists = the selection_vector\'s '
                             'task, whose wrenches follow from it)')
        if values['task_twists']:
            TaskModel.from_twists(values['task_twists'], values['task_wrenches'])   # ValueError naming the field
        return ControllerConfig(**values)


FIELD_NAMES = tuple(f.name for f in dataclasses.fields(ControllerConfig))


def _force_coordinates(task_filter):
    """(W, W⁻¹) of a general task model's filter (task_model.force_coordinates), None for a
    selection vector's (and for a filter that has no task model)."""
    return getattr(task_filter, 'force_coordinates', None)


try:  # the clip ufunc behind np.clip, without its Python-level argument handling (0.5 instead of 2 µs)
    from numpy._core.umath import clip as _clip
except ImportError:  # pragma: no cover - other numpy layouts
    _clip = np.clip


_TWO = np.array(2.0)                         # a 0-d operand: no scalar conversion per call


def _cross(a, b):
    """a x b of two 3-vectors (plain floats: cheaper than np.cross for one pair)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0))


def _within(values, bounds):
    """Every value within its (lower, upper) bound, inclusive (plain floats)."""
    for value, (lower, upper) in zip(values, bounds):
        if value < lower or value > upper:
            return False
    return True


def _quaternion(R):
    """[x, y, z, w] with w >= 0 of a rotation matrix (no validation: hot-path outputs)."""
    x, y, z, w = spatial.quaternion_coefficients(R)    # Eigen's numbers, on plain floats
    norm = math.sqrt(x * x + y * y + z * z + w * w)   # plain floats: a third of numpy's cost
    if w < 0.0:
        norm = -norm
    return np.array((x / norm, y / norm, z / norm, w / norm))


def _quadratic_form(X, u):
    """uᵀ X u of a 3x3 block (nested lists) and a unit 3-vector (floats)."""
    u0, u1, u2 = u
    (a, b, c), (d, e, f), (g, h, i) = X
    return u0 * (a * u0 + b * u1 + c * u2) + u1 * (d * u0 + e * u1 + f * u2) + u2 * (g * u0 + h * u1 + i * u2)


def _impedance_along(parts, u):
    """The translational stiffness, damping and inertia (K_x, D_x, Λ of ``parts``; K_x a diagonal
    (6,) or 6x6) along the unit 3-vector ``u`` (floats), base axes: uᵀ X u of each 3x3 block."""
    K, D, Lambda = parts
    if K.ndim == 1:
        k0, k1, k2 = K[:3].tolist()
        k = k0 * u[0] * u[0] + k1 * u[1] * u[1] + k2 * u[2] * u[2]
    else:
        k = _quadratic_form(K[:3, :3].tolist(), u)
    return k, _quadratic_form(D[:3, :3].tolist(), u), _quadratic_form(Lambda[:3, :3].tolist(), u)


class HybridController:
    """The controller core the ROS node wraps (see the module docstring for one period)."""

    def __init__(self, robot, config=None):
        self.robot = robot
        self.config = None
        self._started = False
        self._filter = None
        self._task_start = None             # reference point of the task (None before the first period)
        self._press_ramp = None             # feed-forward of F_d's ramp after a hand-over (PressRamp)
        self._release_ramp = None           # the goal along directions that left force control (ReleaseRamp)
        self._consistent_goal = None        # the filtered goal before the release ramp shapes it
        self.force = None
        self._impedance = None              # K_x, D_ζ K₁ (Σ_c axes), ramped: TaskImpedance
        self._gain_ramps = None             # name -> Ramp of the nullspace gains and torque limits
        self._posture_ramp = None
        self._ramping = False
        self._reference_moved = False       # the setpoint's preload shifts not yet in the reference
        self._reference_shift, self._reference_turn = np.zeros(3), np.eye(3)
        self._force_axes6 = np.zeros((6, 0))
        self._coordinates = None            # (W, W⁻¹): the force law's coordinates of a general task model
        self._approach = None               # the bounded approach along force axes (approach.py)
        self._p_unfiltered = np.zeros(6, dtype=bool)   # axes whose P path skips its low-pass
        self._stream = None                 # streamed goals -> smooth target (goal_stream.py)
        self._leash = None                  # the setpoint's lead over the TCP (setpoint_limits.py)
        self._goal_sample = None            # when the last streamed goal was sampled (_goal_sample_time)
        self._workspace = None              # the setpoint's wrist point within reach (workspace.py)
        self._feed = None                   # inertia feed-forward and contact rule (setpoint_feed.py)
        self._goal_position = None          # raw goal, base frame (None = the reference)
        self._goal_rotation = None
        self._goal_stamp = None             # the raw goal's stamp (s; None: unstamped)
        self._goal_wrench_base = np.zeros(6)
        self._measured_sensor = None        # last measured wrench, sensor frame
        self._measured_time = None
        self._last_time = None
        self._last_tau = None
        self._q_bar = None
        self._deflection = self._deflection_prev = None
        self._setpoint_at_goal = False
        self._wrench_moving = False
        self.setpoint_twist = np.zeros(6)           # ẋ_d of the last period, base axes [v; w]
        self.damped_twist = np.zeros(6)             # ẋ_d low-passed: what the damper subtracts
        self._release_twist = np.zeros(6)           # the part of ẋ_d that is a release's shaping
        self._release_twist_set = False             # _release_twist may be non-zero
        self._setpoint_moved = False
        self._twist_active = False                  # damped_twist may be non-zero
        self._twist_blend_end = -math.inf           # until then the feed is blended (task change)
        self.fault_count = 0
        self.last_fault = ''
        # low-passes of the measured wrench and of theta_dot (measurement_filter; cutoffs: _commit)
        self._wrench_filter = LowPass(6, 0.0)
        self._velocity_filter = LowPass(robot.n, 0.0)
        self._tool_weight = robot.tool_mass * robot.gravity_vector      # base axes, N (constant)
        self._tool_weight_list = tuple(self._tool_weight.tolist())
        self._tool_com_list = tuple(np.asarray(robot.tool_com, dtype=float).tolist())
        self._commit(self._check(config if config is not None else ControllerConfig()),
                     changed=set(FIELD_NAMES))
        # outputs (valid after the first step)
        self.q_bar = np.zeros(robot.n)
        self.tcp_position = np.zeros(3)
        self.tcp_rotation = np.eye(3)
        self.setpoint_position = np.zeros(3)
        self.setpoint_rotation = np.eye(3)
        self.filtered_goal_position = np.zeros(3)
        self.filtered_goal_rotation = np.eye(3)
        self.filtered_wrench = np.zeros(6)          # w_a, Σ_c about o_c (the filtered goal)
        self.desired_wrench = np.zeros(6)           # F_d: w_a rate-limited, Σ_c
        self.measured_wrench_compliant = np.zeros(6)
        self.ft_stale = True
        self._torque_parts = None                   # what τ_ic, τ_fc are made of (last period)
        self._impedance_parts = None                # K_x, D_x, Λ of the last period, base axes
        self._tracking_lag = TrackingLag()          # the TCP's lag the setpoint's motion makes (limit_tcp_speed)
        self._lag_gains = None                      # (k, d, λ) along the setpoint's way (LAG_GAINS_PERIODS)
        self._lag_gains_age = 0
        self.tau = np.zeros(robot.n)

    # ------------------------------------------------------------------ configuration
    def _check(self, config):
        """Validate a whole config against itself and the robot; returns the normalised copy."""
        if not isinstance(config, ControllerConfig):
            raise ValueError(f'config must be a ControllerConfig, got {type(config).__name__}')
        config = config.validated()
        robot = self.robot
        effort = robot.effort_limits
        if np.any(np.asarray(config.torque_limits) > effort + 1e-9):
            raise ValueError(f'torque_limits {list(config.torque_limits)} exceed the robot\'s effort limits '
                             f'{effort.tolist()} (URDF)')
        if config.nullspace_posture and not robot.within_limits(config.nullspace_posture):
            raise ValueError(f'nullspace_posture {list(config.nullspace_posture)} is outside the joint limits')
        half_range = 0.5 * float(np.min(robot.upper_limits - robot.lower_limits))
        if config.joint_limit_margin >= half_range:
            raise ValueError(f'joint_limit_margin {config.joint_limit_margin:g} rad must be below half the '
                             f'smallest joint range ({half_range:g} rad, URDF)')
        return config

    def _build_filter(self, config, task_start=None):
        """The filters of ``config``'s task; Σ_c placed by ``compliant_frame_reference`` (with
        'task_start', at ``task_start``: the reference point of the task)."""
        p_c, R_c = compliant_frame_pose(config.compliant_frame, config.compliant_frame_reference, task_start)
        task = TaskModel.from_twists(config.task_twists, config.task_wrenches) if config.task_twists else None
        try:
            return task_filter_class(config.task_filter)(config.selection_vector, p_c, R_c, config.length_scale,
                                                          config.metric, task=task)
        except ValueError as error:
            raise ValueError(f"metric/{'task_twists' if task else 'selection_vector'}: {error}") from None

    def configure(self, changes):
        """Apply parameter ``changes`` (dict name -> value) atomically.

        Everything is validated first; on ValueError (message naming the field) nothing changes.
        Cached matrices are rebuilt only for what changed. A change of the task (selection vector,
        compliant frame and its reference, length_scale, metric) is a hand-over
        (:mod:`task_transition`): the new task starts from the robot's pose, setpoint spring,
        force-law output and measured wrench of this instant, without a torque step; a change
        that leaves the filters the same moves nothing.
        """
        if not isinstance(changes, dict):
            raise ValueError(f'configure expects a dict of parameter changes, got {type(changes).__name__}')
        unknown = sorted(set(changes) - set(FIELD_NAMES))
        if unknown:
            raise ValueError(f'unknown parameter(s) {unknown}; known: {list(FIELD_NAMES)}')
        candidate = self._check(dataclasses.replace(self.config, **changes))
        changed = {name for name in changes if getattr(candidate, name) != getattr(self.config, name)}
        self._commit(candidate, changed)

    def _commit(self, config, changed):
        """Install a validated config; only the parts depending on ``changed`` are rebuilt."""
        if self._started:
            self._move_reference_with_preload()      # the old task's reference, before any change
        task_fields = {'selection_vector', 'task_twists', 'task_wrenches', 'compliant_frame',
                       'compliant_frame_reference', 'length_scale', 'metric', 'task_filter'}
        new_filter = (self._build_filter(config, self._task_start) if changed & task_fields or self._filter is None
                      else None)
        force_fields = {'force_kp', 'force_ki', 'integral_limit', 'anti_windup', 'force_fade_time',
                        'force_p_filter_cutoff'}
        if self.force is None:
            force = ForceController(config.force_kp, config.force_ki, config.integral_limit,
                                    config.anti_windup, config.force_fade_time,
                                    p_cutoff=config.force_p_filter_cutoff)
        else:
            force = self.force
            if changed & force_fields:  # validated already: cannot fail
                force.set_gains(config.force_kp, config.force_ki, config.integral_limit,
                                config.anti_windup, config.force_fade_time, bumpless=True,
                                p_cutoff=config.force_p_filter_cutoff)
        # -------- nothing below raises for a validated config
        old_filter = self._filter
        old_mode = None if self.config is None else self.config.force_application_point
        self.config = config
        self.force = force
        if 'joint_stiffness' in changed:
            self.robot.set_joint_stiffness(config.joint_stiffness)
        stiffness_before = self._retarget_gains(config, changed)
        if config.track_setpoint_velocity and not getattr(self, '_track_velocity', False):
            self.damped_twist = np.zeros(6)          # switched on: the feed ramps in from zero
            self._twist_active = False
            self._start_twist_blend(config.force_fade_time)
        self._track_velocity = config.track_setpoint_velocity
        self._twist_time_constant = config.setpoint_velocity_time_constant
        self._v_max, self._w_max = config.max_linear_speed, config.max_angular_speed
        self._a_max, self._alpha_max = config.max_linear_acceleration, config.max_angular_acceleration
        if config.limit_tcp_speed and not getattr(self, '_limit_tcp_speed', True):
            self._tracking_lag.reset()              # switched on: predicted from now
        self._limit_tcp_speed = config.limit_tcp_speed
        if self._stream is None:
            self._stream = GoalStream(config.goal_stream_max_interval, self._v_max, self._w_max)
        else:
            self._stream.set_limits(config.goal_stream_max_interval, self._v_max, self._w_max)
        if self._leash is None:
            self._leash = SetpointLeash(config.setpoint_leash, config.setpoint_leash_angle)
        else:
            self._leash.set_limits(config.setpoint_leash, config.setpoint_leash_angle)
        self._leash.contact_force = config.approach_contact_force
        task_filter = new_filter if new_filter is not None else old_filter
        coordinates = _force_coordinates(task_filter)        # None: the axes of Σ_c (selection vector)
        if coordinates is None:
            self._mask = np.array(task_filter.selection_vector, dtype=bool)
            self._motion_axes = ~self._mask
        else:                                                # the coordinates of a (task_model.py)
            self._mask = np.array(task_filter.task.force_mask)
            self._motion_axes = np.array(task_filter.task.motion_axes, dtype=bool)
        self._leash.set_motion_axes(self._motion_axes)
        if self._workspace is None:
            self._workspace = ElbowWorkspace(self.robot, config.min_elbow_angle)
        else:
            self._workspace.set_min_elbow_angle(config.min_elbow_angle)
        if self._feed is None:
            self._feed = SetpointFeed(config.inertia_feedforward, config.motor_inertia,
                                      config.inertia_feedforward_time_constant, self._a_max, self._alpha_max)
        else:
            self._feed.set_limits(config.inertia_feedforward, config.motor_inertia,
                                  config.inertia_feedforward_time_constant, self._a_max, self._alpha_max)
        self._wrench_filter.set_cutoff(config.wrench_filter_cutoff)      # the states stay: no jump
        self._velocity_filter.set_cutoff(config.velocity_filter_cutoff)
        self._wrench_rate = config.max_wrench_rate
        self._torque_step = config.max_torque_step
        self._torque_step_bound = np.array(config.max_torque_step)   # 0-d: no scalar conversion per call
        self._tool_weight_compensation = config.tool_weight_compensation
        if self._approach is None:
            self._approach = ApproachBound(config.max_approach_speed, config.approach_contact_force)
        else:
            self._approach.set_limits(config.max_approach_speed, config.approach_contact_force)
        model_fields = {'task_twists', 'task_wrenches'} | (set() if config.task_twists else {'selection_vector'})
        if changed & model_fields:
            self._approach.start(self._mask)              # a new task: a new approach
        if new_filter is not None or 'force_application_point' in changed:
            self._install_filter(new_filter or old_filter, old_filter, old_mode, config.force_application_point)
        R6 = np.zeros((6, 6))                           # Σ_c's force-controlled axes, base axes
        R6[:3, :3] = R6[3:, 3:] = self._filter.compliant_rotation
        if self._coordinates is None:
            self._force_axes6 = R6[:, self._mask]
        else:                                           # the columns of a, unit length
            axes = R6 @ self._coordinates[0][:, self._mask]
            self._force_axes6 = axes / np.linalg.norm(axes, axis=0)
        self._workspace.set_motion_axes(self._motion_axes, None if self._compliant_is_base else self._R_c)
        if stiffness_before is not None:               # changed at once (impedance_ramp_time 0)
            self._keep_preload(stiffness_before)

    # ------------------------------------------------------------------ ramped impedance
    def _retarget_gains(self, config, changed):
        """New targets of the ramped gains (at once before the first step or with
        impedance_ramp_time 0); the stiffness the law read before when it changed at once in a
        running task (for :meth:`_keep_preload`), else None."""
        ramp_time = config.impedance_ramp_time if self._started else 0.0
        _, R_c = spatial.pose_from_xyzrpy(config.compliant_frame, 'compliant_frame')
        stiffness_before = None
        if self._impedance is None:
            self._impedance = TaskImpedance(config.stiffness, config.damping_ratio, R_c)
        else:
            before = self._impedance.stiffness
            if self._impedance.retarget(config.stiffness, config.damping_ratio, R_c, ramp_time) \
                    and self._started and not self._impedance.moving:
                stiffness_before = before
        gains = {'torque_limits': config.torque_limits, 'nullspace_stiffness': config.nullspace_stiffness,
                 'nullspace_damping': config.nullspace_damping, 'joint_limit_gain': config.joint_limit_gain,
                 'joint_limit_margin': config.joint_limit_margin}
        if self._gain_ramps is None:
            self._gain_ramps = {name: Ramp(value) for name, value in gains.items()}
        else:
            for name, value in gains.items():
                self._gain_ramps[name].retarget(value, ramp_time)
        # the posture in use: nullspace_posture, or (at start, or given empty) the posture at the
        # first step; a change of the unused one moves nothing, a change of the used one is ramped
        posture_setting = () if config.nullspace_posture_at_start else config.nullspace_posture
        if posture_setting != getattr(self, '_posture_setting', None):
            self._posture_setting = posture_setting
            posture = getattr(self, '_posture', None)
            target = (np.array(posture_setting) if posture_setting
                      else None if self._q_bar is None else self._q_bar.copy())   # the posture now
            if posture is None or target is None or not self._started:
                self._posture, self._posture_ramp = target, None
            else:
                self._posture_ramp = Ramp(posture)
                self._posture_ramp.retarget(target, ramp_time)
        self._apply_gains()
        return stiffness_before

    def _apply_gains(self):
        """Cache what the law reads from the ramps' current values."""
        ramps = self._gain_ramps
        self._torque_limits = ramps['torque_limits'].current
        self._torque_limits_negative = -self._torque_limits
        self._k_ns = float(ramps['nullspace_stiffness'].current)
        self._d_ns = float(ramps['nullspace_damping'].current)
        self._k_jl = float(ramps['joint_limit_gain'].current)
        margin = float(ramps['joint_limit_margin'].current)
        self._limits_active = margin > 0.0 and self._k_jl > 0.0
        self._jl_lower = self.robot.lower_limits + margin    # the repulsion starts beyond these
        self._jl_upper = self.robot.upper_limits - margin
        self._jl_bounds = tuple(zip(self._jl_lower.tolist(), self._jl_upper.tolist()))
        self._nullspace_active = self._k_ns > 0.0 or self._d_ns > 0.0 or self._limits_active
        self._ns_gains = (np.array(self._k_ns), np.array(self._d_ns))   # 0-d: the period's operands
        if self._posture_ramp is not None:
            self._posture = self._posture_ramp.current
        self._ramping = (self._impedance.moving or any(ramp.moving for ramp in ramps.values())
                         or (self._posture_ramp is not None and self._posture_ramp.moving))

    def _advance_ramps(self, dt):
        """One period of the ramps (only while one moves)."""
        impedance = self._impedance
        before = impedance.stiffness
        if impedance.advance(dt):
            self._keep_preload(before)
        moved = False
        for ramp in self._gain_ramps.values():
            moved |= ramp.advance(dt)
        if self._posture_ramp is not None:
            moved |= self._posture_ramp.advance(dt)
        if moved:
            self._apply_gains()
        else:                                          # only K_x / D_x moved (or nothing, dt = 0)
            self._ramping = (impedance.moving or any(ramp.moving for ramp in self._gain_ramps.values())
                             or (self._posture_ramp is not None and self._posture_ramp.moving))
        if not self._ramping:
            self._move_reference_with_preload()

    def _keep_preload(self, stiffness_before):
        """The stiffness the law reads changed from ``stiffness_before``: along the force-
        controlled axes move the setpoint and the filtered goal with it so that the spring's
        wrench along them stays (impedance_ramp.preload_shift). The task's reference follows
        once the ramp ends, or before the goal is filtered again (set_reference rebuilds the
        filter's projectors: ~0.1 ms, too much for every period of a ramp); along a force-
        controlled axis the filtered goal is the reference, so it moves by the same shift."""
        if not (self._started and self._mask.any()):
            return
        x_tilde = pose_error(self.tcp_position, self.tcp_rotation, self.setpoint_position, self.setpoint_rotation)
        delta = preload_shift(stiffness_before, self._impedance.stiffness, x_tilde, self._force_axes6)
        if delta is None:
            return
        shift, angle = delta[:3], delta[3:]
        self.setpoint_position = self.setpoint_position + shift
        self.filtered_goal_position = self.filtered_goal_position + shift
        self._reference_shift += shift
        if angle.any():
            turn = pin.exp3(angle)
            self.setpoint_rotation = turn @ self.setpoint_rotation
            self.filtered_goal_rotation = turn @ self.filtered_goal_rotation
            self._reference_turn = turn @ self._reference_turn
        self._reference_moved = True
        if not self._ramping:                          # a change at once: no ramp to wait for
            self._move_reference_with_preload()

    def _move_reference_with_preload(self):
        """The task's reference moved by the setpoint's preload shifts so far."""
        if not self._reference_moved:
            return
        self._reference_moved = False
        f = self._filter
        f.set_reference(np.asarray(f.reference_position) + self._reference_shift,
                        self._reference_turn @ np.asarray(f.reference_rotation))
        self._reference_shift, self._reference_turn = np.zeros(3), np.eye(3)
        self._refilter_goal_pose()

    def _output_map(self, R_c, o_c, mode):
        """6x6 map of a force-law wrench (Σ_c axes) to the wrench at the TCP in base axes."""
        T = np.zeros((6, 6))
        T[:3, :3] = R_c
        T[3:, 3:] = R_c
        if mode == 'compliant_origin':   # a wrench about o_c, moved to the TCP
            T[3:, :3] = spatial.skew(o_c - self.tcp_position) @ R_c
        return T

    def _install_filter(self, new_filter, old_filter, old_mode, new_mode):
        """Switch to new filters (and/or force application point) without a torque step: a hand-
        over (:func:`task_transition.hand_over`) unless the task stays the same."""
        handover = None
        if old_filter is not None and self._started:
            same = new_filter is old_filter or same_task(old_filter, new_filter)
            if not same:
                handover = hand_over(old_filter, new_filter, self.tcp_position, self.tcp_rotation,
                                     self.setpoint_position, self.setpoint_rotation, self._impedance.stiffness,
                                     self._measured_at_tcp(old_filter))
                self._task_start = handover.reference_position
                if self.config.compliant_frame_reference == 'task_start':     # Σ_c at the new task point
                    new_filter = self._build_filter(self.config, self._task_start)
            # the force law keeps applying the same physical wrench at the TCP, plus the spring
            # preload the setpoint no longer holds (hand-over)
            T_old = self._output_map(self._R_c, self._o_c, old_mode)
            T_new = self._output_map(new_filter.compliant_rotation, new_filter.compliant_position, new_mode)
            if _force_coordinates(old_filter) is not None:      # the law's coordinates -> Σ_c
                T_old = T_old @ _force_coordinates(old_filter)[0]
            if _force_coordinates(new_filter) is not None:
                T_new = T_new @ _force_coordinates(new_filter)[0]
            released = None if handover is None else handover.released_spring_wrench
            if released is not None and not released.any():
                released = None
            if released is not None or not np.array_equal(T_old, T_new):
                self.force.rebase(np.linalg.solve(T_new, T_old),
                                  None if released is None else np.linalg.solve(T_new, released))
            # the desired wrench (a goal: about o_c) stays the same physical wrench; along an axis
            # that becomes force-controlled it starts at the measured wrench (the press it had)
            G_old_to_new = new_filter.compliant_from_base(old_filter.base_from_compliant(np.eye(6)))
            self.desired_wrench = G_old_to_new @ self.desired_wrench
            if handover is not None:
                self._press_ramp = None
                entering = entering_axes(old_filter, new_filter)
                if entering.any() and not self.ft_stale and self._measured_sensor is not None:
                    measured = G_old_to_new @ self.measured_wrench_compliant
                    coordinates = _force_coordinates(new_filter)
                    if coordinates is None:
                        self.desired_wrench[entering] = measured[entering]
                        start = self.desired_wrench
                    else:                       # in the coordinates of a: the measured part along a
                        W, W_inv = coordinates
                        start = W_inv @ self.desired_wrench
                        start[entering] = (W_inv @ measured)[entering]
                        self.desired_wrench = W @ start
                    self._wrench_moving = True
                    self._press_ramp = PressRamp(entering, start)
        self._filter = new_filter
        self._coordinates = _force_coordinates(new_filter)   # (W, W⁻¹) of a general task model, or None
        self._R_c = np.array(new_filter.compliant_rotation)
        self._o_c = np.array(new_filter.compliant_position)
        self._compliant_is_base = bool(np.array_equal(self._R_c, np.eye(3)))
        self._force_about_origin = new_mode == 'compliant_origin'
        if not self._started:
            return
        if handover is None:                       # the same task: nothing moves
            if old_filter is not new_filter:
                new_filter.set_reference(old_filter.reference_position, old_filter.reference_rotation)
                self._refilter_goal_pose()
                self._refilter_goal_wrench()
            return
        self._start_twist_blend(self.config.force_fade_time)
        self.setpoint_position, self.setpoint_rotation = handover.setpoint_position, handover.setpoint_rotation
        self._tracking_lag.reset()                 # the setpoint on the TCP: no lag
        new_filter.set_reference(handover.reference_position, handover.reference_rotation)
        leaving_t, leaving_r = handover.leaving
        self._release_ramp = (ReleaseRamp(handover.leaving, self.tcp_position, self.tcp_rotation,
                                          self._last_time if self._last_time is not None else 0.0,
                                          self.config.force_fade_time)
                              if leaving_t.any() or leaving_r.any() else None)
        self._refilter_goal_pose()
        self._refilter_goal_wrench()

    # ------------------------------------------------------------------ goals and measurements
    def set_goal_pose(self, position, quaternion_xyzw, frame='base', stamp=None):
        """Goal TCP pose; ``frame`` 'base' (lwr_base_link) or 'compliant' (Σ_c). ValueError on
        NaN/Inf, a zero quaternion or an unknown frame (the last valid goal is kept). A goal in Σ_c
        is converted to the base frame with the compliant frame of this moment. ``stamp`` (s, the
        goal's header stamp; None: none) dates it as a sample of a goal stream
        (:meth:`_goal_sample_time`). The same stamped goal again (the same stamp and pose: a
        sender's timer catching up, a relay) is no new sample and changes nothing; the stream
        would take it for a stop of the path."""
        p = spatial.as_finite_vector(position, 3, 'goal position')
        R = spatial.quaternion_to_matrix(spatial.normalize_quaternion(quaternion_xyzw, 'goal quaternion'))
        if frame == 'compliant':
            self._require_placed_compliant_frame('goal pose')
            with np.errstate(over='ignore', invalid='ignore'):       # 1e308 in Σ_c: inf, refused below
                p, R = self._o_c + self._R_c @ p, self._R_c @ R
        elif frame != 'base':
            raise ValueError(f"goal frame must be 'base' or 'compliant', got {frame!r}")
        distance = math.hypot(*p)
        if not distance <= POSITION_LIMIT:
            raise ValueError(f'goal position {np.asarray(position, dtype=float).tolist()} (frame {frame!r}) is '
                             f'{distance:.4g} m from the base, beyond {POSITION_LIMIT:g} m')
        if (stamp is not None and stamp == self._goal_stamp and np.array_equal(p, self._goal_position)
                and np.array_equal(R, self._goal_rotation)):
            return
        self._goal_position, self._goal_rotation, self._goal_stamp = p, R, stamp
        self._leash.new_goal(p)
        if self._started:
            self._refilter_goal_pose(streamed=True, stamp=stamp)

    def set_goal_wrench(self, wrench, frame='base'):
        """Goal wrench (the environment on the tool, DESIGN.md): 'base' = base axes about the base
        origin, 'compliant' = Σ_c axes about o_c. ValueError on NaN/Inf or an unknown frame."""
        w = spatial.as_finite_vector(wrench, 6, 'goal wrench')
        force, moment = math.hypot(*w[:3]), math.hypot(*w[3:])
        if not (force <= WRENCH_LIMIT and moment <= WRENCH_LIMIT):   # checked before any product
            raise ValueError(f'goal wrench {w.tolist()} (frame {frame!r}): |f| = {force:.4g} N, |m| = '
                             f'{moment:.4g} Nm, beyond {WRENCH_LIMIT:g}')
        if frame == 'compliant':
            self._require_placed_compliant_frame('goal wrench')
            w = self._filter.base_from_compliant(w)
        elif frame != 'base':
            raise ValueError(f"goal frame must be 'base' or 'compliant', got {frame!r}")
        self._goal_wrench_base = np.array(w)
        self._refilter_goal_wrench()
        self._approach.start(self._mask)                 # a new press: a new approach

    def _require_placed_compliant_frame(self, what):
        if self._task_start is None and self.config.compliant_frame_reference == 'task_start':
            raise ValueError(f"{what} in the compliant frame before the first control period: with "
                             f"compliant_frame_reference 'task_start' the frame sits at the TCP where the task "
                             f"starts, not known yet; give it in the base frame or after the start")

    def set_measured_wrench(self, wrench, time, checked=False):
        """F/T reading (sensor frame ``lwr_ft_sensor``, about its origin) and its time [s]; the
        force law uses it low-passed at ``wrench_filter_cutoff`` (measurement_filter).
        ``checked=True``: the caller has checked them (the controller node: a float array of 6
        finite values and a finite time), so they are not checked again; else ValueError for a
        wrong length, NaN/Inf or a time that is not a finite number."""
        if checked:
            w, t = wrench, time
        else:
            w = spatial.as_finite_vector(wrench, 6, 'measured wrench')
            t = _scalar(time, 'measured wrench time')
        dt = 0.0 if self._measured_time is None else min(max(t - self._measured_time, 0.0), MAX_STEP_DT)
        self._measured_sensor = self._wrench_filter.update(w, dt)
        self._measured_time = t

    def _goal_sample_time(self, stamp):
        """When a streamed goal was sampled, on the control loop's clock: its stamp where that is
        on this clock - within goal_stream_max_interval before the latest step, at most
        GOAL_STAMP_LEAD_MAX after it, and later than the goal before - else its arrival (the latest
        step's time: no stamp, ``ros2 topic pub``'s zero, another clock). A planner samples its path
        at the stamp (the trajectory node does), so the stream's velocity is the path's whatever
        the delivery's jitter; by arrival, 1 ms of jitter on a 10 ms interval is 10 % of it."""
        arrival = self._last_time
        previous, self._goal_sample = self._goal_sample, arrival
        if stamp is None or arrival is None or not math.isfinite(stamp):
            return arrival
        if (arrival - self._stream.max_interval <= stamp <= arrival + GOAL_STAMP_LEAD_MAX
                and (previous is None or stamp > previous)):
            self._goal_sample = stamp
        return self._goal_sample

    def _refilter_goal_pose(self, streamed=False, stamp=None):
        """The consistent goal of the raw goal; ``streamed``: a goal that just arrived (a sample
        of the goal stream, interpolated), else a change of the task (held at once)."""
        self._move_reference_with_preload()         # a preload shift of the ramp first
        f = self._filter
        if self._goal_position is None:
            p, R = np.array(f.reference_position), np.array(f.reference_rotation)
        else:
            p, R = f.filter_pose(self._goal_position, self._goal_rotation)
        self.filtered_goal_position, self.filtered_goal_rotation = np.array(p), np.array(R)
        self._consistent_goal = (self.filtered_goal_position, self.filtered_goal_rotation)
        if self._release_ramp is not None and self._last_time is not None:
            self._shape_released_goal(self._last_time)
        if streamed:
            self._stream.add(self.filtered_goal_position, self.filtered_goal_rotation, self._goal_sample_time(stamp))
        else:
            self._stream.reset(self.filtered_goal_position, self.filtered_goal_rotation, keep_stream=True)
        self._setpoint_at_goal = False

    def _shape_released_goal(self, time):
        """The goal the setpoint follows along directions that just left force control (ReleaseRamp)."""
        p, R, done = self._release_ramp.target(*self._consistent_goal, time)
        self.filtered_goal_position, self.filtered_goal_rotation = p, R
        self._setpoint_at_goal = False
        if done:
            self._release_ramp = None
            self.filtered_goal_position, self.filtered_goal_rotation = self._consistent_goal

    def _refilter_goal_wrench(self):
        f = self._filter
        self.filtered_wrench = f.filter_wrench(f.compliant_from_base(self._goal_wrench_base))
        self._wrench_moving = True

    # ------------------------------------------------------------------ the control period
    def _anchor(self, p, R):
        """First period: the task starts here (reference = setpoint = current pose; with
        compliant_frame_reference 'task_start' Σ_c is placed at it)."""
        self._task_start = p.copy()
        if self.config.compliant_frame_reference == 'task_start':
            self._filter = self._build_filter(self.config, self._task_start)
            self._o_c = np.array(self._filter.compliant_position)
        self._filter.set_reference(p, R)
        self.setpoint_position, self.setpoint_rotation = p.copy(), R.copy()
        self._tracking_lag.reset()
        if self._posture is None:
            self._posture = self._q_bar.copy()
        self._refilter_goal_pose()
        self._refilter_goal_wrench()
        self.desired_wrench = np.zeros(6)
        self._started = True

    def _advance_setpoint(self, dt):
        """x_d moves towards the target at most v_max dt and w_max dt, and leads the TCP by at
        most the leash along the motion axes (:class:`SetpointLeash`); the target is the filtered
        goal, interpolated while goals stream in (:class:`GoalStream`).

        Also sets ``setpoint_twist`` ẋ_d = (change of x_d over this period) / dt, base axes (zero
        for dt = 0): the setpoint follows the filtered goal, so ẋ_d has no component along a
        force-controlled axis.
        """
        stream = self._stream
        if stream.moving:
            # the interpolated goal, with what shaped the consistent goal since the last goal
            # (a preload shift of the impedance ramp, the release after a hand-over) carried along
            stream.evaluate(self._last_time)
            last_p, last_R = stream.last_goal
            goal_p = stream.position + (self.filtered_goal_position - last_p)
            goal_R = self.filtered_goal_rotation.dot(last_R.T).dot(stream.rotation)
        else:
            goal_p, goal_R = self.filtered_goal_position, self.filtered_goal_rotation
        goal_p = self._workspace.limit_goal(goal_p, goal_R)       # beyond reach: the nearest within
        if self._leash.out_of_reach:
            # reported out of reach: x_d is held where it is (the shortening leash draws it in)
            # until a new goal; pulled on towards the goal from wherever the TCP got, at a fifth of
            # the leash, an arm folded against a joint limit slid on along it at 4 mm/s for good
            goal_p, goal_R = self.setpoint_position, self.setpoint_rotation
        old_p, old_R = self.setpoint_position, self.setpoint_rotation
        last_p, last_R = old_p, old_R
        twist = self.setpoint_twist                   # still last period's ẋ_d
        release_twist = self._release_twist
        if self._release_twist_set:                   # (a flag: release_twist.any() every period costs)
            last_twist = twist - release_twist
            release_twist[:] = 0.0
            self._release_twist_set = False
        else:
            last_twist = twist
        shifted = shifted_r = 0.0                     # m, rad the shaping moved x_d this period
        if self._release_ramp is not None:            # the release's shaping, taken as it is ...
            shift, turn = self._release_ramp.take_shift()
            # ... within the speed limits: released far from its goal (a goal 10 cm off the TCP,
            # shaped over force_fade_time: 0.5 m/s) the shaping is faster than max_linear_speed;
            # the rest is the rate limiter's, from what the shaping left of this period's reach
            shift, shifted = _clip_norm(shift, self._v_max * dt)
            turn, shifted_r = _clip_norm(turn, self._w_max * dt)
            old_p = old_p + shift
            if shifted_r > 0.0:
                old_R = pin.exp3(turn).dot(old_R)
            if dt > 0.0:
                release_twist[:3], release_twist[3:] = shift / dt, turn / dt
                self._release_twist_set = True
        # the 3-vectors' norms on plain floats (numpy's call overhead is most of their cost)
        v0, v1, v2, w0, w1, w2 = last_twist.tolist()
        delta = goal_p - old_p
        d0, d1, d2 = delta.tolist()
        distance = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        last_speed = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        speed_max = self._v_max
        parts = self._impedance_parts
        tracking = self._tracking_lag if self._limit_tcp_speed and parts is not None else None
        if tracking is not None and distance > 0.0:
            # the TCP's lag that the setpoint's acceleration made closes faster than the setpoint moves
            u = (d0 / distance, d1 / distance, d2 / distance)
            self._lag_gains_age += 1
            if self._lag_gains_age >= LAG_GAINS_PERIODS or self._lag_gains is None:
                self._lag_gains, self._lag_gains_age = _impedance_along(parts, u), 0
            if not tracking.idle:
                lag = tracking.along(u)
                if lag > 0.0:
                    speed_max = catch_up_speed_limit(speed_max, lag, *self._lag_gains)
                    # (slowing at most at the acceleration limit: no step of the setpoint's speed)
                    if speed_max < last_speed - self._a_max * dt:
                        speed_max = last_speed - self._a_max * dt
        reach = self._reach(stream.moving, last_speed, speed_max, self._a_max, distance, dt, shifted)
        if distance > reach:
            position = old_p + delta * (reach / distance)
            at_goal = False
        else:
            position = goal_p.copy()
            at_goal = True
        e = pin.log3(goal_R.dot(old_R.T))
        e0, e1, e2 = e.tolist()
        angle = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
        reach_r = self._reach(stream.moving, math.sqrt(w0 * w0 + w1 * w1 + w2 * w2), self._w_max, self._alpha_max,
                              angle, dt, shifted_r)
        if self._coordinates is not None and (distance > reach or angle > reach_r):
            # a general task model may couple translation and rotation (a screw): both move by the
            # same fraction of the way, so the setpoint stays on the consistent path (each limit
            # holds; the one that binds sets the pace)
            fraction = min(reach / distance if distance > reach else 1.0, reach_r / angle if angle > reach_r else 1.0)
            position = old_p + delta * fraction
            e = e * fraction
            rotation = pin.exp3(e).dot(old_R)
            at_goal = False
        elif angle > reach_r:
            e = e * (reach_r / angle)
            rotation = pin.exp3(e).dot(old_R)
            at_goal = False
        else:
            rotation = goal_R.copy()
        leashed_p, leashed_R = self._leash.apply(position, rotation, old_p, old_R, self.tcp_position,
                                                 self.tcp_rotation, None if self._compliant_is_base else self._R_c,
                                                 dt, self._v_max * dt, self._w_max * dt, self._leash_force())
        if self._leash.holding:
            at_goal = False
            if leashed_R is not rotation:
                e = pin.log3(leashed_R.dot(old_R.T))
            position, rotation = leashed_p, leashed_R
        limited = self._workspace.limit_setpoint(position, rotation, old_p, old_R)
        if limited is not position:                  # the wrist point swung outward on a turn
            position, at_goal = limited, False
        twist[:3] = position - last_p
        twist[3:] = e if old_R is last_R else pin.log3(rotation.dot(last_R.T))
        self.setpoint_position, self.setpoint_rotation = position, rotation
        if stream.moving:
            at_goal = False                           # the target moves on
        if dt > 0.0:
            twist *= 1.0 / dt
        else:
            twist[:] = 0.0
        self._setpoint_at_goal = at_goal
        self._setpoint_moved = True

    def _watch_setpoint_lead(self, dt):
        """x_d at rest at the goal: the leash still watches the TCP's distance from it (a TCP
        held off by a joint limit); out of reach, the shortening leash moves x_d again."""
        p, R = self.setpoint_position, self.setpoint_rotation
        self._leash.apply(p, R, p, R, self.tcp_position, self.tcp_rotation,
                          None if self._compliant_is_base else self._R_c, dt, self._v_max * dt, self._w_max * dt,
                          self._leash_force())
        if self._leash.holding:
            self._setpoint_at_goal = False

    def _leash_force(self):
        """The last measured force on the tool in Σ_c's axes for the leash's contact check, None
        without F/T data."""
        return None if self._measured_sensor is None else self.measured_wrench_compliant

    @staticmethod
    def _reach(streaming, last_speed, speed_max, acceleration_max, distance, dt, shifted):
        """How far the rate limiter moves the setpoint this period (m or rad): its speed times dt,
        less what the release's shaping already moved it (``shifted``, >= 0). The speed: at most
        ``speed_max``; towards a target at rest (a goal that is not streamed) also at most the last
        speed plus ``acceleration_max`` dt and √(2 a d), the speed from which it stops at the
        target: a trapezoidal profile instead of a step to ``speed_max`` (which the TCP overshot by
        22 %). A streamed target is smooth by itself (:class:`GoalStream`): there the speed limit
        alone."""
        speed = speed_max if streaming else min(speed_max, last_speed + acceleration_max * dt,
                                                 math.sqrt(2.0 * acceleration_max * distance))
        reach = speed * dt
        return max(0.0, reach - shifted) if shifted > 0.0 else reach

    def _start_twist_blend(self, duration):
        """Bumpless transfer of the damper's velocity feed (a task change, tracking switched on):
        for ``duration`` s from the last step the low-pass time constant is the time left, which
        turns the feed's move to the new ẋ_d into a linear blend over ``duration``."""
        if self._last_time is not None:
            self._twist_blend_end = self._last_time + duration

    def _damped_setpoint_twist(self, dt, time):
        """ẋ_d through a first-order low-pass, or None while it is zero.

        Time constant: setpoint_velocity_time_constant T (0 = none), or during a blend (see
        :meth:`_start_twist_blend`) the blend's remaining time if longer. The raw ẋ_d steps when a
        far goal starts the rate limiter, and with goals at a lower rate than the control loop;
        low-passed, the damper's force changes by at most D_x Δẋ_d dt / T per period. A task
        change turns the setpoint's direction at once; blended, the feed moves linearly from the
        old to the new ẋ_d (the gap g obeys ġ = −g / (t_end − t): g ∝ t_end − t).
        """
        if not (self._setpoint_moved or self._twist_active):
            return None
        v = self.damped_twist
        if dt > 0.0:
            T = self._twist_time_constant
            remaining = self._twist_blend_end - time
            if remaining > T:
                T = remaining
            # a release's shaping is no motion of the task (ReleaseRamp): not fed to the damper
            target = self.setpoint_twist - self._release_twist if self._release_twist_set else self.setpoint_twist
            v += (dt / (T + dt)) * (target - v)
        self._twist_active = self._setpoint_moved or v.dot(v) > 1e-24
        return v

    def _advance_desired_wrench(self, dt):
        """F_d moves towards w_a at most max_wrench_rate dt (force and moment norms separately)."""
        delta = self.filtered_wrench - self.desired_wrench
        reach = self._wrench_rate * dt
        w = self.desired_wrench.copy()
        moving = False
        for part in (slice(0, 3), slice(3, 6)):
            d = delta[part]
            size = math.sqrt(d.dot(d))
            if size <= reach:
                w[part] = self.filtered_wrench[part]
            else:
                w[part] += d * (reach / size)
                moving = True
        self.desired_wrench = w
        self._wrench_moving = moving

    def _measured_in_compliant(self):
        """The F/T reading as the wrench on the tool in Σ_c about o_c (current kinematics)."""
        robot = self.robot
        # on plain floats: two dozen 3-vector operations that numpy's call overhead dominates
        fx, fy, fz, mx, my, mz = self._measured_sensor.tolist()          # sensor axes
        R_tcp = robot.R.tolist()
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = (R_tcp if robot.sensor_aligned
                                                             else robot.R_sensor.tolist())
        if self._tool_weight_compensation:                            # a hanging tool reads its weight
            wx, wy, wz = self._tool_weight_list
            gx, gy, gz = r00 * wx + r10 * wy + r20 * wz, r01 * wx + r11 * wy + r21 * wz, r02 * wx + r12 * wy + r22 * wz
            cx, cy, cz = self._tool_com_list
            fx, fy, fz = fx - gx, fy - gy, fz - gz
            mx, my, mz = mx - (cy * gz - cz * gy), my - (cz * gx - cx * gz), mz - (cx * gy - cy * gx)
        Fx, Fy, Fz = r00 * fx + r01 * fy + r02 * fz, r10 * fx + r11 * fy + r12 * fz, r20 * fx + r21 * fy + r22 * fz
        Mx, My, Mz = r00 * mx + r01 * my + r02 * mz, r10 * mx + r11 * my + r12 * mz, r20 * mx + r21 * my + r22 * mz
        # the lever arm o_c -> sensor origin p + R t (robot.p_sensor), base axes
        (t00, t01, t02), (t10, t11, t12), (t20, t21, t22) = R_tcp
        tx, ty, tz = robot.sensor_offset
        px, py, pz = robot.p.tolist()
        ox, oy, oz = self._o_c.tolist()
        ax = px + (t00 * tx + t01 * ty + t02 * tz) - ox
        ay = py + (t10 * tx + t11 * ty + t12 * tz) - oy
        az = pz + (t20 * tx + t21 * ty + t22 * tz) - oz
        F = np.array((Fx, Fy, Fz, Mx + (ay * Fz - az * Fy), My + (az * Fx - ax * Fz), Mz + (ax * Fy - ay * Fx)))
        if not self._compliant_is_base:                               # moment about o_c, Σ_c axes
            F = self._R_c.T.dot(F.reshape(2, 3).T).T.ravel()
        return F

    def _measured_at_tcp(self, task_filter):
        """The last F/T reading as the wrench on the tool in base axes about the TCP, or None
        (stale or no data)."""
        if self.ft_stale or self._measured_sensor is None:
            return None
        w = task_filter.base_from_compliant(self.measured_wrench_compliant)    # about the base origin
        w[3:] -= _cross(self.tcp_position, w[:3])                              # about the TCP
        return w

    def _fallback(self, reason):
        self.fault_count += 1
        self.last_fault = reason
        if self._last_tau is not None:
            return self._last_tau.copy()
        g = self.robot.g
        if self._q_bar is not None and np.all(np.isfinite(g)):
            return np.minimum(np.maximum(g, -self._torque_limits), self._torque_limits)
        return np.zeros(self.robot.n)

    def step(self, theta, theta_dot, time, checked=False):
        """One control period -> motor torques τ_m (7,), Nm. Never raises, never NaN.

        ``checked=True``: the caller has checked its inputs (the controller node: θ and θ̇ float
        arrays of n values within the joints' ranges, which NaN fails, and a finite time), so
        they are not checked again (a fifth of the inputs' handling in the period)."""
        try:
            return self._step(theta, theta_dot, time, checked)
        except Exception as error:  # the hot path must not raise: hold the last good torque
            return self._fallback(f'{type(error).__name__}: {error}')

    def _step(self, theta, theta_dot, time, checked=False):
        robot = self.robot
        if not checked:
            theta = np.asarray(theta, dtype=float)
            theta_dot = np.asarray(theta_dot, dtype=float)
            if theta.shape != (robot.n,) or theta_dot.shape != (robot.n,):
                return self._fallback(f'theta/theta_dot must have {robot.n} values')
            if not (math.isfinite(theta.dot(theta) + theta_dot.dot(theta_dot)) and math.isfinite(time)):
                return self._fallback('non-finite (or beyond ~1e154) theta, theta_dot or time')
        dt = 0.0 if self._last_time is None else time - self._last_time
        dt = 0.0 if dt < 0.0 else (MAX_STEP_DT if dt > MAX_STEP_DT else dt)
        self._last_time = time
        # the velocity the damper and the nullspace task use, low-passed (velocity_filter_cutoff):
        # numerically differentiated encoder positions are noisy (measurement_filter)
        theta_dot = self._velocity_filter.update(theta_dot, dt)

        # (1) q̄ by contraction, warm-started with the joint deflection θ − q̄ = K⁻¹ g(q̄)
        #     extrapolated from the last two periods (typically 2 gravity evaluations)
        if self._deflection is None:
            q_bar = robot.q_bar(theta)
        else:
            q_bar = robot.q_bar_owned(theta, theta - (_TWO * self._deflection - self._deflection_prev))
        robot.update(q_bar, gravity_is_current=True)
        deflection = theta - q_bar
        self._deflection_prev = deflection if self._deflection is None else self._deflection
        self._deflection = deflection
        self._q_bar = self.q_bar = q_bar
        p, R, J, g = robot.p, robot.R, robot.J, robot.g
        self.tcp_position, self.tcp_rotation = p.copy(), R.copy()
        if not self._started:
            self._anchor(self.tcp_position, self.tcp_rotation)

        # (2) filtered goals (cached) followed by the rate-limited setpoint and desired wrench
        if self._release_ramp is not None:           # after a force -> motion hand-over
            self._shape_released_goal(time)
        moving = not self._setpoint_at_goal
        if moving:
            self._advance_setpoint(dt)
        else:
            if self._setpoint_moved:             # at the goal since the last period: ẋ_d = 0
                self.setpoint_twist[:] = 0.0
                self._setpoint_moved = False
            self._watch_setpoint_lead(dt)
        # the TCP's predicted lag (limit_tcp_speed): while x_d moves, and at rest until it has closed
        if self._limit_tcp_speed and self._lag_gains is not None and (moving or not self._tracking_lag.idle):
            self._tracking_lag.step(self.setpoint_twist.tolist(), self.damped_twist.tolist(), *self._lag_gains, dt,
                                    self._feed.translation)
        if self._wrench_moving:
            self._advance_desired_wrench(dt)
            if self._press_ramp is not None:          # after a hand-over: the press follows F_d
                desired = self.desired_wrench if self._coordinates is None else self._coordinates[1] @ self.desired_wrench
                self.force.add_to_output(self._press_ramp.step(desired))
                if not self._wrench_moving:
                    self._press_ramp = None
        if self._ramping:                        # gains on their way to a new value
            self._advance_ramps(dt)

        # (4) force law, Eq. 7-9, in Σ_c; output moved to the TCP in base axes
        stale = self._measured_time is None or time - self._measured_time > self.config.ft_timeout
        self.ft_stale = stale
        if self._measured_sensor is not None:
            self.measured_wrench_compliant = self._measured_in_compliant()
        desired, measured, coordinates = self.desired_wrench, self.measured_wrench_compliant, self._coordinates
        p_unfiltered = None
        if coordinates is not None:                   # a general task model: the coordinates of a
            measured, desired = coordinates[1].dot(measured), coordinates[1].dot(desired)
        x_dot = J.dot(theta_dot)                      # the TCP twist, for the approach and Eq. 5
        if self._approach.active:                     # no contact yet: the TCP speed is bounded
            if coordinates is None:
                v_c = x_dot[:3]
                if not self._compliant_is_base:
                    v_c = self._R_c.T.dot(v_c)
                goal = self.filtered_wrench
            else:                                     # the rates the coordinates' power pairs with
                twist = self._R_c.T.dot(x_dot.reshape(2, 3).T).T.ravel()
                v_c = coordinates[0].T.dot(twist)[:3]
                goal = coordinates[1].dot(self.filtered_wrench)
            desired = self._approach.bounded_desired(measured, desired, goal, v_c, time)
            # the speed bound is a velocity loop through the P path (gain K_p |Δf| / v_max, 500
            # N s/m for 20 N at 0.02 m/s): the P path's low-pass would make it ring; no contact yet
            p_unfiltered = self._p_unfiltered
            p_unfiltered[:3] = self._approach.approaching
        w_c = self.force.step(measured, desired, self._mask, dt, freeze=stale, p_unfiltered=p_unfiltered)
        if coordinates is not None:
            w_c = coordinates[0].dot(w_c)
        if self._compliant_is_base:
            w_tcp = w_c.copy()
        else:
            w_tcp = self._R_c.dot(w_c.reshape(2, 3).T).T.ravel()
        if self._force_about_origin:
            w_tcp[3:] += _cross(self._o_c - p, w_tcp[:3])             # moment moved o_c -> TCP
        # τ_fc = Jᵀ w_tcp (Eq. 9): summed with the impedance's wrenches below, one Jᵀ product

        # (3) impedance, Eq. 5-6, D_x from ζ and Λ(q̄) every period, nullspace posture task
        M_inv = robot.M_inv
        J_M_inv = J.dot(M_inv)                  # for Λ and the nullspace projection
        Lambda, Lambda_sqrt = cartesian_inertia(J, M_inv, J_M_inv=J_M_inv)
        impedance = self._impedance
        D_x = factorized_damping(Lambda_sqrt, impedance.damping_factor)
        x_tilde = pose_error(p, R, self.setpoint_position, self.setpoint_rotation)   # Eq. 6
        x_dot_d = self._damped_setpoint_twist(dt, time) if self._track_velocity else None
        # Λ ẍ_d fed forward (setpoint_feed.py); not along the directions a hand-over releases, where
        # the goal's motion blends the two tasks' actuation quasi-statically (task_transition.ReleaseRamp)
        feed = self._feed
        release = self._release_ramp
        tau_ff = (feed.torque(x_dot_d, dt, J, M_inv, Lambda,
                              None if release is None else (release.leaving_t, release.leaving_r))
                  if feed.enabled else None)
        # Eq. 5 + 9 + the nullspace task: τ = g + τ₀ + Jᵀ (w_tcp − K_x x̃ − D_x (ẋ − ẋ_d) − J̄ᵀ τ₀)
        # (+ τ_ff), one Jᵀ product of the summed wrenches instead of one per term (rounding only:
        # a few eps of the terms' magnitudes); τ_ic and τ_fc on demand (properties)
        spring = impedance_wrench(x_tilde, x_dot, impedance.stiffness, D_x, x_dot_d)   # Eq. 5's bracket
        wrench = w_tcp - spring
        tau_0 = w_ns = None
        if self._nullspace_active:
            # between the margins the repulsion is exactly zero: not computed (floats: cheaper)
            tau_limits = (joint_limit_torque(q_bar, self._jl_lower, self._jl_upper, self._k_jl)
                          if self._limits_active and not _within(q_bar.tolist(), self._jl_bounds) else None)
            tau_0, w_ns = nullspace_parts(J, Lambda, M_inv, q_bar, self._posture, theta_dot,
                                          *self._ns_gains, tau_limits, J_M_inv)
            wrench -= w_ns
        tau = J.T.dot(wrench)
        tau += g
        if tau_0 is not None:
            tau += tau_0
        if tau_ff is not None:
            tau += tau_ff

        # (5) Eq. 10, at most max_torque_step from the last period's torque, clipped, finite
        if not math.isfinite(tau.dot(tau)):
            return self._fallback('non-finite torque')
        last, bound = self._last_tau, self._torque_step
        if bound > 0.0 and last is not None:
            bound = self._torque_step_bound
            _clip(tau, last - bound, last + bound, out=tau)        # = max(min(τ, hi), lo): lo < hi
        _clip(tau, self._torque_limits_negative, self._torque_limits, out=tau)
        self._torque_parts = (J, g, w_tcp, spring, tau_ff, tau_0, w_ns)
        self._impedance_parts = (impedance.stiffness, D_x, Lambda)
        self.tau = tau
        self._last_tau = tau
        return tau.copy()

    # ------------------------------------------------------------------ outputs for the node
    @property
    def tau_ic(self):
        """τ_ic of the last period (Eq. 5, + the inertia feed-forward and the nullspace task),
        before the clipping of Eq. 10; zeros before the first period."""
        parts = self._torque_parts
        if parts is None:
            return np.zeros(self.robot.n)
        J, g, _, spring, tau_ff, tau_0, w_ns = parts
        tau_ic = g - J.T.dot(spring)
        if tau_ff is not None:
            tau_ic += tau_ff
        if tau_0 is not None:
            tau_ic += tau_0 - J.T.dot(w_ns)
        return tau_ic

    @property
    def tau_fc(self):
        """τ_fc = Jᵀ w_fc of the last period (Eq. 9, the force law's output at the TCP); zeros
        before the first period."""
        parts = self._torque_parts
        return np.zeros(self.robot.n) if parts is None else parts[0].T.dot(parts[2])

    @property
    def filtered_goal(self):
        """The consistent goal pose (Eq. 14): (position, quaternion [x, y, z, w]), base frame."""
        return self.filtered_goal_position, _quaternion(self.filtered_goal_rotation)

    @property
    def setpoint(self):
        """The rate-limited impedance setpoint x_d: (position, quaternion), base frame."""
        return self.setpoint_position, _quaternion(self.setpoint_rotation)

    @property
    def tcp_pose(self):
        """TCP pose f(q̄): (position, quaternion), base frame."""
        return self.tcp_position, _quaternion(self.tcp_rotation)

    @property
    def wrench_error(self):
        """Δf = F_ext − F_d (Eq. 7) of the last period, Σ_c (all axes, before anti-windup); for a
        general task model (task_twists) in the force law's coordinates (task_model.py)."""
        return self.force.wrench_error

    @property
    def force_integral(self):
        """Δf^Int = K_i ∫Δf dt (Sec. IV-B), Σ_c (a general task model: the coordinates of a)."""
        return self.force.integral.copy()

    @property
    def goal_out_of_reach(self):
        """True once the setpoint has led the TCP by 40 % of the leash for 0.5 s (the TCP stopped
        short of the goal, see :mod:`setpoint_limits`), or the setpoint has stopped at the
        workspace's boundary short of a goal beyond it (:mod:`workspace`); the node warns, naming
        :attr:`goal_position`."""
        return self._leash.out_of_reach or (self._workspace.goal_limited and self._setpoint_at_goal)

    @property
    def goal_position(self):
        """The raw goal position (base frame), None before any goal."""
        return None if self._goal_position is None else self._goal_position.copy()

    @property
    def kinestatic_filter(self):
        return self._filter
