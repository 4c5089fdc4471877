# SPDX-License-Identifier: GPL-3.0-or-later
"""The settings table (``addon/settings.py``, ``SETTINGS``) and everything derived from it:
each declared setting is a Blender property of the sidebar and the operator with the
table's label, default and range, a field of the panel, a batch flag and a jobs-file key;
and the ranges agree with what the solver accepts (no solve)."""

from __future__ import annotations

import math

import bpy
import pytest


def _same(actual: object, expected: object) -> bool:
    """Equal, with float32's precision for numbers (Blender keeps floats in float32)."""
    if isinstance(expected, float | tuple):
        return actual == pytest.approx(expected, rel=1e-6)
    return actual == expected


def _rna_properties(extension) -> dict[str, object]:
    """The settings' RNA properties: the sidebar's, then the operator's."""
    return {
        "sidebar": bpy.context.scene.curve_morph.bl_rna.properties,
        "operator": bpy.ops.curve_morph.geodesic_morph.get_rna_type().properties,
    }


def test_every_setting_is_a_property_with_the_tables_default_and_range(extension) -> None:
    settings = extension.addon.settings
    Kind = settings.Kind
    for where, properties in _rna_properties(extension).items():
        for setting in settings.SETTINGS:
            rna = properties[setting.blender_name]
            context = f"{where}: {setting.blender_name}"
            assert rna.name == setting.label, context
            assert rna.description.startswith(setting.help), context
            if setting.kind is Kind.CHOICE:
                items = [(item.identifier, item.name) for item in rna.enum_items]
                assert items == [(c.value.upper(), c.label) for c in setting.choices], context
                assert rna.default == setting.default.upper(), context
            elif setting.exponent:
                assert rna.type == "INT", context
                assert rna.default == round(math.log10(setting.default)), context
                assert 10.0**rna.hard_min == pytest.approx(setting.minimum), context
                assert 10.0**rna.hard_max == pytest.approx(setting.maximum), context
            elif setting.kind is Kind.WEIGHTS:
                # None (the metric's own): the field holds BV²'s, greyed out.
                assert setting.default is None and setting.none_when, context
                assert tuple(rna.default_array) == pytest.approx(setting.property_default)
                assert rna.hard_min == setting.minimum, context
                assert rna.soft_max == pytest.approx(setting.soft_maximum), context
            elif setting.kind is Kind.FRAME:
                assert setting.default is None
                assert rna.default == setting.property_default, context
            else:
                assert _same(rna.default, setting.default), context
            if setting.kind in (Kind.INTEGER, Kind.FLOAT) and not setting.exponent:
                if setting.minimum is not None:
                    assert rna.hard_min == pytest.approx(setting.minimum, rel=1e-6), context
                if setting.maximum is not None:
                    assert rna.hard_max == pytest.approx(setting.maximum, rel=1e-6), context
                if setting.soft_maximum is not None:
                    assert rna.soft_max == pytest.approx(setting.soft_maximum), context


def test_the_names_users_rely_on_stay(extension) -> None:
    """Property names (scripts, saved files), flags (batch scripts) and jobs-file keys."""
    settings = extension.addon.settings
    assert extension.addon.properties.SETTINGS_PROPERTY_NAMES == (
        "metric", "steps", "points", "output_type", "timing", "use_scene_frame_range",
        "frame_start", "frame_end", "output_name", "use_metric_weights", "weights", "eps", "init",
        "align_translation", "align_rotation",
        "second_start", "self_avoid", "method", "max_iterations", "tolerance_exponent", "rule",
        "kernel_sigma", "kernel_delta", "fidelity_weight", "pairing",
    )  # fmt: skip
    keys = {s.name for s in settings.MORPH_SETTINGS}
    assert keys == {
        "metric", "steps", "points", "weights", "eps", "init", "align_translation",
        "align_rotation",
        "second_start", "self_avoid", "method", "max_iterations", "tolerance", "rule",
        "kernel_sigma", "kernel_delta", "fidelity_weight", "frame_start", "frame_end", "timing",
        "output_type", "name", "pairing",
    }  # fmt: skip
    assert {s.flag for s in settings.MORPH_SETTINGS} == {
        "--" + key.replace("_", "-") for key in keys
    }


def test_every_setting_has_a_batch_flag_and_a_jobs_key(extension) -> None:
    """A value given by flag or by jobs-file key arrives in the morph's settings."""
    settings, batch = extension.addon.settings, extension.addon.batch
    Kind = settings.Kind
    parser = batch.build_parser()
    flags = {flag for action in parser._actions for flag in action.option_strings}
    changed = {
        Kind.INTEGER: lambda s: (s.minimum or 0) + 3,
        Kind.FLOAT: lambda s: s.default / 2 if s.default else 1.0,
        Kind.BOOLEAN: lambda s: not s.default,
        Kind.WEIGHTS: lambda s: (2.0, 1.0, 3.0),
        Kind.TEXT: lambda s: "Mine",
        Kind.FRAME: lambda s: 7 if s.name == "frame_start" else 70,
        Kind.CHOICE: lambda s: s.values[-1],
        Kind.PAIRING: lambda s: "0:1,1:-,-:0",
    }
    for setting in settings.MORPH_SETTINGS:
        assert setting.flag in flags, setting.flag
        value = changed[setting.kind](setting)
        from_file = settings.settings_from_mapping({setting.name: value})
        assert getattr(from_file, setting.name) == value, setting.name
        if setting.kind is Kind.BOOLEAN:
            argv = [setting.flag if value else "--no-" + setting.flag[2:]]
        elif setting.kind is Kind.WEIGHTS:
            argv = [setting.flag, *map(str, value)]
        else:
            argv = [setting.flag, str(value).upper() if setting.choices else str(value)]
        args = parser.parse_args(argv)
        from_flag = getattr(args, f"setting_{setting.name}")
        if setting.kind is Kind.WEIGHTS:
            from_flag = tuple(from_flag)
        assert from_flag == value, setting.name
    # Blender-only switches are neither.
    for setting in settings.SETTINGS:
        if setting.blender_only:
            assert setting.flag not in flags
            with pytest.raises(extension.addon.errors.MorphError, match="unknown setting"):
                settings.settings_from_mapping({setting.name: True})


def test_the_solver_accepts_every_value_the_ranges_allow(extension) -> None:
    """Both ends of every range validate (with the other settings at their defaults), so
    nothing a field lets through is refused later by the solver."""
    settings = extension.addon.settings
    Kind = settings.Kind
    for setting in settings.MORPH_SETTINGS:
        for bound in (setting.minimum, setting.maximum):
            if bound is None:
                continue
            if setting.kind is Kind.WEIGHTS:
                for index in range(3):
                    weights = list(settings.SOLVER_DEFAULTS.weights)
                    weights[index] = float(bound)
                    settings.MorphSettings(weights=tuple(weights)).validate()
            else:
                settings.MorphSettings(**{setting.name: bound}).validate()


def test_values_outside_the_ranges_are_refused(extension) -> None:
    """Below every minimum the solver (through its own checks and messages) or the add-on
    refuses the value: for whole numbers one below, for a minimum of 0 any negative number,
    for a positive minimum (a field's floor, not the solver's) zero. An integer maximum is
    the add-on's own."""
    settings = extension.addon.settings
    Kind = settings.Kind
    MorphError = extension.addon.errors.MorphError
    for setting in settings.MORPH_SETTINGS:
        if setting.minimum is None:
            continue
        if setting.kind is Kind.INTEGER:
            below = setting.minimum - 1
        elif setting.minimum == 0:
            below = -1e-9
        else:
            below = 0.0
        value = (below, 1.0, 1.0) if setting.kind is Kind.WEIGHTS else below
        with pytest.raises(MorphError, match=setting.name):
            settings.MorphSettings(**{setting.name: value}).validate()
        if setting.kind is Kind.INTEGER and setting.maximum is not None:
            with pytest.raises(MorphError, match=f"{setting.name} must be at most"):
                settings.MorphSettings(**{setting.name: setting.maximum + 1}).validate()


def test_choices_are_the_solvers(extension) -> None:
    """Every choice of a solver option is one the solver takes; any other it refuses."""
    settings = extension.addon.settings
    SolverOptions, InputError = (
        extension.solver_core.SolverOptions,
        extension.solver_core.InputError,
    )
    for setting in settings.MORPH_SETTINGS:
        if setting.kind is not settings.Kind.CHOICE or not setting.solver:
            continue
        for value in setting.values:
            SolverOptions.create(**{setting.name: value})
        with pytest.raises(InputError, match=f"unknown {setting.name}"):
            SolverOptions.create(**{setting.name: "none of these"})


def test_solver_defaults_flow_from_the_solver(extension) -> None:
    settings = extension.addon.settings
    defaults = extension.solver_core.SolverOptions.defaults()
    for name in settings.SOLVER_FIELDS:
        if name == "weights":
            # None: the solver picks the metric's own, whichever metric is chosen.
            assert settings.SETTING_BY_NAME[name].default is None
            for metric, weights in extension.solver_core.DEFAULT_WEIGHTS.items():
                options = settings.MorphSettings(metric=metric).solver_options()
                chosen = extension.solver_core.SolverOptions.create(**options).weights
                assert chosen == weights, metric
            continue
        assert settings.SETTING_BY_NAME[name].default == getattr(defaults, name), name
        assert getattr(settings.MorphSettings(), name) == getattr(defaults, name), name


class _Layout:
    """Stands in for a bpy UILayout: records which properties are drawn, and whether the
    group they are drawn in is active."""

    def __init__(self, drawn: list, parent: _Layout | None = None) -> None:
        self._drawn, self._parent, self.active = drawn, parent, True

    def _is_active(self) -> bool:
        return self.active and (self._parent is None or self._parent._is_active())

    def column(self, align: bool = False) -> _Layout:
        return _Layout(self._drawn, self)

    row = column

    def label(self, text: str = "") -> None:
        pass

    def panel(self, name: str, default_closed: bool = False) -> tuple[_Layout, _Layout]:
        return _Layout(self._drawn, self), _Layout(self._drawn, self)

    def prop(self, properties: object, name: str) -> None:
        self._drawn.append((name, self._is_active()))


@pytest.mark.parametrize("redo", [False, True])
def test_the_panel_draws_every_setting_once(extension, redo: bool) -> None:
    settings = extension.addon.settings
    properties = bpy.context.scene.curve_morph
    drawn: list = []
    extension.addon.properties.draw_settings(_Layout(drawn), properties, redo=redo)
    names = [name for name, _ in drawn]
    assert names == [s.blender_name for s in settings.SETTINGS]
    # Main section first, then the solver's.
    sections = [settings.SETTING_BY_NAME[n].section for n in settings.SETTING_BY_NAME]
    assert sections == sorted(sections, key=lambda s: s is settings.Section.SOLVER)
    active = dict(drawn)
    assert active["eps"] and not active["frame_start"] and not active["frame_end"]
    assert not active["weights"]  # the metric's own

    properties.metric, properties.use_scene_frame_range = "H2", False
    properties.use_metric_weights = False
    drawn.clear()
    extension.addon.properties.draw_settings(_Layout(drawn), properties, redo=redo)
    active = dict(drawn)
    assert not active["eps"] and active["frame_start"] and active["frame_end"]
    assert all(active[n] for n in active if n not in ("eps", "frame_start", "frame_end"))


def test_read_and_write_settings_round_trip(extension) -> None:
    settings, properties = extension.addon.settings, extension.addon.properties
    chosen = settings.MorphSettings(
        metric="h2", steps=12, weights=(2.0, 1.0, 0.5), tolerance=1e-8, frame_start=3,
        frame_end=40, timing="eased", output_type="bezier", name="Mine", second_start=True,
    )  # fmt: skip
    scene = bpy.context.scene.curve_morph
    properties.write_settings(scene, chosen)
    assert scene.tolerance_exponent == -8 and not scene.use_scene_frame_range
    read = properties.read_settings(scene)
    for setting in settings.MORPH_SETTINGS:
        expected, actual = getattr(chosen, setting.name), getattr(read, setting.name)
        assert _same(actual, expected), setting.name
    properties.write_settings(scene, settings.MorphSettings())
    assert scene.use_scene_frame_range
    assert properties.read_settings(scene).frame_start is None


def test_a_pairing_is_read_from_text_or_from_json_pairs(extension) -> None:
    settings, MorphError = extension.addon.settings, extension.addon.errors.MorphError
    assert settings.MorphSettings().pairs() is None
    assert settings.MorphSettings(pairing=" 0:1, 1:- ,-:0 ").pairs() == (
        (0, 1),
        (1, None),
        (None, 0),
    )
    from_json = settings.settings_from_mapping({"pairing": [[0, 1], [1, None], [None, 0]]})
    assert from_json.pairing == "0:1,1:-,-:0"
    for bad in ("0", "0:1:2", "a:b", "-1:0", "0:1,", "²:0"):
        with pytest.raises(MorphError, match="is not a source:target pair"):
            settings.MorphSettings(pairing=bad).validate()
    for bad in ([[0]], [[0, "1"]], [[True, 0]], 3):
        with pytest.raises(MorphError, match="pairing must be"):
            settings.settings_from_mapping({"pairing": bad})
