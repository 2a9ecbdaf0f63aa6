"""
YAML composed within bounds: its size, its aliases' expansion and its nesting, before use.

A 510-byte "billion laughs" file had run ``stability_analyze`` 68 s to 2.7 GB and a
MemoryError, and the nodes 63 s before rcl saw it. Composing (PyYAML's SafeLoader, nothing
constructed) keeps an alias one node; the walk here counts what the aliases expand to, as
anything that reads the file (rcl, rosbags' YAML loader) would. Used for parameter files and
a recording's ``metadata.yaml``.
"""

from pathlib import Path

import yaml

from .errors import shortened, YamlBoundError

__all__ = ['compose_file', 'MAX_DEPTH', 'MAX_FILE_BYTES', 'MAX_VALUES']

#: A file's bounds: its size [bytes], the values its aliases expand to, and how deep it nests
#: (the package's own parameter files hold about 2 000 values).
MAX_FILE_BYTES, MAX_VALUES, MAX_DEPTH = 16 << 20, 100_000, 32


def compose_file(path, errors='strict'):
    """
    Return the root node of the YAML file ``path`` (None: empty), composed within the bounds.

    ``errors``: how bytes that are no UTF-8 are decoded (``open``'s ``errors``).

    Raises :class:`~crb_stability.errors.YamlBoundError` (with the line where known) for a
    file that is not a regular file of at most :data:`MAX_FILE_BYTES`, is not YAML, nests
    deeper than :data:`MAX_DEPTH` or expands to more than :data:`MAX_VALUES` values.
    """
    path = Path(path)
    if not path.is_file() or path.stat().st_size > MAX_FILE_BYTES:
        raise YamlBoundError(f'not a regular file of at most {MAX_FILE_BYTES} bytes')
    with open(path, encoding='utf-8', errors=errors) as stream:
        try:
            root = yaml.compose(stream, Loader=yaml.SafeLoader)
        except yaml.YAMLError as err:
            mark = getattr(err, 'problem_mark', None)
            problem = getattr(err, 'problem', None) or str(err)
            raise YamlBoundError('not a YAML file: ' + shortened(' '.join(str(problem).split())),
                                 None if mark is None else mark.line + 1) from None
        except RecursionError:
            raise YamlBoundError('nested too deep') from None
    _check_size(root)
    return root


def _check_size(root):
    """Refuse a composed file that expands to more than MAX_VALUES or nests past MAX_DEPTH."""
    stack, count = [(root, 0)] if root is not None else [], 0
    while stack:
        node, depth = stack.pop()
        count += 1
        if count > MAX_VALUES or depth > MAX_DEPTH:
            raise YamlBoundError(f'more than {MAX_VALUES} values (its aliases expand them)'
                                 if count > MAX_VALUES else
                                 f'nested deeper than {MAX_DEPTH} levels',
                                 node.start_mark.line + 1)
        if isinstance(node, yaml.MappingNode):
            stack += [(n, depth + 1) for pair in node.value for n in pair]
        elif isinstance(node, yaml.SequenceNode):
            stack += [(n, depth + 1) for n in node.value]
