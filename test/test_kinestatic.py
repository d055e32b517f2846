"""Kinestatic filtering, paper Sec. III-IV: the worked example (Eqs. 17-25), properties, the filter."""
import itertools
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lwr_hybrid_control import kinestatic as kin
from lwr_hybrid_control import spatial
from numerics import (EPS, assert_close, cond, inverse_error, inverse_error_matrix, log3_bound, norm, product_error,
                      projector_error)

I6 = np.eye(6)
INSERTION = [1, 1, 0, 1, 1, 0]  # Eq. 17: motion along and about z, wrench in the x-y plane
TABLE_I = {'S': (-0.4, 0.0, 0.7), '1': (-0.1, 0.2, 0.6), '2': (-0.2, 0.0, 0.3), '3': (-0.2, -0.2, 0.5)}
ALL_SELECTIONS = [list(bits) for bits in itertools.product((0, 1), repeat=6)]
PROPERTY_SETTINGS = settings(max_examples=150, deadline=None)


def e(i):
    return I6[:, i].copy()


def inv(M):
    return np.linalg.inv(M)


def rot(axis, angle):
    axis = np.asarray(axis, dtype=float)
    return spatial.exp3(axis / np.linalg.norm(axis) * angle)


# ------------------------------------------------------------------ hypothesis strategies

selections = st.lists(st.integers(0, 1), min_size=6, max_size=6)
# Delta is non-degenerate exactly when s pairs each translation with its rotation (see below).
paired_selections = st.lists(st.integers(0, 1), min_size=3, max_size=3).map(lambda h: h + h)
quaternions = st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(
    lambda q: np.linalg.norm(q) > 0.1)
rotations = quaternions.map(spatial.quaternion_to_matrix)
translations = st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3).map(np.array)
vectors6 = st.lists(st.floats(-5.0, 5.0), min_size=6, max_size=6).map(np.array)
length_scales = st.floats(0.05, 5.0)


# ------------------------------------------------------------------ the worked example


def test_eq17_task_model_of_the_insertion_selection_vector():
    B, a = kin.task_model(INSERTION)
    np.testing.assert_array_equal(B, np.column_stack([e(2), e(5)]))  # B = {T_3, T_6}
    # The paper prints a with columns e1..e4 (Eq. 17); the wrenches consistent with the task and
    # with Eqs. 18 and 21 are f_x, f_y, m_x, m_y: e1, e2, e4, e5.
    np.testing.assert_array_equal(a, np.column_stack([e(0), e(1), e(3), e(4)]))
    np.testing.assert_array_equal(B.T @ a, np.zeros((2, 4)))  # reciprocal: zero work (0/1 entries: exact)
    P_B, P_a = kin.projector(B, 'identity'), kin.projector(a, 'identity')
    sel_B, sel_a = kin.selection_matrix_filters(INSERTION)
    np.testing.assert_array_equal(sel_B, np.diag([0, 0, 1, 0, 0, 1]))  # Eq. 18
    np.testing.assert_array_equal(sel_a, np.diag([1, 1, 0, 1, 1, 0]))  # Eq. 18
    # in the compliant frame itself the kinestatic filters coincide with Eq. 18
    assert_close(P_B, sel_B, projector_error(B, np.eye(6)), 'P_B')
    assert_close(P_a, sel_a, projector_error(a, np.eye(6)), 'P_a')


def eq21(d):
    P_B = np.zeros((6, 6))
    P_B[1, 5] = -d
    P_B[2, 2], P_B[2, 4] = 1.0, -d
    P_B[5, 5] = 1.0
    P_a = np.zeros((6, 6))
    P_a[0, 0] = P_a[1, 1] = P_a[3, 3] = P_a[4, 4] = 1.0
    P_a[4, 2] = d
    P_a[5, 1] = d
    return P_B, P_a


def eq22_23(d):
    n = d * d + 1.0
    P_B = np.zeros((6, 6))
    P_B[1, 1], P_B[1, 5], P_B[5, 1], P_B[5, 5] = d * d / n, -d / n, -d / n, 1.0 / n
    P_B[2, 2] = 1.0
    P_a = np.zeros((6, 6))
    P_a[0, 0] = P_a[3, 3] = P_a[4, 4] = 1.0
    P_a[1, 1], P_a[1, 5], P_a[5, 1], P_a[5, 5] = 1.0 / n, d / n, d / n, d * d / n
    return P_B, P_a


DISTANCES = [0.3, 1.0, 2.0, -1.5, 7.0]


@pytest.mark.parametrize('d', DISTANCES)
def test_eq20_matches_the_papers_L_for_a_translation_along_x(d):
    L = np.array([[0, 0, 0], [0, 0, -d], [0, d, 0]], dtype=float)
    K, G = kin.twist_transform(np.eye(3), [d, 0, 0]), kin.wrench_transform(np.eye(3), [d, 0, 0])
    np.testing.assert_array_equal(K, np.block([[np.eye(3), L], [np.zeros((3, 3)), np.eye(3)]]))
    np.testing.assert_array_equal(G, np.block([[np.eye(3), np.zeros((3, 3))], [L, np.eye(3)]]))
    assert_close(G, inv(K).T, inverse_error(K), 'G = K⁻ᵀ')


@pytest.mark.parametrize('d', DISTANCES)
def test_eq21_kinestatic_filters_after_a_translation_along_x(d):
    B, a = kin.task_model(INSERTION)
    K, G = kin.twist_transform(np.eye(3), [d, 0, 0]), kin.wrench_transform(np.eye(3), [d, 0, 0])
    P_B, P_a = kin.projector(B, 'identity'), kin.projector(a, 'identity')
    P_B_tr = K @ P_B @ inv(K)  # Eq. 19
    P_a_tr = G @ P_a @ inv(G)  # Eq. 19
    expected_B, expected_a = eq21(d)
    for P_tr, X, P, Y, expected, what in ((P_B_tr, K, P_B, B, expected_B, 'B'), (P_a_tr, G, P_a, a, expected_a, 'a')):
        # X P X⁻¹: P's and inv(X)'s errors through the other factors, the products, eq21's ±d
        bound = (norm(X) * projector_error(Y, np.eye(6)) * norm(inv(X)) + norm(X) * norm(P) * inverse_error(X)
                 + product_error(X, P, inv(X)) + EPS * abs(d))
        assert_close(P_tr, expected, bound, f'Eq. 19 {what}')
        # The same filters come out of Eq. 13 applied to the transformed model KB, Ga with the
        # transformed metrics of Eq. 15 (Psi' = K^-T Psi K^-1): Eq. 19 is Eq. 13 in the new frame.
        assert_close(kin.projector(X @ Y, inv(X).T @ inv(X)), expected, projector_bound(P_tr, X) + EPS * abs(d),
                     f'Eq. 13 {what}')
    # a sign error in the coupling would show here
    assert not np.allclose(P_B_tr, eq21(-d)[0])


@pytest.mark.parametrize('d', DISTANCES)
def test_eq22_23_transformed_selection_matrix_filters(d):
    """Eqs. 22-23 ("d^2/d^2+1" read as d^2/(d^2+1)): the Euclidean projectors onto the transformed
    subspaces, i.e. Eq. 13 with the untransformed identity metric on KB and Ga."""
    B, a = kin.task_model(INSERTION)
    K, G = kin.twist_transform(np.eye(3), [d, 0, 0]), kin.wrench_transform(np.eye(3), [d, 0, 0])
    expected_B, expected_a = eq22_23(d)
    P_B_tr = kin.projector(K @ B, 'identity')
    P_a_tr = kin.projector(G @ a, 'identity')
    # eq22_23 itself: d², d² + 1 and a division: 3 eps on entries <= 1
    bound_B, bound_a = projector_error(K @ B, np.eye(6)) + 3 * EPS, projector_error(G @ a, np.eye(6)) + 3 * EPS
    assert_close(P_B_tr, expected_B, bound_B, 'Eq. 22')
    assert_close(P_a_tr, expected_a, bound_a, 'Eq. 23')
    assert_close(P_B_tr, P_B_tr.T, 2 * bound_B, 'P_B symmetric')  # orthogonal, symmetric projectors
    # They differ from the invariant filters of Eq. 21 ...
    assert not np.allclose(P_B_tr, eq21(d)[0])
    # ... and Eq. 19 applied literally to I - S = B B^T gives back Eq. 21, not Eq. 22.
    sel_B, sel_a = kin.selection_matrix_filters(INSERTION)
    assert_close(K @ sel_B @ inv(K), eq21(d)[0], norm(K) * inverse_error(K) + product_error(K, sel_B, inv(K)),
                 'K (I − S) K⁻¹')


@pytest.mark.parametrize('d', DISTANCES)
def test_eq24_25_elementary_rotation_about_y_after_the_translation(d):
    K = kin.twist_transform(np.eye(3), [d, 0, 0])
    T5_prime = K @ e(4)
    np.testing.assert_array_equal(T5_prime, [0, 0, d, 0, 1, 0])     # a column of K: one non-zero term each
    kinestatic_B, _ = eq21(d)
    selection_B, _ = eq22_23(d)
    B, _ = kin.task_model(INSERTION)
    P_B = kin.projector(B, 'identity')
    P_B_tr = K @ P_B @ inv(K)
    bound = ((norm(K) * projector_error(B, np.eye(6)) * norm(inv(K)) + norm(K) * norm(P_B) * inverse_error(K)
              + product_error(K, P_B, inv(K))) * norm(T5_prime) + product_error(P_B_tr, T5_prime))
    assert_close(P_B_tr @ T5_prime, np.zeros(6), bound, 'Eq. 24')
    assert_close(kinestatic_B @ T5_prime, np.zeros(6), product_error(kinestatic_B, T5_prime), 'Eq. 21 T5')
    P_sel = kin.projector(K @ B, 'identity')
    assert_close(P_sel @ T5_prime, [0, 0, d, 0, 0, 0],
                 projector_error(K @ B, np.eye(6)) * norm(T5_prime) + product_error(P_sel, T5_prime), 'Eq. 25')
    assert_close(selection_B @ T5_prime, [0, 0, d, 0, 0, 0], (3 * EPS + product_error(selection_B, T5_prime)),
                 'Eq. 22 T5')


# ------------------------------------------------------------------ properties


def transformed(selection, R, d, metric='identity'):
    """Kinestatic filters of the task moved by (R, d), computed in the new frame by Eq. 13 with the
    metrics transformed by Eq. 15 -- independently of K P K^-1."""
    B, a = kin.task_model(selection)
    K, G = kin.twist_transform(R, d), kin.wrench_transform(R, d)
    M = kin.metric_matrix(metric)
    return (kin.projector(K @ B, inv(K).T @ M @ inv(K)),
            kin.projector(G @ a, inv(G).T @ M @ inv(G)), K, G)


def projector_bound(P, K):
    """Rounding of P = X (Xᵀ W X)⁻¹ Xᵀ W, W = K⁻ᵀ K⁻¹ formed from inv(K): W is relatively
    accurate to 2 · 6 eps cond(K) (two backward-stable inverses), the Gram solve loses
    cond(Xᵀ W X) <= cond(W) = cond(K)² (6 eps cond(K)² |P|), the products around it add 6 eps
    |P| each: 6 eps (cond(K)² + 2 cond(K) + 3) |P|. (cond(K) <= 14 for |d| <= 2√3 m.)"""
    kappa = cond(K)
    return 6 * EPS * (kappa ** 2 + 2 * kappa + 3) * norm(P)


@PROPERTY_SETTINGS
@given(selections, rotations, translations)
def test_projectors_are_idempotent_and_complementary(selection, R, d):
    B, a = kin.task_model(selection)
    P_B, P_a = kin.projector(B, 'identity'), kin.projector(a, 'identity')
    for P, X in ((P_B, B), (P_a, a)):
        e = projector_error(X, I6)
        assert_close(P @ P, P, 2 * norm(P) * e + e + product_error(P, P), 'P P (Σ_c)')
    # In Sigma_c with the identity metric the two filters split R^6: P_B + P_a = I.
    assert_close(P_B + P_a, I6, projector_error(B, I6) + projector_error(a, I6) + EPS * 2, 'P_B + P_a')
    P_B_tr, P_a_tr, K, G = transformed(selection, R, d)
    error = {'B': projector_bound(P_B_tr, K), 'a': projector_bound(P_a_tr, G)}
    for P, e in ((P_B_tr, error['B']), (P_a_tr, error['a'])):
        assert_close(P @ P, P, 2 * norm(P) * e + e + product_error(P, P), 'P P')
    # In any frame the twist filter and the transposed wrench filter are complementary
    # (G P_a G^-1 = K^-T P_a K^T), and they annihilate each other.
    assert_close(P_B_tr + P_a_tr.T, I6, error['B'] + error['a'] + EPS * (norm(P_B_tr) + norm(P_a_tr)), 'P_B + P_aᵀ')
    assert_close(P_a_tr.T @ P_B_tr, np.zeros((6, 6)), norm(P_a_tr) * error['B'] + norm(P_B_tr) * error['a']
                 + product_error(P_a_tr.T, P_B_tr), 'P_aᵀ P_B')
    # the consistent subspaces are the transformed ones
    for P, X, e in ((P_B_tr, K @ B, error['B']), (P_a_tr, G @ a, error['a'])):
        assert_close(P @ X, X, e * norm(X) + product_error(P, X) + 2 * norm(P) * product_error(K, B), 'P X')


def test_p_b_plus_p_a_is_not_identity_once_the_frame_is_translated():
    P_B_tr, P_a_tr, _, _ = transformed(INSERTION, np.eye(3), [1.0, 0.0, 0.0])
    assert not np.allclose(P_B_tr + P_a_tr, I6)  # so the relation is P_B + P_a^T = I


@PROPERTY_SETTINGS
@given(selections, rotations, translations, vectors6, vectors6)
def test_filtered_twist_and_wrench_do_no_work(selection, R, d, twist, wrench):
    B, a = kin.task_model(selection)
    T_B = kin.projector(B, 'identity') @ twist
    w_a = kin.projector(a, 'identity') @ wrench
    # Eq. 14: T_B^T w_a = 0, to the filters' rounding times the other vector, and the product's
    P_B, P_a = kin.projector(B, 'identity'), kin.projector(a, 'identity')
    bound = (projector_error(B, I6) * norm(twist) * norm(w_a) + projector_error(a, I6) * norm(wrench) * norm(T_B)
             + norm(w_a) * product_error(P_B, twist) + norm(T_B) * product_error(P_a, wrench) + product_error(T_B, w_a))
    assert_close(T_B @ w_a, 0.0, bound, 'T_Bᵀ w_a')
    P_B_tr, P_a_tr, K, G = transformed(selection, R, d)
    T, w = P_B_tr @ twist, P_a_tr @ wrench
    bound = (projector_bound(P_B_tr, K) * norm(twist) * norm(w) + projector_bound(P_a_tr, G) * norm(wrench) * norm(T)
             + norm(w) * product_error(P_B_tr, twist) + norm(T) * product_error(P_a_tr, wrench) + product_error(T, w))
    assert_close(T @ w, 0.0, bound, 'Tᵀ w')


@PROPERTY_SETTINGS
@given(selections, rotations, translations, vectors6, vectors6)
def test_kinestatic_filters_are_invariant(selection, R, d, twist, wrench):
    """Filtering the transformed command with the transformed filter = transforming the filtered
    command (Eqs. 15, 19)."""
    B, a = kin.task_model(selection)
    P_B, P_a = kin.projector(B, 'identity'), kin.projector(a, 'identity')
    P_B_tr, P_a_tr, K, G = transformed(selection, R, d)
    for P_tr, P, X, v in ((P_B_tr, P_B, K, twist), (P_a_tr, P_a, G, wrench)):
        bound = (projector_bound(P_tr, X) * norm(X) * norm(v) + product_error(P_tr, X, v)
                 + product_error(X, P, v) + norm(X) * norm(P) * 6 * EPS * norm(v))
        assert_close(P_tr @ (X @ v), X @ (P @ v), bound, 'P\' X v')
    # Eq. 19; inv(K) accurate to 6 eps cond(K) |K⁻¹|
    bound = projector_bound(P_B_tr, K) + norm(K) * norm(P_B) * 6 * EPS * cond(K) * norm(inv(K)) + product_error(
        K, P_B, inv(K))
    assert_close(P_B_tr, K @ P_B @ inv(K), bound, 'Eq. 19')


def test_delta_metric_is_usable_exactly_when_translations_pair_with_rotations():
    for selection in ALL_SELECTIONS:
        paired = selection[:3] == selection[3:]
        B, a = kin.task_model(selection)
        if paired:
            kin.projector(B, 'delta')
            kin.projector(a, 'delta')
        else:  # then neither B nor a is empty, and Delta is degenerate on both
            with pytest.raises(ValueError, match='degenerate'):
                kin.projector(B, 'delta')
            with pytest.raises(ValueError, match='degenerate'):
                kin.projector(a, 'delta')


@PROPERTY_SETTINGS
@given(paired_selections, rotations, translations, vectors6, vectors6)
def test_delta_metric_filters_are_invariant_without_transforming_the_metric(
        selection, R, d, twist, wrench):
    """Delta is preserved by rigid transforms (K^T Delta K = Delta), so Eq. 13 with Delta on the
    transformed model is already the transformed filter."""
    B, a = kin.task_model(selection)
    K, G = kin.twist_transform(R, d), kin.wrench_transform(R, d)
    # K's entries ([d]x R: 3 roundings of |d| |R|, R from a quaternion: 16 eps) and the product
    K_error = 3 * EPS * norm(d) * norm(R) + 16 * EPS * (1 + norm(d))
    assert_close(K.T @ kin.DELTA @ K, kin.DELTA, 2 * norm(K) * K_error + product_error(K.T, kin.DELTA, K), 'Kᵀ Δ K')
    P_B, P_a = kin.projector(B, 'delta'), kin.projector(a, 'delta')
    e_B = projector_error(B, kin.DELTA)
    assert_close(P_B @ P_B, P_B, 2 * norm(P_B) * e_B + e_B + product_error(P_B, P_B), 'P P (Δ)')
    P_B_tr, P_a_tr = kin.projector(K @ B, 'delta'), kin.projector(G @ a, 'delta')
    # the transformed model K B carries K's error, a relative change K_error / |K| of the basis:
    # P moves by cond(Gram) times it, the factor projector_error already puts on its 6 eps, so
    # that bound is scaled by (1 + K_error / (6 eps |K|))
    for P_tr, P, X, Y, v, what in ((P_B_tr, P_B, K, B, twist, 'B'), (P_a_tr, P_a, G, a, wrench, 'a')):
        e_tr = projector_error(X @ Y, kin.DELTA) * (1 + K_error / EPS / norm(X) / 6)
        bound = (e_tr * norm(X) * norm(v) + norm(P_tr) * K_error * norm(v) + product_error(P_tr, X, v)
                 + norm(X) * projector_error(Y, kin.DELTA) * norm(v) + K_error * norm(P) * norm(v)
                 + product_error(X, P, v))
        assert_close(P_tr @ (X @ v), X @ (P @ v), bound, f'invariance (Δ) {what}')
    T, w = P_B_tr @ twist, P_a_tr @ wrench
    e_B_tr = projector_error(K @ B, kin.DELTA) * (1 + K_error / EPS / norm(K) / 6)
    e_a_tr = projector_error(G @ a, kin.DELTA) * (1 + K_error / EPS / norm(G) / 6)
    assert_close(T @ w, 0.0, e_B_tr * norm(twist) * norm(w) + e_a_tr * norm(wrench) * norm(T) + product_error(T, w)
                 + norm(w) * product_error(P_B_tr, twist) + norm(T) * product_error(P_a_tr, wrench), 'Tᵀ w (Δ)')
    # same result as the identity metric with the transformed metric of Eq. 15
    assert_close(P_B_tr, transformed(selection, R, d)[0], e_B_tr + projector_bound(P_B_tr, K), 'Δ = Eq. 15')


def _transform_grid():
    yield 'translation x', np.eye(3), np.array([1.0, 0.0, 0.0])
    yield 'translation y', np.eye(3), np.array([0.0, 1.0, 0.0])
    yield 'translation z', np.eye(3), np.array([0.0, 0.0, 1.0])
    yield 'rotation z 45', rot([0, 0, 1], np.pi / 4), np.zeros(3)
    yield 'rotation x 90', rot([1, 0, 0], np.pi / 2), np.zeros(3)
    yield 'rotation + translation', rot([1, 1, 0], 0.7), np.array([0.3, -0.5, 0.2])


def _invariance_violations(make_filter):
    """(selection, transform, elementary twist index, error) where the filter made in the new
    frame disagrees with transforming the filtered command."""
    found = []
    for selection in ALL_SELECTIONS:
        B, _ = kin.task_model(selection)
        P_B = kin.projector(B, 'identity')
        for name, R, d in _transform_grid():
            K = kin.twist_transform(R, d)
            P_new = make_filter(selection, B, K)
            # rounding of both sides: the new filter's (bounded as Eq. 13 with the transformed
            # metric, projector_bound, also for the others: they are not more exact) and the products
            bound = (projector_bound(P_new, K) * norm(K) + product_error(P_new, K) + product_error(K, P_B)
                     + norm(K) * projector_error(B, I6))
            for i in range(6):
                error = np.abs(P_new @ (K @ e(i)) - K @ (P_B @ e(i))).max()
                if error > bound:
                    found.append((tuple(selection), name, i, error))
    return found


def test_selection_matrix_filter_breaks_invariance_counterexample_search():
    # Kinestatic filter (Eq. 13 + Eq. 15 in the new frame): no violation anywhere on the grid.
    kinestatic = _invariance_violations(
        lambda s, B, K: kin.projector(K @ B, inv(K).T @ inv(K)))
    assert kinestatic == []
    # Selection-matrix approach, transformed as in Eq. 22 (Euclidean projector on KB).
    selection = _invariance_violations(lambda s, B, K: kin.projector(K @ B, 'identity'))
    assert selection, 'expected the selection-matrix filter to break invariance'
    assert ((1, 1, 0, 1, 1, 0), 'translation x', 4, pytest.approx(1.0, abs=1e-12)) in selection  # Eq. 25, d = 1
    # Rotations are orthogonal: the non-invariance comes from translations only.
    assert all(name.startswith('translation') or '+' in name for _, name, _, _ in selection)
    # Using the diagonal selection matrix unchanged in a rotated frame is not invariant either.
    naive = _invariance_violations(lambda s, B, K: kin.selection_matrix_filters(s)[0])
    assert any(name == 'rotation z 45' for _, name, _, _ in naive)


# ------------------------------------------------------------------ transforms


def test_twist_transform_is_the_rigid_body_velocity_map():
    rng = np.random.default_rng(5)
    for _ in range(20):
        R = spatial.quaternion_to_matrix(rng.normal(size=4))
        o_c, point = rng.normal(size=3), rng.normal(size=3)
        v_c, w_c = rng.normal(size=3), rng.normal(size=3)  # twist in Sigma_c at o_c
        w = R @ w_c
        v_point = R @ v_c + np.cross(w, point - o_c)  # velocity of the body point at `point`
        K, r = kin.twist_transform(R, o_c - point), o_c - point
        # K = [R, [r]x R; 0, R] (its entries: 3 roundings of |r| |R|), K x, and the test's R v + w x r
        bound = 3 * EPS * norm(r) * norm(R) * norm(w_c) + product_error(K, np.r_[v_c, w_c]) + product_error(
            R, v_c) + product_error(R, w_c) + 3 * EPS * norm(w) * norm(r) + EPS * norm(v_point)
        assert_close(K @ np.r_[v_c, w_c], np.r_[v_point, w], bound, 'K twist')
        f_c, m_c = rng.normal(size=3), rng.normal(size=3)  # wrench in Sigma_c about o_c
        m_point = R @ m_c + np.cross(o_c - point, R @ f_c)
        G = kin.wrench_transform(R, o_c - point)
        bound = 3 * EPS * norm(r) * norm(R) * norm(f_c) + product_error(G, np.r_[f_c, m_c]) + product_error(
            R, f_c) + product_error(R, m_c) + 3 * EPS * norm(r) * norm(f_c) + EPS * norm(m_point)
        assert_close(G @ np.r_[f_c, m_c], np.r_[R @ f_c, m_point], bound, 'G wrench')


def test_change_wrench_frame():
    # a 10 N force along z of a sensor frame sitting at (1, 0, 0) rotated 90 deg about z
    R_from, p_from = rot([0, 0, 1], np.pi / 2), np.array([1.0, 0.0, 0.0])
    # R_from (exp3 of π/2: 6 eps entries) applied to f, r x f: 3 products, on |f| = 10 (|r| = 1)
    bound = (6 * EPS + 3 * 3 * EPS) * 10.0 * 2 + EPS * 11.0
    w = kin.change_wrench_frame([0, 0, 10, 0, 0, 0], R_from, p_from, np.eye(3), np.zeros(3))
    assert_close(w, [0, 0, 10, 0, -10, 0], bound, 'm = r x f')  # m = r x f
    w = kin.change_wrench_frame([10, 0, 0, 0, 0, 1], R_from, p_from, np.eye(3), np.zeros(3))
    assert_close(w, [0, 10, 0, 0, 0, 1 + 10], bound, 'm = r x f + m')
    rng = np.random.default_rng(6)
    for _ in range(20):
        frames = [(spatial.quaternion_to_matrix(rng.normal(size=4)), rng.normal(size=3))
                  for _ in range(3)]
        wrench = rng.normal(size=6)
        via = kin.change_wrench_frame(kin.change_wrench_frame(wrench, *frames[0], *frames[1]),
                                      *frames[1], *frames[2])
        # each change: two 3x3 rotations (R_toᵀ R_from, 16 eps entries from quaternion_to_matrix
        # each) and a moment r x f (|r| <= |p_from| + |p_to|): 3 steps' worth of (|R| rounding + lever)
        lever = max(norm(p) for _, p in frames) * 2
        step = (2 * 16 * EPS + 2 * 9 * EPS) * norm(wrench) * (1 + lever) * (1 + lever) + 6 * EPS * lever * norm(wrench)
        assert_close(via, kin.change_wrench_frame(wrench, *frames[0], *frames[2]), 3 * step, 'via')
        back = kin.change_wrench_frame(kin.change_wrench_frame(wrench, *frames[0], *frames[1]),
                                       *frames[1], *frames[0])
        assert_close(back, wrench, 2 * step, 'back')


def test_pseudo_twist_and_wrench_scaling():
    p_ref, R_ref = np.array([0.1, 0.2, 0.3]), rot([1, 2, 3], 0.4)
    R = rot([0, 0, 1], 0.5) @ R_ref  # 0.5 rad about base z
    T = kin.pseudo_twist(p_ref, R_ref, [0.2, 0.2, 0.3], R, 0.25)
    # the difference (1 eps |p|), log3 of R R_refᵀ (R from exp3 products: 2 × 24 + 9 eps entries) × 0.25
    assert_close(T, [0.1, 0, 0, 0, 0, 0.125], EPS * 0.3 + 0.25 * log3_bound(0.5, 57 * EPS), "w' = p w")  # Eq. 16
    np.testing.assert_array_equal(kin.pseudo_wrench([1, 2, 3, 4, 5, 6], 2.0), [1, 2, 3, 2, 2.5, 3])   # / 2: exact
    np.testing.assert_array_equal(kin.wrench_from_pseudo([1, 2, 3, 2, 2.5, 3], 2.0), [1, 2, 3, 4, 5, 6])
    # power is unit-invariant: T'^T w' = T^T w
    twist, wrench = np.array([1.0, 2, 3, 4, 5, 6]), np.array([6.0, 5, 4, 3, 2, 1])
    pseudo_t = np.r_[twist[:3], 0.3 * twist[3:]]
    assert pseudo_t @ kin.pseudo_wrench(wrench, 0.3) == pytest.approx(   # 0.3 x and / 0.3: 2 eps each term
        twist @ wrench, abs=product_error(pseudo_t, wrench) + product_error(twist, wrench) + 2 * EPS * 91.0)


@PROPERTY_SETTINGS
@given(translations, rotations, translations, rotations, length_scales)
def test_pose_pseudo_twist_round_trip(p_ref, R_ref, p, R, scale):
    T = kin.pseudo_twist(p_ref, R_ref, p, R, scale)
    p_back, R_back = kin.pose_from_pseudo_twist(p_ref, R_ref, T, scale)
    assert_close(p_back, p, 2 * EPS * (norm(p) + norm(p_ref)), 'p')        # (p − p_ref) + p_ref
    angle = np.linalg.norm(T[3:]) / scale
    if angle < np.pi - 1e-6:  # log3 is ambiguous at pi
        # R R_refᵀ (16 eps rotations, 9 eps product), log3 (1/sin θ: up to 10⁶), × s / s (2 eps),
        # exp3 (24 eps, |∂ exp3| <= 1) and the product with R_ref (9 eps)
        rotation_vector = log3_bound(angle, 2 * 16 * EPS + 9 * EPS) + 2 * EPS * angle
        assert_close(R_back, R, rotation_vector + 24 * EPS + 9 * EPS, 'R')
        # and back: R_back's entries off by that, through log3 again, times s
        again = log3_bound(angle, rotation_vector + 24 * EPS + 9 * EPS + 16 * EPS + 9 * EPS)
        assert_close(kin.pseudo_twist(p_ref, R_ref, p_back, R_back, scale), T,
                     scale * (rotation_vector + again) + 2 * EPS * (norm(p) + norm(p_ref)), 'T')


def base_projector_error(f):
    """Rounding of KinestaticFilter.P_B_base = K P_B K⁻¹ (Eq. 19): P_B's (numerics.projector_error)
    and inv(K)'s through the other factors, and the product's."""
    d = (f.compliant_position - f.reference_position) / f.length_scale
    K = kin.twist_transform(f.compliant_rotation, d)
    # componentwise: |K| |K⁻¹| and |K| |P_B| |δK⁻¹| grow as the lever |d| / s, not as its cube
    return (projector_error(f.B, kin.metric_matrix(f.metric_name)) * norm(np.abs(K) @ np.abs(inv(K)))
            + norm(np.abs(K) @ np.abs(f.P_B) @ inverse_error_matrix(K)) + product_error(K, f.P_B, inv(K)))


def filter_pose_bound(f, position, rotation):
    """(position, rotation) rounding of f.filter_pose: T = [p − p_ref; s log3(R R_refᵀ)] (a
    difference, a 3x3 product, log3), P_B_base T, then p_ref + T[:3] and exp3(T[3:] / s) R_ref
    (exp3: 24 eps, |∂ exp3| <= 1; the product: 9 eps)."""
    p_ref, R_ref, scale = f.reference_position, f.reference_rotation, f.length_scale
    angle = np.linalg.norm(spatial.log3(np.asarray(rotation) @ R_ref.T))
    T = kin.pseudo_twist(p_ref, R_ref, position, rotation, scale)
    delta_T = EPS * (norm(position) + norm(p_ref)) + scale * log3_bound(angle, 24 * EPS)
    filtered = f.P_B_base @ T
    delta = norm(f.P_B_base) * delta_T + base_projector_error(f) * norm(T) + product_error(f.P_B_base, T)
    return (delta + EPS * (norm(p_ref) + norm(filtered)),
            delta / scale + 24 * EPS + 9 * EPS + EPS * norm(filtered) / scale)


def wrench_filter_error(f):
    """Rounding of f's wrench filter S⁻¹ P_a S, S = diag(1, 1, 1, 1/s, 1/s, 1/s) (Eq. 16)."""
    S = np.diag([1.0, 1.0, 1.0] + [1.0 / f.length_scale] * 3)
    return (norm(inv(S)) * projector_error(f.a, kin.metric_matrix(f.metric_name)) * norm(S)
            + norm(f.P_a) * norm(S) * inverse_error(S) + product_error(inv(S), f.P_a, S))


# ------------------------------------------------------------------ KinestaticFilter


def make_filter(selection, reference=TABLE_I['S'], R_ref=np.eye(3), **kwargs):
    f = kin.KinestaticFilter(selection, **kwargs)
    f.set_reference(reference, R_ref)
    return f


def test_filter_attributes():
    f = kin.KinestaticFilter(INSERTION, compliant_position=(1, 2, 3), length_scale=0.5)
    np.testing.assert_array_equal(f.selection_vector, INSERTION)
    np.testing.assert_array_equal(f.P_B, np.diag([0, 0, 1, 0, 0, 1]))
    np.testing.assert_array_equal(f.P_a, np.diag([1, 1, 0, 1, 1, 0]))
    assert f.B.shape == (6, 2) and f.a.shape == (6, 4)
    assert f.length_scale == 0.5 and f.reference_position is None
    with pytest.raises(ValueError):
        f.P_B[0, 0] = 1.0  # cached matrices are read-only


@pytest.mark.parametrize('axis', [0, 1, 2])
def test_filter_pose_force_axis_keeps_the_reference_value(axis):
    """Fig. 5: with s = e_axis and Sigma_c = base the commanded path keeps S on that axis."""
    selection = [0] * 6
    selection[axis] = 1
    f = make_filter(selection)
    R_goal = rot([0.2, -0.3, 1.0], 0.3)  # any constant orientation
    f_rot = make_filter(selection, R_ref=R_goal)
    for name in ('1', '2', '3'):
        goal = np.array(TABLE_I[name])
        position, rotation = f.filter_pose(goal, np.eye(3))
        expected = goal.copy()
        expected[axis] = TABLE_I['S'][axis]
        bound_p, bound_R = filter_pose_bound(f, goal, np.eye(3))
        assert_close(position, expected, bound_p, 'p')
        assert_close(rotation, np.eye(3), bound_R, 'R')
        position, rotation = f_rot.filter_pose(goal, R_goal)
        bound_p, bound_R = filter_pose_bound(f_rot, goal, R_goal)
        assert_close(position, expected, bound_p, 'p (R_goal)')
        assert_close(rotation, R_goal, bound_R, 'R (R_goal)')


def test_filter_pose_rotated_compliant_frame_constrains_the_rotated_axis():
    R_c = rot([0, 0, 1], np.pi / 4)
    n = R_c[:, 0]  # x_c in base axes = (1, 1, 0)/sqrt(2)
    f = make_filter([1, 0, 0, 0, 0, 0], compliant_rotation=R_c, compliant_position=TABLE_I['S'])
    start = np.array(TABLE_I['S'])
    for name in ('1', '2', '3'):
        goal = np.array(TABLE_I[name])
        position, _ = f.filter_pose(goal, np.eye(3))
        step = position - start
        # the filter's rounding (and the step's difference) along unit axes (R_c: 6 eps entries)
        bound = filter_pose_bound(f, goal, np.eye(3))[0] + EPS * norm(position) + 2 * 6 * EPS * norm(goal - start)
        assert step @ n == pytest.approx(0.0, abs=bound)
        assert step @ R_c[:, 1] == pytest.approx((goal - start) @ R_c[:, 1], abs=bound)
        assert step[2] == pytest.approx(goal[2] - start[2], abs=bound)
    # the base x axis alone is not what is constrained
    position, _ = f.filter_pose(start + [0.1, 0, 0], np.eye(3))
    assert_close(position - start, [0.05, -0.05, 0],
                 filter_pose_bound(f, start + [0.1, 0, 0], np.eye(3))[0] + EPS * norm(position) + 6 * EPS * 0.1, 'x')


@pytest.mark.parametrize('d', [0.1, 0.5, -0.3])
def test_filter_pose_translated_compliant_frame_couples_rotation_and_translation(d):
    """The T'_5 case as poses: insertion task, Sigma_c at d along x from the tool point."""
    p_ref = np.array(TABLE_I['S'])
    o_c = p_ref + [d, 0, 0]
    f = make_filter(INSERTION, reference=p_ref, compliant_position=o_c)
    assert_close(f.P_B_base, eq21(d)[0], base_projector_error(f), 'P_B_base')
    G = kin.wrench_transform(np.eye(3), [d, 0, 0])
    assert_close(f.P_a_base, eq21(d)[1], norm(G) * projector_error(f.a, I6) * norm(inv(G)) + norm(G) * norm(f.P_a)
                 * inverse_error(G) + product_error(G, f.P_a, inv(G)), 'P_a_base')
    theta = 1e-2
    # Forbidden: the body turns about the compliant y axis through o_c -> filtered to the
    # reference (Eq. 24; exact for the pseudo-twist, the O(theta^3) rest is sin(t) - t).
    Ry = rot([0, 1, 0], theta)
    goal = o_c + Ry @ (p_ref - o_c)
    position, rotation = f.filter_pose(goal, Ry)
    bound_p, bound_R = filter_pose_bound(f, goal, Ry)
    # the expected value's own rounding: sin θ − θ cancels to 1.7e-7 (eps θ), times d, + p_ref
    assert_close(position, p_ref + [0, 0, d * (np.sin(theta) - theta)], bound_p + 2 * EPS * theta * abs(d)
                 + EPS * norm(p_ref), 'p (Eq. 24)')
    assert_close(rotation, np.eye(3), bound_R, 'R (Eq. 24)')
    # whereas the selection matrix used in base axes would let d*sin(theta) along z through (Eq. 25)
    sel_B, _ = kin.selection_matrix_filters(INSERTION)
    T = kin.pseudo_twist(p_ref, np.eye(3), goal, Ry, 1.0)
    assert (sel_B @ T)[2] == pytest.approx(d * np.sin(theta), abs=EPS * norm(goal) + 2 * EPS * abs(d) * theta)
    # Allowed: turning about the compliant z axis through o_c passes (to first order in theta).
    Rz = rot([0, 0, 1], theta)
    goal = o_c + Rz @ (p_ref - o_c)
    position, rotation = f.filter_pose(goal, Rz)
    bound_p, bound_R = filter_pose_bound(f, goal, Rz)
    assert_close(rotation, Rz, bound_R, 'R (turn about z_c)')
    assert_close(position, p_ref + [0, -d * theta, 0], bound_p + EPS * (norm(p_ref) + abs(d) * theta), 'p')
    np.testing.assert_allclose(position, goal, atol=abs(d) * theta ** 2)       # first order: the θ² rest
    # A pure turn about z at the tool point is not a task motion: the filter adds the translation
    # that makes it a turn about the compliant axis.
    position, rotation = f.filter_pose(p_ref, Rz)
    bound_p, bound_R = filter_pose_bound(f, p_ref, Rz)
    assert_close(position, p_ref + [0, -d * theta, 0], bound_p + EPS * (norm(p_ref) + abs(d) * theta), 'p at p_ref')
    assert_close(rotation, Rz, bound_R, 'R at p_ref')


@PROPERTY_SETTINGS
@given(selections, translations, rotations, translations, rotations, translations, rotations,
       length_scales)
def test_filter_pose_is_idempotent_and_unit_invariant(selection, o_c, R_c, p_ref, R_ref, p,
                                                      R_delta, scale):
    R_delta = spatial.exp3(spatial.log3(R_delta) * 0.8)  # stay away from the log3 cut at pi
    R = R_delta @ R_ref
    f = make_filter(selection, reference=p_ref, R_ref=R_ref, compliant_position=o_c,
                    compliant_rotation=R_c, length_scale=scale)
    unit = make_filter(selection, reference=p_ref, R_ref=R_ref, compliant_position=o_c,
                       compliant_rotation=R_c, length_scale=1.0)
    position, rotation = f.filter_pose(p, R)
    again = f.filter_pose(position, rotation)
    # F(F(x)) = F(x): the first pass's rounding through the second (|∂F| <= |P_B_base| / sin θ),
    # plus the first's itself and the second's
    first, second = filter_pose_bound(f, p, R), filter_pose_bound(f, position, rotation)
    angle = np.linalg.norm(spatial.log3(R @ R_ref.T))
    # the first pass's (δp, δR) enter the second's pseudo-twist as (δp, s δR / sin θ beyond π/2),
    # through P_B_base, and come out as δp and (… ) / s
    sensitivity = 1 / np.sin(angle) if angle > np.pi / 2 else 1.0
    delta_T = norm(f.P_B_base) * (first[0] + scale * sensitivity * first[1])
    assert_close(again[0], position, delta_T + first[0] + second[0], 'F(F(p))')
    assert_close(again[1], rotation, delta_T / scale + first[1] + second[1], 'F(F(R))')
    # Eq. 16 scaling never changes the filtered pose for the elementary task model
    other = unit.filter_pose(p, R)
    unit_bound = filter_pose_bound(unit, p, R)
    assert_close(other[0], position, first[0] + unit_bound[0], 'p (s = 1)')
    assert_close(other[1], rotation, first[1] + unit_bound[1], 'R (s = 1)')


@PROPERTY_SETTINGS
@given(selections, translations, rotations, translations, rotations, translations, rotations,
       translations, rotations)
def test_filter_pose_is_invariant_under_a_rigid_motion_of_everything(
        selection, o_c, R_c, p_ref, R_ref, p, R, shift, R_shift):
    """Moving task frame, reference and goal by a rigid motion moves the filtered goal by it."""
    R = spatial.exp3(spatial.log3(R @ R_ref.T) * 0.8) @ R_ref
    f = make_filter(selection, reference=p_ref, R_ref=R_ref, compliant_position=o_c,
                    compliant_rotation=R_c)
    moved = make_filter(selection, reference=R_shift @ p_ref + shift, R_ref=R_shift @ R_ref,
                        compliant_position=R_shift @ o_c + shift, compliant_rotation=R_shift @ R_c)
    position, rotation = f.filter_pose(p, R)
    position_m, rotation_m = moved.filter_pose(R_shift @ p + shift, R_shift @ R)
    # both filters' rounding, the moved inputs' (16 eps R_shift, the products) through the filter
    # (|P_B_base| / sin θ), and the comparison's own products
    here, there = filter_pose_bound(f, p, R), filter_pose_bound(moved, R_shift @ p + shift, R_shift @ R)
    angle = np.linalg.norm(spatial.log3(R @ R_ref.T))
    gain = norm(moved.P_B_base) * (1 / np.sin(angle) if angle > np.pi / 2 else 1.0)
    moved_inputs = (16 * EPS + product_error(R_shift, p) + EPS * (norm(p) + norm(shift)) + product_error(R_shift, R)
                    + product_error(R_shift, o_c) + product_error(R_shift, p_ref) + product_error(R_shift, R_c))
    bound = norm(R_shift) * max(here) + max(there) + gain * moved_inputs * (1 + norm(shift))
    assert_close(position_m, R_shift @ position + shift, bound + product_error(R_shift, position)
                 + EPS * norm(position_m), 'moved p')
    assert_close(rotation_m, R_shift @ rotation, bound + product_error(R_shift, rotation), 'moved R')


def test_length_scale_changes_nothing_for_pure_translations():
    goals = [np.array(TABLE_I[name]) for name in ('1', '2', '3')]
    results = []
    for scale in (0.01, 0.3, 1.0, 10.0):
        f = make_filter(INSERTION, compliant_position=(0.1, 0.2, 0.3),
                        compliant_rotation=rot([1, 0, 1], 0.6), length_scale=scale)
        results.append([f.filter_pose(g, np.eye(3))[0] for g in goals])
    bound = 2 * max(filter_pose_bound(make_filter(INSERTION, compliant_position=(0.1, 0.2, 0.3),
                                                  compliant_rotation=rot([1, 0, 1], 0.6), length_scale=scale),
                                      g, np.eye(3))[0] for scale in (0.01, 0.3, 1.0, 10.0) for g in goals)
    for result in results[1:]:
        assert_close(result, results[0], bound, 'p(s)')


@PROPERTY_SETTINGS
@given(selections, translations, rotations, translations, vectors6, vectors6, length_scales)
def test_filter_twist_and_filter_wrench_do_no_work_in_physical_units(
        selection, o_c, R_c, p_ref, twist, wrench_c, scale):
    f = make_filter(selection, reference=p_ref, compliant_position=o_c, compliant_rotation=R_c,
                    length_scale=scale)
    T_B = f.filter_twist(twist)  # pseudo-twist, base axes at the reference point
    w_a = f.filter_wrench(wrench_c)  # physical, Sigma_c about o_c
    velocity = np.r_[T_B[:3], T_B[3:] / scale]
    G = kin.wrench_transform(R_c, o_c - p_ref)
    w_base = G @ w_a  # base axes about the reference point
    # each filter's rounding times the other vector (through G and the unscaling), + the products
    twist_error = (base_projector_error(f) * norm(twist) + product_error(f.P_B_base, twist)) * max(1.0, 1 / scale)
    wrench_error = wrench_filter_error(f) * norm(wrench_c) + product_error(f._wrench_filter, wrench_c)
    bound = (twist_error * norm(w_base) + norm(velocity) * (norm(G) * wrench_error + product_error(G, w_a))
             + product_error(velocity, w_base))
    assert_close(velocity @ w_base, 0.0, bound, 'Tᵀ w (physical)')
    assert_close(f.filter_wrench(w_a), w_a, 2 * wrench_filter_error(f) * norm(w_a) + product_error(
        f._wrench_filter, w_a) + wrench_error, 'P_a w_a')
    assert_close(f.filter_twist(T_B), T_B, 2 * base_projector_error(f) * norm(T_B) + product_error(
        f.P_B_base, T_B) + base_projector_error(f) * norm(twist), 'P_B T_B')


def test_filter_wrench_keeps_force_axes_in_physical_units():
    w = np.array([1.0, 2.0, 3.0, 0.4, 0.5, 0.6])
    for scale in (0.1, 1.0, 3.0):
        f = kin.KinestaticFilter([1, 0, 0, 0, 0, 1], length_scale=scale)
        assert_close(f.filter_wrench(w), [1, 0, 0, 0, 0, 0.6], wrench_filter_error(f) * norm(w)
                     + product_error(f._wrench_filter, w), 'w_a')


def test_pure_motion_and_pure_force_selection_vectors():
    goal, R_goal = np.array(TABLE_I['1']), rot([1, 0, 0], 0.3)
    wrench = np.array([1.0, 2, 3, 4, 5, 6])
    motion = make_filter([0] * 6, compliant_position=(0.3, 0.1, 0.0))
    assert motion.a.shape == (6, 0)
    position, rotation = motion.filter_pose(goal, R_goal)
    bound_p, bound_R = filter_pose_bound(motion, goal, R_goal)
    assert_close(position, goal, bound_p, 'p (s = 0)')
    assert_close(rotation, R_goal, bound_R, 'R (s = 0)')
    np.testing.assert_array_equal(motion.filter_wrench(wrench), np.zeros(6))
    force = make_filter([1] * 6, compliant_position=(0.3, 0.1, 0.0))
    assert force.B.shape == (6, 0)
    position, rotation = force.filter_pose(goal, R_goal)
    np.testing.assert_array_equal(position, TABLE_I['S'])       # P_B = 0: T = 0, nothing to round
    np.testing.assert_array_equal(rotation, np.eye(3))          # exp3(0) I
    assert_close(force.filter_wrench(wrench), wrench, wrench_filter_error(force) * norm(wrench)
                 + product_error(force._wrench_filter, wrench), 'w_a (s = 1)')
    np.testing.assert_array_equal(kin.projector(np.zeros((6, 0)), 'identity'), np.zeros((6, 6)))


def test_compliant_and_base_wrench_maps():
    o_c, R_c = np.array([0.5, 0.0, 0.2]), rot([0, 0, 1], np.pi / 2)
    f = kin.KinestaticFilter(INSERTION, compliant_position=o_c, compliant_rotation=R_c)
    w_c = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # 1 N along x_c = base y, at o_c
    w_base = f.base_from_compliant(w_c)
    G = kin.wrench_transform(R_c, o_c)
    # G's entries ([o]x R: 3 roundings; R = exp3(π/2): 6 eps), G w, and G⁻¹ (inverse_error)
    G_error = 3 * EPS * norm(o_c) * norm(R_c) + 6 * EPS * (1 + norm(o_c))
    assert_close(w_base, np.r_[[0, 1, 0], np.cross(o_c, [0, 1, 0])], G_error + product_error(G, w_c), 'G w_c')
    assert_close(f.compliant_from_base(w_base), w_c, norm(inv(G)) * (G_error + product_error(G, w_c))
                 + inverse_error(G) * norm(w_base) + product_error(inv(G), w_base), 'G⁻¹ G w_c')
    rng = np.random.default_rng(7)
    for _ in range(10):
        w = rng.normal(size=6)
        # G⁻¹ by LU vs change_wrench_frame's R_cᵀ (f − ...): both off by their rounding of |G⁻¹| |w|
        assert_close(f.compliant_from_base(w), kin.change_wrench_frame(w, np.eye(3), np.zeros(3), R_c, o_c),
                     inverse_error(G) * norm(w) + 2 * product_error(inv(G), w) + 2 * G_error * norm(w), 'G⁻¹ w')


def test_delta_metric_filter():
    f = make_filter([1, 0, 0, 1, 0, 0], metric='delta', compliant_position=(0.2, 0, 0))
    g = make_filter([1, 0, 0, 1, 0, 0], metric='identity', compliant_position=(0.2, 0, 0))
    assert_close(f.P_B_base, g.P_B_base, base_projector_error(f) + base_projector_error(g), 'Δ vs identity')
    with pytest.raises(ValueError, match="degenerate.*'identity'"):
        kin.KinestaticFilter([1, 0, 0, 0, 0, 0], metric='delta')


# ------------------------------------------------------------------ bad input


@pytest.mark.parametrize('selection, message', [
    ([1, 0, 0], 'must have 6 values'),
    ([0] * 7, 'must have 6 values'),
    ([0, 0, 0, 2, 0, 0], r'index 3 \(rx\) is 2'),
    ([0, 0, 0, 0, 0.5, 0], r'index 4 \(ry\) is 0.5'),
    ([0, -1, 0, 0, 0, 0], r'index 1 \(y\) is -1'),
    ([0, 0, np.nan, 0, 0, 0], r'NaN or Inf at index 2 \(z\)'),
    ([0, 0, 0, 0, 0, np.inf], r'NaN or Inf at index 5 \(rz\)'),
    (['a', 0, 0, 0, 0, 0], 'numeric'),
    ('110110', 'numeric'),
    (None, 'numeric'),
])
def test_bad_selection_vector(selection, message):
    with pytest.raises(ValueError, match=message):
        kin.validate_selection_vector(selection)
    with pytest.raises(ValueError, match=message):
        kin.KinestaticFilter(selection)


def test_selection_vector_accepts_floats_and_bools():
    np.testing.assert_array_equal(kin.validate_selection_vector([1.0, 0.0, 0, 1, 1, 0]), [1, 0, 0, 1, 1, 0])
    np.testing.assert_array_equal(kin.validate_selection_vector(np.array([True] + [False] * 5)),
                                  [1, 0, 0, 0, 0, 0])
    assert kin.validate_selection_vector([0] * 6).dtype.kind == 'i'


def test_bad_metric():
    with pytest.raises(ValueError, match="'identity' or 'delta'"):
        kin.metric_matrix('euclid')
    with pytest.raises(ValueError, match="'identity' or 'delta'"):
        kin.KinestaticFilter(INSERTION, metric=3)
    np.testing.assert_array_equal(kin.metric_matrix('delta'), kin.DELTA)
    with pytest.raises(ValueError, match='degenerate'):
        kin.projector(np.column_stack([e(0), e(1)]), 'delta')  # pure translations
    with pytest.raises(ValueError, match='6 x k'):
        kin.projector(np.eye(3), 'identity')


@pytest.mark.parametrize('scale', [0.0, -1.0, np.nan, np.inf, 'abc', None])
def test_bad_length_scale(scale):
    with pytest.raises(ValueError, match='length_scale must be positive'):
        kin.KinestaticFilter(INSERTION, length_scale=scale)
    with pytest.raises(ValueError, match='length_scale must be positive'):
        kin.pseudo_wrench(np.zeros(6), scale)


@pytest.mark.parametrize('scale', [5e-324, 1e-4, 101.0, 1e308, 10 ** 400])
def test_length_scale_beyond_its_range(scale):
    """5e-324 made the wrench filter NaN and pseudo_wrench inf; 10**400 raised OverflowError."""
    match = 'length_scale must be positive' if scale == 10 ** 400 else r'length_scale must be within \[0.001, 100\] m'
    with pytest.raises(ValueError, match=match):
        kin.KinestaticFilter(INSERTION, length_scale=scale)
    with pytest.raises(ValueError, match=match):
        kin.pseudo_wrench(np.zeros(6), scale)


def test_extreme_finite_inputs_are_refused_naming_the_problem_or_handled_exactly():
    """Finite values near 1.8e308 overflowed inside: exp3 gave a NaN rotation, projector raised
    OverflowError (and took 1e-6 e_i for a degenerate metric), [d]x R became inf, and a wrench
    moved between frames 2e308 apart was refused naming an internal 'translation d'."""
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        with pytest.raises(ValueError, match='rotation vector .* too large'):
            kin.pose_from_pseudo_twist(np.zeros(3), np.eye(3), [0, 0, 0, 1e308, 1e308, 0], 1.0)
        with pytest.raises(ValueError, match='rotation vector contains NaN'):
            spatial.exp3([np.nan, 0, 0])
        with pytest.raises(ValueError, match='not orthonormal'):
            spatial.log3(2 * np.eye(3))                  # was [0, 0, 0]
        expected = np.diag([1.0, 1.0, 0, 0, 0, 0])
        for scale in (1e-6, 1e160, 1e300):               # the span of A is what counts
            # columns scaled back to 1 (scale / scale: exact), then unit vectors: exact
            np.testing.assert_array_equal(kin.projector(np.eye(6)[:, :2] * scale, 'identity'), expected)
        with pytest.raises(ValueError, match='column 1 is zero'):
            kin.projector(np.eye(6)[:, :2] * [1.0, 0.0], 'identity')
        with pytest.raises(ValueError, match=r'translation d .* too large: \[d\]x R overflows'):
            kin.twist_transform(spatial.rpy_to_matrix([0, 0, 0.7]), [1.7e308] * 3)
        with pytest.raises(ValueError, match='too large'):
            kin.wrench_transform(spatial.rpy_to_matrix([0, 0, 0.7]), [1.7e308] * 3)
        with pytest.raises(ValueError, match='too far apart'):
            kin.change_wrench_frame([1, 0, 0, 0, 0, 0], np.eye(3), [1e308, 0, 0], np.eye(3), [-1e308, 0, 0])


def test_non_finite_and_non_rotation_inputs():
    with pytest.raises(ValueError, match='compliant_position contains NaN or Inf'):
        kin.KinestaticFilter(INSERTION, compliant_position=(0, np.nan, 0))
    with pytest.raises(ValueError, match='compliant_position must have 3 values'):
        kin.KinestaticFilter(INSERTION, compliant_position=(0, 0))
    with pytest.raises(ValueError, match='compliant_rotation is not orthonormal'):
        kin.KinestaticFilter(INSERTION, compliant_rotation=np.diag([1.0, 2.0, 1.0]))
    with pytest.raises(ValueError, match='compliant_rotation is a reflection'):
        kin.KinestaticFilter(INSERTION, compliant_rotation=np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match='compliant_rotation contains NaN or Inf'):
        kin.KinestaticFilter(INSERTION, compliant_rotation=np.full((3, 3), np.inf))
    # zero or non-finite quaternions are refused on the way to a rotation matrix
    with pytest.raises(ValueError, match='quaternion is zero'):
        kin.KinestaticFilter(INSERTION, compliant_rotation=spatial.quaternion_to_matrix([0, 0, 0, 0]))
    with pytest.raises(ValueError, match='NaN or Inf'):
        spatial.quaternion_to_matrix([0, 0, np.nan, 1])
    f = kin.KinestaticFilter(INSERTION)
    with pytest.raises(ValueError, match='position contains NaN or Inf'):
        f.set_reference([np.inf, 0, 0], np.eye(3))
    with pytest.raises(ValueError, match='rotation is not orthonormal'):
        f.set_reference([0, 0, 0], 2 * np.eye(3))
    with pytest.raises(ValueError, match='position contains NaN or Inf'):
        f.validate_pose([0, np.nan, 0], np.eye(3))
    with pytest.raises(ValueError, match='rotation is not orthonormal'):
        f.validate_pose([0, 0, 0], np.ones((3, 3)))
    with pytest.raises(ValueError, match='pseudo-twist contains NaN or Inf'):
        kin.pose_from_pseudo_twist(np.zeros(3), np.eye(3), [0, 0, 0, np.nan, 0, 0], 1.0)
    with pytest.raises(ValueError, match='wrench contains NaN or Inf'):
        kin.change_wrench_frame([np.nan] * 6, np.eye(3), np.zeros(3), np.eye(3), np.zeros(3))
    with pytest.raises(ValueError, match='translation d contains NaN or Inf'):
        kin.twist_transform(np.eye(3), [0, np.inf, 0])
    with pytest.raises(ValueError, match='rotation is not orthonormal'):
        kin.wrench_transform(np.ones((3, 3)), np.zeros(3))
    with pytest.raises(ValueError, match='set_reference'):  # nothing was set
        f.filter_pose([0, 0, 0], np.eye(3))
    # a refused set_reference keeps the previous reference, untouched
    f.set_reference([0.1, 0.2, 0.3], np.eye(3))
    with pytest.raises(ValueError, match='rotation is not orthonormal'):
        f.set_reference([5.0, 5.0, 5.0], 2 * np.eye(3))
    np.testing.assert_array_equal(f.reference_position, [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(f.filter_pose([0.1, 0.2, 0.3], np.eye(3))[0], [0.1, 0.2, 0.3])   # T = 0: exact


def test_filtering_motion_before_set_reference_is_refused():
    f = kin.KinestaticFilter(INSERTION)
    with pytest.raises(ValueError, match='set_reference'):
        f.filter_pose([0, 0, 0], np.eye(3))
    with pytest.raises(ValueError, match='set_reference'):
        f.filter_twist(np.zeros(6))
    f.filter_wrench(np.zeros(6))  # wrench filtering needs no reference
