"""
``stability_fleet RECORDING... --out DIR``: many recordings analysed on a Dask cluster.

The command line of :func:`~crb_stability.analyze.fleet.run_fleet`; usage, outputs and running
on a real cluster: ``doc/fleet.md``. ``stability_analyze --jobs N`` runs the same on N local
processes. Exit status 0; 1 when a recording failed (the others are analysed and reported) or
on bad parameters; 2 on a usage error.
"""

import argparse
from pathlib import Path
import sys

from .fleet import expand_recordings, local_cluster, output_names, run_fleet
from .fleet_report import write_fleet_report
from .ownership import claim_fleet
from .run import monitor_values
from ..errors import AnalysisError, OutputError, ParameterError
from ..params import add_parameter_options


def analyze_fleet(recordings, out_dir, params_files=(), overrides=(), scheduler=None,
                  workers=2, joint_topic='joint_states', motor_topic='motor_states',
                  prog='stability_fleet', force=False):
    """
    Analyse recordings (paths or globs) into ``out_dir/<recording>/``, and the fleet report.

    ``scheduler``: the address of a running Dask scheduler; None starts a local cluster of
    ``workers`` processes. Paths go to the workers absolute, so that a worker with another
    working directory finds them. Every output is claimed first
    (:func:`~crb_stability.analyze.ownership.claim_fleet`; ``force`` replaces files the tool
    did not write). Returns the exit status; errors and failures on stderr.
    """
    try:
        monitor_values(params_files, overrides)     # bad parameters: before any worker
        paths = [p.absolute() for p in expand_recordings(recordings)]
        out_dir = Path(out_dir).absolute()
        claim_fleet(paths, params_files, out_dir, output_names(paths), force)
        out_dir.mkdir(parents=True, exist_ok=True)
    except (AnalysisError, OutputError, ParameterError, OSError) as err:
        print(f'{prog}: {err}', file=sys.stderr)
        return 1
    from distributed import Client
    cluster = local_cluster(workers) if scheduler is None else None
    try:
        with Client(scheduler or cluster) as client:
            results = run_fleet(client, paths, out_dir, output_names(paths),
                                params_files=[str(Path(p).absolute()) for p in params_files],
                                overrides=list(overrides), joint_topic=joint_topic,
                                motor_topic=motor_topic)
    except OSError as err:                       # no scheduler at that address
        print(f'{prog}: cannot reach the Dask scheduler {scheduler}: {err}', file=sys.stderr)
        return 1
    finally:
        if cluster is not None:
            cluster.close()
    for result in results:
        if result['error'] is not None:
            print(f'{prog}: {result["recording"]}: {result["error"]}', file=sys.stderr)
    for path in write_fleet_report(results, out_dir, params_files, overrides):
        print(path)
    failed = sum(r['error'] is not None for r in results)
    if failed:
        print(f'{prog}: {failed} of {len(results)} recordings failed', file=sys.stderr)
    return 1 if failed else 0


def main(argv=None):
    """Command line entry point; returns the exit code."""
    parser = argparse.ArgumentParser(
        prog='stability_fleet', description='Analyse many recordings as stability_analyze '
        'does, each into its own folder, on a Dask cluster, and rank the worst joints.')
    parser.add_argument('recordings', nargs='+', metavar='RECORDING',
                        help='recordings (as stability_analyze takes one) or globs of them')
    parser.add_argument('--out', required=True, type=Path, metavar='DIR',
                        help='folder for fleet.csv, fleet.md, fleet.png and one folder per '
                        'recording')
    add_parameter_options(parser, 'ROS 2 parameters file (repeatable; later files override '
                          'earlier ones); the workers read it')
    parser.add_argument('--scheduler', metavar='ADDRESS',
                        help='a running Dask scheduler (tcp://host:8786); default: a local '
                        'cluster of --workers processes')
    parser.add_argument('--workers', type=int, default=2, metavar='N',
                        help='processes of the local cluster (default: %(default)s)')
    parser.add_argument('--force', action='store_true',
                        help='replace outputs this tool did not write (only the files it '
                        'writes; default: refuse them, and replace only its own earlier '
                        'outputs)')
    parser.add_argument('--joint-states', default='joint_states', metavar='TOPIC',
                        help="JointState topic of the link side; relative: in each recording's "
                        'namespace (default: %(default)s)')
    parser.add_argument('--motor-states', default='motor_states', metavar='TOPIC',
                        help='JointState topic of the motor side, read with dual_encoder; '
                        'relative: beside the joint states (default: %(default)s)')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    if args.workers < 1:
        parser.error('--workers must be at least 1')
    return analyze_fleet(args.recordings, args.out, args.params_file, args.set, args.scheduler,
                         args.workers, args.joint_states, args.motor_states, force=args.force)


if __name__ == '__main__':
    sys.exit(main())
