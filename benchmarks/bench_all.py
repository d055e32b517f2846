"""Every performance figure of issue 6 in one run, printed as a table and written as JSON.

  1 messaging    bare rclpy ping-pong, no physics, no control law, EventsExecutor, in the layout
                 of the control loop: set ``minimal`` = the loop's own messages (JointState +
                 WrenchStamped out, Float64MultiArray back; the goal's reference) and set ``full``
                 = every topic simulator and controller exchange per period (bench_sim.PINGPONG_SETS)
  2 lockstep     the real lwr_sim + controller nodes, simulator in lock-step: control periods per
                 wall second, and the ratio to (1) of the same layout (goal >= 0.7); (1) and (2)
                 run interleaved, --rounds times, medians reported, with the CPU time per period
                 of all processes involved (less sensitive to other load than the rates)
  3 realtime     lwr_sim paced at 1 kHz with the real controller for --realtime-seconds: achieved
                 rate, period jitter, deadline misses (defined in the JSON, ``definitions``)
  4 compute      one control period's computation alone: HybridController.step
                 (bench_controller) and LwrPhysics.step (bench_sim), median / p99
  5 breakdown    where the time of one lock-step period goes (every callback, publish and core
                 call timed in place) and what-if rates with per-period work added
                 from outside (instance attributes replaced; the node code is not changed)
  6 profile      cProfile of the in-process lock-step loop, py-spy of the simulator and
                 controller processes in real time (if py-spy is installed)
  7 floor        what this machine allows at 1 kHz without our computation, measured like (3)
                 for --realtime-seconds per layout: (a) a bare ping-pong with the loop's messages
                 paced by a 1 ms timer with lwr_sim's own schedule (lwr_sim.pacing) and stamped
                 per period, observed by a third subscriber; (b) the real nodes in real time with
                 the computation taken out: LwrPhysics.step only counts the period, and
                 HybridController.step returns its first torques again (class attributes replaced
                 in this process or in the node processes, --role; the node code is not changed)

  8 experiments  every experiment of the runner (transitions, insertion, invariance too) with its
                 recording, as ``python -m lwr_hybrid_control.experiment`` runs it: simulated time
                 against the wall time of set-up, loop, recording.mcap, plot (bench_experiments.py);
                 --experiments NAMES, --experiments-short, --animation (off: no GIF rendered)
  9 paired       (3) against the 0-compute row of (7) under the same conditions: --paired-chunks
                 runs of --realtime-seconds / chunks each, in process, alternating real and
                 0-compute (ABBA order), each in a new System; the misses of each kind pooled
                 over its chunks and their ratio (a VM's slow spell of tens of seconds falls on
                 both kinds instead of on one of two separate 60 s runs)

Every section also records the machine probe (machine_probe: a fixed pure-Python and numpy
workload, ms, best of 3) before and after it: a VM whose vCPU runs at half speed for a while
shows there, beside the figures it slowed down (``probe_ms`` in the JSON).

Layouts: ``inproc`` = all nodes in one process, one rclpy EventsExecutor (lwr_hybrid_control.harness
.System, as bringup/experiment run them); ``procs`` = ``python -m lwr_sim.sim_node`` and ``python -m
lwr_hybrid_control.controller_node`` as subprocesses (as the launch file runs them), measured from
this process over ROS topics, stopped with SIGINT (exit codes and times are reported).

    python benchmarks/bench_all.py [--output bench_all.json] [--realtime-seconds 60]
        [--layouts inproc,procs] [--sections messaging,lockstep,realtime,compute,breakdown,profile,floor,
                                  experiments]

Two commits side by side on this machine, interleaved, in one table: benchmarks/compare.py.

What-if of the simulator's catch-up (real time): --sim-max-catch-up N replaces
sim_node._MAX_CATCH_UP (periods simulated per timer tick when behind, 1) in both layouts.

DDS stays local (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST unless set); set ROS_DOMAIN_ID to a
domain of your own: a second simulator on the domain is detected (/clock publishers, clock going
back) and reported as ``domain_check``. Figures depend on the machine's load: the load average and
the CPU other processes used ('others %') are recorded next to every section.
"""
import argparse
import collections
import contextlib
import json
import os
import platform
import signal
import struct
import subprocess
import sys
import tempfile
import time

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
# The tree measured: this checkout, or the one benchmarks/compare.py extracted (LWR_BENCH_TREE), first
# on sys.path (an editable install elsewhere would otherwise be imported); its own benchmark helpers
# (bench_sim, bench_controller: they call its API) where it has them, else this checkout's.
ROOT = os.path.abspath(os.environ.get('LWR_BENCH_TREE') or os.path.dirname(HERE))
HELPERS = (os.path.join(ROOT, 'benchmarks')
           if os.path.isfile(os.path.join(ROOT, 'benchmarks', 'bench_sim.py')) else HERE)
for _path in (HELPERS, ROOT):
    if _path in sys.path:
        sys.path.remove(_path)
    sys.path.insert(0, _path)

PERIOD = 1e-3               # s, the control period of the real-time mode
LATE = 1e-3                 # s, a period whose state is later than this is a deadline miss
BASELINE_SAMPLES = 200      # periods (0.2 s) of the forward window of the schedule's lower envelope
WINDOW = 10.0               # s, windows of the per-window miss counts

DEFINITIONS = {
    'schedule': 'period k (state stamped k * 1 ms of simulated time) is due at wall time W(k) + '
                'k * 1 ms, W(k) = the lower envelope of (arrival wall time - stamp): the minimum '
                'over periods k .. k+199 (0.2 s ahead). lwr_sim never runs a period before it is '
                'due, so the fastest delivery nearby marks the due time; the forward window follows '
                'the slow phase wander of its 1 ms timer and re-bases after a skip-ahead',
    'lateness': 'arrival wall time of period k (its joint_states message at the observer; in-process '
                "'direct': the return of LwrPhysics.step) minus its due time",
    'late_period': 'lateness > 1 ms: the state of period k appeared after period k+1 had begun '
                   '(late_one_tick: 1-2 ms, i.e. executed one timer tick late; late_more: > 2 ms)',
    'dropped_periods': 'wall-clock periods never simulated: (wall span - simulated span) / 1 ms over '
                       'the run (lwr_sim skips ahead when a tick finds more periods due than '
                       'sim_node._MAX_CATCH_UP, 1, lwr_sim.pacing; simulated time then lags wall '
                       'time for good)',
    'deadline_miss': 'a late period or a dropped period',
    'miss_fraction': 'deadline misses / wall-clock periods of the run ((wall span / 1 ms) + 1)',
    'period_interval': 'wall time between the arrivals of consecutive periods (1 ms ideally); '
                       'jitter = |interval - 1 ms|',
    'achieved_rate_hz': 'simulated periods / wall time over the measurement',
    'answers_per_period': 'motor_torques messages the simulator received per simulated period',
    'ratio_to_messaging': 'lock-step periods/s divided by the bare ping-pong round trips/s of the '
                          "same layout with the 'minimal' message set (goal >= 0.7)",
    'compute_ceiling_per_s': '1 / (ping-pong round trip + controller step median + physics step '
                             'median): the lock-step rate if the nodes added nothing to messaging '
                             'and computation',
    'probe_ms': 'machine_probe(): ms of a fixed workload (a pure-Python loop and small numpy '
                'products, the kind of work of a control period), best of 3; the same code on the '
                'same machine, so a larger figure means a slower machine at that moment',
    'paired': 'real time (3) and the 0-compute floor (7) in alternating chunks (ABBA), pooled: '
              'misses of all chunks of a kind / their wall-clock periods',
}


def machine_probe(repeats=3):
    """ms of a fixed workload, best of ``repeats`` (DEFINITIONS['probe_ms'])."""
    a, b = np.ones((6, 7)), np.ones(7)
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        total = 0.0
        for i in range(100_000):
            total += i * 0.5
        for _ in range(5_000):
            a.dot(b)
        best = min(best, time.perf_counter() - start)
    return 1e3 * best


# ----------------------------------------------------------------------------- machine, load
def machine_info():
    model = None
    try:
        with open('/proc/cpuinfo', encoding='utf-8') as stream:
            for line in stream:
                if line.startswith('model name'):
                    model = line.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    info = {'cpu_model': model, 'nproc': os.cpu_count(),
            'usable_cpus': len(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else None,
            'platform': platform.platform(), 'python': platform.python_version(),
            'rmw': os.environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp (default)'),
            'ros_domain_id': os.environ.get('ROS_DOMAIN_ID'),
            'discovery_range': os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE')}
    info['modules'] = imported_modules()
    with contextlib.suppress(OSError, subprocess.SubprocessError):
        info['git_head'] = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], cwd=ROOT,
                                          capture_output=True, text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(['git', 'status', '--porcelain'], cwd=ROOT, capture_output=True,
                               text=True, timeout=10).stdout.split('\n')
        info['git_uncommitted'] = [line[3:] for line in dirty if line.strip()]
    return info


def imported_modules():
    """Where the measured packages were imported from (the tree measured, ROOT, first on sys.path)."""
    import lwr_hybrid_control
    import lwr_sim
    return {'lwr_hybrid_control': lwr_hybrid_control.__file__, 'lwr_sim': lwr_sim.__file__,
            'benchmark_helpers': HELPERS}


def load_average():
    return [round(v, 2) for v in os.getloadavg()]


def rss_mb(pid='self'):
    """Resident set size of a process, MB (VmRSS of /proc/<pid>/status); None if gone."""
    try:
        with open(f'/proc/{pid}/status', encoding='utf-8') as stream:
            for line in stream:
                if line.startswith('VmRSS:'):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def _other_processes_cpu(exclude):
    """{pid: CPU seconds (utime + stime)} of every process but ``exclude``. Per process the
    kernel's precise run time, not /proc/stat's per-tick samples: a 1 kHz loop that sleeps in
    step with the scheduler tick is seen idle at every tick and the machine-wide figure misses
    it (read here: 2 % busy beside 59 % used by the benchmark)."""
    out = {}
    for name in os.listdir('/proc'):
        if name.isdigit() and int(name) not in exclude:
            cpu = _proc_cpu_seconds(name)
            if cpu is not None:                 # (gone meanwhile)
                out[int(name)] = cpu
    return out


class CpuMeter:
    """CPU use over an interval: ours (this process and ``pids``) and everybody else's (the
    other engineers' load on the shared cores), in % of one core."""

    def __init__(self, pids=()):
        self.pids = list(pids)
        self.start()

    def _ours(self):
        total = time.process_time()
        for pid in self.pids:
            cpu = _proc_cpu_seconds(pid)
            total += cpu or 0.0
        return total

    def _exclude(self):
        return {os.getpid(), *[int(p) for p in self.pids]}

    def start(self):
        self._t0, self._ours0 = time.monotonic(), self._ours()
        self._others0 = _other_processes_cpu(self._exclude())

    def result(self):
        wall = time.monotonic() - self._t0
        others1 = _other_processes_cpu(self._exclude())
        # processes that ended in between are not counted; new ones from their start
        others = sum(v - self._others0.get(pid, 0.0) for pid, v in others1.items())
        ours = (self._ours() - self._ours0) / wall * 100.0 if wall > 0 else None
        others = others / wall * 100.0 if wall > 0 else None
        return {'machine_busy_percent_of_one_core': round(ours + others, 1) if ours is not None else None,
                'ours_percent_of_one_core': round(ours, 1) if ours is not None else None,
                'others_percent_of_one_core': round(others, 1) if others is not None else None,
                'cores': os.cpu_count() or 1}


def _proc_cpu_seconds(pid):
    try:
        with open(f'/proc/{pid}/stat', encoding='utf-8') as stream:
            fields = stream.read().rsplit(')', 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
    except (OSError, IndexError, ValueError):
        return None


def _percentiles_ms(values):
    a = np.asarray(values, dtype=float)
    if a.size == 0:
        return {'p50_ms': None, 'p99_ms': None, 'max_ms': None}
    return {'p50_ms': float(np.median(a) * 1e3), 'p99_ms': float(np.percentile(a, 99) * 1e3),
            'max_ms': float(a.max() * 1e3)}


# ----------------------------------------------------------------------------- subprocesses
def ros_env():
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env['PYTHONUNBUFFERED'] = '1'
    paths = [ROOT, HELPERS] + ([env['PYTHONPATH']] if env.get('PYTHONPATH') else [])
    env['PYTHONPATH'] = os.pathsep.join(paths)
    return env


def ros_args(parameters):
    """``--ros-args -p name:=value ...`` of a dict (lists and bools in ROS/YAML syntax)."""
    args = ['--ros-args']
    for name, value in (parameters or {}).items():
        if isinstance(value, bool):
            text = 'true' if value else 'false'
        elif isinstance(value, (list, tuple)):
            text = '[' + ','.join(repr(v) if isinstance(v, float) else str(v) for v in value) + ']'
        else:
            text = str(value)
        args += ['-p', f'{name}:={text}']
    return args


class Proc:
    """A node in its own process; output to a log file; stopped with SIGINT."""

    def __init__(self, name, argv):
        self.name = name
        self.log = tempfile.NamedTemporaryFile('w+', prefix=f'bench_{name}_', suffix='.log',
                                               delete=False)
        self.popen = subprocess.Popen(argv, stdout=self.log, stderr=subprocess.STDOUT,
                                      stdin=subprocess.DEVNULL, env=ros_env(), cwd=ROOT)
        self.pid = self.popen.pid
        self.result = None

    def alive(self):
        return self.popen.poll() is None

    def log_tail(self, lines=15):
        self.log.flush()
        with open(self.log.name, encoding='utf-8', errors='replace') as stream:
            return ''.join(stream.readlines()[-lines:])

    def stop(self, timeout=10.0):
        """SIGINT, then wait; SIGTERM/SIGKILL only if it does not exit (reported as forced)."""
        if self.result is not None:
            return self.result
        start = time.monotonic()
        forced = None
        if self.alive():
            self.popen.send_signal(signal.SIGINT)
            try:
                self.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                forced = 'SIGTERM'
                self.popen.terminate()
                try:
                    self.popen.wait(5.0)
                except subprocess.TimeoutExpired:
                    forced = 'SIGKILL'
                    self.popen.kill()
                    self.popen.wait()
        self.result = {'exit_code': self.popen.returncode,
                       'seconds_to_exit_after_sigint': round(time.monotonic() - start, 3),
                       'forced': forced}
        self.log.flush()
        if forced or self.popen.returncode not in (0, -signal.SIGINT, 130):
            self.result['log'] = self.log.name          # kept for the post-mortem
        else:
            with contextlib.suppress(OSError):
                os.unlink(self.log.name)
        return self.result


def start_sim(parameters, max_catch_up=None, zero=False):
    """``python -m lwr_sim.sim_node``; with ``max_catch_up`` or ``zero`` the same main with
    sim_node._MAX_CATCH_UP replaced or the physics taken out (what-ifs, this file's --role sim)."""
    if max_catch_up is None and not zero:
        argv = [sys.executable, '-m', 'lwr_sim.sim_node']
    else:
        argv = [sys.executable, os.path.abspath(__file__), '--role', 'sim']
        if max_catch_up is not None:
            argv += ['--max-catch-up', str(int(max_catch_up))]
        if zero:
            argv += ['--zero-compute']
    return Proc('lwr_sim', argv + ros_args(parameters))


@contextlib.contextmanager
def sim_max_catch_up(value):
    """In-process what-if: lwr_sim's catch-up limit (periods per timer tick) replaced."""
    import lwr_sim.sim_node as sim_node
    saved = sim_node._MAX_CATCH_UP
    if value is not None:
        sim_node._MAX_CATCH_UP = int(value)
    try:
        yield
    finally:
        sim_node._MAX_CATCH_UP = saved


def start_controller(parameters=None, zero=False):
    """``python -m lwr_hybrid_control.controller_node`` (its main spins an EventsExecutor); with
    ``zero`` the same main with the control law taken out (this file's --role controller)."""
    values = {'use_sim_time': True}
    values.update(parameters or {})
    argv = ([sys.executable, os.path.abspath(__file__), '--role', 'controller', '--zero-compute']
            if zero else [sys.executable, '-m', 'lwr_hybrid_control.controller_node'])
    return Proc('controller', argv + ros_args(values))


def start_trajectory(parameters=None):
    values = {'use_sim_time': True}
    values.update(parameters or {})
    return Proc('trajectory', [sys.executable, '-m', 'lwr_hybrid_control.trajectory_node']
                + ros_args(values))


@contextlib.contextmanager
def ros_context():
    import rclpy
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    try:
        yield context
    finally:
        with contextlib.suppress(Exception):
            rclpy.shutdown(context=context)


def events_executor(context):
    from lwr_hybrid_control import spinning
    return spinning.make_executor('events', context)


def spin_for(executor, seconds, condition=None, step=0.01):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=step)
        if condition is not None and condition():
            return True
    return condition is None or bool(condition())


# ----------------------------------------------------------------------------- observers
class ClockMonitor:
    """Arrival wall time (perf_counter) and stamp of every joint_states message (one per simulated
    period; /clock is decimated by the simulator's clock_period), into preallocated
    (touched) arrays: recording allocates nothing per message. Also the simulator's
    real_time_factor reports, optionally counts motor_torques and watches /rosout for the
    simulator's brake and skip-ahead warnings."""

    def __init__(self, node, capacity, count_torques=False, watch_rosout=False, clock=True,
                 topic='/joint_states'):
        from rclpy.qos import QoSProfile
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64, Float64MultiArray
        self.wall = np.empty(capacity)
        self.wall.fill(np.nan)
        self.stamp = np.empty(capacity, dtype=np.int64)
        self.stamp.fill(0)
        self.n = 0
        self.overflow = 0
        self.recording = False
        self.last_stamp_ns = None
        self.rtf = []
        self.torques = 0
        self.torques_recorded = 0
        self.log_events = collections.Counter()
        self.backwards = 0             # /clock going back: a second simulator on this domain
        self.node = node
        if clock:                      # lock-step throughput: no extra joint_states reader
            # raw: the stamp read from the CDR bytes (the observer deserializing a JointState per
            # period loaded the loop it measures, ~5 % of a core here)
            node.create_subscription(JointState, topic, self._on_clock, QoSProfile(depth=1000), raw=True)
        node.create_subscription(Float64, '/lwr_sim/real_time_factor', self._on_rtf, 10)
        if count_torques:
            node.create_subscription(Float64MultiArray, '/motor_torques', self._on_torques,
                                     QoSProfile(depth=1000))
        if watch_rosout:
            from rcl_interfaces.msg import Log
            node.create_subscription(Log, '/rosout', self._on_log, QoSProfile(depth=100))

    def _on_clock(self, data):
        # CDR: a 4-byte encapsulation header (byte 1: 1 = little endian), then header.stamp's
        # int32 sec and uint32 nanosec; a message object (a caller's) read as it is
        if isinstance(data, bytes):
            sec, nanosec = struct.unpack_from('<iI' if data[1] == 1 else '>iI', data, 4)
        else:
            sec, nanosec = data.header.stamp.sec, data.header.stamp.nanosec
        stamp = sec * 1_000_000_000 + nanosec
        if self.last_stamp_ns is not None and stamp < self.last_stamp_ns:
            self.backwards += 1
        self.last_stamp_ns = stamp
        if not self.recording:
            return
        i = self.n
        if i >= self.wall.size:
            self.overflow += 1
            return
        self.wall[i] = time.perf_counter()
        self.stamp[i] = stamp
        self.n = i + 1

    def _on_rtf(self, msg):
        self.rtf.append((time.perf_counter(), msg.data, self.recording))

    def _on_torques(self, _msg):
        self.torques += 1
        if self.recording:
            self.torques_recorded += 1

    def _on_log(self, msg):
        if msg.name != 'lwr_sim':
            return
        for key in ('brakes engaged', 'skipping ahead', 'brakes released'):
            if key in msg.msg:
                self.log_events[key] += 1

    def start(self):
        self.n, self.overflow, self.torques_recorded = 0, 0, 0
        self.recording = True

    def stop(self):
        self.recording = False

    def samples(self):
        return self.wall[:self.n].copy(), self.stamp[:self.n].copy()

    def crosstalk(self):
        """Evidence of another system on this ROS domain (which would spoil every figure)."""
        publishers = self.node.count_publishers('/clock')
        found = publishers > 1 or self.backwards > 0
        if found:
            print(f'WARNING: another /clock publisher on ROS_DOMAIN_ID {os.environ.get("ROS_DOMAIN_ID")} '
                  f'({publishers} publishers, clock went back {self.backwards} times): the figures are '
                  'not valid; choose a domain of your own', file=sys.stderr, flush=True)
        return {'clock_publishers': publishers, 'clock_went_back': self.backwards, 'crosstalk': found}


class StepRecorder:
    """In-process only: wall time at the return of every LwrPhysics.step (instance attribute
    wrapper, the node code is untouched), preallocated."""

    def __init__(self, physics, capacity):
        self.physics = physics
        self.wall = np.empty(capacity)
        self.wall.fill(np.nan)
        self.steps = np.empty(capacity, dtype=np.int64)
        self.steps.fill(0)
        self.n = 0
        self.recording = False
        self.brake_engagements = 0
        step, engage = physics.step, physics.engage_brakes

        def recorded_step(tau, *args, **kwargs):        # (the node passes checked=True)
            step(tau, *args, **kwargs)
            if self.recording and self.n < self.wall.size:
                self.wall[self.n] = time.perf_counter()
                self.steps[self.n] = physics.steps
                self.n += 1

        def counted_engage(*args, **kwargs):
            self.brake_engagements += 1
            return engage(*args, **kwargs)
        physics.step = recorded_step
        physics.engage_brakes = counted_engage

    def samples(self):
        return self.wall[:self.n].copy(), self.steps[:self.n].copy()


# ----------------------------------------------------------------------------- analysis
def forward_min(values, window):
    """out[k] = min(values[k:k + window]) (O(n log window) via a sparse table of minima)."""
    values = np.asarray(values, dtype=float)
    n = values.size
    out = values.copy()
    span = 1
    while span * 2 <= window:                 # out[k] = min(values[k:k + span])
        shifted = np.full(n, np.inf)
        shifted[:n - span] = out[span:]
        out = np.minimum(out, shifted)
        span *= 2
    if span < window:                         # cover the rest with one more overlapping block
        rest = window - span
        shifted = np.full(n, np.inf)
        shifted[:n - rest] = out[rest:]
        out = np.minimum(out, shifted)
    return out


def deadline_analysis(wall, stamp_s, period=PERIOD, late=LATE, window_s=WINDOW):
    """Rate, jitter and deadline misses of arrivals ``wall`` (s) of periods stamped ``stamp_s``
    (see DEFINITIONS)."""
    wall = np.asarray(wall, dtype=float)
    stamp_s = np.asarray(stamp_s, dtype=float)
    if wall.size < 2 * BASELINE_SAMPLES:
        return {'error': f'only {wall.size} periods observed'}
    wall = wall - wall[0]
    t = stamp_s - stamp_s[0]
    steps = np.rint(np.diff(t) / period).astype(np.int64)
    unobserved = int(np.sum(steps[steps > 1] - 1))      # stamps the observer never got
    offset = wall - t
    lateness = offset - forward_min(offset, BASELINE_SAMPLES)
    late_mask = lateness > late
    scheduled = int(round(wall[-1] / period)) + 1        # wall-clock periods of the run
    simulated = int(round(t[-1] / period)) + 1
    dropped = max(0, scheduled - simulated)
    misses = int(late_mask.sum()) + dropped
    interval = np.diff(wall)[steps == 1]
    jitter = np.abs(interval - period)
    windows = []
    index = np.floor(wall / window_s).astype(int)
    for w in range(int(index.max()) + 1):
        sel = np.flatnonzero(index == w)
        if sel.size < 0.5 * window_s / period:            # the last, partial window
            continue
        lost = max(0, int(round((wall[sel[-1]] - wall[sel[0]] - (t[sel[-1]] - t[sel[0]])) / period)))
        misses_w = int(late_mask[sel].sum()) + lost
        periods_w = sel.size + lost
        windows.append({'window_start_s': w * window_s, 'periods': periods_w, 'misses': misses_w,
                        'dropped': lost, 'miss_fraction': round(misses_w / periods_w, 6)})
    return {
        'wall_seconds': float(wall[-1]),
        'periods_observed': int(wall.size),
        'achieved_rate_hz': float(t[-1] / period / wall[-1]) if wall[-1] > 0 else None,
        'real_time_factor': float(t[-1] / wall[-1]) if wall[-1] > 0 else None,
        'interval': _percentiles_ms(interval),
        'jitter': _percentiles_ms(jitter),
        'lateness': _percentiles_ms(lateness),
        'deadline_misses': misses,
        'late_periods': int(late_mask.sum()),
        'late_one_tick': int(np.sum(late_mask & (lateness <= 2 * period))),
        'late_more': int(np.sum(lateness > 2 * period)),
        'dropped_periods': dropped,
        'unobserved_periods': unobserved,
        'wall_clock_periods': scheduled,
        'miss_fraction': misses / scheduled,
        'miss_percent': 100.0 * misses / scheduled,
        'worst_window_miss_percent': (100.0 * max(w['miss_fraction'] for w in windows)
                                      if windows else None),
        'windows': windows,
    }


# ----------------------------------------------------------------------------- (1) messaging
def messaging_inproc(duration, message_set):
    """-> (round trips/s, CPU µs per round trip of this process) of a bare ping-pong here."""
    import bench_sim
    stats = {}
    with ros_context() as context:
        rate = bench_sim.bench_pingpong(context, 'events', duration, message_set, stats)
    return rate, stats['cpu_us_per_round_trip']


def messaging_procs(duration, message_set):
    """-> (round trips/s, CPU µs per round trip of both processes, pong's exit) with the pong
    side in its own process."""
    import bench_sim
    pong = Proc('pong', [sys.executable, os.path.abspath(__file__), '--role', 'pong',
                         '--message-set', message_set])
    stats = {}
    try:
        with ros_context() as context:
            ping = bench_sim.PingSide(context, message_set)
            executor = events_executor(context)
            executor.add_node(ping.node)
            try:
                rate = bench_sim.run_pingpong(
                    executor, ping, duration,
                    lambda: ping.matched(ping.node.count_publishers('bench_torques') > 0), stats,
                    cpu_clock=lambda: time.process_time() + (_proc_cpu_seconds(pong.pid) or 0.0))
            finally:
                executor.shutdown()
                ping.node.destroy_node()
    finally:
        stopped = pong.stop()
    return rate, stats['cpu_us_per_round_trip'], stopped


def _serve(make_node):
    """Spin the node ``make_node(context)`` in this process until SIGINT, as the package's
    executables spin theirs (lwr_hybrid_control.spinning): the --role pong / paced-ping processes."""
    import rclpy
    from lwr_hybrid_control import spinning
    rclpy.init()
    context = rclpy.get_default_context()
    node = make_node(context)
    executor = events_executor(context)
    executor.add_node(node)
    try:
        spinning.spin(executor, context)
    except KeyboardInterrupt:
        pass
    except RuntimeError:            # SIGINT inside a pybind11 call surfaces as RuntimeError
        if rclpy.ok():
            raise
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


def role_pong(message_set):
    import bench_sim
    _serve(lambda context: bench_sim.PongSide(context, message_set).node)


def _node_argv():
    """This process's argv for a node's main: the program and its ROS arguments only."""
    ros = sys.argv[sys.argv.index('--ros-args'):] if '--ros-args' in sys.argv else []
    return [sys.argv[0]] + ros


def role_sim(max_catch_up, zero):
    """lwr_sim's own main with _MAX_CATCH_UP replaced (what-if of the catch-up limit) and/or the
    physics taken out (the floor section)."""
    import lwr_sim.sim_node as sim_node
    if max_catch_up is not None:
        sim_node._MAX_CATCH_UP = int(max_catch_up)
    sys.argv = _node_argv()
    with zero_compute() if zero else contextlib.nullcontext():
        sim_node.main()


def role_controller(zero):
    """The controller's own main, with the control law taken out (the floor section)."""
    import lwr_hybrid_control.controller_node as controller_node
    sys.argv = _node_argv()
    with zero_compute() if zero else contextlib.nullcontext():
        controller_node.main()


def role_paced_ping():
    """The floor's paced ping side in its own process (the simulator's place)."""
    _serve(lambda context: PacedPing(context).node)


# ----------------------------------------------------------------------------- (2) lock-step
def make_system(context, **kwargs):
    from lwr_hybrid_control.harness import System
    return System(context, **kwargs)


def lockstep_inproc(duration, patch=None, warmup=0.3):
    """Periods/s of harness.System (sim + controller, one EventsExecutor); ``patch(system)`` may
    switch something off first (what-if runs)."""
    with ros_context() as context:
        system = make_system(context)
        try:
            if patch is not None:
                patch(system)
            system.run_until(warmup, wall_timeout=30.0)
            steps0, start, cpu0 = system.sim.physics.steps, time.perf_counter(), time.process_time()
            meter = CpuMeter()
            end = start + duration
            while time.perf_counter() < end:
                system.executor.spin_once(timeout_sec=0.05)
            wall = time.perf_counter() - start
            periods = system.sim.physics.steps - steps0
            return {'periods_per_s': periods / wall,
                    'cpu_us_per_period': (time.process_time() - cpu0) / periods * 1e6,
                    'wall_us_per_period': wall / periods * 1e6, 'cpu': meter.result()}
        finally:
            system.close()


def _rtf_rate(monitor, executor, duration, warmup_reports=2, what='lwr_sim', on_start=None):
    """Mean of the simulator's real_time_factor reports (1 Hz) over ``duration`` -> periods/s."""
    if not spin_for(executor, 30.0, lambda: len(monitor.rtf) >= warmup_reports
                    and monitor.rtf[-1][1] > 0.05):
        raise RuntimeError(f'{what}: no progress reported within 30 s')
    if on_start is not None:
        on_start()
    monitor.start()
    spin_for(executor, duration)
    monitor.stop()
    reports = [value for _, value, recording in monitor.rtf if recording]
    if not reports:
        raise RuntimeError(f'{what}: no real_time_factor report during the measurement')
    return float(np.mean(reports)) / PERIOD, reports


def lockstep_procs(duration):
    sim = start_sim({'lockstep': True})
    controller = start_controller()
    try:
        with ros_context() as context:
            import rclpy
            node = rclpy.create_node('bench_monitor', context=context)
            monitor = ClockMonitor(node, 16, clock=False)
            executor = events_executor(context)
            executor.add_node(node)
            try:
                marks = {}

                def on_start():
                    marks['meter'] = CpuMeter([sim.pid, controller.pid])
                    marks['cpu'] = sum(_proc_cpu_seconds(p.pid) or 0.0 for p in (sim, controller))
                    marks['start'] = time.perf_counter()
                rate, reports = _rtf_rate(monitor, executor, duration, on_start=on_start)
                wall = time.perf_counter() - marks['start']
                cpu_per_period = ((sum(_proc_cpu_seconds(p.pid) or 0.0 for p in (sim, controller))
                                   - marks['cpu']) / (rate * wall) * 1e6)
                cpu = marks['meter'].result()
                domain = monitor.crosstalk()
            finally:
                executor.shutdown()
                node.destroy_node()
    finally:
        stops = {'controller': controller.stop(), 'lwr_sim': sim.stop()}
    return {'periods_per_s': rate, 'rtf_reports': [round(v, 3) for v in reports], 'exit': stops,
            'cpu_us_per_period': cpu_per_period, 'cpu': cpu, 'domain_check': domain}


# ----------------------------------------------------------------------------- (3) real time
def realtime_inproc(seconds, warmup=3.0, max_catch_up=None, zero=False):
    """``zero``: with the computation taken out (zero_compute, the floor section)."""
    import rclpy
    capacity = int(seconds * 1.2 / PERIOD) + 10_000
    with ros_context() as context, sim_max_catch_up(max_catch_up), \
            zero_compute() if zero else contextlib.nullcontext():
        system = make_system(context, sim={'lockstep': False})
        node = rclpy.create_node('bench_monitor', context=context)
        monitor = ClockMonitor(node, capacity)
        system.executor.add_node(node)
        recorder = StepRecorder(system.sim.physics, capacity)
        sim = system.sim
        try:
            spin_for(system.executor, 20.0, lambda: sim.accepted_commands > 0
                     and not sim.physics.brakes_engaged)
            spin_for(system.executor, warmup)
            commands0, steps0 = sim.accepted_commands, sim.physics.steps
            brakes0 = recorder.brake_engagements
            cpu0, load0 = time.process_time(), load_average()
            meter = CpuMeter()
            monitor.start()
            recorder.recording = True
            end = time.perf_counter() + seconds
            while time.perf_counter() < end:
                system.executor.spin_once(timeout_sec=0.1)
            monitor.stop()
            recorder.recording = False
            periods = sim.physics.steps - steps0
            wall, stamp = monitor.samples()
            result = deadline_analysis(wall, stamp * 1e-9)
            step_wall, step_count = recorder.samples()
            result['direct'] = _direct_summary(deadline_analysis(step_wall, step_count * PERIOD))
            result.update({
                'observer': 'joint_states subscriber in the same process and executor',
                'sim_max_catch_up': max_catch_up if max_catch_up is not None else 'node default',
                'answers_per_period': (sim.accepted_commands - commands0) / periods if periods else None,
                'brake_engagements': recorder.brake_engagements - brakes0,
                'process_cpu_percent': 100.0 * (time.process_time() - cpu0) / seconds,
                'cpu': meter.result(),
                'process_rss_mb': rss_mb(),
                'monitor_overflow': monitor.overflow, 'domain_check': monitor.crosstalk(),
                'load_average_before': load0, 'load_average_after': load_average()})
            return result
        finally:
            system.executor.remove_node(node)
            node.destroy_node()
            system.close()


def _direct_summary(analysis):
    keep = ('achieved_rate_hz', 'interval', 'jitter', 'lateness', 'deadline_misses', 'late_periods',
            'late_one_tick', 'late_more', 'dropped_periods', 'miss_percent', 'worst_window_miss_percent')
    return {k: analysis.get(k) for k in keep} if 'error' not in analysis else analysis


def realtime_procs(seconds, warmup=3.0, py_spy=None, max_catch_up=None, zero=False):
    """Simulator and controller in their own processes, observed from this one. ``py_spy``: a
    folder to profile both processes into instead of measuring (the profile section); ``zero``:
    both with the computation taken out (zero_compute, the floor section)."""
    import rclpy
    capacity = int(seconds * 1.2 / PERIOD) + 10_000
    sim = start_sim({'lockstep': False}, max_catch_up, zero=zero)
    controller = start_controller(zero=zero)
    procs = {'lwr_sim': sim, 'controller': controller}
    result = {}
    try:
        with ros_context() as context:
            node = rclpy.create_node('bench_monitor', context=context)
            monitor = ClockMonitor(node, capacity, count_torques=True, watch_rosout=True)
            executor = events_executor(context)
            executor.add_node(node)
            try:
                if not spin_for(executor, 30.0, lambda: monitor.torques > 200):
                    raise RuntimeError('real time, procs: the controller did not answer within 30 s\n'
                                       + sim.log_tail() + controller.log_tail())
                spin_for(executor, warmup)
                if py_spy is not None:
                    result.update(_py_spy_record(procs, executor, seconds, py_spy))
                    return result
                cpu0 = {name: _proc_cpu_seconds(p.pid) for name, p in procs.items()}
                events0 = dict(monitor.log_events)
                load0 = load_average()
                meter = CpuMeter([p.pid for p in procs.values()])
                monitor.start()
                spin_for(executor, seconds, step=0.1)
                monitor.stop()
                cpu1 = {name: _proc_cpu_seconds(p.pid) for name, p in procs.items()}
                wall, stamp = monitor.samples()
                result.update(deadline_analysis(wall, stamp * 1e-9))
                periods = result.get('periods_observed', 0) + result.get('unobserved_periods', 0)
                result.update({
                    'observer': 'joint_states subscriber in the benchmark process (a third process)',
                    'sim_max_catch_up': max_catch_up if max_catch_up is not None else 'node default',
                    'answers_per_period': (monitor.torques_recorded / periods) if periods else None,
                    'sim_log_during_measurement': {k: monitor.log_events[k] - events0.get(k, 0)
                                                   for k in monitor.log_events},
                    'cpu_percent': {name: (100.0 * (cpu1[name] - cpu0[name]) / seconds
                                           if cpu0[name] is not None and cpu1[name] is not None else None)
                                    for name in procs},
                    'rss_mb': {name: rss_mb(p.pid) for name, p in procs.items()},
                    'cpu': meter.result(),
                    'rtf_reports': [round(v, 4) for _, v, rec in monitor.rtf if rec],
                    'monitor_overflow': monitor.overflow, 'domain_check': monitor.crosstalk(),
                    'controller_executor': 'the node main (spinning.spin: EventsExecutor)',
                    'load_average_before': load0, 'load_average_after': load_average()})
                return result
            finally:
                executor.shutdown()
                node.destroy_node()
    finally:
        stops = {name: p.stop() for name, p in reversed(list(procs.items()))}
        result['exit'] = stops
        for name, stop in stops.items():
            if stop['forced'] or stop['exit_code'] not in (0, -signal.SIGINT, 130):
                print(f'warning: {name} did not exit cleanly on SIGINT: {stop}\n'
                      f'{procs[name].log_tail()}', file=sys.stderr)


# ----------------------------------------------------------------------------- (4) compute
def compute(periods, steps):
    import bench_controller
    import bench_sim
    physics = bench_sim.bench_physics(periods)
    robot, controller, theta = bench_controller.make_scenario()
    bench_controller.time_steps(controller, theta, 2000)            # warm-up
    wall, cpu = bench_controller.time_steps(controller, theta, steps)
    try:
        stages = bench_controller.time_stages(robot, controller, theta, 2000)
    except Exception as error:  # noqa: BLE001 - the stages poke at internals that may move
        stages = {'error': repr(error)}
    step = {'median_us': float(np.median(wall)), 'p99_us': float(np.percentile(wall, 99)),
            'max_us': float(wall.max()), 'cpu_median_us': float(np.median(cpu)),
            'cpu_p99_us': float(np.percentile(cpu, 99)), 'n': int(steps),
            'faults': int(controller.fault_count)}
    return {'controller_step': step, 'controller_stages_median_us': stages,
            'physics_free': physics['free'], 'physics_contact': physics['contact'],
            'physics_state_readout': physics['state_readout'],
            'physics_substeps': physics['substeps'],
            'period_compute_median_us': step['median_us'] + physics['free']['median_us'],
            'period_compute_p99_us': step['p99_us'] + physics['free']['p99_us']}


# ----------------------------------------------------------------------------- (5) breakdown
def _wrap(store, name, function):
    totals, counts = store

    def timed(*args, **kwargs):
        start = time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            totals[name] += time.perf_counter() - start
            counts[name] += 1
    return timed


def breakdown(duration):
    """Every callback, publish, and the main node/core calls of one lock-step period, timed in
    place by instance-attribute wrappers (the node code is not changed)."""
    totals, counts = collections.defaultdict(float), collections.Counter()
    store = (totals, counts)
    rows = {}

    def instrument(system):
        for node in system.nodes:
            for sub in node.subscriptions:
                sub.callback = _wrap(store, f'callback {node.get_name()} <- {sub.topic_name}',
                                     sub.callback)
            for pub in node.publishers:
                pub.publish = _wrap(store, f'  publish {node.get_name()} -> {pub.topic_name}',
                                    pub.publish)
        c, s = system.controller, system.sim
        c._core.step = _wrap(store, '  controller HybridController.step', c._core.step)
        c._publish_inspection = _wrap(store, '  controller _publish_inspection (5 topics)',
                                      c._publish_inspection)
        c._core.set_measured_wrench = _wrap(store, '  controller core.set_measured_wrench',
                                            c._core.set_measured_wrench)
        c._now = _wrap(store, '  controller _now (clock.now)', c._now)
        s.physics.step = _wrap(store, '  sim LwrPhysics.step', s.physics.step)
        s.publish_state = _wrap(store, '  sim publish_state (5 topics)', s.publish_state)
        s.physics.sensor_wrench = _wrap(store, '    sim physics.sensor_wrench', s.physics.sensor_wrench)
        s.physics.tcp_pose = _wrap(store, '    sim physics.tcp_pose', s.physics.tcp_pose)

    with ros_context() as context:
        system = make_system(context)
        try:
            instrument(system)
            system.run_until(0.3, wall_timeout=30.0)
            totals.clear()
            counts.clear()
            steps0, start = system.sim.physics.steps, time.perf_counter()
            while time.perf_counter() < start + duration:
                system.executor.spin_once(timeout_sec=0.05)
            wall = time.perf_counter() - start
            periods = system.sim.physics.steps - steps0
        finally:
            system.close()
    callbacks = sum(v for k, v in totals.items() if k.startswith('callback'))
    for name in sorted(totals):
        rows[name] = {'per_period': counts[name] / periods,
                      'us_per_period': totals[name] / periods * 1e6,
                      'us_per_call': totals[name] / counts[name] * 1e6}
    rows['outside callbacks (executor, take, deserialize, DDS)'] = {
        'per_period': None, 'us_per_period': (wall - callbacks) / periods * 1e6, 'us_per_call': None}
    return {'instrumented_periods_per_s': periods / wall, 'wall_us_per_period': wall / periods * 1e6,
            'rows': rows}


def _listened(system):
    """Somebody records every optional topic: the controller's five inspection topics and the
    simulator's two evaluation topics are published (a recording's cost)."""
    from geometry_msgs.msg import PoseStamped, WrenchStamped
    from sensor_msgs.msg import JointState
    for topic, kind in (('/controller/filtered_pose', PoseStamped), ('/controller/setpoint', PoseStamped),
                        ('/controller/tcp_pose', PoseStamped), ('/controller/filtered_wrench', WrenchStamped),
                        ('/controller/measured_wrench', WrenchStamped), ('/lwr_sim/link_state', JointState),
                        ('/lwr_sim/tcp_pose', PoseStamped)):
        system.driver.create_subscription(kind, topic, lambda msg: None, 10)


def _clock_every_period(system):
    """/clock every control period (clock_period 0) instead of every 10 ms."""
    from rclpy.parameter import Parameter
    result, = system.sim.set_parameters([Parameter('clock_period', value=0.0)])
    assert result.successful, result.reason


def whatif(duration, rounds):
    """Lock-step rates with per-period work added or removed from outside, the variants
    interleaved over ``rounds`` (medians: the machine's load drifts between runs)."""
    variants = {
        'as is': None,
        '/clock every period (clock_period 0)': _clock_every_period,
        'every optional topic subscribed (7 more publishes)': _listened,
    }
    runs = collections.defaultdict(list)
    for _ in range(rounds):
        for name, patch in variants.items():
            runs[name].append(lockstep_inproc(duration, patch))
    return {name: {'periods_per_s': float(np.median([r['periods_per_s'] for r in values])),
                   'cpu_us_per_period': float(np.median([r['cpu_us_per_period'] for r in values])),
                   'rounds': [round(r['periods_per_s']) for r in values]}
            for name, values in runs.items()}


# ----------------------------------------------------------------------------- (6) profile
def profile_inproc(duration, top=15):
    import cProfile
    import pstats
    with ros_context() as context:
        system = make_system(context)
        try:
            system.run_until(0.3, wall_timeout=30.0)
            steps0 = system.sim.physics.steps
            profiler = cProfile.Profile()
            profiler.enable()
            end = time.perf_counter() + duration
            while time.perf_counter() < end:
                system.executor.spin_once(timeout_sec=0.05)
            profiler.disable()
            periods = system.sim.physics.steps - steps0
        finally:
            system.close()
    stats = pstats.Stats(profiler)
    rows = []
    for (filename, line, function), (cc, nc, tottime, cumtime, _) in stats.stats.items():
        where = os.path.relpath(filename, ROOT) if filename.startswith(ROOT) else os.path.basename(filename)
        rows.append({'function': f'{where}:{line}({function})',
                     'calls_per_period': nc / periods, 'self_us_per_period': tottime / periods * 1e6,
                     'cumulative_us_per_period': cumtime / periods * 1e6})
    by_self = sorted(rows, key=lambda r: -r['self_us_per_period'])[:top]
    by_cum = sorted(rows, key=lambda r: -r['cumulative_us_per_period'])[:top]
    return {'periods': periods, 'note': 'cProfile inflates Python-level costs (~2x here)',
            'top_self': by_self, 'top_cumulative': by_cum}


def _py_spy_record(procs, executor, seconds, folder):
    import shutil
    py_spy = shutil.which('py-spy') or os.path.join(os.path.dirname(sys.executable), 'py-spy')
    out = {}
    recorders = {}
    for name, proc in procs.items():
        path = os.path.join(folder, f'{name}.txt')
        recorders[name] = (subprocess.Popen(
            [py_spy, 'record', '--pid', str(proc.pid), '--duration', str(int(seconds)),
             '--rate', '500', '--format', 'raw', '--nonblocking', '--output', path],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE), path)
    spin_for(executor, seconds + 3.0, lambda: all(r.poll() is not None for r, _ in recorders.values()),
             step=0.1)
    for name, (recorder, path) in recorders.items():
        try:
            recorder.wait(30)
        except subprocess.TimeoutExpired:
            recorder.kill()
        out[name] = summarize_py_spy(path) if os.path.exists(path) else {
            'error': recorder.stderr.read().decode(errors='replace')[-500:]}
    return out


def summarize_py_spy(path, top=12):
    """Self and inclusive sample shares of py-spy's raw (collapsed) output."""
    self_counts, total_counts = collections.Counter(), collections.Counter()
    samples = 0
    with open(path, encoding='utf-8', errors='replace') as stream:
        for line in stream:
            stack, _, count = line.rstrip('\n').rpartition(' ')
            if not stack or not count.isdigit():
                continue
            count = int(count)
            frames = [f.strip() for f in stack.split(';')]
            frames = [f.replace(ROOT + '/', '').replace(os.path.join(sys.prefix, 'lib'), '')
                      for f in frames]
            samples += count
            self_counts[frames[-1]] += count
            for frame in set(frames[1:]):                 # frames[0]: the thread / process
                total_counts[frame] += count

    def table(counter):
        return [{'frame': frame, 'percent': round(100.0 * c / samples, 1)}
                for frame, c in counter.most_common(top)]
    return {'samples': samples, 'top_self': table(self_counts), 'top_inclusive': table(total_counts)}


# ----------------------------------------------------------------------------- report
# ----------------------------------------------------------------------------- (7) floor
@contextlib.contextmanager
def zero_compute():
    """The computation of a period taken out, everything else of the nodes kept: LwrPhysics.step
    validates nothing and only counts the period (the state stands still, the sensors read as
    before), HybridController.step returns its first torques (the same array) on every later call.
    Class attributes, so it holds for the nodes made inside (this process or a --role one)."""
    from lwr_hybrid_control.hybrid_controller import HybridController
    from lwr_sim.physics import LwrPhysics
    physics_step, control_step = LwrPhysics.step, HybridController.step

    def count_only(self, tau_m, *args, **kwargs):       # (the node passes checked=True)
        self._steps += 1

    def first_torques(self, theta, theta_dot, t, *args, **kwargs):     # (the node passes checked=True)
        tau = getattr(self, '_bench_first_torques', None)
        if tau is None:
            tau = self._bench_first_torques = np.array(control_step(self, theta, theta_dot, t, *args, **kwargs))
        return tau

    LwrPhysics.step, HybridController.step = count_only, first_torques
    try:
        yield
    finally:
        LwrPhysics.step, HybridController.step = physics_step, control_step


class PacedPing:
    """The simulator's messaging without the simulator: bench_sim.PingSide's ``minimal`` set
    (JointState + WrenchStamped) sent by a 1 ms timer paced as lwr_sim paces its periods
    (lwr_sim.pacing.RealTimeSchedule, sim_node._MAX_CATCH_UP), the JointState stamped with the
    period (k * 1 ms) as joint_states is; the answers (Float64MultiArray) are only read."""

    def __init__(self, context):
        import bench_sim
        import lwr_sim.sim_node as sim_node
        from lwr_sim.pacing import RealTimeSchedule
        self.ping = bench_sim.PingSide(context, 'minimal', node_name='bench_paced_ping', reply=False)
        self.node = self.ping.node
        self.schedule = RealTimeSchedule(PERIOD, sim_node._MAX_CATCH_UP)
        self.steps = 0
        self._stamp = self.ping.messages['js'].header.stamp
        self.node.create_timer(PERIOD, self._tick)

    def _tick(self):
        behind, _ = self.schedule.tick(time.monotonic(), self.steps)
        for _ in range(behind):
            self.steps += 1
            self._stamp.sec, self._stamp.nanosec = divmod(self.steps * 1_000_000, 1_000_000_000)
            self.ping.send()


def _paced_measurement(executor, monitor, seconds, warmup, ready, cpu_clock, answers, pids=()):
    """Spin until ``ready``, warm up, record ``seconds``: deadline analysis + CPU % of one core
    (``cpu_clock()``: CPU seconds by name; ``answers()``: Float64MultiArray answers counted so
    far, for answers_per_period; ``pids``: the other processes, for the others %)."""
    if not spin_for(executor, 30.0, ready):
        raise RuntimeError('paced ping-pong: the other side was not discovered within 30 s')
    spin_for(executor, warmup)
    cpu0, load0, meter = cpu_clock(), load_average(), CpuMeter(pids)
    answers0 = answers()
    monitor.start()
    spin_for(executor, seconds, step=0.1)
    monitor.stop()
    cpu, answered = cpu_clock(), answers() - answers0
    wall, stamp = monitor.samples()
    result = deadline_analysis(wall, stamp * 1e-9)
    periods = result.get('periods_observed', 0) + result.get('unobserved_periods', 0)
    result['answers_per_period'] = answered / periods if periods else None
    result.update({'cpu_percent': {k: 100.0 * (cpu[k] - cpu0[k]) / seconds
                                   if cpu[k] is not None and cpu0[k] is not None else None for k in cpu},
                   'cpu': meter.result(), 'domain_check': monitor.crosstalk(),
                   'load_average_before': load0, 'load_average_after': load_average()})
    return result


def floor_pingpong_inproc(seconds, warmup=3.0):
    """Paced ping, pong (bench_sim.PongSide) and the observer in one process and executor."""
    import bench_sim
    import rclpy
    with ros_context() as context:
        ping = PacedPing(context)
        pong = bench_sim.PongSide(context, 'minimal')
        observer = rclpy.create_node('bench_monitor', context=context)
        monitor = ClockMonitor(observer, int(seconds * 1.2 / PERIOD) + 10_000,
                               topic='bench_joint_states')
        executor = events_executor(context)
        nodes = (ping.node, pong.node, observer)
        for node in nodes:
            executor.add_node(node)
        try:
            result = _paced_measurement(
                executor, monitor, seconds, warmup,
                lambda: ping.ping.answers > 100 and monitor.last_stamp_ns is not None,
                lambda: {'process': time.process_time()}, lambda: ping.ping.answers)
            result['layout'] = 'paced ping, pong and the observer: one process, one EventsExecutor'
            return result
        finally:
            executor.shutdown()
            for node in nodes:
                node.destroy_node()


def floor_pingpong_procs(seconds, warmup=3.0):
    """Paced ping and pong each in its own process (the simulator's and the controller's places),
    observed from this one."""
    import rclpy
    me = os.path.abspath(__file__)
    procs = {'paced_ping': Proc('paced_ping', [sys.executable, me, '--role', 'paced-ping']),
             'pong': Proc('pong', [sys.executable, me, '--role', 'pong', '--message-set', 'minimal'])}
    result = {}
    try:
        with ros_context() as context:
            observer = rclpy.create_node('bench_monitor', context=context)
            monitor = ClockMonitor(observer, int(seconds * 1.2 / PERIOD) + 10_000,
                                   topic='bench_joint_states')
            from std_msgs.msg import Float64MultiArray
            answers = [0]                   # the pong's answers, seen here: the exchange is alive
            observer.create_subscription(Float64MultiArray, 'bench_torques',
                                         lambda _msg: answers.__setitem__(0, answers[0] + 1), 1000)
            executor = events_executor(context)
            executor.add_node(observer)
            try:
                ready0 = {}

                def ready():
                    # the pong answers once it is matched: wait for 1 s after the first answer
                    # and the first state seen here
                    if answers[0] == 0 or monitor.last_stamp_ns is None:
                        return False
                    ready0.setdefault('at', time.monotonic())
                    return time.monotonic() - ready0['at'] > 1.0
                result.update(_paced_measurement(
                    executor, monitor, seconds, warmup, ready,
                    lambda: {name: _proc_cpu_seconds(p.pid) for name, p in procs.items()},
                    lambda: answers[0], [p.pid for p in procs.values()]))
                result['layout'] = 'paced ping and pong in their own processes, observer in a third'
                return result
            finally:
                executor.shutdown()
                observer.destroy_node()
    finally:
        result['exit'] = {name: p.stop() for name, p in reversed(list(procs.items()))}


def floor(seconds, layouts):
    out = {}
    for layout in layouts:
        print(f'[bench_all] floor {layout}: paced ping-pong, then the nodes without computation '
              f'({seconds:g} s each; load average {load_average()})', file=sys.stderr, flush=True)
        if layout == 'inproc':
            out[layout] = {'paced_pingpong': floor_pingpong_inproc(seconds),
                           'nodes_zero_compute': realtime_inproc(seconds, zero=True)}
        else:
            out[layout] = {'paced_pingpong': floor_pingpong_procs(seconds),
                           'nodes_zero_compute': realtime_procs(seconds, zero=True)}
    return out


def _pooled(runs):
    """Misses and wall-clock periods of ``runs`` (deadline analyses) summed, with the CPU."""
    misses = sum(r['deadline_misses'] for r in runs)
    scheduled = sum(r['wall_clock_periods'] for r in runs)
    cpu = [r.get('process_cpu_percent') for r in runs if r.get('process_cpu_percent') is not None]
    return {'chunks': len(runs), 'deadline_misses': misses, 'wall_clock_periods': scheduled,
            'dropped_periods': sum(r['dropped_periods'] for r in runs),
            'miss_percent': 100.0 * misses / scheduled if scheduled else None,
            'process_cpu_percent': float(np.mean(cpu)) if cpu else None}


def paired(seconds, chunks):
    """(3) and the 0-compute row of (7) in alternating chunks of seconds / chunks (DEFINITIONS['paired'])."""
    chunks = max(2, chunks + chunks % 2)
    length = seconds / (chunks / 2)
    order = [(i % 4) in (1, 2) for i in range(chunks)]          # zero? real, 0, 0, real, real, 0, ...
    runs = {False: [], True: []}
    log = []
    for zero in order:
        probe = machine_probe()
        run = realtime_inproc(length, zero=zero)
        if 'error' in run:
            raise RuntimeError(f"paired chunk ({'0-compute' if zero else 'real'}): {run['error']}")
        runs[zero].append(run)
        log.append({'kind': '0-compute' if zero else 'real', 'probe_ms': round(probe, 2),
                    'miss_percent': run['miss_percent'], 'deadline_misses': run['deadline_misses'],
                    'dropped_periods': run['dropped_periods'], 'process_cpu_percent': run.get('process_cpu_percent')})
        print(f"[bench_all] paired: {log[-1]['kind']:>9} {length:g} s, misses {run['miss_percent']:.2f} %, "
              f"probe {probe:.1f} ms", file=sys.stderr, flush=True)
    real, floor_ = _pooled(runs[False]), _pooled(runs[True])
    ratio = (real['miss_percent'] / floor_['miss_percent']
             if floor_['miss_percent'] else None)
    return {'chunk_seconds': length, 'order': [x['kind'] for x in log], 'chunks': log,
            'real': real, 'floor_zero_compute': floor_, 'misses_ratio': ratio}


def _fmt(value, spec='.0f'):
    return '-' if value is None else format(value, spec)


def _print_realtime_table(items):
    print(f"  {'layout':<20}{'rate Hz':>8}{'jit p50':>8}{'jit p99':>8}{'jit max':>8}{'late p99':>9}"
          f"{'misses':>7}{'1-tick':>7}{'miss %':>7}{'worst10s%':>10}{'dropped':>8}{'ans/per':>8}"
          f"{'others%':>8}  load")
    for layout, r in items:
        if 'error' in r:
            print(f'  {layout:<20} {r["error"]}')
            continue
        rows = [(layout, r)]
        if 'direct' in r and 'error' not in r['direct']:
            rows.append((f'{layout} (direct)', dict(r['direct'], answers_per_period=None)))
        for name, x in rows:
            print(f"  {name:<20}{_fmt(x['achieved_rate_hz'], '.1f'):>8}"
                  f"{_fmt(x['jitter']['p50_ms'], '.3f'):>8}{_fmt(x['jitter']['p99_ms'], '.3f'):>8}"
                  f"{_fmt(x['jitter']['max_ms'], '.1f'):>8}{_fmt(x['lateness']['p99_ms'], '.3f'):>9}"
                  f"{x['deadline_misses']:>7}{x['late_one_tick']:>7}{_fmt(x['miss_percent'], '.2f'):>7}"
                  f"{_fmt(x['worst_window_miss_percent'], '.2f'):>10}{x['dropped_periods']:>8}"
                  f"{_fmt(x.get('answers_per_period'), '.3f'):>8}"
                  f"{_fmt(r.get('cpu', {}).get('others_percent_of_one_core'), '.0f'):>8}  "
                  f"{r.get('load_average_before')}->{r.get('load_average_after')}")
        if 'exit' in r:
            print(f"  {'':<20}exit after SIGINT: " + ', '.join(
                f"{k} code {v['exit_code']} in {v['seconds_to_exit_after_sigint']} s"
                + (f" (forced {v['forced']})" if v['forced'] else '') for k, v in r['exit'].items()))


def print_report(result):
    m = result['machine']
    print(f"\nmachine: {m['cpu_model']}, nproc {m['nproc']}, {m['platform']}, python {m['python']}; "
          f"load average at start {result['load_average_start']}, at end {result.get('load_average_end')}"
          "\n'others %' = CPU the machine spent outside this benchmark's processes, % of one core")
    msg, lock = result.get('messaging', {}), result.get('lockstep', {})
    if msg or lock:
        print(f"\n(1) messaging limit, (2) lock-step closed loop: per second (median of "
              f"{result['args']['rounds']} interleaved rounds) and CPU us per period (all processes)")
        print(f"  {'layout':<8}{'minimal pp':>11}{'full pp':>9}{'lock-step':>10}{'ratio':>7}"
              f"{'ratio full':>11}{'ceiling':>9}{'pp CPU us':>10}{'loop CPU us':>12}{'others %':>9}")
        for layout in ('inproc', 'procs'):
            if layout not in lock:
                continue
            mm, ll = msg.get(layout, {}), lock[layout]
            print(f"  {layout:<8}{_fmt(mm.get('minimal_per_s')):>11}{_fmt(mm.get('full_per_s')):>9}"
                  f"{_fmt(ll.get('periods_per_s')):>10}{_fmt(ll.get('ratio_to_messaging'), '.2f'):>7}"
                  f"{_fmt(ll.get('ratio_to_full_messaging'), '.2f'):>11}"
                  f"{_fmt(ll.get('compute_ceiling_per_s')):>9}"
                  f"{_fmt(mm.get('minimal_cpu_us_per_round_trip')):>10}{_fmt(ll.get('cpu_us_per_period')):>12}"
                  f"{_fmt(ll.get('others_percent_of_one_core')):>9}")
        if 'procs_controller_events' in lock:
            e = lock['procs_controller_events']
            print(f"  procs with the controller under an EventsExecutor (what-if): "
                  f"{e['periods_per_s']:.0f} periods/s, {e['cpu_us_per_period']:.0f} CPU us/period")
    rt = result.get('realtime', {})
    if rt:
        print(f"\n(3) real time, 1 kHz requested, {result['args']['realtime_seconds']:g} s per layout "
              '(miss = period > 1 ms late, or dropped; 1-tick = misses 1-2 ms late; '
              'jitter = |interval - 1 ms|, ms)')
        _print_realtime_table(rt.items())
    fl = result.get('floor')
    if fl:
        print(f"\n(7) floor at 1 kHz without our computation, {result['args']['realtime_seconds']:g} s "
              "each (as (3); pp = bare ping-pong paced like lwr_sim, 0-compute = the nodes with "
              "physics and control law taken out)")
        _print_realtime_table((f'{layout} {label}', entry[key]) for layout, entry in fl.items()
                              for key, label in (('paced_pingpong', 'pp'),
                                                 ('nodes_zero_compute', '0-compute')))
        for layout, entry in fl.items():
            for key, label in (('paced_pingpong', 'pp'), ('nodes_zero_compute', '0-compute')):
                r = entry[key]
                cpu = r.get('cpu_percent') or {'process': r.get('process_cpu_percent')}
                print(f"  CPU {layout} {label}: " + ', '.join(f'{k} {_fmt(v, ".0f")} %'
                                                         for k, v in cpu.items()))
    pr = result.get('paired')
    if pr:
        print(f"\n(9) real time against its floor, paired: {len(pr['chunks'])} chunks of "
              f"{pr['chunk_seconds']:g} s in process, order {' '.join(pr['order'])}")
        for label, key in (('real', 'real'), ('0-compute', 'floor_zero_compute')):
            x = pr[key]
            print(f"  {label:<10} misses {x['deadline_misses']:>5} of {x['wall_clock_periods']} periods "
                  f"({_fmt(x['miss_percent'], '.3f')} %), dropped {x['dropped_periods']}, "
                  f"CPU {_fmt(x['process_cpu_percent'])} % of a core")
        print(f"  real / 0-compute: {_fmt(pr['misses_ratio'], '.2f')}; chunks: " + ', '.join(
            f"{c['kind']} {c['miss_percent']:.2f} % (probe {c['probe_ms']:.0f} ms)" for c in pr['chunks']))
    if result.get('probe_ms'):
        print('\nmachine probe, ms before/after each section (DEFINITIONS): ' + ', '.join(
            f'{k} {"/".join(format(v, ".0f") for v in vals)}' for k, vals in result['probe_ms'].items()))
    c = result.get('compute')
    if c:
        s = c['controller_step']
        print('\n(4) compute per control period, us        wall median   p99     max   CPU median  CPU p99')
        rows = [('HybridController.step', s)] + [
            (label, c[key]) for key, label in (('physics_free', 'LwrPhysics.step, free'),
                                               ('physics_contact', 'LwrPhysics.step, in contact'),
                                               ('physics_state_readout', 'physics state read-out'))]
        for label, x in rows:
            print(f"  {label:<38}{x['median_us']:>10.1f}{x['p99_us']:>8.1f}{x['max_us']:>8.1f}"
                  f"{_fmt(x.get('cpu_median_us'), '.1f'):>11}{_fmt(x.get('cpu_p99_us'), '.1f'):>9}")
        print(f"  controller + physics (free), median {c['period_compute_median_us']:.1f} us, "
              f"p99 (sum) {c['period_compute_p99_us']:.1f} us; load {c.get('load_average')}")
    b = result.get('breakdown')
    if b:
        print(f"\n(5) one lock-step period in place (in-process, instrumented: "
              f"{b['instrumented_periods_per_s']:.0f} periods/s, {b['wall_us_per_period']:.0f} us/period)")
        for name, row in b['rows'].items():
            print(f"  {name:<62}{_fmt(row['per_period'], '.2f'):>6}/period {row['us_per_period']:>7.1f} us")
        if 'whatif' in result:
            print('  what-if, lock-step in-process with work added from outside '
                  '(median of interleaved rounds):')
            for name, w in result['whatif'].items():
                print(f"    {name:<52}{w['periods_per_s']:>7.0f} periods/s {w['cpu_us_per_period']:>6.0f} "
                      f"CPU us/period  rounds {w['rounds']}")
    e = result.get('experiments')
    if e:
        import bench_experiments
        t = e['totals']
        print(f"\n(8) experiments with their recording{' (short)' if e['short'] else ''}: wall s per phase, "
              'rtf = simulated / wall (rec = set-up + loop + mcap; tot = everything)')
        bench_experiments.print_table(e['runs'])
        print(f"  all: simulated {t['sim_time_s']:.1f} s, with recording {t['wall_recorded_s']:.1f} s "
              f"(rtf {t['rtf_recorded']}), slowest rtf {t['slowest_rtf_recorded']}")
    p = result.get('profile')
    if p:
        if 'cprofile_inproc' in p:
            print('\n(6) cProfile, in-process lock-step, top self time (us per period, inflated by the profiler)')
            for row in p['cprofile_inproc']['top_self'][:10]:
                print(f"  {row['self_us_per_period']:>7.1f}  {row['calls_per_period']:>5.1f} calls  {row['function']}")
        for name, summary in p.get('py_spy_procs_realtime', {}).items():
            if name == 'exit':
                continue
            if 'error' in summary:
                print(f'  py-spy {name}: {summary["error"]}')
                continue
            print(f"  py-spy {name} (real time, {summary['samples']} samples of its busy threads), top self:")
            for row in summary['top_self'][:8]:
                print(f"    {row['percent']:>5.1f} %  {row['frame']}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--output', default='bench_all.json', help='JSON result file')
    parser.add_argument('--realtime-seconds', type=float, default=60.0,
                        help='s of real time per layout (default 60)')
    parser.add_argument('--lockstep-seconds', type=float, default=4.0)
    parser.add_argument('--rounds', type=int, default=3,
                        help='interleaved repetitions of the throughput measurements (medians)')
    parser.add_argument('--pingpong-seconds', type=float, default=4.0)
    parser.add_argument('--profile-seconds', type=float, default=8.0)
    parser.add_argument('--periods', type=int, default=5000, help='physics periods timed')
    parser.add_argument('--steps', type=int, default=20000, help='controller steps timed')
    parser.add_argument('--layouts', default='inproc,procs', help='comma list of: inproc, procs')
    parser.add_argument('--sections',
                        default='messaging,lockstep,realtime,compute,breakdown,profile,floor')
    parser.add_argument('--sim-max-catch-up', type=int, default=None,
                        help='what-if for the real-time section: replace lwr_sim\'s catch-up limit '
                             '(sim_node._MAX_CATCH_UP, 1) by this many periods per timer tick')
    parser.add_argument('--paired-chunks', type=int, default=6,
                        help='section paired: chunks in all (even; half of them real, half 0-compute)')
    parser.add_argument('--experiments', default='everything',
                        help="section experiments: names, 'all' (the runner's) or 'everything'")
    parser.add_argument('--experiments-short', action='store_true', help="the runner's --short runs")
    parser.add_argument('--animation', action='store_true',
                        help='section experiments: render animation.gif too (off: not written)')
    parser.add_argument('--role', choices=('pong', 'sim', 'controller', 'paced-ping'),
                        help=argparse.SUPPRESS)
    parser.add_argument('--max-catch-up', type=int, default=None, help=argparse.SUPPRESS)
    parser.add_argument('--zero-compute', action='store_true', help=argparse.SUPPRESS)
    parser.add_argument('--message-set', default='minimal', help=argparse.SUPPRESS)
    argv = sys.argv[1:]
    if '--ros-args' in argv:                  # the roles get ROS arguments; rclpy reads them
        argv = argv[:argv.index('--ros-args')]
    args = parser.parse_args(argv)
    os.environ.setdefault('ROS_DOMAIN_ID', str(np.random.randint(1, 100)))
    if args.role == 'pong':
        return role_pong(args.message_set)
    if args.role == 'sim':
        return role_sim(args.max_catch_up, args.zero_compute)
    if args.role == 'controller':
        return role_controller(args.zero_compute)
    if args.role == 'paced-ping':
        return role_paced_ping()

    layouts = [x for x in args.layouts.split(',') if x]
    sections = set(args.sections.split(','))
    result = {'machine': machine_info(), 'load_average_start': load_average(),
              'args': vars(args), 'definitions': DEFINITIONS}

    result['probe_ms'] = {}
    last = [None]

    def section(name):
        if last[0] is not None:
            result['probe_ms'][last[0]].append(round(machine_probe(), 2))
        last[0] = name.split(' ')[0]
        probe = machine_probe()
        result['probe_ms'].setdefault(last[0], []).append(round(probe, 2))
        print(f'[bench_all] {name} (load average {load_average()}, probe {probe:.1f} ms)',
              file=sys.stderr, flush=True)

    if 'compute' in sections:
        section('compute')
        result['compute'] = compute(args.periods, args.steps)
        result['compute']['load_average'] = load_average()
    if sections & {'messaging', 'lockstep'}:
        result['messaging'], result['lockstep'] = {}, {}
        for layout in layouts:
            section(f'messaging + lockstep {layout}, {args.rounds} interleaved rounds')
            rounds = collections.defaultdict(list)
            for _ in range(args.rounds):
                for message_set in ('minimal', 'full'):
                    if layout == 'inproc':
                        rate, cpu = messaging_inproc(args.pingpong_seconds, message_set)
                    else:
                        rate, cpu, stopped = messaging_procs(args.pingpong_seconds, message_set)
                        rounds[f'{message_set}_pong_exit'].append(stopped)
                    rounds[f'{message_set}_per_s'].append(rate)
                    rounds[f'{message_set}_cpu_us_per_round_trip'].append(cpu)
                if layout == 'inproc':
                    lock = lockstep_inproc(args.lockstep_seconds)
                else:
                    lock = lockstep_procs(args.lockstep_seconds)
                    rounds['lock_exit'].append(lock['exit'])
                rounds['periods_per_s'].append(lock['periods_per_s'])
                rounds['cpu_us_per_period'].append(lock['cpu_us_per_period'])
                rounds['others_percent'].append(lock['cpu']['others_percent_of_one_core'])

            def med(key):
                return float(np.median(rounds[key]))
            result['messaging'][layout] = {
                'minimal_per_s': med('minimal_per_s'), 'full_per_s': med('full_per_s'),
                'minimal_cpu_us_per_round_trip': med('minimal_cpu_us_per_round_trip'),
                'full_cpu_us_per_round_trip': med('full_cpu_us_per_round_trip'),
                'rounds_minimal_per_s': [round(v) for v in rounds['minimal_per_s']],
                'rounds_full_per_s': [round(v) for v in rounds['full_per_s']],
                'pong_exit': rounds.get('minimal_pong_exit', []) + rounds.get('full_pong_exit', [])}
            entry = {'periods_per_s': med('periods_per_s'), 'cpu_us_per_period': med('cpu_us_per_period'),
                     'rounds_periods_per_s': [round(v) for v in rounds['periods_per_s']],
                     'others_percent_of_one_core': med('others_percent'),
                     'load_average': load_average()}
            pp = result['messaging'][layout]
            entry['ratio_to_messaging'] = entry['periods_per_s'] / pp['minimal_per_s']
            entry['ratio_to_full_messaging'] = entry['periods_per_s'] / pp['full_per_s']
            entry['cpu_ratio_messaging_to_lockstep'] = (pp['minimal_cpu_us_per_round_trip']
                                                        / entry['cpu_us_per_period'])
            if 'compute' in result:
                ceiling = 1.0 / (1.0 / pp['minimal_per_s']
                                 + result['compute']['period_compute_median_us'] * 1e-6)
                entry['compute_ceiling_per_s'] = ceiling
                entry['ratio_to_compute_ceiling'] = entry['periods_per_s'] / ceiling
            if layout == 'procs':
                entry['exit'] = rounds['lock_exit']
            result['lockstep'][layout] = entry
    if 'realtime' in sections:
        result['realtime'] = {}
        for layout in layouts:
            section(f'realtime {layout} ({args.realtime_seconds:g} s)')
            if layout == 'inproc':
                result['realtime']['inproc'] = realtime_inproc(args.realtime_seconds,
                                                               max_catch_up=args.sim_max_catch_up)
            else:
                result['realtime']['procs'] = realtime_procs(
                    args.realtime_seconds, max_catch_up=args.sim_max_catch_up)
    if 'floor' in sections:
        section('floor')
        result['floor'] = floor(args.realtime_seconds, layouts)
    if 'paired' in sections:
        section(f'paired ({args.paired_chunks} chunks, {args.realtime_seconds:g} s of each kind)')
        result['paired'] = paired(args.realtime_seconds, args.paired_chunks)
    if 'experiments' in sections:
        section('experiments')
        import bench_experiments
        names = bench_experiments.names_of(args.experiments.split(','))
        runs = bench_experiments.run_experiments(names, short=args.experiments_short,
                                                 animation=args.animation)
        result['experiments'] = {'short': args.experiments_short, 'animation': args.animation,
                                 'runs': runs, 'totals': bench_experiments.totals(runs),
                                 'load_average': load_average()}
    if 'breakdown' in sections:
        section('breakdown')
        result['breakdown'] = breakdown(args.lockstep_seconds)
        result['whatif'] = whatif(args.lockstep_seconds, args.rounds)
        result['breakdown']['load_average'] = load_average()
    if 'profile' in sections:
        section('profile')
        result['profile'] = {'cprofile_inproc': profile_inproc(args.profile_seconds)}
        if 'procs' in layouts:
            with tempfile.TemporaryDirectory() as folder:
                try:
                    result['profile']['py_spy_procs_realtime'] = realtime_procs(
                        args.profile_seconds, py_spy=folder)
                except (OSError, RuntimeError) as error:
                    result['profile']['py_spy_procs_realtime'] = {'all': {'error': str(error)}}
        result['profile']['load_average'] = load_average()
    if last[0] is not None:
        result['probe_ms'][last[0]].append(round(machine_probe(), 2))
    result['load_average_end'] = load_average()
    print_report(result)
    with open(args.output, 'w', encoding='utf-8') as stream:
        json.dump(result, stream, indent=2)
    print(f'\nwritten {args.output}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
