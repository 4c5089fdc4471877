# SPDX-License-Identifier: GPL-3.0-or-later
"""``curve_morph.geodesic_morph``: the one click from two curves to a baked morph.

Invoked from the UI it plans the morph, starts the solve in a worker thread and polls it
from a 0.1 s modal timer (progress bar, status text, Esc cancels). Executed directly (a
script, the Redo panel, background mode) it runs the same plan, worker and bake, waiting
for the worker in a loop instead.

No ``from __future__ import annotations``: Blender reads properties from annotations.
"""

import time
from typing import Any, ClassVar

import bpy
from bpy.props import BoolProperty, StringProperty

from ..errors import MorphCancelled, MorphError
from ..jobs import SolveJob
from ..morph import bake_plan, outcome, plan_morph, reusable_result, solve_blocking
from ..paths import compilation_cache_directory
from ..progress import ProgressDisplay, describe
from ..properties import SETTINGS_PROPERTY_NAMES, read_settings, settings_properties

# The solves running from the UI now, newest last: the sidebar draws their progress.
RUNNING: list[tuple[str, SolveJob]] = []


class CURVE_MORPH_OT_geodesic_morph(bpy.types.Operator):
    """Morph the selected curve into the active curve along a shape-space geodesic, baked as a new curve with shape keys"""  # noqa: E501

    bl_idname = "curve_morph.geodesic_morph"
    bl_label = "Geodesic Morph"
    bl_options: ClassVar[set[str]] = {"REGISTER", "UNDO"}

    __annotations__ = {
        "source": StringProperty(
            name="Source",
            description="Curve to start from (empty: the selected curve that is not active)",
            options={"SKIP_SAVE"},
        ),
        "target": StringProperty(
            name="Target",
            description="Curve to end at (empty: the active curve)",
            options={"SKIP_SAVE"},
        ),
        "swap": BoolProperty(
            name="Swap",
            description="Morph from the target to the source instead",
            options={"SKIP_SAVE"},
        ),
        **settings_properties({"SKIP_SAVE"}),
    }

    # Set by invoke for the modal run (plain attributes: annotations would be properties).
    _plan = None
    _job = None
    _timer = None
    _display = None

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        if context.mode != "OBJECT":
            cls.poll_message_set("Switch to Object Mode to morph curves")
            return False
        return True

    def draw(self, context: bpy.types.Context) -> None:
        from ..ui.panel import draw_settings

        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(self, "swap")
        draw_settings(layout, self, redo=True)

    def execute(self, context: bpy.types.Context) -> set[str]:
        settings = read_settings(self)
        printer = _BackgroundPrinter() if bpy.app.background else None
        try:
            plan = plan_morph(context, settings, self.source, self.target, self.swap)
            # The Redo panel comes here for every change: one to the bake alone reuses.
            result = reused = reusable_result(plan)
            if result is None:
                with ProgressDisplay(context, f"Morphing {plan.describe()}") as display:

                    def on_progress(progress: Any) -> None:
                        display.update(progress)
                        if printer is not None:
                            printer(plan.describe(), progress)

                    result = solve_blocking(plan, compilation_cache_directory(), on_progress)
            ob = bake_plan(plan, result)
        except MorphError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        self._report_result(ob, result, reused=reused is not None)
        return {"FINISHED"}

    def invoke(self, context: bpy.types.Context, event: bpy.types.Event) -> set[str]:
        if bpy.app.background or context.window is None:
            return self.execute(context)
        # Whatever the caller did not set comes from the sidebar.
        scene_settings = context.scene.curve_morph
        for name in (*SETTINGS_PROPERTY_NAMES, "swap"):
            if not self.properties.is_property_set(name):
                setattr(self, name, getattr(scene_settings, name))
        try:
            self._plan = plan_morph(
                context, read_settings(self), self.source, self.target, self.swap
            )
            reused = reusable_result(self._plan)
            if reused is not None:  # solved before in this session: bake at once
                ob = bake_plan(self._plan, reused)
                self._report_result(ob, reused, reused=True)
                return {"FINISHED"}
        except MorphError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        self._job = SolveJob(self._plan.request(compilation_cache_directory()))
        self._job.start()
        RUNNING.append((self._plan.describe(), self._job))
        window_manager = context.window_manager
        self._timer = window_manager.event_timer_add(0.1, window=context.window)
        self._display = ProgressDisplay(
            context, f"Morphing {self._plan.describe()}", cancellable=True
        )
        self._display.begin()
        window_manager.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context: bpy.types.Context, event: bpy.types.Event) -> set[str]:
        if event.type == "ESC" and event.value == "PRESS":
            self._job.cancel()
            self._finish(context)
            self.report({"INFO"}, "Morph cancelled; nothing was changed")
            return {"CANCELLED"}
        if event.type != "TIMER":
            # Keep Blender usable while the solve runs.
            return {"PASS_THROUGH"}
        for job_event in self._job.poll():
            if job_event.kind == "progress":
                self._display.update(job_event.progress)
                _redraw_sidebars(context)
                continue
            self._finish(context)
            try:
                ob = bake_plan(self._plan, outcome(job_event))
            except MorphCancelled as error:
                self.report({"INFO"}, str(error))
                return {"CANCELLED"}
            except MorphError as error:
                self.report({"ERROR"}, str(error))
                return {"CANCELLED"}
            self._report_result(ob, job_event.result)
            return {"FINISHED"}
        return {"PASS_THROUGH"}

    def cancel(self, context: bpy.types.Context) -> None:
        # Blender ends the modal operator itself (a file is loaded, the window closes).
        if self._job is not None:
            self._job.cancel()
        self._finish(context)

    def _finish(self, context: bpy.types.Context) -> None:
        if self._timer is not None:
            context.window_manager.event_timer_remove(self._timer)
            self._timer = None
        if self._display is not None:
            self._display.end()
        RUNNING[:] = [(label, job) for label, job in RUNNING if job is not self._job]
        _redraw_sidebars(context)

    def _report_result(self, ob: bpy.types.Object, result: Any, reused: bool = False) -> None:
        record = ob.curve_morph
        how = (
            "reusing this session's solve of the same curves and settings"
            if reused
            else f"in {record.seconds:.2f} s"
        )
        self.report(
            {"INFO"},
            f"Baked '{ob.name}': distance {record.distance:.4g}, {record.steps} steps × "
            f"{record.points} points, {record.iterations} iterations {how}",
        )
        if result.status == "iteration_limit":
            # Usable: the morph is baked and exact at both ends, just not the last word.
            self.report({"INFO"}, f"'{ob.name}': {result.message}")
        elif not result.converged:
            self.report({"WARNING"}, f"'{ob.name}': the solver did not converge: {result.message}")
        if result.self_intersections:
            self.report(
                {"WARNING"},
                f"'{ob.name}': steps {record.self_intersections} cross themselves; try more "
                "points or the other metric",
            )


class _BackgroundPrinter:
    """Progress lines on stdout in background mode, at most one a second per stage."""

    def __init__(self) -> None:
        self._last = (None, 0.0)

    def __call__(self, label: str, progress: Any) -> None:
        now = time.monotonic()
        stage, last_time = self._last
        if progress.stage != stage or now - last_time >= 1.0 or progress.fraction >= 1.0:
            print(f"Curve Morph {label}: {describe(progress)}", flush=True)
            self._last = (progress.stage, now)


def _redraw_sidebars(context: bpy.types.Context) -> None:
    screen = context.screen
    if screen is None:
        return
    for area in screen.areas:
        if area.type == "VIEW_3D":
            area.tag_redraw()


classes = (CURVE_MORPH_OT_geodesic_morph,)
