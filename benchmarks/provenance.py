# SPDX-License-Identifier: GPL-3.0-or-later
"""Where a benchmark ran: the machine and the commit, for the line above each table."""

from __future__ import annotations

import datetime
import os
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def machine() -> dict:
    """The CPU model, its cores and the load average when asked (noisy machines say so)."""
    model = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": model, "cores": os.cpu_count(), "load_average": list(os.getloadavg())}


def git(*args: str) -> str:
    """``git ARGS`` in the repository, its output; ``""`` where git or the checkout is missing."""
    try:
        return subprocess.run(
            ["git", *args], cwd=ROOT, capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return ""


def report_header() -> dict:
    """The first keys of a benchmark's JSON report: when, at which commit, whether the
    solver had uncommitted changes (others may edit it while a benchmark runs), and where."""
    return {
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "commit": git("rev-parse", "--short", "HEAD"),
        "solver_modified": bool(
            git("status", "--porcelain", "--untracked-files=no", "--", "solver_core")
        ),
        "machine": machine(),
    }
