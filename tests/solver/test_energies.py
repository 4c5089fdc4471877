# SPDX-License-Identifier: GPL-3.0-or-later
"""The discrete metrics against the analytic values on a circle (docs/method.md, "Energies"),
and their gradients against finite differences."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from solver_core import _shapes, path_energy
from solver_core._energies import (
    bv2_norm,
    fidelity_jax,
    h2_norm_squared,
    kernel_inner,
    path_energy_jax,
)

RADIUS = 0.7
ONE_TERM = {0: jnp.array([1.0, 0, 0]), 1: jnp.array([0, 1.0, 0]), 2: jnp.array([0, 0, 1.0])}
# Circle of radius r, scaling field v = γ − centre (docs/method.md, "Analytic checks").
BV2_EXACT = {0: 2 * np.pi * RADIUS**2, 1: 2 * np.pi * RADIUS, 2: 2 * np.pi}
H2_EXACT = {0: 2 * np.pi * RADIUS**3, 1: 2 * np.pi * RADIUS, 2: 2 * np.pi / RADIUS}


def _scaling_field(n):
    curve = jnp.asarray(_shapes.circle(n, RADIUS, centre=(0.3, -0.2)))
    return curve, curve - jnp.array([0.3, -0.2])


@pytest.mark.parametrize("term", [0, 1, 2])
def test_bv2_terms_converge_to_circle_values_at_second_order(term):
    sizes = np.array([32, 64, 128, 256, 512])
    errors = []
    for n in sizes:
        curve, field = _scaling_field(n)
        value = float(bv2_norm(curve, field, ONE_TERM[term], 0.0))
        errors.append(abs(value - BV2_EXACT[term]) / BV2_EXACT[term])
    # The inscribed n-gon's perimeter, area and chordal turning (n·2 sin(π/n)) all
    # converge like 1/n².
    slope = np.polyfit(np.log(sizes), np.log(errors), 1)[0]
    assert slope == pytest.approx(-2.0, abs=0.05)
    assert errors[-1] < 1e-4


@pytest.mark.parametrize("term", [0, 1, 2])
def test_h2_terms_converge_to_circle_values_at_second_order(term):
    sizes = np.array([32, 64, 128, 256, 512])
    errors = []
    for n in sizes:
        curve, field = _scaling_field(n)
        value = float(h2_norm_squared(curve, field, ONE_TERM[term]))
        errors.append(abs(value - H2_EXACT[term]) / H2_EXACT[term])
    slope = np.polyfit(np.log(sizes), np.log(errors), 1)[0]
    assert slope == pytest.approx(-2.0, abs=0.05)
    assert errors[-1] < 1e-4


def test_translation_costs_only_the_order_zero_term():
    curve = jnp.asarray(_shapes.ellipse(200))
    c = jnp.array([0.3, -0.4])
    field = jnp.broadcast_to(c, curve.shape)
    length = float(jnp.sum(jnp.linalg.norm(jnp.roll(curve, -1, 0) - curve, axis=1)))
    speed = float(jnp.linalg.norm(c))
    # J0 = |c|·L exactly (trapezoid of a constant), J1 = J2 = 0.
    assert float(bv2_norm(curve, field, ONE_TERM[0], 0.0)) == pytest.approx(speed * length, 1e-12)
    assert float(bv2_norm(curve, field, jnp.array([0, 1.0, 1.0]), 0.0)) == pytest.approx(
        0, abs=1e-12
    )
    weights = jnp.array([2.0, 5.0, 7.0])
    assert float(h2_norm_squared(curve, field, weights)) == pytest.approx(
        2.0 * speed**2 * length, 1e-12
    )


def test_smoothing_only_adds_and_vanishes_as_eps_goes_to_zero():
    curve, field = _scaling_field(128)
    weights = jnp.array([1.0, 1.0, 1.0])
    exact = float(bv2_norm(curve, field, weights, 0.0))
    values = [float(bv2_norm(curve, field, weights, eps)) for eps in (1e-1, 1e-2, 1e-3)]
    assert values[0] > values[1] > values[2] > exact
    assert values[2] - exact < 1e-3 * 128  # |x|_ε − |x| ≤ ε, summed over n vertices


def test_norms_of_a_stack_of_curves_are_each_curves_own():
    # The norms are shape-polymorphic over leading axes (a path's steps are one batch): on a
    # [steps, n] stack each row must be summed alone (a sum over the wrong axis would mix
    # curves; a sum over all would give every row the same value).
    curves = jnp.stack([jnp.asarray(_shapes.ellipse(96, 1.0 + 0.2 * k, 0.6)) for k in range(4)])
    fields = jnp.stack([jnp.roll(curves[k], k + 1, axis=0) - curves[k] for k in range(4)])
    weights = jnp.array([1.0, 0.5, 2.0])
    stacked_bv2 = np.asarray(bv2_norm(curves, fields, weights, 1e-2))
    stacked_h2 = np.asarray(h2_norm_squared(curves, fields, weights))
    assert stacked_bv2.shape == stacked_h2.shape == (4,)
    for k in range(4):
        # The same sums, batched: equal to rounding (~1e-16 relative).
        assert stacked_bv2[k] == pytest.approx(
            float(bv2_norm(curves[k], fields[k], weights, 1e-2)), rel=1e-13
        )
        assert stacked_h2[k] == pytest.approx(
            float(h2_norm_squared(curves[k], fields[k], weights)), rel=1e-13
        )
    assert len(set(np.round(stacked_h2, 6))) == 4  # the rows differ: not one shared sum


def _finite_difference_check(function, x, seed=0):
    """Directional derivative by central differences vs autodiff, ε = √eps·scale."""
    direction = jax.random.normal(jax.random.PRNGKey(seed), x.shape)
    direction = direction / jnp.linalg.norm(direction)
    h = np.sqrt(np.finfo(float).eps) * float(jnp.max(jnp.abs(x)))
    numeric = (function(x + h * direction) - function(x - h * direction)) / (2 * h)
    analytic = jnp.vdot(jax.grad(function)(x), direction)
    return float(numeric), float(analytic)


@pytest.mark.parametrize("metric", ["bv2", "h2"])
def test_energy_gradient_matches_finite_differences(metric):
    source = jnp.asarray(_shapes.circle(64))
    target = jnp.asarray(_shapes.ellipse(64, 1.2, 0.5) + 0.1)
    times = jnp.linspace(0, 1, 6)[:, None, None]
    path = (1 - times) * source + times * target + 0.01 * jnp.sin(7 * times)
    weights = jnp.array([1.0, 0.5, 1.0])
    numeric, analytic = _finite_difference_check(
        lambda p: path_energy_jax(p, metric, weights, 1e-2, "midpoint"), path
    )
    # Central differences at h ≈ 1.5e-8 are accurate to ~1e-7 relative here.
    assert analytic == pytest.approx(numeric, rel=1e-6)


@pytest.mark.parametrize("kind", ["currents", "varifold"])
def test_fidelity_gradient_matches_finite_differences(kind):
    target = jnp.asarray(_shapes.ellipse(80, 0.5, 0.3))
    curve = jnp.asarray(_shapes.circle(64, 0.4)) + 0.05
    target_self = kernel_inner(target, target, 0.25, 0.05, kind)
    numeric, analytic = _finite_difference_check(
        lambda c: fidelity_jax(c, target, target_self, 0.25, 0.05, kind), curve, seed=1
    )
    assert analytic == pytest.approx(numeric, rel=1e-6)


def test_pairwise_distances_and_dots_match_numpy_broadcasting():
    # The kernel's coordinate-by-coordinate helpers, which both the fused pass and the plain
    # reference sums use, against numpy's broadcast forms: the same float64 operations per
    # entry, so equal to rounding.
    from solver_core import _energies

    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(7, 2)), rng.normal(size=(5, 2))
    expected = np.sum((a[:, None, :] - b[None, :, :]) ** 2, axis=-1)
    squared = _energies._pairwise_squared_distance(jnp.asarray(a), jnp.asarray(b))
    np.testing.assert_allclose(squared, expected, rtol=1e-14, atol=0)
    dots = _energies._pairwise_dots(jnp.asarray(a), jnp.asarray(b))
    np.testing.assert_allclose(dots, a @ b.T, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("kind", ["currents", "varifold"])
@pytest.mark.parametrize("dense_limit", [None, 1000])
def test_fused_fidelity_matches_autodiff_of_the_plain_sums(kind, dense_limit, monkeypatch):
    # The fused value-and-gradient (custom JVP) against jax.grad of the plain kernel sums,
    # in one pass and, with the dense limit lowered, in blocks of rows (64 rows against
    # 64 + 48 columns: blocks of 8). Both are float64 sums of the same terms in another
    # order: they agree to rounding (measured ≤ 1e-14 relative).
    from solver_core import _energies

    if dense_limit is not None:
        monkeypatch.setattr(_energies, "_DENSE_LIMIT", dense_limit)
        assert _energies._row_block(64, 64 + 48) == 8
    target = jnp.asarray(_shapes.ellipse(48, 0.5, 0.3))
    curve = jnp.asarray(_shapes.circle(64, 0.4)) + 0.05
    curve = curve + 0.01 * jnp.sin(0.7 * jnp.arange(64))[:, None]
    target_self = kernel_inner(target, target, 0.25, 0.05, kind)
    arguments = (target, target_self, 0.25, 0.05, kind)
    value, gradient = jax.value_and_grad(fidelity_jax)(curve, *arguments)
    plain_value, plain_gradient = jax.value_and_grad(_energies._reference_fidelity)(
        curve, *arguments
    )
    assert float(value) == pytest.approx(float(plain_value), rel=1e-12)
    scale = float(jnp.abs(plain_gradient).max())
    np.testing.assert_allclose(gradient, plain_gradient, rtol=0, atol=1e-12 * scale)
    # Derivatives in the target and a kernel width take the autodiff path of the rule.
    in_target = jax.grad(fidelity_jax, argnums=(1, 3))(curve, *arguments)
    plain_in_target = jax.grad(_energies._reference_fidelity, argnums=(1, 3))(curve, *arguments)
    np.testing.assert_allclose(in_target[0], plain_in_target[0], rtol=1e-12, atol=1e-14)
    assert float(in_target[1]) == pytest.approx(float(plain_in_target[1]), rel=1e-12)


def _square_sampled(per_side, shift=0.0):
    corners = _shapes.square(1.0)
    sides = [
        a + (b - a) * ((np.arange(per_side) + shift) / per_side)[:, None]
        for a, b in zip(corners, np.roll(corners, -1, 0), strict=True)
    ]
    return jnp.asarray(np.concatenate(sides))


def test_fidelity_is_zero_on_the_same_curve_and_ignores_parametrisation():
    target = _square_sampled(60)
    target_self = kernel_inner(target, target, 0.25, 0.05)
    assert float(fidelity_jax(target, target, target_self, 0.25, 0.05)) == pytest.approx(
        0, abs=1e-12
    )
    # The same square sampled otherwise (other count, shifted samples) is nearly at
    # distance 0, while a shift by a tenth of the side is far: only the shape matters.
    resampled = float(fidelity_jax(_square_sampled(45, 0.5), target, target_self, 0.25, 0.05))
    moved = float(fidelity_jax(target + 0.1, target, target_self, 0.25, 0.05))
    assert resampled < 1e-3 * moved
    # Reversing the orientation gives a large distance: currents are oriented.
    reversed_square = jnp.asarray(np.asarray(target)[::-1].copy())
    assert float(fidelity_jax(reversed_square, target, target_self, 0.25, 0.05)) > moved


def test_path_energy_of_a_linear_blend_is_positive_and_scale_free():
    source, target = _shapes.circle(128), _shapes.ellipse(128, 1.5, 0.5)
    times = np.linspace(0, 1, 10)[:, None, None]
    blend = (1 - times) * source + times * target
    energy = path_energy(blend, metric="h2")
    assert energy > 0
    # Normalisation makes the value independent of the caller's units.
    assert path_energy(3.0 * blend + 7.0, metric="h2") == pytest.approx(energy, rel=1e-10)
    # The left rule differs from the midpoint rule (the paper's rule is not symmetric).
    assert path_energy(blend, metric="h2", rule="left") != pytest.approx(energy, rel=1e-3)
