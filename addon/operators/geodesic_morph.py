# SPDX-License-Identifier: GPL-3.0-or-later
"""``curve_morph.geodesic_morph``: the one click from two curves to a baked morph.

A thin wrapper over the work in :mod:`..morph` (plan, bake) and :mod:`..running` (the solve
in a worker thread): it shows progress, reports the outcome and lets Esc cancel. Every run
goes plan → reuse or solve → bake → report along the same methods; the only choice is how
to wait for the solve, made by :func:`waits_modally`. Invoked from a window, the run is
stepped from a 0.1 s modal timer (Blender stays usable; progress bar, status text and
sidebar; Esc cancels). Otherwise (a script, the Redo panel, background mode) the same steps
are waited for in a loop.

No ``from __future__ import annotations``: Blender reads properties from annotations.
"""

from typing import Any, ClassVar

import bpy
import numpy as np
from bpy.props import BoolProperty, StringProperty

from ..errors import MorphCancelled, MorphError
from ..jobs import JobEvent
from ..morph import bake_plan, outcome, plan_morph, reusable_result
from ..paths import compilation_cache_directory
from ..progress import ProgressDisplay, describe
from ..properties import SETTINGS_PROPERTY_NAMES, draw_settings, read_settings, settings_properties

# The sidebar reads the running solves from ..running; they are named here too, for scripts
# that watch a click through the operator's module.
from ..running import RUNNING as RUNNING
from ..running import ProgressThrottle, SolveRun

TIMER_SECONDS = 0.1


def waits_modally(context: bpy.types.Context) -> bool:
    """Whether an invoked run is stepped from a modal timer: only with a window to run in,
    never in background mode."""
    return not bpy.app.background and context.window is not None


class CURVE_MORPH_OT_geodesic_morph(bpy.types.Operator):
    """Morph the selected curve into the active curve along a shape-space geodesic, baked as a new curve with shape keys"""  # noqa: E501

    bl_idname = "curve_morph.geodesic_morph"
    bl_label = "Geodesic Morph"
    bl_options: ClassVar[set[str]] = {"REGISTER", "UNDO"}

    __annotations__ = {
        "source": StringProperty(
            name="Source",
            description="Curve or text to start from (empty: the selected one that is not active)",
            options={"SKIP_SAVE"},
        ),
        "target": StringProperty(
            name="Target",
            description="Curve or text to end at (empty: the active one)",
            options={"SKIP_SAVE"},
        ),
        "swap": BoolProperty(
            name="Swap",
            description="Morph from the target to the source instead",
            options={"SKIP_SAVE"},
        ),
        **settings_properties({"SKIP_SAVE"}),
    }

    # The run in progress (plain attributes: annotations would be properties).
    _plan = None
    _run = None
    _timer = None
    _display = None
    _throttle = None

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        if context.mode != "OBJECT":
            cls.poll_message_set("Switch to Object Mode to morph curves")
            return False
        return True

    def draw(self, context: bpy.types.Context) -> None:
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(self, "swap")
        draw_settings(layout, self, redo=True)

    def execute(self, context: bpy.types.Context) -> set[str]:
        return self._begin(context, modal=False)

    def invoke(self, context: bpy.types.Context, event: bpy.types.Event) -> set[str]:
        if not waits_modally(context):
            return self.execute(context)
        # Whatever the caller did not set comes from the sidebar.
        scene_settings = context.scene.curve_morph
        for name in (*SETTINGS_PROPERTY_NAMES, "swap"):
            if not self.properties.is_property_set(name):
                setattr(self, name, getattr(scene_settings, name))
        return self._begin(context, modal=True)

    def modal(self, context: bpy.types.Context, event: bpy.types.Event) -> set[str]:
        if event.type == "ESC" and event.value == "PRESS":
            self._end(context)
            self.report({"INFO"}, "Morph cancelled; nothing was changed")
            return {"CANCELLED"}
        if event.type != "TIMER":
            # Keep Blender usable while the solve runs.
            return {"PASS_THROUGH"}
        final = self._run.step()
        if final is None:
            return {"PASS_THROUGH"}
        self._end(context)
        return self._conclude(final)

    def cancel(self, context: bpy.types.Context) -> None:
        # Blender ends the modal operator itself (a file is loaded, the window closes).
        self._end(context)

    def _begin(self, context: bpy.types.Context, modal: bool) -> set[str]:
        """Plan; bake at once from a reused solve, or start one and follow it."""
        try:
            self._plan = plan_morph(
                context, read_settings(self), self.source, self.target, self.swap
            )
        except MorphError as error:
            return self._fail(error)
        # The Redo panel comes here for every change: one to the bake alone reuses, as does
        # a click that repeats an undone morph.
        reused = reusable_result(self._plan)
        if reused is not None:
            return self._bake(reused, reused=True)
        label = self._plan.describe()
        self._display = ProgressDisplay(context, f"Morphing {label}", cancellable=modal)
        self._throttle = ProgressThrottle() if bpy.app.background else None
        self._run = SolveRun(
            label, self._plan.request(compilation_cache_directory()), self._show_progress
        )
        self._run.start()
        self._display.begin()
        if modal:
            window_manager = context.window_manager
            self._timer = window_manager.event_timer_add(TIMER_SECONDS, window=context.window)
            window_manager.modal_handler_add(self)
            return {"RUNNING_MODAL"}
        try:
            final = self._run.wait()
        finally:
            self._end(context)
        return self._conclude(final)

    def _show_progress(self, progress: Any) -> None:
        self._display.update(progress)
        if self._throttle is not None and self._throttle.due(progress):
            print(f"Curve Morph {self._run.label}: {describe(progress)}", flush=True)
        # The callback runs on the main thread, inside modal() or the blocking wait.
        _redraw_sidebars(bpy.context)

    def _end(self, context: bpy.types.Context) -> None:
        """Stop the timer, the progress display and the run (if still going); idempotent."""
        if self._timer is not None:
            context.window_manager.event_timer_remove(self._timer)
            self._timer = None
        if self._display is not None:
            self._display.end()
        if self._run is not None:
            self._run.close()
        _redraw_sidebars(context)

    def _conclude(self, final: JobEvent) -> set[str]:
        try:
            result = outcome(final)
        except MorphError as error:
            return self._fail(error)
        return self._bake(result, reused=False)

    def _bake(self, result: Any, reused: bool) -> set[str]:
        try:
            ob = bake_plan(self._plan, result)
        except MorphError as error:
            return self._fail(error)
        self._report_result(ob, result, reused)
        return {"FINISHED"}

    def _fail(self, error: MorphError) -> set[str]:
        # A cancel is the user's choice, not an error.
        self.report({"INFO"} if isinstance(error, MorphCancelled) else {"ERROR"}, str(error))
        return {"CANCELLED"}

    def _report_result(self, ob: bpy.types.Object, result: Any, reused: bool) -> None:
        record = ob.curve_morph
        how = (
            "reusing this session's solve of the same curves and settings"
            if reused
            else f"in {record.seconds:.2f} s"
        )
        # A morph of several parts says how they were paired: the first thing to check.
        parts = f"{record.parts} parts ({record.pairing}), " if record.parts > 1 else ""
        self.report(
            {"INFO"},
            f"Baked '{ob.name}': {parts}distance {record.distance:.4g}, {record.steps} steps × "
            f"{record.points} points, {record.iterations} iterations {how}",
        )
        if result.status == "iteration_limit":
            # Usable: the morph is baked and exact at both ends, just not the last word.
            self.report({"INFO"}, f"'{ob.name}': {result.message}")
        elif not result.converged:
            self.report({"WARNING"}, f"'{ob.name}': the solver did not converge: {result.message}")
        outside = [int(step) for step in np.flatnonzero(result.holes_outside)]
        if outside:
            self.report(
                {"WARNING"},
                f"'{ob.name}': at steps {', '.join(map(str, outside))} a hole lies outside its "
                "outline (solved parts are not yet kept apart); try another pairing",
            )
        between = [int(step) for step in np.flatnonzero(result.blend_crossings)]
        if between and not result.self_intersections:
            # Blender blends neighbouring keys: those frames are what the viewer sees.
            steps = ", ".join(f"{step}–{step + 1}" for step in between)
            advice = (
                "cross themselves or each other (solved parts are not yet kept apart); try another "
                "pairing, or add steps"
                if record.parts > 1
                else "cross themselves; turn Avoid Crossings on, or add steps"
            )
            self.report({"WARNING"}, f"'{ob.name}': frames between steps {steps} {advice}")
        if result.self_intersections:
            # Parts are not yet kept from crossing each other, only themselves.
            what = "cross themselves or each other" if record.parts > 1 else "cross themselves"
            self.report(
                {"WARNING"},
                f"'{ob.name}': steps {record.self_intersections} {what}; try more points or "
                "the other metric",
            )


def _redraw_sidebars(context: bpy.types.Context) -> None:
    screen = context.screen
    if screen is None:
        return
    for area in screen.areas:
        if area.type == "VIEW_3D":
            area.tag_redraw()


classes = (CURVE_MORPH_OT_geodesic_morph,)
