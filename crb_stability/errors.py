"""
The package's errors, in one place: what a user gets told, and by which exception.

- :class:`ParameterError`: a parameter (from a params file, ``ros2 param set``, the command
  line or Python) is missing or invalid; its ``name`` names it.
- :class:`ParameterFileError`: a parameters file cannot be read as rcl reads it, or names a
  parameter no node of the package declares; the message starts with the file (and line).
- :class:`UrdfError`: a robot description (URDF) that cannot be the arm: it does not parse, lacks
  a joint the parameters name, ...; the message starts with where it came from (and line).
- :class:`MalformedMessage`: bytes that are not a serialized message of the expected type.
- :class:`McapChunkError`: an MCAP file whose chunks' records do not add up (the analysis
  reports it as a corrupt recording).
- :class:`AnalysisError`: a recording cannot be analysed (no such file, a missing topic, no
  usable joint state, ...); ``stability_analyze`` exits with status 1.
- :class:`OutputError`: an output path that the tool may not write (something it did not
  write is there, or it is an input); nothing was written. A command line exits 1.

A message quotes what it got through :func:`excerpt`: a bounded excerpt, never a whole input
(a list of a million joint names once made one 10.9 MB line).
"""

import reprlib

__all__ = ['AnalysisError', 'MalformedMessage', 'McapChunkError', 'OutputError',
           'ParameterError', 'ParameterFileError', 'UrdfError', 'YamlBoundError', 'excerpt',
           'shortened']

#: At most this many characters of any value a message quotes.
EXCERPT_CHARS = 80

_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxtuple, _REPR.maxdict = 2, 6, 6, 4
_REPR.maxstring, _REPR.maxlong, _REPR.maxother = 60, 40, 60


def excerpt(value):
    """Return ``repr(value)`` cut to :data:`EXCERPT_CHARS` (long containers as ``...``)."""
    return shortened(_REPR.repr(value))


def shortened(text):
    """Return ``text`` (a path, a name) cut to :data:`EXCERPT_CHARS`, ``...`` in the middle."""
    if len(text) <= EXCERPT_CHARS:
        return text
    half = (EXCERPT_CHARS - 3) // 2
    return text[:half] + '...' + text[len(text) - half:]


class ParameterError(ValueError):
    """A parameter value is invalid; ``name`` names it, ``reason`` says what is expected."""

    def __init__(self, name, message):
        super().__init__(f"invalid parameter '{name}': {message}")
        self.name, self.reason = name, message


class ParameterFileError(ParameterError):
    """A parameters file is wrong: ``FILE[:LINE]: what``; ``name`` is the file."""

    def __init__(self, path, message, line=None):
        ValueError.__init__(self, f'{path}{"" if line is None else f":{line}"}: {message}')
        self.name, self.reason, self.line = str(path), message, line


class UrdfError(ValueError):
    """A robot description is wrong: ``SOURCE[:LINE]: what``; ``source`` says where it is from."""

    def __init__(self, source, message, line=None):
        super().__init__(f'{source}{"" if line is None else f":{line}"}: {message}')
        self.source, self.reason, self.line = str(source), message, line


class YamlBoundError(ValueError):
    """A YAML file past its bounds or no YAML: ``reason``, and the ``line`` where known."""

    def __init__(self, reason, line=None):
        super().__init__(reason if line is None else f'line {line}: {reason}')
        self.reason, self.line = reason, line


class MalformedMessage(ValueError):
    """Bytes that are not a serialized message of the expected type."""


class McapChunkError(ValueError):
    """An MCAP file that is not what its records say (a chunk's checksum, sizes, a record)."""


class AnalysisError(Exception):
    """Bad input: the message says what and where; exit status 1."""


class OutputError(Exception):
    """An output the tool may not write: ``option: why``; ``option`` names the option."""

    def __init__(self, option, message):
        super().__init__(f'{option}: {message}')
        self.option, self.reason = option, message
