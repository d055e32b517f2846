"""How every executable of this package spins its nodes (one place, measured in
benchmarks/bench_all.py).

* rclpy's EventsExecutor: no wait-set rebuild per callback; the lock-step rate is ~3x that of the
  SingleThreadedExecutor on this stack. ``--executor single`` falls back to the classic one.
* ``spin_once`` in a loop rather than ``spin()``: the EventsExecutor's ``spin()`` does not return
  on SIGINT.
* The objects alive after start-up (models, messages, the rclpy entities: ~10^5) are frozen out
  of Python's cyclic garbage collector (``gc.freeze``); otherwise every full collection walks
  them all inside a 1 ms control period.
"""
import gc

from rclpy.executors import SingleThreadedExecutor

EXECUTORS = ('events', 'single')


def make_executor(kind='events', context=None):
    """An EventsExecutor (``events``, falling back if rclpy lacks it) or a SingleThreadedExecutor."""
    if kind not in EXECUTORS:
        raise ValueError(f'executor must be one of {", ".join(EXECUTORS)}, got {kind!r}')
    if kind == 'events':
        try:
            from rclpy.experimental import EventsExecutor
            return EventsExecutor(context=context)
        except ImportError:
            pass
    return SingleThreadedExecutor(context=context)


def settle_garbage_collector():
    """Collect once and move every object alive now out of the collector's generations."""
    gc.collect()
    gc.freeze()


def spin(executor, context, period=0.1):
    """Run ``executor`` until ``context`` shuts down (Ctrl-C raises KeyboardInterrupt here)."""
    settle_garbage_collector()
    while context.ok():
        executor.spin_once(timeout_sec=period)
