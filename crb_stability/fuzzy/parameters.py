"""
The fuzzy design from ROS parameters: the ``fuzzy.*`` specs, and the design they describe.

:data:`FUZZY_SPECS` (terms, universes, rules) and :data:`FUZZY_METHOD_SPECS` (method,
and-method, Sugeno constants, a .fis file) join the parameter table of
:mod:`crb_stability.params.spec`; :func:`design_from_params` builds the
:class:`~crb_stability.fuzzy.design.FuzzyDesign` they describe, or reads ``fuzzy.fis_file``.
The packaged values are the paper's Table 6 design (the ``fuzzy:`` section of
``config/crb15000.yaml``). No rclpy import here.
"""

import numpy as np

from .design import AND_METHODS, FuzzyDesign, FuzzyVariable, INPUTS, METHODS, OUTPUT, TERMS
from .fis import read_fis
from ..errors import excerpt, ParameterError
from ..params import ParamSpec, read_params_file

#: Parameter specs of the fuzzy design; the values are in the parameters file (``fuzzy:``).
FUZZY_SPECS = tuple(
    [ParamSpec(f'fuzzy.{name}.universe', 'float_array', '', f'Universe [lower, upper] of {name}.')
     for name in INPUTS + (OUTPUT,)]
    + [ParamSpec(f'fuzzy.{name}.{term}', 'float_array', '',
                 f'Membership function of {name} {term}: 3 (triangle) or 4 (trapezoid) '
                 'breakpoints.') for name in INPUTS + (OUTPUT,) for term in TERMS]
    + [ParamSpec('fuzzy.rules', 'string_array', '', 'Rules "<acceleration> <moment_of_inertia> '
                 '<deflection> -> <stability>", e.g. "low low high -> low".')])

#: How the design is inferred, and where it may come from instead of the parameters above.
FUZZY_METHOD_SPECS = (
    ParamSpec('fuzzy.method', 'string', '', "mamdani: the paper's min implication, max "
              'aggregation and centroid; sugeno: zero-order Takagi-Sugeno, the same rules with '
              'constant consequents (fuzzy.sugeno.<term>) and the weighted average.',
              choices=METHODS),
    ParamSpec('fuzzy.and_method', 'string', '', 'How a rule combines its three antecedents: '
              "min (the paper's MATLAB design) or product.", choices=AND_METHODS),
) + tuple(
    ParamSpec(f'fuzzy.sugeno.{term}', 'float', '', f'Takagi-Sugeno consequent of the {term} '
              'stability term; unset: the centroid of its Mamdani output term.', required=False)
    for term in TERMS) + (
    ParamSpec('fuzzy.fis_file', 'string', '', 'A MATLAB Fuzzy Logic Toolbox .fis file whose '
              'design replaces every other fuzzy.* parameter but the joint scales; empty: '
              'none.'),
    ParamSpec('fuzzy.calibrated_from', 'string', '', 'The recording(s) a calibrated design was '
              'fitted to (stability_analyze --calibrate writes it; reports quote it); empty: '
              'not a calibrated design.'),
)


def design_from_params(values):
    """
    Return the design that parameter values named as in the ROS parameters file describe.

    Parameters
    ----------
    values : mapping
        ``fuzzy.<variable>.universe`` ([lower, upper]), ``fuzzy.<variable>.<term>``
        (breakpoints) and ``fuzzy.rules`` (list of rule strings); ``<variable>`` is
        acceleration, moment_of_inertia, deflection or stability. Other names are ignored.

        ``fuzzy.method``, ``fuzzy.and_method`` (default mamdani, min), ``fuzzy.sugeno.<term>``
        (default: the output terms' centroids); a non-empty ``fuzzy.fis_file`` replaces all
        of these by the design in that MATLAB .fis file (:mod:`crb_stability.fuzzy.fis`).

    Returns
    -------
    FuzzyDesign

    Raises
    ------
    ParameterError
        Naming the bad parameter: unknown term, wrong number of terms, empty or inverted
        universe, malformed membership function, unknown method; or the .fis file and what
        in it is not supported.

    """
    fis_file = values.get('fuzzy.fis_file') or ''
    if fis_file:
        # A Sugeno file has only constants: the output terms here keep grading its score.
        terms = {t: values.get(f'fuzzy.{OUTPUT}.{t}') for t in TERMS}
        return read_fis(fis_file, None if any(v is None for v in terms.values()) else terms)
    for spec in FUZZY_SPECS:
        if spec.name not in values:
            raise ParameterError(spec.name, f'missing; expected {spec.expected()}')
    variables = []
    for name in INPUTS + (OUTPUT,):
        universe = tuple(_floats(values, f'fuzzy.{name}.universe'))
        breakpoints = {t: tuple(_floats(values, f'fuzzy.{name}.{t}')) for t in TERMS}
        variables.append(FuzzyVariable(name, universe, breakpoints))
    rules = values['fuzzy.rules']
    if isinstance(rules, str) or not hasattr(rules, '__iter__'):
        raise ParameterError('fuzzy.rules', f'got {excerpt(rules)}; expected a list of strings')
    constants = [values.get(f'fuzzy.sugeno.{term}') for term in TERMS]
    if all(value is None for value in constants):
        constants = None
    elif any(value is None for value in constants):
        term = TERMS[constants.index(None)]
        raise ParameterError(f'fuzzy.sugeno.{term}', 'missing; set all three '
                             'fuzzy.sugeno.<term> constants or none')
    return FuzzyDesign(variables[:3], variables[3], list(rules),
                       method=values.get('fuzzy.method') or 'mamdani',
                       and_method=values.get('fuzzy.and_method') or 'min',
                       sugeno_constants=constants)


def paper_design(method='mamdani', and_method='min'):
    """
    Return the paper's design, as shipped in the packaged parameters file.

    Table 6's 27 rows are its rules; each term peaks on the value Table 6 uses for it (low /
    medium / high acceleration 0.16424 / 686 / 1472 m/s^2, moment of inertia 0.0061 / 27 /
    57.5 kg m^2, deflection 0.00139 / 0.025 / 0.0492 m), with shoulders to the universe ends.
    At a Table 6 input exactly one term of each input has membership 1, so exactly Table 6's
    own rule fires, fully, and every row gets its stability state. ``method`` and
    ``and_method`` as in :class:`FuzzyDesign`; the default is the paper's Mamdani-min.
    """
    values = read_params_file(None)
    values.update({'fuzzy.method': method, 'fuzzy.and_method': and_method})
    return design_from_params(values)


def _floats(values, name):
    value = values[name]
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, f'got {excerpt(value)}; expected a list of numbers') from None
    if array.ndim != 1:
        raise ParameterError(name, f'got {excerpt(value)}; expected a list of numbers')
    return array.tolist()
