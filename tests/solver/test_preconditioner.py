# SPDX-License-Identifier: GPL-3.0-or-later
"""The change of variables that makes L-BFGS fast, measured on the real objective."""

import functools

import jax
import numpy as np
import pytest

from solver_core import GeodesicSolver, SolverOptions, _shapes
from solver_core._objective import assemble_path, free_and_path
from solver_core._objective import objective as stage_objective
from solver_core._precondition import (
    banded_hessian,
    end_stiffening,
    position_curvature,
    precondition_inverse,
    preconditioner,
)


def _measured_stiffening(path, data, options):
    """The end fidelity's stiffening of the end curve, as the relaxed stages measure it."""
    return end_stiffening(
        path, data.weights, data.eps, data.fidelity_weight, data.fidelity, options
    )


def _solve_state(pair, **options):
    # The paper's weights: these tests are about the model of the higher-order terms, which
    # those weights let dominate at the grid's scale (and H² inflate the arm).
    options.setdefault("weights", (1.0, 0.0, 1.0))
    solver = GeodesicSolver(SolverOptions.create(**options))
    state = solver.init(*(make() for make in _shapes.PAIRS[pair]))
    while not solver.terminate(state):
        state = solver.step(state)
    return solver, state


@pytest.mark.parametrize("precondition, bound", [(True, 20.0), (False, None)])
def test_preconditioned_hessian_is_well_conditioned(precondition, bound):
    # H² circle → ellipse, both ends fixed (no sliding): at the solution, the Hessian of the
    # objective in the optimiser's variables, over the interior curves.
    steps, points = 6, 32
    _, state = _solve_state(
        "circle-ellipse", metric="h2", steps=steps, points=points, slide_end=False,
        precondition=precondition, max_iterations=3000, relax_iterations=3000,
    )  # fmt: skip
    objective = functools.partial(stage_objective, metric="h2", rule="midpoint", kind="currents")
    shape = state.variables.shape
    hessian = jax.hessian(lambda x: objective(x.reshape(shape), state.data))(
        state.variables.ravel()
    )
    interior = (steps - 2) * points * 2  # the end slot is ignored once the end is fixed
    eigenvalues = np.linalg.eigvalsh(np.asarray(hessian)[:interior, :interior])
    condition = eigenvalues.max() / eigenvalues.min()
    if precondition:
        # L-BFGS converges in tens of iterations at a condition number of this size.
        assert eigenvalues.min() > 0 and condition < bound
    else:
        # Raw coordinates: the fourth-order term makes it grow like n⁴ (measured ~1e8 at 64).
        assert condition > 1e5


def test_preconditioner_follows_curves_that_grow_during_a_stage():
    # H² inflates the articulated arm's in-betweens (docs/method.md): the per-curve scale
    # the preconditioner was last built for must track each curve's edge length.
    _, state = _solve_state("articulated", metric="h2", steps=6, points=64)
    _, path = (np.asarray(x) for x in free_and_path(state.variables, state.data))
    edges = np.linalg.norm(np.roll(path[1:], -1, axis=1) - path[1:], axis=-1).mean(axis=1)
    scale = np.asarray(state.data.scales.edge_scale)
    start_edge = np.linalg.norm(np.roll(path[0], -1, axis=0) - path[0], axis=-1).mean()
    assert edges.max() > 1.5 * start_edge  # the case this is about: the curves did grow
    # Rebuilt past a 25% drift, so never further off than that (at the last check).
    np.testing.assert_array_less(np.abs(np.log(edges / scale)), np.log(1.25) + 0.05)


@pytest.mark.parametrize("metric", ["h2", "bv2"])
def test_sliding_positions_band_is_the_hessian_band(metric):
    # Five coloured Hessian-vector products in the end's points, projected on the target's
    # tangents, against jax.hessian of the energy in the arc-length positions themselves
    # (through the solver's own interpolation along the target), on the sliding stage of a
    # square target (corners pinned), at a size where the full Hessian is cheap.
    from solver_core import _curves
    from solver_core._energies import path_energy_jax

    solver = GeodesicSolver(SolverOptions.create(metric=metric, steps=4, points=32))
    state = solver.init(_shapes.circle(64), _shapes.square())
    while state.stages[state.stage_index].end != "slide":
        state = solver.step(state)
    free, path = free_and_path(state.variables, state.data)
    data = state.data
    pinned = np.asarray(data.corner_mask)
    assert pinned.sum() == 4  # the square's corners

    def energy(positions):
        slot = jax.numpy.stack([positions, jax.numpy.zeros_like(positions)], -1)
        return path_energy_jax(
            assemble_path(free.at[-1].set(slot), data), metric, data.weights, data.eps,
            "midpoint",
        )  # fmt: skip

    exact = np.asarray(jax.hessian(energy)(free[-1][:, 0]))
    positions = np.asarray(free[-1][:, 0])
    tangents = _curves.tangents_at_arclength(state.target_polygon, positions)
    tangents = tangents * (1.0 - pinned)[:, None]
    products = position_curvature(metric, "midpoint")(
        path, jax.numpy.asarray(tangents), data.weights, data.eps
    )
    band = banded_hessian(np.asarray(products))
    scale = np.abs(exact).max()
    if metric == "h2":
        # A sum of terms coupling points at most two apart: the Hessian is the band, and
        # the colouring recovers all of it.
        np.testing.assert_allclose(band, exact, rtol=1e-9, atol=1e-10 * scale)
    else:
        # The BV² norm is squared: its rank-one part couples every point of the last step
        # (outside the band) and leaks into the coloured sums. A preconditioner needs the
        # band's size, not its digits: the diagonal is measured within 17% here; the
        # pinned corners, which do not move, read zero in both.
        np.testing.assert_allclose(np.diag(band), np.diag(exact), rtol=0.25, atol=1e-10 * scale)


def test_bv2_slide_onto_a_smooth_target_is_scaled_by_the_hessian_band():
    # BV² onto a target without corners (nothing pinned) slides with the energy's own band in
    # the positions, like every other slide (docs/method.md, "The slide's preconditioner").
    # In the slide's variables the positions' Hessian, from jax.hessian in the positions
    # themselves, is then close to the identity.
    from solver_core._energies import path_energy_jax

    solver = GeodesicSolver(SolverOptions.create(metric="bv2", steps=4, points=32))
    state = solver.init(_shapes.square(), _shapes.circle(64))
    while state.stages[state.stage_index].end != "slide":
        state = solver.step(state)
    free, _ = free_and_path(state.variables, state.data)
    data = state.data
    assert not np.any(np.asarray(data.corner_mask))  # a circle: nothing pinned

    def energy(positions):
        slot = jax.numpy.stack([positions, jax.numpy.zeros_like(positions)], -1)
        return path_energy_jax(
            assemble_path(free.at[-1].set(slot), data), "bv2", data.weights, data.eps,
            "midpoint",
        )  # fmt: skip

    exact = np.asarray(jax.hessian(energy)(free[-1][:, 0]))
    scale = np.asarray(data.end_matrix)
    eigenvalues = np.linalg.eigvalsh(scale @ exact @ scale)
    # The band misses part of the squared norm's rank-one term and reads the rest by central
    # differences: a condition number of 1.57 here at the default ε (1.03 at ε = 1e-3),
    # against 6.9e3 for the positions' Hessian itself.
    assert eigenvalues.min() > 0 and eigenvalues.max() / eigenvalues.min() < 2.0
    raw = np.linalg.eigvalsh(exact)
    assert raw.max() / raw.min() > 100


def test_long_curves_slide_with_the_diagonal_of_the_band(monkeypatch):
    # Above DENSE_SLIDE_POINTS the sliding end's change of variables is the inverse square
    # root of its band's diagonal (an n × n matrix would be O(n²) per evaluation). Lowered
    # here so a small solve takes that path: the scale must be the band's diagonal, read
    # straight off the coloured products, and the slide must still lower the energy.
    from solver_core import _curves, _precondition

    monkeypatch.setattr(_precondition, "DENSE_SLIDE_POINTS", 16)
    # The band's own scale: the balance against the interior multiplies it by a number
    # (test_the_sliding_end_is_balanced_against_the_interior).
    options = SolverOptions.create(metric="h2", steps=4, points=32, balance_slide=False)
    solver = GeodesicSolver(options)
    state = solver.init(_shapes.circle(64), _shapes.square())
    while state.stages[state.stage_index].end != "slide":
        state = solver.step(state)
    scale = np.asarray(state.data.end_matrix)
    assert scale.shape == (32,)
    path = free_and_path(state.variables, state.data)[1]
    pinned = np.asarray(state.data.corner_mask)
    positions = np.asarray(state.data.corner_positions)
    tangents = _curves.tangents_at_arclength(state.target_polygon, positions)
    tangents = tangents * (1.0 - pinned)[:, None]
    products = position_curvature("h2", "midpoint")(
        path, jax.numpy.asarray(tangents), state.data.weights, state.data.eps
    )
    diagonal = np.diag(banded_hessian(np.asarray(products)))
    floor = 1e-4 * np.median(np.abs(diagonal))
    # The path here went through the change of variables and back (rounding ~1e-14), which
    # the central differences of the gradient amplify: measured 1.4e-11 relative.
    np.testing.assert_allclose(scale, np.maximum(diagonal, floor) ** -0.5, rtol=1e-8)
    before = state.last_value
    while not solver.terminate(state):
        state = solver.step(state)
    assert solver.postprocess(state).energy < before


def test_relaxed_stage_preconditioner_models_the_end_fidelity():
    # BV² circle → ellipse without exact ends at the paper's weights (the paper's problem:
    # the relaxed stages are the whole solve), in the last relaxed stage: the end fidelity
    # makes the end's translations thousands of times stiffer than the energy alone, so the
    # curve model alone leaves the relaxed stage badly conditioned. Measured at 6 × 32: the largest
    # eigenvalue of the Hessian in the optimiser's variables is ~2e5 times the median
    # without the measured stiffening and ~340 times with it.
    from solver_core._jit import f64

    steps, points = 6, 32
    options = SolverOptions.create(
        metric="bv2", steps=steps, points=points, exact_ends=False, weights=(1.0, 0.0, 1.0)
    )
    solver = GeodesicSolver(options)
    state = solver.init(*(make() for make in _shapes.PAIRS["circle-ellipse"]))
    last_relaxed = len(state.stages) - 1
    while not (state.stage_index == last_relaxed and state.stage_iterations >= 50):
        state = solver.step(state)
    free, path = (np.asarray(x) for x in free_and_path(state.variables, state.data))
    stiffening = _measured_stiffening(path, state.data, options)
    assert stiffening[0] > 1e3  # translations of the end
    objective = functools.partial(stage_objective, metric="bv2", rule="midpoint", kind="currents")
    spread = {}
    for label, ratios in (("with", stiffening), ("without", None)):
        data = state.data._replace(scales=preconditioner(path[1:], solver.options, False, ratios))
        x = f64(precondition_inverse(free, data))
        hessian = jax.hessian(lambda v, data=data, x=x: objective(v.reshape(x.shape), data))
        eigenvalues = np.linalg.eigvalsh(np.asarray(hessian(x.ravel())))
        spread[label] = eigenvalues.max() / np.median(eigenvalues)
    assert spread["with"] < 1e-2 * spread["without"]


def test_exact_ends_keep_the_short_warm_start():
    # With exact ends the relaxed stages are a warm start, and the end stiffening is left
    # out (docs/method.md, "Relaxed stages"): the change of variables in time must be the
    # plain second difference's, while without exact ends the end's smoothest modes get it.
    source, target = (make() for make in _shapes.PAIRS["circle-ellipse"])
    scales = {}
    for exact_ends in (True, False):
        options = SolverOptions.create(metric="bv2", steps=6, points=32, exact_ends=exact_ends)
        state = GeodesicSolver(options).init(source, target)
        curves = np.asarray(free_and_path(state.variables, state.data)[1])[1:]
        plain = preconditioner(curves, options, False, None)
        scales[exact_ends] = (state.data.scales, plain)
    used, plain = scales[True]
    for key in ("time_scale", "time_scale_low"):
        np.testing.assert_allclose(
            np.asarray(getattr(used, key)), np.asarray(getattr(plain, key)), rtol=1e-12
        )
    used, plain = scales[False]
    # Modes 0 and 1 stiffened (the end's row and column change); finer modes as plain.
    low, plain_low = np.asarray(used.time_scale_low), np.asarray(plain.time_scale_low)
    assert low.shape[0] == 2 and np.abs(low - plain_low).max() > 1e-3
    np.testing.assert_allclose(np.asarray(used.time_scale), np.asarray(plain.time_scale))


def test_end_stiffening_is_bounded_for_weights_without_an_order_zero_term():
    # With μ0 = 0 the energy does not see translations of the end, so the fidelity's
    # curvature over the energy's would be unbounded for mode 0; the curve model floors that
    # mode's symbol at 1e-2 of mode 1's, and the measured curvature is floored alike. Without
    # the floor the ratio hit its 1e8 clip and made translations of the end ~1e4 times too
    # stiff in the model.
    options = SolverOptions.create(
        metric="bv2", steps=6, points=32, weights=(0.0, 1.0, 1.0), exact_ends=False
    )
    solver = GeodesicSolver(options)
    state = solver.init(*(make() for make in _shapes.PAIRS["circle-ellipse"]))
    path = np.asarray(free_and_path(state.variables, state.data)[1])
    ratios = _measured_stiffening(path, state.data, options)
    with_order_zero = GeodesicSolver(options.replace(weights=(1.0, 1.0, 1.0)))
    reference_state = with_order_zero.init(*(make() for make in _shapes.PAIRS["circle-ellipse"]))
    reference = _measured_stiffening(path, reference_state.data, with_order_zero.options)
    assert np.all(np.isfinite(ratios)) and ratios[0] < 1e7
    # Mode 1 is seen by the energy with or without μ0: its stiffening is of the same order.
    assert 0.1 < ratios[1] / reference[1] < 10


@pytest.mark.parametrize(("metric", "share"), [("bv2", 0.5), ("h2", 1.0)])
def test_the_sliding_end_is_balanced_against_the_interior(metric, share):
    # At the size-keeping weights the interior's block of the Hessian (optimiser's variables)
    # has a mean curvature thousands of times the end's, whose own change of variables makes
    # it about the identity: measured at 6 × 64, 2.8e4 (BV²) and 3.9e3 (H²). The balance
    # brings the end's mean to share² of the interior's (the exact diagonal here, two ±1
    # probes in the solver: 10% covers their scatter, measured 2%), and the BV² slide then
    # converges in fewer iterations to no higher an energy (measured 260 against 390).
    ratios, results = {}, {}
    for balance in (True, False):
        options = SolverOptions.create(metric=metric, steps=6, points=64, balance_slide=balance)
        solver = GeodesicSolver(options)
        state = solver.init(*(make() for make in _shapes.PAIRS["circle-ellipse"]))
        while state.stages[state.stage_index].end != "slide":
            state = solver.step(state)
        shape = state.variables.shape

        def flat(x, data=state.data, shape=shape):
            return stage_objective(
                x.reshape(shape), data, metric=metric, rule="midpoint", kind="currents"
            )

        diagonal = np.diag(np.asarray(jax.hessian(flat)(state.variables.ravel()))).reshape(shape)
        ratios[balance] = diagonal[:-1].mean() / diagonal[-1, :, 0].mean()
        while not solver.terminate(state):
            state = solver.step(state)
        results[balance] = solver.postprocess(state)
    assert ratios[False] > 1e3
    assert ratios[True] == pytest.approx(share**-2, rel=0.1)
    if metric == "bv2":
        assert results[True].iterations < 0.8 * results[False].iterations
        assert results[True].energy <= results[False].energy * (1 + 1e-6)
