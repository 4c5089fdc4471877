# SPDX-License-Identifier: GPL-3.0-or-later
"""Built-in test and demo curves, all closed, counter-clockwise, ``shape=[m, 2]``.

These are the inputs of the paper-style figures, the benchmarks and the tests; each is
exact (no noise), so results are reproducible.
"""

from __future__ import annotations

import numpy as np


def circle(points: int = 256, radius: float = 1.0, centre=(0.0, 0.0)) -> np.ndarray:
    """A regular polygon inscribed in a circle."""
    t = 2 * np.pi * np.arange(points) / points
    return np.stack([centre[0] + radius * np.cos(t), centre[1] + radius * np.sin(t)], -1)


def ellipse(points: int = 256, a: float = 1.5, b: float = 0.6, centre=(0.0, 0.0)):
    """An axis-aligned ellipse with half-axes ``a`` and ``b``."""
    t = 2 * np.pi * np.arange(points) / points
    return np.stack([centre[0] + a * np.cos(t), centre[1] + b * np.sin(t)], -1)


def square(side: float = 2.0, centre=(0.0, 0.0)) -> np.ndarray:
    """A square given by its 4 corners."""
    h = side / 2
    return np.array([[-h, -h], [h, -h], [h, h], [-h, h]]) + np.asarray(centre)


def star(branches: int = 5, outer: float = 1.0, inner: float = 0.45) -> np.ndarray:
    """A star polygon with sharp tips (``2·branches`` corners)."""
    t = np.pi / 2 + np.pi * np.arange(2 * branches) / branches
    r = np.where(np.arange(2 * branches) % 2 == 0, outer, inner)
    return np.stack([r * np.cos(t), r * np.sin(t)], -1)


def blob(points: int = 256) -> np.ndarray:
    """A smooth, gently wavy closed curve (a few low Fourier modes)."""
    t = 2 * np.pi * np.arange(points) / points
    r = 1.0 + 0.18 * np.cos(3 * t + 0.4) + 0.1 * np.sin(2 * t) + 0.05 * np.cos(5 * t)
    return np.stack([r * np.cos(t), 0.85 * r * np.sin(t)], -1)


def articulated_arm(angle_degrees: float = 0.0, arm: float = 3.0, width: float = 0.5):
    """A bent rod: a horizontal bar and an arm that turns about the elbow.

    At ``angle_degrees=0`` the rod is straight; at 90 it is an L. The outline is a polygon
    whose corners are the rod's corners, so it is a test of corner preservation.
    """
    theta = np.radians(angle_degrees)
    w = width
    direction = np.array([np.cos(theta), np.sin(theta)])
    normal = np.array([-np.sin(theta), np.cos(theta)])
    # The elbow sits at the origin; the fixed bar runs to the left.
    bar = [np.array([-arm, 0.0]), np.array([0.0, 0.0]), np.array([0.0, w]), np.array([-arm, w])]
    # The moving arm starts at the elbow's lower-right corner pivot.
    elbow_low = np.array([0.0, 0.0])
    elbow_high = elbow_low + w * normal
    if abs(theta) < 1e-12:
        return np.array([bar[0], [arm, 0.0], [arm, w], bar[3]])
    # The outer corner of the joint: where the bar's bottom line meets the arm's bottom line.
    tip_low = elbow_low + arm * direction
    tip_high = tip_low + w * normal
    # Inner corner: the bar's top line y = w meets the arm's top line.
    s = (w - elbow_high[1]) / direction[1] if abs(direction[1]) > 1e-12 else 0.0
    inner = elbow_high + s * direction
    return np.array([bar[0], elbow_low, tip_low, tip_high, inner, bar[3]])


PAIRS = {
    "circle-ellipse": (lambda: circle(256), lambda: ellipse(256, 1.3, 0.7, centre=(0.4, 0.0))),
    "square-circle": (lambda: square(2.0), lambda: circle(256, 1.1)),
    "star-blob": (lambda: star(), lambda: blob(256)),
    "articulated": (lambda: articulated_arm(0.0), lambda: articulated_arm(90.0)),
}
"""Named source/target pairs used by the figures, benchmarks and tests."""
