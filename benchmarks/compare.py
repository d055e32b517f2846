"""Two (or more) commits side by side on this machine, in one run: one table, a column per commit.

    python benchmarks/compare.py REF_A REF_B [--sections compute,lockstep,realtime,floor,experiments]
        [--rounds 2] [--realtime-seconds 60] [--experiments-short] [--output compare.json]

Each REF (a commit, branch or tag; ``WORKTREE`` = the files of this checkout as they are) is
extracted into a temporary folder (``git archive REF | tar -x``). Every section runs for every
commit in a subprocess of its own with that tree first on PYTHONPATH (checked: the subprocess
reports ``lwr_hybrid_control.__file__``, which must lie in the tree), the measurement code being
this checkout's benchmarks/bench_all.py and bench_experiments.py (the same definitions for every
commit) and the tree's own bench_sim.py / bench_controller.py (they call its API). The runs are
interleaved: round 1 runs each section for A, then B, round 2 again A, B, ... so load that
drifts during the run hits both. ``--rounds`` repeats the short sections (compute, lockstep;
medians reported); the long ones (realtime, floor, experiments) run ``--long-rounds`` times (1).

Sections (bench_all.py's, one process layout: ``inproc``, all nodes in one executor):
  compute      HybridController.step and LwrPhysics.step (free, in contact) back to back
  lockstep     lock-step periods/s and CPU per period, beside the bare ping-pong of the loop's
               messages (same process); the nodes' own per-period overhead = the lock-step period
               - the ping-pong round trip - (controller step + physics step)
  realtime     1 kHz for --realtime-seconds: misses, worst 10 s window, jitter, CPU per period
  floor        the same with the computation taken out (LwrPhysics.step only counts, the control
               law returns its first torques) and a bare paced ping-pong: the floor rows of the run
  paired       realtime and floor's 0-compute row in alternating chunks (bench_all.py section 9:
               --paired-chunks, --realtime-seconds of each kind), pooled: the ratio of the two
               measured under the same conditions; issue 13's real-time check uses it when run
  experiments  every experiment with its recording: simulated / wall time (bench_experiments.py)

The table's last column compares the last commit with the first (``x`` = how many times better:
a speed-up for times, a gain for rates; misses: B / A); below it the issue's acceptance checks.
The JSON (--output) holds every subprocess's full result per commit and round.

Figures depend on the machine's load: the load average before each run is in the JSON; leave the
machine otherwise idle (2 cores: any other load shows in the real-time misses). A full run with
the defaults takes ~20-25 min for two commits (realtime 60 s + floor 2 x 60 s + paired 2 x 60 s
per commit, the experiments at full length); --sections picks fewer.
"""
import argparse
import contextlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SECTIONS = ('compute', 'lockstep', 'realtime', 'floor', 'paired', 'experiments')
SHORT_SECTIONS = ('compute', 'lockstep')
WORKTREE = 'WORKTREE'


# ----------------------------------------------------------------------------- trees
def extract(ref, folder):
    """-> (tree path, label): ``git archive ref`` unpacked under ``folder``; WORKTREE = this
    checkout in place."""
    if ref == WORKTREE:
        dirty = subprocess.run(['git', 'status', '--porcelain'], cwd=ROOT, capture_output=True,
                               text=True, check=True).stdout.strip()
        head = _git('rev-parse', '--short', 'HEAD')
        return ROOT, f"{head}{'+dirty' if dirty else ''}"
    sha = _git('rev-parse', '--short', f'{ref}^{{commit}}')
    tree = os.path.join(folder, sha)
    os.makedirs(tree, exist_ok=True)
    archive = subprocess.Popen(['git', 'archive', '--format=tar', sha], cwd=ROOT, stdout=subprocess.PIPE)
    subprocess.run(['tar', '-x', '-C', tree], stdin=archive.stdout, check=True)
    archive.stdout.close()
    if archive.wait() != 0:
        raise RuntimeError(f'git archive {ref} failed')
    return tree, sha if sha.startswith(ref) else f'{ref} ({sha})'


def _git(*args):
    return subprocess.run(['git', *args], cwd=ROOT, capture_output=True, text=True,
                          check=True).stdout.strip()


def tree_env(tree):
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('MPLBACKEND', 'Agg')
    env['PYTHONUNBUFFERED'] = '1'
    env['LWR_BENCH_TREE'] = tree
    paths = [tree, os.path.join(tree, 'benchmarks')]
    env['PYTHONPATH'] = os.pathsep.join(paths + ([env['PYTHONPATH']] if env.get('PYTHONPATH') else []))
    return env


def imported_from(tree):
    """Where a subprocess with the tree's environment imports the packages from (must be the tree)."""
    code = 'import lwr_hybrid_control, lwr_sim; print(lwr_hybrid_control.__file__); print(lwr_sim.__file__)'
    out = subprocess.run([sys.executable, '-c', code], env=tree_env(tree), cwd=tree, capture_output=True,
                         text=True, check=True, timeout=120).stdout.split()
    real = os.path.realpath(tree)
    for path in out:
        if not os.path.realpath(path).startswith(real + os.sep):
            raise RuntimeError(f'a subprocess for {tree} imports {path}, not the tree')
    return out


# ----------------------------------------------------------------------------- one run
def command(section, args, output):
    bench_all = [sys.executable, os.path.join(HERE, 'bench_all.py'), '--layouts', 'inproc',
                 '--output', output]
    if section == 'compute':
        return bench_all + ['--sections', 'compute', '--periods', str(args.periods), '--steps', str(args.steps)]
    if section == 'lockstep':
        return bench_all + ['--sections', 'compute,messaging,lockstep', '--rounds', '1',
                            '--periods', str(args.periods // 2), '--steps', str(args.steps // 4),
                            '--lockstep-seconds', str(args.lockstep_seconds),
                            '--pingpong-seconds', str(args.lockstep_seconds)]
    if section in ('realtime', 'floor'):
        return bench_all + ['--sections', section, '--realtime-seconds', str(args.realtime_seconds)]
    if section == 'paired':
        return bench_all + ['--sections', 'paired', '--realtime-seconds', str(args.realtime_seconds),
                            '--paired-chunks', str(args.paired_chunks)]
    if section == 'experiments':
        argv = [sys.executable, os.path.join(HERE, 'bench_experiments.py'), *args.experiments.split(','),
                '--output', output]
        return argv + (['--short'] if args.experiments_short else []) + ([] if args.animation else ['--no-animation'])
    raise ValueError(section)


def run_one(section, tree, args, log):
    with tempfile.NamedTemporaryFile(suffix='.json', delete=False) as handle:
        output = handle.name
    argv = command(section, args, output)
    load = [round(v, 2) for v in os.getloadavg()]
    start = time.monotonic()
    with open(log, 'a', encoding='utf-8') as stream:
        stream.write(f'\n==== {section} {tree}\n$ {" ".join(argv)}\n')
        stream.flush()
        done = subprocess.run(argv, env=tree_env(tree), cwd=tree, stdout=stream, stderr=subprocess.STDOUT,
                              stdin=subprocess.DEVNULL, timeout=args.timeout)
    wall = time.monotonic() - start
    try:
        with open(output, encoding='utf-8') as stream:
            result = json.load(stream)
    except (OSError, ValueError):
        result = {'error': f'exit code {done.returncode}, no result (log: {log})'}
    finally:
        with contextlib.suppress(OSError):
            os.unlink(output)
    if done.returncode != 0 and 'error' not in result:
        result['error'] = f'exit code {done.returncode} (log: {log})'
    imported = _get(result, 'machine', 'modules', 'lwr_hybrid_control') or _get(result, 'modules', 'lwr_hybrid_control')
    if imported and not os.path.realpath(imported).startswith(os.path.realpath(tree) + os.sep):
        result['error'] = f'measured {imported}, not the tree {tree}'
    result['_run'] = {'load_average_before': load, 'wall_s': round(wall, 1), 'exit_code': done.returncode}
    return result


# ----------------------------------------------------------------------------- figures
def _get(result, *keys):
    for key in keys:
        if not isinstance(result, dict) or key not in result:
            return None
        result = result[key]
    return result


def _median(values):
    values = [v for v in values if isinstance(v, (int, float))]
    return float(np.median(values)) if values else None


def _us_per_period(cpu_percent):
    """CPU µs per 1 ms period from % of a core (None stays None)."""
    return cpu_percent * 10.0 if cpu_percent is not None else None


def figures(runs):
    """{row: value} of one commit from its runs {section: [result per round]} (medians over rounds)."""
    f = {}

    def med(section, *keys):
        return _median([_get(r, *keys) for r in runs.get(section, [])])

    f['controller step median us'] = med('compute', 'compute', 'controller_step', 'median_us')
    f['controller step p99 us'] = med('compute', 'compute', 'controller_step', 'p99_us')
    f['physics step free median us'] = med('compute', 'compute', 'physics_free', 'median_us')
    f['physics step contact median us'] = med('compute', 'compute', 'physics_contact', 'median_us')
    f['lock-step periods/s (1 process)'] = med('lockstep', 'lockstep', 'inproc', 'periods_per_s')
    f['lock-step CPU us/period'] = med('lockstep', 'lockstep', 'inproc', 'cpu_us_per_period')
    f['bare ping-pong round trips/s'] = med('lockstep', 'messaging', 'inproc', 'minimal_per_s')
    overheads = []
    for r in runs.get('lockstep', []):
        lock = _get(r, 'lockstep', 'inproc', 'periods_per_s')
        pp = _get(r, 'messaging', 'inproc', 'minimal_per_s')
        step = _get(r, 'compute', 'controller_step', 'median_us')
        physics = _get(r, 'compute', 'physics_free', 'median_us')
        if None not in (lock, pp, step, physics):
            overheads.append(1e6 / lock - 1e6 / pp - step - physics)
    f['nodes own overhead us/period'] = _median(overheads)
    for section, label in (('realtime', 'real time'), ('floor', 'floor 0-compute'), ('floor', 'floor ping-pong')):
        keys = {'real time': ('realtime', 'inproc'), 'floor 0-compute': ('floor', 'inproc', 'nodes_zero_compute'),
                'floor ping-pong': ('floor', 'inproc', 'paced_pingpong')}[label]
        f[f'{label}: misses %'] = med(section, *keys, 'miss_percent')
        f[f'{label}: worst 10 s %'] = med(section, *keys, 'worst_window_miss_percent')
        f[f'{label}: jitter p99 ms'] = med(section, *keys, 'jitter', 'p99_ms')
        f[f'{label}: CPU us/period'] = _us_per_period(med(section, *keys, 'process_cpu_percent'))
    f['paired real time: misses %'] = med('paired', 'paired', 'real', 'miss_percent')
    f['paired floor 0-compute: misses %'] = med('paired', 'paired', 'floor_zero_compute', 'miss_percent')
    f['paired real time: CPU us/period'] = _us_per_period(med('paired', 'paired', 'real', 'process_cpu_percent'))
    f['paired floor 0-compute: CPU us/period'] = _us_per_period(
        med('paired', 'paired', 'floor_zero_compute', 'process_cpu_percent'))
    f['paired: real time misses / floor 0-compute'] = med('paired', 'paired', 'misses_ratio')
    probes = [v for rounds in runs.values() for r in rounds
              for values in (_get(r, 'probe_ms') or {}).values() for v in values]
    f['machine probe ms'] = _median(probes)
    if f['real time: misses %'] is not None and f['floor 0-compute: misses %']:
        f['real time misses / floor 0-compute'] = f['real time: misses %'] / f['floor 0-compute: misses %']
    else:
        f['real time misses / floor 0-compute'] = None
    names = []
    for r in runs.get('experiments', []):
        names += [n for n in _get(r, 'experiments') or {} if n not in names]
    for name in names:
        f[f'experiment {name}: rtf recorded'] = med('experiments', 'experiments', name, 'rtf_recorded')
    f['experiments: simulated s'] = med('experiments', 'totals', 'sim_time_s')
    f['experiments: wall with recording s'] = med('experiments', 'totals', 'wall_recorded_s')
    f['experiments: wall total s'] = med('experiments', 'totals', 'wall_total_s')
    f['experiments: rtf recorded (all)'] = med('experiments', 'totals', 'rtf_recorded')
    f['experiments: slowest rtf recorded'] = med('experiments', 'totals', 'slowest_rtf_recorded')
    return f


LOWER_IS_BETTER = ('us', 'ms', '%', 'wall', '/ floor')


def improvement(row, first, last):
    """How many times better ``last`` is than ``first`` (> 1: better)."""
    if first is None or last is None or first <= 0 or last <= 0:
        return None
    lower = any(token in row for token in LOWER_IS_BETTER) and 'rtf' not in row
    if row.startswith('experiments: simulated'):
        return None
    return first / last if lower else last / first


def acceptance(f_first, f_last):
    """Issue 13's checks (last commit against the first), None where a figure is missing."""
    def ratio(row):
        return improvement(row, f_first.get(row), f_last.get(row))

    def check(value, threshold, above=True):
        if value is None:
            return None
        return value >= threshold if above else value <= threshold
    rtfs = [v for k, v in f_last.items() if k.startswith('experiment ') and v is not None]
    # measured paired (the same conditions) where that section ran, else the separate runs
    real_time_ratio = f_last.get('paired: real time misses / floor 0-compute')
    if real_time_ratio is None:
        real_time_ratio = f_last.get('real time misses / floor 0-compute')
    return {
        'plant >= 2.5x faster (physics free)': (ratio('physics step free median us'),
                                                check(ratio('physics step free median us'), 2.5)),
        'controller >= 2x faster (step median)': (ratio('controller step median us'),
                                                  check(ratio('controller step median us'), 2.0)),
        'lock-step 1 process >= 1.5x': (ratio('lock-step periods/s (1 process)'),
                                        check(ratio('lock-step periods/s (1 process)'), 1.5)),
        "nodes' own overhead shrinks": (ratio('nodes own overhead us/period'),
                                        check(ratio('nodes own overhead us/period'), 1.0 + 1e-9)),
        'real time misses <= 1.5 x floor 0-compute': (real_time_ratio, check(real_time_ratio, 1.5, above=False)),
        'every experiment faster than real time (rtf recorded > 1)': (
            min(rtfs) if rtfs else None, (min(rtfs) > 1.0) if rtfs else None),
    }


def _cell(value):
    if value is None:
        return '-'
    if abs(value) >= 1000:
        return f'{value:,.0f}'.replace(',', ' ')
    if abs(value) >= 100:
        return f'{value:.0f}'
    if abs(value) >= 10:
        return f'{value:.1f}'
    return f'{value:.3g}' if abs(value) < 1 else f'{value:.2f}'


def print_table(labels, table, checks, stream=sys.stdout):
    width = max(len(row) for row in next(iter(table.values())))
    print(f"\n{'':<{width}}" + ''.join(f'{label[:14]:>16}' for label in labels)
          + f"{'x better':>10}", file=stream)
    rows = list(next(iter(table.values())))
    for row in rows:
        values = [table[label].get(row) for label in labels]
        if all(v is None for v in values):
            continue
        gain = improvement(row, values[0], values[-1]) if len(values) > 1 else None
        print(f'{row:<{width}}' + ''.join(f'{_cell(v):>16}' for v in values)
              + f"{(_cell(gain) + 'x') if gain is not None else '':>10}", file=stream)
    print(f'\nacceptance ({labels[-1]} against {labels[0]}):', file=stream)
    for name, (value, ok) in checks.items():
        verdict = '-' if ok is None else ('met' if ok else 'NOT met')
        print(f'  {name:<60}{_cell(value):>10}  {verdict}', file=stream)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('refs', nargs='+', help=f'commits (first = the reference); {WORKTREE} = this checkout')
    parser.add_argument('--sections', default=','.join(SECTIONS), help=f"comma list of: {', '.join(SECTIONS)}")
    parser.add_argument('--rounds', type=int, default=2, help='rounds of the short sections (compute, lockstep)')
    parser.add_argument('--long-rounds', type=int, default=1, help='rounds of realtime, floor, paired, experiments')
    parser.add_argument('--paired-chunks', type=int, default=6, help='section paired: chunks (half real, half 0-compute)')
    parser.add_argument('--realtime-seconds', type=float, default=60.0)
    parser.add_argument('--lockstep-seconds', type=float, default=4.0)
    parser.add_argument('--periods', type=int, default=5000, help='physics periods timed (compute)')
    parser.add_argument('--steps', type=int, default=20000, help='controller steps timed (compute)')
    parser.add_argument('--experiments', default='everything',
                        help="names (comma list), 'all' (the runner's) or 'everything' (default)")
    parser.add_argument('--experiments-short', action='store_true', help="the runner's --short runs")
    parser.add_argument('--animation', action='store_true', help='experiments: render animation.gif too')
    parser.add_argument('--output', default='compare.json')
    parser.add_argument('--log', default=None, help='the subprocesses\' output (default: next to --output)')
    parser.add_argument('--timeout', type=float, default=1200.0, help='s per subprocess')
    args = parser.parse_args(argv)
    sections = [s for s in args.sections.split(',') if s]
    unknown = [s for s in sections if s not in SECTIONS]
    if unknown:
        parser.error(f'unknown section(s) {unknown}; choose from {SECTIONS}')
    os.environ.setdefault('ROS_DOMAIN_ID', str(np.random.randint(1, 100)))
    log = args.log or os.path.splitext(args.output)[0] + '.log'
    open(log, 'w', encoding='utf-8').close()
    folder = tempfile.mkdtemp(prefix='lwr_compare_')
    try:
        trees, labels, modules = {}, [], {}
        for ref in args.refs:
            tree, label = extract(ref, folder)
            trees[label] = tree
            labels.append(label)
            modules[label] = imported_from(tree)
            print(f'[compare] {label}: {tree} (imports {modules[label][0]})', file=sys.stderr, flush=True)
        runs = {label: {s: [] for s in sections} for label in labels}
        plan = []
        for r in range(max(args.rounds, args.long_rounds)):
            for section in sections:
                if r < (args.rounds if section in SHORT_SECTIONS else args.long_rounds):
                    plan += [(r, section, label) for label in labels]     # interleaved: A, B, A, B
        started = time.monotonic()
        for i, (r, section, label) in enumerate(plan):
            print(f'[compare] {i + 1}/{len(plan)} round {r + 1} {section} {label} '
                  f'(load {os.getloadavg()[0]:.2f}, {time.monotonic() - started:.0f} s)',
                  file=sys.stderr, flush=True)
            result = run_one(section, trees[label], args, log)
            if 'error' in result:
                print(f'[compare]   {result["error"]}', file=sys.stderr, flush=True)
            runs[label][section].append(result)
        table = {label: figures(runs[label]) for label in labels}
        checks = acceptance(table[labels[0]], table[labels[-1]]) if len(labels) > 1 else {}
        print(f"\n{' vs '.join(labels)} on this machine, sections {', '.join(sections)}: medians of "
              f'{args.rounds} interleaved rounds (compute, lockstep), {args.long_rounds} of the others; '
              f'{time.monotonic() - started:.0f} s; load average now {[round(v, 2) for v in os.getloadavg()]}')
        print_table(labels, table, checks)
        out = {'refs': args.refs, 'labels': labels, 'trees_imported': modules, 'args': vars(args),
               'figures': table, 'acceptance': {k: {'value': v, 'met': ok} for k, (v, ok) in checks.items()},
               'runs': runs}
        with open(args.output, 'w', encoding='utf-8') as stream:
            json.dump(out, stream, indent=2)
        print(f'\nwritten {args.output} (subprocess output: {log})')
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
