"""The range of joint stiffness K (Eq. 1-3) an LWR4 can have, shared by the simulator and the
controller: both refuse a ``joint_stiffness`` outside it, with the same reason.

The LWR's joints are harmonic drives with a joint torque sensor in series; their stiffness is of
the order of 1e4 Nm/rad (DLR LWR III / KUKA LWR4 literature; the simulator's defaults are 5e3-1.5e4).
An order of magnitude either way is what a user may plausibly want to try; beyond it the value is
a typo or a unit error. Examples of what a value far off does: 10 Nm/rad makes the controller's
q̄ = θ − K⁻¹ g(q̄) (Sec. II-B) diverge (the controller refuses it), while the simulator took it and
the arm sagged 24 cm under its own weight with the controller still assuming the old K. Stiffer
than 1e5 Nm/rad is refused by the simulator's integration anyway (at 0.25 ms joint 7 is accepted up
to ~1.1e4 Nm/rad, docs/integration.md).
"""
import numpy as np

JOINT_STIFFNESS_RANGE = (1.0e3, 1.0e5)        # Nm/rad, every joint


def joint_stiffness_problem(stiffness):
    """Why ``stiffness`` (7 finite values) is outside :data:`JOINT_STIFFNESS_RANGE`, or ''."""
    low, high = JOINT_STIFFNESS_RANGE
    values = np.asarray(stiffness, dtype=float)
    outside = [i for i, k in enumerate(values) if not low <= k <= high]
    if not outside:
        return ''
    return (f'joint_stiffness {values.tolist()}: joint(s) {[i + 1 for i in outside]} outside '
            f'[{low:g}, {high:g}] Nm/rad, the range of an LWR4 joint (harmonic drive with torque '
            f'sensor, ~1e4 Nm/rad); the simulator and the controller must be given the same values')
