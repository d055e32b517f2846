"""lwr_sim.pacing.RealTimeSchedule: which periods a real-time tick simulates (no ROS)."""
import re

import numpy as np
import pytest

from lwr_sim.pacing import RealTimeSchedule

P = 1e-3


def run(schedule, tick_times, steps=0):
    """Feed ticks, simulate what each asks for; (periods simulated per tick, skipped per tick)."""
    simulated, skipped = [], []
    for now in tick_times:
        n, s = schedule.tick(now, steps)
        steps += n
        simulated.append(n)
        skipped.append(s)
    return np.array(simulated), np.array(skipped)


def test_first_tick_simulates_one_period():
    schedule = RealTimeSchedule(P)
    assert schedule.tick(100.0, 7) == (1, 0)
    assert schedule.tick(100.0 + P, 8) == (1, 0)


def test_tick_latency_jitter_below_half_a_period_simulates_exactly_one_per_tick():
    """Ticks at nominal k*P plus a latency in [0, 0.49 P), in any order of lateness (the first,
    anchoring tick among the late ones): one period per tick, never a skip. The truncating rule
    this replaces simulated nothing at a tick earlier than the anchor tick and skipped at the next."""
    rng = np.random.default_rng(4)
    latency = rng.uniform(0.0, 0.49 * P, 5000)
    latency[0] = 0.48 * P                            # anchored on a late tick
    ticks = 50.0 + np.arange(5000) * P + latency
    simulated, skipped = run(RealTimeSchedule(P), ticks)
    assert simulated.tolist() == [1] * 5000
    assert skipped.sum() == 0


def test_the_case_the_truncating_rule_got_wrong():
    """Anchor tick 0.3 ms late, the next two 0.1 ms late: one period each (the old rule: 0, then
    two due -> one skipped)."""
    schedule = RealTimeSchedule(P)
    assert schedule.tick(0.0003, 0) == (1, 0)
    assert schedule.tick(0.0011, 1) == (1, 0)
    assert schedule.tick(0.0021, 2) == (1, 0)
    assert schedule.skipped == 0


def test_a_late_tick_skips_and_the_next_ticks_on_either_phase_simulate_one_each():
    """Ticks on time, then one 0.7 ms late: nearest to the next period's due time, so it counts
    two periods due and skips one (the price of the +-half-period tolerance: a tick more than
    half a period late is taken for the next one's). After it, ticks back on the old phase and
    ticks as late as it (a lasting backlog) both simulate one period each: one skip in all, not
    one per tick."""
    for later in (0.0, 0.0007):
        ticks = [0.0, 0.001, 0.002, 0.0037] + [0.004 + k * P + later for k in range(50)]
        schedule = RealTimeSchedule(P)
        simulated, skipped = run(schedule, ticks)
        assert simulated.tolist() == [1] * len(ticks), later
        assert skipped.tolist() == [0, 0, 0, 1] + [0] * 50, later
        assert schedule.skipped == 1


def test_a_stall_of_several_periods_skips_them():
    """rcl drops the timer fires missed in a 4.3 ms stall: the late tick simulates one period and
    skips the 4 that were due meanwhile; the ticks after it are on time."""
    ticks = [0.0, 0.001, 0.0063, 0.007, 0.008]
    simulated, skipped = run(RealTimeSchedule(P), ticks)
    assert simulated.tolist() == [1, 1, 1, 1, 1]
    assert skipped.tolist() == [0, 0, 4, 0, 0]


def test_catch_up_limit_greater_than_one():
    """max_catch_up 3 (a what-if: periods beyond the first run open loop on the held torque): a
    tick 2.2 ms late simulates the 3 due periods; 5.2 ms late: 3 simulated, 3 skipped."""
    schedule = RealTimeSchedule(P, max_catch_up=3)
    assert schedule.tick(0.0, 0) == (1, 0)
    assert schedule.tick(0.001, 1) == (1, 0)
    assert schedule.tick(0.0042, 2) == (3, 0)
    assert schedule.tick(0.005, 5) == (1, 0)
    assert schedule.tick(0.006, 6) == (1, 0)
    assert schedule.tick(0.0122, 7) == (3, 3)


def test_reset_re_anchors_with_a_new_period():
    schedule = RealTimeSchedule(P)
    run(schedule, [0.0, 0.001, 0.002])
    schedule.reset(period=P / 2)                      # real_time_factor 2
    assert schedule.period == P / 2
    simulated, skipped = run(schedule, 0.01 + np.arange(100) * P / 2, steps=3)
    assert simulated.tolist() == [1] * 100 and skipped.sum() == 0


@pytest.mark.parametrize('kwargs, message', [
    ({'period': 0.0}, 'period must be finite and > 0, got 0.0'),
    ({'period': float('nan')}, 'period must be finite and > 0, got nan'),
    ({'period': -1e-3}, 'period must be finite and > 0'),
    ({'period': P, 'max_catch_up': 0}, 'max_catch_up must be an integer >= 1, got 0'),
    ({'period': P, 'max_catch_up': 1.5}, 'max_catch_up must be an integer >= 1, got 1.5'),
    ({'period': P, 'max_catch_up': True}, 'max_catch_up must be an integer >= 1, got True'),
])
def test_bad_arguments_name_the_problem(kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        RealTimeSchedule(**kwargs)
    if 'max_catch_up' not in kwargs:
        with pytest.raises(ValueError, match='period must be finite'):
            RealTimeSchedule(P).reset(kwargs['period'])
