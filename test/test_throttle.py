"""lwr_hybrid_control.throttle: at most one report per key and period, the count of the dropped
ones in the next report, and observers that see every attempt; an Episode reported when it begins
and when it ends."""
from lwr_hybrid_control import throttle
from lwr_hybrid_control.throttle import Episode, ThrottledLog


class _Logger:
    def __init__(self):
        self.lines = []

    def warning(self, message):
        self.lines.append(('warning', message))

    def error(self, message):
        self.lines.append(('error', message))

    def info(self, message):
        self.lines.append(('info', message))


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


def test_episode_is_reported_when_it_begins_and_when_it_ends_once_each():
    node = _Node()
    episode = Episode(node, after=0.5)
    begin = lambda: 'frozen'                                  # noqa: E731
    end = lambda duration: f'resumed after {duration:.2f} s'  # noqa: E731
    assert not episode.update(False, 0.0, begin, end)
    assert not episode.update(True, 1.0, begin, end)          # holds since 1.0
    assert not episode.update(True, 1.499, begin, end)        # not yet for `after`
    assert episode.update(True, 1.5, begin, end) and episode.active
    for t in (1.6, 2.0, 9.0):                                 # goes on: nothing more
        assert not episode.update(True, t, begin, end)
    assert episode.update(False, 9.25, begin, end) and not episode.active
    assert not episode.update(False, 9.5, begin, end)
    assert node.logger.lines == [('warning', 'frozen'), ('info', 'resumed after 8.25 s')]
    assert episode.count == 1


def test_episode_shorter_than_after_is_not_reported_and_restarts_its_count():
    node = _Node()
    episode = Episode(node, after=0.5)
    calls = []
    begin = lambda: calls.append('built') or 'frozen'          # noqa: E731
    for t, condition in ((0.0, True), (0.4, True), (0.45, False), (0.5, True), (0.9, True)):
        episode.update(condition, t, begin, lambda d: 'resumed')
    assert node.logger.lines == [] and calls == []             # 0.4 s, then 0.4 s again: no report
    episode.update(True, 1.0, begin, lambda d: 'resumed')      # 0.5 s since 0.5
    assert node.logger.lines == [('warning', 'frozen')] and calls == ['built']
