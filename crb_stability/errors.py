"""
The package's errors, in one place: what a user gets told, and by which exception.

- :class:`ParameterError`: a parameter (from a params file, ``ros2 param set``, the command
  line or Python) is missing or invalid; its ``name`` names it.
- :class:`MalformedMessage`: bytes that are not a serialized message of the expected type.
- :class:`AnalysisError`: a recording cannot be analysed (no such file, a missing topic, no
  usable joint state, ...); ``stability_analyze`` exits with status 1.
"""

__all__ = ['AnalysisError', 'MalformedMessage', 'ParameterError']


class ParameterError(ValueError):
    """A parameter value is invalid; ``name`` names it, ``reason`` says what is expected."""

    def __init__(self, name, message):
        super().__init__(f"invalid parameter '{name}': {message}")
        self.name, self.reason = name, message


class MalformedMessage(ValueError):
    """Bytes that are not a serialized message of the expected type."""


class AnalysisError(Exception):
    """Bad input: the message says what and where; exit status 1."""
