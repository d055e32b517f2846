"""When the control periods of a real-time simulation are due (wall time). No ROS in here.

The simulator's wall-clock timer does not fire on time: each tick arrives some latency after its
nominal time (measured in-process at 1 kHz on the 2-core VM: p50 0.2 ms, p90 0.5 ms, p99 0.9 ms;
the executor is still busy with the previous period when the timer expires). Counting the periods
due by truncation against an anchor taken at one tick's arrival was wrong whenever that tick was
later than the next: the next tick, less late, found no period due and simulated nothing, and the
one after found two and skipped one. The simulator dropped ~30 periods per second that way, none
of them a full period late (benchmarks/bench_all.py, real time in-process, 20 s runs: 3.5-4.5 %
of the periods missed before, 1.2-3.5 % with this schedule; the runs scatter with the VM's load).

:class:`RealTimeSchedule` counts a tick for the period whose due time is *nearest* to it, so a
tick may be up to half a period earlier or later than the anchor tick was and still simulates
exactly one period. A tick that finds more than ``max_catch_up`` periods due skips ahead: the
simulated time falls behind the wall clock by the skipped periods (the published real-time factor
shows it). It then re-anchors half-way between the old phase and its own, so that both the ticks
that come on the old phase again and a backlog that lasts (the executor busy past each expiry,
the ticks as late as this one) are within half a period: one skip, not one per tick.

Measured and not taken (20 s runs, in-process, same machine): truncation against the earliest
tick phase seen (a timer never fires early), 1.5-5.2 % with a re-anchor at each skip (no better
within the scatter) and 11-18 % keeping the phase: when the loop's work exceeds a period for a
while, the ticks drift later tick after tick and each one beyond a period counts; catching
missed periods up closed loop (one more period each time the controller answers): 13 %, each
caught-up period makes the next ticks later. The misses that remain are that: the loop's work
(~0.85 ms of CPU per 1 ms period in one process) exceeding the period for a while.
"""
import math


class RealTimeSchedule:
    """Period ``steps + 1`` is due at ``anchor_wall + (steps + 1 - anchor_steps) * period``; a
    tick is for the period whose due time is nearest to it.

    ``period``: wall seconds per simulated period (control period / real-time factor).
    ``max_catch_up``: periods simulated in one tick at most (>= 1); beyond, skip ahead.
    """

    def __init__(self, period, max_catch_up=1):
        self.period = self._checked_period(period)
        if isinstance(max_catch_up, bool) or int(max_catch_up) != max_catch_up or max_catch_up < 1:
            raise ValueError(f'max_catch_up must be an integer >= 1, got {max_catch_up}')
        self.max_catch_up = int(max_catch_up)
        self.anchor_wall = None
        self.anchor_steps = 0
        self.skipped = 0                        # periods skipped ahead in all (never simulated)

    @staticmethod
    def _checked_period(period):
        period = float(period)
        if not (math.isfinite(period) and period > 0.0):
            raise ValueError(f'period must be finite and > 0, got {period}')
        return period

    def reset(self, period=None):
        """Forget the anchor (the next tick re-anchors); optionally a new wall period."""
        if period is not None:
            self.period = self._checked_period(period)
        self.anchor_wall = None

    def tick(self, now, steps):
        """At a timer tick at wall time ``now`` (s, monotonic) with ``steps`` periods simulated:
        (periods to simulate now, periods skipped now). The first tick anchors, one period due."""
        period = self.period
        if self.anchor_wall is None:
            self.anchor_wall, self.anchor_steps = now - period, steps
            return 1, 0
        x = (now - self.anchor_wall) / period
        # the period whose due time is nearest: tolerant of +-half a period of tick latency
        behind = self.anchor_steps + math.floor(x + 0.5) - steps
        if behind <= self.max_catch_up:
            return max(behind, 0), 0
        skipped = behind - self.max_catch_up
        self.skipped += skipped
        # re-anchor between the old phase and this tick's (offset: this tick's lateness against the
        # old phase, in periods): later ticks on either phase are then within half a period
        offset = x - math.floor(x)
        self.anchor_wall = now - (self.max_catch_up + 0.5 * offset) * period
        self.anchor_steps = steps
        return self.max_catch_up, skipped
