# SPDX-License-Identifier: GPL-3.0-or-later
"""What a solve returns."""

from __future__ import annotations

import dataclasses
import enum
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ._options import SolverOptions


class Progress(NamedTuple):
    """What the progress callback receives between chunks of iterations.

    Attributes:
        iteration: iterations done so far, all stages together.
        energy: current value of the objective (path energy plus end fidelity).
        fraction: rough share of the work done, in ``[0, 1]``.
        stage: the running stage, e.g. ``"relax ε=0.01"`` or ``"exact ends"``.
    """

    iteration: int
    energy: float
    fraction: float
    stage: str


class Status(enum.StrEnum):
    """How a solve ended. A ``str``: ``result.status == "converged"`` holds for
    ``Status.CONVERGED``, and the value is what ``str()`` and JSON give."""

    CONVERGED = "converged"
    ITERATION_LIMIT = "iteration_limit"
    CANCELLED = "cancelled"
    FAILED = "failed"


STATUSES = tuple(status.value for status in Status)


@dataclass(frozen=True)
class GeodesicResult:
    """A discrete geodesic and every figure of its quality.

    Energies, lengths and fidelity are in the normalised units of docs/method.md (the union
    of both input curves has diameter 1), so they do not depend on the caller's scale.

    Attributes:
        path: ``shape=[N, n, 2]`` float64 in the caller's coordinates; ``path[0]`` is the
            source resampled (counter-clockwise), ``path[-1]`` lies on the target polygon
            when ``exact_ends`` is on.
        energy: ``Δt Σ ‖v_i‖²`` at the final ``ε``.
        length: geodesic length ``Σ Δt ‖v_i‖``, the distance between the shapes.
        speeds: ``shape=[N − 1]``, metric speed of each step; constant on a geodesic.
        fidelity: kernel distance ``H(Γ_N, γ_1)`` between the path's end and the target.
        initial_energy: energy of the initial path, for comparison.
        iterations: optimiser iterations, all stages together.
        converged: every stage met the tolerance and all values are finite.
        status: how the solve ended, a :class:`Status` (a ``str``): ``"converged"``;
            ``"iteration_limit"`` (finite and usable, but the last stage stopped at
            ``max_iterations`` while still improving); ``"cancelled"``; ``"failed"`` (a
            non-finite value: the path must not be used).
        cancelled: the progress callback asked to stop (or the result was taken from
            :class:`GeodesicSolver` before the solve ended).
        message: a sentence on how the solve ended.
        seconds: wall time of the solve, compilation included.
        history: objective value after each iteration, all stages in order.
        crossings: ``shape=[N]``, number of self-crossing edge pairs of each curve.
        blend_crossings: ``shape=[N − 1]``, for each step between neighbouring keys, the
            edge pairs that cross in some blend ``(1 − s) Γ_k + s Γ_{k+1}``, ``0 ≤ s ≤ 1``
            (what Blender plays between the two shape keys, the keys included), decided
            for every ``s`` at once (:func:`._contact.blend_crossings`): all 0 means no
            frame of the baked morph crosses itself.
        min_edge_ratio: smallest edge over mean edge, over all curves of the path.
        options: the options used, defaults filled in.
    """

    path: np.ndarray
    energy: float
    length: float
    speeds: np.ndarray
    fidelity: float
    initial_energy: float
    iterations: int
    converged: bool
    status: Status
    cancelled: bool
    message: str
    seconds: float
    history: np.ndarray
    crossings: np.ndarray
    min_edge_ratio: float
    options: SolverOptions
    # Last, with a default, so results made by position before it existed still build.
    blend_crossings: np.ndarray = dataclasses.field(
        default_factory=lambda: np.zeros(0, dtype=np.int64)
    )

    @property
    def self_intersections(self) -> tuple[int, ...]:
        """Indices of the curves of the path that cross themselves."""
        return tuple(int(i) for i in np.flatnonzero(self.crossings))

    @property
    def speed_ratio(self) -> float:
        """Largest over smallest step speed: 1 for a constant-speed path."""
        return float(self.speeds.max() / max(self.speeds.min(), np.finfo(float).tiny))

    def to_dict(self, include_path: bool = False) -> dict:
        """A JSON-ready summary (the path itself only if asked)."""
        summary = {
            "energy": self.energy,
            "length": self.length,
            "speeds": self.speeds.tolist(),
            "speed_ratio": self.speed_ratio,
            "fidelity": self.fidelity,
            "initial_energy": self.initial_energy,
            "iterations": self.iterations,
            "converged": self.converged,
            "status": str(self.status),
            "cancelled": self.cancelled,
            "message": self.message,
            "seconds": self.seconds,
            "self_intersections": list(self.self_intersections),
            "crossings": self.crossings.tolist(),
            "blend_crossings": np.asarray(self.blend_crossings).tolist(),
            "min_edge_ratio": self.min_edge_ratio,
            "options": dataclasses.asdict(self.options),
        }
        if include_path:
            summary["path"] = self.path.tolist()
            summary["history"] = self.history.tolist()
        return summary
