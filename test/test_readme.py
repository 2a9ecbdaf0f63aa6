"""The README documents every parameter, executable, rejection reason and pairing count."""

from pathlib import Path

from crb_stability.fuzzy import FUZZY_METHOD_SPECS, FUZZY_SPECS
from crb_stability.monitor import PAIRINGS, REJECTION_REASONS
from crb_stability.params import MONITOR_SPECS, NODE_SPECS, ROBOT_SPECS, SIM_SPECS
import pytest

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / 'README.md').read_text(encoding='utf-8')


@pytest.mark.parametrize('name', [s.name for s in ROBOT_SPECS + SIM_SPECS + MONITOR_SPECS
                                  + NODE_SPECS + FUZZY_METHOD_SPECS])
def test_parameter_is_documented(name):
    assert f'`{name}`' in README or f'`{name}`,' in README


def test_fuzzy_parameters_are_documented():
    assert '`fuzzy.<input>.universe`' in README and '`fuzzy.rules`' in README
    assert len(FUZZY_SPECS) == 4 + 4 * 3 + 1


@pytest.mark.parametrize('reason', REJECTION_REASONS)
def test_rejection_reason_is_documented(reason):
    assert f'| `{reason}` |' in README


@pytest.mark.parametrize('pairing', PAIRINGS)
def test_pairing_count_is_documented(pairing):
    # Both places: the input status values and the pairing rules.
    assert README.count(f'`{pairing}`') >= 2


def test_every_console_script_is_documented():
    setup = (ROOT / 'setup.py').read_text(encoding='utf-8')
    scripts = [line.split('=')[0].strip().strip("'") for line in setup.splitlines()
               if ' = crb_stability.' in line]
    assert scripts
    for script in scripts:
        assert f'`{script}' in README, script


def test_python_example_runs():
    block = README.split('```python\n', 1)[1].split('```', 1)[0]
    namespace = {}
    exec(compile(block, 'README.md', 'exec'), namespace)   # noqa: S102 - our own README
    result = namespace['result']
    assert result.grade.tolist() == ['medium', 'medium', 'low']   # Table 6 rows 13-15
    assert namespace['states'].shape == (1001, 6, 4)


def test_every_test_the_claims_table_names_exists():
    import re
    claims = (ROOT / 'doc' / 'claims.md').read_text(encoding='utf-8')
    sources = {p.name: p.read_text(encoding='utf-8') for p in (ROOT / 'test').glob('test_*.py')}
    named = 0
    for row in claims.splitlines():
        current = None
        for file, test in re.findall(r'`(test_\w+\.py)?(?:::(test_\w+))?', row):
            if file:
                assert file in sources, file
                current = file
            if test:
                assert current is not None, row
                # "test_x_…" abbreviates a long name: its start must name one test.
                assert f'def {test}' in sources[current], (current, test)
                named += 1
    assert named > 80
