# SPDX-License-Identifier: GPL-3.0-or-later
r"""Self-avoidance of a path: which curves must stay simple, a crossing test and a barrier.

A morph is played as its curves and, between two of them, their linear blend (how Blender
plays neighbouring shape keys). :func:`contact_curves` gives the curves a self-avoiding
stage keeps simple: every free curve ``Γ_2 … Γ_N`` and the mid-blend
``(Γ_k + Γ_{k+1})/2`` of every step (docs/method.md, "Self-avoidance").

Promises: :func:`contact_crossings` counts the crossing edge pairs of each contact curve (every
pair, on the host). :func:`candidates_cross` says whether any candidate edge pair of
:func:`build_contact` crosses or touches, which is as exact as testing every pair while no
point has moved more than the contact's trust radius from where the candidates were built
(:func:`displacement_sq`). :func:`barrier` is ``Σ φ(d²/d̂²)`` over the barrier's vertex–edge
candidates, ``d`` the distance from the vertex to the edge and ``φ(r) = (1 − r)³/r`` for
``r < 1``, 0 beyond: twice continuously differentiable, zero while the curves keep a
clearance of ``d̂`` between points that are not neighbours along them, infinite at contact.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from scipy.spatial import cKDTree

from . import _curves
from ._problem import Contact

# Relative size of a side value that is rounding, not a side (f64 rounding is 1e-16).
_ROUNDING = 1e-12


def contact_curves(path):
    """The curves that must stay simple, ``shape=[2N − 2, n, 2]``: ``Γ_2 … Γ_N``, then the
    mid-blend of every step (``Γ_1`` is the caller's curve, fixed). NumPy or JAX arrays."""
    xp = jnp if isinstance(path, jax.Array) else np
    return xp.concatenate([path[1:], 0.5 * (path[1:] + path[:-1])])


def contact_crossings(path: np.ndarray) -> np.ndarray:
    """Crossing edge pairs of each contact curve of a path (NumPy, on the host: the check
    that decides whether the self-avoiding branch runs, and the final figures)."""
    return np.array([_curves.segment_crossings(curve) for curve in contact_curves(path)])


def _segment_distances(points, first, second, following):
    """Distances between edges ``first → following(first)`` and ``second → …`` of
    ``points`` (NumPy): 0 for edges that cross, else the nearest of an endpoint to the other
    edge."""

    def to_segment(point, start, end):
        edge = end - start
        along = np.sum((point - start) * edge, -1) / np.maximum(np.sum(edge * edge, -1), 1e-300)
        offset = point - start - np.clip(along, 0.0, 1.0)[:, None] * edge
        return np.linalg.norm(offset, axis=-1)

    def side(p, q, r):
        return np.sign(
            (q[:, 0] - p[:, 0]) * (r[:, 1] - p[:, 1]) - (q[:, 1] - p[:, 1]) * (r[:, 0] - p[:, 0])
        )

    a, b = points[first], points[following(first)]
    c, d = points[second], points[following(second)]
    crossing = (side(a, b, c) * side(a, b, d) < 0) & (side(c, d, a) * side(c, d, b) < 0)
    nearest = np.minimum.reduce(
        [to_segment(a, c, d), to_segment(b, c, d), to_segment(c, a, b), to_segment(d, a, b)]
    )
    return np.where(crossing, 0.0, nearest)


def build_contact(
    curves: np.ndarray,
    margin: float,
    trust: float,
    exclude: int,
    capacity: int,
    barrier_capacity: int,
    weight,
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
    """
    count, n, _ = curves.shape
    points = curves.reshape(-1, 2)
    index = np.arange(len(points))

    def following(i):
        return i - i % n + (i % n + 1) % n

    def apart(i, j, steps):
        gap = np.abs(i % n - j % n)
        return np.minimum(gap, n - gap) > steps

    longest = float(np.linalg.norm(points[following(index)] - points, axis=1).max())
    # Each curve shifted far from the others: one tree finds the pairs of all of them, and
    # no pair joins two curves.
    spread = 10.0 * (np.ptp(points, axis=0).max() + margin + 4 * trust + longest) + 1.0
    shifted = points + (np.arange(count).repeat(n) * spread)[:, None]
    tree = cKDTree(0.5 * (shifted + shifted[following(index)]))
    while True:
        reach = margin + 2 * trust
        pairs = tree.query_pairs(reach + longest, output_type="ndarray")
        first, second = pairs[:, 0], pairs[:, 1]
        keep = apart(first, second, 1)
        first, second = first[keep], second[keep]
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

    def padded(values, size):
        return jnp.asarray(np.pad(values, (0, size - len(values))), jnp.int32)

    def mask(used, size):
        return jnp.asarray(np.arange(size) < used, jnp.float64)

    return Contact(
        first=padded(first, capacity),
        first_end=padded(following(first), capacity),
        second=padded(second, capacity),
        second_end=padded(following(second), capacity),
        pair_valid=mask(len(first), capacity),
        near=padded(near, barrier_capacity),
        near_end=padded(following(near), barrier_capacity),
        other=padded(other, barrier_capacity),
        other_end=padded(following(other), barrier_capacity),
        near_valid=mask(len(near), barrier_capacity),
        reference=jnp.asarray(points),
        trust_sq=jnp.asarray(trust * trust, jnp.float64),
        margin_sq=jnp.asarray(margin * margin, jnp.float64),
        weight=jnp.asarray(weight, jnp.float64),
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


def barrier(curves: jax.Array, contact: Contact) -> jax.Array:
    """``Σ φ(d²/d̂²)`` over the barrier's candidates of ``contact``: each endpoint of either
    edge of a pair with the other edge (``curves``: ``[C, n, 2]``)."""
    points = curves.reshape(-1, 2)
    a, b = points[contact.near], points[contact.near_end]
    c, d = points[contact.other], points[contact.other_end]
    vertex = jnp.concatenate([a, b, c, d])
    start = jnp.concatenate([c, c, a, a])
    edge = jnp.concatenate([d - c, d - c, b - a, b - a])
    barred = jnp.tile(contact.near_valid, 4) > 0
    # Padding candidates have a zero edge: length 1 there keeps the gradient finite.
    length_sq = jnp.where(barred, jnp.sum(edge * edge, -1), 1.0)
    along = jnp.sum((vertex - start) * edge, -1) / jnp.maximum(length_sq, 1e-30)
    offset = vertex - start - jnp.clip(along, 0.0, 1.0)[:, None] * edge
    r = jnp.sum(offset * offset, -1) / contact.margin_sq
    active = barred & (r < 1.0)
    # Evaluated at 1 (where φ is 0) off the active set, so no division by a tiny r there.
    safe = jnp.where(active, jnp.maximum(r, 1e-300), 1.0)
    return jnp.sum(jnp.where(active, (1.0 - safe) ** 3 / safe, 0.0))
