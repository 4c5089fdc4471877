# SPDX-License-Identifier: GPL-3.0-or-later
"""Enabling and disabling the extension, its defaults and presets (no solve)."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import textwrap

import bpy
import numpy as np
import pytest
from addon_env import MODULE, REPO, USER_RESOURCES, disable, enable


def _registered() -> dict[str, bool]:
    return {
        "operator": hasattr(bpy.types, "CURVE_MORPH_OT_geodesic_morph"),
        "preset operator": hasattr(bpy.types, "CURVE_MORPH_OT_apply_preset"),
        "panel": hasattr(bpy.types, "VIEW3D_PT_curve_morph"),
        "scene settings": hasattr(bpy.types.Scene, "curve_morph"),
        "object record": hasattr(bpy.types.Object, "curve_morph"),
        "menu entry": any(
            getattr(f, "__name__", "") == "draw_object_menu"
            for f in getattr(bpy.types.VIEW3D_MT_object.draw, "_draw_funcs", ())
        ),
    }


def test_enable_disable_twice() -> None:
    """Register and unregister leave nothing behind, and can run again."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    for _ in range(2):
        enable()
        assert all(_registered().values()), _registered()
        assert MODULE in bpy.context.preferences.addons
        bpy.ops.curve_morph.geodesic_morph.get_rna_type()
        disable()
        assert not any(_registered().values()), _registered()
        assert MODULE not in bpy.context.preferences.addons


def test_enable_is_fast_and_does_not_load_jax() -> None:
    """Enabling (in a fresh process, as Blender starting up) stays well under 0.2 s and never
    imports JAX: the solver is loaded by the first solve."""
    script = textwrap.dedent(
        f"""
        import json, sys, time
        import bpy
        start = time.perf_counter()
        bpy.ops.preferences.addon_enable(module={MODULE!r})
        seconds = time.perf_counter() - start
        print(json.dumps({{"seconds": seconds, "jax": "jax" in sys.modules,
                          "enabled": {MODULE!r} in bpy.context.preferences.addons}}))
        """
    )
    env = {**os.environ, "BLENDER_USER_RESOURCES": str(USER_RESOURCES)}
    # Twice: the first run writes the add-on's .pyc files, as a first Blender start does.
    for _ in range(2):
        output = subprocess.run(
            [sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True,
            cwd=REPO, timeout=120,
        ).stdout  # fmt: skip
    report = json.loads(output.strip().splitlines()[-1])
    assert report["enabled"]
    assert not report["jax"], "enabling the add-on imported JAX"
    # Enabling is meant to take under 0.2 s (docs/benchmarks.md, "Add-on": 0.09 s); the
    # bound of 0.5 s leaves room for a loaded CI machine.
    assert report["seconds"] < 0.5, report


def test_defaults_come_from_the_solver(extension) -> None:
    """Every solver option the UI shows starts at the solver's own default."""
    from_solver = extension.solver_core.SolverOptions.defaults()
    shown = extension.addon.properties.read_settings(bpy.context.scene.curve_morph)
    for field in extension.addon.settings.SOLVER_FIELDS:
        expected, actual = getattr(from_solver, field), getattr(shown, field)
        if field == "weights":
            # None, the metric's own weights; the greyed-out field shows BV²'s.
            assert actual is None
            shown_field = tuple(bpy.context.scene.curve_morph.weights)
            np.testing.assert_allclose(shown_field, expected, rtol=1e-6)
        elif isinstance(expected, float):
            # Blender stores float properties as float32 (7 significant digits).
            assert actual == pytest.approx(expected, rel=1e-6), field
        elif isinstance(expected, tuple):
            np.testing.assert_allclose(actual, expected, rtol=1e-6, err_msg=field)
        else:
            assert actual == expected, field


def test_presets_set_metric_and_reset_solver_options(extension) -> None:
    settings = bpy.context.scene.curve_morph
    settings.steps = 33
    settings.kernel_sigma = 0.7
    settings.use_scene_frame_range = False
    settings.frame_start, settings.frame_end = 5, 45
    settings.output_name = "mine"

    bpy.ops.curve_morph.apply_preset(preset="SMOOTH")
    defaults = extension.solver_core.SolverOptions.defaults()
    assert settings.metric == "H2"
    assert settings.output_type == "BEZIER"
    assert settings.steps == defaults.steps
    # float32 storage, as above.
    assert settings.kernel_sigma == pytest.approx(defaults.kernel_sigma, rel=1e-6)
    # The frame range and name are the user's, not the preset's.
    assert (settings.use_scene_frame_range, settings.frame_start, settings.frame_end) == (
        False, 5, 45,
    )  # fmt: skip
    assert settings.output_name == "mine"

    # The metric's own weights by default: the field is greyed out and passes None.
    assert settings.use_metric_weights
    bpy.ops.curve_morph.apply_preset(preset="PAPER")
    assert (settings.metric, settings.output_type) == ("BV2", "POLY")
    assert not settings.use_metric_weights
    assert tuple(settings.weights) == pytest.approx((1.0, 0.0, 1.0))
    assert not settings.self_avoid
    assert not settings.second_start
    bpy.ops.curve_morph.apply_preset(preset="ARTICULATED")
    assert (settings.metric, settings.output_type) == ("BV2", "POLY")
    assert not settings.align_translation
    assert settings.use_metric_weights and settings.self_avoid  # reset again


def test_settings_from_mapping_rejects_bad_values(extension) -> None:
    settings = extension.addon.settings
    MorphError = extension.addon.errors.MorphError
    good = settings.settings_from_mapping({"metric": "H2", "steps": 7, "weights": [1, 2, 3]})
    assert (good.metric, good.steps, good.weights) == ("h2", 7, (1.0, 2.0, 3.0))
    for values, message in (
        ({"stepz": 3}, "unknown setting"),
        ({"steps": "ten"}, "steps must be a whole number"),
        ({"steps": 1}, "steps must be an integer >= 2"),
        ({"metric": "l2"}, "unknown metric"),
        ({"weights": [1, 2]}, "weights must be a list of three numbers"),
        ({"weights": [0, 0, 0]}, "weights are all zero"),
        ({"eps": -1.0}, "eps must be a finite number > 0"),
        ({"align_rotation": "yes"}, "align_rotation must be true or false"),
        ({"second_start": 1}, "second_start must be true or false"),
        ({"timing": "bouncy"}, "unknown timing"),
    ):
        with pytest.raises(MorphError, match=message):
            settings.settings_from_mapping(values)


def test_preset_values_are_plain_settings(extension) -> None:
    settings = extension.addon.settings
    for preset in settings.PRESETS.values():
        made = preset.settings().validate()
        changed = {
            f.name
            for f in dataclasses.fields(made)
            if getattr(made, f.name) != getattr(settings.MorphSettings(), f.name)
        }
        assert changed <= set(preset.values), (preset.label, changed)
