# SPDX-License-Identifier: GPL-3.0-or-later
r"""Self-avoidance of a path: which curves must stay simple, crossing tests and a barrier.

A morph is played as its curves and, between two of them, their linear blend
``(1 − s) Γ_k + s Γ_{k+1}`` for every ``s`` in ``[0, 1]`` (how Blender plays neighbouring
shape keys): a self-avoiding stage keeps all of them simple. The barrier holds the
*contact curves* (:func:`contact_curves`: every free curve ``Γ_2 … Γ_N`` and the mid-blend
``(Γ_k + Γ_{k+1})/2`` of every step) a clearance apart; the guard refuses any path of which
some blend crosses, at any ``s`` (docs/method.md, "Self-avoidance").

Promises: :func:`blend_crossings` counts, per step, the edge pairs that cross for some ``s``
(exact in ``s``, every pair, on the host); :func:`contact_crossings` counts the crossing edge
pairs of each contact curve. :func:`blends_cross` says whether any candidate edge pair of
:func:`build_path_contact` crosses for some ``s``, which is as exact as testing every pair
while no point of the path has moved more than the contact's trust radius from where the
candidates were built (:func:`displacement_sq`); :func:`candidates_cross` is the same for
fixed curves and :func:`build_contact`'s candidates, touching counted. :func:`barrier` is
``Σ φ(d²/d̂²)`` over the barrier's vertex–edge candidates, ``d`` the distance from the vertex
to the edge and ``φ(r) = (1 − r)³/r`` for ``r < 1``, 0 beyond: twice continuously
differentiable, zero while the curves keep a clearance of ``d̂`` between points that are not
neighbours along them, infinite at contact.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
from scipy.spatial import cKDTree

from . import _curves, _embedded
from ._problem import Contact

# Relative size of a side value that is rounding, not a side (f64 rounding is 1e-16).
_ROUNDING = 1e-12
# The share of the swept test's candidates whose roots are sought when that many or fewer
# are open (not settled by one edge staying on one side): 4% to 10% of the pairs built at
# the letter pairs' starting paths (10 curves, 256 points) were.
_OPEN_SHARE = 0.125


def contact_curves(path):
    """The curves that must stay simple, ``shape=[2N − 2, n, 2]``: ``Γ_2 … Γ_N``, then the
    mid-blend of every step (``Γ_1`` is the caller's curve, fixed). NumPy or JAX arrays."""
    xp = jnp if isinstance(path, jax.Array) else np
    return xp.concatenate([path[1:], 0.5 * (path[1:] + path[:-1])])


def contact_crossings(path: np.ndarray, closed: bool = True) -> np.ndarray:
    """Crossing edge pairs of each contact curve of a path (NumPy, on the host)."""
    return np.array([_curves.segment_crossings(curve, closed) for curve in contact_curves(path)])


def blend_crossings(path: np.ndarray, closed: bool = True) -> np.ndarray:
    """Edge pairs of each step's blends that cross for some ``s`` in ``[0, 1]``,
    ``shape=[N − 1]`` int (NumPy, on the host: the check that decides whether the
    self-avoiding branch runs, its start, and the result's figures).

    Step ``k`` is every curve ``(1 − s) Γ_k + s Γ_{k+1}`` Blender can show between the two
    keys, the keys themselves included (``s = 0`` and ``1``), decided for every ``s`` at once
    (:func:`~solver_core._embedded.crossing_pairs`): 0 everywhere means no frame of the
    played morph crosses itself, at any frame rate. A step with a non-finite point counts 1.

    Two edges that only touch do not cross, and here that takes in a crossing shallower
    than :data:`._embedded.TOUCHING` of the path's size (side values below it count as zero): the
    guard of :func:`blends_cross` may let a blend between the keys, which no barrier holds
    apart, come as close as rounding, and a test that then found a crossing its own
    rounding put there would throw the crossing-free path away.

    ``closed=False``: open curves, whose first and last edges are not neighbours and which
    have no edge from the last point back to the first.
    """
    array = np.asarray(path, dtype=np.float64)
    return _embedded.crossing_pairs(array[:-1], array[1:], _embedded.TOUCHING, closed)


def _segment_distances(points, first, second, following):
    """Distances between edges ``first → following(first)`` and ``second → …`` of
    ``points`` (NumPy): 0 for edges that cross, else the nearest of an endpoint to the other
    edge."""
    # x and y as their own arrays: sums over a last axis of length 2 cost NumPy several
    # times the arithmetic (the same sums, in the same order, so the same bits).
    x, y = points[:, 0], points[:, 1]
    first_end, second_end = following(first), following(second)
    ax, ay, bx, by = x[first], y[first], x[first_end], y[first_end]
    cx, cy, dx, dy = x[second], y[second], x[second_end], y[second_end]

    def to_segment_sq(px, py, sx, sy, ex, ey):
        edge_x, edge_y = ex - sx, ey - sy
        along = ((px - sx) * edge_x + (py - sy) * edge_y) / np.maximum(
            edge_x * edge_x + edge_y * edge_y, 1e-300
        )
        along = np.clip(along, 0.0, 1.0)
        offset_x, offset_y = px - sx - along * edge_x, py - sy - along * edge_y
        return offset_x * offset_x + offset_y * offset_y

    def side(px, py, qx, qy, rx, ry):
        return np.sign((qx - px) * (ry - py) - (qy - py) * (rx - px))

    crossing = (side(ax, ay, bx, by, cx, cy) * side(ax, ay, bx, by, dx, dy) < 0) & (
        side(cx, cy, dx, dy, ax, ay) * side(cx, cy, dx, dy, bx, by) < 0
    )
    nearest_sq = np.minimum(
        np.minimum(to_segment_sq(ax, ay, cx, cy, dx, dy), to_segment_sq(bx, by, cx, cy, dx, dy)),
        np.minimum(to_segment_sq(cx, cy, ax, ay, bx, by), to_segment_sq(dx, dy, ax, ay, bx, by)),
    )
    return np.where(crossing, 0.0, np.sqrt(nearest_sq))


def _following(i, n: int):
    """The point after flat index ``i`` on its own closed curve of ``n`` points."""
    return i - i % n + (i % n + 1) % n


def _padded(values, size: int) -> np.ndarray:
    """Indices padded with 0 to a fixed ``size``, so a new count does not compile again."""
    return np.pad(np.asarray(values, np.int32), (0, size - len(values)))


def _mask(used: int, size: int) -> np.ndarray:
    """1 for the ``used`` real entries of a padded array, 0 for the padding."""
    return (np.arange(size) < used).astype(np.float64)


def _on_device(contact: Contact) -> Contact:
    """``contact`` built in NumPy, sent to the device in one transfer (a conversion per
    array costs a few hundred microseconds each, at every rebuild)."""
    return jax.device_put(contact)


def build_contact(
    curves: np.ndarray,
    margin: float,
    trust: float,
    exclude: int,
    capacity: int,
    barrier_capacity: int,
    weight,
    closed: bool = True,
) -> Contact:
    """The self-avoidance data at ``curves`` (``[C, n, 2]``, NumPy), valid while no point
    moves more than ``trust`` from where it is now.

    Candidates are the edge pairs of a curve, not adjacent, within ``margin + 2 · trust`` of
    each other. The crossing test takes them all: two edges that cross after each endpoint
    moved at most ``trust`` were within ``2 · trust`` before. The barrier takes, of those
    more than ``exclude`` steps apart, each endpoint of one edge with the other edge: a
    vertex within ``margin`` of an edge after the moves was within ``margin + 2 · trust``
    before. Where the candidates would not fit in ``capacity``, ``trust`` is halved until
    they do; the barrier keeps its ``barrier_capacity`` nearest pairs (one it misses weakens
    the barrier, never the test).

    ``closed=False``: open curves. No edge runs from a curve's last point to its first, and
    indices along a curve do not wrap, so its two ends are far apart, not neighbours.
    """
    return _on_device(
        _host_contact(curves, margin, trust, exclude, capacity, barrier_capacity, weight, closed)
    )


def _host_contact(
    curves: np.ndarray,
    margin: float,
    trust: float,
    exclude: int,
    capacity: int,
    barrier_capacity: int,
    weight,
    closed: bool = True,
) -> Contact:
    """:func:`build_contact`'s data as NumPy arrays, on the host."""
    count, n, _ = curves.shape
    points = curves.reshape(-1, 2)
    index = np.arange(len(points))
    # Edges by their first point: an open curve's last point starts none.
    real_edge = np.ones(len(points), bool) if closed else index % n != n - 1

    def following(i):
        return _following(i, n)

    def apart(i, j, steps):
        gap = np.abs(i % n - j % n)
        return (np.minimum(gap, n - gap) if closed else gap) > steps

    lengths = np.linalg.norm(points[following(index)] - points, axis=1)
    longest = float(lengths[real_edge].max())
    middles = 0.5 * (points + points[following(index)])
    # Each curve shifted far from the others: one tree finds the pairs of all of them, and
    # no pair joins two curves.
    spread = 10.0 * (np.ptp(points, axis=0).max() + margin + 4 * trust + longest) + 1.0
    shifted = points + (np.arange(count).repeat(n) * spread)[:, None]
    tree = cKDTree(0.5 * (shifted + shifted[following(index)]))
    while True:
        reach = margin + 2 * trust
        pairs = tree.query_pairs(reach + longest, output_type="ndarray")
        first, second = pairs[:, 0], pairs[:, 1]
        keep = apart(first, second, 1) & real_edge[first] & real_edge[second]
        first, second = first[keep], second[keep]
        # Two edges are at least as far apart as their middles less their half-lengths:
        # pairs beyond reach by that bound (most of the tree's, whose radius is for the
        # longest edge) are dropped before the exact distances, with room for rounding.
        apart_x = middles[first, 0] - middles[second, 0]
        apart_y = middles[first, 1] - middles[second, 1]
        bound = np.sqrt(apart_x * apart_x + apart_y * apart_y) - 0.5 * (
            lengths[first] + lengths[second]
        )
        near = bound <= reach * (1.0 + 1e-9)
        first, second = first[near], second[near]
        close = _segment_distances(points, first, second, following) <= reach
        first, second = first[close], second[close]
        if len(first) <= capacity or trust < 1e-3 * margin:
            break
        trust /= 2
    first, second = first[:capacity], second[:capacity]
    barred = apart(first, second, exclude)
    near, other = first[barred], second[barred]
    if len(near) > barrier_capacity:
        distance = _segment_distances(points, near, other, following)
        nearest = np.argsort(distance, kind="stable")[:barrier_capacity]
        near, other = near[nearest], other[nearest]

    return Contact(
        first=_padded(first, capacity),
        first_end=_padded(following(first), capacity),
        second=_padded(second, capacity),
        second_end=_padded(following(second), capacity),
        pair_valid=_mask(len(first), capacity),
        near=_padded(near, barrier_capacity),
        near_end=_padded(following(near), barrier_capacity),
        other=_padded(other, barrier_capacity),
        other_end=_padded(following(other), barrier_capacity),
        near_valid=_mask(len(near), barrier_capacity),
        reference=points,
        trust_sq=np.float64(trust * trust),
        margin_sq=np.float64(margin * margin),
        weight=np.float64(weight),
    )


def _swept_pairs(path: np.ndarray, reach: float, pieces: int, closed: bool = True):
    """Edge pairs ``(e, f)`` of a step that come within ``reach`` of each other (per axis)
    for some ``s`` in ``[0, 1]``, as indices into ``path``'s flattened points of the step's
    first key (``e < f``, sorted, each once).

    Over an interval of ``s`` a blended edge stays in the box of its four endpoints at the
    interval's ends (a point of it is bilinear in ``s`` and the position along the edge, so
    it lies in the hull of the four corners): pairs whose boxes, each grown by ``reach / 2``,
    overlap on one of ``pieces`` equal intervals are a superset of the close pairs.
    """
    n = path.shape[1]
    s = np.linspace(0.0, 1.0, pieces + 1)[:, None, None]
    blends = (1.0 - s) * path[:-1, None] + s * path[1:, None]  # [steps, pieces + 1, n, 2]
    ends = np.roll(blends, -1, axis=2)
    low, high = np.minimum(blends, ends), np.maximum(blends, ends)
    low = np.minimum(low[:, :-1], low[:, 1:]) - 0.5 * reach  # [steps, pieces, n, 2]
    high = np.maximum(high[:, :-1], high[:, 1:]) + 0.5 * reach
    # Swept once over the whole step (each edge's box over all pieces: rounding is
    # monotone, so it is exactly the hull of its pieces' boxes), then each pair found is
    # kept if its boxes meet on one piece: the same pairs as a sweep of every piece, for a
    # fraction of the duplicates.
    i, j = _curves.overlapping_edge_pairs(
        low.min(axis=1).reshape(-1, 2), high.max(axis=1).reshape(-1, 2), n, closed
    )
    step, e, f = i // n, i % n, j % n
    # Edge by edge, its pieces' boxes side by side: [steps · n, pieces · 2].
    low = low.transpose(0, 2, 1, 3).reshape(-1, pieces * 2)
    high = high.transpose(0, 2, 1, 3).reshape(-1, pieces * 2)
    first, second = step * n + e, step * n + f
    meet = (low[first] <= high[second]) & (low[second] <= high[first])
    kept = (meet[:, 0::2] & meet[:, 1::2]).any(axis=1)
    step, e, f = step[kept], np.minimum(e[kept], f[kept]), np.maximum(e[kept], f[kept])
    keys = np.unique((step * n + e) * n + f)
    return keys // n, (keys // (n * n)) * n + keys % n


def build_path_contact(
    path: np.ndarray,
    margin: float,
    trust: float,
    exclude: int,
    capacity: int,
    barrier_capacity: int,
    weight,
    pieces: int = 8,
    closed: bool = True,
    pool_capacity: int | None = None,
) -> Contact:
    """The self-avoidance data at ``path`` (``[N, n, 2]``, NumPy) for :func:`blends_cross`,
    valid while no point of the path moves more than ``trust`` from where it is now.

    The barrier's candidates are :func:`build_contact`'s on the contact curves. The crossing
    test's are the edge pairs of each step whose blends come within ``2 · trust`` of each
    other for some ``s`` (:func:`_swept_pairs`): a point of a blend moves at most as far as
    the farther of the two key points it blends, so two edges that cross at some ``s`` after
    every point moved at most ``trust`` were within ``2 · trust`` at that ``s`` before.
    ``reference`` is the path's points, and ``first`` … ``second_end`` index them at the
    step's first key (the same edge of the next key is ``n`` points on). ``trust`` is halved
    until the candidates fit in ``capacity``, as in :func:`build_contact`, whose own
    candidates (on the host only: the barrier keeps its ``barrier_capacity`` nearest) have
    room for ``pool_capacity`` (default ``capacity``). ``closed=False``: open curves (see
    :func:`build_contact`).
    """
    path = np.asarray(path, dtype=np.float64)
    n = path.shape[1]
    while True:
        first, second = _swept_pairs(path, 2 * trust, pieces, closed)
        if len(first) <= capacity or trust < 1e-3 * margin:
            break
        trust /= 2
    pool = capacity if pool_capacity is None else pool_capacity
    contact = _host_contact(
        contact_curves(path), margin, trust, exclude, pool, barrier_capacity, weight, closed
    )
    first, second = first[:capacity], second[:capacity]

    return _on_device(
        contact._replace(
            first=_padded(first, capacity),
            first_end=_padded(_following(first, n), capacity),
            second=_padded(second, capacity),
            second_end=_padded(_following(second, n), capacity),
            pair_valid=_mask(len(first), capacity),
            reference=path.reshape(-1, 2),
        )
    )


def no_contact() -> Contact:
    """The contact data of a stage without self-avoidance (one padding candidate)."""
    zero, none = jnp.zeros(1, jnp.int32), jnp.zeros(1)
    return Contact(
        *(zero, zero, zero, zero, none),
        *(zero, zero, zero, zero, none),
        reference=jnp.zeros((1, 2)),
        trust_sq=jnp.zeros(()),
        margin_sq=jnp.ones(()),
        weight=jnp.zeros(()),
    )


def without_contact(data):
    """``data`` (a :class:`~._problem.Problem`) with :func:`no_contact`'s placeholder, for
    programs that never read the contact data (the path of an iterate, the slide
    balance): a self-avoiding stage's candidate lists have sizes of their own, and without
    them its problem finds the program the first branch compiled instead of compiling a
    second one."""
    return data._replace(contact=_placeholder())


@functools.cache
def _placeholder() -> Contact:
    # Made once, at the first solve (after 64-bit mode is on): a rebuild per call would
    # cost more than the programs' call.
    return no_contact()


def displacement_sq(curves: jax.Array, contact: Contact) -> jax.Array:
    """The largest squared distance a point of ``curves`` moved from the reference."""
    moved = curves.reshape(-1, 2) - contact.reference
    return jnp.max(jnp.sum(moved * moved, -1))


def candidates_cross(curves: jax.Array, contact: Contact) -> jax.Array:
    """Whether any candidate edge pair of ``contact`` crosses or touches.

    Edges cross or touch when neither lies strictly on one side of the other's line and their
    bounding boxes meet. Side values within rounding of zero count as zero, so touching counts
    (the barrier keeps curves well apart, so nothing legitimate touches), while collinear edges
    along a straight stretch, all of whose sides are rounding, count only if their boxes meet,
    which on a line means they overlap.
    """
    points = curves.reshape(-1, 2)
    a, b = points[contact.first], points[contact.first_end]
    c, d = points[contact.second], points[contact.second_end]
    size = 1.0 + jnp.abs(points).max()

    def sides(p, q, r, s):
        edge = q - p
        tiny = _ROUNDING * jnp.sqrt(jnp.sum(edge * edge, -1)) * size

        def side(x):
            value = edge[:, 0] * (x[:, 1] - p[:, 1]) - edge[:, 1] * (x[:, 0] - p[:, 0])
            return jnp.where(jnp.abs(value) > tiny, jnp.sign(value), 0.0)

        return side(r) * side(s) <= 0

    low_1, high_1 = jnp.minimum(a, b), jnp.maximum(a, b)
    low_2, high_2 = jnp.minimum(c, d), jnp.maximum(c, d)
    boxes_meet = jnp.all((low_1 <= high_2) & (low_2 <= high_1), axis=-1)
    hit = sides(a, b, c, d) & sides(c, d, a, b) & boxes_meet & (contact.pair_valid > 0)
    return jnp.any(hit)


def _orientations(x, y, n: int, first, first_end, second, second_end, size):
    """The four orientation tests of the crossing test's pairs ``first → first_end`` and
    ``second → second_end`` (indices at a step's first key; the next key's point is ``n``
    on), each a quadratic ``c0 + c1 s + c2 s²`` in the blend's ``s`` with its rounding
    ``tiny``: sides of ``c`` and ``d`` from edge ``a b``, then of ``a`` and ``b`` from
    ``c d``. ``x`` and ``y`` are the path's coordinates as their own arrays (gathers of
    scalars, and no axis of length 2 to sum over)."""

    def moving(index):
        px, py = x[index], y[index]
        return (px, py), (x[index + n] - px, y[index + n] - py)

    def minus(p, q):
        return p[0] - q[0], p[1] - q[1]

    def cross(u, w):
        return u[0] * w[1] - u[1] * w[0]

    def length(u):
        return jnp.sqrt(u[0] * u[0] + u[1] * u[1])

    a, da = moving(first)
    b, db = moving(first_end)
    c, dc = moving(second)
    d, dd = moving(second_end)
    tests = []
    for p, dp, q, dq, others in (
        (a, da, b, db, ((c, dc), (d, dd))),
        (c, dc, d, dd, ((a, da), (b, db))),
    ):
        # cross(q − p, r − p) with every point moving linearly: a quadratic in s. Rounding
        # in its coefficients is about the machine epsilon times the coordinates' size
        # times the edge's length and how much that changes over the step.
        u0, u1 = minus(q, p), minus(dq, dp)
        tiny = _ROUNDING * size * (length(u0) + length(u1))
        for r, dr in others:
            w0, w1 = minus(r, p), minus(dr, dp)
            tests.append((cross(u0, w0), cross(u0, w1) + cross(u1, w0), cross(u1, w1), tiny))
    return tests


def _stays_on_one_side(c0, c1, c2, tiny):
    """Whether ``c0 + c1 s + c2 s²`` stays above ``tiny``, and whether it stays below
    ``−tiny``, for every ``s`` in ``[0, 1]``: its ends, and its vertex ``−c1 / (2 c2)`` where
    that lies inside (``c1`` and ``c2`` of opposite signs, ``|c1| < 2 |c2|``) and is the least
    value (``c2 > 0``: ``c0 − c1² / (4 c2) > tiny``, multiplied out) or the greatest. No
    division: this is the guard's work on every candidate, the roots only on the few left."""
    at_1 = c0 + c1 + c2
    inside = (c1 * c2 < 0) & (jnp.abs(c1) < 2.0 * jnp.abs(c2))
    dips = inside & (c2 > 0) & (4.0 * c2 * (c0 - tiny) <= c1 * c1)
    peaks = inside & (c2 < 0) & (4.0 * c2 * (c0 + tiny) <= c1 * c1)
    return (c0 > tiny) & (at_1 > tiny) & ~dips, (c0 < -tiny) & (at_1 < -tiny) & ~peaks


def blends_cross(path: jax.Array, contact: Contact) -> jax.Array:
    """Whether any candidate edge pair of :func:`build_path_contact` crosses in its step's
    blend ``(1 − s) Γ_k + s Γ_{k+1}`` for some ``s`` in ``[0, 1]`` (``path``: ``[N, n, 2]``).

    Each of the four orientation tests of a pair is a quadratic in ``s``; between two
    consecutive roots in ``(0, 1)`` of the four, every sign is constant, so the test at the
    middle of each such interval decides the whole interval, and the pair crosses for some
    ``s`` exactly when one middle has both pairs of signs opposite. A crossing is strict
    (an edge that only touches another, or lies along it, does not cross), and side values
    within rounding of zero count as zero: collinear edges along a straight stretch, whose
    values are all rounding, do not cross. Exact, not sampled: a crossing lasting any
    interval of ``s`` is found, while no point moved beyond the trust radius.

    Most pairs are settled at once (both ends of one edge stay on one side of the other's
    line for the whole step: :func:`_stays_on_one_side`), and the roots are sought only for
    the others, gathered into :data:`_OPEN_SHARE` of the candidates (all of them, the rare
    time more are open): the same answer for a tenth of the work.
    """
    n = path.shape[1]
    # Only ever compared: no derivative is needed (nor could one be, of a yes or no).
    points = jax.lax.stop_gradient(path).reshape(-1, 2)
    size = 1.0 + jnp.abs(points).max()
    x, y = points[:, 0], points[:, 1]
    pairs = (contact.first, contact.first_end, contact.second, contact.second_end)

    sides = [_stays_on_one_side(*test) for test in _orientations(x, y, n, *pairs, size)]
    settled = jnp.zeros(contact.first.shape, bool)
    for (above_r, below_r), (above_s, below_s) in ((sides[0], sides[1]), (sides[2], sides[3])):
        settled = settled | (above_r & above_s) | (below_r & below_s)
    open_pairs = ~settled & (contact.pair_valid > 0)

    def crossing(index, used):
        tests = _orientations(x, y, n, *(pair[index] for pair in pairs), size)
        q0, q1, q2, small = (jnp.stack(column, 1) for column in zip(*tests, strict=True))
        discriminant = q1 * q1 - 4.0 * q2 * q0
        root = jnp.sqrt(jnp.maximum(discriminant, 0.0))
        # The pair of roots without cancellation; a linear test has one root, a constant
        # none (a root that is not there is put at 0, where an interval starts anyway).
        half = -0.5 * (q1 + jnp.where(q1 < 0, -root, root))
        quadratic, real = q2 != 0, discriminant >= 0
        first_root = jnp.where(
            quadratic, half / jnp.where(quadratic, q2, 1.0), -q0 / jnp.where(q1 != 0, q1, 1.0)
        )
        first_root = jnp.where((quadratic & real) | (~quadratic & (q1 != 0)), first_root, 0.0)
        second_root = q0 / jnp.where(half != 0, half, 1.0)
        second_root = jnp.where(quadratic & real & (half != 0), second_root, 0.0)
        # Each interval starts at 0 or at a root in (0, 1) and ends at the next larger one,
        # or 1 (a sort of many short rows costs XLA far more than these comparisons).
        starts = jnp.concatenate([jnp.zeros_like(q0[:, :1]), first_root, second_root], 1)
        starts = jnp.where((starts > 0) & (starts < 1), starts, 0.0)  # [M, 9]
        later = starts[:, None, :] > starts[:, :, None]
        ends = jnp.min(jnp.where(later, starts[:, None, :], 1.0), axis=-1)
        s = 0.5 * (starts + ends)[:, None, :]  # [M, 1, intervals]
        values = q0[..., None] + s * (q1[..., None] + s * q2[..., None])  # [M, 4, intervals]
        signs = jnp.where(jnp.abs(values) > small[..., None], jnp.sign(values), 0.0)
        straddle = (signs[:, 0] * signs[:, 1] < 0) & (signs[:, 2] * signs[:, 3] < 0)
        return jnp.any(jnp.any(straddle, axis=1) & used)

    room = max(1, int(_OPEN_SHARE * open_pairs.shape[0]))
    count = jnp.sum(open_pairs)
    (gathered,) = jnp.nonzero(open_pairs, size=room, fill_value=0)
    return jax.lax.cond(
        count <= room,
        lambda: crossing(gathered, jnp.arange(room) < count),
        lambda: crossing(jnp.arange(open_pairs.shape[0]), open_pairs),
    )


def _barrier_rows(points, contact: Contact):
    """The barrier's vertex–edge rows, ``[4, K]``: each endpoint of either edge of a
    candidate pair (``a``, ``b``, then ``c``, ``d``) with the other edge; per row whether it
    acts, its ``r = d²/d̂²`` (1 where it does not act), where along the edge the nearest
    point lies, and the offset from there to the vertex (``[4, K, 2]``)."""
    a, b = points[contact.near], points[contact.near_end]
    c, d = points[contact.other], points[contact.other_end]
    vertex = jnp.stack([a, b, c, d])
    start = jnp.stack([c, c, a, a])
    edge = jnp.stack([d - c, d - c, b - a, b - a])
    barred = (contact.near_valid > 0)[None, :]
    # Padding candidates have a zero edge: length 1 there keeps the gradient finite.
    length_sq = jnp.where(barred, jnp.sum(edge * edge, -1), 1.0)
    along = jnp.clip(jnp.sum((vertex - start) * edge, -1) / jnp.maximum(length_sq, 1e-30), 0, 1)
    offset = vertex - start - along[..., None] * edge
    r = jnp.sum(offset * offset, -1) / contact.margin_sq
    active = barred & (r < 1.0)
    # 1 (where φ is 0) off the active set, so no division by a tiny r there.
    return active, jnp.where(active, jnp.maximum(r, 1e-300), 1.0), along, offset


def _phi_sum(active, r):
    """``Σ φ(r)`` over the rows that act, ``φ(r) = (1 − r)³ / r``."""
    return jnp.sum(jnp.where(active, (1.0 - r) ** 3 / r, 0.0))


def _barrier_sum(curves: jax.Array, contact: Contact) -> jax.Array:
    """:func:`barrier`'s value, by the formula (differentiable by plain autodiff)."""
    active, r, _, _ = _barrier_rows(curves.reshape(-1, 2), contact)
    return _phi_sum(active, r)


@jax.custom_vjp
def barrier(curves: jax.Array, contact: Contact) -> jax.Array:
    """``Σ φ(d²/d̂²)`` over the barrier's candidates of ``contact``: each endpoint of either
    edge of a pair with the other edge (``curves``: ``[C, n, 2]``).

    Differentiable in ``curves`` by reverse mode (the contact data are a stage's constants:
    their cotangent is zero). The gradient is written out and gathered into the points by
    one scatter, in the same pass as the value: autodiff's own of the same sum makes the
    value and gradient take about 1.5 times as long (``python -m solver_core bench --only
    avoidance``)."""
    return _barrier_sum(curves, contact)


def _barrier_forward(curves: jax.Array, contact: Contact):
    points = curves.reshape(-1, 2)
    active, r, along, offset = _barrier_rows(points, contact)
    value = _phi_sum(active, r)
    # φ'(r) = −(1 − r)² (1 + 2 r) / r². The distance's derivative is that of the offset
    # with the nearest point held (it is the nearest: the derivative along the edge is 0,
    # or it sits at an end): 2 o / d̂² in the vertex, −(1 − t) times that in the edge's
    # start and −t times it in its end.
    slope = jnp.where(active, -((1.0 - r) ** 2) * (1.0 + 2.0 * r) / (r * r), 0.0)
    at_vertex = (2.0 / contact.margin_sq) * slope[..., None] * offset
    starts = -(1.0 - along)[..., None] * at_vertex
    ends = -along[..., None] * at_vertex
    v_a, v_b, v_c, v_d = at_vertex
    # Rows 0, 1 are a, b against edge c d; rows 2, 3 are c, d against edge a b.
    by_point = jnp.concatenate(
        [
            v_a + starts[2] + starts[3],
            v_b + ends[2] + ends[3],
            v_c + starts[0] + starts[1],
            v_d + ends[0] + ends[1],
        ]
    )
    index = jnp.concatenate([contact.near, contact.near_end, contact.other, contact.other_end])
    gradient = jnp.zeros_like(points).at[index].add(by_point)
    return value, gradient.reshape(curves.shape)


def _barrier_backward(gradient, cotangent):
    return cotangent * gradient, None


barrier.defvjp(_barrier_forward, _barrier_backward)
