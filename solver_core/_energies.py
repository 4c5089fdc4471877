# SPDX-License-Identifier: GPL-3.0-or-later
r"""The discrete metrics, path energy and end-fidelity term, in JAX.

The formulas are those of docs/method.md, "Energies" and "End condition" (the paper's
§4.1–§4.4).

All functions are pure and shape-polymorphic over leading axes: a ``curve`` is
``shape=[..., n, 2]``, a ``field`` on it the same, a ``path`` is ``shape=[N, n, 2]``.
Indices are periodic along the point axis; with ``closed=False`` (a static flag) the curves
are open polylines, their ``n − 1`` edges without the one from the last point back to the
first, and no difference wraps around (docs/method.md, "Open curves").
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
from jax.custom_derivatives import SymbolicZero

# Edge lengths are floored at this before dividing, so a collapsed edge gives a large but
# finite energy (reported as poor quality) rather than a NaN gradient.
_EDGE_FLOOR_SQ = 1e-30


def _forward(x: jax.Array) -> jax.Array:
    """Forward difference along the point axis: ``Δ⁺x_j = x_{j+1} − x_j``."""
    return jnp.roll(x, -1, axis=-2) - x


def _smoothed_norm(x: jax.Array, eps: jax.Array | float) -> jax.Array:
    r"""``|x|_ε = \sqrt{|x|² + ε²}`` over the last axis."""
    return jnp.sqrt(jnp.sum(x * x, axis=-1) + eps * eps)


def bv2_norm(
    curve: jax.Array,
    field: jax.Array,
    weights: jax.Array,
    eps: jax.Array | float,
    closed: bool = True,
):
    r"""ε-smoothed BV² norm of a field on a polygon (paper §4.2 and §4.4; docs/method.md).

    .. math::
        J_0 = \tfrac12 \sum_j |Δ^+γ_j|_{ε/n} (|v_j|_ε + |v_{j+1}|_ε),\quad
        J_1 = \sum_j |Δ^+v_j|_{ε/n},\quad
        J_2 = \sum_j \Bigl|\frac{Δ^+v_{j+1}}{|Δ^+γ_{j+1}|_{ε/n}}
              - \frac{Δ^+v_j}{|Δ^+γ_j|_{ε/n}}\Bigr|_ε

    and :math:`\|v\| = μ_0 J_0 + μ_1 J_1 + μ_2 J_2`.

    Args:
        curve: ``shape=[..., n, 2]``.
        field: ``shape=[..., n, 2]``, the velocity at each vertex.
        weights: ``shape=[3]``, ``(μ0, μ1, μ2)``.
        eps: smoothing; 0 gives the exact (non-smooth) norm.
        closed: ``False``: the open form, the sums over the ``n − 1`` edges (``J0``, ``J1``)
            and the ``n − 2`` interior vertices (``J2``).

    Returns:
        ``shape=[...]``, the norm (not squared).
    """
    if not closed:
        return _open_bv2_norm(curve, field, weights, eps)
    n = curve.shape[-2]
    edge_length = _smoothed_norm(_forward(curve), eps / n)
    speed = _smoothed_norm(field, eps)
    field_step = _forward(field)
    j0 = 0.5 * jnp.sum(edge_length * (speed + jnp.roll(speed, -1, axis=-1)), axis=-1)
    j1 = jnp.sum(_smoothed_norm(field_step, eps / n), axis=-1)
    derivative = field_step / edge_length[..., None]
    j2 = jnp.sum(_smoothed_norm(_forward(derivative), eps), axis=-1)
    return weights[0] * j0 + weights[1] * j1 + weights[2] * j2


def _open_bv2_norm(curve, field, weights, eps):
    """:func:`bv2_norm` of an open polyline: no term joins its last point to its first."""
    n = curve.shape[-2]
    edge_length = _smoothed_norm(jnp.diff(curve, axis=-2), eps / n)
    speed = _smoothed_norm(field, eps)
    field_step = jnp.diff(field, axis=-2)
    j0 = 0.5 * jnp.sum(edge_length * (speed[..., :-1] + speed[..., 1:]), axis=-1)
    j1 = jnp.sum(_smoothed_norm(field_step, eps / n), axis=-1)
    derivative = field_step / edge_length[..., None]
    j2 = jnp.sum(_smoothed_norm(jnp.diff(derivative, axis=-2), eps), axis=-1)
    return weights[0] * j0 + weights[1] * j1 + weights[2] * j2


def h2_norm_squared(curve: jax.Array, field: jax.Array, weights: jax.Array, closed: bool = True):
    r"""Squared H² (Sobolev) norm of a field on a polygon, by finite differences.

    .. math::
        Dv_j = Δ^+v_j/ℓ_j,\quad D^2v_j = (Dv_j − Dv_{j−1})/\bar ℓ_j,\quad
        \|v\|^2 = λ_0 \sum \bar ℓ_j |v_j|^2 + λ_1 \sum ℓ_j |Dv_j|^2
                + λ_2 \sum \bar ℓ_j |D^2v_j|^2

    with :math:`ℓ_j = |Δ^+γ_j|` and :math:`\bar ℓ_j = (ℓ_{j−1}+ℓ_j)/2`.

    Args:
        curve: ``shape=[..., n, 2]``.
        field: ``shape=[..., n, 2]``.
        weights: ``shape=[3]``, ``(λ0, λ1, λ2)``.
        closed: ``False``: the open form, ``n − 1`` edges, the endpoints' weights
            :math:`\bar ℓ` half their one edge, :math:`D^2v` at the ``n − 2`` interior
            vertices.

    Returns:
        ``shape=[...]``, the squared norm.
    """
    if not closed:
        return _open_h2_norm_squared(curve, field, weights)
    edge_length = jnp.sqrt(jnp.sum(_forward(curve) ** 2, axis=-1) + _EDGE_FLOOR_SQ)
    vertex_weight = 0.5 * (jnp.roll(edge_length, 1, axis=-1) + edge_length)
    first = _forward(field) / edge_length[..., None]
    second = (first - jnp.roll(first, 1, axis=-2)) / vertex_weight[..., None]
    l2 = jnp.sum(vertex_weight * jnp.sum(field**2, axis=-1), axis=-1)
    d1 = jnp.sum(edge_length * jnp.sum(first**2, axis=-1), axis=-1)
    d2 = jnp.sum(vertex_weight * jnp.sum(second**2, axis=-1), axis=-1)
    return weights[0] * l2 + weights[1] * d1 + weights[2] * d2


def _open_h2_norm_squared(curve, field, weights):
    """:func:`h2_norm_squared` of an open polyline: no term joins its last point to its first."""
    edge_length = jnp.sqrt(jnp.sum(jnp.diff(curve, axis=-2) ** 2, axis=-1) + _EDGE_FLOOR_SQ)
    no_edge = jnp.zeros_like(edge_length[..., :1])
    # An endpoint's weight is half of its one edge: the trapezoid rule on an open polyline.
    vertex_weight = 0.5 * (
        jnp.concatenate([no_edge, edge_length], -1) + jnp.concatenate([edge_length, no_edge], -1)
    )
    first = jnp.diff(field, axis=-2) / edge_length[..., None]
    second = jnp.diff(first, axis=-2) / vertex_weight[..., 1:-1, None]
    l2 = jnp.sum(vertex_weight * jnp.sum(field**2, axis=-1), axis=-1)
    d1 = jnp.sum(edge_length * jnp.sum(first**2, axis=-1), axis=-1)
    d2 = jnp.sum(vertex_weight[..., 1:-1] * jnp.sum(second**2, axis=-1), axis=-1)
    return weights[0] * l2 + weights[1] * d1 + weights[2] * d2


def step_speeds(
    path: jax.Array,
    metric: str,
    weights: jax.Array,
    eps: jax.Array | float,
    rule: str,
    closed: bool = True,
) -> jax.Array:
    """Metric speed ``‖v_i‖_{Γ_i}`` of each step of a path, ``shape=[N − 1]``.

    ``v_i = (Γ_{i+1} − Γ_i)/Δt`` with ``Δt = 1/(N − 1)``; the norm is taken at the midpoint
    curve ``(Γ_i + Γ_{i+1})/2`` (``rule="midpoint"``, symmetric) or at ``Γ_i``
    (``rule="left"``, the paper's choice).
    """
    squared = _step_speeds_squared(path, metric, weights, eps, rule, closed)
    return jnp.sqrt(squared)


def _step_speeds_squared(path, metric, weights, eps, rule, closed=True):
    steps = path.shape[0] - 1
    velocity = (path[1:] - path[:-1]) * steps
    base = 0.5 * (path[1:] + path[:-1]) if rule == "midpoint" else path[:-1]
    if metric == "bv2":
        return bv2_norm(base, velocity, weights, eps, closed) ** 2
    return h2_norm_squared(base, velocity, weights, closed)


def path_energy_jax(
    path: jax.Array,
    metric: str,
    weights: jax.Array,
    eps: jax.Array | float,
    rule: str,
    closed: bool = True,
) -> jax.Array:
    r"""Geodesic energy :math:`E(Γ) = Δt \sum_{i=1}^{N−1} \|v_i\|^2_{Γ_i}`."""
    steps = path.shape[0] - 1
    return jnp.sum(_step_speeds_squared(path, metric, weights, eps, rule, closed)) / steps


def _edge_midpoints_and_vectors(curve: jax.Array, closed: bool = True):
    """Edge midpoints and vectors, ``[n, 2]`` each. An open curve's edge from its last point
    back to its first is the zero vector (at the last point): as a current it weighs
    nothing, so every kernel sum keeps its ``n`` rows and blocks."""
    edges = _forward(curve)
    if not closed:
        real = (jnp.arange(curve.shape[-2]) < curve.shape[-2] - 1).astype(curve.dtype)
        edges = edges * real[:, None]
    return curve + 0.5 * edges, edges


def _kernel(squared_distance: jax.Array, sigma, delta) -> jax.Array:
    """Sum of a coarse and a fine Gaussian, ``k = e^{−d²/2σ²} + e^{−d²/2δ²}``."""
    return jnp.exp(squared_distance * (-0.5 / (sigma * sigma))) + jnp.exp(
        squared_distance * (-0.5 / (delta * delta))
    )


def _pairwise_squared_distance(a: jax.Array, b: jax.Array) -> jax.Array:
    """``|a_i − b_j|²``, ``shape=[len(a), len(b)]``.

    Summed by coordinate, each a ``[len(a), len(b)]`` plane: XLA's CPU loops vectorise
    these, where a sum over a trailing axis of two does not.
    """
    dx = a[:, 0][:, None] - b[:, 0][None, :]
    dy = a[:, 1][:, None] - b[:, 1][None, :]
    return dx * dx + dy * dy


def _pairwise_dots(a: jax.Array, b: jax.Array) -> jax.Array:
    """``⟨a_i, b_j⟩``, ``shape=[len(a), len(b)]``, by coordinate like the distances."""
    return a[:, 0][:, None] * b[:, 0][None, :] + a[:, 1][:, None] * b[:, 1][None, :]


def _block_inner(centres_a, edges_a, centres_b, edges_b, sigma, delta, kind):
    kernel = _kernel(_pairwise_squared_distance(centres_a, centres_b), sigma, delta)
    dots = _pairwise_dots(edges_a, edges_b)
    if kind == "varifold":
        lengths = jnp.linalg.norm(edges_a, axis=-1)[:, None] * jnp.linalg.norm(edges_b, axis=-1)
        dots = dots * dots / jnp.maximum(lengths, 1e-300)
    return jnp.sum(kernel * dots)


# Above this many kernel entries the inner product is summed in blocks of rows, each
# recomputed in the backward pass, so memory stays O(n · block) instead of O(n²).
_DENSE_LIMIT = 1024 * 1024
_BLOCK_ROWS = 256


def kernel_inner(
    a: jax.Array, b: jax.Array, sigma, delta, kind: str = "currents", closed: bool = True
) -> jax.Array:
    r"""Kernel inner product of two polygons seen as currents (or varifolds).

    .. math::
        ⟨γ, λ⟩ = \sum_i \sum_j k(c_i, d_j)\, ⟨Δ^+γ_i, Δ^+λ_j⟩

    with :math:`c_i, d_j` the edge midpoints. The varifold variant replaces
    :math:`⟨τ, η⟩` by :math:`⟨τ, η⟩^2/(|τ||η|)`, which ignores orientation.

    Args:
        a: ``shape=[n, 2]``; b: ``shape=[m, 2]``.
        closed: ``False``: both are open polylines (``n − 1`` and ``m − 1`` edges).
    """
    centres_a, edges_a = _edge_midpoints_and_vectors(a, closed)
    centres_b, edges_b = _edge_midpoints_and_vectors(b, closed)
    rows = a.shape[0]
    if rows * b.shape[0] <= _DENSE_LIMIT or rows % _BLOCK_ROWS != 0:
        return _block_inner(centres_a, edges_a, centres_b, edges_b, sigma, delta, kind)

    @jax.checkpoint
    def block(args):
        ca, ea = args
        return _block_inner(ca, ea, centres_b, edges_b, sigma, delta, kind)

    shape = (rows // _BLOCK_ROWS, _BLOCK_ROWS, 2)
    return jnp.sum(jax.lax.map(block, (centres_a.reshape(shape), edges_a.reshape(shape))))


def _reference_fidelity(curve, target, target_self, sigma, delta, kind, closed=True):
    """The fidelity by plain autodiff-able sums: its derivative in anything but the curve."""
    return (
        kernel_inner(curve, curve, sigma, delta, kind, closed)
        + target_self
        - 2.0 * kernel_inner(curve, target, sigma, delta, kind, closed)
    )


def _rows(
    centres,
    edges,
    others,
    other_edges,
    value_signs,
    gradient_signs,
    sigma,
    delta,
    kind,
    gradient=True,
):
    r"""Value and gradient (in ``centres``, ``edges``) of :math:`\sum_{ij} s_j k_{ij} d_{ij}`.

    ``d_ij`` is ``⟨e_i, f_j⟩`` (currents) or ``⟨e_i, f_j⟩²/(|e_i||f_j|)`` (varifolds); the
    value and the gradient weigh column ``j`` by their own signs ``s_j``. Every ``[rows, m]``
    matrix is an elementwise product, and every sum over ``j`` a product with an ``[m, k]``
    matrix that folds in the column's sign and factors: XLA fuses the elementwise terms into
    a few passes, and its matrix products sum in vector registers, where a plain reduction
    over ``j`` adds one term after another (and autodiff of the same sum keeps a dozen
    ``[rows, m]`` intermediates for its backward pass). With ``gradient=False`` only the
    value. ``tools/bench_against.py REV --evaluation`` times it (currents) against an earlier
    version.
    """
    squared = _pairwise_squared_distance(centres, others)
    coarse_rate, fine_rate = -0.5 / (sigma * sigma), -0.5 / (delta * delta)
    coarse = jnp.exp(squared * coarse_rate)
    fine = jnp.exp(squared * fine_rate)
    kernel = coarse + fine
    slope = coarse * coarse_rate + fine * fine_rate  # d k / d(squared distance)
    dots = _pairwise_dots(edges, other_edges)
    if kind == "varifold":
        # terms_ij = dots_ij² / (|e_i||f_j|): 1/|f_j| joins the column weights, 1/|e_i|
        # scales each row's sums.
        norms, other_norms = _safe_norms(edges), _safe_norms(other_edges)
        squares = dots * dots
        value = jnp.sum((kernel * squares) @ (value_signs / other_norms) / norms)
        if not gradient:
            return value, None, None
        column = gradient_signs / other_norms
        # ∂ terms_ij / ∂e_i = 2 ⟨e_i,f_j⟩ f_j /(|e_i||f_j|) − terms_ij e_i / |e_i|²
        towards = (kernel * dots) @ (column[:, None] * other_edges)
        along = (kernel * squares) @ column / norms
        grad_edges = (2.0 * towards - along[:, None] * edges / norms[:, None]) / norms[:, None]
        weighted, row_scale = slope * squares, 1.0 / norms[:, None]
    else:
        value = jnp.sum((kernel * dots) @ value_signs)
        if not gradient:
            return value, None, None
        column = gradient_signs
        grad_edges = kernel @ (column[:, None] * other_edges)
        weighted, row_scale = slope * dots, 1.0
    # ∂ squared_ij / ∂c_i = 2 (c_i − d_j): the sums over j of slope · terms and of it times
    # d_j, in one product.
    with_ones = jnp.concatenate([others, jnp.ones_like(others[:, :1])], axis=1)
    moments = (weighted @ (column[:, None] * with_ones)) * row_scale
    grad_centres = 2.0 * (centres * moments[:, 2:] - moments[:, :2])
    return value, grad_centres, grad_edges


def _row_block(rows: int, columns: int) -> int:
    """Rows per block: ``rows`` halved while a block has more than ``_DENSE_LIMIT`` entries.

    Halving stops at an odd count (or 8 rows), so a power-of-two ``rows`` gets blocks within
    the limit, and an odd one stays in a single block (the dense sums).
    """
    block = rows
    while block * columns > _DENSE_LIMIT and block % 2 == 0 and block > 8:
        block //= 2
    return block


def _safe_norms(edges):
    return jnp.maximum(jnp.linalg.norm(edges, axis=-1), 1e-300)


def _fidelity_value_and_gradient(curve, target, sigma, delta, kind, gradient=True, closed=True):
    """``H(curve, target) − ⟨target, target⟩`` and its gradient in ``curve``'s vertices.

    One pass of the curve's edges against the curve's and the target's together: the value
    weighs them ``1`` and ``−2``; the gradient ``2`` (the self term is symmetric, so both of
    its factors contribute) and ``−2``. With ``gradient=False`` the gradient is ``None``.
    ``closed=False``: open polylines, whose last edge slot is the zero edge (no vertex
    moves it, so its gradient is dropped).
    """
    centres, edges = _edge_midpoints_and_vectors(curve, closed)
    target_centres, target_edges = _edge_midpoints_and_vectors(target, closed)
    n, m = curve.shape[0], target.shape[0]
    others = jnp.concatenate([centres, target_centres])
    other_edges = jnp.concatenate([edges, target_edges])
    own = jnp.arange(n + m) < n
    value_signs = jnp.where(own, 1.0, -2.0).astype(curve.dtype)
    gradient_signs = jnp.where(own, 2.0, -2.0).astype(curve.dtype)

    def rows(row_centres, row_edges):
        return _rows(row_centres, row_edges, others, other_edges, value_signs, gradient_signs,
                     sigma, delta, kind, gradient)  # fmt: skip

    block = _row_block(n, n + m)
    if block == n:
        value, grad_c, grad_e = rows(centres, edges)
    else:
        # Blocks of rows, one at a time: memory O(block · (n + m)) for long curves.
        shape = (n // block, block, 2)
        blocks = (centres.reshape(shape), edges.reshape(shape))
        if not gradient:
            return jnp.sum(jax.lax.map(lambda pair: rows(*pair)[0], blocks)), None
        values, grad_c, grad_e = jax.lax.map(lambda pair: rows(*pair), blocks)
        value, grad_c, grad_e = jnp.sum(values), grad_c.reshape(n, 2), grad_e.reshape(n, 2)
    if not gradient:
        return value, None
    if not closed:
        # The open curve's zero edge slot is a constant, not a function of its vertices.
        real = (jnp.arange(n) < n - 1).astype(curve.dtype)[:, None]
        grad_c, grad_e = grad_c * real, grad_e * real
    # Back to vertices: c_i = (γ_i + γ_{i+1})/2 and e_i = γ_{i+1} − γ_i, so vertex i
    # meets edges i − 1 and i.
    previous_c, previous_e = jnp.roll(grad_c, 1, axis=0), jnp.roll(grad_e, 1, axis=0)
    return value, 0.5 * (grad_c + previous_c) + previous_e - grad_e


@functools.partial(jax.custom_jvp, nondiff_argnums=(5, 6))
def fidelity_jax(
    curve, target, target_self, sigma, delta, kind: str = "currents", closed: bool = True
):
    r"""Squared RKHS distance :math:`H(γ, λ) = ⟨γ,γ⟩ + ⟨λ,λ⟩ − 2⟨γ,λ⟩`.

    ``target_self`` is :math:`⟨λ, λ⟩`, a constant computed once per solve. Differentiable
    in every argument but ``kind``; its derivative in ``curve`` (all the solver needs) is
    computed with the value in one fused pass (:func:`_fidelity_value_and_gradient`), and
    the value alone by the same sums, so that a line search compares like with like.
    ``closed=False``: both curves are open polylines.
    """
    value, _ = _fidelity_value_and_gradient(
        curve, target, sigma, delta, kind, gradient=False, closed=closed
    )
    return value + target_self


@functools.partial(fidelity_jax.defjvp, symbolic_zeros=True)
def _fidelity_jvp(kind, closed, primals, tangents):
    curve, target, target_self, sigma, delta = primals
    d_curve, d_target, d_self, d_sigma, d_delta = tangents
    value, gradient = _fidelity_value_and_gradient(curve, target, sigma, delta, kind, closed=closed)
    value = value + target_self
    tangent = jnp.zeros_like(value)
    if not isinstance(d_curve, SymbolicZero):
        tangent = tangent + jnp.sum(gradient * d_curve)
    if not isinstance(d_self, SymbolicZero):
        tangent = tangent + d_self
    if not all(isinstance(t, SymbolicZero) for t in (d_target, d_sigma, d_delta)):
        # Derivatives in the target or the kernel widths: rare, so by plain autodiff.
        def others(target, sigma, delta):
            return _reference_fidelity(curve, target, target_self, sigma, delta, kind, closed)

        def dense(t, like):
            return jnp.zeros_like(like) if isinstance(t, SymbolicZero) else t

        tangent = (
            tangent
            + jax.jvp(
                others,
                (target, sigma, delta),
                (dense(d_target, target), dense(d_sigma, sigma), dense(d_delta, delta)),
            )[1]
        )
    return value, tangent
