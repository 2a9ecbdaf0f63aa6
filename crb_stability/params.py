"""
Parameters of the arm, the simulator and the monitor: specification, validation, loading.

One table (:data:`ROBOT_SPECS`, :data:`SIM_SPECS`, :data:`MONITOR_SPECS`) says for every
parameter its type, unit, range and meaning. The nodes declare their ROS parameters from it and
:func:`validate` checks values from any source (a ROS params file, ``set_parameters``, Python)
against it, so a bad value is rejected with the same message wherever it comes from.

The shipped defaults are ``config/crb15000.yaml``, a ROS 2 parameters file; see its comments for
the provenance of every value. No rclpy import here: usable offline.
"""

from dataclasses import dataclass
import math
from pathlib import Path

import numpy as np
import yaml

PACKAGE_NAME = 'crb_stability'
DEFAULT_PARAMS_FILE = 'crb15000.yaml'


class ParameterError(ValueError):
    """A parameter value is invalid; ``name`` names it, the message says what is expected."""

    def __init__(self, name, message):
        super().__init__(f"invalid parameter '{name}': {message}")
        self.name = name


@dataclass(frozen=True)
class ParamSpec:
    """
    Specification of one parameter.

    ``kind`` is one of ``'float'``, ``'int'``, ``'bool'``, ``'string'``, ``'string_array'``,
    ``'joint_array'`` (floats, one per joint) or ``'float_array'``. Scalars and joint arrays must
    lie in ``[low, high]``; ``low_open`` makes the lower bound exclusive (``> low``).
    ``choices`` restricts strings. ``read_only`` parameters cannot change at runtime.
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


def _positive_joint_array(name, unit, description):
    return ParamSpec(name, 'joint_array', unit, description, low=0.0, low_open=True)


ROBOT_SPECS = (
    ParamSpec('robot_model', 'string', '', 'Robot model, reported as hardware_id.',
              read_only=True),
    ParamSpec('joint_names', 'string_array', '', 'Joint names, in the order of every per-joint '
              'array.', read_only=True),
    _positive_joint_array('link_length', 'm', 'Link length L (Table 1).'),
    _positive_joint_array('link_mass', 'kg', 'Link mass m (Table 1).'),
    _positive_joint_array('link_inner_diameter', 'm', 'Link tube inner diameter d (Table 1).'),
    _positive_joint_array('link_outer_diameter', 'm', 'Link tube outer diameter D (Table 1).'),
    _positive_joint_array('joint_stiffness', 'N m/rad', 'Joint torsional stiffness S (Table 2).'),
    ParamSpec('joint_damping', 'joint_array', 'N m s/rad',
              'Viscous damping Ct on the motor-side speed (Table 2 D).', low=0.0),
    _positive_joint_array('inertia_without_payload', 'kg m^2',
                          'Link moment of inertia without payload (Table 5).'),
    _positive_joint_array('inertia_at_capacity', 'kg m^2',
                          'Link moment of inertia at rated payload (Table 5).'),
    ParamSpec('payload_attached', 'bool', '', 'True: the at-capacity inertia is the arm '
              'inertia; false: the without-payload inertia.'),
    _positive_joint_array('motor_side_inertia', 'kg m^2', 'Motor-side inertia I1 (assumed, see '
                          'README).'),
    ParamSpec('armature_voltage_max', 'float', 'V', 'Armature voltage Va; voltages are clamped '
              'to +/-Va (Table 3).', low=0.0, low_open=True, high=1e4),
    ParamSpec('gearbox_efficiency', 'float', '', 'Gearbox efficiency eta_g (Table 3).',
              low=0.0, low_open=True, high=1.0),
    ParamSpec('motor_efficiency', 'float', '', 'Motor efficiency eta_m (Table 3, 98.80 %).',
              low=0.0, low_open=True, high=1.0),
    ParamSpec('armature_resistance', 'float', 'ohm', 'Armature resistance Ra (Table 4).',
              low=0.0, low_open=True, high=1e6),
    ParamSpec('torque_constant', 'float', 'N m/A', 'Motor torque constant Kt (Table 4).',
              low=0.0, low_open=True, high=1e3),
    ParamSpec('back_emf_constant', 'float', 'V s/rad', 'Back-EMF constant Km (Table 4).',
              low=0.0, high=1e3),
    _positive_joint_array('gear_ratio', '', 'Gear ratio ig (assumed, see README).'),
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

DEFLECTION_SOURCES = ('dual_encoder', 'torque_sensor')

MONITOR_SPECS = (
    ParamSpec('stability_rate_hz', 'float', 'Hz', 'Rate of /stability arrays; 0 = one array per '
              'received joint state.', low=0.0, high=10000.0),
    ParamSpec('stale_timeout', 'float', 's', 'A joint without valid data for this long is '
              'STALE.', low=0.0, low_open=True, high=3600.0),
    ParamSpec('deflection_source', 'string', '', 'dual_encoder: link minus motor position '
              '(joint_states and motor_states); torque_sensor: joint_states effort / stiffness.',
              choices=DEFLECTION_SOURCES),
    ParamSpec('estimation_window', 'float', 's', 'Window of the local polynomial fit that '
              'differentiates the link velocity.', low=0.0, low_open=True, high=10.0),
    ParamSpec('estimation_polyorder', 'int', '', 'Degree of that polynomial.', low=1, high=4),
    ParamSpec('max_sample_gap', 'float', 's', 'A stamp gap (or jump back) longer than this '
              'restarts the estimator.', low=0.0, low_open=True, high=3600.0),
    ParamSpec('motor_state_max_age', 'float', 's', 'Largest stamp difference between a joint '
              'state and the motor state it is matched with.', low=0.0, low_open=True,
              high=10.0),
)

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
    for spec in ROBOT_SPECS + SIM_SPECS:
        if spec.kind == 'joint_array' and spec.name in values:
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
        Parameter name -> value (Python scalars, lists, tuples or arrays). Must hold every name
        in ``specs``; ``joint_names`` must be present whenever a spec is a joint array.
    specs : iterable of ParamSpec
        The parameters to check and return.

    Returns
    -------
    dict
        Name -> value: floats, ints, bools, strings, tuples of strings, and float arrays of
        shape (n_joints,) for joint arrays.

    Raises
    ------
    ParameterError
        For the first invalid value, naming the parameter and the expected form.

    """
    out = {}
    n_joints = None
    if 'joint_names' in values:
        out['joint_names'] = _check(_spec_by_name('joint_names'), values['joint_names'], None)
        n_joints = len(out['joint_names'])
    for spec in specs:
        if spec.name in out:
            continue
        if spec.name not in values:
            raise ParameterError(spec.name, f'missing; expected {spec.expected()}')
        out[spec.name] = _check(spec, values[spec.name], n_joints)
    return out


def _spec_by_name(name):
    for spec in ROBOT_SPECS + SIM_SPECS + MONITOR_SPECS + NODE_SPECS:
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
        if spec.kind == 'int' and int(value) != value:
            fail(f'got {value!r}')
        _check_bounds(spec, np.asarray([value], dtype=float), fail)
        return int(value) if spec.kind == 'int' else float(value)
    # float arrays
    if isinstance(value, (str, bytes)) or not hasattr(value, '__len__'):
        fail(f'got {value!r}')
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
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


def read_params_file(path=None, node_name=None):
    """
    Read a ROS 2 parameters YAML file into a flat ``{name: value}`` dict.

    The ``/**`` section is read first, then the section of ``node_name`` (with or without a
    leading slash) on top of it, as rcl does. Nested mappings become dotted names, as ROS
    flattens them (``fuzzy: {acceleration: {low: ...}}`` -> ``fuzzy.acceleration.low``).
    ``None`` reads the packaged defaults.
    """
    path = default_params_path() if path is None else Path(path)
    with open(path, encoding='utf-8') as stream:
        document = yaml.safe_load(stream) or {}
    sections = ['/**'] + ([node_name, '/' + node_name.lstrip('/')] if node_name else [])
    flat = {}
    for key in sections:
        body = document.get(key) or {}
        if not isinstance(body, dict) or not isinstance(body.get('ros__parameters', {}), dict):
            raise ParameterError(key, f'{path}: section must hold a ros__parameters mapping')
        _flatten(body.get('ros__parameters') or {}, '', flat)
    return flat


def _flatten(mapping, prefix, out):
    for key, value in mapping.items():
        if isinstance(value, dict):
            _flatten(value, f'{prefix}{key}.', out)
        else:
            out[f'{prefix}{key}'] = value


@dataclass(frozen=True)
class RobotParams:
    """
    Validated physical parameters of an n-joint arm; every array has shape (n,).

    Attribute names are the parameter names of :data:`ROBOT_SPECS`; units are SI, as there.
    """

    robot_model: str
    joint_names: tuple
    link_length: np.ndarray
    link_mass: np.ndarray
    link_inner_diameter: np.ndarray
    link_outer_diameter: np.ndarray
    joint_stiffness: np.ndarray
    joint_damping: np.ndarray
    inertia_without_payload: np.ndarray
    inertia_at_capacity: np.ndarray
    payload_attached: bool
    motor_side_inertia: np.ndarray
    armature_voltage_max: float
    gearbox_efficiency: float
    motor_efficiency: float
    armature_resistance: float
    torque_constant: float
    back_emf_constant: float
    gear_ratio: np.ndarray
    position_lower_limit: np.ndarray
    position_upper_limit: np.ndarray
    velocity_limit: np.ndarray

    @classmethod
    def from_values(cls, values):
        """Validate a ``{name: value}`` mapping (extra names ignored) and build the parameters."""
        checked = validate(values, ROBOT_SPECS)
        return cls(**{spec.name: checked[spec.name] for spec in ROBOT_SPECS})

    def __post_init__(self):
        """Check the relations between parameters that no single range can express."""
        if np.any(self.link_inner_diameter >= self.link_outer_diameter):
            raise ParameterError('link_inner_diameter', 'must be smaller than '
                                 'link_outer_diameter for every joint')
        if np.any(self.position_lower_limit >= self.position_upper_limit):
            raise ParameterError('position_lower_limit', 'must be below position_upper_limit '
                                 'for every joint')

    @property
    def n_joints(self):
        """Return the number of joints n."""
        return len(self.joint_names)

    @property
    def arm_inertia(self):
        """I_arm [kg m^2], shape (n,): the Table 5 column chosen by ``payload_attached``."""
        return self.inertia_at_capacity if self.payload_attached else self.inertia_without_payload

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
