# SPDX-License-Identifier: GPL-3.0-or-later
"""Bad input raises InputError (a ValueError) with a message that says what to fix."""

import numpy as np
import pytest

from solver_core import InputError, SolverOptions, _shapes, geodesic, path_energy

GOOD = _shapes.circle(40)


@pytest.mark.parametrize(
    ("source", "words"),
    [
        ([[0, 0], [1, 1]], "at least 3 distinct points"),
        ([[0, 0], [1, 0], [1, 0], [0, 0]], "at least 3 distinct points"),
        ([[0, 0], [1, np.nan], [1, 1]], "NaN or infinite"),
        ([[0, 0], [np.inf, 0], [1, 1]], "NaN or infinite"),
        (np.zeros((5, 3)), "shape (m, 2)"),
        (np.zeros(6), "shape (m, 2)"),
        ([[0, 0], [1, 1], [2, 2], [3, 3]], "zero area"),
        ([["a", "b"], ["c", "d"], ["e", "f"]], "as numbers"),
    ],
)
def test_bad_curves_are_refused_with_a_clear_message(source, words):
    with pytest.raises(InputError) as error:
        geodesic(source, GOOD)
    assert words in str(error.value)
    assert "source" in str(error.value)
    assert isinstance(error.value, ValueError)


@pytest.mark.parametrize(
    ("options", "words"),
    [
        ({"steps": 1}, "steps must be an integer >= 2"),
        ({"points": 4}, "points must be an integer >= 8"),
        ({"metric": "l2"}, "unknown metric 'l2'"),
        ({"init": "random"}, "unknown init"),
        ({"colour": "red"}, "unknown option(s) 'colour'"),
        ({"weights": (1, -1, 0)}, "weights must be three finite numbers >= 0"),
        ({"weights": (0, 0, 0)}, "all zero"),
        ({"eps": -1e-3}, "eps must be a finite number > 0"),
        ({"kernel_sigma": 0.0}, "kernel_sigma must be a finite number > 0"),
        ({"kernel_delta": -0.1}, "kernel_delta must be a finite number > 0"),
        ({"fidelity_weight": -1.0}, "fidelity_weight must be a finite number >= 0"),
        ({"eps": 0.1, "eps_start": 0.01}, "eps_start"),
        ({"method": "newton"}, "unknown method"),
    ],
)
def test_bad_options_are_refused_before_any_work(options, words):
    with pytest.raises(InputError) as error:
        geodesic(GOOD, GOOD * 1.5, **options)
    assert words in str(error.value)


def test_repeated_points_are_removed_not_divided_by():
    square = _shapes.square(2.0)
    doubled = np.repeat(square, 3, axis=0)  # every corner three times
    result = geodesic(
        doubled, _shapes.circle(50), metric="h2", steps=4, points=32, max_iterations=30
    )
    assert np.all(np.isfinite(result.path))
    assert np.isfinite(result.energy)


def test_path_energy_refuses_bad_paths():
    with pytest.raises(InputError, match="shape"):
        path_energy(np.zeros((1, 10, 2)))
    with pytest.raises(InputError, match="NaN"):
        path_energy(np.full((3, 10, 2), np.nan))


def test_options_accept_numpy_integers_and_report_unknown_names():
    options = SolverOptions.create(steps=np.int64(7), points=np.int32(64))
    assert options.steps == 7 and type(options.steps) is int
    with pytest.raises(InputError, match="valid options are"):
        SolverOptions.create(step=7)
