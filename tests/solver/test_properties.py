# SPDX-License-Identifier: GPL-3.0-or-later
"""Property tests of the whole solve on random simple polygons, star-shaped and not: at the
defaults (self-avoidance on) no frame of the morph crosses itself and both ends are exact,
whatever the pair, converged or not.

The examples are drawn with a fixed seed (``derandomize``), so every run, on every machine,
tries the same pairs; the properties asserted hold at every iterate of the self-avoiding
stages, so they do not depend on how far a solve got, nor on a CPU's rounding.
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from solver_core import _contact, _curves, _embedded, _parts, _quality, _shapes, geodesic
from tests.solver.test_embedded import star_shaped, stroke, warped

# Small enough for a test (one compilation of each loop, then about a second a solve); the
# iteration budget is short because the properties hold at any iterate, converged or not.
SMALL = {"steps": 8, "points": 48, "max_iterations": 150, "relax_iterations": 50}

shapes = st.one_of(star_shaped(), warped(), stroke())


def _simple(polygon) -> np.ndarray:
    polygon = np.asarray(polygon, dtype=float)
    assume(abs(_curves.signed_area(polygon)) > 1e-2 * _curves.diameter(polygon) ** 2)
    assume(_curves.segment_crossings(polygon) == 0)
    return polygon


@settings(
    max_examples=12,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(source=shapes, target=shapes, rotation=st.floats(0.0, 2 * np.pi))
def test_no_frame_of_a_random_morph_crosses_itself_and_its_ends_are_exact(source, target, rotation):
    source = _simple(source)
    turn = np.array([[np.cos(rotation), -np.sin(rotation)], [np.sin(rotation), np.cos(rotation)]])
    # The target somewhere else, turned and of another size: the solver's own normalisation,
    # alignment and start-point search are part of what is tested.
    target = _simple(target) @ turn.T * 1.7 + np.array([0.4, -0.9])
    result = geodesic(source, target, **SMALL)
    event("crossing geodesic" if "crossing-free start" in result.message else "plain geodesic")
    assert np.all(np.isfinite(result.path)), result.message
    # No key and no blend between neighbouring keys crosses itself, at any s (the exact test,
    # on the host, independent of the solver's guard), as the result itself says.
    assert _contact.blend_crossings(result.path).tolist() == [0] * (SMALL["steps"] - 1)
    assert [_curves.segment_crossings(curve) for curve in result.path] == [0] * SMALL["steps"]
    assert result.crossings.tolist() == [0] * SMALL["steps"]
    assert result.blend_crossings.tolist() == [0] * (SMALL["steps"] - 1)
    # Both ends exact: on the given polygons to rounding (the caller's coordinates).
    assert _curves.distance_to_polygon(result.path[0], source).max() < 1e-9
    assert _curves.distance_to_polygon(result.path[-1], target).max() < 1e-9
    # No in-between turned inside out (every key keeps the ends' orientation).
    assert _quality.path_quality(result.path)["inside_out"] == 0


# A circle of radius 1 travelling in a straight line between two of these points, past a
# part of its own placed at one of the smaller square's.
_points = st.tuples(st.floats(-4.0, 4.0), st.floats(-4.0, 4.0))
_places = st.tuples(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0))


def _traveller(start, end, steps: int) -> np.ndarray:
    return np.stack(
        [_shapes.circle(48, 1.0, tuple((1 - t) * np.array(start) + t * np.array(end)))
         for t in np.linspace(0.0, 1.0, steps)]
    )  # fmt: skip


def _crossings(path: np.ndarray, traveller: np.ndarray) -> int:
    """Edge pairs of the two paths that cross, at any ``s`` of any step."""
    return int(_embedded.crossings_between([path, traveller], [True, True]).sum())


@settings(max_examples=30, deadline=None, derandomize=True)
@given(
    start=_points,
    end=_points,
    place=_places,
    size=st.floats(0.2, 1.5),
    grow=st.booleans(),
)
def test_a_part_kept_apart_never_crosses_more_and_keeps_its_end(start, end, place, size, grow):
    # A circle travelling in a straight line past the place where another grows (or
    # shrinks): whatever the two, the part kept apart crosses the traveller in no more edge
    # pairs than grown in place, its end that exists is exact, and its size never pulses.
    steps = 6
    traveller = _traveller(start, end, steps)
    part = _shapes.circle(24, size, place)
    anchor = _parts.interior_point(part)
    in_place = _parts.scaled_path(part, np.repeat(anchor[None], steps, axis=0), anchor, grow)

    (kept,) = _parts.kept_apart([in_place], [True], anchor, grow, [traveller], [True])

    def crossing(path):
        return _crossings(path, traveller)

    assert crossing(kept) <= crossing(in_place)
    end_key = -1 if grow else 0
    np.testing.assert_array_equal(kept[end_key], part)
    sizes = np.ptp(kept, axis=1).max(axis=1)
    growth = np.diff(sizes) if grow else -np.diff(sizes)
    assert np.all(growth >= -1e-12 * sizes.max())  # rounding of the centres' coordinates
    event("crossed in place" if crossing(in_place) else "clear in place")
    event("crosses after" if crossing(kept) else "clear after")


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    start=_points,
    end=_points,
    place=_places,
    size=st.floats(0.2, 1.5),
)
def test_a_solved_part_kept_clear_never_crosses_more_and_keeps_both_ends(start, end, place, size):
    # A circle travelling in a straight line past a part whose own path stays where it is (a
    # solved letter that does not move): whatever the two, the part kept clear crosses the
    # traveller in no more edge pairs than as solved, both its ends are exact, and every key
    # is its solved shape, never larger, moved and scaled as a whole.
    steps = 6
    traveller = _traveller(start, end, steps)
    solved = np.stack([_shapes.circle(24, size, place)] * steps)
    # Disjoint ends, neither inside the other, as two islands of a morph's inputs are.
    for key in (0, -1):
        assume(not len(_parts.crossing_edge_pairs([solved[key], traveller[key]])[0]))
        assume(not _parts.points_inside(solved[key][:1], traveller[key])[0])
        assume(not _parts.points_inside(traveller[key][:1], solved[key])[0])

    (kept,) = _parts.kept_clear([solved], [traveller])

    def crossing(path):
        return _crossings(path, traveller)

    assert crossing(kept) <= crossing(solved)
    np.testing.assert_array_equal(kept[0], solved[0])
    np.testing.assert_array_equal(kept[-1], solved[-1])
    offsets = kept - kept.mean(axis=1, keepdims=True)
    scales = np.ptp(offsets, axis=1).max(axis=1) / np.ptp(solved[0], axis=0).max()
    assert np.all(scales <= 1.0 + 1e-12)
    # A similar copy: the offsets are the solved ones times the key's scale.
    own = solved - solved.mean(axis=1, keepdims=True)
    np.testing.assert_allclose(offsets, scales[:, None, None] * own, atol=1e-9 * size)
    event("crossed as solved" if crossing(solved) else "clear as solved")
    event("crosses after" if crossing(kept) else "clear after")
