# SPDX-License-Identifier: GPL-3.0-or-later
r"""The objective of a stage and the jitted programs that evaluate and minimise it.

Promises: :func:`objective` is ``w_H H(Γ_N, γ_1) + E_ε(Γ)`` of the path that
:func:`assemble_path` makes from the optimiser's variables and a :class:`._problem.Problem`
(docs/method.md, "Optimisation"); :func:`runners` gives, per configuration, the jitted
``init`` of the optimiser's state and ``run_chunk``, which runs at most ``chunk`` iterations
and says whether the stage converged; :func:`evaluator`, :func:`distance`,
:func:`self_inner` and :func:`path_energy_jit` are the jitted figures of a path. Each is
cached per configuration: a second solve of the same size compiles nothing. Each takes the
static ``closed`` flag of the curves (``False``: open polylines, docs/method.md, "Open
curves"), closed by default.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import optax
import optax.tree_utils as otu

from ._contact import (
    barrier,
    blends_cross,
    contact_curves,
    displacement_sq,
)
from ._energies import fidelity_jax, kernel_inner, path_energy_jax, step_speeds
from ._jit import PersistentJit, host_jit
from ._lbfgs import lbfgs
from ._precondition import precondition
from ._problem import Fidelity, Problem


def assemble_path(free: jax.Array, data: Problem, closed: bool = True) -> jax.Array:
    """The full path from the free curves ``Γ_2 … Γ_N`` and the end mode of the stage.

    The last slot holds the end curve itself (relaxed stages), is ignored in favour of
    ``fixed_end`` (exact ends, fixed), or holds the end's arc-length positions along the
    target polygon in its first column (exact ends, sliding): then the end lies on the
    target by construction while its parametrisation is optimised, except at the points
    pinned to the target's corners (and, open, to its two endpoints).
    """
    positions = end_positions(free, data)
    knots, polygon = data.end_knots, data.end_polygon
    # Around a closed target the positions wrap; along an open one `interp` holds them at
    # its ends.
    s = jnp.mod(positions, knots[-1]) if closed else positions
    slid = jnp.stack([jnp.interp(s, knots, polygon[:, 0]), jnp.interp(s, knots, polygon[:, 1])], -1)
    fixed = 1.0 - data.end_free - data.end_slide
    end = data.end_free * free[-1] + data.end_slide * slid + fixed * data.fixed_end
    return jnp.concatenate([data.start[None], free[:-1], end[None]])


def end_positions(free: jax.Array, data: Problem) -> jax.Array:
    """The sliding end's arc-length positions: the end slot's first column, except at the
    points pinned to the target's corners."""
    pinned = data.corner_mask
    return (1.0 - pinned) * free[-1][:, 0] + pinned * data.corner_positions


# With self-avoidance the sliding end's neighbours stay at least this share of their mean
# spacing apart along the target (end_crowding).
END_SPACING = 0.05


def _end_gaps(free, data: Problem, closed: bool):
    """The gaps along the target between the sliding end's neighbours, and their mean."""
    positions = end_positions(free, data)
    total = data.end_knots[-1]
    if closed:
        gaps = jnp.diff(jnp.concatenate([positions, positions[:1] + total]))
    else:
        gaps = jnp.diff(positions)
    return gaps, total / gaps.shape[0]


def gap_floors(free: np.ndarray, data: Problem, closed: bool = True) -> np.ndarray:
    """Each gap's floor for a slide starting at ``free``: ``END_SPACING`` times the mean gap,
    or the gap as it starts where it is smaller (the fixed end's projection can hold two
    points together), never below 0."""
    gaps, mean = (np.asarray(x) for x in _end_gaps(jnp.asarray(free), data, closed))
    return np.clip(gaps, 0.0, END_SPACING * float(mean))


def end_crowding(free: jax.Array, data: Problem, closed: bool = True) -> jax.Array:
    """How far the sliding end's neighbouring points come closer than their gaps' floors
    (``data.end_gap_floors``, from :func:`gap_floors`): ``Σ max(0, floor − gap)²`` over
    the square of ``END_SPACING`` times the mean gap; zero at the slide's start and while
    every gap is above its floor.

    BV²'s order-0 term weighs each point's speed by its edge's length, so two neighbours
    that travel together and meet on the target save energy: left alone the slide lets them
    merge, and rounding then lets one pass the other, a fold of the end curve: a crossing,
    which self-avoidance promises not to make.
    """
    gaps, mean = _end_gaps(free, data, closed)
    floors = data.end_gap_floors[: gaps.shape[0]]
    return jnp.sum(jnp.maximum(0.0, floors - gaps) ** 2) / (END_SPACING * mean) ** 2


@host_jit
def free_and_path(variables: jax.Array, data: Problem) -> tuple[jax.Array, jax.Array]:
    """The free curves and the full path of an iterate, for the host (one compiled call)."""
    free = precondition(variables, data)
    return free, assemble_path(free, data)


@host_jit
def open_free_and_path(variables: jax.Array, data: Problem) -> tuple[jax.Array, jax.Array]:
    """:func:`free_and_path` of open curves."""
    free = precondition(variables, data, False)
    return free, assemble_path(free, data, False)


def free_and_path_of(closed: bool):
    """:func:`free_and_path` for closed curves, :func:`open_free_and_path` for open ones."""
    return free_and_path if closed else open_free_and_path


def objective(
    variables: jax.Array,
    data: Problem,
    *,
    metric: str,
    rule: str,
    kind: str,
    avoid: bool = False,
    closed: bool = True,
    spaced: bool = False,
):
    """The stage's objective at the optimiser's ``variables``: the path energy at
    ``data.eps`` plus, while its weight is positive, the weighted end fidelity.

    ``spaced`` holds the sliding end's neighbours apart (:func:`end_crowding`): the
    solver's choice with self-avoidance on; without it the program is the paper's sums.

    ``avoid`` adds the self-avoidance barrier on the path's contact curves
    (:mod:`._contact`) and makes the objective infinite at any path of which some blend
    ``(1 − s) Γ_k + s Γ_{k+1}``, ``0 ≤ s ≤ 1``, crosses itself (the keys are such blends), or
    that moved beyond the trust radius within which the crossing test's candidates are
    complete, so no line search accepts one: the barrier keeps the curves apart, the test
    makes sure of it at every frame Blender can play (a step can jump over a contact).
    """
    free = precondition(variables, data, closed)
    path = assemble_path(free, data, closed)
    energy = path_energy_jax(path, metric, data.weights, data.eps, rule, closed)
    if spaced:
        # While the end slides its points are held apart along the target (end_crowding):
        # a multiple of the energy, so it is scale-free, and exactly zero above the floor.
        energy = energy * (1.0 + data.end_slide * end_crowding(free, data, closed))
    terms = data.fidelity

    def with_fidelity():
        return data.fidelity_weight * fidelity_jax(
            path[-1], terms.target, terms.target_self, terms.sigma, terms.delta, kind, closed
        )

    # The exact-ends stage sets the weight to 0: skip the O(n²) kernel there.
    fidelity = jax.lax.cond(
        data.fidelity_weight > 0, with_fidelity, lambda: jnp.zeros((), path.dtype)
    )
    value = energy + fidelity
    if not avoid:
        return value
    value = value + data.contact.weight * barrier(contact_curves(path), data.contact)
    moved_too_far = displacement_sq(path, data.contact) > data.contact.trust_sq
    rejected = moved_too_far | blends_cross(path, data.contact)
    return jnp.where(rejected, jnp.inf, value)


def forget_value(optimiser_state):
    """The optimiser's state with its stored objective value marked unknown, so the next
    iteration evaluates the objective afresh (after the objective itself changed, as when
    the barrier's candidate pairs are rebuilt), keeping L-BFGS's memory."""
    value = otu.tree_get(optimiser_state, "value")
    if value is None:
        return optimiser_state
    return otu.tree_set(optimiser_state, value=jnp.full_like(value, jnp.inf))


# Convergence is judged over windows of this many iterations. A self-avoiding stage's
# longer window: where the guard keeps refusing the long steps near a contact the objective
# can creep along for a few hundred iterations, then fall again once the path has found its
# way round, and ten quiet iterations there are no sign of a minimum (docs/method.md,
# "Self-avoidance").
WINDOW = 10
AVOID_WINDOW = 100


def empty_window(avoid: bool = False) -> tuple[np.ndarray, np.int32]:
    """A stage's convergence window before its first iteration, as ``run_chunk`` takes it:
    the ring of the last :data:`WINDOW` (self-avoiding: :data:`AVOID_WINDOW`) objective
    values, none yet, and how many iterations it has seen."""
    length = AVOID_WINDOW if avoid else WINDOW
    return np.full(length, np.inf), np.int32(0)


@functools.cache
def runners(
    metric: str,
    rule: str,
    kind: str,
    method: str,
    memory: int,
    chunk: int,
    avoid: bool = False,
    closed: bool = True,
    spaced: bool = False,
):
    """Jitted ``init`` and ``run_chunk`` for one configuration (cached: no retrace);
    ``avoid``, ``closed`` and ``spaced`` as :func:`objective` takes them.

    The optimiser sees the variables as one flat vector (the compact L-BFGS takes only
    that; Optax's own cost 14–33% more per iteration over a ``[N-1, n, 2]`` array than over
    the same numbers flat: docs/benchmarks.md, "Optimiser overhead"). The objective
    reshapes them back.
    """
    stage_objective = functools.partial(
        objective, metric=metric, rule=rule, kind=kind, avoid=avoid, closed=closed, spaced=spaced
    )
    window_length = AVOID_WINDOW if avoid else WINDOW

    if method == "lbfgs":
        # Backtracking where a trial path may cross: such a path is infinite, and halving the
        # step is the one answer to that; the zoom search's interpolation of an infinite value
        # spends tens of evaluations per iteration there.
        backtracking = optax.scale_by_backtracking_linesearch(
            max_backtracking_steps=30, decrease_factor=0.5, store_grad=True
        )
        # Optax's L-BFGS, its direction taken by the compact form (._lbfgs: the same
        # direction; the optimiser's time per iteration about halved at 10 x 256,
        # docs/benchmarks.md, "Optimiser overhead").
        optimiser = lbfgs(memory, linesearch=backtracking if avoid else None)

        def init(variables, data):
            # Strong dtypes, as the state returned by a chunk has: else the first chunk of a
            # stage would compile apart from the later ones.
            return jax.tree.map(
                lambda leaf: jax.lax.convert_element_type(leaf, leaf.dtype),
                optimiser.init(variables.reshape(-1)),
            )

        def iterate(value_fn, variables, state, data):
            value, grad = optax.value_and_grad_from_state(value_fn)(variables, data, state=state)
            updates, state = optimiser.update(
                grad, state, variables, value=value, grad=grad, value_fn=value_fn, data=data
            )
            variables = optax.apply_updates(variables, updates)
            return variables, state, otu.tree_get(state, "value")

    else:

        def init(variables, data):
            # Gradient descent's only state is the last accepted step size.
            return jnp.asarray(1e-3, variables.dtype)

        def iterate(value_fn, variables, step, data):
            value, grad = jax.value_and_grad(value_fn)(variables, data)
            slope = jnp.sum(grad * grad)

            def too_long(carry):
                trial, tries = carry
                lowered = value_fn(variables - trial * grad, data)
                armijo = lowered <= value - 0.5 * trial * slope
                return (~armijo | ~jnp.isfinite(lowered)) & (tries < 40)

            # Backtracking from twice the last step (Armijo), as a careful paper-style
            # gradient descent with "an adaptive line search strategy" would.
            step, _ = jax.lax.while_loop(
                too_long, lambda c: (0.5 * c[0], c[1] + 1), (2.0 * step, 0)
            )
            variables = variables - step * grad
            return variables, step, value_fn(variables, data)

    def run_chunk(variables, state, data, window, budget, tolerance):
        shape = variables.shape

        def on_flat(flat, data):
            return stage_objective(flat.reshape(shape), data)

        history = jnp.full((chunk,), jnp.nan, variables.dtype)
        recent, counted = window

        def keep_going(carry):
            k, _, _, _, _, _, (stop, _) = carry
            return (k < budget) & ~stop

        def body(carry):
            k, variables, state, _, history, (recent, counted), _ = carry
            variables, state, value = iterate(on_flat, variables, state, data)
            # Converged once the last `window_length` iterations together lowered the
            # objective by less than `tolerance` each on average: one short step (a cautious
            # line search, a fresh L-BFGS memory) does not stop a stage, a long slow creep
            # does. Asked after every iteration, of the window that ends there: `recent` is a
            # ring of the last values, and this one's slot holds the value a window back.
            slot = counted % window_length
            full = counted >= window_length
            decrease = (recent[slot] - value) / jnp.maximum(jnp.abs(value), 1e-300)
            converged = full & (decrease < window_length * tolerance)
            recent = recent.at[slot].set(value)
            counted = counted + 1
            stop = converged | ~jnp.isfinite(value)
            if avoid:
                # Half way to the trust radius: back to the host for new candidates.
                free = precondition(variables.reshape(shape), data, closed)
                path = assemble_path(free, data, closed)
                moved = displacement_sq(path, data.contact)
                stop = stop | (moved > 0.25 * data.contact.trust_sq)
            window = (recent, counted)
            ends = (stop, converged)
            return k + 1, variables, state, value, history.at[k].set(value), window, ends

        value = jnp.full((), jnp.inf, variables.dtype)  # before the chunk's first iteration
        flat = variables.reshape(-1)
        ends = (jnp.asarray(False), jnp.asarray(False))
        carry = (0, flat, state, value, history, (recent, counted), ends)
        k, flat, state, value, history, window, ends = jax.lax.while_loop(keep_going, body, carry)
        met = ends[1] & jnp.isfinite(value)
        return flat.reshape(shape), state, value, history, k, window, met

    def outputs(args):
        # run_chunk's results: variables and state shaped as given, then scalars.
        variables, state = args[0], args[1]
        return variables, state, 0, 0, 0, (0, 0), 0

    config = (metric, rule, kind, method, memory, chunk, avoid, closed, spaced)
    return jax.jit(init), PersistentJit(run_chunk, config, outputs)


@functools.cache
def evaluator(metric: str, rule: str, kind: str, closed: bool = True):
    """Jitted figures of a finished path: ``(step speeds, end fidelity)`` of
    ``(path, weights, eps, fidelity)``."""

    def evaluate(path, weights, eps, terms: Fidelity):
        speeds = step_speeds(path, metric, weights, eps, rule, closed)
        fidelity = fidelity_jax(
            path[-1], terms.target, terms.target_self, terms.sigma, terms.delta, kind, closed
        )
        return speeds, fidelity

    return host_jit(evaluate)


@functools.cache
def distance(kind: str, closed: bool = True):
    """Jitted kernel distance of a curve to the problem's target: ``(curve, fidelity)``."""
    return host_jit(
        lambda curve, terms: fidelity_jax(
            curve, terms.target, terms.target_self, terms.sigma, terms.delta, kind, closed
        )
    )


@functools.cache
def self_inner(kind: str, closed: bool = True):
    """Jitted kernel inner product of a curve with itself: ``(curve, sigma, delta)``."""
    return host_jit(
        lambda curve, sigma, delta: kernel_inner(curve, curve, sigma, delta, kind, closed)
    )


@functools.cache
def path_energy_jit(metric: str, rule: str, closed: bool = True):
    """Jitted path energy ``Δt Σ ‖v_i‖²``: ``(path, weights, eps)``."""
    return host_jit(
        lambda path, weights, eps: path_energy_jax(path, metric, weights, eps, rule, closed)
    )


@functools.cache
def slide_balance(metric: str, rule: str, closed: bool = True):
    """Jitted mean curvature of the path energy over the interior curves, in the optimiser's
    variables: the mean of Rayleigh quotients along ±1 probes (Hutchinson's estimate of the
    mean eigenvalue of the interior's block of the Hessian).

    :func:`._precondition.slide_scale` makes the sliding end's block about the identity
    (the inverse square root of its own band); the interior's change of variables is a
    model normalised at its translations, whose true curvature grows with the order-0
    weight. At the size-keeping weights the interior's block is thousands of times stiffer
    than the end's, and L-BFGS, whose one scalar scale follows the interior, creeps along
    the end's positions. The solver scales the end's variables by a share of the square root
    of this mean (docs/method.md, "The slide balance").
    """

    def energy(variables, data):
        path = assemble_path(precondition(variables, data, closed), data, closed)
        return path_energy_jax(path, metric, data.weights, data.eps, rule, closed)

    def curvature(variables, data, probes):
        # Central differences of the gradient, batched, as position_curvature takes them: a
        # reverse-mode graph compiles faster than forward-over-reverse products. The probes
        # leave the end slot alone: its positions are arc lengths along the target polygon,
        # piecewise linear, and a difference across a vertex would read its kink.
        step = 1e-7 * jnp.sqrt(jnp.mean(variables[:-1] ** 2))
        trials = variables[None] + step * jnp.concatenate([probes, -probes])
        gradients = jax.vmap(jax.grad(energy), in_axes=(0, None))(trials, data)
        count = probes.shape[0]
        products = (gradients[:count] - gradients[count:]) / (2.0 * step)
        return jnp.mean(
            jnp.sum(products * probes, axis=(1, 2, 3)) / jnp.sum(probes**2, axis=(1, 2, 3))
        )

    return host_jit(curvature)
