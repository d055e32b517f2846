"""Cartesian impedance control, Sec. II-B of the paper (Eq. 4-6), with a nullspace posture task.

Symbols: ``J`` the TCP Jacobian (6 x n, base axes, rows [v; w]), ``M`` the joint inertia,
``Lambda = (J M⁻¹ Jᵀ)⁻¹`` the Cartesian inertia, ``K_x``/``D_x`` the Cartesian stiffness and
damping, ``x_tilde`` the pose error of Eq. 6, ``g`` the gravity torque. The nullspace task adds a
repulsion from the joint limits (:func:`joint_limit_torque`). All functions are plain
numpy on their arguments (no state) so that each equation can be tested on its own.
"""
import threading

import numpy as np
import pinocchio as pin

try:  # the LAPACK ufunc behind np.linalg.eigh, without its per-call checks (half the cost for 6x6)
    from numpy.linalg import _umath_linalg

    def _eigh(A):
        return _umath_linalg.eigh_lo(A, signature='d->dd')
except (ImportError, AttributeError):  # pragma: no cover - other numpy layouts
    _eigh = np.linalg.eigh



def _floored_inverse_root(mu, V, eigenvalue_floor):
    """V diag(1/√max(μ, floor)) Vᵀ of an eigendecomposition (μ, V)."""
    mu = np.maximum(mu, eigenvalue_floor)   # (a new array: an eigenpy solver's are read-only)
    np.sqrt(mu, out=mu)
    return (V / mu).dot(V.T)


try:  # Eigen's SelfAdjointEigenSolver through eigenpy (pinocchio's binding library): 2/3 of LAPACK's cost
    import eigenpy

    _solvers = threading.local()          # one solver per thread: its results are views of its storage

    def _inverse_root(S, eigenvalue_floor):
        """S^-½ = V diag(1/√μ) Vᵀ of a symmetric S = V diag(μ) Vᵀ, its eigenvalues raised to the
        floor first; without a raised eigenvalue Eigen's own operatorInverseSqrt (one call)."""
        solver = getattr(_solvers, 'solver', None)
        if solver is None:
            solver = _solvers.solver = eigenpy.SelfAdjointEigenSolver(S.shape[0])
        solver.compute(S)
        mu = solver.eigenvalues()             # ascending (a view of the solver's storage)
        if mu[0] >= eigenvalue_floor:
            return solver.operatorInverseSqrt()
        return _floored_inverse_root(mu, solver.eigenvectors(), eigenvalue_floor)
except (ImportError, AttributeError):  # pragma: no cover - pinocchio without eigenpy's solvers
    def _inverse_root(S, eigenvalue_floor):
        mu, V = _eigh(S)
        return _floored_inverse_root(mu, V, eigenvalue_floor)

#: Floor on the eigenvalues of Λ⁻¹ = J M⁻¹ Jᵀ (1/kg, 1/(kg m²)): caps Λ at 1/floor = 1000 near
#: singular configurations, where the exact Λ diverges along the lost direction.
LAMBDA_INV_EIGENVALUE_FLOOR = 1e-3


def pose_error(p, R, p_d, R_d):
    """x̃ = f(q̄) − x_d (Eq. 6) as a 6-vector [p − p_d; e_o], base axes.

    e_o is the rotation vector of R R_dᵀ (axis * angle, angle in [0, π]): the rotation that takes
    the desired orientation to the current one, in base axes. It equals 2 * sign(η) * ε of the
    error quaternion (ε its vector part, η its scalar part) to first order, and like it always
    takes the short way; K_x e_o is therefore a restoring moment towards R_d.
    """
    e0, e1, e2 = pin.log3(R.dot(R_d.T)).tolist()     # ndarray.dot: the @ gufunc's BLAS call, cheaper
    # p − p_d on plain floats (the same IEEE subtractions; numpy's call overhead is most of its cost)
    x, y, z = p.tolist()
    x_d, y_d, z_d = p_d.tolist()
    return np.array((x - x_d, y - y_d, z - z_d, e0, e1, e2))


def matrix_sqrt_spd(A):
    """Symmetric square root of a symmetric positive semidefinite matrix (eigen decomposition)."""
    eigenvalues, V = np.linalg.eigh(A)
    return (V * np.sqrt(np.maximum(eigenvalues, 0.0))) @ V.T


def cartesian_inertia(J, M_inv, eigenvalue_floor=LAMBDA_INV_EIGENVALUE_FLOOR, J_M_inv=None):
    """(Λ, Λ^½) with Λ = (J M⁻¹ Jᵀ)⁻¹, guarded near singularities.

    One eigen decomposition of Λ⁻¹ = V diag(μ) Vᵀ gives both Λ = V diag(1/μ) Vᵀ and its
    symmetric root A = V diag(1/√μ) Vᵀ (needed by :func:`damping_design`). Eigenvalues below
    ``eigenvalue_floor`` are raised to it (a damped inverse): away from singularities the result
    is exact, near them Λ stays bounded instead of diverging. ``J_M_inv``: J M⁻¹ when already
    known (the controller's period reuses it in the nullspace projection).
    """
    if J_M_inv is None:
        J_M_inv = J.dot(M_inv)              # ndarray.dot: the same BLAS products as @, less overhead
    A = _inverse_root(J_M_inv.dot(J.T), eigenvalue_floor)
    return A.dot(A), A


def damping_design(Lambda, stiffness, damping_ratio, Lambda_sqrt=None):
    """D_x by the factorization design (Albu-Schäffer et al. [17]).

    With Λ = A A and K_x = K₁ K₁ (symmetric roots), D_x = A D_ζ K₁ + K₁ D_ζ A, D_ζ = diag(ζ).
    ``stiffness`` is the 6x6 K_x or its diagonal (6,); ``damping_ratio`` a scalar or 6 values.
    D_x is symmetric; it is positive definite for ζ > 0 (both factors are). For Λ = m I and
    K_x = k I it is 2 ζ √(m k) I, the critically damped (ζ = 1) mass-spring value.
    ``Lambda_sqrt`` (A) may be passed when already known (see :func:`cartesian_inertia`).
    A stiffness diagonal in other axes (the compliant frame's, with ζ per axis of that frame):
    :func:`factorized_damping` with the factor D_ζ K₁ of lwr_hybrid_control.impedance_ramp.
    """
    A = matrix_sqrt_spd(Lambda) if Lambda_sqrt is None else Lambda_sqrt
    K = np.asarray(stiffness, dtype=float)
    zeta = np.asarray(damping_ratio, dtype=float)
    if K.ndim == 1:  # diagonal K_x: D_ζ K₁ = diag(ζ √k)
        return factorized_damping(A, zeta * np.sqrt(K))
    D_zeta = zeta if zeta.ndim == 0 else zeta[:, None]                   # diag(ζ) times a matrix
    return factorized_damping(A, D_zeta * matrix_sqrt_spd(K))


def factorized_damping(Lambda_sqrt, damping_factor):
    """D_x = A D_ζ K₁ + K₁ D_ζ A of the factorization design [17] from A = Λ^½ and the damping
    factor S = D_ζ K₁ (6x6, or its diagonal (6,)): K₁ D_ζ A = (A S)ᵀ (A, K₁, D_ζ symmetric).
    A diagonal S scales column j of A by Sⱼ."""
    S = damping_factor
    A_S = Lambda_sqrt * S if S.ndim == 1 else Lambda_sqrt.dot(S)
    return A_S + A_S.T


def impedance_torque(J, x_tilde, x_dot, K_x, D_x, g, x_dot_desired=None):
    """τ_ic = −Jᵀ (K_x x̃ + D_x (ẋ − ẋ_d)) + g (Eq. 5), ẋ = J θ̇ in the paper.

    The paper writes Eq. 5 for a fixed setpoint, ẋ_d = 0: ``x_dot_desired=None`` is Eq. 5 exactly
    as printed (the damper acts on the absolute TCP velocity). Given the setpoint's twist ẋ_d
    (6, base axes, [v; w]), the damper acts on the velocity relative to the moving setpoint; the
    spring term is the same either way.

    The paper prints g(q̄) inside the bracket that Jᵀ multiplies; that is a typo: g is a joint
    torque vector (n entries) and cannot be added to a Cartesian wrench. It is added in joint
    space, as in [17]. ``K_x``/``D_x`` are 6x6 matrices or, for ``K_x``, its diagonal (6,).
    """
    return g - J.T.dot(impedance_wrench(x_tilde, x_dot, K_x, D_x, x_dot_desired))


def impedance_wrench(x_tilde, x_dot, K_x, D_x, x_dot_desired=None):
    """K_x x̃ + D_x (ẋ − ẋ_d), the bracket of Eq. 5 (6, base axes): τ_ic = g − Jᵀ · this (see
    :func:`impedance_torque`; the controller's period multiplies the sum of its wrenches by Jᵀ once)."""
    K_x = np.asarray(K_x)
    spring = K_x * x_tilde if K_x.ndim == 1 else K_x.dot(x_tilde)
    velocity = x_dot if x_dot_desired is None else x_dot - x_dot_desired
    spring += D_x.dot(velocity)
    return spring


def joint_limit_torque(q, lower, upper, gain):
    """Repulsive joint torque k (clip(q, lower, upper) − q) away from the joint limits.

    ``lower``/``upper`` are where the repulsion starts: the joint limits moved inwards by the
    margin m (rad), ``lower = q_min + m``, ``upper = q_max − m``. Zero between them; beyond, a
    spring of stiffness ``gain`` (Nm/rad) pushes back, starting from zero at the margin
    (continuous: no torque step when a joint enters it). Unprojected: pass it to
    :func:`nullspace_torque` as ``tau_extra`` so that it produces no Cartesian force.
    """
    return gain * (np.minimum(np.maximum(q, lower), upper) - q)


def nullspace_torque(J, M, Lambda, q, q_nullspace, dq, k_ns, d_ns, M_inv=None, tau_extra=None):
    """(I − Jᵀ J̄ᵀ)(−k_ns (q − q_ns) − d_ns q̇ + τ_extra), J̄ = M⁻¹ Jᵀ Λ the dynamically consistent
    inverse.

    The projected torque produces no TCP acceleration (J M⁻¹ τ_ns = 0) and no Cartesian force:
    J̄ᵀ τ_ns = 0. ``M_inv`` may be passed when already known (then ``M`` is not used).
    ``tau_extra`` (n,) is a further joint torque of the nullspace task projected with the same
    projector (the joint-limit repulsion of :func:`joint_limit_torque`).
    """
    if M_inv is None:
        M_inv = np.linalg.inv(M)
    tau_0, wrench = nullspace_parts(J, Lambda, M_inv, q, q_nullspace, dq, k_ns, d_ns, tau_extra)
    return tau_0 - J.T.dot(wrench)


def nullspace_parts(J, Lambda, M_inv, q, q_nullspace, dq, k_ns, d_ns, tau_extra=None, J_M_inv=None):
    """(τ₀, J̄ᵀ τ₀) of :func:`nullspace_torque`, whose torque is τ₀ − Jᵀ (J̄ᵀ τ₀): the joint torque
    of the posture task and the wrench Λ J M⁻¹ τ₀ its projection removes (the controller's
    period multiplies the sum of its wrenches by Jᵀ once). ``J_M_inv``: J M⁻¹ when already known
    ((J M⁻¹) τ₀ instead of J (M⁻¹ τ₀): one product less, rounding only). ``k_ns``, ``d_ns`` may be
    0-d arrays (no scalar conversion per call)."""
    tau_0 = k_ns * (q_nullspace - q)          # = −k_ns (q − q_ns) bit for bit (IEEE a − b = −(b − a))
    tau_0 -= d_ns * dq
    if tau_extra is not None:
        tau_0 += tau_extra
    # J̄ᵀ τ₀ = Λ J M⁻¹ τ₀, evaluated right to left (matrix-vector products only)
    if J_M_inv is not None:
        return tau_0, Lambda.dot(J_M_inv.dot(tau_0))
    return tau_0, Lambda.dot(J.dot(M_inv.dot(tau_0)))
