"""What the views of the scene (issue 15: the Foxglove server ``foxglove``, the ROS topics for RViz
``ros_scene``) cost the 1 kHz loop, against the run-to-run spread of runs without a view.

    # the integrator's quiet-machine run (~5 min; the defaults: 3 rounds, 5 s per real-time run):
    PYTHONPATH=. python benchmarks/bench_view.py --output docs/results/bench_view.json
    # a short look (~2.5 min): --realtime-seconds 3 --rounds 2 --updates 100

Modes, each run with simulator and controller in one process (as ``bringup``: the views draw the
controller core's goal), the viewer in a process of its own (in this one its Python would take the
GIL from the loop):
  off        no view; the ROS subscriber process runs all the same (idle: nothing is published),
             so that every mode has the same processes (on this loaded 2-CPU machine an off run
             without it was consistently the slowest, in real time and in lock-step alike)
  foxglove   the Foxglove server with a WebSocket client subscribed to every channel
  ros_scene  the ROS topics with a subscriber to every one (robot_description transient-local,
             scene/markers, /tf and /tf_static where tf2_msgs is importable)

1 update     one view update of each mode (scene sampled, messages written, handed to the server /
             published) whole, and in the slices the views' timers run it in (the longest slice
             of an update: what one callback holds the loop's thread): median / p99 / max wall time
2 realtime   the nodes in one process paced at 1 kHz (``lockstep: false``), --realtime-seconds
             per run, modes interleaved (off, foxglove, ros_scene; the order rotated per round)
             --rounds times: deadline misses (bench_all's definitions: a period late by > 1 ms at
             the return of LwrPhysics.step, or dropped), the CPU time of this process per period,
             and where the lost periods fall: within an update or NEAR_UPDATE after it, against
             the share of the time those windows cover (the periods lost per update beyond
             chance; 0: the view costs the loop no period)
2b realtime_procs  the same with simulator and controller in processes of their own (as the
             launch file runs them; joint_states observed from this process, as bench_all's
             realtime procs), the simulator's CPU per period
3 lockstep   the lock-step system's control periods per wall second and CPU per period, modes
             interleaved the same way
4 verdict    "nothing measurable": for each mode, the difference of its median to the off rows'
             median against the off rows' own spread (max - min over the rounds): a view costs
             nothing measurable where it is not worse than off by more than that spread. Next to it
             what the update's time predicts: view_rate x the median update of CPU per second,
             i.e. per 1 ms period in real time and per lock-step period at the off rows' rate.
             Lock-step has no idle time (the next period starts when the last ends), so there the
             view's CPU shows in full as a loss of throughput: the prediction is the check of
             section 1; in real time the update runs in the idle time between periods.

Figures depend on the machine's load (printed with them: run it on a quiet machine for the record).
Set ROS_DOMAIN_ID to a domain of your own.
"""
import argparse
import json
import os
import struct
import sys
import time

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

import numpy as np  # noqa: E402


def _client(url, stop, counts):
    """A Foxglove WebSocket client subscribing to every advertised channel, counting messages."""
    from websockets.sync.client import connect
    with connect(url, subprotocols=['foxglove.sdk.v1', 'foxglove.websocket.v1'], open_timeout=10) as ws:
        channels = {}
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and len(channels) < 8:
            try:
                message = ws.recv(timeout=0.5)
            except TimeoutError:
                continue
            if isinstance(message, str) and json.loads(message)['op'] == 'advertise':
                channels.update({c['id']: c['topic'] for c in json.loads(message)['channels']})
        ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [{'id': i, 'channelId': c}
                                                                 for i, c in enumerate(channels)]}))
        while not stop.is_set():
            try:
                message = ws.recv(timeout=0.2)
            except TimeoutError:
                continue
            if isinstance(message, bytes) and message[0] == 1:
                counts['messages'] = counts.get('messages', 0) + 1
                counts['bytes'] = counts.get('bytes', 0) + len(message)
                struct.unpack_from('<IQ', message, 1)


def _client_process(url):
    """The client in a process of its own (in this one its Python would take the GIL from the
    loop): prints its counts as JSON when its standard input closes."""
    code = ('import sys, threading, json; sys.path.insert(0, %r); import bench_view as b\n'
            'stop, counts = threading.Event(), {}\n'
            't = threading.Thread(target=b._client, args=(%r, stop, counts), daemon=True); t.start()\n'
            'sys.stdin.read(); stop.set(); t.join(5); print(json.dumps(counts))\n') % (HERE, url)
    import subprocess
    return subprocess.Popen([sys.executable, '-c', code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)


HERE = os.path.dirname(os.path.abspath(__file__))


MODES = ('off', 'foxglove', 'ros_scene')
if HERE not in sys.path:
    sys.path.insert(0, HERE)


def _ros_client(stop_stream):
    """A ROS subscriber to every topic of ros_scene (raw: no deserialization), counting messages;
    prints its counts as JSON when its standard input closes."""
    import threading
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String
    from visualization_msgs.msg import MarkerArray
    from lwr_hybrid_control import ros_scene
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('bench_view_rviz', context=context)
    counts = {'messages': 0, 'bytes': 0}

    def count(data):
        counts['messages'] += 1
        counts['bytes'] += len(data)
    topics = {'/robot_description': (String, ros_scene.LATCHED), '/scene/markers': (MarkerArray, 10)}
    TFMessage, _ = ros_scene.tf_message_type()
    if TFMessage is not None:
        topics.update({'/tf': (TFMessage, 100), '/tf_static': (TFMessage, ros_scene.LATCHED)})
    for topic, (msg_type, qos) in topics.items():
        node.create_subscription(msg_type, topic, count, qos, raw=True)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    done = threading.Event()
    threading.Thread(target=lambda: (stop_stream.read(), done.set()), daemon=True).start()
    while not done.is_set():
        executor.spin_once(timeout_sec=0.1)
    print(json.dumps(counts), flush=True)
    node.destroy_node()
    rclpy.shutdown(context=context)


def _viewer(mode, system=None, url=None):
    """The viewer process of ``mode`` (off: the ROS subscriber, idle), connected."""
    import subprocess
    if mode == 'foxglove':
        return _client_process(url or system.sim.live_view.url)
    code = ('import sys; sys.path.insert(0, %r); sys.path.insert(0, %r); import bench_view as b\n'
            'b._ros_client(sys.stdin)\n') % (HERE, os.path.dirname(HERE))
    return subprocess.Popen([sys.executable, '-c', code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)


def _close_viewer(viewer):
    if viewer is None:
        return {}
    try:
        output, _ = viewer.communicate('', timeout=30)
    except Exception:  # noqa: BLE001 - a viewer that hangs is killed, the figures stand
        viewer.kill()
        return {}
    lines = output.strip().splitlines()
    return json.loads(lines[-1]) if lines else {}


def _system(context, mode, lockstep=True):
    from lwr_hybrid_control import experiment, spatial
    from lwr_hybrid_control.harness import System
    rpy = spatial.matrix_to_rpy(spatial.quaternion_to_matrix(experiment.ORIENTATION_PRESS))
    sim = {'initial_tcp_pose': list(experiment.START) + [float(v) for v in rpy], 'surface_enabled': True,
           'surface_pose': [-0.31, 0.0, 0.66, 0.0, 0.0, 0.0], 'surface_friction': 0.0, 'lockstep': lockstep}
    if mode == 'foxglove':
        sim.update(foxglove=True, foxglove_port=0)
    elif mode == 'ros_scene':
        sim.update(ros_scene=True)
    system = System(context, sim=sim, controller={'selection_vector': [0, 0, 1, 0, 0, 0]})
    system.sim.views.controller = system.controller._core          # as bringup does
    system.publish_goal_wrench([0.0, 0.0, 10.0, 0.0, 0.0, 0.0])
    return system


def _wait_connected(system, mode, spin, timeout=30.0):
    """Until the viewer process is there: its ROS subscription matched (off, ros_scene; the Foxglove
    client subscribes within the warm-up that follows)."""
    end = time.monotonic() + timeout
    while mode != 'foxglove' and system.sim.count_subscribers('/scene/markers') < 1 and time.monotonic() < end:
        spin()


def _view_of(system, mode):
    return {'off': None, 'foxglove': system.sim.views.live_view, 'ros_scene': system.sim.views.ros_scene}[mode]


def bench_update(context, updates, mode):
    from lwr_hybrid_control import scene
    system = _system(context, mode)
    viewer = _viewer(mode, system)
    try:
        _wait_connected(system, mode, lambda: time.sleep(0.1))
        system.run_until(2.5)                       # pressing on the plate: every marker drawn
        time.sleep(1.0)                             # the viewer has subscribed
        view = _view_of(system, mode)
        times, slices = [], []
        for _ in range(updates):
            system.run_until(system.sim_time + 0.01)
            start = time.perf_counter()
            view.publish(scene.state_of(system.sim.physics, system.controller._core))
            times.append(time.perf_counter() - start)
        slices = []                                 # as the views' timers run it: in slices
        for _ in range(updates):
            system.run_until(system.sim_time + 0.01)
            parts, start = [], time.perf_counter()        # the first part: the sample (the view's tick)
            stages = view.stages(scene.state_of(system.sim.physics, system.controller._core))
            for _ in stages:
                now = time.perf_counter()
                parts.append(now - start)
                start = time.perf_counter()
            parts.append(time.perf_counter() - start)
            slices.append(parts)
        time.sleep(0.5)
    finally:
        counts = _close_viewer(viewer)
        system.close()
    times = np.array(times) * 1e6
    largest = np.array([max(parts) for parts in slices]) * 1e6        # the longest callback of an update
    every = np.concatenate([parts for parts in slices]) * 1e6
    return {'updates': updates, 'median_us': float(np.median(times)), 'p99_us': float(np.percentile(times, 99)),
            'max_us': float(times.max()), 'slices_per_update': len(slices[0]),
            'largest_slice_median_us': float(np.median(largest)), 'largest_slice_p99_us': float(np.percentile(largest, 99)),
            'slice_p99_us': float(np.percentile(every, 99)), 'slice_max_us': float(every.max()), 'viewer_messages': counts.get('messages', 0),
            'viewer_bytes': counts.get('bytes', 0)}


def _spin(system, seconds):
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        system.executor.spin_once(timeout_sec=0.1)


NEAR_UPDATE = 3e-3         # s after a view update's end in which a lost period is counted as the update's


def near_updates(step_wall, updates, run_start, run_end, period=1e-3):
    """Are the periods lost in real time (gaps between step returns: round(gap / 1 ms) - 1 each)
    clustered at the view's updates? The lost periods of gaps ending within an update or up to
    NEAR_UPDATE after it, against the share of the run's time those windows cover (what chance
    gives: a view that costs nothing has its share of the losses, no more)."""
    step_wall = np.asarray(step_wall, float)
    gaps = np.diff(step_wall)
    lost = np.maximum(np.rint(gaps / period).astype(int) - 1, 0)
    at = step_wall[1:]
    windows = [(start, end + NEAR_UPDATE) for start, end in updates if run_start <= start <= run_end]
    near = np.zeros(at.size, bool)
    for start, end in windows:
        near |= (at >= start) & (at <= end)
    covered = sum(end - start for start, end in windows) / max(run_end - run_start, 1e-9)
    total = int(lost.sum())
    return {'lost_periods': total, 'lost_near_updates': int(lost[near].sum()),
            'share_near_updates': float(lost[near].sum() / total) if total else None,
            'share_of_time_near_updates': float(covered), 'updates': len(windows)}


def realtime_run(context, mode, seconds, warmup=2.0):
    """One real-time run of ``mode``: deadline misses at the return of LwrPhysics.step, CPU/period."""
    from bench_all import PERIOD, StepRecorder, deadline_analysis
    system = _system(context, mode, lockstep=False)
    viewer = _viewer(mode, system)
    recorder = StepRecorder(system.sim.physics, int(seconds * 1.2 / PERIOD) + 10_000)
    sim = system.sim
    try:
        end = time.monotonic() + 20.0
        while not (sim.accepted_commands > 0 and not sim.physics.brakes_engaged) and time.monotonic() < end:
            system.executor.spin_once(timeout_sec=0.1)
        _wait_connected(system, mode, lambda: system.executor.spin_once(timeout_sec=0.1))
        _spin(system, warmup)                       # the viewer connected and subscribed
        view = _view_of(system, mode)
        published0 = view.published if view is not None else 0
        updates = []
        if view is not None:                        # each slice's wall time (an instance attribute)
            run = sim.views._run

            def timed_run(slices):
                start = time.perf_counter()
                try:
                    return run(slices)
                finally:
                    updates.append((start, time.perf_counter()))
            sim.views._run = timed_run
        load0, cpu0, steps0 = os.getloadavg()[0], time.process_time(), sim.physics.steps
        recorder.recording = True
        run_start = time.perf_counter()
        _spin(system, seconds)
        run_end = time.perf_counter()
        recorder.recording = False
        cpu, periods = time.process_time() - cpu0, sim.physics.steps - steps0
        wall, steps = recorder.samples()
        analysis = deadline_analysis(wall, steps * PERIOD)
        clustering = near_updates(wall, updates, run_start, run_end) if updates else None
        published = (view.published - published0) if view is not None else 0
        if clustering:                              # the windows are slices: per update, per slice
            clustering['slices'], clustering['updates'] = clustering['updates'], published
    finally:
        counts = _close_viewer(viewer)
        system.close()
    return {'mode': mode, 'miss_percent': analysis.get('miss_percent'),
            'deadline_misses': analysis.get('deadline_misses'), 'late_periods': analysis.get('late_periods'),
            'dropped_periods': analysis.get('dropped_periods'), 'achieved_rate_hz': analysis.get('achieved_rate_hz'),
            'cpu_us_per_period': cpu / periods * 1e6 if periods else None, 'periods': periods,
            'view_updates': published, 'viewer_messages': counts.get('messages', 0),
            'load_average': load0, 'losses_at_updates': clustering}


def _free_port():
    import socket
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        return probe.getsockname()[1]


def realtime_procs_run(context, mode, seconds, warmup=2.0):
    """One real-time run of ``mode`` with simulator and controller in processes of their own (as the
    launch file runs them), observed from this one (bench_all's realtime procs: the arrivals of
    joint_states). The simulator has no controller core in its process: the Foxglove view then
    subscribes to the controller's inspection topics, which the controller publishes every period
    while somebody subscribes (docs/view.md); the ROS scene draws no goal."""
    import rclpy
    from bench_all import PERIOD, ClockMonitor, _proc_cpu_seconds, deadline_analysis, events_executor, start_controller, start_sim
    port = _free_port()
    sim = start_sim({'lockstep': False, 'foxglove': mode == 'foxglove', 'foxglove_port': port,
                     'ros_scene': mode == 'ros_scene', 'surface_enabled': True,
                     'surface_pose': [-0.31, 0.0, 0.66, 0.0, 0.0, 0.0]})
    controller = start_controller()
    node = rclpy.create_node('bench_view_monitor', context=context)
    monitor = ClockMonitor(node, int(seconds * 1.2 / PERIOD) + 10_000, count_torques=True)
    executor = events_executor(context)
    executor.add_node(node)
    viewer = None
    try:
        end = time.monotonic() + 60.0
        while monitor.torques < 200 and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
        if monitor.torques < 200:
            raise RuntimeError(f'{mode}: the controller did not answer within 60 s\n' + sim.log_tail()
                               + controller.log_tail())
        viewer = _viewer(mode, url=f'ws://127.0.0.1:{port}')
        end = time.monotonic() + 30.0
        while (mode != 'foxglove' and node.count_subscribers('/scene/markers') < 1) and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
        end = time.monotonic() + warmup
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
        load0, cpu0 = os.getloadavg()[0], _proc_cpu_seconds(sim.pid)
        monitor.start()
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
        monitor.stop()
        cpu = _proc_cpu_seconds(sim.pid) - cpu0
        wall, stamp = monitor.samples()
        analysis = deadline_analysis(wall, stamp * 1e-9)
    finally:
        counts = _close_viewer(viewer)
        executor.shutdown()
        node.destroy_node()
        controller.stop()
        sim.stop()
    periods = analysis.get('periods_observed', 0) + analysis.get('unobserved_periods', 0)
    return {'mode': mode, 'miss_percent': analysis.get('miss_percent'),
            'deadline_misses': analysis.get('deadline_misses'), 'late_periods': analysis.get('late_periods'),
            'dropped_periods': analysis.get('dropped_periods'), 'achieved_rate_hz': analysis.get('achieved_rate_hz'),
            'sim_cpu_us_per_period': cpu / periods * 1e6 if periods else None, 'periods': periods,
            'viewer_messages': counts.get('messages', 0), 'load_average': load0}


def lockstep_run(context, mode, seconds):
    system = _system(context, mode)
    viewer = _viewer(mode, system)
    try:
        _wait_connected(system, mode, lambda: time.sleep(0.1))
        time.sleep(1.5)
        system.run_until(0.2)
        view = _view_of(system, mode)
        published0 = view.published if view is not None else 0
        start, cpu, steps = time.perf_counter(), time.process_time(), system.sim.physics.steps
        system.run_until(0.2 + seconds)
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu
        periods = system.sim.physics.steps - steps
        published = (view.published - published0) if view is not None else 0
    finally:
        _close_viewer(viewer)
        system.close()
    return {'mode': mode, 'periods_per_s': periods / wall, 'cpu_us_per_period': cpu / periods * 1e6,
            'view_updates': published}


def interleaved(run, rounds):
    """``rounds`` rounds of every mode, the order rotated per round (off first, then second, ...):
    a slow first run of a round (the teardown of the run before) falls on every mode alike."""
    runs = []
    for k in range(rounds):
        for mode in MODES[k % len(MODES):] + MODES[:k % len(MODES)]:
            time.sleep(0.5)
            runs.append(run(mode))
            print('  ' + json.dumps({k: (round(v, 3) if isinstance(v, float) else v) for k, v in runs[-1].items()}),
                  flush=True)
    return runs


WORSE = {'miss_percent': 1, 'cpu_us_per_period': 1, 'sim_cpu_us_per_period': 1, 'periods_per_s': -1}     # the sign of a cost


def verdict(runs, keys):
    """Per mode and key: median, the difference to off's median, off's spread (max - min), and
    whether the view costs something measurable: its median worse than off's by more than off's
    own spread (a difference within the spread, or in the view's favour, is not a cost)."""
    out = {}
    for key in keys:
        off = [r[key] for r in runs if r['mode'] == 'off' and r[key] is not None]
        spread = float(max(off) - min(off)) if off else None
        for mode in MODES:
            values = [r[key] for r in runs if r['mode'] == mode and r[key] is not None]
            if not values:
                continue
            median = float(np.median(values))
            difference = median - float(np.median(off))
            out.setdefault(mode, {})[key] = {
                'median': median, 'values': values, 'difference_to_off': difference, 'off_spread': spread,
                'measurable_cost': bool(WORSE[key] * difference > spread) if mode != 'off' else None}
    return out


def attribution(runs):
    """Per view mode over its runs: periods lost near updates beyond chance, per update."""
    out = {}
    for mode in MODES[1:]:
        found = [r['losses_at_updates'] for r in runs if r['mode'] == mode and r['losses_at_updates']]
        if not found:
            continue
        lost = sum(f['lost_periods'] for f in found)
        near = sum(f['lost_near_updates'] for f in found)
        updates = sum(f['updates'] for f in found)
        chance = float(np.mean([f['share_of_time_near_updates'] for f in found]))
        out[mode] = {'lost_periods': lost, 'lost_near_updates': near, 'share_near_updates': near / lost if lost else None,
                     'share_of_time_near_updates': chance, 'updates': updates,
                     'lost_per_update_beyond_chance': (near - chance * lost) / updates if updates else None}
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--updates', type=int, default=200, help='timed updates per view (section 1)')
    parser.add_argument('--realtime-seconds', type=float, default=5.0, help='wall seconds per real-time run')
    parser.add_argument('--seconds', type=float, default=2.0, help='simulated seconds per lock-step run')
    parser.add_argument('--rounds', type=int, default=3, help='rounds of the interleaved modes')
    parser.add_argument('--output', default=None)
    args = parser.parse_args(argv)
    import rclpy
    import rclpy.logging
    from lwr_hybrid_control import resources
    context = rclpy.Context()
    rclpy.init(context=context)
    for name in ('controller', 'lwr_sim'):
        rclpy.logging.set_logger_level(name, rclpy.logging.LoggingSeverity.ERROR)
    started = time.monotonic()
    try:
        report = {'load_average': os.getloadavg(), 'cpus': os.cpu_count(),
                  'view_rate_hz': float(resources.load_node_parameters('sim.yaml', 'lwr_sim')['view_rate'])}
        print('1 update', flush=True)
        report['update'] = {mode: bench_update(context, args.updates, mode) for mode in MODES[1:]}
        print('2 realtime (1 kHz)', flush=True)
        realtime = interleaved(lambda mode: realtime_run(context, mode, args.realtime_seconds), args.rounds)
        print('2b realtime (1 kHz), simulator and controller in processes of their own', flush=True)
        procs = interleaved(lambda mode: realtime_procs_run(context, mode, args.realtime_seconds), args.rounds)
        report['realtime_procs'] = {'runs': procs,
                                    'verdict': verdict(procs, ('miss_percent', 'sim_cpu_us_per_period'))}
        print('3 lockstep', flush=True)
        lockstep = interleaved(lambda mode: lockstep_run(context, mode, args.seconds), args.rounds)
        report['realtime'] = {'runs': realtime, 'verdict': verdict(realtime, ('miss_percent', 'cpu_us_per_period')),
                              'losses_at_updates': attribution(realtime)}
        report['lockstep'] = {'runs': lockstep, 'verdict': verdict(lockstep, ('periods_per_s', 'cpu_us_per_period'))}
        report['load_average_end'] = os.getloadavg()
        report['wall_seconds'] = time.monotonic() - started
    finally:
        rclpy.shutdown(context=context)
    print(f"load average {report['load_average'][0]:.2f} -> {report['load_average_end'][0]:.2f} on "
          f"{report['cpus']} CPUs, {report['wall_seconds']:.0f} s")
    for mode, u in report['update'].items():
        print(f"1 update {mode:9s}: median {u['median_us']:.0f} us, p99 {u['p99_us']:.0f} us, max {u['max_us']:.0f} us "
              f"({u['updates']} updates; the viewer received {u['viewer_messages']} messages); at "
              f"{report['view_rate_hz']:g}/s {report['view_rate_hz'] * u['median_us'] * 1e-4:.2f} % of a second")
        print(f"  in {u['slices_per_update']} slices (the sample first): the longest of an update median "
              f"{u['largest_slice_median_us']:.0f} us, p99 {u['largest_slice_p99_us']:.0f} us; every slice p99 "
              f"{u['slice_p99_us']:.0f} us, max {u['slice_max_us']:.0f} us")
    off_rate = report['lockstep']['verdict']['off']['periods_per_s']['median']
    for mode, u in report['update'].items():      # what the update's time predicts
        share = report['view_rate_hz'] * u['median_us'] * 1e-6              # of a wall second
        u['expected'] = {'cpu_us_per_1ms_period': share * 1e3, 'lockstep_cpu_us_per_period': share * 1e6 / off_rate,
                         'lockstep_rate_loss_percent': 100.0 * share}
        print(f"  {mode}: {report['view_rate_hz']:g} updates/s x {u['median_us']:.0f} us predicts "
              f"{share * 1e3:.1f} us of CPU per 1 ms period in real time; in lock-step at {off_rate:.0f} periods/s "
              f"+{share * 1e6 / off_rate:.1f} us per period and -{100 * share:.1f} % of the rate")
    for section, keys in (('realtime', ('miss_percent', 'cpu_us_per_period')),
                          ('realtime_procs', ('miss_percent', 'sim_cpu_us_per_period')),
                          ('lockstep', ('periods_per_s', 'cpu_us_per_period'))):
        for mode, figures in report[section]['verdict'].items():
            text = []
            for key in keys:
                f = figures[key]
                text.append(f"{key} {f['median']:.3g} [{', '.join(f'{v:.3g}' for v in f['values'])}]"
                            + ('' if mode == 'off' else
                               f" ({f['difference_to_off']:+.3g} vs off's spread {f['off_spread']:.3g}: "
                               f"{'A MEASURABLE COST' if f['measurable_cost'] else 'no measurable cost'})"))
            print(f"{ {'realtime': '2', 'realtime_procs': '2b', 'lockstep': '3'}[section]} {section} {mode:9s}: "
                  + '; '.join(text))
    for mode, a in report['realtime']['losses_at_updates'].items():
        share = f"{100 * a['share_near_updates']:.0f} %" if a['share_near_updates'] is not None else '-'
        print(f"2 realtime {mode:9s}: of {a['lost_periods']} lost periods {a['lost_near_updates']} ({share}) ended "
              f"within {NEAR_UPDATE * 1e3:g} ms of one of its {a['updates']} updates, which cover "
              f"{100 * a['share_of_time_near_updates']:.1f} % of the time: "
              f"{a['lost_per_update_beyond_chance']:+.2f} periods lost per update beyond chance")
    if args.output:
        with open(args.output, 'w', encoding='utf-8') as stream:
            json.dump(report, stream, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
