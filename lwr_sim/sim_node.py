"""Node ``lwr_sim`` (executable ``sim``): the MuJoCo plant of :mod:`lwr_sim.physics` on ROS 2.

Thin by design: the physics lives in :class:`lwr_sim.physics.LwrPhysics`.

Interface (relative names, so a namespace moves everything; ``~`` = ``lwr_sim/``):
  publishes   joint_states        sensor_msgs/JointState      motor side theta, theta_dot (link
                                                               units), effort = tau_J (Eq. 3)
              ft_sensor/wrench    geometry_msgs/WrenchStamped wrist F/T, frame lwr_ft_sensor,
                                                               project sign (docs/DESIGN.md)
              ~/link_state        sensor_msgs/JointState      link truth q, q_dot (evaluation only)
              ~/tcp_pose          geometry_msgs/PoseStamped   lwr_tcp truth in lwr_base_link
              /clock              rosgraph_msgs/Clock         simulated time, every
                                                               ``clock_period`` (default 10 ms)
              ~/real_time_factor  std_msgs/Float64            achieved sim/wall rate, ~1 Hz
  services    ~/tare_ft           std_srvs/Trigger            the F/T driver's tare: the reading now
                                                               becomes zero (docs/sensing.md)
  subscribes  motor_torques       std_msgs/Float64MultiArray  tau_m, 7 values, Nm; held until the
                                                               next one, clipped to the limits
              disturbance         geometry_msgs/WrenchStamped external wrench on the tool at the
                                                               TCP; all zeros clear it
All stamps are simulated time (steps * control_period, exact integer nanoseconds).
joint_states and ft_sensor/wrench carry what the robot's sensors report (lwr_sim.sensors: noise,
bias, resolution, differentiated velocities, ``measurement_delay`` periods late; the truth with
``ideal_sensors``); ~/link_state and ~/tcp_pose are the truth.

Stepping:
  * real time (``lockstep: false``): a wall-clock timer paces the control periods (scaled by
    ``real_time_factor``; :class:`lwr_sim.pacing.RealTimeSchedule` says which periods are due,
    robust to the timer's latency), simulating at most ``_MAX_CATCH_UP`` periods per tick and
    skipping ahead beyond (a period missed is dropped, not run open loop). No valid
    motor_torques for ``command_timeout`` (wall time) engages the brakes, as the real LWR does on a
    communication loss; they are also engaged until the first command. The next valid command
    releases them.
  * lock-step (``lockstep: true``, deterministic, as fast as the controller answers): state k is
    published; each valid motor_torques message then advances exactly one control period (inside
    the callback) and state k+1 is published. While no command comes, a wall-time timer
    re-publishes the current state every ``republish_period`` so that a late or restarted
    controller picks up. There is no command timeout and no braking in lock-step: the simulator
    simply waits.

Disturbance frames: ``lwr_base_link`` = world axes, about the TCP; ``lwr_tcp`` = TCP axes about the
TCP; ``lwr_ft_sensor`` = sensor axes about the sensor origin (DESIGN.md: about the frame's origin;
moved to the TCP here). Tool-frame wrenches are turned into world axes once, when received.
Rejected messages (wrong length, NaN/Inf, empty, unknown frame) leave the previous command or
disturbance in force and log a throttled warning that names the reason.
"""
import math
import time

import numpy as np
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException, ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import Trigger

from lwr_hybrid_control import message_layouts, resources, spinning
from lwr_hybrid_control.parameters import coerce_all, coerce_overrides
from lwr_hybrid_control.throttle import Episode, Listened, ThrottledLog
from lwr_hybrid_control.messages import wrench_values
from lwr_hybrid_control.scene_views import SceneViews
from lwr_sim.pacing import RealTimeSchedule
from lwr_sim.physics import (DISTURBANCE_POINTS, JOINT_NAMES, N_JOINTS, LwrPhysics, SimConfig,
                             disturbance_beyond_range)

NODE_NAME = 'lwr_sim'
BASE_FRAME = 'lwr_base_link'
SENSOR_FRAME = 'lwr_ft_sensor'
TCP_FRAME = 'lwr_tcp'
_DISTURBANCE_FRAMES = (BASE_FRAME, TCP_FRAME, SENSOR_FRAME)
# real time: periods simulated in one timer tick at most (lwr_sim.pacing). 1: after a missed
# period the simulator skips ahead so that the controller answers every period; it falls behind the
# wall clock (the published real-time factor shows it) instead of running open loop on a held
# torque for up to 20 ms, which threw the tool off the plate with 280-2300 N spikes on a loaded
# machine.
_MAX_CATCH_UP = 1
_WARN_PERIOD = 1.0          # s, throttle of repeated warnings
# real time: an achieved rate below this fraction of the requested one for two rate reports (2 s)
# is reported once (and again when it is back); a period skipped now and then is not (debug)
RATE_SHORTFALL = 0.9
# A live change of joint_stiffness, joint_damping or tool_mass is refused if it would make the
# integration unstable (the joint-7 mode with the light tool reaches the limit at K_7 ~ 1.1e4 Nm/rad
# with implicitfast at 0.25 ms, ~2.0e4 with RK4; implicitfast takes any damping, RK4 refused D_7 > ~3
# Nms/rad; beyond, the state turns non-finite within a few periods and the simulator stops for good). Test: one integration step, linearised at the current state by
# central differences, with the new values and a time step STABILITY_TIMESTEP_MARGIN times the
# real one, must not grow a perturbation more than STABILITY_GROWTH_LIMIT-fold. Physical motion
# grows far slower (an arm sagging under gravity with the motor torque held: 1.00002 per step).
STABILITY_TIMESTEP_MARGIN = 1.15
STABILITY_GROWTH_LIMIT = 1.01
# Where a plate and a tool's centre of mass can be: the plate within 10 m of the robot, turned by at
# most a turn per axis; the centre of mass of the tool within 1 m of the wrist sensor (the URDF
# tool's is 0.08 m below it). Beyond, a value is a mistake (1e300: the compensated F/T reading
# is 1e300 Nm, which the controller must refuse).
SURFACE_RANGE = 10.0                        # m
TOOL_COM_RANGE = 1.0                        # m

_D, _DA, _B, _I = (ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_DOUBLE_ARRAY,
                   ParameterType.PARAMETER_BOOL, ParameterType.PARAMETER_INTEGER)
_S = ParameterType.PARAMETER_STRING
# name -> (type, description, range or None, live?)
_PARAMETERS = {
    'lockstep': (_B, 'true: advance one control period per motor_torques message (deterministic); '
                     'false: real time (read at start-up)', None, False),
    'real_time_factor': (_D, 'real-time mode: simulated time / wall time', (0.01, 100.0), True),
    'control_period': (_D, 'control period, s (read at start-up)', (1e-4, 0.1), False),
    'integrator': (_S, "'implicitfast' (semi-implicit Euler, velocity forces implicit, one model "
                       "evaluation per sub-step) or 'rk4' (four) (read at start-up; docs/integration.md)",
                   None, False),
    'physics_substeps': (_I, 'integration sub-steps per control period (read at start-up)', (1, 1000), False),
    'command_timeout': (_D, 'real time: no motor_torques for this long (wall time, s) engages the '
                            'brakes', (1e-3, 60.0), True),
    'republish_period': (_D, 'lock-step: re-publish the state while waiting, s wall time '
                             '(read at start-up)', (1e-3, 60.0), False),
    'joint_stiffness': (_DA, 'joint stiffness K (Eq. 3), 7 values in [1e3, 1e5] Nm/rad (an LWR4 joint); '
                        'the controller must be given the same', None, True),
    'joint_damping': (_DA, 'joint damping D (Eq. 3), 7 values, Nms/rad', None, True),
    'rotor_inertia': (_DA, 'reflected rotor inertia B (Eq. 2), 7 values, kg m^2 (read at start-up)',
                      None, False),
    'motor_viscous_friction': (_DA, 'motor viscous friction, 7 values, Nms/rad (read at start-up)',
                               None, False),
    'motor_coulomb_friction': (_DA, 'motor Coulomb friction, 7 values, Nm (read at start-up)',
                               None, False),
    'brake_stiffness': (_DA, 'brake PD stiffness on the rotors, 7 values, Nm/rad (read at start-up)',
                        None, False),
    'brake_damping': (_DA, 'brake PD damping, 7 values, Nms/rad (read at start-up)', None, False),
    'brake_torque_factor': (_D, 'brake torque bound / motor torque limit (read at start-up)',
                            (1.0, 100.0), False),
    'tool_mass': (_D, 'mass of the tool below the F/T sensor, kg', (0.0, 20.0), True),
    'tool_compensation': (_B, 'subtract the configured tool weight from the F/T reading', None, True),
    'tool_compensation_mass': (_D, 'tool mass for the compensation, kg', (0.0, 20.0), True),
    'tool_compensation_com': (_DA, 'tool centre of mass for the compensation, 3 values, m, in '
                                   'lwr_ft_sensor', None, True),
    'surface_enabled': (_B, 'contact plate present', None, True),
    'surface_pose': (_DA, 'contact face centre in lwr_base_link: x y z [m] roll pitch yaw [rad]; '
                          'normal = +z of that frame', None, True),
    'surface_size': (_DA, 'plate size x y thickness, m (read at start-up)', None, False),
    'surface_friction': (_D, 'Coulomb friction ball/plate (read at start-up)', (0.0, 5.0), False),
    'contact_solref': (_DA, 'MuJoCo contact solref: time constant s, damping ratio (read at '
                            'start-up)', None, False),
    'contact_solimp': (_DA, 'MuJoCo contact solimp, 5 values (read at start-up)', None, False),
    'initial_joint_positions': (_DA, 'initial link configuration q0, 7 values, rad (read at '
                                     'start-up)', None, False),
    'initial_tcp_pose': (_DA, 'if not empty: q0 from an IK of this lwr_tcp pose in lwr_base_link, '
                              'x y z roll pitch yaw (read at start-up)', None, False),
    'tool': (_S, "tool below the F/T sensor: 'ball' or 'peg' (tip face at lwr_tcp) (read at start-up)",
             None, False),
    'peg_radius': (_D, 'half the side of the square peg, m (read at start-up)', (0.002, 0.05), False),
    'peg_length': (_D, 'length of the peg from its tip face, m (read at start-up)', (0.01, 0.5), False),
    'hole_enabled': (_B, 'hole fixture present', None, True),
    'hole_pose': (_DA, 'centre of the hole entry in lwr_base_link: x y z [m] roll pitch yaw [rad]; '
                       'hole axis = +z of that frame, out of the hole', None, True),
    'hole_clearance': (_D, 'clearance per side between peg and hole, m (read at start-up)', (0.0, 0.01),
                       False),
    'hole_depth': (_D, 'depth of the hole, m (read at start-up)', (0.005, 0.3), False),
    'hole_chamfer': (_D, 'width of the 45 deg entry chamfer, m (read at start-up)', (0.0, 0.05), False),
    'hole_friction': (_D, 'Coulomb friction tool/hole (read at start-up)', (0.0, 5.0), False),
}
_PARAMETERS['disturbance_point'] = (
    _S, "where a disturbance in lwr_base_link acts: 'tcp' (on the tool, below the F/T sensor: the "
        "sensor reads it with the contact) or 'flange' (on the wrist, above the sensor: a push on "
        "the robot, Sec. V-C)", None, True)
_PARAMETERS['clock_period'] = (
    _D, '/clock: simulated time between messages, s, rounded to whole control periods; 0 = every '
        'control period', (0.0, 1.0), True)
_PARAMETERS['foxglove'] = (
    _B, 'serve the 3D scene live over Foxglove\'s WebSocket protocol (docs/view.md; needs the '
        'foxglove-sdk package; read at start-up)', None, False)
_PARAMETERS['foxglove_host'] = (_S, 'live view: address to serve on (read at start-up)', None, False)
_PARAMETERS['foxglove_port'] = (_I, 'live view: TCP port, 0 = any free one (read at start-up)', (0, 65535), False)
_PARAMETERS['view_rate'] = (_D, 'live view: updates per second of wall time (read at start-up)', (1.0, 100.0), False)
_PARAMETERS['ros_scene'] = (_B, 'publish the 3D scene as ROS topics for RViz at view_rate: robot_description, '
                                '/tf_static, /tf (where tf2_msgs is importable), scene/markers (docs/view.md)',
                            None, True)
# what the sensors report (lwr_sim.sensors, docs/sensing.md); all read at start-up
_PARAMETERS.update({
    'ideal_sensors': (_B, 'true: publish the exact truth, undelayed (tests that need exact values); '
                          'false: the sensor model (read at start-up)', None, False),
    'sensor_seed': (_I, 'seed of every noise source of the sensor model: the same seed gives '
                        'bit-identical runs (read at start-up)', (0, 2 ** 31 - 1), False),
    'measurement_delay': (_I, 'control periods from measurement to the published joint_states / '
                              'ft_sensor/wrench (read at start-up)', (0, 100), False),
    'ft_noise_std': (_DA, 'F/T white noise, standard deviation per axis, 3 x N, 3 x Nm (read at '
                          'start-up)', None, False),
    'ft_resolution': (_DA, 'F/T resolution (count size) per axis, 3 x N, 3 x Nm; 0 = none (read at '
                           'start-up)', None, False),
    'ft_bias': (_DA, 'F/T offset at start-up per axis, 3 x N, 3 x Nm (read at start-up)', None, False),
    'ft_bias_drift': (_DA, 'F/T offset drift, random walk per axis, 3 x N/sqrt(s), 3 x Nm/sqrt(s) '
                           '(read at start-up)', None, False),
    'ft_filter_cutoff': (_D, "F/T sensor's internal first-order low-pass, Hz; 0 = none (read at "
                             'start-up)', (0.0, 1e5), False),
    'ft_tare_at_start': (_B, 'tare the F/T sensor at start-up, as its driver does (read at start-up)',
                         None, False),
    'encoder_resolution': (_DA, 'motor position resolution, 7 values, rad (link side); 0 = none (read '
                                'at start-up)', None, False),
    'joint_torque_noise_std': (_DA, 'joint torque sensor white noise, standard deviation, 7 values, Nm '
                                    '(read at start-up)', None, False),
})
_NODE_ONLY = {'clock_period', 'lockstep', 'real_time_factor', 'command_timeout', 'republish_period',
              'disturbance_point', 'foxglove', 'foxglove_host', 'foxglove_port', 'view_rate',
              'ros_scene'}
_DECLARED_TYPES = {name: spec[0] for name, spec in _PARAMETERS.items()}
_TYPE_OF = {_D: Parameter.Type.DOUBLE, _DA: Parameter.Type.DOUBLE_ARRAY, _B: Parameter.Type.BOOL,
            _I: Parameter.Type.INTEGER, _S: Parameter.Type.STRING}


def _descriptor(name):
    kind, description, bounds, live = _PARAMETERS[name]
    descriptor = ParameterDescriptor(name=name, type=kind, description=description)
    if bounds is not None and kind == _D:
        descriptor.floating_point_range = [FloatingPointRange(from_value=float(bounds[0]),
                                                              to_value=float(bounds[1]))]
    elif bounds is not None and kind == _I:
        descriptor.integer_range = [IntegerRange(from_value=int(bounds[0]),
                                                 to_value=int(bounds[1]), step=1)]
    return descriptor


class SimNode(Node):
    """The simulator node; ``self.physics`` is the :class:`LwrPhysics` it steps."""

    def __init__(self, node_name=NODE_NAME, *, parameter_overrides=None, **kwargs):
        super().__init__(node_name, parameter_overrides=parameter_overrides, **kwargs)
        self._log = ThrottledLog(self)      # throttled reports, cheap when dropped
        self._shortfall = Episode(self, after=0.5)   # rate reports at 1 Hz: two in a row
        coerce_overrides(self, _DECLARED_TYPES)
        defaults = resources.load_node_parameters('sim.yaml', NODE_NAME)
        missing = sorted(set(_PARAMETERS) - set(defaults))
        if missing:
            raise KeyError(f'config/sim.yaml lacks defaults for {", ".join(missing)}')
        for name in _PARAMETERS:
            default = defaults[name]
            if _PARAMETERS[name][0] == _DA and not default:
                # an empty list has no ROS type of its own: declare typed, then set it
                self.declare_parameter(name, Parameter.Type.DOUBLE_ARRAY, _descriptor(name))
                try:
                    self.get_parameter(name)
                except ParameterUninitializedException:
                    self.set_parameters([Parameter(name, Parameter.Type.DOUBLE_ARRAY, [])])
            elif _PARAMETERS[name][0] == _DA:
                self.declare_parameter(name, [float(v) for v in default], _descriptor(name))
            else:
                if _PARAMETERS[name][0] == _D:
                    default = float(default)
                self.declare_parameter(name, default, _descriptor(name))
        values = {name: self.get_parameter(name).value for name in _PARAMETERS}
        physics_values = {k: v for k, v in values.items() if k not in _NODE_ONLY}
        self.physics = LwrPhysics(SimConfig.from_dict(physics_values))
        self.lockstep = bool(values['lockstep'])
        self._command_timeout = float(values['command_timeout'])
        self._disturbance_point = str(values['disturbance_point'])
        self._period_ns = int(round(self.physics.config.control_period * 1e9))
        self._clock_every = self._clock_decimation(values['clock_period'])

        limits = self.physics.torque_limits     # lock-step: hold still (checked like a command)
        self._torque_limits, self._lower_torque_limits = limits, -limits
        self._command = np.clip(self.physics.gravity_torques(self.physics.q0), -limits, limits)
        self._have_command = False
        self.accepted_commands = 0
        self.rejected_commands = 0
        self.rejected_disturbances = 0
        self._failed = False
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)

        self._make_messages()
        self._pub_joint = self.create_publisher(JointState, 'joint_states', 10)
        self._pub_wrench = self.create_publisher(WrenchStamped, 'ft_sensor/wrench', 10)
        self._pub_link = self.create_publisher(JointState, '~/link_state', 10)
        self._pub_tcp = self.create_publisher(PoseStamped, '~/tcp_pose', 10)
        self._pub_clock = self.create_publisher(ClockMsg, '/clock', 10)
        self._pub_rtf = self.create_publisher(Float64, '~/real_time_factor', 10)
        self._link_listened, self._tcp_listened = Listened(self._pub_link), Listened(self._pub_tcp)
        self.create_subscription(Float64MultiArray, 'motor_torques', self._on_torques, 10, raw=True)
        self.create_subscription(WrenchStamped, 'disturbance', self._on_disturbance, 10)
        self.create_service(Trigger, '~/tare_ft', self._on_tare)

        self.add_pre_set_parameters_callback(self._pre_set)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)

        now = time.monotonic()
        self._rtf_wall, self._rtf_steps = now, 0
        self._last_publish_wall = now
        self._last_command_wall = None
        self._schedule = RealTimeSchedule(self.physics.config.control_period
                                          / float(values['real_time_factor']), _MAX_CATCH_UP)
        self.create_timer(1.0, self._report_rate, clock=self._wall)
        if self.lockstep:
            self._republish_period = float(values['republish_period'])
            self.create_timer(self._republish_period, self._republish, clock=self._wall)
            self.get_logger().info('lock-step: one control period per motor_torques message')
        else:
            self.physics.engage_brakes()
            self.get_logger().info('real time: brakes engaged until the first motor_torques command')
            self._pace_timer = self.create_timer(self._schedule.period, self._pace,
                                                 clock=self._wall)
        self.views = SceneViews(self, values['view_rate'])      # Foxglove, RViz: a timer of their own
        if values['foxglove']:
            self.views.start_foxglove(values['foxglove_host'], values['foxglove_port'])
        self.views.set_ros_scene(bool(values['ros_scene']))
        self.publish_state()

    @property
    def live_view(self):
        """The Foxglove server (lwr_hybrid_control.live_view) or None."""
        return self.views.live_view if getattr(self, 'views', None) is not None else None

    def destroy_node(self):
        if getattr(self, 'views', None) is not None:
            self.views.close()
        return super().destroy_node()

    # ------------------------------------------------------------------ messages
    def _make_messages(self):
        # The loop's messages are written as CDR by their fixed layouts (message_layouts: the same
        # bytes as rclpy's serialization, a sixth of its cost); the joint arrays are filled in place
        self._layout_joint = message_layouts.joint_state(JOINT_NAMES)
        self._layout_link = message_layouts.joint_state(JOINT_NAMES, fields=('position', 'velocity'))
        self._layout_wrench = message_layouts.wrench_stamped(SENSOR_FRAME)
        self._layout_tcp = message_layouts.pose_stamped(BASE_FRAME)
        self._layout_clock = message_layouts.clock()
        self._layout_torques = message_layouts.float64_array(N_JOINTS)
        self._torque_slot = self._layout_torques.slices['data']
        self._joint_arrays = [np.zeros(N_JOINTS) for _ in range(3)]
        self._link_arrays = [np.zeros(N_JOINTS) for _ in range(2)]
        self._msg_rtf = Float64()

    def _clock_decimation(self, clock_period):
        """Control periods per /clock message (>= 1)."""
        return max(1, int(round(float(clock_period) / self.physics.config.control_period)))

    @property
    def sim_time_ns(self):
        """Simulated time in integer nanoseconds (steps * control period)."""
        return self.physics.steps * self._period_ns

    @property
    def command(self):
        """The motor torques in force (copy)."""
        return self._command.copy()

    def publish_state(self):
        """Publish the current state, stamped with the simulated time: /clock, joint_states and
        ft_sensor/wrench every period; the evaluation topics ~/link_state and ~/tcp_pose only while
        somebody subscribes (asked every 100 periods; they cost ~70 us of CPU per period otherwise,
        benchmarks/bench_all.py)."""
        p = self.physics
        steps = p.steps
        stamp = divmod(steps * self._period_ns, 1_000_000_000)     # (sec, nanosec) of every message
        if steps % self._clock_every == 0:
            self._pub_clock.publish(self._layout_clock.encode(stamp))
        # the wrench before the joint state: a controller stepping on joint_states then acts on the
        # F/T reading of the same period, not of the one before
        sensors = p.sensors                    # what the robot measures (lwr_sim.sensors)
        self._pub_wrench.publish(self._layout_wrench.encode(stamp, sensors.wrench.tolist()))
        position, velocity, effort = self._joint_arrays
        sensors.fill_motor_state(position, velocity, effort)
        self._pub_joint.publish(self._layout_joint.encode(stamp, position.tolist(), velocity.tolist(),
                                                          effort.tolist()))
        if self._link_listened():
            position, velocity = self._link_arrays
            p.fill_link_state(position, velocity)
            self._pub_link.publish(self._layout_link.encode(stamp, position.tolist(), velocity.tolist()))
        if self._tcp_listened():
            position, quat = p.tcp_pose()
            self._pub_tcp.publish(self._layout_tcp.encode(stamp, position.tolist() + quat.tolist()))
        self._last_publish_wall = time.monotonic()

    # ------------------------------------------------------------------ stepping
    def _advance(self):
        """One control period with the command in force; False if the physics failed."""
        if self._failed:
            return False
        try:
            self.physics.step(self._command, checked=True)     # _on_torques checked and clipped it
        except (RuntimeError, ValueError) as error:
            self._failed = True
            self.get_logger().error(f'physics stopped: {error}')
            return False
        return True

    def _pace(self):
        try:
            now = time.monotonic()
            behind, skipped = self._schedule.tick(now, self.physics.steps)
            if skipped:     # single skips are normal load; a lasting shortfall: _report_rate
                self._log.debug(
                    f'real time: {skipped + behind} control periods behind the wall clock; '
                    f'skipping {skipped}', key='skip ahead', period=_WARN_PERIOD)
            for _ in range(behind):
                self._check_command_timeout(now)
                if not self._advance():
                    return
                self.publish_state()
        except Exception as error:  # noqa: BLE001 - nothing may escape a callback
            self._log.error(f'pacing failed: {error!r}', key='pace failed', period=_WARN_PERIOD)

    def _check_command_timeout(self, now):
        if self.physics.brakes_engaged:
            return
        if self._last_command_wall is None or now - self._last_command_wall > self._command_timeout:
            self.physics.engage_brakes()
            self.get_logger().warning(
                f'no motor_torques for more than {self._command_timeout:.3f} s: brakes engaged')

    def _republish(self):
        try:
            if time.monotonic() - self._last_publish_wall >= 0.9 * self._republish_period:
                self.publish_state()
        except Exception as error:  # noqa: BLE001
            self._log.error(f're-publish failed: {error!r}',
                            key='republish', period=_WARN_PERIOD)

    def _report_rate(self):
        try:
            now = time.monotonic()
            steps = self.physics.steps
            if now > self._rtf_wall and steps >= self._rtf_steps:
                sim = (steps - self._rtf_steps) * self.physics.config.control_period
                factor = sim / (now - self._rtf_wall)
                self._msg_rtf.data = factor
                self._pub_rtf.publish(self._msg_rtf)
                if not self.lockstep:
                    self._report_shortfall(factor / self._requested_rate(), now)
            self._rtf_wall, self._rtf_steps = now, steps
        except Exception as error:  # noqa: BLE001
            self._log.error(f'rate report failed: {error!r}',
                            key='report_rate', period=_WARN_PERIOD)

    def _requested_rate(self):
        return float(self.get_parameter('real_time_factor').value)

    def _report_shortfall(self, achieved, now):
        """Warn once when the achieved rate stays below RATE_SHORTFALL of the requested one (two
        reports in a row), say when it is back; single skipped periods are at debug level."""
        self._shortfall.update(
            achieved < RATE_SHORTFALL, now,
            lambda: (f'real time: the simulation runs at {achieved:.2f} of the requested rate '
                     f'(real_time_factor {self._requested_rate():g}): this machine cannot keep up, '
                     f'control periods are skipped; ~/real_time_factor tells the rate'),
            lambda duration: (f'real time: back at {achieved:.2f} of the requested rate after '
                              f'{duration:.0f} s'))

    # ------------------------------------------------------------------ subscriptions
    def _reject(self, what, reason):
        self._log.warning(f'{what} rejected: {reason}; the previous one stays in force',
                          key=f'reject {what}', period=_WARN_PERIOD)

    def _on_torques(self, msg):
        try:
            # the serialized message (a raw subscription): the loop's layout read directly, any
            # other (other lengths, a layout dimension) by rclpy; a message object (tests) as it is
            values, msg = self._layout_torques.read(msg)
            if values is not None:
                data = values[self._torque_slot]
            elif msg is None:
                self.rejected_commands += 1
                return self._reject('motor_torques', 'not a readable Float64MultiArray (malformed CDR)')
            else:
                data = msg.data
            if len(data) == 0:
                self.rejected_commands += 1
                return self._reject('motor_torques', 'empty')
            if len(data) != N_JOINTS:
                self.rejected_commands += 1
                return self._reject('motor_torques', f'expected {N_JOINTS} values, got {len(data)}')
            tau = np.array(data, dtype=float)
            if not np.isfinite(tau).all():
                self.rejected_commands += 1
                bad = [i for i, v in enumerate(tau) if not math.isfinite(v)]
                return self._reject('motor_torques', f'NaN/Inf at index {bad}')
            # clipped to the limits (finite values: min then max is np.clip's result)
            np.minimum(tau, self._torque_limits, out=tau)
            np.maximum(tau, self._lower_torque_limits, out=tau)
            self._command = tau
            self._have_command = True
            self.accepted_commands += 1
            if self.lockstep:
                if self._advance():
                    self.publish_state()
                return None
            self._last_command_wall = time.monotonic()
            if self.physics.brakes_engaged and not self._failed:
                self.physics.release_brakes()
                self.get_logger().info('motor_torques received: brakes released')
        except Exception as error:  # noqa: BLE001
            self._log.error(f'motor_torques callback failed: {error!r}',
                            key='on_torques', period=_WARN_PERIOD)
        return None

    def _on_disturbance(self, msg):
        try:
            frame = msg.header.frame_id
            w = np.array(wrench_values(msg), dtype=float)
            if frame not in _DISTURBANCE_FRAMES:
                self.rejected_disturbances += 1
                return self._reject('disturbance', f'unknown frame_id {frame!r} (use one of '
                                                   f'{", ".join(_DISTURBANCE_FRAMES)})')
            if not np.isfinite(w).all():
                self.rejected_disturbances += 1
                return self._reject('disturbance', 'NaN/Inf in the wrench')
            beyond = disturbance_beyond_range(w)
            if beyond:
                self.rejected_disturbances += 1
                return self._reject('disturbance', beyond)
            if not w.any():
                self.physics.set_disturbance(None)
                return None
            try:
                if frame == BASE_FRAME:
                    self.physics.set_disturbance(w, point=self._disturbance_point)
                else:                   # about the TCP: the moment may grow past the range here
                    self.physics.set_disturbance(self._to_world_at_tcp(w, frame))
            except ValueError as error:
                self.rejected_disturbances += 1
                return self._reject('disturbance', str(error))
        except Exception as error:  # noqa: BLE001
            self._log.error(f'disturbance callback failed: {error!r}',
                            key='on_disturbance', period=_WARN_PERIOD)
        return None

    def _on_tare(self, request, response):
        """~/tare_ft: the F/T driver's bias command, the present reading becomes zero."""
        try:
            sensors = self.physics.sensors
            if sensors.ideal:
                response.success = False
                response.message = 'ideal_sensors: the reading has no offset to tare'
                return response
            sensors.tare()
            response.success = True
            response.message = ('F/T tared: offset ' + ', '.join(f'{v:.4g}' for v in sensors.tare_offset)
                                + ' (N, Nm) removed from the reading')
        except Exception as error:  # noqa: BLE001
            response.success = False
            response.message = f'tare failed: {error!r}'
        return response

    def _to_world_at_tcp(self, wrench, frame):
        """A wrench in ``frame`` (about its origin) as world axes about the TCP."""
        if frame == BASE_FRAME:
            return wrench
        p = self.physics
        R = p.sensor_rotation()                      # lwr_tcp has the sensor's orientation
        f, m = R @ wrench[:3], R @ wrench[3:]
        if frame == SENSOR_FRAME:                    # moment about the sensor origin -> TCP
            lever = p.data.site_xpos[p._site_id] - p.tcp_pose()[0]
            m = m + np.cross(lever, f)
        return np.concatenate([f, m])

    # ------------------------------------------------------------------ parameters
    def _pre_set(self, parameters):
        return coerce_all(parameters, _DECLARED_TYPES)

    def _validate(self, parameters):
        changes = {}
        for parameter in parameters:
            name = parameter.name
            if name not in _PARAMETERS:
                continue                                  # e.g. use_sim_time: rclpy's business
            if not _PARAMETERS[name][3]:
                return SetParametersResult(
                    successful=False, reason=f'{name} is read at start-up; restart the node to '
                                             'change it')
            changes[name] = parameter.value
        physics_changes = {k: v for k, v in changes.items() if k not in _NODE_ONLY}
        try:
            if physics_changes:
                values = dict(physics_changes)
                for key in ('joint_stiffness', 'joint_damping', 'surface_pose', 'hole_pose',
                            'tool_compensation_com'):
                    if key in values:
                        values[key] = list(values[key])
                self.physics.config.replace(**values)     # validates, changes nothing
                self._check_placement(values)
                stability = {'joint_stiffness', 'joint_damping', 'tool_mass'} & set(values)
                if stability:
                    self._check_stability(values, stability)
            if 'real_time_factor' in changes and not changes['real_time_factor'] > 0:
                raise ValueError('real_time_factor must be > 0')
            if 'command_timeout' in changes and not changes['command_timeout'] > 0:
                raise ValueError('command_timeout must be > 0')
            if changes.get('ros_scene') and self.views.refuse_ros_scene():
                raise ValueError(self.views.refuse_ros_scene())
            if 'disturbance_point' in changes and changes['disturbance_point'] not in DISTURBANCE_POINTS:
                raise ValueError(f"disturbance_point must be one of {', '.join(DISTURBANCE_POINTS)}, "
                                 f"got {changes['disturbance_point']!r}")
        except (ValueError, TypeError) as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    @staticmethod
    def _check_placement(values):
        """ValueError for a plate or a tool centre of mass where none can be (values validated)."""
        for key, what in (('surface_pose', 'the plate'), ('hole_pose', 'the hole fixture')):
            if key not in values:
                continue
            pose = np.asarray(values[key], dtype=float)
            if math.hypot(*pose[:3]) > SURFACE_RANGE:
                raise ValueError(f'{key} {pose.tolist()}: {what} must be within {SURFACE_RANGE:g} m '
                                 'of lwr_base_link')
            if np.any(np.abs(pose[3:]) > 2.0 * math.pi):
                raise ValueError(f'{key} {pose.tolist()}: angles must be within +-2 pi rad')
        if 'tool_compensation_com' in values:
            com = np.asarray(values['tool_compensation_com'], dtype=float)
            if math.hypot(*com) > TOOL_COM_RANGE:
                raise ValueError(f'tool_compensation_com {com.tolist()} must be within {TOOL_COM_RANGE:g} m '
                                 'of the sensor (lwr_ft_sensor)')

    def _check_stability(self, values, names):
        """ValueError if the new joint elasticity / tool mass would make the integration unstable."""
        p = self.physics
        growth = self._integration_growth(values.get('joint_stiffness', p.joint_stiffness),
                                          values.get('joint_damping', p.joint_damping),
                                          float(values.get('tool_mass', p.tool_mass)))
        if not growth <= STABILITY_GROWTH_LIMIT:
            step_ms = p.config.timestep * 1e3
            raise ValueError(
                f'{", ".join(sorted(names))} refused: the simulation would be unstable (one '
                f'{p.config.integrator} step of '
                f'{STABILITY_TIMESTEP_MARGIN:g} x {step_ms:g} ms, linearised here, grows a perturbation '
                f'{growth:.4g}-fold, at most {STABILITY_GROWTH_LIMIT:g} allowed); lower joint_stiffness or '
                'joint_damping, or start with more physics_substeps')

    def _integration_growth(self, stiffness, damping, tool_mass):
        """Growth of one physics step, time step x STABILITY_TIMESTEP_MARGIN, with the given K, D
        and tool mass (LwrPhysics.integration_growth)."""
        return self.physics.integration_growth(stiffness, damping, tool_mass, STABILITY_TIMESTEP_MARGIN)

    def _apply(self, parameters):
        names = {p.name for p in parameters}
        p = self.physics
        try:
            if names & {'surface_enabled', 'surface_pose'}:
                p.set_surface(bool(self.get_parameter('surface_enabled').value),
                              list(self.get_parameter('surface_pose').value))
            if names & {'hole_enabled', 'hole_pose'}:
                p.set_hole(bool(self.get_parameter('hole_enabled').value),
                           list(self.get_parameter('hole_pose').value))
            if 'tool_mass' in names:
                p.set_tool_mass(self.get_parameter('tool_mass').value)
            if names & {'tool_compensation', 'tool_compensation_mass', 'tool_compensation_com'}:
                p.set_tool_compensation(bool(self.get_parameter('tool_compensation').value),
                                        self.get_parameter('tool_compensation_mass').value,
                                        list(self.get_parameter('tool_compensation_com').value))
            if names & {'joint_stiffness', 'joint_damping'}:
                p.set_joint_elasticity(list(self.get_parameter('joint_stiffness').value),
                                       list(self.get_parameter('joint_damping').value))
                if 'joint_stiffness' in names:
                    self.get_logger().warning(
                        f'joint_stiffness is now {p.joint_stiffness.tolist()} Nm/rad: a controller that '
                        f'computes q_bar from it (Sec. II-B) must be given the same joint_stiffness')
            if 'command_timeout' in names:
                self._command_timeout = float(self.get_parameter('command_timeout').value)
            if 'disturbance_point' in names:
                self._disturbance_point = str(self.get_parameter('disturbance_point').value)
            if 'ros_scene' in names:
                self.views.set_ros_scene(bool(self.get_parameter('ros_scene').value))
            if 'clock_period' in names:
                self._clock_every = self._clock_decimation(self.get_parameter('clock_period').value)
            if 'real_time_factor' in names:
                self._schedule.reset(p.config.control_period
                                     / float(self.get_parameter('real_time_factor').value))
                if not self.lockstep:       # the timer follows the schedule's wall period
                    self._pace_timer.timer_period_ns = int(self._schedule.period * 1e9)
                    self._pace_timer.reset()
        except Exception as error:  # noqa: BLE001 - validated before, should not happen
            self.get_logger().error(f'applying parameters failed: {error!r}')


def make_node(context=None, **overrides):
    """A :class:`SimNode` with parameter overrides given as keyword arguments."""
    return SimNode(context=context,
                   parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])


def main(args=None):
    """Entry point ``ros2 run lwr_hybrid_control sim``; returns the exit code (0 after Ctrl-C /
    SIGTERM, 1 when a parameter is refused at start-up)."""
    import argparse
    import sys
    from rclpy.utilities import remove_ros_args
    parser = argparse.ArgumentParser(prog='sim', description='LWR4 MuJoCo simulator node')
    parser.add_argument('--executor', choices=spinning.EXECUTORS, default='events',
                        help='rclpy executor (default: events)')
    argv = args if args is not None else sys.argv
    options = parser.parse_args(remove_ros_args(argv)[1:])
    return spinning.run(SimNode, args=argv, executor=options.executor, name='lwr_sim',
                        startup_errors=(ValueError, KeyError, FileNotFoundError, ParameterException))


if __name__ == '__main__':
    raise SystemExit(main())
