"""Things the 1 kHz loop does less often than every period: throttled logging that is cheap when
it throttles, a condition reported when it begins and when it ends (:class:`Episode`), and the
check whether an optional topic has a listener.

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

    def debug(self, message, key, period=None):
        return self.log('debug', message, key, period)

    def info(self, message, key, period=None):
        return self.log('info', message, key, period)

    def warning(self, message, key, period=None):
        return self.log('warning', message, key, period)

    def error(self, message, key, period=None):
        return self.log('error', message, key, period)


class Listened:
    """``publisher.get_subscription_count() > 0``, asked every ``every`` calls (the answer is
    cached in between: a new subscriber is served within ``every`` periods, 0.1 s at 1 kHz).
    ``count``: the question to ask instead (a callable returning the number of subscribers; the
    harness's publisher tap asks DDS's count without itself)."""

    def __init__(self, publisher, every=100, count=None):
        self._publisher = publisher
        self._count = count
        self._every = int(every)
        self._countdown = 0
        self._listened = False

    def __call__(self):
        self._countdown -= 1
        if self._countdown <= 0:
            self._countdown = self._every
            count = self._publisher.get_subscription_count if self._count is None else self._count
            self._listened = count() > 0
        return self._listened


class Episode:
    """A condition a user must act on, reported twice: once when it begins (a warning, after it
    has held for ``after`` s) and once when it ends (info, with how long it lasted). In between,
    and for episodes shorter than ``after``, nothing reaches the log above debug: the details of
    each occurrence belong at debug level (``ThrottledLog.debug``).

    ``update`` is one comparison when nothing changes (the 1 kHz loop calls it every period); the
    messages are built only when reported. ``now`` is any monotonic time in seconds (the caller's
    time base: wall or simulated)."""

    def __init__(self, node, after=0.0):
        self._node = node
        self.after = float(after)
        self.active = False         # reported as begun, not yet as ended
        self.count = 0              # episodes reported so far
        self._since = None          # the condition holds since (s), None while it does not

    def update(self, condition, now, begin, end):
        """``condition`` holding at ``now``; ``begin()`` -> the warning text, ``end(duration)`` ->
        the info text. True when something was reported."""
        if condition:
            if self.active:
                return False
            if self._since is None:
                self._since = now
            if now - self._since < self.after:
                return False
            self.active = True
            self.count += 1
            self._node.get_logger().warning(begin())
            return True
        started, self._since = self._since, None
        if not self.active:
            return False
        self.active = False
        self._node.get_logger().info(end(now - started))
        return True
