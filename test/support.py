"""Helpers shared by the node-level test files (not a test module)."""
import numpy as np
import rclpy.impl.rcutils_logger as rcutils_logger

from lwr_hybrid_control import experiment as ex

# rclpy skips the frames of the files in ``_internal_callers`` when it identifies the caller of a
# throttled log message, so the extra frame of LogSpy's wrapper does not merge the nodes' call sites
rcutils_logger._internal_callers.append(__file__)


class LogSpy:
    """Records what a node logs and passes it on: every attempt of its throttled reports
    (``node._log``, lwr_hybrid_control.throttle.ThrottledLog, before it drops repeats) and
    everything that reaches its rclpy logger (a throttled report that got through is recorded
    twice; the tests look for words, they do not count)."""

    def __init__(self, node):
        self._logger = node.get_logger()
        self.records = []
        node.get_logger = lambda: self
        throttled = getattr(node, '_log', None)
        if throttled is not None:
            throttled.observers.append(lambda level, message: self.records.append((level, str(message))))

    def _record(level):
        def log(self, message, *args, **kwargs):
            self.records.append((level, str(message)))
            return getattr(self._logger, level)(message, *args, **kwargs)
        return log

    debug, info, warning, warn, error = (_record('debug'), _record('info'), _record('warning'),
                                         _record('warn'), _record('error'))
    del _record

    def __getattr__(self, name):
        return getattr(self._logger, name)

    def texts(self, level='warning'):
        """Messages logged at ``level``."""
        return [text for kind, text in self.records if kind == level]

    def since(self, index, levels=('warning', 'warn', 'error')):
        """Messages at ``levels`` logged after record ``index``."""
        return [text for level, text in self.records[index:] if level in levels]


def sample(system, t_end, dt, probe, run):
    """Run to ``t_end`` in steps of ``dt`` with ``run(system, t)``; (times, [probe() after each])."""
    times, values = [], []
    t = system.sim_time
    while t < t_end - 1e-9:
        t = min(t + dt, t_end)
        run(system, t)
        times.append(system.sim_time)
        values.append(probe())
    return np.array(times), values


# --- the force-z set-up of Sec. V-C shared by the closed-loop, fault and bad-input tests
START = np.array(ex.START)                      # Table I, S = (-0.4, 0, 0.7)
PLATE = [-0.25, 0.0, 0.66, 0.0, 0.0, 0.0]       # the table below S (force-z experiment)
PRESS_STIFFNESS = [1500.0, 1500.0, 500.0, 200.0, 200.0, 200.0]   # Table II, force along z
Z_FORCE = [0, 0, 1, 0, 0, 0]
FORCE = 10.0                                    # N, Sec. V-C
PRESS_SIM = {'surface_enabled': True, 'surface_friction': ex.SURFACE_FRICTION, 'surface_pose': PLATE}


def press_controller(**overrides):
    """Controller parameters of the press: s = z, Table II stiffness, the experiments' gains, and
    the unbounded approach (max_approach_speed 0: the tool touches within 0.5 s, which the
    timelines of these scenarios assume; the bounded approach has its own tests,
    test_approach.py)."""
    values = {'selection_vector': Z_FORCE, 'stiffness': PRESS_STIFFNESS, 'max_approach_speed': 0.0,
              **ex.FORCE_GAINS}
    values.update(overrides)
    return values
