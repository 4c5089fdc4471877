# SPDX-License-Identifier: GPL-3.0-or-later
"""The solves running now, and how a caller follows one to its end (no ``bpy``).

A :class:`SolveRun` owns one :class:`~.jobs.SolveJob` from start to close: it lists it in
:data:`RUNNING` (which the sidebar reads to draw progress bars, without importing the
operator), hands its progress reports to a callback and returns its final event. The
modal operator calls :meth:`SolveRun.step` from its timer; scripts, background mode and the
batch command call :meth:`SolveRun.wait`, the same steps in a loop. :class:`ProgressThrottle`
decides which reports are worth a line of text.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from .jobs import JobEvent, SolveJob, SolveRequest

# The solves running now, newest last, each with its label ("Source → Target").
RUNNING: list[tuple[str, SolveJob]] = []

# How long a blocking wait sleeps between checks for a cancel request.
_WAIT_SECONDS = 0.1


class SolveRun:
    """One solve in a worker thread, followed on the main thread until it ends.

    Args:
        label: what the sidebar and the status text call it.
        request: the worker's input.
        on_progress: called on the main thread with each :class:`solver_core.Progress`.
        solve: the solving function (see :class:`~.jobs.SolveJob`); ``None`` for the solver.
    """

    def __init__(
        self,
        label: str,
        request: SolveRequest,
        on_progress: Callable[[Any], None] | None = None,
        solve: Callable[..., Any] | None = None,
    ) -> None:
        self.label = label
        self.job = SolveJob(request, solve=solve)
        self._on_progress = on_progress

    def start(self) -> None:
        """Start the worker and list the run in :data:`RUNNING`."""
        self.job.start()
        RUNNING.append((self.label, self.job))

    def step(self, timeout: float = 0.0) -> JobEvent | None:
        """Hand on the progress that has arrived (waiting up to ``timeout`` seconds for
        some); the final event once the worker has ended (the run is then closed)."""
        for event in self.job.wait(timeout) if timeout > 0 else self.job.poll():
            if event.kind == "progress":
                if self._on_progress is not None:
                    self._on_progress(event.progress)
            else:
                self.close()
                return event
        return None

    def wait(self, should_cancel: Callable[[], bool] | None = None) -> JobEvent:
        """Step until the worker ends; its final event.

        Ctrl-C ends the wait with a ``"failed"`` event that carries the
        :class:`KeyboardInterrupt` (the worker is asked to stop and left to end alone).
        """
        try:
            while True:
                if should_cancel is not None and should_cancel():
                    self.job.cancel()
                final = self.step(_WAIT_SECONDS)
                if final is not None:
                    return final
        except KeyboardInterrupt as interrupt:
            return JobEvent("failed", error=interrupt)
        finally:
            self.close()

    def close(self) -> None:
        """Stop following the run: cancel the worker if it is still going and take the run
        off :data:`RUNNING`. Safe to call more than once."""
        if not self.job.finished:
            self.job.cancel()
        RUNNING[:] = [(label, job) for label, job in RUNNING if job is not self.job]


class ProgressThrottle:
    """Which progress reports deserve a printed line: a stage's first, then at most one each
    ``interval`` seconds, and the last (fraction 1)."""

    def __init__(self, interval: float = 1.0) -> None:
        self._interval = interval
        self._stage: str | None = None
        self._printed_at = 0.0

    def due(self, progress: Any) -> bool:
        """Whether to print ``progress``; a ``True`` answer counts as printed."""
        now = time.monotonic()
        if (
            progress.stage != self._stage
            or now - self._printed_at >= self._interval
            or progress.fraction >= 1.0
        ):
            self._stage, self._printed_at = progress.stage, now
            return True
        return False
