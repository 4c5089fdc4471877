# SPDX-License-Identifier: GPL-3.0-or-later
"""Self-avoidance end to end: a pair whose geodesic crosses itself gets a morph that does not,
with exact ends, and the paper's problem stays one option away."""

from __future__ import annotations

import numpy as np
import pytest

from solver_core import _curves, _quality, geodesic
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
    assert f"{crossing.energy:.6g} (crosses)" in avoiding.message


def test_a_pair_that_does_not_cross_is_solved_as_before():
    from solver_core import _shapes

    options = {"steps": 5, "points": 48, "max_iterations": 200}
    source, target = _shapes.circle(64), _shapes.ellipse(64, 1.3, 0.7, centre=(0.4, 0.0))
    paper = geodesic(source, target, self_avoid=False, **options)
    default = geodesic(source, target, **options)
    assert not np.any(paper.crossings)
    np.testing.assert_array_equal(default.path, paper.path)
    assert default.iterations == paper.iterations and default.message == paper.message
