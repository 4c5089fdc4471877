# SPDX-License-Identifier: GPL-3.0-or-later
"""Numpy geometry: resampling with corners, alignment, projection, crossings."""

import numpy as np
import pytest

from solver_core import _curves, _shapes
from tests.solver.oracles import distance_to_polygon


def test_resampling_a_square_keeps_its_four_corners_and_uniform_spacing():
    square = _shapes.square(2.0)
    resampled = _curves.resample_closed(square, 64)
    assert resampled.shape == (64, 2)
    for corner in square:
        assert np.min(np.linalg.norm(resampled - corner, axis=1)) < 1e-12
    edges = np.linalg.norm(_curves.edge_vectors(resampled), axis=1)
    # 64 points on 4 equal sides: 16 per side, every edge 2/16.
    np.testing.assert_allclose(edges, 2.0 / 16, rtol=1e-12)


def test_resampling_a_smooth_curve_is_uniform_in_arc_length():
    ellipse = _shapes.ellipse(1000, 2.0, 0.5)
    resampled = _curves.resample_closed(ellipse, 100)
    assert distance_to_polygon(resampled, ellipse).max() < 1e-12
    # Equal arc length between samples along the polygon (chords are shorter where the
    # curve bends, so compare arc lengths, not chords).
    s = _curves.closest_arclength(resampled, ellipse)
    gaps = np.mod(np.diff(np.append(s, s[0])), _curves.curve_length(ellipse))
    np.testing.assert_allclose(gaps, _curves.curve_length(ellipse) / 100, rtol=1e-9)


def test_orientation_is_made_counter_clockwise():
    clockwise = _shapes.circle(50)[::-1]
    assert _curves.signed_area(clockwise) < 0
    fixed = _curves.orient_counter_clockwise(clockwise)
    assert _curves.signed_area(fixed) > 0
    np.testing.assert_array_equal(fixed[0], clockwise[0])


def test_best_cyclic_shift_finds_the_start_point_and_rotation():
    source = _curves.resample_closed(_shapes.blob(400), 120)
    shifted = np.roll(source, 37, axis=0)
    shift, angle = _curves.best_cyclic_shift(source, shifted)
    np.testing.assert_allclose(np.roll(shifted, -shift, axis=0), source, atol=1e-12)
    assert angle == 0.0
    turned = _curves.rotate(shifted, 0.4)
    shift, angle = _curves.best_cyclic_shift(source, turned, allow_rotation=True)
    assert angle == pytest.approx(0.4, abs=1e-9)
    np.testing.assert_allclose(
        np.roll(turned, -shift, axis=0), _curves.rotate(source, 0.4), atol=1e-12
    )


def test_projection_lands_on_the_polygon_in_order_and_keeps_corners():
    square = _shapes.square(2.0)
    rng = np.random.default_rng(3)
    near = _curves.resample_closed(square, 80) + rng.normal(scale=0.01, size=(80, 2))
    positions, at_corner = _curves.arclength_in_order(near, square)
    landed = _curves.evaluate_at_arclength(square, positions)
    assert at_corner.sum() == 4
    assert distance_to_polygon(landed, square).max() < 1e-12
    for corner in square:
        assert np.min(np.linalg.norm(landed - corner, axis=1)) < 1e-12
    # In order: the arc-length parameters increase once around the polygon.
    s = _curves.closest_arclength(landed, square)
    steps = np.mod(np.diff(np.append(s, s[0])), 8.0)
    assert steps.sum() == pytest.approx(8.0, rel=1e-9)


def test_crossing_count_of_simple_and_figure_eight_curves():
    assert _curves.segment_crossings(_shapes.circle(300)) == 0
    assert _curves.segment_crossings(_shapes.star()) == 0
    t = 2 * np.pi * np.arange(400) / 400
    figure_eight = np.stack([np.sin(t), np.sin(t) * np.cos(t)], -1)
    assert _curves.segment_crossings(figure_eight) == 1
    pentagram = _shapes.circle(5)[[0, 2, 4, 1, 3]]
    assert _curves.segment_crossings(pentagram) == 5


@pytest.mark.parametrize("stretch", [(1.0, 8.0), (8.0, 1.0)], ids=["tall", "wide"])
@pytest.mark.parametrize("closed", [True, False], ids=["closed", "open"])
def test_overlapping_edge_pairs_are_every_overlapping_pair_whichever_axis_is_swept(stretch, closed):
    """The sweep runs along the axis where boxes overlap least (y for the tall curves, x for
    the wide): either way the pairs are exactly those a brute-force test of every box pair
    finds, within each curve, neighbours and an open curve's missing edge left out."""
    rng = np.random.default_rng(3)
    n, count = 30, 3
    curves = rng.normal(size=(count, n, 2)) * np.asarray(stretch)
    ends = np.roll(curves, -1, axis=1)
    low = np.minimum(curves, ends).reshape(-1, 2)
    high = np.maximum(curves, ends).reshape(-1, 2)
    i, j = _curves.overlapping_edge_pairs(low, high, n, closed)
    found = [tuple(sorted(pair)) for pair in zip(i.tolist(), j.tolist(), strict=True)]
    expected = set()
    for i in range(count * n):
        for j in range(i + 1, count * n):
            same_curve, gap = i // n == j // n, j - i
            neighbours = gap == 1 or (closed and gap == n - 1)
            missing = not closed and (i % n == n - 1 or j % n == n - 1)
            overlap = np.all(low[i] <= high[j]) and np.all(low[j] <= high[i])
            if same_curve and not neighbours and not missing and overlap:
                expected.add((i, j))
    assert len(expected) > 50
    assert set(found) == expected
    assert len(found) == len(expected)  # each pair once


def test_crossing_count_agrees_with_a_brute_force_count():
    rng = np.random.default_rng(0)
    curve = rng.normal(size=(40, 2))
    a, b = curve, np.roll(curve, -1, 0)

    def orient(p, q, r):
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    brute = 0
    for i in range(40):
        for j in range(i + 2, 40):
            if i == 0 and j == 39:
                continue
            if (
                orient(a[i], b[i], a[j]) * orient(a[i], b[i], b[j]) < 0
                and orient(a[j], b[j], a[i]) * orient(a[j], b[j], b[i]) < 0
            ):
                brute += 1
    assert brute > 10
    assert _curves.segment_crossings(curve) == brute


def test_normalisation_does_not_depend_on_rotation():
    a, b = _shapes.square(2.0), _shapes.ellipse(100, 2.0, 0.5)
    _, scale = _curves.normalising_similarity(a, b)
    _, turned = _curves.normalising_similarity(_curves.rotate(a, 0.7), _curves.rotate(b, 0.7))
    assert scale == pytest.approx(turned, rel=1e-12)
    assert scale == pytest.approx(1 / 4.0, rel=1e-12)  # the ellipse's long axis is 4


def test_the_diameter_is_the_farthest_pair_of_points():
    # Against every pair: exactly the same number (the same two points), for a cloud, a
    # curve, and points all on one line (which Qhull refuses).
    rng = np.random.default_rng(7)
    line = np.outer(rng.uniform(-3.0, 2.0, 50), [0.6, -0.8]) + np.array([1.0, 2.0])
    for points in (rng.normal(size=(300, 2)), _shapes.star(), line):
        pairs = points[:, None, :] - points[None, :, :]
        brute = float(np.sqrt(np.max(np.sum(pairs**2, axis=-1))))
        assert _curves.diameter(points) == brute
