"""Rounding bounds for the tests' numerical tolerances (not a test module; docs/testing.md).

A test that compares a floating-point result with its exact value allows the worst-case rounding
error of that computation, computed from the actual operands: machine epsilon × the conditioning
of what is inverted or decomposed × the magnitudes involved. The bounds are first order and
worst case (Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed., Ch. 3, 7, 14, 19):
they hold for any summation order, blocking, threading and with or without FMA, i.e. for every
BLAS kernel, on every CPU. They use eps = 2u (u the unit roundoff), a factor 2 over the
first-order constants that covers their second-order terms.

Set ``LWR_TOLERANCE_REPORT=<file>`` to append, for each :func:`assert_close`, the test, the
largest error seen and the bound (how tight a bound is on this machine and kernel).
"""
import os

import numpy as np

EPS = np.finfo(float).eps
TINY = np.finfo(float).smallest_subnormal      # the absolute rounding unit of underflow
#: Rounding of spatial.quaternion_to_matrix on entries <= 1: normalising q (|q|: 4 products, 3
#: sums, a root; a division) is 6 eps relative, doubled in R's quadratic entries, + their own 4.
QUATERNION_TO_MATRIX = 16 * EPS
#: Rounding of spatial.matrix_to_quaternion of a rotation rounded like QUATERNION_TO_MATRIX
#: (Eigen: a root of 1 + the largest diagonal entry, then differences over it, sensitivity <= 2).
MATRIX_TO_QUATERNION = 2 * QUATERNION_TO_MATRIX + 8 * EPS


def norm(value):
    """Frobenius norm (2-norm of a vector, |x| of a scalar): |A B|_F <= |A|_F |B|_F, and
    || |A| |B| ||_F <= |A|_F |B|_F, so the componentwise product bounds below stay bounds.
    Scaled by the largest entry first: np.linalg.norm squares, and of a 1e-202 vector it is 0."""
    magnitude = np.abs(np.atleast_1d(np.asarray(value, dtype=float)))
    largest = float(magnitude.max()) if magnitude.size else 0.0
    if largest == 0.0 or not np.isfinite(largest):
        return largest
    return largest * float(np.linalg.norm(magnitude / largest))


def product_error(*factors):
    """Bound on |fl(F₁ F₂ ⋯ F_k) − F₁ F₂ ⋯ F_k|_F for matrices, vectors and scalars evaluated in
    any order: γ_m | |F₁| |F₂| ⋯ |F_k| |_F (Higham Eq. 3.13, componentwise, a chain adding its
    products' m to first order), m the sum of the inner dimensions. Componentwise, so a large
    wrist entry of M⁻¹ is charged only where it multiplies."""
    arrays = [np.abs(np.asarray(f, dtype=float)) for f in factors]
    inner = sum(a.shape[-1] if a.ndim >= 1 else 1 for a in arrays[:-1])
    magnitude = arrays[0]
    for a in arrays[1:]:
        magnitude = magnitude * a if magnitude.ndim == 0 or a.ndim == 0 else magnitude @ a
    # below the normal range a rounding is absolute, up to one subnormal unit per operation
    return inner * EPS * norm(magnitude) + inner * TINY * np.size(magnitude)


def log3_bound(angle, entry_error=24 * EPS):
    """|log3(R) − exact| for R's entries off by ``entry_error`` (24 eps: an exp3, test_spatial),
    following Pinocchio's log3: θ = acos((tr R − 1)/2) (cos off by 1.5 e + 3 eps), v = θ/sin θ ×
    unskew(R) (off by e + eps): |δv| <= |sin θ − θ cos θ| / sin²θ (1.5 e + 3 eps) + θ/sin θ (e + eps)
    + 3 eps θ, which grows as π/sin²θ towards π; within cos θ < −1 + eps^(1/3) (θ > π − 3.5e-3) it
    reads the axis from R + Rᵀ instead (well conditioned: 64 (e + eps) θ)."""
    e = entry_error
    if np.cos(angle) < -1.0 + EPS ** (1.0 / 3.0):
        return 64 * (e + EPS) * max(angle, 1.0)
    if angle < 1e-4:                                    # (sin θ − θ cos θ)/sin²θ ≈ θ/3, θ/sin θ ≈ 1
        return angle / 3 * (1.5 * e + 3 * EPS) + (e + EPS) * (1 + angle) + 3 * EPS * angle
    sin, cos = np.sin(angle), np.cos(angle)
    return (abs(sin - angle * cos) / sin ** 2 * (1.5 * e + 3 * EPS) + angle / sin * (e + EPS)
            + 3 * EPS * angle)


def fixed_point_error(step, lipschitz):
    """Distance of an iterate to the fixed point of a contraction with constant L < 1 when the
    last step was ``step``: |x − x*| <= step / (1 − L) (an algorithm's tolerance, not rounding)."""
    return step / (1.0 - lipschitz)


def cond(A):
    """2-norm condition number σ_max / σ_min."""
    return float(np.linalg.cond(np.asarray(A, dtype=float)))


def scaled_cond(A):
    """Condition number of D⁻½ A D⁻½, D = diag(A), for a symmetric positive definite A: what
    Cholesky-based inversion and solves of A lose (van der Sluis; Higham Thm 10.7), far below
    cond(A) for a joint inertia whose wrist entries are 10⁴ times smaller than the shoulder's."""
    A = np.asarray(A, dtype=float)
    d = 1.0 / np.sqrt(np.diag(A))
    return cond(d[:, None] * A * d)


def projector_error(A, M):
    """Rounding of kinestatic.projector(A, M) = A (Aᵀ M A)⁻¹ Aᵀ M (Eq. 13; A's columns scaled to a
    largest entry of 1 first, one rounding): the Gram matrix G = Aᵀ M A rounds by
    product_error(Aᵀ, M, A), the solve G X = Aᵀ M is backward stable (6 eps |G|), so X is off by
    cond(G) (|δG| / |G|) |X| + |δ(Aᵀ M)| / σ_min(G); P = A X adds |A| |δX| and its product."""
    A = np.asarray(A, dtype=float)
    M = np.asarray(M, dtype=float)
    if A.shape[1] == 0:
        return 0.0
    A = A / np.abs(A).max(axis=0)
    G = A.T @ M @ A
    X = np.linalg.solve(G, A.T @ M)
    sigma = np.linalg.svd(G, compute_uv=False)
    delta_G = product_error(A.T, M, A) + 6 * EPS * norm(G)
    delta_X = (sigma[0] / sigma[-1]) * delta_G / norm(G) * norm(X) + product_error(A.T, M) / sigma[-1]
    return norm(A) * delta_X + product_error(A, X) + EPS * norm(np.abs(A) @ np.abs(X))


def inverse_error_matrix(A):
    """Componentwise bound on |fl(inv(A)) − A⁻¹| (LU with partial pivoting, no growth: |L̂| |Û|
    ~ |A|; Higham Ch. 14): n eps |A⁻¹| |A| |A⁻¹|. For a twist transform K = [R, [d]x R; 0, R] it
    grows as |d|, where the normwise n eps cond(K) |K⁻¹| grows as |d|³ (3000x more at 140)."""
    A = np.asarray(A, dtype=float)
    X = np.abs(np.linalg.inv(A))
    return A.shape[0] * EPS * X @ np.abs(A) @ X


def inverse_error(A):
    """|inverse_error_matrix(A)|_F."""
    return norm(inverse_error_matrix(A))


def solve_error(A, x, rhs_error=0.0):
    """Bound on the error of x solving A x = b (square or full column rank least squares with a
    consistent b) by a backward-stable method (LU, Cholesky, QR, SVD, eigh): n eps cond(A) |x|
    (its own rounding, n = columns of A) + rhs_error / σ_min(A) (an error already in b)."""
    A = np.asarray(A, dtype=float)
    sigma = np.linalg.svd(A, compute_uv=False)
    return A.shape[1] * EPS * (sigma[0] / sigma[-1]) * norm(x) + rhs_error / sigma[-1]


def nullspace_bounds(J, M_inv, Lambda, tau_0, tau, inverse_error=None):
    """Rounding bounds of the nullspace identities of τ = τ₀ − Jᵀ (Λ (J (M⁻¹ τ₀))) (evaluated
    right to left as in nullspace_torque): (bound on J M⁻¹ τ, on J̄ᵀ τ = Λ J M⁻¹ τ, on τ).

    Each stage y₁ = M⁻¹ τ₀, y₂ = J y₁, y₃ = Λ y₂, τ = τ₀ − Jᵀ y₃ rounds by at most γ_n |A| |y|
    (componentwise, Higham Eq. 3.13); its error reaches J M⁻¹ τ through the exact sensitivity
    (−J, −Λ⁻¹ Λ = −I, −Λ⁻¹, J M⁻¹). Λ = (Λ⁻¹ + E)⁻¹ from a backward-stable eigh of the rounded
    Λ⁻¹ = J M⁻¹ Jᵀ (6 eps |Λ⁻¹| normwise, γ₁₄ |J| |M⁻¹| |Jᵀ| componentwise), adds E Λ y₂ = E y₃;
    the check's own product adds its rounding. J̄ᵀ τ is Λ times the same. ``inverse_error`` bounds (|.|,
    componentwise) the difference between the M⁻¹ τ used for τ and ``M_inv``."""
    aJ, aM, aL = np.abs(J), np.abs(M_inv), np.abs(Lambda)
    Lambda_inv = J @ M_inv @ J.T
    y1 = M_inv @ tau_0
    y2 = J @ y1
    y3 = Lambda @ y2
    y4 = J.T @ y3
    d1 = 7 * EPS * aM @ np.abs(tau_0)
    if inverse_error is not None:
        d1 = d1 + inverse_error @ np.abs(tau_0)
    d2 = 7 * EPS * aJ @ np.abs(y1)
    d3 = 6 * EPS * aL @ np.abs(y2)
    d4 = 6 * EPS * aJ.T @ np.abs(y3) + EPS * (np.abs(tau_0) + np.abs(y4))
    # Λ's error E Λ y₂ = E y₃: eigh's backward error is normwise (6 eps |Λ⁻¹| |y₃|), the rounding of
    # Λ⁻¹ = J M⁻¹ Jᵀ componentwise (γ₁₄ |J| |M⁻¹| |Jᵀ| |y₃|)
    E_normwise = 6 * EPS * norm(Lambda_inv) * norm(y3)
    E_vector = 14 * EPS * (aJ @ aM @ aJ.T) @ np.abs(y3)
    # sensitivities as |product| (|A δ| <= |A| |δ| for the actual matrix A): the light wrist's large
    # entries of M⁻¹ meet its small Cartesian inertia inside the product, not in |J| |M⁻¹| |Jᵀ| ...
    JM = np.abs(J @ M_inv)
    LJ, LJM = np.abs(Lambda @ J), np.abs(Lambda @ J @ M_inv)
    JtL, JtLJ = np.abs(J.T @ Lambda), np.abs(J.T @ Lambda @ J)
    acceleration = (norm(aJ @ d1 + d2 + np.abs(Lambda_inv) @ d3 + JM @ d4 + E_vector) + E_normwise
                    + product_error(J, M_inv, tau))
    force = (norm(LJ @ d1 + aL @ d2 + d3 + LJM @ d4 + aL @ E_vector) + norm(Lambda) * E_normwise
             + product_error(Lambda, J, M_inv, tau))
    torque = norm(JtLJ @ d1 + JtL @ d2 + aJ.T @ d3 + d4 + JtL @ E_vector) + norm(J.T @ Lambda) * E_normwise
    return acceleration, force, torque


def assert_close(actual, desired, bound, what=''):
    """assert_allclose(actual, desired, rtol=0, atol=bound), the bound derived in the test."""
    actual, desired = np.asarray(actual, dtype=float), np.asarray(desired, dtype=float)
    report = os.environ.get('LWR_TOLERANCE_REPORT')
    if report:
        error = float(np.abs(actual - desired).max()) if actual.size else 0.0
        test = os.environ.get('PYTEST_CURRENT_TEST', '?').split(' ')[0]
        with open(report, 'a', encoding='utf-8') as stream:
            stream.write(f'{test}\t{what}\t{error:.3e}\t{bound:.3e}\n')
    np.testing.assert_allclose(actual, desired, rtol=0, atol=bound, err_msg=what)
