# SPDX-License-Identifier: GPL-3.0-or-later
"""The job driver's core: one solve in a worker thread, talking only through a queue.

No ``bpy`` here, on purpose: the worker thread must never touch Blender data, and keeping
this module free of ``bpy`` makes that easy to see. A :class:`~.running.SolveRun` polls
:class:`SolveJob` for events on the main thread (from the operator's modal timer in the UI,
in a blocking loop in scripts, background mode and the batch command), where the result is
then baked.

Why a thread and not a child process (as Blender's extension manager uses): the solve is
numpy/XLA work that releases the GIL, so the UI stays responsive; the jitted solver stays
warm in this process, so a second morph of the same size starts at once (a child process
would import JAX and trace the solver again every time, seconds before any work); and the
curves and the result pass as arrays, not through pipes. Cancelling is cooperative: the
solver asks the progress callback between chunks of iterations whether to stop.
"""

from __future__ import annotations

import hashlib
import queue
import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

_cache_lock = threading.Lock()
_cache_directory: str | None = None

# The results of this session's last few solves, by everything a result depends on (the two
# curves and the solver's options). The Redo panel runs the operator again for any change,
# and one that changes only how the morph is baked (frames, timing, output type, name)
# should not solve again, nor should a click that repeats an undone morph. Within one
# process a solve is deterministic (the same compiled programs on the same numbers), so a
# reused result is the one a new solve would return. Only the real solver's results are
# kept, never a cancelled or unusable one.
RECENT_SOLVES = 8
_recent: OrderedDict[str, Any] = OrderedDict()
_recent_lock = threading.Lock()


@dataclass(frozen=True)
class SolveRequest:
    """Plain data the worker needs: copied out of Blender before the thread starts.

    Attributes:
        source, target: one ``shape=[m_i, 2]`` float64 curve per spline, in the shared
            plane's coordinates.
        options: keyword arguments of :func:`solver_core.geodesic`, for every part.
        pairing: ``(source index | None, target index | None)`` pairs that override how
            :func:`solver_core.morph_parts` pairs the parts; ``None`` lets it pair them.
        cache_directory: where JAX keeps compiled code between sessions; ``None`` for none.
        source_closed, target_closed: per spline, closed (cyclic) or open; ``None`` when
            every spline is closed.
    """

    source: tuple[np.ndarray, ...]
    target: tuple[np.ndarray, ...]
    options: dict[str, Any]
    pairing: tuple[tuple[int | None, int | None], ...] | None = None
    cache_directory: str | None = None
    source_closed: tuple[bool, ...] | None = None
    target_closed: tuple[bool, ...] | None = None

    def closed_flags(self) -> dict[str, tuple[bool, ...]]:
        """The solver's keywords for the splines' closedness: none when every spline is
        closed (the solver's default), so a request of closed curves solves as before."""
        flags = {"source_closed": self.source_closed, "target_closed": self.target_closed}
        if all(values is None or all(values) for values in flags.values()):
            return {}
        return {name: values for name, values in flags.items() if values is not None}


def _request_key(request: SolveRequest) -> str:
    digest = hashlib.sha256()
    for curves in (request.source, request.target):
        # The count first, so the same points split into other splines hash differently.
        digest.update(f"{len(curves)} curves".encode())
        for points in curves:
            array = np.ascontiguousarray(points, dtype=np.float64)
            digest.update(repr(array.shape).encode())
            digest.update(array.tobytes())
    digest.update(repr(request.pairing).encode())
    if request.closed_flags():  # closed curves only: the key as without the flags
        digest.update(repr(sorted(request.closed_flags().items())).encode())
    # The cache folder changes where compiled code lives, not what a solve returns.
    digest.update(repr(sorted(request.options.items())).encode())
    return digest.hexdigest()


def recent_result(request: SolveRequest) -> Any | None:
    """The result of an earlier solve of this session with the same curves and options."""
    key = _request_key(request)
    with _recent_lock:
        result = _recent.get(key)
        if result is not None:
            _recent.move_to_end(key)
        return result


def remember_result(request: SolveRequest, result: Any) -> None:
    """Keep ``result`` for :func:`recent_result` if it can be baked (finite, not
    cancelled); the oldest of more than :data:`RECENT_SOLVES` goes."""
    if result.cancelled or not all(np.all(np.isfinite(path)) for path in result.paths):
        return
    key = _request_key(request)
    with _recent_lock:
        _recent[key] = result
        _recent.move_to_end(key)
        while len(_recent) > RECENT_SOLVES:
            _recent.popitem(last=False)


def forget_recent_solves() -> None:
    """Drop every kept result (the add-on's unregister; benchmarks that time solving)."""
    with _recent_lock:
        _recent.clear()


@dataclass(frozen=True)
class JobEvent:
    """One message from the worker: ``kind`` is ``"progress"``, ``"done"`` or ``"failed"``."""

    kind: str
    progress: Any = None
    result: Any = None
    error: BaseException | None = None


def load_solver(cache_directory: str | None) -> Callable[..., Any]:
    """Import the solver (and JAX) on first use and turn on the compilation cache once.

    Imported here rather than at the top of any add-on module, so enabling the add-on
    never loads JAX.
    """
    global _cache_directory
    from ..solver_core import enable_compilation_cache, morph_parts

    with _cache_lock:
        if cache_directory is not None and _cache_directory != cache_directory:
            enable_compilation_cache(cache_directory)
            _cache_directory = cache_directory
    return morph_parts


@dataclass
class SolveJob:
    """One solve (every part of a morph) running in a daemon thread.

    The thread only runs numpy/JAX and puts :class:`JobEvent` objects on a queue; whoever
    owns the job drains them with :meth:`poll` or :meth:`wait` on the main thread.

    Attributes:
        request: the inputs.
        solve: the solving function; ``None`` loads :func:`solver_core.morph_parts` (whose
            results are kept for :func:`recent_result`). Tests and other hosts may pass
            their own with the same signature.
    """

    request: SolveRequest
    solve: Callable[..., Any] | None = None
    latest_progress: Any = None
    finished: bool = False
    _queue: queue.Queue[JobEvent] = field(default_factory=queue.Queue, repr=False)
    _cancel: threading.Event = field(default_factory=threading.Event, repr=False)
    _thread: threading.Thread | None = field(default=None, repr=False)

    def start(self) -> None:
        """Start the worker thread (once)."""
        if self._thread is not None:
            raise RuntimeError("a SolveJob can only be started once")
        # A daemon thread, so quitting Blender mid-solve is never held up by it.
        self._thread = threading.Thread(target=self._work, name="curve-morph-solve", daemon=True)
        self._thread.start()

    def cancel(self) -> None:
        """Ask the solver to stop at its next progress report (between chunks)."""
        self._cancel.set()

    @property
    def cancel_requested(self) -> bool:
        return self._cancel.is_set()

    def poll(self) -> list[JobEvent]:
        """Every event that has arrived, without blocking."""
        events = []
        while True:
            try:
                events.append(self._queue.get_nowait())
            except queue.Empty:
                break
        self._note(events)
        return events

    def wait(self, timeout: float) -> list[JobEvent]:
        """Block until at least one event arrives or ``timeout`` seconds pass, then drain."""
        try:
            first = self._queue.get(timeout=timeout)
        except queue.Empty:
            return []
        self._note([first])
        return [first, *self.poll()]

    def join(self, timeout: float | None = None) -> None:
        """Wait for the worker thread to end (tests, and clean shutdown)."""
        if self._thread is not None:
            self._thread.join(timeout)

    def _note(self, events: list[JobEvent]) -> None:
        for event in events:
            if event.kind == "progress":
                self.latest_progress = event.progress
            else:
                self.finished = True

    def _report(self, progress: Any) -> bool:
        # Runs on the worker thread, called by the solver between chunks.
        self._queue.put(JobEvent("progress", progress=progress))
        return self._cancel.is_set()

    def _work(self) -> None:
        try:
            solve = self.solve or load_solver(self.request.cache_directory)
            # Only an override is passed: without one the solver pairs the parts itself.
            pairing = {} if self.request.pairing is None else {"pairing": self.request.pairing}
            result = solve(
                self.request.source,
                self.request.target,
                progress=self._report,
                **pairing,
                **self.request.closed_flags(),
                **self.request.options,
            )
        except BaseException as error:  # the owner must always hear back
            self._queue.put(JobEvent("failed", error=error))
        else:
            if self.solve is None:
                remember_result(self.request, result)
            self._queue.put(JobEvent("done", result=result))
