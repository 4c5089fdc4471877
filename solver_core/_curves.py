# SPDX-License-Identifier: GPL-3.0-or-later
"""Plain numpy geometry of planar polygons, closed and open.

Everything here runs before or after the optimisation (validation, resampling, alignment,
projection, quality checks), so it is numpy, not JAX: it is called once per solve and never
traced. Curves are ``(n, 2)`` float64 arrays of vertices. A closed curve is periodic, its last
point not repeated; an open one (``closed=False``, a stroke) has ``n − 1`` edges and no edge
from its last point back to its first (docs/method.md, "Open curves").
"""

from __future__ import annotations

import numpy as np

from ._errors import InputError

# Points closer than this (relative to the curve's size) are treated as repeated.
_DUPLICATE_RTOL = 1e-12


def as_curve(points: object, name: str = "curve", closed: bool = True) -> np.ndarray:
    """Validate a curve given as a point list and return it cleaned.

    Consecutive repeated points (for a closed curve, the closing point repeated too) are
    removed rather than divided by later.

    Args:
        points: array-like, ``shape=[m, 2]``, ``m >= 3`` (closed) or ``m >= 2`` (open).
        name: what to call the curve in error messages ("source", "target").
        closed: a closed curve (it must enclose an area) or an open polyline (a stroke: any
            two distinct points will do).

    Returns:
        float64 array ``shape=[m', 2]`` with no consecutive repeated points.

    Raises:
        InputError: wrong shape, non-finite values, too few distinct points, zero length,
            or, closed, zero area.
    """
    try:
        curve = np.array(points, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise InputError(
            f"{name}: could not read the points as numbers ({error}); pass an array of shape (m, 2)"
        ) from None
    if curve.ndim != 2 or curve.shape[1] != 2:
        raise InputError(
            f"{name}: expected an array of shape (m, 2) with one row per point, got shape "
            f"{curve.shape}; for 3D points, project them to their plane first"
        )
    if not np.all(np.isfinite(curve)):
        bad = int(np.sum(~np.isfinite(curve).all(axis=1)))
        raise InputError(
            f"{name}: {bad} point(s) have NaN or infinite coordinates; remove or fix them"
        )
    size = float(np.max(np.ptp(curve, axis=0))) if len(curve) else 0.0
    if not closed:
        return _as_open_curve(curve, name, size)
    if len(curve) >= 1:
        step = np.linalg.norm(np.roll(curve, -1, axis=0) - curve, axis=1)
        keep = step > _DUPLICATE_RTOL * max(size, np.finfo(float).tiny)
        curve = curve[keep]
    if len(curve) < 3:
        raise InputError(
            f"{name}: a closed curve needs at least 3 distinct points, got {len(curve)} "
            "after removing repeated points"
        )
    if size == 0.0 or curve_length(curve) == 0.0:
        raise InputError(f"{name}: the curve has zero length; all its points coincide")
    if abs(signed_area(curve)) <= 1e-12 * size * size:
        raise InputError(
            f"{name}: the curve encloses zero area (its points are collinear, or it "
            "retraces itself); give a closed curve that bounds a region"
        )
    return curve


def _as_open_curve(curve: np.ndarray, name: str, size: float) -> np.ndarray:
    """The open polyline with consecutive repeated points removed (its first point kept)."""
    if len(curve) >= 1:
        step = np.linalg.norm(np.diff(curve, axis=0), axis=1)
        keep = np.concatenate([[True], step > _DUPLICATE_RTOL * max(size, np.finfo(float).tiny)])
        curve = curve[keep]
    if len(curve) < 2 or size == 0.0:
        raise InputError(
            f"{name}: an open curve needs at least 2 distinct points, got {len(curve)} "
            "after removing repeated points"
        )
    return curve


def edge_vectors(curve: np.ndarray, closed: bool = True) -> np.ndarray:
    """Forward differences ``Δ⁺γ_j = γ_{j+1} − γ_j``, ``shape=[..., n, 2]`` for a closed
    curve, ``shape=[..., n − 1, 2]`` for an open one (no edge back to the first point)."""
    if not closed:
        return np.diff(curve, axis=-2)
    return np.roll(curve, -1, axis=-2) - curve


def curve_length(curve: np.ndarray, closed: bool = True) -> float:
    """Perimeter of a closed polygon, or length of an open polyline."""
    return float(np.sum(np.linalg.norm(edge_vectors(curve, closed), axis=-1)))


def signed_area(curve: np.ndarray) -> float:
    """Shoelace area, positive for counter-clockwise polygons."""
    x, y = curve[:, 0], curve[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def centroid(curve: np.ndarray, closed: bool = True) -> np.ndarray:
    """Centre of the region a closed polygon encloses (either orientation), or of an open
    polyline's arc length (an open stroke encloses nothing), ``shape=[2]``: not the mean of
    its vertices, which bunch where the curve bends."""
    if not closed:
        lengths = np.linalg.norm(np.diff(curve, axis=0), axis=1)
        midpoints = 0.5 * (curve[1:] + curve[:-1])
        return np.sum(midpoints * lengths[:, None], axis=0) / np.sum(lengths)
    x, y = curve[:, 0], curve[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    return np.array([np.sum((x + xn) * cross), np.sum((y + yn) * cross)]) / (3.0 * np.sum(cross))


def orient_counter_clockwise(curve: np.ndarray) -> np.ndarray:
    """Return the curve traversed counter-clockwise (same first vertex)."""
    if signed_area(curve) >= 0:
        return curve
    return np.concatenate([curve[:1], curve[:0:-1]])


def turning_angles(curve: np.ndarray, closed: bool = True) -> np.ndarray:
    """Absolute turning angle at each vertex, radians in ``[0, π]``; an open polyline does
    not turn at its two endpoints (0 there)."""
    if not closed:
        angles = np.zeros(len(curve))
        if len(curve) > 2:
            angles[1:-1] = turning_angles(curve, True)[1:-1]
        return angles
    incoming = curve - np.roll(curve, 1, axis=0)
    outgoing = np.roll(curve, -1, axis=0) - curve
    cross = incoming[:, 0] * outgoing[:, 1] - incoming[:, 1] * outgoing[:, 0]
    dot = np.sum(incoming * outgoing, axis=1)
    return np.abs(np.arctan2(cross, dot))


def find_corners(curve: np.ndarray, corner_angle_degrees: float, closed: bool = True) -> np.ndarray:
    """Indices of the vertices where the polygon turns by more than the given angle (an
    open polyline's endpoints are never corners)."""
    return np.flatnonzero(turning_angles(curve, closed) > np.radians(corner_angle_degrees))


def _cumulative_length(curve: np.ndarray, closed: bool = True) -> np.ndarray:
    """Arc length at each vertex and, closed, at the closing vertex: ``shape=[m + 1]``
    (closed) or ``shape=[m]`` (open)."""
    lengths = np.linalg.norm(edge_vectors(curve, closed), axis=1)
    return np.concatenate([[0.0], np.cumsum(lengths)])


def evaluate_at_arclength(
    curve: np.ndarray, arclength: np.ndarray, closed: bool = True
) -> np.ndarray:
    """Points of the polygon at the given arc lengths: taken modulo the length of a closed
    polygon, clamped to ``[0, length]`` on an open one."""
    knots = _cumulative_length(curve, closed)
    if not closed:
        return np.stack(
            [np.interp(arclength, knots, curve[:, 0]), np.interp(arclength, knots, curve[:, 1])],
            -1,
        )
    closed = np.concatenate([curve, curve[:1]])
    s = np.mod(arclength, knots[-1])
    return np.stack([np.interp(s, knots, closed[:, 0]), np.interp(s, knots, closed[:, 1])], -1)


def tangents_at_arclength(
    curve: np.ndarray, arclength: np.ndarray, closed: bool = True
) -> np.ndarray:
    """Unit tangents of the polygon's segments at the given arc lengths.

    A point exactly on a vertex gets the tangent of the segment that starts there (on an
    open polyline, its last point that of the last segment).
    """
    if not closed:
        knots = _cumulative_length(curve, False)
        segment = np.clip(np.searchsorted(knots, arclength, side="right") - 1, 0, len(curve) - 2)
        direction = curve[segment + 1] - curve[segment]
        return direction / np.linalg.norm(direction, axis=-1, keepdims=True)
    knots = _cumulative_length(curve)
    closed = np.concatenate([curve, curve[:1]])
    s = np.mod(arclength, knots[-1])
    segment = np.clip(np.searchsorted(knots, s, side="right") - 1, 0, len(curve) - 1)
    direction = closed[segment + 1] - closed[segment]
    return direction / np.linalg.norm(direction, axis=-1, keepdims=True)


def _allocate(counts_wanted: np.ndarray, total: int) -> np.ndarray:
    """Integer counts, each at least 1, summing to ``total``, proportional to the input."""
    # Rounded so that ties (equal sides) break the same way whatever the curve's scale or
    # position: resampling must commute with the normalising similarity.
    share = np.round(counts_wanted / counts_wanted.sum() * total, 9)
    counts = np.maximum(np.floor(share).astype(int), 1)
    while counts.sum() > total:
        # Take from the piece that is most over its share and can spare a point.
        spare = np.where(counts > 1, counts - share, -np.inf)
        counts[np.argmax(spare)] -= 1
    while counts.sum() < total:
        counts[np.argmax(share - counts)] += 1
    return counts


def resample_closed(
    curve: np.ndarray, points: int, corner_angle_degrees: float = 35.0
) -> np.ndarray:
    """Resample a closed polygon to ``points`` vertices, uniformly in arc length.

    Corners (vertices turning by more than ``corner_angle_degrees``) each receive a sample,
    so a square stays a square; between corners the spacing is uniform. The first sample is
    the first corner, or the first vertex of a curve without corners. If the curve has more
    corners than half the requested points, corners are not kept (the result would not be
    near-uniform) and plain arc-length sampling is used.

    Args:
        curve: ``shape=[m, 2]``, already validated.
        points: number of output vertices ``n``.
        corner_angle_degrees: turning angle above which a vertex is a corner.

    Returns:
        ``shape=[n, 2]`` float64.
    """
    corners = find_corners(curve, corner_angle_degrees)
    if len(corners) == 0 or len(corners) > points // 2:
        knots = _cumulative_length(curve)
        return evaluate_at_arclength(curve, knots[-1] * np.arange(points) / points)
    curve = np.roll(curve, -corners[0], axis=0)
    corners = corners - corners[0]
    knots = _cumulative_length(curve)
    total = knots[-1]
    starts = knots[corners]
    piece_lengths = np.diff(np.concatenate([starts, [total]]))
    counts = _allocate(piece_lengths, points)
    arclength = np.concatenate(
        [
            start + length * np.arange(count) / count
            for start, length, count in zip(starts, piece_lengths, counts, strict=True)
        ]
    )
    return evaluate_at_arclength(curve, arclength)


def resample_open(curve: np.ndarray, points: int, corner_angle_degrees: float = 35.0) -> np.ndarray:
    """Resample an open polyline to ``points`` vertices, uniformly in arc length, both
    endpoints kept: the first sample is its first point, the last its last.

    Corners (interior vertices turning by more than ``corner_angle_degrees``) each receive a
    sample, as in :func:`resample_closed`, the ``points − 1`` intervals shared between the
    corner-to-corner pieces in proportion to their lengths; with more corners than half the
    points, plain arc-length sampling.

    Args:
        curve: ``shape=[m, 2]``, already validated (``as_curve(..., closed=False)``).
        points: number of output vertices ``n``.
        corner_angle_degrees: turning angle above which a vertex is a corner.

    Returns:
        ``shape=[n, 2]`` float64.
    """
    knots = _cumulative_length(curve, False)
    total = knots[-1]
    corners = find_corners(curve, corner_angle_degrees, False)
    if len(corners) > points // 2:
        corners = corners[:0]
    breaks = np.concatenate([[0.0], knots[corners], [total]])
    piece_lengths = np.diff(breaks)
    counts = _allocate(piece_lengths, points - 1)
    arclength = np.concatenate(
        [
            *(
                start + length * np.arange(count) / count
                for start, length, count in zip(breaks[:-1], piece_lengths, counts, strict=True)
            ),
            [total],
        ]
    )
    resampled = evaluate_at_arclength(curve, arclength, False)
    # The endpoints themselves, not interpolations of them: the morph's ends are exact.
    resampled[0], resampled[-1] = curve[0], curve[-1]
    return resampled


def resample(
    curve: np.ndarray, points: int, corner_angle_degrees: float = 35.0, closed: bool = True
) -> np.ndarray:
    """:func:`resample_closed` or :func:`resample_open`, as ``closed`` says."""
    if closed:
        return resample_closed(curve, points, corner_angle_degrees)
    return resample_open(curve, points, corner_angle_degrees)


def _hull_vertices(points: np.ndarray) -> np.ndarray:
    from scipy.spatial import ConvexHull, QhullError  # lazily: importing the package stays light

    try:
        return points[ConvexHull(points).vertices]
    except (QhullError, ValueError):
        return _convex_hull(points)


def _convex_hull(points: np.ndarray) -> np.ndarray:
    """Vertices of the convex hull (Andrew's monotone chain)."""
    order = np.lexsort((points[:, 1], points[:, 0]))
    pts = points[order]

    def half(sequence: np.ndarray) -> list[np.ndarray]:
        chain: list[np.ndarray] = []
        for p in sequence:
            while len(chain) >= 2:
                a, b = chain[-2], chain[-1]
                if (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) > 0:
                    break
                chain.pop()
            chain.append(p)
        return chain

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def diameter(points: np.ndarray) -> float:
    """Largest distance between two of the points (rotation invariant, unlike a box).

    The farthest pair are vertices of the convex hull, found by SciPy's Qhull (a few
    hundred times faster than a hull walked point by point in Python, which the result
    figures of a word's every key would wait for); points Qhull cannot take (all on one
    line, or repeated) go through the monotone chain. Either way the same pair of points,
    so the same number to the last bit.
    """
    hull = _hull_vertices(points) if len(points) > 3 else points
    differences = hull[:, None, :] - hull[None, :, :]
    return float(np.sqrt(np.max(np.sum(differences**2, axis=-1))))


def normalising_similarity(*curves: np.ndarray) -> tuple[np.ndarray, float]:
    """One translation and scale that map the union of the curves into ``[0, 1]²``.

    The scale sets the union's diameter to 1 (so it does not depend on how the curves are
    rotated); the translation puts the union's bounding box at the origin.

    Returns:
        ``(offset, scale)`` such that ``normalised = (x - offset) * scale``.
    """
    union = np.concatenate(curves)
    scale = 1.0 / diameter(union)
    offset = union.min(axis=0)
    return offset, scale


def _as_complex(curve: np.ndarray) -> np.ndarray:
    return curve[..., 0] + 1j * curve[..., 1]


def best_cyclic_shift(
    source: np.ndarray, target: np.ndarray, allow_rotation: bool = False
) -> tuple[int, float]:
    """Cyclic shift (and optionally rotation) of ``target`` that best matches ``source``.

    Both curves have the same number of vertices and the same orientation. With both
    centred, the shift ``s`` maximises the correlation ``c_s = Σ_j conj(a_j) b_{j+s}``
    (complex coordinates): its real part without rotation, its modulus with rotation, the
    rotation angle then being ``arg c_s``. All shifts at once by FFT, ``O(n log n)``.

    Returns:
        ``(shift, angle)``: ``target[(j + shift) % n]`` corresponds to ``source[j]`` and
        ``exp(i·angle)·(source − centre)`` best matches the shifted target's shape.
    """
    shifts, angles = cyclic_shift_candidates(source, target, allow_rotation, 1)
    return int(shifts[0]), float(angles[0])


def cyclic_shift_candidates(
    source: np.ndarray, target: np.ndarray, allow_rotation: bool, count: int
) -> tuple[np.ndarray, np.ndarray]:
    """The ``count`` best shifts of :func:`best_cyclic_shift`, best first, and their angles.

    Returns:
        ``(shifts, angles)``, each ``shape=[min(count, n)]``.
    """
    a = _as_complex(source - source.mean(axis=0))
    b = _as_complex(target - target.mean(axis=0))
    correlation = np.fft.ifft(np.conj(np.fft.fft(a)) * np.fft.fft(b))
    score = np.abs(correlation) if allow_rotation else correlation.real
    shifts = np.argsort(-score, kind="stable")[: max(1, count)]
    angles = np.angle(correlation[shifts]) if allow_rotation else np.zeros(len(shifts))
    return shifts, angles


def rotate(points: np.ndarray, angle: float | np.ndarray) -> np.ndarray:
    """Rotate points about the origin; ``angle`` may broadcast over leading axes."""
    c, s = np.cos(angle), np.sin(angle)
    x, y = points[..., 0], points[..., 1]
    return np.stack([c * x - s * y, s * x + c * y], axis=-1)


def _nearest_on_polygon(
    points: np.ndarray, polygon: np.ndarray, chunk: int = 64, closed: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Arc length of, and distance to, the closest polygon point for each of ``points``.

    Rows are processed in chunks so memory stays ``O(chunk · m)``; 64 rows against a
    1024-vertex polygon keep each chunk's temporaries in the CPU's cache, which took half the
    time of 256 rows on the development machine (the same numbers: each row is its own).
    """
    edges = edge_vectors(polygon, closed)
    edge_sq = np.maximum(np.sum(edges**2, axis=1), np.finfo(float).tiny)
    knots = _cumulative_length(polygon, closed)
    starts = polygon[: len(edges)]
    arclength = np.empty(len(points))
    distance = np.empty(len(points))
    for first in range(0, len(points), chunk):
        block = points[first : first + chunk]
        rel = block[:, None, :] - starts[None, :, :]
        t = np.clip(np.sum(rel * edges[None], axis=-1) / edge_sq[None], 0.0, 1.0)
        nearest = starts[None] + t[..., None] * edges[None]
        squared = np.sum((block[:, None, :] - nearest) ** 2, axis=-1)
        edge = np.argmin(squared, axis=1)
        rows = np.arange(len(block))
        arclength[first : first + chunk] = knots[edge] + t[rows, edge] * np.sqrt(edge_sq[edge])
        distance[first : first + chunk] = np.sqrt(squared[rows, edge])
    return arclength, distance


def closest_arclength(points: np.ndarray, polygon: np.ndarray, closed: bool = True) -> np.ndarray:
    """Arc length along ``polygon`` of the closest polygon point to each of ``points``."""
    return _nearest_on_polygon(points, polygon, closed=closed)[0]


def distance_to_polygon(points: np.ndarray, polygon: np.ndarray, closed: bool = True) -> np.ndarray:
    """Distance from each of ``points`` to the polygon (closed or open), ``shape=[n]``."""
    return _nearest_on_polygon(points, polygon, closed=closed)[1]


def arclength_in_order(
    points: np.ndarray, polygon: np.ndarray, corner_angle_degrees: float = 35.0
) -> tuple[np.ndarray, np.ndarray]:
    """Arc-length positions on ``polygon`` for ``points``, in cyclic order, corners kept.

    Each point goes to its closest polygon point; positions that would step backwards are
    held (so the result never folds back on itself), and each corner of the polygon
    captures the point nearest to it along the curve, so corners stay sharp. The points on
    the polygon are ``evaluate_at_arclength(polygon, positions)``.

    Args:
        points: ``shape=[n, 2]``, a closed curve near ``polygon``, same orientation.
        polygon: ``shape=[m, 2]``, the closed polygon to land on.

    Returns:
        ``(positions, at_corner)``: ``shape=[n]`` non-decreasing arc lengths (not reduced
        modulo the length), and a boolean mask of the points placed on a corner.
    """
    knots = _cumulative_length(polygon)
    total = knots[-1]
    s = closest_arclength(points, polygon)
    steps = np.diff(s, append=s[:1] + total)
    # Steps in (−L/2, L/2]; then hold any backward step so the order is kept.
    steps = np.mod(steps + total / 2, total) - total / 2
    positions = s[0] + np.concatenate([[0.0], np.cumsum(steps[:-1])])
    positions = np.minimum(np.maximum.accumulate(positions), s[0] + total)
    at_corner = np.zeros(len(points), dtype=bool)
    captured: dict[int, float] = {}
    for corner in find_corners(polygon, corner_angle_degrees):
        position = knots[corner]
        # Cyclic distance from this corner to every point's position.
        gap = np.abs(np.mod(positions - position + total / 2, total) - total / 2)
        index = int(np.argmin(gap))
        if index not in captured or gap[index] < captured[index]:
            captured[index] = gap[index]
            turns = np.round((positions[index] - position) / total)
            positions[index] = position + turns * total
            at_corner[index] = True
    return positions, at_corner


def arclength_in_order_open(
    points: np.ndarray, polygon: np.ndarray, corner_angle_degrees: float = 35.0
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`arclength_in_order` for an open curve landing on an open polyline.

    The first point goes to the polyline's first point and the last to its last (both
    pinned: the morph ends exactly on the target's endpoints); each other point to its
    closest polyline point, held where it would step backwards, and each interior corner
    captures the nearest point along the curve.

    Returns:
        ``(positions, at_corner)``: non-decreasing arc lengths in ``[0, length]`` and the mask
        of the pinned points (the two endpoints and the corners).
    """
    knots = _cumulative_length(polygon, False)
    total = knots[-1]
    s = closest_arclength(points, polygon, closed=False)
    s[0], s[-1] = 0.0, total
    positions = np.minimum(np.maximum.accumulate(s), total)
    positions[-1] = total
    at_corner = np.zeros(len(points), dtype=bool)
    at_corner[[0, -1]] = True
    captured: dict[int, float] = {}
    for corner in find_corners(polygon, corner_angle_degrees, False):
        position = knots[corner]
        gap = np.abs(positions - position)
        gap[[0, -1]] = np.inf  # the endpoints stay on the polyline's ends
        index = int(np.argmin(gap))
        if index not in captured or gap[index] < captured[index]:
            captured[index] = gap[index]
            positions[index] = position
            at_corner[index] = True
    # A captured point may have moved past its neighbours: they give way, the order kept.
    for index in np.flatnonzero(at_corner):
        positions[:index] = np.minimum(positions[:index], positions[index])
        positions[index + 1 :] = np.maximum(positions[index + 1 :], positions[index])
    return positions, at_corner


def subdivide_to(polygon: np.ndarray, size: int, closed: bool = True) -> np.ndarray:
    """The same polygon with ``size`` vertices: extra vertices inserted along its edges.

    Geometrically nothing changes (every new vertex lies on an old edge), so a point on
    the result is a point on the input. Used to give every target the same array size,
    so that a new target does not make JAX compile again. An open polyline keeps its first
    and last points.
    """
    if not closed:
        return _subdivide_open(polygon, size)
    m = len(polygon)
    if size < m:
        raise ValueError(f"cannot subdivide {m} vertices down to {size}")
    lengths = np.linalg.norm(edge_vectors(polygon), axis=1)
    pieces = _allocate(lengths, size) if size > m else np.ones(m, dtype=int)
    starts = polygon
    edges = edge_vectors(polygon)
    parts = [
        start + edge * (np.arange(count) / count)[:, None]
        for start, edge, count in zip(starts, edges, pieces, strict=True)
    ]
    return np.concatenate(parts)


def _subdivide_open(polygon: np.ndarray, size: int) -> np.ndarray:
    """:func:`subdivide_to` for an open polyline: ``size − 1`` points along its edges, then
    its last point."""
    m = len(polygon)
    if size < m:
        raise ValueError(f"cannot subdivide {m} vertices down to {size}")
    edges = edge_vectors(polygon, False)
    lengths = np.linalg.norm(edges, axis=1)
    pieces = _allocate(lengths, size - 1) if size > m else np.ones(m - 1, dtype=int)
    parts = [
        start + edge * (np.arange(count) / count)[:, None]
        for start, edge, count in zip(polygon[:-1], edges, pieces, strict=True)
    ]
    return np.concatenate([*parts, polygon[-1:]])


def overlapping_boxes(low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every pair ``(i, j)`` of boxes that overlap (touching counts), each pair once
    (``low``, ``high``: ``[m, 2]``, the boxes' corners).

    Sweep and prune on x: only boxes whose x ranges overlap are compared on y, far fewer than
    the ``m²`` pairs for edges spread along a word or a shape.
    """
    order = np.argsort(low[:, 0], kind="stable")
    upper = np.searchsorted(low[order, 0], high[order, 0], side="right")
    counts = np.maximum(upper - np.arange(len(low)) - 1, 0)
    earlier = np.repeat(np.arange(len(low)), counts)
    before = np.repeat(np.cumsum(counts) - counts, counts)
    later = earlier + 1 + np.arange(int(counts.sum())) - before
    i, j = order[earlier], order[later]
    keep = (low[i, 1] <= high[j, 1]) & (low[j, 1] <= high[i, 1])
    return i[keep], j[keep]


def overlapping_edge_pairs(low: np.ndarray, high: np.ndarray, n: int, closed: bool = True):
    """Pairs ``(i, j)`` of edges whose boxes overlap, of ``m`` closed curves of ``n`` edges
    each (``low``, ``high``: ``[m·n, 2]``, the boxes' corners, curve by curve), within one
    curve and not neighbours along it.

    ``closed=False``: the curves are open, so edge ``n − 1`` of each (from its last point
    back to its first) is no edge and pairs nothing, and its first and last edges are not
    neighbours.

    Sweep and prune along one axis: only edges whose ranges on it overlap are paired, ``O(n)``
    pairs for a curve rather than ``n²``; the curves are moved apart along it so one sweep
    does them all. The axis is the one on which the boxes are smallest against the curves'
    extent (a tall letter's is y: swept on x, its vertical strokes pair with every edge above
    and below them), which gives the same pairs for a fraction of the candidates.
    """
    sizes = (high - low).mean(axis=0)
    spans = np.maximum(high.max(axis=0) - low.min(axis=0), 1e-300)
    if sizes[1] * spans[0] < sizes[0] * spans[1]:
        low, high = low[:, ::-1], high[:, ::-1]
    count = len(low) // n
    spacing = 2.0 * (high[:, 0].max() - low[:, 0].min() + 1.0)
    shift = np.repeat(np.arange(count) * spacing, n)
    shifted_low = np.stack([low[:, 0] + shift, low[:, 1]], axis=1)
    shifted_high = np.stack([high[:, 0] + shift, high[:, 1]], axis=1)
    i, j = overlapping_boxes(shifted_low, shifted_high)
    gap = np.abs(i - j)
    if closed:
        keep = (gap > 1) & (gap != n - 1)  # the shift keeps curves apart; neighbours share a point
    else:
        keep = (gap > 1) & (i % n != n - 1) & (j % n != n - 1)
    return i[keep], j[keep]


def segment_crossings(curve: np.ndarray, closed: bool = True) -> int:
    """Number of pairs of non-adjacent edges of a polygon (closed, or an open polyline)
    that cross.

    Only edge pairs whose boxes overlap are tested (:func:`overlapping_edge_pairs`).
    Touching without crossing does not count.
    """
    a = curve
    b = np.roll(curve, -1, axis=0)
    i, j = overlapping_edge_pairs(np.minimum(a, b), np.maximum(a, b), len(curve), closed)

    def orientation(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
        return (q[:, 0] - p[:, 0]) * (r[:, 1] - p[:, 1]) - (q[:, 1] - p[:, 1]) * (r[:, 0] - p[:, 0])

    d1 = orientation(a[i], b[i], a[j])
    d2 = orientation(a[i], b[i], b[j])
    d3 = orientation(a[j], b[j], a[i])
    d4 = orientation(a[j], b[j], b[i])
    return int(np.sum((d1 * d2 < 0) & (d3 * d4 < 0)))


def turning_concentration(curve: np.ndarray, corners: int) -> float:
    """Share of a curve's total turning carried by its ``corners`` sharpest vertices.

    Near 1 for a polygon with that many corners and straight sides; lower when the turning
    is spread along the curve (rounded corners, bent sides).
    """
    turning = turning_angles(curve)
    return float(np.sort(turning)[::-1][:corners].sum() / turning.sum())


def min_edge_ratio(curve: np.ndarray, closed: bool = True) -> float:
    """Shortest edge over mean edge: near 0 means points are bunching up."""
    lengths = np.linalg.norm(edge_vectors(curve, closed), axis=-1)
    return float(lengths.min() / lengths.mean())
