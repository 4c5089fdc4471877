# SPDX-License-Identifier: GPL-3.0-or-later
"""Open curves (strokes): the open forms of the metrics, exact ends, the direction match,
straight strokes, crossings and invariance (docs/method.md, "Open curves")."""

import functools
import types

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from solver_core import InputError, SolverOptions, _curves, _energies, geodesic, path_energy
from solver_core._precondition import precondition, precondition_inverse, preconditioner

# Few steps and points: none of these properties needs the default 10 × 256.
GRID = {"steps": 6, "points": 64}


def _stroke(x, y):
    return np.stack([np.asarray(x, float), np.asarray(y, float)], -1)


_T = np.linspace(0.0, 1.0, 50)
# A stroke that bends one way, and the same shape moved and bent a little more.
BENT = _stroke(_T, 0.3 * np.sin(np.pi * _T))
BENT_MORE = _stroke(0.2 + 1.1 * _T, 0.5 + 0.45 * np.sin(np.pi * _T))


@functools.cache
def _solve(source_name: str, target_name: str, metric: str, **options):
    curves = {"bent": BENT, "bent_more": BENT_MORE, "bent_more_reversed": BENT_MORE[::-1]}
    return geodesic(
        curves[source_name], curves[target_name], metric=metric, closed=False, **GRID, **options
    )


def _distance_to_polyline(points, polyline):
    return _curves.distance_to_polygon(points, polyline, closed=False)


@pytest.mark.parametrize("metric", ["bv2", "h2"])
def test_open_ends_are_exact_and_the_morph_beats_its_start(metric):
    # Exactness does not need a converged solve: a short limit keeps the test fast.
    result = _solve("bent", "bent_more", metric, max_iterations=300)
    path = result.path
    assert path.shape == (6, 64, 2)
    assert np.all(np.isfinite(path))
    size = np.ptp(BENT_MORE, axis=0).max()
    # Rounding of the normalisation and its inverse alone: 1e-12 of the curves' size.
    np.testing.assert_allclose(path[0], _curves.resample_open(BENT, 64), atol=1e-12 * size)
    np.testing.assert_allclose(path[0][[0, -1]], BENT[[0, -1]], atol=1e-12 * size)
    np.testing.assert_allclose(path[-1][[0, -1]], BENT_MORE[[0, -1]], atol=1e-12 * size)
    # Every point of the last curve on the target stroke (to rounding), in order along it.
    assert _distance_to_polyline(path[-1], BENT_MORE).max() <= 1e-9 * size
    along = _curves.closest_arclength(path[-1], BENT_MORE, closed=False)
    assert np.all(np.diff(along) >= -1e-12)
    assert result.energy < result.initial_energy
    assert result.crossings.tolist() == [0] * 6
    assert result.blend_crossings.tolist() == [0] * 5


@pytest.mark.parametrize("metric", ["bv2", "h2"])
def test_a_straight_segment_grows_into_a_longer_segment_through_segments(metric):
    # On one centre (Align Position) both segments lie on one 30° line: the reflection across
    # it maps the problem to itself, and the straight path is the geodesic. Rounding puts
    # the iterates off the line by ~1e-16, which the first iterations amplify, and the
    # stopping test (a relative decrease of 1e-6) leaves a bow whose energy is of second
    # order in it: 1e-4 of the size (measured 1e-5 to 3.4e-5), invisible on any stroke.
    direction = np.array([np.cos(np.pi / 6), np.sin(np.pi / 6)])
    normal = np.array([-direction[1], direction[0]])
    short = np.linspace(0.0, 1.0, 20)[:, None] * direction
    long = 0.5 * direction + np.linspace(0.0, 2.0, 30)[:, None] * direction + 0.5 * normal
    result = geodesic(short, long, metric=metric, closed=False, **GRID)
    assert result.status in ("converged", "iteration_limit"), result.message
    for curve in result.path:
        chord = curve[-1] - curve[0]
        unit = chord / np.linalg.norm(chord)
        across = (curve - curve[0]) @ np.array([-unit[1], unit[0]])
        # A segment: every point on the line of its ends.
        assert np.abs(across).max() <= 1e-4
        # Parallel to both ends.
        assert abs(unit @ normal) <= 1e-4
        # In order along it, never folding back.
        assert np.all(np.diff((curve - curve[0]) @ unit) > 0)
    lengths = [np.linalg.norm(curve[-1] - curve[0]) for curve in result.path]
    assert np.all(np.diff(lengths) > 0)  # it grows all the way, never overshooting


def test_a_reversed_target_is_matched_end_to_end():
    forward = _solve("bent", "bent_more", "h2")
    reversed_ = _solve("bent", "bent_more_reversed", "h2")
    # The source's first point goes to the target's left end whichever way it was given.
    size = np.ptp(BENT_MORE, axis=0).max()
    np.testing.assert_allclose(reversed_.path[-1][0], BENT_MORE[0], atol=1e-12 * size)
    np.testing.assert_allclose(reversed_.path[-1][-1], BENT_MORE[-1], atol=1e-12 * size)
    # The same morph as with the target given forwards: no end-for-end flip on the way. The
    # reversed stroke resamples to the same points up to rounding, which L-BFGS carries
    # along (measured 2.6e-5 of the size): 1e-3 of it, where a flip would be the whole size.
    np.testing.assert_allclose(reversed_.path, forward.path, atol=1e-3 * size)
    first_points = reversed_.path[:, 0, 0]
    assert np.all(first_points < reversed_.path[:, -1, 0])


def test_an_arc_straightens_into_a_line_without_crossing():
    arc = _stroke(np.cos(np.pi * (1 - _T)), np.sin(np.pi * (1 - _T)))
    line = _stroke(2 * _T - 1, 0 * _T)
    result = geodesic(arc, line, metric="bv2", closed=False, **GRID)
    assert result.status in ("converged", "iteration_limit"), result.message
    assert result.crossings.tolist() == [0] * 6
    # No frame Blender can play between the keys crosses either (exact in s).
    assert result.blend_crossings.tolist() == [0] * 5
    assert result.self_intersections == ()
    # Straightening, not collapsing: the in-betweens keep a fair share of the ends' size.
    diameters = [_curves.diameter(curve) for curve in result.path]
    assert min(diameters) >= 0.9 * min(diameters[0], diameters[-1])


def test_a_spiral_reversing_its_winding_is_morphed_without_crossing():
    # Two turns one way into two turns the other, outer end to outer end: the linear start
    # passes the stroke through itself, and so does the geodesic without self-avoidance
    # (benchmarks/stroke_crossings.py, the spiral-mirror rows).
    turns = np.linspace(0.3, 1.0, 120)
    spiral = _stroke(turns * np.cos(4 * np.pi * turns), turns * np.sin(4 * np.pi * turns))
    reversed_spiral = (spiral * [1.0, -1.0])[::-1]
    result = geodesic(spiral, reversed_spiral, metric="h2", closed=False, steps=8, points=96)
    assert "the crossing-free start gave the path kept" in result.message, result.message
    assert result.crossings.tolist() == [0] * 8
    assert result.blend_crossings.tolist() == [0] * 7  # exact in s, every pair
    for end, curve in ((result.path[0], spiral), (result.path[-1], reversed_spiral)):
        # Exact ends: every point on the given stroke, its two ends on the stroke's own.
        assert _distance_to_polyline(end, curve).max() < 1e-9
        np.testing.assert_allclose(end[[0, -1]], curve[[0, -1]], atol=1e-12)


def test_translating_both_inputs_translates_the_path():
    shift = np.array([3.0, -2.0])
    moved = geodesic(BENT + shift, BENT_MORE + shift, metric="h2", closed=False, **GRID)
    result = _solve("bent", "bent_more", "h2")
    size = np.ptp(BENT_MORE, axis=0).max()
    # The normalisation rounds differently for the moved inputs, and L-BFGS carries that
    # along: within 1% of the size, as between two machines (docs/method.md).
    np.testing.assert_allclose(moved.path, result.path + shift, atol=1e-2 * size)
    assert moved.energy == pytest.approx(result.energy, rel=1e-3)


def test_open_metrics_have_no_wrap_around_terms():
    # A translation v ≡ c of an open polyline costs |c| L in BV² (J0) and λ0 |c|² L in H²,
    # with L its length: the chord from its last point back to its first counts nowhere.
    curve = _stroke(_T, _T**2)
    length = _curves.curve_length(curve, closed=False)
    field = np.tile([0.3, -0.4], (len(curve), 1))
    weights = jnp.asarray([1.0, 1.0, 1.0])
    bv2 = float(_energies.bv2_norm(jnp.asarray(curve), jnp.asarray(field), weights, 0.0, False))
    h2 = float(_energies.h2_norm_squared(jnp.asarray(curve), jnp.asarray(field), weights, False))
    assert bv2 == pytest.approx(0.5 * length, rel=1e-12)
    assert h2 == pytest.approx(0.25 * length, rel=1e-12)
    # A field that only bends the far end: its J2 jump sits at interior vertices only.
    assert np.isfinite(path_energy(np.stack([curve, curve + field]), closed=False))


def _open_inner_by_hand(a, b, sigma, delta):
    """Σ_i Σ_j k(c_i, d_j) ⟨e_i, f_j⟩ over the open polylines' own edges only."""
    centres_a, edges_a = 0.5 * (a[1:] + a[:-1]), np.diff(a, axis=0)
    centres_b, edges_b = 0.5 * (b[1:] + b[:-1]), np.diff(b, axis=0)
    squared = np.sum((centres_a[:, None] - centres_b[None]) ** 2, axis=-1)
    kernel = np.exp(-squared / (2 * sigma**2)) + np.exp(-squared / (2 * delta**2))
    return float(np.sum(kernel * (edges_a @ edges_b.T)))


def test_open_kernel_fidelity_sums_over_the_strokes_own_edges():
    a, b = _curves.resample_open(BENT, 40), _curves.resample_open(BENT_MORE, 40)
    inner = float(_energies.kernel_inner(jnp.asarray(a), jnp.asarray(b), 0.25, 0.05, closed=False))
    assert inner == pytest.approx(_open_inner_by_hand(a, b, 0.25, 0.05), rel=1e-12)
    # The fused value and gradient of the fidelity agree with plain autodiff of the sums.
    target_self = _open_inner_by_hand(b, b, 0.25, 0.05)
    args = (jnp.asarray(b), target_self, 0.25, 0.05, "currents", False)
    value = float(_energies.fidelity_jax(jnp.asarray(a), *args))
    reference = _open_inner_by_hand(a, a, 0.25, 0.05) + target_self - 2 * inner
    assert value == pytest.approx(reference, rel=1e-10)
    fused = jax.grad(lambda curve: _energies.fidelity_jax(curve, *args))(jnp.asarray(a))
    plain = jax.grad(lambda curve: _energies._reference_fidelity(curve, *args[:5], closed=False))(
        jnp.asarray(a)
    )
    np.testing.assert_allclose(fused, plain, rtol=1e-9, atol=1e-12)


def test_the_cosine_preconditioner_is_inverted_exactly():
    options = SolverOptions.create(closed=False, **GRID)
    curves = np.stack([_curves.resample_open(BENT, 64) * (1 + 0.1 * k) for k in range(5)])
    scales = preconditioner(curves, options, exact_ends=True)
    assert scales.space_scale.shape == (5, 64)  # one scale per cosine mode
    # The fields of the problem that precondition reads; the end does not slide.
    data = types.SimpleNamespace(scales=scales, end_matrix=jnp.eye(64), end_slide=jnp.asarray(0.0))
    variables = precondition_inverse(curves, data, closed=False)
    np.testing.assert_allclose(
        np.asarray(precondition(jnp.asarray(variables), data, closed=False)), curves, atol=1e-12
    )


def test_open_curves_are_validated_as_strokes():
    with pytest.raises(InputError, match="at least 2 distinct points"):
        geodesic([[0, 0], [0, 0], [0, 0]], BENT, closed=False)
    with pytest.raises(InputError, match="closed must be True or False"):
        SolverOptions.create(closed="no")
    # Two points are a stroke; collinear points enclose no area, which an open curve need not.
    assert len(_curves.as_curve([[0, 0], [1, 0], [2, 0]], closed=False)) == 3
    with pytest.raises(InputError, match="zero area"):
        _curves.as_curve([[0, 0], [1, 0], [2, 0]])


def test_open_resampling_keeps_both_ends_and_corners_uniform_between():
    corner = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]])
    resampled = _curves.resample_open(corner, 31)
    assert np.array_equal(resampled[[0, -1]], corner[[0, -1]])
    assert any(np.allclose(point, [1.0, 0.0], atol=1e-15) for point in resampled)
    steps = np.linalg.norm(np.diff(resampled, axis=0), axis=1)
    # 30 intervals over lengths 1 and 2: 10 and 20 of 0.1 each.
    np.testing.assert_allclose(steps, 0.1, rtol=1e-12)


def test_the_first_and_last_edges_of_an_open_curve_are_not_neighbours():
    # An almost closed stroke whose last edge crosses its first.
    hook = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [1.0, 2.0], [1.0, -1.0]])
    assert _curves.segment_crossings(hook, closed=False) == 1
    # A U whose closing chord would cross nothing of it, and whose ends are far apart.
    u_shape = np.array([[0.0, 2.0], [0.0, 0.0], [1.0, 0.0], [1.0, 2.0]])
    assert _curves.segment_crossings(u_shape, closed=False) == 0
    # A Z: the chord from its last point back to its first would cross its middle edge.
    z_shape = np.array([[0.0, 1.0], [1.0, 1.0], [0.0, 0.0], [1.0, 0.0]])
    assert _curves.segment_crossings(z_shape, closed=False) == 0
    assert _curves.segment_crossings(z_shape) > 0
