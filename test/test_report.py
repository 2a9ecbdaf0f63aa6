"""stability_report writes Table 6 reproduced and the three Figure 5 surfaces."""

import csv

from crb_stability.report import main
from crb_stability.table6 import TABLE6


def test_report_files(tmp_path, capsys):
    assert main([str(tmp_path / 'out')]) == 0
    out = tmp_path / 'out'
    with open(out / 'table6.csv', encoding='utf-8') as stream:
        rows = list(csv.DictReader(stream))
    assert len(rows) == 27
    assert [r['paper_state'] for r in rows] == [row.state for row in TABLE6]
    assert all(r['match'] == 'True' for r in rows)
    assert all(r['grade'] == r['paper_state'] for r in rows)
    assert '27 of 27 rows' in (out / 'table6.md').read_text(encoding='utf-8')
    for name in ('figure5a.png', 'figure5b.png', 'figure5c.png'):
        data = (out / name).read_bytes()
        assert data.startswith(b'\x89PNG') and len(data) > 10000
    assert '27/27' in capsys.readouterr().out


def test_report_with_invalid_design_fails_cleanly(tmp_path, capsys):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    fuzzy:\n      rules: ["low -> low"]\n')
    assert main([str(tmp_path / 'out'), '--params-file', str(bad)]) == 1
    assert 'fuzzy' in capsys.readouterr().err
