"""The plant: MuJoCo model of the LWR4 with elastic joints (paper Eq. 1-3), wrist F/T sensor, plate.

No ROS in here. The robot comes from the project's single URDF (``resources.urdf_path()``), loaded
through ``mujoco.MjSpec`` with its fixed links kept as bodies; everything the URDF does not say is
added in code:

* per joint i a **rotor** body (child of link i-1, on the axis of joint i, mass 1e-12 kg so the link
  dynamics are unchanged) with a hinge theta_i that carries the reflected motor inertia B_i as
  ``armature``;
* per joint a **fixed tendon** L_i = theta_i - q_i with stiffness K_i, damping D_i and rest length 0.
  MuJoCo applies the tendon force -K L - D dL/dt through the coefficients (+1 on theta, -1 on q), so
  the link receives +tau_J and the rotor -tau_J with tau_J = K (theta - q) + D (theta_dot - q_dot):
  exactly Eq. 1-3 of the paper (link: M qdd + C qd + g = tau_J + tau_ext; rotor:
  B thetadd + tau_J = tau_m - tau_f);
* a **motor** actuator on each theta_i (gear 1, ctrl = tau_m [Nm], limited to the URDF efforts),
  motor friction tau_f = viscous (rotor joint damping) + Coulomb (rotor joint frictionloss);
* a **brake** actuator on each theta_i (stiff PD to the position at engagement, force-bounded), in
  actuator group 1; motors are group 0. Exactly one group is enabled (``opt.disableactuator``);
* the **tool** (``tool``, read at start-up): a ball tip (r = 15 mm) centred at ``lwr_tcp`` plus a
  thin rod, or a square **peg** (``peg_radius`` = half its side, ``peg_length``) whose tip face is
  centred at ``lwr_tcp`` (the TCP of both tools is the URDF's ``lwr_tcp``: one source for the
  simulator and the controller); only the ball or the peg collides;
* **visual geoms** for rendering only (``lwr_sim.render``, the passive viewer): the URDF's
  ``<visual>`` primitives (MuJoCo's URDF import drops them), a ball at each joint and a capsule
  where the URDF's cylinders leave a joint offset bare; no mass, no collision
  (contype/conaffinity 0), geom group ``VISUAL_GROUP``;
* a **wrist F/T sensor**: MuJoCo force + torque sensors on a site at the origin of the
  ``lwr_ft_sensor`` body (the tool body hangs from it); see :meth:`LwrPhysics.sensor_wrench` for the
  sign convention;
* a **hole fixture** (Fig. 1's insertion task, docs/insertion.md) on a mocap body whose origin is
  the centre of the hole's entry, its +z axis the hole axis pointing out of the hole: a square hole
  of half-width ``peg_radius + hole_clearance`` and depth ``hole_depth`` in box walls, a 45 deg
  entry chamfer ``hole_chamfer`` wide (tilted boxes), a floor; placed live like the plate
  (``hole_enabled``, ``hole_pose``); the tool touches each of its boxes through an explicit pair
  with the plate's contact softness;
* a rigid **contact plate** on a mocap body whose origin is the centre of the contact face (face
  normal = body +z). Ball and plate touch only through one explicit contact pair (no other
  collisions exist), see *Contact model* below;
* an external **disturbance** wrench on the tool at the TCP (below the wrist sensor: the sensor
  reads it together with the contact force) or on the flange (above the sensor), see
  :meth:`LwrPhysics.set_disturbance`.

Contact model. MuJoCo's *elliptic* friction cone, so that ``contact_solref``/``contact_solimp``
set the normal softness for every friction coefficient. (With the default pyramidal cone the
regularisation of each pyramid edge is 2 mu^2 (1-d)/d times its inertia: at mu = 0 the contact is
an unregularised hard constraint with zero equilibrium penetration, and sub-micrometre arm
vibration lifts the ball off for single sub-steps: 1 ms drops to 0 N and re-impact spikes to
~25 N during a steady 10 N press. At mu = 0.2 it was still ~50x harder than configured.) A
frictionless plate gets condim 1 (normal only). With friction, the friction rows have their own
reference time constant ``FRICTION_SOLREF`` (0.1 s instead of the normal's 2 ms) and
``IMPRATIO`` 100: MuJoCo's convex contact model pushes a sliding contact apart with an
acceleration that grows with mu * v_slide / timeconst, which at 2 ms exceeded what the
micrometre penetration can hold (the ball hopped: force std ~10 N sliding at 0.05 m/s); the
impedance ratio keeps the creep of a sticking contact below its previous level.

Integration (``integrator``, ``physics_substeps``): MuJoCo's ``implicitfast`` by default with
``control_period / physics_substeps`` as time step (1 ms / 4 = 0.25 ms): semi-implicit Euler
(velocity first, the position from the new velocity) with the velocity-dependent forces implicit
(the joint damping D of Eq. 3 on the 1.7e-4 kg m^2 wrist link, the motor friction, the brakes'
damping). One model evaluation per sub-step (RK4: four) and none wasted: :meth:`LwrPhysics.step`
starts from the evaluation of the published state (its position and velocity stages do not depend
on the motor torque) and ends with one of the new state, whose sensors it publishes. The elastic
modes and the method's errors and stability limit: docs/integration.md (the highest mode, joint 7
with the light tool, 802 Hz, omega h = 1.25: frequency +1.3 %, damping -11 % of its own, stable to
omega h ~ 2; first order elsewhere). The first sub-step holds the mean of the old and the new
torque (the velocity update is the impulse over [t - h/2, t + h/2]). ``integrator: rk4`` is the
previous scheme (4 evaluations per sub-step, one more per period for the sensors).
Deterministic: the same inputs give bit-identical states.
"""
from dataclasses import dataclass, fields, replace
import math

import mujoco
import numpy as np

from lwr_hybrid_control import resources, spatial
from lwr_hybrid_control.joint_elasticity import joint_stiffness_problem
from lwr_sim.sensors import SensorModel, normalized_sensor_fields

N_JOINTS = 7
JOINT_NAMES = tuple(f'lwr_joint_{i}' for i in range(1, N_JOINTS + 1))
BASE_FRAME = 'lwr_base_link'
SENSOR_BODY = 'lwr_ft_sensor'
TCP_BODY = 'lwr_tcp'
ROTOR_MASS = 1e-12          # kg, rotor bodies only carry the armature
GRAVITY = np.array([0.0, 0.0, -9.81])
BALL_RADIUS = 0.015
TCP_OFFSET = 0.135          # lwr_tcp along the sensor z axis (URDF; the model reads it from there)
TOOLS = ('ball', 'peg')
PEG_RADIUS_RANGE = (0.002, 0.05)    # m, half the side of the square peg
PEG_LENGTH_RANGE = (0.01, 0.5)      # m, and at most the sensor-to-TCP distance (URDF)
HOLE_CLEARANCE_RANGE = (0.0, 0.01)  # m, per side
HOLE_DEPTH_RANGE = (0.005, 0.3)     # m
HOLE_CHAMFER_RANGE = (0.0, 0.05)    # m, 45 deg: as wide as it is deep
HOLE_WALL = 0.02                    # m, wall and floor thickness of the hole fixture
_PARKED_Z = -50.0           # where a disabled plate is parked (m)
_MOTOR_GROUP = 0
_BRAKE_GROUP = 1
VISUAL_GROUP = 2            # geom group of the render-only URDF visuals
_NO_SENSORS = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
FLANGE_BODY = 'lwr_flange'
DISTURBANCE_POINTS = ('tcp', 'flange')
# Friction rows of the ball/plate contact (see the module docstring, "Contact model"): their own
# reference time constant [s] and damping ratio, and MuJoCo's frictional/normal impedance ratio.
FRICTION_SOLREF = (0.1, 1.0)
IMPRATIO = 100.0
_LINK_RGBA = ([1.0, 0.55, 0.1, 1.0], [0.75, 0.75, 0.78, 1.0])   # alternating link colours
_JOINT_RGBA = [0.35, 0.35, 0.38, 1.0]


# config value -> MuJoCo integrator (docs/integration.md)
INTEGRATORS = {'implicitfast': mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
               'rk4': mujoco.mjtIntegrator.mjINT_RK4}


_FAR_BEYOND_REACH = 10.0     # m from the base: the LWR reaches ~1.2 m
# Largest disturbance accepted (|force| N, |moment| Nm): a push or a collision with this 16 kg arm
# stays far below (ten times what its joints can hold at the tool); 1e6 N or 1e5 Nm make the
# integration diverge within ~30 periods, which stops the simulator for good.
DISTURBANCE_RANGE = (1000.0, 100.0)


def disturbance_beyond_range(wrench):
    """The reason a finite disturbance ``[f; m]`` is too large (DISTURBANCE_RANGE), or ''."""
    force, moment = math.hypot(*wrench[:3]), math.hypot(*wrench[3:])
    if force <= DISTURBANCE_RANGE[0] and moment <= DISTURBANCE_RANGE[1]:
        return ''
    return (f'|force| {force:g} N, |moment| {moment:g} Nm: beyond {DISTURBANCE_RANGE[0]:g} N or '
            f'{DISTURBANCE_RANGE[1]:g} Nm, no push on this arm is that large')


def _rounded(values):
    """Values for a message: 4 decimals, plain floats (np.round overflows near 1.8e308)."""
    return [round(float(v), 4) for v in np.asarray(values, dtype=float).reshape(-1)]


def _vec(value, length, name):
    return tuple(float(v) for v in spatial.as_finite_vector(value, length, name))


def _positive(vector, name, allow_zero=False):
    arr = np.asarray(vector, dtype=float)
    bad = arr < 0 if allow_zero else arr <= 0
    if np.any(bad):
        need = '>= 0' if allow_zero else '> 0'
        raise ValueError(f'{name} must be {need} everywhere, got {arr.tolist()}')


@dataclass(frozen=True)
class SimConfig:
    """All parameters of the plant (SI units, link-side units for motor quantities).

    Values not published for the LWR4 (joint stiffness, rotor inertia, damping, friction, contact)
    are plausible assumptions; their defaults mirror config/sim.yaml.
    """
    control_period: float = 0.001
    integrator: str = 'implicitfast'
    physics_substeps: int = 4
    joint_stiffness: tuple = (15000.0, 15000.0, 10000.0, 10000.0, 10000.0, 5000.0, 5000.0)
    joint_damping: tuple = (12.0, 12.0, 5.0, 5.0, 3.0, 1.0, 0.2)
    rotor_inertia: tuple = (0.4, 0.4, 0.25, 0.25, 0.15, 0.06, 0.06)
    motor_viscous_friction: tuple = (0.5, 0.5, 0.3, 0.3, 0.2, 0.1, 0.1)
    motor_coulomb_friction: tuple = (0.5, 0.5, 0.3, 0.3, 0.2, 0.1, 0.1)
    brake_stiffness: tuple = (5e5, 5e5, 3e5, 3e5, 3e5, 1.5e5, 1.5e5)
    brake_damping: tuple = (630.0, 630.0, 380.0, 380.0, 300.0, 130.0, 130.0)
    brake_torque_factor: float = 1.5
    tool_mass: float = 0.3
    tool_compensation: bool = True
    tool_compensation_mass: float = 0.3
    tool_compensation_com: tuple = (0.0, 0.0, 0.08)
    surface_enabled: bool = False
    surface_pose: tuple = (-0.4, 0.0, 0.5, 0.0, 0.0, 0.0)
    surface_size: tuple = (0.6, 0.6, 0.02)
    surface_friction: float = 0.2
    contact_solref: tuple = (0.002, 1.0)
    contact_solimp: tuple = (0.95, 0.99, 0.001, 0.5, 2.0)
    initial_joint_positions: tuple = (0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0)
    initial_tcp_pose: tuple = None
    tool: str = 'ball'
    peg_radius: float = 0.01
    peg_length: float = 0.06
    hole_enabled: bool = False
    hole_pose: tuple = (-0.55, 0.0, 0.3, 0.0, 0.0, 0.0)
    hole_clearance: float = 0.0005
    hole_depth: float = 0.03
    hole_chamfer: float = 0.005
    hole_friction: float = 0.0
    # what the sensors report (lwr_sim.sensors, docs/sensing.md); the defaults of config/sim.yaml
    ideal_sensors: bool = False
    sensor_seed: int = 1
    measurement_delay: int = 1
    ft_noise_std: tuple = (0.125, 0.125, 0.125, 0.0027, 0.0027, 0.0027)
    ft_resolution: tuple = (0.125, 0.125, 0.125, 0.0027, 0.0027, 0.0027)
    ft_bias: tuple = (1.5, -0.8, 2.5, 0.03, -0.02, 0.01)
    ft_bias_drift: tuple = (0.002, 0.002, 0.002, 4e-05, 4e-05, 4e-05)
    ft_filter_cutoff: float = 150.0
    ft_tare_at_start: bool = True
    encoder_resolution: tuple = (9.6e-06, 9.6e-06, 9.6e-06, 9.6e-06, 9.6e-06, 9.6e-06, 9.6e-06)
    joint_torque_noise_std: tuple = (0.09, 0.09, 0.05, 0.05, 0.05, 0.02, 0.02)

    def __post_init__(self):
        def put(name, value):
            object.__setattr__(self, name, value)

        period = spatial.as_finite_scalar(self.control_period, 'control_period')
        if period <= 0 or period > 0.1:
            raise ValueError(f'control_period must be in (0, 0.1] s, got {self.control_period}')
        put('control_period', period)
        substeps = self.physics_substeps
        try:
            whole = not isinstance(substeps, bool) and int(substeps) == substeps
        except (TypeError, ValueError, OverflowError):        # NaN, Inf, not a number
            whole = False
        if not whole or not 1 <= int(substeps) <= 1000:
            raise ValueError(f'physics_substeps must be an integer in [1, 1000], got {spatial.short_repr(substeps)}')
        put('physics_substeps', int(substeps))
        if not isinstance(self.integrator, str) or self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {', '.join(INTEGRATORS)}, got "
                             f'{spatial.short_repr(self.integrator)}')
        for name, allow_zero in (('joint_stiffness', False), ('joint_damping', True),
                                 ('rotor_inertia', False), ('motor_viscous_friction', True),
                                 ('motor_coulomb_friction', True), ('brake_stiffness', False),
                                 ('brake_damping', True)):
            vector = _vec(getattr(self, name), N_JOINTS, name)
            _positive(vector, name, allow_zero)
            if name == 'joint_stiffness' and joint_stiffness_problem(vector):
                raise ValueError(joint_stiffness_problem(vector))
            put(name, vector)
        for name in ('brake_torque_factor', 'tool_mass', 'tool_compensation_mass',
                     'surface_friction'):
            put(name, spatial.as_finite_scalar(getattr(self, name), name))
        if self.brake_torque_factor < 1.0:
            raise ValueError('brake_torque_factor must be >= 1 (brakes hold at least the motor '
                             f'torque limits), got {self.brake_torque_factor}')
        if not 0.0 <= self.tool_mass <= 20.0:
            raise ValueError(f'tool_mass must be in [0, 20] kg, got {self.tool_mass}')
        if not 0.0 <= self.tool_compensation_mass <= 20.0:
            raise ValueError('tool_compensation_mass must be in [0, 20] kg, got '
                             f'{self.tool_compensation_mass}')
        if not 0.0 <= self.surface_friction <= 5.0:
            raise ValueError(f'surface_friction must be in [0, 5], got {self.surface_friction}')
        if self.tool not in TOOLS:
            raise ValueError(f"tool must be one of {', '.join(TOOLS)}, got {self.tool!r}")
        for name, (low, high) in (('peg_radius', PEG_RADIUS_RANGE), ('peg_length', PEG_LENGTH_RANGE),
                                  ('hole_clearance', HOLE_CLEARANCE_RANGE),
                                  ('hole_depth', HOLE_DEPTH_RANGE), ('hole_chamfer', HOLE_CHAMFER_RANGE),
                                  ('hole_friction', (0.0, 5.0))):
            value = spatial.as_finite_scalar(getattr(self, name), name)
            if not low <= value <= high:
                raise ValueError(f'{name} must be in [{low:g}, {high:g}], got {value:g}')
            put(name, value)
        if self.hole_chamfer >= self.hole_depth:
            raise ValueError(f'hole_chamfer {self.hole_chamfer:g} m must be less than hole_depth '
                             f'{self.hole_depth:g} m')
        put('hole_pose', _vec(self.hole_pose, 6, 'hole_pose'))
        for name in ('tool_compensation', 'surface_enabled', 'hole_enabled'):
            value = getattr(self, name)
            if not isinstance(value, (bool, np.bool_)):
                raise ValueError(f'{name} must be a bool, got {value!r}')
            put(name, bool(value))
        put('tool_compensation_com', _vec(self.tool_compensation_com, 3, 'tool_compensation_com'))
        put('surface_pose', _vec(self.surface_pose, 6, 'surface_pose'))
        size = _vec(self.surface_size, 3, 'surface_size')
        _positive(size, 'surface_size')
        put('surface_size', size)
        solref = _vec(self.contact_solref, 2, 'contact_solref')
        _positive(solref, 'contact_solref')
        put('contact_solref', solref)
        solimp = _vec(self.contact_solimp, 5, 'contact_solimp')
        if not (0 < solimp[0] <= solimp[1] < 1 and solimp[2] > 0 and 0 < solimp[3] < 1 and solimp[4] >= 1):
            raise ValueError('contact_solimp (dmin, dmax, width, midpoint, power) must satisfy '
                             '0 < dmin <= dmax < 1, width > 0, 0 < midpoint < 1 and power >= 1, got '
                             f'{list(solimp)}')
        put('contact_solimp', solimp)
        if self.initial_tcp_pose is not None and len(self.initial_tcp_pose) == 0:
            put('initial_tcp_pose', None)
        if self.initial_tcp_pose is not None:
            put('initial_tcp_pose', _vec(self.initial_tcp_pose, 6, 'initial_tcp_pose'))
        put('initial_joint_positions',
            _vec(self.initial_joint_positions, N_JOINTS, 'initial_joint_positions'))
        for name, value in normalized_sensor_fields(self.__dict__).items():
            put(name, value)

    @property
    def timestep(self):
        """Physics time step (s) = control_period / physics_substeps."""
        return self.control_period / self.physics_substeps

    @classmethod
    def from_dict(cls, values, ignore_unknown=False):
        """A config from a mapping (e.g. ROS parameters); unknown keys raise unless ignored."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - names)
        if unknown and not ignore_unknown:
            raise ValueError(f'unknown simulator parameters: {", ".join(unknown)}')
        return cls(**{k: v for k, v in values.items() if k in names})

    @classmethod
    def from_yaml(cls, file_name='sim.yaml', node_name='lwr_sim'):
        """The defaults of config/sim.yaml (node-only keys such as ``lockstep`` are skipped)."""
        return cls.from_dict(resources.load_node_parameters(file_name, node_name),
                             ignore_unknown=True)

    def replace(self, **changes):
        """A validated copy with some fields changed."""
        return replace(self, **changes)


def add_elastic_joint(spec, joint_name, number, stiffness, damping, rotor_inertia,
                      viscous_friction=0.0, coulomb_friction=0.0):
    """Turn link joint ``joint_name`` of ``spec`` into an elastic joint (paper Eq. 1-3).

    Adds body ``lwr_rotor_<number>`` (child of the link's parent, on the joint axis, mass 1e-12)
    with hinge ``lwr_motor_<number>`` (armature = rotor inertia B, damping = viscous motor friction,
    frictionloss = Coulomb motor friction) and the fixed tendon ``lwr_elastic_<number>`` =
    theta - q with stiffness K, damping D, rest length 0, so that tau_J = K (theta - q) +
    D (theta_dot - q_dot) acts +tau_J on the link and -tau_J on the rotor. The link joint loses
    any damping, friction, armature or spring of its own.
    """
    joint = spec.joint(joint_name)
    if joint is None:
        raise ValueError(f'model has no joint {joint_name}')
    joint.damping = [0.0, 0.0, 0.0]
    joint.stiffness = [0.0, 0.0, 0.0]
    joint.frictionloss = 0.0
    joint.armature = 0.0
    link = joint.parent
    rotor = link.parent.add_body(name=f'lwr_rotor_{number}', pos=link.pos, quat=link.quat)
    rotor.explicitinertial = True
    rotor.mass = ROTOR_MASS
    rotor.inertia = [ROTOR_MASS] * 3
    rotor.add_joint(name=f'lwr_motor_{number}', type=mujoco.mjtJoint.mjJNT_HINGE,
                    pos=joint.pos, axis=joint.axis, armature=float(rotor_inertia),
                    damping=[float(viscous_friction), 0.0, 0.0],
                    frictionloss=float(coulomb_friction),
                    limited=mujoco.mjtLimited.mjLIMITED_FALSE)
    tendon = spec.add_tendon(name=f'lwr_elastic_{number}')
    tendon.stiffness = [float(stiffness), 0.0, 0.0]
    tendon.damping = [float(damping), 0.0, 0.0]
    tendon.springlength = [0.0, 0.0]
    tendon.wrap_joint(f'lwr_motor_{number}', 1.0)
    tendon.wrap_joint(joint_name, -1.0)
    return f'lwr_motor_{number}', f'lwr_elastic_{number}'


def add_motor(spec, number, torque_limit):
    """Motor actuator ``lwr_motor_<number>`` on rotor hinge ``lwr_motor_<number>`` (gear 1,
    ctrl = tau_m in Nm limited to +-torque_limit), actuator group 0."""
    motor = spec.add_actuator(name=f'lwr_motor_{number}', target=f'lwr_motor_{number}',
                              trntype=mujoco.mjtTrn.mjTRN_JOINT)
    motor.gear = [1, 0, 0, 0, 0, 0]
    motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    motor.ctrlrange = [-float(torque_limit), float(torque_limit)]
    motor.group = _MOTOR_GROUP
    return motor


def _urdf_visuals(urdf_path):
    """The URDF's primitive visuals and its joints' offsets:
    ([(link, geometry tag, dimensions, xyz, rpy)], [(parent link, child link, xyz)])."""
    import xml.etree.ElementTree as ET

    def origin_of(element):
        origin = element.find('origin')
        xyz = origin.get('xyz', '0 0 0') if origin is not None else '0 0 0'
        rpy = origin.get('rpy', '0 0 0') if origin is not None else '0 0 0'
        return [float(v) for v in xyz.split()], [float(v) for v in rpy.split()]

    root = ET.parse(urdf_path).getroot()
    visuals = []
    for link in root.iter('link'):
        for visual in link.findall('visual'):
            xyz, rpy = origin_of(visual)
            geometry = visual.find('geometry')
            shape = None if geometry is None else next(iter(geometry), None)
            if shape is None:
                continue
            if shape.tag == 'cylinder':
                dims = (float(shape.get('radius')), float(shape.get('length')))
            elif shape.tag == 'sphere':
                dims = (float(shape.get('radius')),)
            elif shape.tag == 'box':
                dims = tuple(float(v) for v in shape.get('size').split())
            else:                               # meshes: this URDF has none; skipped
                continue
            visuals.append((link.get('name'), shape.tag, dims, xyz, rpy))
    joints = [(joint.find('parent').get('link'), joint.find('child').get('link'),
               origin_of(joint)[0]) for joint in root.iter('joint')]
    return visuals, joints


def _add_urdf_visuals(spec, skip=()):
    """Render-only geoms (massless, never colliding, group VISUAL_GROUP): the URDF's visuals,
    a ball at every arm joint and a "bone" capsule where the URDF's cylinders leave a joint
    offset uncovered (its upper arm and forearm cylinders stop 0.14 m short of the next joint).
    Returns the number of geoms added."""
    kinds = {'cylinder': mujoco.mjtGeom.mjGEOM_CYLINDER, 'sphere': mujoco.mjtGeom.mjGEOM_SPHERE,
             'box': mujoco.mjtGeom.mjGEOM_BOX}
    visuals, joints = _urdf_visuals(resources.urdf_path())
    links = list(dict.fromkeys(v[0] for v in visuals))
    colour = {link: _LINK_RGBA[i % 2] for i, link in enumerate(links)}
    radius = {}
    count = 0

    def add(body, name, **geom):
        nonlocal count
        body.add_geom(name=name, contype=0, conaffinity=0, mass=0.0, group=VISUAL_GROUP, **geom)
        count += 1

    for index, (link, tag, dims, xyz, rpy) in enumerate(visuals):
        body = spec.body(link)
        if body is None or link in skip:
            continue
        if tag == 'cylinder':   # every other link 3 % thinner: no z-fighting where links meet
            size = [dims[0] * (0.97 if links.index(link) % 2 else 1.0), dims[1] / 2, 0.0]
            radius.setdefault(link, dims[0])
        elif tag == 'sphere':
            size = [dims[0], 0.0, 0.0]
        else:
            size = [v / 2 for v in dims]
        add(body, f'visual_{link}_{index}', type=kinds[tag], size=size, pos=xyz,
            quat=_mat_to_quat_wxyz(spatial.rpy_to_matrix(rpy)), rgba=colour[link])
    for parent, child, xyz in joints:
        if parent not in radius or spec.body(parent) is None:
            continue
        if child.startswith('lwr_link_') and spec.body(child) is not None:
            add(spec.body(child), f'visual_joint_{child}', type=mujoco.mjtGeom.mjGEOM_SPHERE,
                size=[radius.get(child, radius[parent]) * 1.02, 0.0, 0.0], pos=[0.0, 0.0, 0.0],
                rgba=_JOINT_RGBA)
        length = float(np.linalg.norm(xyz))
        if length > 0.05 and parent in links:
            axis = np.asarray(xyz) / length
            add(spec.body(parent), f'visual_bone_{parent}', type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                size=[radius[parent] * 0.85, length / 2, 0.0], pos=list(np.asarray(xyz) / 2),
                quat=_quat_z_to(axis), rgba=colour[parent])
    return count


def _quat_z_to(axis):
    """Quaternion [w, x, y, z] turning +z onto unit vector ``axis``."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, axis))
    if c < -1.0 + 1e-12:
        return np.array([0.0, 1.0, 0.0, 0.0])
    v = np.cross(z, axis)
    q = np.array([1.0 + c, *v])
    return q / np.linalg.norm(q)


def _as_index(indices):
    """A slice (view indexing, fast) if ``indices`` are consecutive (either direction), else an array."""
    idx = np.asarray(indices, dtype=int).reshape(-1)
    if idx.size > 1 and np.all(np.diff(idx) == 1):
        return slice(int(idx[0]), int(idx[-1]) + 1)
    if idx.size > 1 and np.all(np.diff(idx) == -1):
        stop = int(idx[-1]) - 1
        return slice(int(idx[0]), None if stop < 0 else stop, -1)
    return idx


def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _mat_to_quat_wxyz(rotation):
    x, y, z, w = spatial.matrix_to_quaternion(rotation)
    return np.array([w, x, y, z])


def _add_contact_pair(spec, name, tool_geom, geom, mu, cfg):
    """An explicit tool/environment contact pair with the scene's contact softness (module
    docstring, *Contact model*): normal only when frictionless."""
    pair = spec.add_pair(name=name, geomname1=tool_geom, geomname2=geom)
    pair.condim = 3 if mu > 0.0 else 1
    pair.friction = [mu, mu, 0.0, 0.0, 0.0]
    pair.solref = list(cfg.contact_solref)
    pair.solimp = list(cfg.contact_solimp)
    pair.solreffriction = list(FRICTION_SOLREF)
    return pair


def hole_half_width(config):
    """Half the side of the square hole: the peg's half side plus the clearance per side."""
    return config.peg_radius + config.hole_clearance


def _add_hole_fixture(spec, cfg):
    """The hole fixture (mocap body ``hole_fixture``, origin at the centre of the hole's entry,
    +z out of the hole); returns the names of its colliding box geoms.

    Per side (the side frame turned by k 90 deg about z, the wall at +x; w the hole's half-width,
    c the chamfer, D the depth, O the fixture's half-width): an upper wall x in [w + c, O],
    z in [-c, 0]; a lower wall x in [w, O], z in [-D, -c]; a chamfer box of side c sqrt 2 turned
    45 deg about y, centred at (w + c, -c), whose face from (w, -c) to (w + c, 0) is the chamfer
    (the union of the four chamfer boxes is the mitred funnel: solid below max of the planes);
    and a floor at z = -D. Nothing reaches into |x|, |y| < w."""
    w, c, D, T = hole_half_width(cfg), cfg.hole_chamfer, cfg.hole_depth, HOLE_WALL
    O = w + c + T
    body = spec.worldbody.add_body(name='hole_fixture', mocap=True)
    rgba = [0.55, 0.6, 0.45, 1]
    names = []

    def box(name, centre, half, rotation=np.eye(3)):
        body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=list(half), pos=list(centre),
                      quat=_mat_to_quat_wxyz(rotation), contype=0, conaffinity=0, mass=0.0, rgba=rgba)
        names.append(name)

    tilt = spatial.rpy_to_matrix([0.0, math.pi / 4, 0.0])
    for k in range(4):
        Rz = spatial.rpy_to_matrix([0.0, 0.0, k * math.pi / 2])
        if c > 0.0:
            box(f'hole_upper_{k}', Rz @ [(w + c + O) / 2, 0.0, -c / 2], [(O - w - c) / 2, O, c / 2], Rz)
            a = c * math.sqrt(2.0)
            box(f'hole_chamfer_{k}', Rz @ [w + c, 0.0, -c], [a / 2, w + c, a / 2], Rz @ tilt)
        box(f'hole_wall_{k}', Rz @ [(w + O) / 2, 0.0, -(D + c) / 2], [(O - w) / 2, O, (D - c) / 2], Rz)
    box('hole_floor', [0.0, 0.0, -D - T / 2], [O, O, T / 2])
    return names


class LwrPhysics:
    """The simulated LWR4 (elastic joints, F/T sensor, tool, plate). One :meth:`step` = one period.

    State accessors return copies (link units): ``theta``/``theta_dot`` motor side, ``q``/``q_dot``
    link side (truth), ``tau_J`` the joint torque of Eq. 3 (what the LWR joint torque sensors read).
    """

    def __init__(self, config=None):
        self.config = config if config is not None else SimConfig()
        if not isinstance(self.config, SimConfig):
            raise ValueError('config must be a SimConfig')
        self._build()
        self._disturbance = None
        self._disturbance_point = 'tcp'
        self._disturbance_body = self._tool_id
        self._brakes = False
        self.sensors = SensorModel(self.config.__dict__, self.config.control_period)
        self._truth_wrench = np.zeros(6)
        self.reset()

    # ------------------------------------------------------------------ model construction
    def _build(self):
        cfg = self.config
        spec = mujoco.MjSpec.from_file(resources.urdf_path())
        spec.compiler.fusestatic = False          # keep lwr_flange / lwr_ft_sensor / lwr_tcp
        spec.compiler.discardvisual = False       # the URDF default drops non-colliding geoms
        spec.option.timestep = cfg.timestep
        spec.option.integrator = INTEGRATORS[cfg.integrator]
        spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC       # contact softness independent of mu
        spec.option.impratio = IMPRATIO
        spec.option.gravity = GRAVITY
        spec.option.disableactuator = 1 << _BRAKE_GROUP
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET   # divergence -> raise

        limits = []
        for index, name in enumerate(JOINT_NAMES):
            if spec.joint(name) is None:
                raise ValueError(f'URDF has no joint {name}')
            limits.append(float(spec.joint(name).actfrcrange[1]))
            add_elastic_joint(spec, name, index + 1, cfg.joint_stiffness[index],
                              cfg.joint_damping[index], cfg.rotor_inertia[index],
                              cfg.motor_viscous_friction[index], cfg.motor_coulomb_friction[index])
        self.torque_limits = np.array(limits)

        for index in range(N_JOINTS):
            add_motor(spec, index + 1, self.torque_limits[index])
        for index in range(N_JOINTS):
            kp, kv = cfg.brake_stiffness[index], cfg.brake_damping[index]
            bound = cfg.brake_torque_factor * self.torque_limits[index]
            brake = spec.add_actuator(name=f'lwr_brake_{index + 1}',
                                      target=f'lwr_motor_{index + 1}',
                                      trntype=mujoco.mjtTrn.mjTRN_JOINT)
            brake.gaintype = mujoco.mjtGain.mjGAIN_FIXED
            brake.gainprm[0] = kp
            brake.biastype = mujoco.mjtBias.mjBIAS_AFFINE
            brake.biasprm[:3] = [0.0, -kp, -kv]
            brake.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
            brake.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            brake.forcerange = [-bound, bound]
            brake.group = _BRAKE_GROUP

        tool = spec.body(SENSOR_BODY)
        tcp_offset = float(spec.body(TCP_BODY).pos[2])     # lwr_tcp on the sensor's z axis (URDF)
        if cfg.tool == 'ball':
            rod_end, tool_geom = tcp_offset - BALL_RADIUS, 'tool_ball'
            tool.add_geom(name=tool_geom, type=mujoco.mjtGeom.mjGEOM_SPHERE,
                          size=[BALL_RADIUS, 0, 0], pos=[0, 0, tcp_offset], contype=0, conaffinity=0,
                          mass=0.0, rgba=[0.9, 0.3, 0.2, 1])
        else:   # the peg's tip face centred at lwr_tcp, its axis the sensor's z axis
            if cfg.peg_length > tcp_offset:
                raise ValueError(f'peg_length {cfg.peg_length:g} m must be at most the sensor-to-TCP '
                                 f'distance {tcp_offset:g} m (URDF lwr_tcp)')
            rod_end, tool_geom = tcp_offset - cfg.peg_length, 'tool_peg'
            tool.add_geom(name=tool_geom, type=mujoco.mjtGeom.mjGEOM_BOX,
                          size=[cfg.peg_radius, cfg.peg_radius, cfg.peg_length / 2],
                          pos=[0, 0, tcp_offset - cfg.peg_length / 2], contype=0, conaffinity=0,
                          mass=0.0, rgba=[0.9, 0.3, 0.2, 1])
        if rod_end > 0.0:
            tool.add_geom(name='tool_rod', type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                          size=[0.01, rod_end / 2, 0], pos=[0, 0, rod_end / 2], contype=0,
                          conaffinity=0, mass=0.0, rgba=[0.6, 0.6, 0.6, 1])
        tool.add_site(name='ft_site', pos=[0, 0, 0])
        spec.add_sensor(name='ft_force', type=mujoco.mjtSensor.mjSENS_FORCE,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname='ft_site')
        spec.add_sensor(name='ft_torque', type=mujoco.mjtSensor.mjSENS_TORQUE,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname='ft_site')

        plate = spec.worldbody.add_body(name='contact_plate', mocap=True)
        sx, sy, sz = cfg.surface_size
        plate.add_geom(name='plate', type=mujoco.mjtGeom.mjGEOM_BOX,
                       size=[sx / 2, sy / 2, sz / 2], pos=[0, 0, -sz / 2], contype=0,
                       conaffinity=0, rgba=[0.3, 0.5, 0.8, 1])
        # the only contact of the scene: an explicit pair (friction rows tuned separately)
        mu = cfg.surface_friction
        _add_contact_pair(spec, 'tool_plate', tool_geom, 'plate', mu, cfg)
        hole_geoms = _add_hole_fixture(spec, cfg)
        for name in hole_geoms:
            _add_contact_pair(spec, f'tool_{name}', tool_geom, name, cfg.hole_friction, cfg)
        _add_urdf_visuals(spec, skip=(SENSOR_BODY,))   # the tool's are the geoms above

        self.spec = spec
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in JOINT_NAMES]
        rid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f'lwr_motor_{i + 1}')
               for i in range(N_JOINTS)]
        self._q_adr = _as_index(m.jnt_qposadr[jid])
        self._qd_adr = _as_index(m.jnt_dofadr[jid])
        self._th_adr = _as_index(m.jnt_qposadr[rid])
        self._thd_adr = _as_index(m.jnt_dofadr[rid])
        self._lower = m.jnt_range[jid, 0].copy()
        self._upper = m.jnt_range[jid, 1].copy()
        self._motor_ids = _as_index([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR,
                                                       f'lwr_motor_{i + 1}') for i in range(7)])
        self._brake_ids = _as_index([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR,
                                                       f'lwr_brake_{i + 1}') for i in range(7)])
        self._tendon_ids = _as_index([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON,
                                                        f'lwr_elastic_{i + 1}') for i in range(7)])
        self._tool_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, SENSOR_BODY)
        self._flange_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, FLANGE_BODY)
        self._urdf_tool_mass = float(m.body_mass[self._tool_id])
        self._urdf_tool_inertia = m.body_inertia[self._tool_id].copy()   # principal, compiled
        self._tcp_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, TCP_BODY)
        self._site_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, 'ft_site')
        self._plate_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, 'contact_plate')
        self._plate_mocap = m.body_mocapid[self._plate_body]
        self._plate_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, 'plate')
        self._tool_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, tool_geom)
        self._ball_geom = self._tool_geom          # the colliding tool geom (ball or peg)
        self._hole_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, 'hole_fixture')
        self._hole_mocap = m.body_mocapid[self._hole_body]
        self._hole_geoms = frozenset(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)
                                     for name in hole_geoms)
        self._scene_box_geoms = sorted(self._hole_geoms) + ([self._tool_geom] if self.config.tool == 'peg' else [])
        force = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, 'ft_force')
        torque = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, 'ft_torque')
        self._force_adr = slice(m.sensor_adr[force], m.sensor_adr[force] + 3)
        self._torque_adr = slice(m.sensor_adr[torque], m.sensor_adr[torque] + 3)
        # one evaluation per sub-step (implicitfast): step() starts from data's evaluation of the state
        self._single_stage = self.config.integrator != 'rk4'
        self._centred_torque_step = True
        self._motor_ctrl = self.data.ctrl[self._motor_ids]          # a view (slice)
        self._opt = m.opt
        self._scratch = mujoco.MjData(m)
        self._tcp_jacp = np.zeros((3, m.nv))
        self._tcp_jacr = np.zeros((3, m.nv))
        self._xfrc = np.zeros(6)
        # the per-period read-out's views and scratch, made once (_sense allocates nothing); views
        # need slices (this model's joints, rotors and tendons are numbered consecutively)
        d = self.data
        if not all(isinstance(index, slice) for index in (self._q_adr, self._qd_adr, self._th_adr,
                                                          self._thd_adr, self._tendon_ids)):
            raise ValueError('the joints, rotors and tendons of the model are not numbered consecutively')
        self._raw_force, self._raw_torque = d.sensordata[self._force_adr], d.sensordata[self._torque_adr]
        self._theta_view, self._theta_dot_view = d.qpos[self._th_adr], d.qvel[self._thd_adr]
        self._q_view, self._q_dot_view = d.qpos[self._q_adr], d.qvel[self._qd_adr]
        if self._torque_adr.start != self._force_adr.stop:
            raise ValueError('the F/T sensor\'s force and torque values are not adjacent')
        self._raw_ft = d.sensordata[self._force_adr.start:self._torque_adr.stop]
        self._site_xmat = d.site_xmat[self._site_id]
        self._qpos, self._qvel = d.qpos, d.qvel
        self._tendon_length = d.ten_length[self._tendon_ids]
        self._tendon_velocity = d.ten_velocity[self._tendon_ids]
        # K and D of Eq. 3: views of the model's (set_joint_elasticity writes there)
        self._stiffness_view = m.tendon_stiffness[self._tendon_ids]
        self._damping_view = m.tendon_damping[self._tendon_ids]
        self._tau_J_now = np.zeros(N_JOINTS)
        self._tau_J_damping = np.zeros(N_JOINTS)
        self._weight_world, self._weight_config = None, None
        self._lower_torque = -self.torque_limits
        self._apply_tool_mass(self.config.tool_mass)
        self.set_surface(self.config.surface_enabled, self.config.surface_pose)
        self.set_hole(self.config.hole_enabled, self.config.hole_pose)

    # ------------------------------------------------------------------ properties
    @property
    def joint_names(self):
        return list(JOINT_NAMES)

    @property
    def joint_lower_limits(self):
        return self._lower.copy()

    @property
    def joint_upper_limits(self):
        return self._upper.copy()

    @property
    def time(self):
        """Simulated time (s) since the last reset: steps * control_period (no round-off drift)."""
        return self._steps * self.config.control_period

    @property
    def steps(self):
        """Control periods simulated since the last reset."""
        return self._steps

    @property
    def link_dofs(self):
        """MuJoCo dof indices of the link joints q_1..q_7 (for M, qfrc_* of ``self.data``)."""
        return np.arange(self.model.nv)[self._qd_adr]

    @property
    def rotor_dofs(self):
        """MuJoCo dof indices of the rotor joints theta_1..theta_7."""
        return np.arange(self.model.nv)[self._thd_adr]

    @property
    def theta(self):
        return self.data.qpos[self._th_adr].copy()

    @property
    def theta_dot(self):
        return self.data.qvel[self._thd_adr].copy()

    @property
    def q(self):
        return self.data.qpos[self._q_adr].copy()

    @property
    def q_dot(self):
        return self.data.qvel[self._qd_adr].copy()

    @property
    def joint_stiffness(self):
        return self.model.tendon_stiffness[self._tendon_ids].copy()

    @property
    def joint_damping(self):
        return self.model.tendon_damping[self._tendon_ids].copy()

    @property
    def tau_J(self):
        """Eq. 3: K (theta - q) + D (theta_dot - q_dot), the torque the link joint sensors read."""
        d, m = self.data, self.model
        return (m.tendon_stiffness[self._tendon_ids] * (d.qpos[self._th_adr] - d.qpos[self._q_adr])
                + m.tendon_damping[self._tendon_ids] * (d.qvel[self._thd_adr] - d.qvel[self._qd_adr]))

    def fill_motor_state(self, theta, theta_dot, tau_J):
        """Write the true θ, θ̇ and τ_J (Eq. 3) into three preallocated 7-arrays (what the robot
        reports instead: ``self.sensors.fill_motor_state``)."""
        theta[:] = self.data.qpos[self._th_adr]
        theta_dot[:] = self.data.qvel[self._thd_adr]
        tau_J[:] = self.tau_J

    def fill_link_state(self, q, q_dot):
        """Write q and q̇ into two preallocated 7-arrays."""
        q[:] = self.data.qpos[self._q_adr]
        q_dot[:] = self.data.qvel[self._qd_adr]

    @property
    def brakes_engaged(self):
        return self._brakes

    @property
    def tool_mass(self):
        return float(self.model.body_mass[self._tool_id])

    @property
    def disturbance(self):
        """The active disturbance wrench (world axes, about its point) or None."""
        return None if self._disturbance is None else self._disturbance.copy()

    @property
    def disturbance_point(self):
        """Where the active disturbance acts ('tcp' or 'flange'), None without one."""
        return None if self._disturbance is None else self._disturbance_point

    # ------------------------------------------------------------------ kinematics helpers
    def _check_q(self, q, name='q'):
        q = spatial.as_finite_vector(q, N_JOINTS, name)
        if np.any(q < self._lower - 1e-12) or np.any(q > self._upper + 1e-12):
            raise ValueError(f'{name} outside the joint limits: {_rounded(q)}')
        return q

    def gravity_torques(self, q=None):
        """g(q) of Eq. 1 (link side, Nm) from MuJoCo's qfrc_bias at zero velocity."""
        q = self.q if q is None else self._check_q(q)
        d = self._scratch
        d.qpos[:] = self.data.qpos
        d.qpos[self._q_adr] = q
        d.qvel[:] = 0.0
        mujoco.mj_forward(self.model, d)
        return d.qfrc_bias[self._qd_adr].copy()

    def forward_kinematics(self, q):
        """(position, rotation matrix) of lwr_tcp in the base frame at link configuration q."""
        q = spatial.as_finite_vector(q, N_JOINTS, 'q')
        d = self._scratch
        d.qpos[self._q_adr] = q
        mujoco.mj_kinematics(self.model, d)
        return d.xpos[self._tcp_id].copy(), d.xmat[self._tcp_id].reshape(3, 3).copy()

    def tcp_jacobian(self, q=None):
        """6x7 geometric Jacobian [v; w] of lwr_tcp (world axes, link dofs) at q (default: now)."""
        m, d = self.model, self._scratch
        d.qpos[:] = self.data.qpos
        if q is not None:
            d.qpos[self._q_adr] = spatial.as_finite_vector(q, N_JOINTS, 'q')
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_jacBody(m, d, self._tcp_jacp, self._tcp_jacr, self._tcp_id)
        return np.vstack([self._tcp_jacp[:, self._qd_adr], self._tcp_jacr[:, self._qd_adr]])

    def solve_ik(self, pose6, q_seed=None, restarts=12, seed=0):
        """Link configuration (within limits) putting lwr_tcp at ``[x, y, z, roll, pitch, yaw]``.

        Damped least squares on MuJoCo's TCP Jacobian, joint limits enforced by clipping, a pull
        towards the seed in the null space; the seed first, then ``restarts`` random starts
        (fixed RNG seed: deterministic). Raises ValueError if no start converges
        (position 1e-6 m, orientation 1e-5 rad).
        """
        target_p, target_R = spatial.pose_from_xyzrpy(pose6, 'initial_tcp_pose')
        distance = math.hypot(*target_p)
        if not distance <= _FAR_BEYOND_REACH:           # no iterations on it (their norms overflow)
            raise ValueError(f'initial_tcp_pose {_rounded(pose6)} is not reachable within the joint '
                             f'limits: {distance:.4g} m from the base')
        m, d = self.model, self._scratch
        seed_q = np.array(self.config.initial_joint_positions if q_seed is None else q_seed, float)
        seed_q = np.clip(seed_q, self._lower, self._upper)
        rng = np.random.default_rng(seed)
        starts = [seed_q] + [rng.uniform(self._lower * 0.9, self._upper * 0.9)
                             for _ in range(restarts)]
        margin = 1e-3
        lo, hi = self._lower + margin, self._upper - margin
        best = None
        for start in starts:
            q = np.clip(start.copy(), lo, hi)
            for _ in range(300):
                d.qpos[self._q_adr] = q
                mujoco.mj_kinematics(m, d)
                mujoco.mj_comPos(m, d)
                p = d.xpos[self._tcp_id]
                R = d.xmat[self._tcp_id].reshape(3, 3)
                err = np.concatenate([target_p - p, spatial.log3(target_R @ R.T)])
                if np.linalg.norm(err[:3]) < 1e-6 and np.linalg.norm(err[3:]) < 1e-5:
                    if best is None or np.linalg.norm(q - seed_q) < np.linalg.norm(best - seed_q):
                        best = q.copy()
                    break
                mujoco.mj_jacBody(m, d, self._tcp_jacp, self._tcp_jacr, self._tcp_id)
                J = np.vstack([self._tcp_jacp[:, self._qd_adr], self._tcp_jacr[:, self._qd_adr]])
                size = np.linalg.norm(err)
                lam = 1e-2 if size > 1e-2 else 1e-8
                JJt = J @ J.T + lam * np.eye(6)
                dq = J.T @ np.linalg.solve(JJt, err)
                if size > 1e-4:   # posture pull in the (approximate) null space, off at the end
                    N = np.eye(N_JOINTS) - J.T @ np.linalg.solve(JJt, J)
                    dq += 0.05 * N @ (seed_q - q)
                step = np.linalg.norm(dq)
                if step > 0.3:
                    dq *= 0.3 / step
                q = np.clip(q + dq, lo, hi)
            if best is not None and start is seed_q:
                break
        if best is None:
            raise ValueError(f'initial_tcp_pose {_rounded(pose6)} is not reachable '
                             'within the joint limits')
        return best

    # ------------------------------------------------------------------ state
    def reset(self, q0=None):
        """At rest at link configuration q0 (default: config) in elastic static equilibrium.

        theta0 = q0 + K^-1 g(q0), so the holding torque tau_m = g(q0) keeps the arm still.
        Clears the disturbance and releases the brakes; surface and tool settings stay.
        """
        if q0 is None:
            if self.config.initial_tcp_pose is not None:
                q0 = self.solve_ik(self.config.initial_tcp_pose)
            else:
                q0 = self.config.initial_joint_positions
        q0 = self._check_q(q0, 'initial joint positions')
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self._disturbance = None
        d.xfrc_applied[:] = 0.0
        self.release_brakes()
        g = self.gravity_torques(q0)
        d.qpos[self._q_adr] = q0
        d.qpos[self._th_adr] = q0 + g / m.tendon_stiffness[self._tendon_ids]
        d.qvel[:] = 0.0
        d.ctrl[:] = 0.0
        d.ctrl[self._motor_ids] = np.clip(g, -self.torque_limits, self.torque_limits)
        self._q0 = q0.copy()
        self._steps = 0
        self._set_surface_state()
        self.set_hole(self._hole_enabled, self._hole_pose)
        mujoco.mj_forward(m, d)
        self._sense(first=True)

    @property
    def q0(self):
        """Link configuration of the last reset."""
        return self._q0.copy()

    def step(self, tau_m, checked=False):
        """Advance one control period holding motor torques ``tau_m`` (Nm, clipped to the limits).

        Ignored (but still validated) while the brakes are engaged. Raises ValueError for a wrong
        length or NaN/Inf, RuntimeError if the simulation diverged. ``checked=True``: ``tau_m`` is
        already a float array of 7 finite values within the torque limits (the node's motor_torques
        callback checked and clipped it), so it is not checked again.
        """
        if checked:
            tau = tau_m
        else:
            tau = np.asarray(tau_m, dtype=float).reshape(-1)
            if tau.size != N_JOINTS:
                raise ValueError(f'tau_m must have {N_JOINTS} values, got {tau.size}')
            if not np.all(np.isfinite(tau)):
                raise ValueError(f'tau_m contains NaN or Inf: {tau.tolist()}')
            if not self._brakes:
                tau = np.clip(tau, self._lower_torque, self.torque_limits)
        m, d = self.model, self.data
        substeps = self.config.physics_substeps
        motor = self._motor_ctrl
        # the sub-steps' sensor stages are not published: the F/T sensor is an acceleration-stage
        # sensor (mj_rnePostConstraint per evaluation), and mj_forward below computes the sensors of
        # the new state from that state alone (the same numbers with or without these)
        opt = self._opt
        flags = opt.disableflags
        opt.disableflags = flags | _NO_SENSORS
        try:
            if self._single_stage:
                if not self._brakes:
                    # semi-implicit Euler's first velocity update is the impulse over
                    # [t - h/2, t + h/2]: half of it the old torque's, half the new one's (without,
                    # the new torque acts h/2 early: a first-order error, docs/integration.md)
                    motor += tau
                    motor *= 0.5
                # data holds the evaluation of this state (the last step's, reset, a setter's):
                # its position and velocity stages do not depend on the torques, so the first
                # sub-step only needs the acceleration stage with them (mj_step2: actuation,
                # constraints, integration)
                if self._disturbance is not None:
                    self._update_xfrc()
                mujoco.mj_step2(m, d)
                if not self._brakes:
                    motor[:] = tau
                if self._disturbance is None:
                    if substeps > 1:
                        mujoco.mj_step(m, d, substeps - 1)
                else:
                    for _ in range(substeps - 1):   # the push follows the TCP sub-step by sub-step
                        mujoco.mj_step1(m, d)
                        self._update_xfrc()
                        mujoco.mj_step2(m, d)
            else:                                   # RK4: its stages are evaluations of their own
                if not self._brakes:
                    motor[:] = tau
                for _ in range(substeps):
                    if self._disturbance is not None:
                        self._update_xfrc()
                    mujoco.mj_step(m, d)
        finally:
            opt.disableflags = flags
        # sensors, kinematics and tendon values of the new state (the one published); also the
        # position and velocity stages the next step starts from
        mujoco.mj_forward(m, d)
        self._steps += 1
        qpos, qvel = self._qpos, self._qvel          # NaN or Inf anywhere makes the sums so
        if not math.isfinite(qpos @ qpos + qvel @ qvel):
            raise RuntimeError(f'simulation diverged (non-finite state) at t = {self.time:.4f} s')
        self._sense()

    def _sense(self, first=False):
        """The sensors take this period's truth (``self.sensors``: what the robot reports).

        The numbers of ``sensor_wrench()`` and ``tau_J`` by the same operations, in Python floats
        and preallocated arrays (the tool weight in the sensor frame, R^T (m g), sums R[2, i] m g_z
        and two exact zeros as the matrix product does, g being vertical)."""
        truth = self._truth_wrench
        fx, fy, fz, mx, my, mz = self._raw_ft.tolist()
        fx, fy, fz, mx, my, mz = -fx, -fy, -fz, -mx, -my, -mz
        cfg = self.config
        if cfg.tool_compensation:
            gx, gy, gz = self._weight_world_of(cfg)
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = self._site_xmat.tolist()
            wx = r00 * gx + r10 * gy + r20 * gz
            wy = r01 * gx + r11 * gy + r21 * gz
            wz = r02 * gx + r12 * gy + r22 * gz
            cx, cy, cz = cfg.tool_compensation_com
            fx, fy, fz = fx - wx, fy - wy, fz - wz
            mx, my, mz = mx - (cy * wz - cz * wy), my - (cz * wx - cx * wz), mz - (cx * wy - cy * wx)
        truth[:] = (fx, fy, fz, mx, my, mz)
        args = (truth, self._theta_view, self._theta_dot_view, self._fill_tau_J())
        if first:
            self.sensors.reset(*args)
        else:
            self.sensors.sample(*args)

    def _weight_world_of(self, cfg):
        """m g of the compensated tool (world axes) for config ``cfg``, as Python floats."""
        if self._weight_config is not cfg:
            self._weight_world = (cfg.tool_compensation_mass * GRAVITY).tolist()
            self._weight_config = cfg
        return self._weight_world

    def _fill_tau_J(self):
        """Eq. 3 into a preallocated array (``tau_J``'s numbers), returned: MuJoCo's tendon length
        and velocity of the evaluated state are theta - q and theta_dot - q_dot exactly (one
        subtraction each, coefficients +-1)."""
        tau, damping = self._tau_J_now, self._tau_J_damping
        np.multiply(self._stiffness_view, self._tendon_length, out=tau)
        np.multiply(self._damping_view, self._tendon_velocity, out=damping)
        tau += damping
        return tau
    def _evaluate(self):
        """Evaluate the model at the present state (mj_forward): after a change of the scene or the
        model between steps, so that the next step starts from, and the accessors read, the
        changed one (step() takes data's position and velocity stages as they are)."""
        mujoco.mj_forward(self.model, self.data)

    # ------------------------------------------------------------------ sensing
    def raw_sensor_wrench(self):
        """MuJoCo's force/torque sensor values (site frame), not sign-converted."""
        s = self.data.sensordata
        return np.concatenate([s[self._force_adr], s[self._torque_adr]])

    def sensor_rotation(self):
        """Rotation of the lwr_ft_sensor frame in the base frame."""
        return self.data.site_xmat[self._site_id].reshape(3, 3).copy()

    def sensor_wrench(self, compensated=None):
        """Wrist F/T reading [f; m] in the lwr_ft_sensor frame, about its origin, project sign.

        Project convention (docs/DESIGN.md): the wrench the environment exerts on the tool as the
        wrist sensor measures it, i.e. the wrench the tool exerts on the robot: a tool hanging at
        rest reads its weight m*g (down in the world), a plate pushing up on the tool reads +z in
        the world. MuJoCo's force/torque sensors report the wrench the parent (flange) exerts on the
        child (tool) subtree: the opposite, hence the sign flip.
        With tool compensation (like a sensor driver's tool load) the configured tool weight is
        subtracted using the sensor's current orientation, so the compensated reading at rest is 0.
        """
        wrench = -self.raw_sensor_wrench()
        if compensated is None:
            compensated = self.config.tool_compensation
        if compensated:
            wrench -= self.tool_weight_wrench()
        return wrench

    def tool_weight_wrench(self):
        """The configured tool weight as a sensor reading (sensor frame, about its origin)."""
        R = self.data.site_xmat[self._site_id].reshape(3, 3)
        f = R.T @ (self.config.tool_compensation_mass * GRAVITY)
        com = np.asarray(self.config.tool_compensation_com)
        return np.concatenate([f, _cross(com, f)])

    def tcp_pose(self):
        """(position [3], quaternion [x, y, z, w]) of lwr_tcp in lwr_base_link (truth)."""
        d = self.data
        w, x, y, z = d.xquat[self._tcp_id]
        quat = np.array([x, y, z, w])
        if w < 0:
            quat = -quat
        return d.xpos[self._tcp_id].copy(), quat

    def tcp_velocity(self):
        """TCP twist [v; w] in world axes (truth)."""
        out = np.zeros(6)
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_BODY, self._tcp_id,
                                 out, 0)
        return np.concatenate([out[3:], out[:3]])

    def contact_force_world(self):
        """Total force the plate exerts on the tool, world axes (truth, for evaluation)."""
        return self._tool_contact(frozenset((self._plate_geom,)))[0]

    def hole_contact_wrench(self, point=None):
        """Total wrench [f; m] the hole fixture exerts on the tool, world axes, the moment about
        ``point`` (default the TCP) (truth, for evaluation)."""
        f, m = self._tool_contact(self._hole_geoms, self.data.xpos[self._tcp_id] if point is None
                                  else spatial.as_finite_vector(point, 3, 'point'))
        return np.concatenate([f, m])

    def scene_boxes(self):
        """The boxes a 3D view draws beside the URDF's arm, world axes: the hole fixture's walls,
        chamfers and floor and, with ``tool: peg``, the peg (the URDF's own visuals show the ball
        tip). One entry per box the model has, always in the same order: ``(centre, quaternion
        xyzw, full size xyz)``, or None while it is not in the scene (the fixture disabled)."""
        boxes = []
        for geom in self._scene_box_geoms:
            if geom != self._tool_geom and not self._hole_enabled:
                boxes.append(None)
                continue
            w, x, y, z = _matrix_quaternion_wxyz(self.data.geom_xmat[geom].reshape(3, 3))
            boxes.append((self.data.geom_xpos[geom].copy(), (x, y, z, w), 2.0 * self.model.geom_size[geom]))
        return boxes

    def hole_penetration(self):
        """Deepest penetration [m] (>= 0) of the tool into the hole fixture now (MuJoCo contact
        distances), 0 without contact."""
        d = self.data
        depth = 0.0
        for i in range(d.ncon):
            c = d.contact[i]
            if (c.geom1 in self._hole_geoms or c.geom2 in self._hole_geoms) and -c.dist > depth:
                depth = -float(c.dist)
        return depth

    def _tool_contact(self, geoms, point=None):
        m, d = self.model, self.data
        total, moment = np.zeros(3), np.zeros(3)
        buf = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            other = c.geom2 if c.geom1 == self._tool_geom else c.geom1 if c.geom2 == self._tool_geom else None
            if other not in geoms:
                continue
            mujoco.mj_contactForce(m, d, i, buf)
            # contact frame rows (world): normal (from geom1 to geom2), two tangents; the force
            # is the one geom1 exerts on geom2 (checked against the F/T sensor in the tests)
            f = c.frame.reshape(3, 3).T @ buf[:3]
            f = f if c.geom2 == self._tool_geom else -f
            total += f
            if point is not None:
                moment += _cross(c.pos - point, f)
        return total, moment

    # ------------------------------------------------------------------ environment
    def set_surface(self, enabled, pose6=None):
        """Enable/disable the plate and place its contact-face centre at ``[x,y,z,r,p,y]``."""
        if not isinstance(enabled, (bool, np.bool_)):
            raise ValueError(f'surface enabled must be a bool, got {enabled!r}')
        pose = self.config.surface_pose if pose6 is None else _vec(pose6, 6, 'surface_pose')
        self._surface_enabled = bool(enabled)
        self._surface_pose = np.array(pose)
        self._set_surface_state()

    def _set_surface_state(self):
        d = self.data
        p, R = spatial.pose_from_xyzrpy(self._surface_pose)
        if self._surface_enabled:
            d.mocap_pos[self._plate_mocap] = p
        else:   # parked far below: the ball/plate pair finds no contact
            d.mocap_pos[self._plate_mocap] = [p[0], p[1], _PARKED_Z]
        d.mocap_quat[self._plate_mocap] = _mat_to_quat_wxyz(R)
        self._evaluate()

    def set_hole(self, enabled, pose6=None):
        """Enable/disable the hole fixture and place its entry centre at ``[x,y,z,r,p,y]`` (its
        +z axis the hole axis, out of the hole)."""
        if not isinstance(enabled, (bool, np.bool_)):
            raise ValueError(f'hole enabled must be a bool, got {enabled!r}')
        pose = self.config.hole_pose if pose6 is None else _vec(pose6, 6, 'hole_pose')
        p, R = spatial.pose_from_xyzrpy(pose)
        d = self.data
        self._hole_enabled = bool(enabled)
        self._hole_pose = np.array(pose)
        d.mocap_pos[self._hole_mocap] = p if enabled else [p[0], p[1], _PARKED_Z - 10.0]
        d.mocap_quat[self._hole_mocap] = _mat_to_quat_wxyz(R)
        self._evaluate()

    @property
    def hole(self):
        """(enabled, pose6) of the hole fixture."""
        return self._hole_enabled, self._hole_pose.copy()

    @property
    def surface(self):
        """(enabled, pose6) of the plate."""
        return self._surface_enabled, self._surface_pose.copy()

    def set_disturbance(self, wrench=None, point='tcp'):
        """External wrench ``[f; m]`` (world axes) on the robot; None/zeros clears it.

        ``point`` says where it acts (the moment is taken about that point):

        * ``'tcp'`` - on the tool, about the TCP. The tool hangs below the wrist F/T sensor, so
          the sensor reads this wrench together with the contact: pressing on a rigid plate, a
          push along the normal goes straight into the plate (contact force +|f|) and the
          sensor reading does not change (contact + push is what it measures). A force
          controller therefore cannot see, let alone counteract, such a push.
        * ``'flange'`` - on the flange (``lwr_flange``, above the sensor), about its origin: a
          push on the robot's wrist. The sensor reads what reaches the tool through it, e.g.
          the extra contact force of a push toward the plate (the push of the paper's
          Sec. V-C, which "increases the contact force" and which the controller counteracts).
        """
        if point not in DISTURBANCE_POINTS:
            raise ValueError(f'disturbance point must be one of {DISTURBANCE_POINTS}, '
                             f'got {point!r}')
        d = self.data
        if wrench is None:
            self._disturbance = None
            d.xfrc_applied[self._tool_id] = 0.0
            d.xfrc_applied[self._flange_id] = 0.0
            return
        w = spatial.as_finite_vector(wrench, 6, 'disturbance wrench')
        beyond = disturbance_beyond_range(w)
        if beyond:                          # would make the integration diverge (a stopped physics)
            raise ValueError(f'disturbance wrench {beyond}')
        if not np.any(w):
            self.set_disturbance(None)
            return
        d.xfrc_applied[self._tool_id] = 0.0
        d.xfrc_applied[self._flange_id] = 0.0
        self._disturbance = w.copy()
        self._disturbance_point = point
        self._disturbance_body = self._tool_id if point == 'tcp' else self._flange_id
        self._update_xfrc()

    def _update_xfrc(self):
        d = self.data
        body = self._disturbance_body
        f, torque = self._disturbance[:3], self._disturbance[3:]
        # xfrc_applied acts at the body's CoM: m_com = m_point + (p_point - p_com) x f
        at = d.xpos[self._tcp_id] if body == self._tool_id else d.xpos[body]
        lever = at - d.xipos[body]
        self._xfrc[:3] = f
        self._xfrc[3:] = torque + _cross(lever, f)
        d.xfrc_applied[body] = self._xfrc

    def set_tool_mass(self, mass):
        """Tool mass (kg) on the sensor body; inertia scaled from the URDF tool's."""
        mass = spatial.as_finite_scalar(mass, 'tool_mass')
        if not 0.0 <= mass <= 20.0:
            raise ValueError(f'tool_mass must be in [0, 20] kg, got {mass}')
        self.config = self.config.replace(tool_mass=mass)
        self._apply_tool_mass(mass)

    def _apply_tool_mass(self, mass):
        m = self.model
        m.body_mass[self._tool_id] = mass
        m.body_inertia[self._tool_id] = self._urdf_tool_inertia * (mass / self._urdf_tool_mass)
        mujoco.mj_setConst(m, self._scratch)
        self._evaluate()

    def set_tool_compensation(self, enabled, mass=None, com=None):
        """Configure the sensor driver's tool-load compensation."""
        changes = {'tool_compensation': enabled}
        if mass is not None:
            changes['tool_compensation_mass'] = mass
        if com is not None:
            changes['tool_compensation_com'] = com
        self.config = self.config.replace(**changes)

    def set_joint_elasticity(self, stiffness=None, damping=None):
        """Change K and/or D of Eq. 3 at run time (the state stays: tau_J jumps accordingly)."""
        changes = {}
        if stiffness is not None:
            changes['joint_stiffness'] = stiffness
        if damping is not None:
            changes['joint_damping'] = damping
        self.config = self.config.replace(**changes)
        self.model.tendon_stiffness[self._tendon_ids] = self.config.joint_stiffness
        self.model.tendon_damping[self._tendon_ids] = self.config.joint_damping
        # (views for consecutive tendons, the description's; copies otherwise: taken again)
        self._stiffness_view = self.model.tendon_stiffness[self._tendon_ids]
        self._damping_view = self.model.tendon_damping[self._tendon_ids]
        self._evaluate()

    def integration_growth(self, stiffness, damping, tool_mass, timestep_factor=1.0):
        """Spectral radius of one physics sub-step (time step x ``timestep_factor``) linearised at
        the current state by central differences, with joint stiffness ``stiffness``, damping
        ``damping`` and tool mass ``tool_mass`` (> 1: a perturbation grows, the integration is
        unstable there). The state and the model are left as they were."""
        m, d = self.model, self.data
        old = (self.joint_stiffness, self.joint_damping, self.tool_mass)
        timestep = m.opt.timestep
        scratch = mujoco.MjData(m)
        nq, nv = m.nq, m.nv
        q0, v0 = d.qpos.copy(), d.qvel.copy()

        def step(q, v):
            mujoco.mj_copyData(scratch, m, d)
            scratch.qpos[:], scratch.qvel[:] = q, v
            mujoco.mj_step(m, scratch)
            return np.concatenate([scratch.qpos, scratch.qvel])

        try:
            self.set_joint_elasticity(list(stiffness), list(damping))
            if tool_mass != old[2]:
                self.set_tool_mass(tool_mass)
            m.opt.timestep = timestep * timestep_factor
            A = np.empty((nq + nv, nq + nv))
            for i in range(nq + nv):
                dq, dv = np.zeros(nq), np.zeros(nv)
                eps = 1e-7 if i < nq else 1e-5
                if i < nq:
                    dq[i] = eps
                else:
                    dv[i - nq] = eps
                with np.errstate(all='ignore'):
                    A[:, i] = (step(q0 + dq, v0 + dv) - step(q0 - dq, v0 - dv)) / (2.0 * eps)
            if not np.all(np.isfinite(A)):
                return math.inf
            return float(np.abs(np.linalg.eigvals(A)).max())
        finally:
            m.opt.timestep = timestep
            self.set_joint_elasticity(list(old[0]), list(old[1]))
            if tool_mass != old[2]:
                self.set_tool_mass(old[2])

    # ------------------------------------------------------------------ brakes
    def engage_brakes(self):
        """Hold the rotors where they are (stiff bounded PD); motor commands are ignored."""
        if self._brakes:
            return
        self._brakes = True
        d = self.data
        d.ctrl[self._brake_ids] = d.qpos[self._th_adr]
        d.ctrl[self._motor_ids] = 0.0
        self.model.opt.disableactuator = 1 << _MOTOR_GROUP

    def release_brakes(self):
        """Give the rotors back to the motors (the next step's command applies)."""
        self._brakes = False
        self.model.opt.disableactuator = 1 << _BRAKE_GROUP


def _matrix_quaternion_wxyz(R):
    """Unit quaternion (w, x, y, z) of a rotation matrix (MuJoCo's own conversion)."""
    quaternion = np.empty(4)
    mujoco.mju_mat2Quat(quaternion, np.ascontiguousarray(R, dtype=float).reshape(9))
    return quaternion
