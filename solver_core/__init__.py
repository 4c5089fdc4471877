# SPDX-License-Identifier: GPL-3.0-or-later
"""Geodesics between closed planar curves under BV² (Finsler) and H² (Sobolev) metrics.

The numerical method of Nardi, Peyré and Vialard (SIAM J. Imaging Sci. 2016, §4), with the
decisions of ``docs/method.md``. Pure numpy + JAX: no Blender in here.

    from solver_core import geodesic
    result = geodesic(circle, square, metric="bv2", steps=10, points=256)
    result.path.shape, result.length

Importing the package is cheap: JAX is imported on first use of a name that needs it
(``geodesic``, ``path_energy``, ``GeodesicSolver``, ``enable_compilation_cache``; and
``morph_parts`` when it is called), so a host application (Blender) can read the options and
defaults without loading JAX.
"""

from typing import TYPE_CHECKING

from ._errors import InputError as InputError
from ._options import DEFAULT_WEIGHTS as DEFAULT_WEIGHTS
from ._options import PAPER_PROBLEM as PAPER_PROBLEM
from ._options import SolverOptions as SolverOptions
from ._parts import MorphResult as MorphResult
from ._parts import PartPair as PartPair
from ._parts import morph_parts as morph_parts  # imports JAX when called, not here
from ._parts import pair_parts as pair_parts
from ._result import GeodesicResult as GeodesicResult
from ._result import Progress as Progress

if TYPE_CHECKING:
    from ._solver import GeodesicSolver as GeodesicSolver
    from ._solver import SolverState as SolverState
    from ._solver import enable_compilation_cache as enable_compilation_cache
    from ._solver import geodesic as geodesic
    from ._solver import path_energy as path_energy

_NEEDS_JAX = {
    "GeodesicSolver",
    "SolverState",
    "enable_compilation_cache",
    "geodesic",
    "path_energy",
}


def __getattr__(name: str) -> object:
    if name in _NEEDS_JAX:
        from . import _solver

        return getattr(_solver, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "DEFAULT_WEIGHTS",
    "PAPER_PROBLEM",
    "GeodesicResult",
    "GeodesicSolver",
    "InputError",
    "MorphResult",
    "PartPair",
    "Progress",
    "SolverOptions",
    "SolverState",
    "enable_compilation_cache",
    "geodesic",
    "morph_parts",
    "pair_parts",
    "path_energy",
]
