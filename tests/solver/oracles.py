# SPDX-License-Identifier: GPL-3.0-or-later
"""Brute-force reference computations for the solver tests, independent of solver_core."""

import numpy as np


def distance_to_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Distance from each point to the closed polygon, by testing every edge."""
    a, b = polygon, np.roll(polygon, -1, 0)
    ab = b - a
    t = np.clip(np.einsum("pkc,kc->pk", points[:, None] - a[None], ab) / np.sum(ab**2, 1), 0, 1)
    nearest = a[None] + t[..., None] * ab[None]
    return np.min(np.linalg.norm(points[:, None] - nearest, axis=-1), axis=1)
