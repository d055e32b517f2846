"""Rotations, quaternions and rigid transforms shared by the whole project (no ROS).

Conventions: quaternions are numpy arrays ``[x, y, z, w]`` (the ROS message order), rotation
matrices are 3x3 and map frame coordinates to base coordinates, roll-pitch-yaw angles are the
REP-103 fixed-axis X-Y-Z convention (R = Rz(yaw) Ry(pitch) Rx(roll)). 6-vectors are ordered
``[x, y, z, rx, ry, rz]``. The SO(3) exponential and logarithm come from Pinocchio.
Every function validates its input and raises ``ValueError`` naming the problem.
"""
import math

import numpy as np
import pinocchio as pin

_ORTHONORMAL_TOL = 1e-6


def as_finite_vector(value, length, name):
    """Return ``value`` as a float array of ``length`` entries, or raise ValueError saying why."""
    try:
        vector = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError, OverflowError) as error:     # Overflow: an int beyond 1.8e308
        raise ValueError(f'{name} must be a list of {length} numbers: {error}') from None
    if vector.size != length:
        raise ValueError(f'{name} must have {length} values, got {vector.size}')
    if not np.isfinite(vector).all():              # (the method: half np.all's call overhead)
        raise ValueError(f'{name} contains NaN or Inf: {vector.tolist()}')
    return vector


def short_repr(value, limit=40):
    """``repr(value)`` for a message, at most ``limit`` characters; an int too long to print
    (Python refuses beyond 4300 digits) by its number of digits."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 128:
        return f'an integer of ~{int(value.bit_length() * 0.30103) + 1} digits'
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + '...'


def as_finite_scalar(value, name):
    """Return ``value`` as a finite float, or raise ValueError naming ``name`` (for a bool, a
    string, NaN/Inf, or an int beyond the float range)."""
    if isinstance(value, (bool, str, bytes)):
        raise ValueError(f'{name} must be a number, got {short_repr(value, 60)}')
    try:
        number = float(value)
    except OverflowError:
        raise ValueError(f'{name} must be finite, got {short_repr(value)}') from None
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be a number, got {short_repr(value, 60)}') from None
    if not math.isfinite(number):
        raise ValueError(f'{name} must be finite, got {number}')
    return number


def normalize_quaternion(quaternion, name='quaternion'):
    """Unit quaternion ``[x, y, z, w]``; raises for a zero, tiny or non-finite one.

    Any finite scale from 1e-9 up is divided out (``math.hypot``: no overflow of the squares); a
    norm beyond the float range (components near 1.8e308) would be inf, and q / inf the zero
    quaternion, so such a quaternion is first scaled by its largest component; 1e300 * q names
    the rotation q names. A norm below 1e-9 is refused as zero
    (a default-constructed message, or a direction that is rounding noise)."""
    x, y, z, w = as_finite_vector(quaternion, 4, name).tolist()
    norm = math.hypot(x, y, z, w)              # plain floats (goals arrive at up to 1 kHz)
    if norm == math.inf:                       # > 1.8e308: scaled first (one rounding)
        largest = max(abs(x), abs(y), abs(z), abs(w))
        x, y, z, w = x / largest, y / largest, z / largest, w / largest
        norm = math.hypot(x, y, z, w)
    if norm < 1e-9:
        raise ValueError(f'{name} is zero (norm {norm:.3g}): it names no rotation')
    return np.array((x / norm, y / norm, z / norm, w / norm))


def quaternion_to_matrix(quaternion):
    """Rotation matrix of a quaternion ``[x, y, z, w]`` (normalised first)."""
    x, y, z, w = normalize_quaternion(quaternion)
    return pin.Quaternion(w, x, y, z).toRotationMatrix()


def quaternion_coefficients(rotation):
    """(x, y, z, w) of a rotation matrix as plain floats, sign as it comes (no validation).

    Eigen's algorithm (``Quaternion(Matrix3)``, Shepperd's: from the trace where it is positive,
    else from the largest diagonal element), its operations in its order: the same floats as the
    pinned pinocchio's ``Quaternion(R).coeffs()`` here (200 000 random rotations; test_spatial
    compares them within rounding) at a quarter of its cost, and without pinocchio 4.1's leak on
    C-ordered input (25-80 bytes a call)."""
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = np.asarray(rotation, dtype=float).ravel().tolist()
    t = m00 + (m11 + m22)                         # Eigen's trace sums in this order
    if t > 0.0:
        t = math.sqrt(t + 1.0)
        w = 0.5 * t
        t = 0.5 / t
        return (m21 - m12) * t, (m02 - m20) * t, (m10 - m01) * t, w
    m = ((m00, m01, m02), (m10, m11, m12), (m20, m21, m22))
    i = 1 if m11 > m00 else 0
    if m22 > m[i][i]:
        i = 2
    j = (i + 1) % 3
    k = (j + 1) % 3
    t = math.sqrt(m[i][i] - m[j][j] - m[k][k] + 1.0)
    q = [0.0, 0.0, 0.0, 0.0]
    q[i] = 0.5 * t
    t = 0.5 / t
    q[3] = (m[k][j] - m[j][k]) * t
    q[j] = (m[j][i] + m[i][j]) * t
    q[k] = (m[k][i] + m[i][k]) * t
    return tuple(q)


def matrix_to_quaternion(rotation):
    """Quaternion ``[x, y, z, w]`` with w >= 0 of a rotation matrix."""
    q = np.array(quaternion_coefficients(validate_rotation(rotation)))
    return -q if q[3] < 0 else q


def validate_rotation(rotation, name='rotation'):
    """A 3x3 proper orthonormal matrix, or ValueError."""
    try:
        R = np.asarray(rotation, dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f'{name} must be a 3x3 matrix: {error}') from None
    if R.shape != (3, 3):
        raise ValueError(f'{name} must be a 3x3 matrix, got shape {R.shape}')
    if not np.all(np.isfinite(R)):
        raise ValueError(f'{name} contains NaN or Inf')
    error = np.abs(R.T @ R - np.eye(3)).max()
    if error > _ORTHONORMAL_TOL:
        raise ValueError(f'{name} is not orthonormal (|R^T R - I| = {error:.3g})')
    if np.linalg.det(R) < 0:
        raise ValueError(f'{name} is a reflection (det = -1), not a rotation')
    return R


def rpy_to_matrix(rpy):
    """R = Rz(yaw) Ry(pitch) Rx(roll) from ``[roll, pitch, yaw]`` in rad."""
    roll, pitch, yaw = as_finite_vector(rpy, 3, 'roll-pitch-yaw')
    return pin.rpy.rpyToMatrix(roll, pitch, yaw)


def matrix_to_rpy(rotation):
    """``[roll, pitch, yaw]`` of a rotation matrix (inverse of :func:`rpy_to_matrix`)."""
    return np.asarray(pin.rpy.matrixToRpy(validate_rotation(rotation)), dtype=float)


def pose_from_xyzrpy(xyzrpy, name='pose'):
    """(position, rotation) from ``[x, y, z, roll, pitch, yaw]``."""
    values = as_finite_vector(xyzrpy, 6, name)
    return values[:3].copy(), rpy_to_matrix(values[3:])


def skew(vector):
    """Skew-symmetric matrix [v]x with [v]x u = v x u."""
    x, y, z = np.asarray(vector, dtype=float).reshape(3)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def log3(rotation):
    """Rotation vector (axis * angle, rad) of a rotation matrix (ValueError if it is none)."""
    return np.asarray(pin.log3(validate_rotation(rotation)), dtype=float)


def exp3(rotation_vector):
    """Rotation matrix of a rotation vector (axis * angle, rad); ValueError for NaN/Inf or an
    angle whose norm overflows."""
    v = as_finite_vector(rotation_vector, 3, 'rotation vector')
    R = np.asarray(pin.exp3(v), dtype=float)
    if not np.isfinite(R).all():
        raise ValueError(f'rotation vector {v.tolist()} is too large: its angle overflows')
    return R


def slerp(q0, q1, s):
    """Spherical linear interpolation between unit quaternions ``[x, y, z, w]``, s in [0, 1]."""
    a, b = normalize_quaternion(q0), normalize_quaternion(q1)
    x0, y0, z0, w0 = a
    x1, y1, z1, w1 = b
    qa, qb = pin.Quaternion(w0, x0, y0, z0), pin.Quaternion(w1, x1, y1, z1)
    q = np.array(qa.slerp(float(s), qb).coeffs(), dtype=float)
    return q / np.linalg.norm(q)
