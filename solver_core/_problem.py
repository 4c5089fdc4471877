# SPDX-License-Identifier: GPL-3.0-or-later
"""The problem's numeric data, as typed immutable records the jitted functions take.

Promises: every field is a float64 array of fixed dtype (made by :func:`._jit.f64`), so
changing a weight, ε or the fixed end never recompiles; the records are JAX pytrees
(NamedTuples), one structure for a whole solve, so each jitted function compiles once per
size; a stage's change is a new record (``_replace``), never an edit of the old one. They are
registered with ``jax.export``, so programs that take them can be kept on disk
(:class:`._jit.PersistentJit`).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.export


class Fidelity(NamedTuple):
    """The end-fidelity term ``H(Γ_N, γ_1)`` (docs/method.md, "Energies"): the target curve
    as resampled, its kernel inner product with itself, and the kernel widths σ and δ."""

    target: jax.Array
    target_self: jax.Array
    sigma: jax.Array
    delta: jax.Array


class Scales(NamedTuple):
    """The change of variables of :func:`._precondition.precondition` and its inverse.

    ``space_scale[i, ω]`` scales Fourier mode ``ω`` along curve slot ``i``; ``time_scale``
    (``[N-1, N-1]``) couples the slots in time for the finer modes, ``time_scale_low``
    (``[modes, N-1, N-1]``) for the smoothest modes, which the end fidelity stiffens;
    ``edge_scale`` is the mean edge length of each slot's curve they were built for.
    """

    space_scale: jax.Array
    space_scale_inverse: jax.Array
    time_scale: jax.Array
    time_scale_inverse: jax.Array
    time_scale_low: jax.Array
    time_scale_low_inverse: jax.Array
    edge_scale: jax.Array


class Problem(NamedTuple):
    """Everything the objective reads besides the optimiser's variables.

    The end mode of a stage is a blend with weights ``end_free`` (relaxed: the last slot is
    the end curve), ``end_slide`` (sliding: the slot holds arc-length positions along
    ``end_polygon``, whose cumulative lengths are ``end_knots``) and the rest (fixed: the
    end is ``fixed_end``); ``corner_mask`` marks the end's points pinned to the target's
    corners at ``corner_positions``, and ``end_matrix`` is the sliding end's change of
    variables (a matrix, or its diagonal for long curves). See
    :func:`._objective.assemble_path`.
    """

    start: jax.Array
    fixed_end: jax.Array
    end_free: jax.Array
    end_slide: jax.Array
    end_polygon: jax.Array
    end_knots: jax.Array
    corner_mask: jax.Array
    corner_positions: jax.Array
    end_matrix: jax.Array
    weights: jax.Array
    eps: jax.Array
    fidelity_weight: jax.Array
    fidelity: Fidelity
    scales: Scales


for _record in (Fidelity, Scales, Problem):
    # Named by this module's own name: a second copy of the package (another version
    # loaded beside this one to compare them) registers names of its own.
    jax.export.register_namedtuple_serialization(
        _record, serialized_name=f"{__name__}.{_record.__name__}"
    )
