# SPDX-License-Identifier: GPL-3.0-or-later
"""Following a solve to its end (``addon/running.py``), with a stand-in solve function, and
the layering that keeps the UI from importing the operators."""

from __future__ import annotations

import ast
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import bpy
import numpy as np

ADDON = Path(__file__).resolve().parents[2] / "addon"


def _request(extension):
    curve = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    return extension.addon.jobs.SolveRequest(source=(curve,), target=(curve,), options={"steps": 3})


def _progress(extension, iteration: int, fraction: float, stage: str = "relax"):
    return extension.solver_core.Progress(iteration, 1.0, fraction, stage)


def test_a_run_hands_on_progress_and_is_listed_while_it_runs(extension) -> None:
    running = extension.addon.running
    release = threading.Event()

    def solve(source, target, progress, steps):
        progress(_progress(extension, 0, 0.5))
        release.wait(5)
        progress(_progress(extension, 1, 1.0))
        return SimpleNamespace(path=np.zeros((steps, 4, 2)), cancelled=False)

    seen = []
    run = running.SolveRun("A → B", _request(extension), seen.append, solve)
    run.start()
    try:
        deadline = time.monotonic() + 10
        while not seen and time.monotonic() < deadline:
            assert run.step(0.05) is None
        assert [label for label, _ in running.RUNNING] == ["A → B"]
        release.set()
        final = run.wait()
    finally:
        release.set()
        run.close()
    assert final.kind == "done" and final.result.path.shape == (3, 4, 2)
    assert [p.iteration for p in seen] == [0, 1]
    assert running.RUNNING == []


def test_closing_a_run_cancels_it_and_takes_it_off_the_list(extension) -> None:
    running = extension.addon.running
    answers = []

    def solve(source, target, progress, steps):
        for i in range(400):
            answer = progress(_progress(extension, i, i / 400))
            answers.append(answer)
            if answer:
                return SimpleNamespace(cancelled=True, path=None)
            time.sleep(0.005)
        return SimpleNamespace(cancelled=False, path=None)

    run = running.SolveRun("A → B", _request(extension), solve=solve)
    run.start()
    run.close()
    assert running.RUNNING == []
    run.job.join(5)
    assert answers[-1] is True and len(answers) < 400
    run.close()  # a second close is harmless


def test_ctrl_c_ends_a_blocking_wait_as_an_interruption(extension, monkeypatch) -> None:
    """The wait turns Ctrl-C into the final event that `outcome` reads as a cancel."""
    running, jobs = extension.addon.running, extension.addon.jobs
    release = threading.Event()

    def solve(source, target, progress, steps):
        while not release.is_set() and not progress(_progress(extension, 0, 0.0)):
            time.sleep(0.01)
        return SimpleNamespace(cancelled=True, path=None)

    def interrupted(self, timeout):
        raise KeyboardInterrupt

    run = running.SolveRun("A → B", _request(extension), solve=solve)
    run.start()
    monkeypatch.setattr(jobs.SolveJob, "wait", interrupted)
    try:
        final = run.wait()
    finally:
        release.set()
    assert final.kind == "failed" and isinstance(final.error, KeyboardInterrupt)
    assert run.job.cancel_requested and running.RUNNING == []
    try:
        extension.addon.morph.outcome(final)
    except extension.addon.errors.MorphCancelled as error:
        assert "interrupted" in str(error)
    else:
        raise AssertionError("an interrupted wait was not a cancel")


def test_the_throttle_prints_each_stage_then_once_a_second_and_the_end(extension) -> None:
    throttle = extension.addon.running.ProgressThrottle(interval=60.0)
    due = [
        throttle.due(_progress(extension, i, fraction, stage))
        for i, (fraction, stage) in enumerate(
            [(0.0, "relax"), (0.1, "relax"), (0.2, "relax"), (0.3, "exact"), (0.9, "exact"),
             (1.0, "exact")]
        )
    ]  # fmt: skip
    assert due == [True, False, False, True, False, True]
    throttle = extension.addon.running.ProgressThrottle(interval=0.0)
    assert all(throttle.due(_progress(extension, i, 0.5)) for i in range(3))


def test_the_ui_and_the_running_state_do_not_import_the_operators() -> None:
    """The sidebar and the menu call the operator by name and read ..running; nothing below
    the operators imports them, so there is no import cycle."""
    for path in [*sorted((ADDON / "ui").glob("*.py")), ADDON / "running.py"]:
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                module = node.module or ""
                assert "operators" not in module, f"{path.name} imports {module}"
    running = ast.parse((ADDON / "running.py").read_text(encoding="utf-8"))
    imported = {alias.name for node in ast.walk(running) if isinstance(node, ast.Import)
                for alias in node.names}  # fmt: skip
    imported |= {node.module for node in ast.walk(running) if isinstance(node, ast.ImportFrom)}
    assert not any(name and name.split(".")[0] == "bpy" for name in imported), imported


def test_only_a_window_outside_background_mode_waits_modally(extension) -> None:
    operator_module = extension.addon.operators.geodesic_morph
    assert bpy.app.background
    assert not operator_module.waits_modally(SimpleNamespace(window=object()))
