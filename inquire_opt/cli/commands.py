"""The ``run`` and ``report`` commands: each checks every option before it writes anything
(``reproduce``: :mod:`inquire_opt.cli.reproduce_command`; ``robustness``: :mod:`inquire_opt.cli.robustness_command`)."""

from __future__ import annotations

import argparse
import sys
import time

from inquire_opt._validate import non_empty_path, parse_options, read_bounded
from inquire_opt.core.costs import parse_costs
from inquire_opt.core.interactions import get_interaction
from inquire_opt.errors import ConfigurationError
from inquire_opt.paper import condition_name
from inquire_opt.registry import import_plugins
from inquire_opt.reporting.curves import auc_table
from inquire_opt.reporting.tables import auc_scales, write_auc_tables
from inquire_opt.running.config import ExperimentConfig
from inquire_opt.running.executors import interrupts_ignored
from inquire_opt.running.experiment import TaskData, iter_units, prepare_run, run_unit
from inquire_opt.running.guard import guard_domain
from inquire_opt.running.progress import Progress
from inquire_opt.running.records import record_fields
from inquire_opt.running.run_folder import default_folder
from inquire_opt.running.store import RunFolder

__all__ = ["run_command", "report_command", "folder_option"]


def _costs_text(text: str) -> str:
    """``--costs`` as given, or a :class:`ConfigurationError` for a type named twice (``a=3,a=4``) or
    an ``@FILE`` that is not a small regular JSON file without repeated keys."""
    text = str(text).strip()
    if text.startswith("@"):
        import json

        body = read_bounded(text[1:], f"--costs {text}")
        try:
            json.loads(body, object_pairs_hook=_no_repeats(f"--costs {text}"))
        except ValueError as exc:
            if isinstance(exc, ConfigurationError):
                raise
        return text  # parse_costs reads it (and says what is wrong with other JSON)
    names = [p.partition("=")[0].strip() for p in text.split(",") if p.strip()]
    twice = sorted({n for n in names if names.count(n) > 1})
    if "=" in text and twice:
        raise ConfigurationError(
            f"--costs names {', '.join(twice)} more than once ({text!r}); give each type's cost once"
        )
    return text


def _no_repeats(what: str):
    def pairs(items):
        keys = [k for k, _ in items]
        twice = sorted({k for k in keys if keys.count(k) > 1})
        if twice:
            raise ConfigurationError(f"{what}: the key(s) {', '.join(map(repr, twice))} are given twice")
        return dict(items)

    return pairs


def folder_option(args: argparse.Namespace, option: str = "out") -> str | None:
    """``--out`` (or ``--resume``) as given, or a :class:`ConfigurationError` when it is blank."""
    value = getattr(args, option, None)
    return None if value is None else non_empty_path(f"--{option}", value)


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
        costs=parse_costs(_costs_text(args.costs)),
        seed=args.seed,
        static_state=args.static_state,
        solver=args.solver,
        belief=args.belief,
        acquisition=args.acquisition,
        performance=args.performance,
        estimate=args.estimate,
        teacher=args.teacher,
        teacher_options=parse_options(args.teacher_options, "teacher"),
        domain_options=parse_options(args.domain_options, "domain"),
        solver_options=parse_options(args.solver_options, "solver"),
        belief_options=parse_options(args.belief_options, "belief"),
        interactions=interactions,
        plugins=tuple(args.plugins),
        asking={
            "stop": list(args.stop),
            "batch": args.batch,
            "batch_method": args.batch_method,
            "batch_scenarios": args.batch_scenarios,
        },
        agent_options=_answer_options(args),
    ).resolve()


def _answer_options(args: argparse.Namespace) -> dict:
    """``--answer-prior`` / ``--answer-strength`` as the agent options of the answer-model agents."""
    given = {
        k: v
        for k, v in (("answer_prior", args.answer_prior), ("answer_strength", args.answer_strength))
        if v is not None
    }
    if not given:
        return {}
    from inquire_opt.learning.agents import agent_spec
    from inquire_opt.learning.answers import AnswerAwareAgent, AnswerModel

    AnswerModel((), **{k.replace("answer_", ""): v for k, v in given.items()})  # a bad value fails here
    agents = [a for a in args.agents or () if agent_spec(a).factory is AnswerAwareAgent]
    if not agents:
        raise ConfigurationError(
            "--answer-prior and --answer-strength apply to the answer-model agents "
            "(--agent inquire-answers or inquire-weighted-answers); none is asked for"
        )
    return {a: dict(given) for a in agents}


def _preflight(config: ExperimentConfig, *, trusted: bool):
    """The domain and belief sampler of ``config``, and its teacher looked up: every part that can
    be refused is built before a file is written."""
    from inquire_opt.core.teacher import TEACHERS

    domain, belief_sampler = (
        guard_domain(config.make_domain(), config.domain),
        config.make_belief_sampler(trusted=trusted),
    )
    if isinstance(config.teacher, str):
        TEACHERS.get(config.teacher)  # an unknown teacher: an error with close matches
    return domain, belief_sampler


def run_command(args: argparse.Namespace) -> int:
    config, folder, (records, timings, times, wall_before), parts = _open_run(args)
    settings = config.to_json()
    condition = condition_name(config.domain, config.static_state)
    records = [{"condition": condition, **r} for r in records]  # a folder of an earlier version has none
    finished = {(str(t["agent"]), str(t["task"]), str(t["run"])) for t in timings}
    units = [u for u in iter_units(config) if (u.agent, str(u.task), str(u.run)) not in finished]
    started, n_before = time.perf_counter(), len(timings)
    try:
        folder.write_config(settings, status="running")
        _run_units(config, units, folder, records, timings, times, condition, parts, quiet=args.quiet)
        wall = wall_before + time.perf_counter() - started
        scales = auc_scales(records, {condition: settings})[condition]
        md = write_auc_tables(folder.path, auc_table(records), config.domain, config.static_state, scales)
        folder.write_config({**settings, "wall_seconds": wall}, status="finished")
    except KeyboardInterrupt:
        with interrupts_ignored():  # a second Ctrl-C does not break the saving of the status
            folder.write_config({**settings, "finished_units": len(timings)}, status="interrupted")
            print(
                f"\ninterrupted: {len(timings)} of {n_before + len(units)} runs finished and saved in {folder.path}; "
                f"continue with: inquire-opt run --resume {folder.path}",
                file=sys.stderr,
            )
        return 130
    except Exception as exc:  # the folder says how the run ended
        folder.write_config({**settings, "finished_units": len(timings)}, status=f"failed: {type(exc).__name__}: {exc}")
        raise
    finally:
        folder.close()
    condition = " (static state)" if config.static_state else ""
    print(
        f"AUC on {config.domain}{condition}: {config.tasks} task(s) x {config.runs} run(s), K={config.n_queries}, "
        f"N={config.n_trajectories}, M={config.n_weights}; wall time {wall:.1f} s"
    )
    print(md, end="")
    print(f"results: {folder.path}")
    return 0


def _open_run(args: argparse.Namespace):
    """The run's configuration, its folder (locked), what the folder holds already (records, unit
    timings, times, wall seconds: nothing for a new run) and its (domain, belief sampler)."""
    from inquire_opt.cli.resume import resumed_run

    if not args.resume:
        folder_option(args)
        config = _config(args)  # every check happens here, before anything is written
        parts = _preflight(config, trusted=True)
        folder = RunFolder.create(args.out or default_folder(config.domain))  # locked until the run ends
        return config, folder, ([], [], [], 0.0), parts
    config, folder, state, wall_before = resumed_run(args)
    try:
        parts = _preflight(config, trusted=False)
    except BaseException:
        folder.close()
        raise
    if not state.checksummed:  # even with --quiet: the folder is trusted less than a new one
        print(
            f"note: {folder.path} was written before records carried checksums: its {len(state.timings)} finished "
            "units were checked for completeness only, and carry checksums from now on",
            file=sys.stderr,
        )
    return config, folder, (state.records, state.timings, state.times, wall_before), parts


def _run_units(
    config, units, folder, records: list, timings: list, times, condition: str, parts, *, quiet: bool
) -> None:
    """Run ``units`` in order, saving the folder's records and unit timings after each (``records``
    and ``timings`` grow in place, so an interrupted run's caller can say how far it got)."""
    domain, belief_sampler = parts
    progress = Progress(max(1, len(units) * config.n_queries), label="queries", enabled=not quiet)
    cache: dict[int, TaskData] = {}  # task -> its data, for every agent and run
    run_samples: dict[tuple[int, int], list] = {}
    for unit in units:
        progress.status = f"{unit.agent} task {unit.task} run {unit.run}"
        if (unit.task, unit.run) not in run_samples:  # units come run by run: keep one run's sample sets
            run_samples = {(unit.task, unit.run): prepare_run(config, unit.task, unit.run, domain)}
        unit_records, timing = run_unit(
            config,
            unit,
            domain=domain,
            task_cache=cache,
            run_samples=run_samples[(unit.task, unit.run)],
            belief_sampler=belief_sampler,
            on_query=lambda record: progress.advance(),
        )
        records += [{"condition": condition, **r} for r in unit_records]
        timings.append(timing)
        folder.write_records(records, record_fields(records))
        folder.write_units(timings, earlier_times=times)


def report_command(args: argparse.Namespace) -> int:
    from inquire_opt.reporting.report import report_folder

    def names(text):
        return tuple(n.strip() for n in text.split(",") if n.strip()) if text else None

    folder_option(args)
    for option in ("conditions", "agents", "formats"):
        text = getattr(args, option)
        if text is not None and not names(text):
            raise ConfigurationError(
                f"--{option} is empty ({text!r}); give a comma-separated list"
                + (" such as png,pdf" if option == "formats" else "")
                + " or leave it out"
            )
    options = {"conditions": names(args.conditions), "agents": names(args.agents), "formats": names(args.formats)}
    import_plugins(args.plugins)
    # never rewrites records; --out only into a report folder
    report = report_folder(
        args.folder,
        args.out,
        figure_options=options,
        plugins=None if args.trust_folder_plugins else tuple(args.plugins),
    )
    print(report["markdown"], end="")
    figures = report["figures"]
    if figures:
        kinds = ", ".join(dict.fromkeys(p.suffix.lstrip(".") for p in figures))
        print(f"figures ({kinds}): {figures[0].parent}: {', '.join(dict.fromkeys(p.stem for p in figures))}")
    return 0
