"""The scene a 3D viewer shows (issue 15): the arm as a TF tree, the plate, the forces at the TCP and
the consistent goal pose. ROS-free: plain values in, plain values out (docs/view.md).

* :class:`KinematicTree` is the URDF's chain: the fixed joints give ``/tf_static``, the revolute
  ones, at the link-side truth q, give ``/tf`` (parent -> child = origin of the joint, then the
  rotation about its axis by q_i, as URDF defines it).
* :class:`SceneState` is one instant of the scene: q, the plate, the wrist sensor's force, the
  controller's consistent goal force w_a and goal pose (Eq. 14), all in ``lwr_base_link``.
  :func:`state_of` samples it from a running simulator (and controller) in the same process.
* :func:`markers` turns a state into marker descriptions (what ``visualization_msgs/Marker`` says);
  :mod:`lwr_hybrid_control.scene_messages` writes them, and the transforms, as ROS 2 messages.

Forces are drawn as the wrench the environment exerts on the tool (docs/DESIGN.md's sign): pressing
down on a table, the measured and the goal arrow both point up from the TCP, and at steady contact
(Eq. 7) they coincide.
"""
import dataclasses
import math
import xml.etree.ElementTree as ET

import numpy as np

from lwr_hybrid_control import resources, spatial

BASE_FRAME = 'lwr_base_link'
TCP_FRAME = 'lwr_tcp'
MARKER_TOPIC = '/scene/markers'
# topic -> ROS 2 type of the scene's channels (recordings and the live view)
TOPICS = {
    '/robot_description': 'std_msgs/msg/String',
    '/tf_static': 'tf2_msgs/msg/TFMessage',
    '/tf': 'tf2_msgs/msg/TFMessage',
    MARKER_TOPIC: 'visualization_msgs/msg/MarkerArray',
}
RECORDING_RATE = 100.0       # Hz: TF and markers in the recordings (plays smoothly; 1 kHz is 10x the data)
FORCE_SCALE = 0.02           # m of arrow per N: the paper's 10 N goal is a 20 cm arrow
FORCE_SHOWN = 0.5            # N: a force below this is drawn as no arrow (free motion: the F/T noise, 0.135 N std per axis, stays below it)
GOAL_AXIS_LENGTH = 0.05      # m: the axes of the consistent goal pose
GOAL_SPHERE = 0.02           # m: diameter of the ball at the consistent goal position

# marker ids (one namespace): what each marker is
PLATE, MEASURED_FORCE, GOAL_FORCE, GOAL_AXES, GOAL_POSITION = range(5)
BOX_ID = 100                 # first id of the sim's boxes beside the URDF (physics.scene_boxes: hole, peg)
MARKER_NAMESPACE = 'scene'
ARROW, CUBE, SPHERE, LINE_LIST = 0, 1, 2, 5       # visualization_msgs/Marker types
ADD, DELETE = 0, 2                                # visualization_msgs/Marker actions
COLOURS = {
    PLATE: (0.3, 0.5, 0.8, 0.6),
    MEASURED_FORCE: (0.85, 0.1, 0.1, 1.0),
    GOAL_FORCE: (0.1, 0.8, 0.2, 0.45),
    GOAL_POSITION: (1.0, 0.6, 0.0, 0.8),
}
BOX_COLOUR = (0.6, 0.6, 0.6, 0.7)

# Arrow shaft diameters [m]: a force along the tool axis runs along the tool's rod (2 cm thick), so
# both are thicker than the rod; the goal is the wider, translucent one: at the goal the red measured
# arrow fills the green goal arrow.
ARROW_DIAMETER = {MEASURED_FORCE: 0.024, GOAL_FORCE: 0.036}
_AXIS_COLOURS = ((1.0, 0.0, 0.0, 1.0), (0.0, 0.8, 0.0, 1.0), (0.0, 0.3, 1.0, 1.0))


def _vector(text, default='0 0 0'):
    return np.array([float(v) for v in (text or default).split()])


def _axis_rotation(axis, angle):
    """Rotation matrix about unit vector ``axis`` by ``angle`` (Rodrigues; the view's rate, not
    the control loop's, but ~10x cheaper than a validated exp3)."""
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    C = 1.0 - c
    return np.array([[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
                     [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
                     [z * x * C - y * s, z * y * C + x * s, c + z * z * C]])


def _quaternion_product(a, b):
    """a ⊗ b of quaternions [x, y, z, w]."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


@dataclasses.dataclass(frozen=True)
class Joint:
    """One URDF joint: parent -> child = (origin_position, origin_rotation) then the motion."""
    name: str
    kind: str
    parent: str
    child: str
    origin_position: np.ndarray
    origin_rotation: np.ndarray
    axis: np.ndarray

    @property
    def origin_quaternion(self):
        return tuple(float(v) for v in spatial.matrix_to_quaternion(self.origin_rotation))

    def transform(self, value=0.0):
        """(position, rotation) of the child frame in the parent frame at joint value ``value``."""
        if self.kind in ('revolute', 'continuous'):
            return self.origin_position, self.origin_rotation @ _axis_rotation(self.axis, value)
        if self.kind == 'prismatic':
            return self.origin_position + self.origin_rotation @ (self.axis * value), self.origin_rotation
        return self.origin_position, self.origin_rotation

    def quaternion(self, value=0.0):
        """The rotation of :meth:`transform` as a quaternion [x, y, z, w]."""
        if self.kind not in ('revolute', 'continuous'):
            return self.origin_quaternion
        s = math.sin(value / 2)
        x, y, z = self._axis
        return _quaternion_product(self._origin_quaternion, (x * s, y * s, z * s, math.cos(value / 2)))

    def __post_init__(self):                # the view's update: plain floats, no array per joint
        object.__setattr__(self, '_origin_quaternion', self.origin_quaternion)
        object.__setattr__(self, '_axis', tuple(float(v) for v in self.axis))


class KinematicTree:
    """The joints of a URDF, root first; ``movable`` are the joints that q sets, in URDF order."""

    def __init__(self, urdf_text):
        root = ET.fromstring(urdf_text)
        joints = []
        for element in root.iter('joint'):
            origin = element.find('origin')
            xyz = origin.get('xyz') if origin is not None else None
            rpy = origin.get('rpy') if origin is not None else None
            axis = element.find('axis')
            direction = _vector(axis.get('xyz') if axis is not None else None, '1 0 0')
            joints.append(Joint(element.get('name'), element.get('type'),
                                element.find('parent').get('link'), element.find('child').get('link'),
                                _vector(xyz), spatial.rpy_to_matrix(_vector(rpy)),
                                direction / np.linalg.norm(direction)))
        children = {joint.child for joint in joints}
        roots = [joint.parent for joint in joints if joint.parent not in children]
        if len(set(roots)) != 1:
            raise ValueError(f'the URDF must be one tree with one root link, found roots {sorted(set(roots))}')
        self.root = roots[0]
        self.joints = joints
        self.movable = [joint for joint in joints if joint.kind in ('revolute', 'continuous', 'prismatic')]
        self.frames = [self.root] + [joint.child for joint in joints]
        self._order, known, pending = [], {self.root}, list(joints)     # parents first
        while pending:
            joint = next(j for j in pending if j.parent in known)
            pending.remove(joint)
            known.add(joint.child)
            self._order.append(joint)
        self._index = {joint.name: i for i, joint in enumerate(self.movable)}

    @classmethod
    def from_urdf_file(cls, path=None):
        with open(path or resources.urdf_path(), encoding='utf-8') as stream:
            return cls(stream.read())

    def static_transforms(self):
        """[(parent, child, position, quaternion xyzw)] of the fixed joints (``/tf_static``)."""
        return [(j.parent, j.child, j.origin_position, spatial.matrix_to_quaternion(j.origin_rotation))
                for j in self.joints if j not in self.movable]

    def transforms(self, q):
        """[(parent, child, position, quaternion xyzw)] of the movable joints at q (``/tf``)."""
        q = spatial.as_finite_vector(q, len(self.movable), 'q')
        out = []
        for joint, value in zip(self.movable, q):
            if joint.kind == 'prismatic':
                p = joint.transform(value)[0]
            else:
                p = joint.origin_position
            out.append((joint.parent, joint.child, p, joint.quaternion(float(value))))
        return out

    def frame_poses(self, q):
        """{frame: (position, rotation)} of every link frame in the root frame at q."""
        q = spatial.as_finite_vector(q, len(self.movable), 'q')
        poses = {self.root: (np.zeros(3), np.eye(3))}
        for joint in self._order:
            p_parent, R_parent = poses[joint.parent]
            index = self._index.get(joint.name)
            p, R = joint.transform(0.0 if index is None else float(q[index]))
            poses[joint.child] = (p_parent + R_parent @ p, R_parent @ R)
        return poses


@dataclasses.dataclass
class SceneState:
    """One instant of the scene, base frame (``lwr_base_link``) throughout."""
    time_ns: int
    q: np.ndarray                     # link-side truth, rad (the movable joints in URDF order)
    plate_enabled: bool
    plate_pose: np.ndarray            # contact-face centre x y z roll pitch yaw, normal = its +z
    plate_size: np.ndarray            # x y thickness, m
    measured_force: np.ndarray        # wrist sensor: the force on the tool, base axes, N
    goal_force: np.ndarray = None     # the consistent goal force w_a, base axes (None: no controller)
    goal_pose: tuple = None           # the consistent goal (position, quaternion xyzw) (Eq. 14)
    tcp_position: np.ndarray = None   # the TCP (lwr_tcp) of q; None: computed through the tree
    boxes: tuple = ()                 # physics.scene_boxes(): (centre, quaternion xyzw, size) or None
    tcp_quaternion: np.ndarray = None  # the TCP's orientation (xyzw) with tcp_position (the live view's tcp_pose)


def state_of(physics, controller=None):
    """The scene now, from an :class:`lwr_sim.physics.LwrPhysics` and optionally the
    :class:`lwr_hybrid_control.hybrid_controller.HybridController` that drives it (same process)."""
    enabled, pose = physics.surface
    # the F/T reading as published on ft_sensor/wrench (the sensor model's, noise and delay included)
    force = physics.sensor_rotation() @ physics.sensors.wrench[:3]
    tcp, tcp_quaternion = physics.tcp_pose()        # MuJoCo's, the tree's to 1e-12 m
    state = SceneState(time_ns=physics.steps * int(round(physics.config.control_period * 1e9)),
                       q=np.array(physics.q, float), plate_enabled=bool(enabled), plate_pose=np.array(pose, float),
                       plate_size=np.asarray(physics.config.surface_size, float), measured_force=force,
                       tcp_position=tcp, tcp_quaternion=tcp_quaternion, boxes=tuple(physics.scene_boxes()))
    if controller is not None:
        task = controller.kinestatic_filter
        if task is not None:
            state.goal_force = task.compliant_rotation @ controller.filtered_wrench[:3]
        position, quaternion = controller.filtered_goal
        state.goal_pose = (np.array(position, float), np.array(quaternion, float))
    return state


@dataclasses.dataclass
class MarkerSpec:
    """What one visualization_msgs/Marker says (frame lwr_base_link, namespace MARKER_NAMESPACE)."""
    id: int
    type: int = ARROW
    action: int = ADD
    position: tuple = (0.0, 0.0, 0.0)
    quaternion: tuple = (0.0, 0.0, 0.0, 1.0)
    scale: tuple = (1.0, 1.0, 1.0)
    colour: tuple = (1.0, 1.0, 1.0, 1.0)
    points: tuple = ()
    colours: tuple = ()


def _arrow(marker_id, start, force):
    if not float(np.linalg.norm(force)) >= FORCE_SHOWN:
        return MarkerSpec(marker_id, action=DELETE)
    end = np.asarray(start) + FORCE_SCALE * np.asarray(force)
    # ARROW from points: scale = shaft diameter, head diameter, head length
    diameter = ARROW_DIAMETER[marker_id]
    return MarkerSpec(marker_id, ARROW, scale=(diameter, 1.6 * diameter, 0.03), colour=COLOURS[marker_id],
                      points=(tuple(map(float, start)), tuple(map(float, end))))


def tcp_position(tree, state):
    if state.tcp_position is not None:
        return np.asarray(state.tcp_position, float)
    return tree.frame_poses(state.q)[TCP_FRAME][0]


_PLATES = {}                # (pose, size) -> plate marker: the plate moves seldom


def _plate(pose, size):
    key = tuple(map(float, pose)) + tuple(map(float, size))
    marker = _PLATES.get(key)
    if marker is None:
        face, R = spatial.pose_from_xyzrpy(pose, 'plate_pose')
        centre = face - R[:, 2] * (size[2] / 2)       # the face is the box's +z side
        marker = MarkerSpec(PLATE, CUBE, position=tuple(map(float, centre)),
                            quaternion=tuple(map(float, spatial.matrix_to_quaternion(R))),
                            scale=tuple(map(float, size)), colour=COLOURS[PLATE])
        if len(_PLATES) < 64:
            _PLATES[key] = marker
    return dataclasses.replace(marker)


def markers(state, tree):
    """[MarkerSpec] of ``state``: plate, measured force, goal force, goal axes, goal position.
    Every id is present in every array (ADD or DELETE), so a viewer scrubbing a recording never
    keeps a stale marker."""
    out = []
    if state.plate_enabled:
        out.append(_plate(state.plate_pose, state.plate_size))
    else:
        out.append(MarkerSpec(PLATE, action=DELETE))
    for k, box in enumerate(state.boxes):            # every id every time: no stale box
        if box is None:
            out.append(MarkerSpec(BOX_ID + k, action=DELETE))
        else:
            centre, quaternion, size = box
            out.append(MarkerSpec(BOX_ID + k, CUBE, position=tuple(map(float, centre)),
                                  quaternion=tuple(map(float, quaternion)), scale=tuple(map(float, size)),
                                  colour=BOX_COLOUR))
    tcp = tcp_position(tree, state)
    out.append(_arrow(MEASURED_FORCE, tcp, state.measured_force))
    out.append(_arrow(GOAL_FORCE, tcp, state.goal_force if state.goal_force is not None else np.zeros(3)))
    if state.goal_pose is None:
        out += [MarkerSpec(GOAL_AXES, action=DELETE), MarkerSpec(GOAL_POSITION, action=DELETE)]
    else:
        position = tuple(map(float, state.goal_pose[0]))
        quaternion = tuple(map(float, state.goal_pose[1]))
        points, colours = [], []
        for k in range(3):
            tip = [0.0, 0.0, 0.0]
            tip[k] = GOAL_AXIS_LENGTH
            points += [(0.0, 0.0, 0.0), tuple(tip)]
            colours += [_AXIS_COLOURS[k]] * 2
        out.append(MarkerSpec(GOAL_AXES, LINE_LIST, position=position, quaternion=quaternion,
                              scale=(0.004, 0.0, 0.0), colour=(1.0, 1.0, 1.0, 1.0),
                              points=tuple(points), colours=tuple(colours)))
        out.append(MarkerSpec(GOAL_POSITION, SPHERE, position=position, quaternion=quaternion,
                              scale=(GOAL_SPHERE,) * 3, colour=COLOURS[GOAL_POSITION]))
    return out
