"""
MATLAB Fuzzy Logic Toolbox ``.fis`` files: write the design in force, read one back (no rclpy).

The text format of the paper's tool (Figure 5): ``[System]``, ``[Input1]`` .. ``[Input3]``,
``[Output1]`` and ``[Rules]``, ``key=value`` lines, membership functions as
``MF1='low':'trimf',[a b c]``, rules as ``1 1 3, 1 (1) : 1`` (the input terms, the output term,
the weight, the connection: 1 = and). fuzzylite and MATLAB open what :func:`fis_text` writes.

:func:`read_fis` takes a file with this package's three inputs (acceleration,
moment_of_inertia, deflection, in any order) and output (stability), three terms each (low,
medium, high), names matched case-insensitively; trimf/trapmf terms (constant output terms for
a zero-order Sugeno design); and-rules of weight 1 naming one term of every input; AndMethod
min or prod; Mamdani with ImpMethod min, AggMethod max, DefuzzMethod centroid, or Sugeno with
DefuzzMethod wtaver. The counts (NumInputs, NumOutputs, NumRules), AndMethod (min) and the
other methods (those of the Type) may be left out; NumRules, when given, must match [Rules].
Numbers may be separated by blanks or commas. Anything else is a
:class:`~crb_stability.params.ParameterError` naming the file and what is not supported.
Export then import gives the same scores exactly.

The file is named by a parameter that anyone on the DDS domain may set, and its errors go back
to that caller: it must be a regular file of at most :data:`MAX_FIS_BYTES`, and no error quotes
its content (a line number and what was expected; ``/proc/self/environ`` once came back whole).
"""

import os
from pathlib import Path
import re
import stat

from .design import FuzzyDesign, FuzzyVariable, INPUTS, OUTPUT, TERMS
from ..errors import ParameterError, shortened
from ..params import read_params_file

PARAMETER = 'fuzzy.fis_file'
#: The largest .fis file read [bytes]: the paper's is 2 KB (``/dev/zero`` read without end).
MAX_FIS_BYTES = 1 << 20
_AND = {'min': 'min', 'product': 'prod'}
_MF = re.compile(r"^'(?P<name>[^']*)'\s*:\s*'(?P<type>[^']*)'\s*,\s*\[(?P<params>[^\]]*)\]$")
_INDICES = r'-?\d+(?:\s+-?\d+)*'            # whole numbers separated by blanks
_RULE = re.compile(rf'^\s*(?P<inputs>{_INDICES})\s*,\s*(?P<outputs>{_INDICES})\s*'
                   r'\((?P<weight>[^)]*)\)\s*:\s*(?P<connection>\d+)$')


def _number(value):
    """Return the shortest text that reads back as the same float (repr), no trailing .0."""
    text = repr(float(value))
    return text[:-2] if text.endswith('.0') else text


def _vector(values):
    return '[' + ' '.join(_number(v) for v in values) + ']'


def fis_text(design, name='crb_stability'):
    """
    Return a design as the text of a MATLAB .fis file.

    ``design`` is a :class:`~crb_stability.fuzzy.design.FuzzyDesign`, or a
    :class:`~crb_stability.fuzzy.classifier.StabilityClassifier` (it carries its design's
    fields).

    Mamdani designs: ImpMethod min, AggMethod max, DefuzzMethod centroid; Sugeno designs:
    ImpMethod prod, AggMethod sum, DefuzzMethod wtaver, the output terms ``constant``.
    Numbers are written as the shortest text that reads back as the same float: exact.
    """
    sugeno = design.method == 'sugeno'
    lines = ['[System]', f"Name='{name}'", f"Type='{design.method}'", 'Version=2.0',
             f'NumInputs={len(INPUTS)}', 'NumOutputs=1', f'NumRules={len(design.rules)}',
             f"AndMethod='{_AND[design.and_method]}'", "OrMethod='max'",
             f"ImpMethod='{'prod' if sugeno else 'min'}'",
             f"AggMethod='{'sum' if sugeno else 'max'}'",
             f"DefuzzMethod='{'wtaver' if sugeno else 'centroid'}'", '']
    variables = [(f'Input{i + 1}', v) for i, v in enumerate(design.inputs)]
    variables.append(('Output1', design.output))
    for section, variable in variables:
        lines += [f'[{section}]', f"Name='{variable.name}'",
                  f'Range={_vector(variable.universe)}', f'NumMFs={len(TERMS)}']
        for k, term in enumerate(TERMS):
            if section == 'Output1' and sugeno:
                mf = f"'constant',{_vector([design.sugeno_constants[k]])}"
            else:
                points = variable.breakpoints[term]
                mf = f"'{'trimf' if len(points) == 3 else 'trapmf'}',{_vector(points)}"
            lines.append(f"MF{k + 1}='{term}':{mf}")
        lines.append('')
    lines.append('[Rules]')
    for rule in design.rules:
        left, right = rule.split('->')
        antecedent = ' '.join(str(TERMS.index(t) + 1) for t in left.split())
        lines.append(f'{antecedent}, {TERMS.index(right.strip()) + 1} (1) : 1')
    return '\n'.join(lines) + '\n'


def write_fis(design, path, name='crb_stability'):
    """Write ``design`` to ``path`` as a .fis file (:func:`fis_text`); return it."""
    path = Path(path)
    path.write_text(fis_text(design, name), encoding='utf-8')
    return path


def read_fis(path, output_terms=None):
    """
    Read the :class:`~crb_stability.fuzzy.design.FuzzyDesign` of a .fis file.

    ``StabilityClassifier.from_design(read_fis(path))`` infers with it.

    ``output_terms`` ({term: breakpoints}) grade the score of a Sugeno file, whose output has
    only constants (the grade thresholds stay those of the Mamdani output terms); default: the
    packaged design's ``fuzzy.stability.<term>``. A Mamdani file brings its own.

    Raises
    ------
    ParameterError
        Named ``fuzzy.fis_file``: the file cannot be read, or it holds something this package
        does not support (the message says what, and where).

    """
    path = Path(path)
    return parse_fis(_read_text(path), shortened(str(path)), output_terms)


def _read_text(path):
    """Return a regular file's text, at most :data:`MAX_FIS_BYTES`, or a ParameterError."""
    name = shortened(str(path))
    try:
        # O_NONBLOCK: opening a FIFO must not wait for a writer (it is refused just after).
        descriptor = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as err:
        raise ParameterError(PARAMETER, f'cannot read {name}: {err.strerror}') from None
    if not stat.S_ISREG(os.fstat(descriptor).st_mode):
        os.close(descriptor)
        raise ParameterError(PARAMETER, f'{name} is not a regular file')
    with os.fdopen(descriptor, 'rb') as stream:
        data = stream.read(MAX_FIS_BYTES + 1)
    if len(data) > MAX_FIS_BYTES:
        raise ParameterError(PARAMETER, f'{name} is larger than {MAX_FIS_BYTES} bytes')
    try:
        return data.decode('utf-8')
    except UnicodeDecodeError:
        raise ParameterError(PARAMETER, f'{name} is not UTF-8 text') from None


def _sections(text, source):
    """Return {section: [(line number, line)]}; a line starting with % or # is a comment."""
    sections, current = {}, None
    for number, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line[0] in '%#':
            continue
        match = re.fullmatch(r'\[(\w+)\]', line)
        if match:
            current = match.group(1)
            if current in sections:
                raise ParameterError(PARAMETER, f'{source}:{number}: section [{current}] '
                                     'appears twice')
            sections[current] = []
        elif current is None:
            raise ParameterError(PARAMETER, f'{source}:{number}: text before any [section] '
                                 '(a .fis file starts with [System])')
        else:
            sections[current].append((number, line))
    return sections


def _keys(entries, source, section):
    out = {}
    for number, line in entries:
        key, sep, value = line.partition('=')
        if not sep:
            raise ParameterError(PARAMETER, f'{source}:{number}: [{section}] line is not '
                                 'key=value')
        out[key.strip().lower()] = (number, value.strip())
    return out


def _value(keys, key, default=None):
    """Return the value of ``key`` (spelled as in a .fis file, matched case-insensitively)."""
    _, text = keys.get(key.lower(), (None, None))
    return default if text is None else text.strip("'").strip()


def _string(keys, key, source, section):
    """Return the value of ``key``, which the section must have."""
    text = _value(keys, key)
    if text is None:
        raise ParameterError(PARAMETER, f'{source}: [{section}] has no {key}')
    return text


def _count(keys, key, source, section, default=None):
    """Return the whole number ``key`` holds (3 or 3.0); ``default`` if absent, if given."""
    if default is not None and key.lower() not in keys:
        return default
    text = _string(keys, key, source, section)
    try:
        count = float(text)
    except ValueError:
        count = float('nan')
    if not count.is_integer():
        raise ParameterError(PARAMETER, f'{source}:{keys[key.lower()][0]}: [{section}] {key} '
                             'is not a whole number')
    return int(count)


def _vector_of(text, source, number, what):
    try:
        values = [float(v) for v in text.strip().strip('[]').replace(',', ' ').split()]
    except ValueError:
        raise ParameterError(PARAMETER, f'{source}:{number}: {what}: not a list of '
                             'numbers') from None
    return values


def _variable(keys, source, section, expected_names, sugeno_output):
    """
    Return one [InputK] / [Output1] section's variable.

    Its name, universe, {term: parameters} and, for each MF index of the file (1-based), the
    index of its term in TERMS.
    """
    name = _string(keys, 'Name', source, section)
    canonical = name.lower()
    if canonical not in expected_names:
        raise ParameterError(PARAMETER, f'{source}: [{section}] Name is not one of '
                             f'{", ".join(expected_names)} (case-insensitive)')
    number, value = keys.get('range', (None, None))
    if value is None:
        raise ParameterError(PARAMETER, f'{source}: [{section}] has no Range')
    universe = _vector_of(value, source, number, 'Range')
    mf_count = _count(keys, 'NumMFs', source, section)
    if mf_count != len(TERMS):
        raise ParameterError(PARAMETER, f'{source}: [{section}] {canonical} has {mf_count} '
                             f'membership functions; supported: exactly {len(TERMS)} '
                             f'({", ".join(TERMS)})')
    terms, term_of_index = {}, [None]
    for k in range(1, mf_count + 1):
        number, text = keys.get(f'mf{k}', (None, None))
        if text is None:
            raise ParameterError(PARAMETER, f'{source}: [{section}] has no MF{k}')
        match = _MF.match(text)
        if not match:
            raise ParameterError(PARAMETER, f'{source}:{number}: MF{k} is not '
                                 "'name':'type',[params]")
        term, kind = match.group('name').strip().lower(), match.group('type').strip().lower()
        if term not in TERMS:
            raise ParameterError(PARAMETER, f'{source}:{number}: {canonical} MF{k} term is '
                                 f"not one of {', '.join(TERMS)}")
        if term in terms:
            raise ParameterError(PARAMETER, f'{source}:{number}: {canonical} term {term!r} '
                                 'appears twice')
        params = _vector_of(match.group('params'), source, number, f'MF{k} parameters')
        supported = ('constant',) if sugeno_output else ('trimf', 'trapmf')
        sizes = {'trimf': 3, 'trapmf': 4, 'constant': 1}
        if kind not in supported:
            raise ParameterError(PARAMETER, f'{source}:{number}: {canonical} {term}: its type '
                                 f"is not supported here ({', '.join(supported)})")
        if len(params) != sizes[kind]:
            raise ParameterError(PARAMETER, f'{source}:{number}: {kind} {canonical} {term} has '
                                 f'{len(params)} parameters, expected {sizes[kind]}')
        terms[term] = params
        term_of_index.append(TERMS.index(term))
    return canonical, universe, terms, term_of_index


def parse_fis(text, source='<fis>', output_terms=None):
    """Return the :class:`~crb_stability.fuzzy.design.FuzzyDesign` of a .fis file's text."""
    sections = _sections(text, source)
    for needed in ('System', 'Input1', 'Input2', 'Input3', 'Output1', 'Rules'):
        if needed not in sections:
            raise ParameterError(PARAMETER, f'{source}: no [{needed}] section')
    known = ('System', 'Input1', 'Input2', 'Input3', 'Output1', 'Rules')
    extra = [s for s in sections if s not in known]
    if extra:
        raise ParameterError(PARAMETER, f'{source}: {len(extra)} section(s) other than '
                             f'{", ".join(known)} are not supported (this package takes '
                             f'{len(INPUTS)} inputs and 1 output)')
    system = _keys(sections['System'], source, 'System')
    kind = _string(system, 'Type', source, 'System').lower()
    if kind not in ('mamdani', 'sugeno'):
        raise ParameterError(PARAMETER, f'{source}: [System] Type is not supported (mamdani or '
                             'sugeno)')
    counts = {key: _count(system, key, source, 'System', -1)     # -1: not given
              for key in ('NumInputs', 'NumOutputs', 'NumRules')}
    if counts['NumInputs'] not in (-1, len(INPUTS)) or counts['NumOutputs'] not in (-1, 1):
        raise ParameterError(PARAMETER, f'{source}: {counts["NumInputs"]} inputs and '
                             f'{counts["NumOutputs"]} outputs; supported: {len(INPUTS)} and 1')
    mamdani = kind == 'mamdani'
    methods = {key: _value(system, key, default).lower() for key, default in (
        ('AndMethod', 'min'), ('ImpMethod', 'min' if mamdani else 'prod'),
        ('AggMethod', 'max' if mamdani else 'sum'),
        ('DefuzzMethod', 'centroid' if mamdani else 'wtaver'))}
    supported = {'AndMethod': ('min', 'prod'),
                 'ImpMethod': ('min',) if mamdani else ('prod', 'min'),
                 'AggMethod': ('max',) if mamdani else ('sum', 'max'),
                 'DefuzzMethod': ('centroid',) if mamdani else ('wtaver',)}
    for key, allowed in supported.items():
        if methods[key] not in allowed:
            raise ParameterError(PARAMETER, f'{source}: [System] {key} is not supported for '
                                 f"{kind} (supported: {', '.join(allowed)})")
    variables, term_maps, order = {}, {}, []
    for section in ('Input1', 'Input2', 'Input3'):
        name, universe, terms, term_map = _variable(
            _keys(sections[section], source, section), source, section,
            [n for n in INPUTS if n not in variables], False)
        variables[name] = _fuzzy_variable(name, universe, terms, source, section)
        term_maps[name] = term_map
        order.append(name)
    name, universe, terms, output_map = _variable(
        _keys(sections['Output1'], source, 'Output1'), source, 'Output1', [OUTPUT],
        kind == 'sugeno')
    if kind == 'sugeno':
        constants = [terms[t][0] for t in TERMS]
        if output_terms is None:
            packaged = read_params_file(None)
            output_terms = {t: packaged[f'fuzzy.{OUTPUT}.{t}'] for t in TERMS}
        breakpoints = output_terms
    else:
        constants, breakpoints = None, terms
    output = _fuzzy_variable(OUTPUT, universe, breakpoints, source, 'Output1')
    rules = _rules(sections['Rules'], source, order, term_maps, output_map)
    if counts['NumRules'] not in (-1, len(rules)):
        raise ParameterError(PARAMETER, f"{source}: NumRules={counts['NumRules']} but [Rules] "
                             f'has {len(rules)} rules')
    try:
        return FuzzyDesign([variables[n] for n in INPUTS], output, rules, method=kind,
                           and_method='min' if methods['AndMethod'] == 'min' else 'product',
                           sugeno_constants=constants)
    except ParameterError as err:          # e.g. a Sugeno constant that is not a number
        raise ParameterError(PARAMETER, f'{source}: {err.name}: {err.reason}') from None


def _fuzzy_variable(name, universe, breakpoints, source, section):
    """Return the FuzzyVariable; an invalid range or term is an error naming the file."""
    try:
        return FuzzyVariable(name, tuple(universe), {t: tuple(breakpoints[t]) for t in TERMS})
    except ParameterError as err:
        raise ParameterError(PARAMETER, f'{source}: [{section}] {err.name}: {err.reason}') \
            from None


def _rules(entries, source, order, term_maps, output_map):
    rules = []
    for number, line in entries:
        match = _RULE.match(line)
        if not match:
            raise ParameterError(PARAMETER, f'{source}:{number}: rule is not '
                                 '"i1 i2 i3, o (weight) : connection"')
        indices = [int(v) for v in match.group('inputs').split()]
        outputs = [int(v) for v in match.group('outputs').split()]
        if len(indices) != len(INPUTS) or len(outputs) != 1:
            raise ParameterError(PARAMETER, f'{source}:{number}: rule needs '
                                 f'{len(INPUTS)} input terms and 1 output term')
        if match.group('connection') != '1':
            raise ParameterError(PARAMETER, f'{source}:{number}: rule: only and-rules '
                                 '(connection 1) are supported, not or (2)')
        try:
            weight = float(match.group('weight'))
        except ValueError:
            weight = None
        if weight != 1.0:
            raise ParameterError(PARAMETER, f'{source}:{number}: rule: a weight other than 1 '
                                 'is not supported')
        if not all(1 <= i <= len(TERMS) for i in indices + outputs):
            raise ParameterError(PARAMETER, f'{source}:{number}: rule: every input '
                                 f'and the output need a term 1..{len(TERMS)} (no 0 = '
                                 "don't care, no negative = not)")
        terms = {name: TERMS[term_maps[name][i]] for name, i in zip(order, indices)}
        rules.append(' '.join(terms[name] for name in INPUTS) + ' -> '
                     + TERMS[output_map[outputs[0]]])
    if not rules:
        raise ParameterError(PARAMETER, f'{source}: [Rules] is empty')
    return rules
