"""
ROS 2 parameters files, read the way rcl reads them, without ROS.

:func:`read_params_file` flattens a file's ``/**`` and node sections into ``{name: value}``
with rcl's scalar typing (:func:`rcl_scalar`); :func:`read_params_files` stacks several files
and ``NAME:=VALUE`` overrides as ``--ros-args --params-file A --params-file B -p ...`` does.
The shipped defaults are ``config/crb15000.yaml`` (:func:`default_params_path`); its comments
give the provenance of every value.
"""

import difflib
import errno
import math
import os
from pathlib import Path
import re

import yaml

from ..bounded_yaml import compose_file
from ..errors import excerpt, ParameterError, ParameterFileError, YamlBoundError

PACKAGE_NAME = 'crb_stability'
#: Parameters rclpy declares on every node (besides ``qos_overrides.*``).
RCLPY_PARAMETERS = ('use_sim_time', 'start_type_description_service')


DEFAULT_PARAMS_FILE = 'crb15000.yaml'


def default_params_path():
    """
    Return the path of the packaged ``config/crb15000.yaml``.

    Looks in the ament index first (a colcon or ROS install), then in the source tree.
    """
    try:
        from ament_index_python.packages import get_package_share_directory
        path = Path(get_package_share_directory(PACKAGE_NAME)) / 'config' / DEFAULT_PARAMS_FILE
        if path.is_file():
            return path
    except (ImportError, LookupError, OSError):
        pass    # not installed through ament (no AMENT_PREFIX_PATH, or another package set)
    path = Path(__file__).resolve().parents[2] / 'config' / DEFAULT_PARAMS_FILE
    if not path.is_file():
        raise FileNotFoundError(
            f'{DEFAULT_PARAMS_FILE} not found in the ament index nor at {path}')
    return path


_TRUE = ('Y', 'y', 'yes', 'Yes', 'YES', 'true', 'True', 'TRUE', 'on', 'On', 'ON')


_FALSE = ('N', 'n', 'no', 'No', 'NO', 'false', 'False', 'FALSE', 'off', 'Off', 'OFF')


_INTEGER = re.compile(r'\s*[+-]?(0[xX][0-9a-fA-F]+|0[0-7]*|[1-9][0-9]*)')


_DOUBLE = re.compile(r'\s*[+-]?((\d+\.?\d*|\.\d+)([eE][+-]?\d+)?|inf(inity)?|nan)',
                     re.IGNORECASE)


_SPECIAL = {f'{sign}.{word}': value for sign in ('', '+', '-')
            for word, value in (('inf', math.inf), ('Inf', math.inf), ('INF', math.inf),
                                ('nan', math.nan), ('NaN', math.nan), ('NAN', math.nan))}


def rcl_scalar(text, quoted=False):
    """
    Type a YAML scalar as rcl's parameter parser does (``rcl_yaml_param_parser``).

    Quoted: a string. Otherwise, in this order: a bool (``true``/``yes``/``on``/``y`` and
    their negatives, in the spellings rcl lists), an integer (``strtol`` base 0: decimal,
    ``0x`` hex, leading ``0`` octal), a double (``strtod``: ``4.4e4`` is one, which YAML 1.1
    reads as a string; ``.inf``, ``.nan``), else a string.
    """
    if quoted:
        return text
    if text in _TRUE or text in _FALSE:
        return text in _TRUE
    if _INTEGER.fullmatch(text):
        digits = text.strip().lstrip('+-')
        base = 16 if digits[:2] in ('0x', '0X') else 8 if digits[:1] == '0' and digits != '0' \
            else 10
        value = int(text.strip().replace('0x', '').replace('0X', ''), base)
        if -2 ** 63 <= value < 2 ** 63:               # else strtol overflows: a double
            return value
    if text in _SPECIAL:
        return -_SPECIAL[text] if text.startswith('-') and text[1:] in _SPECIAL else \
            _SPECIAL[text]
    if _DOUBLE.fullmatch(text):
        value = float(text)
        mantissa = text.lower().split('e')[0]
        # strtod's range errors (overflow to inf, underflow to 0): rcl keeps the string.
        overflow = math.isinf(value) and 'inf' not in mantissa
        underflow = value == 0.0 and re.search('[1-9]', mantissa)
        if overflow or underflow:
            return text
        return value
    return text


def _rcl_value(node, path):
    """Convert a composed YAML node to parameter values with rcl's scalar rules."""
    if isinstance(node, yaml.MappingNode):
        return {_rcl_value(key, path): _rcl_value(value, path) for key, value in node.value}
    if isinstance(node, yaml.SequenceNode):
        items = [_rcl_value(item, path) for item in node.value]
        kinds = {bool if isinstance(v, bool) else type(v) for v in items}
        if len(kinds) > 1:
            raise ParameterFileError(path, 'a sequence mixes types (rcl needs one type per '
                                     f'array, e.g. all doubles: write 1.0, not 1): '
                                     f'{excerpt(items)}',
                                     node.start_mark.line + 1)
        return items
    if not node.style and node.value == '':
        raise ParameterFileError(path, 'no value', node.start_mark.line + 1)
    return rcl_scalar(node.value, quoted=node.style in ("'", '"'))


def read_params_file(path=None, node_name=None, any_namespace=False):
    """
    Read a ROS 2 parameters YAML file into a flat ``{name: value}`` dict.

    The ``/**`` section is read first, then the section of ``node_name`` (with or without a
    leading slash) on top of it, as rcl does; with ``any_namespace`` also every section rcl
    could give that node in some namespace (``/arm3/monitor_node``, ``/**/monitor_node``,
    ``/arm3/*``), in file order: what a typo check reads. Nested mappings become dotted names,
    as ROS flattens them (``fuzzy: {acceleration: {low: ...}}`` -> ``fuzzy.acceleration.low``).
    Scalars are typed as rcl types them (:func:`rcl_scalar`), so a file reads as the nodes
    read it. ``None`` reads the packaged defaults.
    """
    path = default_params_path() if path is None else Path(path)
    if not path.exists():                   # as open() says it
        raise FileNotFoundError(errno.ENOENT, os.strerror(errno.ENOENT), str(path))
    try:
        root = compose_file(path)
    except YamlBoundError as err:
        raise ParameterFileError(path, f'{err.reason}: not a parameters file', err.line) from None
    if root is not None and not isinstance(root, yaml.MappingNode):
        raise ParameterFileError(path, 'expected a ROS 2 parameters file: a mapping of node '
                                 'names ("/**", "monitor_node", ...) to ros__parameters')
    # Every section holds a ros__parameters mapping (rcl refuses the file otherwise).
    for key_node, value_node in (root.value if root is not None else ()):
        inner = {k.value: v for k, v in value_node.value} \
            if isinstance(value_node, yaml.MappingNode) else {}
        if not isinstance(inner.get('ros__parameters'), yaml.MappingNode):
            raise ParameterFileError(
                path, f"section '{key_node.value}' has no ros__parameters mapping (expected "
                f'{key_node.value}: {{ros__parameters: {{name: value, ...}}}})',
                key_node.start_mark.line + 1)
    document = _rcl_value(root, path) if root is not None else {}
    sections = ['/**'] + ([node_name, '/' + node_name.lstrip('/')] if node_name else [])
    if any_namespace and node_name:
        sections += [key for key in document if isinstance(key, str) and key not in sections
                     and key.rpartition('/')[2] in (node_name.lstrip('/'), '*', '**')]
    flat = {}
    for key in sections:
        body = document.get(key) or {}
        _flatten(body.get('ros__parameters') or {}, '', flat)
    return flat


def unknown_parameters(names, known):
    """
    Return ``(name, nearest known name or None)`` for each of ``names`` no node declares.

    ``known`` holds every parameter the package's nodes declare; rclpy's own
    (``use_sim_time``, ``qos_overrides.*``, ...) count as known.
    """
    out = []
    for name in names:
        if name in known or name in RCLPY_PARAMETERS or name.startswith('qos_overrides.'):
            continue
        near = difflib.get_close_matches(name, sorted(known), n=1, cutoff=0.6)
        out.append((name, near[0] if near else None))
    return out


def unknown_parameter_text(name, nearest):
    """Return the message for an unknown parameter, naming the nearest known name."""
    hint = f" (did you mean '{nearest}'?)" if nearest else ''
    return f"unknown parameter '{name}'{hint}"


def read_params_files(paths, node_name=None, overrides=()):
    """
    Read several parameters files, later ones overriding earlier ones, then ``NAME:=VALUE``.

    As ``--ros-args --params-file A --params-file B -p NAME:=VALUE`` gives a node its
    parameters: each file's ``/**`` section, then its ``node_name`` section; ``overrides`` are
    ``NAME:=VALUE`` strings whose value is read as YAML (``-p rate:=10`` is an integer,
    ``-p names:="[a, b]"`` a list). Raises ParameterError for an override that is not
    ``NAME:=VALUE`` and OSError for a file that cannot be read.
    """
    flat = {}
    for path in paths:
        flat.update(read_params_file(path, node_name))
    for text in overrides:
        name, separator, value = text.partition(':=')
        if not separator or not name:
            raise ParameterError(text, 'expected NAME:=VALUE, as ros2 run -p takes it')
        try:
            flat[name] = yaml.safe_load(value) if value else ''
        except yaml.YAMLError as err:
            raise ParameterError(name, f'value {excerpt(value)} is not YAML: {err}') from None
    return flat


def _flatten(mapping, prefix, out):
    for key, value in mapping.items():
        if isinstance(value, dict):
            _flatten(value, f'{prefix}{key}.', out)
        else:
            out[f'{prefix}{key}'] = value


def add_parameter_options(parser, params_file_help):
    """
    Add ``--params-file F`` (repeatable) and ``-p NAME:=VALUE`` to an argparse parser.

    As ``ros2 run ... --ros-args`` takes them: the files in order, later over earlier, then
    the overrides (``args.params_file`` and ``args.set``, for :func:`read_params_files`).
    """
    parser.add_argument('--params-file', action='append', default=[], metavar='F',
                        help=params_file_help)
    parser.add_argument('-p', action='append', default=[], metavar='NAME:=VALUE', dest='set',
                        help='override one parameter, as ros2 run ... -p does')
