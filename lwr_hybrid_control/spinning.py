"""How every executable of this package spins its nodes (one place, measured in
benchmarks/bench_all.py).

* rclpy's EventsExecutor: no wait-set rebuild per callback; the lock-step rate is ~3x that of the
  SingleThreadedExecutor on this stack. ``--executor single`` falls back to the classic one.
* ``spin_once`` in a loop rather than ``spin()``: the EventsExecutor's ``spin()`` does not return
  on SIGINT.
* SIGINT and SIGTERM stop the loop through a flag (:class:`StopRequest`), never as an exception
  raised inside a callback or the clean-up: every executable exits 0 without a traceback on
  Ctrl-C, on the group's SIGINT a terminal or ``ros2 launch`` sends, and on SIGTERM.
* The objects alive after start-up (models, messages, the rclpy entities: ~10^5) are frozen out
  of Python's cyclic garbage collector (``gc.freeze``); otherwise every full collection walks
  them all inside a 1 ms control period.
"""
import gc
import signal
import sys

import rclpy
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


class StopRequest:
    """SIGINT and SIGTERM as a request to stop, not as an exception.

    rclpy's own handlers (``rclpy.init``'s default) turn a Ctrl-C into a KeyboardInterrupt raised
    wherever the interpreter happens to be: inside a subscription callback (the executor logs
    ``[FATAL] Exception in 'subscriptions' callback``), inside ``destroy_node`` during the clean-up
    (a terminal sends SIGINT to the whole process group and ``ros2 launch`` sends another one), or as
    a RuntimeError out of rclpy's message take. Here a signal only sets :attr:`signal`; the spin loop
    sees it within one ``spin_once`` timeout and the clean-up runs to its end, with further signals
    recorded and otherwise ignored. Use as a context manager: the previous handlers come back on
    exit unless ``keep`` (an executable's ``main``: SIGINT and SIGTERM are ignored from then on, so
    a second Ctrl-C while the interpreter exits, as ``ros2 launch`` sends after the terminal's,
    does not kill it with -2)."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self, keep=False):
        self.signal = None
        self.keep = keep
        self._previous = {}

    def _handle(self, signum, _frame):
        if self.signal is None:
            self.signal = signum

    @property
    def requested(self):
        return self.signal is not None

    def __enter__(self):
        for signum in self.SIGNALS:
            self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *_exc):
        for signum, handler in self._previous.items():
            # keep: SIG_IGN, not this handler: Python's finalisation puts SIG_DFL back for signals
            # with a Python handler (a Ctrl-C during it killed the process: exit code -2 / 130)
            signal.signal(signum, signal.SIG_IGN if self.keep else handler)
        self._previous.clear()
        return False


def spin_until(executor, running, period=0.1):
    """``executor.spin_once`` while ``running()`` is true (the default loop of :func:`run`)."""
    while running():
        executor.spin_once(timeout_sec=period)


def run(make_nodes, args=None, executor='events', loop=spin_until, startup_errors=(), name='node',
        keep_signal_handlers=True):
    """The ``main`` of every long-running executable of this package; returns the exit code.

    rclpy is initialised without its signal handlers (:class:`StopRequest` takes SIGINT and
    SIGTERM), ``make_nodes()`` builds the nodes, which are spun by ``loop(executor, running)``
    until a signal or a shutdown of the context, then destroyed. Exit code 0 after a signal or a
    shutdown, without a traceback; 1 when ``make_nodes`` raises one of ``startup_errors`` (a
    parameter refused at start-up: its reason is printed, ``name: cannot start: ...``). The signal
    handlers stay installed afterwards (the process is about to exit; see :class:`StopRequest`)
    unless ``keep_signal_handlers`` is false."""
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    code = 0
    nodes, spinner = [], None
    with StopRequest(keep=keep_signal_handlers) as stop:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        context = rclpy.get_default_context()
        try:
            made = make_nodes()
            nodes = list(made) if isinstance(made, (list, tuple)) else [made]
            spinner = make_executor(executor)
            for node in nodes:
                spinner.add_node(node)
            settle_garbage_collector()
            loop(spinner, lambda: context.ok() and not stop.requested)
        except ExternalShutdownException:
            pass
        except startup_errors as error:
            if not stop.requested:
                print(f'{name}: cannot start: {error}', file=sys.stderr, flush=True)
                code = 1
        finally:
            if spinner is not None:
                spinner.shutdown(timeout_sec=1.0)
            for node in nodes:
                node.destroy_node()
            rclpy.try_shutdown()
    return code
