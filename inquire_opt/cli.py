"""The ``inquire-opt`` command.

- ``inquire-opt run`` runs Algorithm 3 for a set of agents on one domain
  condition, shows progress, writes a run folder (see :mod:`inquire_opt.running.store`)
  and prints the AUC table beside the paper's values.
- ``inquire-opt reproduce [--fast]`` runs the paper's whole evaluation as a
  campaign (:mod:`inquire_opt.running.campaign`): every domain condition and agent,
  in parallel, resumable with ``--resume``; it writes the AUC tables and the
  figures (:mod:`inquire_opt.reporting.report`).
- ``inquire-opt report FOLDER`` redraws the tables and figures from saved records.

Every option is checked before anything is written: a bad value exits with
status 2 and no output; Ctrl-C exits with 130, the finished work saved.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from datetime import datetime
from pathlib import Path
from typing import Sequence

from inquire_opt.learning.agents import agent_names
from inquire_opt.learning.beliefs import BELIEFS
from inquire_opt.core.costs import PAPER_COSTS, parse_costs
from inquire_opt.core.domain import DOMAINS
from inquire_opt.errors import ConfigurationError, InquireError
from inquire_opt.registry import import_plugins
from inquire_opt.reporting.curves import auc_table
from inquire_opt.reporting.tables import write_auc_tables
from inquire_opt.running.config import ExperimentConfig
from inquire_opt.running.experiment import RECORD_FIELDS, iter_units, prepare_run, run_unit
from inquire_opt.core.interactions import INTERACTIONS, get_interaction
from inquire_opt.running.progress import Progress
from inquire_opt.running.store import RunFolder
from inquire_opt.learning.solvers import SOLVERS

__all__ = ["main", "build_parser"]


def _paper_costs_text() -> str:
    return ", ".join(f"{k} {v:g}" for k, v in PAPER_COSTS.items())


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="inquire-opt",
        description="INQUIRE: active reward learning that chooses the kind of question and the question "
        "by expected information gain (Fitzgerald et al., CoRL 2022).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    run = sub.add_parser(
        "run",
        help="run learning experiments (Algorithm 3) and print the AUC table",
        description="Run Algorithm 3: for every task, agent and run, ask K queries of an oracle teacher, "
        "refit the weights after each, and record distance, performance and cost. Defaults are the "
        "paper's configuration (N=1000, M=100, K=20, 10 runs, 1 task, 10 test states, beta=20).",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    run.add_argument("--domain", default="parameter-estimation", help=f"domain: {', '.join(DOMAINS.names())}")
    run.add_argument(
        "--agent",
        action="append",
        dest="agents",
        metavar="AGENT",
        help=f"agent to run; repeat for several. Known: {', '.join(agent_names())}. "
        "Default: inquire and every single-type agent the domain supports",
    )
    run.add_argument("-N", "--trajectories", type=int, default=1000, help="N, trajectories sampled per query (>= 2)")
    run.add_argument("-M", "--weights", type=int, default=100, help="M, weight samples in the belief (>= 1)")
    run.add_argument("--queries", type=int, default=20, help="K, queries per run")
    run.add_argument("--runs", type=int, default=10, help="runs per task and agent")
    run.add_argument("--tasks", type=int, default=1, help="tasks (ground-truth weights)")
    run.add_argument("--tests", type=int, default=10, help="test states per task for the performance metric")
    run.add_argument("--beta", type=float, default=20.0, help="rationality beta of the learner's response model")
    run.add_argument(
        "--costs",
        default="paper",
        help=f"interaction costs, each > 1: 'paper' ({_paper_costs_text()}) or 'type=value,...' "
        f"(types: {', '.join(INTERACTIONS.names())}; unnamed types keep the paper's cost). Used by the "
        "cost metric and by the inquire-weighted agent",
    )
    run.add_argument(
        "--solver",
        default="gradient-ascent",
        help=f"weight solver for the estimate w_hat: {', '.join(SOLVERS.names())}",
    )
    run.add_argument(
        "--belief",
        default="restarts",
        help=f"belief sampler for the weight samples: {', '.join(BELIEFS.names())} (restarts: the paper's "
        "early-stopped gradient ascent from M random starts; metropolis: random-walk Metropolis on the sphere)",
    )
    run.add_argument(
        "--acquisition",
        default="information-gain",
        help="how queries are scored: information-gain (Eq. 9), volume-removal (expected volume removed, as in "
        "DemPref) or random; DemPref always uses volume-removal",
    )
    run.add_argument(
        "--performance",
        default="optimise",
        choices=("optimise", "samples"),
        help="performance metric: optimise (the domain's optimiser under w_hat, scaled by the optimised best and "
        "worst under w*) or samples (the reference's: the best of a fixed set of N samples per test state)",
    )
    run.add_argument(
        "--teacher",
        default="oracle",
        help="who answers: oracle (Appendix B.2), or a plugin teacher as package.module:Class",
    )
    run.add_argument(
        "--interactions",
        default=None,
        help="comma-separated interaction types of the INQUIRE agents (default: every type the domain offers); "
        "a plugin type as package.module:Class",
    )
    for what in ("domain", "teacher", "solver", "belief"):
        run.add_argument(
            f"--{what}-option",
            action="append",
            default=[],
            metavar="KEY=VALUE",
            dest=f"{what}_options",
            help=f"an option of the {what} (VALUE read as JSON, else as text); repeat for several",
        )
    _plugin_argument(run)
    run.add_argument("--seed", type=int, default=0, help="root seed; every draw derives from it")
    run.add_argument("--static-state", action="store_true", help="ask every query from one state (domains with a state)")
    run.add_argument("--out", default=None, help="run folder to create (default: runs/DOMAIN-TIMESTAMP); must not hold files")
    run.add_argument("--quiet", action="store_true", help="no progress bar")

    rep = sub.add_parser(
        "reproduce",
        help="run the paper's whole evaluation (Figs. 1-4) as a parallel, resumable campaign",
        description="Run the paper's evaluation: parameter estimation, the linear system, Lunar Lander and pizza "
        "(static and changing state), INQUIRE unweighted and cost-weighted, DemPref and the single-type agents, "
        "at the paper's configuration (N=1000, M=100, K=20, 10 runs, 10 test states). Writes the AUC tables beside "
        "the paper's and the figures. --fast runs the same shape in minutes.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    rep.add_argument("--fast", action="store_true", help="a minutes-long preset of the same shape (N=40, M=20, K=6, 2 runs)")
    rep.add_argument("--out", default=None, help="campaign folder (default: runs/reproduce[-fast]-TIMESTAMP)")
    rep.add_argument("--resume", metavar="FOLDER", default=None,
                     help="resume the campaign in FOLDER: run only its missing units (its own settings are used)")
    rep.add_argument("--workers", type=int, default=None, help="worker processes (default: every core)")
    rep.add_argument("--backend", default="local", choices=("local", "ray", "serial"),
                     help="local: joblib worker processes; ray: joblib's Ray backend (RAY_ADDRESS for a cluster); "
                     "serial: this process")
    rep.add_argument("--conditions", default=None,
                     help="comma-separated subset of the conditions (e.g. lds_static,lander_changing)")
    rep.add_argument("--agents", default=None, help="comma-separated subset of the agents")
    rep.add_argument("--runs", type=int, default=None, help="runs per condition and agent (default: the preset's)")
    rep.add_argument("--seed", type=int, default=None, help="root seed (default 0)")
    rep.add_argument("--quiet", action="store_true", help="no progress display")
    rep.add_argument("--optimal-demonstrations", action="store_true",
                     help="the oracle demonstrates the domain optimiser's trajectory (not the paper's best of its own "
                     "sample set), and every agent compares a demonstration also with its own neighbourhood")
    _plugin_argument(rep)

    show = sub.add_parser(
        "report",
        help="redraw the AUC tables and figures of a run or campaign folder from its saved records",
        description="Read the records of FOLDER (a reproduce campaign, finished or not, or a run folder) and "
        "write auc.csv, auc.md, records.csv and figures/ into it (or into --out).",
    )
    show.add_argument("folder", metavar="FOLDER")
    show.add_argument("--out", default=None, help="write the report here instead of into FOLDER")
    return parser


def _plugin_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--plugin",
        action="append",
        default=[],
        dest="plugins",
        metavar="MODULE",
        help="import MODULE first (its import registers domains, interaction types, agents, solvers, beliefs, "
        "acquisitions or teachers by name); repeat for several. Any name option also takes package.module:Name",
    )


def _options(pairs: Sequence[str], what: str) -> dict:
    """``["key=value", ...]`` -> ``{key: value}``, each value read as JSON when it parses, else as text."""
    out: dict = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key.strip():
            raise ConfigurationError(f"--{what}-option takes KEY=VALUE, got {pair!r}")
        try:
            out[key.strip()] = json.loads(value)
        except ValueError:
            out[key.strip()] = value
    return out


def _config(args: argparse.Namespace) -> ExperimentConfig:
    import_plugins(args.plugins)  # before any name is looked up
    interactions = None
    if args.interactions:
        interactions = tuple(s.strip() for s in args.interactions.split(",") if s.strip())
        for name in interactions:
            get_interaction(name)  # a plugin type registers its name, so --costs can price it
    return ExperimentConfig(
        domain=args.domain,
        agents=tuple(args.agents) if args.agents else None,
        n_trajectories=args.trajectories,
        n_weights=args.weights,
        n_queries=args.queries,
        runs=args.runs,
        tasks=args.tasks,
        n_test_states=args.tests,
        beta=args.beta,
        costs=parse_costs(args.costs),
        seed=args.seed,
        static_state=args.static_state,
        solver=args.solver,
        belief=args.belief,
        acquisition=args.acquisition,
        performance=args.performance,
        teacher=args.teacher,
        teacher_options=_options(args.teacher_options, "teacher"),
        domain_options=_options(args.domain_options, "domain"),
        solver_options=_options(args.solver_options, "solver"),
        belief_options=_options(args.belief_options, "belief"),
        interactions=interactions,
        plugins=tuple(args.plugins),
    ).resolve()


def _run(args: argparse.Namespace) -> int:
    config = _config(args)  # every check happens here, before anything is written
    out = args.out or str(Path("runs") / f"{config.domain}-{datetime.now():%Y%m%d-%H%M%S}")
    folder = RunFolder.create(out)
    settings = config.to_json()
    folder.write_config(settings, status="running")
    units = list(iter_units(config))
    progress = Progress(len(units) * config.n_queries, label="queries", enabled=not args.quiet)
    domain = config.make_domain()
    belief_sampler = config.make_belief_sampler()
    cache: dict = {}
    run_samples: dict = {}
    records: list[dict] = []
    timings: list[dict] = []
    started = time.perf_counter()
    try:
        for unit in units:
            progress.status = f"{unit.agent} task {unit.task} run {unit.run}"
            if (unit.task, unit.run) not in run_samples:  # units come run by run: keep one run's sample sets
                run_samples = {(unit.task, unit.run): prepare_run(config, unit.task, unit.run, domain)}
            unit_records, timing = run_unit(
                config, unit, domain=domain, task_cache=cache, run_samples=run_samples[(unit.task, unit.run)],
                belief_sampler=belief_sampler, on_query=progress.advance,
            )
            records += unit_records
            timings.append(timing)
            folder.write_records(records, RECORD_FIELDS)
            folder.write_units(timings)
    except KeyboardInterrupt:
        folder.write_config({**settings, "finished_units": len(timings)}, status="interrupted")
        print(f"\ninterrupted: {len(timings)} of {len(units)} runs finished and saved in {folder.path}", file=sys.stderr)
        return 130
    wall = time.perf_counter() - started
    table = auc_table(records)
    md = write_auc_tables(folder.path, table, config.domain, config.static_state)
    folder.write_config({**settings, "wall_seconds": wall}, status="finished")
    condition = " (static state)" if config.static_state else ""
    print(f"AUC on {config.domain}{condition}: {config.tasks} task(s) x {config.runs} run(s), K={config.n_queries}, "
          f"N={config.n_trajectories}, M={config.n_weights}; wall time {wall:.1f} s")
    print(md, end="")
    if config.n_queries != 20:
        print(f"note: the paper's AUCs sum K + 1 = 21 points; these sum {config.n_queries + 1}, so they compare only in shape.")
    print(f"results: {folder.path}")
    return 0


def _campaign_config(args: argparse.Namespace):
    from inquire_opt.running.config import Condition
    from inquire_opt.running.presets import fast_campaign, paper_campaign, with_optimal_demonstrations

    import_plugins(args.plugins)
    overrides = {}
    if args.plugins:
        overrides["plugins"] = tuple(args.plugins)
    if args.runs is not None:
        overrides["runs"] = args.runs
    if args.seed is not None:
        overrides["seed"] = args.seed
    config = (fast_campaign if args.fast else paper_campaign)(**overrides)
    if args.optimal_demonstrations:
        config = with_optimal_demonstrations(config)
    if args.conditions:
        wanted = [Condition.parse(c) for c in args.conditions.split(",") if c.strip()]
        known = {c.name: c for c in config.conditions}
        unknown = [c.name for c in wanted if c.name not in known]
        if unknown:
            raise ConfigurationError(f"unknown conditions {unknown}; known: {', '.join(known)}")
        config = replace(config, conditions=tuple(known[c.name] for c in wanted))
    if args.agents:
        config = replace(config, agents=tuple(a.strip() for a in args.agents.split(",") if a.strip()))
    return config


def _reproduce(args: argparse.Namespace) -> int:
    import os

    from inquire_opt.running.campaign import run_campaign
    from inquire_opt.running.store import CampaignFolder
    from inquire_opt.reporting.report import write_report

    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    if workers < 1:
        raise ConfigurationError(f"--workers must be >= 1, got {workers}")
    if args.resume:
        if (args.out or args.fast or args.conditions or args.agents or args.runs is not None or args.seed is not None
                or args.optimal_demonstrations):
            raise ConfigurationError("--resume takes the campaign's own settings: give only --workers/--backend/--quiet")
        out = args.resume
        config = CampaignFolder(out).config()
    else:
        config = _campaign_config(args)
        stamp = f"{datetime.now():%Y%m%d-%H%M%S}"
        out = args.out or str(Path("runs") / f"reproduce{'-fast' if args.fast else ''}-{stamp}")
    experiments = config.experiments()  # every check before anything is written
    k = next(iter(experiments.values())).n_queries
    n_units = sum(len(c.agents) * c.runs * c.tasks for c in experiments.values())
    if not args.quiet:
        print(f"{config.name}: {len(experiments)} conditions, {n_units} learning runs, {workers} worker(s) "
              f"({args.backend}); folder {out}", file=sys.stderr)
    progress: dict = {}

    def on_progress(done: int, total: int, what: str) -> None:
        if args.quiet:
            return
        bar = progress.get("bar")
        if bar is None:
            bar = progress["bar"] = Progress(total, label="steps", interval=60.0)
        bar.advance(status=what)

    def finish(folder, records, timings) -> None:
        write_report(folder.path, records, timings, n_queries=k)

    try:
        result = run_campaign(config, out, resume=bool(args.resume), workers=workers, backend=args.backend,
                              on_progress=on_progress, finish=finish)
    except KeyboardInterrupt:
        print(f"\ninterrupted: finished units are saved; continue with: inquire-opt reproduce --resume {out}",
              file=sys.stderr)
        return 130
    except InquireError:
        raise
    except Exception as exc:  # a dead worker, a lost Ray node: finished units are saved
        print(f"inquire-opt: the campaign stopped ({type(exc).__name__}: {exc}); finished units are saved; "
              f"continue with: inquire-opt reproduce --resume {out}", file=sys.stderr)
        return 1
    md = (Path(result.folder) / "auc.md").read_text(encoding="utf-8")
    print(f"{config.name}: {result.ran_units} learning runs in {result.wall_seconds:.1f} s wall time "
          f"({workers} worker(s), {args.backend})")
    print(md, end="")
    print(f"results and figures: {result.folder}")
    return 0


def _report(args: argparse.Namespace) -> int:
    from inquire_opt.reporting.report import load_records, write_report

    records, timings, k = load_records(args.folder)
    out = args.out or args.folder
    report = write_report(out, records, timings, n_queries=k)
    print(report["markdown"], end="")
    print(f"figures: {', '.join(str(p) for p in report['figures'])}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        if args.command == "run":
            return _run(args)
        if args.command == "reproduce":
            return _reproduce(args)
        if args.command == "report":
            return _report(args)
    except InquireError as exc:
        print(f"inquire-opt: error: {exc}", file=sys.stderr)
        return 2
    parser.error(f"unknown command {args.command!r}")  # pragma: no cover
    return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
