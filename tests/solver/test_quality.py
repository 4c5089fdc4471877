# SPDX-License-Identifier: GPL-3.0-or-later
"""The morph-quality figures on paths whose answers are known exactly."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from solver_core import _curves, _quality, _shapes

# Half a step off, so that no vertex sits exactly on a crossing point (the crossing test
# counts edges that cross, not ones that meet at a vertex).
_N = 200
_T = 2 * np.pi * (np.arange(_N) + 0.5) / _N


def lobe(c: float) -> np.ndarray:
    """``(sin t, cos t · (sin t + c))``: simple for ``|c| > 1``, crossing at ``(−c, 0)`` for
    ``|c| < 1``; ``c = 0`` is the figure eight ``(sin t, sin 2t / 2)``."""
    return np.stack([np.sin(_T), np.cos(_T) * (np.sin(_T) + c)], -1)


def circles(*radii: float) -> np.ndarray:
    """A path of concentric regular 64-gons, same parametrisation, of the given radii."""
    return np.stack([_shapes.circle(64, r) for r in radii])


def test_a_figure_eight_crosses_and_a_circle_does_not():
    path = np.stack([_shapes.circle(_N), lobe(0.0), lobe(3.0)])
    np.testing.assert_array_equal(_quality.crossing_curves(path), [False, True, False])


def test_concentric_circles_give_exact_size_ratios():
    # In-betweens of radii 2 and 3 between ends of radii 1 and 1.5: the larger end is 1.5,
    # the largest in-between 3, so areas (same polygon, scaled) grow by (3/1.5)² and
    # diameters (64 is even: opposite vertices) by 3/1.5.
    area_ratio, diameter_ratio = _quality.size_ratios(circles(1.0, 2.0, 3.0, 1.5))
    assert area_ratio == pytest.approx(4.0, rel=1e-12)
    assert diameter_ratio == pytest.approx(2.0, rel=1e-12)


def test_size_ratios_take_the_larger_end_and_ignore_the_ends_themselves():
    # The larger end (3) is bigger than any in-between: ratios below 1.
    area_ratio, diameter_ratio = _quality.size_ratios(circles(3.0, 2.0, 1.0, 0.5))
    assert area_ratio == pytest.approx(4.0 / 9.0, rel=1e-12)
    assert diameter_ratio == pytest.approx(2.0 / 3.0, rel=1e-12)


def test_a_shape_with_a_hole_is_measured_as_blender_fills_it():
    # An island (radius 2, fixed) whose hole grows from radius 1 to 1.5 and back: the filled
    # area is the island's less the hole's, so it shrinks on the way, by
    # (4 − 2.25) / (4 − 1); counting the hole as area would read (4 + 2.25) / (4 + 1) > 1.
    island, hole = circles(2.0, 2.0, 2.0), circles(1.0, 1.5, 1.0)
    area_ratio, diameter_ratio = _quality.shape_size_ratios(
        [island, hole], holes=[False, True], closed=[True, True]
    )
    assert area_ratio == pytest.approx(1.75 / 3.0, rel=1e-12)
    # The diameter is the whole shape's: the island's, which does not change.
    assert diameter_ratio == pytest.approx(1.0, rel=1e-12)
    # An open stroke adds no area but counts in the diameter: one that sweeps out to x = 6
    # halfway widens the middle key from 4 (the island) to 8 (from x = −2).
    stroke = np.zeros((3, 64, 2))
    stroke[:, :, 0] = np.linspace(0.0, 1.0, 64) * np.array([2.0, 6.0, 2.0])[:, None]
    area_with, diameter_with = _quality.shape_size_ratios(
        [island, hole, stroke], holes=[False, True, False], closed=[True, True, False]
    )
    assert area_with == pytest.approx(area_ratio, rel=1e-12)
    assert diameter_with == pytest.approx(8.0 / 4.0, rel=1e-12)
    # Strokes alone enclose nothing: no area figure, a diameter one.
    assert _quality.shape_size_ratios([stroke], holes=[False], closed=[False])[0] is None


def test_a_blend_of_a_shape_and_its_half_turn_crosses_in_the_middle_third():
    # lobe(−3) is lobe(3) turned by 180° (traversed the other way round in this
    # correspondence): the blend at s is lobe(3 (1 − 2s)), which crosses for s in (1/3, 2/3).
    np.testing.assert_allclose(_curves.distance_to_polygon(lobe(-3.0), -lobe(3.0)), 0.0, atol=1e-12)
    step = np.stack([lobe(3.0), lobe(-3.0)])
    assert not _quality.crossing_curves(step).any()
    assert _quality.subframe_crossings(step, 8) == 3  # s = 3/8, 4/8, 5/8
    assert _quality.subframe_crossings(step, 4) == 1  # s = 1/2 only
    assert _quality.subframe_crossings(step, 2) == 1
    assert _quality.subframe_crossings(step, 1) == 0  # no blends at all
    # Every step of a path is checked: there and back again crosses twice as often.
    assert _quality.subframe_crossings(np.stack([lobe(3.0), lobe(-3.0), lobe(3.0)]), 8) == 6


def test_blends_of_concentric_circles_never_cross():
    assert _quality.subframe_crossings(circles(1.0, 2.0, 3.0, 1.5), 8) == 0


def test_an_inbetween_traversed_backwards_is_inside_out():
    circle = _shapes.circle(64)
    backwards = np.concatenate([circle[:1], circle[:0:-1]])
    assert _quality.inside_out(np.stack([circle, backwards, 2 * circle, backwards, circle])) == 2
    assert _quality.inside_out(np.stack([circle, 2 * circle, circle])) == 0
    # Ends of opposite orientation: the reversal is forced, not the in-betweens' fault.
    assert _quality.inside_out(np.stack([circle, backwards, backwards])) == 0


def test_path_quality_on_a_known_path():
    # A bunched square (edges 0.1, 0.9, 1, 1, 1: smallest 0.1 over mean 0.8) between two
    # regular pentagons of circumradius 1, then the figure eight, an inside-out pentagon
    # and the pentagon again.
    pentagon = _shapes.circle(5)
    bunched = np.array([[0.0, 0.0], [0.1, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    eight = np.array([[-1.0, -1.0], [1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, 0.0]])
    reversed_pentagon = 0.5 * pentagon[::-1]
    path = np.stack([pentagon, bunched, eight, reversed_pentagon, pentagon])
    quality = _quality.path_quality(path, subframes=8)
    pentagon_area = 2.5 * np.sin(2 * np.pi / 5)
    # The pentagon's diameter is its longest diagonal, 2 sin(2π/5); the eight's is 2√2.
    assert quality == {
        "inbetweens": 3,
        "crossing_inbetweens": 1,
        "subframe_blends": 4 * 7,
        "subframe_crossings": quality["subframe_crossings"],
        "crossing_steps": quality["crossing_steps"],
        "area_ratio": pytest.approx(1.0 / pentagon_area, rel=1e-12),
        "diameter_ratio": pytest.approx(2 * np.sqrt(2) / (2 * np.sin(2 * np.pi / 5)), rel=1e-12),
        "min_edge_ratio": pytest.approx(0.125, rel=1e-12),
        "inside_out": 1,
    }
    # Blends next to the crossing key cross too, for s near it.
    assert quality["subframe_crossings"] >= 2
    assert 2 <= quality["crossing_steps"] <= 4  # the steps into and out of the eight, at least
    assert json.loads(json.dumps(quality)) == quality
    for key in (
        "inbetweens",
        "crossing_inbetweens",
        "subframe_crossings",
        "crossing_steps",
        "inside_out",
    ):
        assert type(quality[key]) is int


def test_a_path_without_inbetweens_or_of_the_wrong_shape_is_refused():
    with pytest.raises(ValueError, match="no in-betweens"):
        _quality.size_ratios(circles(1.0, 2.0))
    with pytest.raises(ValueError, match="shape"):
        _quality.path_quality(np.zeros((4, 10)))
    with pytest.raises(ValueError, match="subframes"):
        _quality.subframe_crossings(circles(1.0, 2.0), 0)


@settings(max_examples=25, deadline=None)
@given(
    angle=st.floats(-np.pi, np.pi),
    log_scale=st.floats(-6.0, 6.0),
    shift=st.tuples(st.floats(-100.0, 100.0), st.floats(-100.0, 100.0)),
)
def test_the_figures_do_not_change_under_a_similarity(angle, log_scale, shift):
    path = np.stack([lobe(3.0), lobe(1.6), lobe(0.5), 1.3 * lobe(-3.0)])
    # The shift is in units of the path's size (applied before scaling): far from the
    # origin the shoelace sum cancels digits, which is rounding, not a property under test.
    moved = (_curves.rotate(path, angle) + np.asarray(shift)) * np.exp(log_scale)
    before, after = _quality.path_quality(path), _quality.path_quality(moved)
    for key, value in before.items():
        assert after[key] == pytest.approx(value, rel=1e-9), key
    assert before["crossing_inbetweens"] == 1
