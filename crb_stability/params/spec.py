"""
The one parameter table: every parameter's type, unit, range and meaning.

The nodes declare their ROS parameters from these specs (``crb_stability.ros.parameters``) and
:func:`~crb_stability.params.values.validate` checks values from any source (a ROS params file,
``set_parameters``, Python) against them, so a bad value is rejected with the same message
wherever it comes from. Every parameter is documented in ``doc/parameters.md``.

The monitor needs only what it uses (:data:`ARM_SPECS`): joint names, link lengths, the two
inertia columns, the payload switch and, for the ``torque_sensor`` and ``model`` deflection
sources, the joint stiffness; with the model's parameters too (:data:`MODEL_ONLY_SPECS`,
optional there) it reports the modal analysis of :mod:`crb_stability.model.lyapunov`. The
simulator needs the whole arm (:data:`ROBOT_SPECS`). The fuzzy design's specs are in
:mod:`crb_stability.fuzzy.parameters`.
"""

from dataclasses import dataclass, replace
import math


@dataclass(frozen=True)
class ParamSpec:
    """
    Specification of one parameter.

    ``kind`` is one of ``'float'``, ``'int'``, ``'bool'``, ``'string'``, ``'string_array'``,
    ``'joint_array'`` (floats, one per joint) or ``'float_array'``. Scalars and joint arrays must
    lie in ``[low, high]``; ``low_open`` makes the lower bound exclusive (``> low``);
    ``nonzero_low``: 0, or at least this.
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
    #: Where 0 has a meaning of its own (disabled, automatic): a value other than 0 must be at
    #: least this (a rate of 1e-300 Hz is a period beyond any timer's).
    nonzero_low: float = None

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
        if self.nonzero_low is not None:
            top = f' and <= {self.high:g}' if self.high < math.inf else ''
            bound = f'0 or >= {self.nonzero_low:g}{top}'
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
                          'doc/model.md).'),
    ParamSpec('gearbox_efficiency', 'float', '', 'Gearbox efficiency eta_g (Table 3).',
              low=1e-3, high=1.0),
    ParamSpec('motor_efficiency', 'float', '', 'Motor efficiency eta_m (Table 3, 98.80 %).',
              low=1e-3, high=1.0),
    ParamSpec('armature_resistance', 'float', 'ohm', 'Armature resistance Ra (Table 4).',
              low=MAGNITUDE_LOW, high=1e6),
    ParamSpec('torque_constant', 'float', 'N m/A', 'Motor torque constant Kt (Table 4).',
              low=MAGNITUDE_LOW, high=1e3),
    ParamSpec('back_emf_constant', 'float', 'V s/rad', 'Back-EMF constant Km (Table 4).',
              low=0.0, high=1e3),
    _positive_joint_array('gear_ratio', '', 'Gear ratio ig (assumed, see doc/model.md).'),
)


#: The dynamic model of every joint: every value required.
MODEL_SPECS = tuple(replace(spec, required=True) for spec in ARM_SPECS) + MODEL_ONLY_SPECS


#: The whole arm, as the simulator needs it: every value required.
ROBOT_SPECS = MODEL_SPECS + (
    _positive_joint_array('link_mass', 'kg', 'Link mass m (Table 1).'),
    _positive_joint_array('link_inner_diameter', 'm', 'Link tube inner diameter d (Table 1).'),
    _positive_joint_array('link_outer_diameter', 'm', 'Link tube outer diameter D (Table 1).'),
    ParamSpec('armature_voltage_max', 'float', 'V', 'Armature voltage Va; voltages are clamped '
              'to +/-Va (Table 3).', low=1e-6, high=1e4),
    ParamSpec('position_lower_limit', 'joint_array', 'rad', 'Lower joint position limit.'),
    ParamSpec('position_upper_limit', 'joint_array', 'rad', 'Upper joint position limit.'),
    _positive_joint_array('velocity_limit', 'rad/s', 'Joint velocity limit.'),
)


#: sim_node's twin of a URDF arm (crb_stability.model.twin, doc/model.md).
TWIN_SPECS = (
    ParamSpec('initial_position', 'joint_array', 'rad', 'With robot_description: the pose the '
              'arm starts in, at rest (its static equilibrium under gravity), and that the '
              'controller holds until joint_commands come.', low=-1e3, high=1e3,
              per_joint_default=0.0),
    ParamSpec('joint_controller', 'bool', '', 'With robot_description: PD on the motor side '
              'with gravity feed-forward holds initial_position or the last joint_commands, '
              'the voltage profile on top; false: the voltage profile alone (the arm falls).'),
    ParamSpec('position_gain', 'joint_array', 'N m/rad', "The controller's K_p on the motor "
              "side; 0: the joint's stiffness S.", low=0.0, high=MAGNITUDE_HIGH,
              per_joint_default=0.0),
    ParamSpec('velocity_gain', 'joint_array', 'N m s/rad', "The controller's K_d on the "
              'motor side; 0: 1.4 sqrt(K_p I1), the motor damped at 0.7 against its inertia.',
              low=0.0, high=MAGNITUDE_HIGH, per_joint_default=0.0),
    ParamSpec('integration_substeps', 'int', '', 'With robot_description: RK4 steps per '
              'published sample; 0: chosen from the fastest pole at initial_position.',
              low=0, high=1000),
)


VOLTAGE_PROFILES = ('constant', 'step', 'sine', 'chirp', 'stop_and_go')


SIM_SPECS = (
    ParamSpec('rate_hz', 'float', 'Hz', 'Integration and publish rate.', low=1e-3,
              high=10000.0),
    ParamSpec('sensor_noise_std', 'float', 'rad', 'Std of Gaussian noise on published '
              'positions [rad] and velocities [rad/s]; 0 disables.', low=0.0, high=1.0),
    ParamSpec('noise_seed', 'int', '', 'Seed of the noise generator; -1 = fresh entropy.',
              low=-1, high=2**31 - 1, read_only=True),
    ParamSpec('voltage_profile', 'string', '', 'Built-in armature voltage profile.',
              choices=VOLTAGE_PROFILES),
    ParamSpec('voltage_amplitude', 'joint_array', 'V', 'Profile amplitude per joint, clamped '
              'to +/-armature_voltage_max.', low=-1e4, high=1e4),
    ParamSpec('voltage_frequency', 'float', 'Hz', 'Sine frequency; chirp start frequency; '
              'stop_and_go: one move forward, stop, back, stop per 1 / frequency.',
              low=0.0, high=1e3),
    ParamSpec('chirp_end_frequency', 'float', 'Hz', 'Chirp frequency at chirp_duration.',
              low=0.0, high=1e3),
    ParamSpec('chirp_duration', 'float', 's', 'Length of one chirp sweep (it repeats).',
              low=1e-3, high=1e6),
    ParamSpec('step_time', 'float', 's', 'Step profile: time of the step.', low=0.0, high=1e6),
    ParamSpec('command_timeout', 'float', 's', 'A /motor_voltages command older than this '
              'hands control back to the profile.', low=1e-3, high=1e6),
) + TWIN_SPECS


DEFLECTION_SOURCES = ('dual_encoder', 'torque_sensor', 'model')


#: Deflection sources that need the joint stiffness S.
STIFFNESS_SOURCES = ('torque_sensor', 'model')


MONITOR_SPECS = (
    ParamSpec('stability_rate_hz', 'float', 'Hz', 'Rate of /stability arrays; 0 = one array per '
              'received joint state.', low=0.0, high=10000.0, nonzero_low=1e-3),
    ParamSpec('stale_timeout', 'float', 's', 'A joint without valid data for this long is '
              'STALE.', low=1e-2, high=3600.0),
    ParamSpec('input_hold', 'float', 's', 'monitor_node, with stability_rate_hz 0 and joint '
              'states faster than 250 Hz: input messages wait this long to be taken as one '
              'block (less CPU per joint state, /stability up to this much later); 0: as they '
              'come.', low=0.0, high=0.05),
    ParamSpec('deflection_source', 'string', '', 'dual_encoder: link minus motor position '
              '(joint_states and motor_states paired by stamp); torque_sensor: joint_states '
              'effort / stiffness; model: -I_arm alpha / stiffness from the estimated link '
              'acceleration (eq. 10).', choices=DEFLECTION_SOURCES),
    ParamSpec('estimation_window', 'float', 's', 'Window of the local polynomial fit that '
              'differentiates the link velocity.', low=1e-3, high=10.0),
    ParamSpec('estimation_polyorder', 'int', '', 'Degree of that polynomial.', low=1, high=4),
    ParamSpec('max_sample_gap', 'float', 's', 'A stamp gap (or jump back) longer than this '
              'restarts the estimator.', low=1e-4, high=3600.0),
    ParamSpec('motor_state_max_age', 'float', 's', 'A joint state waits this long for the '
              'motor state of its own stamp, then takes the nearest one within this stamp '
              'difference.', low=1e-6, high=10.0),
    ParamSpec('diagnostics_levels', 'string', '', "How the grades become the joints' "
              '/diagnostics levels: grades (low ERROR, medium WARN, high OK); faults (a graded '
              'joint OK, its grade in the message and values: only STALE, a model not '
              'certified stable and vibration raise a level); auto: grades with a design '
              "fitted to the arm (calibrated, a .fis file, fuzzy.* of one's own), faults with "
              "the paper's Table 6 as packaged. /stability always carries the grades as levels.",
              choices=('auto', 'grades', 'faults')),
    ParamSpec('frozen_timeout', 'float', 's', 'Values bit-identical on every joint this long '
              'while stamps advance: the joints are STALE (a source republishing old data); '
              '0 disables.', low=0.0, high=3600.0, nonzero_low=1e-3),
) + tuple(
    ParamSpec(f'fuzzy.{name}.joint_scale', 'joint_array', unit, f'Per joint, the fuzzy system '
              f'sees {name} / joint_scale (1: the physical value; a calibrated design sets '
              'it).', low=MAGNITUDE_LOW, high=MAGNITUDE_HIGH, per_joint_default=1.0)
    for name, unit in (('acceleration', 'm/s^2'), ('moment_of_inertia', 'kg m^2'),
                       ('deflection', 'm')))


#: The arm from its URDF (the monitor's; crb_stability.model.description, doc/model.md).
DESCRIPTION_SPECS = (
    ParamSpec('robot_description', 'string', '', "The arm's URDF (its XML, as "
              'robot_state_publisher takes it); empty: none. With it the moment of inertia '
              "is each joint's M_ii(q) at the assessment's pose, link_length and the inertia "
              'columns come from it, and the static deflection under gravity is apart.'),
    ParamSpec('robot_description_topic', 'string', '', 'A std_msgs/String topic to take '
              'robot_description from (reliable, transient local, as robot_state_publisher '
              'publishes it: the last one however late); empty: none. Until it comes every '
              'joint is STALE.', read_only=True),
    ParamSpec('tool_frame', 'string', '', 'With robot_description: the link or frame the '
              "payload is on; empty: the chain's last link."),
    ParamSpec('payload_mass', 'float', 'kg', 'With robot_description: the payload on '
              'tool_frame while payload_attached; 0: none.', low=0.0, high=1e4),
    ParamSpec('payload_center_of_mass', 'float_array', 'm', "The payload's centre of mass in "
              'tool_frame: x, y, z.', low=-1e3, high=1e3),
    ParamSpec('payload_inertia', 'float_array', 'kg m^2', "The payload's inertia about its "
              "centre of mass, in tool_frame's axes: ixx, ixy, ixz, iyy, iyz, izz (URDF's "
              'order); zeros: a point mass.', low=-1e4, high=1e4),
    ParamSpec('deflection_includes_gravity', 'bool', '', 'With robot_description: grade the '
              'whole deflection (true), or its dynamic part only, without the static sag '
              'under gravity g(q)/S (false).'),
)


#: Declared by both nodes.
NODE_SPECS = (
    ParamSpec('diagnostics_period', 'float', 's', "Period of the node's statuses on "
              '/diagnostics.', low=1e-2, high=3600.0),
    ParamSpec('diagnostic_updater.use_fqn', 'bool', '', "Status names start with the node's "
              'fully qualified name (/ns/node: item), as diagnostic_updater does with it; '
              "false: the node's name (node: item), diagnostic_updater's default."),
    ParamSpec('hardware_id', 'string', '', "hardware_id of the arm's statuses on /diagnostics "
              "(joints, vibration); empty: robot_model. The node's own input status carries "
              "the node's name."),
)


def spec_by_name(name):
    for spec in (ARM_SPECS + ROBOT_SPECS + SIM_SPECS + TWIN_SPECS + MONITOR_SPECS
                 + DESCRIPTION_SPECS + NODE_SPECS):
        if spec.name == name:
            return spec
    raise KeyError(name)
