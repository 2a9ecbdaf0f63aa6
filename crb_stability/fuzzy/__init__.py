"""
Fuzzy stability grading: designs, the vectorised inference, .fis files, Table 6, calibration.

- :mod:`.design`: :class:`FuzzyDesign`, :class:`FuzzyVariable`, :func:`parse_rule`;
- :mod:`.parameters`: the ``fuzzy.*`` specs and :func:`design_from_params`,
  :func:`paper_design`;
- :mod:`.provenance`: :func:`design_provenance`, where a design comes from, and
  :func:`grade_meaning`, what its grades mean;
- :mod:`.classifier`: :class:`StabilityClassifier` (Mamdani with an exact centroid,
  :mod:`.centroid`, or zero-order Takagi-Sugeno), :func:`stability_index`;
- :mod:`.fis`: MATLAB Fuzzy Logic Toolbox files, written and read;
- :mod:`.table6`: the paper's Table 6, transcribed; :mod:`.validation`: designs against it and
  against each other; :mod:`.calibration`: a design fitted to a recording.

Methods, the default design and .fis files: ``doc/fuzzy.md``. No rclpy import here.
"""

from .calibration import calibrate
from .classifier import stability_index, StabilityClassifier, StabilityResult
from .design import (AND_METHODS, FuzzyDesign, FuzzyVariable, INPUTS, METHODS, OUTPUT,
                     parse_rule, term_centroid, TERMS)
from .fis import fis_text, parse_fis, read_fis, write_fis
from .parameters import design_from_params, FUZZY_METHOD_SPECS, FUZZY_SPECS, paper_design
from .provenance import (DESIGN_KINDS, design_provenance, grade_meaning, GRADE_MEANINGS,
                         LOW_GRADE_ADVICE)
from .table6 import TABLE6, Table6Row, TERM_VALUES
from .validation import compare, Comparison, Reversal, reversals, table6_matches

__all__ = [
    'AND_METHODS', 'Comparison', 'DESIGN_KINDS', 'FUZZY_METHOD_SPECS', 'FUZZY_SPECS',
    'FuzzyDesign', 'FuzzyVariable', 'GRADE_MEANINGS', 'INPUTS', 'LOW_GRADE_ADVICE', 'METHODS',
    'OUTPUT', 'Reversal', 'StabilityClassifier', 'StabilityResult', 'TABLE6', 'TERMS',
    'TERM_VALUES', 'Table6Row', 'calibrate', 'compare', 'design_from_params', 'design_provenance',
    'fis_text', 'grade_meaning', 'paper_design', 'parse_fis', 'parse_rule', 'read_fis',
    'reversals', 'stability_index', 'table6_matches', 'term_centroid', 'write_fis',
]
