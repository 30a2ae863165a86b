"""``inquire-opt robustness``: the robustness study (teacher noise x agents x domains) as campaigns."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from inquire_opt.running.config import CampaignConfig

__all__ = ["add_parser", "robustness_command"]


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    from inquire_opt.running.robustness_campaigns import NOISE_LEVELS, SIZE, STUDY_AGENTS

    size = ", ".join(f"{k}={v}" for k, v in SIZE.items())
    p = sub.add_parser(
        "robustness",
        help="the robustness study: every agent under teacher noise (an error-rate teacher), per domain",
        description="Run one campaign per teacher noise level ("
        + ", ".join(lv.name for lv in NOISE_LEVELS)
        + f") over parameter estimation, the linear system and pizza with the agents {', '.join(STUDY_AGENTS)}, "
        f"at {size}; each level in OUT/LEVEL (a campaign folder like reproduce's), then the study's figures and "
        "tables (distance AUC against noise, INQUIRE's type mix) in OUT.",
    )
    p.add_argument("--out", default=None, help="study folder (default: runs/robustness-TIMESTAMP)")
    p.add_argument("--resume", metavar="FOLDER", default=None, help="resume the study in FOLDER (its own settings)")
    p.add_argument("--fast", action="store_true", help="a tiny size (N=30, M=10, K=4, 2 runs), for a smoke test")
    p.add_argument("--levels", default=None, help="comma-separated subset of the noise levels")
    p.add_argument("--conditions", default=None, help="comma-separated subset of the conditions")
    p.add_argument("--agents", default=None, help="comma-separated subset of the agents")
    p.add_argument("--runs", type=int, default=None, help="runs per level, condition and agent (default: 5)")
    p.add_argument("--workers", type=int, default=1, help="worker processes")
    p.add_argument("--backend", default="local", choices=("local", "ray", "serial"))
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    from inquire_opt.cli.parser import _plugin_argument

    _plugin_argument(p)
    return p


def robustness_command(args: argparse.Namespace) -> int:
    from inquire_opt.cli.resume import resume_hint
    from inquire_opt.registry import import_plugins
    from inquire_opt.reporting.report import report_campaign
    from inquire_opt.reporting.robustness_report import write_robustness_report
    from inquire_opt.running.executors import cap_workers, interrupts_ignored
    from inquire_opt.running.robustness_campaigns import run_robustness

    workers, note = cap_workers(args.workers, args.backend)
    if note:  # even with --quiet: the option asked for more than is started
        print(f"note: {note}", file=sys.stderr)
    import_plugins(args.plugins)
    study, out = _resumed_study(args) if args.resume else _new_study(args)
    say = None if args.quiet else (lambda text: print(text, file=sys.stderr))
    try:
        report = run_robustness(
            study,
            out,
            resume=bool(args.resume),
            workers=workers,
            backend=args.backend,
            progress=say,
            finish=report_campaign,
            report=write_robustness_report,
        )
    except KeyboardInterrupt:
        with interrupts_ignored():
            print(f"\ninterrupted: {resume_hint(out, 'study.json', 'robustness')}", file=sys.stderr)
        return 130
    print(report["markdown"], end="")
    print(
        f"wall time: {sum(report['wall_seconds'].values()):.1f} s ({workers} worker(s)); "
        f"figures: {', '.join(str(p) for p in report['figures'])}"
    )
    return 0


def _names(text: str | None) -> list[str] | None:
    """A comma-separated option as its names (``None`` when not given)."""
    return [n.strip() for n in text.split(",") if n.strip()] if text else None


def _new_study(args: argparse.Namespace) -> tuple[dict[str, CampaignConfig], Path]:
    """The study the options ask for (levels, agents, conditions, runs, ``--fast``) and its folder
    (``--out``, default ``runs/robustness-TIMESTAMP``)."""
    from inquire_opt.running.robustness_campaigns import robustness_study
    from inquire_opt.running.run_folder import default_folder

    overrides = {} if args.runs is None else {"runs": args.runs}
    study = robustness_study(
        fast=args.fast,
        levels=_names(args.levels),
        agents=_names(args.agents),
        conditions=_names(args.conditions),
        **overrides,
    )
    return study, Path(args.out or default_folder("robustness"))


def _resumed_study(args: argparse.Namespace) -> tuple[dict[str, CampaignConfig], Path]:
    """The study of the folder ``--resume`` names, from its ``study.json``: every level's campaign,
    importing no module the folder names unless ``--plugin`` names it too (or the folder is trusted)."""
    from inquire_opt.cli.resume import check_resume_options
    from inquire_opt.errors import ConfigurationError
    from inquire_opt.running.config import CampaignConfig
    from inquire_opt.running.integrity import check_folder_imports, read_object

    check_resume_options(args, None, "study")
    out = Path(args.resume)
    meta = out / "study.json"
    if not meta.is_file():
        raise ConfigurationError(f"{str(out)!r} is not a robustness study (no study.json)")
    campaigns = read_object(meta, ConfigurationError, "a robustness study").get("campaigns")
    if not isinstance(campaigns, dict) or not all(isinstance(c, dict) for c in campaigns.values()):
        raise ConfigurationError(f"{meta} names no campaigns")
    trusted = None if args.trust_folder_plugins else tuple(args.plugins)
    check_folder_imports([c.get("base") or {} for c in campaigns.values()], trusted, str(meta))
    return {n: CampaignConfig.from_json(c) for n, c in campaigns.items()}, out
