# SPDX-License-Identifier: GPL-3.0-or-later
"""The job driver's worker thread and queue, with a stand-in solve function.

The stand-in replaces the solver, not Blender: these tests are about the thread, the queue
and cancelling, which must not depend on how long JAX takes.
"""

from __future__ import annotations

import threading
import time
from types import SimpleNamespace

import numpy as np
import pytest


def _request(extension):
    jobs = extension.addon.jobs
    curve = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    return jobs.SolveRequest(source=(curve,), target=(curve,), options={"steps": 3})


def test_worker_reports_progress_then_the_result_off_the_main_thread(extension) -> None:
    jobs = extension.addon.jobs
    Progress = extension.solver_core.Progress
    seen_threads = []

    def solve(source, target, progress, steps):
        seen_threads.append(threading.current_thread())
        for i in range(3):
            assert not progress(Progress(i, 1.0 / (i + 1), (i + 1) / 3, "relax"))
        return SimpleNamespace(path=np.zeros((steps, 4, 2)), cancelled=False)

    job = jobs.SolveJob(_request(extension), solve=solve)
    job.start()
    events = []
    deadline = time.monotonic() + 10
    while not job.finished and time.monotonic() < deadline:
        events += job.wait(0.1)
    job.join(5)
    assert [e.kind for e in events] == ["progress"] * 3 + ["done"]
    assert [e.progress.iteration for e in events[:3]] == [0, 1, 2]
    assert job.latest_progress.fraction == 1.0
    assert events[-1].result.path.shape == (3, 4, 2)
    assert seen_threads[0] is not threading.main_thread()


def test_cancel_is_seen_by_the_next_progress_report(extension) -> None:
    jobs = extension.addon.jobs
    Progress = extension.solver_core.Progress
    started = threading.Event()
    answers = []

    def solve(source, target, progress, steps):
        started.set()
        for i in range(200):
            answer = progress(Progress(i, 0.0, i / 200, "relax"))
            answers.append(answer)
            if answer:
                return SimpleNamespace(cancelled=True, path=None)
            time.sleep(0.005)
        return SimpleNamespace(cancelled=False, path=None)

    job = jobs.SolveJob(_request(extension), solve=solve)
    job.start()
    assert started.wait(5)
    job.cancel()
    job.join(5)
    events = job.poll()
    assert events[-1].kind == "done" and events[-1].result.cancelled
    # It stopped at the first report after the request, long before the 200th.
    assert answers[-1] is True and len(answers) < 200


def test_an_exception_in_the_worker_comes_back_as_an_event(extension) -> None:
    jobs = extension.addon.jobs

    def solve(source, target, progress, steps):
        raise ZeroDivisionError("boom")

    job = jobs.SolveJob(_request(extension), solve=solve)
    job.start()
    job.join(5)
    (event,) = job.poll()
    assert event.kind == "failed" and isinstance(event.error, ZeroDivisionError)
    with pytest.raises(extension.addon.errors.MorphError, match="ZeroDivisionError: boom"):
        extension.addon.morph.outcome(event)


def test_wait_returns_empty_after_its_timeout(extension) -> None:
    jobs = extension.addon.jobs
    release = threading.Event()

    def solve(source, target, progress, steps):
        release.wait(5)
        return SimpleNamespace(cancelled=False, path=None)

    job = jobs.SolveJob(_request(extension), solve=solve)
    job.start()
    start = time.monotonic()
    assert job.wait(0.2) == []
    # The timeout is honoured (with slack for a loaded machine), not ignored or exceeded.
    assert 0.15 < time.monotonic() - start < 2.0
    release.set()
    job.join(5)
    with pytest.raises(RuntimeError, match="only be started once"):
        job.start()
