# SPDX-License-Identifier: GPL-3.0-or-later
"""Where a solve starts: the target's start point and the initial path.

Promises: :func:`match_ends` rolls the resampled target so that its first point corresponds
to the source's (and gives the rotation between them when asked); :func:`initial_path` is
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
    """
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


@functools.cache
def _candidate_energies(metric: str, rule: str):
    def energies(paths, weights, eps):
        def one(path):
            return path_energy_jax(path, metric, weights, eps, rule)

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
