"""The ``inquire-opt`` command.

- ``inquire-opt run`` runs Algorithm 3 for a set of agents on one domain
  condition, shows progress, writes a run folder (see :mod:`inquire_opt.running.store`)
  and prints the AUC table beside the paper's values.
- ``inquire-opt reproduce [--fast]`` runs the paper's whole evaluation as a
  campaign (:mod:`inquire_opt.running.campaign`): every domain condition and agent,
  in parallel, resumable with ``--resume``; it writes the AUC tables and the
  figures (:mod:`inquire_opt.reporting.report`).
- ``inquire-opt report FOLDER`` redraws the tables and figures from saved records.
- ``inquire-opt robustness`` runs the robustness study (:mod:`inquire_opt.running.robustness_campaigns`).

Every option is checked before anything is written: a bad value exits with
status 2 and no output; Ctrl-C exits with 130, the finished work saved.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from inquire_opt.cli.commands import report_command, run_command
from inquire_opt.cli.parser import build_parser
from inquire_opt.cli.reproduce_command import reproduce_command
from inquire_opt.errors import InquireError
from inquire_opt.registry import working_directory_plugins
from inquire_opt.running.executors import interrupts_ignored, terminate_as_interrupt

__all__ = ["main", "console_main", "build_parser"]


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    from inquire_opt.cli.resume import explicit_options

    args.given = explicit_options(argv)  # what the user typed, told from the parser's defaults
    if getattr(args, "plugins", None):  # --plugin mylab from the folder holding mylab.py, as python -m finds it
        working_directory_plugins(args.plugins)
    try:
        with terminate_as_interrupt():  # SIGTERM stops the work like Ctrl-C, the finished part saved
            if args.command == "run":
                return run_command(args)
            if args.command == "reproduce":
                return reproduce_command(args)
            if args.command == "report":
                return report_command(args)
            if args.command == "robustness":
                from inquire_opt.cli.robustness_command import robustness_command

                return robustness_command(args)
            if args.command == "teach":
                from inquire_opt.teach.cli import teach_command

                return teach_command(args)
    except (InquireError, OSError) as exc:  # OSError: a folder that cannot be written, named by the error
        with interrupts_ignored():
            print(f"inquire-opt: error: {' '.join(str(exc).split())}", file=sys.stderr)  # one line
        return 2
    except KeyboardInterrupt:  # one not handled by the command (the finished work is saved as it went)
        with interrupts_ignored():  # nor does a second one print a traceback on the way out
            print("\ninterrupted", file=sys.stderr)
        return 130
    parser.error(f"unknown command {args.command!r}")  # pragma: no cover
    return 2


def console_main(argv: Sequence[str] | None = None) -> None:
    """The ``inquire-opt`` program: :func:`main`, then exit with its code.  After an interrupt
    (code 130) a further Ctrl-C is ignored while the process ends, so a second signal that
    lands after the shutdown message cannot kill it with a signal instead of the code."""
    import signal

    code = main(argv)
    if code == 130:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    sys.exit(code)
