"""The README and doc/: every parameter, executable, rule, count and API name documented."""

import importlib
from pathlib import Path
import re

from crb_stability.fuzzy import FUZZY_METHOD_SPECS, FUZZY_SPECS
from crb_stability.monitor import PAIRINGS, REJECTION_REASONS
from crb_stability.params import MONITOR_SPECS, NODE_SPECS, ROBOT_SPECS, SIM_SPECS
from crb_stability.vibration import VIBRATION_SPECS
import pytest

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / 'README.md').read_text(encoding='utf-8')
#: The reference pages the README links, one per subject.
PAGES = ('parameters', 'topics', 'input-rules', 'deployment', 'own-robot', 'analyze', 'model',
         'fuzzy', 'vibration', 'fleet', 'api', 'performance', 'claims', 'mutation')
DOC = {name: (ROOT / 'doc' / f'{name}.md').read_text(encoding='utf-8') for name in PAGES}
#: The subpackages whose API doc/api.md lists.
API = ('crb_stability', 'crb_stability.errors', 'crb_stability.lazy', 'crb_stability.targets',
       'crb_stability.bounded_yaml',
       'crb_stability.params',
       'crb_stability.model',
       'crb_stability.fuzzy', 'crb_stability.serde', 'crb_stability.vibration',
       'crb_stability.monitor', 'crb_stability.recording', 'crb_stability.analyze',
       'crb_stability.design_report', 'crb_stability.ros')


def test_the_readme_is_a_front_page_with_contents():
    assert len(README.splitlines()) <= 250
    contents = README.split('## Contents\n', 1)[1].split('\n## ', 1)[0]
    anchors = re.findall(r'\]\(#([^)]+)\)', contents)
    headings = [_anchor(h) for h in re.findall(r'^## (.+)$', README, re.MULTILINE)]
    assert anchors == [h for h in headings if h != 'contents']
    for section in ('the-two-commands', 'the-live-demo', 'monitoring-your-own-robot',
                    'analysing-a-recording', 'limitations', 'development'):
        assert section in anchors


@pytest.mark.parametrize('page', PAGES)
def test_every_reference_page_is_linked_from_the_readme_and_links_back(page):
    assert f'](doc/{page}.md)' in README
    assert '](../README.md)' in DOC[page]


def _anchor(heading):
    """Return the anchor GitHub gives a heading."""
    text = re.sub(r'\[([^\]]*)\]\([^)]*\)', r'\1', heading.strip().lower())   # a link: its text
    text = re.sub(r'[`*]', '', text)
    text = re.sub(r'[^\w\- ]', '', text)
    return text.replace(' ', '-')


@pytest.mark.parametrize('source', ['README.md'] + [f'doc/{p}.md' for p in PAGES])
def test_every_relative_link_resolves(source):
    path = ROOT / source
    text = path.read_text(encoding='utf-8')
    text = re.sub(r'```.*?```', '', text, flags=re.DOTALL)       # code is not links
    for target in re.findall(r'\]\(([^)\s]+)\)', text):
        if re.match(r'[a-z]+:', target):
            continue                                              # https:, mailto:
        file, _, anchor = target.partition('#')
        linked = (path.parent / file).resolve() if file else path
        assert linked.exists(), f'{source}: {target}'
        if anchor and linked.suffix == '.md':
            headings = re.findall(r'^#+ (.+)$', linked.read_text(encoding='utf-8'),
                                  re.MULTILINE)
            assert anchor in {_anchor(h) for h in headings}, f'{source}: {target}'


@pytest.mark.parametrize('name', [s.name for s in ROBOT_SPECS + SIM_SPECS + MONITOR_SPECS
                                  + NODE_SPECS + FUZZY_METHOD_SPECS + VIBRATION_SPECS])
def test_parameter_is_documented(name):
    assert f'`{name}`' in DOC['parameters']


def test_fuzzy_parameters_are_documented():
    assert '`fuzzy.<input>.universe`' in DOC['parameters']
    assert '`fuzzy.rules`' in DOC['parameters']
    assert len(FUZZY_SPECS) == 4 + 4 * 3 + 1


@pytest.mark.parametrize('reason', REJECTION_REASONS)
def test_rejection_reason_is_documented(reason):
    assert f'| `{reason}` |' in DOC['input-rules']


@pytest.mark.parametrize('pairing', PAIRINGS)
def test_pairing_count_is_documented(pairing):
    # Both places: the input status values and the pairing rules.
    assert f'`{pairing}`' in DOC['topics'] and f'`{pairing}`' in DOC['input-rules']


def test_every_console_script_is_documented():
    setup = (ROOT / 'setup.py').read_text(encoding='utf-8')
    scripts = [line.split('=')[0].strip().strip("'") for line in setup.splitlines()
               if ' = crb_stability.' in line]
    assert len(scripts) == 7
    for script in scripts:
        assert f'| `{script}' in DOC['deployment'], script


def test_python_example_runs():
    block = DOC['api'].split('```python\n', 1)[1].split('```', 1)[0]
    namespace = {}
    exec(compile(block, 'doc/api.md', 'exec'), namespace)   # noqa: S102 - our own docs
    result = namespace['result']
    assert result.grade.tolist() == ['medium', 'medium', 'low']   # Table 6 rows 13-15
    assert namespace['states'].shape == (1001, 6, 4)


@pytest.mark.parametrize('package', API)
def test_the_api_page_lists_exactly_the_declared_names(package):
    section = DOC['api'].split(f'\n## `{package}`\n', 1)[1].split('\n## ', 1)[0]
    listed = set()
    for row in re.findall(r'^\| (.+?) \|', section, re.MULTILINE):
        listed |= set(re.findall(r'`([A-Za-z_][A-Za-z_0-9]*)`', row))
    assert listed == set(importlib.import_module(package).__all__)


def test_every_subpackage_has_its_section_on_the_api_page():
    sections = re.findall(r'^## `(crb_stability[\w.]*)`$', DOC['api'], re.MULTILINE)
    top = ROOT / 'crb_stability'
    subpackages = [p.name for p in top.iterdir() if (p / '__init__.py').exists()]
    modules = [p.stem for p in top.glob('*.py') if p.name != '__init__.py']
    packages = ['crb_stability'] + [f'crb_stability.{name}' for name in subpackages + modules]
    assert sorted(sections) == sorted(packages) == sorted(API)


def test_every_test_the_claims_table_names_exists():
    claims = DOC['claims']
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
