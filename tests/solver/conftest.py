# SPDX-License-Identifier: GPL-3.0-or-later
"""Shared fixtures of the solver tests: x64 on, and solves cached per test session."""

import functools

import jax
import pytest

jax.config.update("jax_enable_x64", True)


@functools.cache
def cached_geodesic(pair: str, metric: str, **options):
    """One solve per (pair, metric, options) for the whole session: they are slow."""
    from solver_core import _shapes, geodesic

    make_source, make_target = _shapes.PAIRS[pair]
    return geodesic(make_source(), make_target(), metric=metric, **options)


@pytest.fixture(scope="session")
def solve():
    return cached_geodesic
