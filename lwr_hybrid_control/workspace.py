"""The arm's workspace for the setpoint: the elbow stays bent (not in the paper).

The LWR4 is a spherical-shoulder, spherical-wrist arm: the axes of J1-J3 meet in the shoulder
point s, those of J5-J7 in the wrist point w, and the elbow J4 alone sets their distance,

    |w − s|² = l₁² + l₂² + 2 l₁ l₂ cos q₄        (l₁ shoulder-elbow, l₂ elbow-wrist),

whatever the redundancy (the elbow's swivel). The wrist point of a TCP pose (p, R) is
w = p + R o, o the wrist's offset in the TCP frame. A TCP pose whose wrist lies farther than
l₁ + l₂ from s is out of reach; one at l₁ + l₂ is the straight-elbow singularity, where Λ
diverges along the arm and the elbow can fold either way. Pulled there by the impedance spring
(a goal beyond the workspace, e.g. (−1.0, 0.5, 0.5) from S with the press orientation) the arm
went through it: the elbow flipped (J4 −0.98 → +0.22 rad in 0.1 s at 0.6 m/s), and near the
straight elbow (σ_min(J) 0.002, Λ at its cap) the spring, damper and nullspace torques of tens of
Nm no longer cancelled: the TCP reached 12 m/s, the joints 49 rad/s (docs/transitions.md).

:class:`ElbowWorkspace` keeps the setpoint's wrist point within

    r_max = √(l₁² + l₂² + 2 l₁ l₂ cos min_elbow_angle)

of the shoulder: the goal the rate limiter brakes towards is moved onto that sphere (along the
motion axes of Σ_c, as the leash: force-controlled axes are the force law's), the reachable pose
nearest the goal at the goal's orientation, so the setpoint stops there with its trapezoidal
profile; every period the setpoint itself may not carry its wrist point beyond r_max (a turn of
the tool between goal and setpoint swings the wrist point outward on the way). A setpoint already
beyond (a smaller ``min_elbow_angle`` set while the arm is stretched) is not pulled in, only kept
from going farther out (no torque step); the goal, moved in, takes it in. The elbow then stays
bent by at least ``min_elbow_angle`` (give or take the TCP's lag behind the setpoint), on the
side it started, and J4's sign never changes.
"""
import math

import numpy as np
import pinocchio as pin

#: Joints (1-based, as in the URDF) whose origins are the shoulder, the elbow and the wrist point.
SHOULDER_JOINT, ELBOW_JOINT, WRIST_JOINT = 2, 4, 6
#: A goal moved by less than this [m] onto the sphere counts as inside (rounding of the projection).
LIMITED_TOLERANCE = 1e-9


class ElbowWorkspace:
    """The sphere the setpoint's wrist point stays in (module docstring)."""

    def __init__(self, robot, min_elbow_angle):
        model = robot.model
        data = model.createData()
        q = pin.neutral(model)
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        self.shoulder = np.array(data.oMi[SHOULDER_JOINT].translation)
        elbow = np.array(data.oMi[ELBOW_JOINT].translation)
        wrist = np.array(data.oMi[WRIST_JOINT].translation)
        self.upper_arm = float(np.linalg.norm(elbow - self.shoulder))         # l₁
        self.forearm = float(np.linalg.norm(wrist - elbow))                   # l₂
        tcp = data.oMf[model.getFrameId(robot.tcp_frame)]
        self.wrist_offset = np.array(tcp.rotation.T @ (wrist - tcp.translation))   # o, TCP frame
        self._offset, self._shoulder = tuple(self.wrist_offset.tolist()), tuple(self.shoulder.tolist())
        self.goal_limited = False          # the last goal given to limit_goal was moved in
        self.set_min_elbow_angle(min_elbow_angle)
        self.set_motion_axes(np.ones(6, dtype=bool), None)

    def set_min_elbow_angle(self, angle):
        """``angle`` rad in [0, π) (validated by the caller): r_max of the module docstring."""
        self.min_elbow_angle = float(angle)
        l1, l2 = self.upper_arm, self.forearm
        self.radius = math.sqrt(l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * math.cos(self.min_elbow_angle))

    def elbow_angle(self, position, rotation):
        """|q₄| of a TCP pose whose wrist point is within reach (π − the law of cosines' angle)."""
        l1, l2 = self.upper_arm, self.forearm
        c = self._wrist_from_shoulder(position, rotation)
        cosine = (float(c @ c) - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        return math.acos(max(-1.0, min(1.0, cosine)))

    def set_motion_axes(self, motion, R_c):
        """The motion-controlled axes of Σ_c (6 booleans, True = motion) and Σ_c's rotation in
        base axes (None = the base's): the goal and the setpoint are moved along these only."""
        motion = np.asarray(motion, dtype=bool)[:3]
        if motion.all():
            self._motion_projector = None
        else:
            R = np.eye(3) if R_c is None else np.asarray(R_c, dtype=float)
            self._motion_projector = (R * motion.astype(float)) @ R.T

    def _wrist_from_shoulder(self, position, rotation):
        return position + rotation.dot(self.wrist_offset) - self.shoulder

    def _wrist_distance_sq(self, position, rotation):
        """|w − s|² of a TCP pose on plain floats (the hot path's test: inside, nothing moves;
        a quarter of the numpy version's cost)."""
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rotation.tolist()
        x, y, z = position.tolist()
        o0, o1, o2 = self._offset
        s0, s1, s2 = self._shoulder
        cx = x + (r00 * o0 + r01 * o1 + r02 * o2) - s0
        cy = y + (r10 * o0 + r11 * o1 + r12 * o2) - s1
        cz = z + (r20 * o0 + r21 * o1 + r22 * o2) - s2
        return cx * cx + cy * cy + cz * cz

    def _limit(self, position, rotation, allowed):
        """``position`` moved along the motion axes so that its wrist point lies within
        ``allowed`` of the shoulder (as far in as the motion axes can take it), or ``position``
        itself when it does."""
        c = self._wrist_from_shoulder(position, rotation)
        size_sq = float(c @ c)
        if size_sq <= allowed * allowed:
            return position
        if self._motion_projector is None:
            return position - c * (1.0 - allowed / math.sqrt(size_sq))
        c_m = self._motion_projector @ c                    # the part the motion axes can change
        c_f = c - c_m
        motion_sq = float(c_m @ c_m)
        if motion_sq == 0.0:
            return position
        keep = math.sqrt(max(allowed * allowed - float(c_f @ c_f), 0.0) / motion_sq)
        return position - c_m * (1.0 - keep)

    def limit_goal(self, position, rotation):
        """The goal the setpoint moves to: ``position`` or, beyond the workspace, the nearest
        position within it at ``rotation``; records :attr:`goal_limited`."""
        if self._wrist_distance_sq(position, rotation) <= self.radius * self.radius:
            self.goal_limited = False
            return position
        limited = self._limit(position, rotation, self.radius)
        self.goal_limited = limited is not position and float(
            (limited - position) @ (limited - position)) > LIMITED_TOLERANCE ** 2
        return limited

    def limit_setpoint(self, position, rotation, previous_position, previous_rotation):
        """The setpoint ``position`` (moved from the previous one by the rate limiter), its wrist
        point kept within r_max, or within the previous setpoint's distance if that was already
        farther (not pulled in: no torque step)."""
        if self._wrist_distance_sq(position, rotation) <= self.radius * self.radius:
            return position
        before = self._wrist_from_shoulder(previous_position, previous_rotation)
        return self._limit(position, rotation, max(self.radius, math.sqrt(float(before @ before))))
