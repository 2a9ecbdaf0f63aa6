"""
An arm's parameters as typed objects: what the monitor, the model and the simulator need.

:class:`ArmParams` (the monitor), :class:`ModelParams` (the dynamic model,
:mod:`crb_stability.model.dynamics`) and :class:`RobotParams` (the simulator) hold validated
values of shape (n,) in SI units, named as the parameters of :mod:`~crb_stability.params.spec`.
"""

from dataclasses import dataclass

import numpy as np

from .files import read_params_file
from .spec import ARM_SPECS, MODEL_SPECS, ROBOT_SPECS
from .values import validate
from ..errors import ParameterError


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
    What the dynamic model of an n-joint arm needs (:mod:`crb_stability.model.dynamics`).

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
