# SPDX-License-Identifier: GPL-3.0-or-later
r"""The preconditioner: the linear change of variables in which L-BFGS converges fast.

Promises: :func:`precondition` maps the optimiser's variables to the free curves (in a jitted
objective) and :func:`precondition_inverse` maps free curves back (on the host), both by the
:class:`._problem.Scales` that :func:`preconditioner` builds from the curves' sizes and the
metric (docs/method.md, "Preconditioning"); :func:`end_stiffening` measures how much the
end fidelity stiffens the end curve's smoothest modes, for the relaxed problem's model;
:func:`slide_scale` is the sliding end's change of variables, from the band of the energy's
Hessian in the end's arc-length positions (:func:`position_curvature`,
:func:`banded_hessian`). Nothing here changes the problem: only how it is parametrised.

Along a closed curve the modes are Fourier modes (FFT); along an open one (``closed=False``)
they are the cosine modes of the orthonormal DCT-II, the eigenvectors of a second difference
with free ends, as the Fourier modes are of a periodic one (docs/method.md, "Open curves").
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import jax.scipy.fft
import numpy as np
import scipy.fft

from . import _curves
from ._energies import fidelity_jax, path_energy_jax
from ._jit import f64, host_jit
from ._options import SolverOptions
from ._problem import Fidelity, Problem, Scales


def mix_in_time(spectrum, low, shared, xp):
    """``T_ω^{-1/2}`` (or its inverse) applied to each Fourier mode of ``shape=[N-1, W, 2]``.

    Only the smoothest modes (``low``, one matrix each) can differ; the rest share one.
    ``xp`` is ``jax.numpy`` or ``numpy``.
    """
    count = low.shape[0]
    smooth = xp.einsum("wij,jwc->iwc", low, spectrum[:, :count])
    fine = xp.einsum("ij,jwc->iwc", shared, spectrum[:, count:])
    return xp.concatenate([smooth, fine], axis=1)


def _to_modes(curves, closed: bool, xp):
    """The curves' modes along the point axis: Fourier (closed) or cosine (open)."""
    if closed:
        return xp.fft.rfft(curves, axis=-2)
    dct = jax.scipy.fft.dct if xp is jnp else scipy.fft.dct
    return dct(curves, type=2, axis=-2, norm="ortho")


def _from_modes(spectrum, n: int, closed: bool, xp):
    """The inverse of :func:`_to_modes`, ``n`` points per curve."""
    if closed:
        return xp.fft.irfft(spectrum, n=n, axis=-2)
    idct = jax.scipy.fft.idct if xp is jnp else scipy.fft.idct
    return idct(spectrum, type=2, axis=-2, norm="ortho")


def precondition(variables: jax.Array, data: Problem, closed: bool = True) -> jax.Array:
    """The free curves from the optimiser's variables: ``free = A^{-1/2} (T_ω^{-1/2} ⊗ I) y``.

    ``T_ω`` is the energy's coupling in time (a second difference), per Fourier mode ``ω``
    along the curves (the relaxed problem's end fidelity stiffens the end's smoothest
    modes), and ``A`` block-diagonal, one circulant model per curve of its coupling along
    the curve, at that curve's edge length (see :func:`preconditioner`). In these
    variables the Hessian is close to a multiple of the identity, so L-BFGS needs tens of
    iterations where it needed thousands: the raw problem's condition number grows like
    ``n⁴``.

    While the end slides, its slot holds arc-length positions (first column) and has a
    change of variables of its own, ``end_matrix`` (see :func:`slide_scale`).

    ``closed=False``: open curves, whose modes are cosine modes (``data.scales`` built by
    :func:`preconditioner` with ``opts.closed`` false).
    """
    n = variables.shape[-2]
    # The coupling in time is per mode: in relaxed stages the end fidelity stiffens the end
    # curve's smoothest modes (see preconditioner).
    spectrum = mix_in_time(
        _to_modes(variables, closed, jnp), data.scales.time_scale_low, data.scales.time_scale, jnp
    )
    free = _from_modes(spectrum * data.scales.space_scale[:, :, None], n, closed, jnp)
    end_scale = data.end_matrix  # a matrix, or a vector (diagonal) for long curves (static)
    # While sliding, the end slot is decoupled in time: its variables are its own.
    if end_scale.ndim == 2:
        positions = end_scale @ variables[-1][:, 0]
    else:
        positions = end_scale * variables[-1][:, 0]
    slid = jnp.stack([positions, jnp.zeros_like(positions)], axis=-1)
    end = data.end_slide * slid + (1.0 - data.end_slide) * free[-1]
    return free.at[-1].set(end)


def mean_edges(curves: np.ndarray, closed: bool = True) -> np.ndarray:
    """Mean edge length of each curve of ``shape=[k, n, 2]`` (closed, or open: its
    ``n − 1`` edges)."""
    if not closed:
        return np.linalg.norm(np.diff(curves, axis=1), axis=-1).mean(axis=1)
    return np.linalg.norm(np.roll(curves, -1, axis=1) - curves, axis=-1).mean(axis=1)


def preconditioner(
    curves: np.ndarray, opts: SolverOptions, exact_ends: bool, end_stiffening=None
) -> Scales:
    """The linear change of variables of :func:`precondition`, and its inverse.

    Along curve ``i`` (``curves[i]`` is the path's curve ``Γ_{i+2}``, the one held by the
    optimiser's slot ``i``), the energy of a Fourier mode ``ω`` of a velocity field on a
    polygon with uniform edge ``h_i`` scales like (``s = 4 sin²(ω/2)``, the symbol of ``Δ⁺``)

    - H²: ``λ0 + λ1 s/h² + λ2 s²/h⁴`` (exact for a straight, uniformly sampled curve);
    - BV²: ``(μ0 + μ1 √s/h + μ2 s/h²)²`` (the squared norm of a mode of the L¹-type norm).

    Each curve gets its own ``h_i``: an in-between that has grown to three times the size
    of the ends is 81 times softer in its finest H² modes, and one shared ``h`` left those
    modes so badly scaled that L-BFGS crept for a thousand iterations.

    In time, ``Δt Σ |Γ_{i+1} − Γ_i|²/Δt²`` couples neighbours by a second difference ``T``:
    with the start fixed and the end free (relaxed stages), or both fixed (exact ends; the
    end slot is then ignored by the objective, or holds positions, and is decoupled).

    In relaxed stages the end fidelity adds to the end curve's own block: by a factor
    ``1 + r_ω`` of it, ``end_stiffening[ω] = r_ω`` measured for the smoothest modes
    (:func:`end_stiffness`; translations of the end are thousands of times stiffer than
    the energy alone says). The model per mode is then
    ``D^{1/2} (T + r_ω T_NN e eᵀ) D^{1/2}`` with ``D`` the curves' symbols, and the change
    of variables ``D^{-1/2} (T + r_ω T_NN e eᵀ)^{-1/2}``.

    Open curves (``opts.closed`` false) have the same symbols at the cosine modes
    ``k = 0 … n − 1``, ``s = 4 sin²(πk/2n)``: the eigenvalues of a second difference with
    free ends, whose eigenvectors those modes are.
    """
    n, steps = opts.points, opts.steps
    h = mean_edges(curves, opts.closed)[:, None]
    if opts.closed:
        s = 4.0 * np.sin(np.pi * np.arange(n // 2 + 1) / n) ** 2
    else:
        s = 4.0 * np.sin(0.5 * np.pi * np.arange(n) / n) ** 2
    w0, w1, w2 = opts.weights
    if opts.metric == "h2":
        symbol = w0 + w1 * s / h**2 + w2 * s**2 / h**4
    else:
        symbol = (w0 + w1 * np.sqrt(s) / h + w2 * s / h**2) ** 2
    # A metric without an order-0 term does not see translations; the end fidelity does.
    # Give such modes the scale of the softest non-constant one instead of infinity.
    floor = symbol[:, 1:2] if n > 2 else symbol.max(axis=1, keepdims=True)
    symbol = np.maximum(symbol, floor * 1e-2)
    symbol = symbol / symbol[:, :1]
    coupling = 2.0 * np.eye(steps - 1) - np.eye(steps - 1, k=1) - np.eye(steps - 1, k=-1)
    if exact_ends:
        coupling[-1, :] = coupling[:, -1] = 0.0
    coupling[-1, -1] = 1.0
    if not opts.precondition:
        # The plain problem (to measure what preconditioning buys): identity maps.
        symbol, coupling = np.ones_like(symbol), np.eye(steps - 1)
    # Modes 0 … _STIFF_MODES get a coupling each (stiffened in the relaxed problem), the
    # finer modes share the plain one.
    stiffening = np.zeros(_STIFF_MODES + 1)
    if end_stiffening is not None and opts.precondition and not exact_ends:
        stiffening[: len(end_stiffening)] = end_stiffening
    couplings = np.concatenate([coupling[None], np.repeat(coupling[None], len(stiffening), 0)])
    couplings[1:, -1, -1] *= 1.0 + stiffening
    values, vectors = np.linalg.eigh(couplings)
    scales = np.einsum("wik,wk,wjk->wij", vectors, values**-0.5, vectors)
    inverses = np.einsum("wik,wk,wjk->wij", vectors, values**0.5, vectors)
    return Scales(
        space_scale=f64(symbol**-0.5),
        space_scale_inverse=f64(symbol**0.5),
        time_scale=f64(scales[0]),
        time_scale_inverse=f64(inverses[0]),
        time_scale_low=f64(scales[1:]),
        time_scale_low_inverse=f64(inverses[1:]),
        edge_scale=f64(h[:, 0]),
    )


def precondition_inverse(free: np.ndarray, data: Problem, closed: bool = True) -> np.ndarray:
    """The optimiser's variables for given free curves (inverse of :func:`precondition`)."""
    n = free.shape[-2]
    scale_inverse = np.asarray(data.scales.space_scale_inverse)[:, :, None]
    spectrum = _to_modes(free, closed, np) * scale_inverse
    spectrum = mix_in_time(
        spectrum,
        np.asarray(data.scales.time_scale_low_inverse),
        np.asarray(data.scales.time_scale_inverse),
        np,
    )
    variables = _from_modes(spectrum, n, closed, np)
    if float(data.end_slide) > 0:
        # The end slot holds positions, decoupled in time: its variables are its own.
        end_scale = np.asarray(data.end_matrix)
        if end_scale.ndim == 2:
            positions = np.linalg.solve(end_scale, free[-1][:, 0])
        else:
            positions = free[-1][:, 0] / end_scale
        variables[-1] = np.stack([positions, np.zeros_like(positions)], axis=-1)
    return variables


@functools.cache
def position_curvature(metric: str, rule: str, closed: bool = True):
    """Jitted band of the path energy's Hessian in the sliding end's arc-length positions.

    A point at arc length ``s`` on a segment with unit tangent ``t`` moves by ``t ds``, so
    the Hessian in positions is ``tᵢᵀ H_ij t_j`` with ``H`` the Hessian in the end's
    points. The H² energy couples points at most two apart (second differences along the
    curve), so probing every fifth point at once gives disjoint columns per product: five
    Hessian-vector products (one more per point left over when ``n`` is not a multiple of
    five, so that no colour meets itself across the closing edge) give the band exactly.
    The BV² norm is squared, and its rank-one part adds a little of every same-coloured
    point to each entry: close enough for a preconditioner (``test_preconditioner``).

    Returns ``products[c, i] = Σ_{j of colour c} tᵢᵀ H_ij t_j``; :func:`banded_hessian`
    reads the band from it.
    """

    def curvature(path, tangents, weights, eps):
        def gradient(end):
            energy = functools.partial(path_energy_jax, metric=metric, weights=weights, eps=eps,
                                       rule=rule, closed=closed)  # fmt: skip
            return jax.grad(lambda end: energy(path.at[-1].set(end)))(end)

        colours = _colours(path.shape[1])
        masks = colours[None, :] == np.arange(colours.max() + 1)[:, None]
        probes = jnp.asarray(masks, path.dtype)[:, :, None] * tangents[None]
        # Central differences of the gradient, batched: a reverse-mode graph compiles in a
        # fraction of the time of forward-over-reverse products, and a preconditioner
        # needs no more than their ~1e-8 relative accuracy.
        step = 1e-5 * jnp.mean(jnp.linalg.norm(jnp.roll(path[-1], -1, 0) - path[-1], axis=-1))
        ends = path[-1][None] + step * jnp.concatenate([probes, -probes])
        gradients = jax.vmap(gradient)(ends)
        count = probes.shape[0]
        products = (gradients[:count] - gradients[count:]) / (2.0 * step)
        return jnp.sum(products * tangents[None], axis=-1)

    return host_jit(curvature)


# The end fidelity's stiffening of the end curve is measured for its Fourier modes up to this
# one: translations and the first mode are thousands of times stiffer than the energy alone
# says; correcting finer modes too changes little, and costs probes.
_STIFF_MODES = 1


@functools.cache
def end_stiffness(metric: str, rule: str, kind: str, closed: bool = True):
    """Jitted ``r_ω``: the end fidelity's curvature over the energy's, per smooth mode.

    Each mode ``ω ≤ _STIFF_MODES`` of a displacement of the end curve is probed along x
    and y, as a cosine and (for ``ω > 0``) a sine; the curvatures ``uᵀ H u`` of the
    weighted fidelity and of the path energy in the end curve come from central differences
    of their gradients, one probe at a time (``lax.map``: memory of one gradient). A metric
    without an order-0 weight does not see translations: like the curve model's symbol,
    the energy's curvature of mode 0 is floored at 1e-2 of mode 1's.
    """

    def stiffness(path, weights, eps, fidelity_weight, terms):
        n = path.shape[1]
        angles = 2.0 * np.pi * np.arange(n) / n
        probes, modes = [], []
        for mode in range(_STIFF_MODES + 1):
            waves = [np.cos(mode * angles)] + ([np.sin(mode * angles)] if mode else [])
            for wave in waves:
                for axis in (0, 1):
                    probe = np.zeros((n, 2))
                    probe[:, axis] = wave
                    probes.append(probe / np.linalg.norm(probe))
                    modes.append(mode)
        probes = jnp.asarray(np.stack(probes))
        # Averages over each mode's probes.
        average = np.asarray(np.arange(_STIFF_MODES + 1)[:, None] == np.asarray(modes)[None])
        average = jnp.asarray(average / average.sum(axis=1, keepdims=True))

        def energy(end):
            full = path.at[-1].set(end)
            return path_energy_jax(full, metric, weights, eps, rule, closed)

        def fidelity(end):
            return fidelity_weight * fidelity_jax(
                end, terms.target, terms.target_self, terms.sigma, terms.delta, kind, closed
            )

        end = path[-1]
        step = 1e-5 * jnp.mean(jnp.linalg.norm(jnp.roll(end, -1, 0) - end, axis=-1))

        def curvatures(probe):
            def along(function):
                ahead = jax.grad(function)(end + step * probe)
                behind = jax.grad(function)(end - step * probe)
                return jnp.sum((ahead - behind) * probe) / (2.0 * step)

            return along(energy), along(fidelity)

        energies, fidelities = jax.lax.map(curvatures, probes)
        energies, fidelities = average @ energies, average @ fidelities
        floor = 1e-2 * energies[1] if _STIFF_MODES >= 1 else 1e-300
        energies = jnp.maximum(energies, jnp.maximum(floor, 1e-300))
        return fidelities / energies

    return host_jit(stiffness)


def end_stiffening(
    path: np.ndarray, weights, eps, fidelity_weight, terms: Fidelity, opts: SolverOptions
) -> np.ndarray:
    """The measured ``r_ω`` of :func:`preconditioner` at ``path`` (:func:`end_stiffness`),
    finite and not negative (the fidelity is not convex everywhere)."""
    measure = end_stiffness(opts.metric, opts.rule, opts.fidelity, opts.closed)
    ratios = np.asarray(measure(f64(path), weights, eps, fidelity_weight, terms))
    return np.clip(np.nan_to_num(ratios, nan=0.0, posinf=1e8), 0.0, 1e8)


def _colours(n: int) -> np.ndarray:
    """Colour of each of ``n`` cyclic points: points of one colour are 5 or more apart."""
    regular = n - n % 5
    return np.where(np.arange(n) < regular, np.arange(n) % 5, 5 + np.arange(n) - regular)


def banded_hessian(products: np.ndarray, closed: bool = True) -> np.ndarray:
    """The five-diagonal band from :func:`position_curvature`'s products: cyclic for a
    closed curve, not wrapping for an open one (its ends are not neighbours)."""
    n = products.shape[1]
    colours = _colours(n)
    band = np.zeros((n, n))
    rows = np.arange(n)
    for offset in range(-2, 3):
        if closed:
            rows_in, columns = rows, (rows + offset) % n
        else:
            rows_in = rows[(rows + offset >= 0) & (rows + offset < n)]
            columns = rows_in + offset
        band[rows_in, columns] = products[colours[columns], rows_in]
    return 0.5 * (band + band.T)


def inverse_square_root(matrix: np.ndarray) -> np.ndarray:
    """``M^{-1/2}`` of a symmetric matrix, its eigenvalues floored at 1e-4 of their median.

    Pinned points have zero rows and the energy is not convex everywhere: the floor keeps
    the change of variables finite there (those directions are then merely not rescaled
    well, which L-BFGS absorbs).
    """
    values, vectors = np.linalg.eigh(matrix)
    floor = 1e-4 * np.median(np.abs(values))
    return (vectors * np.maximum(values, floor) ** -0.5) @ vectors.T


# Up to this many points the sliding end's change of variables is a dense matrix; above, its
# diagonal (see slide_scale).
DENSE_SLIDE_POINTS = 1024


def end_identity(points: int) -> np.ndarray:
    """The sliding end's change of variables before a slide: the identity."""
    return np.eye(points) if points <= DENSE_SLIDE_POINTS else np.ones(points)


def slide_scale(
    path: np.ndarray, data: Problem, target_polygon: np.ndarray, opts: SolverOptions
) -> np.ndarray:
    """The sliding end's change of variables ``P`` (``positions = P y``), at ``path``.

    The energy's Hessian in the positions is a fourth-order difference along each
    stretch between pinned corners (or around the whole curve on a target without
    corners), stiff near the corners: its band ``B`` (:func:`position_curvature`), as
    ``P = B^{-1/2}``, scales every collective mode of a stretch at once. For H² the band
    is the Hessian itself; the BV² norm is squared, so its Hessian has a rank-one part
    the colouring reads only in part (method.md, "The slide's preconditioner"). Above
    ``DENSE_SLIDE_POINTS`` points only the band's diagonal is kept: a vector. The solver
    multiplies it by the balance against the interior (:func:`._objective.slide_balance`).
    """
    pinned = np.asarray(data.corner_mask)
    positions = np.asarray(data.corner_positions)
    tangents = _curves.tangents_at_arclength(target_polygon, positions, opts.closed)
    tangents = tangents * (1.0 - pinned)[:, None]  # pinned points do not move
    curvature = position_curvature(opts.metric, opts.rule, opts.closed)
    products = np.asarray(curvature(f64(path), f64(tangents), data.weights, data.eps))
    if opts.points <= DENSE_SLIDE_POINTS:
        return inverse_square_root(banded_hessian(products, opts.closed))
    # An n × n matrix would cost O(n²) memory and time per evaluation: keep the band's
    # diagonal alone (a Jacobi scale), read straight off the products.
    n = products.shape[1]
    diagonal = products[_colours(n), np.arange(n)]
    return np.maximum(diagonal, 1e-4 * np.median(np.abs(diagonal))) ** -0.5
