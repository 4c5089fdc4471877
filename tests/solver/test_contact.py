# SPDX-License-Identifier: GPL-3.0-or-later
"""The self-avoidance pieces: the candidate crossing test against the test of every pair,
within its trust radius, and the barrier's values."""

from __future__ import annotations

import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from solver_core import _contact, _curves
from solver_core._jit import enable_x64

enable_x64()
candidates_cross = jax.jit(_contact.candidates_cross)
barrier = jax.jit(_contact.barrier)


def _contact_at(curves, margin, trust, exclude=4, capacity=4096, barrier_capacity=1024):
    return _contact.build_contact(
        np.asarray(curves), margin, trust, exclude, capacity, barrier_capacity, weight=1.0
    )


def _hairpin(gap: float, points_per_side: int = 40) -> np.ndarray:
    """A thin closed U: two long straight sides ``gap`` apart joined by short caps, with many
    collinear points along each side (the case where side values are pure rounding)."""
    x = np.linspace(0.0, 1.0, points_per_side)
    lower = np.stack([x, np.zeros_like(x)], -1)
    upper = np.stack([x[::-1], np.full_like(x, gap)], -1)
    return np.concatenate([lower, upper])


def _crosses_at_itself(curve, trust=1e-3) -> bool:
    """The candidate test on candidates built at the curve itself (every pair that touches
    or crosses is within any trust radius of itself)."""
    contact = _contact_at(curve[None], margin=0.01, trust=trust, capacity=20_000)
    return bool(candidates_cross(jnp.asarray(curve[None]), contact))


def test_candidate_test_matches_the_sweep_on_random_polygons():
    # Random vertices make polygons with many crossings; random star-shaped ones have none.
    # Touching has probability zero in both, so the two tests must agree on every one.
    rng = np.random.default_rng(3)
    tangled = list(rng.normal(size=(6, 40, 2)))
    angles = np.sort(rng.uniform(0, 2 * np.pi, size=(6, 40)), axis=1)
    radii = rng.uniform(0.5, 1.5, size=(6, 40))
    simple = list(np.stack([radii * np.cos(angles), radii * np.sin(angles)], -1))
    for curve in tangled + simple:
        assert _crosses_at_itself(curve) == (_curves.segment_crossings(curve) > 0)
    assert all(_curves.segment_crossings(curve) > 0 for curve in tangled)
    assert not any(_curves.segment_crossings(curve) for curve in simple)


def test_straight_stretches_with_collinear_points_do_not_cross():
    # Along a straight side every side value of a non-adjacent edge is rounding around 0;
    # such edges must not count as crossing (they neither straddle nor overlap).
    for gap in (0.3, 0.01):
        hairpin = _hairpin(gap)
        rotated = _curves.rotate(hairpin, 0.7) + np.array([3.1, -2.2])
        assert not _crosses_at_itself(hairpin, trust=0.02)
        assert not _crosses_at_itself(rotated, trust=0.02)


def test_a_folded_side_crosses_and_touching_counts():
    hairpin = _hairpin(0.05)
    pushed = hairpin.copy()
    pushed[55] = [pushed[55, 0], -0.02]  # one point of the upper side pushed through the lower
    touching = hairpin.copy()
    touching[55, 1] = 0.0  # on the lower side's line, between two of its points
    # Candidates built before the push, with a trust radius the push stays within.
    contact = _contact_at(hairpin[None], margin=0.01, trust=0.08, capacity=20_000)
    assert _curves.segment_crossings(pushed) == 2
    assert bool(candidates_cross(jnp.asarray(pushed[None]), contact))
    # Touching is not crossing for the sweep, but the guard counts it (the barrier keeps
    # curves far from touching, so nothing legitimate is refused).
    assert _curves.segment_crossings(touching) == 0
    assert bool(candidates_cross(jnp.asarray(touching[None]), contact))
    assert not bool(candidates_cross(jnp.asarray(hairpin[None]), contact))


def test_candidate_test_agrees_with_every_pair_within_the_trust_radius():
    # Two sides 0.04 apart; every point moved by at most the trust radius in a random
    # direction. Inside the radius the candidates hold every pair that can cross, so the
    # candidate test must say what the test of every pair says, crossing or not (random
    # moves touch with probability zero, so the sweep's strict test is the reference).
    rng = np.random.default_rng(7)
    hairpin = _hairpin(0.04, points_per_side=60)
    trust = 0.025
    contact = _contact_at(hairpin[None], margin=0.01, trust=trust)
    assert float(contact.trust_sq) == pytest.approx(trust**2)  # nothing was halved
    agree = crossed = 0
    for _ in range(60):
        direction = rng.normal(size=hairpin.shape)
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        moved = hairpin + direction * rng.uniform(0, trust, size=(len(hairpin), 1))
        every_pair = _curves.segment_crossings(moved) > 0
        candidate = bool(candidates_cross(jnp.asarray(moved[None]), contact))
        assert float(_contact.displacement_sq(jnp.asarray(moved[None]), contact)) <= trust**2
        agree += every_pair == candidate
        crossed += every_pair
    assert agree == 60
    assert 0 < crossed < 60  # the moves do cross sometimes, and not always


def _edge_distance(p, q, r, t) -> float:
    """Distance between segments pq and rt, one pair at a time: 0 where they cross, else
    the nearest of an endpoint to the other segment."""

    def to_segment(x, a, b):
        along = np.clip(np.dot(x - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
        return float(np.linalg.norm(x - a - along * (b - a)))

    def side(a, b, c):
        return np.sign((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))

    if side(p, q, r) * side(p, q, t) < 0 and side(r, t, p) * side(r, t, q) < 0:
        return 0.0
    return min(to_segment(p, r, t), to_segment(q, r, t), to_segment(r, p, q), to_segment(t, p, q))


def test_candidates_are_every_pair_within_reach_and_no_other():
    # The host drops most of its k-d tree's pairs by a bound before the exact distances: the
    # pairs kept must still be exactly the non-neighbouring pairs within d̂ + 2ρ of each other,
    # as a test of every pair one by one finds them, on curves with edges of very unequal
    # lengths (where the tree's radius, set by the longest edge, is far too wide).
    rng = np.random.default_rng(13)
    margin, trust = 0.05, 0.05
    reach = margin + 2 * trust
    for _ in range(6):
        count = 40
        angles = np.sort(rng.uniform(0, 2 * np.pi, count))
        radii = rng.uniform(0.4, 1.0, count)
        curve = np.stack([radii * np.cos(angles), radii * np.sin(angles)], -1)
        contact = _contact_at(curve[None], margin, trust, capacity=10_000)
        assert float(contact.trust_sq) == pytest.approx(trust**2)  # nothing was halved
        used = int(contact.pair_valid.sum())
        found = {
            tuple(sorted(pair))
            for pair in zip(
                np.asarray(contact.first)[:used].tolist(),
                np.asarray(contact.second)[:used].tolist(),
                strict=True,
            )
        }
        expected = set()
        for i, j in itertools.combinations(range(count), 2):
            if (j - i) % count in (1, count - 1):
                continue  # neighbours share a point
            p, q = curve[i], curve[(i + 1) % count]
            r, t = curve[j], curve[(j + 1) % count]
            if _edge_distance(p, q, r, t) <= reach:
                expected.add((i, j))
        assert found == expected
        assert 0 < len(expected) < count * (count - 3) // 2  # some pairs, not all


def test_swept_candidates_are_the_pairs_whose_boxes_meet_on_some_piece():
    # The host sweeps each step's whole boxes once and keeps the pairs whose boxes meet on
    # one of the pieces of [0, 1]: the set must be that of testing every pair of edges on
    # every piece, one by one.
    reach, pieces = 0.1, 8
    s = np.linspace(0.0, 1.0, pieces + 1)[:, None, None]
    for path in _random_paths(seed=17, count=8, n=16):
        n = path.shape[1]
        first, second = _contact._swept_pairs(path, reach, pieces)
        found = set(zip(first.tolist(), second.tolist(), strict=True))
        expected = set()
        for k, (key, following) in enumerate(itertools.pairwise(path)):
            blends = (1.0 - s) * key + s * following  # [pieces + 1, n, 2]
            ends = np.roll(blends, -1, axis=1)
            low, high = np.minimum(blends, ends), np.maximum(blends, ends)
            low = np.minimum(low[:-1], low[1:]) - 0.5 * reach  # [pieces, n, 2]
            high = np.maximum(high[:-1], high[1:]) + 0.5 * reach
            for e, f in itertools.combinations(range(n), 2):
                if f - e in (1, n - 1):
                    continue
                meet = (low[:, e] <= high[:, f]) & (low[:, f] <= high[:, e])
                if np.any(np.all(meet, axis=-1)):
                    expected.add((k * n + e, k * n + f))
        assert found == expected
        assert 0 < len(expected)


def test_candidates_are_halved_until_they_fit():
    hairpin = _hairpin(0.04, points_per_side=60)
    roomy = _contact_at(hairpin[None], margin=0.01, trust=0.2, capacity=100_000)
    used = int(roomy.pair_valid.sum())
    tight = _contact_at(hairpin[None], margin=0.01, trust=0.2, capacity=used // 3)
    assert int(tight.pair_valid.sum()) <= used // 3
    assert float(tight.trust_sq) < float(roomy.trust_sq)


def test_barrier_is_zero_beyond_the_margin_and_phi_of_the_distance_inside():
    margin = 0.02
    for gap, expected_r in ((0.05, None), (0.01, (0.01 / margin) ** 2)):
        hairpin = _hairpin(gap, points_per_side=40)
        contact = _contact_at(hairpin[None], margin=margin, trust=0.01)
        value = float(barrier(jnp.asarray(hairpin[None]), contact))
        if expected_r is None:
            assert value == 0.0
            continue
        # Every point of each side is at the gap from the other side; each candidate pair
        # contributes its four vertex-edge distances, the ones that are the gap (the vertex
        # over the edge or at its end) give φ(r) exactly, none is nearer than the gap.
        phi = (1 - expected_r) ** 3 / expected_r
        assert value > 0
        assert value / phi == pytest.approx(round(value / phi), abs=1e-6)


def test_barrier_grows_without_bound_as_two_sides_meet():
    values = []
    for gap in (0.015, 0.005, 1e-4, 1e-6):
        hairpin = _hairpin(gap, points_per_side=40)
        contact = _contact_at(hairpin[None], margin=0.02, trust=0.005)
        values.append(float(barrier(jnp.asarray(hairpin[None]), contact)))
    assert all(later > earlier for earlier, later in itertools.pairwise(values))
    assert values[-1] > 1e6 * values[0]


def test_barrier_gradient_matches_finite_differences():
    rng = np.random.default_rng(11)
    hairpin = _hairpin(0.012, points_per_side=30) + rng.normal(scale=1e-3, size=(60, 2))
    contact = _contact_at(hairpin[None], margin=0.02, trust=0.005)
    value, gradient = jax.value_and_grad(lambda c: _contact.barrier(c, contact))(
        jnp.asarray(hairpin[None])
    )
    assert float(value) > 0
    direction = rng.normal(size=(1, 60, 2))
    step = 1e-7
    plus = float(barrier(jnp.asarray(hairpin[None] + step * direction), contact))
    minus = float(barrier(jnp.asarray(hairpin[None] - step * direction), contact))
    # Central differences: error O(step²) relative to the function's curvature.
    assert (plus - minus) / (2 * step) == pytest.approx(
        float(jnp.sum(gradient * direction)), rel=1e-5
    )


def test_barrier_gradient_is_autodiffs_of_its_formula():
    # The hand-written gradient against plain autodiff of the same sum, on curves where
    # many rows act, some with the nearest point inside the edge and some at its ends
    # (the hairpin's caps), several curves at once: equal up to rounding of the sums
    # (1e-12 of the largest entry; a wrong sign, row or point is of order 1).
    rng = np.random.default_rng(4)
    hairpins = np.stack([_hairpin(gap, points_per_side=30) for gap in (0.011, 0.015, 0.018)])
    curves = hairpins + rng.normal(scale=2e-3, size=hairpins.shape)
    contact = _contact.build_contact(curves, 0.02, 0.005, 4, 4096, 1024, weight=1.0)
    value, gradient = jax.value_and_grad(_contact.barrier)(jnp.asarray(curves), contact)
    reference_value, reference = jax.value_and_grad(_contact._barrier_sum)(
        jnp.asarray(curves), contact
    )
    assert float(value) == float(reference_value) > 0
    scale = float(jnp.max(jnp.abs(reference)))
    assert scale > 0 and int(jnp.sum(jnp.any(reference != 0, -1))) > 60
    np.testing.assert_allclose(gradient, reference, rtol=0, atol=1e-12 * scale)
    # Under jit, scaled by a cotangent, as the solver takes it.
    scaled = jax.jit(jax.grad(lambda c: 3.0 * _contact.barrier(c, contact)))(jnp.asarray(curves))
    np.testing.assert_allclose(scaled, 3.0 * reference, rtol=0, atol=3e-12 * scale)


def test_one_side_over_the_step_is_what_dense_sampling_of_the_quadratic_says():
    # The guard settles a pair when a quadratic in s stays above tiny (or below −tiny) on
    # [0, 1]; checked without division against 20001 samples of random quadratics, many
    # with their vertex inside and near the threshold. A sampled minimum above tiny by
    # more than the sampling's error (≤ |c2| / 4 · 1e-8 + rounding) must be "above"; one
    # below tiny must not be.
    rng = np.random.default_rng(12)
    count = 20_000
    c2 = rng.normal(size=count) * rng.choice([0.0, 1.0], count, p=[0.1, 0.9])
    vertex = rng.uniform(-0.5, 1.5, count)
    c1 = -2.0 * c2 * vertex
    c0 = c2 * vertex**2 + rng.normal(scale=0.3, size=count)
    tiny = np.full(count, 1e-3)
    above, below = (
        np.asarray(side) for side in _contact._stays_on_one_side(c0, c1, c2, jnp.asarray(tiny))
    )
    s = np.linspace(0.0, 1.0, 20_001)[:, None]
    values = c0 + s * (c1 + s * c2)
    low, high = values.min(0), values.max(0)
    slack = np.abs(c2) * 1e-8 + 1e-12
    assert np.all(above[low > tiny + slack]) and not np.any(above[low <= tiny])
    assert np.all(below[high < -tiny - slack]) and not np.any(below[high >= -tiny])
    assert 1000 < above.sum() < count - 1000 and 1000 < below.sum() < count - 1000


def test_contact_curves_are_the_free_curves_and_the_mid_blends():
    path = np.arange(4 * 5 * 2, dtype=float).reshape(4, 5, 2)
    curves = _contact.contact_curves(path)
    assert curves.shape == (6, 5, 2)
    np.testing.assert_array_equal(curves[:3], path[1:])
    np.testing.assert_array_equal(curves[3:], 0.5 * (path[1:] + path[:-1]))


def test_contact_crossings_count_each_contact_curve():
    # A path whose middle curve is a figure eight: it and both mid-blends next to it cross.
    t = 2 * np.pi * np.arange(64) / 64
    circle = np.stack([np.cos(t), np.sin(t)], -1)
    eight = np.stack([np.sin(t), np.sin(t) * np.cos(t)], -1)
    counts = _contact.contact_crossings(np.stack([circle, eight, 1.01 * circle]))
    assert counts.shape == (4,)  # the two free curves, the two mid-blends
    assert counts[0] > 0 and counts[1] == 0
    expected = [_curves.segment_crossings(0.5 * (eight + end)) for end in (circle, 1.01 * circle)]
    assert counts[2:].tolist() == expected


blends_cross = jax.jit(_contact.blends_cross)


def _swept_contact_at(path, trust, capacity=20_000):
    return _contact.build_path_contact(
        np.asarray(path),
        margin=0.01,
        trust=trust,
        exclude=4,
        capacity=capacity,
        barrier_capacity=1024,
        weight=1.0,
    )


def _dense_crossings(path, samples=2001):
    """Whether each step's blend crosses at one of ``samples`` evenly spaced ``s``: every
    pair of edges that are not neighbours, strict orientation tests (as
    :func:`~solver_core._curves.segment_crossings`), all samples at once."""
    n = path.shape[1]
    i, j = np.triu_indices(n, 2)
    keep = (j - i) != n - 1  # the last edge and the first share a point
    i, j = i[keep], j[keep]
    s = np.linspace(0.0, 1.0, samples)[:, None, None]

    def orientation(p, q, r):
        return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (
            r[..., 0] - p[..., 0]
        )

    answers = []
    for first, second in itertools.pairwise(path):
        blends = (1 - s) * first + s * second  # [samples, n, 2]
        a, b = blends[:, i], np.roll(blends, -1, axis=1)[:, i]
        c, d = blends[:, j], np.roll(blends, -1, axis=1)[:, j]
        crossing = (orientation(a, b, c) * orientation(a, b, d) < 0) & (
            orientation(c, d, a) * orientation(c, d, b) < 0
        )
        answers.append(bool(crossing.any()))
    return np.array(answers)


def _random_paths(seed, count, n=12, keys=3):
    """Small paths of ``keys`` keys: a random star-shaped polygon (simple) moved by noise
    growing along the path, so steps cross at some s, at none, or at the keys. One shape
    for all: the solver's test compiles once."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        angles = np.sort(rng.uniform(0, 2 * np.pi, n))
        base = rng.uniform(0.3, 1.0, n)[:, None] * np.stack([np.cos(angles), np.sin(angles)], 1)
        yield np.stack([base + rng.normal(0, 0.15 * k, base.shape) for k in range(keys)])


def test_exact_blend_test_agrees_with_dense_sampling_of_s():
    # Random vertices cross and uncross over intervals of s far longer than the 1/2000
    # spacing of the samples (touching, or a crossing lasting less, has probability zero
    # here), so sampling is a fair reference; every case must agree, step by step for the
    # host count and path by path for the solver's test on candidates built at the path.
    outcomes = set()
    for path in _random_paths(seed=5, count=80):
        dense = _dense_crossings(path)
        exact = _contact.blend_crossings(path)
        assert exact.shape == (len(path) - 1,)
        np.testing.assert_array_equal(exact > 0, dense)
        assert bool(blends_cross(jnp.asarray(path), _swept_contact_at(path, trust=1e-3))) == (
            dense.any()
        )
        outcomes.update(dense.tolist())
    assert outcomes == {True, False}


def _tooth_under_spike():
    """Two keys of a box with a tooth rising from its floor (tip moving from x = −3 to 3 at
    height 2) and a spike hanging from its roof, tip at (−2.4, 1.9): the tooth's tip passes
    over the spike's around s = 0.1 only."""

    def key(apex_x):
        return np.array(
            [
                (-5, 0),
                (-1, 0),
                (apex_x, 2.0),
                (1, 0),
                (5, 0),
                (5, 6),
                (-2.35, 6),
                (-2.4, 1.9),
                (-2.45, 6),
                (-5, 6),
            ],
            dtype=float,
        )

    return np.stack([key(-3.0), key(3.0)])


def test_a_blend_that_crosses_only_near_the_keys_is_found():
    path = _tooth_under_spike()
    first, second = path
    assert _curves.segment_crossings(first) == _curves.segment_crossings(second) == 0
    assert _curves.segment_crossings(0.9 * first + 0.1 * second) > 0
    # The contact curves (the keys and the mid-blend) are clean: the old test missed it.
    assert not np.any(_contact.contact_crossings(path))
    assert _contact.blend_crossings(path).tolist()[0] > 0
    assert bool(blends_cross(jnp.asarray(path), _swept_contact_at(path, trust=0.01)))
    # With the spike's tip above the tooth's reach, nothing crosses at any s.
    higher = path.copy()
    higher[:, 7, 1] = 2.1
    assert _contact.blend_crossings(higher).tolist() == [0]
    assert not bool(blends_cross(jnp.asarray(higher), _swept_contact_at(higher, trust=0.01)))


def test_swept_test_agrees_with_the_exact_count_within_the_trust_radius():
    # A hairpin moving to a copy of itself shifted along its sides, every point then moved
    # by at most the trust radius: the candidates built before the moves hold every pair
    # that can cross at any s after them, so the solver's test must say what the host's
    # exact count of every pair says, crossing or not.
    rng = np.random.default_rng(9)
    hairpin = _hairpin(0.04, points_per_side=40)
    path = np.stack([hairpin, hairpin + np.array([0.1, 0.0])])
    trust = 0.025
    contact = _swept_contact_at(path, trust)
    assert float(contact.trust_sq) == pytest.approx(trust**2)  # nothing was halved
    agree = crossed = 0
    for _ in range(40):
        direction = rng.normal(size=path.shape)
        direction /= np.linalg.norm(direction, axis=-1, keepdims=True)
        moved = path + direction * rng.uniform(0, trust, size=(*path.shape[:2], 1))
        assert float(_contact.displacement_sq(jnp.asarray(moved), contact)) <= trust**2
        every_pair = bool(_contact.blend_crossings(moved).any())
        agree += every_pair == bool(blends_cross(jnp.asarray(moved), contact))
        crossed += every_pair
    assert agree == 40
    assert 0 < crossed < 40  # the moves do cross sometimes, and not always


def test_swept_test_ignores_straight_stretches_moving_along_themselves():
    # Collinear edges whose side values are pure rounding at every s must not cross.
    for gap in (0.3, 0.01):
        hairpin = _curves.rotate(_hairpin(gap), 0.7) + np.array([3.1, -2.2])
        path = np.stack([hairpin, hairpin + 0.05 * np.array([np.cos(0.7), np.sin(0.7)])])
        assert not bool(blends_cross(jnp.asarray(path), _swept_contact_at(path, trust=0.02)))
        assert _contact.blend_crossings(path).tolist() == [0]
