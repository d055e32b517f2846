"""lwr_hybrid_control.throttle: at most one report per key and period, the count of the dropped
ones in the next report, and observers that see every attempt."""
from lwr_hybrid_control import throttle
from lwr_hybrid_control.throttle import ThrottledLog


class _Logger:
    def __init__(self):
        self.lines = []

    def warning(self, message):
        self.lines.append(('warning', message))

    def error(self, message):
        self.lines.append(('error', message))


class _Node:
    def __init__(self):
        self.logger = _Logger()

    def get_logger(self):
        return self.logger


def test_one_report_per_key_and_period_then_the_count_of_the_dropped(monkeypatch):
    clock = [100.0]
    monkeypatch.setattr(throttle.time, 'monotonic', lambda: clock[0])
    node = _Node()
    log = ThrottledLog(node, period=1.0)
    seen = []
    log.observers.append(lambda level, message: seen.append(message))
    assert log.warning('torques rejected: 6 values', key='torques') is True
    assert log.warning('torques rejected: 8 values', key='torques') is False
    assert log.warning('torques rejected: NaN', key='torques') is False
    assert log.error('disturbance rejected', key='disturbance') is True     # another key passes
    clock[0] += 0.999
    assert log.warning('torques rejected: 5 values', key='torques') is False
    clock[0] += 0.002
    assert log.warning('torques rejected: 9 values', key='torques') is True
    assert node.logger.lines == [
        ('warning', 'torques rejected: 6 values'),
        ('error', 'disturbance rejected'),
        ('warning', 'torques rejected: 9 values [3 more like it since the last report]')]
    assert len(seen) == 6                                   # every attempt, dropped or not
    clock[0] += 5.0
    assert log.warning('torques rejected: 4 values', key='torques', period=10.0) is True
    clock[0] += 5.0
    assert log.warning('torques rejected: 4 values', key='torques') is False  # its own period: 10 s
    assert node.logger.lines[-1] == ('warning', 'torques rejected: 4 values')


def test_listened_asks_the_publisher_every_n_calls():
    from lwr_hybrid_control.throttle import Listened

    class Publisher:
        def __init__(self):
            self.count, self.asked = 0, 0

        def get_subscription_count(self):
            self.asked += 1
            return self.count

    publisher = Publisher()
    listened = Listened(publisher, every=3)
    assert [listened() for _ in range(3)] == [False, False, False]
    assert publisher.asked == 1                      # the first call asks, the next two reuse it
    publisher.count = 2                              # a subscriber arrives: seen at the next ask
    assert [listened() for _ in range(4)] == [True, True, True, True]
    assert publisher.asked == 3                      # calls 4 and 7 asked
    publisher.count = 0                              # it leaves: two more calls still publish
    assert [listened() for _ in range(6)] == [True, True, False, False, False, False]
    assert publisher.asked == 5
