"""
Parameters: the one table of every parameter, ROS 2 parameters files, validation, typed arms.

- :mod:`.spec`: :class:`ParamSpec` and the tables (:data:`ARM_SPECS` ... :data:`NODE_SPECS`);
- :mod:`.files`: :func:`read_params_file`, :func:`read_params_files` (rcl's typing),
  :func:`add_parameter_options` (the command lines' ``--params-file`` and ``-p``);
- :mod:`.values`: :func:`validate`, :func:`resolve`, :func:`defaults_for`,
  :func:`select_joints`;
- :mod:`.arm`: :class:`ArmParams`, :class:`ModelParams`, :class:`RobotParams`,
  :func:`load_robot_params`.

Every parameter, with its unit and default: ``doc/parameters.md``. No rclpy import here.
"""

from .arm import ArmParams, load_robot_params, ModelParams, RobotParams
from .files import (add_parameter_options, default_params_path, rcl_scalar, read_params_file,
                    read_params_files, unknown_parameter_text, unknown_parameters)
from .spec import (ARM_SPECS, DEFLECTION_SOURCES, DESCRIPTION_SPECS, MAGNITUDE_HIGH,
                   MAGNITUDE_LOW, MODEL_ONLY_SPECS, MODEL_SPECS, MONITOR_SPECS, NODE_SPECS,
                   ParamSpec, ROBOT_SPECS, SIM_SPECS, STIFFNESS_SOURCES, VOLTAGE_PROFILES)
from .units import NEVER, seconds_to_ns
from .values import defaults_for, resolve, select_joints, validate
from ..errors import ParameterError, ParameterFileError

__all__ = [
    'ARM_SPECS', 'add_parameter_options', 'ArmParams', 'DEFLECTION_SOURCES', 'DESCRIPTION_SPECS',
    'MAGNITUDE_HIGH', 'MAGNITUDE_LOW', 'MODEL_ONLY_SPECS', 'MODEL_SPECS', 'MONITOR_SPECS',
    'ModelParams', 'NEVER',
    'NODE_SPECS', 'ParamSpec', 'ParameterError', 'ParameterFileError', 'ROBOT_SPECS',
    'RobotParams', 'SIM_SPECS', 'STIFFNESS_SOURCES', 'VOLTAGE_PROFILES', 'default_params_path',
    'defaults_for', 'load_robot_params', 'rcl_scalar', 'read_params_file', 'read_params_files',
    'resolve', 'seconds_to_ns', 'select_joints', 'unknown_parameter_text', 'unknown_parameters',
    'validate',
]
