"""Experiments ``insertion`` and ``invariance``: the peg-in-hole task of the paper's Fig. 1 and
Sec. III-C in the simulator (docs/insertion.md).

insertion   A square peg (the simulator's ``tool: peg``, its tip face at lwr_tcp) above a square
            hole with 0.5 mm clearance and a 45 deg entry chamfer, started 3 mm off the hole axis
            and tilted 2 deg. The task of Fig. 1: s = [1, 1, 0, 1, 1, 0] in Σ_c on the hole axis
            (its origin at the hole's entry, z along the axis), zero wrench goals on the
            constrained axes (x, y, rx, ry), a goal moving the peg down the hole. The chamfer
            turns the descent into lateral contact forces which the force law drives to zero:
            the peg centres and straightens itself and slides to the floor.
invariance  The same task, the peg 15 mm into the hole, Σ_c translated a distance d along x from
            the TCP (the point the commands refer to, Sec. III-C), and a goal the task forbids:
            the rotation T'_5 = K T_5 = [0, 0, d, 0, 1, 0] (Eq. 24) about Σ_c's force-controlled
            y axis, once through the kinestatic filter (Eq. 19) and once through the selection
            matrix of Eqs. 22-23 (controller parameter task_filter), for several d. Expected
            (Eqs. 24-25): the kinestatic filter blocks it for every d; the selection matrix passes
            d per radian along z, the peg moves down the hole although only a rotation was
            commanded.

Every period the truth is sampled from the simulator (contact wrench of the hole on the peg, TCP
pose, penetration) next to the recorded topics. Written like the other experiments:
``plot.png``, ``metrics.json``, ``recording.mcap`` with the 3D scene and ``animation.gif`` (invariance: one recording per run,
``recording_<filter>_d<mm>.mcap``).
"""
import dataclasses
import json
import math
import time as wall
from pathlib import Path

import numpy as np

from lwr_hybrid_control.scenario import Scenario

# --- the scene (simulator parameters, config/sim.yaml for their meaning)
HOLE_POSE = (-0.55, 0.0, 0.3, 0.0, 0.0, 0.0)     # entry centre, hole axis = +z (out of the hole)
HOLE_DEPTH = 0.03
HOLE_CLEARANCE = 0.0005
HOLE_CHAMFER = 0.005
PEG_RADIUS = 0.01                                # half side of the 20 mm square peg
PEG_LENGTH = 0.06
# The tool pointing down, turned 90 deg about the vertical: joint 7 mid-range (at yaw 0 it sits at
# its 170 deg limit); the square peg's sides stay parallel to the hole's
ALIGNED_RPY = (math.pi, 0.0, math.pi / 2)
MISALIGNMENT = (0.003, 0.0)                      # m, the peg tip's start off the hole axis (x, y)
TILT = 0.035                                     # rad (2 deg) about the base x axis
START_HEIGHT = 0.01                              # m, tip above the entry at the start
GOAL_BELOW_FLOOR = 0.005                         # m: the goal presses K_z x 5 mm on the floor
# --- the task of Fig. 1 (controller parameters)
SELECTION = [1, 1, 0, 1, 1, 0]
STIFFNESS = [500.0, 500.0, 1500.0, 50.0, 50.0, 200.0]
DESCENT_SPEED = 0.02                             # m/s, max_linear_speed of the run
GOAL_TIME = 0.5                                  # s, the goal pose is published then
DURATION = 5.0
FULL_DEPTH_TOLERANCE = 0.0005                    # m: within this of the floor = at full depth
CONTACT_FORCE = 0.05                             # N: contact with the hole above this
# --- bands (a result outside fails the run)
BANDS = {
    'inserted_depth_m': (HOLE_DEPTH - 0.001, HOLE_DEPTH + 0.0005),
    'time_to_full_depth_s': (0.0, 4.0),
    'peak_lateral_force_N': (0.0, 20.0),
    'max_penetration_m': (0.0, 0.0005),
}

# --- invariance
INVARIANCE_START_DEPTH = 0.015                  # m into the hole, aligned, on the axis (d = 0.2 m: the selection
#                                                matrix drives the peg 20 mm down, onto the floor 15 mm below)
INVARIANCE_DISTANCES = (0.0, 0.05, 0.1, 0.2)     # m, Σ_c translated along x from the TCP
INVARIANCE_ANGLE = -0.1                          # rad of T'_5: for d > 0 the selection matrix moves the peg down
INVARIANCE_SETTLE = 1.0                          # s before the forbidden goal
INVARIANCE_DURATION = 3.0
TASK_FILTERS = ('kinestatic', 'selection_matrix')
# kinestatic: no motion the user did not command beyond what the compliant contact allows
INVARIANCE_KINESTATIC_MAX_Z = 0.0005             # m along z (the motion axis along the hole)


def _entry_frame():
    from lwr_hybrid_control import spatial
    return spatial.pose_from_xyzrpy(HOLE_POSE)


def start_pose(misalignment=MISALIGNMENT, tilt=TILT, height=START_HEIGHT):
    """The TCP (peg tip) pose at the start, x y z roll pitch yaw in lwr_base_link."""
    from lwr_hybrid_control import spatial
    p_e, R_e = _entry_frame()
    p = p_e + R_e @ np.array([misalignment[0], misalignment[1], height])
    R = spatial.rpy_to_matrix([tilt, 0.0, 0.0]) @ R_e @ spatial.rpy_to_matrix(ALIGNED_RPY)
    return [float(v) for v in p] + [float(v) for v in spatial.matrix_to_rpy(R)]


def sim_parameters(initial_tcp_pose):
    return {'tool': 'peg', 'peg_radius': PEG_RADIUS, 'peg_length': PEG_LENGTH, 'hole_enabled': True,
            'hole_pose': list(HOLE_POSE), 'hole_depth': HOLE_DEPTH, 'hole_clearance': HOLE_CLEARANCE,
            'hole_chamfer': HOLE_CHAMFER, 'hole_friction': 0.0, 'surface_enabled': False,
            'initial_tcp_pose': list(initial_tcp_pose)}


class Probe:
    """Truth of the simulator, one row per control period (a period callback of the System)."""

    def __init__(self, physics):
        self.physics = physics
        self.p_e, self.R_e = _entry_frame()
        self.rows = []
        self()                  # the start (t = 0); then one row after every period

    def __call__(self):
        physics = self.physics
        p, quat = physics.tcp_pose()
        w = physics.hole_contact_wrench()            # world axes, about the TCP (peg tip)
        f, m = self.R_e.T @ w[:3], self.R_e.T @ w[3:]
        local = self.R_e.T @ (p - self.p_e)
        self.rows.append((physics.time, *local, *f, *m, physics.hole_penetration(), *quat))

    def arrays(self):
        rows = np.array(self.rows).reshape(-1, 15)
        return {'t': rows[:, 0], 'tip': rows[:, 1:4], 'force': rows[:, 4:7], 'moment': rows[:, 7:10],
                'penetration': rows[:, 10], 'quat': rows[:, 11:15]}


def _system(context, sim, controller):
    from lwr_hybrid_control import experiment as ex
    from lwr_hybrid_control import scene
    from lwr_hybrid_control.harness import System
    system = System(context, sim=sim, controller=controller, record=ex.recorded_topics(),
                    record_from=ex.RECORD_FROM, scene_rate=scene.RECORDING_RATE)      # the 3D scene: arm, peg, hole (docs/view.md)
    probe = Probe(system.sim.physics)
    system.add_period_callback(probe)
    return system, probe


def _quaternion(rpy):
    from lwr_hybrid_control import spatial
    return [float(v) for v in spatial.matrix_to_quaternion(spatial.rpy_to_matrix(rpy))]


# ------------------------------------------------------------------------------------ insertion
@dataclasses.dataclass(frozen=True)
class Insertion(Scenario):
    """The insertion as the experiment runner lists, runs and reports it (experiment.EXPERIMENTS)."""
    name: str = 'insertion'
    title: str = ('Fig. 1: peg-in-hole, s = [1,1,0,1,1,0] on the hole axis, zero wrench goals, '
                  f'{MISALIGNMENT[0] * 1e3:g} mm off and {math.degrees(TILT):.0f} deg tilted at the start')
    duration: float = DURATION

    def run(self, context, output_dir=None, progress=None):
        return run_insertion(context, output_dir, progress)

    @staticmethod
    def key_figures(metrics):
        figures = [('inserted_depth_m', 'depth {:.1f} mm', 1e3), ('time_to_full_depth_s', 'full depth after {:.2f} s', 1),
                   ('peak_lateral_force_N', 'lateral force peak {:.1f} N', 1),
                   ('rms_lateral_force_N', 'RMS {:.1f} N', 1), ('peak_lateral_moment_Nm', 'moment peak {:.2f} Nm', 1)]
        return ', '.join(text.format(metrics[key] * scale) for key, text, scale in figures
                         if isinstance(metrics.get(key), (int, float)))


def run_insertion(context, output_dir=None, progress=None, misalignment=MISALIGNMENT, tilt=TILT,
                  duration=DURATION):
    """Run the insertion; returns (metrics, problems) like experiment.run."""
    start = start_pose(misalignment, tilt)
    p_e, R_e = _entry_frame()
    system, probe = _system(
        context, sim_parameters(start),
        {'selection_vector': SELECTION, 'compliant_frame': list(HOLE_POSE), 'compliant_frame_reference': 'base',
         'stiffness': STIFFNESS, 'max_linear_speed': DESCENT_SPEED, **_gains()})
    goal = p_e + R_e @ np.array([misalignment[0], misalignment[1], -HOLE_DEPTH - GOAL_BELOW_FLOOR])
    events = [(GOAL_TIME, lambda: system.publish_goal_pose([float(v) for v in goal], _quaternion(start[3:])))]
    started = wall.monotonic()
    try:
        system.run_until(duration, events, progress=progress)
    finally:
        wall_time = wall.monotonic() - started
    data = probe.arrays()
    metrics, problems = evaluate_insertion(data)
    metrics['sim_time_s'] = round(system.sim_time, 6)
    metrics['wall_time_s'] = round(wall_time, 3)
    if output_dir is not None:
        from lwr_hybrid_control import experiment as ex
        out = Path(output_dir) / 'insertion'
        out.mkdir(parents=True, exist_ok=True)
        ex.write_mcap(system, out / 'recording.mcap')
        ex.write_animation(system, out / 'animation.gif')
        plot_insertion(data, out / 'plot.png')
        _write_metrics(out, 'insertion', Insertion.title, metrics, problems)
    system.close()
    return metrics, problems


def _gains():
    from lwr_hybrid_control import experiment as ex
    return dict(ex.FORCE_GAINS)


def _write_metrics(out, name, title, metrics, problems):
    with open(out / 'metrics.json', 'w', encoding='utf-8') as stream:
        json.dump({'experiment': name, 'title': title, 'metrics': metrics, 'problems': problems}, stream,
                  indent=2)


def evaluate_insertion(data):
    """Metrics of the insertion (hole axes: z along the axis, out of the hole; the tip's depth is
    -z) and the results outside their bands."""
    t, tip = data['t'], data['tip']
    if len(t) == 0:
        return {}, ['nothing was recorded']
    depth = -tip[:, 2]
    lateral_force = np.hypot(data['force'][:, 0], data['force'][:, 1])
    lateral_moment = np.hypot(data['moment'][:, 0], data['moment'][:, 1])
    touching = np.linalg.norm(data['force'], axis=1) > CONTACT_FORCE
    metrics = {'inserted_depth_m': float(depth[-1]), 'hole_depth_m': HOLE_DEPTH,
               'start_misalignment_m': float(math.hypot(*tip[0, :2])), 'start_tilt_rad': TILT,
               'final_lateral_offset_m': float(math.hypot(*tip[-1, :2])),
               # per hole axis: the square hole lets the tip sit c off along x AND y (c sqrt 2 in all)
               'final_axis_offset_m': float(np.abs(tip[-1, :2]).max()),
               'max_penetration_m': float(data['penetration'].max())}
    full = np.flatnonzero(depth >= HOLE_DEPTH - FULL_DEPTH_TOLERANCE)
    metrics['time_to_full_depth_s'] = float(t[full[0]] - GOAL_TIME) if full.size else None
    first = np.flatnonzero(touching)
    metrics['time_to_first_contact_s'] = float(t[first[0]] - GOAL_TIME) if first.size else None
    # during the insertion: from the first contact to full depth (to the end if it never gets there)
    if first.size:
        end = full[0] if full.size else len(t) - 1
        window = slice(first[0], max(end, first[0] + 1))
        metrics['peak_lateral_force_N'] = float(lateral_force[window].max())
        metrics['rms_lateral_force_N'] = float(np.sqrt(np.mean(lateral_force[window] ** 2)))
        metrics['peak_lateral_moment_Nm'] = float(lateral_moment[window].max())
        metrics['rms_lateral_moment_Nm'] = float(np.sqrt(np.mean(lateral_moment[window] ** 2)))
    metrics['final_axial_force_N'] = float(data['force'][-100:, 2].mean())
    problems = []
    for key, (low, high) in BANDS.items():
        value = metrics.get(key)
        if value is None:
            problems.append(f'{key}: never reached')
        elif not low <= value <= high:
            problems.append(f'{key} {value:.4g} outside [{low:g}, {high:g}]')
    return metrics, problems


def plot_insertion(data, path):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    t = data['t']
    fig, axes = plt.subplots(4, 1, figsize=(9, 9.4), sharex=True)
    axes[0].plot(t, -data['tip'][:, 2] * 1e3, color='tab:blue', lw=1.2, label='peg tip depth')
    axes[0].axhline(HOLE_DEPTH * 1e3, color='0.4', ls='--', lw=1, label='floor (full depth)')
    axes[0].axhline(0.0, color='0.7', ls=':', lw=1, label='entry')
    axes[0].set_ylabel('depth [mm]')
    for k, axis in enumerate('xy'):
        axes[1].plot(t, data['tip'][:, k] * 1e3, lw=1.2, label=f'tip {axis} off the axis')
    axes[1].axhline(HOLE_CLEARANCE * 1e3, color='0.6', ls=':', lw=1, label='+- clearance')
    axes[1].axhline(-HOLE_CLEARANCE * 1e3, color='0.6', ls=':', lw=1)
    axes[1].set_ylabel('lateral [mm]')
    for k, axis in enumerate('xyz'):
        axes[2].plot(t, data['force'][:, k], lw=1, label=f'F{axis} hole on peg (truth)')
    axes[2].set_ylabel('force [N]')
    for k, axis in enumerate('xy'):
        axes[3].plot(t, data['moment'][:, k], lw=1, label=f'M{axis} about the tip (truth)')
    axes[3].set_ylabel('moment [Nm]')
    axes[-1].set_xlabel('time [s]')
    for ax in axes:
        ax.axvline(GOAL_TIME, color='0.5', lw=0.8)
        ax.grid(alpha=0.3)
        ax.legend(loc='upper right', fontsize=8, ncol=3)
    fig.suptitle(Insertion.title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ------------------------------------------------------------------------------------ invariance
def forbidden_goal(reference_position, reference_rotation, d, angle=INVARIANCE_ANGLE, length_scale=1.0):
    """The goal pose of ``angle`` times T'_5 = K T_5 = [0, 0, d, 0, 1, 0] (Eq. 24, pseudo units
    with ``length_scale``): a rotation about Σ_c's force-controlled y axis, Σ_c d along x from the
    reference point. (position, rotation) in the base frame."""
    from lwr_hybrid_control import kinestatic
    T5 = kinestatic.twist_transform(np.eye(3), [d / length_scale, 0.0, 0.0]) @ np.eye(6)[:, 4]
    return kinestatic.pose_from_pseudo_twist(reference_position, reference_rotation, angle * length_scale * T5,
                                             length_scale)


@dataclasses.dataclass(frozen=True)
class Invariance(Scenario):
    """The invariance comparison as the experiment runner lists, runs and reports it."""
    name: str = 'invariance'
    title: str = ("Sec. III-C: a forbidden rotation T'_5 about Σ_c's force-controlled y axis, Σ_c d along x "
                  'from the TCP: kinestatic filter vs selection matrix (Eqs. 24-25)')
    duration: float = INVARIANCE_DURATION * len(INVARIANCE_DISTANCES) * len(TASK_FILTERS)

    def run(self, context, output_dir=None, progress=None):
        return run_invariance(context, output_dir, progress)

    @staticmethod
    def key_figures(metrics):
        parts = []
        for name in TASK_FILTERS:
            runs = metrics.get(name, {})
            if runs:
                far = runs[max(runs, key=float)]
                parts.append(f"{name}: z moved {far['actual_dz_m'] * 1e3:.2f} mm at d = {float(max(runs, key=float)):g} m "
                             f"(filtered goal {far['filtered_dz_m'] * 1e3:.2f} mm)")
        return ', '.join(parts)


def run_invariance(context, output_dir=None, progress=None, distances=INVARIANCE_DISTANCES,
                   filters=TASK_FILTERS, angle=INVARIANCE_ANGLE):
    """Every (filter, d) pair in its own closed-loop run; returns (metrics, problems)."""
    from lwr_hybrid_control import experiment as ex
    from lwr_hybrid_control.messages import pose_values
    from lwr_hybrid_control import spatial

    p_e, R_e = _entry_frame()
    start = start_pose((0.0, 0.0), 0.0, -INVARIANCE_START_DEPTH)
    out = None
    if output_dir is not None:
        out = Path(output_dir) / 'invariance'
        out.mkdir(parents=True, exist_ok=True)
    metrics = {name: {} for name in filters}
    series = {}
    problems = []
    started = wall.monotonic()
    done = 0.0
    for name in filters:
        for d in distances:
            system, probe = _system(
                context, sim_parameters(start),
                {'selection_vector': SELECTION, 'compliant_frame': [float(d), 0.0, 0.0, 0.0, 0.0, 0.0],
                 'compliant_frame_reference': 'task_start', 'task_filter': name, 'stiffness': STIFFNESS,
                 'max_linear_speed': DESCENT_SPEED, **_gains()})
            commanded = {}

            def command(d=d, commanded=commanded):
                # the reference of the task: the filtered goal before any goal is the reference pose
                _, message = system.messages('/controller/filtered_pose')[-1]
                p_ref, quat = pose_values(message)
                R_ref = spatial.quaternion_to_matrix(quat)
                p, R = forbidden_goal(p_ref, R_ref, d, angle)
                commanded.update(reference=(np.array(p_ref), R_ref), goal=(p, R))
                system.publish_goal_pose([float(v) for v in p], [float(v) for v in spatial.matrix_to_quaternion(R)])
            system.run_until(INVARIANCE_DURATION, [(INVARIANCE_SETTLE, command)],
                             progress=None if progress is None else (lambda t, base=done: progress(base + t)))
            done += INVARIANCE_DURATION
            result, data = _evaluate_invariance_run(system, probe, commanded, d, angle)
            metrics[name][f'{d:g}'] = result
            series[(name, d)] = data
            if out is not None:
                ex.write_mcap(system, out / f'recording_{name}_d{d * 1e3:.0f}mm.mcap')
                if name == filters[-1] and d == distances[-1]:   # one animation: the last run
                    ex.write_animation(system, out / 'animation.gif')
            system.close()
    problems = _invariance_problems(metrics, angle)
    metrics['angle_rad'] = angle
    metrics['wall_time_s'] = round(wall.monotonic() - started, 3)
    if out is not None:
        plot_invariance(metrics, series, angle, out / 'plot.png')
        _write_metrics(out, 'invariance', Invariance.title, metrics, problems)
    return metrics, problems


def _evaluate_invariance_run(system, probe, commanded, d, angle):
    """Motion the user did not command and the contact wrench of one run (hole axes = base axes)."""
    from lwr_hybrid_control.messages import pose_values
    from lwr_hybrid_control import spatial

    data = probe.arrays()
    t = data['t']
    before = (t >= INVARIANCE_SETTLE - 0.1) & (t < INVARIANCE_SETTLE)
    after = t >= INVARIANCE_DURATION - 0.2
    tip_before, tip_after = data['tip'][before].mean(0), data['tip'][after].mean(0)
    R = [spatial.quaternion_to_matrix(q) for q in data['quat']]
    R0 = R[int(np.flatnonzero(before)[-1])]
    turned = spatial.log3(R[-1] @ R0.T)
    filtered = system.messages('/controller/filtered_pose')
    p_last, q_last = pose_values(filtered[-1][1])
    p_ref, R_ref = commanded['reference']
    window = t >= INVARIANCE_SETTLE
    force = np.linalg.norm(data['force'][window], axis=1)
    lateral = np.hypot(data['force'][window, 0], data['force'][window, 1])
    moment = np.hypot(data['moment'][window, 0], data['moment'][window, 1])
    moved = tip_after - tip_before
    result = {
        'd_m': float(d),
        'commanded_rotation_rad': float(angle), 'commanded_dz_m': float(angle * d),
        'filtered_dz_m': float(p_last[2] - p_ref[2]),
        'filtered_displacement_m': [float(v) for v in np.asarray(p_last) - p_ref],
        'filtered_rotation_rad': [float(v) for v in spatial.log3(spatial.quaternion_to_matrix(q_last) @ R_ref.T)],
        'actual_dz_m': float(moved[2]),                            # free axis along the hole
        'actual_rz_rad': float(turned[2]),                         # free axis about the hole
        'actual_dxy_m': [float(moved[0]), float(moved[1])],        # constrained
        'actual_rxy_rad': [float(turned[0]), float(turned[1])],    # constrained
        'peak_contact_force_N': float(force.max()) if force.size else 0.0,
        'peak_lateral_force_N': float(lateral.max()) if lateral.size else 0.0,
        'peak_lateral_moment_Nm': float(moment.max()) if moment.size else 0.0,
        'max_penetration_m': float(data['penetration'].max()),
    }
    return result, {'t': t, 'dz': data['tip'][:, 2] - tip_before[2], 'force': np.linalg.norm(data['force'], axis=1)}


def _invariance_problems(metrics, angle):
    problems = []
    for key, result in metrics.get('kinestatic', {}).items():
        if abs(result['filtered_dz_m']) > 1e-9:
            problems.append(f"kinestatic d = {key} m: the filtered goal moved {result['filtered_dz_m']:.3g} m along z")
        if abs(result['actual_dz_m']) > INVARIANCE_KINESTATIC_MAX_Z:
            problems.append(f"kinestatic d = {key} m: the peg moved {result['actual_dz_m']:.3g} m along z")
    for key, result in metrics.get('selection_matrix', {}).items():
        expected = angle * float(key)
        if abs(result['filtered_dz_m'] - expected) > 1e-9:
            problems.append(f"selection_matrix d = {key} m: filtered goal {result['filtered_dz_m']:.4g} m along z, "
                            f'Eq. 25 says {expected:.4g} m')
    return problems


FILTER_COLOURS = {'kinestatic': 'tab:blue', 'selection_matrix': 'tab:orange'}


def plot_invariance(metrics, series, angle, path):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(9, 12))
    colours = plt.rcParams['axes.prop_cycle'].by_key()['color']
    distances = sorted({d for _, d in series})
    for (name, d), data in series.items():
        colour = colours[distances.index(d) % len(colours)]
        style = '-' if name == 'kinestatic' else '--'
        axes[0].plot(data['t'], data['dz'] * 1e3, style, color=colour, lw=1.2, label=f'{name}, d = {d:g} m')
        axes[1].plot(data['t'], data['force'], style, color=colour, lw=1)
    axes[0].set_ylabel('peg z motion [mm]')
    axes[0].set_title("the peg along the hole (a free axis) after the goal T'_5 (only a forbidden rotation)",
                      fontsize=9)
    axes[1].set_ylabel('|contact force| [N]')
    axes[1].set_xlabel('time [s]')
    for ax in axes[:2]:
        ax.axvline(INVARIANCE_SETTLE, color='0.5', lw=0.8)
        ax.grid(alpha=0.3)
    axes[0].legend(loc='lower left', fontsize=7, ncol=2)
    ax = axes[2]
    ds = np.array(distances)
    ax.plot(ds, angle * ds * 1e3, color='0.5', ls=':', lw=1.5, label="Eq. 25: d x angle")
    for name, marker in (('kinestatic', 'o'), ('selection_matrix', 's')):
        runs = metrics.get(name, {})
        if not runs:
            continue
        d = np.array([runs[k]['d_m'] for k in runs])
        ax.plot(d, [runs[k]['filtered_dz_m'] * 1e3 for k in runs], marker, color=FILTER_COLOURS[name], mfc='none',
                ms=9, label=f'{name}: filtered goal z')
        ax.plot(d, [runs[k]['actual_dz_m'] * 1e3 for k in runs], marker, color=FILTER_COLOURS[name], ms=4,
                label=f'{name}: peg z (truth)')
    ax.set_ylabel('z [mm] (free axis)')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax = axes[3]                    # what the user did not command on the constrained axes, and the contact
    twin = ax.twinx()
    for name, marker in (('kinestatic', 'o'), ('selection_matrix', 's')):
        runs = metrics.get(name, {})
        if not runs:
            continue
        d = np.array([runs[k]['d_m'] for k in runs])
        colour = FILTER_COLOURS[name]
        ax.plot(d, [np.hypot(*runs[k]['actual_dxy_m']) * 1e3 for k in runs], marker + '-', color=colour, ms=5,
                label=f'{name}: |x, y| [mm]')
        ax.plot(d, [np.hypot(*runs[k]['actual_rxy_rad']) * 1e3 for k in runs], marker + ':', color=colour, ms=5,
                label=f'{name}: |rx, ry| [mrad]')
        twin.plot(d, [runs[k]['peak_contact_force_N'] for k in runs], marker, color='tab:red', mec=colour,
                  mfc='none', mew=1.5, ms=10, label=f'{name}: peak contact force [N]')
    ax.set_ylabel('constrained axes: mm, mrad')
    twin.set_ylabel('peak |contact force| [N]', color='tab:red')
    ax.set_xlabel('d [m] (Σ_c along x from the TCP)')
    ax.grid(alpha=0.3)
    lines = ax.get_legend_handles_labels()
    more = twin.get_legend_handles_labels()
    ax.legend(lines[0] + more[0], lines[1] + more[1], fontsize=7, loc='upper left')
    fig.suptitle(f"Sec. III-C, Eqs. 24-25: goal {angle:g} rad x T'_5, kinestatic (solid) vs selection matrix (dashed)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
