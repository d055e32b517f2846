"""Task switches as hand-overs, and where the compliant frame sits (no ROS).

A task is the selection vector s in the compliant frame Σ_c (with the filters' length scale and
metric, Sec. III-IV). When it changes while the robot runs, what the robot does at that instant —
its pose, the setpoint's spring, the force law's output and the measured wrench — is the initial
condition of the new task. :func:`hand_over` computes that initial condition, per direction:

* **force in both tasks** (the common directions): the setpoint keeps its offset from the TCP, so
  its spring preload against a surface stays, and so does the desired wrench F_d;
* **motion → force** (entering): the setpoint moves onto the TCP by the part of its offset whose
  spring force the measured wrench balances, and the force law takes that press over — the press
  it had stays, now held by the force law (a later stiffness change does not scale it); F_d starts
  at the measured wrench along the new force axes and moves to the goal at ``max_wrench_rate``,
  fed forward (:class:`PressRamp`);
* **force → motion** (leaving): the setpoint moves onto the TCP along these directions and the
  spring's preload it held there is handed to the force law's output, which releases it together
  with its own output (the integral of an axis leaving the force subspace fades with
  ``force_fade_time``), while the goal the setpoint follows there comes from the TCP with the
  same time constant (:class:`ReleaseRamp`): the contact force moves monotonically to the new
  task's equilibrium;
* **motion in both**: the setpoint goes on towards the new consistent goal, rate-limited.

The torque is the same before and after: the spring force removed from the setpoint is added to
the force law's output in the same period.

A change that leaves the task mathematically the same (:func:`same_task`: the same selection and
Σ_c, and the same filters in physical units) is no hand-over at all: reference, setpoint and force
law stay untouched, so the consistent goal does not move. The length scale is always such a
change for the tasks of a selection vector: their P_B (Eq. 13, identity metric) is diagonal in
Σ_c, so it commutes with the pseudo scaling S = diag(1, 1, 1, p, p, p) of Eq. 16, and the
filter in physical units, K₁ S⁻¹ P_B S K₁⁻¹ = K₁ P_B K₁⁻¹ (K₁ the adjoint of Eq. 20 at p = 1),
does not depend on p wherever o_c is; the Delta metric, where it is regular, gives the same
projectors for elementary vectors.

Where Σ_c sits (``compliant_frame_reference``, :func:`compliant_frame_pose`):

* ``'task_start'`` (default): ``compliant_frame`` is given in the task-start frame — the base's
  axes, its origin at the task's reference point, the TCP where the task starts (the first control
  period, and every hand-over). All zeros: Σ_c at the task point, axes parallel to the base, as
  the paper's Fig. 1 places it; goals in base axes keep their meaning.
* ``'base'``: ``compliant_frame`` is the pose of Σ_c in ``lwr_base_link``, fixed. A rotation of
  the goal is then a rotation about Σ_c's axes through o_c, seen at the TCP as a rotation plus a
  translation (o_c − p) x ω (the adjoint K of Eq. 20 in the pseudo-twist of Eq. 16). Along a
  force-controlled axis that translation is filtered *with* the rotation: with o_c at the base
  origin and the TCP 0.8 m away, turning the tool by 0.1 rad about y while pressing along z moves
  the consistent goal 40 mm along z.
"""
import numpy as np
import pinocchio as pin

from . import spatial
from .impedance import pose_error

COMPLIANT_FRAME_REFERENCES = ('task_start', 'base')

#: two filters are the same task if their physical-unit filters differ by less than this (their
#: entries are O(1): a projector's; round-off of Eq. 13 and 19 is ~1e-15)
SAME_TASK_TOLERANCE = 1e-9
_DIRECTION_TOLERANCE = 1e-9           # cosine 1 - this: a direction lies in a subspace


def check_compliant_frame_reference(value):
    """The value if it is one of COMPLIANT_FRAME_REFERENCES, else ValueError naming them."""
    if not isinstance(value, str) or value not in COMPLIANT_FRAME_REFERENCES:
        raise ValueError(f"compliant_frame_reference must be 'task_start' (the compliant_frame pose is relative "
                         f"to the TCP where the task starts, base axes) or 'base' (the pose in lwr_base_link), "
                         f'got {value!r}')
    return value


def compliant_frame_pose(compliant_frame, reference, task_start=None):
    """Σ_c's pose (o_c, R_c) in the base frame from the parameter ``compliant_frame`` (x y z roll
    pitch yaw) given in ``reference`` ('base': lwr_base_link; 'task_start': base axes at
    ``task_start``, the task's reference point; None before the task started: the base origin)."""
    p, R = spatial.pose_from_xyzrpy(compliant_frame, 'compliant_frame')
    if reference == 'task_start' and task_start is not None:
        p = np.asarray(task_start, dtype=float) + p
    return p, R


# ------------------------------------------------------------------------------ directions
def force_directions(task_filter, part):
    """Base-frame unit vectors (columns) of the force-controlled (``part`` = slice(0, 3)) or
    torque-controlled (slice(3, 6)) axes of the compliant frame of ``task_filter``. For a general
    task model (task_model.py) an orthonormal basis of the force (moment) parts of its consistent
    wrenches a: the directions along which a pure translation (rotation) is not free (the screw
    of pitch h along z: z is in both, its advance and its turn are coupled)."""
    coordinates = _force_coordinates(task_filter)
    if coordinates is None:
        selected = np.asarray(task_filter.selection_vector)[part].astype(bool)
        return np.asarray(task_filter.compliant_rotation)[:, selected]
    W = coordinates[0][:, task_filter.task.force_mask]
    return subspace_basis(np.asarray(task_filter.compliant_rotation) @ W[part])


def _force_coordinates(task_filter):
    """(W, W^-1) of a general task model's filter, None for a selection vector's (Σ_c's axes)."""
    return getattr(task_filter, 'force_coordinates', None)


def _wrench_columns(task_filter):
    """The force law's coordinate columns (6 x 6, Σ_c's axes turned to base axes, physical units,
    moments about Σ_c's origin) and its mask."""
    R6 = np.zeros((6, 6))
    R6[:3, :3] = R6[3:, 3:] = task_filter.compliant_rotation
    coordinates = _force_coordinates(task_filter)
    if coordinates is None:
        return R6, np.asarray(task_filter.selection_vector).astype(bool)
    return R6 @ coordinates[0], task_filter.task.force_mask


def subspace_basis(M, tolerance=_DIRECTION_TOLERANCE):
    """Orthonormal columns spanning the columns of ``M`` (3 x k), singular values above
    ``tolerance`` (the columns of M are unit vectors or their projections)."""
    if M.shape[1] == 0:
        return np.zeros((3, 0))
    U, singular, _ = np.linalg.svd(M, full_matrices=False)
    return U[:, singular > tolerance]


def common_projector(A, B, tolerance=_DIRECTION_TOLERANCE):
    """Orthogonal projector (3x3) onto the intersection of the spans of the orthonormal columns
    of ``A`` and ``B`` (the principal directions with cosine 1)."""
    if A.shape[1] == 0 or B.shape[1] == 0:
        return np.zeros((3, 3))
    U, cosines, _ = np.linalg.svd(A.T @ B)
    common = A @ U[:, :cosines.size][:, cosines > 1.0 - tolerance]
    return common @ common.T


def leaving_projector(A_old, A_new):
    """Orthogonal projector onto the directions force-controlled in the old task (columns
    ``A_old``) that are not in the new one's span (``A_new``): (I − P_new) span(A_old)."""
    P_new = A_new @ A_new.T
    L = subspace_basis((np.eye(3) - P_new) @ A_old)
    return L @ L.T


def entering_axes(old_filter, new_filter):
    """Mask (6,) of the new Σ_c's axes that are force/torque-controlled in the new task and whose
    direction is not force/torque-controlled in the old one: their F_d starts at the measurement."""
    mask = np.zeros(6, dtype=bool)
    if _force_coordinates(old_filter) is not None or _force_coordinates(new_filter) is not None:
        # general task models: a coordinate of the new force law enters if its wrench column is
        # not in the span of the old force coordinates (both turned to base axes; like the axes
        # of a selection vector, compared as if both Σ_c had the same origin)
        W_old, mask_old = _wrench_columns(old_filter)
        W_new, mask_new = _wrench_columns(new_filter)
        old_span = _orthonormal(W_old[:, mask_old])
        for axis in np.flatnonzero(mask_new):
            column = W_new[:, axis] / np.linalg.norm(W_new[:, axis])
            outside = column - old_span @ (old_span.T @ column)
            mask[axis] = float(np.linalg.norm(outside)) > _DIRECTION_TOLERANCE ** 0.5
        return mask
    s_new = np.asarray(new_filter.selection_vector).astype(bool)
    R_new = np.asarray(new_filter.compliant_rotation)
    for part in (slice(0, 3), slice(3, 6)):
        A_old = force_directions(old_filter, part)
        P_old = A_old @ A_old.T
        for k, axis in enumerate(range(part.start, part.stop)):
            if s_new[axis]:
                inside = float(np.linalg.norm(P_old @ R_new[:, k]))
                mask[axis] = inside < 1.0 - _DIRECTION_TOLERANCE
    return mask


def _orthonormal(M):
    """Orthonormal columns spanning the columns of ``M`` (6 x k, any scale)."""
    if M.shape[1] == 0:
        return np.zeros((M.shape[0], 0))
    U, singular, _ = np.linalg.svd(M / np.linalg.norm(M, axis=0), full_matrices=False)
    return U[:, singular > _DIRECTION_TOLERANCE]


# ------------------------------------------------------------------------------ the hand-over
def physical_filters(task_filter):
    """(P_B, P_a) of Eq. 19 in physical units (base axes, about the reference point): the maps
    the filters apply to a twist and a wrench, with the pseudo scaling of Eq. 16 undone."""
    p = task_filter.length_scale
    scale = np.array([1.0, 1.0, 1.0, p, p, p])
    P_B = task_filter.P_B_base * (scale[None, :] / scale[:, None])     # S⁻¹ P S, S = diag(scale)
    P_a = task_filter.P_a_base * (scale[:, None] / scale[None, :])     # S P S⁻¹ on [f; m] (m / p)
    return P_B, P_a


def same_task(old_filter, new_filter):
    """True if ``new_filter`` filters every goal as ``old_filter`` does (the same selection, Σ_c
    and, at the old reference, the same filters in physical units): e.g. a length scale or metric
    change of an elementary task model. ``new_filter`` gets the old reference if it has none."""
    if old_filter.reference_position is None:
        return False
    old_coordinates, new_coordinates = _force_coordinates(old_filter), _force_coordinates(new_filter)
    if (old_coordinates is None) != (new_coordinates is None):
        return False
    if old_coordinates is not None:           # general task models: the same force coordinates
        if np.abs(old_coordinates[0] - new_coordinates[0]).max() > SAME_TASK_TOLERANCE:
            return False
    elif not np.array_equal(old_filter.selection_vector, new_filter.selection_vector):
        return False
    if not (np.array_equal(old_filter.compliant_position, new_filter.compliant_position)
            and np.array_equal(old_filter.compliant_rotation, new_filter.compliant_rotation)):
        return False
    if new_filter.reference_position is None:
        new_filter.set_reference(old_filter.reference_position, old_filter.reference_rotation)
    old_B, old_a = physical_filters(old_filter)
    new_B, new_a = physical_filters(new_filter)
    return bool(np.abs(old_B - new_B).max() <= SAME_TASK_TOLERANCE
                and np.abs(old_a - new_a).max() <= SAME_TASK_TOLERANCE
                and np.abs(old_filter._wrench_filter - new_filter._wrench_filter).max() <= SAME_TASK_TOLERANCE)


class HandOver:
    """The new task's initial condition (see :func:`hand_over`); arrays in base axes."""

    __slots__ = ('reference_position', 'reference_rotation', 'setpoint_position', 'setpoint_rotation',
                 'released_spring_wrench', 'leaving')

    def __init__(self, reference_position, reference_rotation, setpoint_position, setpoint_rotation,
                 released_spring_wrench, leaving):
        self.reference_position = reference_position
        self.reference_rotation = reference_rotation
        self.setpoint_position = setpoint_position
        self.setpoint_rotation = setpoint_rotation
        self.released_spring_wrench = released_spring_wrench
        self.leaving = leaving              # (P_L translations, P_L rotations), 3x3 projectors

    def __repr__(self):
        return (f'HandOver(reference={self.reference_position.tolist()}, setpoint={self.setpoint_position.tolist()}, '
                f'released_spring_wrench={self.released_spring_wrench.tolist()})')


def _pressed_part(A_entering, spring, measured):
    """``Σ λ_u u uᵀ`` over the entering directions u (columns of ``A_entering``): λ_u ∈ [0, 1] is
    the fraction of the spring force along u (``spring`` = K_x (x_d − p), what the robot applies)
    that the measured wrench balances (``measured``: the environment's part; None = no data: all)."""
    pressed = np.zeros((3, 3))
    for u in A_entering.T:
        applied = float(u @ spring)
        if measured is None:
            fraction = 1.0
        elif applied == 0.0:
            fraction = 0.0
        else:       # the surface pushes back what the spring applies: -measured along u
            fraction = min(max(-float(u @ measured) / applied, 0.0), 1.0)
        pressed += fraction * np.outer(u, u)
    return pressed


def hand_over(old_filter, new_filter, tcp_position, tcp_rotation, setpoint_position, setpoint_rotation,
              stiffness, measured_at_tcp=None):
    """Initial condition of the task of ``new_filter`` taking over from ``old_filter`` (only their
    selection vectors and Σ_c axes are read), the robot at the TCP pose (p, R) with the impedance
    setpoint x_d = (p_d, R_d), the Cartesian stiffness K_x (6 diagonal or 6x6, base axes) and the
    measured wrench (the environment's on the tool, base axes about the TCP; None = no data).

    Per direction (translations and rotations separately, in base axes), with o = x_d − p:
    * force-controlled in both tasks (common, P_C): x_d stays and the reference keeps its offset
      (the spring's preload against the surface stays, as the task had it);
    * force-controlled in the old task only (leaving, P_L): x_d moves onto the TCP;
    * force-controlled in the new task only (entering): x_d moves onto the TCP by the part of o
      whose spring force the measured wrench balances (P_λ: the press the robot had; the force law
      holds it from now on), the rest (the lag of a moving setpoint in free space) is not carried
      into the force task: the reference is the TCP and x_d goes there rate-limited;
    * motion in both: x_d stays, the reference is the TCP.
    So x_d' = x_d − (P_L + P_λ) o (rotations: R_d' = exp3(e − (P_L + P_λ) e) R, e = log3(R_d Rᵀ))
    and the reference x_ref = p + P_C (x_d' − p).

    ``released_spring_wrench`` (6, base axes at the TCP) is the wrench the spring K_x (x_d − x)
    no longer applies because x_d moved, K_x (x̃' − x̃): the force law's output takes it over in
    the same period, so the torque does not step. ``leaving`` holds (P_L translations, P_L
    rotations) for :class:`ReleaseRamp`.
    """
    p, R = tcp_position, tcp_rotation
    K = np.asarray(stiffness, dtype=float)
    parts = (slice(0, 3), slice(3, 6))
    A_old = [force_directions(old_filter, part) for part in parts]
    A_new = [force_directions(new_filter, part) for part in parts]
    offset = -pose_error(p, R, setpoint_position, setpoint_rotation)       # [p_d − p; log3(R_d Rᵀ)]
    spring = K * offset if K.ndim == 1 else K @ offset                      # what the spring applies
    P_L, P_C, moved = [], [], []
    for k, part in enumerate(parts):
        P_L.append(leaving_projector(A_old[k], A_new[k]))
        P_C.append(common_projector(A_old[k], A_new[k]))
        entering = subspace_basis((np.eye(3) - P_C[k]) @ A_new[k])
        pressed = _pressed_part(entering, spring[part], None if measured_at_tcp is None else measured_at_tcp[part])
        moved.append(P_L[k] + pressed)

    setpoint_p = setpoint_position - moved[0] @ offset[:3]
    if moved[1].any():
        setpoint_R = pin.exp3(offset[3:] - moved[1] @ offset[3:]) @ R
    else:
        setpoint_R = setpoint_rotation.copy()
    reference_p = p + P_C[0] @ (setpoint_p - p)
    reference_R = pin.exp3(P_C[1] @ pin.log3(setpoint_R @ R.T)) @ R

    x_change = pose_error(p, R, setpoint_p, setpoint_R) - pose_error(p, R, setpoint_position, setpoint_rotation)
    released = K * x_change if K.ndim == 1 else K @ x_change
    return HandOver(reference_p, reference_R, setpoint_p, setpoint_R, released, tuple(P_L))

class PressRamp:
    """Feed-forward of the desired wrench's ramp along the axes that became force-controlled at a
    hand-over, while F_d moves from the measured press F₀ to the goal.

    In contact the press is the spring's and the force law's output together, F ≈ −(w_spring +
    w_fc) (a stiff surface, the TCP at rest), so a change ΔF_d of the goal needs −ΔF_d more
    output; the PI law alone reaches it with the time constant (1 + K_p) / K_i (0.25 s with the
    defaults: 0.6 s to come within 0.5 N of a goal 5 N away). Fed forward, the press follows F_d's
    ramp (``max_wrench_rate``) and the PI corrects what the model misses. The feed on each axis is
    bounded by |F₀|, the evidence of contact: out of contact (F₀ ≈ 0) nothing is fed and the force
    law drives the approach as it always does; a pull (a goal of the other sign) is fed only down
    to zero press.
    """

    __slots__ = ('mask', 'start', 'limit', 'fed', '_delta')

    def __init__(self, mask, start):
        self.mask = np.asarray(mask, dtype=bool).copy()
        self.start = np.asarray(start, dtype=float)[self.mask].copy()
        self.limit = np.abs(self.start)
        self.fed = np.zeros(self.start.size)
        self._delta = np.zeros(6)

    def step(self, desired_wrench):
        """The output change (6, Σ_c) for this period's F_d (the force law adds it)."""
        target = np.minimum(np.maximum(desired_wrench[self.mask] - self.start, -self.limit), self.limit)
        self._delta[self.mask] = self.fed - target        # the robot pushes with -F: more press, less output
        self.fed = target
        return self._delta


class ReleaseRamp:
    """After a hand-over, along the directions that left the force subspace (projectors P_L), the
    goal the setpoint follows starts at the TCP of the hand-over, x₀, and approaches the consistent
    goal g with the time constant T of the force law's fade (``force_fade_time``):

        target = g + e^(−(t − t₀)/T) P_L (x₀ − g)        (rotations: the same on log3(R₀ R_gᵀ))

    The force law's output there (its own and the spring preload it took over) fades as
    e^(−(t − t₀)/T) too, so with the arm at rest the actuation along these directions is
    e^(−t/T) A₀ + (1 − e^(−t/T)) K (g − x₀): it moves monotonically from the press the old task
    had to the new task's equilibrium — also when the new goal presses itself (a motion goal into
    the surface), where the spring would otherwise build up within a few periods at
    max_linear_speed while the force law still pushes. The setpoint follows the shaping exactly
    (:meth:`take_shift`), and its velocity from the shaping is no setpoint motion for the damper
    (neither for the inertia feed-forward): both would act on the blend, not on a motion of the
    task. Ends when the remaining offset is below 1e-9 m (rad)."""

    __slots__ = ('leaving_t', 'leaving_r', 'start_position', 'start_rotation', 'start_time', 'time_constant',
                 '_offset', '_turn', '_applied_offset', '_applied_turn')

    def __init__(self, leaving, start_position, start_rotation, start_time, time_constant):
        self.leaving_t, self.leaving_r = leaving
        self.start_position, self.start_rotation = start_position.copy(), start_rotation.copy()
        self.start_time, self.time_constant = start_time, time_constant
        self._offset = self._turn = None            # the shaping of the last target()
        self._applied_offset = self._applied_turn = None     # the part the setpoint has taken

    def target(self, goal_position, goal_rotation, time):
        """(position, rotation, done) of the shaped goal at ``time``."""
        decay = np.exp(-max(time - self.start_time, 0.0) / self.time_constant) if self.time_constant > 0.0 else 0.0
        full = self.leaving_t @ (self.start_position - goal_position)
        offset = decay * full
        position = goal_position + offset
        done = float(offset @ offset) < 1e-18
        if self.leaving_r.any():
            full_turn = self.leaving_r @ pin.log3(self.start_rotation @ goal_rotation.T)
            turn = decay * full_turn
            rotation = pin.exp3(turn) @ goal_rotation
            done = done and float(turn @ turn) < 1e-18
        else:
            full_turn = turn = np.zeros(3)
            rotation = goal_rotation
        if self._applied_offset is None:        # at the hand-over the setpoint sat at the TCP there
            self._applied_offset, self._applied_turn = full, full_turn
        self._offset, self._turn = offset, turn
        return position, rotation, done

    def take_shift(self):
        """(translation, rotation vector) by which the shaping moved since the last call: the
        setpoint takes it as it is (within its speed limits), outside its acceleration limits (the target's start
        at the hand-over's TCP and its exponential approach are the release itself). Rate-limited,
        the setpoint lagged the exponential by up to 2 mm in the first 50 ms (2 m/s²), while the
        force law's output faded on the clock: the press dipped by 1 N; and its velocity, fed to
        the damper, pushed 2.4 N over the new equilibrium 0.18 s later."""
        if self._offset is None:
            return np.zeros(3), np.zeros(3)
        shift, turn = self._offset - self._applied_offset, self._turn - self._applied_turn
        self._applied_offset, self._applied_turn = self._offset, self._turn
        return shift, turn
