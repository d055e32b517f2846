"""Benchmarks of the simulator (lwr_sim): physics cost, lock-step throughput, real-time pacing.

  physics      cost of LwrPhysics.step per 1 ms control period (median, p99), free and in contact
  lockstep     periods/s of the lock-stepped SimNode with a trivial echo controller over real
               topics, against a bare rclpy ping-pong of the same message types in the same
               process (ratio = how much of the round trip the simulator itself costs)
  realtime     achieved rate and period jitter (wall-clock intervals of joint_states at the
               controller) of the real-time mode over a few seconds
Each ROS measurement runs with SingleThreadedExecutor and rclpy.experimental.EventsExecutor.

    python benchmarks/bench_sim.py [--output bench_sim.json] [--duration 2.0] [--quick]
    python benchmarks/bench_sim.py --compare /tmp/base [--rounds 3]   # physics: this tree vs another
"""
import argparse
import json
import os
import platform
import time

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

import numpy as np  # noqa: E402


def _stats_us(samples, cpu_samples=None):
    """Wall-clock statistics (µs); with ``cpu_samples`` (thread CPU time, which excludes the time
    other processes hold the core) also their median / p99."""
    a = np.asarray(samples) * 1e6
    stats = {'median_us': float(np.median(a)), 'p99_us': float(np.percentile(a, 99)),
             'max_us': float(a.max()), 'n': int(a.size)}
    if cpu_samples is not None:
        c = np.asarray(cpu_samples) * 1e6
        stats.update({'cpu_median_us': float(np.median(c)), 'cpu_p99_us': float(np.percentile(c, 99))})
    return stats


def _time_calls(function, periods):
    """(wall s, thread CPU s) of ``periods`` calls of ``function``."""
    wall, cpu = np.empty(periods), np.empty(periods)
    for i in range(periods):
        t, c = time.perf_counter(), time.thread_time()
        function()
        wall[i], cpu[i] = time.perf_counter() - t, time.thread_time() - c
    return wall, cpu


def _stepper(p, tau):
    """One period as the node runs it: a command it has checked and clipped (``checked=True``,
    where LwrPhysics.step takes it; older versions validate it again)."""
    import inspect
    if 'checked' in inspect.signature(p.step).parameters:
        return lambda: p.step(tau, checked=True)
    return lambda: p.step(tau)


def bench_physics(periods):
    """LwrPhysics.step per control period: free (holding g(q0)), in contact (a 12 N press on the
    plate), as the node calls it (``free``, ``contact``) and with its own validation of the
    command (``contact_validated``)."""
    from lwr_sim.physics import LwrPhysics, SimConfig, BALL_RADIUS
    results = {}
    p = LwrPhysics()
    g = np.clip(p.gravity_torques(), -p.torque_limits, p.torque_limits)
    for _ in range(50):
        p.step(g)
    results['free'] = _stats_us(*_time_calls(_stepper(p, g), periods))
    tcp = p.tcp_pose()[0]
    p = LwrPhysics(SimConfig(surface_enabled=True,
                             surface_pose=[tcp[0], tcp[1], tcp[2] - BALL_RADIUS, 0, 0, 0]))
    tau = p.gravity_torques() + p.tcp_jacobian().T @ np.array([0, 0, -12.0, 0, 0, 0])
    tau = np.clip(tau, -p.torque_limits, p.torque_limits)
    for _ in range(200):
        p.step(tau)
    results['contact'] = _stats_us(*_time_calls(_stepper(p, tau), periods))
    results['contact_validated'] = _stats_us(*_time_calls(lambda: p.step(tau.copy()), periods))
    results['contacts_active'] = int(p.data.ncon)
    results['state_readout'] = _stats_us(*_time_calls(
        lambda: (p.sensor_wrench(), p.tau_J, p.theta, p.theta_dot, p.q, p.q_dot, p.tcp_pose()),
        periods))
    results['substeps'] = p.config.physics_substeps
    results['integrator'] = getattr(p.config, 'integrator', 'rk4')
    return results


def compare_physics(other, periods, rounds):
    """bench_physics of this tree and of the source tree ``other`` (e.g. ``git archive main`` of
    the commit before), each in its own process, interleaved ``rounds`` times (the machine's load
    drifts): per tree and case the median of the rounds' medians and p99s."""
    import subprocess
    import sys
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    trees = {'this': here, 'other': os.path.abspath(other)}
    runs = {name: [] for name in trees}
    code = ('import json, sys; sys.path.insert(0, sys.argv[1]); sys.path.insert(1, sys.argv[2]); '
            'import bench_sim; print(json.dumps(bench_sim.bench_physics(int(sys.argv[3]))))')
    for _ in range(rounds):
        for name, tree in trees.items():
            out = subprocess.run([sys.executable, '-c', code, tree, os.path.join(here, 'benchmarks'),
                                  str(periods)], capture_output=True, text=True, check=True, cwd=tree)
            runs[name].append(json.loads(out.stdout.strip().splitlines()[-1]))
    table = {}
    for name, results in runs.items():
        table[name] = {'tree': trees[name], 'integrator': results[0]['integrator'],
                       'substeps': results[0]['substeps']}
        for case in ('free', 'contact', 'contact_validated'):
            for stat in ('median_us', 'p99_us', 'cpu_median_us', 'cpu_p99_us'):
                table[name][f'{case}_{stat}'] = float(np.median([r[case][stat] for r in results]))
    for case in ('free', 'contact'):
        table[f'speed-up {case}'] = table['other'][f'{case}_cpu_median_us'] / table['this'][f'{case}_cpu_median_us']
    return table


def _executor(kind, context):
    from lwr_hybrid_control import spinning
    return spinning.make_executor(kind, context)


def _spin_for(executor, seconds, condition=None):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01)
        if condition is not None and condition():
            return True
    return condition is None or condition()


def bench_lockstep(context, kind, duration):
    import rclpy
    from std_msgs.msg import Float64MultiArray
    from sensor_msgs.msg import JointState
    from lwr_sim.sim_node import make_node

    sim = make_node(context=context, lockstep=True)
    g = sim.physics.gravity_torques(sim.physics.q0).tolist()
    echo = rclpy.create_node('bench_echo', context=context)
    pub = echo.create_publisher(Float64MultiArray, 'motor_torques', 10)
    out = Float64MultiArray()
    out.data = g

    def reply(_msg):
        pub.publish(out)
    echo.create_subscription(JointState, 'joint_states', reply, 10)
    executor = _executor(kind, context)
    executor.add_node(sim)
    executor.add_node(echo)
    _spin_for(executor, 5.0, lambda: sim.physics.steps > 50)          # discovery + warm-up
    start_steps, start = sim.physics.steps, time.perf_counter()
    _spin_for(executor, duration)
    rate = (sim.physics.steps - start_steps) / (time.perf_counter() - start)
    executor.shutdown()
    for node in (sim, echo):
        node.destroy_node()
    return rate


# Message sets of a bare ping-pong (no physics, no control law). The ping side plays the
# simulator: each period it publishes ``ping`` (Float64MultiArray in -> state out); the pong side
# plays the controller: it subscribes to ``pong_subscribes`` and, on every JointState, publishes
# the torque answer plus ``pong_extra``.
#   sim      what one lock-step period of lwr_sim sends (Clock, 2 JointState, WrenchStamped,
#            PoseStamped), answered by a bare echo: the limit for bench_lockstep's echo loop
#   minimal  the control loop's own messages: JointState + WrenchStamped out, Float64MultiArray back
#   full     every topic sim and controller exchange per period: the sim set out, the controller
#            subscribing to /clock (use_sim_time), joint_states and the wrench, answering torques
#            plus its 5 inspection topics (3 PoseStamped, 2 WrenchStamped)
PINGPONG_SETS = {
    'sim': {'ping': ('clock', 'js', 'wrench', 'link', 'pose'), 'pong_subscribes': ('js',),
            'pong_extra': ()},
    'minimal': {'ping': ('js', 'wrench'), 'pong_subscribes': ('js', 'wrench'), 'pong_extra': ()},
    'full': {'ping': ('clock', 'js', 'wrench', 'link', 'pose'),
             'pong_subscribes': ('clock', 'js', 'wrench'),
             'pong_extra': ('pose', 'pose', 'pose', 'wrench', 'wrench')},
}


def _pingpong_topics():
    from geometry_msgs.msg import PoseStamped, WrenchStamped
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    return {'clock': (Clock, '/bench_clock'), 'js': (JointState, 'bench_joint_states'),
            'link': (JointState, 'bench_link_state'), 'wrench': (WrenchStamped, 'bench_wrench'),
            'pose': (PoseStamped, 'bench_pose')}


class PingSide:
    """The simulator's half of a bare ping-pong: publishes the state set, counts the answers.

    ``count`` = state sets sent; ``publishers['js']`` tells when the pong side is matched.
    ``reply=False``: an answer is only read (as the real-time simulator stores its command), the
    next set is sent by somebody else (bench_all's PacedPing, 1 kHz)."""

    def __init__(self, context, message_set='sim', node_name='bench_ping', reply=True):
        import rclpy
        from std_msgs.msg import Float64MultiArray
        from sensor_msgs.msg import JointState
        topics = _pingpong_topics()
        self.node = rclpy.create_node(node_name, context=context)
        self.names = PINGPONG_SETS[message_set]['ping']
        self.publishers = {name: self.node.create_publisher(topics[name][0], topics[name][1], 10)
                           for name in dict.fromkeys(self.names)}
        self.messages = {name: topics[name][0]() for name in self.publishers}
        for name, msg in self.messages.items():
            if isinstance(msg, JointState):
                msg.name = [f'lwr_joint_{i}' for i in range(1, 8)]
        self.count = 0
        self.values = np.linspace(0.1, 0.7, 7)
        self.answers = 0
        self.node.create_subscription(Float64MultiArray, 'bench_torques',
                                      self._on_answer if reply else self._on_answer_only, 10)
        self._kick = None

    def _on_answer(self, msg):
        self._on_answer_only(msg)
        self.send()

    def _on_answer_only(self, msg):
        np.array(msg.data)
        self.answers += 1

    def send(self):
        self.count += 1
        values = self.values
        for name in self.names:
            msg = self.messages[name]
            if name in ('js', 'link'):
                msg.position = values.tolist()
                msg.velocity = values.tolist()
                if name == 'js':
                    msg.effort = values.tolist()
            self.publishers[name].publish(msg)

    def matched(self, answer_publisher_matched=True):
        return self.publishers['js'].get_subscription_count() > 0 and answer_publisher_matched

    def start(self):
        """A 0.1 s kick timer, like the simulator's re-publish timer (starts the exchange)."""
        self._kick = self.node.create_timer(0.1, self.send)

    def stop(self):
        if self._kick is not None:
            self._kick.cancel()


class PongSide:
    """The controller's half: on each JointState publishes the torques (+ the set's extras)."""

    def __init__(self, context, message_set='sim', node_name='bench_pong'):
        import rclpy
        from std_msgs.msg import Float64MultiArray
        topics = _pingpong_topics()
        spec = PINGPONG_SETS[message_set]
        self.node = rclpy.create_node(node_name, context=context)
        self.answer_pub = self.node.create_publisher(Float64MultiArray, 'bench_torques', 10)
        self.answer = Float64MultiArray()
        self.answer.data = np.linspace(0.1, 0.7, 7).tolist()
        self.extra = [(self.node.create_publisher(topics[name][0], f'bench_pong_{name}_{i}', 10),
                       topics[name][0]()) for i, name in enumerate(spec['pong_extra'])]
        for name in spec['pong_subscribes']:
            msg_type, topic = topics[name]
            callback = self._on_state if name == 'js' else (lambda m: None)
            self.node.create_subscription(msg_type, topic, callback, 10)

    def _on_state(self, _msg):
        self.answer_pub.publish(self.answer)
        for publisher, msg in self.extra:
            publisher.publish(msg)


def run_pingpong(executor, ping, duration, ready=None, stats=None, cpu_clock=time.process_time):
    """Spin ``executor`` (which serves ``ping``) for ``duration`` s of exchange; -> round trips/s.

    ``ready``: condition for the other side being matched (default: ping's own publishers).
    ``stats``: a dict to receive ``cpu_us_per_round_trip`` measured with ``cpu_clock`` (default
    this process's CPU time) over the same window."""
    ready = ready or ping.matched
    if not _spin_for(executor, 10.0, ready):
        raise RuntimeError('ping-pong: the pong side was not discovered within 10 s')
    ping.start()
    if not _spin_for(executor, 5.0, lambda: ping.count > 50):
        raise RuntimeError('ping-pong: no exchange within 5 s')
    start_count, start, cpu = ping.count, time.perf_counter(), cpu_clock()
    _spin_for(executor, duration)
    round_trips = ping.count - start_count
    rate = round_trips / (time.perf_counter() - start)
    if stats is not None:
        stats['cpu_us_per_round_trip'] = (cpu_clock() - cpu) / max(1, round_trips) * 1e6
    ping.stop()
    return rate


def bench_pingpong(context, kind, duration, message_set='sim', stats=None):
    """Bare ping-pong, both sides in this process, one executor: round trips per second.

    Default set ``sim``: the same messages as one lock-step period (Clock, 2 JointState,
    WrenchStamped, PoseStamped out; Float64MultiArray back), no physics."""
    ping = PingSide(context, message_set)
    pong = PongSide(context, message_set)
    executor = _executor(kind, context)
    executor.add_node(ping.node)
    executor.add_node(pong.node)
    try:
        return run_pingpong(executor, ping, duration,
                            lambda: ping.matched(pong.answer_pub.get_subscription_count() > 0), stats)
    finally:
        executor.shutdown()
        ping.node.destroy_node()
        pong.node.destroy_node()


def bench_realtime(context, kind, duration):
    import rclpy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64, Float64MultiArray
    from lwr_sim.sim_node import make_node

    sim = make_node(context=context, lockstep=False)
    g = sim.physics.gravity_torques(sim.physics.q0).tolist()
    ctrl = rclpy.create_node('bench_rt_controller', context=context)
    pub = ctrl.create_publisher(Float64MultiArray, 'motor_torques', 10)
    out = Float64MultiArray()
    out.data = g
    arrivals = []
    reported = []

    def on_state(_msg):
        arrivals.append(time.perf_counter())
        pub.publish(out)
    ctrl.create_subscription(JointState, 'joint_states', on_state, 10)
    ctrl.create_subscription(Float64, 'lwr_sim/real_time_factor', lambda m: reported.append(m.data), 10)
    executor = _executor(kind, context)
    executor.add_node(sim)
    executor.add_node(ctrl)
    _spin_for(executor, 5.0, lambda: not sim.physics.brakes_engaged and len(arrivals) > 200)
    arrivals.clear()
    reported.clear()
    start_steps, start = sim.physics.steps, time.perf_counter()
    _spin_for(executor, duration)
    wall = time.perf_counter() - start
    steps = sim.physics.steps - start_steps
    intervals = np.diff(arrivals)
    executor.shutdown()
    brakes = sim.physics.brakes_engaged
    for node in (sim, ctrl):
        node.destroy_node()
    return {
        'achieved_rate_hz': steps / wall,
        'real_time_factor': steps * 1e-3 / wall,
        'reported_real_time_factor': [round(v, 3) for v in reported],
        'interval_mean_ms': float(intervals.mean() * 1e3),
        'interval_std_ms': float(intervals.std() * 1e3),
        'interval_p99_ms': float(np.percentile(intervals, 99) * 1e3),
        'interval_max_ms': float(intervals.max() * 1e3),
        'brakes_engaged_at_end': bool(brakes),
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--output', default='bench_sim.json', help='JSON result file')
    parser.add_argument('--duration', type=float, default=2.0, help='s per ROS measurement')
    parser.add_argument('--periods', type=int, default=3000, help='physics periods timed')
    parser.add_argument('--executors', default='single,events',
                        help='comma list of: single, events')
    parser.add_argument('--compare', metavar='TREE', default=None,
                        help='physics only: this tree against the source tree TREE (e.g. '
                             '"git archive main | tar -x -C /tmp/base"), interleaved --rounds times')
    parser.add_argument('--rounds', type=int, default=3, help='rounds of --compare')
    args = parser.parse_args()
    if args.compare:
        table = compare_physics(args.compare, args.periods, args.rounds)
        print(f"\nLwrPhysics.step per 1 ms period, thread CPU (wall) us, median of {args.rounds} rounds:")
        print(f"  {'tree':<8}{'integrator':>16}{'free median':>14}{'free p99':>11}{'contact median':>17}"
              f"{'contact p99':>13}")
        for name in ('other', 'this'):
            r = table[name]
            print(f"  {name:<8}{r['integrator'] + ' x' + str(r['substeps']):>16}"
                  f"{r['free_cpu_median_us']:>8.1f} ({r['free_median_us']:.0f}){r['free_cpu_p99_us']:>11.1f}"
                  f"{r['contact_cpu_median_us']:>11.1f} ({r['contact_median_us']:.0f}){r['contact_cpu_p99_us']:>13.1f}")
        print(f"  speed-up: free {table['speed-up free']:.2f}x, contact {table['speed-up contact']:.2f}x")
        with open(args.output, 'w', encoding='utf-8') as stream:
            json.dump(table, stream, indent=2)
        print(f'written {args.output}')
        return

    import rclpy
    os.environ.setdefault('ROS_DOMAIN_ID', str(np.random.randint(1, 100)))
    result = {'machine': platform.platform(), 'cpus': os.cpu_count(),
              'python': platform.python_version()}
    result['physics'] = bench_physics(args.periods)
    result['lockstep'] = {}
    result['realtime'] = {}
    for kind in args.executors.split(','):
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
        try:
            sim_rate = bench_lockstep(context, kind, args.duration)
            bare_rate = bench_pingpong(context, kind, args.duration)
            result['lockstep'][kind] = {'sim_periods_per_s': sim_rate,
                                        'bare_pingpong_per_s': bare_rate,
                                        'ratio_sim_to_bare': sim_rate / bare_rate,
                                        'real_time_factor': sim_rate * 1e-3}
            result['realtime'][kind] = bench_realtime(context, kind, args.duration)
        finally:
            rclpy.shutdown(context=context)

    phys = result['physics']
    print(f"\nphysics per 1 ms control period ({phys['integrator']}, {phys['substeps']} sub-steps):")
    print(f"  {'case':<14}{'median us':>12}{'p99 us':>12}{'max us':>12}")
    for case in ('free', 'contact', 'state_readout'):
        s = phys[case]
        print(f"  {case:<14}{s['median_us']:>12.1f}{s['p99_us']:>12.1f}{s['max_us']:>12.1f}")
    print('\nlock-step throughput (echo controller, same process):')
    print(f"  {'executor':<10}{'sim /s':>10}{'bare /s':>10}{'ratio':>8}{'RTF':>7}")
    for kind, r in result['lockstep'].items():
        print(f"  {kind:<10}{r['sim_periods_per_s']:>10.0f}{r['bare_pingpong_per_s']:>10.0f}"
              f"{r['ratio_sim_to_bare']:>8.2f}{r['real_time_factor']:>7.2f}")
    print('\nreal-time mode (1 kHz requested):')
    print(f"  {'executor':<10}{'rate Hz':>9}{'RTF':>7}{'mean ms':>9}{'std ms':>8}{'p99 ms':>8}"
          f"{'max ms':>8}")
    for kind, r in result['realtime'].items():
        print(f"  {kind:<10}{r['achieved_rate_hz']:>9.0f}{r['real_time_factor']:>7.3f}"
              f"{r['interval_mean_ms']:>9.3f}{r['interval_std_ms']:>8.3f}"
              f"{r['interval_p99_ms']:>8.3f}{r['interval_max_ms']:>8.2f}")
    best = max(result['lockstep'], key=lambda k: result['lockstep'][k]['sim_periods_per_s'])
    result['best_lockstep_executor'] = best
    print(f'\nbest lock-step executor: {best}')
    with open(args.output, 'w', encoding='utf-8') as stream:
        json.dump(result, stream, indent=2)
    print(f'written {args.output}')


if __name__ == '__main__':
    main()
