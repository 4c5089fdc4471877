# SPDX-License-Identifier: GPL-3.0-or-later
"""The add-on's user interface: the sidebar panel and the Object menu entry."""

from . import menu, panel

classes = panel.classes

__all__ = ["classes", "menu", "panel"]
