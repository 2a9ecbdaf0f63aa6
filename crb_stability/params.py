"""
Parameters of the arm, the simulator and the monitor: specification, validation, loading.

One table (:data:`ROBOT_SPECS`, :data:`SIM_SPECS`, :data:`MONITOR_SPECS`) says for every
parameter its type, unit, range and meaning. The nodes declare their ROS parameters from it and
:func:`validate` checks values from any source (a ROS params file, ``set_parameters``, Python)
against it, so a bad value is rejected with the same message wherever it comes from.

The shipped defaults are ``config/crb15000.yaml``, a ROS 2 parameters file; see its comments for
the provenance of every value. No rclpy import here: usable offline.

The monitor needs only what it uses (:data:`ARM_SPECS`): joint names, link lengths, the two
inertia columns, the payload switch and, for the ``torque_sensor`` and ``model`` deflection
sources, the joint stiffness; with the model's parameters too (:data:`MODEL_ONLY_SPECS`,
optional there) it reports the modal analysis of :mod:`crb_stability.lyapunov`. The simulator
needs the whole arm (:data:`ROBOT_SPECS`).
"""

from dataclasses import dataclass, replace
import math
from pathlib import Path
import re
import sys

import numpy as np
import yaml

PACKAGE_NAME = 'crb_stability'
DEFAULT_PARAMS_FILE = 'crb15000.yaml'


class ParameterError(ValueError):
    """A parameter value is invalid; ``name`` names it, ``reason`` says what is expected."""

    def __init__(self, name, message):
        super().__init__(f"invalid parameter '{name}': {message}")
        self.name, self.reason = name, message


@dataclass(frozen=True)
class ParamSpec:
    """
    Specification of one parameter.

    ``kind`` is one of ``'float'``, ``'int'``, ``'bool'``, ``'string'``, ``'string_array'``,
    ``'joint_array'`` (floats, one per joint) or ``'float_array'``. Scalars and joint arrays must
    lie in ``[low, high]``; ``low_open`` makes the lower bound exclusive (``> low``).
    ``choices`` restricts strings. ``read_only`` parameters cannot change at runtime.
    A parameter that is not ``required`` may be left unset (``None``). For a robot other than
    the packaged one (other ``joint_names``) a joint array has no default unless
    ``per_joint_default`` gives one value for every joint.
    """

    name: str
    kind: str
    unit: str
    description: str
    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    choices: tuple = ()
    read_only: bool = False
    required: bool = True
    per_joint_default: float = None

    def expected(self):
        """Return the expected form in words, for error messages and descriptors."""
        if self.kind == 'string':
            return 'one of ' + ', '.join(self.choices) if self.choices else 'a string'
        if self.kind == 'string_array':
            return 'a non-empty list of distinct, non-empty strings'
        if self.kind == 'bool':
            return 'true or false'
        bound = f"{'>' if self.low_open else '>='} {self.low:g}" if self.low > -math.inf else ''
        if self.high < math.inf:
            bound = f'{bound} and <= {self.high:g}' if bound else f'<= {self.high:g}'
        what = {'float': 'a finite number', 'int': 'an integer',
                'joint_array': 'a list of finite numbers, one per joint (as joint_names)',
                'float_array': 'a non-empty list of finite numbers'}[self.kind]
        unit = f' [{self.unit}]' if self.unit else ''
        return f'{what}{unit}' + (f', each {bound}' if 'array' in self.kind and bound else
                                  f', {bound}' if bound else '')


#: The range [SI units] of every physical magnitude the model divides or multiplies by. A value
#: outside it is a typo, not an arm: within it every quantity the model derives (products and
#: quotients of a few parameters) stays finite, and the simulator's matrices with it.
MAGNITUDE_LOW, MAGNITUDE_HIGH = 1e-12, 1e12


def _positive_joint_array(name, unit, description):
    return ParamSpec(name, 'joint_array', unit, description, low=MAGNITUDE_LOW,
                     high=MAGNITUDE_HIGH)


#: What the monitor needs of an arm (and the simulator too).
ARM_SPECS = (
    ParamSpec('robot_model', 'string', '', 'Robot model, reported as hardware_id.',
              read_only=True),
    ParamSpec('joint_names', 'string_array', '', 'Joint names, in the order of every per-joint '
              'array.', read_only=True),
    _positive_joint_array('link_length', 'm', 'Link length L: joint axis to the next joint '
                          '(or the tool point) (Table 1).'),
    replace(_positive_joint_array('joint_stiffness', 'N m/rad', 'Joint torsional stiffness S '
                                  '(Table 2); the monitor needs it for the torque_sensor and '
                                  'model deflection sources.'), required=False),
    _positive_joint_array('inertia_without_payload', 'kg m^2',
                          'Link moment of inertia without payload (Table 5).'),
    _positive_joint_array('inertia_at_capacity', 'kg m^2',
                          'Link moment of inertia at rated payload (Table 5).'),
    ParamSpec('payload_attached', 'bool', '', 'True: the at-capacity inertia is the arm '
              'inertia; false: the without-payload inertia.'),
)

#: What the dynamic model needs beyond ARM_SPECS (the monitor's modal analysis, optional there).
MODEL_ONLY_SPECS = (
    ParamSpec('joint_damping', 'joint_array', 'N m s/rad',
              'Viscous damping Ct on the motor-side speed (Table 2 D); negative values inject '
              'energy (Ct + k_e <= 0: the model is not asymptotically stable).',
              low=-MAGNITUDE_HIGH, high=MAGNITUDE_HIGH),
    _positive_joint_array('motor_side_inertia', 'kg m^2', 'Motor-side inertia I1 (assumed, see '
                          'README).'),
    ParamSpec('gearbox_efficiency', 'float', '', 'Gearbox efficiency eta_g (Table 3).',
              low=0.0, low_open=True, high=1.0),
    ParamSpec('motor_efficiency', 'float', '', 'Motor efficiency eta_m (Table 3, 98.80 %).',
              low=0.0, low_open=True, high=1.0),
    ParamSpec('armature_resistance', 'float', 'ohm', 'Armature resistance Ra (Table 4).',
              low=MAGNITUDE_LOW, high=1e6),
    ParamSpec('torque_constant', 'float', 'N m/A', 'Motor torque constant Kt (Table 4).',
              low=MAGNITUDE_LOW, high=1e3),
    ParamSpec('back_emf_constant', 'float', 'V s/rad', 'Back-EMF constant Km (Table 4).',
              low=0.0, high=1e3),
    _positive_joint_array('gear_ratio', '', 'Gear ratio ig (assumed, see README).'),
)

#: The dynamic model of every joint: every value required.
MODEL_SPECS = tuple(replace(spec, required=True) for spec in ARM_SPECS) + MODEL_ONLY_SPECS

#: The whole arm, as the simulator needs it: every value required.
ROBOT_SPECS = MODEL_SPECS + (
    _positive_joint_array('link_mass', 'kg', 'Link mass m (Table 1).'),
    _positive_joint_array('link_inner_diameter', 'm', 'Link tube inner diameter d (Table 1).'),
    _positive_joint_array('link_outer_diameter', 'm', 'Link tube outer diameter D (Table 1).'),
    ParamSpec('armature_voltage_max', 'float', 'V', 'Armature voltage Va; voltages are clamped '
              'to +/-Va (Table 3).', low=0.0, low_open=True, high=1e4),
    ParamSpec('position_lower_limit', 'joint_array', 'rad', 'Lower joint position limit.'),
    ParamSpec('position_upper_limit', 'joint_array', 'rad', 'Upper joint position limit.'),
    _positive_joint_array('velocity_limit', 'rad/s', 'Joint velocity limit.'),
)

VOLTAGE_PROFILES = ('constant', 'step', 'sine', 'chirp')

SIM_SPECS = (
    ParamSpec('rate_hz', 'float', 'Hz', 'Integration and publish rate.', low=0.0,
              low_open=True, high=10000.0),
    ParamSpec('sensor_noise_std', 'float', 'rad', 'Std of Gaussian noise on published '
              'positions [rad] and velocities [rad/s]; 0 disables.', low=0.0, high=1.0),
    ParamSpec('noise_seed', 'int', '', 'Seed of the noise generator; -1 = fresh entropy.',
              low=-1, high=2**31 - 1, read_only=True),
    ParamSpec('voltage_profile', 'string', '', 'Built-in armature voltage profile.',
              choices=VOLTAGE_PROFILES),
    ParamSpec('voltage_amplitude', 'joint_array', 'V', 'Profile amplitude per joint, clamped '
              'to +/-armature_voltage_max.', low=-1e4, high=1e4),
    ParamSpec('voltage_frequency', 'float', 'Hz', 'Sine frequency; chirp start frequency.',
              low=0.0, high=1e3),
    ParamSpec('chirp_end_frequency', 'float', 'Hz', 'Chirp frequency at chirp_duration.',
              low=0.0, high=1e3),
    ParamSpec('chirp_duration', 'float', 's', 'Length of one chirp sweep (it repeats).',
              low=0.0, low_open=True, high=1e6),
    ParamSpec('step_time', 'float', 's', 'Step profile: time of the step.', low=0.0, high=1e6),
    ParamSpec('command_timeout', 'float', 's', 'A /motor_voltages command older than this '
              'hands control back to the profile.', low=0.0, low_open=True, high=1e6),
)

DEFLECTION_SOURCES = ('dual_encoder', 'torque_sensor', 'model')
#: Deflection sources that need the joint stiffness S.
STIFFNESS_SOURCES = ('torque_sensor', 'model')

MONITOR_SPECS = (
    ParamSpec('stability_rate_hz', 'float', 'Hz', 'Rate of /stability arrays; 0 = one array per '
              'received joint state.', low=0.0, high=10000.0),
    ParamSpec('stale_timeout', 'float', 's', 'A joint without valid data for this long is '
              'STALE.', low=0.0, low_open=True, high=3600.0),
    ParamSpec('deflection_source', 'string', '', 'dual_encoder: link minus motor position '
              '(joint_states and motor_states paired by stamp); torque_sensor: joint_states '
              'effort / stiffness; model: -I_arm alpha / stiffness from the estimated link '
              'acceleration (eq. 10).', choices=DEFLECTION_SOURCES),
    ParamSpec('estimation_window', 'float', 's', 'Window of the local polynomial fit that '
              'differentiates the link velocity.', low=0.0, low_open=True, high=10.0),
    ParamSpec('estimation_polyorder', 'int', '', 'Degree of that polynomial.', low=1, high=4),
    ParamSpec('max_sample_gap', 'float', 's', 'A stamp gap (or jump back) longer than this '
              'restarts the estimator.', low=0.0, low_open=True, high=3600.0),
    ParamSpec('motor_state_max_age', 'float', 's', 'A joint state waits this long for the '
              'motor state of its own stamp, then takes the nearest one within this stamp '
              'difference.', low=0.0, low_open=True, high=10.0),
    ParamSpec('frozen_timeout', 'float', 's', 'Values bit-identical on every joint this long '
              'while stamps advance: the joints are STALE (a source republishing old data); '
              '0 disables.', low=0.0, high=3600.0),
) + tuple(
    ParamSpec(f'fuzzy.{name}.joint_scale', 'joint_array', unit, f'Per joint, the fuzzy system '
              f'sees {name} / joint_scale (1: the physical value; a calibrated design sets '
              'it).', low=0.0, low_open=True, per_joint_default=1.0)
    for name, unit in (('acceleration', 'm/s^2'), ('moment_of_inertia', 'kg m^2'),
                       ('deflection', 'm')))

#: Declared by both nodes.
NODE_SPECS = (
    ParamSpec('diagnostics_period', 'float', 's', "Period of the node's statuses on "
              '/diagnostics.', low=0.0, low_open=True, high=3600.0),
)


def select_joints(values, indices, joint_names=None):
    """
    Return parameter values for another set of joints, taken from the joints of ``values``.

    Parameters
    ----------
    values : mapping
        Parameter values (e.g. from :func:`read_params_file`).
    indices : sequence of int
        For each new joint, the joint of ``values`` it copies; repeats are allowed (``[i % 6
        for i in range(96)]`` makes 16 copies of a six-joint arm).
    joint_names : sequence of str, optional
        Names of the new joints; by default the names of the copied joints (give names when
        ``indices`` repeat: joint names must be distinct).

    Returns
    -------
    dict
        ``values`` with every per-joint array (the ``joint_array`` specs) and ``joint_names``
        re-indexed; other values unchanged.

    """
    out = dict(values)
    for spec in ROBOT_SPECS + SIM_SPECS + MONITOR_SPECS:
        if spec.kind == 'joint_array' and values.get(spec.name) is not None:
            out[spec.name] = [values[spec.name][i] for i in indices]
    names = list(values['joint_names'])
    out['joint_names'] = (list(joint_names) if joint_names is not None
                          else [names[i] for i in indices])
    return out


def validate(values, specs):
    """
    Check and normalise parameter values.

    Parameters
    ----------
    values : mapping
        Parameter name -> value (Python scalars, lists, tuples or arrays). Must hold every
        required name in ``specs`` (``None`` counts as missing); ``joint_names`` must be present
        whenever a spec is a joint array.
    specs : iterable of ParamSpec
        The parameters to check and return.

    Returns
    -------
    dict
        Name -> value: floats, ints, bools, strings, tuples of strings, and float arrays of
        shape (n_joints,) for joint arrays; ``None`` for an unset optional parameter.

    Raises
    ------
    ParameterError
        For the first invalid value, naming the parameter and the expected form.

    """
    out = {}
    n_joints = None
    if values.get('joint_names') is not None:
        out['joint_names'] = _check(_spec_by_name('joint_names'), values['joint_names'], None)
        n_joints = len(out['joint_names'])
    for spec in specs:
        if spec.name in out:
            continue
        if values.get(spec.name) is None:
            if spec.required:
                raise ParameterError(spec.name, f'missing; expected {spec.expected()}')
            out[spec.name] = None
            continue
        out[spec.name] = _check(spec, values[spec.name], n_joints)
    return out


def defaults_for(specs, joint_names):
    """
    Return the default value of every spec for a robot with ``joint_names``.

    The defaults are the packaged ``config/crb15000.yaml``. Its per-joint arrays describe the
    CRB 15000's joints: for other ``joint_names`` a joint array has no default (``None``: the
    user's parameters must give it) unless its spec has a ``per_joint_default``.
    """
    packaged = read_params_file(None)
    same_robot = list(joint_names) == list(packaged['joint_names'])
    out = {}
    for spec in specs:
        if spec.name == 'joint_names':
            out[spec.name] = list(joint_names)
        elif spec.kind != 'joint_array' or same_robot:
            out[spec.name] = packaged.get(spec.name)
        elif spec.per_joint_default is not None:
            out[spec.name] = [spec.per_joint_default] * len(joint_names)
        else:
            out[spec.name] = None
    return out


def resolve(given, specs):
    """
    Return validated values: ``given`` (e.g. from parameters files) over the defaults.

    What monitor_node does with its ROS parameters, for offline use: the defaults follow
    ``joint_names`` (:func:`defaults_for`), then every value is validated. Names that are not in
    ``specs`` are ignored, as a node ignores parameters it does not declare.
    """
    joint_names = given.get('joint_names')
    if joint_names is None:
        joint_names = read_params_file(None)['joint_names']
    elif not isinstance(joint_names, (list, tuple)):
        raise ParameterError('joint_names', f'got {joint_names!r}; expected '
                             f'{_spec_by_name("joint_names").expected()}')
    values = defaults_for(specs, joint_names)
    values.update({spec.name: given[spec.name] for spec in specs if spec.name in given})
    return validate(values, specs)


def _spec_by_name(name):
    for spec in ARM_SPECS + ROBOT_SPECS + SIM_SPECS + MONITOR_SPECS + NODE_SPECS:
        if spec.name == name:
            return spec
    raise KeyError(name)


def _check(spec, value, n_joints):
    def fail(why):
        raise ParameterError(spec.name, f'{why}; expected {spec.expected()}')

    if spec.kind == 'bool':
        if not isinstance(value, (bool, np.bool_)):
            fail(f'got {value!r}')
        return bool(value)
    if spec.kind == 'string':
        if not isinstance(value, str) or (spec.choices and value not in spec.choices):
            fail(f'got {value!r}')
        return value
    if spec.kind == 'string_array':
        items = tuple(value) if isinstance(value, (list, tuple)) else None
        if (not items or not all(isinstance(s, str) and s for s in items)
                or len(set(items)) != len(items)):
            fail(f'got {value!r}')
        return items
    if spec.kind in ('float', 'int'):
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
            fail(f'got {value!r}')
        if isinstance(value, int) and abs(value) > sys.float_info.max:
            fail('got an integer beyond the range of a float')
        # int() of inf or nan raises, not fails: test finiteness first.
        if spec.kind == 'int' and not (math.isfinite(value) and int(value) == value):
            fail(f'got {value!r}')
        _check_bounds(spec, np.asarray([value], dtype=float), fail)
        return int(value) if spec.kind == 'int' else float(value)
    # float arrays
    if isinstance(value, (str, bytes)) or not hasattr(value, '__len__'):
        fail(f'got {value!r}')
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):     # OverflowError: an integer beyond float
        fail(f'got {value!r}')
    if array.ndim != 1 or array.size == 0 or any(isinstance(v, (bool, np.bool_)) for v in value):
        fail(f'got {value!r}')
    if spec.kind == 'joint_array' and n_joints is not None and array.size != n_joints:
        fail(f'got {array.size} values for {n_joints} joints')
    _check_bounds(spec, array, fail)
    array.setflags(write=False)
    return array


def _check_bounds(spec, array, fail):
    if not np.all(np.isfinite(array)):
        fail(f'got non-finite value {array.tolist()}')
    too_low = array <= spec.low if spec.low_open else array < spec.low
    if np.any(too_low) or np.any(array > spec.high):
        fail(f'got {array.tolist() if array.size > 1 else array[0]}')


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
    path = Path(__file__).resolve().parent.parent / 'config' / DEFAULT_PARAMS_FILE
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
            raise ParameterError(str(path), f'line {node.start_mark.line + 1}: a sequence '
                                 'mixes types (rcl needs one type per array, e.g. all '
                                 f'doubles: write 1.0, not 1): {items}')
        return items
    if not node.style and node.value == '':
        raise ParameterError(str(path), f'line {node.start_mark.line + 1}: no value')
    return rcl_scalar(node.value, quoted=node.style in ("'", '"'))


def read_params_file(path=None, node_name=None):
    """
    Read a ROS 2 parameters YAML file into a flat ``{name: value}`` dict.

    The ``/**`` section is read first, then the section of ``node_name`` (with or without a
    leading slash) on top of it, as rcl does. Nested mappings become dotted names, as ROS
    flattens them (``fuzzy: {acceleration: {low: ...}}`` -> ``fuzzy.acceleration.low``).
    Scalars are typed as rcl types them (:func:`rcl_scalar`), so a file reads as the nodes
    read it. ``None`` reads the packaged defaults.
    """
    path = default_params_path() if path is None else Path(path)
    with open(path, encoding='utf-8') as stream:
        try:
            root = yaml.compose(stream, Loader=yaml.SafeLoader)
        except yaml.YAMLError as err:
            raise ParameterError(str(path), f'not a YAML file: {err}') from None
    document = _rcl_value(root, path) if root is not None else {}
    if not isinstance(document, dict):
        raise ParameterError(str(path), 'expected a ROS 2 parameters file: a mapping of node '
                             'names ("/**", "monitor_node", ...) to ros__parameters')
    sections = ['/**'] + ([node_name, '/' + node_name.lstrip('/')] if node_name else [])
    flat = {}
    for key in sections:
        body = document.get(key) or {}
        if not isinstance(body, dict) or not isinstance(body.get('ros__parameters', {}), dict):
            raise ParameterError(key, f'{path}: section must hold a ros__parameters mapping')
        _flatten(body.get('ros__parameters') or {}, '', flat)
    return flat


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
            raise ParameterError(name, f'value {value!r} is not YAML: {err}') from None
    return flat


def _flatten(mapping, prefix, out):
    for key, value in mapping.items():
        if isinstance(value, dict):
            _flatten(value, f'{prefix}{key}.', out)
        else:
            out[f'{prefix}{key}'] = value


@dataclass(frozen=True)
class ArmParams:
    """
    What the monitor needs of an n-joint arm; every array has shape (n,).

    Attribute names are the parameter names of :data:`ARM_SPECS`; units are SI, as there.
    ``joint_stiffness`` may be None (not needed with dual encoders).
    """

    SPECS = ARM_SPECS

    robot_model: str
    joint_names: tuple
    link_length: np.ndarray
    joint_stiffness: np.ndarray
    inertia_without_payload: np.ndarray
    inertia_at_capacity: np.ndarray
    payload_attached: bool

    @classmethod
    def from_values(cls, values):
        """Validate a ``{name: value}`` mapping (extra names ignored) and build the parameters."""
        checked = validate(values, cls.SPECS)
        return cls(**{spec.name: checked[spec.name] for spec in cls.SPECS})

    @property
    def n_joints(self):
        """Return the number of joints n."""
        return len(self.joint_names)

    @property
    def arm_inertia(self):
        """I_arm [kg m^2], shape (n,): the Table 5 column chosen by ``payload_attached``."""
        return self.inertia_at_capacity if self.payload_attached else self.inertia_without_payload


@dataclass(frozen=True)
class ModelParams(ArmParams):
    """
    What the dynamic model of an n-joint arm needs (:mod:`crb_stability.dynamics`).

    Attribute names are the parameter names of :data:`MODEL_SPECS`; units are SI, as there.
    """

    SPECS = MODEL_SPECS

    joint_damping: np.ndarray
    motor_side_inertia: np.ndarray
    gearbox_efficiency: float
    motor_efficiency: float
    armature_resistance: float
    torque_constant: float
    back_emf_constant: float
    gear_ratio: np.ndarray


@dataclass(frozen=True)
class RobotParams(ModelParams):
    """
    Validated physical parameters of an n-joint arm, as the simulator needs them.

    Attribute names are the parameter names of :data:`ROBOT_SPECS`; units are SI, as there.
    """

    SPECS = ROBOT_SPECS

    link_mass: np.ndarray
    link_inner_diameter: np.ndarray
    link_outer_diameter: np.ndarray
    armature_voltage_max: float
    position_lower_limit: np.ndarray
    position_upper_limit: np.ndarray
    velocity_limit: np.ndarray

    def __post_init__(self):
        """Check the relations between parameters that no single range can express."""
        if np.any(self.link_inner_diameter >= self.link_outer_diameter):
            raise ParameterError('link_inner_diameter', 'must be smaller than '
                                 'link_outer_diameter for every joint')
        if np.any(self.position_lower_limit >= self.position_upper_limit):
            raise ParameterError('position_lower_limit', 'must be below position_upper_limit '
                                 'for every joint')

    def hollow_cylinder_inertia(self):
        """Return 1/2 m (r1^2 + r2^2) [kg m^2], shape (n,), of the Table 1 link tubes."""
        return 0.5 * self.link_mass * ((self.link_inner_diameter / 2) ** 2
                                       + (self.link_outer_diameter / 2) ** 2)


def load_robot_params(path=None):
    """
    Load and validate the physical parameters of all joints.

    Parameters
    ----------
    path : str or path-like, optional
        A ROS 2 parameters YAML file (its ``/**`` section). ``None`` loads the packaged
        ``config/crb15000.yaml`` (the paper's CRB 15000 values).

    Returns
    -------
    RobotParams

    Raises
    ------
    ParameterError
        If a value is missing or invalid.

    """
    return RobotParams.from_values(read_params_file(path))
