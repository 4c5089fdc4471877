# SPDX-License-Identifier: GPL-3.0-or-later
"""The compact L-BFGS direction against Optax's two-loop recursion, step by step."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest

from solver_core import _lbfgs
from solver_core._jit import enable_x64

enable_x64()


def _directions(transformation, gradients, positions):
    state, update = transformation.init(positions[0]), jax.jit(transformation.update)
    directions = []
    for gradient, position in zip(gradients, positions, strict=True):
        direction, state = update(gradient, state, position)
        directions.append(np.asarray(direction))
    return np.array(directions)


@pytest.mark.parametrize("memory", [1, 4, 9])
def test_the_direction_is_optaxs_two_loop_direction(memory):
    # Random pairs (curvature sᵀy of either sign, as a backtracking search allows), more
    # of them than the memory holds, so the ring wraps; one step with an unchanged
    # gradient (sᵀy = 0, left out by both) and the first step (the capped 1/|g| scale).
    # Equal up to rounding: the two forms sum the same matrix in another order (1e-11 of
    # the largest entry; a wrong sign, slot or pair is of order 1).
    rng = np.random.default_rng(memory)
    size, steps = 40, 3 * memory + 5
    gradients = rng.normal(size=(steps, size))
    gradients[steps // 2] = gradients[steps // 2 - 1]
    positions = np.cumsum(rng.normal(scale=0.3, size=(steps, size)), axis=0)
    expected = _directions(optax.scale_by_lbfgs(memory), gradients, positions)
    found = _directions(_lbfgs.scale_by_compact_lbfgs(memory), gradients, positions)
    error = np.abs(found - expected).max(axis=1) / np.abs(expected).max(axis=1)
    assert error.max() < 1e-11
    # The first direction is the gradient scaled by min(1, 1/|g|).
    np.testing.assert_allclose(
        found[0], gradients[0] * min(1.0, 1.0 / np.linalg.norm(gradients[0])), rtol=1e-14
    )


def test_it_minimises_a_quadratic_as_optaxs_lbfgs_does():
    # With the zoom line search, on an ill-conditioned quadratic: the same iterates up to
    # rounding growing along the run, and the minimum reached.
    size = 60
    curvature = jnp.linspace(1.0, 1000.0, size)

    def quadratic(x):
        return 0.5 * jnp.sum(curvature * (x - 1.0) ** 2)

    def run(optimiser, iterations=80):
        value_and_grad = optax.value_and_grad_from_state(quadratic)

        def iterate(_, carry):
            x, state = carry
            value, grad = value_and_grad(x, state=state)
            updates, state = optimiser.update(
                grad, state, x, value=value, grad=grad, value_fn=quadratic
            )
            return optax.apply_updates(x, updates), state

        start = jnp.zeros(size)
        return jax.jit(
            lambda: jax.lax.fori_loop(0, iterations, iterate, (start, optimiser.init(start)))
        )()[0]

    ours, theirs = run(_lbfgs.lbfgs(10)), run(optax.lbfgs(memory_size=10))
    assert float(quadratic(ours)) < 1e-12 * float(quadratic(jnp.zeros(size)))
    np.testing.assert_allclose(ours, theirs, atol=1e-8)


def test_only_flat_parameters_are_taken():
    with pytest.raises(ValueError, match="flat"):
        _lbfgs.scale_by_compact_lbfgs(3).init(jnp.zeros((4, 2)))
    with pytest.raises(ValueError, match="memory_size"):
        _lbfgs.scale_by_compact_lbfgs(0)
