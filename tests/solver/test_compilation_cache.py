# SPDX-License-Identifier: GPL-3.0-or-later
"""The persistent compilation cache: a fresh process with a warm cache traces no loop."""

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from solver_core._jit import export_key

REPO = Path(__file__).resolve().parents[2]

# One small BV² solve of a cornered pair (every stage, the sliding end's band included),
# in a fresh process; prints how often the objective was traced and the path it found.
_CHILD = textwrap.dedent(
    """
    import functools, json, sys
    from solver_core import _objective, _shapes, enable_compilation_cache, geodesic

    if sys.argv[1] != "-":
        enable_compilation_cache(sys.argv[1])
    traced = []
    objective = _objective.objective

    @functools.wraps(objective)  # Optax reads its signature
    def counting(*args, **kwargs):
        traced.append(1)  # Python runs the objective only while JAX traces it
        return objective(*args, **kwargs)

    _objective.objective = counting
    result = geodesic(_shapes.circle(40), _shapes.square(), metric="bv2", steps=5,
                      points=32, max_iterations=60, relax_iterations=20)
    print(json.dumps({"traced": len(traced), "path": result.path.tolist(),
                      "iterations": result.iterations}))
    """
)


def _solve_in_a_fresh_process(cache: str) -> dict:
    completed = subprocess.run(
        [sys.executable, "-c", _CHILD, cache],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=300,
        check=True,
    )
    return json.loads(completed.stdout.strip().splitlines()[-1])


def test_a_fresh_process_with_a_warm_cache_traces_no_iteration_loop(tmp_path):
    cache = tmp_path / "cache"
    # A file an older version of the package saved: pruned when this version saves its own.
    (cache / "curve_morph").mkdir(parents=True)
    stale = cache / "curve_morph" / "runners_run_chunk-000000000000-0123.jaxexport"
    stale.write_bytes(b"an old program")
    first = _solve_in_a_fresh_process(str(cache))
    exported = list((cache / "curve_morph").glob("runners_run_chunk-*.jaxexport"))
    assert first["traced"] > 0 and len(exported) == 1 and not stale.exists()
    second = _solve_in_a_fresh_process(str(cache))
    assert second["traced"] == 0
    # The same program, loaded instead of traced: the same iterates to the last bit.
    assert second["iterations"] == first["iterations"]
    np.testing.assert_array_equal(second["path"], first["path"])
    # And the program it saved is the one plain jax.jit compiles, wrapped in a call that
    # XLA inlines: bit for bit the same iterates as without a cache.
    plain = _solve_in_a_fresh_process("-")
    assert plain["iterations"] == first["iterations"]
    np.testing.assert_array_equal(plain["path"], first["path"])


def test_a_damaged_saved_program_is_rebuilt(tmp_path):
    cache = tmp_path / "cache"
    first = _solve_in_a_fresh_process(str(cache))
    (saved,) = (cache / "curve_morph").glob("runners_run_chunk-*.jaxexport")
    saved.write_bytes(b"not a program")
    again = _solve_in_a_fresh_process(str(cache))
    assert again["traced"] > 0  # traced anew ...
    np.testing.assert_array_equal(again["path"], first["path"])
    assert saved.stat().st_size > 1000  # ... and saved whole again


def test_the_saved_programs_key_sees_every_shape_and_setting():
    config = ("bv2", "midpoint", "currents", "lbfgs", 30, 25)
    leaves = [jnp.zeros((4, 8, 2)), np.int32(3)]
    tree = jnp.zeros(0)  # any structure will do for the key's own test
    structure = jax.tree.structure((tree, tree))
    key = export_key("run_chunk", config, structure, leaves)
    assert key == export_key("run_chunk", config, structure, list(leaves))
    other_shape = [jnp.zeros((4, 9, 2)), np.int32(3)]
    other_dtype = [jnp.zeros((4, 8, 2), jnp.float32), np.int32(3)]
    other_config = ("h2", *config[1:])
    other_tree = jax.tree.structure((tree, (tree,)))
    keys = {
        export_key("run_chunk", config, structure, other_shape),
        export_key("run_chunk", config, structure, other_dtype),
        export_key("run_chunk", other_config, structure, leaves),
        export_key("run_chunk", config, other_tree, leaves),
        export_key("init", config, structure, leaves),
    }
    assert key not in keys and len(keys) == 5


def test_only_functions_of_plain_settings_are_kept_on_disk(tmp_path):
    # A closure over an array cannot be keyed by its values: it stays in memory only. (In a
    # child process: turning the cache on here would turn it on for the whole session.)
    script = textwrap.dedent(
        """
        import sys
        import jax.numpy as jnp
        from solver_core import enable_compilation_cache
        from solver_core._jit import PersistentJit

        def jitted(value):
            return PersistentJit(lambda x: x * value)

        enable_compilation_cache(sys.argv[1])
        by_array, by_setting = jitted(jnp.ones(3)), jitted(2.0)
        assert by_array._config is None and by_setting._config == (("value", 2.0), ("defaults", ()))
        assert (by_array(jnp.ones(3)) == 1.0).all() and (by_setting(jnp.ones(3)) == 2.0).all()
        """
    )
    subprocess.run([sys.executable, "-c", script, str(tmp_path)], cwd=REPO, timeout=120, check=True)
    assert [p.name.split("-")[0] for p in (tmp_path / "curve_morph").iterdir()] == ["jitted_lambda"]


# A BV² morph of S into Z, small: its first branch's geodesic crosses, so the solve also runs
# the self-avoiding stages (tests/solver/test_self_avoid.py). Prints, per compilation of an
# iteration loop, the thread that compiled it.
# Both children record, per compilation of an iteration loop, the thread that compiled it.
_RECORD_LOOP_COMPILATIONS = textwrap.dedent(
    """
    import json, logging
    import jax

    threads = []

    class Compilations(logging.Handler):
        def emit(self, record):
            if record.getMessage().startswith("Finished XLA compilation of jit(run_chunk)"):
                threads.append(record.threadName)

    logging.getLogger("jax").addHandler(Compilations())
    jax.config.update("jax_log_compiles", True)
    """
)

_AHEAD_CHILD = _RECORD_LOOP_COMPILATIONS + textwrap.dedent(
    """
    from solver_core import GeodesicSolver, SolverOptions
    from tests.solver.test_self_avoid import SMALL, _letter_s, _letter_z
    solver = GeodesicSolver(SolverOptions.create(**SMALL))
    state = solver.init(_letter_s(), _letter_z())
    stages = set()
    while not solver.terminate(state):
        stages.add(state.stages[state.stage_index].name)
        state = solver.step(state)
    print(json.dumps({"threads": threads, "stages": sorted(stages)}))
    """
)


def test_both_iteration_loops_compile_ahead_on_a_worker_and_only_once():
    completed = subprocess.run(
        [sys.executable, "-c", _AHEAD_CHILD],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=300,
        check=True,
    )
    report = json.loads(completed.stdout.strip().splitlines()[-1])
    assert any("untangle" in name for name in report["stages"])  # both loops ran
    # Each loop compiled once, on the worker, while the set-up and the first branch ran: a
    # placeholder of other shapes or types than the solve's own arguments would make the
    # solve compile it a second time, on the main thread.
    assert len(report["threads"]) == 2
    assert all(name.startswith("curve-morph-jit") for name in report["threads"])


_TARGET_ONLY_CHILD = _RECORD_LOOP_COMPILATIONS + textwrap.dedent(
    """
    from solver_core import GeodesicSolver, SolverOptions, _jit, _shapes, geodesic
    small = {"steps": 5, "points": 48, "max_iterations": 40, "relax_iterations": 10}
    source, target = _shapes.circle(40), _shapes.square()
    GeodesicSolver(SolverOptions.create(**small)).compile_ahead(target)
    _jit.drain_ahead()  # every program sent ahead is compiled
    before = list(threads)
    geodesic(source, target, **small)
    print(json.dumps({"before": before, "during": threads[len(before):]}))
    """
)


def test_a_loop_compiled_ahead_from_the_target_alone_is_the_one_the_solve_runs():
    # What morph_parts does for the next part while one solves: the sizes come from the
    # target alone. The solve after it (circle → square crosses nowhere: the plain loop only)
    # then compiles no loop of its own, so the placeholders had the solve's shapes and types.
    completed = subprocess.run(
        [sys.executable, "-c", _TARGET_ONLY_CHILD],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=300,
        check=True,
    )
    report = json.loads(completed.stdout.strip().splitlines()[-1])
    assert len(report["before"]) == 1 and report["before"][0].startswith("curve-morph-jit")
    assert report["during"] == []
