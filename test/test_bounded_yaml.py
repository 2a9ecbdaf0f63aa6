"""
YAML composed within bounds (bounded_yaml): each bound at its edge, and what it reports.

Files written here: the values an alias chain expands to counted by hand (a list of k
aliases to a list of m values: 1 + k (1 + m) nodes), the nesting by the brackets written.
"""

import os

from crb_stability.bounded_yaml import compose_file, MAX_DEPTH, MAX_VALUES
from crb_stability.errors import YamlBoundError
import pytest
import yaml


def written(tmp_path, text, name='f.yaml'):
    path = tmp_path / name
    path.write_text(text) if isinstance(text, str) else path.write_bytes(text)
    return path


def test_a_file_is_composed_and_an_empty_one_is_none(tmp_path):
    root = compose_file(written(tmp_path, 'a: [1, 2]\nb: &x {c: 3}\nd: *x\n'))
    assert isinstance(root, yaml.MappingNode)
    assert [key.value for key, _ in root.value] == ['a', 'b', 'd']
    assert root.value[1][1] is root.value[2][1]               # an alias is the same node
    assert compose_file(written(tmp_path, '')) is None
    assert compose_file(written(tmp_path, '# only a comment\n')) is None


def nested(depth):
    """Return a mapping whose innermost list lies ``depth`` levels below the root."""
    return 'a: ' + '[' * depth + ']' * depth + '\n'


def test_the_nesting_is_bounded_at_max_depth(tmp_path):
    # The root mapping is level 0, its value (the outermost list) 1, each bracket one more.
    compose_file(written(tmp_path, nested(MAX_DEPTH)))
    with pytest.raises(YamlBoundError) as raised:
        compose_file(written(tmp_path, nested(MAX_DEPTH + 1)))
    assert raised.value.reason == 'nested deeper than 32 levels'
    assert raised.value.line == 1 and str(raised.value) == f'line 1: {raised.value.reason}'


def aliases(lists, items, mapped=False):
    """Return a file of ``lists`` references to a list of ``items`` values (mapped: in a map)."""
    alias = '{k: *a}' if mapped else '*a'
    return ('a: &a [' + ', '.join(['x'] * items) + ']\n\n\nz: [' + ', '.join([alias] * lists)
            + ']\n')


def test_the_values_aliases_expand_to_are_bounded_at_max_values(tmp_path):
    # root 1 + key a 1 + its list 1 + items, key z 1 + its list 1 + lists (1 + items) each:
    # 77 lists of 1 281 are 100 000 exactly.
    def count(lists, items):
        return 5 + items + lists * (1 + items)
    assert count(77, 1281) == MAX_VALUES == 100_000
    compose_file(written(tmp_path, aliases(77, 1281)))
    with pytest.raises(YamlBoundError) as raised:
        compose_file(written(tmp_path, aliases(78, 1281)))
    assert raised.value.reason == 'more than 100000 values (its aliases expand them)'
    assert raised.value.line in (1, 4)                  # the node at which the count ran out


def test_mappings_are_walked_as_lists_are(tmp_path):
    # Each {k: *a} is 3 + items: 98 of 999 are 99 001 with the rest, 99 of 999 100 003.
    assert 5 + 999 + 98 * (3 + 999) <= MAX_VALUES < 5 + 999 + 99 * (3 + 999)
    compose_file(written(tmp_path, aliases(98, 999, mapped=True)))
    with pytest.raises(YamlBoundError, match='more than 100000 values'):
        compose_file(written(tmp_path, aliases(99, 999, mapped=True)))


def test_a_billion_laughs_is_refused_at_once(tmp_path):
    text = 'a: &a [x, x, x, x, x, x, x, x, x, x]\n' + ''.join(
        f'{chr(98 + k)}: &{chr(98 + k)} [' + ', '.join([f'*{chr(97 + k)}'] * 10) + ']\n'
        for k in range(8))
    with pytest.raises(YamlBoundError, match='more than 100000 values'):
        compose_file(written(tmp_path, text))


def test_no_yaml_is_one_line_with_its_line(tmp_path):
    with pytest.raises(YamlBoundError) as raised:
        compose_file(written(tmp_path, 'a: 1\nb: c: 2\n'))
    assert raised.value.reason == 'not a YAML file: mapping values are not allowed here'
    assert raised.value.line == 2
    # A character YAML refuses: the reader's error has no mark nor problem, its text in one
    # line.
    with pytest.raises(YamlBoundError) as raised:
        compose_file(written(tmp_path, 'a: 1\nb: \x00\n'))
    reason = raised.value.reason                 # the reader's text, cut to 80 in the middle
    assert reason.startswith('not a YAML file: unacceptable character #x0000: special')
    assert reason.endswith('f.yaml", position 8') and '...' in reason
    assert '\n' not in reason and '  ' not in reason
    assert raised.value.line is None


def test_a_nesting_past_the_parsers_recursion_is_refused(tmp_path):
    with pytest.raises(YamlBoundError) as raised:
        compose_file(written(tmp_path, nested(20_000)))
    assert raised.value.reason == 'nested too deep' and raised.value.line is None
    assert str(raised.value) == 'nested too deep'


def test_only_a_regular_file_of_at_most_max_file_bytes_is_read(tmp_path, monkeypatch):
    from crb_stability import bounded_yaml
    reason = 'not a regular file of at most 16777216 bytes'                 # 16 MiB
    fifo = tmp_path / 'fifo.yaml'
    os.mkfifo(fifo)
    for path in ('/dev/zero', fifo, tmp_path, tmp_path / 'missing.yaml'):
        with pytest.raises(YamlBoundError) as raised:
            compose_file(path)
        assert raised.value.reason == reason and raised.value.line is None
    # The edge, with the bound made 1 000 bytes (16 MiB of YAML take 5 s to compose).
    monkeypatch.setattr(bounded_yaml, 'MAX_FILE_BYTES', 1000)
    edge = written(tmp_path, b'a: 1\n' + b' ' * (1000 - 6) + b'\n')
    assert edge.stat().st_size == 1000
    compose_file(edge)
    with open(edge, 'ab') as stream:
        stream.write(b'\n')
    with pytest.raises(YamlBoundError, match='not a regular file of at most 1000 bytes'):
        compose_file(edge)


def test_bytes_that_are_no_utf8_fail_unless_replaced(tmp_path):
    path = written(tmp_path, b'a: \xff\xfe\nb: 1\n')
    with pytest.raises(UnicodeDecodeError):
        compose_file(path)
    root = compose_file(path, errors='replace')
    assert root.value[0][1].value == '\ufffd\ufffd' and root.value[1][1].value == '1'
