"""
Where a fuzzy design comes from, and what its grades mean (fuzzy.provenance).

Every kind against parameter values built from the packaged file; the paper's meaning against
the packaged Table 6 terms it quotes.
"""

from crb_stability.fuzzy import paper_design, write_fis
from crb_stability.fuzzy.provenance import (DESIGN_KINDS, design_provenance, grade_meaning,
                                            GRADE_MEANINGS, LOW_GRADE_ADVICE)
from crb_stability.params import read_params_file
import numpy as np
import pytest

PAPER = "the paper's Table 6 (Mustary et al. 2023), as packaged"
CUSTOM = "fuzzy.* parameters other than the paper's Table 6"


def packaged(**changes):
    """Return the packaged parameter values with ``changes`` (dots as double underscores)."""
    values = read_params_file(None)
    values.update({k.replace('__', '.'): v for k, v in changes.items()})
    return values


def test_the_packaged_design_is_the_papers():
    got = design_provenance(packaged())
    assert got == {'method': 'mamdani', 'and_method': 'min', 'kind': 'paper', 'source': PAPER}


@pytest.mark.parametrize('changes', [
    {'fuzzy__acceleration__low': [0.0, 0.0, 0.2, 686.0]},           # one term, one number
    {'fuzzy__acceleration__universe': [0.0, 1600.0]},
    {'fuzzy__deflection__medium': [0.00139, 0.02, 0.03, 0.0492]},   # another shape
    {'fuzzy__rules': read_params_file(None)['fuzzy.rules'][:-1]},   # one rule fewer
    {'fuzzy__rules': read_params_file(None)['fuzzy.rules'][::-1]},  # the same, reordered
    {'fuzzy__deflection__joint_scale': [1.0, 1.0, 1.0, 1.0, 1.0, 0.5]},
])
def test_any_term_rule_or_scale_of_its_own_makes_a_custom_design(changes):
    got = design_provenance(packaged(**changes))
    assert (got['kind'], got['source']) == ('custom', CUSTOM)


def test_scales_of_one_or_none_terms_as_arrays_and_rules_as_a_tuple_are_still_the_papers():
    values = packaged(fuzzy__acceleration__joint_scale=1.0)
    values['fuzzy.rules'] = tuple(values['fuzzy.rules'])
    values['fuzzy.deflection.low'] = np.array(values['fuzzy.deflection.low'])   # in process
    del values['fuzzy.deflection.joint_scale']
    assert design_provenance(values)['kind'] == 'paper'


def test_a_fis_file_comes_first_then_a_calibration(tmp_path):
    fis = write_fis(paper_design('sugeno', 'product'), tmp_path / 'arm.fis')
    both = packaged(fuzzy__fis_file=str(fis), fuzzy__calibrated_from='normal_run')
    got = design_provenance(both)
    assert got == {'method': 'sugeno', 'and_method': 'product', 'kind': 'fis',
                   'source': f'the .fis file {fis}'}
    calibrated = packaged(fuzzy__calibrated_from='normal_run', fuzzy__fis_file='')
    assert (design_provenance(calibrated)['kind'], design_provenance(calibrated)['source']) == (
        'calibrated', 'calibrated from normal_run')
    # Empty or None: neither.
    for empty in ('', None):
        assert design_provenance(packaged(fuzzy__fis_file=empty,
                                          fuzzy__calibrated_from=empty))['kind'] == 'paper'


def test_the_method_is_the_designs_own():
    got = design_provenance(packaged(fuzzy__method='sugeno', fuzzy__and_method='product'))
    assert (got['method'], got['and_method'], got['kind']) == ('sugeno', 'product', 'paper')


def test_the_papers_meaning_quotes_the_packaged_table_6_terms():
    values = read_params_file(None)
    text = GRADE_MEANINGS['paper']
    low_a, high_a = values['fuzzy.acceleration.low'][2], values['fuzzy.acceleration.high'][1]
    low_d, high_d = values['fuzzy.deflection.low'][2], values['fuzzy.deflection.high'][1]
    assert f'low acceleration {low_a:.3g} m/s², high {high_a:g} m/s²' in text
    assert f'low deflection {1e3 * low_d:.3g} mm, high {1e3 * high_d:.3g} mm' in text
    assert 'calibrate' in text


def test_every_kind_has_a_meaning_and_the_advice_follows_it():
    assert set(GRADE_MEANINGS) == set(DESIGN_KINDS)
    for kind in DESIGN_KINDS:
        lines = grade_meaning({'kind': kind})
        assert lines == [GRADE_MEANINGS[kind], '', LOW_GRADE_ADVICE]
        assert '*low*' in lines[0]
    assert '10th / 50th / 90th percentile' in GRADE_MEANINGS['calibrated']
    assert 'torque_sensor' in LOW_GRADE_ADVICE and 'timeline.png' in LOW_GRADE_ADVICE
