"""Ramped impedance: what the impedance law reads moves to a new value over a time, never at once.

Shape after Mayr's Cartesian-Impedance-Controller: one small object per ramped quantity with a
*target* (the parameter as last set) and a *current* value (what the law reads), moved toward the
target by :meth:`Ramp.advance` once per control period. A change starts a linear interpolation
from the current value (wherever an earlier ramp left it) to the new target over ``duration``
seconds; a change to the value already targeted moves nothing.

:class:`TaskImpedance` is the Cartesian stiffness and its damping, diagonal in the axes of the
compliant frame Σc at the TCP (issue 17, point 3): with R_c Σc's rotation,

    K_x = blockdiag(R_c diag(k_t) R_cᵀ, R_c diag(k_r) R_cᵀ),
    D_ζ K₁ = blockdiag(R_c diag(ζ_t √k_t) R_cᵀ, R_c diag(ζ_r √k_r) R_cᵀ)   (the damping factor),

k = ``stiffness`` and ζ = ``damping_ratio`` in Σc's axes. The damping design of [17]
(impedance.factorized_damping) takes D_ζ K₁; both matrices are symmetric and share Σc's axes as
eigenvectors, so D_ζ and K₁ commute as the design requires. With R_c = I (Σc = base, the default)
both are kept as their diagonals: exactly the numbers of the base-axes law. A change of R_c is a
change of stiffness too: the rotation is ramped (slerp) with the gains.

:func:`preload_shift` keeps the spring's share of a press when the stiffness along a
force-controlled axis changes (see there).
"""
import math

import numpy as np
import pinocchio as pin


class Ramp:
    """A value (array of any shape) the law reads as ``current``, moved linearly to ``target``.

    ``retarget(value, duration)`` starts a ramp from ``current`` to ``value`` over ``duration``
    seconds (0 = at once); ``advance(dt)`` moves ``current`` by one period. ``current`` is
    replaced, never written in place, so a caller may keep the previous one.
    """

    def __init__(self, value):
        self.target = np.array(value, dtype=float)
        self.current = self.target.copy()
        self._start = self.current
        self._duration = 0.0
        self._elapsed = 0.0
        self.moving = False

    def retarget(self, value, duration):
        """New target; True when it differs from the old one (then a ramp starts)."""
        value = np.array(value, dtype=float)
        if value.shape == self.target.shape and np.array_equal(value, self.target):
            return False
        self.target = value
        self._start = self.current
        self._elapsed = 0.0
        self._duration = float(duration)
        self.moving = self._duration > 0.0 and not np.array_equal(self.current, value)
        if not self.moving:
            self.current = value.copy()
        return True

    def _interpolate(self, fraction):
        return self._start + fraction * (self.target - self._start)

    def advance(self, dt):
        """One period of ``dt`` s; True when ``current`` changed."""
        if not self.moving:
            return False
        self._elapsed += dt if dt > 0.0 else 0.0
        fraction = self._elapsed / self._duration
        if fraction >= 1.0:
            self.current = self.target.copy()
            self.moving = False
        elif fraction > 0.0:
            self.current = self._interpolate(fraction)
        else:
            return False
        return True


class RotationRamp(Ramp):
    """A rotation matrix moved along the geodesic (slerp) from where it is to the target."""

    def retarget(self, value, duration):
        changed = super().retarget(value, duration)
        if changed:
            self._axis_angle = pin.log3(self.target @ self._start.T)     # start -> target, base axes
        return changed

    def _interpolate(self, fraction):
        return pin.exp3(fraction * self._axis_angle) @ self._start


_I3 = np.eye(3)


def _in_axes(R, diagonal):
    """blockdiag(R diag(d_t) Rᵀ, R diag(d_r) Rᵀ) of a 6-vector ``diagonal``."""
    M = np.zeros((6, 6))
    M[:3, :3] = (R * diagonal[:3]) @ R.T
    M[3:, 3:] = (R * diagonal[3:]) @ R.T
    return M


class TaskImpedance:
    """Cartesian stiffness K_x and damping factor D_ζ K₁ in base axes, diagonal in Σc's axes at
    the TCP, each of stiffness, damping ratio and Σc's rotation ramped (module docstring).

    ``stiffness`` / ``damping_factor``: what the law reads this period, (6,) diagonals while
    Σc's rotation is exactly the identity and stays so, 6x6 matrices otherwise.
    """

    def __init__(self, stiffness, damping_ratio, rotation):
        self.k = Ramp(stiffness)
        self.zeta = Ramp(np.broadcast_to(np.asarray(damping_ratio, dtype=float), (6,)))
        self.rotation = RotationRamp(rotation)
        self._update()

    @property
    def moving(self):
        return self.k.moving or self.zeta.moving or self.rotation.moving

    def retarget(self, stiffness, damping_ratio, rotation, duration):
        """New targets (Σc axes); True when any of them changed."""
        changed = self.k.retarget(stiffness, duration)
        changed |= self.zeta.retarget(np.broadcast_to(np.asarray(damping_ratio, dtype=float), (6,)), duration)
        changed |= self.rotation.retarget(rotation, duration)
        if changed:
            self._update()
        return changed

    def advance(self, dt):
        """One period; True when what the law reads changed."""
        changed = self.k.advance(dt)
        changed |= self.zeta.advance(dt)
        changed |= self.rotation.advance(dt)
        if changed:
            self._update()
        return changed

    def _update(self):
        k, zeta, R = self.k.current, self.zeta.current, self.rotation.current
        factor = zeta * np.sqrt(k)                                  # D_ζ K₁ in Σc's axes
        if self.rotation.moving or not np.array_equal(R, _I3):
            self.stiffness, self.damping_factor = _in_axes(R, k), _in_axes(R, factor)
        else:                                                        # Σc = base: the diagonals
            self.stiffness, self.damping_factor = k, factor


def preload_shift(K_old, K_new, x_tilde, axes):
    """Setpoint shift δ (6, base axes [m; rad]) along force-controlled ``axes`` that keeps the
    spring's wrench along them when the stiffness changes from ``K_old`` to ``K_new``.

    In contact the setpoint x_d sits off the TCP along a force-controlled axis: the spring
    −K_x x̃ (x̃ = x − x_d, Eq. 6) is part of the press the PI loop balances (12.5 N of the 10 N
    press at 500 N/m, Sec. V-C). Changing K_x alone would change the press by ΔK x̃ (25 N for
    500 → 1500 N/m) until the integrator caught up. Moving x_d to x_d + E δ, with E the force
    axes (6 x m, unit columns, base axes), such that Eᵀ K_new (x̃ − E δ) = Eᵀ K_old x̃:

        (Eᵀ K_new E) δ_E = Eᵀ (K_new − K_old) x̃,    δ = E δ_E,

    keeps the spring's wrench along the force axes; along the motion axes nothing moves. Axes
    whose new stiffness is zero keep their offset (no spring to preserve a preload with).
    For rotations the shift is first order in x̃ (applied per period of a ramp: its steps are
    small).
    """
    m = axes.shape[1]
    if m == 0:
        return None
    if K_new.ndim == 1:
        KE = K_new[:, None] * axes
        change = (K_new - K_old) * x_tilde if K_old.ndim == 1 else K_new * x_tilde - K_old @ x_tilde
        scale = float(K_new.max())
    else:
        KE = K_new @ axes
        change = K_new @ x_tilde - (K_old * x_tilde if K_old.ndim == 1 else K_old @ x_tilde)
        scale = float(np.abs(K_new).max())
    floor = 1e-9 * max(1.0, scale)                  # a stiffness this small along an axis is none
    if m == 1:                                       # one force axis (the common case)
        e = axes[:, 0]
        k = float(e @ KE[:, 0])
        if not k > floor:
            return None
        delta = e * (float(e @ change) / k)
    else:
        M = axes.T @ KE                              # Eᵀ K_new E, m x m
        keep = M.diagonal() > floor
        if not keep.any():
            return None
        delta_E = np.zeros(m)
        try:
            delta_E[keep] = np.linalg.solve(M[np.ix_(keep, keep)], (axes.T @ change)[keep])
        except np.linalg.LinAlgError:
            return None
        delta = axes @ delta_E
    return delta if math.isfinite(float(delta @ delta)) else None
