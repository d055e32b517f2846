"""HybridController.step against a reference trace of the code before the step-cost work (issue 13).

The cheaper step (docs/step_cost.md) reformulates only exactly: the same products through
cheaper calls (ndarray.dot instead of the @ gufunc, which numpy 2 dispatches to the same BLAS
kernels; buffers reused; caches of values that did not change), a few sums of three terms on
plain floats in sequential order (BLAS may add them in another: rounding). Its torques therefore
equal the old code's to rounding. The trace (test/data/step_reference.npz) was recorded with
main's code before that work (``python test/test_step_reference.py --record``, main's tree on
PYTHONPATH) over scenarios that keep every feature of the per-period path busy: a force axis
approaching and then in contact (approach bound), streamed goals (goal stream), a setpoint that
moves and is leashed, the workspace's wrist sphere, the inertia feed-forward, the measurement
low-passes, stiffness and damping ramps, a force -> motion hand-over (release shaping), a rotated
compliant frame with the moment about o_c and the tool's weight compensated, a general task
model (a screw) and stale F/T data. Re-recorded twice since, by intent: the release shaping capped
by the speed limits (the press-z scenario's hand-over moved 0.2 Nm), and the setpoint's catch-up
speed limit (``limit_tcp_speed``: press-z moved 0.009 Nm; the other two within 1e-11 Nm).

Tolerance: the step's rounding is that of the eigendecomposition of Λ⁻¹ = J M⁻¹ Jᵀ (relative
error ~ n eps cond(Λ⁻¹) in Λ and Λ^½), carried to τ by products of entries up to max|τ|;
100 eps cond(Λ⁻¹) max|τ| (4-7e-8 Nm here) covers it with a margin for the sums (n <= 7 terms
each). Measured: 7e-15 Nm. A wrong term is far above the bound (checked: the tool weight's sign
flipped 3.2 Nm, the damper's ẋ_d 1 % short 0.08-0.2 Nm).
"""
import sys
from pathlib import Path

import numpy as np
import pytest

from lwr_hybrid_control.hybrid_controller import ControllerConfig, HybridController
from lwr_hybrid_control.impedance import cartesian_inertia
from lwr_hybrid_control.robot import RobotModel

EPS = np.finfo(float).eps
DATA = Path(__file__).with_name('data') / 'step_reference.npz'
START_POSTURE = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0])
PERIODS = 600
DT = 0.001
SCREW = [0.0, 0.0, 0.05, 0.0, 0.0, 1.0]


def _quaternion_z(angle):
    return np.array([0.0, 0.0, np.sin(0.5 * angle), np.cos(0.5 * angle)])


def _multiply(q, r):
    x1, y1, z1, w1 = q
    x2, y2, z2, w2 = r
    return np.array([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2, w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2, w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2])


SCENARIOS = {
    # a press along z: approach (no force for 120 periods), then contact; streamed goals every
    # 10 periods (stamped), the feed-forward on all axes, a stiffness then a damping ramp, and a
    # force -> motion hand-over at period 450
    'press-z': dict(config=dict(selection_vector=[0, 0, 1, 0, 0, 0], inertia_feedforward='full'),
                    wrench=[0.0, 0.0, 10.0, 0.0, 0.0, 0.0], stream=True,
                    changes={250: dict(stiffness=[1500.0, 1500.0, 800.0, 200.0, 200.0, 200.0]),
                             330: dict(damping_ratio=0.9),
                             450: dict(selection_vector=[0, 0, 0, 0, 0, 0])}),
    # Σ_c rotated and moved, a force axis along its x, moment about o_c (compliant_origin), a far
    # goal (rate limiter, leash, wrist sphere), the tool's weight compensated, stale F/T data for 60 periods
    'rotated-frame': dict(config=dict(selection_vector=[1, 0, 0, 0, 0, 0],
                                      compliant_frame=[-0.3, 0.1, 0.6, 0.3, -0.2, 0.5],
                                      force_application_point='compliant_origin', tool_weight_compensation=True),
                          wrench=[-8.0, 0.0, 0.0, 0.0, 0.0, 0.0], stream=False, far_goal=[-0.9, 0.5, 0.3],
                          stale=(300, 360), changes={}),
    # a screw (general task model), its force coordinates in the law
    'screw': dict(config=dict(task_twists=SCREW), wrench=[0.0, 0.0, 0.0, 0.0, 0.0, 0.0], stream=True,
                  changes={200: dict(stiffness=[1500.0, 1500.0, 1500.0, 150.0, 150.0, 150.0])}),
}


def run_scenario(spec):
    """Torques (PERIODS, 7) and cond(Λ⁻¹) per period of one scenario, deterministic inputs."""
    robot = RobotModel()
    controller = HybridController(robot, ControllerConfig(**spec['config']))
    theta0 = START_POSTURE + robot.gravity(START_POSTURE) / robot.K
    rng = np.random.default_rng(7)
    controller.step(theta0, np.zeros(7), 0.0)
    p0, quaternion0 = (np.array(v) for v in controller.tcp_pose)
    controller.set_goal_wrench(spec['wrench'])
    if 'far_goal' in spec:
        controller.set_goal_pose(spec['far_goal'], _multiply(_quaternion_z(0.6), quaternion0))
    taus, conds = np.empty((PERIODS, 7)), np.empty(PERIODS)
    frequencies = np.array([0.7, 1.1, 0.9, 1.3, 0.8, 1.7, 1.2])
    stale_from, stale_to = spec.get('stale', (PERIODS, PERIODS))
    measured_time = 0.0
    for k in range(1, PERIODS + 1):
        t = k * DT
        phase = 2.0 * np.pi * frequencies * t
        theta = theta0 + 0.02 * np.sin(phase) + 1e-5 * rng.standard_normal(7)
        theta_dot = 0.04 * np.pi * frequencies * np.cos(phase) + 1e-3 * rng.standard_normal(7)
        if not stale_from <= k < stale_to:
            force = 0.0 if k < 120 else 3.0 + 2.0 * np.sin(7.0 * t)
            wrench = np.array([0.0, 0.0, force, 0.01 * force, -0.02 * force, 0.0]) + 0.1 * rng.standard_normal(6)
            measured_time = t
            controller.set_measured_wrench(wrench, measured_time)
        if spec['stream'] and k % 10 == 0:
            offset = np.array([0.1 * t, -0.05 * t, 0.02 * np.sin(3.0 * t)])
            controller.set_goal_pose(p0 + offset, _multiply(_quaternion_z(0.3 * t), quaternion0), stamp=t - DT)
        if k in spec['changes']:
            controller.configure(spec['changes'][k])
        taus[k - 1] = controller.step(theta, theta_dot, t)
        J, M_inv = robot.J, robot.M_inv
        conds[k - 1] = np.linalg.cond(J @ M_inv @ J.T)
        assert controller.fault_count == 0, controller.last_fault
    return taus, conds


def record():
    results = {}
    for name, spec in SCENARIOS.items():
        taus, conds = run_scenario(spec)
        results[f'{name}_tau'], results[f'{name}_cond'] = taus, conds
    DATA.parent.mkdir(exist_ok=True)
    np.savez_compressed(DATA, **results)
    print(f'recorded {DATA}: ' + ', '.join(SCENARIOS))


@pytest.mark.parametrize('name', list(SCENARIOS))
def test_step_reproduces_the_reference_trace(name):
    reference = np.load(DATA)
    tau_ref, cond_ref = reference[f'{name}_tau'], reference[f'{name}_cond']
    taus, conds = run_scenario(SCENARIOS[name])
    bound = 100.0 * EPS * max(conds.max(), cond_ref.max()) * np.abs(tau_ref).max()
    deviation = np.abs(taus - tau_ref).max()
    assert deviation <= bound, f'{name}: max |τ − τ_ref| {deviation:.3g} Nm > {bound:.3g} Nm'
    # the scenario moved the torque: the comparison is not of a robot at rest
    assert np.ptp(tau_ref, axis=0).max() > 1.0


def test_cartesian_inertia_matches_the_inverse():
    """Λ of cartesian_inertia is (J M⁻¹ Jᵀ)⁻¹ away from singularities, and A A = Λ."""
    robot = RobotModel()
    robot.update(START_POSTURE)
    Lambda, A = cartesian_inertia(robot.J, robot.M_inv)
    Lambda_inv = robot.J @ robot.M_inv @ robot.J.T
    c = np.linalg.cond(Lambda_inv)
    bound = 100.0 * EPS * c * np.abs(Lambda).max()
    assert np.abs(Lambda - np.linalg.inv(Lambda_inv)).max() <= bound
    assert np.abs(A @ A - Lambda).max() <= bound
    assert np.array_equal(A, A.T) or np.abs(A - A.T).max() <= 10 * EPS * np.abs(A).max()


if __name__ == '__main__':
    if '--record' in sys.argv:
        record()
    else:
        print(__doc__)
