"""The plant (lwr_sim.physics): kinematics/dynamics against Pinocchio, elastic joints (Eq. 1-3)
against an exact solution, integrator convergence, F/T sign convention, contact, brakes."""
import dataclasses
import re
import warnings

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from lwr_hybrid_control import resources, spatial
from lwr_sim import physics
from lwr_sim.physics import LwrPhysics, SimConfig
from numerics import EPS

G = 9.81


@pytest.fixture(scope='module')
def plant():
    return LwrPhysics()


def _world_force(p, wrench):
    return p.sensor_rotation() @ wrench[:3]


# ---------------------------------------------------------------------------- model vs Pinocchio
def test_link_dynamics_and_frames_match_pinocchio(plant):
    """M(q) (link block), g(q), lwr_tcp and lwr_ft_sensor poses agree with Pinocchio: to the
    rotor bodies' mass (the model's one difference) and both libraries' rounding."""
    pm = pin.buildModelFromUrdf(resources.urdf_path())
    pd = pm.createData()
    m = plant.model
    d = mujoco.MjData(m)
    link, rotor = plant.link_dofs, plant.rotor_dofs
    tcp_frame, sensor_frame = pm.getFrameId('lwr_tcp'), pm.getFrameId('lwr_ft_sensor')
    rng = np.random.default_rng(7)
    M = np.zeros((m.nv, m.nv))
    # the 7 rotor bodies of physics.ROTOR_MASS (1e-12 kg) within the reach (1.35 m) of every
    # axis: Σ m_r r² in M, Σ m_r |g| r in g (a modelling difference, not rounding)
    reach, weight_scale = 1.35, sum(m.body_mass) * G * 1.35
    rotor_inertia = 7 * physics.ROTOR_MASS * reach ** 2
    rotor_weight = 7 * physics.ROTOR_MASS * G * reach
    # the two libraries' rounding: CRBA / RNEA over 7 bodies (42 eps of |M|, of Σ m |g| r), and
    # forward kinematics over 7 joints + 3 frames (10 × 25 eps on |p| + 1 m), for each of them
    fk = 2 * 10 * 25 * EPS * (reach + 1.0)
    for _ in range(15):
        q = rng.uniform(plant.joint_lower_limits, plant.joint_upper_limits)
        d.qpos[:] = 0.0
        d.qpos[plant._q_adr] = q
        d.qpos[plant._th_adr] = rng.normal(size=7)      # rotor angles must not matter
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, M)
        Mp = pin.crba(pm, pd, q)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        assert np.abs(M[np.ix_(link, link)] - Mp).max() <= rotor_inertia + 2 * 42 * EPS * np.abs(Mp).max()
        # rotors: armature only, coupling to the links only through the 1e-12 kg rotor bodies
        rotor_diagonal = np.diag(M[np.ix_(rotor, rotor)])
        assert (np.abs(rotor_diagonal - plant.config.rotor_inertia).max()
                <= rotor_inertia + 4 * EPS * rotor_diagonal.max())
        assert np.abs(M[np.ix_(link, rotor)]).max() <= rotor_inertia
        gp = pin.computeGeneralizedGravity(pm, pd, q)
        assert np.abs(d.qfrc_bias[link] - gp).max() <= rotor_weight + 2 * 42 * EPS * weight_scale
        assert np.abs(plant.gravity_torques(q) - gp).max() <= rotor_weight + 2 * 42 * EPS * weight_scale
        pin.framesForwardKinematics(pm, pd, q)
        tcp = pd.oMf[tcp_frame]
        sensor = pd.oMf[sensor_frame]
        assert np.abs(d.xpos[plant._tcp_id] - tcp.translation).max() <= fk
        assert np.abs(d.xmat[plant._tcp_id].reshape(3, 3) - tcp.rotation).max() <= fk
        assert np.abs(d.site_xpos[plant._site_id] - sensor.translation).max() <= fk
        assert np.abs(d.site_xmat[plant._site_id].reshape(3, 3) - sensor.rotation).max() <= fk
        J = plant.tcp_jacobian(q)
        Jp = pin.computeFrameJacobian(pm, pd, q, tcp_frame, pin.LOCAL_WORLD_ALIGNED)
        assert np.abs(J - Jp).max() <= 2 * fk              # axes and levers from the FK, crossed


def test_model_structure(plant):
    """Elasticity only through the tendons; only the ball collides; torque limits from the URDF."""
    m = plant.model
    link, rotor = plant.link_dofs, plant.rotor_dofs
    for array in (m.dof_damping, m.dof_frictionloss, m.dof_armature):
        assert np.all(array[link] == 0.0)
    np.testing.assert_array_equal(m.dof_armature[rotor], plant.config.rotor_inertia)       # copied numbers
    np.testing.assert_array_equal(m.dof_damping[rotor], plant.config.motor_viscous_friction)
    np.testing.assert_array_equal(m.dof_frictionloss[rotor], plant.config.motor_coulomb_friction)
    assert np.all(m.jnt_limited[m.dof_jntid[link]])
    np.testing.assert_array_equal(plant.torque_limits, [176, 176, 100, 100, 100, 38, 38])
    colliding = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, i) for i in range(m.ngeom)
                 if m.geom_contype[i] or m.geom_conaffinity[i]]
    assert colliding == []                        # no automatic contacts: only the explicit pairs
    # the tool with the plate and with each box of the hole fixture (test_hole_fixture.py)
    pairs = [{m.pair_geom1[i], m.pair_geom2[i]} for i in range(m.npair)]
    assert pairs[0] == {plant._ball_geom, plant._plate_geom}
    assert all(plant._ball_geom in pair for pair in pairs)
    assert {g for pair in pairs[1:] for g in pair} - {plant._ball_geom} == plant._hole_geoms
    assert len(plant._hole_geoms) == 13           # 4 x (upper wall, chamfer, lower wall) + floor
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert m.geom_size[plant._ball_geom][0] == 0.015
    ball = plant.data.geom_xpos[plant._ball_geom]
    # the ball's and the TCP's placement: MuJoCo's forward kinematics of one chain, each rounded
    np.testing.assert_allclose(ball, plant.tcp_pose()[0], rtol=0, atol=2 * 10 * 25 * EPS * (1.35 + 1.0))
    # tendon k: theta_k with +1, q_k with -1
    for k in range(7):
        adr, num = m.tendon_adr[k], m.tendon_num[k]
        coefs = {int(m.wrap_objid[adr + i]): m.wrap_prm[adr + i] for i in range(num)}
        assert coefs == {int(m.dof_jntid[rotor[k]]): 1.0, int(m.dof_jntid[link[k]]): -1.0}


def test_defaults_mirror_config_file():
    """SimConfig() and config/sim.yaml agree; the yaml holds only SimConfig or node keys."""
    values = resources.load_node_parameters('sim.yaml', 'lwr_sim')
    names = {f.name for f in dataclasses.fields(SimConfig)}
    assert set(values) - names == {'lockstep', 'real_time_factor', 'command_timeout',
                                   'republish_period', 'disturbance_point', 'clock_period',
                                   'foxglove', 'foxglove_host', 'foxglove_port', 'view_rate', 'ros_scene'}
    assert SimConfig.from_yaml() == SimConfig()


@pytest.mark.parametrize('field, value, message', [
    ('physics_substeps', float('nan'), 'physics_substeps must be an integer'),     # was 'cannot convert float NaN'
    ('physics_substeps', float('inf'), 'physics_substeps must be an integer'),     # was OverflowError
    ('contact_solimp', (0.95, 0.99, 0.001, 7.0, 2.0), 'midpoint'),                   # was passed to MuJoCo
    ('contact_solimp', (0.95, 0.99, 0.001, 0.5, -5.0), 'power >= 1'),
    ('control_period', 10 ** 400, 'control_period must be finite'),                 # was OverflowError
    pytest.param('physics_substeps', 10 ** 5000, 'physics_substeps must be an integer in .* got an integer of ~5001 digits',
                 id='substeps-5001-digits'),
    ('tool_mass', 10 ** 400, 'tool_mass must be finite'),
    ('surface_friction', 'high', 'surface_friction must be a number'),
])
def test_config_values_refused_naming_the_field(field, value, message):
    with pytest.raises(ValueError, match=message):
        SimConfig(**{field: value})


def test_unreachable_poses_and_limits_are_reported_in_plain_numbers():
    """np.round overflowed near 1.8e308 (the message said inf, with a RuntimeWarning) and numpy
    scalars showed as np.float64(...); a pose 1e308 m away went into the IK iterations."""
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        with pytest.raises(ValueError, match=re.escape('initial_tcp_pose [5.0, 0.0, 0.0, 0.0, 0.0, 0.0] '
                                                       'is not reachable')):
            LwrPhysics(SimConfig(initial_tcp_pose=[5, 0, 0, 0, 0, 0]))
        with pytest.raises(ValueError, match=re.escape('[1e+308, 0.0, 0.0, 0.0, 0.0, 0.0] is not reachable '
                                                       'within the joint limits: 1e+308 m from the base')):
            LwrPhysics(SimConfig(initial_tcp_pose=[1e308, 0, 0, 0, 0, 0]))
        with pytest.raises(ValueError, match=re.escape('outside the joint limits: [1e+308, 1e+308')):
            LwrPhysics().reset([1e308] * 7)


def test_a_disturbance_beyond_the_range_is_refused_by_the_core_too():
    """The node refused it; LwrPhysics.set_disturbance accepted [1e308, 1e308, 0, ...] and the
    next step stopped the physics ('simulation diverged')."""
    p = LwrPhysics()
    p.set_disturbance([0.0, 0.0, 5.0, 0.0, 0.0, 0.0])
    for wrench in ([1e308, 1e308, 0, 0, 0, 0], [1000.5, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 101.0]):
        with pytest.raises(ValueError, match='disturbance wrench .* beyond 1000 N or 100 Nm'):
            p.set_disturbance(wrench)
    np.testing.assert_array_equal(p.disturbance, [0.0, 0.0, 5.0, 0.0, 0.0, 0.0])      # the last good one
    p.step(p.gravity_torques())
    assert np.isfinite(p.q).all()


def test_config_validation():
    with pytest.raises(ValueError, match='joint_stiffness'):
        SimConfig(joint_stiffness=[1e4] * 6)
    with pytest.raises(ValueError, match='rotor_inertia'):
        SimConfig(rotor_inertia=[0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.0])
    with pytest.raises(ValueError, match='tool_mass'):
        SimConfig(tool_mass=-1.0)
    with pytest.raises(ValueError, match='surface_pose'):
        SimConfig(surface_pose=[0, 0, 0, 0, 0])
    with pytest.raises(ValueError, match='physics_substeps'):
        SimConfig(physics_substeps=0)
    with pytest.raises(ValueError, match='NaN'):
        SimConfig(joint_damping=[1, 1, 1, 1, 1, 1, float('nan')])
    with pytest.raises(ValueError, match='unknown'):
        SimConfig.from_dict({'joint_stifness': [1.0] * 7})
    assert SimConfig.from_dict({'initial_tcp_pose': []}).initial_tcp_pose is None
    with pytest.raises(ValueError, match='joint limits'):
        LwrPhysics(SimConfig(initial_joint_positions=[0, 3.0, 0, 0, 0, 0, 0]))


# ---------------------------------------------------------------------------- dynamics
def test_zero_torque_falls_under_gravity():
    p = LwrPhysics()
    z0 = p.tcp_pose()[0][2]
    potential0 = _potential_energy(p)
    for _ in range(300):
        p.step(np.zeros(7))
    assert p.tcp_pose()[0][2] < z0 - 0.05                     # the tool drops
    assert _potential_energy(p) < potential0 - 5.0            # J: it really fell
    assert np.abs(p.q - p.q0).max() > 0.1


def _potential_energy(p):
    m, d = p.model, p.data
    return float(np.sum(m.body_mass * G * d.xipos[:, 2]))


@pytest.mark.parametrize('q0', [None, [0.3, -0.4, 0.5, 1.3, -0.6, -0.9, 0.4]])
def test_gravity_torques_through_elastic_joints_hold_still(q0):
    """theta0 = q0 + K^-1 g(q0), tau_m = g(q0): link drift < 1e-4 rad over 2 s."""
    p = LwrPhysics()
    p.reset(q0)
    g = p.gravity_torques(p.q0)
    # θ₀ = q₀ + g/K rounds by eps |θ₀|; θ − q by eps |θ| again; K (θ − q) once more (eps |g|)
    theta_rounding = 2 * EPS * np.abs(p.theta)
    np.testing.assert_allclose(p.tau_J, g, rtol=0,
                               atol=(p.joint_stiffness * theta_rounding).max() + 2 * EPS * np.abs(g).max())
    np.testing.assert_allclose(p.theta - p.q, g / p.joint_stiffness, rtol=0, atol=theta_rounding.max() + EPS * np.abs(
        g / p.joint_stiffness).max())                          # Eq. 3 at rest = gravity
    for _ in range(2000):
        p.step(g)
    assert np.abs(p.q - p.q0).max() < 1e-4
    assert np.abs(p.q_dot).max() < 1e-4
    assert p.time == pytest.approx(2.0, abs=EPS * 2.0)         # steps * control_period: one rounding


def _expm(A):
    """Matrix exponential (scaling and squaring, Taylor): exact to ~1e-14 for these sizes."""
    norm = np.linalg.norm(A, 1)
    squarings = max(0, int(np.ceil(np.log2(norm / 0.25)))) if norm > 0 else 0
    X = A / 2 ** squarings
    term, result = np.eye(len(A)), np.eye(len(A))
    for k in range(1, 25):
        term = term @ X / k
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


def _one_joint(I, B, K, D, c, substeps, integrator=None):
    """One link (inertia I about its axis, no gravity) on an elastic joint built by
    physics.add_elastic_joint, with the simulator's integrator at 1 ms / substeps: (model, data,
    (q, theta) qpos addresses, (q, theta) dof addresses)."""
    spec = mujoco.MjSpec()
    spec.option.gravity = [0.0, 0.0, 0.0]
    spec.option.integrator = physics.INTEGRATORS[integrator or SimConfig().integrator]
    spec.option.timestep = 1e-3 / substeps
    base = spec.worldbody.add_body(name='base')
    link = base.add_body(name='link', pos=[0, 0, 0.1])
    link.explicitinertial = True
    link.mass = 1.0
    link.inertia = [I, I, I]
    link.add_joint(name='lwr_joint_1', type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
    physics.add_elastic_joint(spec, 'lwr_joint_1', 1, K, D, B, c, 0.0)
    physics.add_motor(spec, 1, 100.0)
    m = spec.compile()
    jq, jt = m.joint('lwr_joint_1'), m.joint('lwr_motor_1')
    return m, mujoco.MjData(m), (jq.qposadr[0], jt.qposadr[0]), (jq.dofadr[0], jt.dofadr[0])


def _exact_two_mass(I, B, K, D, c):
    """Eq. 1-3 of one joint as x' = A x, x = [q, theta, qd, thetad, tau] (tau held)."""
    A = np.zeros((5, 5))
    A[0, 2] = A[1, 3] = 1.0
    A[2] = [-K / I, K / I, -D / I, D / I, 0.0]                       # I qdd = tau_J
    A[3] = [K / B, -K / B, D / B, -(D + c) / B, 1.0 / B]             # B thdd = tau - tau_J - c thd
    return A


# the wrist-like stiff joint (the arm's highest mode: joint 7 with the light tool, ~800 Hz) and a
# big joint (~35 Hz); (I, B, K, D, c)
WRIST = (2e-4, 0.06, 5e3, 0.2, 0.1)
BIG = (1.5, 0.4, 1.5e4, 12.0, 0.5)


@pytest.mark.parametrize('joint', [BIG, WRIST], ids=['big', 'wrist'])
def test_a_substep_is_semi_implicit_euler_of_eq_1_to_3(joint):
    """MuJoCo's implicitfast sub-step on the elastic joint IS the recurrence
    (M + h diag(D_v)) a = f(x, v), v' = v + h a, q' = q + h v' of Eq. 1-3 (M = diag(I, B + rotor
    body); D_v = d(-f)/dv, the joint damping D between link and rotor and the motor friction c on
    the rotor, implicit on its diagonal only: MuJoCo's velocity derivative keeps the sparsity of
    the kinematic tree, and link and rotor are siblings). 400 sub-steps after a 1 Nm torque step
    agree to rounding (each sub-step a 2x2 solve and a few products, ~10 eps relative; the states
    grow ~linearly, so 400 x 10 eps of the largest value). A wrong K, D, sign or B, the full D_v
    implicit or none of it is off by orders of magnitude (1e-4 to 1e3 here)."""
    I, B, K, D, c = joint
    h, tau = 2.5e-4, 1.0
    m, d, (qa, ta), (qv, tv) = _one_joint(*joint, 4)
    M = np.diag([I, B + physics.ROTOR_MASS])                    # the rotor body's inertia 1e-12
    Dv = np.diag([D, D + c])
    x, v = np.zeros(2), np.zeros(2)
    d.ctrl[0] = tau
    worst = scale = 0.0
    for _ in range(100):
        mujoco.mj_step(m, d, 4)
        for _ in range(4):
            tau_J = K * (x[1] - x[0]) + D * (v[1] - v[0])
            f = np.array([tau_J, tau - tau_J - c * v[1]])
            v = v + h * np.linalg.solve(M + h * Dv, f)
            x = x + h * v
        mine = np.array([d.qpos[qa], d.qpos[ta], d.qvel[qv], d.qvel[tv]])
        worst = max(worst, np.abs(mine - np.r_[x, v]).max())
        scale = max(scale, np.abs(np.r_[x, v]).max())
    assert scale > 1e-3                                         # it moved: the check is not vacuous
    assert worst <= 400 * 10 * EPS * scale


def _discrete_elastic_mode(I, B, K, D, c=0.0, h=2.5e-4):
    """The elastic mode of one sub-step of the scheme above, closed form: with the implicit part
    of the damping the inertias are I' = I + h D, B' = B + h (D + c), the rest is symplectic Euler
    with explicit damping, so the mode (omega'^2 = K (1/I' + 1/B'), c' = D (1/I' + 1/B'), exact
    for c = 0) has |lambda|^2 = 1 - h c', cos(arg lambda) = (2 - h c' - (omega' h)^2) /
    (2 |lambda|); and the exact solution's exp((-zeta omega +- i omega_d) h)."""
    B = B + physics.ROTOR_MASS
    I_h, B_h = I + h * D, B + h * (D + c)
    omega2_h, c_h = K * (1 / I_h + 1 / B_h), D * (1 / I_h + 1 / B_h)
    radius = np.sqrt(1 - h * c_h)
    angle = np.arccos((2 - h * c_h - omega2_h * h * h) / (2 * radius))
    omega, c_e = np.sqrt(K * (1 / I + 1 / B)), D * (1 / I + 1 / B)
    zeta = c_e / (2 * omega)
    return (radius, angle), (np.exp(-zeta * omega * h), omega * np.sqrt(1 - zeta ** 2) * h), omega * h


def test_elastic_modes_frequency_and_damping_errors_of_the_integrator():
    """The method's error on an elastic mode, derived (_discrete_elastic_mode): symplectic Euler
    puts a mode's frequency high by ~(omega h)^2 / 24 and keeps its amplitude; the implicit
    damping adds h D to the inertias, which lowers it by ~h c_e / 2 and leaves the damping rate
    low by ~h c_e / 2 (c_e = 2 zeta omega). MuJoCo's sub-step has exactly these eigenvalues (its
    one-step map from unit states, to the rounding of a 4x4 eigenproblem, 1e-12). At the default
    0.25 ms: the wrist mode (omega h 1.25) +1.3 % in frequency (the two effects nearly cancel),
    11 % underdamped; the big joint's (omega h 0.054) -0.07 % and 0.16 %; both stable, the wrist
    mode's eigenvalues at |lambda| 0.89. (RK4 damped the wrist mode 18 % too much.)"""
    h = 2.5e-4
    for joint, frequency_error, damping_error in ((WRIST, (0.0, 0.02), (-0.12, -0.10)),
                                                  (BIG, (-1e-3, -5e-4), (-3e-3, -1e-3))):
        I, B, K, D, _ = joint
        m, d, _, _ = _one_joint(I, B, K, D, 0.0, 4)              # c = 0: D proportional to K
        Phi = np.empty((4, 4))
        for k in range(4):                                      # the system is linear: columns
            mujoco.mj_resetData(m, d)
            state = np.eye(4)[k]
            d.qpos[:2], d.qvel[:2] = state[:2], state[2:]
            mujoco.mj_step(m, d)
            Phi[:, k] = np.r_[d.qpos[:2], d.qvel[:2]]
        lam = max(np.linalg.eigvals(Phi), key=lambda z: z.imag)
        (radius, angle), (radius_x, angle_x), omega_h = _discrete_elastic_mode(I, B, K, D)
        assert abs(lam) == pytest.approx(radius, rel=1e-12, abs=0)
        assert np.angle(lam) == pytest.approx(angle, rel=1e-12, abs=0)
        freq = angle / angle_x - 1.0
        damp = np.log(radius) / np.log(radius_x) - 1.0
        assert frequency_error[0] < freq < frequency_error[1]
        assert damping_error[0] < damp < damping_error[1]
        assert radius < 1.0                                      # a damped mode stays damped


@pytest.mark.parametrize('joint', [BIG, WRIST], ids=['big', 'wrist'])
def test_elastic_joint_follows_the_exact_two_mass_solution(joint):
    """A 1 Nm torque step (its first sub-step centred as LwrPhysics.step does) against the exact
    solution of Eq. 1-3 over 0.1 s. tau_J's error is the elastic mode's (amplitude A = I/(I+B) Nm,
    the link's share of the step): the phase and amplitude errors per sub-step of the closed form
    (_discrete_elastic_mode) accumulated over the N = 400 sub-steps without crediting the decay,
    at most 2 A (the mode cannot grow): big joint 1.6e-2 Nm (measured 3.9e-3), wrist 6.6e-3
    (measured 1.3e-3, its phase lost but damped out within a few ms). The method is of first
    order: half the step, half the error (within 20 %)."""
    I, B, K, D, c = joint
    A = _exact_two_mass(I, B, K, D, c)
    E = _expm(A * 1e-3)

    def errors(substeps):
        m, d, (qa, ta), (qv, tv) = _one_joint(I, B, K, D, c, substeps)
        x = np.array([0.0, 0.0, 0.0, 0.0, 1.0])
        err_tau = err_pos = 0.0
        for k in range(100):
            d.ctrl[0] = 0.5 if k == 0 else 1.0
            mujoco.mj_step(m, d)
            d.ctrl[0] = 1.0
            mujoco.mj_step(m, d, substeps - 1)
            x = E @ x
            tau_j = K * (d.qpos[ta] - d.qpos[qa]) + D * (d.qvel[tv] - d.qvel[qv])
            err_tau = max(err_tau, abs(tau_j - (K * (x[1] - x[0]) + D * (x[3] - x[2]))))
            err_pos = max(err_pos, abs(d.qpos[qa] - x[0]), abs(d.qpos[ta] - x[1]))
        return err_tau, err_pos, x
    err_tau, err_pos, x = errors(4)
    assert x[0] > 1e-3                                    # it moved: the check is not vacuous
    amplitude = I / (I + B)
    (radius, angle), (radius_x, angle_x), _ = _discrete_elastic_mode(I, B, K, D, c)
    per_step = abs(angle - angle_x) + abs(np.log(radius) - np.log(radius_x))
    assert err_tau < amplitude * min(2.0, 400 * per_step)
    fine_tau, fine_pos, _ = errors(8)
    assert err_pos / fine_pos == pytest.approx(2.0, rel=0.2)
    if joint is BIG:                                      # the wrist's phase is lost at both steps
        assert err_tau / fine_tau == pytest.approx(2.0, rel=0.2)


def test_full_arm_integration_converges_at_first_order():
    """The default (implicitfast, 4 sub-steps) against a converged reference (RK4, 32 sub-steps),
    square-wave torques around g(q0) that excite the elastic modes, 0.3 s: the error halves with
    the step (8 and 16 sub-steps: first order, within 10 %), so it is the method's h-proportional
    error, at 0.25 ms 2.2e-4 rad and 0.13 Nm of tau_J (the 10 Nm square wave through the 34 Hz
    modes of joints 1-2); RK4 at 4 sub-steps was 1.2e-6 rad and 1.1e-3 Nm. Without the centred
    first sub-step (the new torque acting h/2 early) tau_J's error was 0.40 Nm."""
    def run(substeps, integrator='implicitfast'):
        p = LwrPhysics(SimConfig(physics_substeps=substeps, integrator=integrator))
        g = p.gravity_torques()
        amplitude = np.array([5.0, 10.0, 3.0, 5.0, 2.0, 1.0, 0.5])
        qs, taus = [], []
        for k in range(300):
            p.step(g + amplitude * (1 if (k // 20) % 2 == 0 else -1))
            qs.append(p.q)
            taus.append(p.tau_J)
        return np.array(qs), np.array(taus)
    q_ref, tau_ref = run(32, 'rk4')
    assert np.ptp(q_ref, axis=0).max() > 5e-3                       # it moved
    errors = []
    for substeps in (4, 8, 16):
        q, tau = run(substeps)
        errors.append((np.abs(q - q_ref).max(), np.abs(tau - tau_ref).max()))
    errors = np.array(errors)
    np.testing.assert_allclose(errors[:-1] / errors[1:], 2.0, rtol=0.1)
    assert errors[0, 0] < 2.5e-4 and errors[0, 1] < 0.15


def test_accepted_joint_stiffness_is_stable():
    """The live check (integration_growth at 1.15 x the time step, at most 1.01; sim_node.py)
    accepts joint 7 up to ~1.1e4 Nm/rad with the light tool at 0.25 ms (its mode at omega h ~ 1.8)
    and K = 1e3 everywhere; the plant at the largest accepted value and at 1e3 stays stable under
    1 s of square-wave torques (its largest speed and tau_J within 3 x the default plant's: 2 x with K 1e3), and a
    value the check refuses (1.3 x that) diverges within 0.3 s (ten times beyond, or non-finite):
    the check is neither blind nor far off."""
    p = LwrPhysics()
    K0, D0 = list(p.joint_stiffness), list(p.joint_damping)

    def accepted(K):
        return p.integration_growth(K, D0, p.tool_mass, 1.15) <= 1.01
    low, high = 5e3, 1e5                                           # K_7: accepted, refused
    assert accepted(K0) and not accepted(K0[:6] + [high])
    for _ in range(12):
        mid = (low * high) ** 0.5
        low, high = (mid, high) if accepted(K0[:6] + [mid]) else (low, mid)
    assert 9e3 < low < 1.3e4
    assert accepted([1e3] * 7)

    def excited(K, periods=1000):
        plant = LwrPhysics(SimConfig(joint_stiffness=K))
        g = plant.gravity_torques()
        amplitude = np.array([5.0, 10.0, 3.0, 5.0, 2.0, 1.0, 0.5])
        try:
            for k in range(periods):
                plant.step(g + amplitude * (1 if (k // 20) % 2 == 0 else -1))
        except RuntimeError:                                       # diverged
            return np.inf, np.inf
        return np.abs(plant.q_dot).max(), np.abs(plant.tau_J).max()
    speed, torque = excited(K0)                                   # the default plant's motion
    for K in (K0[:6] + [low], [1e3] * 7):
        largest_speed, largest_torque = excited(K)
        assert largest_speed < 3.0 * speed and largest_torque < 3.0 * torque
    largest_speed, largest_torque = excited(K0[:6] + [1.3 * low], periods=300)
    assert largest_speed > 10.0 * speed or largest_torque > 10.0 * torque


def test_a_step_starts_from_the_evaluation_of_its_state():
    """step() takes data's position and velocity stages as they are (mj_step2 for the first
    sub-step) and ends with mj_forward of the new state: bit-identical to the full pipeline,
    mj_step per sub-step and mj_forward at the end, also after a change of the scene between steps
    (a setter evaluates again). Its first sub-step holds the mean of the old and the new torque."""
    def run(full):
        p, tau0 = _pressed(0.2, gap=1e-3)
        m, d = p.model, p.data
        rng = np.random.default_rng(1)
        out = []
        for k in range(400):
            tau = np.clip(tau0 + rng.normal(scale=2.0, size=7), -p.torque_limits, p.torque_limits)
            if k == 200:
                p.set_surface(True, p.surface[1] + [0.0, 0.0, 2e-4, 0.0, 0.0, 0.0])
            if full:
                old = d.ctrl[p._motor_ids].copy()
                d.ctrl[p._motor_ids] = (old + tau) * 0.5
                mujoco.mj_step(m, d)
                d.ctrl[p._motor_ids] = tau
                mujoco.mj_step(m, d, p.config.physics_substeps - 1)
                mujoco.mj_forward(m, d)
            else:
                p.step(tau, checked=True)
            out.append(np.r_[d.qpos, d.qvel, d.sensordata])
            contacts = max(contacts, d.ncon) if k else d.ncon
        return np.array(out), contacts
    (mine, contacts), (full, _) = run(False), run(True)
    assert contacts == 1                                  # the ball touched the plate
    assert np.array_equal(mine, full)


def test_deterministic():
    rng = np.random.default_rng(3)
    torques = rng.normal(scale=5.0, size=(200, 7))
    runs = []
    for _ in range(2):
        p = LwrPhysics(SimConfig(surface_enabled=True))
        g = p.gravity_torques()
        p.set_disturbance([1.0, -2.0, 3.0, 0.1, 0.0, -0.1])
        for k, tau in enumerate(torques):
            if k == 100:
                p.set_disturbance(None)
            p.step(g + tau)
        runs.append((p.data.qpos.copy(), p.data.qvel.copy(), p.sensor_wrench(), p.time))
    a, b = runs
    assert all(np.array_equal(x, y) for x, y in zip(a[:3], b[:3])) and a[3] == b[3]


def test_step_validates_and_clips():
    p = LwrPhysics()
    with pytest.raises(ValueError, match='7 values'):
        p.step(np.zeros(6))
    with pytest.raises(ValueError, match='NaN'):
        p.step([0, 0, 0, float('nan'), 0, 0, 0])
    with pytest.raises(ValueError, match='NaN'):
        p.step([0, 0, 0, float('inf'), 0, 0, 0])
    assert p.steps == 0
    p.step(np.full(7, 1e4))
    np.testing.assert_array_equal(p.data.ctrl[p._motor_ids], p.torque_limits)       # clipped: the limits


# ---------------------------------------------------------------------------- F/T sensor
@pytest.mark.parametrize('q0', [None, [0.3, -0.4, 0.5, 1.3, -0.6, -0.9, 0.4]])
def test_sensor_at_rest_reads_tool_weight(q0):
    """Project sign: a hanging tool reads its weight m g pointing DOWN in the world, torque
    c x f about the sensor origin; the compensated reading is 0."""
    p = LwrPhysics()
    p.reset(q0)
    for _ in range(5):
        p.step(p.gravity_torques(p.q0))
    m_tool, com = 0.3, np.array([0.0, 0.0, 0.08])
    raw = p.sensor_wrench(compensated=False)
    R = p.sensor_rotation()
    weight_sensor = R.T @ np.array([0.0, 0.0, -m_tool * G])
    assert np.allclose(R @ raw[:3], [0.0, 0.0, -m_tool * G], atol=1e-6)
    assert np.allclose(raw[3:], np.cross(com, weight_sensor), atol=1e-6)
    assert np.abs(p.sensor_wrench()).max() < 1e-6                   # compensation on (default)
    # MuJoCo's own reading is the parent->child support force: opposite sign
    assert np.allclose(R @ p.raw_sensor_wrench()[:3], [0.0, 0.0, m_tool * G], atol=1e-6)
    # heavier tool: the compensation (still 0.3 kg) leaves the extra 0.7 kg as weight
    p.set_tool_mass(1.0)
    p.reset(q0)
    for _ in range(5):
        p.step(p.gravity_torques(p.q0))
    assert np.allclose(_world_force(p, p.sensor_wrench()), [0, 0, -0.7 * G], atol=1e-6)
    p.set_tool_compensation(True, mass=1.0)
    assert np.abs(p.sensor_wrench()).max() < 1e-6


def test_pressing_on_plate_reads_known_force():
    """The robot pushes 12 N down (tau = g + J^T f) onto a plate just under the ball: the plate
    pushes up with 12 N, the compensated sensor reads +12 N along world +z, penetration < 1 mm,
    no chatter."""
    p = LwrPhysics()
    tcp = p.tcp_pose()[0]
    p.set_surface(True, [tcp[0], tcp[1], tcp[2] - physics.BALL_RADIUS, 0.0, 0.0, 0.0])
    p.reset()
    press = np.array([0.0, 0.0, -12.0, 0.0, 0.0, 0.0])
    tau = p.gravity_torques() + p.tcp_jacobian().T @ press
    readings, contact = [], []
    for _ in range(1500):
        p.step(tau)
        readings.append(_world_force(p, p.sensor_wrench()))
        contact.append(p.contact_force_world())
    readings, contact = np.array(readings[-300:]), np.array(contact[-300:])
    assert np.allclose(contact.mean(0), [0.0, 0.0, 12.0], atol=0.05)
    assert np.allclose(readings.mean(0), [0.0, 0.0, 12.0], atol=0.05)
    assert readings.std(0).max() < 1e-3                              # no chatter
    penetration = tcp[2] - p.tcp_pose()[0][2]
    assert 0.0 < penetration < 1e-3
    # torque about the sensor origin: the contact force acts (on the axis) at the ball's bottom
    w = p.sensor_wrench()
    bottom = p.sensor_rotation().T @ (p.tcp_pose()[0] - np.array([0, 0, physics.BALL_RADIUS])
                                      - p.data.site_xpos[p._site_id])
    assert np.allclose(w[3:], np.cross(bottom, w[:3]), atol=0.02)
    # disabled: the ball falls through (no contact at all)
    p.set_surface(False)
    for _ in range(50):
        p.step(tau)
    assert p.data.ncon == 0 and np.all(p.contact_force_world() == 0.0)


def _pressed(friction=0.0, force=12.0, gap=0.0):
    """A plant pressing ``force`` N down (tau = g + J^T f, constant) on a plate ``gap`` below the
    ball, and that torque."""
    p = LwrPhysics(SimConfig(surface_friction=friction))
    tcp = p.tcp_pose()[0]
    p.set_surface(True, [tcp[0], tcp[1], tcp[2] - physics.BALL_RADIUS - gap, 0.0, 0.0, 0.0])
    p.reset()
    tau = p.gravity_torques() + p.tcp_jacobian().T @ np.array([0.0, 0.0, -force, 0.0, 0.0, 0.0])
    return p, tau


def test_contact_softness_does_not_depend_on_friction():
    """contact_solref/solimp set the normal softness whatever the friction: the same press gives
    the same penetration at mu = 0, 0.2 and 1. (MuJoCo's pyramidal cone scales the contact's
    regularisation with mu^2: at mu = 0 it was a hard constraint, ~1e-7 m penetration jittering
    through zero, which made the contact flicker.)"""
    penetrations = []
    for mu in (0.0, 0.2, 1.0):
        p, tau = _pressed(mu)
        for _ in range(1000):
            p.step(tau)
        assert p.data.ncon == 1
        penetrations.append(-p.data.contact[0].dist)
    assert min(penetrations) > 5e-7                   # soft as configured: micrometres, ...
    assert max(penetrations) < 1e-4                   # ... not a visible sink
    assert max(penetrations) / min(penetrations) < 1.05


def test_steady_press_on_frictionless_plate_is_steady():
    """A constant 10 N press on the frictionless plate (the experiments' plate), the ball landing
    from 1 mm: once the landing has decayed the true contact force is constant. Bound: std below
    0.01 N and every 1 ms sample within 10 +- 0.05 N over 2 s, i.e. 0.1 % of the press and a sixth
    of a typical 6-axis F/T sensor's resolution (~1/16 N); the force is physically constant, so
    anything above that is numerical. The old contact model gave std 0.56-0.88 N with isolated
    1 ms drops to 0 N and re-impact spikes to 27 N."""
    p, tau = _pressed(0.0, force=10.0, gap=1e-3)
    forces = []
    for k in range(3000):
        p.step(tau)
        if k >= 1000:
            forces.append(p.contact_force_world())
    forces = np.array(forces)
    assert forces[:, 2].std() < 0.01
    assert np.abs(forces[:, 2] - 10.0).max() < 0.05
    assert np.abs(forces[:, :2]).max() < 1e-6         # frictionless: a pure normal force


def _slide(friction, speed, seconds=2.0, force=10.0):
    """Press ``force`` N on the plate while a Cartesian PD (on the true TCP) drags the ball along
    +y at ``speed`` m/s from t = 0.5 s; contact forces (world) and y velocities of the last
    second."""
    p, _ = _pressed(friction, force)
    p0, quat0 = p.tcp_pose()
    R0 = spatial.quaternion_to_matrix(quat0)
    K, D, K_r, D_r = 1500.0, 80.0, 60.0, 3.0
    forces, speeds = [], []
    for k in range(int(seconds * 1000)):
        t = k * 1e-3
        v_d = speed if t > 0.5 else 0.0
        position, quat = p.tcp_pose()
        twist = p.tcp_velocity()
        wrench = np.zeros(6)
        wrench[0] = K * (p0[0] - position[0]) - D * twist[0]
        wrench[1] = K * (p0[1] + speed * max(0.0, t - 0.5) - position[1]) - D * (twist[1] - v_d)
        wrench[2] = -force - D * twist[2]
        wrench[3:] = K_r * spatial.log3(R0 @ spatial.quaternion_to_matrix(quat).T) - D_r * twist[3:]
        p.step(p.gravity_torques() + p.tcp_jacobian().T @ wrench - 2.0 * p.theta_dot)
        if t >= seconds - 1.0:
            forces.append(p.contact_force_world())
            speeds.append(twist[1])
    return np.array(forces), np.array(speeds)


def test_sliding_with_friction_keeps_contact():
    """mu = 0.2, sliding at 0.05 m/s under a 10 N press: the ball stays on the plate (no hopping)
    and Coulomb friction opposes the motion with mu times the normal force. The old contact
    model chattered here: normal force std 7.7 N, dropping to 0 N (MuJoCo's convex model pushes a
    sliding contact apart ~ mu v / timeconst of the friction rows: now 0.1 s instead of 2 ms)."""
    forces, speeds = _slide(0.2, 0.05)
    assert speeds.mean() == pytest.approx(0.05, abs=0.005)
    normal = forces[:, 2]
    assert normal.min() > 5.0
    assert normal.std() < 1.0
    assert -forces[:, 1].mean() / normal.mean() == pytest.approx(0.2, abs=0.02)
    reference, _ = _slide(0.0, 0.05)                  # the same drag on the frictionless plate
    assert normal.std() < 2.0 * reference[:, 2].std() + 0.1


def test_static_friction_holds():
    """mu = 0.2, 12 N press, 1 N tangential push at the TCP (below mu f_n = 2.4 N): the contact
    sticks; the soft friction model's creep stays below 0.05 mm/s (measured 0.023; the old
    pyramidal model crept 0.044 mm/s)."""
    p, tau = _pressed(0.2)
    for _ in range(300):
        p.step(tau)
    p.set_disturbance([0.0, 1.0, 0.0, 0.0, 0.0, 0.0])
    for _ in range(1000):
        p.step(tau)
    y1 = p.tcp_pose()[0][1]
    for _ in range(1000):
        p.step(tau)
    assert abs(p.tcp_pose()[0][1] - y1) < 5e-5


def test_push_below_the_sensor_is_invisible_to_it_above_it_is_not():
    """Pressing 12 N on the plate (brakes hold the rotors), an 8 N push down:

    * at the TCP (on the tool, below the wrist sensor) it goes straight into the plate: contact
      +8 N, the sensor reads contact + push = unchanged. A force controller cannot see it: this
      is why the force-z experiment's push at the TCP never raised the measured force;
    * at the flange (on the robot, above the sensor) the sensor reads exactly the extra contact
      force (most of the push: the rest goes into the elastic joints)."""
    p, tau = _pressed(0.0)
    for _ in range(500):
        p.step(tau)
    p.engage_brakes()
    for _ in range(500):
        p.step(tau)

    def vertical():
        return p.contact_force_world()[2], _world_force(p, p.sensor_wrench())[2]

    contact0, sensor0 = vertical()
    assert sensor0 == pytest.approx(contact0, abs=1e-3)
    for point in ('tcp', 'flange'):
        p.set_disturbance([0.0, 0.0, -8.0, 0.0, 0.0, 0.0], point=point)
        assert p.disturbance_point == point
        for _ in range(1000):
            p.step(tau)
        contact, sensor = vertical()
        if point == 'tcp':
            assert contact - contact0 == pytest.approx(8.0, abs=0.05)
            assert sensor - sensor0 == pytest.approx(0.0, abs=0.05)
        else:
            assert contact - contact0 > 5.0
            assert sensor - sensor0 == pytest.approx(contact - contact0, abs=0.02)
        p.set_disturbance(None)
        assert p.disturbance is None and not np.any(p.data.xfrc_applied)
        for _ in range(1000):
            p.step(tau)
    with pytest.raises(ValueError, match='point'):
        p.set_disturbance([0.0, 0.0, -8.0, 0.0, 0.0, 0.0], point='elbow')


def test_flange_disturbance_acts_about_the_flange_origin():
    """A wrench on the flange about its origin moves the arm exactly like the same wrench moved
    to the TCP and put on the tool (both bodies are rigidly attached), but the wrist sensor
    reads it only in the second case."""
    wrench = np.array([3.0, -2.0, 5.0, 0.2, -0.1, 0.3])
    runs = {}
    for point in ('flange', 'tcp'):
        p = LwrPhysics()
        p.engage_brakes()
        for _ in range(1500):
            p.step(np.zeros(7))
        w = wrench.copy()
        if point == 'tcp':                                  # the same wrench about the TCP
            lever = p.data.xpos[p._flange_id] - p.tcp_pose()[0]
            w[3:] += np.cross(lever, w[:3])
        p.set_disturbance(w, point=point)
        for _ in range(1500):
            p.step(np.zeros(7))
        runs[point] = (p.q, p.tau_J, _world_force(p, p.sensor_wrench()))
    # (not bit-identical: the lever between the two points turns with the arm, ~1e-4 rad here)
    assert np.allclose(runs['flange'][0], runs['tcp'][0], atol=1e-6)
    assert np.allclose(runs['flange'][1], runs['tcp'][1], atol=5e-3)
    assert np.allclose(runs['tcp'][2], wrench[:3], atol=0.01)          # sensor: the push
    assert np.allclose(runs['flange'][2], 0.0, atol=0.01)              # sensor: nothing


def test_visual_geoms_are_render_only(plant):
    """Every primitive visual of the URDF is a geom in VISUAL_GROUP (for rendering): massless,
    colliding with nothing, so the dynamics are untouched (see the Pinocchio comparison)."""
    m = plant.model
    visual = [i for i in range(m.ngeom) if m.geom_group[i] == physics.VISUAL_GROUP]
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, i) for i in visual]
    urdf = [v for v in physics._urdf_visuals(resources.urdf_path())[0] if v[0] != 'lwr_ft_sensor']
    own = [n for n in names if not n.startswith(('visual_joint_', 'visual_bone_'))]
    assert len(own) == len(urdf) > 5
    assert len([n for n in names if n.startswith('visual_joint_')]) == 7      # joint balls
    for i in visual:
        assert m.geom_contype[i] == 0 and m.geom_conaffinity[i] == 0
    bodies = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, m.geom_bodyid[i]) for i in visual}
    assert {'lwr_link_1', 'lwr_link_4', 'lwr_link_7', 'lwr_flange'} <= bodies


def test_disturbance_reads_known_wrench_with_brakes():
    """Brakes hold the arm; a +10 N world-z push and 0.5 Nm about x at the TCP read as that
    wrench moved to the sensor origin (project sign: environment on tool)."""
    p = LwrPhysics()
    p.engage_brakes()
    wrench_tcp = np.array([0.0, 0.0, 10.0, 0.5, 0.0, 0.0])
    p.set_disturbance(wrench_tcp)
    assert np.array_equal(p.disturbance, wrench_tcp)
    samples = []
    for k in range(1500):
        p.step(np.zeros(7))
        if k >= 1000:
            samples.append(p.sensor_wrench())
    w = np.mean(samples, axis=0)
    R = p.sensor_rotation()
    r = R.T @ (p.tcp_pose()[0] - p.data.site_xpos[p._site_id])      # sensor -> TCP
    f_s, m_s = R.T @ wrench_tcp[:3], R.T @ wrench_tcp[3:]
    assert np.allclose(w[:3], f_s, atol=0.01)
    assert np.allclose(w[3:], m_s + np.cross(r, f_s), atol=0.01)
    assert R @ w[:3] == pytest.approx([0, 0, 10.0], abs=0.01)
    p.set_disturbance(np.zeros(6))                                     # zeros clear it
    assert p.disturbance is None and not np.any(p.data.xfrc_applied)


# ---------------------------------------------------------------------------- brakes, IK, misc
def test_brakes_hold_and_release():
    p = LwrPhysics()
    for _ in range(20):
        p.step(p.gravity_torques(p.q0))
    p.engage_brakes()
    assert p.brakes_engaged
    q_hold, theta_hold = p.q, p.theta
    for _ in range(1000):
        p.step(p.torque_limits)                                        # ignored
    assert np.abs(p.theta - theta_hold).max() < 1e-4
    assert np.abs(p.q - q_hold).max() < 1e-4
    p.release_brakes()
    assert not p.brakes_engaged
    for _ in range(100):
        p.step(np.zeros(7))                                            # commands act again
    assert np.abs(p.q - q_hold).max() > 1e-3


def test_ik_reaches_pose_and_refuses_unreachable(plant):
    q_true = np.array([0.1, 0.6, -0.2, -1.0, 0.3, 0.7, 0.2])
    pos, R = plant.forward_kinematics(q_true)
    pose = np.r_[pos, spatial.matrix_to_rpy(R)]
    p = LwrPhysics(SimConfig(initial_tcp_pose=pose))
    got_pos, quat = p.tcp_pose()
    # solve_ik's own acceptance (position 1e-6 m, orientation 1e-5 rad), an algorithm's tolerance
    assert np.abs(got_pos - pos).max() < 1e-6
    assert np.linalg.norm(spatial.log3(spatial.quaternion_to_matrix(quat).T @ R)) < 1e-5
    assert np.all(p.q >= p.joint_lower_limits) and np.all(p.q <= p.joint_upper_limits)
    with pytest.raises(ValueError, match='not reachable'):
        plant.solve_ik([1.5, 0.0, 0.3, 0.0, 0.0, 0.0], restarts=2)


def test_runtime_setters():
    p = LwrPhysics()
    tau_before = p.tau_J
    p.set_joint_elasticity(stiffness=2 * np.array(p.config.joint_stiffness))
    np.testing.assert_array_equal(p.tau_J, 2 * tau_before)    # at rest: (2 K)(θ − q), × 2 is exact
    with pytest.raises(ValueError):
        p.set_joint_elasticity(damping=[-1.0] * 7)
    with pytest.raises(ValueError):
        p.set_tool_mass(-0.1)
    with pytest.raises(ValueError):
        p.set_surface(True, [0.0] * 5)
    with pytest.raises(ValueError):
        p.set_disturbance([0.0, float('nan'), 0, 0, 0, 0])
    p.set_surface(True, [0.1, 0.2, 0.3, 0.0, 0.0, np.pi / 2])
    enabled, pose = p.surface
    assert enabled
    np.testing.assert_array_equal(pose, [0.1, 0.2, 0.3, 0.0, 0.0, np.pi / 2])      # kept as given
    np.testing.assert_array_equal(p.data.mocap_pos[p._plate_mocap], [0.1, 0.2, 0.3])
