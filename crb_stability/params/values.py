"""
Parameter values: validated against the specs, defaults that follow the joint names.

:func:`validate` checks and normalises values of any source against
:mod:`~crb_stability.params.spec`; :func:`resolve` is what a node does with its ROS parameters
(defaults for the robot's ``joint_names``, then validation), for offline use;
:func:`select_joints` re-indexes the per-joint arrays for another set of joints.
"""

import math
import sys

import numpy as np

from .files import read_params_file
from .spec import MONITOR_SPECS, ROBOT_SPECS, SIM_SPECS, spec_by_name
from ..errors import excerpt, ParameterError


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
        out['joint_names'] = _check(spec_by_name('joint_names'), values['joint_names'], None)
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
        raise ParameterError('joint_names', f'got {excerpt(joint_names)}; expected '
                             f'{spec_by_name("joint_names").expected()}')
    values = defaults_for(specs, joint_names)
    values.update({spec.name: given[spec.name] for spec in specs if spec.name in given})
    return validate(values, specs)


def _check(spec, value, n_joints):
    def fail(why):
        raise ParameterError(spec.name, f'{why}; expected {spec.expected()}')

    if spec.kind == 'bool':
        if not isinstance(value, (bool, np.bool_)):
            fail(f'got {excerpt(value)}')
        return bool(value)
    if spec.kind == 'string':
        if not isinstance(value, str) or (spec.choices and value not in spec.choices):
            fail(f'got {excerpt(value)}')
        return value
    if spec.kind == 'string_array':
        items = tuple(value) if isinstance(value, (list, tuple)) else None
        if (not items or not all(isinstance(s, str) and s for s in items)
                or len(set(items)) != len(items)):
            fail(f'got {excerpt(value)}')
        return items
    if spec.kind in ('float', 'int'):
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
            fail(f'got {excerpt(value)}')
        if isinstance(value, int) and abs(value) > sys.float_info.max:
            fail('got an integer beyond the range of a float')
        # int() of inf or nan raises, not fails: test finiteness first.
        if spec.kind == 'int' and not (math.isfinite(value) and int(value) == value):
            fail(f'got {excerpt(value)}')
        _check_bounds(spec, np.asarray([value], dtype=float), fail)
        return int(value) if spec.kind == 'int' else float(value)
    # float arrays
    if isinstance(value, (str, bytes)) or not hasattr(value, '__len__'):
        fail(f'got {excerpt(value)}')
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):     # OverflowError: an integer beyond float
        fail(f'got {excerpt(value)}')
    if array.ndim != 1 or array.size == 0 or any(isinstance(v, (bool, np.bool_)) for v in value):
        fail(f'got {excerpt(value)}')
    if spec.kind == 'joint_array' and n_joints is not None and array.size != n_joints:
        fail(f'got {array.size} value{"s" if array.size != 1 else ""} for {n_joints} '
             f'joint{"s" if n_joints != 1 else ""}')
    _check_bounds(spec, array, fail)
    array.setflags(write=False)
    return array


def _check_bounds(spec, array, fail):
    shown = excerpt(array.tolist() if array.size > 1 else float(array[0]))
    if not np.all(np.isfinite(array)):
        fail(f'got non-finite value {shown}')
    too_low = array <= spec.low if spec.low_open else array < spec.low
    if spec.nonzero_low is not None:
        too_low |= (array != 0) & (np.abs(array) < spec.nonzero_low)
    if np.any(too_low) or np.any(array > spec.high):
        fail(f'got {shown}')
