"""The insertion scene of Fig. 1 in the plant (lwr_sim.physics, docs/insertion.md): the peg tool
at the URDF's TCP, the hole fixture's geometry (clearance, chamfer, floor), and its contacts at
the 1 kHz control period: stiff (micrometres of penetration) and stable (no energy gain)."""
import math

import mujoco
import numpy as np
import pytest

from lwr_hybrid_control import spatial
from lwr_hybrid_control.robot import RobotModel
from lwr_sim import physics
from lwr_sim.physics import LwrPhysics, SimConfig
from numerics import EPS

HOLE = (-0.55, 0.0, 0.3, 0.0, 0.0, 0.0)
ALIGNED = (math.pi, 0.0, math.pi / 2)       # tool pointing down, the peg's sides along the hole's


def _plant(depth=0.01, tilt=0.0, **changes):
    """The peg ``depth`` into the hole (tip below the entry), on its axis, tilted ``tilt`` about x."""
    pose = (HOLE[0], HOLE[1], HOLE[2] - depth, ALIGNED[0] + tilt, ALIGNED[1], ALIGNED[2])
    return LwrPhysics(SimConfig(tool='peg', hole_enabled=True, hole_pose=HOLE, initial_tcp_pose=pose,
                                **changes))


def test_peg_tip_is_the_urdf_tcp_the_controller_uses():
    """One TCP for both tools: the peg's tip face centre (and the ball's centre) is lwr_tcp, where
    the controller's Pinocchio model (the same URDF) puts its TCP."""
    robot = RobotModel()
    for tool in ('ball', 'peg'):
        p = LwrPhysics(SimConfig(tool=tool))
        geom = p.model.geom('tool_peg' if tool == 'peg' else 'tool_ball').id
        R = p.data.geom_xmat[geom].reshape(3, 3)
        half = p.model.geom_size[geom][2] if tool == 'peg' else 0.0
        tip = p.data.geom_xpos[geom] + R[:, 2] * half             # +z of the tool: away from the flange
        position, rotation = robot.forward_kinematics(p.q)
        scale = 10 * EPS * 2.0                                     # FK through 9 frames, |p| ~ 1 m
        np.testing.assert_allclose(tip, p.tcp_pose()[0], atol=scale)
        np.testing.assert_allclose(position, p.tcp_pose()[0], atol=1e-9)    # Pinocchio vs MuJoCo FK
        if tool == 'peg':
            np.testing.assert_allclose(p.model.geom_size[geom], [0.01, 0.01, 0.03])


def test_clearance_chamfer_and_floor_are_where_the_parameters_say():
    """Contacts of the peg 10 mm in the hole, the fixture moved sideways: none while the shift is
    within the 0.5 mm clearance, a penetration of exactly the excess beyond it (MuJoCo's box-box
    distance, exact to rounding); the floor at hole_depth; the chamfer 45 deg wide."""
    p = _plant()
    clearance = p.config.hole_clearance
    for shift, expected in ((clearance - 2e-4, 0.0), (clearance + 2e-4, 2e-4), (clearance + 1e-3, 1e-3)):
        p.set_hole(True, [HOLE[0] - shift, *HOLE[1:]])      # the +x wall comes towards the peg
        mujoco.mj_forward(p.model, p.data)
        assert p.hole_penetration() == pytest.approx(expected, abs=1e-9), shift
    # the floor: the hole 1 mm less deep than the peg is in -> 1 mm into the floor (fixture raised)
    p.set_hole(True, [HOLE[0], HOLE[1], HOLE[2] + p.config.hole_depth - 0.01 + 1e-3, 0, 0, 0])
    mujoco.mj_forward(p.model, p.data)
    assert p.hole_penetration() == pytest.approx(1e-3, abs=1e-9)
    # the chamfer: with the tip 1 mm below the entry, the peg fits up to c - 1 mm beyond the clearance
    p = _plant(depth=0.001)
    c = p.config.hole_chamfer
    for shift, touching in ((clearance + c - 1e-3 - 2e-4, False), (clearance + c - 1e-3 + 2e-4, True)):
        p.set_hole(True, [HOLE[0] - shift, *HOLE[1:]])
        mujoco.mj_forward(p.model, p.data)
        assert (p.hole_penetration() > 0.0) == touching, shift
    # off: parked, no contact anywhere
    p.set_hole(False)
    mujoco.mj_forward(p.model, p.data)
    assert p.data.ncon == 0 and p.hole_penetration() == 0.0
    assert not p.hole[0]


def _pressed_into_corner(tilt, seconds=2.5):
    """A Cartesian PD on the true TCP pushes the peg 10 N along +x into the wall and 10 N down onto
    the floor (tau = g + J^T w, the rest held by springs); per period: kinetic energy, penetration,
    contact wrench of the hole (world axes, about the TCP)."""
    p = _plant(tilt=tilt)
    p.model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    p0, quat0 = p.tcp_pose()
    R0 = spatial.quaternion_to_matrix(quat0)
    K, D, K_r, D_r = 1500.0, 80.0, 60.0, 3.0
    push = np.array([10.0, 0.0, -10.0])
    rows = []
    for _ in range(int(seconds * 1000)):
        position, quat = p.tcp_pose()
        twist = p.tcp_velocity()
        wrench = np.zeros(6)
        wrench[:3] = np.where(push != 0.0, push, K * (p0 - position)) - D * twist[:3]
        wrench[3:] = K_r * spatial.log3(R0 @ spatial.quaternion_to_matrix(quat).T) - D_r * twist[3:]
        p.step(p.gravity_torques() + p.tcp_jacobian().T @ wrench - 2.0 * p.theta_dot)
        rows.append((p.data.energy[1], p.hole_penetration(), *p.hole_contact_wrench()))
    return p, np.array(rows)


def _peg_corners(p):
    geom = p.model.geom('tool_peg').id
    R, centre, half = p.data.geom_xmat[geom].reshape(3, 3), p.data.geom_xpos[geom], p.model.geom_size[geom]
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=float)
    return centre + (signs * half) @ R.T


@pytest.mark.parametrize('tilt', [0.0, 0.035])
def test_peg_pressed_into_the_corner_is_stiff_and_stable_at_1khz(tilt):
    """10 N into the wall and 10 N onto the floor, the peg straight or tilted 2 deg (edge contacts):
    the peg lands (from 20 mm above the floor, its wall 0.5 mm away) without sinking in (the
    landing: < 0.1 mm; at rest on average < 2.5 um, the plate's softness at 10 N (1.7 um),
    config/sim.yaml, and at every period < 10 um: the tilted peg's edges slide and re-contact now
    and then, transients to 2.9 um converged (RK4, or implicitfast at 0.125 ms) and to 7.5 um with
    implicitfast at the default 0.25 ms, docs/integration.md), the wall and the
    floor hold the push (x: 10 N less what the PD's moments take, z: 10 N; within 2 N), and the
    contact gains no energy: the arm's kinetic energy over the last second stays below that of
    the first settled one (+50 %, and far below the 1e-4 J of the tool at 25 mm/s)."""
    p, rows = _pressed_into_corner(tilt)
    energy, penetration, wrench = rows[:, 0], rows[:, 1], rows[:, 2:]
    assert penetration.max() < 1e-4
    assert penetration[-1000:].mean() < 2.5e-6
    assert penetration[-1000:].max() < 1e-5
    force = wrench[-500:, :3].mean(0)
    assert force[0] == pytest.approx(-10.0, abs=2.0) and force[2] == pytest.approx(10.0, abs=2.0)
    # the peg's lowest corner on the floor, its corner farthest along +x on the wall (5 um: the
    # contact's softness at 10 N)
    corners = _peg_corners(p)
    assert corners[:, 2].min() == pytest.approx(HOLE[2] - p.config.hole_depth, abs=5e-6)
    inside = corners[corners[:, 2] < HOLE[2]]             # the tip face's (the rest is above the entry)
    wall = HOLE[0] + physics.hole_half_width(p.config)
    assert inside[:, 0].max() <= wall + 5e-6
    if tilt == 0.0:                                       # straight: its face flat on the wall
        assert inside[:, 0].max() == pytest.approx(wall, abs=5e-6)
    first, last = energy[500:1500].max(), energy[-1000:].max()
    assert last <= 1.5 * first and last < 1e-4


def test_peg_parameters_are_checked():
    with pytest.raises(ValueError, match='tool must be one of ball, peg'):
        SimConfig(tool='cube')
    with pytest.raises(ValueError, match='peg_radius'):
        SimConfig(peg_radius=0.0)
    with pytest.raises(ValueError, match='hole_chamfer .* less than hole_depth'):
        SimConfig(hole_depth=0.01, hole_chamfer=0.01)
    with pytest.raises(ValueError, match='hole_pose'):
        SimConfig(hole_pose=[0.0] * 5)
    with pytest.raises(ValueError, match='peg_length 0.2 m must be at most the sensor-to-TCP distance 0.135'):
        LwrPhysics(SimConfig(tool='peg', peg_length=0.2))
    assert physics.TCP_OFFSET == pytest.approx(0.135)
