# SPDX-License-Identifier: GPL-3.0-or-later
"""Morphs of several parts (`solver_core._parts`): islands and holes, pairing, points per
part, growing and shrinking parts, progress and cancel, crossings between parts.

The solves are tiny (4 steps, 32 or 64 points, a few iterations): what is tested is how the
parts are found, paired, sized, solved and put together, not how good each geodesic is
(the other files test that). Each solve is made once per module by a fixture.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from solver_core import (
    InputError,
    MorphResult,
    PartPair,
    SolverOptions,
    _curves,
    _embedded,
    _parts,
    _shapes,
)
from solver_core._result import Status

# Small solves: the tests check the bookkeeping, not convergence.
FAST = {"steps": 4, "max_iterations": 10, "relax_iterations": 5}


def ring(centre, outer=1.0, inner=0.4, points=48):
    """An island with one hole: the hole traversed clockwise, as fonts store it."""
    return [_shapes.circle(points, outer, centre), _shapes.circle(points, inner, centre)[::-1]]


def moved(curve, dx, dy):
    return curve + np.array([dx, dy])


def structure(curves):
    return _parts.find_structure(_parts.validated_curves(curves, "source"), "source")


def auto_pairs(source, target):
    s = _parts.validated_curves(source, "source")
    t = _parts.validated_curves(target, "target")
    s_structure, t_structure = _parts.find_structure(s), _parts.find_structure(t)
    return _parts.auto_pairing(s, t, s_structure, t_structure), s_structure, t_structure


# ---------------------------------------------------------------------------------------
# Structure


def test_a_ring_is_one_island_with_one_hole_whatever_the_orientations():
    for outer_sign in (1, -1):
        for inner_sign in (1, -1):
            outer, inner = ring((0.0, 0.0))
            curves = [inner[::inner_sign], outer[::outer_sign]]  # the hole first, on purpose
            found = structure(curves)
            assert found.kinds == ("hole", "island")
            assert found.islands == (1, 1)
            assert found.depth == (1, 0)


def test_an_island_inside_a_hole_is_an_island_again():
    # A target symbol: outer ring, its hole, a dot inside the hole, and a hole in the dot.
    curves = [
        _shapes.circle(64, 3.0),
        _shapes.circle(64, 2.0),
        _shapes.circle(32, 1.0),
        _shapes.circle(16, 0.3),
        _shapes.square(1.0, (6.0, 0.0)),
    ]
    found = structure(curves)
    assert found.kinds == ("island", "hole", "island", "hole", "island")
    # The innermost container: the dot's hole belongs to the dot, not to the outer ring.
    assert found.islands == (0, 0, 2, 2, 4)
    assert found.depth == (0, 1, 2, 3, 0)


def test_curves_that_cross_each_other_are_refused_by_index(monkeypatch):
    from solver_core import _solver, morph_parts

    def no_solve(*args, **kwargs):
        raise AssertionError("a solve ran before the input was checked")

    monkeypatch.setattr(_solver, "geodesic", no_solve)
    curves = [
        _shapes.square(2.0, (0.0, 0.0)),
        _shapes.square(2.0, (5.0, 0.0)),
        _shapes.square(2.0, (1.0, 0.5)),  # overlaps curve 0
    ]
    with pytest.raises(InputError, match=r"source curves 0 and 2 cross each other"):
        morph_parts(curves, [_shapes.circle(32)], **FAST)
    with pytest.raises(InputError, match=r"target curves 0 and 2 cross"):
        morph_parts([_shapes.circle(32)], curves, **FAST)


def test_a_duplicated_curve_is_refused():
    with pytest.raises(InputError, match=r"source curves 0 and 1 coincide"):
        structure([_shapes.square(2.0), _shapes.square(2.0)[::-1]])
    # Touching at a corner is allowed: two islands side by side.
    found = structure([_shapes.square(2.0), moved(_shapes.square(2.0), 2.0, 2.0)])
    assert found.kinds == ("island", "island")


def test_bad_curves_are_refused_by_side_and_index():
    good = _shapes.square(2.0)
    cases = [
        ([good, moved(good[:2], 5.0, 0.0)], r"source curve 1: a closed curve needs at least 3"),
        ([good, np.array([[5.0, 0], [6, 0], [np.nan, 1]])], r"source curve 1: 1 point"),
        ([good, np.array([[5.0, 0], [6, 0], [7, 0]])], r"source curve 1: the curve encloses"),
    ]
    for curves, message in cases:
        with pytest.raises(InputError, match=message):
            _parts.validated_curves(curves, "source")
    with pytest.raises(InputError, match=r"pass a sequence of curves"):
        _parts.validated_curves(good, "source")
    with pytest.raises(InputError, match=r"no curve given"):
        _parts.validated_curves([], "target")


# ---------------------------------------------------------------------------------------
# Pairing


def test_two_rows_of_three_pair_in_reading_order_at_any_width_and_input_order():
    # Source: three squares in a row 1 apart; target: three circles 3 apart, higher up,
    # given in another order.
    source = [_shapes.square(0.5, (x, 0.0)) for x in (0.0, 1.0, 2.0)]
    target_x = (9.0, 3.0, 6.0)  # target curve 1 is leftmost, then 2, then 0
    target = [_shapes.circle(32, 0.4, (x, 2.0)) for x in target_x]
    pairs, _, _ = auto_pairs(source, target)
    assert sorted(pairs) == [(0, 1), (1, 2), (2, 0)]
    # The source given in another order pairs by position, not by index.
    pairs, _, _ = auto_pairs([source[2], source[0], source[1]], target)
    assert sorted(pairs) == [(0, 0), (1, 1), (2, 2)]


def test_each_set_in_its_own_unit_frame_pairs_first_and_last_letters():
    # Two letters into three, the target five times as wide. In the shared plane the
    # nearest pairs are the first two letters (the third would grow at the far right);
    # each set in its own unit frame pairs first with first and last with last, and the
    # middle letter grows, as a reader expects.
    source = [_shapes.square(0.5, (x, 0.0)) for x in (0.0, 1.0)]
    target = [_shapes.square(0.5, (x, 0.0)) for x in (0.0, 5.0, 10.0)]
    pairs, _, _ = auto_pairs(source, target)
    assert sorted(pairs, key=str) == sorted([(0, 0), (1, 2), (None, 1)], key=str)


def test_a_ring_pairs_island_with_island_and_hole_with_hole():
    source = ring((0.0, 0.0))
    # The target's hole first and off-centre: pairing must follow the structure, not order.
    outer, inner = ring((5.0, 1.0), 1.5, 0.5)
    target = [moved(inner, 0.3, 0.0), outer]
    pairs, s_structure, t_structure = auto_pairs(source, target)
    assert sorted(pairs) == [(0, 1), (1, 0)]
    ordered = _parts.ordered_pairs(pairs, s_structure, t_structure)
    assert ordered == (
        PartPair(0, 1, "island", 0, "geodesic"),
        PartPair(1, 0, "hole", 0, "geodesic"),
    )


def test_holes_pair_only_within_paired_islands():
    # Source: a big ring whose hole is near its right side, and a disc to its right.
    # Target: the same big disc without a hole, and the small one with a hole at its centre.
    # The two holes are 1.9 apart, nearer each other than to anything else, but they are in
    # islands that do not pair: one shrinks, the other grows.
    big_hole = moved(_shapes.circle(32, 0.4)[::-1], 1.3, 0.0)
    source = [_shapes.circle(64, 2.0), big_hole, _shapes.circle(48, 1.0, (3.2, 0.0))]
    target = [_shapes.circle(64, 2.0), *ring((3.2, 0.0), 1.0, 0.4)]
    pairs, _, _ = auto_pairs(source, target)
    assert sorted(pairs, key=str) == sorted([(0, 0), (1, None), (2, 1), (None, 2)], key=str)


def test_an_island_cannot_be_paired_with_a_hole():
    s_structure = structure(ring((0.0, 0.0)))
    t_structure = structure(ring((0.0, 0.0)))
    with pytest.raises(InputError, match=r"entry 0 .*source curve 0 is an island and target "):
        _parts.check_pairing([(0, 1), (1, 0)], s_structure, t_structure)


@pytest.mark.parametrize(
    ("pairing", "message"),
    [
        ([(0, 0), (1, 1), (2, 1)], r"entry 2 .*target curve 1 is already in entry 1"),
        ([(0, 0), (1, 1), (5, None)], r"entry 2 .*source index 5 is out of range"),
        ([(0, 0), (1, 1), (-1, None)], r"entry 2 .*source index -1 is out of range"),
        ([(0, 0), (1, 1)], r"source curve\(s\) 2 are in no entry"),
        ([(0, 0), (1, 1), (2, None), (None, None)], r"entry 3: \(None, None\)"),
        ([(0, 0), (1, 1), (2.0, None)], r"entry 2 .*source index 2.0 is not an integer"),
        ([(0, 0), (1, 1), (2,)], r"entry 2 .*expected a \(source, target\) pair"),
    ],
)
def test_bad_pairings_are_refused_naming_the_entry(pairing, message):
    # Source: a ring and a square; target: a ring.
    s_structure = structure([*ring((0.0, 0.0)), _shapes.square(1.0, (4.0, 0.0))])
    t_structure = structure(ring((0.0, 0.0)))
    with pytest.raises(InputError, match=message):
        _parts.check_pairing(pairing, s_structure, t_structure)


def test_pair_parts_gives_the_pairs_of_a_morph_without_solving(monkeypatch):
    from solver_core import _solver, pair_parts

    def no_solve(*args, **kwargs):
        raise AssertionError("pair_parts solved something")

    monkeypatch.setattr(_solver, "geodesic", no_solve)
    pairs = pair_parts([_shapes.square(2.0)], ring((0.0, 0.0)))
    assert pairs == (
        PartPair(0, 0, "island", 0, "geodesic"),
        PartPair(None, 1, "hole", 0, "grow"),
    )
    with pytest.raises(InputError, match=r"entry 0 .*source curve 0 is an island and target "):
        pair_parts([_shapes.square(2.0)], ring((0.0, 0.0)), pairing=[(0, 1), (None, 0)])


def test_an_overridden_hole_pair_needs_its_islands_paired():
    s_structure = structure(ring((0.0, 0.0)) + ring((3.0, 0.0)))
    t_structure = structure(ring((0.0, 0.0)) + ring((3.0, 0.0)))
    # Islands paired straight, holes crossed over: refused.
    with pytest.raises(InputError, match=r"entry 2 \(1, 3\): source hole 1 lies in source "):
        _parts.check_pairing([(0, 0), (2, 2), (1, 3), (3, 1)], s_structure, t_structure)
    # The same holes with their islands crossed over too: accepted as given.
    entries = _parts.check_pairing([(0, 2), (2, 0), (1, 3), (3, 1)], s_structure, t_structure)
    assert entries == [(0, 2), (2, 0), (1, 3), (3, 1)]


# ---------------------------------------------------------------------------------------
# Points per part


def test_points_per_part_by_length_rounded_up_to_few_sizes():
    # 256 for the longest; 153.6 and 128.0 (exactly half) want; 61.4 and 25.6 -> the
    # smallest size 64 (256/4; no smaller size is allowed).
    assert _parts.part_points([10.0, 6.0, 5.0, 2.4, 1.0], 256) == [256, 256, 128, 64, 64]
    # 64: sizes 64 and 32 only (16 is below the minimum of 32).
    assert _parts.part_points([10.0, 4.0, 1.0], 64) == [64, 32, 32]
    # 100: 100 and 50 (25 is below 32); 48: 48 alone (24 is below 32).
    assert _parts.part_points([10.0, 2.0], 100) == [100, 50]
    assert _parts.part_points([10.0, 2.0], 48) == [48, 48]
    # Below 32 to begin with: every part gets `points`.
    assert _parts.part_points([10.0, 1.0], 16) == [16, 16]


# ---------------------------------------------------------------------------------------
# Grow and shrink, on arrays


def test_scale_goes_from_tiny_to_exactly_one_eased():
    scale = _parts.scale_schedule(5, grow=True)
    assert scale[0] == _parts.TINY_SCALE and scale[-1] == 1.0
    assert np.all(np.diff(scale) > 0)
    # Smoothstep: the first and last steps are the smallest (no pop at either end).
    steps = np.diff(scale)
    assert steps[0] < steps[1] and steps[-1] < steps[-2]
    assert np.array_equal(_parts.scale_schedule(5, grow=False), scale[::-1])


def test_a_part_grows_from_inside_a_c_shape():
    # The centroid of a C lies in its opening; the part must grow from inside its ink.
    c_shape = np.array([[0, 0], [3, 0], [3, 1], [1, 1], [1, 2], [3, 2], [3, 3], [0, 3]], float)
    point = _parts.interior_point(c_shape)
    assert not _parts.points_inside(_parts.centroid(c_shape)[None], c_shape)[0]
    assert _parts.points_inside(point[None], c_shape)[0]
    # A convex part grows from its centroid itself.
    square = _shapes.square(2.0, (1.0, 2.0))
    assert np.array_equal(_parts.interior_point(square), _parts.centroid(square))


# ---------------------------------------------------------------------------------------
# Crossings between parts, on arrays


def test_a_part_passing_through_another_between_keys_shows_in_the_blend_crossings():
    # No key has the parts overlapping; the first step's blends pass the square through the
    # bar (its top and bottom edges across the bar's long sides: 4 edge pairs).
    square = _shapes.square(0.4)
    moving = np.stack([moved(square, x, 0.0) for x in (0.0, 2.0, 3.0)])
    bar = np.stack([np.array([(0.9, -1.0), (1.1, -1.0), (1.1, 1.0), (0.9, 1.0)])] * 3)
    pairs = tuple(PartPair(k, k, "island", k, "geodesic") for k in range(2))
    result = _parts._summary(
        (moving, bar), pairs, (None, None), SolverOptions.create(), 0.0, None, 0
    )
    assert result.crossings.tolist() == [0, 0, 0]
    assert result.blend_crossings.tolist() == [4, 0]


def test_crossings_between_parts_are_counted_per_step():
    a = _shapes.square(2.0)  # [-1, 1]²
    b = _shapes.square(1.0)
    # b passes through a's right side at the middle step: its left edge inside a, right
    # edge outside, so a's right edge crosses b's top and bottom edges, 2 edge pairs.
    steps_b = np.stack([moved(b, 5.0, 0.0), moved(b, 1.0, 0.0), moved(b, 5.0, 3.0)])
    steps_a = np.stack([a, a, a])
    assert _parts.morph_crossings([steps_a, steps_b]).tolist() == [0, 2, 0]
    # A part that crosses itself counts too (a bow tie at the last step).
    bow_tie = moved(np.array([[0, 0], [1, 1], [1, 0], [0, 1]], float), 10.0, 0.0)
    c = np.stack([moved(b, 10.0, 0.0), moved(b, 10.0, 0.0), bow_tie])
    assert _parts.morph_crossings([steps_a, steps_b, c]).tolist() == [0, 2, 1]
    # Disjoint at every step: none.
    assert _parts.morph_crossings([steps_a, moved(steps_a, 5.0, 5.0)]).tolist() == [0, 0, 0]


def test_a_hole_drifting_out_of_its_island_is_counted():
    island = np.stack([_shapes.square(4.0)] * 3)
    square = _shapes.square(1.0)
    hole = np.stack([square, moved(square, 5.0, 0.0), square])
    pairs = (PartPair(0, 0, "island", 0, "geodesic"), PartPair(1, 1, "hole", 0, "geodesic"))
    assert _parts.holes_outside([island, hole], pairs).tolist() == [0, 1, 0]


# ---------------------------------------------------------------------------------------
# Solves


@pytest.fixture(scope="module")
def single():
    """A clockwise square with its closing point repeated, into a circle: morph_parts and
    geodesic on the same input."""
    from solver_core import geodesic, morph_parts

    square = _shapes.square(2.0)[::-1]
    square = np.concatenate([square, square[:1]])
    circle = _shapes.circle(40, 1.1, (0.3, 0.0))
    options = {**FAST, "points": 32}
    return morph_parts([square], [circle], **options), geodesic(square, circle, **options)


def test_one_part_each_side_is_exactly_the_geodesic(single):
    morph, alone = single
    assert morph.pairs == (PartPair(0, 0, "island", 0, "geodesic"),)
    assert np.array_equal(morph.paths[0], alone.path)
    assert morph.path is morph.paths[0]
    assert morph.energy == alone.energy and morph.length == alone.length
    assert morph.iterations == alone.iterations and morph.status == alone.status
    assert np.array_equal(morph.crossings, alone.crossings)
    assert np.array_equal(morph.blend_crossings, alone.blend_crossings)
    assert morph.blend_crossings.shape == (len(alone.path) - 1,)
    assert morph.min_edge_ratio == alone.min_edge_ratio
    assert morph.options == alone.options


# Source: two squares. Target: a ring where the first square was (its hole grows inside a
# paired island), a ring in the middle (grows, hole and all) and a square where the second
# square was, a little smaller.
GROW_SOURCE = [_shapes.square(2.0, (0.0, 0.0)), _shapes.square(2.0, (4.0, 0.0))]
GROW_TARGET = [
    *ring((0.0, 0.0)),
    _shapes.square(1.6, (6.0, 0.0)),
    *ring((3.0, 0.0), 0.9, 0.3),
]
GROW_OPTIONS = {**FAST, "points": 64}


@pytest.fixture(scope="module")
def grown():
    from solver_core import morph_parts

    reports = []

    def record(report):
        reports.append(report)

    return morph_parts(GROW_SOURCE, GROW_TARGET, progress=record, **GROW_OPTIONS), reports


def test_pairs_in_order_islands_each_followed_by_its_holes(grown):
    result, _ = grown
    assert result.pairs == (
        PartPair(0, 0, "island", 0, "geodesic"),
        PartPair(None, 1, "hole", 0, "grow"),
        PartPair(1, 2, "island", 2, "geodesic"),
        PartPair(None, 3, "island", 3, "grow"),
        PartPair(None, 4, "hole", 3, "grow"),
    )
    assert [part is not None for part in result.parts] == [True, False, True, False, False]


def test_every_path_has_steps_curves_and_its_points_by_length(grown):
    result, _ = grown
    # Perimeters: squares 8 (the longest: 64), ring 0 outer 6.3 -> 50 -> 64, its hole 2.5 ->
    # 20 -> 32, ring 1 outer 5.6 -> 45 -> 64, its hole 1.9 -> 15 -> 32.
    assert [path.shape for path in result.paths] == [
        (4, 64, 2),
        (4, 32, 2),
        (4, 64, 2),
        (4, 64, 2),
        (4, 32, 2),
    ]
    assert result.crossings.shape == (4,) and result.holes_outside.shape == (4,)


def test_paired_parts_are_their_standalone_geodesics(grown):
    from solver_core import geodesic

    result, _ = grown
    for index in (0, 2):
        pair = result.pairs[index]
        alone = geodesic(GROW_SOURCE[pair.source], GROW_TARGET[pair.target], **GROW_OPTIONS)
        assert np.array_equal(result.paths[index], alone.path)
    assert result.length == pytest.approx(
        np.hypot(result.parts[0].length, result.parts[2].length), rel=1e-12
    )  # the product metric; only rounding differs
    assert result.energy == result.parts[0].energy + result.parts[2].energy
    assert result.iterations == result.parts[0].iterations + result.parts[2].iterations


def _resampled(curve, points):
    return _curves.resample_closed(_curves.orient_counter_clockwise(curve), points)


def test_a_grown_island_starts_tiny_at_its_centroid_and_ends_on_its_target(grown):
    result, _ = grown
    island, hole = result.paths[3], result.paths[4]
    final = _resampled(GROW_TARGET[3], 64)
    assert np.array_equal(island[-1], final)
    assert np.array_equal(hole[-1], _resampled(GROW_TARGET[4], 32))
    # The first key is the tiny copy, 1e-3 of the final size (rel=1e-9: rounding of
    # coordinates near 3 in a curve 1e-3 across); the others grow at the final curve's
    # centroid (the interior point of a convex curve). Their vertices' mean is the centroid
    # plus the scale times their offset from it (under 1e-3 for a resampled circle):
    # atol=1e-6 at the tiny key, 1e-3 at the others. The travelling square's outline starts
    # on that centroid (x = 3), so at the first key the tiny copy steps aside (within its
    # final radius): no frame of the morph crosses.
    size = _curves.diameter(island[0]) / _curves.diameter(final)
    assert size == pytest.approx(_parts.TINY_SCALE, rel=1e-9)
    assert np.allclose(_parts.centroid(final), (3.0, 0.0), atol=1e-3)
    for step in range(1, 4):
        assert np.allclose(island[step].mean(axis=0), _parts.centroid(final), atol=1e-3)
    offset = np.linalg.norm(island[0].mean(axis=0) - _parts.centroid(final))
    assert 1e-6 < offset < 0.9
    assert result.blend_crossings.tolist() == [0, 0, 0]
    # Its hole scales about the same point, so it is inside its island at every step.
    assert result.holes_outside.tolist() == [0, 0, 0, 0]
    for step in range(4):
        assert np.all(_parts.points_inside(hole[step], island[step]))


def test_a_hole_grows_inside_its_paired_island(grown):
    result, _ = grown
    island, hole = result.paths[0], result.paths[1]
    assert np.array_equal(hole[-1], _resampled(GROW_TARGET[1], 32))
    size = _curves.diameter(hole[0]) / _curves.diameter(hole[-1])
    assert size == pytest.approx(_parts.TINY_SCALE, rel=1e-9)
    # It starts at its centroid carried from the island's last curve's box into its first
    # curve's box (atol=1e-6 as for the grown island: the tiny copy's vertex mean).
    low, high = island.min(axis=1), island.max(axis=1)
    anchor = _parts.centroid(hole[-1])
    carried = low[0] + (anchor - low[-1]) / (high[-1] - low[-1]) * (high[0] - low[0])
    assert np.allclose(hole[0].mean(axis=0), carried, atol=1e-6)
    # Both boxes are centred on the origin to within the end's slide along the target.
    assert np.allclose(carried, (0.0, 0.0), atol=0.05)
    for step in range(4):
        assert np.all(_parts.points_inside(hole[step], island[step]))


def test_progress_spans_the_job_with_part_prefixes(grown):
    # The parts solve side by side (as many at once as the machine has cores).
    result, reports = grown
    fractions = [report.fraction for report in reports]
    assert all(0.0 <= f <= 1.0 for f in fractions)
    assert fractions == sorted(fractions)
    assert fractions[-1] == 1.0
    stages = [report.stage for report in reports]
    assert all(stage.startswith(("part 1/2: ", "part 2/2: ")) for stage in stages)
    # The iteration count runs over the whole job.
    assert reports[-1].iteration == result.iterations


def test_progress_of_parts_one_after_the_other():
    from solver_core import morph_parts

    reports = []
    result = morph_parts(
        GROW_SOURCE, GROW_TARGET, progress=reports.append, workers=1, **GROW_OPTIONS
    )
    stages = [report.stage for report in reports]
    assert stages[0].startswith("part 1/2: ") and stages[-1].startswith("part 2/2: ")
    assert reports[-1].iteration == result.iterations and reports[-1].fraction == 1.0
    # Two solved parts of 64 points each: part 1 ends at half the job.
    first_end = max(r.fraction for r in reports if r.stage.startswith("part 1/2"))
    assert first_end == 0.5


def test_message_status_and_summary(grown):
    result, _ = grown
    worst = max((part.status for part in result.parts if part), key=_parts._SEVERITY.get)
    assert result.status == worst
    assert result.message.startswith("5 parts: 2 paired, 3 grown; ")
    assert result.converged == all(part.converged for part in result.parts if part)
    with pytest.raises(ValueError, match=r"a morph of 5 parts has 5 paths: use .paths"):
        _ = result.path
    summary = json.loads(json.dumps(result.to_dict()))
    assert summary["pairs"][1] == {
        "source": None,
        "target": 1,
        "kind": "hole",
        "island": 0,
        "how": "grow",
        "closed": True,
    }
    assert summary["parts"][1] is None and summary["parts"][0]["status"] == str(
        result.parts[0].status
    )
    assert "paths" not in summary
    assert len(result.to_dict(include_path=True)["paths"]) == 5


def test_the_worst_part_status_wins(grown):
    result, _ = grown
    # The morph's figures from the same parts: the first converged, the second not.
    for status in (Status.ITERATION_LIMIT, Status.FAILED):
        parts = list(result.parts)
        parts[0] = dataclasses.replace(parts[0], status=Status.CONVERGED, converged=True)
        parts[2] = dataclasses.replace(parts[2], status=status, converged=False)
        morph = _parts._summary(
            result.paths, result.pairs, tuple(parts), result.options, 0.0, None, 2
        )
        assert morph.status == status and not morph.converged
        assert f"1 of 2 solved parts did not converge, the worst part 2/2: {parts[2].message}" in (
            morph.message
        )
    parts = [dataclasses.replace(part, status=Status.CONVERGED, converged=True) if part else None
             for part in result.parts]  # fmt: skip
    morph = _parts._summary(result.paths, result.pairs, tuple(parts), result.options, 0.0, None, 2)
    assert morph.status == Status.CONVERGED and morph.message.endswith("; all converged")


def test_a_shrinking_part_ends_tiny_and_starts_exactly_on_its_source():
    from solver_core import morph_parts

    # The grown fixture backwards, with the pairing given: same solves' sizes.
    result = morph_parts(
        GROW_TARGET,
        GROW_SOURCE,
        pairing=[(0, 0), (1, None), (2, 1), (3, None), (4, None)],
        **GROW_OPTIONS,
    )
    assert [pair.how for pair in result.pairs] == ["geodesic", "shrink", "geodesic"] + [
        "shrink"
    ] * 2
    assert all(path.shape[0] == 4 for path in result.paths)
    # An island shrinking (and its hole with it), and a hole shrinking in a paired island:
    # each starts exactly on its source resampled and ends 1e-3 of its size (rel=1e-9 as
    # for growing), the holes inside their islands at every step.
    for index, curve, points in ((3, 3, 64), (4, 4, 32), (1, 1, 32)):
        path = result.paths[index]
        assert np.array_equal(path[0], _resampled(GROW_TARGET[curve], points))
        size = _curves.diameter(path[-1]) / _curves.diameter(path[0])
        assert size == pytest.approx(_parts.TINY_SCALE, rel=1e-9)
    assert result.holes_outside.tolist() == [0, 0, 0, 0]


def test_a_morph_with_nothing_to_solve():
    from solver_core import morph_parts

    source, target = [_shapes.square(2.0)], [_shapes.circle(40, 1.0, (5.0, 0.0))]
    result = morph_parts(source, target, pairing=[(0, None), (None, 0)], **FAST, points=32)
    assert [pair.how for pair in result.pairs] == ["shrink", "grow"]
    assert result.parts == (None, None)
    assert result.status == "converged" and result.converged
    assert result.message == "2 parts: 1 grown, 1 shrunk; nothing to solve"
    assert result.energy == 0.0 and result.length == 0.0 and result.iterations == 0
    assert result.crossings.tolist() == [0, 0, 0, 0]


def test_cancelling_stops_at_once():
    from solver_core import morph_parts

    calls = []

    def cancel(report):
        calls.append(report)
        return True

    # One part at a time: the first is stopped, the second never starts.
    result = morph_parts(GROW_SOURCE, GROW_TARGET, progress=cancel, workers=1, **GROW_OPTIONS)
    assert isinstance(result, MorphResult)
    assert result.cancelled and result.status == "cancelled" and not result.converged
    assert len(calls) == 1
    # The first part was stopped, the second never solved; every part still has a path.
    assert result.parts[0].cancelled and result.parts[2] is None
    assert [path.shape[0] for path in result.paths] == [4] * 5
    assert "cancelled in part 1/2, the parts after it not solved" in result.message


def test_cancelling_stops_every_part_solving_at_once():
    from solver_core import morph_parts

    calls = []

    def cancel(report):
        calls.append(report)
        return True

    result = morph_parts(GROW_SOURCE, GROW_TARGET, progress=cancel, workers=2, **GROW_OPTIONS)
    assert result.cancelled and result.status == "cancelled"
    # Heard once: the other part, running beside it, stops at its next report unasked.
    assert len(calls) == 1
    solved = [part for part in result.parts if part is not None]
    assert solved and all(part.cancelled for part in solved)
    assert [path.shape[0] for path in result.paths] == [4] * 5


def test_parts_solved_side_by_side_give_the_same_morph_as_one_after_the_other():
    from solver_core import morph_parts

    # Each part's solve is its own program on its own data: what runs beside it changes
    # nothing, to the last bit.
    apart = morph_parts(GROW_SOURCE, GROW_TARGET, workers=1, **GROW_OPTIONS)
    together = morph_parts(GROW_SOURCE, GROW_TARGET, workers=2, **GROW_OPTIONS)
    for one, other in zip(apart.paths, together.paths, strict=True):
        np.testing.assert_array_equal(one, other)
    assert apart.iterations == together.iterations and apart.energy == together.energy


@pytest.mark.parametrize("workers", [0, -1, 1.5, True, "2"])
def test_a_bad_worker_count_is_refused(workers):
    from solver_core import InputError, morph_parts

    with pytest.raises(InputError, match="workers must be a whole number >= 1"):
        morph_parts(GROW_SOURCE, GROW_TARGET, workers=workers, **GROW_OPTIONS)


def test_importing_the_result_types_loads_no_jax():
    code = (
        "import sys, solver_core\n"
        "from solver_core import MorphResult, PartPair, _parts, morph_parts, pair_parts\n"
        "print('jax' in sys.modules, 'scipy' in sys.modules)\n"
    )
    # From the repository root, so the checkout's package is the one imported.
    root = Path(__file__).resolve().parents[2]
    run = subprocess.run(
        [sys.executable, "-c", code], cwd=root, capture_output=True, text=True, check=True
    )
    assert run.stdout.split() == ["False", "False"], run.stdout + run.stderr


# ---------------------------------------------------------------------------------------
# A hole that grows or shrinks inside a paired island whose outline changes shape

# A U, 2 × 2, its mouth 1 wide open at the top down to y = -0.4, and an O ring of the same
# box: the O's hole has no partner. The U's box centre (where the O's hole is, carried by
# the box) lies in the U's mouth, outside its ink.
U_SHAPE = np.array(
    [[-1, -1], [1, -1], [1, 1], [0.5, 1], [0.5, -0.4], [-0.5, -0.4], [-0.5, 1], [-1, 1]], float
)
O_RING = [_shapes.circle(64, 1.0), _shapes.circle(64, 0.55)[::-1]]
U_O_OPTIONS = {"steps": 6, "points": 64, "max_iterations": 10, "relax_iterations": 5}
# The hole's centre travels about 0.6 in 5 steps (from the U's base to the O's centre),
# 0.12 a step on average; the smoothstep's steepest step is 1.5 times its mean, and the
# island's own motion adds a little: 0.25 (an eighth of the island's width) allows that and
# no jump across the mouth (the mouth is 1 wide).
CENTRE_STEP = 0.25


def _hole_inside(island: np.ndarray, hole: np.ndarray) -> None:
    for step in range(len(island)):
        assert np.all(_parts.points_inside(hole[step], island[step])), step
        assert len(_parts.crossing_edge_pairs([hole[step], island[step]])[0]) == 0, step


def _centres(hole: np.ndarray) -> np.ndarray:
    # A circle's interior point is its centroid, so each scaled copy's centroid is its
    # centre.
    return np.array([_parts.centroid(curve) for curve in hole])


def test_a_hole_path_stays_inside_an_island_that_opens_into_a_u():
    # No solve: the island's path is the straight blend of an O's outline into a U's,
    # both resampled to 64 points (a simple curve at every step: checked).
    start = _resampled(O_RING[0], 64)
    end = _resampled(U_SHAPE, 64)
    shift, _ = _curves.best_cyclic_shift(start, end)
    end = np.roll(end, -shift, axis=0)
    t = np.linspace(0.0, 1.0, 6)[:, None, None]
    island = (1.0 - t) * start[None] + t * end[None]
    assert all(_curves.segment_crossings(curve) == 0 for curve in island)
    hole = _resampled(O_RING[1], 32)
    # The box-carried centre of the old scheme lies in the U's mouth at the last step.
    carried = _parts._carried_once(_parts.centroid(hole), island[0], island[-1])
    assert not _parts.points_inside(carried[None], island[-1])[0]
    path = _parts.hole_path(hole, island, grow=False)
    assert np.array_equal(path[0], hole)
    _hole_inside(island, path)
    assert np.max(np.linalg.norm(np.diff(_centres(path), axis=0), axis=1)) <= CENTRE_STEP
    # Never larger than the schedule, and tiny at the end (rel=1e-9: rounding).
    sizes = np.array([_curves.diameter(curve) for curve in path]) / _curves.diameter(hole)
    assert np.all(sizes <= _parts.scale_schedule(6, grow=False) * (1 + 1e-9))
    assert sizes[-1] == pytest.approx(_parts.TINY_SCALE, rel=1e-9)


@pytest.fixture(scope="module")
def u_to_o():
    from solver_core import morph_parts

    return morph_parts([U_SHAPE], O_RING, **U_O_OPTIONS), morph_parts(
        O_RING, [U_SHAPE], **U_O_OPTIONS
    )


@pytest.mark.parametrize("direction", ["grow", "shrink"])
def test_a_hole_growing_or_shrinking_in_a_u_to_o_stays_inside_at_every_step(u_to_o, direction):
    result = u_to_o[0] if direction == "grow" else u_to_o[1]
    assert [pair.how for pair in result.pairs] == ["geodesic", direction]
    island, hole = result.paths
    assert hole.shape == (6, 32, 2)
    # The end that exists is the resampled hole exactly.
    end = -1 if direction == "grow" else 0
    assert np.array_equal(hole[end], _resampled(O_RING[1], 32))
    assert result.holes_outside.tolist() == [0] * 6
    assert result.crossings.tolist() == [0] * 6
    _hole_inside(island, hole)
    centres = _centres(hole)
    steps = np.linalg.norm(np.diff(centres, axis=0), axis=1)
    assert np.max(steps) <= CENTRE_STEP, steps
    # The tiny end is in the U's base (below its mouth, y < -0.4), not in the mouth.
    tiny = centres[0 if direction == "grow" else -1]
    assert tiny[1] < -0.4


# ---------------------------------------------------------------------------------------
# Open curves (strokes) among the parts


def _stroke(start, end, bend=0.0, points=20):
    t = np.linspace(0.0, 1.0, points)[:, None]
    chord = np.asarray(end, float) - np.asarray(start, float)
    normal = np.array([-chord[1], chord[0]])
    return np.asarray(start, float) + t * chord + bend * np.sin(np.pi * t) * normal


def test_open_strokes_are_islands_of_their_own_and_may_cross_others():
    circle = _shapes.circle(48, 1.0, (0.0, 0.0))
    # One stroke through the circle, one inside it: neither is a hole, neither is filled.
    through = _stroke((-2.0, 0.0), (2.0, 0.0))
    inside = _stroke((-0.3, 0.2), (0.3, 0.2))
    curves = [circle, through, inside]
    closed = [True, False, False]
    found = _parts.find_structure(_parts.validated_curves(curves, "source", closed), "source",
                                  closed)  # fmt: skip
    assert found.kinds == ("island", "island", "island")
    assert found.islands == (0, 1, 2)
    assert found.closed == (True, False, False)


def test_open_curves_pair_with_open_curves_only():
    circle = _shapes.circle(48, 1.0, (0.0, 0.0))
    stroke = _stroke((3.0, 0.0), (4.0, 0.0))
    source, target = [circle, stroke], [moved(stroke, 0.0, 1.0), moved(circle, 0.5, 0.0)]
    flags = {"source_closed": [True, False], "target_closed": [False, True]}
    # The automatic pairing keeps strokes with strokes whatever their places.
    pairs = _parts.pair_parts(source, target, **flags)
    assert {(p.source, p.target, p.closed) for p in pairs} == {(0, 1, True), (1, 0, False)}
    with pytest.raises(InputError, match="source curve 0 is closed and target curve 0 is open"):
        _parts.pair_parts(source, target, pairing=[(0, 0), (1, 1)], **flags)
    with pytest.raises(InputError, match="source_closed: expected 2 values"):
        _parts.pair_parts(source, target, source_closed=[True], target_closed=[False, True])


def test_a_stroke_and_an_outline_morph_part_by_part():
    circle = _shapes.circle(48, 1.0, (0.0, 0.0))
    stroke = _stroke((2.0, -1.0), (3.0, 1.0), bend=0.2)
    morph = _parts.morph_parts(
        [circle, stroke],
        [moved(_shapes.circle(48, 1.3, (0.0, 0.0)), 0.2, 0.0), moved(stroke[::-1], 0.5, 0.0)],
        source_closed=[True, False],
        target_closed=[True, False],
        points=32,
        **FAST,
    )
    by_closed = {pair.closed: index for index, pair in enumerate(morph.pairs)}
    stroke_path = morph.paths[by_closed[False]]
    # The stroke is solved open: its ends exact, the reversed target matched end to end.
    np.testing.assert_allclose(stroke_path[0][[0, -1]], stroke[[0, -1]], atol=1e-12)
    np.testing.assert_allclose(
        stroke_path[-1][[0, -1]], moved(stroke, 0.5, 0.0)[[0, -1]], atol=1e-12
    )
    assert morph.parts[by_closed[False]].options.closed is False
    assert morph.parts[by_closed[True]].options.closed is True


def test_a_stroke_without_a_partner_grows_from_the_middle_of_its_length():
    stroke = _stroke((0.0, 0.0), (2.0, 0.0))
    morph = _parts.morph_parts(
        [_shapes.circle(48, 1.0, (5.0, 0.0))],
        [_shapes.circle(48, 1.0, (5.0, 0.5)), stroke],
        target_closed=[True, False],
        points=32,
        **FAST,
    )
    grown = next(i for i, pair in enumerate(morph.pairs) if pair.how == "grow")
    assert morph.pairs[grown].closed is False
    path = morph.paths[grown]
    np.testing.assert_allclose(path[-1], _curves.resample_open(stroke, 32), atol=1e-15)
    np.testing.assert_allclose(path[0].mean(axis=0), [1.0, 0.0], atol=1e-3)


def test_a_growing_hole_stays_inside_its_island_between_the_keys_too():
    # A bar turning by 1.5 rad over 4 steps, its hole off centre: at every key the hole fits,
    # but the blend from key 1 to key 2 cut through the bar's outline (4 edge pairs) until
    # the blends were checked; the hole is made smaller at that step's keys instead.
    def bar(angle: float) -> np.ndarray:
        rectangle = np.array([(-1.0, -0.25), (1.0, -0.25), (1.0, 0.25), (-1.0, 0.25)])
        return _curves.rotate(_curves.resample_closed(rectangle, 64, 35.0), angle)

    island = np.stack([bar(angle) for angle in np.linspace(0.0, 1.5, 5)])
    square = np.array([(0.5, -0.1), (0.8, -0.1), (0.8, 0.1), (0.5, 0.1)])
    hole = _curves.resample_closed(_curves.rotate(square, 1.5), 32, 35.0)

    path = _parts.hole_path(hole, island, grow=True)

    np.testing.assert_array_equal(path[-1], hole)  # the end that exists, exactly
    between = _embedded.crossings_between([path, island], [True, True], _embedded.TOUCHING)
    assert between.tolist() == [0, 0, 0, 0]  # every s of every step
    assert all(_parts.points_inside(path[k], island[k]).all() for k in range(5))
    # It grows without a pulse: every key at least as large as the one before.
    sizes = np.ptp(path, axis=1).max(axis=1)
    assert np.all(np.diff(sizes) >= 0)


def test_a_shrinking_hole_steps_out_of_the_way_of_a_sibling_sweeping_over_it():
    # A sibling hole crosses the square island from left to right through its middle, where
    # the other hole shrinks to a point: however small it is made there, the sibling sweeps
    # over it (the ladder alone left crossing pairs). Its route is chosen again: it moves out
    # of the sibling's band while it shrinks.
    def square(centre: tuple[float, float], half: float, count: int) -> np.ndarray:
        return _curves.resample_closed(_shapes.square(2 * half, centre), count, 35.0)

    steps = 5
    island = np.stack([square((0.0, 0.0), 20.0, 64)] * steps)
    sibling = np.stack([square((x, 0.0), 2.0, 16) for x in np.linspace(-15.0, 15.0, steps)])
    hole = square((0.0, 0.0), 2.0, 16)

    path = _parts.hole_path(hole, island, grow=False, siblings=[sibling])

    np.testing.assert_array_equal(path[0], hole)  # the end that exists, exactly
    for other in (island, sibling):
        between = _embedded.crossings_between([path, other], [True, True], _embedded.TOUCHING)
        assert between.tolist() == [0] * (steps - 1)  # every s of every step
    assert all(_parts.points_inside(path[k], island[k]).all() for k in range(steps))
    assert not any(_parts.points_inside(path[k], sibling[k]).any() for k in range(steps))
    sizes = np.ptp(path, axis=1).max(axis=1)
    # It shrinks without a pulse (two keys at the same tiny scale, at different centres, may
    # differ by the rounding of coordinates of about 10: 1e-12 allows for it).
    assert np.all(np.diff(sizes) <= 1e-12)


def test_a_part_growing_where_another_sweeps_is_kept_clear_of_it():
    # A circle travels from left to right through the point where a small circle grows: grown
    # in place, the small one is swept over between the keys (the traveller cuts it). It is
    # made smaller there, and moved out of the way where that is not enough.
    from solver_core import morph_parts

    traveller = [_shapes.circle(48, 1.0, (-3.0, 0.0))]
    arrived = [_shapes.circle(48, 1.0, (3.0, 0.0)), _shapes.circle(32, 0.6, (0.0, 0.0))]

    morph = morph_parts(
        traveller, arrived, pairing=[(0, 0), (None, 1)], points=32, **FAST | {"steps": 6}
    )

    grown = next(i for i, pair in enumerate(morph.pairs) if pair.how == "grow")
    between = _embedded.crossings_between(list(morph.paths), [True, True], _embedded.TOUCHING)
    assert between.tolist() == [0] * 5  # every s of every step
    assert np.all(morph.blend_crossings == 0)
    # The end that exists, exactly; it grows without a pulse.
    np.testing.assert_array_equal(morph.paths[grown][-1], _resampled(arrived[1], 32))
    sizes = np.ptp(morph.paths[grown], axis=1).max(axis=1)
    assert np.all(np.diff(sizes) >= -1e-12)


def test_a_small_part_far_from_its_partner_shrinks_and_grows_instead_of_travelling():
    # A letter and a dot trade places ("Hi" → "iH" in miniature): the letter travels half the
    # word, about its own size; the dot would cross the whole word, twenty times its size,
    # through the letter. The dot shrinks where it was and grows where it will be.
    source = [_shapes.square(4.0, (0.0, 0.0)), _shapes.square(0.4, (9.0, 0.0))]
    swapped = [_shapes.square(0.4, (-9.0, 0.0)), _shapes.square(4.0, (0.5, 0.0))]
    pairs, _, _ = auto_pairs(source, swapped)
    assert sorted(pairs, key=str) == sorted([(0, 1), (1, None), (None, 0)], key=str)
    # Where the dot stays near its place, the two pair as before.
    kept = [_shapes.square(4.0, (0.5, 0.0)), _shapes.square(0.4, (8.0, 0.5))]
    pairs, _, _ = auto_pairs(source, kept)
    assert sorted(pairs, key=str) == sorted([(0, 0), (1, 1)], key=str)


def test_which_hole_of_a_larger_set_pairs_is_decided_by_place_alone():
    # A B-like island (a small upper hole, a large lower one) to a P-like one (one hole
    # above): the upper hole pairs, though leaving the larger one unpaired would cost more
    # were leftovers charged; the lower one shrinks.
    island = _shapes.square(20.0, (0.0, 0.0))
    upper, lower = _shapes.square(4.0, (0.0, 5.0)), _shapes.square(8.0, (0.0, -4.0))
    source = [island, upper, lower]
    target = [island.copy(), _shapes.square(6.0, (0.0, 5.0))]
    pairs, _, _ = auto_pairs(source, target)
    assert sorted(pairs, key=str) == sorted([(0, 0), (1, 1), (2, None)], key=str)


def test_a_paired_hole_poking_out_of_its_island_between_keys_is_made_smaller_there():
    # Solved apart, a hole's path may swell past its island's outline mid-way (here the hole
    # grows to 1.3 times the island's half width at the middle key): it is made smaller at
    # the keys of the steps whose blends cut, its ends untouched, the rest as solved.
    steps = 5
    island = np.stack([_shapes.circle(64, 2.0, (0.0, 0.0))] * steps)
    radii = [1.0, 1.4, 2.6, 1.4, 1.0]
    hole = np.stack([_shapes.circle(32, r, (0.0, 0.0)) for r in radii])

    held = _parts.held_inside(hole, island)

    between = _embedded.crossings_between([held, island], [True, True], _embedded.TOUCHING)
    assert between.tolist() == [0] * (steps - 1)  # every s of every step
    np.testing.assert_array_equal(held[0], hole[0])  # the ends, exactly
    np.testing.assert_array_equal(held[-1], hole[-1])
    sizes = np.ptp(held, axis=1).max(axis=1) / np.ptp(hole, axis=1).max(axis=1)
    assert sizes[2] < 2.0 / 2.6  # inside the island at the middle key
    assert np.all(sizes <= 1.0 + 1e-12)  # only ever smaller
    # A hole that stays inside is returned as it is.
    inside = np.stack([_shapes.circle(32, 1.0, (0.0, 0.0))] * steps)
    assert _parts.held_inside(inside, island) is inside


def test_a_part_growing_inside_another_stays_too_small_to_show_until_it_is_clear():
    # A letter covers the place where a small part grows, then moves off it: grown in place,
    # the part would show inside the letter as a hole punched in it (even-odd fill) for three
    # keys, crossing no outline there. The letter's outline crosses it as it leaves, and the
    # monotone scales keep every earlier key at most as large as that step's: it stays too
    # small to see while covered.
    from solver_core import _parts

    steps = 6
    cover = np.stack([_shapes.circle(64, 2.0, (x, 0.0)) for x in (0.0, 0.0, 0.0, 1.5, 3.0, 4.5)])
    part = _shapes.circle(32, 0.3, (0.0, 0.0))
    anchor = _parts.interior_point(part)
    in_place = _parts.scaled_path(part, np.repeat(anchor[None], steps, axis=0), anchor, True)

    (kept,) = _parts.kept_apart([in_place], [True], anchor, True, [cover], [True])

    inside = [k for k in range(steps) if _parts.points_inside(kept[k][:1], cover[k])[0]]
    assert inside == [0, 1, 2, 3]  # where the cover stands over its place
    size = np.ptp(kept, axis=1).max(axis=1)
    assert np.all(size[inside] < 0.02 * size[-1])  # under 2% of its size: too small to see
    np.testing.assert_array_equal(kept[-1], part)

    # Leaving the cover, its outline must pass over the part (too small to see by then): no
    # more edge pairs cross than grown in place.
    def crossing(path):
        return _embedded.crossings_between([path, cover], [True, True], _embedded.TOUCHING)

    assert crossing(kept).sum() <= crossing(in_place).sum()


def test_a_solved_part_swelling_into_a_neighbour_between_keys_is_made_smaller_there():
    # Solved apart, a letter's geodesic may swell over its neighbour's place mid-way (here to
    # 2.4 where the neighbour's outline is 2 away): it is made smaller at the keys of the
    # steps whose blends cross, about the same centres, its ends untouched.
    steps = 5
    radii = [1.0, 1.5, 2.4, 1.5, 1.0]
    swelling = np.stack([_shapes.circle(64, r, (0.0, 0.0)) for r in radii])
    neighbour = np.stack([_shapes.circle(48, 1.0, (3.0, 0.0))] * steps)

    (kept,) = _parts.kept_clear([swelling], [neighbour])

    between = _embedded.crossings_between([kept, neighbour], [True, True], _embedded.TOUCHING)
    assert between.tolist() == [0] * (steps - 1)  # every s of every step
    np.testing.assert_array_equal(kept[0], swelling[0])  # the ends, exactly
    np.testing.assert_array_equal(kept[-1], swelling[-1])
    sizes = np.ptp(kept, axis=1).max(axis=1) / np.ptp(swelling, axis=1).max(axis=1)
    assert sizes[2] < 2.0 / 2.4  # clear of the neighbour at the middle key
    assert np.all(sizes <= 1.0 + 1e-12) and sizes.min() > 0.7  # a few rungs, no more
    # Made smaller in place, not moved: each key keeps its centre (rounding of the centroid).
    np.testing.assert_allclose(kept.mean(axis=1), swelling.mean(axis=1), atol=1e-12)
    # A part clear of the others is returned as it is.
    far = neighbour + np.array([3.0, 0.0])
    assert _parts.kept_clear([swelling], [far])[0] is swelling


def test_a_part_another_passes_through_steps_aside_at_its_own_size():
    # A square travels from left to right straight through a circle that stays where it is:
    # solved apart, the square's path passes through the circle between the keys. Made
    # smaller in place the circle could not let it by (the square's path runs through its
    # centre), so it steps aside at its own size and comes back; the square, which could
    # not clear itself within its reach, is left as solved, and both ends stay exact.
    from solver_core import morph_parts

    circle = _shapes.circle(48, 1.0, (0.0, 0.0))
    source = [circle, _shapes.square(0.6, (-3.0, 0.0))]
    target = [circle.copy(), _shapes.square(0.6, (3.0, 0.0))]

    morph = morph_parts(source, target, pairing=[(0, 0), (1, 1)], points=32,
                        **FAST | {"steps": 6})  # fmt: skip

    solved = [part.path for part in morph.parts]
    alone = _embedded.crossings_between(solved, [True, True], _embedded.TOUCHING)
    assert alone.sum() > 0  # what the parts' own solves give: a collision
    assert morph.blend_crossings.tolist() == [0] * 5  # every s of every step
    assert morph.crossings.tolist() == [0] * 6
    assert morph.paths[1] is solved[1]
    for path, own in zip(morph.paths, solved, strict=True):
        np.testing.assert_array_equal(path[0], own[0])
        np.testing.assert_array_equal(path[-1], own[-1])
    # Its own size at every key (moved, not scaled): the solved shape translated.
    offsets = morph.paths[0] - morph.paths[0].mean(axis=1, keepdims=True)
    np.testing.assert_allclose(offsets, solved[0] - solved[0].mean(axis=1, keepdims=True),
                               atol=1e-12)  # fmt: skip
    assert np.abs(morph.paths[0].mean(axis=1) - solved[0].mean(axis=1)).max() > 1.0
