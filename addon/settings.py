# SPDX-License-Identifier: GPL-3.0-or-later
"""What a morph is asked to do, as plain data (no ``bpy``): settings, presets, validation.

The sidebar, the operator's Redo panel, the batch command and the jobs file all describe a
morph with the same :class:`MorphSettings`; the Blender properties in ``properties.py`` are
only a view of it. The solver's own options and their defaults come from
:class:`solver_core.SolverOptions` (importing it does not load JAX), so the add-on never
writes a default of its own for them.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass

from ..solver_core import InputError, SolverOptions
from .errors import MorphError

SOLVER_DEFAULTS = SolverOptions.defaults()

METRICS = ("bv2", "h2")
INITS = ("linear", "constant")
METHODS = ("lbfgs", "gd")
RULES = ("midpoint", "left")
TIMINGS = ("linear", "eased")
OUTPUT_TYPES = ("poly", "bezier")

# The solver options the add-on exposes; the others (continuation start, corner angle,
# chunk size, ...) keep the solver's defaults.
SOLVER_FIELDS = (
    "metric",
    "steps",
    "points",
    "weights",
    "eps",
    "init",
    "align_rotation",
    "second_start",
    "method",
    "max_iterations",
    "tolerance",
    "rule",
    "kernel_sigma",
    "kernel_delta",
    "fidelity_weight",
)

# Absolute shape keys sit at eval_time 0, 10, 20, ...; Key.eval_time is capped near 2^20, so
# this bounds the number of steps one object can hold with room to spare.
MAX_STEPS = 1000


@dataclass(frozen=True)
class MorphSettings:
    """Everything one morph needs besides the two curves.

    Attributes:
        metric, steps, points, weights, eps, init, align_rotation, second_start, method,
            max_iterations, tolerance, rule, kernel_sigma, kernel_delta, fidelity_weight: as in
            :class:`solver_core.SolverOptions`, with its defaults.
        frame_start, frame_end: the frames where the morph is exactly the source and exactly
            the target; ``None`` takes the scene's frame range.
        timing: ``"linear"`` (constant speed along the geodesic) or ``"eased"`` (eases in
            and out: Bezier ``eval_time`` keyframes).
        output_type: ``"poly"`` (one cyclic poly spline of ``points`` points) or
            ``"bezier"`` (the same points as a Bezier spline with smooth handles).
        name: the new object's name; ``""`` makes it ``"<source> → <target>"``.
    """

    metric: str = SOLVER_DEFAULTS.metric
    steps: int = SOLVER_DEFAULTS.steps
    points: int = SOLVER_DEFAULTS.points
    weights: tuple[float, float, float] = SOLVER_DEFAULTS.weights
    eps: float = SOLVER_DEFAULTS.eps
    init: str = SOLVER_DEFAULTS.init
    align_rotation: bool = SOLVER_DEFAULTS.align_rotation
    second_start: bool = SOLVER_DEFAULTS.second_start
    method: str = SOLVER_DEFAULTS.method
    max_iterations: int = SOLVER_DEFAULTS.max_iterations
    tolerance: float = SOLVER_DEFAULTS.tolerance
    rule: str = SOLVER_DEFAULTS.rule
    kernel_sigma: float = SOLVER_DEFAULTS.kernel_sigma
    kernel_delta: float = SOLVER_DEFAULTS.kernel_delta
    fidelity_weight: float = SOLVER_DEFAULTS.fidelity_weight
    frame_start: int | None = None
    frame_end: int | None = None
    timing: str = "linear"
    output_type: str = "poly"
    name: str = ""

    def solver_options(self) -> dict[str, object]:
        """Keyword arguments for :func:`solver_core.geodesic` (ends always exact)."""
        options: dict[str, object] = {name: getattr(self, name) for name in SOLVER_FIELDS}
        options["weights"] = tuple(float(w) for w in self.weights)
        options["exact_ends"] = True
        return options

    def validate(self) -> MorphSettings:
        """Check every value now, before any work starts; return ``self``.

        Raises:
            MorphError: a value the solver or the bake would reject, with the reason.
        """
        for name, allowed in (
            ("metric", METRICS),
            ("init", INITS),
            ("method", METHODS),
            ("rule", RULES),
            ("timing", TIMINGS),
            ("output_type", OUTPUT_TYPES),
        ):
            if getattr(self, name) not in allowed:
                raise MorphError(
                    f"unknown {name} {getattr(self, name)!r}; choose one of {', '.join(allowed)}"
                )
        if isinstance(self.steps, int) and self.steps > MAX_STEPS:
            raise MorphError(f"steps must be at most {MAX_STEPS}, got {self.steps}")
        try:
            # The solver's own validation is plain Python (no JAX), so bad options are
            # caught here, on the main thread, before a worker or any datablock exists.
            SolverOptions.create(**self.solver_options())
        except InputError as error:
            raise MorphError(f"invalid solver setting: {error}") from None
        for name in ("frame_start", "frame_end"):
            value = getattr(self, name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int)):
                raise MorphError(f"{name} must be a whole frame number, got {value!r}")
        if not isinstance(self.name, str):
            raise MorphError(f"name must be text, got {self.name!r}")
        return self

    def to_dict(self) -> dict[str, object]:
        """A JSON-ready copy (stored on the baked object and in batch reports)."""
        values = dataclasses.asdict(self)
        values["weights"] = list(self.weights)
        return values

    def replace(self, **values: object) -> MorphSettings:
        """A copy with some fields changed (not validated: call :meth:`validate`)."""
        return dataclasses.replace(self, **values)


@dataclass(frozen=True)
class Preset:
    """A named starting point: the solver's defaults plus a few choices."""

    label: str
    description: str
    values: Mapping[str, object]

    def settings(self) -> MorphSettings:
        """The preset's settings, every other field at its default."""
        return MorphSettings(**self.values)  # type: ignore[arg-type]

    def apply_to(self, current: MorphSettings) -> MorphSettings:
        """``current`` with every solver option reset to the solver's default, then the
        preset's values; the frame range, timing and name are the user's and stay."""
        kept = {
            name: getattr(current, name)
            for name in ("frame_start", "frame_end", "timing", "name")
            if name not in self.values
        }
        return self.settings().replace(**kept)


PRESETS: dict[str, Preset] = {
    "ARTICULATED": Preset(
        label="Articulated (BV²)",
        description=(
            "BV² metric with Second Start: turns jointed parts about their joints and keeps "
            "corners sharp, at three to five times the time; poly output so corners stay corners"
        ),
        values={"metric": "bv2", "output_type": "poly", "second_start": True},
    ),
    "KEEP_SIZE": Preset(
        label="Keep Size (BV²)",
        description=(
            "BV² with ten times the paper's order-0 weight, (10, 0, 1): the in-betweens keep "
            "about the size of the ends instead of growing on the way; corners stay sharp"
        ),
        values={"metric": "bv2", "output_type": "poly", "weights": (10.0, 0.0, 1.0)},
    ),
    "SMOOTH": Preset(
        label="Smooth (H²)",
        description=(
            "H² metric: a smooth, elastic deformation that rounds corners on the way; "
            "Bezier output with smooth handles"
        ),
        values={"metric": "h2", "output_type": "bezier"},
    ),
}


def settings_from_mapping(mapping: Mapping[str, object], where: str = "settings") -> MorphSettings:
    """Read settings from JSON-like data (the jobs file, command-line options).

    Names are the :class:`MorphSettings` fields; choices are case-insensitive; a missing
    name keeps its default.

    Raises:
        MorphError: an unknown name or a value of the wrong kind, naming ``where``.
    """
    known = {field.name: field for field in dataclasses.fields(MorphSettings)}
    unknown = sorted(set(mapping) - set(known))
    if unknown:
        raise MorphError(
            f"{where}: unknown setting(s) {', '.join(map(repr, unknown))}; valid settings are "
            f"{', '.join(sorted(known))}"
        )
    values: dict[str, object] = {}
    for name, value in mapping.items():
        values[name] = _coerce(name, value, where)
    return MorphSettings(**values).validate()  # type: ignore[arg-type]


_INTEGERS = {"steps", "points", "max_iterations"}
_OPTIONAL_INTEGERS = {"frame_start", "frame_end"}
_FLOATS = {"eps", "tolerance", "kernel_sigma", "kernel_delta", "fidelity_weight"}
_CHOICES = {"metric", "init", "method", "rule", "timing", "output_type"}


def _coerce(name: str, value: object, where: str) -> object:
    def wrong(kind: str) -> MorphError:
        return MorphError(f"{where}: {name} must be {kind}, got {value!r}")

    if name in _INTEGERS or (name in _OPTIONAL_INTEGERS and value is not None):
        if isinstance(value, bool) or not isinstance(value, int):
            raise wrong("a whole number")
        return value
    if name in _FLOATS:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise wrong("a number")
        if not math.isfinite(value):
            raise wrong("a finite number")
        return float(value)
    if name in _CHOICES:
        if not isinstance(value, str):
            raise wrong("text")
        return value.lower()
    if name in ("align_rotation", "second_start"):
        if not isinstance(value, bool):
            raise wrong("true or false")
        return value
    if name == "weights":
        if (
            not isinstance(value, list | tuple)
            or len(value) != 3
            or not all(isinstance(w, int | float) and not isinstance(w, bool) for w in value)
        ):
            raise wrong("a list of three numbers")
        return tuple(float(w) for w in value)
    if name == "name":
        if not isinstance(value, str):
            raise wrong("text")
        return value
    return value
