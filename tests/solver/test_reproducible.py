# SPDX-License-Identifier: GPL-3.0-or-later
"""The same morph on every machine, within a stated tolerance.

XLA compiles the solver for the host's vector instructions (AVX-512 on one CPU, AVX2 on
another), so two machines round their sums differently, and L-BFGS carries those last-bit
differences along its own path through a nearly flat valley. A solve that stops at its
iteration limit can therefore end visibly apart on two machines; a converged one ends near
the same minimum. These tests re-solve with such last-bit differences made on purpose and
check that converged morphs agree to ``AGREE`` of the curves' size, with exact ends
(docs/method.md, "The same result on every machine").
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from solver_core import geodesic
from tests.solver.oracles import distance_to_polygon

REPO = Path(__file__).resolve().parents[2]
# Largest distance between corresponding vertices of two machines' converged morphs, as a
# share of the curves' size. Measured at the defaults: up to 0.35% at 8 × 64 (these tests'
# size), up to 0.27% at 10 × 256 (bench section "machines"); 1% of a 256-pixel frame is 2.5
# pixels.
AGREE = 0.01
SIZE = {"steps": 8, "points": 64}


def _circle() -> np.ndarray:
    angles = 2 * np.pi * np.arange(64) / 64
    return np.stack([np.cos(angles), np.sin(angles)], axis=1)


def _star() -> np.ndarray:
    angles = np.pi / 2 + np.pi * np.arange(10) / 5
    radii = np.where(np.arange(10) % 2 == 0, 1.1, 0.5)
    return np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)


def _arm(bent: bool) -> np.ndarray:
    """Two 0.4-wide bars of length 1.6 meeting at an elbow, bent at a right angle or not."""
    if not bent:
        return np.array([(-0.2, 1.6), (-0.2, -1.6), (0.2, -1.6), (0.2, 1.6)])
    return np.array([(-0.2, 1.6), (-0.2, 0.0), (1.6, -0.2), (1.6, 0.2), (0.2, 0.2), (0.2, 1.6)])


PAIRS = {
    "circle-star": (_circle, _star),
    "arm": (lambda: _arm(True), lambda: _arm(False)),
}
CASES = [("circle-star", "bv2"), ("arm", "bv2"), ("arm", "h2")]


def _solve(pair: str, metric: str, nudge: float = 0.0):
    source, target = (make() for make in PAIRS[pair])
    if nudge:
        # A last-bit change of every input coordinate, like another CPU's rounding.
        source = source + nudge * np.random.default_rng(0).standard_normal(source.shape)
    # The arm bends in place with its elbow kept where it is, as the add-on's Articulated
    # preset morphs it. Solved on one centre instead, its H² end slides along the straight
    # bar, and a nudged re-solve stopped 1.2% of the size apart on Python 3.13 (the stopping
    # test is on the objective, whose decrease along that slide is slow): docs/method.md,
    # "The same result on every machine".
    options = {**SIZE, "align_translation": pair != "arm"}
    return geodesic(source, target, metric=metric, **options), source, target


def _size(path: np.ndarray) -> float:
    ends = np.concatenate([path[0], path[-1]])
    return float(np.ptp(ends, axis=0).max())


def _assert_same_morph(path: np.ndarray, other: np.ndarray, target: np.ndarray) -> None:
    size = _size(path)
    # Exact ends on both: the first curve is the source, the last lies on the target.
    np.testing.assert_allclose(other[0], path[0], atol=1e-9 * size)
    for ends in (path[-1], other[-1]):
        assert distance_to_polygon(ends, target).max() < 1e-9 * size
    apart = np.linalg.norm(other - path, axis=-1).max(axis=-1) / size
    assert apart.max() < AGREE, f"in-betweens apart by {np.round(apart, 4)} of the size"


@pytest.mark.parametrize(("pair", "metric"), CASES)
def test_inputs_changed_in_their_last_bits_give_the_same_morph(pair: str, metric: str) -> None:
    result, _, target = _solve(pair, metric)
    nudged, _, _ = _solve(pair, metric, nudge=1e-12)
    assert result.status == nudged.status == "converged"
    # The nudge did reach the solve (else this test would compare a solve with itself).
    assert not np.array_equal(result.path, nudged.path)
    _assert_same_morph(result.path, nudged.path, target)
    # The energy is flat along the valley the two stop in, so it is held to the paths'
    # tolerance: measured 0.37% apart at most (the H² arm); another valley is 30% off (the
    # H² arm's two basins, docs/method.md).
    assert nudged.energy == pytest.approx(result.energy, rel=AGREE)


_OTHER_CPU = """
import json, sys
import numpy as np
sys.path.insert(0, {repo!r})
sys.path.insert(0, {tests!r})
from test_reproducible import _solve
result, _, _ = _solve({pair!r}, {metric!r})
json.dump({{"path": result.path.tolist(), "status": result.status}}, open({out!r}, "w"))
"""


@pytest.mark.parametrize(("pair", "metric"), [CASES[0], CASES[2]])
def test_another_cpus_vector_code_gives_the_same_morph(pair, metric, tmp_path) -> None:
    """The solve in a process whose XLA may use only SSE4.2, as an older or another CPU's
    code would: the same morph within ``AGREE``."""
    out = tmp_path / "path.json"
    script = _OTHER_CPU.format(
        repo=str(REPO), tests=str(Path(__file__).parent), pair=pair, metric=metric, out=str(out)
    )
    env = {**os.environ, "XLA_FLAGS": "--xla_cpu_max_isa=SSE4_2"}
    subprocess.run([sys.executable, "-c", script], env=env, check=True, timeout=600)
    other = json.loads(out.read_text())
    result, _, target = _solve(pair, metric)
    other_path = np.asarray(other["path"])
    if np.array_equal(other_path, result.path):
        pytest.skip("this CPU runs the same vector code with SSE4.2 alone")
    assert result.status == other["status"] == "converged"
    _assert_same_morph(result.path, other_path, target)
