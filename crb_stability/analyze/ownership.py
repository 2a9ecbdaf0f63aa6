"""
Which outputs are the analyser's own, and the claim of every output before an analysis starts.

The rules are :mod:`crb_stability.targets`'; here are the analyser's marks: a report folder is
its own when its ``summary.json`` is a summary (:func:`is_own_report`), a fleet folder when its
``fleet.md`` is a fleet report, a parameters file when its first line is the header that
``--calibrate`` or ``--identify`` writes, a bag when its metadata carries
:data:`~crb_stability.recording.BAG_OUTPUT_MARK`.
"""

import json
import os
from pathlib import Path

from ..recording import bag_output_target
from ..targets import check_apart, claim_file, claim_folder, read_capped

#: The files of a report folder (``--out``), in the order they are printed.
REPORT_FILES = ('stability.csv', 'vibration.csv', 'summary.json', 'summary.md', 'timeline.png',
                'vibration.png')
#: The files of a fleet folder, beside one report folder per recording.
FLEET_FILES = ('fleet.csv', 'fleet.md', 'fleet.png')
#: The first line of a ``--calibrate`` file.
CALIBRATION_MARK = '# crb_stability: a fuzzy design calibrated by stability_analyze --calibrate'
#: The first line of an ``--identify`` file.
IDENTIFICATION_MARK = ('# crb_stability: the flexible-joint model identified by '
                       'stability_analyze --identify')
#: The first line of fleet.md.
FLEET_MARK = '# Fleet report'
#: The most of a summary.json read to recognise it [bytes] (a summary of 10 000 joints).
SUMMARY_READ_LIMIT = 64 << 20
#: The keys every summary.json has.
SUMMARY_KEYS = frozenset(('version', 'bags', 'joints', 'time_base'))
TOOL = 'stability_analyze'


def is_own_report(folder):
    """Whether ``folder`` holds a report of the analyser: a summary.json that is a summary."""
    text = read_capped(os.path.join(folder, 'summary.json'), SUMMARY_READ_LIMIT)
    if text is None:
        return False
    try:
        summary = json.loads(text)
    except (ValueError, RecursionError):
        return False
    return isinstance(summary, dict) and SUMMARY_KEYS <= summary.keys()


def starts_with(mark):
    """Return ``is_own(path)``: whether a file's first line is ``mark``."""
    head = (mark + '\n').encode()

    def is_own(path):
        text = read_capped(path, len(head))
        return text == head

    return is_own


def is_own_fleet(folder):
    """Whether ``folder`` holds a fleet report (its fleet.md)."""
    return starts_with(FLEET_MARK)(os.path.join(folder, 'fleet.md'))


def claim_analysis(bags, params_files, out, write_bag=None, calibrate=None, identify=None,
                   force=False):
    """
    Check and claim every output of one analysis before it starts.

    Returns ``(own, bag)``: whether ``out`` holds an earlier report of the analyser (its files
    not written again are then stale), and the claimed
    :class:`~crb_stability.targets.BagTarget` of ``write_bag`` (None without). Raises
    OutputError, having changed nothing.
    """
    out = Path(out)
    inputs = [('the recording', p) for p in bags] + [
        ('the parameters file', p) for p in params_files]
    outputs = [('--out', out, False)] + [('--out', out / name, False) for name in REPORT_FILES]
    outputs += [(option, path, option == '--write-bag') for option, path in (
        ('--write-bag', write_bag), ('--calibrate', calibrate), ('--identify', identify))
        if path is not None]
    check_apart(inputs, outputs)
    own = claim_folder('--out', out, REPORT_FILES, is_own_report, force, TOOL)
    bag = bag_output_target(write_bag, force) if write_bag is not None else None
    for option, path, mark in (('--calibrate', calibrate, CALIBRATION_MARK),
                               ('--identify', identify, IDENTIFICATION_MARK)):
        if path is not None:
            claim_file(option, path, starts_with(mark), force, f'{TOOL} {option}')
    return own, bag


def claim_fleet(recordings, params_files, out, names, force=False):
    """
    Check and claim a fleet's outputs: ``out``'s fleet files and one report folder per name.

    Returns whether each report folder holds an earlier report (the list of ``names``' order).
    Raises OutputError, having changed nothing.
    """
    out = Path(out)
    inputs = [('the recording', p) for p in recordings] + [
        ('the parameters file', p) for p in params_files]
    outputs = [('--out', out, False)] + [('--out', out / name, False) for name in FLEET_FILES]
    outputs += [('--out', out / name, False) for name in names]
    check_apart(inputs, outputs)
    claim_folder('--out', out, FLEET_FILES, is_own_fleet, force, TOOL)
    return [claim_folder('--out', out / name, REPORT_FILES, is_own_report, force, TOOL)
            for name in names]


def remove_stale(folder, written):
    """Remove the report files of an earlier report in ``folder`` that were not written again."""
    kept = {Path(p).name for p in written}
    for name in REPORT_FILES:
        path = Path(folder) / name
        if name not in kept and path.is_file() and not path.is_symlink():
            path.unlink()
