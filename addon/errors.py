# SPDX-License-Identifier: GPL-3.0-or-later
"""The add-on's domain errors: operators turn them into ``self.report({'ERROR'}, ...)``."""


class MorphError(Exception):
    """Bad input or a failed solve: the message says what is wrong and how to fix it.

    Raised before anything in the scene changes (or after what was made is removed again),
    so catching it never needs a clean-up.
    """


class MorphCancelled(MorphError):
    """The user (Esc) or the caller stopped the solve; nothing was changed."""
