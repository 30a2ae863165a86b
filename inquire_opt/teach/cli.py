"""``inquire-opt teach``: serve a study in the browser, export it, or teach at the terminal.

    inquire-opt teach --study pilot --domain pizza --queries 10 --sessions 3   # serve (127.0.0.1:8765)
    inquire-opt teach export pilot --out runs/pilot                              # records + AUC tables
    inquire-opt teach --terminal --domain lds -N 200 --queries 5                  # preference/binary at the prompt
    inquire-opt teach --config study.toml --host 0.0.0.0 --base-url https://study.example.org/inquire

One server per database (a lock, :mod:`inquire_opt.teach.serverlock`); it serves every study the
database holds (each its own researcher view).
"""

from __future__ import annotations

import argparse
import ipaddress
import sys
import time
from dataclasses import replace
from datetime import datetime
from pathlib import Path

from inquire_opt._validate import parse_options
from inquire_opt.core.costs import parse_costs
from inquire_opt.errors import ConfigurationError
from inquire_opt.registry import import_plugins

__all__ = ["add_parser", "teach_command"]

DEFAULT_DB = "teach.sqlite"


def add_parser(sub) -> argparse.ArgumentParser:
    """The ``teach`` sub-command (its own ``export`` sub-command) on the ``inquire-opt`` parser."""
    teach = sub.add_parser(
        "teach",
        help="a person as the teacher: a browser study app (or --terminal)",
        description="Serve a study: every participant link runs one learning run (the agent of the study) with the "
        "person answering in the browser; answers are saved in SQLite and a session resumes where it stopped. "
        "'teach export STUDY' writes the records and AUC tables like 'run'.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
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
    teach.add_argument("--host", default="127.0.0.1", help="address to bind; anything but loopback exposes the study")
    teach.add_argument("--port", type=int, default=8765, help="TCP port to listen on (1-65535)")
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
    teach.add_argument(
        "--base-url",
        default=None,
        help="the public address of the links, e.g. behind a reverse "
        "proxy https://study.example.org/inquire (default http://HOST:PORT)",
    )
    teach.add_argument(
        "--terminal",
        action="store_true",
        help="answer at the terminal (questions with a finite choice set: comparisons, yes or no, ...)",
    )
    teach.add_argument("--out", default=None, help="--terminal: the run folder to write (default runs/teach-...)")
    tsub = teach.add_subparsers(dest="teach_command", metavar="ACTION")
    export = tsub.add_parser("export", help="write a study's records and AUC tables as a run folder")
    export.add_argument("study", metavar="STUDY")
    export.add_argument("--db", default=argparse.SUPPRESS, help=f"the study database (default {DEFAULT_DB})")
    export.add_argument("--out", default=argparse.SUPPRESS, help="folder to create (default runs/STUDY-TIMESTAMP)")
    return teach


def _config(args):
    from inquire_opt.core.domain import make_domain
    from inquire_opt.core.interactions import get_interaction
    from inquire_opt.teach.study import study_config

    import_plugins(args.plugins)
    interactions = None
    if args.interactions:
        interactions = tuple(s.strip() for s in args.interactions.split(",") if s.strip())
        for name in interactions:
            get_interaction(name)
    if args.terminal:
        from inquire_opt.teach.terminal import terminal_interactions

        offered = interactions or make_domain(args.domain, **parse_options(args.domain_options, "domain")).interactions
        interactions = terminal_interactions(offered)
        if not interactions:
            raise ConfigurationError(
                f"--terminal answers questions with a finite choice set; none of "
                f"{', '.join(offered)} has one (a trajectory is made in the study app)"
            )
    return study_config(
        args.domain,
        agents=tuple(args.agents or ("inquire",)),
        n_trajectories=args.trajectories,
        n_weights=args.weights,
        n_queries=args.queries,
        n_test_states=args.tests,
        costs=parse_costs(args.costs),
        seed=args.seed,
        static_state=args.static_state,
        interactions=interactions,
        domain_options=parse_options(args.domain_options, "domain"),
        plugins=tuple(args.plugins),
    )


#: the study options and their defaults: a study that exists is served as it was made
#: when none of them is given
_CONFIG_DEFAULTS = {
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


def teach_command(args: argparse.Namespace) -> int:
    from inquire_opt.teach.study import Store

    if args.teach_command == "export":
        from inquire_opt.teach.export import export_study

        store = Store(getattr(args, "db", DEFAULT_DB))
        out = getattr(args, "out", None) or str(Path("runs") / f"{args.study}-{datetime.now():%Y%m%d-%H%M%S}")
        folder, done, unfinished = export_study(store, args.study, out)
        print(
            f"study {args.study}: {done} finished session(s) exported to {folder}"
            + (f"; {unfinished} unfinished left out (their answers are in answers.csv)" if unfinished else "")
        )
        print((Path(folder) / "auc.md").read_text(encoding="utf-8"), end="")
        return 0
    if args.terminal:
        return _terminal(args)
    return _serve(args, Store)


def _read_text(option: str, path: str) -> str:
    try:
        return Path(path).read_text(encoding="utf-8").strip()
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigurationError(f"{option}: cannot read {path!r} as UTF-8 text ({exc})") from None


def _texts(args, known: dict) -> dict:
    """The study's participant texts: those given now over those it had (a new study: the default
    consent)."""
    from inquire_opt.teach.texts import DEFAULT_CONSENT

    texts = dict(known) if known else {"consent": DEFAULT_CONSENT, "practice": "auto"}
    if args.consent is not None:
        texts["consent"] = "" if args.consent.lower() == "none" else _read_text("--consent", args.consent)
    for key, option in (("instructions", "--instructions"), ("thanks", "--thanks")):
        if getattr(args, key) is not None:
            texts[key] = _read_text(option, getattr(args, key))
    if args.completion_code is not None:
        texts["completion_code"] = args.completion_code
    if args.practice is not None:
        if args.practice not in ("auto", "none"):
            from inquire_opt.core.interactions import get_interaction

            get_interaction(args.practice)  # an unknown type is an error naming the known ones
        texts["practice"] = args.practice
    if args.hide_belief:
        texts["hide_belief"] = True
    return texts


def _base_url(args) -> str:
    """The public address of the links: ``--base-url`` (behind a reverse proxy), else host and port;
    links are never built from a request's Host header."""
    if args.base_url:
        url = args.base_url.rstrip("/")
        if not url.startswith(("http://", "https://")) or " " in url:
            raise ConfigurationError(
                f"--base-url must be an http(s) URL such as https://study.example.org/inquire, got {args.base_url!r}"
            )
        return url
    host = f"[{args.host}]" if ":" in args.host else args.host
    return f"http://{host}:{args.port}"


def _check_serving(args) -> bool:
    """Refuse a port outside 1-65535; True when the host is a loopback address."""
    if not 1 <= args.port <= 65535:
        raise ConfigurationError(f"--port must be a TCP port from 1 to 65535, got {args.port}")
    try:
        return ipaddress.ip_address(args.host).is_loopback
    except ValueError:
        return args.host == "localhost"


#: the text options of the command line (a study file gives its own in [texts])
_TEXT_OPTIONS = ("consent", "instructions", "thanks", "completion_code", "hide_belief")


def _read_config(args):
    """The study of ``--config``, read and checked before the database is touched; study options
    beside it are refused."""
    from inquire_opt.teach.config import read_study_file

    given = [k for k, v in _CONFIG_DEFAULTS.items() if getattr(args, k) != v]
    given += [k for k in _TEXT_OPTIONS if getattr(args, k) is not None]
    given += ["sessions"] if args.sessions is not None else []
    if args.study:
        given.insert(0, "study")
    if given:
        raise ConfigurationError(
            f"--config gives the study; drop --{given[0].replace('_', '-')} (or put it in {args.config})"
        )
    return read_study_file(args.config)


def _study_from_file(args, spec, store) -> str:
    """Create (or find, unchanged) the study of ``spec``; refuses a file that changed an existing
    study, naming what changed."""
    from inquire_opt.teach.study import config_changes

    design = {"assignment": spec.assignment, "file": Path(args.config).name}
    exists = spec.name in store.study_names()
    store.create_study(spec.name, spec.config)  # refuses another configuration, naming what changed
    if exists:
        before = {"assignment": store.design(spec.name).get("assignment", "rotate"), "texts": store.texts(spec.name)}
        changed = config_changes(before, {"assignment": spec.assignment, "texts": spec.texts})
        if changed:
            raise ConfigurationError(
                f"study {spec.name!r} exists in {args.db} with other settings ({changed}); "
                "restore the file or give the study another name"
            )
    else:
        store.set_design(spec.name, design)
        store.set_texts(spec.name, spec.texts)
    for _ in range(max(0, spec.sessions - len(store.sessions(spec.name)))):
        store.create_session(spec.name)
    return spec.name


def _study_from_options(args, store) -> str | None:
    """The study the options name (created if new, as it was made when it exists and no study
    option is given); None: serve the database's studies as they are."""
    given = [k for k, v in _CONFIG_DEFAULTS.items() if getattr(args, k) != v]
    names = store.study_names()
    if not args.study and not given and names:
        if args.sessions is None and all(getattr(args, k) is None for k in _TEXT_OPTIONS):
            return None  # serve what the database holds
        if len(names) > 1:
            raise ConfigurationError(
                f"{args.db} holds several studies ({', '.join(names)}); name the one to change with --study"
            )
        args.study = names[0]
    if args.study and args.study in names and not given:
        name, config = args.study, store.study(args.study)  # serve it as it was made
    else:
        config = _config(args)
        name = args.study or config.domain.replace(":", "-").replace("/", "-")
    store.create_study(name, config)
    store.set_texts(name, _texts(args, store.texts(name)))
    if args.sessions is not None and args.sessions < 0:
        raise ConfigurationError(f"--sessions must be >= 0, got {args.sessions}")
    wanted = 1 if args.sessions is None else args.sessions  # the start command is idempotent: N sessions in all
    for _ in range(max(0, wanted - len(store.sessions(name)))):
        store.create_session(name)
    return name


def _serve(args, Store) -> int:
    from inquire_opt.teach.serverlock import ServerLock

    loopback = _check_serving(args)
    base = _base_url(args)
    spec = _read_config(args) if args.config else None
    fresh = not Path(args.db).exists()
    store = Store(args.db)
    try:
        lock = ServerLock(args.db, base).acquire()  # one server per database, before anything is written
    except ConfigurationError:
        store.close()
        raise
    try:
        try:
            name = _study_from_file(args, spec, store) if spec else _study_from_options(args, store)
        except BaseException:
            if fresh:  # a database this command created and could not fill: leave nothing behind
                store.close()
                for suffix in ("", "-wal", "-shm", ".lock"):
                    Path(args.db + suffix).unlink(missing_ok=True)
            raise
        for study in store.study_names():
            config = store.study(study)
            sessions = store.sessions(study)
            print(
                f"study {study} in {args.db}: {config.domain}, K={config.n_queries}, N={config.n_trajectories}, "
                f"M={config.n_weights}, agents {', '.join(config.agents)}, {len(sessions)} session(s)"
            )
            print(f"researcher view: {base}/r/{store.researcher_token(study)}")
            if name is not None and study != name:
                continue  # the links of the study started now (the others: on their researcher view)
            for s in sessions:
                state = (
                    "withdrawn"
                    if s.withdrawn
                    else "finished"
                    if s.finished
                    else f"{store.count_answers(s.token)} answered"
                )
                print(f"participant {s.run} ({s.agent}, {state}): {base}/s/{s.token}")
        if not loopback:
            print(
                f"warning: bound to {args.host}: anyone who can reach it and has a link can answer; serve it "
                "behind a reverse proxy with TLS (docs: serving a study)",
                file=sys.stderr,
            )
        sys.stdout.flush()
        import uvicorn

        from inquire_opt.teach.app import create_app

        uvicorn.run(create_app(store, base_url=base), host=args.host, port=args.port, log_level="warning")
    finally:
        lock.release()
    return 0


def _terminal(args) -> int:
    from inquire_opt.learning.agents import agent_spec, agent_types
    from inquire_opt.reporting.curves import auc_table
    from inquire_opt.reporting.tables import write_auc_tables
    from inquire_opt.running.experiment import Unit, run_unit
    from inquire_opt.running.records import record_fields
    from inquire_opt.running.store import RunFolder
    from inquire_opt.teach.terminal import TerminalTeacher, terminal_interactions

    config = _config(args)
    if len(config.agents) != 1:
        raise ConfigurationError("--terminal runs one agent (one --agent)")
    asked = agent_types(agent_spec(config.agents[0]), config.make_domain(), config.interactions)
    if set(asked) - set(terminal_interactions(asked)):
        raise ConfigurationError(
            f"--terminal answers questions with a finite choice set; agent {config.agents[0]!r} asks {', '.join(asked)}"
        )
    out = args.out or str(Path("runs") / f"teach-{config.domain}-{datetime.now():%Y%m%d-%H%M%S}")
    folder = RunFolder.create(out)
    settings = {**config.to_json(), "teacher": "terminal"}
    started = time.perf_counter()
    try:
        folder.write_config(settings, status="running")
        person = replace(config, teacher=TerminalTeacher, teacher_options={"total": config.n_queries})
        print(f"{config.domain}: {config.n_queries} queries; type the answer each question lists, or s to skip")
        records, timing = run_unit(person, Unit(config.agents[0], 0, 0))
        folder.write_records(records, record_fields(records, condition=False))  # the answer columns too
        folder.write_units([timing])
        md = write_auc_tables(folder.path, auc_table(records), config.domain, config.static_state)
        folder.write_config({**settings, "wall_seconds": time.perf_counter() - started}, status="finished")
    except KeyboardInterrupt:
        folder.write_config(settings, status="interrupted")
        print(f"\ninterrupted: nothing recorded in {folder.path}", file=sys.stderr)
        return 130
    finally:
        folder.close()
    print(md, end="")
    print(f"results: {folder.path}")
    return 0
