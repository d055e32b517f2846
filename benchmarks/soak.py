"""Soak: real time at 1 kHz for N minutes, the Table I path with a 10 N force goal on a plate.

The force-z set-up of the experiments (lwr_hybrid_control/experiment.py, Sec. V-C): tool pointing
down (ORIENTATION_PRESS), the frictionless table below S (surface_friction 0), z force-controlled
(s = [0 0 1 0 0 0]) with the Table II stiffness, the path S -> 1 -> 2 -> 3 -> 1 ... forever, the
10 N goal published at 0.5 s of simulated time. Nothing else happens (no push, no contact loss).

Sampled while it runs:
  memory     RSS of the process(es) every second; growth = the highest RSS after the warm-up minus
             the RSS at the end of the warm-up, and the slope of a straight-line fit (MB/min)
  timing     deadline misses per 10 s window, from the simulator's joint_states stamps against wall time
             (definitions: bench_all.DEFINITIONS)
  force      the measured wrench along z (/controller/measured_wrench, what the force loop
             regulates) after settling: per 10 s window of simulated time the mean, and the share
             of 10 ms averages within 10 +- band N; contact lost = a 10 ms average below 1 N
  torques    every motor_torques message finite

Pass: memory growth < --max-memory-growth-mb; every force window's mean within 10 +-
--force-tolerance N and >= 95 % of its 10 ms averages within +- --force-band N, no contact loss;
all torques finite; deadline misses < --max-miss-percent overall and no 10 s window above
--max-window-miss-percent (a burst).

    python benchmarks/soak.py [--minutes 10] [--layout inproc|procs] [--output soak.json]

``inproc``: simulator, controller and trajectory in this process, one EventsExecutor (as
``bringup``); ``procs``: each node its own process (python -m ...), observed from this one.
"""
import argparse
import json
import math
import os
import sys
import time

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

import bench_all  # noqa: E402

GOAL = 10.0                 # N, Sec. V-C
CONTACT_LOST = 1.0          # N, a 10 ms average below this: the tool left the plate
IN_BAND_SHARE = 0.95        # share of 10 ms averages that must be within the band


def setup():
    """(sim, controller, trajectory) parameters and the goal wrench of the force-z experiment."""
    from lwr_hybrid_control import experiment as ex
    from lwr_hybrid_control import spatial
    e = ex.EXPERIMENTS['force-z']
    rpy = spatial.matrix_to_rpy(spatial.quaternion_to_matrix(e.orientation))
    sim = {'lockstep': False,
           'initial_tcp_pose': [float(v) for v in ex.START] + [float(v) for v in rpy],
           'surface_enabled': True, 'surface_friction': float(ex.SURFACE_FRICTION),
           'surface_pose': [float(v) for v in e.surface_pose]}
    controller = {'selection_vector': [int(v) for v in e.selection_vector],
                  'stiffness': [float(v) for v in e.stiffness], 'anti_windup': bool(e.anti_windup)}
    controller.update({k: [float(v) for v in values] for k, values in ex.FORCE_GAINS.items()})
    trajectory = {'segment_duration': float(ex.SEGMENT_DURATION), 'start_delay': float(e.start_delay),
                  'orientation': [float(v) for v in e.orientation], 'cycles': 0}
    return sim, controller, trajectory, list(e.goal_wrench), float(ex.START_DELAY), \
        float(e.start_delay) + 1.0


class Observer:
    """Force along z and torque finiteness, into preallocated (touched) arrays."""

    def __init__(self, node, capacity):
        from geometry_msgs.msg import WrenchStamped
        from rclpy.qos import QoSProfile
        from std_msgs.msg import Float64MultiArray
        self.stamp = np.empty(capacity)
        self.stamp.fill(np.nan)
        self.force_z = np.empty(capacity)
        self.force_z.fill(np.nan)
        self.n = 0
        self.torques = 0
        self.non_finite = 0
        self.max_abs_torque = 0.0
        self.goal_seen = False
        node.create_subscription(WrenchStamped, '/controller/measured_wrench', self._on_wrench,
                                 QoSProfile(depth=1000))
        self.node = node
        self._goal_sub = node.create_subscription(WrenchStamped, '/controller/filtered_wrench',
                                                  self._on_goal, 10)
        node.create_subscription(Float64MultiArray, '/motor_torques', self._on_torques,
                                 QoSProfile(depth=1000))

    def _on_wrench(self, msg):
        i = self.n
        if i < self.stamp.size:
            self.stamp[i] = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            self.force_z[i] = msg.wrench.force.z
            self.n = i + 1

    def _on_goal(self, msg):
        if abs(msg.wrench.force.z - GOAL) < 1e-3:
            self.goal_seen = True

    def drop_goal_subscription(self):
        """Once the goal is confirmed: one 1 kHz subscription less in the system under test."""
        if self._goal_sub is not None:
            self.node.destroy_subscription(self._goal_sub)
            self._goal_sub = None

    def _on_torques(self, msg):
        self.torques += 1
        data = msg.data
        if not all(map(math.isfinite, data)):
            self.non_finite += 1
            return
        if len(data):
            self.max_abs_torque = max(self.max_abs_torque, max(map(abs, data)))


def force_analysis(stamp, force_z, settle, tolerance, band, window=bench_all.WINDOW):
    """Windows of simulated time after ``settle``: mean force, share of 10 ms averages in band."""
    keep = np.isfinite(stamp) & (stamp >= settle)
    t, f = stamp[keep], force_z[keep]
    if t.size == 0:
        return {'error': f'no force samples after {settle} s of simulated time'}
    bins = np.floor((t - settle) / 0.01).astype(np.int64)
    sums, counts = np.bincount(bins, weights=f), np.bincount(bins)
    present = counts > 0
    avg10 = sums[present] / counts[present]
    avg_time = settle + 0.01 * np.flatnonzero(present)
    windows = []
    index = np.floor((avg_time - settle) / window).astype(int)
    for w in range(int(index.max()) + 1):
        sel = index == w
        if sel.sum() < 0.5 * window / 0.01:
            continue                                        # the last, partial window
        values = avg10[sel]
        windows.append({'sim_start_s': round(settle + w * window, 3),
                        'mean_N': float(values.mean()), 'std_N': float(values.std()),
                        'min_N': float(values.min()), 'max_N': float(values.max()),
                        'in_band_share': float(np.mean(np.abs(values - GOAL) <= band))})
    return {'settle_s': settle, 'sim_seconds_evaluated': float(t[-1] - settle),
            'samples': int(t.size), 'mean_N': float(f.mean()),
            'rms_error_N': float(np.sqrt(np.mean((f - GOAL) ** 2))),
            'avg10ms_min_N': float(avg10.min()), 'avg10ms_max_N': float(avg10.max()),
            'in_band_share': float(np.mean(np.abs(avg10 - GOAL) <= band)),
            'contact_lost_10ms_bins': int(np.sum(avg10 < CONTACT_LOST)),
            'tolerance_N': tolerance, 'band_N': band, 'windows': windows}


def memory_analysis(samples, warmup):
    """samples: [(wall s since start, RSS MB)] -> growth after ``warmup`` s."""
    a = np.array(samples, dtype=float)
    after = a[a[:, 0] >= warmup] if a.size else a
    if after.shape[0] < 2:
        return {'error': f'no memory samples after the {warmup} s warm-up'}
    base = after[0, 1]
    slope = float(np.polyfit(after[:, 0], after[:, 1], 1)[0] * 60.0) if after.shape[0] >= 3 else None
    return {'warmup_s': warmup, 'rss_at_warmup_mb': float(base), 'rss_end_mb': float(after[-1, 1]),
            'rss_max_mb': float(after[:, 1].max()), 'growth_mb': float(after[:, 1].max() - base),
            'slope_mb_per_min': slope, 'samples': int(after.shape[0])}


def _build_inproc(context, sim, controller, trajectory):
    from lwr_hybrid_control.harness import System
    system = System(context, sim=sim, controller=controller, trajectory=trajectory)
    return system, system.executor


def run_soak(seconds=600.0, layout='inproc', context=None, warmup=30.0, tolerance=1.0, band=3.0,
             progress=True, sample_period=1.0, max_catch_up=None):
    """Run the soak for ``seconds`` of wall time; -> dict of figures (no pass/fail: see judge).

    ``max_catch_up``: what-if, lwr_sim's catch-up limit replaced (bench_all --sim-max-catch-up)."""
    with bench_all.sim_max_catch_up(max_catch_up if layout == 'inproc' else None):
        return _run_soak(seconds, layout, context, warmup, tolerance, band, progress, sample_period,
                         max_catch_up)


def _run_soak(seconds, layout, context, warmup, tolerance, band, progress, sample_period,
              max_catch_up):
    import rclpy
    own_context = context is None
    if own_context:
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    sim, controller, trajectory, goal, goal_time, settle = setup()
    capacity = int((seconds + 30.0) * 1.05 / bench_all.PERIOD) + 10_000
    system, procs = None, {}
    result = {'layout': layout, 'wall_seconds_requested': seconds, 'warmup_s': warmup,
              'sim_max_catch_up': max_catch_up if max_catch_up is not None else 'node default',
              'controller_executor': 'the node main (EventsExecutor)' if layout == 'procs' else 'EventsExecutor (shared)',
              'load_average_start': bench_all.load_average()}
    try:
        node = rclpy.create_node('soak_observer', context=context)
        clock = bench_all.ClockMonitor(node, capacity, watch_rosout=layout == 'procs')
        observer = Observer(node, capacity)
        from geometry_msgs.msg import WrenchStamped
        from lwr_hybrid_control.messages import wrench_stamped
        goal_pub = node.create_publisher(WrenchStamped, 'goal_wrench', 10)
        if layout == 'inproc':
            system, executor = _build_inproc(context, sim, controller, trajectory)
            executor.add_node(node)

            def rss():
                return bench_all.rss_mb()
        else:
            procs = {'lwr_sim': bench_all.start_sim(sim, max_catch_up),
                     'controller': bench_all.start_controller(controller),
                     'trajectory': bench_all.start_trajectory(trajectory)}
            executor = bench_all.events_executor(context)
            executor.add_node(node)

            def rss():
                values = [bench_all.rss_mb(p.pid) for p in procs.values()]
                return sum(v for v in values if v is not None)
        if not bench_all.spin_for(executor, 60.0, lambda: clock.last_stamp_ns is not None):
            raise RuntimeError('no joint_states from the simulator within 60 s')
        meter = bench_all.CpuMeter([p.pid for p in procs.values()])
        start = time.perf_counter()
        clock.start()
        memory, by_process, goal_sent, last_sample, last_report = [], [], None, -1.0, 0.0
        while True:
            now = time.perf_counter() - start
            if now >= seconds:
                break
            sim_now = (clock.last_stamp_ns or 0) * 1e-9
            if sim_now >= goal_time and not observer.goal_seen and (
                    goal_sent is None or now - goal_sent >= 1.0):
                goal_pub.publish(wrench_stamped(goal, 'lwr_base_link'))
                goal_sent = now
            if observer.goal_seen:
                observer.drop_goal_subscription()
            if now - last_sample >= sample_period:
                last_sample = now
                memory.append((now, rss()))
                if procs:
                    by_process.append((now, {name: bench_all.rss_mb(p.pid) for name, p in procs.items()}))
                if progress and now - last_report >= bench_all.WINDOW:
                    last_report = now
                    _progress(now, sim_now, memory[-1][1], observer, clock)
            executor.spin_once(timeout_sec=0.05)
        clock.stop()
        result['cpu'] = meter.result()
        wall, stamp = clock.samples()
        timing = bench_all.deadline_analysis(wall, stamp * 1e-9)
        result['timing'] = timing
        result['memory'] = memory_analysis(memory, warmup)
        result['memory']['samples_mb'] = [(round(t, 1), round(v, 2)) for t, v in memory]
        if by_process:
            result['memory']['by_process'] = {
                name: memory_analysis([(t, values[name]) for t, values in by_process
                                       if values[name] is not None], warmup)
                for name in procs}
        result['force'] = force_analysis(observer.stamp[:observer.n], observer.force_z[:observer.n],
                                         settle, tolerance, band)
        result['goal_received'] = observer.goal_seen
        result['torques'] = {'messages': observer.torques, 'non_finite': observer.non_finite,
                             'max_abs_Nm': observer.max_abs_torque}
        result['sim_seconds'] = (clock.last_stamp_ns or 0) * 1e-9
        result['domain_check'] = clock.crosstalk()
        if layout == 'procs':
            result['sim_log'] = dict(clock.log_events)
        result['load_average_end'] = bench_all.load_average()
        executor.remove_node(node)
        node.destroy_node()
        return result
    finally:
        if system is not None:
            system.close()
        if procs:
            result['exit'] = {name: p.stop() for name, p in reversed(list(procs.items()))}
        if own_context:
            rclpy.try_shutdown(context=context)


def _progress(now, sim_now, rss, observer, clock):
    n = observer.n
    recent = observer.force_z[max(0, n - 2000):n]
    force = f'{np.mean(recent):6.2f} N' if recent.size else '   -   '
    print(f'  wall {now:7.1f} s  sim {sim_now:7.1f} s  RSS {rss:7.1f} MB  Fz(2 s) {force}  '
          f'periods seen {clock.n}', flush=True)


def judge(result, max_memory_growth_mb, max_miss_percent, max_window_miss_percent):
    """(passed, [reasons]) of a run_soak result."""
    reasons = []
    m, f, t, q = result['memory'], result['force'], result['timing'], result['torques']
    if 'error' in m:
        reasons.append(f"memory: {m['error']}")
    elif m['growth_mb'] >= max_memory_growth_mb:
        reasons.append(f"memory grew {m['growth_mb']:.1f} MB after the warm-up (limit {max_memory_growth_mb})")
    if 'error' in f:
        reasons.append(f"force: {f['error']}")
    else:
        for w in f['windows']:
            if abs(w['mean_N'] - GOAL) > f['tolerance_N']:
                reasons.append(f"force window at {w['sim_start_s']} s: mean {w['mean_N']:.2f} N outside "
                               f"{GOAL} +- {f['tolerance_N']}")
            if w['in_band_share'] < IN_BAND_SHARE:
                reasons.append(f"force window at {w['sim_start_s']} s: {100 * w['in_band_share']:.1f} % "
                               f"of 10 ms averages within +- {f['band_N']} N (< {100 * IN_BAND_SHARE:.0f} %)")
        if not f['windows']:
            reasons.append('force: no complete 10 s window after settling')
        if f['contact_lost_10ms_bins']:
            reasons.append(f"contact lost in {f['contact_lost_10ms_bins']} 10 ms bins")
    if q['non_finite'] or q['messages'] == 0:
        reasons.append(f"torques: {q['non_finite']} non-finite of {q['messages']} messages")
    if result.get('domain_check', {}).get('crosstalk'):
        reasons.append(f"another system on this ROS domain: {result['domain_check']} (run again on a "
                       'domain of your own)')
    if 'error' in t:
        reasons.append(f"timing: {t['error']}")
    else:
        if t['miss_percent'] >= max_miss_percent:
            reasons.append(f"deadline misses {t['miss_percent']:.3f} % (limit {max_miss_percent} %)")
        if t['worst_window_miss_percent'] is not None and t['worst_window_miss_percent'] > max_window_miss_percent:
            reasons.append(f"burst: a 10 s window with {t['worst_window_miss_percent']:.2f} % misses "
                           f"(limit {max_window_miss_percent} %)")
    return not reasons, reasons


def print_summary(result, passed, reasons):
    m, f, t, q = result['memory'], result['force'], result['timing'], result['torques']
    print(f"\nsoak, layout {result['layout']} (sim catch-up limit {result['sim_max_catch_up']}): "
          f"{result['wall_seconds_requested'] / 60:.1f} min wall, "
          f"{result['sim_seconds']:.1f} s simulated; load average {result['load_average_start']} -> "
          f"{result['load_average_end']}; other processes used "
          f"{result['cpu']['others_percent_of_one_core']} % of one core")
    if 'error' not in m:
        print(f"  memory   RSS {m['rss_at_warmup_mb']:.1f} MB after the {m['warmup_s']:g} s warm-up, "
              f"max {m['rss_max_mb']:.1f}, end {m['rss_end_mb']:.1f}: growth {m['growth_mb']:.2f} MB, "
              f"slope {bench_all._fmt(m['slope_mb_per_min'], '.3f')} MB/min")
    if 'error' not in t:
        per_window = ' '.join(str(w['misses']) for w in t['windows'])
        print(f"  timing   rate {t['achieved_rate_hz']:.1f} Hz, misses {t['deadline_misses']} "
              f"({t['miss_percent']:.3f} %; {t['late_periods']} late, of which {t['late_one_tick']} by one tick, "
              f"{t['dropped_periods']} dropped), "
              f"worst 10 s window {bench_all._fmt(t['worst_window_miss_percent'], '.2f')} %, "
              f"jitter p99 {t['jitter']['p99_ms']:.3f} ms")
        print(f"           misses per 10 s window: {per_window}")
    if 'error' not in f:
        means = ' '.join(f"{w['mean_N']:.2f}" for w in f['windows'])
        print(f"  force    after {f['settle_s']:g} s: mean {f['mean_N']:.2f} N, RMS error "
              f"{f['rms_error_N']:.2f} N, 10 ms averages {f['avg10ms_min_N']:.1f}..{f['avg10ms_max_N']:.1f} N, "
              f"{100 * f['in_band_share']:.1f} % within +- {f['band_N']} N, contact lost "
              f"{f['contact_lost_10ms_bins']} x 10 ms")
        print(f"           window means (N): {means}")
    print(f"  torques  {q['messages']} messages, {q['non_finite']} non-finite, max |tau| {q['max_abs_Nm']:.1f} Nm")
    print(('PASS' if passed else 'FAIL') + ('' if passed else ': ' + '; '.join(reasons)))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--minutes', type=float, default=10.0, help='wall minutes (default 10)')
    parser.add_argument('--layout', choices=('inproc', 'procs'), default='inproc')
    parser.add_argument('--warmup', type=float, default=30.0, help='s before the memory baseline')
    parser.add_argument('--force-tolerance', type=float, default=1.0,
                        help='N, allowed deviation of a 10 s window mean from 10 N')
    parser.add_argument('--force-band', type=float, default=3.0,
                        help='N, band of the 10 ms averages (95 %% must be inside)')
    parser.add_argument('--max-memory-growth-mb', type=float, default=20.0)
    parser.add_argument('--max-miss-percent', type=float, default=0.5)
    parser.add_argument('--max-window-miss-percent', type=float, default=2.0)
    parser.add_argument('--sim-max-catch-up', type=int, default=None,
                        help="what-if: replace lwr_sim's catch-up limit (sim_node._MAX_CATCH_UP)")
    parser.add_argument('--output', default='soak.json')
    args = parser.parse_args()
    os.environ.setdefault('ROS_DOMAIN_ID', str(np.random.randint(1, 100)))
    print(f'soak: {args.minutes:g} min, layout {args.layout}, ROS_DOMAIN_ID {os.environ["ROS_DOMAIN_ID"]}',
          flush=True)
    result = run_soak(args.minutes * 60.0, args.layout, warmup=min(args.warmup, args.minutes * 30.0),
                      tolerance=args.force_tolerance, band=args.force_band,
                      max_catch_up=args.sim_max_catch_up)
    passed, reasons = judge(result, args.max_memory_growth_mb, args.max_miss_percent,
                            args.max_window_miss_percent)
    result.update({'passed': passed, 'reasons': reasons, 'machine': bench_all.machine_info(),
                   'limits': {'max_memory_growth_mb': args.max_memory_growth_mb,
                              'max_miss_percent': args.max_miss_percent,
                              'max_window_miss_percent': args.max_window_miss_percent,
                              'force_tolerance_N': args.force_tolerance,
                              'force_band_N': args.force_band, 'in_band_share': IN_BAND_SHARE},
                   'definitions': bench_all.DEFINITIONS})
    print_summary(result, passed, reasons)
    with open(args.output, 'w', encoding='utf-8') as stream:
        json.dump(result, stream, indent=2)
    print(f'written {args.output}')
    return 0 if passed else 1


if __name__ == '__main__':
    sys.exit(main())
