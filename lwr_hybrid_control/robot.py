"""The controller's Pinocchio model of the LWR4 (Sec. II-A/B of the paper).

Symbols follow the paper: ``q`` link positions, ``theta`` motor positions, ``K`` joint stiffness,
``q_bar`` the auxiliary link position of the flexible-joint impedance controller, ``p``/``R`` the
tool centre point pose, ``J`` its Jacobian, ``g`` the gravity vector, ``M`` the inertia matrix.

The model is read from the single robot description (``lwr_sim/description/lwr4.urdf``). The tool
below the force/torque sensor is part of the model (its weight is in ``g``); its mass and centre
of mass are also exposed so that the controller can remove the tool's weight from the sensor
reading (DESIGN.md: a hanging tool reads its weight).

``update(q)`` is the 1 kHz hot path: one Pinocchio pass per quantity, results cached on the
object (``p``/``R`` are views of the TCP frame's placement in the hot-path data, overwritten in
place by each update; ``J``, ``g``, ``M_inv`` are replaced by each update; copy what you need to
keep across updates).
"""
import math
import xml.etree.ElementTree as ElementTree

import numpy as np
import pinocchio as pin

from . import resources, spatial

#: Frames of the robot description (DESIGN.md).
TCP_FRAME = 'lwr_tcp'
SENSOR_FRAME = 'lwr_ft_sensor'


def _load_default_joint_stiffness():
    """``joint_stiffness`` of config/controller.yaml (the one place of that constant)."""
    parameters = resources.load_node_parameters('controller.yaml', 'controller')
    return parameters['joint_stiffness']


def _origin_transform(element):
    """Rigid transform of a URDF ``<origin>`` element (identity when absent)."""
    if element is None:
        return np.zeros(3), np.eye(3)
    xyz = [float(v) for v in element.get('xyz', '0 0 0').split()]
    rpy = [float(v) for v in element.get('rpy', '0 0 0').split()]
    return np.array(xyz), spatial.rpy_to_matrix(rpy)


def subtree_mass_properties(urdf_path, root_link):
    """Mass and centre of mass (in ``root_link``'s frame) of ``root_link`` and everything below it.

    Used for the tool hanging below the F/T sensor's measuring frame. Only fixed joints are
    expected below that frame; movable joints are taken at their zero position.
    """
    tree = ElementTree.parse(urdf_path).getroot()
    links = {link.get('name'): link for link in tree.findall('link')}
    if root_link not in links:
        raise ValueError(f'link {root_link!r} is not in {urdf_path}')
    children = {}
    for joint in tree.findall('joint'):
        parent = joint.find('parent').get('link')
        children.setdefault(parent, []).append(joint)

    mass, first_moment = 0.0, np.zeros(3)
    stack = [(root_link, np.zeros(3), np.eye(3))]  # link, its origin and axes in root_link
    while stack:
        name, p_link, R_link = stack.pop()
        inertial = links[name].find('inertial')
        if inertial is not None and inertial.find('mass') is not None:
            m = float(inertial.find('mass').get('value'))
            c_local, _ = _origin_transform(inertial.find('origin'))
            mass += m
            first_moment += m * (p_link + R_link @ c_local)
        for joint in children.get(name, []):
            p_joint, R_joint = _origin_transform(joint.find('origin'))
            stack.append((joint.find('child').get('link'), p_link + R_link @ p_joint, R_link @ R_joint))
    com = first_moment / mass if mass > 0.0 else np.zeros(3)
    return mass, com


class RobotModel:
    """Kinematics and dynamics of the LWR4 at the link side, plus the flexible-joint ``q_bar``.

    Parameters
    ----------
    urdf_path : str, optional
        Robot description (default: the project's single URDF).
    joint_stiffness : array (7,), optional
        Diagonal of the joint stiffness K [Nm/rad] the controller assumes for ``q_bar``; it must
        match the plant's. Default: ``joint_stiffness`` of config/controller.yaml.
    tcp_frame, sensor_frame : str
        Frames of the tool centre point and of the F/T sensor's measuring frame.
    """

    def __init__(self, urdf_path=None, joint_stiffness=None, tcp_frame=TCP_FRAME, sensor_frame=SENSOR_FRAME):
        self.urdf_path = str(urdf_path or resources.urdf_path())
        self.model = pin.buildModelFromUrdf(self.urdf_path)
        self.data = self.model.createData()
        self._ik_data = self.model.createData()  # IK never disturbs the cached hot-path results
        self.n = self.model.nv
        if self.model.nq != self.n:
            raise ValueError(f'only revolute/prismatic joints are supported (nq={self.model.nq}, nv={self.n})')
        self.joint_names = [self.model.names[i] for i in range(1, self.model.njoints)]
        self.lower_limits = np.array(self.model.lowerPositionLimit, dtype=float)
        self.upper_limits = np.array(self.model.upperPositionLimit, dtype=float)
        self.effort_limits = np.array(self.model.effortLimit, dtype=float)
        self.velocity_limits = np.array(self.model.velocityLimit, dtype=float)

        for frame in (tcp_frame, sensor_frame):
            if not self.model.existFrame(frame):
                raise ValueError(f'frame {frame!r} is not in the robot description {self.urdf_path}')
        self.tcp_frame, self.sensor_frame = tcp_frame, sensor_frame
        self._tcp_id = self.model.getFrameId(tcp_frame)
        self._sensor_id = self.model.getFrameId(sensor_frame)
        self.tool_mass, self.tool_com = subtree_mass_properties(self.urdf_path, sensor_frame)
        self.gravity_vector = np.array(self.model.gravity.linear, dtype=float)

        if joint_stiffness is None:
            joint_stiffness = _load_default_joint_stiffness()
        self.set_joint_stiffness(joint_stiffness)

        # the sensor frame is rigidly attached to the TCP's body: one constant transform
        if self.model.frames[self._tcp_id].parentJoint == self.model.frames[self._sensor_id].parentJoint:
            tcp_in_joint = self.model.frames[self._tcp_id].placement
            sensor_in_joint = self.model.frames[self._sensor_id].placement
            sensor_in_tcp = tcp_in_joint.actInv(sensor_in_joint)
            self._R_tcp_sensor = np.array(sensor_in_tcp.rotation)
            self._p_tcp_sensor = np.array(sensor_in_tcp.translation)
            self._sensor_aligned = bool(np.array_equal(self._R_tcp_sensor, np.eye(3)))
            self.sensor_aligned = self._sensor_aligned          # the sensor's axes are the TCP's
            self.sensor_offset = tuple(self._p_tcp_sensor.tolist())   # TCP -> sensor origin, TCP axes
        else:
            raise ValueError(f'{tcp_frame!r} and {sensor_frame!r} must be on the same body')

        # cached results of update(q) (overwritten in place by every update): p and R are views of
        # the TCP frame's placement in self.data, which update() recomputes in place (no copy per
        # period); identity until the first update
        self.q = np.full(self.n, np.nan)
        placement = self.data.oMf[self._tcp_id]
        self.p, self.R = placement.translation, placement.rotation
        self.J = np.zeros((6, self.n))
        self.g = np.zeros(self.n)
        self.M_inv = np.zeros((self.n, self.n))
        self._q_bar_step = np.empty(self.n)  # q_bar's step buffer

    # ----------------------------------------------------------------------------------------
    def set_joint_stiffness(self, joint_stiffness):
        """Set K (diagonal, Nm/rad, all > 0)."""
        K = spatial.as_finite_vector(joint_stiffness, self.n, 'joint_stiffness')
        if np.any(K <= 0.0):
            raise ValueError(f'joint_stiffness must be > 0 for every joint, got {K.tolist()}')
        self.K = K
        self.K_inv = 1.0 / K

    def gravity(self, q):
        """g(q) [Nm] (a fresh array; the hot path uses the cached ``g`` of :meth:`update`)."""
        return np.array(pin.computeGeneralizedGravity(self.model, self._ik_data, np.asarray(q, dtype=float)))

    def q_bar(self, theta, q_init=None, tol=1e-10, max_iter=10):
        """Auxiliary link position q̄(θ) at the static equilibrium K(θ − q̄) = g(q̄) (Sec. II-B, [17]).

        Fixed-point iteration of the contraction T(q) = θ − K⁻¹ g(q) (a contraction because K
        dominates the gravity stiffness ∂g/∂q), warm-started at ``q_init`` (default θ). Returns
        the last iterate q̄ₖ at which g was evaluated, once its step |T(q̄ₖ) − q̄ₖ|₂ < tol (so also
        in the ∞-norm); its distance to the exact fixed point is below tol / (1 − L),
        L = |K⁻¹ ∂g/∂q| ≪ 1. ``self.data.g`` always holds g(q̄ₖ) on return (see
        ``update(..., gravity_is_current=True)``). After ``max_iter`` evaluations the last
        iterate is returned as is; its step is kept in ``self.q_bar_residual`` either way.
        """
        theta = np.asarray(theta, dtype=float)
        q = np.array(theta if q_init is None else q_init, dtype=float)   # never the caller's array
        return self.q_bar_owned(theta, q, tol, max_iter)

    def q_bar_owned(self, theta, q, tol=1e-10, max_iter=10):
        """:meth:`q_bar` for the hot path: ``theta`` a float array (n,), the start ``q`` a float
        array (n,) the caller gives away (it may be returned as q̄ itself; no copy)."""
        model, data, K_inv = self.model, self.data, self.K_inv
        tol_sq = tol * tol
        step_sq = np.inf
        q_next, step = np.empty(self.n), self._q_bar_step     # (q_next may be returned: a new array)
        gravity = pin.computeGeneralizedGravity
        for iteration in range(max_iter):
            np.multiply(K_inv, gravity(model, data, q), out=q_next)
            np.subtract(theta, q_next, out=q_next)            # T(q) = θ − K⁻¹ g(q)
            np.subtract(q_next, q, out=step)
            step_sq = step.dot(step)
            if step_sq < tol_sq or iteration == max_iter - 1:
                break                       # q is the iterate whose g is in data.g
            q, q_next = q_next, q
        self.q_bar_residual = math.sqrt(step_sq)
        return q

    def update(self, q, gravity_is_current=False):
        """Compute and cache (one Pinocchio pass each) at link position q: the TCP pose ``p``,
        ``R``, its Jacobian ``J`` (6 x n, LOCAL_WORLD_ALIGNED: base axes at the TCP, rows
        [v; w]), ``g``, the inertia ``M`` (kept in ``data``, property) and ``M_inv`` (from M's
        Cholesky factors). ``gravity_is_current=True`` skips g when ``self.data.g`` already holds
        g(q) (right after :meth:`q_bar` returned this q). The sensor frame pose ``p_sensor``,
        ``R_sensor`` follows from the TCP pose by a constant transform.
        """
        model, data = self.model, self.data
        # M(q) into data.M; in the WORLD convention CRBA's forward pass is computeJointJacobians'
        # (the joints' placements data.oMi and Jacobians data.J, bit for bit): one pass less
        pin.crba(model, data, q, pin.Convention.WORLD)
        pin.updateFramePlacement(model, data, self._tcp_id)   # p, R: views of this placement
        self.J = pin.getFrameJacobian(model, data, self._tcp_id, pin.LOCAL_WORLD_ALIGNED)
        pin.cholesky.decompose(model, data)                 # M = U D Uᵀ
        self.M_inv = pin.cholesky.computeMinv(model, data)
        if not gravity_is_current:
            pin.computeGeneralizedGravity(model, data, q)
        self.g = np.array(data.g)
        self.q = q

    @property
    def M(self):
        """M(q) of the last :meth:`update` (a copy; full symmetric matrix)."""
        return np.array(self.data.M)

    @property
    def R_sensor(self):
        """Rotation of the sensor frame at the last :meth:`update` (read-only use)."""
        return self.R if self._sensor_aligned else self.R.dot(self._R_tcp_sensor)

    @property
    def p_sensor(self):
        """Position of the sensor frame's origin at the last :meth:`update`."""
        return self.p + self.R.dot(self._p_tcp_sensor)

    def forward_kinematics(self, q, frame=None):
        """(position, rotation) of ``frame`` (default the TCP) at q, without touching the cache."""
        frame_id = self._tcp_id if frame is None else self.model.getFrameId(frame)
        pin.framesForwardKinematics(self.model, self._ik_data, np.asarray(q, dtype=float))
        placement = self._ik_data.oMf[frame_id]
        return np.array(placement.translation), np.array(placement.rotation)

    def within_limits(self, q, margin=0.0):
        q = np.asarray(q, dtype=float)
        return bool(np.all(q >= self.lower_limits + margin) and np.all(q <= self.upper_limits - margin))

    def inverse_kinematics(self, position, rotation, q_init, tol=1e-10, max_iter=200, damping=1e-3,
                           restarts=8, seed=0):
        """Joint position reaching the TCP pose (position, rotation), within the joint limits.

        Damped least squares on the error [p − p_d; log(R R_dᵀ)] (base axes), each iterate
        clamped to the limits; restarts from seeded random configurations when a run stalls.
        Raises ValueError when no run reaches ``tol`` (unreachable pose, or outside the limits).
        """
        p_d = spatial.as_finite_vector(position, 3, 'position')
        R_d = spatial.validate_rotation(rotation)
        q0 = spatial.as_finite_vector(q_init, self.n, 'q_init')
        model, data, frame_id = self.model, self._ik_data, self._tcp_id
        lower, upper = self.lower_limits, self.upper_limits
        rng = np.random.default_rng(seed)
        best_error, damping_sq = np.inf, damping * damping
        for attempt in range(restarts + 1):
            q = np.clip(q0, lower, upper) if attempt == 0 else rng.uniform(0.8 * lower, 0.8 * upper)
            for _ in range(max_iter):
                pin.framesForwardKinematics(model, data, q)
                placement = data.oMf[frame_id]
                error = np.concatenate((placement.translation - p_d, pin.log3(placement.rotation @ R_d.T)))
                norm = np.abs(error).max()
                best_error = min(best_error, norm)
                if norm < tol:
                    return q
                pin.computeJointJacobians(model, data, q)
                J = pin.getFrameJacobian(model, data, frame_id, pin.LOCAL_WORLD_ALIGNED)
                # the orientation error's rate is J_w q̇ up to the (near-identity) log Jacobian
                dq = J.T @ np.linalg.solve(J @ J.T + damping_sq * np.eye(6), error)
                q = np.clip(q - dq, lower, upper)
        raise ValueError(f'pose unreachable within the joint limits: position {p_d.tolist()}, '
                         f'best residual {best_error:.3g} after {restarts + 1} attempts')
