"""Experiment ``transitions``: a user's own task, made of the transitions a controller is judged in.

The force-z set-up of Sec. V-C (tool at S pointing down, a frictionless table 4 cm below, Table II
stiffness with 500 N/m along z), then, through the nodes as a user would drive them:

  A  touch             s = z with a 10 N goal: the approach and the first contact
  B  force -> motion   a motion goal 2 cm into the plate and s = 0: the new task keeps pressing
                       (K_z x 2 cm = 10 N), so the contact must not open
  C  motion -> force   s = z again, in contact: the press goes on at 10 N
  D  stiffer           stiffness z 500 -> 1500 N/m while pressing
  E  more damping      damping_ratio 0.7 -> 2.0 while pressing
  F  lift off          s = 0 with the goal at S: the force falls to zero, monotonically
  G  out of reach      the plate off, a goal the arm cannot reach, (-1.0, 0.5, 0.5) (issue 17's
                       case): the TCP speed bounded, the arm at rest, a warning

Every period the truth is sampled from the simulator (contact force, TCP speed, joint speeds)
next to the commanded torques; the metrics say per phase what the acceptance of issue 17 asks
(torque step per period, force extremes, contact openings, time to +-0.5 N, TCP speed, time to
rest). Written like the other experiments: ``plot.png``, ``metrics.json``, ``recording.mcap``.
"""
import dataclasses
import json
import time as wall
from pathlib import Path

import numpy as np

from lwr_hybrid_control.scenario import Scenario

FORCE = 10.0                                        # N
PLATE = (-0.31, 0.0, 0.66, 0.0, 0.0, 0.0)           # the force-z experiment's table
STIFFNESS = [1500.0, 1500.0, 500.0, 200.0, 200.0, 200.0]    # Table II, force along z
Z_FORCE = [0, 0, 1, 0, 0, 0]
MOTION = [0, 0, 0, 0, 0, 0]
UNREACHABLE = (-1.0, 0.5, 0.5)
PRESS_DEPTH = 0.02                                  # m: the motion goal of phase B inside the plate
CONTACT_THRESHOLD = 0.05                            # N: below this the contact is open
REST_SPEED = (1e-3, 1e-2)                           # m/s at the TCP, rad/s at the joints: at rest

# phase name -> start time [s]; each phase lasts until the next one starts
PHASES = {'A touch': 0.5, 'B force->motion': 3.0, 'C motion->force': 4.5, 'D stiffer': 6.0,
          'E more damping': 7.0, 'F lift off': 8.0, 'G out of reach': 9.5}
DURATION = 14.0

# The acceptance of issue 17, as bands of the metrics (None: reported, no band)
BANDS = {
    'A_first_contact_peak_N': (0.0, 1.5 * FORCE),
    'A_time_to_goal_band_s': (0.0, 2.5),
    # a switch in contact: the force never exceeds max(force before, new equilibrium) + 1.5 N;
    # B's new equilibrium is K_z x PRESS_DEPTH = 10 N
    'B_force_range_N': (0.0, FORCE + 1.5),
    'C_force_range_N': (FORCE - 1.5, FORCE + 1.5),
    'F_force_rise_after_switch_N': (0.0, 0.2),
    'B_contact_open_ms': (0.0, 0.0),
    'C_contact_open_ms': (0.0, 0.0),
    'D_contact_open_ms': (0.0, 0.0),
    'E_contact_open_ms': (0.0, 0.0),
    'D_force_range_N': (FORCE - 2.0, FORCE + 2.0),
    'E_force_range_N': (FORCE - 2.0, FORCE + 2.0),
    'max_torque_step_Nm': (0.0, 1.0),
    'G_tcp_speed_ratio': (0.0, 1.2),
}


@dataclasses.dataclass
class Samples:
    """One row per control period: simulated time and the truth of the simulator."""
    t: list = dataclasses.field(default_factory=list)
    contact: list = dataclasses.field(default_factory=list)       # N, normal force of the plate
    tcp: list = dataclasses.field(default_factory=list)           # m
    tcp_speed: list = dataclasses.field(default_factory=list)     # m/s
    joint_speed: list = dataclasses.field(default_factory=list)   # rad/s, largest link speed

    def arrays(self):
        return {name: np.array(getattr(self, name)) for name in ('t', 'contact', 'tcp', 'tcp_speed',
                                                                 'joint_speed')}


def _phase_window(name):
    names = list(PHASES)
    start = PHASES[name]
    index = names.index(name)
    end = PHASES[names[index + 1]] if index + 1 < len(names) else DURATION
    return start, end


@dataclasses.dataclass(frozen=True)
class Transitions(Scenario):
    """The scenario as the experiment runner lists, runs and reports it (experiment.EXPERIMENTS)."""
    name: str = 'transitions'
    title: str = ('a user\'s task: touch, force<->motion switches in contact, stiffness and damping '
                  'changes, lift-off, a goal out of reach')
    duration: float = DURATION

    def run(self, context, output_dir=None, progress=None):
        return run(context, output_dir, progress)

    @staticmethod
    def key_figures(metrics):
        figures = [('A_first_contact_peak_N', 'first contact {:.1f} N'),
                   ('max_torque_step_Nm', 'torque step B-F {:.2f} Nm/period'),
                   ('B_force_range_N', 'force->motion {0[0]:.1f}-{0[1]:.1f} N'),
                   ('G_tcp_speed_ratio', 'out of reach {:.2f} x max speed')]
        return ', '.join(text.format(metrics[key]) for key, text in figures if key in metrics)


def run(context, output_dir=None, progress=None):
    """Run the scenario; returns (metrics, problems) like experiment.run. ``progress(t)``: called
    every 0.1 s of simulated time."""
    from lwr_hybrid_control import experiment as ex
    from lwr_hybrid_control.harness import System
    from lwr_hybrid_control.scene import RECORDING_RATE
    from lwr_hybrid_control.spatial import matrix_to_rpy, quaternion_to_matrix

    rpy = matrix_to_rpy(quaternion_to_matrix(ex.ORIENTATION_PRESS))
    system = System(
        context,
        sim={'initial_tcp_pose': list(ex.START) + [float(v) for v in rpy], 'surface_enabled': True,
             'surface_friction': 0.0, 'surface_pose': list(PLATE), 'disturbance_point': ex.PUSH_POINT},
        controller={'selection_vector': MOTION, 'stiffness': STIFFNESS, **ex.FORCE_GAINS},
        record=ex.recorded_topics(), record_from=ex.RECORD_FROM, scene_rate=RECORDING_RATE)
    physics = system.sim.physics
    samples = Samples()

    def probe():              # every control period: its truth
        samples.t.append(physics.time)
        samples.contact.append(float(physics.contact_force_world()[2]))
        p = physics.tcp_pose()[0]
        samples.tcp.append(p)
        samples.tcp_speed.append(float(np.linalg.norm(physics.tcp_velocity()[:3])))
        samples.joint_speed.append(float(np.abs(physics.q_dot).max()))
    system.add_period_callback(probe)

    orientation = list(ex.ORIENTATION_PRESS)
    controller = system.controller

    def press_goal():          # phase B: the motion goal of phase A, 2 cm into the plate below the TCP
        # x, y stay the goal's (S): the TCP's own x, y lie ~1 mm off it (the lateral spring holds
        # 1.5 N against the model's errors), and a goal there moved the setpoint 1 mm sideways in
        # 30 ms at the switch, which coupled a 0.9 N dip and rebound into the press
        p = physics.tcp_pose()[0]
        system.publish_goal_pose([float(ex.START[0]), float(ex.START[1]), float(p[2]) - PRESS_DEPTH], orientation)

    events = [
        (PHASES['A touch'], lambda: system.set_parameters(controller, selection_vector=Z_FORCE)),
        (PHASES['A touch'], lambda: system.publish_goal_wrench([0.0, 0.0, FORCE, 0.0, 0.0, 0.0])),
        (PHASES['B force->motion'] - 0.01, press_goal),
        (PHASES['B force->motion'], lambda: system.set_parameters(controller, selection_vector=MOTION)),
        (PHASES['C motion->force'], lambda: system.set_parameters(controller, selection_vector=Z_FORCE)),
        (PHASES['D stiffer'], lambda: system.set_parameters(
            controller, stiffness=STIFFNESS[:2] + [1500.0] + STIFFNESS[3:])),
        (PHASES['E more damping'], lambda: system.set_parameters(controller, damping_ratio=2.0)),
        (PHASES['F lift off'] - 0.01, lambda: system.publish_goal_pose(list(ex.START), orientation)),
        (PHASES['F lift off'], lambda: system.set_parameters(controller, selection_vector=MOTION)),
        (PHASES['G out of reach'] - 0.01, lambda: system.set_parameters(system.sim, surface_enabled=False)),
        (PHASES['G out of reach'], lambda: system.publish_goal_pose(list(UNREACHABLE), orientation)),
    ]
    warnings = []               # what the controller reported (its throttled reports)
    controller._log.observers.append(
        lambda level, text: warnings.append(text) if level in ('warning', 'error') and text not in warnings else None)
    started = wall.monotonic()
    try:
        system.run_until(DURATION, events, progress=progress)
    finally:
        wall_time = wall.monotonic() - started
    data = samples.arrays()
    torques = np.array([m[1].data for m in system.messages('/motor_torques')]).reshape(-1, 7)
    torque_times = np.array([t for t, _ in system.messages('/motor_torques')])
    metrics, problems = evaluate(data, torques, torque_times,
                                 max_linear_speed=float(controller.get_parameter('max_linear_speed').value))
    metrics['sim_time_s'] = round(system.sim_time, 6)
    metrics['wall_time_s'] = round(wall_time, 3)
    metrics['warnings'] = warnings
    if output_dir is not None:
        out = Path(output_dir) / 'transitions'
        out.mkdir(parents=True, exist_ok=True)
        ex.write_mcap(system, out / 'recording.mcap')
        ex.write_animation(system, out / 'animation.gif')
        plot(data, torques, torque_times, out / 'plot.png')
        with open(out / 'metrics.json', 'w', encoding='utf-8') as stream:
            json.dump({'experiment': 'transitions', 'title': TITLE, 'metrics': metrics,
                       'problems': problems}, stream, indent=2)
    system.close()
    return metrics, problems


TITLE = 'transitions: touch, force<->motion switches, stiffness and damping changes, lift-off, a goal out of reach'


def _open_ms(t, contact):
    """Total time [ms] the contact is open within the samples (one sample = one period)."""
    if len(t) < 2:
        return 0.0
    period = float(np.median(np.diff(t)))
    return float(np.count_nonzero(contact < CONTACT_THRESHOLD) * period * 1e3)


def evaluate(data, torques, torque_times, max_linear_speed):
    """Metrics per phase and the list of those outside BANDS."""
    t, contact = data['t'], data['contact']
    metrics, problems = {}, []
    if len(t) == 0 or len(torques) < 2:
        return metrics, ['nothing was recorded']
    steps = np.abs(np.diff(torques, axis=0)).max(axis=1)
    step_times = torque_times[1:]
    smooth = np.convolve(contact, np.ones(10) / 10, mode='same')     # 10 ms average, as experiment.py
    for name in PHASES:
        start, end = _phase_window(name)
        key = name.split()[0]
        inside = (t >= start) & (t < end)
        in_steps = (step_times >= start) & (step_times < end)
        metrics[f'{key}_max_torque_step_Nm'] = float(steps[in_steps].max()) if in_steps.any() else 0.0
        if key in 'BCDE':
            metrics[f'{key}_contact_open_ms'] = _open_ms(t[inside], contact[inside])
            metrics[f'{key}_force_range_N'] = [float(contact[inside].min()), float(contact[inside].max())]
    # the acceptance's torque step is that of the switches and the gain changes (B-F); the touch
    # (A) and the goal out of reach (G) are bounded by max_torque_step and reported per phase
    switching = (step_times >= PHASES['B force->motion']) & (step_times < PHASES['G out of reach'])
    metrics['max_torque_step_Nm'] = float(steps[switching].max())
    # A: approach and first contact
    start, end = _phase_window('A touch')
    touching = np.nonzero((t >= start) & (contact >= CONTACT_THRESHOLD))[0]
    if touching.size:
        first = touching[0]
        metrics['A_time_to_first_contact_s'] = float(t[first] - start)
        metrics['A_first_contact_peak_N'] = float(smooth[first:first + 200].max())
        settled = np.nonzero((t > t[first]) & (t < end) & (np.abs(smooth - FORCE) > 0.5))[0]
        last_out = settled[-1] if settled.size else first
        metrics['A_time_to_goal_band_s'] = float(t[last_out] - start)
    else:
        problems.append('A: no contact')
    # F: the force falls monotonically (on the 10 ms average, within 0.2 N of noise)
    start, end = _phase_window('F lift off')
    falling = smooth[(t >= start) & (t < end)]
    metrics['F_force_rise_after_switch_N'] = float(np.max(np.maximum.accumulate(falling[::-1])[::-1] - falling)) \
        if falling.size else 0.0
    metrics['F_peak_force_N'] = float(falling.max()) if falling.size else 0.0
    # G: out of reach
    start, end = _phase_window('G out of reach')
    inside = t >= start
    metrics['G_tcp_max_speed_m_s'] = float(data['tcp_speed'][inside].max())
    metrics['G_tcp_speed_ratio'] = metrics['G_tcp_max_speed_m_s'] / max_linear_speed
    resting = (data['tcp_speed'] < REST_SPEED[0]) & (data['joint_speed'] < REST_SPEED[1])
    moving = np.nonzero(inside & ~resting)[0]
    metrics['G_at_rest_at_end'] = bool(resting[-1])
    metrics['G_last_motion_s'] = float(t[moving[-1]] - start) if moving.size else 0.0
    metrics['torques_finite'] = bool(np.all(np.isfinite(torques)))
    if not metrics['G_at_rest_at_end']:
        problems.append(f"G: not at rest at the end (last motion {metrics['G_last_motion_s']:.2f} s into the phase)")
    for key, (low, high) in BANDS.items():
        value = metrics.get(key)
        if value is None:
            continue
        values = value if isinstance(value, list) else [value]
        if not all(low <= v <= high for v in values):
            problems.append(f'{key} {value} outside [{low}, {high}]')
    if not metrics['torques_finite']:
        problems.append('non-finite motor torques')
    return metrics, problems


def plot(data, torques, torque_times, path):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    t = data['t']
    fig, axes = plt.subplots(4, 1, figsize=(9, 9.4), sharex=True)
    axes[0].plot(t, data['tcp'][:, 2] if len(t) else [], color='tab:blue', lw=1.2, label='TCP z')
    axes[0].axhline(PLATE[2], color='0.4', ls=':', lw=1, label='plate')
    axes[0].set_ylabel('z [m]')
    axes[1].plot(t, data['contact'], color='tab:red', lw=1, label='contact force (truth)')
    axes[1].axhline(FORCE, color='0.4', ls='--', lw=1, label='goal')
    axes[1].set_ylabel('force [N]')
    steps = np.abs(np.diff(torques, axis=0)).max(axis=1) if len(torques) > 1 else np.zeros(0)
    axes[2].semilogy(torque_times[1:], np.maximum(steps, 1e-4), color='tab:purple', lw=0.8,
                     label='largest torque step per period')
    axes[2].axhline(1.0, color='0.4', ls='--', lw=1, label='1 Nm')
    axes[2].set_ylabel('|Δτ| [Nm]')
    axes[3].plot(t, data['tcp_speed'], color='tab:green', lw=1, label='TCP speed')
    axes[3].set_ylabel('speed [m/s]')
    axes[-1].set_xlabel('time [s]')
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(loc='upper right', fontsize=8)
        for i, (name, start) in enumerate(PHASES.items()):
            end = _phase_window(name)[1]
            ax.axvspan(start, end, color='0.93' if i % 2 else '1.0', zorder=-1)
    for name, start in PHASES.items():
        axes[0].text((start + _phase_window(name)[1]) / 2, 0.9, name.split()[0],
                     transform=axes[0].get_xaxis_transform(), ha='center', fontsize=10)
    fig.suptitle(TITLE, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
