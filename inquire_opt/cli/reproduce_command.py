"""``inquire-opt reproduce``: the paper's evaluation (or the state-choice study) as a campaign, run or resumed."""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

from inquire_opt._validate import positive_int
from inquire_opt.cli.commands import folder_option
from inquire_opt.cli.resume import check_resume_options, resume_hint
from inquire_opt.errors import ConfigurationError, InquireError
from inquire_opt.registry import import_plugins
from inquire_opt.running.config import CampaignConfig
from inquire_opt.running.executors import cap_workers, interrupts_ignored
from inquire_opt.running.progress import Progress
from inquire_opt.running.run_folder import default_folder
from inquire_opt.running.store import CampaignFolder

__all__ = ["reproduce_command"]


def reproduce_command(args: argparse.Namespace) -> int:
    from inquire_opt.reporting.report import report_campaign
    from inquire_opt.running.campaign import run_campaign

    workers = _workers(args)
    config, out = _campaign(args)
    experiments = config.experiments()  # every check before anything is written
    if not args.quiet:
        n_units = sum(len(c.agents or ()) * c.runs * c.tasks for c in experiments.values())  # resolved: agents set
        print(
            f"{config.name}: {len(experiments)} conditions, {n_units} learning runs, {workers} worker(s) "
            f"({args.backend}); folder {out}",
            file=sys.stderr,
        )
    # time remaining from the expected cost of each remaining unit (per condition and agent)
    bar = Progress(1, label="steps", interval=60.0, enabled=not args.quiet)
    try:
        result = run_campaign(
            config,
            out,
            resume=bool(args.resume),
            trusted=not args.resume,
            workers=workers,
            backend=args.backend,
            progress=bar,
            finish=report_campaign,
            rerun_damaged=args.rerun_damaged,
        )
    except InquireError:
        raise
    except (KeyboardInterrupt, Exception) as exc:  # a dead worker, a lost Ray node, a failed report
        return _stopped(exc, out)
    md = (Path(result.folder) / "auc.md").read_text(encoding="utf-8")
    print(
        f"{config.name}: {result.ran_units} learning runs in {result.wall_seconds:.1f} s wall time "
        f"({workers} worker(s), {args.backend})"
    )
    print(md, end="")
    print(f"results and figures: {result.folder}")
    return 0


def _workers(args: argparse.Namespace) -> int:
    """The worker processes to start (``--workers``, default the CPU count, capped by the backend;
    a note on stderr when it asked for more); ``--out`` and ``--resume`` checked first."""
    folder_option(args), folder_option(args, "resume")
    if args.workers is not None:
        positive_int("--workers", args.workers, 1)
    requested = args.workers if args.workers is not None else (os.cpu_count() or 1)
    workers, note = cap_workers(requested, args.backend)
    if note:  # even with --quiet: the option asked for more than is started
        print(f"note: {note}", file=sys.stderr)
    return workers


def _campaign(args: argparse.Namespace) -> tuple[CampaignConfig, str]:
    """The campaign and its folder: a resumed folder's own (verified) campaign, or the one the
    options build in ``--out`` (default ``runs/reproduce[-STUDY][-fast]-TIMESTAMP``)."""
    if args.resume:
        check_resume_options(args, None, "campaign")
    if args.rerun_damaged and not args.resume:
        raise ConfigurationError("--rerun-damaged applies to --resume FOLDER only")
    if args.resume:
        import_plugins(args.plugins)
        plugins = None if args.trust_folder_plugins else args.plugins
        return CampaignFolder(args.resume).verified_config(plugins=plugins), args.resume
    study = "" if args.study == "paper" else f"-{args.study}"
    return _campaign_config(args), args.out or default_folder(f"reproduce{study}{'-fast' if args.fast else ''}")


def _campaign_config(args: argparse.Namespace) -> CampaignConfig:
    """The campaign the options ask for: the paper's (``--fast``: its small preset) or the
    state-choice study's, with ``--optimal-demonstrations``, ``--conditions``, ``--agents``,
    ``--runs``, ``--seed`` and ``--plugin`` applied."""
    from inquire_opt.running.config import Condition
    from inquire_opt.running.presets import (
        fast_campaign,
        paper_campaign,
        state_selection_campaign,
        with_optimal_demonstrations,
    )

    import_plugins(args.plugins)
    overrides: dict[str, Any] = {}
    if args.plugins:
        overrides["plugins"] = tuple(args.plugins)
    if args.runs is not None:
        overrides["runs"] = args.runs
    if args.seed is not None:
        overrides["seed"] = args.seed
    if args.study == "states":
        config = state_selection_campaign(fast=args.fast, **overrides)
    else:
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


def _stopped(exc: BaseException, out: str) -> int:
    """The exit code of a campaign stopped by ``exc`` (130 for Ctrl-C, else 1), after saying on
    stderr why and whether it can be resumed."""
    hint = resume_hint(out, "campaign.json", "reproduce")  # a folder never made holds nothing to resume
    if isinstance(exc, KeyboardInterrupt):
        with interrupts_ignored():
            print(f"\ninterrupted: {hint}", file=sys.stderr)
        return 130
    print(f"inquire-opt: the campaign stopped ({type(exc).__name__}: {exc}); {hint}", file=sys.stderr)
    return 1
