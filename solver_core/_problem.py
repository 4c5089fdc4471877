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


class Contact(NamedTuple):
    """The self-avoidance data of a stage (:mod:`._contact`), built at ``reference`` (the
    contact curves' points, flattened to ``[C·n, 2]``) and valid while no point has moved
    more than ``sqrt(trust_sq)`` from there.

    Candidates are edge pairs (``first``, ``second``: edge start indices into the flattened
    points, ``first_end``, ``second_end`` their ends, ``[K]``; ``pair_valid`` 0/1 marks the
    real ones) for the crossing test; the barrier's are the edge pairs ``near``, ``other``
    (ends and validity likewise), acting below the squared clearance ``margin_sq`` with
    weight ``weight``. Built by :func:`._contact.build_path_contact` (the solver's), the
    reference is the path's points and the crossing test's edges are those of a step's
    first key (the same edge of the next key is ``n`` points on), while the barrier's index
    the contact curves' points.
    """

    first: jax.Array
    first_end: jax.Array
    second: jax.Array
    second_end: jax.Array
    pair_valid: jax.Array
    near: jax.Array
    near_end: jax.Array
    other: jax.Array
    other_end: jax.Array
    near_valid: jax.Array
    reference: jax.Array
    trust_sq: jax.Array
    margin_sq: jax.Array
    weight: jax.Array


class Problem(NamedTuple):
    """Everything the objective reads besides the optimiser's variables.

    The end mode of a stage is a blend with weights ``end_free`` (relaxed: the last slot is
    the end curve), ``end_slide`` (sliding: the slot holds arc-length positions along
    ``end_polygon``, whose cumulative lengths are ``end_knots``) and the rest (fixed: the
    end is ``fixed_end``); ``corner_mask`` marks the end's points pinned to the target's
    corners at ``corner_positions``, and ``end_matrix`` is the sliding end's change of
    variables (a matrix, or its diagonal for long curves). See
    :func:`._objective.assemble_path`. ``end_gap_floors`` are the least gaps along the
    target the sliding end's neighbours keep (:func:`._objective.end_crowding`).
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
    end_gap_floors: jax.Array
    weights: jax.Array
    eps: jax.Array
    fidelity_weight: jax.Array
    fidelity: Fidelity
    scales: Scales
    contact: Contact


for _record in (Fidelity, Scales, Contact, Problem):
    # Named by this module's own name: a second copy of the package (another version
    # loaded beside this one to compare them) registers names of its own.
    jax.export.register_namedtuple_serialization(
        _record, serialized_name=f"{__name__}.{_record.__name__}"
    )
