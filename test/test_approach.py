"""The bounded approach (lwr_hybrid_control/approach.py): a gentle first touch, closed loop.

The Sec. V-C set-ups of the experiment runner (plate 4 cm below the ball along z, or a wall along
x; Table II stiffness, the experiments' force gains) with the controller's defaults, so the
approach along the force axis is bounded by max_approach_speed until the first contact. The goal
wrench is published at 0.5 s as in the experiments. Unbounded (max_approach_speed 0, the force law
as printed) the first touch peaked at 31 N (z) / 16 N (x) for 10 N and 17.8 N for 5 N on the 10 ms
average: each of these rows fails on that code.
"""
import math

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped

from lwr_hybrid_control import experiment as ex
from lwr_hybrid_control import spatial
from lwr_hybrid_control.approach import ApproachBound
from lwr_hybrid_control.harness import System

WALL_TIMEOUT = 120.0
GOAL_TIME = ex.START_DELAY
END = 3.6           # s: touch at ~2.1-2.4 s, within 0.5 N of the goal by ~2.8 s (default 0.02 m/s)


def _press(context, axis, controller=None):
    experiment = ex.EXPERIMENTS['force-x' if axis == 0 else 'force-z']
    rpy = [float(v) for v in spatial.matrix_to_rpy(spatial.quaternion_to_matrix(experiment.orientation))]
    return System(context,
                  sim={'initial_tcp_pose': list(ex.START) + rpy, 'surface_enabled': True,
                       'surface_friction': ex.SURFACE_FRICTION,
                       'surface_size': [float(v) for v in experiment.surface_size],
                       'surface_pose': [float(v) for v in experiment.surface_pose]},
                  controller={'selection_vector': list(experiment.selection_vector),
                              'stiffness': list(experiment.stiffness), **ex.FORCE_GAINS, **(controller or {})},
                  record={'/controller/measured_wrench': WrenchStamped})


def _force_series(system, axis):
    messages = system.messages('/controller/measured_wrench')
    t = np.array([m[0] for m in messages])
    f = np.array([(m[1].wrench.force.x, m[1].wrench.force.y, m[1].wrench.force.z)[axis] for m in messages])
    return t, f


@pytest.mark.parametrize('axis', [0, 2], ids=['force-x', 'force-z'])
@pytest.mark.parametrize('goal', [5.0, 10.0, 20.0])
def test_first_touch_peaks_at_most_one_and_a_half_times_the_goal(ros_context, axis, goal):
    """First-contact peak <= 1.5 x goal on the 10 ms average (the experiments' peak measure: a
    sensor's low-pass), and the press then reaches the goal within 0.5 N and holds it."""
    system = _press(ros_context, axis)
    try:
        wrench = [0.0] * 6
        wrench[axis] = goal
        system.run_until(END, [(GOAL_TIME, lambda: system.publish_goal_wrench(wrench))],
                         wall_timeout=WALL_TIMEOUT)
        t, force = _force_series(system, axis)
        smooth = np.convolve(force, np.ones(10) / 10, mode='same')
        touching = force >= ex.CONTACT_FORCE
        assert touching.any(), 'no contact'
        t_contact = t[np.argmax(touching)]
        assert t_contact > GOAL_TIME + 0.5          # the approach was bounded (unbounded: 0.45 s)
        assert smooth.max() <= 1.5 * goal, f'first touch {smooth.max():.2f} N for a {goal:g} N goal'
        late = t >= END - 0.5
        assert np.abs(force[late] - goal).max() <= ex.GOAL_BAND
        # the core's record of the touch
        assert system.controller._core._approach.first_contact_time[axis] == pytest.approx(
            t_contact, abs=0.01)
    finally:
        system.close()


def test_bound_scales_the_force_error_by_the_speed_margin():
    """Δf' = Δf clip(1 − v_p / v_max, −1, 1), v_p along the law's push; ends at the touch."""
    bound = ApproachBound(max_speed=0.02, contact_force=1.0)
    bound.start(np.array([0, 0, 1, 0, 0, 0], dtype=bool))
    goal = np.array([0, 0, 10.0, 0, 0, 0])
    desired = np.array([0, 0, 8.0, 0, 0, 0])            # F_d on its ramp to the goal
    measured = np.zeros(6)
    for speed, scale in ((0.0, 1.0), (-0.01, 0.5), (-0.02, 0.0), (-0.03, -0.5), (-0.1, -1.0), (0.05, 1.0)):
        out = bound.bounded_desired(measured, desired, goal, np.array([0.0, 0.0, speed]), 1.0)
        # Δf = −8 N pushes down (−z): v_p = −v_z
        assert measured[2] - out[2] == pytest.approx(-8.0 * scale, abs=1e-12)
        assert out[:2].tolist() == [0.0, 0.0] and out[3:].tolist() == [0.0, 0.0, 0.0]
    touched = bound.bounded_desired(np.array([0, 0, 1.0, 0, 0, 0]), desired, goal, np.zeros(3), 2.5)
    assert touched is desired and not bound.active and bound.first_contact_time[2] == 2.5


def test_no_press_asked_for_or_no_bound_leaves_the_force_law_alone():
    bound = ApproachBound(max_speed=0.02, contact_force=1.0)
    bound.start(np.ones(6, dtype=bool))
    zero = np.zeros(6)
    assert bound.bounded_desired(np.full(6, 0.3), zero, zero, np.array([0.5, 0, 0]), 0.0) is zero
    off = ApproachBound(max_speed=0.0, contact_force=1.0)
    off.start(np.ones(6, dtype=bool))
    assert not off.active and not math.isinf(off._inverse_speed)
