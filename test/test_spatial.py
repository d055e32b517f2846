"""Pins the conventions of lwr_hybrid_control.spatial: [x, y, z, w] quaternions, REP-103 rpy."""
import re
import warnings

import numpy as np
import pytest

from lwr_hybrid_control import spatial
from numerics import EPS, MATRIX_TO_QUATERNION, QUATERNION_TO_MATRIX, assert_close, log3_bound, norm, product_error

# Rounding of the small fixed formulas (Eigen/Pinocchio, entries of size <= 1): numerics
TO_MATRIX = QUATERNION_TO_MATRIX
TO_QUATERNION = MATRIX_TO_QUATERNION
S45 = np.sqrt(0.5)
RZ90 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
Q_Z90 = np.array([0.0, 0.0, S45, S45])  # [x, y, z, w]


def random_quaternions(count, seed=1):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(count, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_quaternion_order_pinned_by_90_degrees_about_z():
    assert_close(spatial.quaternion_to_matrix(Q_Z90), RZ90, TO_MATRIX, 'R(q)')
    assert_close(spatial.matrix_to_quaternion(RZ90), Q_Z90, 8 * EPS, 'q(R)')     # R exact here
    # the x axis goes to y
    assert_close(spatial.quaternion_to_matrix(Q_Z90) @ [1, 0, 0], [0, 1, 0], TO_MATRIX, 'R x')
    # [x, y, z, w] = [0, 0, 0, 1] is the identity; w first would not be
    np.testing.assert_allclose(spatial.quaternion_to_matrix([0, 0, 0, 1]), np.eye(3))


def test_quaternion_matrix_round_trips():
    for q in random_quaternions(200):
        R = spatial.quaternion_to_matrix(q)
        # |Rᵀ R − I| per entry: two columns (norm <= 1) each off by TO_MATRIX in 3 entries, + the product
        assert_close(R.T @ R, np.eye(3), 2 * np.sqrt(3) * TO_MATRIX + product_error(R.T, R), 'Rᵀ R')
        # det: 3 columns off by √3 TO_MATRIX each, LU's own rounding 3 eps cond(R) |R|³ (cond 1)
        assert_close(np.linalg.det(R), 1.0, 3 * np.sqrt(3) * TO_MATRIX + 3 * EPS * norm(R) ** 3, 'det R')
        back = spatial.matrix_to_quaternion(R)
        assert back[3] >= 0.0
        assert_close(back, q if q[3] >= 0 else -q, TO_QUATERNION, 'q(R(q))')
        assert_close(spatial.quaternion_to_matrix(back), R, 2 * TO_QUATERNION + TO_MATRIX, 'R(q(R))')


def test_quaternion_coefficients_are_eigens_in_every_branch():
    """spatial.quaternion_coefficients (floats, the controller's outputs) against Eigen's
    Quaternion(R) through pinocchio, in each of Shepperd's four branches: from the trace, and from
    the largest diagonal element x, y or z (turns near 180 degrees, the identity's neighbourhood)."""
    import pinocchio as pin
    rng = np.random.default_rng(7)
    axes = [np.array(a, dtype=float) for a in ((1, 0, 0), (0, 1, 0), (0, 0, 1))]
    cases = [np.zeros(3), 1e-9 * rng.normal(size=3)]
    cases += [np.pi * a + 1e-7 * rng.normal(size=3) for a in axes]           # trace <= 0: x, y, z
    cases += [rng.normal(size=3) * rng.uniform(0.0, 3.1) for _ in range(300)]
    branches = set()
    for r in cases:
        R = pin.exp3(r)
        q = spatial.quaternion_coefficients(R)
        expected = pin.Quaternion(np.asfortranarray(R)).coeffs()
        assert_close(np.array(q), expected, TO_QUATERNION, f'q(exp3({r.tolist()}))')
        assert all(type(value) is float for value in q)
        branches.add('trace' if np.trace(R) > 0.0 else int(np.argmax(np.diag(R))))
    assert branches == {'trace', 0, 1, 2}


def test_quaternion_is_normalised_and_bad_ones_refused():
    assert_close(spatial.quaternion_to_matrix(3.0 * Q_Z90), RZ90, TO_MATRIX, 'R(3 q)')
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
            # scaling by the largest component (1 rounding), then normalising (6 eps)
            assert_close(spatial.normalize_quaternion(scale * Q_Z90), np.sign(scale) * Q_Z90, 7 * EPS, 'q / |q|')
        assert_close(spatial.normalize_quaternion([1.7e308, -1.7e308, 1.7e308, 1.7e308]),
                     [0.5, -0.5, 0.5, 0.5], 7 * EPS, 'q / |q| at the float limit')
        # 180 degrees about x, not the identity
        assert_close(spatial.quaternion_to_matrix([1e200, 0, 0, 0]), np.diag([1.0, -1.0, -1.0]), TO_MATRIX + 2 * EPS,
                     'R(q) of a huge q')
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
    # rpyToMatrix: entries are products of up to three cosines/sines (each 1 ulp: cos(π/2) is
    # 6e-17, not 0) and sums of two: 6 eps on entries of size <= 1
    RPY = 6 * EPS
    assert_close(spatial.rpy_to_matrix([0, 0, np.pi / 2]), RZ90, RPY, 'R(yaw 90)')
    R = spatial.rpy_to_matrix([np.pi / 2, 0.0, np.pi / 2])  # roll 90 then yaw 90 (fixed axes)
    assert_close(R @ [1, 0, 0], [0, 1, 0], RPY, 'R x')
    assert_close(R @ [0, 1, 0], [0, 0, 1], RPY, 'R y')
    assert_close(R @ [0, 0, 1], [1, 0, 0], RPY, 'R z')
    roll, pitch, yaw = 0.1, -0.2, 0.3
    c, s = np.cos, np.sin
    Rx = np.array([[1, 0, 0], [0, c(roll), -s(roll)], [0, s(roll), c(roll)]])
    Ry = np.array([[c(pitch), 0, s(pitch)], [0, 1, 0], [-s(pitch), 0, c(pitch)]])
    Rz = np.array([[c(yaw), -s(yaw), 0], [s(yaw), c(yaw), 0], [0, 0, 1]])
    composed = RPY + product_error(Rz, Ry, Rx) + 3 * EPS       # the test's own product of rounded factors
    assert_close(spatial.rpy_to_matrix([roll, pitch, yaw]), Rz @ Ry @ Rx, composed, 'R(rpy)')
    # matrixToRpy: atan2 of entries off by `composed`, sensitivity <= 2 / cos(pitch), + 4 eps per angle
    assert_close(spatial.matrix_to_rpy(Rz @ Ry @ Rx), [roll, pitch, yaw], 2 * composed / np.cos(pitch) + 4 * EPS,
                 'rpy(R)')
    position, rotation = spatial.pose_from_xyzrpy([1, 2, 3, roll, pitch, yaw])
    np.testing.assert_array_equal(position, [1, 2, 3])                  # copied
    assert_close(rotation, Rz @ Ry @ Rx, composed, 'pose rotation')


def test_slerp_endpoints_midpoint_and_shortest_path():
    identity = np.array([0.0, 0.0, 0.0, 1.0])
    # Eigen's slerp: θ = acos(q₀·q₁) and sin(s θ)/sin θ weights (about 10 roundings, sensitivity
    # <= 1/sin θ = √2 at 90°), then normalised (6): 20 eps on components <= 1
    SLERP = 20 * EPS
    assert_close(spatial.slerp(identity, Q_Z90, 0.0), identity, SLERP, 'slerp 0')
    assert_close(spatial.slerp(identity, Q_Z90, 1.0), Q_Z90, SLERP, 'slerp 1')
    q45 = np.array([0.0, 0.0, np.sin(np.pi / 8), np.cos(np.pi / 8)])
    assert_close(spatial.slerp(identity, Q_Z90, 0.5), q45, SLERP + EPS, 'slerp 1/2')
    # -q is the same rotation: slerp must take the short way (45 deg, not 135 deg)
    mid = spatial.slerp(identity, -Q_Z90, 0.5)
    angle = np.linalg.norm(spatial.log3(spatial.quaternion_to_matrix(mid)))
    # log3 of R(q): R off by 2 SLERP + TO_MATRIX, the angle's sensitivity to R's entries ~1/sin(45°)
    LOG = (2 * SLERP + TO_MATRIX) * np.sqrt(2) * 3 + 8 * EPS
    assert_close(angle, np.pi / 4, LOG, 'short way')
    # constant angular rate
    for s in np.linspace(0.0, 1.0, 11):
        R = spatial.quaternion_to_matrix(spatial.slerp(identity, Q_Z90, s))
        assert_close(spatial.log3(R), [0, 0, s * np.pi / 2], LOG, 'log3(slerp)')


def test_skew():
    rng = np.random.default_rng(2)
    for _ in range(50):
        a, b = rng.normal(size=3), rng.normal(size=3)
        # a x b both ways: 2 products and a difference per entry (3 eps |a| |b|) each
        bound = product_error(spatial.skew(a), b) + 3 * EPS * norm(a) * norm(b)
        assert_close(spatial.skew(a) @ b, np.cross(a, b), bound, '[a]x b')
        np.testing.assert_allclose(spatial.skew(a).T, -spatial.skew(a))
    np.testing.assert_array_equal(spatial.skew([1, 0, 0]), [[0, 0, 0], [0, 0, -1], [0, 1, 0]])


def test_log3_exp3():
    # log3 of an exact R: atan2/acos and a division, on π/2: 4 eps · π/2; exp3: cos/sin of π/2
    # (1 ulp each: cos(π/2) = 6e-17) in Rodrigues' products: 6 eps
    assert_close(spatial.log3(RZ90), [0, 0, np.pi / 2], 4 * EPS * np.pi / 2, 'log3')
    assert_close(spatial.exp3([0, 0, np.pi / 2]), RZ90, 6 * EPS, 'exp3')
    rng = np.random.default_rng(3)
    for _ in range(100):
        axis = rng.normal(size=3)
        vector = axis / np.linalg.norm(axis) * rng.uniform(0.0, np.pi - 1e-3)
        # exp3 rounds R's entries by 24 eps (Rodrigues), log3 reads them back (numerics.log3_bound)
        assert_close(spatial.log3(spatial.exp3(vector)), vector, log3_bound(np.linalg.norm(vector), 24 * EPS),
                     'log3(exp3(v))')
    for q in random_quaternions(50, seed=4):
        R = spatial.quaternion_to_matrix(q)
        # log3 of R (its entries off by TO_MATRIX), exp3 back (|∂ exp3| <= 1, its own 24 eps)
        bound = log3_bound(np.linalg.norm(spatial.log3(R)), TO_MATRIX) + 24 * EPS
        assert_close(spatial.exp3(spatial.log3(R)), R, bound, 'exp3(log3(R))')


def test_validate_rotation_refuses():
    with pytest.raises(ValueError, match='not orthonormal'):
        spatial.validate_rotation(np.diag([1.0, 2.0, 1.0]))
    with pytest.raises(ValueError, match='reflection'):
        spatial.validate_rotation(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match='3x3'):
        spatial.validate_rotation(np.eye(4))
    with pytest.raises(ValueError, match='NaN or Inf'):
        spatial.validate_rotation(np.full((3, 3), np.nan))
