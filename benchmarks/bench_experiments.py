"""The experiments' real-time factor with their recording: wall time against simulated time, per phase.

Runs experiments of the runner (``python -m lwr_hybrid_control.experiment``) in this process, as
the runner does (one rclpy context, lock-step on simulated time, every output written), and times
each phase of each run from outside (functions of the package wrapped here; the package's code is
not changed):

  setup      building harness.System (the nodes, their parameters, the recording subscriptions)
  loop       System.run_until: the lock-step closed loop, recording every chosen topic and the
             3D scene samples (the per-period cost)
  mcap       experiment.write_mcap: the recording.mcap files (topics + the scene's TF and markers)
  plot       the matplotlib figure(s)
  animation  experiment.write_animation: the off-screen rendered animation.gif (--no-animation
             skips it: then no GIF is written)
  other      the rest of the run (evaluation, metrics.json, closing the nodes)

Simulated time = the sum over every harness.System the experiment built of its simulator's time
(invariance builds eight). ``rtf_loop`` = simulated / loop wall time; ``rtf_recorded`` = simulated /
(setup + loop + mcap): the experiment with its recording, > 1 is faster than real time;
``rtf_total`` = simulated / the whole run (plots and animation too).

    python benchmarks/bench_experiments.py [NAMES...|all|everything] [--short] [--no-animation]
        [--output bench_experiments.json]

``all`` = the runner's 'all' (Sec. V); ``everything`` (default) = every experiment of ``--list``,
transitions, insertion and invariance included. The package imported is the first on sys.path
(PYTHONPATH): benchmarks/compare.py runs this with an extracted commit first; the JSON says which
(``modules``). Figures depend on the machine's load (the load average is recorded).
"""
import argparse
import contextlib
import json
import os
import sys
import tempfile
import time

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('MPLBACKEND', 'Agg')

PHASES = ('setup', 'loop', 'mcap', 'plot', 'animation')


class PhaseTimer:
    """Wall time per phase, summed over the calls of the wrapped functions; the plants of the
    systems built."""

    def __init__(self, profiler=None, profiled=()):
        self.seconds = dict.fromkeys(PHASES, 0.0)
        self.systems = []
        self._depth = 0
        self.profiler, self.profiled = profiler, tuple(profiled)   # cProfile of these phases only

    def wrap(self, phase, function, register=False):
        def timed(*args, **kwargs):
            outermost = self._depth == 0     # a phase inside another (a plot in the mcap?) counts once
            self._depth += 1
            profiling = outermost and self.profiler is not None and phase in self.profiled
            if profiling:
                self.profiler.enable()
            start = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                if profiling:
                    self.profiler.disable()
                self._depth -= 1
                if outermost:
                    self.seconds[phase] += time.perf_counter() - start
                if register and args:
                    # the plant only: a System kept alive keeps its recording, its scene samples and
                    # its nodes' objects, and later experiments ran ~25 % slower for the GC's sake
                    self.systems.append(args[0].sim.physics)
        timed.__wrapped__ = function
        return timed

    def sim_time(self):
        return sum(float(physics.time) for physics in self.systems)

    def periods(self):
        return sum(int(physics.steps) for physics in self.systems)


@contextlib.contextmanager
def instrumented(timer, animation=True):
    """Wrap the phases' functions (module attributes, restored after)."""
    from lwr_hybrid_control import experiment, harness
    # write_mcap was _write_mcap before 9471929 (compare.py runs older trees with this script)
    write_mcap = 'write_mcap' if hasattr(experiment, 'write_mcap') else '_write_mcap'
    patches = [(harness.System, '__init__', timer.wrap('setup', harness.System.__init__, register=True)),
               (harness.System, 'run_until', timer.wrap('loop', harness.System.run_until)),
               (experiment, write_mcap, timer.wrap('mcap', getattr(experiment, write_mcap))),
               (experiment, 'plot', timer.wrap('plot', experiment.plot))]
    if animation:
        patches.append((experiment, 'write_animation', timer.wrap('animation', experiment.write_animation)))
    else:
        patches.append((experiment, 'write_animation', lambda system, path: False))
    for module_name in ('transitions_experiment', 'insertion_experiment'):
        with contextlib.suppress(ImportError):
            module = __import__(f'lwr_hybrid_control.{module_name}', fromlist=['_'])
            for name in dir(module):
                if name.startswith('plot') and callable(getattr(module, name)):
                    patches.append((module, name, timer.wrap('plot', getattr(module, name))))
    saved = [(owner, name, getattr(owner, name)) for owner, name, _ in patches]
    for owner, name, replacement in patches:
        setattr(owner, name, replacement)
    try:
        yield
    finally:
        for owner, name, original in saved:
            setattr(owner, name, original)


def names_of(selection):
    from lwr_hybrid_control import experiment
    if selection in (['everything'], []):
        return list(experiment.EXPERIMENTS)
    if selection == ['all']:
        return list(experiment.ALL)
    return list(selection)


def run_experiments(names, short=False, animation=True, output_dir=None, log=sys.stderr,
                    profiler=None, profiled=()):
    """-> {name: figures} (see the module's docstring), every output written to ``output_dir``
    (a temporary folder if None)."""
    import rclpy
    from lwr_hybrid_control import experiment as ex
    from rclpy.logging import LoggingSeverity
    results = {}
    with tempfile.TemporaryDirectory(prefix='bench_experiments_') as scratch:
        output = output_dir or scratch
        context = rclpy.Context()
        rclpy.init(context=context)
        ex._set_node_log_level(LoggingSeverity.WARN)
        try:
            for name in names:
                experiment = ex.EXPERIMENTS[name]
                if short:
                    experiment = ex.shortened(experiment)
                timer = PhaseTimer(profiler, profiled)
                load = os.getloadavg()[0]
                with instrumented(timer, animation):
                    start, cpu0 = time.perf_counter(), time.process_time()
                    metrics, problems = ex.run(experiment, context, output, progress=False)
                    total, cpu = time.perf_counter() - start, time.process_time() - cpu0
                sim = timer.sim_time()
                periods = timer.periods()
                seconds = dict(timer.seconds)
                seconds['other'] = max(0.0, total - sum(seconds.values()))
                recorded = seconds['setup'] + seconds['loop'] + seconds['mcap']
                entry = {
                    'sim_time_s': round(sim, 6), 'periods': periods, 'systems': len(timer.systems),
                    'wall_s': {k: round(v, 4) for k, v in seconds.items()}, 'wall_total_s': round(total, 4),
                    'wall_recorded_s': round(recorded, 4), 'cpu_total_s': round(cpu, 4),
                    'rtf_loop': round(sim / seconds['loop'], 4) if seconds['loop'] > 0 else None,
                    'rtf_recorded': round(sim / recorded, 4) if recorded > 0 else None,
                    'rtf_total': round(sim / total, 4) if total > 0 else None,
                    'loop_us_per_period': round(seconds['loop'] / periods * 1e6, 2) if periods else None,
                    'passed': not problems, 'problems': problems, 'load_average_before': round(load, 2)}
                results[name] = entry
                print(f"[bench_experiments] {name:<24} sim {sim:6.2f} s  loop {seconds['loop']:6.2f} s  "
                      f"mcap {seconds['mcap']:5.2f} s  total {total:6.2f} s  rtf recorded "
                      f"{entry['rtf_recorded']}  {'pass' if not problems else 'FAIL'}", file=log, flush=True)
        finally:
            rclpy.shutdown(context=context)
    return results


def totals(results):
    """Sums over the experiments (simulated and wall seconds) and the overall factors."""
    sim = sum(r['sim_time_s'] for r in results.values())
    out = {'sim_time_s': round(sim, 4)}
    for phase in PHASES + ('other',):
        out[f'wall_{phase}_s'] = round(sum(r['wall_s'][phase] for r in results.values()), 4)
    out['wall_recorded_s'] = round(sum(r['wall_recorded_s'] for r in results.values()), 4)
    out['wall_total_s'] = round(sum(r['wall_total_s'] for r in results.values()), 4)
    out['rtf_loop'] = round(sim / out['wall_loop_s'], 4) if out['wall_loop_s'] else None
    out['rtf_recorded'] = round(sim / out['wall_recorded_s'], 4) if out['wall_recorded_s'] else None
    out['rtf_total'] = round(sim / out['wall_total_s'], 4) if out['wall_total_s'] else None
    out['slowest_rtf_recorded'] = min((r['rtf_recorded'] for r in results.values()
                                       if r['rtf_recorded'] is not None), default=None)
    return out


def print_table(results, stream=sys.stdout):
    print(f"  {'experiment':<24}{'sim s':>7}{'setup':>7}{'loop':>7}{'mcap':>6}{'plot':>6}{'anim':>6}"
          f"{'total':>7}{'us/per':>8}{'rtf rec':>8}{'rtf tot':>8}", file=stream)
    for name, r in results.items():
        w = r['wall_s']
        print(f"  {name:<24}{r['sim_time_s']:>7.2f}{w['setup']:>7.2f}{w['loop']:>7.2f}{w['mcap']:>6.2f}"
              f"{w['plot']:>6.2f}{w['animation']:>6.2f}{r['wall_total_s']:>7.2f}"
              f"{r['loop_us_per_period'] or 0:>8.0f}{r['rtf_recorded'] or 0:>8.2f}{r['rtf_total'] or 0:>8.2f}",
              file=stream)


def modules():
    import lwr_hybrid_control
    import lwr_sim
    return {'lwr_hybrid_control': lwr_hybrid_control.__file__, 'lwr_sim': lwr_sim.__file__}


def profile(names, short, animation, top, output, phases=('loop',)):
    """cProfile of the chosen phases of the runs (inflated by the profiler): the functions of
    most self time, µs per simulated period."""
    import cProfile
    import pstats
    profiler = cProfile.Profile()
    results = run_experiments(names, short=short, animation=animation, profiler=profiler,
                              profiled=phases)
    profiler.dump_stats(os.path.splitext(output)[0] + '.pstats')
    periods = sum(r['periods'] for r in results.values()) or 1
    stats = pstats.Stats(profiler)
    rows = []
    for (filename, line, function), (calls, _, self_time, cumulative, _) in stats.stats.items():
        rows.append({'function': f'{os.path.basename(filename)}:{line}:{function}',
                     'calls_per_period': round(calls / periods, 3),
                     'self_us_per_period': round(self_time / periods * 1e6, 2),
                     'cumulative_us_per_period': round(cumulative / periods * 1e6, 2)})
    rows.sort(key=lambda row: -row['self_us_per_period'])
    print(f"cProfile of the {'+'.join(phases)} phase(s), {periods} periods; us per period "
          '(inflated by the profiler)')
    print(f"  {'self':>7} {'cum':>8} {'calls':>6}  function")
    for row in rows[:top]:
        print(f"  {row['self_us_per_period']:>7.1f} {row['cumulative_us_per_period']:>8.1f} "
              f"{row['calls_per_period']:>6.2f}  {row['function']}")
    print_table(results)
    with open(output, 'w', encoding='utf-8') as stream:
        json.dump({'modules': modules(), 'experiments': results, 'periods': periods,
                   'top_self': rows[:top],
                   'top_cumulative': sorted(rows, key=lambda row: -row['cumulative_us_per_period'])[:top]},
                  stream, indent=2)
    return 0


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('names', nargs='*', default=['everything'],
                        help="experiments, 'all' (the runner's) or 'everything' (default: every one)")
    parser.add_argument('--short', action='store_true', help="the runner's --short runs")
    parser.add_argument('--no-animation', action='store_true', help='skip the animation.gif rendering')
    parser.add_argument('--output', default='bench_experiments.json', help='JSON result file')
    parser.add_argument('--keep', default=None, help='folder for the experiments\' outputs (default: a temporary one)')
    parser.add_argument('--profile', type=int, default=0, metavar='N',
                        help='cProfile the runs and print the N functions of most self time (per period)')
    parser.add_argument('--profile-phases', default='loop',
                        help=f"comma list of the phases profiled, of: {', '.join(PHASES)} (default loop)")
    args = parser.parse_args(argv)
    names = names_of(args.names)
    if args.profile:
        return profile(names, args.short, not args.no_animation, args.profile, args.output,
                       tuple(args.profile_phases.split(',')))
    load0 = [round(v, 2) for v in os.getloadavg()]
    results = run_experiments(names, short=args.short, animation=not args.no_animation,
                              output_dir=args.keep)
    out = {'modules': modules(), 'short': args.short, 'animation': not args.no_animation,
           'load_average_start': load0, 'load_average_end': [round(v, 2) for v in os.getloadavg()],
           'experiments': results, 'totals': totals(results)}
    print_table(results)
    t = out['totals']
    print(f"  all: sim {t['sim_time_s']:.1f} s, wall with recording {t['wall_recorded_s']:.1f} s "
          f"(rtf {t['rtf_recorded']}), total {t['wall_total_s']:.1f} s; slowest rtf recorded "
          f"{t['slowest_rtf_recorded']}; load {load0} -> {out['load_average_end']}")
    with open(args.output, 'w', encoding='utf-8') as stream:
        json.dump(out, stream, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
