"""The ``inquire-opt`` command.

``inquire-opt run`` runs Algorithm 3 for a set of agents on one domain
condition, shows progress, writes a run folder (see :mod:`inquire_opt.results`)
and prints the AUC table beside the paper's values.  Every option is checked
before anything is written: a bad value exits with status 2 and no output.
"""

from __future__ import annotations

import argparse
import sys
import time
from datetime import datetime
from pathlib import Path
from typing import Sequence

from .agents import agent_names
from .belief import BELIEFS
from .costs import PAPER_COSTS, parse_costs
from .domain import DOMAINS
from .errors import InquireError
from .evaluation import auc_table
from .experiment import RECORD_FIELDS, ExperimentConfig, iter_units, run_unit
from .interactions import INTERACTIONS
from .progress import Progress
from .results import RunFolder
from .solver import SOLVERS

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
    run.add_argument("--seed", type=int, default=0, help="root seed; every draw derives from it")
    run.add_argument("--static-state", action="store_true", help="ask every query from one state (domains with a state)")
    run.add_argument("--out", default=None, help="run folder to create (default: runs/DOMAIN-TIMESTAMP); must not hold files")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    return parser


def _config(args: argparse.Namespace) -> ExperimentConfig:
    return ExperimentConfig(
        domain=args.domain,
        agents=tuple(args.agents) if args.agents else None,
        n_samples=args.trajectories,
        n_weights=args.weights,
        n_queries=args.queries,
        runs=args.runs,
        tasks=args.tasks,
        tests=args.tests,
        beta=args.beta,
        costs=parse_costs(args.costs),
        seed=args.seed,
        static_state=args.static_state,
        solver=args.solver,
        sampler=args.belief,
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
    sampler = config.make_sampler()
    cache: dict = {}
    records: list[dict] = []
    timings: list[dict] = []
    started = time.perf_counter()
    try:
        for unit in units:
            progress.status = f"{unit.agent} task {unit.task} run {unit.run}"
            unit_records, timing = run_unit(
                config, unit, domain=domain, task_cache=cache, sampler=sampler, on_query=progress.advance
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
    md = folder.write_auc(table, config.domain, config.static_state)
    folder.write_config({**settings, "wall_seconds": wall}, status="finished")
    condition = " (static state)" if config.static_state else ""
    print(f"AUC on {config.domain}{condition}: {config.tasks} task(s) x {config.runs} run(s), K={config.n_queries}, "
          f"N={config.n_samples}, M={config.n_weights}; wall time {wall:.1f} s")
    print(md, end="")
    if config.n_queries != 20:
        print(f"note: the paper's AUCs sum K + 1 = 21 points; these sum {config.n_queries + 1}, so they compare only in shape.")
    print(f"results: {folder.path}")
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
    except InquireError as exc:
        print(f"inquire-opt: error: {exc}", file=sys.stderr)
        return 2
    parser.error(f"unknown command {args.command!r}")  # pragma: no cover
    return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
