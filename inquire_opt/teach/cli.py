"""``inquire-opt teach``: serve a study in the browser, export it, or teach at the terminal.

    inquire-opt teach --study pilot --domain pizza --queries 10 --sessions 3   # serve (127.0.0.1:8765)
    inquire-opt teach export pilot --out runs/pilot                              # records + AUC tables
    inquire-opt teach --terminal --domain lds -N 200 --queries 5                  # preference/binary at the prompt
    inquire-opt teach --config study.toml --host 0.0.0.0 --base-url https://study.example.org/inquire

One server per database (a lock, :mod:`inquire_opt.teach.serverlock`); it serves every study the
database holds (each its own researcher view).

This module runs the command (:func:`teach_command`: export, serve, or the terminal); its options
are :mod:`inquire_opt.teach.cli_parser` (:func:`add_parser`, imported here as before) and the study
it serves is set up by :mod:`inquire_opt.teach.study_setup`.
"""

from __future__ import annotations

import argparse
import ipaddress
import sys
import time
from dataclasses import replace
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING

from inquire_opt.errors import ConfigurationError
from inquire_opt.teach.cli_parser import DEFAULT_DB, add_parser

if TYPE_CHECKING:
    from inquire_opt.teach.config import StudySpec
    from inquire_opt.teach.study import Store

__all__ = ["add_parser", "teach_command"]


def teach_command(args: argparse.Namespace) -> int:
    """Run ``inquire-opt teach``: ``export`` a study, teach at the ``--terminal``, or serve."""
    if args.teach_command == "export":
        return _export(args)
    if args.terminal:
        return _terminal(args)
    return _serve(args)


def _export(args: argparse.Namespace) -> int:
    """``teach export STUDY``: the study's run folder, and its AUC table printed."""
    from inquire_opt.teach.export import export_study
    from inquire_opt.teach.study import Store

    store = Store(getattr(args, "db", DEFAULT_DB))
    out = getattr(args, "out", None) or str(Path("runs") / f"{args.study}-{datetime.now():%Y%m%d-%H%M%S}")
    folder, done, unfinished = export_study(store, args.study, out)
    print(
        f"study {args.study}: {done} finished session(s) exported to {folder}"
        + (f"; {unfinished} unfinished left out (their answers are in answers.csv)" if unfinished else "")
    )
    print((Path(folder) / "auc.md").read_text(encoding="utf-8"), end="")
    return 0


def _base_url(args: argparse.Namespace) -> str:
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


def _check_serving(args: argparse.Namespace) -> bool:
    """Refuse a port outside 1-65535 and sets ahead outside 1-100; True when the host is a loopback address."""
    if not 1 <= args.port <= 65535:
        raise ConfigurationError(f"--port must be a TCP port from 1 to 65535, got {args.port}")
    if not 1 <= args.ahead <= 100:
        raise ConfigurationError(f"--ahead must be a number of sample sets from 1 to 100, got {args.ahead}")
    try:
        return ipaddress.ip_address(args.host).is_loopback
    except ValueError:
        return args.host == "localhost"


def _serve(args: argparse.Namespace) -> int:
    """Set up the study in the database (one server per database: its lock first), print the
    links, and serve until stopped."""
    from inquire_opt.teach.serverlock import ServerLock
    from inquire_opt.teach.study import Store

    loopback = _check_serving(args)
    base = _base_url(args)
    spec = None
    if args.config:
        from inquire_opt.teach.study_setup import read_config

        spec = read_config(args)
    fresh = not Path(args.db).exists()
    store = Store(args.db)
    try:
        lock = ServerLock(args.db, base).acquire()  # one server per database, before anything is written
    except ConfigurationError:
        store.close()
        raise
    try:
        name = _set_up_study(args, spec, store, fresh)
        _print_links(store, args.db, base, name)
        if not loopback:
            print(
                f"warning: bound to {args.host}: anyone who can reach it and has a link can answer; serve it "
                "behind a reverse proxy with TLS (docs: serving a study)",
                file=sys.stderr,
            )
        sys.stdout.flush()
        import uvicorn

        from inquire_opt.teach.app import create_app

        app = create_app(store, base_url=base, ahead=args.ahead, background=args.background)
        uvicorn.run(app, host=args.host, port=args.port, log_level="warning")
    finally:
        lock.release()
    return 0


def _set_up_study(args: argparse.Namespace, spec: StudySpec | None, store: Store, fresh: bool) -> str | None:
    """The study of ``--config`` or of the options, in ``store`` (None: serve the studies it
    holds); a database this command created and could not fill is removed."""
    from inquire_opt.teach.study_setup import study_from_file, study_from_options

    try:
        return study_from_file(args, spec, store) if spec else study_from_options(args, store)
    except BaseException:
        if fresh:  # a database this command created and could not fill: leave nothing behind
            store.close()
            for suffix in ("", "-wal", "-shm", ".lock"):
                Path(args.db + suffix).unlink(missing_ok=True)
        raise


def _print_links(store: Store, db: str, base: str, started: str | None) -> None:
    """Every study's summary and researcher link; the participants' links of the study
    ``started`` (of every study when None)."""
    for study in store.study_names():
        config = store.study(study)
        sessions = store.sessions(study)
        print(
            f"study {study} in {db}: {config.domain}, K={config.n_queries}, N={config.n_trajectories}, "
            f"M={config.n_weights}, agents {', '.join(config.agents or ())}, {len(sessions)} session(s)"
        )
        print(f"researcher view: {base}/r/{store.researcher_token(study)}")
        if started is not None and study != started:
            continue  # the links of the study started now (the others: on their researcher view)
        for s in sessions:
            state = (
                "withdrawn" if s.withdrawn else "finished" if s.finished else f"{store.count_answers(s.token)} answered"
            )
            print(f"participant {s.run} ({s.agent}, {state}): {base}/s/{s.token}")


def _terminal(args: argparse.Namespace) -> int:
    """``--terminal``: one learning run answered at the prompt, written as a run folder."""
    from inquire_opt.learning.agents import agent_spec, agent_types
    from inquire_opt.reporting.curves import auc_table
    from inquire_opt.reporting.tables import write_auc_tables
    from inquire_opt.running.experiment import Unit, run_unit
    from inquire_opt.running.records import record_fields
    from inquire_opt.running.store import RunFolder
    from inquire_opt.teach.study_setup import study_config_of
    from inquire_opt.teach.terminal import TerminalTeacher, terminal_interactions

    config = study_config_of(args)
    if config.agents is None or len(config.agents) != 1:
        raise ConfigurationError("--terminal runs one agent (one --agent)")
    agent = config.agents[0]
    asked = agent_types(agent_spec(agent), config.make_domain(), config.interactions)
    if set(asked) - set(terminal_interactions(asked)):
        raise ConfigurationError(
            f"--terminal answers questions with a finite choice set; agent {agent!r} asks {', '.join(asked)}"
        )
    out = args.out or str(Path("runs") / f"teach-{config.domain}-{datetime.now():%Y%m%d-%H%M%S}")
    folder = RunFolder.create(out)
    settings = {**config.to_json(), "teacher": "terminal"}
    started = time.perf_counter()
    try:
        folder.write_config(settings, status="running")
        # ExperimentConfig.teacher takes a Teacher subclass too (core.teacher.make_teacher); its annotation says str
        person = replace(config, teacher=TerminalTeacher, teacher_options={"total": config.n_queries})  # type: ignore[arg-type]
        print(f"{config.domain}: {config.n_queries} queries; type the answer each question lists, or s to skip")
        records, timing = run_unit(person, Unit(agent, 0, 0))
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
