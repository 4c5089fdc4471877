# SPDX-License-Identifier: GPL-3.0-or-later
"""A crossing-free starting path between two simple closed curves (or two open strokes).

The linear blend ``(1 − t) A + t B`` crosses itself on many real pairs (S → Z, M → W), and a
self-avoidance barrier can only keep an embedded path embedded, so it needs a start in which
every curve, and every linear blend between consecutive curves (what Blender plays between
shape keys), is simple. When the linear blend itself is simple for every ``t`` (and keeps at
least half the smaller end's area) it is the path. Otherwise the path is built from three
parts:

1. Each end runs by a curve-shortening flow until it is star-shaped about some interior
   point. The flow is Dziuk's semi-implicit scheme (stable for any step, so a step can last
   many squared edge lengths); after every step the points are put back at their original
   fractions of the length (point ``i`` stays near the same place along the curve and points
   never bunch) and the curve is scaled about its centroid back to its starting area (curve
   shortening alone shrinks a letter to a small blob before it is star-shaped). A step is
   halved while the blend from the curve before it to the curve after it fails (below). An
   end that is star-shaped to begin with does not flow.
2. A linear blend between the two flows, taken at the same fraction of each: the first of
   1/8, 1/4, 1/2, 3/4 and all of each flow at which that blend does not fail. When none
   does, the two star-shaped curves are blended in polar coordinates about a moving centre:
   the centre, each point's radius and each point's unwrapped angle blend linearly. Both
   angle sequences increase by less than π per edge and by 2π around the curve, so every
   blend's do too: every curve of this part is star-shaped about its centre, hence simple.
3. B's flow, backwards, from where the middle part left it.

The composite path is sampled at ``steps`` curves evenly by its BV² length
(:func:`_bv2_lengths`); where the blend between two consecutive samples fails, the sampling is
made denser around that gap (and sparser elsewhere), for a few rounds, and then the next
middle part is tried.

A blend fails when it crosses itself, its area drops below half the smaller end's, or an
edge shrinks to (nearly) nothing and turns round (its points then coincide, where no
orientation test tells touching from crossing) for some ``s`` in ``[0, 1]``. All three are
decided for every ``s`` at once, not at sampled ones: each orientation test of two edges, the
area and each edge's squared length is a quadratic in ``s``, and a pair of edges crosses for
some ``s`` exactly when its tests have crossing signs between two of their roots
(:func:`crossing_pairs`).

Promises: :func:`embedded_path` returns ``shape=[steps, n, 2]`` with the first curve
``start`` and the last ``target`` bitwise, deterministically. :func:`embed` also returns how
many consecutive pairs ``Γ_k, Γ_{k+1}`` fail. When none does, which is the case unless
``steps`` is too small for the pair (2 leaves only the linear blend; letter pairs need 3 or
4 curves, a spiral more), every curve and every blend ``(1 − s) Γ_k + s Γ_{k+1}``,
``0 ≤ s ≤ 1``, is simple as :func:`~solver_core._curves.segment_crossings` counts crossings
(edges that only touch, or overlap along one line, do not cross), is counter-clockwise, and
has at least half the smaller end's area. In-between curves stay about the size of the ends
without a promise on the upper side: on letters and random shapes their areas stayed below
1.7× the larger end's and their diameters within 0.4× to 1.15× the ends'.

Cost: a dense ``n × n`` solve per end that flows, then per flow step a product with it and
a few sweeps over the edges; at 256 points and 10 curves the letter pairs took 5 to 65 ms.

Open strokes have :func:`embed_open`: the same three parts with *monotone* (a graph over a
line) in place of star-shaped, each end straightened at constant edge lengths instead of
flowed. :func:`crossings_between` counts the crossings between two curves' blends, for the
figures of a morph of several parts.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from . import _curves

# One flow step lasts this share of the squared length of the curve (64 squared mean edge
# lengths at 256 points): a share of the length, not of the edges, so that the number of steps
# does not grow with the number of points. The scheme is stable for any step, so this sets
# only how closely the flow is followed. Longer steps smooth more at once and gave cheaper
# paths: at 256 points, 10 curves, steps of 1/4096, 1/2048 and 1/1024 gave BV² energies of
# 13 200, 11 300 and 8 900 on S → Z (40 000, 38 400, 28 900 on M → W); 1/512 was no better
# and needed more halvings.
_FLOW_STEP = 1 / 1024
# A step whose blend fails is halved at most this many times in a row.
_MAX_HALVINGS = 10
# Letters take 3 to 7 steps; a curve that is not star-shaped after this many is blended as
# it is, and the failing gaps are reported.
_MAX_FLOW_STEPS = 500
# How far along both ends' flows a linear blend between them is tried, in this order.
_FLOW_FRACTIONS = (0.125, 0.25, 0.5, 0.75, 1.0)
# A linear blend between the flows, and the polar blend, are resolved by this many curves
# when their length is measured and they are sampled.
_LINE_NODES = 9
_BLEND_NODES = 33
# Edge lengths are floored at this share of the curve's mean edge in the BV² lengths: a
# blend that passes close to collapsing an edge would otherwise draw most samples to it.
_EDGE_FLOOR = 0.25
# Rounds of moving samples towards failing gaps before the best sampling is kept.
_RESAMPLING_ROUNDS = 6
# A centre this close to an edge's line (relative to the curve's size) does not count as
# seeing the edge: the polar blend's angles then stay clear of rounding.
_KERNEL_MARGIN = 1e-9
# The kernel search: soft-minimum sharpness (per unit of the curve's size) in stages, Newton
# steps per stage, halvings of a step that does not climb.
_SHARPNESS = (16.0, 128.0, 1024.0)
_NEWTON_STEPS = 3
_BACKTRACKS = 8
# The exact corner is sought among the nearest lines, one per direction bin.
_DIRECTIONS = 24
_NEAREST_LINES = 8
_TRIPLES = np.array(list(itertools.combinations(range(_NEAREST_LINES), 3)))
# A blend whose area drops below this share of the smaller end's fails: the barrier needs
# simple curves, the optimiser curves of about the ends' size (not a dot on the way).
_MIN_AREA_SHARE = 0.5
# A blend fails where an edge shrinks below this share of the ends' mean edge: only an edge
# that turns round through (nearly) zero length, far below any edge a blend of two
# resampled curves otherwise has.
_MIN_EDGE_SHARE = 1e-6
# Orientation values below this many units of rounding count as zero (collinear edges, as on
# a straight stroke, give values of pure rounding noise).
_ROUNDING = 1e-13
# Side values below this share of the coordinates' size times the edges' reach are touching,
# not crossing, in the counts of a result's crossing blends (a crossing that deep is about
# 1e-8 of the curves' size at 256 points: invisible, and far above the solver's guard's
# rounding, which may leave a blend between keys that close to touching).
TOUCHING = 1e-9


@dataclass(frozen=True)
class Embedding:
    """An embedded starting path and how it was made.

    Attributes:
        path: ``shape=[steps, n, 2]``, first and last curves exactly the ends.
        failed_gaps: consecutive pairs of curves whose linear blend crosses itself or has less
            than half the smaller end's area, or collapses an edge, for some ``s`` in
            ``[0, 1]``; 0 is the promise, more only when ``steps`` is too small for the pair.
        flow_steps: how many flow steps each end took to become star-shaped; ``(0, 0)``
            also when the linear blend of the ends is the path (nothing flowed).
        flow_fraction: how far along both flows the path leaves them for a linear blend
            between them (0 for the linear blend of the ends); ``None`` when it takes the
            polar blend.
    """

    path: np.ndarray
    failed_gaps: int
    flow_steps: tuple[int, int]
    flow_fraction: float | None


def embedded_path(start: np.ndarray, target: np.ndarray, steps: int) -> np.ndarray:
    """A starting path of simple curves with simple blends between them, ``[steps, n, 2]``.

    ``start`` and ``target`` are simple, counter-clockwise, ``shape=[n, 2]``, point ``i`` of one
    matched to point ``i`` of the other. :func:`embed` also says whether it succeeded.
    """
    return embed(start, target, steps).path


def embed(start: np.ndarray, target: np.ndarray, steps: int) -> Embedding:
    """:func:`embedded_path`, with the number of gaps it could not keep simple and of size.

    Raises:
        ValueError: the ends are not ``[n, 2]`` of one shape, not simple or not
            counter-clockwise, or ``steps < 2``.
    """
    start, target, linear = _ends_and_linear_path(start, target, steps)
    for name, curve in (("start", start), ("target", target)):
        if _curves.signed_area(curve) <= 0 or _curves.segment_crossings(curve):
            raise ValueError(f"{name} must be a simple counter-clockwise polygon")
    # Every blend between samples of the linear blend is a piece of it: when the whole of it
    # passes, so does every gap.
    floor = _MIN_AREA_SHARE * min(_curves.signed_area(start), _curves.signed_area(target))
    linear_fails = bool(_failing_blends(start[None], target[None], floor)[0])
    best = Embedding(linear, int(linear_fails), (0, 0), 0.0)
    if not linear_fails or steps == 2:
        return best
    flow_a, centre_a = _flow_to_star(start, floor)
    flow_b, centre_b = _flow_to_star(target, floor)
    flow_steps = (len(flow_a) - 1, len(flow_b) - 1)
    failed = int(_failing_blends(linear[:-1], linear[1:], floor).sum())
    best = Embedding(linear, failed, flow_steps, 0.0)
    for fraction, composite in _candidates(flow_a, centre_a, flow_b, centre_b, floor):
        path, failed_gaps = _sample(composite, steps, floor)
        path[0], path[-1] = start, target
        if failed_gaps < best.failed_gaps:
            best = Embedding(path, failed_gaps, flow_steps, fraction)
        if failed_gaps == 0:
            break
    return best


def _ends_and_linear_path(start, target, steps: int):
    """The ends as float64 arrays and their linear blend over ``steps`` curves (its first
    and last exactly the ends), for :func:`embed` and :func:`embed_open`.

    Raises:
        ValueError: the ends are not ``[n, 2]`` of one shape, or ``steps < 2``.
    """
    start = np.asarray(start, dtype=np.float64)
    target = np.asarray(target, dtype=np.float64)
    if start.shape != target.shape or start.ndim != 2 or start.shape[1] != 2:
        raise ValueError(f"the ends must be [n, 2] of one shape, not {start.shape}, {target.shape}")
    if steps < 2:
        raise ValueError(f"a path needs at least its two end curves, not {steps}")
    times = np.linspace(0.0, 1.0, steps)[:, None, None]
    linear = (1 - times) * start + times * target
    linear[0], linear[-1] = start, target
    return start, target, linear


def _candidates(flow_a, centre_a, flow_b, centre_b, floor: float):
    """The composite paths to try, shortest first: linear blends between the ends' flows,
    stopped ever later, where that blend does not fail; the polar blend last (it is simple
    throughout)."""
    # Without a flow, the linear blend between the flows is the one already tried.
    if len(flow_a) > 1 or len(flow_b) > 1:
        for fraction in _FLOW_FRACTIONS:
            a = _along(flow_a, fraction * (len(flow_a) - 1))
            b = _along(flow_b, fraction * (len(flow_b) - 1))
            if not _failing_blends(a[None], b[None], floor)[0]:
                yield fraction, _linear_composite(flow_a, flow_b, fraction)
    yield None, _polar_composite(flow_a, centre_a, flow_b, centre_b)


def _edges(curve: np.ndarray) -> np.ndarray:
    return np.roll(curve, -1, axis=-2) - curve


def _kernel_point(curve: np.ndarray, guess: np.ndarray, stop_when_inside: bool):
    """The point deepest inside every edge's line, and that depth (> 0: star-shaped about it).

    A point strictly on the inner (left) side of every edge's line sees each edge turn by an
    angle in (0, π); a simple counter-clockwise polygon is then star-shaped about it. The
    depth ``min_i n_i · (c − x_i)`` is concave in ``c``: its soft minimum, sharpened in
    stages, is climbed by damped Newton steps, and the maximum is then read off exactly at
    the corners of the arrangement of the nearest lines (where three lines are equally far).
    With ``stop_when_inside`` the search ends at the first point found inside.
    """
    edges = _edges(curve)
    lengths = np.maximum(np.hypot(edges[:, 0], edges[:, 1]), 1e-300)
    nx, ny = -edges[:, 1] / lengths, edges[:, 0] / lengths
    offsets = nx * curve[:, 0] + ny * curve[:, 1]
    size = np.sqrt(_curves.signed_area(curve))
    tolerance = _KERNEL_MARGIN * size
    x, y = float(guess[0]), float(guess[1])
    distances = nx * x + ny * y - offsets
    best, best_depth = np.array([x, y]), float(distances.min())
    if stop_when_inside and best_depth > tolerance:
        return best, best_depth
    for sharpness in _SHARPNESS:
        beta = sharpness / size

        def soft_minimum(distances: np.ndarray, beta: float = beta) -> float:
            low = distances.min()
            return low - np.log(np.sum(np.exp(-beta * (distances - low)))) / beta

        for _ in range(_NEWTON_STEPS):
            distances = nx * x + ny * y - offsets
            value = soft_minimum(distances)
            weights = np.exp(-beta * (distances - distances.min()))
            weights /= weights.sum()
            gx, gy = weights @ nx, weights @ ny
            # The soft minimum's Hessian is −β times this spread of the weighted normals; the
            # ridge keeps the step finite where the nearest lines are parallel (a strip).
            sxx = weights @ (nx * nx) - gx * gx + 1e-6
            sxy = weights @ (nx * ny) - gx * gy
            syy = weights @ (ny * ny) - gy * gy + 1e-6
            det = beta * (sxx * syy - sxy * sxy)
            dx, dy = (syy * gx - sxy * gy) / det, (sxx * gy - sxy * gx) / det
            for _ in range(_BACKTRACKS):
                trial = nx * (x + dx) + ny * (y + dy) - offsets
                if soft_minimum(trial) >= value:
                    break
                dx, dy = dx / 2, dy / 2
            else:
                break
            x, y = x + dx, y + dy
            if trial.min() > best_depth:
                best, best_depth = np.array([x, y]), float(trial.min())
            if stop_when_inside and best_depth > tolerance:
                return best, best_depth
    # The maximum of a minimum of affine functions is where three of them are equal: try the
    # triples of the nearest lines, one line per direction (parallel lines never meet).
    distances = nx * x + ny * y - offsets
    direction = np.floor((np.arctan2(ny, nx) + np.pi) / (2 * np.pi) * _DIRECTIONS).astype(int)
    order = np.lexsort((distances, direction))
    nearest = order[np.concatenate([[True], np.diff(direction[order]) != 0])]
    nearest = nearest[np.argsort(distances[nearest])[:_NEAREST_LINES]]
    triples = nearest[_TRIPLES[np.all(_TRIPLES < len(nearest), axis=1)]]
    if len(triples):
        systems = np.stack([nx[triples], ny[triples], -np.ones(triples.shape)], axis=-1)
        solvable = np.abs(np.linalg.det(systems)) > 1e-9
        corners = np.linalg.solve(systems[solvable], offsets[triples[solvable]][..., None])
        corners = corners[..., :2, 0]
        depths = np.min(np.outer(corners[:, 0], nx) + np.outer(corners[:, 1], ny) - offsets, 1)
        if len(depths) and depths.max() > best_depth:
            best, best_depth = corners[np.argmax(depths)], float(depths.max())
    return best, best_depth


def _flow_operator(fractions: np.ndarray, step: float) -> np.ndarray:
    """The semi-implicit step ``(M + τK)⁻¹ M`` on a curve spaced by ``fractions`` of its length.

    With the points at fixed fractions of the length, the lumped mass ``M`` and stiffness
    ``K`` of Dziuk's scheme are the length (or its inverse) times matrices of the fractions
    alone, and ``τ`` (the time step over the length squared) is fixed: one matrix serves every
    step, a dense product instead of a solve.
    """
    n = len(fractions)
    gaps = np.diff(np.append(fractions, 1.0))  # edge i, from point i to point i + 1
    previous = np.roll(gaps, 1)
    index = np.arange(n)
    system = np.diag((gaps + previous) / 2 + step * (1 / gaps + 1 / previous))
    system[index, (index + 1) % n] -= step / gaps
    system[index, (index - 1) % n] -= step / previous
    return np.linalg.solve(system, np.diag((gaps + previous) / 2))


def _at_fractions(curve: np.ndarray, fractions: np.ndarray) -> np.ndarray:
    """Points of the polygon at ``fractions`` of its length, shifted as a whole along it so
    that the points move the least (the flow's own tangential drift is undone, not added)."""
    lengths = np.hypot(*_edges(curve).T)
    knots = np.concatenate([[0.0], np.cumsum(lengths)])
    total = knots[-1]
    shift = np.mean(knots[:-1] - fractions * total)
    where = np.mod(shift + fractions * total, total)
    closed = np.concatenate([curve, curve[:1]])
    return np.stack(
        [np.interp(where, knots, closed[:, 0]), np.interp(where, knots, closed[:, 1])], 1
    )


def _with_area(curve: np.ndarray, area: float) -> np.ndarray:
    centre = curve.mean(axis=0)
    return centre + (curve - centre) * np.sqrt(area / _curves.signed_area(curve))


def _flow_to_star(curve: np.ndarray, floor: float) -> tuple[list[np.ndarray], np.ndarray]:
    """Snapshots of the flow from ``curve`` to its first star-shaped curve, and a centre.

    The centre is the final curve's centroid when the curve is star-shaped about it (the
    natural pivot for the blend), otherwise the deepest point of its kernel.
    """
    area = _curves.signed_area(curve)
    centre, depth = _kernel_point(curve, curve.mean(axis=0), stop_when_inside=True)
    snapshots = [curve]
    if depth <= _KERNEL_MARGIN * np.sqrt(area):
        lengths = np.hypot(*_edges(curve).T)
        fractions = np.concatenate([[0.0], np.cumsum(lengths)[:-1]]) / lengths.sum()
        operators: dict[int, np.ndarray] = {}
        halvings = 0
        while len(snapshots) <= _MAX_FLOW_STEPS and halvings <= _MAX_HALVINGS:
            if halvings not in operators:
                step = _FLOW_STEP * 0.5**halvings
                operators[halvings] = _flow_operator(fractions, step)
            moved = _at_fractions(operators[halvings] @ snapshots[-1], fractions)
            usable = bool(_curves.signed_area(moved) > 0)  # False for NaN too
            if usable:
                moved = _with_area(moved, area)
                # The sampling takes curves between the snapshots: the whole blend must pass.
                usable = not _failing_blends(snapshots[-1][None], moved[None], floor)[0]
            if not usable:
                halvings += 1
                continue
            snapshots.append(moved)
            # The full step again once past the difficulty.
            halvings = max(halvings - 1, 0)
            centre, depth = _kernel_point(moved, centre, stop_when_inside=True)
            if depth > _KERNEL_MARGIN * np.sqrt(area):
                break
    final = snapshots[-1]
    centroid = final.mean(axis=0)
    edges = _edges(final)
    cross = edges[:, 0] * (centroid[1] - final[:, 1]) - edges[:, 1] * (centroid[0] - final[:, 0])
    if np.all(cross > 0):
        return snapshots, centroid
    deepest, _ = _kernel_point(final, centre, stop_when_inside=False)
    return snapshots, deepest


def _polar(curve: np.ndarray, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Radii and unwrapped angles (increasing, starting in ``(−π, π]``) about ``centre``."""
    offsets = curve - centre
    following = np.roll(offsets, -1, axis=0)
    turns = np.arctan2(
        offsets[:, 0] * following[:, 1] - offsets[:, 1] * following[:, 0],
        np.sum(offsets * following, axis=1),
    )
    first = np.arctan2(offsets[0, 1], offsets[0, 0])
    angles = first + np.concatenate([[0.0], np.cumsum(turns[:-1])])
    return np.hypot(offsets[:, 0], offsets[:, 1]), angles


class _Composite:
    """A path through ``nodes``: between two nodes, the linear blend of them, except between
    two nodes of a polar blend, where it is the polar blend itself (so it stays star-shaped).

    ``parameters`` gives each node's place in the polar blend, NaN for the other nodes.
    """

    def __init__(
        self, nodes: list[np.ndarray], parameters: np.ndarray, polar_ends=None, closed=True
    ):
        self.nodes = np.stack(nodes)
        self._parameters = parameters
        self._polar_ends = polar_ends
        self.closed = closed
        self.lengths = _bv2_lengths(self.nodes, closed)

    def at(self, positions: np.ndarray) -> np.ndarray:
        """Curves at ``positions`` along the nodes (node ``k`` is at ``k``)."""
        index = np.clip(np.floor(positions).astype(int), 0, len(self.nodes) - 2)
        local = (positions - index)[:, None, None]
        curves = (1 - local) * self.nodes[index] + local * self.nodes[index + 1]
        lo, hi = self._parameters[index], self._parameters[index + 1]
        polar = ~np.isnan(lo) & ~np.isnan(hi)
        if np.any(polar):
            curves[polar] = _polar_blend(
                self._polar_ends, lo[polar] + local[polar, 0, 0] * (hi[polar] - lo[polar])
            )
        return curves


def _along(flow: list[np.ndarray], position: float) -> np.ndarray:
    """The flow at a fractional snapshot index: the linear blend of the two around it."""
    index = min(int(np.floor(position)), len(flow) - 1)
    if index == position or index == len(flow) - 1:
        return flow[index]
    local = position - index
    return (1 - local) * flow[index] + local * flow[index + 1]


def _flow_prefix(flow: list[np.ndarray], fraction: float) -> list[np.ndarray]:
    """The snapshots before ``fraction`` of the flow, then the flow at ``fraction``."""
    position = fraction * (len(flow) - 1)
    return [*flow[: int(np.ceil(position))], _along(flow, position)]


def _linear_composite(flow_a, flow_b, fraction: float) -> _Composite:
    prefix_a, prefix_b = _flow_prefix(flow_a, fraction), _flow_prefix(flow_b, fraction)
    s = np.linspace(0.0, 1.0, _LINE_NODES)[:, None, None]
    line = list((1 - s) * prefix_a[-1] + s * prefix_b[-1])
    nodes = [*prefix_a[:-1], *line, *prefix_b[-2::-1]]
    return _Composite(nodes, np.full(len(nodes), np.nan))


def _polar_composite(flow_a, centre_a, flow_b, centre_b) -> _Composite:
    radii_a, angles_a = _polar(flow_a[-1], centre_a)
    radii_b, angles_b = _polar(flow_b[-1], centre_b)
    # The branch of B's angles whose first angle is within π of A's: the blend then turns by
    # less than half a turn.
    angles_b = angles_b - 2 * np.pi * np.round((angles_b[0] - angles_a[0]) / (2 * np.pi))
    ends = (centre_a, radii_a, angles_a, centre_b, radii_b, angles_b)
    blend = np.linspace(0.0, 1.0, _BLEND_NODES)
    parameters = np.concatenate(
        [np.full(len(flow_a) - 1, np.nan), blend, np.full(len(flow_b) - 1, np.nan)]
    )
    # The blend's end curves are the flows' last snapshots up to rounding; the nodes there are
    # the snapshots themselves, so that the flows join the blend exactly.
    middle = list(_polar_blend(ends, blend[1:-1]))
    return _Composite([*flow_a, *middle, *flow_b[::-1]], parameters, ends)


def _polar_blend(ends, parameters: np.ndarray) -> np.ndarray:
    """Curves of the polar blend at ``parameters`` in ``[0, 1]``, ``shape=[k, n, 2]``."""
    centre_a, radii_a, angles_a, centre_b, radii_b, angles_b = ends
    s = parameters[:, None]
    radii = (1 - s) * radii_a + s * radii_b
    angles = (1 - s) * angles_a + s * angles_b
    centres = (1 - s) * centre_a + s * centre_b
    directions = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    return centres[:, None, :] + radii[..., None] * directions


def _bv2_lengths(nodes: np.ndarray, closed: bool = True) -> np.ndarray:
    """BV² lengths (weights ``(1, 0, 1)``) of the steps between consecutive nodes
    (``closed=False``: of open curves, without the edge from the last point to the first).

    Sampling evenly by this length rather than by the L² displacement puts more curves where
    the path changes the curves' turning fastest (the flow's first steps, which round every
    corner): that spreads the cost evenly over the steps, which is what the solver's path
    energy rewards. On letter pairs at 256 points and 10 curves it about halved the starting
    path's energy under the BV² metric and more under H² (S → Z: 16 800 → 8 900 and 34 900
    → 14 600).

    NumPy rather than the solver's own :func:`~solver_core._energies.step_speeds`: the number
    of nodes differs from pair to pair, and a jitted function would compile anew for each.
    """

    def along(values):
        # Differences along each curve: round a closed one, end to end on an open one.
        return _edges(values) if closed else np.diff(values, axis=-2)

    base = 0.5 * (nodes[1:] + nodes[:-1])
    field = np.diff(nodes, axis=0)
    edge = np.hypot(*np.moveaxis(along(base), -1, 0))
    edge = np.maximum(edge, _EDGE_FLOOR * edge.mean(axis=-1, keepdims=True))
    speed = np.hypot(field[..., 0], field[..., 1])
    following = np.roll(speed, -1, axis=-1) if closed else speed[..., 1:]
    zeroth = 0.5 * np.sum(edge * (speed[..., : edge.shape[-1]] + following), axis=-1)
    derivative = along(field) / edge[..., None]
    turning = along(derivative)
    second = np.sum(np.hypot(turning[..., 0], turning[..., 1]), axis=-1)
    return zeroth + second


def _cross(u: np.ndarray, w: np.ndarray) -> np.ndarray:
    return u[..., 0] * w[..., 1] - u[..., 1] * w[..., 0]


def _orientation_quadratics(p, dp, q, dq, r, dr) -> np.ndarray:
    """Coefficients ``(c0, c1, c2)`` of the orientation of ``(p, q, r)`` moving linearly
    (``p + s dp`` …) as a polynomial in ``s``, ``shape=[..., 3]``."""
    u0, u1 = q - p, dq - dp
    w0, w1 = r - p, dr - dp
    return np.stack([_cross(u0, w0), _cross(u0, w1) + _cross(u1, w0), _cross(u1, w1)], -1)


def _range_on_unit_interval(c0, c1, c2) -> tuple[np.ndarray, np.ndarray]:
    """Least and greatest value of ``c0 + c1 s + c2 s²`` for ``s`` in ``[0, 1]``."""
    at_1 = c0 + c1 + c2
    with np.errstate(divide="ignore", invalid="ignore"):
        vertex = -c1 / (2 * c2)
        inside = (vertex > 0) & (vertex < 1)
        at_vertex = np.where(inside, c0 + vertex * (c1 + vertex * c2), c0)
    return np.minimum(np.minimum(c0, at_1), at_vertex), np.maximum(np.maximum(c0, at_1), at_vertex)


def _failing_blends(first: np.ndarray, second: np.ndarray, floor: float) -> np.ndarray:
    """Whether the blend from ``first[k]`` to ``second[k]`` crosses itself, has less area
    than ``floor`` (passing near a dot, or turning inside out, crosses nothing) or collapses
    an edge (:func:`_collapsing_blends`) for some ``s`` in ``[0, 1]``; ``shape=[m]``. One
    floor serves a whole path, so that it cannot shrink little by little either."""
    return (
        _crossing_blends(first, second)
        | _shrinking_blends(first, second, floor)
        | _collapsing_blends(first, second)
    )


def _collapsing_blends(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Whether some edge of ``(1 − s) first[k] + s second[k]`` shrinks below
    :data:`_MIN_EDGE_SHARE` of the ends' mean edge for some ``s`` in ``[0, 1]``: an edge
    whose two ends point opposite ways (as on two parallel sides of a stroke that a poor
    match lines up) passes through zero length and turns round. Its points then coincide for
    an instant, where no orientation test can tell touching from crossing, and the optimiser
    would start from points on top of each other. ``|e(s)|²`` is a quadratic in ``s``."""
    start, end = _edges(first), _edges(second)
    change = end - start
    c0 = np.sum(start * start, axis=-1)
    c1 = 2.0 * np.sum(start * change, axis=-1)
    c2 = np.sum(change * change, axis=-1)
    least, _ = _range_on_unit_interval(c0, c1, c2)
    mean = 0.5 * (np.sqrt(c0).mean(axis=-1) + np.sqrt(np.sum(end * end, -1)).mean(axis=-1))
    return np.any(~(least >= (_MIN_EDGE_SHARE * mean[:, None]) ** 2), axis=-1)


def _shrinking_blends(first: np.ndarray, second: np.ndarray, floor: float) -> np.ndarray:
    """Whether the area of ``(1 − s) first[k] + s second[k]`` is below ``floor`` for some
    ``s`` in ``[0, 1]``: the area is a quadratic in ``s``."""
    # About the first curve's centroid: the area's terms then cancel less.
    centre = first.mean(axis=1, keepdims=True)
    p, d = first - centre, second - first
    p_next, d_next = np.roll(p, -1, axis=1), np.roll(d, -1, axis=1)
    a0 = 0.5 * np.sum(_cross(p, p_next), axis=1)
    a1 = 0.5 * np.sum(_cross(p, d_next) + _cross(d, p_next), axis=1)
    a2 = 0.5 * np.sum(_cross(d, d_next), axis=1)
    least, _ = _range_on_unit_interval(a0, a1, a2)
    return ~(least >= floor)


def _crossing_blends(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Whether ``(1 − s) first[k] + s second[k]`` crosses itself for some ``s`` in ``[0, 1]``,
    ``shape=[m]`` (:func:`crossing_pairs` above 0)."""
    return crossing_pairs(first, second) > 0


def crossing_pairs(
    first: np.ndarray, second: np.ndarray, rounding: float = _ROUNDING, closed: bool = True
) -> np.ndarray:
    """Edge pairs of ``(1 − s) first[k] + s second[k]`` that cross for some ``s`` in
    ``[0, 1]``, counted per blend.

    ``first`` and ``second`` are ``shape=[m, n, 2]``; the answer is ``shape=[m]`` int, a blend
    with a non-finite point counting 1 (it is no curve). Candidate edge pairs are those whose
    boxes over the whole blend overlap (:func:`~solver_core._curves.overlapping_edge_pairs`,
    all blends at once). For a pair, the four orientation tests are quadratics in ``s``;
    their signs are constant between consecutive roots, so testing the middle of each such
    interval finds every ``s`` at which the pair crosses (a crossing is strict, so it lasts
    over an interval). Edges that only touch, or overlap along one line, do not cross, as
    for :func:`~solver_core._curves.segment_crossings`; side values below ``rounding`` times
    the coordinates' size times the edges' reach count as zero (touching). ``closed=False``:
    the curves are open, with no edge from the last point to the first.
    """
    n = first.shape[1]
    broken = ~(np.isfinite(first).all(axis=(1, 2)) & np.isfinite(second).all(axis=(1, 2)))
    counts = np.zeros(len(first), dtype=np.int64)
    if broken.any():
        # Not a curve at all: counted as crossing, and the rest checked without it.
        counts[broken] = 1
        if not broken.all():
            counts[~broken] = crossing_pairs(first[~broken], second[~broken], rounding, closed)
        return counts
    starts = np.stack([first, second])  # each edge's first point, at s = 0 and s = 1
    ends = np.roll(starts, -1, axis=2)
    low = np.minimum(starts, ends).min(axis=0).reshape(-1, 2)
    high = np.maximum(starts, ends).max(axis=0).reshape(-1, 2)
    e, f = _curves.overlapping_edge_pairs(low, high, n, closed)
    if len(e) == 0:
        return counts
    at_0, at_1 = starts[0].reshape(-1, 2), starts[1].reshape(-1, 2)
    end_0, end_1 = ends[0].reshape(-1, 2), ends[1].reshape(-1, 2)
    # Rounding in an orientation is about the machine epsilon times the coordinates' size
    # times the edges' lengths (plus how far they move).
    motion = np.abs(starts[1] - starts[0]).max()
    scale = rounding * np.abs(starts).max() * (np.abs(ends - starts).max() + motion)
    hit = _cross_for_some_s(
        (at_0[e], at_1[e] - at_0[e]),
        (end_0[e], end_1[e] - end_0[e]),
        (at_0[f], at_1[f] - at_0[f]),
        (end_0[f], end_1[f] - end_0[f]),
        scale,
    )
    return counts + np.bincount(e[hit] // n, minlength=len(first))


def crossings_between(
    paths: list[np.ndarray], closed: list[bool], rounding: float = _ROUNDING
) -> np.ndarray:
    """Edge pairs of two *different* curves that cross in a step's blend for some ``s`` in
    ``[0, 1]``, per step, ``shape=[N − 1]`` int: every part's blend
    ``(1 − s) Γ_k + s Γ_{k+1}`` against every other's at the same ``s`` (``paths``: one
    ``[N, n_p, 2]`` per part, ``closed`` whether each part's curves are). Exact in ``s`` as
    :func:`crossing_pairs` (whose rounding ``rounding`` is), on the edge pairs whose boxes
    over the step overlap (:func:`~solver_core._curves.overlapping_boxes`).
    """
    steps = len(paths[0]) - 1
    counts = np.zeros(steps, dtype=np.int64)
    if len(paths) < 2:
        return counts
    paths = [np.asarray(path, dtype=np.float64) for path in paths]
    # Each edge by its first point: an open curve's last point starts none.
    starts = [path if shut else path[:, :-1] for path, shut in zip(paths, closed, strict=True)]
    ends = [
        np.roll(path, -1, axis=1) if shut else path[:, 1:]
        for path, shut in zip(paths, closed, strict=True)
    ]
    owner = np.repeat(np.arange(len(paths)), [start.shape[1] for start in starts])
    first, last = np.concatenate(starts, axis=1), np.concatenate(ends, axis=1)  # [N, E, 2]
    every = np.concatenate(paths, axis=1)
    scale = (
        rounding
        * np.abs(every).max()
        * (np.abs(last - first).max() + np.abs(np.diff(every, axis=0)).max())
    )
    for k in range(steps):
        corners = np.stack([first[k], first[k + 1], last[k], last[k + 1]])
        i, j = _curves.overlapping_boxes(corners.min(axis=0), corners.max(axis=0))
        apart = owner[i] != owner[j]
        i, j = i[apart], j[apart]
        if len(i) == 0:
            continue

        def moving(points, index, k=k):
            return points[k, index], points[k + 1, index] - points[k, index]

        hit = _cross_for_some_s(
            moving(first, i), moving(last, i), moving(first, j), moving(last, j), scale
        )
        counts[k] = int(hit.sum())
    return counts


def _cross_for_some_s(a, b, c, d, scale: float) -> np.ndarray:
    """Whether edge ``ab`` crosses edge ``cd`` for some ``s`` in ``[0, 1]``, pair by pair:
    each point a ``(position at s = 0, motion to s = 1)`` pair of ``[m, 2]`` arrays. Side
    values below ``scale`` count as zero (touching is not crossing)."""
    (a, da), (b, db), (c, dc), (d, dd) = a, b, c, d
    tests = np.stack(
        [
            _orientation_quadratics(a, da, b, db, c, dc),
            _orientation_quadratics(a, da, b, db, d, dd),
            _orientation_quadratics(c, dc, d, dd, a, da),
            _orientation_quadratics(c, dc, d, dd, b, db),
        ],
        axis=1,
    )  # [pairs, 4 tests, 3 coefficients]
    # Most pairs are settled by one edge: both ends of the other stay strictly on one side of
    # its line for the whole blend.
    low_value, high_value = _range_on_unit_interval(*np.moveaxis(tests, -1, 0))
    positive, negative = low_value > 0, high_value < 0
    one_side = (positive[:, 0::2] & positive[:, 1::2]) | (negative[:, 0::2] & negative[:, 1::2])
    hit = np.zeros(len(a), dtype=bool)
    (open_pairs,) = np.nonzero(~one_side.any(axis=1))
    if len(open_pairs) == 0:
        return hit
    c0, c1, c2 = np.moveaxis(tests[open_pairs], -1, 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.sqrt(np.where(c1 * c1 - 4 * c2 * c0 >= 0, c1 * c1 - 4 * c2 * c0, np.nan))
        # The stable pair of roots (no cancellation); a linear test has one root.
        half = -0.5 * (c1 + np.copysign(root, c1))
        roots = np.concatenate(
            [np.where(c2 != 0, half / c2, -c0 / c1), np.where(c2 != 0, c0 / half, np.nan)], 1
        )
    roots = np.where((roots > 0) & (roots < 1), roots, 0.0)
    ones = np.ones((len(open_pairs), 1))
    breaks = np.sort(np.concatenate([0 * ones, ones, roots], axis=1), axis=1)
    s = (0.5 * (breaks[:, 1:] + breaks[:, :-1]))[:, None, :]  # [pairs, 1, intervals]
    values = c0[..., None] + s * (c1[..., None] + s * c2[..., None])
    values = np.where(np.abs(values) > scale, values, 0.0)
    hit[open_pairs] = np.any(
        (values[:, 0] * values[:, 1] < 0) & (values[:, 2] * values[:, 3] < 0), axis=1
    )
    return hit


def _sample(composite: _Composite, steps: int, floor: float | None) -> tuple[np.ndarray, int]:
    """``steps`` curves along the composite path, evenly by length where that is simple.

    Gaps whose blends cross get a larger density of samples (their stretch of the path is
    weighted up) and the sampling is redone, for a few rounds; the first crossing-free
    sampling is kept, or the one with the fewest crossing gaps. Open curves (the composite's
    ``closed``) fail only by crossing (``floor`` unused: they have no area).
    """

    def failing(first, second):
        if composite.closed:
            return _failing_blends(first, second, floor)
        return crossing_pairs(first, second, closed=False) > 0

    weight = np.ones(len(composite.lengths))
    best_path, best_bad = None, steps
    for _ in range(_RESAMPLING_ROUNDS):
        weighted = np.concatenate([[0.0], np.cumsum(weight * composite.lengths)])
        targets = np.linspace(0.0, weighted[-1], steps)
        positions = np.interp(targets, weighted, np.arange(len(weighted), dtype=np.float64))
        positions[0], positions[-1] = 0.0, len(weighted) - 1.0
        path = composite.at(positions)
        bad = failing(path[:-1], path[1:])
        if bad.sum() < best_bad:
            best_path, best_bad = path, int(bad.sum())
        if not bad.any():
            break
        for k in np.flatnonzero(bad):
            low, high = int(np.floor(positions[k])), int(np.ceil(positions[k + 1]))
            weight[low : max(high, low + 1)] *= 2.0
    assert best_path is not None  # a path has fewer crossing gaps than curves
    return best_path, best_bad


# ---------------------------------------------------------------------------------------
# Open strokes

# A straightened stroke's edge directions span at most a half turn less this (radians): in
# the frame of their middle direction every edge then points forward, at an angle of at
# most a quarter turn less half of this, so a linear blend between two such curves, or
# between two near turns of one, runs forward too.
_MONOTONE_MARGIN = 0.5
# Nodes along each end's straightening, and halvings of a gap between two whose blend
# crosses.
_STRAIGHTEN_NODES = 9
_STRAIGHTEN_HALVINGS = 6


def embed_open(start: np.ndarray, target: np.ndarray, steps: int) -> Embedding:
    """:func:`embed` for two simple open strokes (``[n, 2]``, point ``i`` of one matched to
    point ``i`` of the other, first points together).

    When the linear blend crosses itself for some ``s``, the path is built from three parts,
    as for closed curves, with *monotone* in place of star-shaped: a stroke whose edges all
    point forward along one direction (a graph over that line) is simple, and so is every
    linear blend of two strokes monotone along one direction.

    1. Each end is straightened: its edges keep their lengths while their directions blend
       linearly towards their length-weighted mean, the centroid staying put, until they
       span less than a half turn less :data:`_MONOTONE_MARGIN` (an end already monotone
       does not move). Its nodes are
       refined where the blend between two crosses; an end that cannot be straightened so
       leaves the linear blend, with its failing gaps counted.
    2. The two monotone strokes turn into each other: in the frame of each one's middle
       direction both run forward, and the blend in a frame that turns from one direction
       to the other, about a centre moving from one centroid to the other, runs forward in
       it too, so every curve of it is simple.
    3. B's straightening, backwards.

    The composite is sampled at ``steps`` curves as for closed curves (:func:`_sample`,
    with the BV² lengths of open curves), every blend between consecutive samples tested
    for crossings at every ``s``. ``flow_steps`` counts each end's straightening nodes.

    Raises:
        ValueError: the ends are not ``[n, 2]`` of one shape, cross themselves, or
            ``steps < 2``.
    """
    start, target, linear = _ends_and_linear_path(start, target, steps)
    for name, curve in (("start", start), ("target", target)):
        if _curves.segment_crossings(curve, closed=False):
            raise ValueError(f"{name} must be a simple open polyline")
    failed = int(np.count_nonzero(crossing_pairs(linear[:-1], linear[1:], closed=False)))
    best = Embedding(linear, failed, (0, 0), 0.0)
    if not crossing_pairs(start[None], target[None], closed=False)[0] or steps == 2:
        return best
    straight_a, straight_b = _straightening(start), _straightening(target)
    if straight_a is None or straight_b is None:
        return best
    (nodes_a, direction_a), (nodes_b, direction_b) = straight_a, straight_b
    middle = _turning_blend(nodes_a[-1], direction_a, nodes_b[-1], direction_b)
    nodes = [*nodes_a, *middle[1:-1], *nodes_b[::-1]]
    composite = _Composite(nodes, np.full(len(nodes), np.nan), closed=False)
    path, failed_gaps = _sample(composite, steps, None)
    path[0], path[-1] = start, target
    if failed_gaps < best.failed_gaps:
        best = Embedding(path, failed_gaps, (len(nodes_a) - 1, len(nodes_b) - 1), None)
    return best


def _directions(curve: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Edge lengths and unwrapped edge directions of an open polyline."""
    edges = np.diff(curve, axis=0)
    return np.hypot(edges[:, 0], edges[:, 1]), np.unwrap(np.arctan2(edges[:, 1], edges[:, 0]))


def _straightening(curve: np.ndarray) -> tuple[list[np.ndarray], float] | None:
    """Nodes from ``curve`` to a monotone stroke of the same edge lengths, and the middle
    direction of the last; ``None`` when a gap between nodes still crosses after the
    halvings."""
    lengths, directions = _directions(curve)
    low, high = directions.min(), directions.max()
    span = high - low
    limit = np.pi - _MONOTONE_MARGIN
    if span < limit:
        return [curve], 0.5 * (low + high)
    mean = np.sum(lengths * directions) / lengths.sum()
    centroid = curve.mean(axis=0)

    def at(t: float) -> np.ndarray:
        turned = (1 - t) * directions + t * mean
        steps = lengths[:, None] * np.stack([np.cos(turned), np.sin(turned)], axis=-1)
        points = np.concatenate([np.zeros((1, 2)), np.cumsum(steps, axis=0)])
        return points - points.mean(axis=0) + centroid

    last = 1.0 - limit / span
    parameters = list(np.linspace(0.0, last, _STRAIGHTEN_NODES))
    curves = [curve, *(at(t) for t in parameters[1:])]
    for _ in range(_STRAIGHTEN_HALVINGS):
        bad = crossing_pairs(np.stack(curves[:-1]), np.stack(curves[1:]), closed=False) > 0
        if not bad.any():
            return curves, (1 - last) * 0.5 * (low + high) + last * mean
        for k in np.flatnonzero(bad)[::-1]:
            t = 0.5 * (parameters[k] + parameters[k + 1])
            parameters.insert(k + 1, t)
            curves.insert(k + 1, at(t))
    return None


def _turning_blend(a: np.ndarray, direction_a: float, b: np.ndarray, direction_b: float):
    """:data:`_BLEND_NODES` curves from monotone ``a`` to monotone ``b`` (along their
    middle directions), each running forward in a frame that turns from one direction to
    the other by less than a half turn; the first and last are ``a`` and ``b``."""
    direction_b -= 2 * np.pi * np.round((direction_b - direction_a) / (2 * np.pi))
    centre_a, centre_b = a.mean(axis=0), b.mean(axis=0)
    local_a = _curves.rotate(a - centre_a, -direction_a)
    local_b = _curves.rotate(b - centre_b, -direction_b)
    curves = []
    for s in np.linspace(0.0, 1.0, _BLEND_NODES):
        turn = (1 - s) * direction_a + s * direction_b
        centre = (1 - s) * centre_a + s * centre_b
        curves.append(centre + _curves.rotate((1 - s) * local_a + s * local_b, turn))
    curves[0], curves[-1] = a, b
    return curves
