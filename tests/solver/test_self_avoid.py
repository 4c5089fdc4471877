# SPDX-License-Identifier: GPL-3.0-or-later
"""Self-avoidance end to end: a pair whose geodesic crosses itself gets a morph that does not,
with exact ends, and the paper's problem stays one option away."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from solver_core import (
    GeodesicSolver,
    SolverOptions,
    _contact,
    _curves,
    _quality,
    _shapes,
    _solver,
    geodesic,
)
from solver_core._solver import path_crosses
from tests.solver.letters import arc, outline


def _letter_s() -> np.ndarray:
    upper = arc((0.0, 0.5), 0.5, 0.2 * np.pi, 1.5 * np.pi, 12)
    lower = arc((0.0, -0.5), 0.5, 0.5 * np.pi, -0.8 * np.pi, 12)
    return outline(np.concatenate([upper, lower[1:]]), 0.22, cap=1)


def _letter_z() -> np.ndarray:
    return outline([(-1, 1), (1, 1), (-1, -1), (1, -1)], 0.3, cap=1)


# Small, and a short iteration budget: the guarantee (no crossing anywhere) holds at every
# iterate of the self-avoiding stages, converged or not, so the test need not converge.
SMALL = {"steps": 6, "points": 64, "max_iterations": 400}


@pytest.fixture(scope="module")
def s_to_z():
    crossing = geodesic(_letter_s(), _letter_z(), self_avoid=False, **SMALL)
    avoiding = geodesic(_letter_s(), _letter_z(), **SMALL)
    return crossing, avoiding


def test_the_pair_is_a_real_case_its_geodesic_crosses(s_to_z):
    # Without this the test below would prove nothing: the paper's problem crosses here.
    crossing, _ = s_to_z
    quality = _quality.path_quality(crossing.path)
    assert quality["crossing_inbetweens"] > 0 and quality["subframe_crossings"] > 0


def test_no_in_between_and_no_blend_between_keys_crosses(s_to_z):
    _, avoiding = s_to_z
    quality = _quality.path_quality(avoiding.path, subframes=16)
    assert quality["crossing_inbetweens"] == 0
    assert quality["subframe_crossings"] == 0
    assert avoiding.crossings.tolist() == [0] * SMALL["steps"]
    assert "the crossing-free start gave the path kept" in avoiding.message


def test_no_blend_between_keys_crosses_at_any_s(s_to_z):
    # The exact test, every s in [0, 1] at once, not the 16 sampled above; the result says
    # the same, step by step, and the paper's problem does cross between its keys.
    crossing, avoiding = s_to_z
    assert _contact.blend_crossings(avoiding.path).tolist() == [0] * (SMALL["steps"] - 1)
    assert avoiding.blend_crossings.tolist() == [0] * (SMALL["steps"] - 1)
    assert avoiding.to_dict()["blend_crossings"] == [0] * (SMALL["steps"] - 1)
    assert np.any(crossing.blend_crossings)


def test_the_crossing_free_morph_keeps_exact_ends(s_to_z):
    crossing, avoiding = s_to_z
    # The start is the source resampled (the same curve for both solves, bit for bit)...
    np.testing.assert_array_equal(avoiding.path[0], crossing.path[0])
    # ...and the end lies on the target polygon, to rounding.
    target = _curves.orient_counter_clockwise(_letter_z())
    assert _curves.distance_to_polygon(avoiding.path[-1], target).max() < 1e-9


def test_the_price_of_not_crossing_is_stated_and_bounded(s_to_z):
    crossing, avoiding = s_to_z
    # A constrained minimum costs more than the unconstrained one; the bound is loose on
    # purpose (measured +8% at this size), a tangle undone at any price would fail it.
    assert avoiding.energy >= 0.95 * crossing.energy
    assert avoiding.energy < 1.5 * crossing.energy
    # The crossing start is left once it crosses with its ends fixed (its slide would only
    # lower it, and it is thrown away): the message gives the energy it had then, which the
    # slide of the crossing geodesic above only lowered.
    stated = re.search(
        r"the default start ([0-9.e+]+) \(crosses, its end not slid\)", avoiding.message
    )
    assert stated, avoiding.message
    assert float(stated.group(1)) >= crossing.energy * (1 - 1e-6)


def test_a_pair_that_does_not_cross_is_solved_as_before():
    options = {"steps": 5, "points": 48, "max_iterations": 200}
    source, target = _shapes.circle(64), _shapes.ellipse(64, 1.3, 0.7, centre=(0.4, 0.0))
    paper = geodesic(source, target, self_avoid=False, **options)
    default = geodesic(source, target, **options)
    assert not np.any(paper.crossings)
    np.testing.assert_array_equal(default.path, paper.path)
    assert default.iterations == paper.iterations and default.message == paper.message


def test_a_path_whose_keys_are_clean_but_whose_blends_cross_goes_to_the_untangle_branch():
    # The branch decision takes every s: a box with a tooth whose tip sweeps under a spike's
    # tip near s = 0.1 only; its keys and its mid-blend are simple.
    def key(apex_x):
        floor = [(-5, 0), (-1, 0), (apex_x, 2.0), (1, 0), (5, 0)]
        roof = [(5, 6), (-2.35, 6), (-2.4, 1.9), (-2.45, 6), (-5, 6)]
        return np.array([*floor, *roof], dtype=float)

    path = np.stack([key(-3.0), key(3.0)])
    assert not np.any(_contact.contact_crossings(path))
    assert path_crosses(path)
    path[:, 7, 1] = 2.1  # the spike's tip above the tooth's reach
    assert not path_crosses(path)


def test_a_source_that_crosses_itself_is_morphed_without_avoiding_crossings():
    # A hand-drawn figure eight: no morph from it can avoid crossings, and no embedded start
    # exists. The solve runs with the crossing term off (the same path, bit for bit, as the
    # paper's problem: the untangle branch did not run) and says so, without a traceback.
    t = 2 * np.pi * np.arange(64) / 64
    # Lobes of unequal size: a symmetric eight encloses no area and is refused as such.
    eight = np.stack([np.sin(t) * (1.0 + 0.4 * np.sin(t)), 0.6 * np.sin(t) * np.cos(t)], -1)
    options = {"steps": 5, "points": 48, "max_iterations": 200}
    target = _shapes.circle(64)
    paper = geodesic(eight, target, self_avoid=False, **options)
    result = geodesic(eight, target, **options)
    assert np.all(np.isfinite(result.path)) and str(result.status) != "failed"
    assert "the source crosses itself, so crossings were not avoided" in result.message
    assert "warm starts" not in result.message  # no second branch was tried
    np.testing.assert_array_equal(result.path, paper.path)
    assert result.iterations == paper.iterations
    assert result.crossings[0] > 0
    # Either way round.
    backwards = geodesic(target, eight, **options)
    assert "the target crosses itself, so crossings were not avoided" in backwards.message


def test_without_the_slide_the_crossing_free_branch_keeps_its_end_fixed():
    # slide_end=False means a fixed end in every branch: the crossing-free one starts from a
    # path whose end is the resampled target, and keeps that end point for point (a slide
    # would move the points along the target).
    from solver_core import GeodesicSolver, SolverOptions

    solver = GeodesicSolver(SolverOptions.create(slide_end=False, **SMALL))
    state = solver.init(_letter_s(), _letter_z())
    start_end = solver._caller_path(state.initial_path, state)[-1]
    while not solver.terminate(state):
        state = solver.step(state)
    result = solver.postprocess(state)
    assert "the crossing-free start gave the path kept" in result.message
    assert all(stage.end != "slide" for stage in state.stages)
    np.testing.assert_allclose(result.path[-1], start_end, atol=1e-9)
    assert result.blend_crossings.tolist() == [0] * (SMALL["steps"] - 1)


def test_a_self_avoiding_stage_refused_at_its_first_iteration_ends_on_its_path():
    # A path pressed against the guard can be refused by it once re-expressed in the next
    # stage's variables (rounding moves it). Made certain here: candidates built at the path
    # itself with a trust radius of 1e-150, so the path passes (it moved 0) and every trial
    # step is refused. The stage must end on the path it was given, not fail the branch.
    solver = GeodesicSolver(SolverOptions.create(**SMALL))
    state = solver.init(_letter_s(), _letter_z())
    while not state.stages[state.stage_index].avoid:
        state = solver.step(state)
    assert state.stage_iterations == 0 and not state.branch_failures
    path = np.asarray(solver._free_and_path(state.variables, state.data)[1])
    data = _solver._contact_problem(path, state.data, True)
    data = data._replace(contact=data.contact._replace(trust_sq=np.float64(1e-300)))
    stage = state.stage_index
    state = dataclasses.replace(state, data=data)

    after = solver.step(state)

    assert after.failure is None and not after.branch_failures
    assert after.stage_index == stage + 1  # on to the branch's sliding stage
    assert after.iterations == state.iterations  # no iterate was taken
    moved = np.asarray(solver._free_and_path(after.variables, after.data)[1]) - path
    assert np.abs(moved).max() < 1e-12  # the slide starts where the refused stage was left
