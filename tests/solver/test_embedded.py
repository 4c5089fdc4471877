# SPDX-License-Identifier: GPL-3.0-or-later
"""The crossing-free starting path: exact ends, simple curves and simple blends between them."""

import functools
import itertools

import numpy as np
import pytest
from hypothesis import assume, event, given, settings
from hypothesis import strategies as st

from solver_core import _curves, _embedded
from tests.solver.letters import arc, outline

POINTS = 128


def finished(polygon, points: int = POINTS) -> np.ndarray:
    """Centred, of diameter 1, counter-clockwise, resampled keeping corners (as the solver's
    inputs are)."""
    polygon = np.asarray(polygon, dtype=float)
    polygon = (polygon - polygon.mean(axis=0)) / _curves.diameter(polygon)
    return _curves.resample_closed(_curves.orient_counter_clockwise(polygon), points, 35.0)


def s_shape() -> np.ndarray:
    upper = arc((0.0, 0.5), 0.5, 0.2 * np.pi, 1.5 * np.pi, 24)
    lower = arc((0.0, -0.5), 0.5, 0.5 * np.pi, -0.8 * np.pi, 24)
    return finished(outline(np.concatenate([upper, lower[1:]]), 0.22))


def z_shape() -> np.ndarray:
    return finished(outline([(-1, 1), (1, 1), (-1, -1), (1, -1)], 0.3))


def hook() -> np.ndarray:
    """A spiral of one and a half turns: far from star-shaped, and a long flow."""
    turns = np.linspace(0.0, 3.2 * np.pi, 60)
    radii = 0.3 + 0.25 * turns
    return finished(outline(np.stack([radii * np.cos(turns), radii * np.sin(turns)], 1), 0.35))


def comb() -> np.ndarray:
    """An E: a spine and three teeth, all corners."""
    corners = [(0.0, 0.0), (3.0, 0.0), (3.0, 1.0)]
    for tooth in (1, 2):
        corners += [
            (1.0, 2 * tooth - 1.0),
            (1.0, 2 * tooth),
            (3.0, 2 * tooth),
            (3.0, 2 * tooth + 1),
        ]
    corners[-1] = (3.0, 5.0)
    return finished(np.array([*corners, (0.0, 5.0)]))


def u_shape() -> np.ndarray:
    bottom = arc((0.0, 0.0), 1.0, np.pi, 2 * np.pi, 24)
    return finished(outline(np.concatenate([[(-1.0, 1.5)], bottom, [(1.0, 1.5)]]), 0.4))


SHAPES = {"s": s_shape, "z": z_shape, "hook": hook, "comb": comb, "u": u_shape}
# Every pair's linear blend crosses itself (checked below), so each needs a real detour.
PAIRS = [("s", "z"), ("hook", "u"), ("comb", "s"), ("z", "hook"), ("u", "comb")]


def matched(start: np.ndarray, target: np.ndarray) -> np.ndarray:
    shift, _ = _curves.best_cyclic_shift(start, target)
    return np.roll(target, -shift, axis=0)


@functools.cache
def pair_embedding(first: str, second: str, steps: int = 10):
    start = SHAPES[first]()
    target = matched(start, SHAPES[second]())
    return start, target, _embedded.embed(start, target, steps)


def crossing_blends(path: np.ndarray, subframes: int = 8) -> int:
    """Curves of the path, and blends at ``s = j / subframes`` between consecutive ones, that
    cross themselves: an independent count, by :func:`_curves.segment_crossings`."""
    crossing = sum(_curves.segment_crossings(curve) > 0 for curve in path)
    for first, second in itertools.pairwise(path):
        for s in np.arange(1, subframes) / subframes:
            crossing += _curves.segment_crossings((1 - s) * first + s * second) > 0
    return int(crossing)


def linear(start: np.ndarray, target: np.ndarray, steps: int) -> np.ndarray:
    times = np.linspace(0.0, 1.0, steps)[:, None, None]
    return (1 - times) * start + times * target


def kernel_is_empty(curve: np.ndarray, tolerance: float = 1e-9) -> bool:
    """No point is on the inner side of every edge's line: the kernel of a polygon is convex,
    so if it were not empty one of its corners, where two edge lines meet, would be in it."""
    edges = np.roll(curve, -1, axis=0) - curve
    normals = np.stack([-edges[:, 1], edges[:, 0]], axis=1)
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    offsets = np.sum(normals * curve, axis=1)
    i, j = np.triu_indices(len(curve), 1)
    systems = np.stack([normals[i], normals[j]], axis=1)
    meeting = np.abs(np.linalg.det(systems)) > 1e-12
    sides = np.stack([offsets[i], offsets[j]], axis=1)[meeting][..., None]
    corners = np.linalg.solve(systems[meeting], sides)[..., 0]
    depth = np.min(corners @ normals.T - offsets, axis=1)
    return bool(depth.max() < tolerance)


def test_the_hand_made_shapes_are_not_star_shaped_and_their_linear_blends_cross():
    for make in SHAPES.values():
        assert kernel_is_empty(make())
    for first, second in PAIRS:
        start, target, _ = pair_embedding(first, second)
        assert crossing_blends(linear(start, target, 10)) > 0


@pytest.mark.parametrize(("first", "second"), PAIRS)
def test_every_curve_and_every_blend_between_neighbours_is_simple(first, second):
    start, target, embedding = pair_embedding(first, second)
    path = embedding.path
    assert path.shape == (10, POINTS, 2)
    assert path[0].tobytes() == start.tobytes()
    assert path[-1].tobytes() == target.tobytes()
    assert embedding.failed_gaps == 0
    assert crossing_blends(path) == 0
    assert embedding.flow_steps[0] > 0 and embedding.flow_steps[1] > 0


def test_blends_are_simple_between_the_eighths_too():
    # The crossing test is exact in the blend parameter, so a finer look finds nothing new.
    _, _, embedding = pair_embedding("s", "z")
    assert crossing_blends(embedding.path, subframes=64) == 0


def sizes_are_kept(path: np.ndarray) -> None:
    """Every curve has at least half the smaller end's area (promised: the blends' areas are
    checked against that floor), counter-clockwise; areas at most twice the larger end's and
    diameters within 0.3× and 1.5× the ends' (not promised: letters and random shapes stayed
    below 1.7× in area and within 0.4× to 1.15× in diameter)."""
    areas = np.array([_curves.signed_area(curve) for curve in path])
    diameters = np.array([_curves.diameter(curve) for curve in path])
    assert np.all(areas >= 0.5 * min(areas[0], areas[-1]))
    assert np.all(areas <= 2.0 * max(areas[0], areas[-1]))
    assert np.all(diameters >= 0.3 * min(diameters[0], diameters[-1]))
    assert np.all(diameters <= 1.5 * max(diameters[0], diameters[-1]))


@pytest.mark.parametrize(("first", "second"), PAIRS)
def test_in_betweens_stay_about_the_size_of_the_ends(first, second):
    _, _, embedding = pair_embedding(first, second)
    sizes_are_kept(embedding.path)


def test_a_path_through_a_dot_is_not_taken():
    # A circle to itself turned half a turn: the linear blend crosses nothing but shrinks
    # through the centre (to a ninth of the radius at the middle curves).
    angles = 2 * np.pi * np.arange(64) / 64
    circle = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    turned = np.roll(circle, -32, axis=0)
    straight = linear(circle, turned, 10)
    assert all(_curves.segment_crossings(curve) == 0 for curve in straight)
    assert _curves.signed_area(straight[5]) < 0.02 * _curves.signed_area(circle)
    embedding = _embedded.embed(circle, turned, 10)
    assert embedding.failed_gaps == 0
    assert embedding.flow_fraction is None
    sizes_are_kept(embedding.path)


def test_a_simple_linear_blend_is_the_path():
    angles = 2 * np.pi * np.arange(64) / 64
    circle = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    ellipse = circle * [1.6, 0.7] + [0.3, 0.1]
    embedding = _embedded.embed(circle, ellipse, 7)
    np.testing.assert_array_equal(embedding.path, linear(circle, ellipse, 7))
    assert embedding.path[-1].tobytes() == ellipse.tobytes()
    assert (embedding.failed_gaps, embedding.flow_steps) == (0, (0, 0))
    assert embedding.flow_fraction == 0.0


def test_star_shaped_ends_do_not_flow_and_take_the_polar_blend():
    # One five-lobed star, its points matched to those 13 places on (about half a lobe): the
    # straight paths from lobes' tips to the dips between them cut across each other.
    angles = 2 * np.pi * np.arange(POINTS) / POINTS
    radii = 1 + 0.6 * np.cos(5 * angles)
    start = np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)
    target = np.roll(start, -13, axis=0)
    assert crossing_blends(linear(start, target, 10)) > 0
    embedding = _embedded.embed(start, target, 10)
    assert embedding.flow_steps == (0, 0)
    assert embedding.flow_fraction is None
    assert embedding.failed_gaps == 0
    assert crossing_blends(embedding.path) == 0


def test_two_curves_leave_only_the_linear_blend_and_it_is_reported():
    start, target, _ = pair_embedding("s", "z")
    embedding = _embedded.embed(start, target, 2)
    np.testing.assert_array_equal(embedding.path, np.stack([start, target]))
    assert embedding.failed_gaps == 1


@pytest.mark.parametrize("steps", [3, 4, 5])
def test_with_few_curves_the_report_is_honest(steps):
    # The spiral needs more than five curves; whatever is returned, the count of crossing gaps
    # must cover every crossing an independent check finds.
    start, target, _ = pair_embedding("hook", "u")
    embedding = _embedded.embed(start, target, steps)
    assert embedding.path.shape == (steps, POINTS, 2)
    assert embedding.path[0].tobytes() == start.tobytes()
    assert embedding.path[-1].tobytes() == target.tobytes()
    found = [crossing_blends(embedding.path[k : k + 2]) > 0 for k in range(steps - 1)]
    assert sum(found) <= embedding.failed_gaps
    if embedding.failed_gaps == 0:
        assert not any(found)


def test_the_path_is_deterministic():
    start, target, embedding = pair_embedding("z", "hook")
    again = _embedded.embed(start, target, 10)
    assert again.path.tobytes() == embedding.path.tobytes()


def test_bad_ends_are_refused():
    start, target, _ = pair_embedding("s", "z")
    figure_eight = np.array([(0.0, 0.0), (1.0, 1.0), (1.0, 0.0), (0.0, 1.0)])
    with pytest.raises(ValueError, match="simple counter-clockwise"):
        _embedded.embed(start[::-1], target[::-1], 10)
    with pytest.raises(ValueError, match="simple counter-clockwise"):
        _embedded.embed(figure_eight, figure_eight, 10)
    with pytest.raises(ValueError, match="one shape"):
        _embedded.embed(start, target[:-1], 10)
    with pytest.raises(ValueError, match="two end curves"):
        _embedded.embed(start, target, 1)


def tooth_and_spike(spike_tip: float):
    """A rectangle with a tooth rising from its floor whose tip sweeps from x = −3 to x = 3
    at height 2, under a spike hanging from its roof with its tip at ``spike_tip`` high."""
    tip = (0.35625, spike_tip)

    def polygon(apex):
        return np.array(
            [(-5, 0), (-1, 0), apex, (1, 0), (5, 0), (5, 6), (0.41, 6), tip, (0.30, 6), (-5, 6)],
            dtype=float,
        )

    return polygon((-3.0, 2.0)), polygon((3.0, 2.0))


def test_crossings_between_the_sampled_blends_are_found():
    # The tooth's tip passes just below the spike's tip around s = 0.5625 (between 4/8 and
    # 5/8): the blend crosses there only, for s in about (0.554, 0.571).
    first, second = tooth_and_spike(1.9)
    assert _curves.segment_crossings(first) == _curves.segment_crossings(second) == 0
    assert crossing_blends(np.stack([first, second])) == 0
    assert _curves.segment_crossings(0.4375 * first + 0.5625 * second) > 0
    assert _embedded._crossing_blends(first[None], second[None]).tolist() == [True]
    # With the spike's tip above the tooth's reach, nothing crosses.
    first, second = tooth_and_spike(2.1)
    assert _embedded._crossing_blends(first[None], second[None]).tolist() == [False]


def test_the_crossing_test_agrees_with_dense_sampling():
    rng = np.random.default_rng(0)
    outcomes = set()
    for _ in range(40):
        count = int(rng.integers(5, 30))
        angles = np.sort(rng.uniform(0, 2 * np.pi, count))
        first = rng.uniform(0.3, 1.0, count)[:, None] * np.stack(
            [np.cos(angles), np.sin(angles)], 1
        )
        second = first + rng.normal(0.0, 0.2, first.shape)
        dense = any(
            _curves.segment_crossings((1 - s) * first + s * second)
            for s in np.linspace(0.0, 1.0, 401)
        )
        exact = bool(_embedded._crossing_blends(first[None], second[None])[0])
        assert exact == dense
        outcomes.add(exact)
    assert outcomes == {True, False}


def test_a_found_kernel_point_sees_the_whole_curve():
    rng = np.random.default_rng(1)
    kinds = set()
    for _ in range(40):
        angles = np.sort(rng.uniform(0, 2 * np.pi, 12))
        radii = rng.uniform(0.2, 1.0, 12)
        curve = radii[:, None] * np.stack([np.cos(angles), np.sin(angles)], 1) + rng.normal(
            0, 0.3, 2
        )
        # A warp that keeps some curves star-shaped and makes others not.
        curve = curve + 0.4 * np.sin(2.5 * curve[:, ::-1])
        if _curves.segment_crossings(curve) or _curves.signed_area(curve) <= 0:
            continue
        point, depth = _embedded._kernel_point(curve, curve.mean(axis=0), False)
        edges = np.roll(curve, -1, axis=0) - curve
        sees = edges[:, 0] * (point[1] - curve[:, 1]) - edges[:, 1] * (point[0] - curve[:, 0])
        if depth > 0:
            assert np.all(sees > 0)
        else:
            assert kernel_is_empty(curve, tolerance=1e-6)
        kinds.add(depth > 0)
    assert kinds == {True, False}


# Random shapes for the property tests: star-shaped ones, warped ones, thick strokes.
@st.composite
def star_shaped(draw):
    # Angles from positive gaps, so that they increase and wrap exactly once.
    gaps = np.array(draw(st.lists(st.floats(0.1, 1.0), min_size=5, max_size=14)))
    angles = 2 * np.pi * np.cumsum(gaps) / gaps.sum()
    radii = np.array(draw(st.lists(st.floats(0.3, 1.0), min_size=len(gaps), max_size=len(gaps))))
    return radii[:, None] * np.stack([np.cos(angles), np.sin(angles)], axis=1)


@st.composite
def warped(draw):
    polygon = draw(star_shaped())
    # Six points a side, so that the warp bends the sides too.
    corners = zip(polygon, np.roll(polygon, -1, axis=0), strict=True)
    polygon = np.concatenate([np.linspace(a, b, 6, endpoint=False) for a, b in corners])
    amplitude = draw(st.tuples(st.floats(0.1, 0.8), st.floats(0.1, 0.8)))
    frequency = draw(st.tuples(st.floats(1.0, 4.0), st.floats(1.0, 4.0)))
    x, y = polygon[:, 0], polygon[:, 1]
    return np.stack(
        [x + amplitude[0] * np.sin(frequency[0] * y), y + amplitude[1] * np.sin(frequency[1] * x)],
        axis=1,
    )


@st.composite
def stroke(draw):
    turns = draw(st.lists(st.floats(-2.2, 2.2), min_size=2, max_size=7))
    lengths = draw(st.lists(st.floats(0.5, 1.5), min_size=len(turns), max_size=len(turns)))
    headings = np.cumsum(turns)
    steps = np.array(lengths)[:, None] * np.stack([np.cos(headings), np.sin(headings)], 1)
    line = np.concatenate([[(0.0, 0.0)], np.cumsum(steps, axis=0)])
    return outline(line, draw(st.floats(0.15, 0.5)))


def normalised_pair(start, target, twist: int = 0, points: int = 64):
    """Two counter-clockwise polygons as the solver hands them over: jointly normalised,
    resampled, and the target's first point matched to the start's, then moved on by
    ``twist`` points (a worse match, which the linear blend seldom survives)."""
    offset, scale = _curves.normalising_similarity(start, target)
    curves = [_curves.resample_closed((c - offset) * scale, points, 35.0) for c in (start, target)]
    return curves[0], np.roll(matched(curves[0], curves[1]), -twist, axis=0)


def prepared(start, target, twist: int = 0, points: int = 64):
    """:func:`normalised_pair` of two drawn polygons, the draws that are not simple
    rejected (Hypothesis's ``assume``)."""
    curves = []
    for polygon in (start, target):
        polygon = np.asarray(polygon, dtype=float)
        assume(abs(_curves.signed_area(polygon)) > 1e-3)
        polygon = _curves.orient_counter_clockwise(polygon)
        assume(_curves.segment_crossings(polygon) == 0)
        curves.append(polygon)
    start, target = normalised_pair(*curves, twist, points)
    assume(_curves.segment_crossings(start) == 0 and _curves.segment_crossings(target) == 0)
    assume(_curves.signed_area(start) > 0 and _curves.signed_area(target) > 0)
    return start, target


def check_embedding(start, target, steps):
    embedding = _embedded.embed(start, target, steps)
    # What the sample exercised, in Hypothesis's statistics.
    fraction = embedding.flow_fraction
    event({0.0: "linear", None: "polar"}.get(fraction, f"flows to {fraction}"))
    assert embedding.path[0].tobytes() == start.tobytes()
    assert embedding.path[-1].tobytes() == target.tobytes()
    assert embedding.failed_gaps == 0
    assert crossing_blends(embedding.path) == 0


twists = st.one_of(st.just(0), st.integers(8, 56))


@settings(max_examples=25, deadline=None, derandomize=True)
@given(start=star_shaped(), target=star_shaped(), twist=twists)
def test_random_star_shaped_pairs_get_embedded_paths(start, target, twist):
    check_embedding(*prepared(start, target, twist), 8)


@settings(max_examples=25, deadline=None, derandomize=True)
@given(
    start=st.one_of(warped(), stroke()),
    target=st.one_of(warped(), stroke(), star_shaped()),
    twist=twists,
)
def test_random_pairs_that_are_not_star_shaped_get_embedded_paths(start, target, twist):
    check_embedding(*prepared(start, target, twist), 10)


# ---------------------------------------------------------------------------------------
# Open strokes


def spiral(turns: float, points: int = 120, sign: float = 1.0) -> np.ndarray:
    """An open spiral from radius 0.3 out to 1, turning ``sign`` (+1 counter-clockwise)."""
    t = np.linspace(0.3, 1.0, points)
    angle = sign * 2 * np.pi * turns * t
    return np.stack([t * np.cos(angle), t * np.sin(angle)], axis=-1)


def open_crossings(path: np.ndarray) -> np.ndarray:
    """Crossing edge pairs per step of an open path, for every s (the exact test)."""
    return _embedded.crossing_pairs(path[:-1], path[1:], closed=False)


# Two turns one way into two turns the other, matched outer end to outer end: the linear
# blend passes the stroke through itself.
OPEN_PAIRS = {
    "spiral unwinding the other way": (spiral(2.0), spiral(2.0, sign=-1.0)[::-1]),
    "spiral into its reverse": (spiral(1.5), spiral(1.5, sign=-1.0)[::-1]),
}


@pytest.mark.parametrize("name", OPEN_PAIRS)
def test_open_strokes_get_a_path_that_crosses_at_no_s(name):
    start, target = OPEN_PAIRS[name]
    times = np.linspace(0.0, 1.0, 10)[:, None, None]
    assert open_crossings((1 - times) * start + times * target).sum() > 0  # what it fixes

    embedding = _embedded.embed_open(start, target, 10)

    assert embedding.failed_gaps == 0
    assert embedding.flow_fraction is None  # straightened and turned, not a linear blend
    path = embedding.path
    assert path.shape == (10, *start.shape)
    assert np.array_equal(path[0], start) and np.array_equal(path[-1], target)
    assert not open_crossings(path).any()
    assert all(_curves.segment_crossings(curve, closed=False) == 0 for curve in path)


def test_straightening_keeps_every_edge_length_and_ends_monotone():
    start = spiral(2.0)
    nodes, direction = _embedded._straightening(start)
    lengths = np.linalg.norm(np.diff(start, axis=0), axis=-1)
    for node in nodes:
        # Each node is rebuilt from the edges' lengths and turned directions (rounding).
        np.testing.assert_allclose(
            np.linalg.norm(np.diff(node, axis=0), axis=-1), lengths, rtol=1e-9
        )
    # The last runs forward along its middle direction: every edge's component along it is
    # positive, by at least the sine of half the margin (its directions span a half
    # turn less the margin).
    edges = np.diff(nodes[-1], axis=0)
    along = edges @ np.array([np.cos(direction), np.sin(direction)]) / lengths
    assert along.min() >= np.sin(0.5 * _embedded._MONOTONE_MARGIN) - 1e-9


def test_an_open_pair_whose_linear_blend_is_simple_keeps_it():
    start, target = spiral(1.2), spiral(1.2) * [-1.0, 1.0]  # mirrored: the blend flattens
    embedding = _embedded.embed_open(start, target, 8)
    times = np.linspace(0.0, 1.0, 8)[:, None, None]
    np.testing.assert_array_equal(
        embedding.path[1:-1], ((1 - times) * start + times * target)[1:-1]
    )
    assert embedding.failed_gaps == 0 and embedding.flow_fraction == 0.0


def test_bad_open_ends_are_refused():
    start = spiral(1.0)
    crossed = np.array([(0.0, 0.0), (2.0, 2.0), (2.0, 0.0), (0.0, 2.0)])  # first edge × last
    with pytest.raises(ValueError, match="simple open polyline"):
        _embedded.embed_open(crossed, crossed[::-1], 6)
    with pytest.raises(ValueError, match="one shape"):
        _embedded.embed_open(start, start[:-1], 6)
    with pytest.raises(ValueError, match="at least its two end curves"):
        _embedded.embed_open(start, start, 1)


# ---------------------------------------------------------------------------------------
# Crossings between parts


def _square(centre, half: float) -> np.ndarray:
    x, y = centre
    return np.array(
        [(x - half, y - half), (x + half, y - half), (x + half, y + half), (x - half, y + half)]
    )


def test_a_part_passing_through_another_between_keys_is_counted():
    # A small square jumps from left of a bar to right of it between keys 0 and 1, then moves
    # on: no key has the two parts overlapping, every frame of the first step's middle does.
    moving = np.stack([_square((x, 0.0), 0.2) for x in (0.0, 2.0, 3.0)])
    bar = np.stack([np.array([(0.9, -1.0), (1.1, -1.0), (1.1, 1.0), (0.9, 1.0)])] * 3)
    counts = _embedded.crossings_between([moving, bar], [True, True])
    # Two edges of the square (top and bottom) cross the bar's two long sides: 4 pairs.
    assert counts.tolist() == [4, 0]
    # Each part on its own crosses nothing, and the order of the parts does not matter.
    assert _embedded.crossing_pairs(moving[:-1], moving[1:]).tolist() == [0, 0]
    assert _embedded.crossings_between([bar, moving], [True, True]).tolist() == [4, 0]
    # An open stroke has no closing edge: the bar as a stroke from its bottom left corner
    # round to its top left keeps the long right side and loses the left one.
    assert _embedded.crossings_between([moving, bar], [True, False]).tolist() == [2, 0]


def _edges_of_two_cross(first: np.ndarray, second: np.ndarray) -> bool:
    """Whether some edge of closed polygon ``first`` strictly crosses one of ``second``
    (every pair tested)."""

    def side(p, q, r):
        return np.sign(
            (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1])
            - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0])
        )

    a, b = first[:, None], np.roll(first, -1, axis=0)[:, None]
    c, d = second[None], np.roll(second, -1, axis=0)[None]
    return bool(np.any((side(a, b, c) * side(a, b, d) < 0) & (side(c, d, a) * side(c, d, b) < 0)))


def test_crossings_between_parts_agree_with_dense_sampling():
    rng = np.random.default_rng(1)
    outcomes = set()
    for _ in range(40):
        parts = []
        for centre in ((0.0, 0.0), (0.8, 0.0)):
            count = int(rng.integers(4, 12))
            angles = np.sort(rng.uniform(0, 2 * np.pi, count))
            first = np.asarray(centre) + rng.uniform(0.2, 0.5, count)[:, None] * np.stack(
                [np.cos(angles), np.sin(angles)], 1
            )
            parts.append(np.stack([first, first + rng.normal(0.0, 0.25, first.shape)]))
        exact = bool(_embedded.crossings_between(parts, [True, True])[0])
        dense = any(
            _edges_of_two_cross(*((1 - s) * part[0] + s * part[1] for part in parts))
            for s in np.linspace(0.0, 1.0, 401)
        )
        assert exact == dense
        outcomes.add(exact)
    assert outcomes == {True, False}


def _random_stroke(rng: np.random.Generator, points: int = 96) -> np.ndarray:
    """An open stroke of unit length whose turning is a random sum of six sines."""
    t = np.linspace(0.0, 1.0, points - 1)
    weights, phases = rng.normal(0.0, 1.0, 6), rng.uniform(0.0, 2 * np.pi, 6)
    turning = sum(
        w * np.sin((j + 1) * np.pi * t + p)
        for j, (w, p) in enumerate(zip(weights, phases, strict=True))
    )
    directions = np.cumsum(turning * rng.uniform(0.3, 1.2)) * 6.0 / points
    steps = np.stack([np.cos(directions), np.sin(directions)], axis=-1) / points
    return np.concatenate([np.zeros((1, 2)), np.cumsum(steps, axis=0)])


def test_random_simple_stroke_pairs_get_paths_that_cross_at_no_s():
    rng = np.random.default_rng(3)
    kinds = set()
    pairs = 0
    while pairs < 60:
        start, target = _random_stroke(rng), _random_stroke(rng) + rng.normal(0.0, 0.3, 2)
        if _curves.segment_crossings(start, False) or _curves.segment_crossings(target, False):
            continue  # not a pair of simple strokes
        pairs += 1
        embedding = _embedded.embed_open(start, target, 10)
        assert embedding.failed_gaps == 0
        assert not open_crossings(embedding.path).any()
        assert np.array_equal(embedding.path[0], start)
        assert np.array_equal(embedding.path[-1], target)
        kinds.add("linear" if embedding.flow_fraction == 0.0 else "straightened")
    assert kinds == {"linear", "straightened"}  # both kinds of pair were drawn


# ---------------------------------------------------------------------------------------
# Edges that turn round


@pytest.mark.parametrize("twist", [12, 16, 48])
def test_a_match_that_turns_edges_round_gets_a_path_whose_points_never_meet(twist):
    # A bent stroke against itself moved on by `twist` points (the random pairs' property
    # test found its like): stretches of its two straight sides line up, opposite ways and
    # equally spaced, so the linear blend shrinks those edges to nothing and turns them round,
    # all at one s, where their points coincide and an orientation test reads rounding. That
    # blend fails, and the path goes round it.
    stroke = outline(np.array([(0.0, 0.0), (1.5, 0.0), (2.5, 1.0)]), 0.2)
    curve = _curves.orient_counter_clockwise(stroke)
    start, target = normalised_pair(curve, curve, twist)
    assert _embedded._collapsing_blends(start[None], target[None])[0]
    embedding = _embedded.embed(start, target, 10)
    assert embedding.failed_gaps == 0 and embedding.flow_fraction != 0.0
    path = embedding.path
    assert path[0].tobytes() == start.tobytes() and path[-1].tobytes() == target.tobytes()
    assert crossing_blends(path) == 0
    assert not np.any(_embedded._collapsing_blends(path[:-1], path[1:]))


def test_an_edge_is_found_to_collapse_exactly_when_dense_sampling_sees_it_shrink():
    # Random pairs of curves, and the same with one edge of the second made to point the
    # first's opposite way (at 0.6 of its length: the edge vanishes at s = 1 / 1.6); the
    # quadratic's least value against the edge lengths at 4001 values of s.
    rng = np.random.default_rng(7)
    first = rng.normal(size=(40, 24, 2))
    second = first + rng.normal(scale=0.3, size=first.shape)
    edges = np.roll(first, -1, axis=1) - first
    planted = second.copy()
    planted[:20, 6] = planted[:20, 5] - 0.6 * edges[:20, 5]
    s = np.linspace(0.0, 1.0, 4001)[:, None, None, None]
    for pair_second, expected in ((second, None), (planted, np.arange(40) < 20)):
        blends = (1 - s) * first + s * pair_second
        lengths = np.linalg.norm(np.roll(blends, -1, axis=2) - blends, axis=-1)
        shortest = lengths.min(axis=(0, 2))
        found = _embedded._collapsing_blends(first, pair_second)
        if expected is None:
            # Random edges do not come near collapsing: none is flagged, as sampling says.
            assert shortest.min() > 1e-4 and not found.any()
        else:
            np.testing.assert_array_equal(found, expected)
            # Sampled within a step of s = 0.625, the planted edge is at rounding's length
            # times the step; the others stay as long as in the random pairs.
            assert np.all(shortest[expected] < 1e-3) and np.all(shortest[~expected] > 1e-4)
