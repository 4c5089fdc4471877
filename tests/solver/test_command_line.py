# SPDX-License-Identifier: GPL-3.0-or-later
"""The command line, ``python -m solver_core``: solve and the benchmark's sections."""

import json

import numpy as np
import pytest

from solver_core import _shapes, geodesic
from solver_core.__main__ import main


def test_solve_writes_the_path_from_csv_and_json_inputs(tmp_path):
    source, target = _shapes.circle(40), _shapes.ellipse(50)
    # A CSV with a header, and JSON's {"points": ...} form: both read as given.
    lines = ["x,y"] + [f"{float(x)!r},{float(y)!r}" for x, y in source]
    (tmp_path / "source.csv").write_text("\n".join(lines) + "\n")
    (tmp_path / "target.json").write_text(json.dumps({"points": target.tolist()}))
    out = tmp_path / "path.json"
    flags = ["--metric", "h2", "--steps", "4", "--points", "32", "--out", str(out)]
    code = main(["solve", str(tmp_path / "source.csv"), str(tmp_path / "target.json"), *flags])
    written = json.loads(out.read_text())
    # The same solve through the API: files and flags must reach it unchanged (the CSV's
    # repr() floats and JSON read back exactly, and a solve is deterministic in a process).
    expected = geodesic(source, target, metric="h2", steps=4, points=32)
    assert code == (0 if expected.converged else 1)
    assert written["options"]["metric"] == "h2" and written["options"]["points"] == 32
    np.testing.assert_array_equal(np.asarray(written["path"]), expected.path)
    assert written["energy"] == expected.energy


def test_solve_reports_bad_input_and_writes_nothing(tmp_path, capsys):
    (tmp_path / "source.csv").write_text("0,0\n1,0\n")  # two points: no closed curve
    (tmp_path / "target.csv").write_text("0,0\n1,0\n0,1\n")
    out = tmp_path / "path.json"
    code = main(
        ["solve", str(tmp_path / "source.csv"), str(tmp_path / "target.csv"), "--out", str(out)]
    )
    assert code == 2
    assert "at least 3 distinct points" in capsys.readouterr().err
    assert not out.exists()


def test_bench_runs_only_the_sections_asked_for(tmp_path):
    # The benchmarks live in benchmarks/ beside the package, found by the command line.
    out = tmp_path / "bench.json"
    assert main(["bench", "--repeats", "1", "--only", "optimiser", "--out", str(out)]) == 0
    report = json.loads(out.read_text())
    assert set(report) == {"repeats", "optimiser_ms"}
    overhead = report["optimiser_ms"]
    assert [(row["lbfgs"][:7], row["memory"]) for row in overhead["rows"]] == [
        ("Optax, ", 30),
        ("Optax, ", 30),
        ("Optax, ", 10),
        ("compact", 30),
    ]
    assert [row["step"] for row in overhead["inner_products"]] == [
        "update only",
        "update with a fused multiply-and-sum",
        "update with optax.tree.vdot",
    ]
    assert all(row["ms_per_iteration"] > 0 for row in overhead["rows"])


def test_bench_refuses_an_unknown_section_and_names_the_known_ones(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["bench", "--only", "warmup"])
    assert exit_info.value.code == 2
    assert "first-call" in capsys.readouterr().err
