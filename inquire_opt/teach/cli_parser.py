"""The options of ``inquire-opt teach`` (:func:`add_parser`), grouped by what they set: the
database and the study's file, the study itself, the participant's texts, the server, the
terminal, and the ``export`` action.

:data:`STUDY_DEFAULTS` and :data:`TEXT_OPTIONS` name the options that change a study (an
existing study is served as it was made when none of them is given); what the command does with
them is :mod:`inquire_opt.teach.cli`.
"""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["add_parser", "DEFAULT_DB", "STUDY_DEFAULTS", "TEXT_OPTIONS"]

DEFAULT_DB = "teach.sqlite"

#: the study options and their defaults: a study that exists is served as it was made
#: when none of them is given
STUDY_DEFAULTS: dict[str, Any] = {
    "domain": "lds",
    "agents": None,
    "trajectories": 1000,
    "weights": 100,
    "queries": 20,
    "tests": 3,
    "costs": "paper",
    "interactions": None,
    "seed": 0,
    "static_state": False,
    "domain_options": [],
    "plugins": [],
}
#: the text options of the command line (a study file gives its own in [texts])
TEXT_OPTIONS = ("consent", "instructions", "thanks", "completion_code", "hide_belief")


def add_parser(sub: Any) -> argparse.ArgumentParser:
    """The ``teach`` sub-command (its own ``export`` sub-command) on the ``inquire-opt`` parser."""
    teach = sub.add_parser(
        "teach",
        help="a person as the teacher: a browser study app (or --terminal)",
        description="Serve a study: every participant link runs one learning run (the agent of the study) with the "
        "person answering in the browser; answers are saved in SQLite and a session resumes where it stopped. "
        "'teach export STUDY' writes the records and AUC tables like 'run'.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    _database_options(teach)
    _study_options(teach)
    _server_options(teach)
    _text_options(teach)
    _link_options(teach)
    _terminal_options(teach)
    _export_parser(teach.add_subparsers(dest="teach_command", metavar="ACTION"))
    return teach


def _database_options(teach: argparse.ArgumentParser) -> None:
    """Where the studies are kept, and a study read from a file."""
    teach.add_argument("--db", default=DEFAULT_DB, help="the study database (SQLite); it may hold several studies")
    teach.add_argument(
        "--config",
        default=None,
        metavar="STUDY.toml",
        help="the study from a file (domain, agents and their assignment, sizes, costs, seed, "
        "sessions, texts; see inquire_opt.teach.config); the same file again serves the same study",
    )
    teach.add_argument(
        "--study",
        default=None,
        help="study name (default: the domain's name); created if new, "
        "served as it was made when it exists and no study option is given",
    )


def _study_options(teach: argparse.ArgumentParser) -> None:
    """The study: its learning runs (the options of :data:`STUDY_DEFAULTS`) and how many sessions it has."""
    teach.add_argument("--domain", default="lds", help="domain (lds, lander, pizza, or package.module:Class)")
    teach.add_argument(
        "--agent",
        action="append",
        dest="agents",
        metavar="AGENT",
        help="agent of the study; repeat for several (participants get them in turn). Default inquire",
    )
    teach.add_argument("-N", "--trajectories", type=int, default=1000, help="N, trajectories sampled per query")
    teach.add_argument("-M", "--weights", type=int, default=100, help="M, weight samples in the belief")
    teach.add_argument("--queries", type=int, default=20, help="K, queries per participant")
    teach.add_argument("--tests", type=int, default=3, help="test states for the performance metric")
    teach.add_argument("--costs", default="paper", help="interaction costs: 'paper' or 'type=value,...'")
    teach.add_argument("--interactions", default=None, help="comma-separated interaction types (default: all)")
    teach.add_argument("--seed", type=int, default=0, help="root seed")
    teach.add_argument("--static-state", action="store_true", help="ask every query from one state")
    teach.add_argument("--domain-option", action="append", default=[], dest="domain_options", metavar="KEY=VALUE")
    teach.add_argument("--plugin", action="append", default=[], dest="plugins", metavar="MODULE")
    teach.add_argument(
        "--sessions",
        type=int,
        default=None,
        help="participant sessions the study should have: new ones are created up to this number "
        "(default 1), so running the command again adds none",
    )


def _server_options(teach: argparse.ArgumentParser) -> None:
    """Where the server listens."""
    teach.add_argument("--host", default="127.0.0.1", help="address to bind; anything but loopback exposes the study")
    teach.add_argument("--port", type=int, default=8765, help="TCP port to listen on (1-65535)")
    teach.add_argument(
        "--ahead",
        type=int,
        default=3,
        metavar="K",
        help="sample sets a session draws ahead in the background, from its start (default 3; the lander "
        "at N = 1000 takes seconds a set: a session's K sets drawn while the participant reads the consent "
        "and instructions means no wait later)",
    )
    teach.add_argument(
        "--background",
        choices=("processes", "threads"),
        default="processes",
        help="where sample sets and the lander's animations are computed: worker processes (default) "
        "or the server's own threads",
    )


def _text_options(teach: argparse.ArgumentParser) -> None:
    """What participants read (the options of :data:`TEXT_OPTIONS`) and the practice question."""
    teach.add_argument(
        "--consent",
        default=None,
        metavar="FILE",
        help="the consent text participants agree to before the first question (a text file; "
        "default: a short statement of what is recorded); --consent none shows no consent page",
    )
    teach.add_argument(
        "--instructions",
        default=None,
        metavar="FILE",
        help="the instructions shown with the consent (default: the task's goal and how to answer)",
    )
    teach.add_argument("--thanks", default=None, metavar="FILE", help="the text of the thank-you page")
    teach.add_argument("--completion-code", default=None, help="a code the thank-you page shows (crowd studies)")
    teach.add_argument(
        "--practice",
        default=None,
        metavar="KIND",
        help="the practice question before query 1, recorded apart and never learned from: 'auto' "
        "(a new study's default: a comparison when the agent asks them, else its first kind), "
        "an interaction type's name, or 'none'",
    )
    teach.add_argument(
        "--hide-belief", action="store_true", default=None, help="do not show participants what the robot believes"
    )


def _link_options(teach: argparse.ArgumentParser) -> None:
    """The address the participants' links are built on."""
    teach.add_argument(
        "--base-url",
        default=None,
        help="the public address of the links, e.g. behind a reverse "
        "proxy https://study.example.org/inquire (default http://HOST:PORT)",
    )


def _terminal_options(teach: argparse.ArgumentParser) -> None:
    """Teaching at the terminal instead of the browser."""
    teach.add_argument(
        "--terminal",
        action="store_true",
        help="answer at the terminal (questions with a finite choice set: comparisons, yes or no, ...)",
    )
    teach.add_argument("--out", default=None, help="--terminal: the run folder to write (default runs/teach-...)")


def _export_parser(actions: Any) -> None:
    """``teach export STUDY``."""
    export = actions.add_parser("export", help="write a study's records and AUC tables as a run folder")
    export.add_argument("study", metavar="STUDY")
    export.add_argument("--db", default=argparse.SUPPRESS, help=f"the study database (default {DEFAULT_DB})")
    export.add_argument("--out", default=argparse.SUPPRESS, help="folder to create (default runs/STUDY-TIMESTAMP)")
