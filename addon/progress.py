# SPDX-License-Identifier: GPL-3.0-or-later
"""Progress shown in Blender: the cursor progress bar and the status-bar text."""

from __future__ import annotations

from typing import Any

import bpy


def describe(progress: Any) -> str:
    """One line for a :class:`solver_core.Progress`: stage, iteration, energy, percent."""
    return (
        f"{progress.stage}: iteration {progress.iteration}, energy {progress.energy:.6g} "
        f"({100 * progress.fraction:.0f}%)"
    )


class ProgressDisplay:
    """The window manager's progress bar and the workspace's status text, always ended.

    Use it as a context manager around blocking work, or call :meth:`end` from every exit
    of a modal operator. Both displays do nothing in background mode.
    """

    def __init__(self, context: bpy.types.Context, title: str, cancellable: bool = False) -> None:
        self._window_manager = context.window_manager
        self._workspace = context.workspace
        self._title = title
        self._hint = "   (Esc to cancel)" if cancellable else ""
        self._active = False

    def begin(self) -> None:
        self._window_manager.progress_begin(0.0, 1.0)
        self._active = True
        self.update(None)

    def update(self, progress: Any) -> None:
        if not self._active:
            return
        if progress is not None:
            self._window_manager.progress_update(min(max(progress.fraction, 0.0), 1.0))
        # Before the first report the solver may be compiling (the first morph of a metric
        # and size in a session): say so, or the wait looks like a hang.
        waiting = "starting the solver (the first morph of a metric and size compiles it)…"
        text = f"{self._title}: " + (describe(progress) if progress else waiting)
        if self._workspace is not None:
            self._workspace.status_text_set(text + self._hint)

    def end(self) -> None:
        if not self._active:
            return
        self._active = False
        self._window_manager.progress_end()
        if self._workspace is not None:
            self._workspace.status_text_set(None)

    def __enter__(self) -> ProgressDisplay:
        self.begin()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.end()
