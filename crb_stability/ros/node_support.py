"""ROS 2 glue shared by the nodes: parameters from specs, runtime validation, the main loop."""

import math
import os
import sys

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
import rclpy
from rclpy.exceptions import (InvalidParameterTypeException, InvalidParameterValueException,
                              ParameterImmutableException)
from rclpy.executors import ExternalShutdownException
from rclpy.parameter import Parameter
from rclpy.qos_overriding_options import QoSOverridingOptions

from .lean_executor import LeanExecutor
from ..errors import excerpt, ParameterError
from ..monitor.settings import DECLARED_PARAMETERS
from ..params import (defaults_for, read_params_file, unknown_parameter_text,
                      unknown_parameters, validate)


#: Every publisher and subscription takes ``qos_overrides.<topic>.<publisher|subscription>.
#: <history|depth|reliability>`` parameters (read-only, at start), as rclcpp's nodes do.
QOS_OVERRIDES = QoSOverridingOptions.with_default_policies()


def descriptor_for(spec):
    """Build the ParameterDescriptor of a :class:`~crb_stability.params.ParamSpec`."""
    unit = f' [{spec.unit}]' if spec.unit else ''
    descriptor = ParameterDescriptor(
        name=spec.name, description=spec.description + unit,
        additional_constraints=spec.expected(), read_only=spec.read_only,
        # Numbers are checked by validate(), so a YAML "1000" is as good as "1000.0".
        dynamic_typing=True)
    finite = math.isfinite(spec.low) and math.isfinite(spec.high)
    if spec.kind == 'float' and finite:
        descriptor.floating_point_range = [FloatingPointRange(
            from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
    elif spec.kind == 'int' and finite:
        descriptor.integer_range = [IntegerRange(
            from_value=int(spec.low), to_value=int(spec.high), step=0)]
    return descriptor


def declare_parameters(node, specs):
    """
    Declare ``specs`` on ``node`` and return the validated values.

    ``joint_names`` is declared first; the defaults of the others follow it
    (:func:`~crb_stability.params.defaults_for`: the packaged CRB 15000 values, but no
    per-joint arrays for another robot). Values given on the command line or in
    ``--params-file`` override the defaults. Raises
    :class:`~crb_stability.params.ParameterError` naming the first bad or missing parameter.
    """
    raw = {}
    ordered = sorted(specs, key=lambda spec: spec.name != 'joint_names')
    defaults = {'joint_names': read_params_file(None)['joint_names']}
    for spec in ordered:
        try:
            raw[spec.name] = node.declare_parameter(
                spec.name, defaults[spec.name], descriptor_for(spec)).value
        except (InvalidParameterTypeException, InvalidParameterValueException) as err:
            raise ParameterError(spec.name, f'{err}; expected {spec.expected()}') from None
        if spec.name == 'joint_names':
            if not isinstance(raw['joint_names'], (list, tuple)):
                validate(raw, [spec])            # raises, naming joint_names
            defaults = defaults_for(specs, raw['joint_names'])
    return validate(raw, specs)


class ValidatedParameters:
    """
    Keeps a node's parameter values valid at runtime.

    Registers an on-set callback that validates the whole candidate set (so that cross-checks
    such as array lengths hold) and rejects an invalid change with the validator's reason; after
    a successful change ``apply(values)`` is called with the new validated values.
    """

    def __init__(self, node, specs, values, apply, check=None):
        self._specs = tuple(specs)
        self._names = {spec.name for spec in self._specs}
        self.values = values
        self._apply = apply
        self._check = check
        self._pending = None
        self._logger = node.get_logger()
        self._floats = {spec.name for spec in self._specs
                        if spec.kind == 'float' and not spec.read_only}
        self._float_arrays = {spec.name for spec in self._specs if not spec.read_only
                              and spec.kind in ('joint_array', 'float_array')}
        node.add_pre_set_parameters_callback(self._as_declared_type)
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._on_post_set)

    def _as_declared_type(self, parameters):
        """Take a whole number set where a float is declared as a float, not a retyping."""
        out = []
        for parameter in parameters:
            kind = parameter.type_
            if parameter.name in self._floats and kind == Parameter.Type.INTEGER:
                parameter = Parameter(parameter.name, Parameter.Type.DOUBLE,
                                      float(parameter.value))
            elif (parameter.name in self._float_arrays
                  and kind == Parameter.Type.INTEGER_ARRAY):
                parameter = Parameter(parameter.name, Parameter.Type.DOUBLE_ARRAY,
                                      [float(v) for v in parameter.value])
            out.append(parameter)
        return out

    def retype_declared(self, node):
        """
        Set again as floats the float parameters a file gave as whole numbers.

        Call it once the node is built (its apply runs again with the same values).
        """
        declared = [node.get_parameter(name) for name in sorted(self._floats | self._float_arrays)]
        whole = [parameter for parameter in declared if parameter.type_ in (
            Parameter.Type.INTEGER, Parameter.Type.INTEGER_ARRAY)]
        if whole:
            node.set_parameters(whole)

    def _on_set(self, parameters):
        if not any(parameter.name in self._names for parameter in parameters):
            return SetParametersResult(successful=True)     # rclpy's own (qos_overrides.*)
        candidate = dict(self.values)
        for parameter in parameters:
            if parameter.name in self._names:
                candidate[parameter.name] = parameter.value
        try:
            checked = validate(candidate, self._specs)
            if self._check is not None:
                self._check(checked)
        except (ParameterError, ValueError) as err:
            return SetParametersResult(successful=False, reason=str(err))
        except Exception as err:       # a parameter call never kills the node
            return SetParametersResult(successful=False, reason=_unexpected(parameters, err))
        self._pending = checked
        return SetParametersResult(successful=True)

    def _on_post_set(self, parameters):
        if self._pending is not None:
            # The new values are in force while they are applied (the apply's helpers read
            # them); should it fail, the former ones come back.
            former, self.values, self._pending = self.values, self._pending, None
            try:
                self._apply(self.values)
            except Exception as err:   # the node goes back to its former settings
                self._logger.error(_unexpected(parameters, err) + '; the former values stay '
                                   'in effect')
                self.values = former
                self._apply(former)


def status_prefix(node, use_fqn):
    """Return ``'node: '`` (``'/ns/node: '`` with ``use_fqn``), as diagnostic_updater names."""
    return f'{node.get_fully_qualified_name() if use_fqn else node.get_name()}: '


def _unexpected(parameters, err):
    """Return one line for an error no check foresaw, naming the parameters set."""
    names = ', '.join(excerpt(p.name) for p in parameters[:5])
    return f'cannot apply {names}: {type(err).__name__}: {excerpt(str(err))}'


def _init_failure(err):
    """Return the one line for rclpy.init failing: security asked of wheels without it."""
    if os.environ.get('ROS_SECURITY_ENABLE', '').lower() == 'true':
        return ('ROS_SECURITY_ENABLE=true, but these ROS 2 wheels (Fast DDS from PyPI) have no '
                'security libraries: SROS2 needs a ROS 2 install built with security '
                '(doc/deployment.md, "Security"); unset ROS_SECURITY_ENABLE to run without')
    return f'cannot start ROS 2 ({excerpt(str(err))})'


def _argument_roles(tokens):
    """
    Return per token its part in rcl's rule: ``'marker'``, ``'ros'`` or ``'other'``.

    ``--ros-args`` starts a ROS section and a ``--`` inside one ends it (both markers); the
    tokens between are ROS arguments, the rest are the program's.
    """
    roles, in_ros = [], False
    for token in tokens:
        if token == '--ros-args' or (token == '--' and in_ros):
            roles.append('marker')
            in_ros = token == '--ros-args'
        else:
            roles.append('ros' if in_ros else 'other')
    return roles


def params_file_arguments(args):
    """Return the ``--params-file`` paths of ``--ros-args`` sections in ``args``, in order."""
    tokens = list(args)
    return [tokens[k + 1] for k, role in enumerate(_argument_roles(tokens)[:-1])
            if role == 'ros' and tokens[k] == '--params-file']


def non_ros_arguments(args):
    """
    Return the arguments after the program's name outside ``--ros-args ... [--]``.

    The package's nodes take none: ``sim_node --params-file F`` (``--ros-args`` forgotten)
    would otherwise run on the defaults without a word.
    """
    tokens = list(args)[1:]
    return [t for t, role in zip(tokens, _argument_roles(tokens)) if role == 'other']


def unrecognized_arguments_text(name, extra):
    """Return the one error line for arguments a node does not take."""
    return (f"unrecognized arguments: {' '.join(extra)} (ROS arguments go after --ros-args, "
            f'e.g. {name} --ros-args --params-file FILE)')


def check_params_files(node_names, args):
    """
    Read each ``--params-file`` as rcl will, before rcl does; return False after an error.

    A file rcl cannot read (a section without ``ros__parameters``, not YAML) is one error line
    naming the file and line, instead of rcl's traceback; a name no node of the package
    declares is a warning naming the nearest known one (the node ignores it).
    """
    logger = rclpy.logging.get_logger(node_names[0])
    for path in params_file_arguments(args):
        said = set()
        for name in node_names:
            try:
                found = unknown_parameters(read_params_file(path, name, any_namespace=True),
                                           DECLARED_PARAMETERS)
            except (ParameterError, OSError) as err:
                logger.error(str(err))
                return False
            for unknown, nearest in found:
                if unknown not in said:
                    said.add(unknown)
                    logger.warning(f'{path}: {unknown_parameter_text(unknown, nearest)}: '
                                   'ignored')
    return True


def run_nodes(node_factories, args=None, executor_class=LeanExecutor):
    """
    Create the nodes and spin them in one executor until Ctrl-C or shutdown.

    ``node_factories`` are callables returning nodes (node classes). On invalid parameters one
    error line is logged and the exit code is 1. Returns the process exit code. The executor
    is the :class:`~crb_stability.ros.lean_executor.LeanExecutor` unless another is given.
    """
    names = [getattr(f, 'NODE_NAME', 'crb_stability') for f in node_factories]
    if not check_params_files(names, sys.argv if args is None else args):
        return 1
    try:
        rclpy.init(args=args)
    except RuntimeError as err:        # rclpy's RCLError (pybind11, no public name)
        rclpy.logging.get_logger(names[0]).error(_init_failure(err))
        return 1
    nodes = []
    executor = executor_class()
    try:
        for factory in node_factories:
            nodes.append(factory())
            executor.add_node(nodes[-1])
        executor.spin()
    except (ParameterError, ParameterImmutableException) as err:
        rclpy.logging.get_logger(getattr(factory, 'NODE_NAME', 'crb_stability')).error(str(err))
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # Ctrl-C shuts the context down under a running executor, and rclpy then does not always
        # raise ExternalShutdownException: seen here, RCLError ("context is not valid") while it
        # builds a wait set and RuntimeError while it takes a message. Once the context is down,
        # such an exception is the shutdown itself; before that, it is a real error.
        if rclpy.ok():
            raise
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main_for(node_class, executor_class=LeanExecutor):
    """Return a console-script ``main()`` running ``node_class``."""
    def main(args=None):
        extra = non_ros_arguments(sys.argv if args is None else args)
        if extra:
            rclpy.logging.get_logger(node_class.NODE_NAME).error(
                unrecognized_arguments_text(node_class.NODE_NAME, extra))
            sys.exit(1)
        sys.exit(run_nodes([node_class], args, executor_class))
    return main
