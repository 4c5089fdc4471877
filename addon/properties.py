# SPDX-License-Identifier: GPL-3.0-or-later
"""Blender properties: the morph settings (sidebar and operator) and the record on a morph.

The settings exist twice with one definition: on the scene (what the sidebar edits) and on
the operator (what scripts pass and the Redo panel edits). :func:`read_settings` turns
either into a :class:`~.settings.MorphSettings`.

No ``from __future__ import annotations`` here: Blender reads the property definitions
from the class annotations, which must stay objects, not strings.
"""

import json
import math
from typing import Any

import bpy
from bpy.props import (
    BoolProperty,
    EnumProperty,
    FloatProperty,
    FloatVectorProperty,
    IntProperty,
    PointerProperty,
    StringProperty,
)

from .settings import MAX_STEPS, SOLVER_DEFAULTS, MorphSettings

_DEFAULT = MorphSettings()

METRIC_ITEMS = (
    ("BV2", "BV²", "Finsler metric: bends at corners, keeps corners sharp (articulated shapes)"),
    ("H2", "H²", "Sobolev metric: smooth, elastic deformation that rounds corners"),
)
INIT_ITEMS = (
    ("LINEAR", "Linear", "Start from a blend of the two shapes after matching start point"),
    ("CONSTANT", "Constant", "Start from the source everywhere (the paper's initialisation)"),
)
METHOD_ITEMS = (
    ("LBFGS", "L-BFGS", "Quasi-Newton optimiser (fast)"),
    ("GD", "Gradient Descent", "The paper's gradient descent with a line search (slow)"),
)
RULE_ITEMS = (
    ("MIDPOINT", "Midpoint", "Symmetric base curve for each step of the energy"),
    ("LEFT", "Left", "The paper's rule: the earlier curve of each step"),
)
TIMING_ITEMS = (
    ("LINEAR", "Linear", "Constant speed along the geodesic"),
    ("EASED", "Eased", "Ease in at the start and out at the end"),
)
OUTPUT_ITEMS = (
    ("POLY", "Poly", "One cyclic poly spline: corners stay corners"),
    ("BEZIER", "Bezier", "One cyclic Bezier spline with smooth handles through the points"),
)

# The tolerance is far below what a float field can show (1e-9), so the UI edits its
# exponent.
_DEFAULT_TOLERANCE_EXPONENT = round(math.log10(SOLVER_DEFAULTS.tolerance))


def settings_properties(options: set[str]) -> dict[str, Any]:
    """The settings' property definitions, with ``options`` on each.

    Called twice: plain for the scene, ``{'SKIP_SAVE'}`` for the operator so a call from a
    menu takes the sidebar's values instead of the last call's.
    """
    return {
        "metric": EnumProperty(
            name="Metric",
            description="Shape-space metric whose geodesic the morph follows",
            items=METRIC_ITEMS,
            default=_DEFAULT.metric.upper(),
            options=options,
        ),
        "steps": IntProperty(
            name="Steps",
            description="Curves along the path, both ends included: one shape key each",
            default=_DEFAULT.steps,
            min=2,
            max=MAX_STEPS,
            soft_max=100,
            options=options,
        ),
        "points": IntProperty(
            name="Points",
            description="Vertices of every curve of the morph",
            default=_DEFAULT.points,
            min=8,
            soft_max=2048,
            options=options,
        ),
        "weights": FloatVectorProperty(
            name="Weights",
            description=(
                "Weights of the metric's terms: position, first and second derivative "
                "(μ0, μ1, μ2 for BV², λ0, λ1, λ2 for H²)"
            ),
            size=3,
            default=_DEFAULT.weights,
            min=0.0,
            soft_max=10.0,
            options=options,
        ),
        "eps": FloatProperty(
            name="ε",
            description="BV² smoothing: smaller keeps corners sharper but solves more slowly",
            default=_DEFAULT.eps,
            min=1e-6,
            max=SOLVER_DEFAULTS.eps_start,
            precision=5,
            step=0.01,
            options=options,
        ),
        "init": EnumProperty(
            name="Initialisation",
            description="Path the optimisation starts from",
            items=INIT_ITEMS,
            default=_DEFAULT.init.upper(),
            options=options,
        ),
        "align_rotation": BoolProperty(
            name="Align Rotation",
            description="Match the curves up to a rotation and let the path turn",
            default=_DEFAULT.align_rotation,
            options=options,
        ),
        "second_start": BoolProperty(
            name="Second Start",
            description=(
                "Also solve from the paper's relaxed problem and keep the lower-energy path: "
                "three to five times the time; finds articulated motions (an arm turning about "
                "its joint) that the default start can miss"
            ),
            default=_DEFAULT.second_start,
            options=options,
        ),
        "method": EnumProperty(
            name="Method",
            description="Optimiser",
            items=METHOD_ITEMS,
            default=_DEFAULT.method.upper(),
            options=options,
        ),
        "max_iterations": IntProperty(
            name="Iterations",
            description="Iteration limit of each solver stage",
            default=_DEFAULT.max_iterations,
            min=1,
            soft_max=5000,
            options=options,
        ),
        "tolerance_exponent": IntProperty(
            name="Tolerance 10^",
            description=(
                "A stage has converged when the objective falls, on average over 10 "
                "iterations, by less than 10 to this power (relative) per iteration"
            ),
            default=_DEFAULT_TOLERANCE_EXPONENT,
            min=-16,
            max=-1,
            options=options,
        ),
        "rule": EnumProperty(
            name="Rule",
            description="Base curve of each step of the discrete energy",
            items=RULE_ITEMS,
            default=_DEFAULT.rule.upper(),
            options=options,
        ),
        "kernel_sigma": FloatProperty(
            name="Kernel σ",
            description="Coarse width of the end-matching kernel (shapes scaled to size 1)",
            default=_DEFAULT.kernel_sigma,
            min=1e-4,
            soft_max=1.0,
            precision=4,
            options=options,
        ),
        "kernel_delta": FloatProperty(
            name="Kernel δ",
            description="Fine width of the end-matching kernel (shapes scaled to size 1)",
            default=_DEFAULT.kernel_delta,
            min=1e-4,
            soft_max=1.0,
            precision=4,
            options=options,
        ),
        "fidelity_weight": FloatProperty(
            name="Fidelity Weight",
            description="Weight of the end-matching term during the relaxed solve",
            default=_DEFAULT.fidelity_weight,
            min=0.0,
            soft_max=1000.0,
            options=options,
        ),
        "use_scene_frame_range": BoolProperty(
            name="Scene Frame Range",
            description="Play the morph over the scene's frame range",
            default=True,
            options=options,
        ),
        "frame_start": IntProperty(
            name="Frame Start",
            description="Frame where the morph is exactly the source",
            default=1,
            options=options,
        ),
        "frame_end": IntProperty(
            name="End",
            description="Frame where the morph is exactly the target",
            default=250,
            options=options,
        ),
        "timing": EnumProperty(
            name="Timing",
            description="How the morph moves through its steps over time",
            items=TIMING_ITEMS,
            default=_DEFAULT.timing.upper(),
            options=options,
        ),
        "output_type": EnumProperty(
            name="Output",
            description="Spline type of the morph object",
            items=OUTPUT_ITEMS,
            default=_DEFAULT.output_type.upper(),
            options=options,
        ),
        "output_name": StringProperty(
            name="Name",
            description='Name of the new object; empty makes it "<source> → <target>"',
            default=_DEFAULT.name,
            options=options,
        ),
    }


SETTINGS_PROPERTY_NAMES = tuple(settings_properties(set()))


def read_settings(properties: Any) -> MorphSettings:
    """The :class:`MorphSettings` held by the scene's or an operator's properties."""
    scene_range = properties.use_scene_frame_range
    return MorphSettings(
        metric=properties.metric.lower(),
        steps=properties.steps,
        points=properties.points,
        weights=tuple(properties.weights),
        eps=properties.eps,
        init=properties.init.lower(),
        align_rotation=properties.align_rotation,
        second_start=properties.second_start,
        method=properties.method.lower(),
        max_iterations=properties.max_iterations,
        tolerance=10.0**properties.tolerance_exponent,
        rule=properties.rule.lower(),
        kernel_sigma=properties.kernel_sigma,
        kernel_delta=properties.kernel_delta,
        fidelity_weight=properties.fidelity_weight,
        frame_start=None if scene_range else properties.frame_start,
        frame_end=None if scene_range else properties.frame_end,
        timing=properties.timing.lower(),
        output_type=properties.output_type.lower(),
        name=properties.output_name,
    )


def write_settings(properties: Any, settings: MorphSettings) -> None:
    """Show ``settings`` in the scene's or an operator's properties (presets use this)."""
    for name in ("metric", "init", "method", "rule", "timing", "output_type"):
        setattr(properties, name, getattr(settings, name).upper())
    for name in (
        "steps",
        "points",
        "eps",
        "align_rotation",
        "second_start",
        "max_iterations",
        "kernel_sigma",
        "kernel_delta",
        "fidelity_weight",
    ):
        setattr(properties, name, getattr(settings, name))
    properties.weights = settings.weights
    properties.tolerance_exponent = round(math.log10(settings.tolerance))
    properties.use_scene_frame_range = settings.frame_start is None
    if settings.frame_start is not None and settings.frame_end is not None:
        properties.frame_start = settings.frame_start
        properties.frame_end = settings.frame_end
    properties.output_name = settings.name


class CURVE_MORPH_PG_settings(bpy.types.PropertyGroup):
    """Settings of the next morph, edited in the sidebar"""

    __annotations__ = {
        **settings_properties(set()),
        "swap": BoolProperty(
            name="Swap",
            description="Morph from the active curve to the other selected one instead",
        ),
    }


class CURVE_MORPH_PG_record(bpy.types.PropertyGroup):
    """What made a morph object and how its solve went"""

    is_morph: BoolProperty(name="Is Morph", description="Made by Curve Morph")
    source: PointerProperty(name="Source", type=bpy.types.Object)
    target: PointerProperty(name="Target", type=bpy.types.Object)
    source_name: StringProperty(name="Source Name", description="Source's name at bake time")
    target_name: StringProperty(name="Target Name", description="Target's name at bake time")
    metric: StringProperty(name="Metric")
    steps: IntProperty(name="Steps")
    points: IntProperty(name="Points")
    frame_start: IntProperty(name="Frame Start")
    frame_end: IntProperty(name="Frame End")
    distance: FloatProperty(name="Distance", description="Geodesic distance (normalised)")
    energy: FloatProperty(name="Energy", description="Path energy (normalised)")
    fidelity: FloatProperty(name="Fidelity", description="Kernel distance of end to target")
    iterations: IntProperty(name="Iterations")
    seconds: FloatProperty(name="Seconds", description="Solve time, compilation included")
    converged: BoolProperty(name="Converged")
    status: StringProperty(
        name="Status",
        description="How the solve ended: converged, iteration_limit (usable), cancelled, failed",
    )
    message: StringProperty(name="Message", description="How the solve ended")
    self_intersections: StringProperty(
        name="Self-Intersections", description="Steps whose curve crosses itself"
    )
    min_edge_ratio: FloatProperty(name="Min Edge Ratio")
    settings_json: StringProperty(name="Settings", description="The settings, as JSON")
    result_json: StringProperty(name="Result", description="The solver's summary, as JSON")

    def settings(self) -> dict[str, Any]:
        """The stored settings as a dict (empty if none)."""
        return json.loads(self.settings_json) if self.settings_json else {}


classes = (CURVE_MORPH_PG_settings, CURVE_MORPH_PG_record)


def register() -> None:
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Scene.curve_morph = PointerProperty(type=CURVE_MORPH_PG_settings)
    bpy.types.Object.curve_morph = PointerProperty(type=CURVE_MORPH_PG_record)


def unregister() -> None:
    del bpy.types.Object.curve_morph
    del bpy.types.Scene.curve_morph
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
