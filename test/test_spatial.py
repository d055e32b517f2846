"""Pins the conventions of lwr_hybrid_control.spatial: [x, y, z, w] quaternions, REP-103 rpy."""
import re
import warnings

import numpy as np
import pytest

from lwr_hybrid_control import spatial

S45 = np.sqrt(0.5)
RZ90 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
Q_Z90 = np.array([0.0, 0.0, S45, S45])  # [x, y, z, w]


def random_quaternions(count, seed=1):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(count, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_quaternion_order_pinned_by_90_degrees_about_z():
    np.testing.assert_allclose(spatial.quaternion_to_matrix(Q_Z90), RZ90, atol=1e-15)
    np.testing.assert_allclose(spatial.matrix_to_quaternion(RZ90), Q_Z90, atol=1e-15)
    # the x axis goes to y
    np.testing.assert_allclose(spatial.quaternion_to_matrix(Q_Z90) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    # [x, y, z, w] = [0, 0, 0, 1] is the identity; w first would not be
    np.testing.assert_allclose(spatial.quaternion_to_matrix([0, 0, 0, 1]), np.eye(3))


def test_quaternion_matrix_round_trips():
    for q in random_quaternions(200):
        R = spatial.quaternion_to_matrix(q)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        back = spatial.matrix_to_quaternion(R)
        assert back[3] >= 0.0
        np.testing.assert_allclose(back, q if q[3] >= 0 else -q, atol=1e-12)
        np.testing.assert_allclose(spatial.quaternion_to_matrix(back), R, atol=1e-12)


def test_quaternion_is_normalised_and_bad_ones_refused():
    np.testing.assert_allclose(spatial.quaternion_to_matrix(3.0 * Q_Z90), RZ90, atol=1e-15)
    with pytest.raises(ValueError, match='is zero'):
        spatial.normalize_quaternion([0, 0, 0, 0])
    with pytest.raises(ValueError, match='NaN or Inf'):
        spatial.normalize_quaternion([0, 0, np.nan, 1])
    with pytest.raises(ValueError, match='NaN or Inf'):
        spatial.normalize_quaternion([0, np.inf, 0, 1])
    with pytest.raises(ValueError, match='4 values'):
        spatial.normalize_quaternion([0, 0, 1])
    with pytest.raises(ValueError, match='4 numbers'):          # an int beyond 1.8e308: was OverflowError
        spatial.normalize_quaternion([0, 0, 10 ** 400, 1])


def test_huge_quaternion_names_the_same_rotation():
    """The norm of components beyond ~1e154 overflows; q / inf was the zero quaternion (a goal
    refused as 'zero', a trajectory orientation accepted as zero, quaternion_to_matrix -> I)."""
    with warnings.catch_warnings():
        warnings.simplefilter('error')          # no overflow RuntimeWarning either
        for scale in (1e160, 1e300, 1.7e308, -1e300):
            np.testing.assert_allclose(spatial.normalize_quaternion(scale * Q_Z90),
                                       np.sign(scale) * Q_Z90, atol=1e-15)
        np.testing.assert_allclose(spatial.normalize_quaternion([1.7e308, -1.7e308, 1.7e308, 1.7e308]),
                                   [0.5, -0.5, 0.5, 0.5], atol=1e-15)
        # 180 degrees about x, not the identity
        np.testing.assert_allclose(spatial.quaternion_to_matrix([1e200, 0, 0, 0]),
                                   np.diag([1.0, -1.0, -1.0]), atol=1e-15)
    # tiny ones still name no rotation
    with pytest.raises(ValueError, match='is zero'):
        spatial.normalize_quaternion(1e-200 * Q_Z90)


@pytest.mark.parametrize('value, message', [
    (float('nan'), 'x must be finite, got nan'), (float('-inf'), 'x must be finite, got -inf'),
    (10 ** 400, 'x must be finite, got an integer of ~401 digits'), (True, 'x must be a number, got True'),
    pytest.param(10 ** 5000, 'x must be finite, got an integer of ~5001 digits', id='int-5001-digits'),
    ('x' * 100, "x must be a number, got '" + 'x' * 56 + '...'),
    ('1.0', "x must be a number, got '1.0'"), (None, 'x must be a number, got None')])
def test_as_finite_scalar_refuses_naming_the_value(value, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        spatial.as_finite_scalar(value, 'x')
    assert spatial.as_finite_scalar(np.float32(0.5), 'x') == 0.5 and spatial.as_finite_scalar(3, 'x') == 3.0


def test_rpy_convention_pinned():
    # R = Rz(yaw) Ry(pitch) Rx(roll), fixed axes
    np.testing.assert_allclose(spatial.rpy_to_matrix([0, 0, np.pi / 2]), RZ90, atol=1e-15)
    R = spatial.rpy_to_matrix([np.pi / 2, 0.0, np.pi / 2])  # roll 90 then yaw 90 (fixed axes)
    np.testing.assert_allclose(R @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(R @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(R @ [0, 0, 1], [1, 0, 0], atol=1e-15)
    roll, pitch, yaw = 0.1, -0.2, 0.3
    c, s = np.cos, np.sin
    Rx = np.array([[1, 0, 0], [0, c(roll), -s(roll)], [0, s(roll), c(roll)]])
    Ry = np.array([[c(pitch), 0, s(pitch)], [0, 1, 0], [-s(pitch), 0, c(pitch)]])
    Rz = np.array([[c(yaw), -s(yaw), 0], [s(yaw), c(yaw), 0], [0, 0, 1]])
    np.testing.assert_allclose(spatial.rpy_to_matrix([roll, pitch, yaw]), Rz @ Ry @ Rx, atol=1e-15)
    np.testing.assert_allclose(spatial.matrix_to_rpy(Rz @ Ry @ Rx), [roll, pitch, yaw], atol=1e-14)
    position, rotation = spatial.pose_from_xyzrpy([1, 2, 3, roll, pitch, yaw])
    np.testing.assert_allclose(position, [1, 2, 3])
    np.testing.assert_allclose(rotation, Rz @ Ry @ Rx, atol=1e-15)


def test_slerp_endpoints_midpoint_and_shortest_path():
    identity = np.array([0.0, 0.0, 0.0, 1.0])
    np.testing.assert_allclose(spatial.slerp(identity, Q_Z90, 0.0), identity, atol=1e-15)
    np.testing.assert_allclose(spatial.slerp(identity, Q_Z90, 1.0), Q_Z90, atol=1e-15)
    q45 = np.array([0.0, 0.0, np.sin(np.pi / 8), np.cos(np.pi / 8)])
    np.testing.assert_allclose(spatial.slerp(identity, Q_Z90, 0.5), q45, atol=1e-15)
    # -q is the same rotation: slerp must take the short way (45 deg, not 135 deg)
    mid = spatial.slerp(identity, -Q_Z90, 0.5)
    angle = np.linalg.norm(spatial.log3(spatial.quaternion_to_matrix(mid)))
    assert angle == pytest.approx(np.pi / 4)
    # constant angular rate
    for s in np.linspace(0.0, 1.0, 11):
        R = spatial.quaternion_to_matrix(spatial.slerp(identity, Q_Z90, s))
        np.testing.assert_allclose(spatial.log3(R), [0, 0, s * np.pi / 2], atol=1e-12)


def test_skew():
    rng = np.random.default_rng(2)
    for _ in range(50):
        a, b = rng.normal(size=3), rng.normal(size=3)
        np.testing.assert_allclose(spatial.skew(a) @ b, np.cross(a, b), atol=1e-14)
        np.testing.assert_allclose(spatial.skew(a).T, -spatial.skew(a))
    np.testing.assert_array_equal(spatial.skew([1, 0, 0]), [[0, 0, 0], [0, 0, -1], [0, 1, 0]])


def test_log3_exp3():
    np.testing.assert_allclose(spatial.log3(RZ90), [0, 0, np.pi / 2], atol=1e-15)
    np.testing.assert_allclose(spatial.exp3([0, 0, np.pi / 2]), RZ90, atol=1e-15)
    rng = np.random.default_rng(3)
    for _ in range(100):
        axis = rng.normal(size=3)
        vector = axis / np.linalg.norm(axis) * rng.uniform(0.0, np.pi - 1e-3)
        np.testing.assert_allclose(spatial.log3(spatial.exp3(vector)), vector, atol=1e-10)
    for q in random_quaternions(50, seed=4):
        R = spatial.quaternion_to_matrix(q)
        np.testing.assert_allclose(spatial.exp3(spatial.log3(R)), R, atol=1e-10)


def test_validate_rotation_refuses():
    with pytest.raises(ValueError, match='not orthonormal'):
        spatial.validate_rotation(np.diag([1.0, 2.0, 1.0]))
    with pytest.raises(ValueError, match='reflection'):
        spatial.validate_rotation(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match='3x3'):
        spatial.validate_rotation(np.eye(4))
    with pytest.raises(ValueError, match='NaN or Inf'):
        spatial.validate_rotation(np.full((3, 3), np.nan))
