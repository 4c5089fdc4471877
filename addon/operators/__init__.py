# SPDX-License-Identifier: GPL-3.0-or-later
"""The add-on's operators, one per module."""

from . import apply_preset, geodesic_morph, preview_pairing, render_morph

classes = (
    *geodesic_morph.classes,
    *apply_preset.classes,
    *preview_pairing.classes,
    *render_morph.classes,
)
