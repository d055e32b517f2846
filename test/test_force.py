"""PI force law (Eq. 7-9), the anti-windup rule of Sec. IV-B, fading, freezing, bumpless switching."""
import numpy as np
import pytest

from lwr_hybrid_control.force import ForceController
from numerics import EPS

# Eq. 7-9 are elementwise (no BLAS): each step rounds Δf (1), K_p Δf (1), K_i Δf dt (2), the
# integral's sum (1) and the output's (1), each by eps times the size of what it produces.

Z = np.array([False, False, True, False, False, False])
DT = 0.001


def make(kp=0.5, ki=10.0, limit=100.0, anti_windup=True, fade_time=0.2):
    return ForceController([kp] * 6, [ki] * 6, [limit] * 3 + [10.0] * 3, anti_windup, fade_time)


def wrench(z=0.0, **axes):
    w = np.zeros(6)
    w[2] = z
    for index, name in enumerate(('fx', 'fy', 'fz', 'mx', 'my', 'mz')):
        if name in axes:
            w[index] = axes[name]
    return w


def test_eq_7_to_9_numbers():
    force = make()
    measured, desired = wrench(3.0, fx=7.0), wrench(10.0, fx=1.0)   # x is not force-controlled
    out = force.step(measured, desired, Z, DT)
    # Δf = 3 − 10 = −7;  P = 0.5 · −7 = −3.5;  Δf^Int = 10 · −7 · 0.001 = −0.07
    np.testing.assert_allclose(force.wrench_error, [6.0, 0, -7.0, 0, 0, 0])
    np.testing.assert_allclose(force.integral, [0, 0, -0.07, 0, 0, 0], rtol=3 * EPS, atol=0)   # K_i Δf dt, + 0
    np.testing.assert_allclose(out, [0, 0, -3.57, 0, 0, 0], rtol=0, atol=3 * EPS * 3.57 + 3 * EPS * 0.07)
    out = force.step(measured, desired, Z, DT)
    np.testing.assert_allclose(out, [0, 0, -3.5 - 0.14, 0, 0, 0], rtol=0, atol=4 * EPS * 3.64)   # 2 steps
    out = force.step(wrench(12.0), desired, Z, 2 * DT)                # Δf = +2 for 2 ms
    np.testing.assert_allclose(out, [0, 0, 1.0 - 0.14 + 0.04, 0, 0, 0], rtol=0, atol=6 * EPS * 1.0 + 6 * EPS * 0.14)


def test_sign_no_contact_pushes_towards_the_plate():
    """F_d = +10 N z (the plate pushes up), no contact: Δf = −10, w_fc points down."""
    force = make()
    for _ in range(10):
        out = force.step(np.zeros(6), wrench(10.0), Z, DT)
    assert out[2] < -5.0
    # too much contact force: the robot backs off
    force.reset()
    assert force.step(wrench(15.0), wrench(10.0), Z, DT)[2] > 0


@pytest.mark.parametrize('integral, delta_f, zeroed', [
    (101.0, +5.0, True),     # Δf^Int > val_max ∧ Δf > 0 → Δf ← 0
    (101.0, -5.0, False),    # unwinding is allowed
    (-101.0, -5.0, True),    # Δf^Int < −val_max ∧ Δf < 0 → Δf ← 0
    (-101.0, +5.0, False),
    (100.0, +5.0, False),    # strict inequalities as printed
    (-100.0, -5.0, False),
    (50.0, +5.0, False),
])
def test_anti_windup_rule_exactly_as_printed(integral, delta_f, zeroed):
    force = make()
    force.step(np.zeros(6), np.zeros(6), Z, DT)          # establish the mask
    force.integral[2] = integral
    out = force.step(wrench(delta_f), np.zeros(6), Z, DT)
    if zeroed:   # zeroed Δf in both the P and the I term
        assert out[2] == integral
        assert force.integral[2] == integral
    else:
        # one step on an integral of ~100 N: 4 roundings of ~100, on either side
        assert out[2] == pytest.approx(0.5 * delta_f + integral + 10.0 * delta_f * DT, abs=8 * EPS * 105.0)
        assert force.integral[2] == pytest.approx(integral + 10.0 * delta_f * DT, abs=6 * EPS * 105.0)


def test_anti_windup_rule_per_axis_for_moments():
    force = make()
    mask = np.ones(6, dtype=bool)
    force.step(np.zeros(6), np.zeros(6), mask, DT)
    force.integral[:] = [0.0, 0.0, 0.0, 11.0, -11.0, 9.0]          # moment limit 10 Nm
    out = force.step(wrench(0.0, mx=1.0, my=-1.0, mz=1.0), np.zeros(6), mask, DT)
    np.testing.assert_allclose(out[3:], [11.0, -11.0, 9.0 + 0.5 + 0.01], rtol=6 * EPS)   # one step's roundings


def test_contact_loss_with_anti_windup_holds_the_output_near_val_max():
    force = make(ki=20.0)
    for _ in range(5000):                                          # 5 s without contact
        out = force.step(np.zeros(6), wrench(10.0), Z, DT)
    # the integral stops one increment past −val_max; Δf ← 0 removes the P term too
    assert -100.0 - 20.0 * 10.0 * DT <= force.integral[2] < -100.0
    assert out[2] == force.integral[2]


def test_without_anti_windup_the_integral_is_unbounded():
    force = make(ki=20.0, anti_windup=False)
    for _ in range(5000):
        out = force.step(np.zeros(6), wrench(10.0), Z, DT)
    # 5000 steps of 3 roundings each, every one below eps |final integral|
    assert force.integral[2] == pytest.approx(-20.0 * 10.0 * 5.0, rel=3 * 5000 * EPS)   # −1000 N ≫ val_max
    assert out[2] == pytest.approx(-1000.0 - 5.0, rel=3 * 5000 * EPS + 2 * EPS)


def test_leaving_axis_is_bumpless_and_fades_with_the_time_constant():
    force = make(fade_time=0.2)
    for _ in range(200):
        before = force.step(wrench(4.0), wrench(10.0), Z, DT)[2]
    none = np.zeros(6, dtype=bool)
    first = force.step(wrench(4.0), wrench(10.0), none, DT)[2]
    # decay = exp(−dt/τ) (2 roundings), times the integral (1), + the output's sum (1); rel 4 eps
    assert first == pytest.approx(before * np.exp(-DT / 0.2), rel=6 * EPS)   # continuous, then decaying
    for _ in range(199):
        out = force.step(wrench(4.0), wrench(10.0), none, DT)
    # 200 factors exp(−dt/τ), each rounded (the factor's 2 and the product's 1), vs exp(−1) (1)
    assert out[2] == pytest.approx(before * np.exp(-0.2 / 0.2), rel=3 * 200 * EPS + 3 * EPS)   # e⁻¹ after one τ
    for _ in range(800):
        out = force.step(wrench(4.0), wrench(10.0), none, DT)
    assert abs(out[2]) < abs(before) * np.exp(-4.9)
    assert np.all(out[[0, 1, 3, 4, 5]] == 0.0)


def test_entering_axis_is_bumpless():
    force = make()
    out = force.step(wrench(4.0), wrench(10.0), np.zeros(6, dtype=bool), DT)
    assert out[2] == 0.0
    out = force.step(wrench(4.0), wrench(10.0), Z, DT)       # the P term −3 would appear at once
    assert out[2] == pytest.approx(10.0 * -6.0 * DT, abs=6 * EPS * 0.06)   # only this step's integration
    for _ in range(100):
        out = force.step(wrench(4.0), wrench(10.0), Z, DT)
    assert out[2] == pytest.approx(0.5 * -6.0 + force.integral[2], abs=2 * EPS * abs(out[2]))     # Eq. 9 again


def test_freeze_holds_the_integral_and_drops_the_p_term_then_resumes_without_a_jump():
    force = make()
    for _ in range(100):
        force.step(wrench(4.0), wrench(10.0), Z, DT)
    held = force.integral[2]
    for _ in range(50):
        out = force.step(wrench(100.0), wrench(10.0), Z, DT, freeze=True)   # stale data ignored
        assert out[2] == held and force.integral[2] == held
    out = force.step(wrench(4.0), wrench(10.0), Z, DT)
    assert out[2] == pytest.approx(held + 10.0 * -6.0 * DT, abs=6 * EPS * abs(out[2]))   # one step's roundings


def test_gain_change_is_bumpless_and_reset_clears():
    force = make()
    for _ in range(100):
        before = force.step(wrench(4.0), wrench(10.0), Z, DT)[2]
    force.set_gains([2.0] * 6, [10.0] * 6, [100.0] * 3 + [10.0] * 3, True, 0.2)
    after = force.step(wrench(4.0), wrench(10.0), Z, DT)[2]
    # re-initialised integral (before − P, 1 rounding), one step (5) and the test's sum (1)
    assert after == pytest.approx(before + 10.0 * -6.0 * DT, abs=7 * EPS * abs(before))
    force.reset()
    assert np.all(force.integral == 0.0)
    with pytest.raises(ValueError, match='force_kp'):
        force.set_gains([-1.0] * 6, [10.0] * 6, [100.0] * 6, True, 0.2)
    with pytest.raises(ValueError, match='integral_limit'):
        ForceController([0.5] * 6, [1.0] * 6, [np.nan] * 6)


def test_rebase_keeps_the_physical_output():
    """The compliant frame turns so that the old z axis is the new x axis (P e_z = e_x)."""
    force = make()
    for _ in range(100):
        before = force.step(wrench(4.0), wrench(10.0), Z, DT).copy()
    P = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    G = np.zeros((6, 6))
    G[:3, :3] = G[3:, 3:] = P
    force.rebase(G)
    x_axis = np.array([True, False, False, False, False, False])
    after = force.step(wrench(fx=4.0), wrench(fx=10.0), x_axis, DT)
    np.testing.assert_array_equal(G @ before, [before[2], 0, 0, 0, 0, 0])     # a permutation: exact
    # re-initialised integral (1 rounding), one step (5) and the test's sum (1)
    np.testing.assert_allclose(after, G @ before + [10.0 * -6.0 * DT, 0, 0, 0, 0, 0], rtol=0,
                               atol=7 * EPS * abs(before[2]))


# ------------------------------------------------------------------ the P path's low-pass


def test_p_path_low_pass_filters_the_p_term_only():
    """w_fc = K_p LP(Δf) + K_i ∫Δf: after a step of the error the P term follows
    K_p Δf (1 − (1 − a)^n), a = 1 − exp(−2π f_c dt) (the first sample is taken as it is); the
    integral sees Δf unfiltered; a masked-out axis has no P term; a frozen law none either."""
    f_c = 20.0
    a = 1.0 - np.exp(-2.0 * np.pi * f_c * DT)
    force = ForceController([0.5] * 6, [10.0] * 6, [100.0] * 3 + [10.0] * 3, True, 0.2, p_cutoff=f_c)
    assert force.p_cutoff == f_c
    desired = wrench(10.0)
    force.step(wrench(10.0), desired, Z, DT)                    # Δf = 0: the filter starts at 0
    for n in range(1, 21):
        force.step(wrench(3.0, fx=5.0), desired, Z, DT)         # Δf = −7 along z from now on
        expected = 0.5 * -7.0 * (1.0 - (1.0 - a) ** n)
        # the recursion y += a (x − y): ~4 roundings per step of magnitudes <= 7, summed over n
        assert force.p_term[2] == pytest.approx(expected, abs=4 * n * EPS * 7.0)
        assert force.integral[2] == pytest.approx(10.0 * -7.0 * DT * n, abs=4 * n * EPS * 7.0)
        assert force.p_term[0] == 0.0                           # x is not force-controlled
    # 20 periods at 20 Hz: (1 - a)^20 = exp(-2 pi 20 0.02) = 0.081 of the step still missing
    assert abs(force.p_term[2]) < 0.5 * 7.0 * (1.0 - 0.08)
    np.testing.assert_array_equal(force.step(wrench(3.0), desired, Z, DT, freeze=True) - force.integral,
                                  np.zeros(6))                  # frozen: no P term


def test_p_path_low_pass_change_moves_nothing_at_once():
    """A change of the P path's corner changes only the filter's coefficient: the output of the
    next period is what the old corner would have produced there, to the filter's state."""
    runs = []
    for new_cutoff in (20.0, 5.0):
        force = ForceController([0.5] * 6, [10.0] * 6, [100.0] * 6, True, 0.2, p_cutoff=20.0)
        for _ in range(50):
            force.step(wrench(3.0), wrench(10.0), Z, DT)
        before = force.output.copy()
        force.set_gains([0.5] * 6, [10.0] * 6, [100.0] * 6, True, 0.2, p_cutoff=new_cutoff)
        runs.append(force.step(wrench(3.0), wrench(10.0), Z, DT) - before)
    # 50 periods at 20 Hz leave exp(-2 pi) = 0.2 % of the P step to come: the next period's change
    # is that remainder times a (20 Hz: 0.118, 5 Hz: 0.031) plus the integral's K_i Δf dt = -0.07 N
    for change in runs:
        assert abs(change[2] + 0.07) < 0.5 * 7.0 * np.exp(-2 * np.pi) * 0.12
    with pytest.raises(ValueError, match='force_p_filter_cutoff'):
        force.set_gains([0.5] * 6, [10.0] * 6, [100.0] * 6, True, 0.2, p_cutoff=-1.0)


def test_p_path_bypass_follows_the_input_and_hands_over_without_a_jump():
    """Axes in ``p_unfiltered`` (the bounded approach) take K_p Δf at once; when the bypass ends
    the low-pass goes on from that state: a constant error keeps its P term exactly."""
    force = ForceController([0.5] * 6, [0.0] * 6, [100.0] * 6, True, 0.2, p_cutoff=20.0)
    bypass = np.array([False, False, True, False, False, False])
    force.step(wrench(10.0), wrench(10.0), Z, DT)                 # Δf = 0
    force.step(wrench(3.0), wrench(10.0), Z, DT, p_unfiltered=bypass)
    assert force.p_term[2] == 0.5 * -7.0                          # unfiltered: exact
    for _ in range(5):                                            # the filter takes over
        force.step(wrench(3.0), wrench(10.0), Z, DT)
        assert force.p_term[2] == 0.5 * -7.0                      # y += a (x - y) with x = y
    force.step(wrench(10.0), wrench(10.0), Z, DT)                 # and filters from there on
    a = 1.0 - np.exp(-2.0 * np.pi * 20.0 * DT)
    assert force.p_term[2] == pytest.approx(0.5 * -7.0 * (1.0 - a), rel=8 * EPS)


def _reference_step(state, kp, ki, limit, fade_time, measured, desired, mask, dt, a, p_unfiltered):
    """Eq. 7-9 with the anti-windup rule and the fade, written out plainly (numpy, no caches):
    the law the cached steady path of ForceController.step must reproduce bit for bit."""
    integral, y = state
    delta_f = measured - desired
    delta_used = delta_f * mask
    beyond = (np.abs(integral) > limit) & (integral * delta_f > 0.0)
    delta_used[beyond] = 0.0
    y = y + (delta_used - y) * a
    y[p_unfiltered] = delta_used[p_unfiltered]
    p_term = kp * y * mask
    integral = integral + ki * (delta_used * dt)
    integral = integral * np.where(mask > 0.0, 1.0, np.exp(-dt / fade_time))
    return (integral, y), p_term + integral


def test_steady_periods_with_a_jittering_clock_are_the_plain_law_bit_for_bit():
    """The steady path's caches (the fade factor updated in place when only dt changes, the
    anti-windup test and the P path's bypass on floats) change no bit of the law: a clock whose
    period jitters by a few ns (dt changes every period), the anti-windup engaged on z, the
    bypass on z for the first periods, a free axis that fades (fails when a stale fade factor is
    kept across a change of dt: ~1e-9 N)."""
    rng = np.random.default_rng(3)
    kp, ki, limit = np.full(6, 0.4), np.full(6, 30.0), np.array([100.0, 100.0, 2.0, 10.0, 10.0, 10.0])
    force = ForceController(kp, ki, limit, True, 0.2, p_cutoff=20.0)
    mask = np.array([True, False, True, False, False, False])
    force.step(wrench(0.0), wrench(10.0), Z, DT)                    # structure set: z only
    force.step(wrench(0.0), wrench(10.0), mask, DT)                 # x enters: re-initialised
    force.integral[1] = 0.7                                         # a free axis still fading
    state = (force.integral.copy(), force._p_filter.output.copy())
    for k in range(300):
        dt = DT + 1e-9 * rng.standard_normal()                      # a clock's jitter
        measured = wrench(3.0 * rng.standard_normal(), fx=rng.standard_normal())
        desired = wrench(10.0, fx=0.5)
        bypass = np.array([False, False, k < 50, False, False, False])
        a = 1.0 - np.exp(-2.0 * np.pi * 20.0 * dt)
        state, expected = _reference_step(state, kp, ki, limit, 0.2, measured, desired, mask.astype(float), dt,
                                          a, bypass)
        output = force.step(measured, desired, mask, dt, p_unfiltered=bypass)
        assert np.array_equal(output, expected), (k, output - expected)
    assert abs(force.integral[2]) > limit[2]                        # the anti-windup was engaged
    assert 0.0 < force.integral[1] < 0.7 * np.exp(-250 * DT / 0.2)  # and the free axis faded
