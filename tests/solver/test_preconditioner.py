# SPDX-License-Identifier: GPL-3.0-or-later
"""The change of variables that makes L-BFGS fast, measured on the real objective."""

import functools

import jax
import numpy as np
import pytest

from solver_core import SolverOptions, _shapes
from solver_core._solver import GeodesicSolver, _free_and_path, _objective


def _solve_state(pair, **options):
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
    objective = functools.partial(_objective, metric="h2", rule="midpoint", kind="currents")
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
    _, path = (np.asarray(x) for x in _free_and_path(state.variables, state.data))
    edges = np.linalg.norm(np.roll(path[1:], -1, axis=1) - path[1:], axis=-1).mean(axis=1)
    scale = np.asarray(state.data["edge_scale"])
    start_edge = np.linalg.norm(np.roll(path[0], -1, axis=0) - path[0], axis=-1).mean()
    assert edges.max() > 1.5 * start_edge  # the case this is about: the curves did grow
    # Rebuilt past a 25% drift, so never further off than that (at the last check).
    np.testing.assert_array_less(np.abs(np.log(edges / scale)), np.log(1.25) + 0.05)
