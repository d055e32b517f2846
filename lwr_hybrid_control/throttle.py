"""Things the 1 kHz loop does less often than every period: throttled logging that is cheap when
it throttles, and the check whether an optional topic has a listener.

rclpy's ``logger.warning(..., throttle_duration_sec=T)`` identifies its caller on every call, the
dropped ones too: a frame walk, ``inspect.getframeinfo`` and a file-system ``realpath`` per call,
~170 us on a warm core and over 1 ms on a cold one (measured in the 1 kHz loop with py-spy). In the
simulator's real-time loop that made every skipped period expensive enough to cause the next.
:class:`ThrottledLog` decides before rclpy is called: one dictionary lookup when it drops.
"""
import time

DEFAULT_PERIOD = 1.0        # s of wall time between two reports of one kind


class ThrottledLog:
    """At most one report per ``key`` and ``period`` (wall time) through ``node.get_logger()``.

    A report that follows dropped ones says how many it stands for. ``observers`` are called
    with ``(level, message)`` for every attempt, dropped or not (the tests read refusals there).
    """

    def __init__(self, node, period=DEFAULT_PERIOD):
        self._node = node
        self.period = float(period)
        self._due = {}
        self._dropped = {}
        self.observers = []

    def log(self, level, message, key, period=None):
        """Report ``message`` at ``level`` unless ``key`` was reported less than ``period`` ago;
        True if it was passed to rclpy."""
        for observer in self.observers:
            observer(level, message)
        now = time.monotonic()
        if now < self._due.get(key, -1.0):
            self._dropped[key] = self._dropped.get(key, 0) + 1
            return False
        self._due[key] = now + (self.period if period is None else period)
        dropped = self._dropped.pop(key, 0)
        if dropped:
            message = f'{message} [{dropped} more like it since the last report]'
        getattr(self._node.get_logger(), level)(message)
        return True

    def info(self, message, key, period=None):
        return self.log('info', message, key, period)

    def warning(self, message, key, period=None):
        return self.log('warning', message, key, period)

    def error(self, message, key, period=None):
        return self.log('error', message, key, period)


class Listened:
    """``publisher.get_subscription_count() > 0``, asked every ``every`` calls (the answer is
    cached in between: a new subscriber is served within ``every`` periods, 0.1 s at 1 kHz)."""

    def __init__(self, publisher, every=100):
        self._publisher = publisher
        self._every = int(every)
        self._countdown = 0
        self._listened = False

    def __call__(self):
        self._countdown -= 1
        if self._countdown <= 0:
            self._countdown = self._every
            self._listened = self._publisher.get_subscription_count() > 0
        return self._listened
