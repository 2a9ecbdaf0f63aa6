"""Table 6 of Mustary et al. (2023), transcribed: the 27 combinations and their printed results."""

from typing import NamedTuple


class Table6Row(NamedTuple):
    """One row: inputs in SI units, the printed crisp index and the printed stability state."""

    acceleration: float        #: [m/s^2]
    moment_of_inertia: float   #: [kg m^2]
    deflection: float          #: [m]
    index: float               #: printed "Stability" column, Acc / (MI x deflection)
    state: str                 #: printed stability state: 'low', 'medium' or 'high'


#: The rows in the paper's order; the input states follow from the values (low/medium/high
#: acceleration 0.16424/686/1472, moment of inertia 0.0061/27/57.5, deflection
#: 0.00139/0.025/0.0492).
TABLE6 = tuple(Table6Row(*row) for row in (
    (0.16424, 0.0061, 0.00139, 19370.20875, 'medium'),
    (0.16424, 0.0061, 0.025, 1076.983607, 'medium'),
    (0.16424, 0.0061, 0.0492, 547.2477676, 'low'),
    (0.16424, 27, 0.00139, 4.376232347, 'low'),
    (0.16424, 27, 0.025, 0.243318519, 'low'),
    (0.16424, 27, 0.0492, 0.123637459, 'low'),
    (0.16424, 57.5, 0.00139, 2.054926494, 'low'),
    (0.16424, 57.5, 0.025, 0.114253913, 'low'),
    (0.16424, 57.5, 0.0492, 0.05805585, 'low'),
    (686, 0.0061, 0.00139, 80905767.19, 'high'),
    (686, 0.0061, 0.025, 4498360.656, 'high'),
    (686, 0.0061, 0.0492, 2285752.366, 'high'),
    (686, 27, 0.00139, 18278.71037, 'medium'),
    (686, 27, 0.025, 1016.296296, 'medium'),
    (686, 27, 0.0492, 516.4107197, 'low'),
    (686, 57.5, 0.00139, 8583.046606, 'medium'),
    (686, 57.5, 0.025, 477.2173913, 'low'),
    (686, 57.5, 0.0492, 242.4885118, 'low'),
    (1472, 0.0061, 0.00139, 173605378, 'high'),
    (1472, 0.0061, 0.025, 9652459.016, 'high'),
    (1472, 0.0061, 0.0492, 4904704.785, 'high'),
    (1472, 27, 0.00139, 39221.95577, 'medium'),
    (1472, 27, 0.025, 2180.740741, 'medium'),
    (1472, 27, 0.0492, 1108.09997, 'medium'),
    (1472, 57.5, 0.00139, 18417.26619, 'medium'),
    (1472, 57.5, 0.025, 1024, 'medium'),
    (1472, 57.5, 0.0492, 520.3252033, 'low'),
))

#: The value Table 6 uses for each term of each input.
TERM_VALUES = {'acceleration': (0.16424, 686, 1472), 'moment_of_inertia': (0.0061, 27, 57.5),
               'deflection': (0.00139, 0.025, 0.0492)}
