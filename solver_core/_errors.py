# SPDX-License-Identifier: GPL-3.0-or-later
"""The one exception type the solver raises for bad input."""


class InputError(ValueError):
    """Bad input to the solver: the message says what is wrong and how to fix it.

    A subclass of :class:`ValueError`, so callers that only know the standard library can
    still catch it. Nothing has been computed when it is raised.
    """
