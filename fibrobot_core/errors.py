"""The error hierarchy.  Every message says what was wrong and what to do."""

from __future__ import annotations


class FibrobotError(Exception):
    """Base of every error Fibrobot raises on purpose."""


class BadInputError(FibrobotError, ValueError):
    """An image, array or file that cannot be analysed as given."""


class ParameterError(FibrobotError, ValueError):
    """A parameter set or parameter file that is malformed or out of range."""
