# SPDX-License-Identifier: GPL-3.0-or-later
"""Behaviour of full solves: ends, optimality, speed, invariances, quality, no retrace."""

import jax
import numpy as np
import pytest

from solver_core import PAPER_PROBLEM, GeodesicSolver, SolverOptions, _curves, _shapes, geodesic
from solver_core._objective import AVOID_WINDOW, WINDOW
from tests.solver.oracles import distance_to_polygon

PAPER_PAIRS = ["circle-ellipse", "square-circle", "star-blob", "articulated"]


@pytest.mark.parametrize("metric", ["bv2", "h2"])
@pytest.mark.parametrize("pair", PAPER_PAIRS)
def test_ends_are_exact_and_energy_beats_theinitial_path(solve, pair, metric):
    result = solve(pair, metric)
    source, target = (make() for make in _shapes.PAIRS[pair])
    assert result.path.shape == (10, 256, 2)
    assert result.path.dtype == np.float64
    # path[0] is the source resampled, counter-clockwise, in the caller's coordinates.
    expected_start = _curves.resample_closed(_curves.orient_counter_clockwise(source), 256)
    start_size = np.ptp(source, axis=0).max()
    assert distance_to_polygon(result.path[0], source).max() <= 1e-9 * start_size
    # The same points up to the cyclic start, which resampling and alignment may choose.
    shift = int(np.argmin(np.linalg.norm(expected_start - result.path[0][0], axis=1)))
    np.testing.assert_allclose(np.roll(expected_start, -shift, 0), result.path[0], atol=1e-12)
    size = np.ptp(target, axis=0).max()
    assert distance_to_polygon(result.path[-1], target).max() <= 1e-9 * size
    assert result.energy < result.initial_energy
    assert np.all(np.isfinite(result.path))
    assert result.length == pytest.approx(np.sum(result.speeds) / 9, rel=1e-12)
    assert result.iterations == len(result.history)


def test_h2_circle_to_ellipse_has_constant_speed(solve):
    result = solve("circle-ellipse", "h2")
    assert result.converged, result.message
    # A minimiser of the squared energy moves at constant metric speed (docs/method.md,
    # "Quality figures of a result").
    assert result.speed_ratio <= 1.05
    # For a constant-speed path, length² equals energy (Cauchy–Schwarz is tight).
    assert result.length**2 == pytest.approx(result.energy, rel=1e-3)


@pytest.mark.parametrize("metric", ["bv2", "h2"])
@pytest.mark.parametrize("pair", ["circle-ellipse", "square-circle"])
def test_in_betweens_do_not_cross_themselves(solve, pair, metric):
    result = solve(pair, metric)
    assert result.self_intersections == ()
    assert result.min_edge_ratio > 0.1


@pytest.mark.parametrize("metric", ["bv2", "h2"])
@pytest.mark.parametrize("pair", ["star-blob", "articulated"])
def test_quality_figures_are_reported_for_harder_pairs(solve, pair, metric):
    result = solve(pair, metric)
    crossings = [_curves.segment_crossings(curve) for curve in result.path]
    assert result.crossings.tolist() == crossings
    assert 0 < result.min_edge_ratio <= 1
    summary = result.to_dict()
    assert summary["self_intersections"] == list(result.self_intersections)


def test_bv2_keeps_the_articulated_arm_straight_where_h2_bends_it(solve):
    bv2, h2 = solve("articulated", "bv2"), solve("articulated", "h2")
    bv2_share = np.array([_curves.turning_concentration(c, corners=6) for c in bv2.path[1:-1]])
    h2_share = np.array([_curves.turning_concentration(c, corners=6) for c in h2.path[1:-1]])
    # The L has 6 corners. BV² in-betweens keep most of their turning at ~6 vertices
    # (straight arms, sharp joints); H² spreads it along the arms.
    # Measured at 10 x 256: BV² 83–100%, H² 51–86% (bench section "BV² against H²"). The closer H²
    # gets to its geodesic the more it too gathers turning near the corners it must reach,
    # so the test asks for a clear gap in the mean, not a wide one.
    assert np.all(bv2_share > h2_share)
    assert bv2_share.mean() - h2_share.mean() > 0.2
    assert bv2_share.mean() > 0.7


SMALL = {"steps": 8, "points": 128}


def _small(source, target, metric="h2", **options):
    return geodesic(source, target, metric=metric, **{**SMALL, **options})


def test_similarity_of_both_inputs_moves_the_path_the_same_way():
    # A pair with no mirror symmetry: a square and an axis-aligned ellipse about the same
    # centre have two mirror-image geodesics of equal length (the square turns either way),
    # and rounding picks one.
    source = _shapes.square(2.0)
    target = _curves.rotate(_shapes.ellipse(200, 1.4, 0.6), 0.3) + np.array([0.25, 0.1])
    base = _small(source, target)
    angle, scale, shift = 0.8, 3.5, np.array([10.0, -4.0])

    def move(x):
        return scale * _curves.rotate(x, angle) + shift

    moved = _small(move(source), move(target))
    # The normalised problems are the same up to rounding, but the energy is nearly flat
    # along some changes of the in-betweens (lengths agree to ~0.05% while their shapes
    # differ by ~1%), and the optimiser stops at a relative decrease of 1e-6 per iteration,
    # so rounding decides where in that valley a solve stops: compare shapes, every moved
    # in-between within 3% of the size of the transformed one (bench section "Rotation":
    # 0.3%). A wrong transform, e.g. a missing rotation by 0.8 rad, would be off by ~70% of
    # the size.
    size = 2.0 * scale
    for moved_curve, base_curve in zip(moved.path, move(base.path), strict=True):
        assert distance_to_polygon(moved_curve, base_curve).max() < 3e-2 * size
    assert moved.length == pytest.approx(base.length, rel=1e-2)


@pytest.mark.parametrize("metric", ["bv2", "h2"])
def test_distance_ignores_start_point_point_count_and_orientation(metric):
    source, target = _shapes.blob(300), _shapes.ellipse(240, 1.3, 0.6)
    base = _small(source, target, metric)
    variants = [
        _small(np.roll(source, 97, axis=0), target, metric),
        _small(source[::-1], target, metric),
        _small(_shapes.blob(517), np.roll(target[::-1], 11, 0), metric),
    ]
    for variant in variants:
        assert variant.length == pytest.approx(base.length, rel=0.01)


@pytest.mark.parametrize("metric", ["bv2", "h2"])
def test_distance_is_symmetric_with_the_midpoint_rule(metric):
    a, b = _shapes.circle(200), _shapes.ellipse(200, 1.5, 0.5, centre=(0.3, 0.1))
    forward, backward = _small(a, b, metric), _small(b, a, metric)
    assert forward.length == pytest.approx(backward.length, rel=0.02)


def test_rotation_alignment_turns_the_initial_path_instead_of_squashing_it():
    from solver_core._start import initial_path

    source = _curves.resample_closed(_shapes.ellipse(400, 1.5, 0.5), 100)
    angle = 1.1
    target = _curves.rotate(source, angle) + np.array([2.0, 1.0])
    shift, found = _curves.best_cyclic_shift(source, target, allow_rotation=True)
    assert shift == 0 and found == pytest.approx(angle, abs=1e-9)
    path = initial_path(source, target, 5, "linear", found)
    # Every in-between is the source turned by t·angle about its moving centre: a rigid
    # motion, so the area never shrinks (a plain blend would pass through a thinner shape).
    for t, curve in zip(np.linspace(0, 1, 5), path, strict=True):
        expected = _curves.rotate(source, t * angle) + t * np.array([2.0, 1.0])
        np.testing.assert_allclose(curve, expected, atol=1e-12)


@pytest.mark.parametrize("metric", ["bv2", "h2"])
def test_start_point_is_the_cheapest_linear_path_of_all_shifts(metric):
    from solver_core import path_energy
    from solver_core._start import initial_path

    source, target = (make() for make in _shapes.PAIRS["articulated"])
    # 64 points: the energy match compares its 64 best-correlated shifts, so every shift.
    # The paper's weights, at which the best-correlated shift is far from the cheapest, and
    # the curves where they are (the brute force below does not move the target's centre).
    weights = PAPER_PROBLEM["weights"]
    options = {"steps": 6, "points": 64, "max_iterations": 1, "relax_iterations": 1}
    options.update(weights=weights, align_translation=False)
    chosen = geodesic(source, target, metric, **options).initial_energy
    correlated = geodesic(source, target, metric, match="correlation", **options)
    # Brute force over every start point of the resampled target, in the solver's units.
    offset, scale = _curves.normalising_similarity(source, target)
    start = _curves.resample_closed((source - offset) * scale, 64)
    end = _curves.resample_closed((target - offset) * scale, 64)
    energies = [
        path_energy(initial_path(start, np.roll(end, -k, 0), 6, "linear", 0.0), metric,
                    weights, normalise=False)
        for k in range(64)
    ]  # fmt: skip
    assert chosen == pytest.approx(min(energies), rel=1e-12)
    # The best-correlated shift alone is far from it here (2.6x at 10 x 256 for BV²).
    assert correlated.initial_energy > 1.5 * chosen


def test_candidate_paths_in_one_stack_are_each_candidates_own_path():
    """The start-point match builds its candidates' linear paths as one stack: bit for bit
    the paths of one call per candidate (else the chosen start could change with it)."""
    from solver_core._start import initial_path

    start = _curves.resample_closed(_shapes.PAIRS["articulated"][0](), 64)
    end = _curves.resample_closed(_shapes.PAIRS["articulated"][1](), 64)
    shifts, angles = np.array([0, 5, 63]), np.array([0.0, 0.4, -2.5])
    stack = initial_path(start, np.stack([np.roll(end, -k, 0) for k in shifts]), 6,
                          "linear", angles)  # fmt: skip
    assert stack.shape == (3, 6, 64, 2)
    for path, shift, angle in zip(stack, shifts, angles, strict=True):
        alone = initial_path(start, np.roll(end, -shift, 0), 6, "linear", float(angle))
        np.testing.assert_array_equal(path, alone)
        np.testing.assert_array_equal(path[-1], np.roll(end, -shift, 0))


def test_gradient_descent_reaches_a_lower_energy_than_its_start():
    source, target = _shapes.circle(100), _shapes.ellipse(100, 1.3, 0.7)
    result = geodesic(
        source,
        target,
        metric="h2",
        steps=6,
        points=64,
        method="gd",
        max_iterations=200,
        relax_iterations=200,
    )
    assert result.energy < result.initial_energy
    assert np.all(np.diff(result.history[:200]) <= 1e-12 * abs(result.history[0]))


def test_progress_reports_and_cancel_stops_early():
    seen = []

    def progress(p):
        seen.append(p)
        return len(seen) >= 2

    result = _small(_shapes.circle(100), _shapes.square(), progress=progress, chunk=5)
    assert result.cancelled and not result.converged
    assert result.message == "cancelled" and result.status == "cancelled"
    assert len(seen) == 2 and seen[0].iteration == 5 and seen[1].iteration == 10
    assert 0 < seen[0].fraction < seen[1].fraction < 1
    assert result.iterations == 10


def test_the_last_report_of_a_finished_solve_names_no_stage():
    # Circle → square crosses nowhere, so the self-avoiding stages, last in the plan, are
    # skipped: the final report must not name one of them as if it ran.
    seen = []
    result = _small(_shapes.circle(100), _shapes.square(), progress=seen.append)
    assert result.status == "converged" and seen[-1].fraction == 1.0
    assert seen[-1].stage == "finished"
    assert all("untangle" not in report.stage for report in seen)


def test_a_solve_stopped_by_the_iteration_limit_says_so_and_stays_usable():
    source, target = _shapes.circle(100), _shapes.square()
    result = _small(source, target, max_iterations=3, relax_iterations=3)
    assert result.status == "iteration_limit" and not result.converged
    assert "max_iterations=3" in result.message
    # Usable: finite, exact at both ends, and no worse than where it started.
    assert np.all(np.isfinite(result.path))
    assert distance_to_polygon(result.path[-1], target).max() < 1e-9 * 2.0
    assert result.energy < result.initial_energy
    finished = _small(source, target)
    assert finished.status == "converged" and finished.converged


def test_a_second_solve_of_the_same_size_compiles_nothing():
    # A target with corners takes every path of the solver (its sliding end gets the
    # per-point scale, compiled on first use), so after it nothing is new.
    source, target = _shapes.circle(90), _shapes.star()
    _small(source, target, "bv2")
    compiled, recording = [], [True]

    def listener(event, duration, **kwargs):
        # JAX has no public way to remove a listener: this one goes quiet after the test.
        if recording[0] and "compile" in event:
            compiled.append(event)

    jax.monitoring.register_event_duration_secs_listener(listener)
    try:
        # Other inputs, weights, ε and kernel: all traced values, none may recompile.
        _small(
            _shapes.blob(70),
            _shapes.square(),
            "bv2",
            weights=(1.0, 0.5, 0.1),
            eps=2e-3,
            kernel_sigma=0.3,
            fidelity_weight=500.0,
        )
    finally:
        recording[0] = False
    assert compiled == []


def test_defaults_are_the_papers_grid_with_weights_that_keep_the_size():
    options = SolverOptions.defaults("h2")
    assert (options.steps, options.points, options.weights) == (10, 256, (1e4, 0.0, 1.0))
    assert SolverOptions.defaults("bv2").weights == (100.0, 0.0, 1.0)
    # Default weights follow a change of metric (the metrics' scales differ); given ones stay.
    assert SolverOptions.defaults("bv2").replace(metric="h2").weights == (1e4, 0.0, 1.0)
    given = SolverOptions.create(weights=(1, 0, 1)).replace(metric="h2")
    assert given.weights == (1.0, 0.0, 1.0)
    assert options.eps_schedule() == (0.0,)
    # BV²'s default ε is the continuation's first: one relaxed stage (docs/method.md,
    # "Energies": a smaller ε converges 3-6 times slower to a morph that looks the same).
    assert SolverOptions.defaults("bv2").eps_schedule() == (1e-2,)


@pytest.mark.parametrize("metric", ["bv2", "h2"])
def test_the_default_weights_keep_the_size_of_the_in_betweens(metric):
    # With the paper's (1, 0, 1) the in-betweens of a circle → star grow on the way (the
    # scale-free second-order term dominates at the normalised size); the default weights
    # balance the two terms at a tenth of the size and keep them near the ends' size.
    source, target = _shapes.circle(128), _shapes.star()

    def growth(**options):
        path = geodesic(source, target, metric, steps=7, points=64, **options).path
        sizes = [_curves.diameter(curve) for curve in path]
        return max(sizes) / max(sizes[0], sizes[-1])

    assert growth(**PAPER_PROBLEM) > 1.3
    # The ends' diameter bounds the in-betweens' within a few percent (1.15 is the product's
    # limit; measured below 1.05).
    assert growth() < 1.1


def test_curves_far_apart_morph_on_one_centre_that_travels_straight():
    # A circle and a star 3.5 apart (the demo's placement): the centres travel in a straight
    # line at constant speed and the shape changes as if both were in one place, instead of
    # the in-betweens shrinking to travel cheaply (as they do without it: asserted below).
    source, star = _shapes.circle(128), _shapes.star()
    options = {"steps": 7, "points": 64}
    away = geodesic(source, star + np.array([3.5, 0.0]), "bv2", **options)
    here = geodesic(source, star, "bv2", **options)
    travel = np.linspace(0.0, 1.0, 7)[:, None, None] * np.array([3.5, 0.0])
    # The same problem once the target is moved onto the source's centre, up to the rounding
    # of the shift, which thousands of iterations amplify along the energy's flat valleys:
    # measured 6e-4 of the size apart, inside the 1% two machines' roundings may give
    # (test_reproducible.py).
    np.testing.assert_allclose(away.path, here.path + travel, atol=0.01 * 2.2)
    centres = np.array([_curves.centroid(curve) for curve in away.path])
    # The in-betweens' own centres wander a little about the travelling one (measured 0.01).
    steps = np.diff(centres, axis=0)
    assert np.abs(steps - steps[0]).max() < 0.05
    sizes = np.array([_curves.diameter(curve) for curve in away.path])
    assert sizes.min() > 0.9 * min(sizes[0], sizes[-1])
    kept_in_place = geodesic(source, star + np.array([3.5, 0.0]), "bv2", align_translation=False,
                             **options)  # fmt: skip
    assert min(_curves.diameter(curve) for curve in kept_in_place.path) < 0.6 * sizes[0]


def test_a_second_start_finds_the_articulated_motion_with_exact_ends():
    # In the paper's problem at 10 × 256 the exact-ends solve of the articulated pair
    # thickens the rod (energy ~96); the paper's relaxed problem finds the arm turning about
    # the elbow, and `second_start` carries it to exact ends. Measured: 48.4 against 95.8,
    # the far half of the bar moving by at most ~0.1 (the other's: ~1).
    source, target = (make() for make in _shapes.PAIRS["articulated"])
    default = geodesic(source, target, metric="bv2", **PAPER_PROBLEM)
    result = geodesic(source, target, metric="bv2", second_start=True, **PAPER_PROBLEM)
    assert result.energy < 0.6 * default.energy
    assert "the paper's relaxed problem gave the path kept" in result.message
    size = np.ptp(target, axis=0).max()
    assert distance_to_polygon(result.path[-1], target).max() <= 1e-9 * size
    np.testing.assert_array_equal(result.crossings, 0)
    far_bar = result.path[0][:, 0] < -1.0
    moved = np.linalg.norm(result.path[:, far_bar] - result.path[0][far_bar], axis=-1)
    assert moved.max() < 0.05 * 6.0
    # Its figures are the kept path's own: energy from its speeds, as for any result.
    assert result.energy == pytest.approx(np.sum(result.speeds**2) / 9, rel=1e-12)


def test_the_default_weights_turn_the_arm_about_its_elbow():
    # The default weights find the turn about the elbow from the linear start, without a
    # second start, where the elbow is kept in place (Align Position off, the add-on's
    # Articulated preset): measured, the far half of the bar moves by 0.06 at most (0.82 with
    # the paper's weights); 5% of the arm's length 6 is the bound the second start meets too.
    source, target = (make() for make in _shapes.PAIRS["articulated"])
    result = geodesic(source, target, "bv2", align_translation=False)
    assert distance_to_polygon(result.path[-1], target).max() <= 1e-9 * 6.0
    np.testing.assert_array_equal(result.crossings, 0)
    far_bar = result.path[0][:, 0] < -1.0
    moved = np.linalg.norm(result.path[:, far_bar] - result.path[0][far_bar], axis=-1)
    assert moved.max() < 0.05 * 6.0


def test_a_second_start_keeps_the_first_when_it_is_lower():
    # Star → blob under H² at 8 × 64: both starts converge and the relaxed problem's ends
    # higher (measured 117.804 against 117.756 on Python 3.13 with numpy 2.5.5, 117.803
    # against 117.753 on 3.11 with numpy 1.26.4), so the first branch's path is returned, bit
    # for bit the path of a solve without the second start. (Under BV² the two end within
    # 0.1% of each other at the iteration limit, and which is lower depends on the stack.)
    source, target = (make() for make in _shapes.PAIRS["star-blob"])
    options = {"metric": "h2", "steps": 8, "points": 64}
    alone = geodesic(source, target, **options)
    both = geodesic(source, target, second_start=True, **options)
    assert both.iterations > alone.iterations
    assert "the default start gave the path kept" in both.message
    np.testing.assert_array_equal(both.path, alone.path)
    assert both.energy == alone.energy and both.status == alone.status
    energies = both.message.rsplit("(energies: ", 1)[1].rstrip(")").split(", ")
    first, second = (float(entry.rsplit(" ", 1)[1]) for entry in energies)
    assert energies[0].startswith("the default start")
    assert first == pytest.approx(alone.energy, rel=1e-5) and second > first


def test_the_stages_of_each_setting():
    from solver_core._solver import plan_stages

    def table(**options):
        # A continuation of two ε (the default is one), so every rule of the table shows;
        # the self-avoiding branch apart (below).
        settings = {"eps": 1e-3, "self_avoid": False, **options}
        stages = plan_stages(SolverOptions.create(**settings))
        return [(s.end, s.eps, s.long, s.stiffen, s.branch) for s in stages]

    # BV²'s slide continuation: a slide at 10 ε with at most half the limit, then one at ε
    # with the rest (test_the_slide_continuation_goes_on_from_where_the_coarse_slide_stopped).
    sliding = [
        (s.end, s.eps, s.long, s.share)
        for s in plan_stages(SolverOptions.create(eps=1e-3, self_avoid=False))
    ]
    assert sliding[-2:] == [("slide", 1e-2, True, 0.5), ("slide", 1e-3, True, 1.0)]
    plain = plan_stages(SolverOptions.create(eps=1e-3, self_avoid=False, slide_continuation=False))
    assert [(s.end, s.eps, s.share) for s in plain[-1:]] == [("slide", 1e-3, 1.0)]
    h2 = plan_stages(SolverOptions.create(metric="h2", self_avoid=False))
    assert [(s.end, s.share) for s in h2 if s.end == "slide"] == [("slide", 1.0)]

    # Self-avoidance appends a branch of its own, after any second start: exact ends only.
    avoiding = [
        (s.end, s.eps, s.long, s.branch, s.avoid)
        for s in plan_stages(SolverOptions.create(eps=1e-3, second_start=True))
    ]
    assert avoiding[-3:] == [
        ("fixed", 1e-3, False, 2, True),
        ("slide", 1e-2, True, 2, True),
        ("slide", 1e-3, True, 2, True),
    ]
    assert not any(stage[-1] for stage in avoiding[:-3])
    assert table(self_avoid=True)[4:] == [
        ("fixed", 1e-3, False, False, 1),
        ("slide", 1e-2, True, False, 1),
        ("slide", 1e-3, True, False, 1),
    ]
    assert table(self_avoid=True, exact_ends=False) == table(exact_ends=False)
    # Without the slide its end stays fixed too, to the iteration limit.
    assert table(self_avoid=True, slide_end=False)[3:] == [("fixed", 1e-3, True, False, 1)]

    # BV² with a sliding end: one relaxed stage, the last ε after the projection.
    assert table(metric="bv2") == [
        ("relaxed", 1e-2, False, False, 0),
        ("fixed", 1e-3, False, False, 0),
        ("slide", 1e-2, True, False, 0),
        ("slide", 1e-3, True, False, 0),
    ]
    # Without the slide the relaxed stages run to the last ε, the fixed end is last.
    assert table(metric="bv2", slide_end=False) == [
        ("relaxed", 1e-2, False, False, 0),
        ("relaxed", 1e-3, False, False, 0),
        ("fixed", 1e-3, True, False, 0),
    ]
    # The paper's problem: the whole continuation, the last stage long, stiffened for BV².
    assert table(metric="bv2", exact_ends=False) == [
        ("relaxed", 1e-2, False, True, 0),
        ("relaxed", 1e-3, True, True, 0),
    ]
    assert table(metric="h2", exact_ends=False) == [("relaxed", 0.0, True, False, 0)]
    # A second start appends the paper's problem and its exact ends as branch 1.
    assert table(metric="bv2", second_start=True)[4:] == [
        ("relaxed", 1e-2, False, True, 1),
        ("relaxed", 1e-3, True, True, 1),
        ("fixed", 1e-3, False, False, 1),
        ("slide", 1e-2, True, False, 1),
        ("slide", 1e-3, True, False, 1),
    ]
    assert table(metric="bv2", second_start=True, exact_ends=False) == table(
        metric="bv2", exact_ends=False
    )


def _solver_at(stage_name, options):
    """A solver of square → circle and its state on entering the stage named ``stage_name``."""
    solver = GeodesicSolver(SolverOptions.create(**options))
    state = solver.init(_shapes.square(), _shapes.circle(40))
    while state.stages[state.stage_index].name != stage_name:
        state = solver.step(state)
    return solver, state


def test_the_slide_continuation_goes_on_from_where_the_coarse_slide_stopped():
    # Entering the slide at the last ε re-expresses the path in that stage's variables and
    # changes ε: the end keeps the positions the slide at 10 ε reached (the fixed stage's
    # projection would undo that slide), and every curve stays where it was.
    options = {"metric": "bv2", "steps": 5, "points": 32, "max_iterations": 400, "chunk": 10}
    solver, coarse = _solver_at("slide ends ε=0.1", options)
    assert float(coarse.data.eps) == pytest.approx(0.1)
    for _ in range(3):  # thirty iterations of the coarse slide
        coarse = solver.step(coarse)
    assert coarse.stages[coarse.stage_index].name == "slide ends ε=0.1"
    assert coarse.stage_iterations == 30 and solver._stage_limit(coarse) == 200
    final = solver._next_stage(coarse)
    assert final.stages[final.stage_index].name == "slide ends ε=0.01"
    # The slide at the last ε has the iterations the coarse one left.
    assert solver._stage_limit(final) == 400 - 30
    assert float(final.data.eps) == 0.01
    path_before = np.asarray(solver._free_and_path(coarse.variables, coarse.data)[1])
    path_after = np.asarray(solver._free_and_path(final.variables, final.data)[1])
    size = np.ptp(path_before[0], axis=0).max()
    # Rounding of the change of variables and back (about 1e-15 of the size).
    assert np.abs(path_after - path_before).max() <= 1e-10 * size
    # The coarse slide did move the end off the fixed stage's projection.
    projected = _curves.evaluate_at_arclength(
        final.target_polygon, np.asarray(final.data.corner_positions)
    )
    assert np.abs(path_before[-1] - projected).max() > 1e-4 * size


def test_the_sliding_end_keeps_its_points_apart_along_the_target():
    # While the end slides with self-avoidance on, the objective is the energy times
    # 1 + Σ max(0, floor − gap)²/f² over the gaps between neighbouring end points along the
    # target, f 5% of their mean gap and each floor f or the gap at the slide's start where
    # smaller: zero above the floors, so evenly spaced points see the energy alone; two
    # points moved onto one another (gap 0) double it, and its gradient pulls them apart.
    from solver_core._energies import path_energy_jax
    from solver_core._objective import END_SPACING, end_crowding, gap_floors, objective
    from solver_core._precondition import precondition, precondition_inverse

    options = {"metric": "bv2", "steps": 5, "points": 32, "max_iterations": 200}
    solver, state = _solver_at("slide ends ε=0.1", options)
    data = state.data
    terms = {"metric": "bv2", "rule": "midpoint", "kind": "currents", "spaced": True}

    def energy_and_value(variables, **options):
        path = solver._free_and_path(variables, data)[1]
        energy = float(path_energy_jax(path, "bv2", data.weights, data.eps, "midpoint"))
        return energy, float(objective(variables, data, **{**terms, **options}))

    energy, value = energy_and_value(state.variables)
    free = np.array(precondition(state.variables, data))
    assert float(end_crowding(free, data)) == 0.0
    assert value == pytest.approx(energy, rel=1e-12)
    # Move a point that is not pinned to a corner onto its predecessor.
    movable = np.flatnonzero(np.asarray(data.corner_mask) == 0)
    i = int(next(k for k in movable if k - 1 in movable))
    free[-1, i, 0] = free[-1, i - 1, 0]
    assert float(end_crowding(free, data)) == pytest.approx(1.0, abs=1e-12)
    crowded = precondition_inverse(free, data)
    energy, value = energy_and_value(crowded)
    assert value == pytest.approx(2.0 * energy, rel=1e-12)
    # Without self-avoidance (the paper's problem, crossings allowed) nothing holds them.
    energy, value = energy_and_value(crowded, spaced=False)
    assert value == pytest.approx(energy, rel=1e-12)
    # Halfway to the floor: a quarter.
    total = float(data.end_knots[-1])
    free[-1, i, 0] = free[-1, i - 1, 0] + 0.5 * END_SPACING * total / 32
    assert float(end_crowding(free, data)) == pytest.approx(0.25, rel=1e-9)
    gradient = np.asarray(jax.grad(lambda f: end_crowding(f, data))(free))
    assert gradient[-1, i, 0] < 0 < gradient[-1, i - 1, 0]
    # A slide that starts with two points together (the fixed end's projection holds a
    # point that would step back) starts at the energy alone, and holds them from folding.
    free[-1, i, 0] = free[-1, i - 1, 0]
    held = data._replace(end_gap_floors=gap_floors(free, data))
    assert float(end_crowding(free, held)) == 0.0
    free[-1, i, 0] = free[-1, i - 1, 0] - 0.5 * END_SPACING * total / 32
    assert float(end_crowding(free, held)) == pytest.approx(0.25, rel=1e-9)


def test_a_failed_first_start_leaves_the_second_to_finish():
    # A NaN in the default start's slide (forced here) drops that branch; the second start
    # still ends exactly on the target, and the message says what failed.
    source, target = _shapes.circle(40), _shapes.square()
    options = SolverOptions.create(
        metric="bv2", steps=5, points=32, max_iterations=60, relax_iterations=20,
        second_start=True,
    )  # fmt: skip
    solver = GeodesicSolver(options)
    state = solver.init(source, target)
    run_chunk = solver._run_chunk

    def poisoned(*args):
        results = list(run_chunk(*args))
        stage = state.stages[state.stage_index]
        if stage.branch == 0 and stage.end == "slide":
            results[2] = np.nan  # the objective's value
        return tuple(results)

    solver._run_chunk = poisoned
    while not solver.terminate(state):
        state = solver.step(state)
    result = solver.postprocess(state)
    assert result.status in ("converged", "iteration_limit") and np.isfinite(result.energy)
    failed = "a warm start failed: the objective became nan in stage 'slide ends ε=0.1'"
    assert failed in result.message
    assert "the paper's relaxed problem gave the path kept" in result.message
    size = np.ptp(target, axis=0).max()
    assert distance_to_polygon(result.path[-1], target).max() <= 1e-9 * size


def test_a_result_taken_before_the_end_is_marked_cancelled_and_keeps_the_finished_start():
    # The step machine's result taken mid-solve (a caller stopping without cancel()): it is
    # the result of a cancelled solve, not "converged" or "iteration limit". Taken in the
    # second start, it is the first start's finished path: the very path the same solve
    # without a second start returns, exact at both ends.
    source, target = _shapes.circle(40), _shapes.square()
    settings = dict(metric="bv2", steps=5, points=32, max_iterations=60, relax_iterations=20)
    solver = GeodesicSolver(SolverOptions.create(**settings, second_start=True))
    state = solver.init(source, target)
    state = solver.step(state)
    early = solver.postprocess(state)
    assert early.status == "cancelled" and early.cancelled and not early.converged
    # relax_iterations=20: the first chunk ends the (single) relaxed stage.
    assert early.message.startswith("cancelled: taken after stage 'relax ε=0.01', after 20 ")
    while state.stage_iterations == 0 and not solver.terminate(state):
        state = solver.step(state)  # on to a chunk that leaves a stage unfinished
    assert not solver.terminate(state)
    stage = state.stages[state.stage_index].name
    within = solver.postprocess(state)
    assert within.message.startswith(f"cancelled: taken in stage '{stage}', after ")
    while state.stages[state.stage_index].branch == 0:
        state = solver.step(state)
    state = solver.step(state)  # one chunk into the second start
    assert not solver.terminate(state)
    result = solver.postprocess(state)
    assert result.status == "cancelled" and not result.converged
    assert "the default start gave the path kept" in result.message
    alone = geodesic(source, target, **settings)
    np.testing.assert_array_equal(result.path, alone.path)
    size = np.ptp(target, axis=0).max()
    assert distance_to_polygon(result.path[-1], target).max() <= 1e-9 * size


def test_bv2_relaxed_solve_turns_the_arm_about_the_elbow_and_keeps_the_bar_still():
    # The paper's problem (no exact ends) on its articulated pair: a straight rod whose
    # right half turns up by 90° about the elbow. BV²'s geodesic is the articulated motion:
    # the left bar stays put while the arm turns. Measured at 10 × 128: the far half of the
    # bar moves by at most 0.13 (2% of the rod's length 6); a path that tilts the whole rod,
    # as the relaxed solve does without the end stiffening (docs/method.md, "Relaxed
    # stages"), moves it by ~0.65.
    source, target = (make() for make in _shapes.PAIRS["articulated"])
    result = geodesic(
        source, target, metric="bv2", steps=10, points=128, exact_ends=False, **PAPER_PROBLEM
    )
    far_bar = result.path[0][:, 0] < -1.0
    moved = np.linalg.norm(result.path[:, far_bar] - result.path[0][far_bar], axis=-1)
    assert moved.max() < 0.05 * 6.0
    # ...while the arm's tip travels a quarter circle of radius ~3.
    tip = np.argmax(result.path[0][:, 0])
    assert np.linalg.norm(result.path[-1][tip] - result.path[0][tip]) > 3.0


def _quiet_windows(values: np.ndarray, window: int, tolerance: float) -> np.ndarray:
    """Iterations (0-based, in a stage's own count) at which the last ``window`` iterations
    together lowered the objective by less than ``window * tolerance`` of its value: the
    convergence test the solver's loop asks after every iteration."""
    later, earlier = values[window:], values[:-window]
    decrease = (earlier - later) / np.maximum(np.abs(later), 1e-300)
    return np.flatnonzero(decrease < window * tolerance) + window


@pytest.mark.parametrize("metric", ["bv2", "h2"])
def test_a_stage_ends_at_its_first_quiet_window_across_chunks(metric):
    # The window is a ring carried from chunk to chunk (7 iterations each here, so that every
    # window spans chunks); it starts afresh with each stage and each rebuilt preconditioner.
    # From the values a stage reached, the test's own reading says where it should have
    # stopped: at the first quiet window, and a stage that ran to its limit had none.
    options = SolverOptions.create(metric=metric, steps=5, points=48, chunk=7)
    solver = GeodesicSolver(options)
    source, target = _shapes.circle(64), _shapes.ellipse(64, 1.4, 0.6, centre=(0.3, 0.1))
    state = solver.init(source, target)
    segments, values, in_stage = [], [], 0
    while not solver.terminate(state):
        index, seen = state.stage_index, len(state.history)
        stage, limit = state.stages[index], solver._stage_limit(state)
        state = solver.step(state)
        chunk = np.concatenate(state.history[seen:] or [np.zeros(0)])
        values.extend(chunk)
        in_stage += len(chunk)
        ended = state.stage_index != index
        if ended or state.window is None:  # the window starts afresh
            window = AVOID_WINDOW if stage.avoid else WINDOW
            segments.append((np.array(values), window, ended, in_stage == limit))
            values, in_stage = [], 0 if ended else in_stage
    converged = 0
    for segment, window, ended, at_limit in segments:
        quiet = _quiet_windows(segment, window, options.tolerance)
        if len(quiet):
            # The stage stopped there, not at the end of a later window as a test asked
            # only every `window` iterations would have.
            assert ended and quiet[0] == len(segment) - 1, (quiet[:3], len(segment))
            converged += 1
        elif ended:
            assert at_limit  # no quiet window: it ran to its limit
    assert converged >= 2
    assert solver.postprocess(state).converged
