# SPDX-License-Identifier: GPL-3.0-or-later
"""Where a solve starts: the target's start point and the initial path.

Promises: :func:`match_ends` rolls the resampled target so that its first point corresponds
to the source's (and gives the rotation between them when asked); for open curves
:func:`match_direction` keeps the target or its reverse, whichever the source's ends match
best; :func:`initial_path` is
the starting guess from there (docs/method.md, "Initialisation"). Both are deterministic
functions of their inputs.
"""

from __future__ import annotations

import functools

import jax
import numpy as np

from . import _curves
from ._energies import path_energy_jax
from ._jit import f64, host_jit
from ._options import SolverOptions

# How many of the best-correlated start points `match="energy"` compares by path energy.
_CANDIDATE_SHIFTS = 64


def match_ends(start: np.ndarray, target: np.ndarray, opts: SolverOptions):
    """The target rolled to the start point that corresponds to ``start[0]``, and the angle.

    The FFT cross-correlation (docs/method.md, "Initialisation") ranks every cyclic shift in ``O(n
    log n)``, but the best-correlated shift is not always a good correspondence: on the articulated
    arm at 10 × 256 it gives a linear path of 2.6 times the BV² energy of the cheapest one, and the
    solve then keeps the twist (docs/method.md, "Initialisation"). With ``match="energy"`` the
    best-ranked candidates are compared by the energy of their linear paths, in the solve's own
    metric, and the cheapest is kept.

    Open curves have no start point to choose: :func:`match_direction` instead.
    """
    if not opts.closed:
        return match_direction(start, target, opts)[:2]
    count = _CANDIDATE_SHIFTS if opts.match == "energy" else 1
    shifts, angles = _curves.cyclic_shift_candidates(start, target, opts.align_rotation, count)
    if len(shifts) > 1:
        # rolled[k] is np.roll(target, -shifts[k], axis=0): every candidate in one stack.
        rolled = target[(np.arange(len(target))[None, :] + shifts[:, None]) % len(target)]
        paths = initial_path(start, rolled, opts.steps, "linear", angles)
        eps = opts.eps if opts.metric == "bv2" else 0.0
        energies = np.asarray(
            _candidate_energies(opts.metric, opts.rule)(f64(paths), f64(opts.weights), f64(eps))
        )
        best = int(np.argmin(np.where(np.isfinite(energies), energies, np.inf)))
        shifts, angles = shifts[best:], angles[best:]
    return np.roll(target, -int(shifts[0]), axis=0), float(angles[0])


def match_direction(start: np.ndarray, target: np.ndarray, opts: SolverOptions):
    """An open target as it is or reversed (its last point first), the angle, and whether
    it was reversed.

    An open curve's ends must go to the other's ends, so the only correspondences are the two
    directions. They are ranked as the closed curves' start points are (:func:`match_ends`):
    by the correlation of the centred curves at no shift (its real part, or its modulus with
    ``align_rotation``), and with ``match="energy"`` by the energy of the two linear paths.
    On a tie the target is kept as given.
    """
    candidates = np.stack([target, target[::-1]])
    a = _as_complex(start - start.mean(axis=0))
    b = _as_complex(candidates - candidates.mean(axis=1, keepdims=True))
    correlation = np.sum(np.conj(a)[None] * b, axis=1)
    angles = np.angle(correlation) if opts.align_rotation else np.zeros(2)
    if opts.match == "energy":
        paths = initial_path(start, candidates, opts.steps, "linear", angles)
        eps = opts.eps if opts.metric == "bv2" else 0.0
        energies = _candidate_energies(opts.metric, opts.rule, False)(
            f64(paths), f64(opts.weights), f64(eps)
        )
        score = -np.where(np.isfinite(energies), np.asarray(energies), np.inf)
    else:
        score = np.abs(correlation) if opts.align_rotation else correlation.real
    best = int(np.argmax(score))  # the first on a tie: the target as given
    return candidates[best], float(angles[best]), best == 1


def _as_complex(points: np.ndarray) -> np.ndarray:
    return points[..., 0] + 1j * points[..., 1]


@functools.cache
def _candidate_energies(metric: str, rule: str, closed: bool = True):
    def energies(paths, weights, eps):
        def one(path):
            return path_energy_jax(path, metric, weights, eps, rule, closed)

        # A few paths at a time: memory stays small for long curves and many steps.
        return jax.lax.map(one, paths, batch_size=8)

    return host_jit(energies)


def initial_path(
    start: np.ndarray, target: np.ndarray, steps: int, init: str, angle: float | np.ndarray
) -> np.ndarray:
    """The starting guess (docs/method.md, "Initialisation"), ``shape=[..., steps, n, 2]``.

    ``"constant"``: every curve is the source. ``"linear"``: the natural bijection, a blend
    of the shapes about a moving centre; with a rotation ``angle`` the blend also turns, so a
    rotated copy is not squashed through its centre on the way. For ``"linear"``, ``target``
    may be a stack ``shape=[k, n, 2]`` with ``angle`` of ``shape=[k]``: one path each (the
    candidates of :func:`match_ends`, the same numbers as one call per candidate).
    """
    times = np.linspace(0.0, 1.0, steps)[:, None, None]
    if init == "constant":
        return np.broadcast_to(start, (steps, *start.shape)).copy()
    angle = np.asarray(angle)
    start_centre = start.mean(axis=0)
    target_centre = target.mean(axis=-2, keepdims=True)[..., None, :, :]  # [..., 1, 1, 2]
    start_shape = start - start_centre
    target_shape = _curves.rotate(target - target_centre[..., 0, :, :], -angle[..., None])
    # From here on, arrays are [..., steps, n, 2]: a stacked target's axis comes first.
    blend = (1 - times) * start_shape + times * target_shape[..., None, :, :]
    turned = _curves.rotate(blend, angle[..., None, None] * times[..., 0])
    path = (1 - times) * start_centre + times * target_centre + turned
    path[..., 0, :, :], path[..., -1, :, :] = start, target
    return path
