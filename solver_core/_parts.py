# SPDX-License-Identifier: GPL-3.0-or-later
"""Morphs between two *sets* of curves: text and logos, islands with holes, and strokes.

A word in Blender's font is several closed splines: islands (the letters' outlines) and holes
(the counters of A, B, O, P, 8, e). :func:`morph_parts` finds which curve is an island and
which a hole of which island (even-odd containment, as Blender fills 2D curves), pairs the
parts of the source with those of the target, solves one :func:`solver_core.geodesic` per
pair, lets an unpaired part grow from a point or shrink into one, and reports the figures of
the whole morph in one :class:`MorphResult`.

Open curves (strokes, ``source_closed``/``target_closed``) take part as islands of their
own: they contain nothing and lie in nothing (an open stroke is not filled), may cross other
curves, and pair only with open curves (docs/method.md, "Open curves").

Everything here but :func:`morph_parts`' solves is NumPy (and SciPy's assignment solver,
imported when a pairing is made): the module imports no JAX, so ``import solver_core`` stays
cheap for a host application that only reads the result type.

The parts solve side by side on threads, each its own program (one program for the parts of
one size, ``vmap`` over them, costs more per part in the self-avoiding stages than a part
alone: docs/method.md, "Several parts"). Each part's geodesic is its own, so after the solves
the parts are kept clear of each other between the keys by a dodge, not by the energy: a
paired hole is made smaller where it pokes out of its island (:func:`held_inside`), a solved
island is made smaller or steps aside where it crosses another part (:func:`kept_clear`), and
a part that grows or shrinks waits smaller or steps aside (:func:`hole_path`,
:func:`kept_apart`). Crossings a dodge could not undo are counted
(:attr:`MorphResult.crossings`, ``blend_crossings``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from . import _curves, _embedded
from ._curves import centroid
from ._errors import InputError
from ._options import SolverOptions
from ._result import GeodesicResult, Progress, Status

# A part that grows or shrinks is never baked at zero size (a curve of zero area fills
# nothing and its shape key would be degenerate): its smallest copy is this fraction of it.
TINY_SCALE = 1e-3
# Points per part: how many halvings of ``points`` are allowed (a word then compiles the
# solver for at most this many sizes plus one), and the fewest points a halving may give.
POINT_HALVINGS = 2
MIN_PART_POINTS = 32

# Leaving a part unpaired costs this times its size squared in the pairing: a pair of parts
# farther apart than about 2.8 times their size (sqrt(2 · 4)) grows and shrinks instead.
UNPAIRED_COST = 4.0

# A hole that grows or shrinks in a paired island: the grid its centre may move to is this
# many points a side; the scaled hole's farthest vertex stays within HOLE_FIT of the centre's
# distance to the island's outline (or the hole passes the exact test, at least HOLE_MARGIN
# of its end gap from the outline); the exact test tries scales HOLE_LADDER apart; the
# centre slides to its grid point in HOLE_SLIDE tries.
HOLE_GRID = 32
HOLE_FIT = 0.8
HOLE_MARGIN = 0.25
HOLE_LADDER = 0.9
HOLE_SLIDE = 9
# Rungs of the ladder a hole comes down at a step whose blends cut its island's outline
# before its centre there moves too (0.9^40 ≈ 1.5%: near a point), and as many again after.
HOLE_BLEND_ROUNDS = 40
# A hole still cut between keys at the ladder's foot, or an island grown where another part
# passes, gets a new route (see ``_tracked_centres``): candidate centres per key, samples of
# s per step, the room past which more is no better (of the candidates' box), the weight of
# the centre's travel against room, and how far from its own place (in its radii) an
# island's candidates may lie.
ROUTE_CANDIDATES = 16
ROUTE_SAMPLES = 12
ROUTE_ROOM = 0.05
ROUTE_MOVE = 1.0
ROUTE_REACH = 2.0
# A solved island that sweeps over another part between the keys comes down this many rungs
# of HOLE_LADDER at most (0.9^7 ≈ 0.48: about half its size, where a hole may go down to a
# point) before its centre takes a new route.
CLEAR_ROUNDS = 7

# A vertex closer than this (relative to the curve's size) to another curve's outline is on
# it: it cannot tell inside from outside.
_TOUCH_RTOL = 1e-9

KINDS = ("island", "hole")
HOWS = ("geodesic", "grow", "shrink")
# Worst first: the status of a morph is the worst of its parts'.
_SEVERITY = {
    Status.CONVERGED: 0,
    Status.ITERATION_LIMIT: 1,
    Status.CANCELLED: 2,
    Status.FAILED: 3,
}

ProgressCallback = Callable[[Progress], object]


@dataclass(frozen=True)
class PartPair:
    """One output spline of a morph: which input curves it joins and how.

    Attributes:
        source: index of the source curve (input order), or ``None`` for a part that grows.
        target: index of the target curve, or ``None`` for a part that shrinks.
        kind: ``"island"`` or ``"hole"``.
        island: index into :attr:`MorphResult.pairs` of the island this part belongs to (its
            own index for an island).
        how: ``"geodesic"`` (both ends exist: a solve), ``"grow"`` (target only) or
            ``"shrink"`` (source only).
        closed: the part's curves are closed; ``False`` for an open stroke (always an
            island of its own).
    """

    source: int | None
    target: int | None
    kind: str
    island: int
    how: str
    closed: bool = True


@dataclass(frozen=True)
class MorphResult:
    """A morph of several parts: one path per output spline and the figures of the whole.

    The fields the add-on reads from a :class:`GeodesicResult` mean the same here, so both
    can be handled alike.

    Attributes:
        paths: one ``shape=[N, n_k, 2]`` float64 array per pair, in :attr:`pairs` order, in
            the caller's coordinates; every closed curve counter-clockwise (as
            ``geodesic``'s), every open one from its first point to its last.
        pairs: the :class:`PartPair` of each path: islands, each followed by its holes.
        parts: the :class:`GeodesicResult` of each pair solved as a geodesic, ``None`` for a
            part that grows or shrinks (or that a cancel left unsolved).
        energy: sum of the solved parts' energies (each in its own normalised units).
        length: ``sqrt(Σ length_k²)``: the length of the product of constant-speed geodesics
            (a path in the product of the parts' shape spaces); growing and shrinking parts
            add nothing.
        iterations: optimiser iterations, all parts together.
        converged: every solved part converged.
        status: the worst of the solved parts' (``failed`` > ``cancelled`` >
            ``iteration_limit`` > ``converged``).
        cancelled: the progress callback asked to stop; the parts after the one it stopped
            were not solved (their paths are straight blends of their resampled ends).
        message: a sentence on the parts and how their solves ended.
        seconds: wall time of the whole job.
        crossings: ``shape=[N]``, per step: self-crossing edge pairs of every part plus edge
            pairs of *different* parts that cross (:func:`morph_crossings`).
        holes_outside: ``shape=[N]``, per step: holes whose first vertex lies outside their
            island's curve (a hole that crosses its island shows in ``crossings`` too).
        min_edge_ratio: smallest edge over mean edge, over every curve of every part.
        options: the options of the job (``points`` the count of the longest part).
        blend_crossings: ``shape=[N − 1]``, per step between neighbouring keys, the edge pairs
            that cross in a blend Blender plays between them, for some ``s``: each part's own
            (as :attr:`GeodesicResult.blend_crossings`) and those of two different parts
            (:func:`._embedded.crossings_between`). All 0 means no part crosses itself or
            another at any frame.
    """

    paths: tuple[np.ndarray, ...]
    pairs: tuple[PartPair, ...]
    parts: tuple[GeodesicResult | None, ...]
    energy: float
    length: float
    iterations: int
    converged: bool
    status: Status
    cancelled: bool
    message: str
    seconds: float
    crossings: np.ndarray
    holes_outside: np.ndarray
    min_edge_ratio: float
    options: SolverOptions
    blend_crossings: np.ndarray

    @property
    def path(self) -> np.ndarray:
        """The one path of a single-part morph (code written for :class:`GeodesicResult`).

        Raises:
            ValueError: the morph has several parts.
        """
        if len(self.paths) != 1:
            count = len(self.paths)
            raise ValueError(f"a morph of {count} parts has {count} paths: use .paths")
        return self.paths[0]

    @property
    def self_intersections(self) -> tuple[int, ...]:
        """Indices of the steps where some part crosses itself or another part."""
        return tuple(int(i) for i in np.flatnonzero(self.crossings))

    @functools.cached_property
    def size_ratios(self) -> tuple[float | None, float]:
        """How much the whole shape's in-betweens swell: ``(area_ratio, diameter_ratio)``,
        the largest filled area (islands less their holes) and the largest diameter of all
        parts together, each over the larger of the two ends' (:func:`._quality.shape_size_ratios`;
        ``None`` for the area when every part is an open stroke)."""
        from ._quality import shape_size_ratios  # JAX-free import of this module kept

        return shape_size_ratios(
            self.paths,
            [pair.kind == "hole" for pair in self.pairs],
            [pair.closed for pair in self.pairs],
        )

    def to_dict(self, include_path: bool = False) -> dict:
        """A JSON-ready summary, with the pairs and each solved part's summary (the paths
        themselves only if asked)."""
        summary = {
            "energy": self.energy,
            "length": self.length,
            "iterations": self.iterations,
            "converged": self.converged,
            "status": str(self.status),
            "cancelled": self.cancelled,
            "message": self.message,
            "seconds": self.seconds,
            "self_intersections": list(self.self_intersections),
            "crossings": self.crossings.tolist(),
            "holes_outside": self.holes_outside.tolist(),
            "blend_crossings": np.asarray(self.blend_crossings).tolist(),
            "min_edge_ratio": self.min_edge_ratio,
            "size_ratios": list(self.size_ratios) if len(self.paths[0]) > 2 else None,
            "options": dataclasses.asdict(self.options),
            "pairs": [dataclasses.asdict(pair) for pair in self.pairs],
            "parts": [
                None if part is None else part.to_dict(include_path=False) for part in self.parts
            ],
        }
        if include_path:
            summary["paths"] = [path.tolist() for path in self.paths]
        return summary


# ---------------------------------------------------------------------------------------
# Geometry of sets of curves


def points_inside(points: np.ndarray, polygon: np.ndarray, chunk: int = 256) -> np.ndarray:
    """Even-odd test of each point against a closed polygon, ``shape=[p]`` bool.

    A horizontal ray to the right of each point crosses the polygon's edges an odd number of
    times when the point is inside. Points are processed in chunks so memory stays
    ``O(chunk · m)``.
    """
    a, b = polygon, np.roll(polygon, -1, axis=0)
    inside = np.empty(len(points), dtype=bool)
    for first in range(0, len(points), chunk):
        block = points[first : first + chunk]
        y = block[:, 1:2]
        straddles = (a[None, :, 1] > y) != (b[None, :, 1] > y)
        # Where an edge straddles the ray's height it is not horizontal: no division by 0.
        rise = np.where(straddles, b[None, :, 1] - a[None, :, 1], 1.0)
        x_at = a[None, :, 0] + (y - a[None, :, 1]) * (b[None, :, 0] - a[None, :, 0]) / rise
        hits = straddles & (block[:, 0:1] < x_at)
        inside[first : first + chunk] = np.count_nonzero(hits, axis=1) % 2 == 1
    return inside


def crossing_edge_pairs(
    curves: Sequence[np.ndarray], closed: Sequence[bool] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Which curves cross which: one entry per pair of edges of *different* curves that
    cross, ``(first, second)`` the two curves' indices, ``first < second``.

    Only edges whose boxes overlap are tested (:func:`_curves.overlapping_boxes`, all edges
    at once). Touching without
    crossing does not count, as in :func:`_curves.segment_crossings`. ``closed``, per
    curve (all closed by default): an open curve has no edge from its last point back to
    its first.
    """
    if len(curves) < 2:
        empty = np.zeros(0, dtype=int)
        return empty, empty
    closed = [True] * len(curves) if closed is None else list(closed)
    # Each edge by its first point: an open curve's last point starts none.
    starts = [curve if shut else curve[:-1] for curve, shut in zip(curves, closed, strict=True)]
    ends = [
        np.roll(curve, -1, axis=0) if shut else curve[1:]
        for curve, shut in zip(curves, closed, strict=True)
    ]
    a = np.concatenate(starts)
    b = np.concatenate(ends)
    owner = np.repeat(np.arange(len(curves)), [len(start) for start in starts])
    i, j = _curves.overlapping_boxes(np.minimum(a, b), np.maximum(a, b))
    apart = owner[i] != owner[j]
    i, j = i[apart], j[apart]

    def orientation(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
        return (q[:, 0] - p[:, 0]) * (r[:, 1] - p[:, 1]) - (q[:, 1] - p[:, 1]) * (r[:, 0] - p[:, 0])

    crosses = (orientation(a[i], b[i], a[j]) * orientation(a[i], b[i], b[j]) < 0) & (
        orientation(a[j], b[j], a[i]) * orientation(a[j], b[j], b[i]) < 0
    )
    first, second = owner[i[crosses]], owner[j[crosses]]
    return np.minimum(first, second), np.maximum(first, second)


def morph_crossings(
    paths: Sequence[np.ndarray],
    self_crossings: Sequence[np.ndarray | None] | None = None,
    closed: Sequence[bool] | None = None,
) -> np.ndarray:
    """Crossings of a morph at each step, ``shape=[N]`` int.

    Args:
        paths: one ``shape=[N, n_k, 2]`` path per part, all with the same ``N``.
        self_crossings: optionally, per part, its self-crossing counts ``shape=[N]``
            already known (a solved part's :attr:`GeodesicResult.crossings`), or ``None``
            to count them here.
        closed: per part, whether its curves are closed (all, by default).

    Returns:
        Per step, the self-crossing edge pairs of every part's curve plus the edge pairs of
        two different parts' curves that cross.
    """
    steps = len(paths[0])
    known = self_crossings if self_crossings is not None else [None] * len(paths)
    shut = [True] * len(paths) if closed is None else list(closed)
    counts = np.zeros(steps, dtype=int)
    for path, crossings, part_closed in zip(paths, known, shut, strict=True):
        if crossings is None:
            crossings = [_curves.segment_crossings(curve, part_closed) for curve in path]
        counts += np.asarray(crossings, dtype=int)
    for step in range(steps):
        counts[step] += len(crossing_edge_pairs([path[step] for path in paths], shut)[0])
    return counts


def holes_outside(paths: Sequence[np.ndarray], pairs: Sequence[PartPair]) -> np.ndarray:
    """Per step, the holes whose first vertex is outside their island's curve, ``shape=[N]``.

    One vertex is enough: a hole that crosses its island's outline is counted by
    :func:`morph_crossings`; this catches a hole that has drifted out whole.
    """
    counts = np.zeros(len(paths[0]), dtype=int)
    for index, pair in enumerate(pairs):
        if pair.kind != "hole":
            continue
        hole, island = paths[index], paths[pair.island]
        for step in range(len(hole)):
            counts[step] += not points_inside(hole[step, :1], island[step])[0]
    return counts


def _grid(low: np.ndarray, high: np.ndarray, count: int) -> np.ndarray:
    """The centres of a ``count`` × ``count`` grid of cells over the box ``[low, high]``,
    ``shape=[count², 2]``."""
    u = (np.arange(count) + 0.5) / count
    return low + (high - low) * np.stack(np.meshgrid(u, u), axis=-1).reshape(-1, 2)


def interior_point(curve: np.ndarray) -> np.ndarray:
    """A point well inside a closed polygon, ``shape=[2]``: where a part grows from.

    The area centroid when it is inside and not much closer to the outline than the best of
    a 16 × 16 grid of points in the curve's box (so a round or square part grows from its
    centroid); otherwise that best grid point (the centroid of a C or a U lies outside it).
    """
    centre = centroid(curve)
    grid = _grid(curve.min(axis=0), curve.max(axis=0), 16)
    grid = grid[points_inside(grid, curve)]
    if len(grid) == 0:
        return centre
    clearance = _curves.distance_to_polygon(grid, curve)
    best = int(np.argmax(clearance))
    if points_inside(centre[None], curve)[0]:
        if _curves.distance_to_polygon(centre[None], curve)[0] >= 0.5 * clearance[best]:
            return centre
    return grid[best]


# ---------------------------------------------------------------------------------------
# Structure: islands and holes


@dataclass(frozen=True)
class Structure:
    """Islands and holes of one set of curves (even-odd containment).

    Attributes:
        kinds: ``"island"`` or ``"hole"`` per curve, input order.
        islands: per curve, the index of its island (itself for an island).
        depth: per curve, how many of the other curves contain it.
    """

    kinds: tuple[str, ...]
    islands: tuple[int, ...]
    depth: tuple[int, ...]
    closed: tuple[bool, ...] = ()

    def is_closed(self, index: int) -> bool:
        """Whether curve ``index`` is closed (every curve is, when ``closed`` is empty)."""
        return not self.closed or self.closed[index]


def closed_flags(flags: object, count: int, name: str, default: bool = True) -> list[bool]:
    """Per curve, whether it is closed: ``flags`` checked (one bool per curve), or
    ``default`` for every curve when ``flags`` is ``None``.

    Raises:
        InputError: not a sequence of ``count`` bools.
    """
    if flags is None:
        return [default] * count
    try:
        values = list(flags)  # type: ignore[call-overload]
    except TypeError:
        raise InputError(f"{name}_closed: expected one True or False per curve") from None
    if len(values) != count or not all(isinstance(v, bool | np.bool_) for v in values):
        raise InputError(
            f"{name}_closed: expected {count} values of True or False (one per {name} curve), "
            f"got {values!r}"
        )
    return [bool(v) for v in values]


def validated_curves(
    curves: object, name: str, closed: Sequence[bool] | None = None
) -> list[np.ndarray]:
    """Each curve checked by :func:`_curves.as_curve` and, closed, made counter-clockwise
    (an open one keeps its direction). ``closed``: per curve (all closed by default).

    Raises:
        InputError: not a sequence of curves, no curve, or a bad curve (named by index).
    """
    if isinstance(curves, np.ndarray) and curves.ndim == 2:
        raise InputError(
            f"{name} curves: got one array of shape {curves.shape}; pass a sequence of curves "
            "(for one curve, [curve])"
        )
    try:
        items = list(curves)  # type: ignore[call-overload]
    except TypeError:
        raise InputError(f"{name} curves: expected a sequence of (m, 2) arrays") from None
    if not items:
        raise InputError(f"{name} curves: no curve given; a morph needs at least one each side")
    shut = closed_flags(closed, len(items), name)
    checked = []
    for index, (curve, is_closed) in enumerate(zip(items, shut, strict=True)):
        kind = "curve" if is_closed else "open curve"
        valid = _curves.as_curve(curve, f"{name} {kind} {index}", is_closed)
        checked.append(_curves.orient_counter_clockwise(valid) if is_closed else valid)
    return checked


def find_structure(
    curves: Sequence[np.ndarray], name: str = "curves", closed: Sequence[bool] | None = None
) -> Structure:
    """Islands and holes by containment, as Blender fills a 2D curve (even-odd).

    A curve inside an odd number of the others is a hole of the innermost curve containing
    it (an island); inside an even number (0, or inside a hole) it is an island.

    An open curve (``closed``, per curve; all closed by default) is an island of its own:
    it bounds nothing, so it contains no curve and lies in none, and it may cross others.

    Args:
        curves: validated curves (:func:`validated_curves`), ``shape=[m_i, 2]`` each.
        name: ``"source"`` or ``"target"``, for error messages.
        closed: per curve, whether it is closed.

    Raises:
        InputError: two closed curves cross each other, or coincide, naming their indices.
    """
    shut = closed_flags(closed, len(curves), name)
    outlines = [index for index, is_closed in enumerate(shut) if is_closed]
    if len(outlines) < len(curves):
        inner = find_structure([curves[i] for i in outlines], name) if outlines else None
        return _with_strokes(inner, outlines, shut)
    first, second = crossing_edge_pairs(curves)
    if len(first):
        pairs = sorted({(int(i), int(j)) for i, j in zip(first, second, strict=True)})
        listed = ", ".join(f"{i} and {j}" for i, j in pairs)
        raise InputError(
            f"{name} curves {listed} cross each other; the parts of a morph must be disjoint "
            "outlines (islands and holes), so separate or join the overlapping curves"
        )
    count = len(curves)
    low = np.array([curve.min(axis=0) for curve in curves])
    high = np.array([curve.max(axis=0) for curve in curves])
    areas = np.array([abs(_curves.signed_area(curve)) for curve in curves])
    inside = np.zeros((count, count), dtype=bool)  # inside[a, b]: curve a lies in curve b
    for a in range(count):
        for b in range(count):
            if a == b or np.any(low[a] < low[b]) or np.any(high[a] > high[b]):
                continue
            # Without crossings every vertex off the other outline agrees; those on it (a
            # curve that touches another) say nothing.
            size = max(float(np.max(high[b] - low[b])), np.finfo(float).tiny)
            off = _curves.distance_to_polygon(curves[a], curves[b]) > _TOUCH_RTOL * size
            if not np.any(off):
                raise InputError(
                    f"{name} curves {min(a, b)} and {max(a, b)} coincide (every point of one "
                    "lies on the other); remove the duplicate"
                )
            inside[a, b] = np.mean(points_inside(curves[a][off], curves[b])) > 0.5
    for a, b in zip(*np.nonzero(inside), strict=True):
        if inside[b, a] or areas[a] >= areas[b]:
            raise InputError(
                f"{name} curves {min(a, b)} and {max(a, b)} overlap (they coincide or touch "
                "along their outlines); remove the duplicate or separate them"
            )
    depth = inside.sum(axis=1)
    kinds, islands = [], []
    for a in range(count):
        if depth[a] % 2 == 0:
            kinds.append("island")
            islands.append(a)
        else:
            containers = np.flatnonzero(inside[a])
            # The innermost container is the one the most curves contain.
            islands.append(int(containers[np.argmax(depth[containers])]))
            kinds.append("hole")
    return Structure(tuple(kinds), tuple(islands), tuple(int(d) for d in depth))


def _with_strokes(outlines: Structure | None, indices: Sequence[int], closed) -> Structure:
    """The structure of all curves from that of the closed ones (``outlines``, of the
    curves ``indices``): every open curve an island of depth 0, indices mapped back."""
    kinds, islands, depth = ["island"] * len(closed), list(range(len(closed))), [0] * len(closed)
    if outlines is not None:
        for local, index in enumerate(indices):
            kinds[index] = outlines.kinds[local]
            islands[index] = indices[outlines.islands[local]]
            depth[index] = outlines.depth[local]
    return Structure(tuple(kinds), tuple(islands), tuple(depth), tuple(closed))


# ---------------------------------------------------------------------------------------
# Pairing


def _features(
    curves: Sequence[np.ndarray], members: Sequence[int], frame: np.ndarray, closed: bool = True
):
    """Centroid and size (sqrt area; an open curve's diameter) of the member curves in the
    frame that maps the box ``frame = [low, high]`` to the unit square,
    ``shape=[len(members), 3]``."""
    low, high = frame
    extent = np.maximum(high - low, np.finfo(float).tiny)
    rows = []
    for index in members:
        curve = curves[index]
        position = (centroid(curve, closed) - low) / extent
        if closed:
            size = math.sqrt(abs(_curves.signed_area(curve)) / (extent[0] * extent[1]))
        else:
            size = _curves.diameter(curve) / math.sqrt(extent[0] * extent[1])
        rows.append([*position, size])
    return np.array(rows).reshape(-1, 3)


def _box(curves: Sequence[np.ndarray]) -> np.ndarray:
    union = np.concatenate(curves)
    return np.stack([union.min(axis=0), union.max(axis=0)])


def _assign(source_features: np.ndarray, target_features: np.ndarray) -> list[tuple]:
    """Pairs of row indices minimising the summed squared feature distance, each pair's
    cost capped at leaving both unpaired (``UNPAIRED_COST`` times each one's size squared:
    a pair with a part of no size at its own place, which shrinks to a point or grows from
    one); a pair whose distance is above its cap is split. The rows left over come back
    paired with ``None``.

    So a part does not travel to a partner more than about ``sqrt(2 · UNPAIRED_COST)``
    times its size away (the dot of an i in "Hi" → "iH" would pass through the H): it
    shrinks where it was and its partner grows where it will be. The rows a larger side
    has over leave as before: which of them pair is decided by distance alone.
    """
    from scipy.optimize import linear_sum_assignment

    pairs: list[tuple] = []
    if len(source_features) and len(target_features):
        differences = source_features[:, None, :] - target_features[None, :, :]
        distance = np.sum(differences**2, axis=-1)
        apart = UNPAIRED_COST * (
            source_features[:, None, 2] ** 2 + target_features[None, :, 2] ** 2
        )
        rows, columns = linear_sum_assignment(np.minimum(distance, apart))
        pairs = [
            (int(r), int(c))
            for r, c in zip(rows, columns, strict=True)
            if distance[r, c] <= apart[r, c]
        ]
    paired_s = {r for r, _ in pairs}
    paired_t = {c for _, c in pairs}
    pairs += [(r, None) for r in range(len(source_features)) if r not in paired_s]
    pairs += [(None, c) for c in range(len(target_features)) if c not in paired_t]
    return pairs


def auto_pairing(
    source: Sequence[np.ndarray],
    target: Sequence[np.ndarray],
    source_structure: Structure,
    target_structure: Structure,
) -> list[tuple[int | None, int | None]]:
    """The automatic pairing, as ``(source_index | None, target_index | None)``.

    Islands pair with islands: each set's bounding box is mapped to the unit square (so two
    words of different widths line up letter by letter), and the cost of a pair is the
    squared distance between the islands' centroids plus the squared difference of their
    sizes (sqrt area), both in those frames; :func:`scipy.optimize.linear_sum_assignment`
    minimises the total (rectangular: the extra islands of the larger set are left
    unpaired). The holes of two paired islands pair the same way, in the frames of the two
    islands' boxes. Open curves pair among themselves the same way (their size their
    diameter), never with a closed one.
    """
    island_pairs = []
    for closed in (True, False):
        s_islands = [
            i
            for i, kind in enumerate(source_structure.kinds)
            if kind == "island" and source_structure.is_closed(i) == closed
        ]
        t_islands = [
            i
            for i, kind in enumerate(target_structure.kinds)
            if kind == "island" and target_structure.is_closed(i) == closed
        ]
        if not s_islands and not t_islands:
            continue
        island_pairs += [
            (None if r is None else s_islands[r], None if c is None else t_islands[c])
            for r, c in _assign(
                _features(source, s_islands, _box(source), closed),
                _features(target, t_islands, _box(target), closed),
            )
        ]
    result: list[tuple[int | None, int | None]] = []
    for s, t in island_pairs:
        result.append((s, t))
        s_holes = [] if s is None else _holes_of(source_structure, s)
        t_holes = [] if t is None else _holes_of(target_structure, t)
        if s is None or t is None:
            result += [(h, None) for h in s_holes] + [(None, h) for h in t_holes]
            continue
        hole_pairs = _assign(
            _features(source, s_holes, _box([source[s]])),
            _features(target, t_holes, _box([target[t]])),
        )
        result += [
            (None if r2 is None else s_holes[r2], None if c2 is None else t_holes[c2])
            for r2, c2 in hole_pairs
        ]
    return result


def _holes_of(structure: Structure, island: int) -> list[int]:
    return [
        i
        for i, (kind, owner) in enumerate(zip(structure.kinds, structure.islands, strict=True))
        if kind == "hole" and owner == island
    ]


def check_pairing(
    pairing: object, source_structure: Structure, target_structure: Structure
) -> list[tuple[int | None, int | None]]:
    """Validate a pairing given by the caller.

    Raises:
        InputError: naming the bad entry: not a ``(source, target)`` pair, an index out of
            range or used twice, a curve left out, ``(None, None)``, a hole with an island,
            or a hole pair whose islands are not paired together.
    """
    sizes = {"source": len(source_structure.kinds), "target": len(target_structure.kinds)}
    seen: dict[str, dict[int, int]] = {"source": {}, "target": {}}
    entries: list[tuple[int | None, int | None]] = []
    try:
        items = list(pairing)  # type: ignore[call-overload]
    except TypeError:
        raise InputError("pairing: expected a sequence of (source, target) index pairs") from None
    for position, entry in enumerate(items):
        try:
            s, t = entry
        except (TypeError, ValueError):
            raise InputError(
                f"pairing entry {position} ({entry!r}): expected a (source, target) pair"
            ) from None
        checked = []
        for side, index in (("source", s), ("target", t)):
            if index is None:
                checked.append(None)
                continue
            if isinstance(index, bool) or not isinstance(index, (int, np.integer)):
                raise InputError(
                    f"pairing entry {position} ({entry!r}): {side} index {index!r} is not an "
                    "integer or None"
                )
            if not 0 <= index < sizes[side]:
                raise InputError(
                    f"pairing entry {position} ({entry!r}): {side} index {index} is out of "
                    f"range (there are {sizes[side]} {side} curves)"
                )
            if int(index) in seen[side]:
                raise InputError(
                    f"pairing entry {position} ({entry!r}): {side} curve {index} is already "
                    f"in entry {seen[side][int(index)]}"
                )
            seen[side][int(index)] = position
            checked.append(int(index))
        s, t = checked
        if s is None and t is None:
            raise InputError(f"pairing entry {position}: (None, None) pairs nothing")
        if s is not None and t is not None:
            s_open, t_open = not source_structure.is_closed(s), not target_structure.is_closed(t)
            if s_open != t_open:
                raise InputError(
                    f"pairing entry {position} ({entry!r}): source curve {s} is "
                    f"{'open' if s_open else 'closed'} and target curve {t} is "
                    f"{'open' if t_open else 'closed'}; an open curve pairs only with an open "
                    "one (pair each with None to shrink one and grow the other)"
                )
            s_kind, t_kind = source_structure.kinds[s], target_structure.kinds[t]
            if s_kind != t_kind:
                raise InputError(
                    f"pairing entry {position} ({entry!r}): source curve {s} is {_a(s_kind)} "
                    f"and target curve {t} is {_a(t_kind)}; islands pair with islands, holes "
                    "with holes"
                )
        entries.append((s, t))
    for side, structure in (("source", source_structure), ("target", target_structure)):
        missing = [i for i in range(len(structure.kinds)) if i not in seen[side]]
        if missing:
            raise InputError(
                f"pairing: {side} curve(s) {', '.join(map(str, missing))} are in no entry; "
                "every curve needs one (pair it with None to grow or shrink it)"
            )
    partner = {s: t for s, t in entries if s is not None}
    for position, (s, t) in enumerate(entries):
        if s is None or t is None or source_structure.kinds[s] != "hole":
            continue
        s_island, t_island = source_structure.islands[s], target_structure.islands[t]
        if partner[s_island] != t_island:
            raise InputError(
                f"pairing entry {position} ({s}, {t}): source hole {s} lies in source island "
                f"{s_island} and target hole {t} in target island {t_island}, but those "
                "islands are not paired together; a hole pairs only within paired islands"
            )
    return entries


def _a(kind: str) -> str:
    return "an island" if kind == "island" else "a hole"


def ordered_pairs(
    entries: Sequence[tuple[int | None, int | None]],
    source_structure: Structure,
    target_structure: Structure,
) -> tuple[PartPair, ...]:
    """The pairs in output order: islands by source index (grown ones after, by target
    index), each followed by its holes in the same order."""

    def kind_of(s: int | None, t: int | None) -> str:
        return source_structure.kinds[s] if s is not None else target_structure.kinds[t]

    def closed_of(s: int | None, t: int | None) -> bool:
        return source_structure.is_closed(s) if s is not None else target_structure.is_closed(t)

    def key(entry: tuple[int | None, int | None]) -> tuple[int, int]:
        s, t = entry
        return (0, s) if s is not None else (1, t)  # type: ignore[return-value]

    def island_entry(entry) -> tuple[int | None, int | None]:
        s, t = entry
        if s is not None:
            owner = source_structure.islands[s]
            return next(e for e in entries if e[0] == owner)
        owner = target_structure.islands[t]
        return next(e for e in entries if e[1] == owner)

    islands = sorted((e for e in entries if kind_of(*e) == "island"), key=key)
    holes = [e for e in entries if kind_of(*e) == "hole"]
    pairs: list[PartPair] = []
    for island in islands:
        index = len(pairs)
        pairs.append(PartPair(*island, "island", index, _how(*island), closed_of(*island)))
        for hole in sorted((h for h in holes if island_entry(h) == island), key=key):
            pairs.append(PartPair(*hole, "hole", index, _how(*hole)))
    return tuple(pairs)


def _how(source: int | None, target: int | None) -> str:
    if source is None:
        return "grow"
    return "shrink" if target is None else "geodesic"


# ---------------------------------------------------------------------------------------
# Points per part


def part_points(lengths: Sequence[float], points: int) -> list[int]:
    """Vertex count of each part: ``points`` for the longest outline, others by length.

    A part of perimeter ``L`` wants ``points · L / L_max`` vertices; that is rounded *up* to
    the nearest of ``points``, ``points / 2``, ``points / 4`` (those that are whole numbers
    and at least 32), so a word compiles the solver for at most three sizes.
    """
    sizes = [points]
    for k in range(1, POINT_HALVINGS + 1):
        if points % 2**k == 0 and points // 2**k >= MIN_PART_POINTS:
            sizes.append(points // 2**k)
    longest = max(lengths)
    counts = []
    for length in lengths:
        wanted = points * length / longest
        # A hair of slack so a length exactly half the longest gets exactly half.
        counts.append(min(size for size in sizes if size >= wanted * (1 - 1e-12)))
    return counts


# ---------------------------------------------------------------------------------------
# Paths that grow or shrink


def scale_schedule(steps: int, grow: bool) -> np.ndarray:
    """Scale of a growing (or shrinking) part at each step, ``shape=[N]``: smoothstep-eased
    from ``TINY_SCALE`` to exactly 1 (reversed to shrink), so the part neither pops in nor
    stops abruptly."""
    t = np.linspace(0.0, 1.0, steps)
    eased = t * t * (3.0 - 2.0 * t)
    scale = TINY_SCALE + (1.0 - TINY_SCALE) * eased
    return scale if grow else scale[::-1]


def scaled_path(curve: np.ndarray, centres: np.ndarray, anchor: np.ndarray, grow: bool):
    """The path of a part that grows into ``curve`` (or shrinks from it),
    ``shape=[N, n, 2]``.

    Args:
        curve: ``shape=[n, 2]``, the end that exists.
        centres: ``shape=[N, 2]``, where the part is at each step: curve ``k`` is
            ``centres[k] + s_k (curve − anchor)``.
        anchor: ``shape=[2]``, the point of ``curve`` that sits on the centres.
        grow: the end is the last curve (else the first).
    """
    scale = scale_schedule(len(centres), grow)
    path = centres[:, None, :] + scale[:, None, None] * (curve - anchor)[None]
    # The end that exists is the end itself, not a rounding of it.
    path[-1 if grow else 0] = curve
    return path


def _straight_path(
    source, target, points: int, steps: int, corner_angle: float, closed: bool = True
):
    """A straight blend of the two ends resampled: the stand-in path of a part that a
    cancel left unsolved."""
    start = _curves.resample(source, points, corner_angle, closed)
    end = _curves.resample(target, points, corner_angle, closed)
    if closed:
        shift, _ = _curves.best_cyclic_shift(start, end)
        end = np.roll(end, -shift, axis=0)
    else:
        # The direction whose ends lie nearer the source's, as the solve would match it.
        flipped = end[::-1]
        if np.sum((flipped - start) ** 2) < np.sum((end - start) ** 2):
            end = flipped
    t = np.linspace(0.0, 1.0, steps)[:, None, None]
    return (1.0 - t) * start[None] + t * end[None]


# ---------------------------------------------------------------------------------------
# The morph


def _plan(source_curves, target_curves, pairing, source_closed=None, target_closed=None):
    source = validated_curves(source_curves, "source", source_closed)
    target = validated_curves(target_curves, "target", target_closed)
    source_structure = find_structure(source, "source", source_closed)
    target_structure = find_structure(target, "target", target_closed)
    if pairing is None:
        entries = auto_pairing(source, target, source_structure, target_structure)
    else:
        entries = check_pairing(pairing, source_structure, target_structure)
    return source, target, ordered_pairs(entries, source_structure, target_structure)


def pair_parts(
    source_curves: Sequence[object],
    target_curves: Sequence[object],
    *,
    pairing: Sequence[tuple[int | None, int | None]] | None = None,
    source_closed: Sequence[bool] | None = None,
    target_closed: Sequence[bool] | None = None,
) -> tuple[PartPair, ...]:
    """The parts :func:`morph_parts` would make, in its order, without solving anything
    (NumPy and SciPy only: for showing the pairing before a solve).

    Raises:
        InputError: as :func:`morph_parts`, for the curves and the pairing.
    """
    return _plan(source_curves, target_curves, pairing, source_closed, target_closed)[2]


def morph_parts(
    source_curves: Sequence[object],
    target_curves: Sequence[object],
    *,
    pairing: Sequence[tuple[int | None, int | None]] | None = None,
    progress: ProgressCallback | None = None,
    source_closed: Sequence[bool] | None = None,
    target_closed: Sequence[bool] | None = None,
    workers: int | None = None,
    **geodesic_options: object,
) -> MorphResult:
    """Morph a set of curves (islands with holes, and open strokes) into another.

    1. **Structure**: islands and holes by even-odd containment (:func:`find_structure`).
    2. **Pairing**: islands with islands, holes with holes of paired islands, by position
       and size in each set's normalised frame (:func:`auto_pairing`), or as ``pairing`` says
       (:func:`pair_parts` gives these pairs without solving).
    3. **Points per part**: ``points`` (default 256) for the part with the longest outline
       (the longer of its two ends); every other part by its length, rounded up to
       ``points``, ``points/2`` or ``points/4`` (whole, and at least 32), so that a word
       compiles the solver for a few sizes only (:func:`part_points`).
    4. **Solve**: one :func:`solver_core.geodesic` per pair with both ends, all with the
       same options but ``points``, so every path has ``steps`` curves; ``workers`` of them
       at a time (by default as many as the machine has cores), in input order. Each
       part's solve is the same whatever runs beside it, so the result does not depend on
       ``workers``.
    5. **Grow and shrink**: a part with one end only is scaled about a point by
       :func:`scale_schedule` (``1e-3`` to 1, smoothstep-eased; never 0, and the end that
       exists exactly). An island, and the holes of an island that grows or shrinks,
       scale about the island's :func:`interior_point` (one similarity for the island and
       its holes, so they stay inside it). A hole whose island is paired follows its
       island step by step and is kept strictly inside it at every step (:func:`hole_path`:
       the centre slides deeper into the island where needed, the scale is capped by what
       fits).

    6. **Kept apart**: a paired hole whose solved path pokes out of its island's (or into
       a sibling's) between the keys is made smaller there (:func:`held_inside`); a solved
       island (with its solved holes) whose path crosses another closed part's, at any
       ``s``, is made smaller there or steps aside (:func:`kept_clear`: the smallest first,
       each end exact); an island that grows or shrinks (with its holes) where another
       part sweeps over its place is made smaller there, and moved out of the way where
       that is not enough (:func:`kept_apart`).

    Crossings between parts that no dodge undid are reported in :attr:`MorphResult.crossings`
    and ``blend_crossings`` (each part's own self-avoidance works as in ``geodesic``). A
    single curve each side gives exactly ``geodesic``'s path.

    Args:
        source_curves: closed planar curves, ``shape=[m_i, 2]`` each (last point not
            repeated, either orientation), in one plane's coordinates shared with the
            target's.
        target_curves: likewise.
        pairing: optional ``(source_index | None, target_index | None)`` per output part,
            over the curves' input indices; ``None`` on one side grows or shrinks the other.
        source_closed, target_closed: per curve, ``True`` for a closed curve and ``False``
            for an open stroke; by default every curve is as the ``closed`` option says
            (closed). An open curve is an island of its own, never filled, solved with
            ``closed=False``, and pairs only with an open one.
        progress: called as ``progress(Progress(...))`` during each solve: ``fraction``
            over the whole job (each solved part's share by its points), ``iteration`` the
            job's total, ``energy`` the running part's objective, ``stage`` prefixed
            ``"part k/K: "`` (``K`` the number of solved parts). A true return value stops
            the job at once; the result then has ``cancelled=True``. With several workers
            it is called from their threads, one call at a time.
        workers: how many parts solve at once (threads; the calling thread is one of
            them); ``None`` for the machine's cores, 1 for one after the other.
        **geodesic_options: options of :func:`solver_core.geodesic` (any
            :class:`SolverOptions` field).

    Returns:
        A :class:`MorphResult`.

    Raises:
        InputError: bad curves (fewer than 3 points, non-finite, zero area; an open one
            fewer than 2 distinct points; named by side and index), closed curves that cross
            each other or coincide, a bad ``pairing`` entry (an open curve with a closed one
            among them), or bad options. Nothing is solved.
    """
    started = time.perf_counter()
    options = SolverOptions.create(**geodesic_options)
    source_closed = closed_flags(source_closed, _count(source_curves), "source", options.closed)
    target_closed = closed_flags(target_closed, _count(target_curves), "target", options.closed)
    source, target, pairs = _plan(
        source_curves, target_curves, pairing, source_closed, target_closed
    )
    lengths = [
        max(_curves.curve_length(source[p.source], p.closed) if p.source is not None else 0.0,
            _curves.curve_length(target[p.target], p.closed) if p.target is not None else 0.0)
        for p in pairs
    ]  # fmt: skip
    counts = part_points(lengths, options.points)

    from ._solver import GeodesicSolver, geodesic

    solved = [index for index, pair in enumerate(pairs) if pair.how == "geodesic"]
    total_points = sum(counts[index] for index in solved)

    def settings_of(index: int) -> dict:
        settings = dict(geodesic_options)
        if counts[index] != options.points:
            settings["points"] = counts[index]
        if pairs[index].closed != options.closed:
            settings["closed"] = pairs[index].closed
        return settings

    paths: list[np.ndarray | None] = [None] * len(pairs)
    parts: list[GeodesicResult | None] = [None] * len(pairs)
    threads = _thread_count(workers, len(solved))
    # The job's progress: each solved part's share of the points times its own fraction.
    fractions = dict.fromkeys(solved, 0.0)
    iterations = dict.fromkeys(solved, 0)
    reported = 0.0
    lock = threading.Lock()
    stop = threading.Event()
    sent: set[int] = set()
    queue = list(enumerate(solved, start=1))
    errors: list[BaseException] = []

    def forward(report: Progress, number: int, index: int) -> bool:
        nonlocal reported
        following = number - 1 + threads  # the part that starts when this one ends
        with lock:
            if following < len(solved) and following not in sent:
                # This part's own programs are on their way (its set-up sent them): the
                # loop of the part that follows compiles behind them while it solves.
                sent.add(following)
                after = solved[following]
                GeodesicSolver(SolverOptions.create(**settings_of(after))).compile_ahead(
                    target[pairs[after].target]
                )
            if progress is None or stop.is_set():
                return stop.is_set()
            fractions[index], iterations[index] = report.fraction, report.iteration
            share = sum(counts[i] * fractions[i] for i in solved) / total_points
            # Clamped: a part's own fraction may jump, the job's never goes back.
            reported = min(max(reported, share), 1.0)
            update = Progress(
                sum(iterations.values()),
                report.energy,
                reported,
                f"part {number}/{len(solved)}: {report.stage}",
            )
            if progress(update):
                stop.set()
            return stop.is_set()

    def work() -> None:
        while True:
            with lock:
                if not queue or stop.is_set() or errors:
                    return
                number, index = queue.pop(0)
            pair = pairs[index]
            try:
                # The validated curves: ``geodesic``'s own checks leave them as they are, so
                # one curve each side gives exactly what ``geodesic`` gives for the caller's.
                result = geodesic(
                    source[pair.source],
                    target[pair.target],
                    progress=functools.partial(forward, number=number, index=index),
                    **settings_of(index),
                )
            except BaseException as error:  # the caller hears of it once all have stopped
                with lock:
                    errors.append(error)
                stop.set()
                return
            parts[index], paths[index] = result, result.path
            if result.cancelled:
                stop.set()

    # Daemon threads, as the add-on's own solve thread: quitting a host mid-solve is never
    # held up by them. The calling thread works too.
    helpers = [
        threading.Thread(target=work, name=f"curve-morph-part-{k}", daemon=True)
        for k in range(1, threads)
    ]
    for helper in helpers:
        helper.start()
    work()
    for helper in helpers:
        helper.join()
    if errors:
        raise errors[0]
    unsolved = [n for n, index in enumerate(solved, start=1) if parts[index] is None]
    cancelled = [
        n for n, index in enumerate(solved, start=1)
        if parts[index] is not None and parts[index].cancelled
    ]  # fmt: skip
    cancelled_in = _cancelled_phrase(cancelled, unsolved, len(solved)) if stop.is_set() else None

    for index, pair in enumerate(pairs):
        if paths[index] is None and pair.how == "geodesic":
            paths[index] = _straight_path(
                source[pair.source], target[pair.target], counts[index], options.steps,
                options.corner_angle, pair.closed,
            )  # fmt: skip
    # A paired hole solved on its own may cut its solved island (or a sibling) between two
    # keys: it is made smaller there.
    for index, pair in enumerate(pairs):
        if pair.kind == "hole" and pair.how == "geodesic":
            siblings = [
                paths[other]
                for other, sibling in enumerate(pairs)
                if other != index and sibling.kind == "hole" and sibling.island == pair.island
                and sibling.how == "geodesic"
            ]  # fmt: skip
            paths[index] = held_inside(paths[index], paths[pair.island], siblings)
    # Solved islands, each with its solved holes, clear of the other solved closed parts at
    # every s: the smallest first, and first only where that clears it, so a part changes
    # only where the other part of a crossing cannot step aside instead (parts that grow or
    # shrink keep clear of these below).
    groups = {
        index: [index] + [
            h for h, hole in enumerate(pairs)
            if h != index and hole.kind == "hole" and hole.island == index
            and hole.how == "geodesic"
        ]
        for index, pair in enumerate(pairs)
        if pair.kind == "island" and pair.how == "geodesic" and pair.closed
    }  # fmt: skip
    solid = [paths[i] for i, pair in enumerate(pairs) if pair.how == "geodesic" and pair.closed]
    apart = (
        len(solid) < 2
        or not _embedded.crossings_between(solid, [True] * len(solid), _embedded.TOUCHING).any()
    )
    for only_clear in () if apart else (True, False):
        for index in sorted(groups, key=lambda i: _curves.curve_length(paths[i][0])):
            group = groups[index]
            others = [
                paths[o] for o, other in enumerate(pairs)
                if o not in group and other.how == "geodesic" and other.closed
            ]  # fmt: skip
            kept = kept_clear([paths[m] for m in group], others, only_clear)
            for member, path in zip(group, kept, strict=True):
                paths[member] = path
    # Islands first: a hole that grows or shrinks may follow its island's path.
    anchors: dict[int, np.ndarray] = {}
    for index in sorted(range(len(pairs)), key=lambda i: pairs[i].kind != "island"):
        pair = pairs[index]
        if pair.how == "geodesic":
            continue
        grow = pair.how == "grow"
        end = target[pair.target] if grow else source[pair.source]
        curve = _curves.resample(end, counts[index], options.corner_angle, pair.closed)
        island = pairs[pair.island]
        if pair.kind == "island" or island.how != "geodesic":
            # One similarity for an island and its holes: they stay inside it. An open
            # stroke grows from the centre of its arc length.
            if pair.kind == "island":
                anchors[index] = interior_point(curve) if pair.closed else centroid(curve, False)
            anchor = anchors[pair.island]
            centres = np.repeat(anchor[None], options.steps, axis=0)
        else:
            siblings = [
                paths[other]
                for other, sibling in enumerate(pairs)
                if other != index
                and sibling.kind == "hole"
                and sibling.island == pair.island
                and paths[other] is not None
            ]
            paths[index] = hole_path(curve, paths[pair.island], grow, siblings)
            continue
        paths[index] = scaled_path(curve, centres, anchor, grow)

    for index, pair in enumerate(pairs):
        if pair.kind == "island" and pair.how != "geodesic":
            group = [index] + [
                h for h, hole in enumerate(pairs) if hole.island == index and h != index
            ]
            others = [other for other in range(len(pairs)) if other not in group]
            kept = kept_apart(
                [paths[m] for m in group], [pairs[m].closed for m in group], anchors[index],
                pair.how == "grow", [paths[o] for o in others], [pairs[o].closed for o in others],
            )  # fmt: skip
            for member, path in zip(group, kept, strict=True):
                paths[member] = path

    finished = tuple(paths)  # type: ignore[arg-type]
    return _summary(finished, pairs, tuple(parts), options, started, cancelled_in, len(solved))


def _thread_count(workers: int | None, solved: int) -> int:
    """How many parts solve at once: ``workers`` (by default the machine's cores), at most
    one per part to solve, at least 1."""
    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InputError(f"workers must be a whole number >= 1, got {workers!r}")
    return max(1, min(workers, solved))


def _cancelled_phrase(cancelled: list[int], unsolved: list[int], count: int) -> str:
    """Where a cancelled job stopped: "part 1/2, the parts after it not solved"."""
    if len(cancelled) == 1:
        phrase = f"part {cancelled[0]}/{count}"
    else:
        phrase = f"parts {', '.join(map(str, cancelled)) or 'none'} (of {count})"
    if unsolved:
        phrase += ", the parts after " + ("them" if len(cancelled) > 1 else "it") + " not solved"
    return phrase


def _count(curves: object) -> int:
    """How many curves a caller's sequence holds (0 where it is no sequence: the checks of
    :func:`validated_curves` then say what is wrong)."""
    try:
        return len(curves)  # type: ignore[arg-type]
    except TypeError:
        return 0


def _carried_once(point: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """``point``, placed relative to curve ``start``'s bounding box, in curve ``end``'s box
    at the same relative place, ``shape=[2]``."""
    low, high = start.min(axis=0), start.max(axis=0)
    relative = (point - low) / np.maximum(high - low, np.finfo(float).tiny)
    low, high = end.min(axis=0), end.max(axis=0)
    return low + relative * (high - low)


def _deep_grid(curve: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The points of a ``HOLE_GRID`` × ``HOLE_GRID`` grid over the curve's box that lie
    inside it, ``shape=[p, 2]``, and their distances to its outline, ``shape=[p]``."""
    grid = _grid(curve.min(axis=0), curve.max(axis=0), HOLE_GRID)
    grid = grid[points_inside(grid, curve)]
    return grid, _curves.distance_to_polygon(grid, curve)


def _fits(hole: np.ndarray, island: np.ndarray, margin: float) -> bool:
    """The hole lies strictly inside the island: every vertex inside and at least
    ``margin`` from its outline, and no edge of one crosses an edge of the other."""
    if not np.all(points_inside(hole, island)):
        return False
    if np.min(_curves.distance_to_polygon(hole, island)) < margin:
        return False
    return len(crossing_edge_pairs([hole, island])[0]) == 0


def _largest_fit(
    offsets: np.ndarray, radius: float, centre: np.ndarray, island: np.ndarray,
    wanted: float, margin: float,
) -> float:  # fmt: skip
    """The largest scale up to ``wanted`` at which ``centre + s · offsets`` fits the island
    (0 when the centre is outside it).

    Two tests, the larger scale wins: the radial one (the farthest vertex within
    ``HOLE_FIT`` of the centre's distance to the outline: a disc that lies inside, whatever
    the island's shape), and the exact one (:func:`_fits`, on a ladder of scales
    ``wanted · HOLE_LADDER^j``), which lets a hole that fills most of its island (the
    counter of an O is wider than 0.8 of its centre's clearance) keep its size up to the
    end instead of shrinking just before it.
    """
    if not points_inside(centre[None], island)[0]:
        return 0.0
    clearance = float(_curves.distance_to_polygon(centre[None], island)[0])
    radial = min(wanted, HOLE_FIT * clearance / max(radius, np.finfo(float).tiny))
    scale = wanted
    while scale > radial:
        if _fits(centre + scale * offsets, island, scale * margin):
            return scale
        scale *= HOLE_LADDER
    return radial


def hole_path(
    curve: np.ndarray,
    island_path: np.ndarray,
    grow: bool,
    siblings: Sequence[np.ndarray] = (),
) -> np.ndarray:
    """The path of a hole that grows into ``curve`` (or shrinks from it) inside a paired
    island whose path is solved, ``shape=[N, n, 2]``.

    Curve ``k`` is ``c_k + s_k (curve − anchor)``, ``anchor`` the curve's
    :func:`interior_point`, so the end that exists is ``curve`` exactly (``c = anchor``,
    ``s = 1``).

    The centre: the anchor, carried by the island's bounding box from the end that exists
    to each step, may leave the island on the way (into the mouth of the U an O comes
    from). So the hole travels instead between two points that move with the island: at the
    far end (where the hole is tiny) the carried anchor if it is deep in the island there,
    else the deep interior point nearest to it (a grid point at least half as far from the
    outline as the deepest), carried likewise to every step; and the carried anchor. The
    centre is their blend, weighted by the smoothstep of the step (:func:`scale_schedule`'s
    easing), so it moves smoothly from one to the other: each step moves it by the island's
    own motion plus a share of the distance between the two points, and never by a jump
    chosen afresh at a step. Where the hole at its scheduled scale does not fit at that
    blend (a narrowing island), the centre slides along the segment towards the nearest
    deep point of that step's island, to the first of ``HOLE_SLIDE`` points where it fits,
    or else to the one where the largest scale fits.

    The scale is the schedule's, capped by what fits (:func:`_largest_fit`, with a margin
    of a quarter of the end hole's gap to its island, scaled with the hole): a hole stays
    smaller for a while where its island is narrow rather than cross it.

    Between the keys: a step whose blends cut the island or a sibling comes down the
    ladder (:func:`_rung_down`); a hole still cut at its foot takes a new route
    (:func:`_retracked`).

    Args:
        curve: ``shape=[n, 2]``, the hole's end that exists, inside the island's curve at
            that end.
        island_path: ``shape=[N, m, 2]``, the island's path.
        grow: the end that exists is the last (else the first).
        siblings: the paths of the island's other holes already made, which the hole's
            blends must not cross either.
    """
    steps = len(island_path)
    end, far = (steps - 1, 0) if grow else (0, steps - 1)
    anchor = interior_point(curve)
    offsets = curve - anchor
    radius = float(np.max(np.linalg.norm(offsets, axis=1)))
    gap = float(np.min(_curves.distance_to_polygon(curve, island_path[end])))
    margin = HOLE_MARGIN * gap
    schedule = scale_schedule(steps, grow)
    carried = np.array([_carried_once(anchor, island_path[end], c) for c in island_path])
    start = _nearest_deep(carried[far], island_path[far])
    started = np.array([_carried_once(start, island_path[far], c) for c in island_path])
    # 0 at the far end, 1 at the end that exists.
    weight = (schedule - schedule[far]) / (schedule[end] - schedule[far])
    centres = started + weight[:, None] * (carried - started)
    scales = schedule.copy()
    for k in range(steps):
        if k == end:
            continue
        island, wanted = island_path[k], float(schedule[k])
        scale = _largest_fit(offsets, radius, centres[k], island, wanted, margin)
        if scale < wanted:
            goal = _nearest_deep(centres[k], island)
            best_centre, best_scale = centres[k], scale
            for t in np.linspace(0.0, 1.0, HOLE_SLIDE)[1:]:
                point = centres[k] + t * (goal - centres[k])
                fit = _largest_fit(offsets, radius, point, island, wanted, margin)
                if fit > best_scale:
                    best_centre, best_scale = point, fit
                if fit >= wanted:
                    break
            centres[k], scale = best_centre, best_scale
        scales[k] = scale
    # Never below the schedule's smallest: a curve of zero size would be a degenerate key.
    scales = np.maximum(scales, TINY_SCALE)

    def made(scales: np.ndarray, centres: np.ndarray = centres) -> np.ndarray:
        path = centres[:, None, :] + scales[:, None, None] * offsets[None]
        path[end] = curve
        return path

    def crossing(path: np.ndarray) -> np.ndarray:
        return _crossings_with([path], [True], [island_path, *siblings])

    path = made(scales)
    # Between the keys too: Blender plays the blend of two neighbouring keys, and a hole
    # that fits its island at both can still cut through the outline (or a sibling hole)
    # between them where the island changes fast. Such a step's hole is made smaller at its
    # keys (never at the end that exists), a rung of the ladder at a time, and once at the
    # ladder's foot its centre there moves to the island's nearest deep point, until no
    # blend crosses.
    for round_ in range(2 * HOLE_BLEND_ROUNDS):
        failing = np.flatnonzero(crossing(path))
        if not len(failing):
            break
        for key in _rung_down(scales, failing, fixed=(end,), monotone_from=end):
            if round_ == HOLE_BLEND_ROUNDS:
                centres[key] = _nearest_deep(centres[key], island_path[key])
        path = made(scales)
    failing = crossing(path)
    if failing.any():
        # At the ladder's foot a hole too small to see can still be cut where its island's
        # outline or a sibling sweeps over the place it shrank to between two keys: a new
        # route for its centre from there (:func:`_retracked`).
        def outlines(k: int) -> list[Outline]:
            return [(island_path[k], True, True), *((h[k], True, False) for h in siblings)]

        def box(k: int) -> tuple[np.ndarray, np.ndarray]:
            return island_path[k].min(axis=0), island_path[k].max(axis=0)

        path, _, _ = _retracked(path, failing, centres, scales, radius, end, made, crossing,
                                outlines, box)  # fmt: skip
    return path


def held_inside(
    path: np.ndarray, island_path: np.ndarray, siblings: Sequence[np.ndarray] = ()
) -> np.ndarray:
    """A paired hole's solved path, ``shape=[N, n, 2]``, kept inside its island's solved
    path and clear of its sibling holes at every ``s`` of every step.

    Each part is solved on its own, so a hole's geodesic can poke out of its island's
    between two keys. Where a blend does, the hole is made smaller at that step's keys
    about each key's :func:`interior_point`, a rung of ``HOLE_LADDER`` at a time for up to
    ``HOLE_BLEND_ROUNDS`` rungs; its two ends are never changed (:func:`_made_smaller`, the
    ladder :func:`kept_clear` climbs down too). The path with the fewest crossing edge pairs,
    its own counted too, is returned (``path`` itself where none crosses).
    """

    def crossing(group: Sequence[np.ndarray]) -> np.ndarray:
        return _crossings_with(group, [True], [island_path, *siblings])

    failing = crossing([path])
    if not failing.any():
        return path
    centres = np.array([interior_point(curve) for curve in path])
    (best,), _, _ = _made_smaller([path], centres, failing, crossing, HOLE_BLEND_ROUNDS)
    return best


def kept_apart(
    members: Sequence[np.ndarray],
    closed: Sequence[bool],
    anchor: np.ndarray,
    grow: bool,
    others: Sequence[np.ndarray],
    others_closed: Sequence[bool],
) -> list[np.ndarray]:
    """The paths of an island that grows (or shrinks) and of its holes, ``members`` as
    :func:`scaled_path` made them (the island first), kept clear of the ``others`` parts'
    paths at every ``s`` of every step where they were not.

    Where a blend of the group between two keys crosses another part (a letter sweeping over
    the place one grows from), the group is made smaller at that step's keys (never at the
    end that exists), a rung of ``HOLE_LADDER`` at a time for up to ``HOLE_BLEND_ROUNDS``
    rungs, its scales kept monotone: it grows once the others have left its place. If some
    blend still crosses at the ladder's foot, its centre takes a new route from there
    (:func:`_retracked`, outside every other part), within ``ROUTE_REACH`` of its
    size from its own place: a dodge, not a journey. Members that cross nothing, or no fewer
    edge pairs after both, are returned as they are.
    """
    steps = len(members[0])
    end = steps - 1 if grow else 0
    curves = [member[end] for member in members]
    radius = float(np.max(np.linalg.norm(curves[0] - anchor, axis=1)))

    def made(scales: np.ndarray, centres: np.ndarray) -> list[np.ndarray]:
        group = []
        for curve in curves:
            path = centres[:, None, :] + scales[:, None, None] * (curve - anchor)[None]
            path[end] = curve
            group.append(path)
        return group

    def crossing(group: Sequence[np.ndarray]) -> np.ndarray:
        return _crossings_with(group, closed, others, others_closed)

    if not len(others):
        return list(members)
    failing = crossing(members)
    if not failing.any():
        return list(members)
    # Candidates near its own place: a dodge, not a journey.
    low, high = anchor - ROUTE_REACH * radius, anchor + ROUTE_REACH * radius

    def outlines(k: int) -> list[Outline]:
        return [(other[k], flag, False) for other, flag in zip(others, others_closed, strict=True)]

    def box(k: int) -> tuple[np.ndarray, np.ndarray]:
        return low, high

    def routed(group, centres, failing):
        return _retracked(group, failing, centres, scales, radius, end, made, crossing,
                          outlines, box)  # fmt: skip

    scales = scale_schedule(steps, grow)
    centres = np.repeat(anchor[None], steps, axis=0)
    group, first_count = members, failing.sum()
    for _ in range(HOLE_BLEND_ROUNDS):
        _rung_down(scales, np.flatnonzero(failing), fixed=(end,), monotone_from=end)
        group = made(scales, centres)
        failing = crossing(group)
        if not failing.any():
            return group
    group, _, failing = routed(group, centres, failing)
    # Fewer crossings than the part grown in place, or the part grown in place.
    return group if failing.sum() < first_count else list(members)


def kept_clear(
    members: Sequence[np.ndarray], others: Sequence[np.ndarray], only_clear: bool = False
) -> list[np.ndarray]:
    """The solved paths of a closed island and of its solved holes, ``members`` (the island
    first), kept clear of the ``others`` closed parts' paths at every ``s`` of every step
    where they were not.

    Each part is solved on its own, so a letter's geodesic can sweep over its neighbour's
    place between the keys. Where a blend of the group crosses another part, the group is
    made smaller at that step's keys, about each key's :func:`interior_point` of the island
    (one similarity per key for the island and its holes), a rung of ``HOLE_LADDER`` at a
    time for up to ``CLEAR_ROUNDS`` rungs (:func:`_made_smaller`); if some blend still
    crosses, the centres of its keys take a new route (:func:`_tracked_centres`, outside
    every other part, within ``ROUTE_REACH`` of the island's size from its own place). The
    two ends are never changed. Of these, the group with the fewest crossing edge
    pairs, its own and its members' with each other counted too, is returned (``members``
    as they are where none crosses, or none has fewer; with ``only_clear``, unless one
    crosses nothing).
    """
    members = list(members)

    def crossing(group: Sequence[np.ndarray]) -> np.ndarray:
        return _crossings_with(group, [True] * len(group), others)

    if not len(others):
        return members
    failing = crossing(members)
    if not failing.any():
        return members
    steps = len(members[0])
    anchors = np.array([interior_point(curve) for curve in members[0]])
    radii = np.linalg.norm(members[0] - anchors[:, None], axis=-1).max(axis=1)
    best, fewest, rungs = _made_smaller(members, anchors, failing, crossing, CLEAR_ROUNDS)
    if not fewest:
        return best

    def outlines(k: int) -> list[Outline]:
        return [(other[k], True, False) for other in others]

    def box(k: int) -> tuple[np.ndarray, np.ndarray]:
        return anchors[k] - ROUTE_REACH * radii[k], anchors[k] + ROUTE_REACH * radii[k]

    # A new route at the largest rung that finds one: a part that passes right through
    # another's place had better step aside at its own size than shrink to let it by.
    for trial in rungs:
        routed = _tracked_centres(anchors, trial * radii, list(range(steps)), outlines, box,
                                  pinned=True)  # fmt: skip
        group = _similar_keys(members, anchors, trial, routed)
        total = _crossing_count(group, crossing(group))
        if total < fewest:
            best, fewest = group, total
        if not total:
            break
    return best if fewest == 0 or not only_clear else members


def _similar_keys(
    members: Sequence[np.ndarray], anchors: np.ndarray, scales: np.ndarray, centres: np.ndarray
) -> list[np.ndarray]:
    """Each member's key ``k`` scaled by ``scales[k]`` about ``anchors[k]`` and moved to
    ``centres[k]`` (one similarity per key for all members: holes stay with their island),
    the two ends exactly as they were."""
    group = []
    for path in members:
        moved = centres[:, None] + scales[:, None, None] * (path - anchors[:, None])
        moved[0], moved[-1] = path[0], path[-1]
        group.append(moved)
    return group


def _crossing_count(group: Sequence[np.ndarray], between: np.ndarray) -> int:
    """Crossing edge pairs of a group of closed paths at every ``s``: ``between`` (with the
    other parts, per step), each member's own and the members' with each other."""
    own = sum(
        int(_embedded.crossing_pairs(path[:-1], path[1:], _embedded.TOUCHING).sum())
        for path in group
    )
    inner = _embedded.crossings_between(list(group), [True] * len(group), _embedded.TOUCHING)
    return int(between.sum()) + own + int(inner.sum())


def _made_smaller(members, anchors, failing, crossing, rounds) -> tuple:
    """The ladder of :func:`held_inside` and :func:`kept_clear`: the group ``members`` made
    smaller about ``anchors`` at the keys of the steps ``crossing(group)`` finds failing
    (``failing``: those of ``members``), a rung of ``HOLE_LADDER`` at a time for up to
    ``rounds`` rungs, its ends never changed, until none crosses. Returns ``(best, fewest,
    rungs)``: the group with the fewest crossing edge pairs (:func:`_crossing_count`;
    ``members`` unless one has fewer), their count, and the scales of every rung tried
    (all ones first)."""
    steps = len(members[0])
    best, fewest = members, _crossing_count(members, failing)
    scales = np.ones(steps)
    rungs = [scales.copy()]
    for _ in range(rounds):
        _rung_down(scales, np.flatnonzero(failing), fixed=(0, steps - 1))
        rungs.append(scales.copy())
        group = _similar_keys(members, anchors, scales, anchors)
        failing = crossing(group)
        total = _crossing_count(group, failing)
        if total < fewest:
            best, fewest = group, total
        if not total:
            break
    return best, fewest, rungs


def _crossings_with(
    paths: Sequence[np.ndarray],
    closed: Sequence[bool],
    others: Sequence[np.ndarray],
    others_closed: Sequence[bool] | None = None,
) -> np.ndarray:
    """Per step, the edge pairs of ``paths`` (one part's curves) and ``others`` (closed
    unless ``others_closed`` says) that cross for some ``s``, ``shape=[N − 1]``
    (:func:`._embedded.crossings_between`, touching within rounding not counted)."""
    flags = [True] * len(others) if others_closed is None else others_closed
    return sum(
        _embedded.crossings_between([path, other], [flag, other_flag], _embedded.TOUCHING)
        for path, flag in zip(paths, closed, strict=True)
        for other, other_flag in zip(others, flags, strict=True)
    )


def _rung_down(
    scales: np.ndarray, failing: Sequence[int], fixed: Sequence[int], monotone_from=None
) -> list[int]:
    """One rung of the ladder, in place: the scale at both keys of each failing step,
    except the ``fixed`` keys, times ``HOLE_LADDER`` (never below ``TINY_SCALE``), so a key
    between two failing steps comes down twice; with ``monotone_from`` (the end that
    exists), no key is then larger than one nearer that end, so a part grows (or shrinks)
    without a pulse. Returns the keys made smaller, in that order."""
    keys = [key for k in failing for key in (k, k + 1) if key not in fixed]
    for key in keys:
        scales[key] = max(HOLE_LADDER * scales[key], TINY_SCALE)
    if monotone_from is not None:
        toward_far = slice(monotone_from, None) if monotone_from == 0 else slice(None, None, -1)
        scales[toward_far] = np.minimum.accumulate(scales[toward_far])
    return keys


Outline = tuple[np.ndarray, bool, bool]
"""An outline a moving part must keep clear of at one key: ``(curve, closed, inside)``, the
part to stay inside it (its island) or outside (anything else)."""


def _retracked(
    path, failing, centres, scales, radius, end, made, crossing, outlines, box
) -> tuple:  # fmt: skip
    """``path`` with its centres from the first failing step on chosen again together
    (:func:`_tracked_centres`), if the exact test (``crossing``) then finds fewer crossing
    edge pairs; else ``path``; with its centres and ``crossing``'s count per step, as
    ``(path, centres, failing)``. ``made(scales, centres)`` makes a path, ``end`` is the
    key that exists (its centre stays)."""
    steps = len(centres)
    order = list(range(end, steps)) if end == 0 else list(range(end, -1, -1))
    nearest = min(min(order.index(k), order.index(k + 1)) for k in np.flatnonzero(failing))
    keys = order[max(nearest - 1, 0) :]
    routed = _tracked_centres(centres, scales * radius, keys, outlines, box)
    tracked = made(scales, routed)
    now = crossing(tracked)
    return (tracked, routed, now) if now.sum() < failing.sum() else (path, centres, failing)


def _signed_room(
    points: np.ndarray, outlines: Sequence[Outline], enough: float = np.inf
) -> np.ndarray:
    """Room of each point, ``shape=[p]``: its distance to the nearest outline, negative
    where it is on the wrong side of a closed one (an open stroke has no sides). A point
    farther than ``enough`` from an outline's bounding box, and outside it, gets its distance
    to the box from that outline instead (a lower bound, itself at least ``enough``)."""
    room = np.full(len(points), np.inf)
    for curve, closed, inside in outlines:
        low, high = curve.min(axis=0), curve.max(axis=0)
        distance = np.linalg.norm(np.maximum(np.maximum(low - points, points - high), 0), axis=1)
        near = distance < enough
        if inside or np.any(near):
            at = slice(None) if inside else near
            exact = _curves.distance_to_polygon(points[at], curve, closed)
            if closed:
                exact[points_inside(points[at], curve) != inside] *= -1
            distance[at] = exact
        room = np.minimum(room, distance)
    return room


def _tracked_centres(
    centres: np.ndarray,
    radii: np.ndarray,
    keys: Sequence[int],
    outlines: Callable[[int], list[Outline]],
    box: Callable[[int], tuple[np.ndarray, np.ndarray]],
    pinned: bool = False,
) -> np.ndarray:
    """``centres`` with those of ``keys[1:]`` (``pinned``: of ``keys[1:-1]``, the last key's
    centre staying too) replaced by the route through candidate
    points that keeps the part's disc (centre, radius) most clear of ``outlines`` (on their
    right sides) at every blend between consecutive keys, ``shape=[N, 2]``.

    The part at a blend of two keys lies inside the blend of their discs (the disc at the
    blended centre with the blended radius: both are the same combination of the keys), so
    a route whose discs keep room at every ``s`` cannot cut an outline; the room is sampled
    at ``ROUTE_SAMPLES`` values of ``s`` (the caller tests the result exactly). The
    candidates at a key: its present centre and up to ``ROUTE_CANDIDATES`` points of a
    grid over ``box(k)`` whose disc fits there; ``keys[0]``'s centre stays. The route is the
    best by dynamic programming over the keys: each step scores its least room (capped at
    ``ROUTE_ROOM`` of the first box's size: more room is no better, and a negative room
    weighs a hundredfold) less ``ROUTE_MOVE`` times the distance the centre moves.
    """

    def candidates(k: int) -> np.ndarray:
        if pinned and k == keys[-1]:
            return centres[k][None]
        grid = _grid(*box(k), HOLE_GRID)
        grid = grid[_signed_room(grid, outlines(k), enough) > radii[k]]
        stride = max(1, -(-len(grid) // ROUTE_CANDIDATES))
        return np.concatenate([centres[k][None], grid[::stride]])

    low, high = box(keys[0])
    size = float(np.max(high - low))
    # Room beyond the cap scores no more: farther outlines need no exact distance.
    enough = ROUTE_ROOM * size + float(np.max(radii[list(keys)]))
    points = [centres[keys[0]][None]] + [candidates(k) for k in keys[1:]]
    value, best_before = np.zeros(1), []
    for i in range(1, len(keys)):
        a, b, before, after = keys[i - 1], keys[i], points[i - 1], points[i]
        room = np.full((len(before), len(after)), np.inf)
        for s in np.linspace(0.0, 1.0, ROUTE_SAMPLES):
            blends = [
                ((1 - s) * p + s * q, closed, inside)
                for (p, closed, inside), (q, _, _) in zip(outlines(a), outlines(b), strict=True)
            ]
            at = ((1 - s) * before[:, None] + s * after[None]).reshape(-1, 2)
            disc = (1 - s) * radii[a] + s * radii[b]
            room = np.minimum(room, _signed_room(at, blends, enough).reshape(room.shape) - disc)
        # Between two samples the room changes by at most how far the outlines, the centre
        # and the radius move over that stretch of s (each moves linearly in s): what the
        # samples see, less that, holds at every s, a stroke sweeping over a point between
        # two samples included.
        motion = max(
            (float(np.max(np.linalg.norm(q - p, axis=1)))
             for (p, _, _), (q, _, _) in zip(outlines(a), outlines(b), strict=True)),
            default=0.0,
        )  # fmt: skip
        travel = np.linalg.norm(before[:, None] - after[None], axis=-1)
        room -= 0.5 / (ROUTE_SAMPLES - 1) * (motion + travel + abs(radii[b] - radii[a]))
        score = np.minimum(room, ROUTE_ROOM * size) + 100.0 * np.minimum(room, 0.0)
        score -= ROUTE_MOVE * travel
        total = value[:, None] + score
        best_before.append(np.argmax(total, axis=0))
        value = total.max(axis=0)
    tracked, pick = centres.copy(), int(np.argmax(value))
    for i in range(len(keys) - 1, 0, -1):
        tracked[keys[i]] = points[i][pick]
        pick = int(best_before[i - 1][pick])
    return tracked


def _nearest_deep(point: np.ndarray, island: np.ndarray) -> np.ndarray:
    """The deep interior point of the island nearest to ``point``, ``shape=[2]``: ``point``
    itself if it is deep, else the nearest grid point inside the island that is; deep is at
    least half as far from the outline as the deepest grid point."""
    grid, clearance = _deep_grid(island)
    if not len(grid):  # a sliver no grid point falls in: its interior point
        return interior_point(island)
    deepest = clearance.max()
    if points_inside(point[None], island)[0]:
        if _curves.distance_to_polygon(point[None], island)[0] >= 0.5 * deepest:
            return point
    deep = grid[clearance >= 0.5 * deepest]
    return deep[np.argmin(np.linalg.norm(deep - point, axis=1))]


def _summary(
    paths: tuple[np.ndarray, ...],
    pairs: tuple[PartPair, ...],
    parts: tuple[GeodesicResult | None, ...],
    options: SolverOptions,
    started: float,
    cancelled_in: str | None,
    solved_count: int,
) -> MorphResult:
    solved = [(i, part) for i, part in enumerate(parts) if part is not None]
    # A solved part's own figures where its path is the one it was solved to (so one part
    # gives exactly geodesic's); measured afresh where it was made smaller or moved since.
    own = [
        part if part is not None and path is part.path else None
        for path, part in zip(paths, parts, strict=True)
    ]
    worst = max((part.status for _, part in solved), key=_SEVERITY.__getitem__,
                default=Status.CONVERGED)  # fmt: skip
    cancelled = cancelled_in is not None
    if cancelled and _SEVERITY[worst] < _SEVERITY[Status.CANCELLED]:
        worst = Status.CANCELLED
    hows = [pair.how for pair in pairs]
    counts = [
        f"{hows.count(how)} {word}"
        for how, word in (("geodesic", "paired"), ("grow", "grown"), ("shrink", "shrunk"))
        if hows.count(how)
    ]
    message = f"{len(pairs)} part{'s' if len(pairs) != 1 else ''}: {', '.join(counts)}"
    numbers = {index: n for n, (index, _) in enumerate(solved, start=1)}
    if not solved_count:
        message += "; nothing to solve"
    elif cancelled:
        message += f"; cancelled in {cancelled_in}"
    elif worst is Status.CONVERGED:
        message += "; all converged"
    else:
        index, part = max(solved, key=lambda item: _SEVERITY[item[1].status])
        bad = sum(part.status is not Status.CONVERGED for _, part in solved)
        message += (
            f"; {bad} of {solved_count} solved parts did not converge, the worst part "
            f"{numbers[index]}/{solved_count}: {part.message}"
        )
    return MorphResult(
        paths=paths,
        pairs=pairs,
        parts=parts,
        energy=float(sum(part.energy for _, part in solved)),
        length=float(math.sqrt(sum(part.length**2 for _, part in solved))),
        iterations=int(sum(part.iterations for _, part in solved)),
        converged=not cancelled and all(part.converged for _, part in solved),
        status=worst,
        cancelled=cancelled,
        message=message,
        seconds=time.perf_counter() - started,
        crossings=morph_crossings(
            paths,
            [None if part is None else part.crossings for part in own],
            [pair.closed for pair in pairs],
        ),
        holes_outside=holes_outside(paths, pairs),
        min_edge_ratio=min(
            min(_curves.min_edge_ratio(curve, pair.closed) for curve in path)
            if part is None
            else part.min_edge_ratio
            for path, part, pair in zip(paths, own, pairs, strict=True)
        ),
        options=options,
        blend_crossings=sum(
            (
                _embedded.crossing_pairs(path[:-1], path[1:], closed=pair.closed)
                if part is None
                else np.asarray(part.blend_crossings)
                for path, part, pair in zip(paths, own, pairs, strict=True)
            ),
            _embedded.crossings_between(
                list(paths), [pair.closed for pair in pairs], _embedded.TOUCHING
            ),
        ),
    )
