# SPDX-License-Identifier: GPL-3.0-or-later
"""Letter-like test shapes built with NumPy alone: strokes with a width, turned into closed
outlines (the solver's tests run where matplotlib's fonts are not installed)."""

import numpy as np


def outline(polyline, width: float, cap: int = 8) -> np.ndarray:
    """The closed outline of a stroke of ``width`` along ``polyline``, counter-clockwise:
    mitred joins, round caps of ``cap`` segments (``cap=1``: square ends)."""
    line = np.asarray(polyline, dtype=float)
    direction = np.diff(line, axis=0)
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    normal = np.stack([-direction[:, 1], direction[:, 0]], axis=1)
    offset = np.empty_like(line)
    offset[0], offset[-1] = normal[0], normal[-1]
    bisector = normal[:-1] + normal[1:]
    bisector /= np.linalg.norm(bisector, axis=1)[:, None]
    offset[1:-1] = bisector / np.sum(bisector * normal[1:], axis=1)[:, None]
    left, right = line + 0.5 * width * offset, line - 0.5 * width * offset
    turn = np.pi * np.arange(1, cap) / cap

    def cap_at(point, start_angle):
        angles = start_angle + turn
        return point + 0.5 * width * np.stack([np.cos(angles), np.sin(angles)], axis=1)

    end = cap_at(line[-1], np.arctan2(normal[-1, 1], normal[-1, 0]) - np.pi)
    start = cap_at(line[0], np.arctan2(normal[0, 1], normal[0, 0]))
    return np.concatenate([right, end, left[::-1], start])


def arc(centre, radius, start, stop, count) -> np.ndarray:
    """``count`` points on a circle from angle ``start`` to ``stop``."""
    angles = np.linspace(start, stop, count)
    return np.asarray(centre) + radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)
