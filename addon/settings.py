# SPDX-License-Identifier: GPL-3.0-or-later
"""What a morph is asked to do, as plain data (no ``bpy``): the settings, presets, validation.

Every setting is declared once, in :data:`SETTINGS`: its name (the :class:`MorphSettings`
field and the jobs-file key), kind, default, range, label, help text and the panel section
that shows it. The rest is derived from that table: :class:`MorphSettings` and its checks
here, the Blender properties and the panel's layout in ``properties.py``, and the batch
command's flags in ``batch.py``. The solver's options take their defaults from
:class:`solver_core.SolverOptions` (importing it does not load JAX), so the add-on never
writes a default of its own for them.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..solver_core import DEFAULT_WEIGHTS, PAPER_PROBLEM, InputError, SolverOptions
from .errors import MorphError

SOLVER_DEFAULTS = SolverOptions.defaults()

# Absolute shape keys sit at eval_time 0, 10, 20, ...; Key.eval_time is capped near 2^20, so
# this bounds the number of steps one object can hold with room to spare.
MAX_STEPS = 1000


class Kind(enum.Enum):
    """What values a setting takes (in :class:`MorphSettings` and the jobs file)."""

    CHOICE = "choice"  # one of the setting's choices, lower case
    INTEGER = "integer"
    FLOAT = "float"  # a finite number
    BOOLEAN = "boolean"
    WEIGHTS = "weights"  # three numbers
    TEXT = "text"
    FRAME = "frame"  # a whole frame number, or None for the scene's
    PAIRING = "pairing"  # "0:0,1:2,2:-" (see parse_pairing); a list of pairs in a jobs file


class Section(enum.Enum):
    """Where the panel (and the operator's Redo panel) shows a setting."""

    MAIN = "main"
    SOLVER = "solver"  # the collapsed "Solver" sub-panel


@dataclass(frozen=True)
class Choice:
    """One value of a choice: lower case in settings, files and flags, upper case in Blender."""

    value: str
    label: str
    help: str


@dataclass(frozen=True)
class Setting:
    """One setting of a morph, as every part of the add-on sees it.

    Attributes:
        name: the :class:`MorphSettings` field and the jobs-file key; the command-line flag
            is :attr:`flag`.
        kind: what values it takes.
        default: its value when nobody sets it; the solver's own for solver options.
        label, help: the field's label and tooltip in Blender; ``help`` is also the flag's.
        section: where the panel shows it.
        choices: the values of a :attr:`Kind.CHOICE` setting.
        minimum, maximum: the range Blender's field allows, each end a value the solver
            accepts. An integer maximum is the add-on's own limit and
            :meth:`MorphSettings.validate` checks it; every other bound is the solver's, and
            :class:`solver_core.SolverOptions` checks it with its own message.
        soft_maximum: the top of the field's slider (typing may go higher).
        precision, step: how a float field shows and steps its value.
        solver: an option of :func:`solver_core.geodesic`.
        property_name: the Blender property's name, where it is not ``name``.
        exponent: Blender edits the value's power of ten, an integer (a float field cannot
            show a value as small as 1e-9).
        property_default: the Blender field's value where ``default`` is ``None``.
        none_when: the Blender-only switch that, while on, makes the value ``None`` (and
            greys the field out).
        active_when: ``(setting, value)``: the panel greys the field out unless that setting
            has that value (it means nothing otherwise).
        blender_only: a property of the sidebar and operator alone, not a setting of
            :class:`MorphSettings`, the jobs file or the command line.
    """

    name: str
    kind: Kind
    default: Any
    label: str
    help: str
    section: Section
    choices: tuple[Choice, ...] = ()
    minimum: float | None = None
    maximum: float | None = None
    soft_maximum: float | None = None
    precision: int | None = None
    step: float | None = None
    solver: bool = False
    property_name: str = ""
    exponent: bool = False
    property_default: Any = None
    none_when: str = ""
    active_when: tuple[str, Any] | None = None
    blender_only: bool = False

    @property
    def flag(self) -> str:
        """The batch command's option, ``--steps``, ``--output-type``, ..."""
        return "--" + self.name.replace("_", "-")

    @property
    def blender_name(self) -> str:
        """The Blender property that holds it."""
        return self.property_name or self.name

    @property
    def values(self) -> tuple[str, ...]:
        """A choice's allowed values."""
        return tuple(choice.value for choice in self.choices)


def _solver_option(name: str, kind: Kind, label: str, help: str, **details: Any) -> Setting:
    """A setting passed to the solver, with the solver's default."""
    return Setting(name, kind, getattr(SOLVER_DEFAULTS, name), label, help, solver=True, **details)


MAIN, SOLVER = Section.MAIN, Section.SOLVER

# In the panel's order within each section.
SETTINGS: tuple[Setting, ...] = (
    _solver_option(
        "metric",
        Kind.CHOICE,
        "Metric",
        "Shape-space metric whose geodesic the morph follows",
        section=MAIN,
        choices=(
            Choice(
                "bv2",
                "BV²",
                "Finsler metric: bends at corners, keeps corners sharp (articulated shapes)",
            ),
            Choice("h2", "H²", "Sobolev metric: smooth, elastic deformation that rounds corners"),
        ),
    ),
    _solver_option(
        "steps",
        Kind.INTEGER,
        "Steps",
        "Curves along the path, both ends included: one shape key each",
        section=MAIN,
        minimum=2,
        maximum=MAX_STEPS,
        soft_maximum=100,
    ),
    _solver_option(
        "points",
        Kind.INTEGER,
        "Points",
        "Vertices of every curve of the morph",
        section=MAIN,
        minimum=8,
        soft_maximum=2048,
    ),
    Setting(
        "output_type",
        Kind.CHOICE,
        "poly",
        "Output",
        "Spline type of the morph object",
        MAIN,
        choices=(
            Choice("poly", "Poly", "One cyclic poly spline: corners stay corners"),
            Choice(
                "bezier",
                "Bezier",
                "One cyclic Bezier spline with smooth handles through the points",
            ),
        ),
    ),
    Setting(
        "timing",
        Kind.CHOICE,
        "linear",
        "Timing",
        "How the morph moves through its steps over time",
        MAIN,
        choices=(
            Choice("linear", "Linear", "Constant speed along the geodesic"),
            Choice("eased", "Eased", "Ease in at the start and out at the end"),
        ),
    ),
    Setting(
        "use_scene_frame_range",
        Kind.BOOLEAN,
        True,
        "Scene Frame Range",
        "Play the morph over the scene's frame range",
        MAIN,
        blender_only=True,
    ),
    Setting(
        "frame_start",
        Kind.FRAME,
        None,
        "Frame Start",
        "Frame where the morph is exactly the source",
        MAIN,
        property_default=1,
        none_when="use_scene_frame_range",
    ),
    Setting(
        "frame_end",
        Kind.FRAME,
        None,
        "End",
        "Frame where the morph is exactly the target",
        MAIN,
        property_default=250,
        none_when="use_scene_frame_range",
    ),
    Setting(
        "name",
        Kind.TEXT,
        "",
        "Name",
        'Name of the new object; empty makes it "<source> → <target>"',
        MAIN,
        property_name="output_name",
    ),
    Setting(
        "use_metric_weights",
        Kind.BOOLEAN,
        True,
        "Metric's Weights",
        "Use the metric's own weights, (100, 0, 1) for BV² and (10000, 0, 1) for H²: they keep "
        "the in-betweens about the size of the ends",
        SOLVER,
        blender_only=True,
    ),
    Setting(
        "weights",
        Kind.WEIGHTS,
        None,
        "Weights",
        "Weights of the metric's terms: position, first and second derivative "
        "(μ0, μ1, μ2 for BV², λ0, λ1, λ2 for H²); a larger first one keeps the size",
        SOLVER,
        solver=True,
        minimum=0.0,
        soft_maximum=10000.0,
        property_default=DEFAULT_WEIGHTS["bv2"],
        none_when="use_metric_weights",
    ),
    _solver_option(
        "eps",
        Kind.FLOAT,
        "ε",
        "BV² smoothing: smaller keeps corners sharper but solves more slowly",
        section=SOLVER,
        # The solver refuses an ε above the first of its continuation.
        minimum=1e-6,
        maximum=SOLVER_DEFAULTS.eps_start,
        precision=5,
        step=0.01,
        active_when=("metric", "bv2"),
    ),
    _solver_option(
        "init",
        Kind.CHOICE,
        "Initialisation",
        "Path the optimisation starts from",
        section=SOLVER,
        choices=(
            Choice(
                "linear",
                "Linear",
                "Start from a blend of the two shapes after matching start point",
            ),
            Choice(
                "constant",
                "Constant",
                "Start from the source everywhere (the paper's initialisation)",
            ),
        ),
    ),
    _solver_option(
        "align_translation",
        Kind.BOOLEAN,
        "Align Position",
        "Morph the shapes on one centre while the centre travels in a straight line, so curves "
        "far apart keep their size on the way; off measures the travel too (joints stay put)",
        section=SOLVER,
    ),
    _solver_option(
        "align_rotation",
        Kind.BOOLEAN,
        "Align Rotation",
        "Match the curves up to a rotation and let the path turn",
        section=SOLVER,
    ),
    _solver_option(
        "second_start",
        Kind.BOOLEAN,
        "Second Start",
        "Also solve from the paper's relaxed problem and keep the lower-energy path: three to "
        "five times the time; finds articulated motions (an arm turning about its joint) that "
        "the default start can miss",
        section=SOLVER,
    ),
    _solver_option(
        "self_avoid",
        Kind.BOOLEAN,
        "Avoid Crossings",
        "When the geodesic's in-betweens (or the blends Blender plays between them) cross "
        "themselves, solve again from a path that does not cross and keep it from crossing: "
        "slower on such pairs, never a tangled in-between",
        section=SOLVER,
    ),
    _solver_option(
        "method",
        Kind.CHOICE,
        "Method",
        "Optimiser",
        section=SOLVER,
        choices=(
            Choice("lbfgs", "L-BFGS", "Quasi-Newton optimiser (fast)"),
            Choice(
                "gd", "Gradient Descent", "The paper's gradient descent with a line search (slow)"
            ),
        ),
    ),
    _solver_option(
        "max_iterations",
        Kind.INTEGER,
        "Iterations",
        "Iteration limit of the solve's last stage (BV²'s slides at 10 ε and at ε share it)",
        section=SOLVER,
        minimum=1,
        soft_maximum=5000,
    ),
    _solver_option(
        "tolerance",
        Kind.FLOAT,
        "Tolerance 10^",
        "A stage has converged when the objective falls, on average over 10 iterations, by "
        "less than this (relative) per iteration",
        section=SOLVER,
        minimum=1e-16,
        maximum=1e-1,
        exponent=True,
        property_name="tolerance_exponent",
    ),
    _solver_option(
        "rule",
        Kind.CHOICE,
        "Rule",
        "Base curve of each step of the discrete energy",
        section=SOLVER,
        choices=(
            Choice("midpoint", "Midpoint", "Symmetric base curve for each step of the energy"),
            Choice("left", "Left", "The paper's rule: the earlier curve of each step"),
        ),
    ),
    _solver_option(
        "kernel_sigma",
        Kind.FLOAT,
        "Kernel σ",
        "Coarse width of the end-matching kernel (shapes scaled to size 1)",
        section=SOLVER,
        minimum=1e-4,
        soft_maximum=1.0,
        precision=4,
    ),
    _solver_option(
        "kernel_delta",
        Kind.FLOAT,
        "Kernel δ",
        "Fine width of the end-matching kernel (shapes scaled to size 1)",
        section=SOLVER,
        minimum=1e-4,
        soft_maximum=1.0,
        precision=4,
    ),
    _solver_option(
        "fidelity_weight",
        Kind.FLOAT,
        "Fidelity Weight",
        "Weight of the end-matching term during the relaxed solve",
        section=SOLVER,
        minimum=0.0,
        soft_maximum=1000.0,
    ),
    Setting(
        "pairing",
        Kind.PAIRING,
        "",
        "Pairing",
        "Which source spline morphs into which target spline, as source:target pairs of "
        'spline numbers from 0, "-" for none (grows from or shrinks into a point), e.g. '
        '"0:0,1:2,2:-"; empty pairs them by position and size',
        SOLVER,
    ),
)

SETTING_BY_NAME: dict[str, Setting] = {setting.name: setting for setting in SETTINGS}

# The settings of a morph (the Blender-only switches aside), in the table's order.
MORPH_SETTINGS: tuple[Setting, ...] = tuple(s for s in SETTINGS if not s.blender_only)

# The solver options the add-on exposes; the others (continuation start, corner angle,
# chunk size, ...) keep the solver's defaults.
SOLVER_FIELDS: tuple[str, ...] = tuple(s.name for s in SETTINGS if s.solver)

_FIELD_TYPES: dict[Kind, Any] = {
    Kind.CHOICE: str,
    Kind.INTEGER: int,
    Kind.FLOAT: float,
    Kind.BOOLEAN: bool,
    Kind.WEIGHTS: tuple[float, float, float] | None,
    Kind.TEXT: str,
    Kind.FRAME: int | None,
    Kind.PAIRING: str,
}


class _MorphSettingsMethods:
    """The methods of :class:`MorphSettings` (whose fields come from :data:`SETTINGS`)."""

    def solver_options(self) -> dict[str, object]:
        """Keyword arguments for :func:`solver_core.geodesic` (ends always exact)."""
        options: dict[str, object] = {name: getattr(self, name) for name in SOLVER_FIELDS}
        # None: the metric's own weights (solver_core.DEFAULT_WEIGHTS).
        options["weights"] = None if self.weights is None else tuple(map(float, self.weights))
        options["exact_ends"] = True
        return options

    def validate(self) -> MorphSettings:
        """Check every value now, before any work starts; return ``self``.

        Raises:
            MorphError: a value the solver or the bake would reject, with the reason.
        """
        for setting in MORPH_SETTINGS:
            value = getattr(self, setting.name)
            if setting.kind is Kind.CHOICE and value not in setting.values:
                raise MorphError(
                    f"unknown {setting.name} {value!r}; choose one of {', '.join(setting.values)}"
                )
            if (
                setting.kind is Kind.INTEGER
                and setting.maximum is not None
                and _is_integer(value)
                and value > setting.maximum
            ):
                raise MorphError(f"{setting.name} must be at most {setting.maximum}, got {value}")
        try:
            # The solver's own validation is plain Python (no JAX), so bad options are
            # caught here, on the main thread, before a worker or any datablock exists.
            SolverOptions.create(**self.solver_options())
        except InputError as error:
            raise MorphError(f"invalid solver setting: {error}") from None
        for setting in MORPH_SETTINGS:
            value = getattr(self, setting.name)
            if setting.kind is Kind.FRAME and value is not None and not _is_integer(value):
                raise MorphError(f"{setting.name} must be a whole frame number, got {value!r}")
            if setting.kind is Kind.TEXT and not isinstance(value, str):
                raise MorphError(f"{setting.name} must be text, got {value!r}")
        self.pairs()
        return self

    def pairs(self) -> tuple[tuple[int | None, int | None], ...] | None:
        """The pairing override for :func:`solver_core.morph_parts`, ``None`` for none.

        Raises:
            MorphError: :attr:`pairing` is not in the pairing format.
        """
        return parse_pairing(self.pairing)

    def to_dict(self) -> dict[str, object]:
        """A JSON-ready copy (stored on the baked object and in batch reports)."""
        values = dataclasses.asdict(self)
        values["weights"] = None if self.weights is None else list(self.weights)
        return values

    def replace(self, **values: object) -> MorphSettings:
        """A copy with some fields changed (not validated: call :meth:`validate`)."""
        return dataclasses.replace(self, **values)


MorphSettings = dataclasses.make_dataclass(
    "MorphSettings",
    [
        (setting.name, _FIELD_TYPES[setting.kind], dataclasses.field(default=setting.default))
        for setting in MORPH_SETTINGS
    ],
    bases=(_MorphSettingsMethods,),
    frozen=True,
)
MorphSettings.__module__ = __name__
MorphSettings.__doc__ = """Everything one morph needs besides the two curves: one field per
entry of :data:`SETTINGS` (the Blender-only switches aside), with the entry's default.

The solver options are as in :class:`solver_core.SolverOptions`; ``frame_start`` and
``frame_end`` are the frames where the morph is exactly the source and exactly the target
(``None`` takes the scene's frame range); ``timing`` is ``"linear"`` (constant speed along
the geodesic) or ``"eased"`` (``eval_time`` keyframes that ease in and out); ``output_type``
is ``"poly"`` (one cyclic poly spline of ``points`` points) or ``"bezier"`` (the same points
as a Bezier spline with smooth handles); ``name`` is the new object's name (``""`` makes it
``"<source> → <target>"``); ``pairing`` overrides which source spline morphs into which
target spline (:func:`parse_pairing`; ``""`` lets the solver pair them).
"""


def _is_integer(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


@dataclass(frozen=True)
class Preset:
    """A named starting point: the solver's defaults plus a few choices."""

    label: str
    description: str
    values: Mapping[str, object]

    def settings(self) -> MorphSettings:
        """The preset's settings, every other field at its default."""
        return MorphSettings(**self.values)

    def apply_to(self, current: MorphSettings) -> MorphSettings:
        """``current`` with every solver option reset to the solver's default, then the
        preset's values; how the morph is baked (frame range, timing, output, name) stays
        the user's unless the preset sets it."""
        kept = {
            setting.name: getattr(current, setting.name)
            for setting in MORPH_SETTINGS
            if not setting.solver and setting.name not in self.values
        }
        return self.settings().replace(**kept)


# The paper's problem as far as the add-on has settings for it: its weights, no crossing term,
# no travel alignment. How the solver gets there (the slide continuation and balance) is not
# a setting of the add-on, so the preset keeps the solver's defaults for it.
_PAPER_SETTINGS = {
    name: value
    for name, value in PAPER_PROBLEM.items()
    if name in {setting.name for setting in MORPH_SETTINGS}
}

PRESETS: dict[str, Preset] = {
    "ARTICULATED": Preset(
        label="Articulated (BV²)",
        description=(
            "BV² metric with Align Position off, so a joint stays where it is: turns jointed "
            "parts about their joints and keeps corners sharp; poly output so corners stay "
            "corners"
        ),
        values={"metric": "bv2", "output_type": "poly", "align_translation": False},
    ),
    "PAPER": Preset(
        label="Paper (BV²)",
        description=(
            "The published problem: BV² with the paper's weights (1, 0, 1) and no term "
            "against crossings; letters' in-betweens swell and may cross themselves"
        ),
        # The paper's objective; how it is minimised (the slide continuation) stays the
        # solver's default, which the add-on does not expose.
        values={"metric": "bv2", "output_type": "poly", **_PAPER_SETTINGS},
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
    known = {setting.name: setting for setting in MORPH_SETTINGS}
    unknown = sorted(set(mapping) - set(known))
    if unknown:
        raise MorphError(
            f"{where}: unknown setting(s) {', '.join(map(repr, unknown))}; valid settings are "
            f"{', '.join(sorted(known))}"
        )
    values = {name: _coerce(known[name], value, where) for name, value in mapping.items()}
    return MorphSettings(**values).validate()


def _coerce(setting: Setting, value: object, where: str) -> object:
    """``value`` as the setting's kind (a float for a number, lower case for a choice)."""

    def wrong(kind: str) -> MorphError:
        return MorphError(f"{where}: {setting.name} must be {kind}, got {value!r}")

    kind = setting.kind
    if kind is Kind.INTEGER or (kind is Kind.FRAME and value is not None):
        if not _is_integer(value):
            raise wrong("a whole number")
        return value
    if kind is Kind.FLOAT:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise wrong("a number")
        if not math.isfinite(value):
            raise wrong("a finite number")
        return float(value)
    if kind is Kind.CHOICE:
        if not isinstance(value, str):
            raise wrong("text")
        return value.lower()
    if kind is Kind.BOOLEAN:
        if not isinstance(value, bool):
            raise wrong("true or false")
        return value
    if kind is Kind.WEIGHTS:
        if (
            not isinstance(value, list | tuple)
            or len(value) != 3
            or not all(isinstance(w, int | float) and not isinstance(w, bool) for w in value)
        ):
            raise wrong("a list of three numbers")
        return tuple(float(w) for w in value)
    if kind is Kind.TEXT and not isinstance(value, str):
        raise wrong("text")
    if kind is Kind.PAIRING:
        # A jobs file may give the pairs as JSON: [[0, 0], [1, null], [null, 2]].
        if isinstance(value, list | tuple):
            return format_pairing(_pairs_from_json(value, wrong))
        if not isinstance(value, str):
            raise wrong('pairs like "0:0,1:2,2:-" or a list of [source, target] pairs')
    return value


def _pairs_from_json(value: list | tuple, wrong: Any) -> tuple[tuple[int | None, int | None], ...]:
    pairs = []
    for pair in value:
        if (
            not isinstance(pair, list | tuple)
            or len(pair) != 2
            or not all(index is None or _is_integer(index) for index in pair)
        ):
            raise wrong("a list of [source, target] pairs of spline numbers or null")
        pairs.append((pair[0], pair[1]))
    return tuple(pairs)


def parse_pairing(text: str) -> tuple[tuple[int | None, int | None], ...] | None:
    """Pairs from their text form: ``"0:0,1:2,2:-"`` is source spline 0 to target spline 0,
    1 to 2, and 2 shrinking into a point (``"-:3"``: target spline 3 grows from a point).

    Spaces are ignored; empty text is ``None`` (the solver pairs the parts). Spline
    numbers count from 0 in the object's order (a text's letters in order, each letter's
    outline before its holes). Whether the pairs fit the curves is the solver's to check.

    Raises:
        MorphError: text that is not in this form.
    """
    text = "".join(text.split())
    if not text:
        return None
    pairs = []
    for item in text.split(","):
        sides = item.split(":")
        if len(sides) != 2 or not all(
            side == "-" or (side.isascii() and side.isdigit()) for side in sides
        ):
            raise MorphError(
                f"pairing: {item!r} is not a source:target pair; write spline numbers from 0 "
                'or "-" for none, separated by commas, e.g. "0:0,1:2,2:-"'
            )
        source, target = (None if side == "-" else int(side) for side in sides)
        pairs.append((source, target))
    return tuple(pairs)


def format_pairing(pairs: tuple[tuple[int | None, int | None], ...] | None) -> str:
    """The text form of :func:`parse_pairing` (``""`` for ``None``)."""
    if not pairs:
        return ""
    return ",".join(
        ":".join("-" if index is None else str(index) for index in pair) for pair in pairs
    )
