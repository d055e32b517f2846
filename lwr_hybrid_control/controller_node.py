"""Node ``controller``: the unified impedance + hybrid force controller (paper Fig. 3).

Thin by design: parameters and messages in, numpy to :class:`HybridController`, torques out.
Every control law lives in the core (``hybrid_controller``, ``impedance``, ``force``,
``kinestatic``, ``robot``).

Interface (relative names, so a namespace moves everything):
  subscribes  joint_states       sensor_msgs/JointState     motor positions/velocities (theta, theta_dot)
              ft_sensor/wrench   geometry_msgs/WrenchStamped measured wrench, sensor frame
              goal_pose          geometry_msgs/PoseStamped   frame lwr_base_link or compliant_frame
              goal_wrench        geometry_msgs/WrenchStamped frame lwr_base_link or compliant_frame
  publishes   motor_torques      std_msgs/Float64MultiArray  tau_m (Eq. 10), 7 values, Nm
              ~/filtered_pose    geometry_msgs/PoseStamped   the consistent goal (Eq. 14), lwr_base_link
              ~/setpoint         geometry_msgs/PoseStamped   the rate-limited impedance setpoint x_d
              ~/filtered_wrench  geometry_msgs/WrenchStamped the consistent wrench goal w_a, compliant_frame
              ~/tcp_pose         geometry_msgs/PoseStamped   TCP pose from q_bar, lwr_base_link
              ~/measured_wrench  geometry_msgs/WrenchStamped measured wrench in compliant_frame
"""
import math
import sys

import numpy as np
import pinocchio as pin
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rcl_interfaces.msg import (FloatingPointRange, ParameterDescriptor, ParameterType,
                                SetParametersResult)
from rclpy.exceptions import ParameterException, ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from lwr_hybrid_control import message_layouts, resources, spinning
from lwr_hybrid_control.parameters import coerce_all, coerce_overrides
from lwr_hybrid_control.throttle import Episode, Listened, ThrottledLog
from lwr_hybrid_control.messages import pose_values, wrench_values
from lwr_hybrid_control.hybrid_controller import (IMPEDANCE_RAMP_TIME_MAX, MAX_TORQUE_STEP_MAX, ControllerConfig,
                                                  HybridController)
from lwr_hybrid_control.joint_elasticity import joint_stiffness_problem
from lwr_hybrid_control.kinestatic import LENGTH_SCALE_RANGE
from lwr_hybrid_control.robot import SENSOR_FRAME, TCP_FRAME, RobotModel

BASE_FRAME = 'lwr_base_link'
# Plausibility of a joint state (motor side theta, theta_dot): no joint of this arm is more than one
# turn from zero (the URDF's ranges are +-170 deg at most; theta differs from the link angle by the
# joint deflection, < 0.04 rad), nor turns at 100 rad/s (the LWR4's rated speeds are 1.9-3.6 rad/s).
# A state beyond is a corrupted message: refused like one with NaN.
JOINT_POSITION_RANGE = 2.0 * math.pi       # rad
JOINT_SPEED_RANGE = 100.0                  # rad/s
# Range of a wrench reading (|force| N, |moment| Nm): what a wrist F/T sensor of this arm can read
# (the LWR4 carries 7 kg and its joints give 176 Nm at most; wrist sensors of its class read
# +-0.6-2 kN and +-20-200 Nm; the simulator's plate and pushes stay below 1 kN). A reading beyond is
# a corrupted sample: one such sample through K_p and K_i would wind the force loop's integral by
# K_i dt |f| (e.g. 1e6 N: 6 kN, the contact lost for seconds; 1e300: every later torque non-finite).
# A goal wrench beyond it could never be measured as reached: its integral would wind up for ever.
FT_RANGE = (2000.0, 200.0)
# Upper bounds of parameters the core takes as any finite number >= 0 (1e300: every torque
# non-finite, the controller holding its last one for ever). stiffness: what the LBR's own
# Cartesian impedance mode accepts (5000 N/m, 300 Nm/rad). force_kp, force_ki: the wrist sensor
# also reads the tool's inertia, which the force law feeds back. Measured in this simulation
# (free motion, force- or torque-controlled axes, stiffness 300-5000 N/m and 30-300 Nm/rad,
# damping ratio 0.4-2): K_p = 2 turns into limit cycles of up to 58 Nm per period, K_p = 1 with
# K_i = 100 1/s into 18 Nm ones on torque axes; K_p <= 1 with K_i <= 50 1/s held everywhere
# (<= 0.1 Nm), and so did the 10 N press of Sec. V-C (which gave way only at K_i = 500 1/s).
MAX_STIFFNESS = (5000.0, 300.0)            # N/m (x y z), Nm/rad (rx ry rz)
MAX_FORCE_KP = 1.0
MAX_FORCE_KI = 50.0                        # 1/s
# q_bar = theta - K^-1 g(q_bar) (Sec. II-B) is a fixed-point iteration: it converges with gain
# |K^-1 dg/dq|; below 0.5 its 10 evaluations shrink the start error 1000-fold. A joint_stiffness
# that leaves a larger gain (e.g. 1 Nm/rad) makes q_bar diverge and every torque non-finite.
MAX_CONTRACTION_GAIN = 0.5
COMPLIANT_FRAME = 'compliant_frame'
# Before the first F/T sample the force loop is frozen too: not worth a warning during the start
# (the sensor's first sample follows the first joint state); after this long (s) it is. Once data
# has come, any gap beyond ft_timeout is reported when it begins and when it ends.
FT_START_GRACE = 0.5
# A gap shorter than this (s) is at most a few late samples (in real time a stalled period makes
# the last sample look older than ft_timeout for one step: 'frozen ... resumed after 0.00 s'):
# not reported. The force loop is frozen for it all the same (ft_stale).
FT_FROZEN_REPORT_AFTER = 0.1
_REACH_WARNING_PERIOD = 2.0                # s between two 'out of reach' warnings
_GOAL_FRAMES = {BASE_FRAME: 'base', COMPLIANT_FRAME: 'compliant'}

# name -> (ParameterType, description, floating point range or None)
_PARAMETERS = {
    'selection_vector': (ParameterType.PARAMETER_INTEGER_ARRAY,
                         '6 entries of 0/1, order x y z rx ry rz of the compliant frame; '
                         '1 = force/torque-controlled (paper Sec. IV-A)', None),
    'task_twists': (ParameterType.PARAMETER_DOUBLE_ARRAY,
                    'consistent twists B of a general task model, 6 values per twist [vx vy vz wx wy wz] in the '
                    'compliant frame, column after column, pseudo units (Eq. 16); empty = the task of '
                    'selection_vector (docs/task_models.md)', None),
    'task_wrenches': (ParameterType.PARAMETER_DOUBLE_ARRAY,
                      'consistent wrenches a, 6 values per wrench [fx fy fz mx my mz], 6 - k of them, reciprocal to '
                      'task_twists (B^T a = 0); empty = the reciprocal complement', None),
    'compliant_frame': (ParameterType.PARAMETER_DOUBLE_ARRAY,
                        'pose of the compliant frame, x y z [m] roll pitch yaw [rad], in the frame '
                        'compliant_frame_reference names', None),
    'compliant_frame_reference': (ParameterType.PARAMETER_STRING,
                                  "what compliant_frame is given in: 'task_start' (base axes at the TCP where the "
                                  "task starts) or 'base' (lwr_base_link)", None),
    'stiffness': (ParameterType.PARAMETER_DOUBLE_ARRAY,
                  'Cartesian stiffness K_x diagonal in the axes of compliant_frame, at the TCP: '
                  '3 x N/m, 3 x Nm/rad (Table II)', None),
    'damping_ratio': (ParameterType.PARAMETER_DOUBLE,
                      'damping ratio of the Cartesian impedance (Table II: 0.7)', (0.0, 5.0)),
    'impedance_ramp_time': (ParameterType.PARAMETER_DOUBLE,
                            'time over which changes of stiffness, damping_ratio, the compliant frame\'s '
                            'rotation, the nullspace gains and the torque limits are interpolated, s; '
                            '0 = at once', (0.0, IMPEDANCE_RAMP_TIME_MAX)),
    'force_kp': (ParameterType.PARAMETER_DOUBLE_ARRAY, 'proportional force gains K_p (Eq. 9), 6 values', None),
    'force_ki': (ParameterType.PARAMETER_DOUBLE_ARRAY, 'integral force gains K_i (Eq. 9), 6 values, 1/s', None),
    'integral_limit': (ParameterType.PARAMETER_DOUBLE_ARRAY,
                       'val_max of the anti-windup rule (Sec. IV-B), 6 values, N and Nm', None),
    'anti_windup': (ParameterType.PARAMETER_BOOL, 'enable the anti-windup rule of Sec. IV-B', None),
    'nullspace_stiffness': (ParameterType.PARAMETER_DOUBLE, 'nullspace posture stiffness, Nm/rad', (0.0, 1000.0)),
    'nullspace_damping': (ParameterType.PARAMETER_DOUBLE, 'nullspace damping, Nms/rad', (0.0, 100.0)),
    'nullspace_posture': (ParameterType.PARAMETER_DOUBLE_ARRAY,
                          'nullspace posture, 7 joint angles in rad, used while nullspace_posture_at_start is '
                          'false', None),
    'nullspace_posture_at_start': (ParameterType.PARAMETER_BOOL,
                                   'true: the nullspace posture is the posture at the first control step; '
                                   'false: nullspace_posture', None),
    'joint_limit_margin': (ParameterType.PARAMETER_DOUBLE,
                           'joints closer than this to a URDF limit are pushed back in the nullspace, rad',
                           (0.0, 1.0)),
    'joint_limit_gain': (ParameterType.PARAMETER_DOUBLE,
                         'stiffness of the joint-limit repulsion inside the margin, Nm/rad', (0.0, 1000.0)),
    'track_setpoint_velocity': (ParameterType.PARAMETER_BOOL,
                                'damp the velocity relative to the moving setpoint (J theta_dot - xdot_d); '
                                'false: Eq. 5 as printed (absolute velocity)', None),
    'setpoint_velocity_time_constant': (ParameterType.PARAMETER_DOUBLE,
                                        'low-pass time constant of the setpoint twist the damper subtracts, '
                                        's; 0 = none', (0.0, 1.0)),
    'inertia_feedforward': (ParameterType.PARAMETER_STRING,
                            "feed forward (M + B) Jbar xdd_d, the inertia force of the setpoint's acceleration "
                            "(needs track_setpoint_velocity): 'rotation' (its angular part), 'full', 'off' (Eq. 5 "
                            'alone)', None),
    'inertia_feedforward_time_constant': (ParameterType.PARAMETER_DOUBLE,
                                          'low-pass time constant of the setpoint acceleration fed forward, s; '
                                          '0 = none', (0.0, 1.0)),
    'motor_inertia': (ParameterType.PARAMETER_DOUBLE_ARRAY,
                      "the motors' reflected rotor inertia B (Eq. 2), 7 values in [0, 4] kg m^2, for "
                      'inertia_feedforward', None),
    'torque_limits': (ParameterType.PARAMETER_DOUBLE_ARRAY, 'motor torque limits, 7 values, Nm', None),
    'max_torque_step': (ParameterType.PARAMETER_DOUBLE,
                        'largest change of a motor torque between consecutive control periods, Nm; '
                        '0 = no bound', (0.0, MAX_TORQUE_STEP_MAX)),
    'length_scale': (ParameterType.PARAMETER_DOUBLE,
                     'length p of the pseudo-twists (Eq. 16), m', LENGTH_SCALE_RANGE),
    'metric': (ParameterType.PARAMETER_STRING, "metric of the filters (Eq. 13): 'identity' or 'delta'", None),
    'task_filter': (ParameterType.PARAMETER_STRING,
                    "'kinestatic' (Eq. 19, invariant) or 'selection_matrix' (Eqs. 22-23, not invariant: "
                    'for comparison only)', None),
    'max_linear_speed': (ParameterType.PARAMETER_DOUBLE, 'setpoint speed limit, m/s', (1e-4, 10.0)),
    'max_angular_speed': (ParameterType.PARAMETER_DOUBLE, 'setpoint angular speed limit, rad/s', (1e-4, 20.0)),
    'max_linear_acceleration': (ParameterType.PARAMETER_DOUBLE,
                                'setpoint acceleration limit towards a goal that is not streamed, m/s^2',
                                (1e-3, 1e3)),
    'max_angular_acceleration': (ParameterType.PARAMETER_DOUBLE,
                                 'setpoint angular acceleration limit towards a goal that is not streamed, '
                                 'rad/s^2', (1e-3, 1e3)),
    'limit_tcp_speed': (ParameterType.PARAMETER_BOOL,
                        "the setpoint's linear speed limit is lowered by the speed at which the TCP would close "
                        "the lag the setpoint's acceleration makes (predicted), so that the TCP too stays near "
                        'max_linear_speed', None),
    'max_wrench_rate': (ParameterType.PARAMETER_DOUBLE, 'goal wrench rate limit, N/s (Nm/s)', (1e-3, 1e5)),
    'goal_stream_max_interval': (ParameterType.PARAMETER_DOUBLE,
                                 'goal poses at most this far apart [s] are a stream, interpolated into a '
                                 'smooth setpoint; 0 = every goal a target at once', (0.0, 1.0)),
    'setpoint_leash': (ParameterType.PARAMETER_DOUBLE,
                       'largest lead of the setpoint over the TCP along motion axes, m', (1e-3, 10.0)),
    'setpoint_leash_angle': (ParameterType.PARAMETER_DOUBLE,
                             'largest angular lead of the setpoint over the TCP along motion axes, rad',
                             (1e-3, 10.0)),
    'min_elbow_angle': (ParameterType.PARAMETER_DOUBLE,
                        'the setpoint keeps the elbow bent by at least this, rad: a goal beyond is moved to the '
                        'nearest pose within (warned as out of reach)', (0.0, 1.5)),
    'max_approach_speed': (ParameterType.PARAMETER_DOUBLE,
                           'TCP speed bound along force-controlled axes until the first contact, m/s; '
                           '0 = none (the force law as printed)', (0.0, 10.0)),
    'approach_contact_force': (ParameterType.PARAMETER_DOUBLE,
                               'measured force along a force axis that ends its bounded approach, N',
                               (1e-3, 100.0)),
    'ft_timeout': (ParameterType.PARAMETER_DOUBLE,
                   'F/T data older than this freezes the force loop, s', (1e-3, 10.0)),
    'force_fade_time': (ParameterType.PARAMETER_DOUBLE,
                        'time constant with which the integral of an axis leaving the force subspace fades, s',
                        (1e-3, 10.0)),
    'tool_weight_compensation': (ParameterType.PARAMETER_BOOL,
                                 "subtract the URDF tool's weight from the F/T reading (off: the sensor "
                                 'driver compensates)', None),
    'force_application_point': (ParameterType.PARAMETER_STRING,
                                "where the force law's wrench acts: 'tcp' or 'compliant_origin'", None),
    'force_p_filter_cutoff': (ParameterType.PARAMETER_DOUBLE,
                              "low-pass corner of the force law's P path (K_p term of Eq. 9), Hz; 0 = "
                              'none (force)', (0.0, 500.0)),
    'wrench_filter_cutoff': (ParameterType.PARAMETER_DOUBLE,
                             'low-pass corner of the measured wrench before the force law, Hz; 0 = none '
                             '(measurement_filter)', (0.0, 500.0)),
    'velocity_filter_cutoff': (ParameterType.PARAMETER_DOUBLE,
                               'low-pass corner of theta_dot before the damper, Hz; 0 = none '
                               '(measurement_filter)', (0.0, 500.0)),
    'joint_stiffness': (ParameterType.PARAMETER_DOUBLE_ARRAY,
                        "joint stiffness K used for q_bar (Sec. II-B), 7 values in [1e3, 1e5] Nm/rad; "
                        "must match the robot's",
                        None),
}

_DECLARED_TYPES = {name: spec[0] for name, spec in _PARAMETERS.items()}


def _reach(robot):
    """Upper bound of the TCP's distance from lwr_base_link in any configuration: the sum of the
    URDF's joint offsets and the TCP's offset from the last joint (1.35 m for the LWR4 and tool)."""
    model = robot.model
    offsets = [model.jointPlacements[j].translation for j in range(1, model.njoints)]
    offsets.append(model.frames[model.getFrameId(TCP_FRAME)].placement.translation)
    return float(sum(np.linalg.norm(offset) for offset in offsets))


def _pose_numbers(pose):
    """One of the core's (position, quaternion) outputs as the 7 numbers of a Pose."""
    position, quaternion = pose
    return np.asarray(position, dtype=float).tolist() + np.asarray(quaternion, dtype=float).tolist()


def _wrench_numbers(wrench):
    """One of the core's wrenches (6 values) as the numbers of a Wrench."""
    return np.asarray(wrench, dtype=float).tolist()


def _beyond_ft_range(wrench):
    """Why ``wrench`` (6 finite values) is beyond FT_RANGE, or ''."""
    fx, fy, fz, mx, my, mz = wrench
    force, moment = math.hypot(fx, fy, fz), math.hypot(mx, my, mz)
    if force > FT_RANGE[0]:
        return f'|force| {force:g} N beyond the range of a wrist F/T sensor of this arm ({FT_RANGE[0]:g} N)'
    if moment > FT_RANGE[1]:
        return f'|moment| {moment:g} Nm beyond the range of a wrist F/T sensor of this arm ({FT_RANGE[1]:g} Nm)'
    return ''


def _descriptor(name):
    kind, description, bounds = _PARAMETERS[name]
    descriptor = ParameterDescriptor(name=name, type=kind, description=description)
    if bounds is not None:
        descriptor.floating_point_range = [FloatingPointRange(from_value=bounds[0], to_value=bounds[1])]
    return descriptor


class ControllerNode(Node):
    """Translates ROS messages and parameters to and from :class:`HybridController`."""

    def __init__(self, **node_kwargs):
        super().__init__('controller', **node_kwargs)
        self._log = ThrottledLog(self)      # throttled reports, cheap when dropped
        # a frozen force loop: reported once when it begins (held FT_FROZEN_REPORT_AFTER), once
        # when it ends
        self._ft_frozen = Episode(self, after=FT_FROZEN_REPORT_AFTER)
        self._ft_seen = False           # an F/T sample was accepted since the start
        self._first_state_time = None   # s, the first joint state's time (while no F/T came)
        coerce_overrides(self, _DECLARED_TYPES)      # -p stiffness:="[1500, ...]" means doubles
        defaults = resources.load_node_parameters('controller.yaml', 'controller')
        for name in _PARAMETERS:
            # every parameter with a value (a parameter declared by type only, unset, empties
            # `ros2 param dump`: rclpy answers a get of all names with nothing)
            if defaults[name] == [] and _PARAMETERS[name][0] == ParameterType.PARAMETER_DOUBLE_ARRAY:
                # an empty list has no ROS type of its own: declared typed, then given its value
                # (an override of the same name, e.g. from a params file, is the value instead)
                self.declare_parameter(name, Parameter.Type.DOUBLE_ARRAY, _descriptor(name))
                try:
                    self.get_parameter(name).value
                except ParameterUninitializedException:
                    self.set_parameters([Parameter(name, Parameter.Type.DOUBLE_ARRAY, [])])
            else:
                self.declare_parameter(name, defaults[name], _descriptor(name))
        config = ControllerConfig(**{name: self._value(name) for name in _PARAMETERS})
        self._robot = RobotModel(joint_stiffness=config.joint_stiffness)
        self._core = HybridController(self._robot, config)
        self._reach = _reach(self._robot)
        self._gravity_data = pin.Data(self._robot.model)
        self._check_bounds({name: self._value(name) for name in _PARAMETERS})
        self._joint_index = None  # message order -> model order, resolved from the first message
        self._joints_in_order = False   # ... and it is the identity
        self._joint_names = None  # ... and the message names it was resolved from
        self._state_time = None   # s, time of the latest accepted joint state (its stamp)
        self._published_torques = None   # the last motor_torques published (7,)
        self._reach_warned_at = None   # s (control time) of the last 'out of reach' warning
        self.add_pre_set_parameters_callback(lambda changes: coerce_all(changes, _DECLARED_TYPES))
        self.add_on_set_parameters_callback(self._on_set_parameters)

        sensor_qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
        self._torque_pub = self.create_publisher(Float64MultiArray, 'motor_torques', sensor_qos)
        self._filtered_pose_pub = self.create_publisher(PoseStamped, '~/filtered_pose', 10)
        self._setpoint_pub = self.create_publisher(PoseStamped, '~/setpoint', 10)
        self._filtered_wrench_pub = self.create_publisher(WrenchStamped, '~/filtered_wrench', 10)
        self._tcp_pub = self.create_publisher(PoseStamped, '~/tcp_pose', 10)
        self._measured_pub = self.create_publisher(WrenchStamped, '~/measured_wrench', 10)
        # the loop's two inputs serialized (raw): the simulator's layout is read directly
        # (message_layouts), any other message by rclpy
        self.create_subscription(JointState, 'joint_states',
                                 self._guarded('joint_states', self._on_joint_state), sensor_qos, raw=True)
        self.create_subscription(WrenchStamped, 'ft_sensor/wrench',
                                 self._guarded('ft_sensor/wrench', self._on_wrench), sensor_qos, raw=True)
        self.create_subscription(PoseStamped, 'goal_pose', self._guarded('goal_pose', self._on_goal_pose), 10)
        self.create_subscription(WrenchStamped, 'goal_wrench',
                                 self._guarded('goal_wrench', self._on_goal_wrench), 10)

        # the loop's messages by their fixed layouts (message_layouts: rclpy's bytes, a sixth of
        # its cost); joint_states in the model's joint order, as the simulator publishes it
        self._layout_torques = message_layouts.float64_array(self._robot.n)
        self._layout_joints = message_layouts.joint_state(self._robot.joint_names)
        self._layout_ft = message_layouts.wrench_stamped(SENSOR_FRAME)
        self._joint_slots = tuple(self._layout_joints.slices[name] for name in ('stamp', 'position', 'velocity'))
        self._ft_wrench = self._layout_ft.slices['wrench']
        pose, wrench = message_layouts.pose_stamped(BASE_FRAME), message_layouts.wrench_stamped(COMPLIANT_FRAME)
        self._inspection = [
            (Listened(publisher), publisher, layout, numbers, attribute)
            for publisher, layout, numbers, attribute in (
                (self._filtered_pose_pub, pose, _pose_numbers, 'filtered_goal'),
                (self._setpoint_pub, pose, _pose_numbers, 'setpoint'),
                (self._tcp_pub, pose, _pose_numbers, 'tcp_pose'),
                (self._filtered_wrench_pub, wrench, _wrench_numbers, 'filtered_wrench'),
                (self._measured_pub, wrench, _wrench_numbers, 'measured_wrench_compliant'))]
        self.get_logger().info(
            'controller ready: '
            + (f'task_twists={list(config.task_twists)}, ' if config.task_twists
               else f'selection_vector={list(config.selection_vector)}, ')
            + f'compliant_frame={list(config.compliant_frame)} ({config.compliant_frame_reference})')

    def _guarded(self, topic, callback):
        """``callback`` with any exception logged instead of raised: an exception escaping a
        subscription callback stops the executor, and with it every node it spins (the simulator
        too, when all run in one process), e.g. a queued message delivered to a controller being
        destroyed (its publisher gone)."""
        def guarded(msg):
            try:
                callback(msg)
            except Exception as error:  # noqa: BLE001 - nothing may escape a callback
                self._log.error(f'{topic} callback failed: {error!r}', key=f'{topic} callback', period=2.0)
        return guarded

    # --- parameters -------------------------------------------------------------------------
    def _value(self, name):
        parameter = self.get_parameter_or(name, Parameter(name, Parameter.Type.NOT_SET))
        value = parameter.value
        if value is None:  # declared by type only (empty default)
            return []
        return list(value) if isinstance(value, (list, tuple)) or hasattr(value, 'tolist') else value

    def _on_set_parameters(self, parameters):
        changes = {}
        for parameter in parameters:
            if parameter.name not in _PARAMETERS:
                continue  # use_sim_time and friends: rclpy handles them
            value = parameter.value
            changes[parameter.name] = list(value) if hasattr(value, '__len__') and not isinstance(
                value, str) else value
        if not changes:
            return SetParametersResult(successful=True)
        try:
            self._check_bounds(changes)
            self._core.configure(changes)
        except ValueError as error:
            self.get_logger().warning(f'parameter change refused: {error}')
            return SetParametersResult(successful=False, reason=str(error))
        except Exception as error:  # noqa: BLE001 - refused, not raised into the parameter service
            self.get_logger().error(f'parameter change refused: {error!r}')
            return SetParametersResult(successful=False, reason=f'{sorted(changes)}: {error!r}')
        self.get_logger().info(f'parameters changed: {sorted(changes)}')
        return SetParametersResult(successful=True)

    def _check_bounds(self, values):
        """ValueError for well-formed values beyond what this arm can mean (malformed ones are the
        core's to refuse): the upper bounds above, a compliant frame beyond the arm's reach or
        turned by more than a turn, a joint_stiffness too low for q_bar."""
        def finite(name, length):
            value = values.get(name)
            if value is None or isinstance(value, str):
                return None
            try:
                vector = np.asarray(value, dtype=float).reshape(-1)
            except (TypeError, ValueError):
                return None
            return vector if vector.size == length and np.all(np.isfinite(vector)) else None

        k = finite('stiffness', 6)
        if k is not None and (np.any(k[:3] > MAX_STIFFNESS[0]) or np.any(k[3:] > MAX_STIFFNESS[1])):
            raise ValueError(f'stiffness must be <= {MAX_STIFFNESS[0]:g} N/m (translation) and <= '
                             f'{MAX_STIFFNESS[1]:g} Nm/rad (rotation), the LBR\'s own Cartesian impedance '
                             f'limits, got {k.tolist()}')
        for name, high, unit in (('force_kp', MAX_FORCE_KP, ''), ('force_ki', MAX_FORCE_KI, ' 1/s')):
            gains = finite(name, 6)
            if gains is not None and np.any(gains > high):
                raise ValueError(f'{name} must be <= {high:g}{unit} on every axis, got {gains.tolist()}')
        frame = finite('compliant_frame', 6)
        if frame is not None:
            distance = math.hypot(*frame[:3])
            if distance > self._reach:
                reference = values.get('compliant_frame_reference', self._core.config.compliant_frame_reference)
                origin = BASE_FRAME if reference == 'base' else 'the TCP where the task starts'
                raise ValueError(f'compliant_frame origin {frame[:3].tolist()} is {distance:g} m from '
                                 f"{origin}, beyond the arm's reach ({self._reach:.4g} m)")
            if np.any(np.abs(frame[3:]) > 2.0 * math.pi):
                raise ValueError(f'compliant_frame angles must be within +-2 pi rad, got {frame[3:].tolist()}')
        stiffness = finite('joint_stiffness', 7)
        if stiffness is not None and np.all(stiffness > 0.0):        # (<= 0: the core says so)
            if joint_stiffness_problem(stiffness):
                raise ValueError(joint_stiffness_problem(stiffness))   # the simulator's range too
            dg_dq = pin.computeGeneralizedGravityDerivatives(self._robot.model, self._gravity_data,
                                                             np.array(self._core.q_bar, dtype=float))
            with np.errstate(over='ignore', invalid='ignore'):
                scaled = dg_dq / stiffness[:, None]
            gain = float(np.linalg.norm(scaled, 2)) if np.all(np.isfinite(scaled)) else math.inf
            if not gain < MAX_CONTRACTION_GAIN:
                raise ValueError(f'joint_stiffness {stiffness.tolist()} too low for q_bar = theta - '
                                 f'K^-1 g(q_bar) (Sec. II-B): the contraction gain |K^-1 dg/dq| is {gain:.3g} '
                                 f'here, it must stay below {MAX_CONTRACTION_GAIN:g}')

    # --- inputs -----------------------------------------------------------------------------
    def _read(self, msg, layout, what):
        """``layout.read`` of a raw input; bytes that are no readable message refused, said why."""
        values, message = layout.read(msg)
        if values is None and message is None:
            self._log.warning(f'{what} refused: not a readable {layout.message_type.__name__} (malformed CDR)',
                              key=f'{what} malformed', period=2.0)
        return values, message

    def _on_wrench(self, msg):
        values, msg = self._read(msg, self._layout_ft, 'measured wrench')
        if values is not None:                   # the sensor's frame (the layout's constant)
            wrench = values[self._ft_wrench]
        elif msg is None:
            return
        elif msg.header.frame_id != SENSOR_FRAME:
            self._log.warning(
                f"measured wrench in frame '{msg.header.frame_id}' refused: expected '{SENSOR_FRAME}'",
                key='wrench frame', period=2.0)
            return
        else:
            wrench = wrench_values(msg)
        if not all(math.isfinite(v) for v in wrench):
            self._log.warning('measured wrench with NaN/Inf refused', key='wrench non-finite', period=2.0)
            return
        beyond = _beyond_ft_range(wrench)
        if beyond:
            self._log.warning(f'measured wrench refused: {beyond}', key='wrench range', period=2.0)
            return
        # receipt time on the control loop's time base: the latest joint state's time (free,
        # and immune to a sensor driver stamping on another clock); the node clock before that
        received = self._state_time if self._state_time is not None else self._now()
        # (checked: six finite floats within the sensor's range, a finite time)
        self._core.set_measured_wrench(np.array(wrench, dtype=float), float(received), checked=True)
        self._ft_seen = True

    def _goal_frame(self, msg, kind):
        if not msg.header.frame_id:     # an empty message: a goal at the base origin / no force
            self._log.warning(
                f"{kind} without frame_id refused: a goal names its frame, '{BASE_FRAME}' or "
                f"'{COMPLIANT_FRAME}'; the last valid goal stays", key=f'{kind} frame', period=1.0)
            return None
        frame = _GOAL_FRAMES.get(msg.header.frame_id)
        if frame is None:
            self._log.warning(
                f"{kind} in unknown frame '{msg.header.frame_id}' refused: use '{BASE_FRAME}' or "
                f"'{COMPLIANT_FRAME}'; the last valid goal stays", key=f'{kind} frame', period=1.0)
        return frame

    def _on_goal_pose(self, msg):
        frame = self._goal_frame(msg, 'goal_pose')
        if frame is None:
            return
        position = pose_values(msg)[0]
        if all(math.isfinite(v) for v in position):      # NaN/Inf: the core says so below
            p = np.array(position)
            if frame == 'compliant':
                task = self._core.kinestatic_filter
                with np.errstate(over='ignore', invalid='ignore'):    # 1e308 in Σ_c: inf, refused below
                    p = np.asarray(task.compliant_position) + np.asarray(task.compliant_rotation) @ p
            distance = math.hypot(*p)
            if not distance <= self._reach:
                self._log.warning(
                    f'goal_pose refused: position {list(position)} is {distance:g} m from {BASE_FRAME}, '
                    f"beyond the arm's reach ({self._reach:.4g} m); the last valid goal stays",
                    key='goal_pose reach', period=1.0)
                return
        try:
            stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            self._core.set_goal_pose(*pose_values(msg), frame, stamp=stamp if stamp > 0.0 else None)
        except ValueError as error:
            self._log.warning(f'goal_pose refused: {error}; the last valid goal stays',
                              key='goal_pose refused', period=1.0)

    def _on_goal_wrench(self, msg):
        frame = self._goal_frame(msg, 'goal_wrench')
        if frame is None:
            return
        wrench = wrench_values(msg)
        beyond = _beyond_ft_range(wrench) if all(math.isfinite(v) for v in wrench) else ''
        if beyond:
            self._log.warning(f'goal_wrench refused: {beyond} (a goal the sensor cannot measure '
                              'cannot be reached); the last valid goal stays', key='goal_wrench range', period=1.0)
            return
        try:
            self._core.set_goal_wrench(wrench_values(msg), frame)
        except ValueError as error:
            self._log.warning(f'goal_wrench refused: {error}; the last valid goal stays',
                              key='goal_wrench refused', period=1.0)

    def _now(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def _resolve_joint_order(self, msg):
        names = list(msg.name)
        try:
            return np.array([names.index(name) for name in self._robot.joint_names])
        except ValueError:
            return None

    def _implausible_joint_state(self, theta, theta_dot):
        names = self._robot.joint_names
        for i in range(len(theta)):
            if abs(theta[i]) > JOINT_POSITION_RANGE:
                return (f'joint_states with {names[i]} at {theta[i]:g} rad refused: outside the range of '
                        f'this arm\'s joints (+-{JOINT_POSITION_RANGE:.4g} rad, one turn)')
            if abs(theta_dot[i]) > JOINT_SPEED_RANGE:
                return (f'joint_states with {names[i]} at {theta_dot[i]:g} rad/s refused: beyond any speed '
                        f'of this arm\'s joints ({JOINT_SPEED_RANGE:g} rad/s)')
        return 'joint_states refused'

    def _on_joint_state(self, msg):
        """One control period per joint state (the simulator's lock-step relies on it)."""
        values, msg = self._read(msg, self._layout_joints, 'joint_states')
        if values is not None:                # the model's joints in its order (the layout's names)
            stamp, position, velocity = self._joint_slots
            theta, theta_dot = np.array(values[position]), np.array(values[velocity])
            sec, nanosec = values[stamp]
        elif msg is None:
            return
        else:
            joints = self._joints_of(msg)
            if joints is None:
                return
            theta, theta_dot = joints
            sec, nanosec = msg.header.stamp.sec, msg.header.stamp.nanosec
        self._control(theta, theta_dot, sec, nanosec)

    def _joints_of(self, msg):
        """(θ, θ̇) of a JointState in the model's joint order, or None (refused, said why)."""
        n = len(msg.position)
        if n != 7 or len(msg.velocity) != 7:
            self._log.warning(
                f'joint_states with {n} positions and {len(msg.velocity)} velocities refused: expected 7 each',
                key='joint_states length', period=2.0)
            return None
        names = msg.name
        if self._joint_index is None or names != self._joint_names:
            # the order is re-resolved whenever the names differ from the last message's (any of
            # them: a JointState may list the joints in another order each time)
            index = self._resolve_joint_order(msg) if len(names) == 7 else np.arange(7)
            if index is None:
                self._log.warning(f'joint_states names {list(names)} do not match '
                                  f'{self._robot.joint_names}', key='joint_states names', period=2.0)
                return None
            self._joint_index, self._joint_names = index, list(names)
            self._joints_in_order = bool(np.array_equal(index, np.arange(7)))
        if self._joints_in_order:             # the model's order: a copy, no reordering
            return np.array(msg.position, dtype=float), np.array(msg.velocity, dtype=float)
        return (np.asarray(msg.position, dtype=float)[self._joint_index],
                np.asarray(msg.velocity, dtype=float)[self._joint_index])

    def _control(self, theta, theta_dot, sec, nanosec):
        """The control period of an accepted joint state (θ, θ̇ in the model's order)."""
        # one comparison per array on the hot path (NaN fails it too); the reason when it fails
        if not ((np.abs(theta) <= JOINT_POSITION_RANGE).all() and (np.abs(theta_dot) <= JOINT_SPEED_RANGE).all()):
            if not (np.isfinite(theta).all() and np.isfinite(theta_dot).all()):
                self._log.warning('joint_states with NaN/Inf refused', key='joint_states non-finite', period=2.0)
            else:
                self._log.warning(self._implausible_joint_state(theta, theta_dot), key='joint_states range',
                                  period=2.0)
            return
        time = sec + nanosec * 1e-9
        if time == 0.0:
            time = self._now()
        self._state_time = time
        tau = self._core.step(theta, theta_dot, time, checked=True)   # checked above
        self._published_torques = tau
        self._torque_pub.publish(self._layout_torques.encode(tau.tolist()))
        if self._core.ft_stale or self._ft_frozen.active:
            if self._first_state_time is None:
                self._first_state_time = time
            frozen = self._core.ft_stale and (self._ft_seen or time - self._first_state_time > FT_START_GRACE)
            self._ft_frozen.update(frozen, time, self._ft_frozen_text, self._ft_resumed_text)
        if self._core.goal_out_of_reach:
            self._warn_out_of_reach(time)
        self._publish_inspection((sec, nanosec))

    def _ft_frozen_text(self):
        return (f'no F/T data on ft_sensor/wrench for more than ft_timeout '
                f'({self._core.config.ft_timeout:g} s): force loop frozen (its output held) until it comes')

    @staticmethod
    def _ft_resumed_text(duration):
        return f'F/T data again on ft_sensor/wrench: force loop resumed after {duration:.2f} s frozen'

    def _warn_out_of_reach(self, time):
        """Throttled (2 s of control time, then the log's own throttle): the goal is out of reach."""
        if self._reach_warned_at is not None and 0.0 <= time - self._reach_warned_at < _REACH_WARNING_PERIOD:
            return
        self._reach_warned_at = time
        goal = self._core.goal_position
        tcp = self._core.tcp_position
        goal_text = 'the start pose' if goal is None else f'({goal[0]:.4g}, {goal[1]:.4g}, {goal[2]:.4g}) m'
        distance = math.nan if goal is None else float(np.linalg.norm(goal - tcp))
        self._log.warning(
            f'goal_pose {goal_text} in {BASE_FRAME} is out of reach: the TCP stopped at '
            f'({tcp[0]:.4g}, {tcp[1]:.4g}, {tcp[2]:.4g}) m, {distance:.3f} m from it (workspace or joint '
            f'limits); the setpoint is held near the TCP until a new goal', key='goal_pose out of reach',
            period=_REACH_WARNING_PERIOD)

    # --- outputs ----------------------------------------------------------------------------
    def _publish_inspection(self, stamp):
        """The inspection topics, each only while somebody listens (asked every 100 periods), by
        their layouts; ``stamp``: (sec, nanosec) of the joint state."""
        core = self._core
        for listened, publisher, layout, numbers, attribute in self._inspection:
            if listened():
                publisher.publish(layout.encode(stamp, numbers(getattr(core, attribute))))


def main(args=None):
    """Entry point ``ros2 run lwr_hybrid_control controller``; returns the exit code (0 after
    Ctrl-C / SIGTERM, 1 when a parameter is refused at start-up)."""
    import argparse
    from rclpy.utilities import remove_ros_args
    parser = argparse.ArgumentParser(prog='controller', description='unified impedance and hybrid '
                                     'force-position controller node')
    parser.add_argument('--executor', choices=spinning.EXECUTORS, default='events',
                        help='rclpy executor (default: events)')
    argv = args if args is not None else sys.argv
    options = parser.parse_args(remove_ros_args(argv)[1:])
    return spinning.run(ControllerNode, args=argv, executor=options.executor, name='controller',
                        startup_errors=(ValueError, KeyError, FileNotFoundError, ParameterException))


if __name__ == '__main__':
    sys.exit(main())
