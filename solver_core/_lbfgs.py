# SPDX-License-Identifier: GPL-3.0-or-later
r"""L-BFGS's direction in its compact form, as an Optax transformation.

Optax's :func:`optax.scale_by_lbfgs` multiplies the gradient by the limited-memory inverse
Hessian with the two-loop recursion: two loops of ``m`` steps, each an inner product and an
update over all the variables. On XLA's CPU each step is a handful of small programs, and at
the solver's memory (30) and size (9 × 256 × 2 variables) the loops are most of the
optimiser's time (docs/benchmarks.md, "Optimiser overhead"). The same matrix has a compact
form (Byrd, Nocedal and Schnabel, *Representations of quasi-Newton matrices and their use
in limited memory methods*, Math. Programming 63, 1994), which needs four products of the
``m × d`` memory with a vector (three more keep its small matrices up to date) and two
``m × m`` triangular solves:

.. math::

    H g = γ g + S R^{-T} \big( (D + γ Yᵀ Y) u − γ Yᵀ g \big) − γ Y u, \qquad u = R^{-1} Sᵀ g,

with ``S``, ``Y`` the stored steps and gradient changes, oldest first, ``R`` the upper
triangle of ``Sᵀ Y`` (``Rᵢⱼ = sᵢᵀ yⱼ`` for ``i ≤ j``), ``D`` its diagonal. ``Sᵀ Y`` and
``Yᵀ Y`` are kept up to date one row and column at a time, as a pair replaces the oldest.

Promise: :func:`scale_by_compact_lbfgs` gives the direction :func:`optax.scale_by_lbfgs`
gives, up to rounding, from the same gradients and parameters, including its choices: ``γ``
from the newest pair (``sᵀy / yᵀy``; ``min(1, 1/|g|)`` at the first step) and a pair with
``sᵀy = 0`` left out (the memory's unfilled slots). Flat parameter vectors only (the solver
hands the optimiser one). :func:`lbfgs` is :func:`optax.lbfgs` with this direction.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import optax


class CompactLBFGSState(NamedTuple):
    """The last parameters and gradient, the memory of ``m`` steps ``S`` and gradient
    changes ``Y`` (``[m, d]``, a ring: slot ``(count − 1) % m`` is the newest), and their
    products ``steps_changes[i, j] = sᵢ · yⱼ`` and ``changes_changes[i, j] = yᵢ · yⱼ``."""

    count: jax.Array
    params: jax.Array
    updates: jax.Array
    steps: jax.Array
    changes: jax.Array
    steps_changes: jax.Array
    changes_changes: jax.Array


def scale_by_compact_lbfgs(memory_size: int) -> optax.GradientTransformation:
    """The L-BFGS direction ``H g`` (not negated: chain it with ``optax.scale(-1.0)`` and a
    line search, as :func:`lbfgs` does), by the compact form."""
    if memory_size < 1:
        raise ValueError("memory_size must be >= 1")

    def init(params):
        if params.ndim != 1:
            raise ValueError("the compact L-BFGS takes a flat parameter vector")
        memory = jnp.zeros((memory_size, params.shape[0]), params.dtype)
        products = jnp.zeros((memory_size, memory_size), params.dtype)
        return CompactLBFGSState(
            count=jnp.asarray(0, jnp.int32),
            params=jnp.zeros_like(params),
            updates=jnp.zeros_like(params),
            steps=memory,
            changes=memory,
            steps_changes=products,
            changes_changes=products,
        )

    def update(gradient, state, params):
        first = state.count == 0
        step = jnp.where(first, 0.0, params - state.params)
        change = jnp.where(first, 0.0, gradient - state.updates)
        newest = (state.count - 1) % memory_size

        def dot(u, w):
            # A fused multiply-and-sum: XLA's CPU dot costs a few microseconds more.
            return jnp.sum(u * w)

        # Products with the memory as it was, the slot the new pair takes then set apart, so
        # that no product reads the buffer this step writes (XLA's CPU code is slower there).
        def with_new(old, new):
            return old.at[newest].set(new)

        curvature, change_sq = dot(change, step), dot(change, change)
        steps_change = with_new(state.steps @ change, curvature)
        changes_step = with_new(state.changes @ step, curvature)
        changes_change = with_new(state.changes @ change, change_sq)
        steps_gradient = with_new(state.steps @ gradient, dot(step, gradient))
        changes_gradient = with_new(state.changes @ gradient, dot(change, gradient))
        steps_changes = state.steps_changes.at[newest, :].set(changes_step)
        steps_changes = steps_changes.at[:, newest].set(steps_change)
        changes_changes = state.changes_changes.at[newest, :].set(changes_change)
        changes_changes = changes_changes.at[:, newest].set(changes_change)

        scale = jnp.where(change_sq > 0, curvature / jnp.where(change_sq > 0, change_sq, 1.0), 1.0)
        # The first step's scale: a capped reciprocal of the gradient's norm (Optax's choice).
        scale = jnp.where(first, jnp.minimum(1.0, 1.0 / jnp.sqrt(dot(gradient, gradient))), scale)
        on_steps, on_changes = _memory_coefficients(
            steps_gradient, changes_gradient, steps_changes, changes_changes, scale, state.count
        )
        # H g = γ g + S a − γ Y b, with the new pair in its slot: the old rows' products,
        # and the new rows' difference from the old ones.
        on_changes = scale * on_changes
        direction = (
            scale * gradient
            + on_steps @ state.steps
            - on_changes @ state.changes
            + on_steps[newest] * (step - state.steps[newest])
            - on_changes[newest] * (change - state.changes[newest])
        )
        return direction, CompactLBFGSState(
            count=optax.safe_increment(state.count),
            params=params,
            updates=gradient,
            steps=state.steps.at[newest].set(step),
            changes=state.changes.at[newest].set(change),
            steps_changes=steps_changes,
            changes_changes=changes_changes,
        )

    return optax.GradientTransformation(init, update)


def _memory_coefficients(
    steps_gradient, changes_gradient, steps_changes, changes_changes, scale, count
):
    """``a = R^{-T}((D + γ YᵀY) u − γ Yᵀg)`` and ``b = u = R^{-1} Sᵀg`` of the compact
    form, per slot of the ring; the triangle is the pairs' in age order."""
    memory_size = steps_gradient.shape[0]
    # Slot count % m holds the oldest pair (the newest is the one before it).
    order = (count + jnp.arange(memory_size)) % memory_size
    by_age = jnp.ix_(order, order)
    products, changes_sq = steps_changes[by_age], changes_changes[by_age]
    curvatures = jnp.diagonal(products)
    # A pair whose sᵀy is 0 (unfilled slots among them) is left out, as its weight 1/sᵀy is
    # 0 in the two loops: its rows and columns are zero, its diagonal one.
    used = curvatures != 0
    both = used[:, None] & used[None, :]
    upper = jnp.where(both, jnp.triu(products), 0.0) + jnp.diag(jnp.where(used, 0.0, 1.0))
    changes_sq = jnp.where(both, changes_sq, 0.0)
    curvatures = jnp.where(used, curvatures, 0.0)
    with_steps = jnp.where(used, steps_gradient[order], 0.0)
    with_changes = jnp.where(used, changes_gradient[order], 0.0)
    inner = _solve_upper(upper, with_steps)
    outer = _solve_upper(
        upper,
        curvatures * inner + scale * (changes_sq @ inner) - scale * with_changes,
        transposed=True,
    )
    # Back from age order to the ring's slots.
    slots = (jnp.arange(memory_size) - count) % memory_size
    return outer[slots], inner[slots]


def _solve_upper(upper, right, transposed: bool = False):
    """``x`` with ``U x = b`` (or ``Uᵀ x = b``) for an upper-triangular ``U``, by
    substitution in XLA's own loop. Not LAPACK's solve: that is a call out of the program to
    each machine's own LAPACK, outside what the compilation cache saves and what every
    machine computes alike (a program that made it, saved to the cache and loaded in a
    fresh process, crashed the test of a warm cache in tests/solver/test_compilation_cache.py)."""
    size = right.shape[0]

    def substitute(k, solution):
        # Back substitution from the last row (U x = b), forward from the first (Uᵀ x = b);
        # the entries not yet solved are 0, so a whole row or column can be taken.
        i = k if transposed else size - 1 - k
        line = upper[:, i] if transposed else upper[i]
        return solution.at[i].set((right[i] - line @ solution) / upper[i, i])

    return jax.lax.fori_loop(0, size, substitute, jnp.zeros_like(right))


def lbfgs(memory_size: int, linesearch=None) -> optax.GradientTransformationExtraArgs:
    """:func:`optax.lbfgs` (no learning rate, Optax's own initial scale) with the direction
    of :func:`scale_by_compact_lbfgs`; ``linesearch`` defaults to Optax's (zoom, at most 20
    steps, first guess 1)."""
    if linesearch is None:
        linesearch = optax.scale_by_zoom_linesearch(
            max_linesearch_steps=20, initial_guess_strategy="one"
        )
    return optax.chain(scale_by_compact_lbfgs(memory_size), optax.scale(-1.0), linesearch)
