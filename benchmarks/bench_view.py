"""What the live view (lwr_hybrid_control.live_view, issue 15) costs the 1 kHz loop.

    PYTHONPATH=. python benchmarks/bench_view.py [--updates 400] [--seconds 4] [--rounds 2]
        [--output bench_view.json]

1 update     one view update (scene sampled from the simulator and the controller core, messages
             written, handed to the Foxglove server), with a WebSocket client subscribed to every
             channel: median / p99 / max wall time, and the recording's share (the same messages
             at 100 Hz of simulated time in the experiment runner)
2 lockstep   the in-process lock-step system (lwr_sim + controller, harness.System) with and
             without the live view at its default rate (and a client subscribed, in a process of
             its own), rounds interleaved: control periods per wall second, and the CPU time of
             this process per period
3 budget     the view's share of a real-time second: view_rate x the median update, against
             1 s of 1 kHz periods

Figures depend on the machine's load (printed with them). Set ROS_DOMAIN_ID to a domain of your own.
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


def _system(context, foxglove):
    from lwr_hybrid_control import experiment, spatial
    from lwr_hybrid_control.harness import System
    rpy = spatial.matrix_to_rpy(spatial.quaternion_to_matrix(experiment.ORIENTATION_PRESS))
    sim = {'initial_tcp_pose': list(experiment.START) + [float(v) for v in rpy], 'surface_enabled': True,
           'surface_pose': [-0.31, 0.0, 0.66, 0.0, 0.0, 0.0], 'surface_friction': 0.0}
    if foxglove:
        sim.update(foxglove=True, foxglove_port=0)
    system = System(context, sim=sim, controller={'selection_vector': [0, 0, 1, 0, 0, 0]})
    if foxglove:
        system.sim.views.controller = system.controller._core
    system.publish_goal_wrench([0.0, 0.0, 10.0, 0.0, 0.0, 0.0])
    return system


def bench_update(context, updates):
    system = _system(context, True)
    client = _client_process(system.sim.live_view.url)
    counts = {}
    try:
        system.run_until(2.5)                       # pressing on the plate: every marker drawn
        time.sleep(1.0)                             # the client has subscribed
        view = system.sim.live_view
        times = []
        for _ in range(updates):
            system.run_until(system.sim_time + 0.01)
            start = time.perf_counter()
            view.publish()
            times.append(time.perf_counter() - start)
        time.sleep(0.5)
    finally:
        output, _ = client.communicate('', timeout=30)
        counts = json.loads(output.strip().splitlines()[-1]) if output.strip() else {}
        system.close()
    times = np.array(times) * 1e6
    return {'updates': updates, 'median_us': float(np.median(times)), 'p99_us': float(np.percentile(times, 99)),
            'max_us': float(times.max()), 'client_messages': counts.get('messages', 0),
            'client_bytes': counts.get('bytes', 0)}


def bench_lockstep(context, seconds, rounds):
    results = {'without': [], 'with': []}
    for _ in range(rounds):
        for key in ('without', 'with'):
            system = _system(context, key == 'with')
            client = _client_process(system.sim.live_view.url) if key == 'with' else None
            time.sleep(1.5 if client else 0.0)
            try:
                system.run_until(0.2)
                start, cpu, steps = time.perf_counter(), time.process_time(), system.sim.physics.steps
                system.run_until(0.2 + seconds)
                wall, cpu = time.perf_counter() - start, time.process_time() - cpu
                periods = system.sim.physics.steps - steps
                published = system.sim.live_view.published if system.sim.live_view else 0
            finally:
                if client is not None:
                    client.communicate('', timeout=30)
                system.close()
            results[key].append({'periods_per_s': periods / wall, 'cpu_us_per_period': cpu / periods * 1e6,
                                 'view_updates': published})
    summary = {}
    for key, runs in results.items():
        summary[key] = {'periods_per_s': float(np.median([r['periods_per_s'] for r in runs])),
                        'cpu_us_per_period': float(np.median([r['cpu_us_per_period'] for r in runs])),
                        'view_updates': [r['view_updates'] for r in runs]}
    summary['rounds'] = results
    return summary


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--updates', type=int, default=400)
    parser.add_argument('--seconds', type=float, default=4.0, help='simulated seconds per lock-step run')
    parser.add_argument('--rounds', type=int, default=2)
    parser.add_argument('--output', default=None)
    args = parser.parse_args(argv)
    import rclpy
    import rclpy.logging
    from lwr_hybrid_control import resources
    context = rclpy.Context()
    rclpy.init(context=context)
    rclpy.logging.set_logger_level('controller', rclpy.logging.LoggingSeverity.WARN)
    rclpy.logging.set_logger_level('lwr_sim', rclpy.logging.LoggingSeverity.WARN)
    try:
        report = {'load_average': os.getloadavg(), 'cpus': os.cpu_count()}
        report['update'] = bench_update(context, args.updates)
        report['lockstep'] = bench_lockstep(context, args.seconds, args.rounds)
        rate = float(resources.load_node_parameters('sim.yaml', 'lwr_sim')['view_rate'])
        report['budget'] = {'view_rate_hz': rate,
                            'view_share_of_a_second': rate * report['update']['median_us'] * 1e-6}
        report['load_average_end'] = os.getloadavg()
    finally:
        rclpy.shutdown(context=context)
    u, ls, b = report['update'], report['lockstep'], report['budget']
    print(f"load average {report['load_average'][0]:.2f} -> {report['load_average_end'][0]:.2f} on {report['cpus']} CPUs")
    print(f"1 update: median {u['median_us']:.0f} us, p99 {u['p99_us']:.0f} us, max {u['max_us']:.0f} us "
          f"({u['updates']} updates; the client received {u['client_messages']} messages, {u['client_bytes']} bytes)")
    print(f"2 lockstep: without the view {ls['without']['periods_per_s']:.0f} periods/s "
          f"({ls['without']['cpu_us_per_period']:.0f} us CPU/period), with it {ls['with']['periods_per_s']:.0f} "
          f"periods/s ({ls['with']['cpu_us_per_period']:.0f} us CPU/period; view updates {ls['with']['view_updates']})")
    print(f"3 budget: {b['view_rate_hz']:g} updates/s x {u['median_us']:.0f} us = "
          f"{100 * b['view_share_of_a_second']:.2f} % of a second of the simulator's thread")
    if args.output:
        with open(args.output, 'w', encoding='utf-8') as stream:
            json.dump(report, stream, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
