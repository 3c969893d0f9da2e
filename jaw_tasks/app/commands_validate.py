"""``jaw-lab validate``: jaw_lab against ArtiSynth's reruns with forces and its recorded runs, in one report.

The heavy modules (matplotlib, the runs) are imported when the command runs.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from jaw_tasks.app.commands_run import default_out_dir
from jaw_tasks.core.output_paths import check_out_dir


def add_validate(sub: argparse._SubParsersAction) -> None:
    """Register ``validate``."""
    p = sub.add_parser('validate', help='compare jaw_lab with ArtiSynth itself (hemi inverse, intact forces, '
                       'recorded runs)',
                       description="Compare jaw_lab with ArtiSynth's reruns with forces (jaw_sim/data/"
                       'reference_artisynth: the hemi model\'s inverse on the five tasks, the intact passive runs '
                       'in jaw_lab\'s and a BackwardEuler-compatible stepping, the recorded hingeopenchew drive) '
                       'and reproduce the recorded reference runs (jaw_sim/data/reference: incisorForce, '
                       'stiffness, stability, inverse, hingeopenchew, leftchew; rightchew has no outputs); write '
                       'report.md, report.html and agreement.json, opening with the findings: overlays, RMS and '
                       'maximum differences, correlation, best lag, and the measurements that explain the gaps. '
                       'Takes about 1.5 minutes.')
    p.add_argument('--out', type=Path, help='output folder, new or empty (default: out/validate-<UTC date-time>)')
    p.add_argument('--no-explain', action='store_true', help='skip the explanation experiments (faster)')
    p.set_defaults(func=validate_command)


def validate_command(args: argparse.Namespace) -> int:
    """Execute ``jaw-lab validate``."""
    out = args.out or default_out_dir('validate')
    check_out_dir(out, 'validate')  # before the heavy imports and the runs (write_validation_report checks again)
    from jaw_tasks.validation.report import write_validation_report  # noqa: PLC0415 - matplotlib and the runs: when run

    try:
        result = write_validation_report(out, progress=lambda line: print(line, flush=True),
                                         explain=not args.no_explain)
    except FileExistsError as err:
        print(f'error: {err}', file=sys.stderr)
        return 2
    print(f'wrote {result.html} and {result.markdown} in {result.seconds:.0f} s')
    return 0
